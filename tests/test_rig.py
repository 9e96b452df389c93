"""The test rig of thesis Ch. 8 as a scenario kind (R16–R19): loading, running, metrics, files, errors.

The rig runs fast (a 10 s run takes well under 0.1 s in the core), so the shipped scenarios
run at full length; the property test uses short runs.
"""

from __future__ import annotations

import json
import math
import tomllib
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cohydra
from cohydra import ConfigError, Scenario, SimResult
from cohydra.rig import RigConfig

RIG = ("R16", "R17", "R17b", "R18", "R19")

IDEAL = {
    "rig.sensors.encoder_resolution": 0.0, "rig.sensors.encoder_scale_error": [0.0, 0.0], "rig.sensors.velocity_cutoff_hz": 0.0,
    "rig.sensors.pressure_noise": 0.0, "rig.sensors.load_cell_noise": 0.0, "rig.network_delay": 0,
    "plant.hydraulics.valve_lag": False, "plant.object.rigid": True,
    "plant.hydraulics.supply_droop": 0.0, "plant.hydraulics.supply_ripple": 0.0,
}


@lru_cache(maxsize=None)
def _run(sid: str) -> SimResult:
    return cohydra.run(sid, progress=False)


def _emax(res: SimResult) -> float:
    return res.metrics["error_after_start"]["max_position_error_mm"]


# --------------------------------------------------------------------------- scenarios


@pytest.mark.parametrize("sid", RIG)
def test_rig_scenario_loads_round_trips_and_runs(sid: str) -> None:
    sc = Scenario.load(sid)
    assert sc.plant_kind == "rig" and isinstance(sc.plant_config, RigConfig)
    assert sc.simulation["mode"] == "sampled" and sc.simulation["integrator"] == "rk4"
    assert Scenario(sc.to_dict()) == sc and Scenario(tomllib.loads(sc.to_toml())) == sc
    assert sc.controller_spec()["reference"]["type"] == "travel"
    res = _run(sid)
    assert res.is_rig and not res.info.get("stopped")
    assert res.t[-1] == pytest.approx(10.0)
    for ch in ("X", "e", "u", "F_int", "load_cell", "p_s", "p_s_true", "x_measured", "F_fc", "xdot_piston"):
        assert ch in res and np.all(np.isfinite(res[ch])), ch
    assert "lift" not in res  # vertical forces have no meaning on the horizontal rig
    m = res.metrics
    assert m["scenario"] == sid and m["expect"]
    for key in ("error", "error_after_start", "segments", "internal_force_N", "peak_abs_u", "saturation_time",
                "supply_pressure_Pa", "wall_time", "real_time_factor"):
        assert key in m, key
    json.dumps(m, allow_nan=False)
    text = res.summary()
    assert sid in text and "internal force" in text


def test_shipped_rig_supply_varies_by_about_ten_percent() -> None:
    # Fig. 8.9: the supply swings by about ±10 % around 8 MPa; droop 0.1 + ripple 0.08 gives
    # ≈ −10.6 % … +7.7 % (the droop only lowers it). The controllers see the nominal value.
    res = _run("R16")
    lo, hi = res.metrics["supply_variation"]
    assert -0.13 < lo < -0.08 and 0.06 < hi < 0.10
    assert np.all(res["p_s"] == 8e6)


# Recorded values (this model, default seed 0; max |e| for t > 0.5 s in mm, F_int min/max in N;
# with Section 8.1's encoder scale errors and X^d travelling with the object position).
# The bands are ±15 %: wide enough for harmless numerical changes (integrator details, the noise
# generator's stream), narrow enough that a change in the plant, the sensors, the loop or the
# controller on the rig (each moves these by far more, see test_ideal_rig_*) fails.
RECORDED = {
    "R16": (2.712, -630.0, 558.8),
    "R17": (1.166, -103.5, 294.9),
    "R17b": (2.636, -1174.4, 1016.2),
    "R18": (3.047, -1154.0, 1213.7),
    "R19": (1.224, -1020.0, 100.1),
}


@pytest.mark.parametrize("sid", RIG)
def test_rig_metrics_regression(sid: str) -> None:
    emax, fmin, fmax = RECORDED[sid]
    m = _run(sid).metrics
    assert _emax(_run(sid)) == pytest.approx(emax, rel=0.15)
    assert m["internal_force_N"]["min"] == pytest.approx(fmin, rel=0.15)
    assert m["internal_force_N"]["max"] == pytest.approx(fmax, rel=0.15)


def test_thesis_relations_between_the_rig_scenarios() -> None:
    r16, r17, r17b, r18, r19 = (_run(s).metrics for s in RIG)
    # R19: F_int^d = −444.8 N shifts the internal force (mean over the run) by at least −300 N
    # (the thesis: ≈ −400 N); measured −447 N.
    shift = r19["internal_force_N"]["mean"] - r16["internal_force_N"]["mean"]
    assert shift < -300.0 and shift > -600.0
    # R17b: without internal-force feedback the internal force swings more than with K_int 2.25.
    assert r17b["internal_force_N"]["range"] > 1.5 * r16["internal_force_N"]["range"]
    # R18 (Experiment 4: R17b with adapt = false): without adaptation the error is larger than with
    # it once the adaptation transient (the first period) is over (thesis: ≈ 3 mm vs < 1 mm; measured
    # 2.93 mm vs R17b's 1.60 mm in the second period, RMS over the run 0.68 vs 0.48 mm).
    from cohydra.report.analysis import period_metrics

    assert period_metrics(_run("R18"), 1)["max_e"] > 1.5 * period_metrics(_run("R17b"), 1)["max_e"]
    assert r18["error"]["rms_position_error_mm"] > 1.2 * r17b["error"]["rms_position_error_mm"]
    # R18's estimates stay at their initial values (the adaptation is really off).
    th = _run("R18")["theta_hat"]
    assert np.allclose(th[-1], th[0], rtol=1e-9)
    assert not np.allclose(_run("R16")["theta_hat"][-1], _run("R16")["theta_hat"][0], rtol=1e-3)
    # P control (R17) has no controller states and no estimates figure.
    assert "theta_hat" not in _run("R17") and "estimates" not in _run("R17").plot()
    assert r17["peak_abs_u"] < 10.0


def test_load_cell_reads_the_spring_force_with_noise() -> None:
    res = _run("R16")
    # the load cell reads the force of rod 1 on plate A, F_c¹ = m_AC Ẍ₁ − T, plus 2 N noise: its
    # negative is the spring tension T up to the plate's inertia. The tension of R16 is now small (std
    # 49 N), so the inertia term is checked directly: −F_c¹ − T against −m_AC Ẍ₁ (Ẍ₁ by a central
    # difference of the 1 ms samples; measured correlation 0.996, residual std 7 N).
    diff = -res["load_cell"] - res["F_int"][:, 0]
    assert 0.5 < np.std(diff) < 100.0
    names, st, t = res.info["state_names"], np.asarray(res["state"]), np.asarray(res.t)
    a1 = np.gradient(st[:, names.index("xdot_1")], t)
    m_ac = res.config.to_dict()["object"]["mass_1"]
    assert np.corrcoef(diff, -m_ac * a1)[0, 1] > 0.95
    assert np.std(diff + m_ac * a1) < 15.0
    # on average the inertia vanishes: R19's mean −F_c¹ is its mean tension (measured −444.56 vs −444.55 N)
    r19 = _run("R19")
    assert np.mean(-r19["load_cell"]) == pytest.approx(np.mean(r19["F_int"][:, 0]), abs=2.0)


# --------------------------------------------------------------------------- reproducibility


def test_same_seed_gives_bitwise_identical_results() -> None:
    a = cohydra.run("R16", progress=False, duration=2.0)
    b = cohydra.run("R16", progress=False, duration=2.0)
    for ch in a.channels:
        assert np.array_equal(a[ch], b[ch]), ch


def test_different_seed_gives_different_results() -> None:
    a = cohydra.run("R16", progress=False, duration=2.0)
    b = cohydra.run(Scenario.load("R16").with_changes({"rig.sensors.seed": 7}), progress=False, duration=2.0)
    assert not np.array_equal(a["load_cell"], b["load_cell"])
    assert not np.array_equal(a["u"], b["u"])


def test_ideal_rig_runs_and_gives_the_smallest_error() -> None:
    sc = Scenario.load("R16").with_changes(IDEAL)
    assert sc.plant_config["object"]["rigid"] is True and sc.rig["network_delay"] == 0
    ideal = cohydra.run(sc, progress=False)
    e_ideal = _emax(ideal)
    assert e_ideal < 0.5  # measured 0.13 mm
    for sid in RIG:
        if sid != "R17":
            assert e_ideal < 0.5 * _emax(_run(sid)), sid
    # the velocity filter alone (everything else ideal) costs far more than the rest
    filt = cohydra.run(sc.with_changes({"rig.sensors.velocity_cutoff_hz": 50.0}), progress=False)
    assert _emax(filt) > 3 * e_ideal
    assert ideal.metrics["internal_force_N"]["range"] < 0.1 * _run("R16").metrics["internal_force_N"]["range"]


# --------------------------------------------------------------------------- changes, files, CLI


def test_with_changes_reaches_rig_fields() -> None:
    sc = Scenario.load("R16").with_changes({
        "rig.network_delay": 3, "plant.hydraulics.valve_lag": False, "rig.sensors.seed": 5,
        "plant.actuators[0].x0": 0.25, "controller.k_int": 1.0,
    })
    assert sc.rig["network_delay"] == 3 and sc.rig["sensors"]["seed"] == 5
    assert sc.plant_config["hydraulics.valve_lag"] is False and sc.plant_config["actuators[0].x0"] == 0.25
    assert sc.controller["k_int"] == 1.0
    res = cohydra.run(sc, progress=False, duration=1.0, network_delay=2)
    assert res.info["rig"]["network_delay"] == 2 and res.t[-1] == pytest.approx(1.0)


def test_save_and_load_a_rig_result(tmp_path) -> None:
    res = cohydra.run("R19", progress=False, duration=2.0)
    out = res.save(tmp_path / "r19")
    for name in ("channels.npz", "metrics.json", "run.json", "config.toml", "scenario.toml", "position.png",
                 "internal_force.png", "valve_inputs.png", "pressures.png", "estimates.png", "friction.png"):
        assert (out / name).is_file(), name
    back = SimResult.load(out)
    assert back.is_rig and isinstance(back.config, RigConfig) and back.config == res.config
    assert np.array_equal(back["F_int"], res["F_int"]) and np.array_equal(back["F_fc_hat"], res["F_fc_hat"])
    assert back.metrics["internal_force_N"] == pytest.approx(res.metrics["internal_force_N"])
    assert back.scenario == res.scenario
    again = cohydra.run(out / "scenario.toml", progress=False)
    assert np.array_equal(again["u"], res["u"])


def test_cli_runs_a_rig_scenario(tmp_path, capsys) -> None:
    from cohydra.cli import main

    assert main(["run", "R17", "--out", str(tmp_path / "r17"), "--duration", "1", "--no-progress"]) == 0
    assert "R17" in capsys.readouterr().out and (tmp_path / "r17" / "metrics.json").is_file()
    assert main(["scenarios"]) == 0
    listing = capsys.readouterr().out
    assert all(sid in listing for sid in RIG)
    assert main(["run", "R16", "--mode", "continuous", "--out", str(tmp_path / "x")]) == 1
    assert "simulation.mode" in capsys.readouterr().err


@pytest.mark.parametrize(("changes", "field"), [
    ({"rig.network_delay": -1}, "rig.network_delay"),
    ({"rig.network_delay": 65}, "rig.network_delay"),
    ({"rig.sensors.pressure_noise": -1.0}, "rig.sensors.pressure_noise"),
    ({"rig.sensors.bogus": 1.0}, "rig.sensors.bogus"),
    ({"rig.bogus": 1}, "rig.bogus"),
    ({"plant.actuators[0].direction": 0.5}, "plant.actuators[0].direction"),
    ({"plant.hydraulics.bogus": 1.0}, "plant.hydraulics.bogus"),
    ({"plant.bogus": 1.0}, "plant.bogus"),
    ({"plant.object.mass_1": -3.0}, "plant.object.mass_1"),
    ({"controller.w_theta_robot": [1.0, 1.0, 1.0]}, "controller.w_theta_robot"),
    ({"controller.bogus": 1.0}, "controller.bogus"),
    ({"controller.type": "tracking"}, "controller.type"),
    ({"reference.periods": 1.5}, "reference.periods"),
    ({"simulation.mode": "continuous"}, "simulation.mode"),
])
def test_bad_rig_fields_are_config_errors_naming_the_field(changes: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        Scenario.load("R16").with_changes(changes)
    assert info.value.field == field, str(info.value)


def test_rig_table_needs_a_rig_plant() -> None:
    data = Scenario.load("R5").to_dict()
    data["rig"] = {"network_delay": 1}
    with pytest.raises(ConfigError) as info:
        Scenario(data)
    assert info.value.field == "rig"


# --------------------------------------------------------------------------- property


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(min_value=0, max_value=2**32 - 1), delay=st.integers(min_value=0, max_value=3))
def test_random_seeds_and_delays_stay_finite_and_bounded(seed: int, delay: int) -> None:
    sc = Scenario.load("R16").with_changes({"rig.sensors.seed": seed, "rig.network_delay": delay,
                                            "simulation.duration": 3.0})
    res = cohydra.run(sc, progress=False)
    assert not res.info.get("stopped")
    for ch in ("X", "u", "F_int", "p_in", "p_out"):
        assert np.all(np.isfinite(res[ch])), ch
    assert math.isfinite(_emax(res)) and _emax(res) < 20.0


def test_montecarlo_over_rig_scenarios() -> None:
    # sensor seeds and plant fields of the rig vary through the batch (Rust, two-workstation loop);
    # the seeds give different rows, the same study seed the same table, and replaying a sample
    # reproduces its row (the batch metrics are those of the full run)
    vary = {"rig.sensors.seed": {"dist": "choice", "values": [0, 1, 2, 3]}, "plant.object.stiffness": "±20%"}
    sc = Scenario.load("R16").with_changes({"simulation.duration": 2.0, "reference.periods": 1.0,
                                            "reference.frequency": 0.5})
    study = cohydra.montecarlo(sc, samples=4, vary=vary, seed=11, progress=False, workers=2)
    t = study.table
    assert list(t["status"]) == ["ok"] * 4
    again = cohydra.montecarlo(sc, samples=4, vary=vary, seed=11, progress=False, workers=1)
    assert t.drop(columns=["wall_time", "real_time_factor"]).equals(again.table.drop(columns=["wall_time", "real_time_factor"]))
    col = "error.max_position_error_mm"
    assert t[col].nunique() > 1
    res = cohydra.replay(study, 2)
    assert res.metrics["error"]["max_position_error_mm"] == pytest.approx(float(t[col][2]), rel=1e-9)
    with pytest.raises(ConfigError) as err:
        cohydra.montecarlo("R15", samples=2, vary={"rig.network_delay": {"dist": "choice", "values": [0, 1]}}, progress=False)
    assert err.value.field == "rig.network_delay"


def test_a_reference_beyond_the_strokes_is_a_clear_error() -> None:
    # actuator 2 starts at 0.16 m of its 0.203 m stroke and retracts with the travel: 0.3 m does not fit
    sc = Scenario.load("R16").with_changes({"reference.travel": 0.3})
    with pytest.raises(ConfigError) as err:
        cohydra.run(sc, progress=False)
    assert err.value.field == "reference" and "actuator 2" in str(err.value)


def test_a_piston_leaving_its_stroke_stops_the_run() -> None:
    # the core checks every sample that both pistons are inside their strokes; a start state with
    # piston 1 beyond its end is refused with a message naming the actuator
    from cohydra._native import core

    cfg = cohydra.load_scenario("R16").plant_config
    x0, names = core().rig_initial_state(cfg.to_json())
    x0 = np.array(x0)
    x0[names.index("x_2")] = 0.1  # body 2 moves 0.1 m right: piston 2 (direction −1) at 0.06 m, fine
    x0[names.index("x_1")] = -0.25  # body 1 moves 0.25 m left: piston 1 at −0.05 m, outside
    sc = cohydra.load_scenario("R16")
    with pytest.raises(cohydra.CohydraError) as err:
        core().simulate_rig(cfg.to_json(), json.dumps(sc.controller_spec()), json.dumps(sc.options()),
                            json.dumps(sc.rig), x0)
    assert "actuator 1" in str(err.value) and "stroke" in str(err.value)
