"""The job template of a Monte-Carlo study (montecarlo/template.py): a sample's batch job written from the base
job's text must be the job its scenario gives, and a study run through it the same table."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import cohydra
from cohydra.montecarlo.spec import build_spec
from cohydra.montecarlo.template import JobTemplate

R13 = cohydra.Scenario.load("R13").with_changes({"simulation.duration": 0.05})

# plant fields of every form: a plain value, a scale of many targets, a group of one draw, a list index
PLANT_VARY = [
    {"plant.object.mass": "uniform(40, 120)"},
    {"plant.robots[*].actuators[*].bulk_modulus": "±30%"},
    {"plant.friction.{f_st,f_sl,sigma2}": "±20%"},
    {"plant.robots[0].link_masses[1]": "±10%", "plant.hydraulics.supply_pressure": "±10%"},
]


def _parsed(job):
    return [json.loads(d) for d in job]


@pytest.mark.parametrize("vary", PLANT_VARY, ids=lambda v: ",".join(v))
def test_the_template_writes_the_job_the_scenario_gives(vary):
    spec = build_spec(R13, vary, None, 7, 50, None)
    assert spec.job_template() is not None
    for i in range(6):
        p = spec.params(i)
        assert _parsed(spec.sample_job(i, p)) == _parsed(spec.job(spec.scenario_for(i, p)))


SPEC = build_spec(R13, {"plant.object.mass": "uniform(40, 120)",
                        "plant.robots[*].actuators[*].bulk_modulus": "±30%"}, None, 1, 10, None)


@settings(max_examples=40, deadline=None)
@given(mass=st.floats(1.0, 400.0), beta=st.floats(0.2, 5.0))
def test_template_jobs_equal_scenario_jobs_for_any_values(mass, beta):
    p = {"plant.object.mass": mass, "scale:plant.robots[*].actuators[*].bulk_modulus": beta}
    fast = _parsed(SPEC.sample_job(0, p))
    try:
        slow = _parsed(SPEC.job(SPEC.scenario_for(0, p)))
    except cohydra.ConfigError:  # e.g. a payload the cylinders cannot hold: the core rejects the same job
        with pytest.raises(cohydra.ConfigError):
            cohydra.Config(fast[0])
        return
    assert fast == slow


@pytest.mark.parametrize("vary", [{"controller.k_int": "uniform(1, 3)"}, {"simulation.rtol": "uniform(1e-7, 1e-6)"},
                                  {"plant.object.mass": "uniform(40, 120)", "reference.delta": "±10%"}])
def test_fields_outside_the_plant_build_each_sample_through_its_scenario(vary):
    try:
        spec = build_spec(R13, vary, None, 7, 5, None)
    except cohydra.ConfigError:
        pytest.skip("not a field of R13")
    assert spec.job_template() is None
    p = spec.params(0)
    assert spec.sample_job(0, p) == spec.job(spec.scenario_for(0, p))


def test_a_value_that_is_not_a_finite_number_takes_the_scenario_path():
    spec = build_spec(R13, {"plant.object.mass": "uniform(40, 120)"}, None, 7, 5, None)
    assert spec.job_template() is not None
    with pytest.raises(cohydra.ConfigError, match="object.mass"):
        spec.sample_job(0, {"plant.object.mass": float("nan")})


def _fake(base, derived):
    """A job_of whose documents set `mass` and, with `derived`, also a second leaf from it."""
    def job_of(changes):
        doc = json.loads(json.dumps(base))
        doc[0]["object"]["mass"] = float(changes["m"])
        if derived:
            doc[1]["bound"] = 10.0 * float(changes["m"])
        return doc
    return job_of


def test_the_template_refuses_a_leaf_that_depends_on_a_varied_field():
    base = [{"object": {"mass": 80.0}}, {"bound": 800.0}, {}, {}]
    leaf = (0, ("object", "mass"))
    probes = [({"m": 60.0}, [60.0]), ({"m": 100.0}, [100.0])]
    assert JobTemplate.build(base, [leaf], probes, _fake(base, derived=False)) is not None
    assert JobTemplate.build(base, [leaf], probes, _fake(base, derived=True)) is None
    # a probe that never moves the leaf proves nothing
    assert JobTemplate.build(base, [leaf], [({"m": 80.0}, [80.0])], _fake(base, derived=False)) is None
    # the leaf must hold a float in the base documents
    assert JobTemplate.build(base, [(0, ("object", "nope"))], probes, _fake(base, derived=False)) is None
    t = JobTemplate.build(base, [leaf], probes, _fake(base, derived=False))
    assert _parsed(t.job([123.5])) == [{"object": {"mass": 123.5}}, {"bound": 800.0}, {}, {}]
    assert t.job([float("inf")]) is None and t.job([1.0, 2.0]) is None


def test_a_study_gives_the_same_table_with_and_without_the_template(monkeypatch):
    # an invalid case (negative mass) is a failed row with the same reason either way
    p_s = R13.plant_config["hydraulics"]["supply_pressure"]
    cases = {"plant.object.mass": [80.0, -5.0, 90.0], "plant.hydraulics.supply_pressure": [p_s, 0.97 * p_s, 0.99 * p_s]}
    kw = {"cases": cases, "seed": 2, "progress": False, "duration": 0.05, "workers": 1}
    fast = cohydra.montecarlo("R13", **kw).table
    from cohydra.montecarlo import spec as spec_mod

    monkeypatch.setattr(spec_mod.Spec, "job_template", lambda self: None)
    slow = cohydra.montecarlo("R13", **kw).table
    assert list(fast["status"]) == ["ok", "failed", "ok"]
    assert fast.loc[1, "reason"] == slow.loc[1, "reason"] and "object.mass" in fast.loc[1, "reason"]
    drop = ["wall_time", "real_time_factor"]  # timings
    a, b = fast.drop(columns=drop), slow.drop(columns=drop)
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        x, y = a[col].to_numpy(), b[col].to_numpy()
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=col)
        else:
            assert list(x) == list(y), col
