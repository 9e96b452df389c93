"""Thesis scenarios: shipped files, schema validation, conversion for the core, runs and results."""

from __future__ import annotations

import copy
import json
import sys

import cohydra
import numpy as np
import pytest
from cohydra import ConfigError, Plant, Scenario, SimResult, list_scenarios
from cohydra._metrics import reference_segments, true_phi, true_theta
from cohydra.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

THESIS = ["R1", "R1t", "R2", "R3", "R4", "R5", "R6", "R7", "R8", "R8b", "R9", "R9b"]
X0 = [1.15, -0.55, 0.0]
R3_OFFSETS = [(0, 0.2), (0.1, 0.2), (0.1, 0.3), (-0.1, 0.3), (-0.1, 0.1), (0.05, 0.05), (0, 0.2)]


def _field(excinfo: pytest.ExceptionInfo[ConfigError]) -> str | None:
    return excinfo.value.field


def _r1() -> dict:
    return Scenario.load("R1").to_dict()


# --------------------------------------------------------------------------- shipped files


def test_list_scenarios_has_every_thesis_scenario() -> None:
    ids = list_scenarios()
    assert set(THESIS) <= set(ids)
    assert ids.index("R1") < ids.index("R1t") < ids.index("R2") < ids.index("R9") < ids.index("R9b")


@pytest.mark.parametrize("sid", list_scenarios())
def test_shipped_scenario_loads_and_round_trips(sid: str) -> None:
    sc = Scenario.load(sid)
    assert sc.id == sid and sc.title
    assert Scenario(sc.to_dict()) == sc
    assert Scenario(tomllib.loads(sc.to_toml())) == sc
    json.dumps(sc.controller_spec(), allow_nan=False)
    json.dumps(sc.options(), allow_nan=False)
    assert sc.options()["duration"] == sc.simulation["duration"]


@pytest.mark.parametrize("sid", THESIS)
def test_thesis_scenarios_use_the_spec_solver(sid: str) -> None:
    sim = Scenario.load(sid).simulation
    assert sim["mode"] == "continuous" and sim["integrator"] == "dopri5"
    assert (sim["rtol"], sim["atol"], sim["period"], sim["record_every"]) == (1e-6, 1e-8, 1e-3, 10)


def test_scenario_contents_follow_the_spec() -> None:
    r1 = Scenario.load("R1")
    c = r1.controller
    assert (c["variant"], c["k_p"], c["gamma"], c["k_f"], c["k_i"]) == ("payload", [50.0], [1e-4], [10.0], [1.0])
    assert c["g_hat0"] == [0.0, 0.0, 0.0] and r1.plant_config["ground"]["enabled"] is True
    assert r1.plant_config["friction"]["model"] == "viscous"
    t = Scenario.load("R1t").controller
    assert (t["k_p"], t["gamma"], t["k_f"], t["k_i"]) == ([8.0], [0.01], [40.0], [5.0])
    alphas = [r["alpha"] for r in Scenario.load("R2").plant_config["robots"]]
    assert alphas == pytest.approx([2 / 3, 1 / 3])
    r4 = Scenario.load("R4").controller
    # R4 is retuned (the thesis's K_p 12 / Γ 0.01 / K_F 40 are unstable here, see its notes); K_I is the thesis's
    assert (r4["variant"], r4["k_p"], r4["gamma"], r4["k_f"], r4["k_i"], r4["k_int"]) == ("general", [200.0], [1e-4], [10.0], [2.0], 0.0)
    assert (r4["phi_hat0_scale"], r4["g_e_hat0"]) == (0.5, [0.0])
    for sid in ("R7", "R8", "R8b", "R9", "R9b"):
        fr = Scenario.load(sid).plant_config["friction"]
        assert fr["model"] == "lugre"
        values = (fr["f_sl"], fr["f_st"], fr["v_s"], fr["sigma0"], fr["sigma1"], fr["sigma2"])
        assert values == (900, 1100, 0.002, 2e5, 400, 200)
    assert Scenario.load("R8b").controller["k_int"] == 20.0 and Scenario.load("R9b").controller["k_int"] == 3.0
    r5 = Scenario.load("R5")
    assert r5.plant_config["ground"]["enabled"] is False
    assert r5.reference == {"type": "ptp", "start": X0, "delta": [0.0, 0.3, 0.0], "v_max": 0.15, "a_max": 0.6,
                            "t0": 0.0}
    r6 = Scenario.load("R6").reference
    assert (r6["center"], r6["amplitudes"], r6["frequencies"], r6["periods"]) == (
        [1.15, -0.40, 0.0], [0.1, 0.02], [0.2, 1.0], [2.0, 5.0])


# --------------------------------------------------------------------------- conversion for the core


def test_step_becomes_targets() -> None:
    spec = Scenario.load("R1").controller_spec()
    assert spec["type"] == "regulating" and spec["targets"] == [[0.0, [1.15, -0.35, 0.0]]]
    assert "reference" not in spec and "nominal" not in spec


def test_step_series_becomes_targets() -> None:
    sc = Scenario.load("R3")
    targets = sc.controller_spec()["targets"]
    assert [t for t, _ in targets] == [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
    for (_, pose), (dx, dy) in zip(targets, R3_OFFSETS, strict=True):
        assert pose == pytest.approx([X0[0] + dx, X0[1] + dy, 0.0])
    assert sc.controller["k_i_late"] == [0.1] and sc.controller["k_i_switch_time"] == 10.0


def test_tracking_spec_keeps_the_reference_and_starts_off_the_ground() -> None:
    sc = Scenario.load("R5")
    spec = sc.controller_spec()
    assert spec["reference"] == sc.reference and "targets" not in spec
    assert spec["lambda1"] == [50.0] and spec["gamma_f"] == [0.05]
    plant = Plant(sc.plant_config)
    x0 = plant.unpack(sc.initial_state(plant))
    assert x0["X"] == pytest.approx(X0) and np.all(x0["Xdot"] == 0.0)


def test_regulating_starts_settled_on_the_ground() -> None:
    sc = Scenario.load("R1")
    plant = Plant(sc.plant_config)
    y0 = plant.unpack(sc.initial_state(plant))["X"][1]
    assert y0 == pytest.approx(-0.55 - 80 * 9.81 / 1e6)


def test_options_and_sampled_mode() -> None:
    opts = Scenario.load("R1").options()
    assert opts["mode"] == "continuous" and opts["integrator"] == "dopri5" and "dt" not in opts
    assert "mode" not in Scenario.load("demo").options()  # sampled is the core's default


def test_nominal_table_is_resolved() -> None:
    data = _r1()
    data["controller"]["nominal"] = {"config": "magnum", "changes": {"object.mass": 60.0}}
    spec = Scenario(data).controller_spec()
    assert spec["nominal"]["object"]["mass"] == 60.0


def test_with_changes() -> None:
    sc = Scenario.load("R1").with_changes({"controller.k_i": 0.5, "plant.changes.object.mass": 90.0,
                                           "simulation.duration": 2.0})
    assert sc.controller["k_i"] == [0.5] and sc.plant_config["object"]["mass"] == 90.0
    assert sc.simulation["duration"] == 2.0
    assert Scenario.load("R1").controller["k_i"] == [1.0]


# --------------------------------------------------------------------------- validation errors


def _bad(change) -> str | None:
    data = _r1()
    change(data)
    with pytest.raises(ConfigError) as info:
        Scenario(data)
    return _field(info)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d.update(bogus=1), "bogus"),
        (lambda d: d.pop("title"), "title"),
        (lambda d: d["controller"].update(k_pp=1.0), "controller.k_pp"),
        (lambda d: d["controller"].update(k_p=[1.0, 2.0]), "controller.k_p"),
        (lambda d: d["controller"].update(k_p=-5.0), "controller.k_p"),  # the scalar as written
        (lambda d: d["controller"].update(k_p="fifty"), "controller.k_p[0]"),
        (lambda d: d["controller"].pop("gamma"), "controller.gamma"),
        (lambda d: d["controller"].update(variant="partial"), "controller.variant"),
        (lambda d: d["controller"].update(type="pid"), "controller.type"),
        (lambda d: d["controller"].update(k_i_late=0.1), "controller.k_i_switch_time"),
        (lambda d: d["controller"].update(f_int_d=[0.0, 1.0]), "controller.f_int_d"),
        (lambda d: d["controller"].update(nominal={"config": "magnum", "extra": 1}), "controller.nominal.extra"),
        (lambda d: d["simulation"].update(mode="fast"), "simulation.mode"),
        (lambda d: d["simulation"].update(integrator="euler"), "simulation.integrator"),
        (lambda d: d["simulation"].update(duration=float("nan")), "simulation.duration"),
        (lambda d: d["simulation"].update(record_every=0), "simulation.record_every"),
        (lambda d: d["simulation"].update(period=30.0), "simulation.period"),
        (lambda d: d["simulation"].update(tolerance=1e-3), "simulation.tolerance"),
        (lambda d: d["reference"].update(type="spline"), "reference.type"),
        (lambda d: d["reference"].update(pose=[1.0, 2.0]), "reference.pose"),
        (lambda d: d["reference"].update(speed=1.0), "reference.speed"),
        (lambda d: d.update(reference={"type": "ptp", "start": X0, "delta": [0, 0.3, 0], "v_max": 0.15,
                                       "a_max": 0.6}), "reference.type"),
        (lambda d: d["plant"].update(config="no-such-plant"), "plant.config"),
        (lambda d: d["plant"].update(changes={"object.mass": -1.0}), "plant.changes.object.mass"),
        (lambda d: d["plant"].update(colour="red"), "plant.colour"),
        (lambda d: d.update(expect={"x": float("inf")}), "expect.x"),
    ],
)
def test_bad_scenarios_name_the_field(change, field: str) -> None:
    assert _bad(change) == field


def test_bad_reference_tables() -> None:
    steps = {"type": "steps", "times": [0.0, 5.0], "poses": [X0]}
    assert _bad(lambda d: d.update(reference=steps)) == "reference.poses"
    steps = {"type": "steps", "times": [1.0], "poses": [X0]}
    assert _bad(lambda d: d.update(reference=steps)) == "reference.times[0]"
    data = Scenario.load("R6").to_dict()
    data["reference"]["periods"] = [2.5, 5.0]
    with pytest.raises(ConfigError) as info:
        Scenario(data)
    assert info.value.field == "reference.periods[0]"
    data = Scenario.load("R5").to_dict()
    data["reference"]["v_max"] = 0.0
    with pytest.raises(ConfigError) as info:
        Scenario(data)
    assert info.value.field == "reference.v_max"


def test_unknown_scenario_and_override() -> None:
    with pytest.raises(ConfigError, match="no scenario"):
        Scenario.load("R99")
    with pytest.raises(ConfigError) as info:
        cohydra.run("R1", not_a_field=1.0)
    assert info.value.field == "not_a_field"


def test_scenario_file_with_relative_plant_config(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    cohydra.load_config("magnum").with_changes({"object.mass": 70.0}).save(tmp_path / "myplant.toml")
    text = Scenario.load("demo").to_toml()
    assert text.count('config = "magnum"') == 1
    (tmp_path / "mine.toml").write_text(text.replace('config = "magnum"', 'config = "myplant.toml"'), encoding="utf-8")
    monkeypatch.chdir(tmp_path.parent)
    assert Scenario.load(tmp_path / "mine.toml").plant_config["object"]["mass"] == 70.0


# --------------------------------------------------------------------------- results without the new core


def _fake_result(n_t: int = 50) -> SimResult:
    cfg = cohydra.load_config("magnum")
    t = np.linspace(0.0, 1.0, n_t)
    names = [f"g_hat[{k}]" for k in range(3)] + [f"phi_hat[{k},{j}]" for k in range(6) for j in range(2)] + \
        [f"theta_hat[{k}]" for k in range(18)]
    phi, theta = true_phi(cfg), true_theta(cfg)
    xc = np.zeros((n_t, len(names)))
    xc[:, 1] = np.linspace(0.0, 784.8, n_t)
    xc[:, 3:15] = 0.5 * phi.ravel()
    xc[:, 15:] = 1.5 * theta
    X = np.tile([1.15, -0.55, 0.0], (n_t, 1))
    channels = {"t": t, "X": X, "X_d": X + [0.0, 1e-3, 0.0], "e": np.tile([0.0, -1e-3, 0.0], (n_t, 1)),
                "F_int": np.ones((n_t, 3)), "lift": np.tile([523.0, 261.5], (n_t, 1)), "u": np.zeros((n_t, 6)),
                "xc": xc, "xc_names": names, "wall_time": 0.5, "stopped": (0.9, "model singular")}
    info = {"scenario": Scenario.load("R5").to_dict(), "controller": {"type": "tracking"}}
    return SimResult(channels, cfg, info)


def test_controller_channels_are_grouped_by_name() -> None:
    res = _fake_result()
    assert res["g_hat"].shape == (50, 3) and res["phi_hat"].shape == (50, 6, 2) and res["theta_hat"].shape == (50, 18)
    m = res.metrics
    assert m["g_hat_over_weight"] == pytest.approx(1.0)
    assert m["phi_hat_ratio_range"] == pytest.approx([0.5, 0.5])
    assert m["theta_hat_ratio_range"] == pytest.approx([1.5, 1.5])
    assert m["lift_ratio"] == pytest.approx(2.0)
    assert m["stopped"] == {"t": 0.9, "reason": "model singular"}
    assert [s["label"] for s in m["segments"]] == ["motion"]
    assert m["segments"][0]["max_position_error_mm"] == pytest.approx(1.0)
    json.dumps(m, allow_nan=False)


def test_estimates_figure_and_save_load(tmp_path) -> None:
    res = _fake_result()
    figs = res.plot()
    assert "estimates" in figs and "position" in figs
    out = res.save(tmp_path / "run", figures=False)
    back = SimResult.load(out)
    assert back.xc_names == res.xc_names and np.array_equal(back["phi_hat"], res["phi_hat"])
    assert back.scenario.id == "R5" and back.info["stopped"]["reason"] == "model singular"


def test_segments() -> None:
    assert reference_segments({"type": "step", "pose": X0}, 20.0) == [(0.0, 20.0, "step 1")]
    segs = reference_segments(Scenario.load("R3").reference, 70.0)
    assert [s[2] for s in segs] == [f"step {k}" for k in range(1, 8)] and segs[-1][:2] == (60.0, 70.0)
    ptp = Scenario.load("R5").reference
    # the ptp motion time of the C³ profile, computed here independently: cruise + 35/16 v/a ramp
    fall = reference_segments(ptp, 6.0)
    assert [s[2] for s in fall] == ["motion", "hold"] and fall[0][1] == pytest.approx(2.0 + 35 * 0.15 / 16 / 0.6)
    sine = reference_segments(Scenario.load("R6").reference, 16.0)
    assert [s[2] for s in sine] == ["start transient", "0.2 Hz", "1 Hz"]  # no hold interval after a sine
    assert [s[:2] for s in sine[:3]] == [(0.0, 1.0), (1.0, 10.0), (10.0, 15.0)]


# --------------------------------------------------------------------------- runs


def test_demo_scenario_runs(tmp_path) -> None:
    res = cohydra.run("demo", duration=0.05, progress=False)
    assert res.scenario.id == "demo" and res.info["scenario"]["simulation"]["duration"] == 0.05
    assert res.metrics["segments"][0]["label"] == "step 1"
    out = res.save(tmp_path / "demo")
    assert (out / "scenario.toml").is_file() and (out / "position.png").is_file()
    assert Scenario.load(out / "scenario.toml").simulation["duration"] == 0.05


def _run_or_skip(sid: str, **kw) -> SimResult:
    """Run a scenario; skip if the installed core does not know its controller or the loop mode yet."""
    try:
        return cohydra.run(sid, progress=False, **kw)
    except ConfigError as err:
        if err.field in ("controller.type", "mode", "controller", "options"):
            pytest.skip(f"the installed cohydra._core cannot run {sid} yet: {err}")
        raise


def test_r1_short_run() -> None:
    res = _run_or_skip("R1", duration=1.0)
    assert res.t[-1] == pytest.approx(1.0)
    assert res["g_hat"].shape == (len(res), 3) and res["g_hat"][0] == pytest.approx([0.0, 0.0, 0.0])
    m = res.metrics
    assert np.isfinite(m["g_hat_over_weight"]) and len(m["steady_internal_force_N"]) == 3
    assert "estimates" in res.plot()


def test_r5_short_run() -> None:
    res = _run_or_skip("R5", duration=1.0)
    assert res["theta_hat"].shape[1] == 18 and res["X_hat"].shape == (len(res), 3)
    theta = true_theta(res.config)
    assert res["theta_hat"][0] == pytest.approx(np.r_[1.5 * theta[:16], 0.5 * theta[16:]])
    if "Xdot_d" in res:
        assert np.max(res["Xdot_d"][:, 1]) == pytest.approx(0.15, rel=1e-3)
    assert [s["label"] for s in res.metrics["segments"]] == ["motion"]


def test_sampled_override_runs() -> None:
    res = _run_or_skip("R1", duration=0.2, mode="sampled")
    assert res.info["options"].get("mode", "sampled") == "sampled"


# --------------------------------------------------------------------------- CLI


def test_cli_scenarios(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios"]) == 0
    text = capsys.readouterr().out
    assert all(f"\n{sid} " in "\n" + text for sid in THESIS)


def test_cli_run(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "d"
    assert main(["run", "demo", "--out", str(out), "--duration", "0.05", "--no-progress", "--no-figures"]) == 0
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "demo"
    assert main(["run", "R99", "--out", str(out), "--no-progress"]) == 1
    assert "R99" in capsys.readouterr().err


def test_to_dict_is_a_copy() -> None:
    sc = Scenario.load("R1")
    d = sc.to_dict()
    d["controller"]["k_p"] = [1.0]
    assert sc.controller["k_p"] == [50.0] and copy.deepcopy(sc) == sc
