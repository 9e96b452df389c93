"""Closed-loop simulation from Python: channels, metrics, files and argument checks."""

from __future__ import annotations

import json
import math

import cohydra
import numpy as np
import pytest
from cohydra import ConfigError, Plant, SimResult, simulate
from cohydra.simulate import DEMO_GAIN, LIFT_HEIGHT, lift_target


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant("magnum")


@pytest.fixture(scope="module")
def short_run(plant: Plant) -> SimResult:
    return simulate(plant, duration=0.05, progress=False)


def test_lift_target(plant: Plant) -> None:
    target = lift_target(plant.config)
    pose = plant.config["initial.pose"]
    np.testing.assert_allclose(target, [pose[0], pose[1] + LIFT_HEIGHT, math.radians(pose[2])])


def test_channels_have_documented_shapes(short_run: SimResult, plant: Plant) -> None:
    res = short_run
    nt, nc, n = len(res.t), plant.n_cylinders, plant.n_robots
    assert nt >= 2 and np.all(np.diff(res.t) > 0)
    assert res.t[-1] == pytest.approx(0.05)
    expected = {
        "state": (nt, plant.n_states), "u": (nt, nc), "X": (nt, 3), "Xdot": (nt, 3), "X_d": (nt, 3),
        "e": (nt, 3), "p_in": (nt, nc), "p_out": (nt, nc), "z": (nt, nc), "x_piston": (nt, nc),
        "F": (nt, nc), "F_fr": (nt, nc), "F_c": (nt, n, 3), "F_int": (nt, 3), "F_ext": (nt, 3),
        "lift": (nt, n), "F_ground": (nt,),
    }
    for name, shape in expected.items():
        assert name in res.channels, name
        assert res[name].shape == shape, name
    np.testing.assert_allclose(res["e"], res["X"] - res["X_d"], atol=1e-12)  # e = X − X^d (7.1)
    np.testing.assert_allclose(res["X_d"][0], lift_target(plant.config))
    assert res.wall_time is not None and res.wall_time >= 0.0
    with pytest.raises(KeyError, match="no channel"):
        res["nope"]


def test_metrics_are_json_safe(short_run: SimResult, plant: Plant) -> None:
    m = short_run.metrics
    text = json.dumps(m, allow_nan=False)
    assert json.loads(text) == m
    for key in ("max_abs_error", "rms_error", "final_abs_error", "steady_internal_force", "final_lift",
                "peak_abs_u", "saturation_time", "p_min", "p_max", "wall_time", "real_time_factor"):
        assert key in m, key
    assert len(m["final_lift"]) == plant.n_robots
    assert 0.0 <= m["peak_abs_u"] <= plant.config["hydraulics.u_max"] + 1e-9
    assert 0.0 <= m["saturation_time"] <= m["duration"] + 1e-12
    assert m["max_abs_error"]["y"] >= m["rms_error"]["y"] >= 0.0
    assert "cohydra run" in short_run.summary()


def test_save_and_load(short_run: SimResult, tmp_path) -> None:
    out = short_run.save(tmp_path / "run")
    for name in ("channels.npz", "metrics.json", "run.json", "config.toml", "position.png",
                 "valve_inputs.png", "internal_force.png", "lifting_forces.png", "pressures.png"):
        assert (out / name).is_file(), name
    back = SimResult.load(out)
    np.testing.assert_array_equal(back["X"], short_run["X"])
    assert back.metrics == short_run.metrics
    assert back.config == short_run.config


def test_plot_returns_figures(short_run: SimResult) -> None:
    figs = short_run.plot()
    assert set(figs) == {"position", "valve_inputs", "internal_force", "lifting_forces", "pressures",
                         "cylinder_pressures"}
    for fig in figs.values():
        assert fig.axes and all(ax.get_xlabel() or ax.get_ylabel() for ax in fig.axes)


def test_dopri5_and_record_every(plant: Plant) -> None:
    res = simulate(plant, duration=0.02, integrator="dopri5", record_every=5, progress=False)
    assert len(res.t) == pytest.approx(0.02 / 1e-3 / 5 + 1, abs=1)
    assert np.all(np.isfinite(res["state"]))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"gain": -1.0}, "gain"),
        ({"gain": math.nan}, "gain"),
        ({"duration": 0.0}, "duration"),
        ({"period": -1e-3}, "period"),
        ({"integrator": "euler"}, "integrator"),
        ({"controller": "nope"}, "controller"),
        ({"dt": 1.0}, "dt"),
        ({"record_every": 0}, "record_every"),
        ({"target": [1.0, 2.0]}, "target"),
        ({"target": [1.0, math.inf, 0.0]}, "target[1]"),
    ],
)
def test_bad_arguments(plant: Plant, kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        simulate(plant, progress=False, **kwargs)
    assert info.value.field == field


def test_bad_initial_state(plant: Plant) -> None:
    x0 = plant.initial_state()
    x0[3] = math.nan
    with pytest.raises(cohydra.StateError, match="x0"):
        simulate(plant, x0=x0, duration=0.01, progress=False)


def test_demo_gain_is_the_default() -> None:
    import inspect

    assert inspect.signature(simulate).parameters["gain"].default == DEMO_GAIN
