"""The adaptation switch, the R15 sampled-data study with and without adaptation, R18 against R17b,
and robot 2's own printed adaptation gains (``cohydra.report.settle_adaptation``)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cohydra
from cohydra.report import settle_adaptation as sa
from cohydra.report import settle_adaptation_runs as sar
from cohydra.errors import ConfigError
from cohydra.result import SimResult
from cohydra.scenario import Scenario, load_scenario

_ESTIMATES = ("theta_hat", "phi_hat", "sigma0_hat", "sigma1_hat")


@cache
def _run(sid: str, key: str = "", exact: bool = False, frozen: tuple[float, ...] | None = None) -> SimResult:
    """``sid`` in continuous mode (``key`` "") or at 1 kHz ("1k"); exact non-adapting estimates or
    estimates frozen at ``frozen``."""
    changes: dict[str, object] = {"simulation.record_every": 1}
    if exact:
        changes |= sar.EXACT
    if frozen is not None:
        changes |= {"controller.adapt": False, "controller.estimates_hat0": list(frozen)}
    sc = load_scenario(sid).with_changes(changes)
    return cohydra.run(sc, progress=False) if key != "1k" else sar.sampled_run(sc, 1000.0)


def _estimate_columns(res: SimResult) -> list[int]:
    return [j for j, _, _ in sar.estimate_blocks(res.xc_names)]


# --------------------------------------------------------------------------- the switch


def check_controller(table: dict) -> dict:
    """``table`` as the ``[controller]`` of R1 (regulating), R5 (tracking) or R15 (on a LuGre plant), validated."""
    data = load_scenario({"regulating": "R1", "tracking": "R5"}.get(table["type"], "R15")).to_dict()
    data["controller"] = table
    return Scenario(data).controller


@pytest.mark.parametrize("kind", ["regulating", "tracking", "accel_feedback", "friction_tracking", "dsc"])
def test_schema_accepts_adapt_and_names_a_bad_value(kind: str) -> None:
    base = {"type": kind}
    if kind == "regulating":
        base |= {"variant": "payload", "k_p": 50.0, "gamma": 1e-4, "k_f": 10.0}
    if kind == "tracking":
        base |= {k: 1.0 for k in ("lambda1", "lambda2", "k_p", "l_p", "k_d", "k_d2", "k_f", "gamma_f")}
    assert check_controller({**base, "adapt": False})["adapt"] is False
    with pytest.raises(ConfigError) as e:
        check_controller({**base, "adapt": 0})
    assert e.value.field == "controller.adapt"


def test_schema_projection_and_robot_gain_lengths() -> None:
    base = {"type": "friction_tracking"}
    assert check_controller({**base, "projection": True, "sigma0_lower": 1.0})["projection"] is True
    assert len(check_controller({**base, "gamma_theta_robot": [1.0] * 16})["gamma_theta_robot"]) == 16
    with pytest.raises(ConfigError) as e:
        check_controller({**base, "gamma_theta_robot": [1.0] * 9})
    assert e.value.field == "controller.gamma_theta_robot"
    with pytest.raises(ConfigError) as e:
        check_controller({"type": "dsc", "estimates_hat0": [1.0] * 47})
    assert e.value.field == "controller.estimates_hat0"


def test_adapt_false_holds_every_estimate_while_the_observers_run() -> None:
    on = cohydra.run("R15", progress=False, duration=0.5)
    off = cohydra.run("R15", progress=False, duration=0.5, adapt=False)
    for name in _ESTIMATES:
        assert np.all(off[name] == off[name][0]), name
        assert np.any(on[name] != on[name][0]), name
    for name in ("z0_hat", "z1_hat", "F_d"):
        assert np.any(off[name] != off[name][0]), name


def test_unit_scales_give_the_plant_values_exactly() -> None:
    """With every *_hat0_scale at 1 and the plant as the nominal, θ̂ is the plant's θ (Rust tests
    check every block); here the object's (m, I_o) against the plant configuration."""
    res = cohydra.run(load_scenario("R15").with_changes(sar.EXACT), progress=False, duration=0.2)
    names = res.xc_names
    obj = [j for j, b, _ in sar.estimate_blocks(names) if b == "object"]
    cfg = res.config
    assert list(res["xc"][-1, obj]) == [cfg["object"]["mass"], cfg["object"]["inertia"]]


@settings(max_examples=20, deadline=None)
@given(st.lists(st.sampled_from(["theta_hat[3]", "theta_hat[17]", "theta_hat[20]", "phi_hat[2,1]",
                                 "sigma1_hat[0]", "z0_hat[1]", "F_d[0]", "X_hat[0]"]),
                min_size=1, max_size=9, unique=True))
def test_estimate_blocks_classify_names(names: list[str]) -> None:
    # 2 robots, 6 cylinders: 16 + 2 + 6 θ entries and 6 σ̂0 (which tell the number of cylinders)
    full = [f"theta_hat[{k}]" for k in range(24)] + [f"sigma0_hat[{k}]" for k in range(6)]
    full += [s for s in names if s not in full]
    blocks = {full[j]: (b, n) for j, b, n in sar.estimate_blocks(full)}
    for s in names:
        if s.startswith(("z0_hat", "F_d", "X_hat")):
            assert s not in blocks
    assert blocks["theta_hat[17]"] == ("object", "Î_o")
    assert blocks["theta_hat[20]"] == ("sigma12", "σ̂12 robot 1 link 3")
    assert blocks["theta_hat[3]"][0] == "robot"
    if "sigma1_hat[0]" in names:
        assert blocks["sigma1_hat[0]"] == ("sigma1", "σ̂1 robot 1 link 1")


# --------------------------------------------------------------------------- the sampled-data study


def test_hold_alone_enlarges_the_periodic_error_as_spec_predicts() -> None:
    """(a) adapt = false, exact estimates: the 1 kHz hold makes the 1 Hz amplitude ≈ 11× the
    continuous one (measured 1.71 vs 0.155 mm; SPEC §4: ≈ 1.7 vs ≈ 0.16 mm), 0.2 Hz 0.578 vs 0.074."""
    cont, held = _run("R15", "", exact=True), _run("R15", "1k", exact=True)
    ac, ah = sar._amp(cont), sar._amp(held)
    assert ah["1 Hz"] > 5.0 * ac["1 Hz"]
    # SPEC §4's numbers, within the report's ±25 %
    for value, spec in ((ac["0.2 Hz"], 0.07), (ac["1 Hz"], 0.16), (ah["0.2 Hz"], 0.6), (ah["1 Hz"], 1.7)):
        assert value == pytest.approx(spec, rel=0.25)


def test_adaptive_runs_reverse_the_order_and_frozen_estimates_reproduce_them() -> None:
    """(b) adaptation on: 1 kHz smaller than continuous (measured 0.063 vs 0.245 mm); frozen at the
    values each run reached at t = 14 s, the non-adapting loop reproduces its run's 1 Hz error
    (0.251 / 0.070 mm), and with the 1 kHz run's estimates the hold reduces the error, with the
    continuous run's it enlarges it (the sign of the hold's effect follows the estimates)."""
    cont, held = _run("R15"), _run("R15", "1k")
    assert sar._amp(held)["1 Hz"] < 0.5 * sar._amp(cont)["1 Hz"]
    cols = _estimate_columns(cont)
    hold_effect = {}
    for name, res in (("cont", cont), ("1k", held)):
        est = tuple(float(v) for v in sar.at_time(res, 14.0, cols))
        fc, fs = _run("R15", "", frozen=est), _run("R15", "1k", frozen=est)
        own = fc if name == "cont" else fs
        assert sar._amp(own)["1 Hz"] == pytest.approx(sar._amp(res)["1 Hz"], rel=0.25)
        hold_effect[name] = sar._amp(fs)["1 Hz"] / sar._amp(fc)["1 Hz"]
    assert hold_effect["cont"] > 1.0 > hold_effect["1k"]


def test_adaptive_sigma12_reaches_the_projection_bound() -> None:
    res = _run("R15", "1k")
    exact = cohydra.run(load_scenario("R15").with_changes(sar.EXACT), progress=False, duration=0.01)
    blocks = sar.estimate_blocks(res.xc_names)
    s12 = [j for j, b, _ in blocks if b == "sigma12"]
    nominal = exact["xc"][0, s12]
    ratio = res["xc"][-1, s12] / nominal
    assert np.sum(np.isclose(ratio, 10.0, rtol=1e-3)) >= 2
    assert np.all(ratio <= 10.0 * (1 + 1e-9)) and np.all(ratio >= 0.1 * (1 - 1e-9))


# --------------------------------------------------------------------------- R18 and robot 2


def test_r18_is_r17b_without_adaptation() -> None:
    r18, r17b = load_scenario("R18"), load_scenario("R17b")
    assert sa.scenario_differences(r18, r17b) == ["controller.adapt"]
    assert r18.controller["adapt"] is False and float(np.atleast_1d(r18.controller["k_int"])[0]) == 0.0


def test_r18_against_r17b() -> None:
    """Measured: max |F_int| 1144 / 1214 N (R18) against 1174 / 278 N (R17b) per period; max |e|
    period 2 2.93 vs 1.60 mm. The thesis's "not significantly changed" holds in period 1 only."""
    cmp = sa.r18_comparison(cohydra.run("R18", progress=False), cohydra.run("R17b", progress=False))
    p1, p2 = cmp["periods"]
    assert cmp["estimate_change"] == 0.0
    assert p1["f_unchanged"] and not p2["f_unchanged"]
    assert p2["R18"]["max_e"] > p2["R17b"]["max_e"]
    assert p2["R18"]["f_abs"] > 2.0 * p2["R17b"]["f_abs"]


def test_robot2_gains_change_r13_to_r15_little_and_r10_to_r12_not_at_all() -> None:
    class Ctx:
        def res(self, sid: str) -> SimResult:
            return cohydra.run(sid, progress=False)

    r2 = sa.robot2_study(Ctx())
    for sid in ("R10", "R11", "R12"):
        assert r2[sid]["same"]
    for sid in ("R13", "R14", "R15"):
        row = r2[sid]
        assert not row["same"] and row["robot2"][6] == 0.25 and row["robot1"][6] == 0.2
        # measured at most 0.07 % and 0.006 N: robot 2's own entry is a small change
        assert 0.0 < row["max_rel_error_change"] < 0.01
        assert row["max_f_int_change"] < 0.1


def test_r18_frozen_at_r17b_final_estimates_removes_the_period2_difference() -> None:
    """Measured: R18 as shipped 1214 N in period 2, frozen at R17b's final estimates 190 N, R17b 278 N."""
    r17b, r18 = cohydra.run("R17b", progress=False), cohydra.run("R18", progress=False)
    st = sa.r18_frozen_study(r17b, r18)
    rows = {r["label"].split(":")[0].split(" (")[0]: r["periods"][-1]["f_abs"] for r in st["rows"]}
    f17 = st["rows"][0]["periods"][-1]["f_abs"]
    assert st["rows"][1]["periods"][-1]["f_abs"] > 2.0 * f17
    assert st["rows"][-1]["periods"][-1]["f_abs"] <= 1.25 * f17, rows
