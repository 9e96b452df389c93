"""Monte-Carlo studies: seeded tables, worker independence, replay, failures, errors, interruption, CLI
(checkpoints: test_montecarlo_checkpoint.py; Dask: test_montecarlo_dask_faults.py)."""

from __future__ import annotations

import json
import signal

import cohydra
import numpy as np
import pandas as pd
import pytest
from cohydra.cli import main
from cohydra.montecarlo import Study, choice, normal, parse_dist, scale, uniform

# short runs of the Ch. 4 tracking scenarios (R5: ptp, R6: sine) keep the suite fast
VARY = {
    "plant.object.mass": "uniform(40, 120)",
    "plant.robots[*].actuators[*].bulk_modulus": "±30%",
    "plant.friction.k_damp": scale(uniform(0.5, 1.5)),
}
WALL = ["wall_time", "real_time_factor"]


def _study(samples=6, seed=11, workers=0, scenario="R5", duration=0.6, **kw):
    return cohydra.montecarlo(scenario, samples=samples, vary=kw.pop("vary", VARY), seed=seed, workers=workers,
                              duration=duration, progress=kw.pop("progress", False), **kw)


def _frame(study):
    return study.table.drop(columns=WALL)


@pytest.fixture(scope="module")
def r5():
    return _study(samples=6, workers=2)


# --------------------------------------------------------------------------- determinism


def test_same_seed_gives_identical_table(r5):
    again = _study(samples=6, workers=2)
    pd.testing.assert_frame_equal(_frame(r5), _frame(again))
    other = _study(samples=6, seed=12, workers=2)
    assert not np.allclose(other.table["plant.object.mass"], r5.table["plant.object.mass"])
    assert (r5.table["status"] == "ok").all()
    assert r5.table["plant.object.mass"].between(40, 120).all()
    assert r5.table["scale:plant.robots[*].actuators[*].bulk_modulus"].between(0.7, 1.3).all()


def test_worker_count_does_not_change_the_table(r5):
    single = _study(samples=6, workers=1)
    pd.testing.assert_frame_equal(_frame(r5), _frame(single))


def test_sample_params_depend_only_on_seed_and_index(r5):
    more = _study(samples=8, workers=2)
    pd.testing.assert_frame_equal(_frame(r5), _frame(more).iloc[:6])


# --------------------------------------------------------------------------- Rust metrics == Python metrics


def _python_flat(m: dict) -> dict:
    """The Python metrics of a full run, flattened like the table columns."""
    out = {"duration": m["duration"], "samples": m["samples"]}
    for group in ("max_abs_error", "rms_error", "final_abs_error", "error", "steady_state", "steady_internal_force"):
        for k, v in m[group].items():
            out[f"{group}.{k}"] = v
    for seg in m["segments"]:
        for k in ("max_position_error_mm", "rms_position_error_mm", "max_angle_error_mrad", "rms_angle_error_mrad",
                  "steady_position_error_mm"):
            out[f"segments.{seg['label']}.{k}"] = seg[k]
    for j, c in enumerate(("fx", "fy", "tau")):
        out[f"max_abs_internal_force.{c}"] = m["max_abs_internal_force_N"][j]
        assert m["steady_internal_force_N"][j] == m["steady_internal_force"][c]
    for i, v in enumerate(m["final_lift"]):
        out[f"final_lift.{i}"] = v
    for i, v in enumerate(m["steady_lift_N"]):
        out[f"steady_lift.{i}"] = v
    for k in ("lift_ratio", "peak_abs_u", "saturation_time", "p_min", "p_max", "steps_accepted", "steps_rejected"):
        out[k] = m[k]
    return out


def _assert_row_matches_run(row: pd.Series, res) -> None:
    py = _python_flat(res.metrics)
    assert len(py) > 30
    for key, want in py.items():
        got = row[key]
        if want is None:  # non-finite in the JSON-safe Python metrics
            assert not np.isfinite(got), key
        else:
            assert got == pytest.approx(want, rel=1e-9, abs=1e-12), key
    assert row["saturation_fraction"] == pytest.approx(py["saturation_time"] / py["duration"], rel=1e-12)


@pytest.mark.parametrize("scenario,duration,index", [("R5", 0.6, 3), ("R6", 1.3, 1), ("R1", 0.3, 0)])
def test_rust_batch_metrics_equal_python_metrics_of_the_replay(scenario, duration, index):
    study = _study(samples=4, scenario=scenario, duration=duration,
                   vary={"plant.object.mass": "uniform(60, 110)", "plant.friction.k_damp": "±50%"})
    row = study.table.set_index("index").loc[index]
    res = cohydra.replay(study, index)
    assert res.config["object"]["mass"] == pytest.approx(row["plant.object.mass"])
    # the controller's model stays nominal (80 kg) while the plant varies
    assert study.scenario_for(index).nominal_config["object"]["mass"] == 80.0
    _assert_row_matches_run(row, res)


def test_saturating_runs_match_too():
    # a heavy payload on the ptp reference saturates the valves (SPEC §6: ≈ 95 % of the opening)
    study = _study(samples=2, duration=2.0, vary={"plant.object.mass": "uniform(125, 140)"})
    row = study.table.iloc[1]
    assert row["saturation_time"] > 0
    _assert_row_matches_run(row, cohydra.replay(study, 1))


def test_nominal_controller_model_is_used():
    """A varied plant with the nominal model differs from a plant whose controller knows it."""
    sc = cohydra.load_scenario("R5").with_changes({"simulation.duration": 0.6})
    study = cohydra.montecarlo(sc, cases={"plant.object.mass": [120.0]}, seed=1, progress=False)
    informed = cohydra.run(sc.with_changes({"plant.changes.object.mass": 120.0}), progress=False)
    row = study.table.iloc[0]
    assert row["error.max_position_error_mm"] != pytest.approx(informed.metrics["error"]["max_position_error_mm"],
                                                               rel=1e-6)
    nominal = cohydra.run(sc.with_changes({"plant.changes.object.mass": 120.0,
                                           "controller.nominal": {"config": "magnum",
                                                                  "changes": sc.to_dict()["plant"]["changes"]}}),
                          progress=False)
    assert row["error.max_position_error_mm"] == pytest.approx(nominal.metrics["error"]["max_position_error_mm"],
                                                               rel=1e-9)


# --------------------------------------------------------------------------- failures


def test_failing_samples_are_rows_with_reasons():
    # sampled RK4 loop: K_d = 1e6 drives the estimated inertia singular; a negative draw of the mass is invalid
    study = cohydra.montecarlo(
        "R5", samples=6, seed=5, progress=False, duration=0.5, mode="sampled", integrator="rk4",
        cases={"controller.k_d": [700.0, 1e6, 700.0, 700.0, 1e6, 700.0],
               "plant.object.mass": [80.0, 80.0, -5.0, 90.0, 70.0, 60.0]},
    )
    t = study.table.set_index("index")
    assert list(t["status"]) == ["ok", "stopped", "failed", "ok", "stopped", "ok"]
    assert "not positive definite" in t.loc[1, "reason"]
    assert 0 < t.loc[1, "stopped_at"] < 0.5
    assert "object.mass" in t.loc[2, "reason"]
    assert np.isnan(t.loc[2, "error.max_position_error_mm"])
    assert np.isfinite(t.loc[1, "error.max_position_error_mm"])  # what was recorded before the stop
    assert np.isnan(t.loc[1, "steady_state.position_error_mm"])
    assert t.loc[0, "reason"] is None
    diverged = _study(samples=2, max_position_error=1e-5)
    assert (diverged.table["status"] == "diverged").all()
    assert diverged.table["reason"].str.contains("exceeds the limit").all()


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("vary,field", [
    ({"plant.object.masss": "uniform(1, 2)"}, "plant.object.masss"),
    ({"payload.mass": "uniform(1, 2)"}, "payload.mass"),
    ({"plant.object.mass": "unifrm(1, 2)"}, "plant.object.mass"),
    ({"plant.object.mass": "uniform(-10, 50)"}, "plant.object.mass"),
    ({"plant.object.mass": "uniform(50, 40)"}, "plant.object.mass"),
    ({"plant.object.mass": "loguniform(0, 10)"}, "plant.object.mass"),
    ({"controller.k_d": "normal(700, -1)"}, "controller.k_d"),
    ({"controller.k_d": "choice(700, -700)"}, "controller.k_d"),
    ({"plant.robots[*].actuators[*].bulk_modulus": "scale(-0.5, 1.5)"}, "plant.robots[*].actuators[*].bulk_modulus"),
    ({"plant.friction.model": "±30%"}, "plant.friction.model"),
    ({"plant.robots[7].alpha": "uniform(0.4, 0.6)"}, "plant.robots[7].alpha"),
    ({"controller.k_x": "uniform(1, 2)"}, "controller.k_x"),
])
def test_bad_vary_raises_config_error_naming_the_field(vary, field):
    with pytest.raises(cohydra.ConfigError) as info:
        cohydra.montecarlo("R5", samples=2, vary=vary, seed=1, progress=False, duration=0.1)
    assert info.value.field == field
    assert field in str(info.value)


def test_bad_study_arguments():
    for kw, field in [({"samples": 0}, "samples"), ({"samples": 2, "workers": -1}, "workers"),
                      ({"samples": 2, "seed": -3}, "seed"), ({"samples": 2, "backend": "spark"}, "backend")]:
        with pytest.raises(cohydra.ConfigError) as info:
            cohydra.montecarlo("R5", vary={"plant.object.mass": "uniform(60, 90)"}, progress=False, **kw)
        assert info.value.field == field


def test_distribution_forms():
    assert parse_dist("uniform(40, 120)") == uniform(40, 120)
    assert parse_dist(("normal", 80, 10)) == normal(80, 10)
    assert parse_dist({"dist": "choice", "values": [1, 2]}) == choice(1, 2)
    assert parse_dist("±30%") == scale(uniform(0.7, 1.3)) == parse_dist("scale:uniform(0.7, 1.3)")
    assert parse_dist({"dist": "uniform", "low": 0.5, "high": 1.5, "scale": True}) == scale(0.5, 1.5)
    assert parse_dist("choice(lugre, viscous)") == choice("lugre", "viscous")
    study = cohydra.montecarlo("R5", samples=1, seed=4, duration=0.05, progress=False,
                               vary={"plant.friction.{k_damp,sigma2}": "scale(0.5, 1.5)"})
    factor = study.table.loc[0, "scale:plant.friction.{k_damp,sigma2}"]
    cfg = study.scenario_for(0).plant_config
    assert cfg["friction"]["k_damp"] == pytest.approx(200.0 * factor)
    assert cfg["friction"]["sigma2"] == pytest.approx(200.0 * factor) and factor != 1.0
    rng = np.random.default_rng(0)
    v = [parse_dist("loguniform(1, 100)").draw(rng) for _ in range(200)]
    assert 1 <= min(v) and max(v) <= 100 and np.median(np.log10(v)) == pytest.approx(1.0, abs=0.25)


# --------------------------------------------------------------------------- traces, files, interruption


def test_traces_on_request_and_for_the_worst(r5, tmp_path):
    study = _study(samples=4, traces=True)
    assert sorted(study.traces) == [0, 1, 2, 3]
    res = cohydra.replay(study, 2)
    np.testing.assert_array_equal(study.traces[2]["e"], res["e"])
    np.testing.assert_array_equal(study.traces[2]["F_int"], res["F_int"])
    worst = _study(samples=6, workers=2, keep_worst=2, worst_by="error.rms_position_error_mm")
    expect = set(r5.table.sort_values("error.rms_position_error_mm").tail(2)["index"])
    assert set(worst.traces) == expect
    out = worst.save(tmp_path / "mc")
    back = pd.read_parquet(out / "table.parquet")
    pd.testing.assert_frame_equal(back, worst.table)
    loaded = Study.load(out)
    assert loaded.seed == worst.seed and loaded.vary == worst.vary
    r = loaded.replay(1)
    assert r.metrics["error"]["max_position_error_mm"] == pytest.approx(
        worst.table.loc[1, "error.max_position_error_mm"], rel=1e-9)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == {"ok": 6} and "error.max_position_error_mm" in summary["metrics"]
    assert (out / "summary.png").is_file() and (out / "traces" / str(min(expect)) / "channels.npz").is_file()


def _interrupted(**kw):
    """A study of 60 samples (like the ``r5`` fixture's, so the rows can be compared) that is stopped early."""
    with pytest.warns(UserWarning, match=r"montecarlo interrupted: \d+ of 60 samples finished") as rec:
        study = _study(samples=60, workers=2, **kw)
    assert study.interrupted
    assert f"{len(study.table)} of 60" in str(rec[0].message)
    return study


def _assert_rows_of(study, r5):
    """The rows kept are complete: those also in the 6-sample study are equal to its rows."""
    assert (study.table["status"] == "ok").all()
    t, ref = _frame(study).set_index("index"), _frame(r5).set_index("index")
    common = sorted(set(t.index) & set(ref.index))
    assert common
    pd.testing.assert_frame_equal(t.loc[common], ref.loc[common])


def test_cancel_token_after_n_samples_keeps_the_finished_rows(r5):
    token = cohydra.CancelToken(after_samples=8)
    study = _interrupted(cancel=token)
    # the trigger fires when the 8th sample finishes; the one running on the other thread is interrupted
    assert 8 <= len(study.table) < 8 + 2 and token.cancelled
    _assert_rows_of(study, r5)


def test_refused_samples_count_toward_the_trigger_once():
    # samples 0-3 are refused while Python prepares them (k_d < 0), 4.. run; on one thread the trigger
    # after 6 finished samples leaves exactly 6 rows: the 4 refused and 2 run. (When the refused rows
    # were counted apart from the batch's own count, the batch could run on to its 6th *run* sample:
    # up to 10 rows.)
    token = cohydra.CancelToken(after_samples=6)
    with pytest.warns(UserWarning, match="montecarlo interrupted"):
        study = cohydra.montecarlo("R5", samples=24, cases={"controller.k_d": [-700.0] * 4 + [700.0] * 20},
                                   duration=0.05, workers=1, progress=False, seed=3, cancel=token)
    t = study.table.sort_values("index")
    assert study.interrupted and list(t["index"]) == list(range(6))
    assert list(t["status"]) == ["failed"] * 4 + ["ok"] * 2


@pytest.mark.usefixtures("sigint_raises")
def test_ctrl_c_keeps_finished_rows(r5):
    # Ctrl-C at the moment 5 samples have finished: the progress callable sends this process SIGINT there
    # (Python's handler raises KeyboardInterrupt in the main thread, as for a Ctrl-C in a terminal)
    calls = []

    def progress(done, total):
        calls.append((done, total))
        if done >= 5 and not any(c == "raised" for c in calls):
            calls.append("raised")
            signal.raise_signal(signal.SIGINT)

    study = _interrupted(progress=progress)
    n = len(study.table)
    assert 5 <= n < 60 and "raised" in calls
    counts = [c[0] for c in calls if c != "raised"]
    assert counts == sorted(counts) and {c[1] for c in calls if c != "raised"} == {60}
    _assert_rows_of(study, r5)


def test_progress_callable_sees_every_sample(r5):
    calls = []
    study = _study(samples=6, workers=2, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (6, 6) and [c[0] for c in calls] == sorted({c[0] for c in calls})
    assert not study.interrupted
    pd.testing.assert_frame_equal(_frame(study), _frame(r5))
    with pytest.raises(cohydra.ConfigError) as info:
        _study(samples=2, progress="yes")
    assert info.value.field == "progress"
    with pytest.raises(cohydra.ConfigError) as info:
        _study(samples=2, cancel=object())
    assert info.value.field == "cancel"


# --------------------------------------------------------------------------- CLI


def test_cli_montecarlo_writes_table_figure_and_summary(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["montecarlo", "R5", "--samples", "4", "--seed", "11", "--workers", "2", "--duration", "0.6",
                 "--vary", "plant.object.mass=uniform(40,120)",
                 "--vary", "plant.robots[*].actuators[*].bulk_modulus=±30%",
                 "--vary", "plant.friction.k_damp=scale:uniform(0.5,1.5)",
                 "--out", str(out), "--no-progress"])
    assert code == 0
    table = pd.read_parquet(out / "table.parquet")
    pd.testing.assert_frame_equal(table.drop(columns=WALL), _study(samples=4).table.drop(columns=WALL))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["samples"] == 4 and summary["status"] == {"ok": 4}
    assert (out / "summary.png").is_file()
    assert "4 samples" in capsys.readouterr().out


def test_cli_montecarlo_bad_vary_is_a_clean_error(tmp_path, capsys):
    assert main(["montecarlo", "R5", "--samples", "2", "--vary", "plant.object.mass=uniform(-1,5)",
                 "--out", str(tmp_path), "--no-progress"]) == 1
    assert "plant.object.mass" in capsys.readouterr().err
    assert main(["montecarlo", "R5", "--samples", "2", "--vary", "plant.object.mass",
                 "--out", str(tmp_path), "--no-progress"]) == 1
    assert "FIELD=DIST" in capsys.readouterr().err


def test_cohydra_montecarlo_is_the_function_though_a_package_has_its_name():
    # the package cohydra.montecarlo and the function cohydra.montecarlo share a name: after `import cohydra`,
    # and after importing any of the package's modules (first or later), cohydra.montecarlo is the function
    import subprocess
    import sys

    code = ("import cohydra.montecarlo.study, cohydra.montecarlo.backends\n"
            "import cohydra\n"
            "assert callable(cohydra.montecarlo) and cohydra.montecarlo.__name__ == 'montecarlo', cohydra.montecarlo\n"
            "import cohydra.montecarlo.distributions, cohydra.montecarlo.run\n"
            "assert callable(cohydra.montecarlo), cohydra.montecarlo\n"
            "from cohydra.montecarlo import montecarlo, Study\n"
            "assert montecarlo is cohydra.montecarlo and Study is cohydra.Study\n")
    subprocess.run([sys.executable, "-c", code], check=True)
    import cohydra.montecarlo.spec  # noqa: F401  (in this process too)

    assert callable(cohydra.montecarlo) and cohydra.montecarlo is sys.modules["cohydra.montecarlo"].montecarlo


def test_batch_wait_returns_once_at_least_the_asked_samples_wait():
    """``BatchRun.wait(timeout, at_least=k)``, with a timeout far longer than the runs: it returns with k
    samples waiting, not at the first one (what the embedded backend's bursts rely on), and, asked for
    more than will ever come, when the batch ends."""
    from cohydra import _native
    from cohydra.montecarlo.spec import build_spec

    sc = cohydra.Scenario.load("R5").with_changes({"simulation.duration": 0.05})
    spec = build_spec(sc, {"plant.object.mass": "±10%"}, None, 3, 4, None)
    run = _native.ext.BatchRun(1, False)
    for i in range(4):
        run.submit(i, *spec.sample_job(i, spec.params(i)))
    assert run.wait(600.0, 3)
    first = run.take()
    assert len(first) >= 3  # one thread: the samples finish one after the other
    run.close()
    run.wait(600.0, 5)  # at most one more will come: returns when the batch ends
    rest = run.take() + run.join()
    assert run.finished() and sorted(i for i, _ in first + rest) == [0, 1, 2, 3]
