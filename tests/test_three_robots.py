"""The three-robot variant `magnum3` (SPEC §3.7: n = 3 must work).

Robot 3 is a copy of robot 1 with base and grasp point raised by 0.1 m; the
80 kg box is shared three ways (α = 1/3 each).

Tolerances:
* static initial state: the pressures are computed to hold the pose exactly,
  so Ẍ is zero up to rounding of forces of ≈ 1e4 N on masses of ≈ 100 kg
  (measured |Ẍ| ≤ 1e-14); asserted 1e-9 (m/s², rad/s²). Ṗ is exactly 0 there
  (closed valves, pistons at rest, pressures inside [P_e, P_s]); asserted
  |Ṗ| ≤ 1e-6 Pa/s.
* lifting forces: sum of the vertical contact forces = m g (784.8 N) to
  1e-9 relative (measured ≈ 1e-15: the static state is built from
  F_c = W† G_o, so only rounding); each robot carries α m g = 261.6 N.
"""

from __future__ import annotations

import numpy as np
import pytest
from cohydra import Plant, load_config, simulate

CONFIG = load_config("magnum3")
N_ROBOTS = 3
N_CYL = 9


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant(CONFIG)


def test_layout(plant: Plant) -> None:
    assert plant.n_robots == N_ROBOTS and plant.n_cylinders == N_CYL
    assert plant.n_states == 6 + 3 * N_CYL
    assert plant.state_names[6 + N_CYL - 1] == f"p_in[{N_CYL - 1}]"
    alphas = [r["alpha"] for r in CONFIG["robots"]]
    assert sum(alphas) == pytest.approx(1.0, abs=1e-15)


def test_initial_state_is_at_rest(plant: Plant) -> None:
    s = plant.initial_state()
    ds = plant.derivative(s, np.zeros(N_CYL))
    parts = plant.unpack(ds)
    np.testing.assert_array_equal(parts["X"], np.zeros(3))  # Ẋ = 0 at rest
    assert np.max(np.abs(parts["Xdot"])) < 1e-9, parts["Xdot"]
    assert np.max(np.abs(parts["p_in"])) <= 1e-6, parts["p_in"]
    assert np.max(np.abs(parts["p_out"])) <= 1e-6, parts["p_out"]
    # settled on the ground, which carries the weight
    out = plant.outputs(s)
    weight = CONFIG["object.mass"] * CONFIG["gravity"]
    assert out["F_ground"] == pytest.approx(weight, rel=1e-9)
    np.testing.assert_allclose(out["lift"], 0.0, atol=1e-6)


def test_output_shapes(plant: Plant) -> None:
    out = plant.outputs(plant.initial_state(), np.zeros(N_CYL))
    shapes = {
        "q": (N_ROBOTS, 3), "qdot": (N_ROBOTS, 3), "qddot": (N_ROBOTS, 3),
        "F_c": (N_ROBOTS, 3), "lift": (N_ROBOTS,),
        "x_piston": (N_CYL,), "F": (N_CYL,), "F_fr": (N_CYL,), "p_in": (N_CYL,), "p_out": (N_CYL,),
        "F_int": (3,), "F_ext": (3,), "Xddot": (3,),
    }
    for key, shape in shapes.items():
        assert np.shape(out[key]) == shape, (key, np.shape(out[key]))
        assert np.all(np.isfinite(out[key])), key
    # u may be given per robot
    out2 = plant.outputs(plant.initial_state(), np.zeros((N_ROBOTS, 3)))
    np.testing.assert_array_equal(out2["F_c"], out["F_c"])


def test_lifting_forces_carry_the_weight_above_ground(plant: Plant) -> None:
    pose = (1.15, -0.45, 0.0)  # 0.1 m above the ground level y_g = -0.55 m
    s = plant.static_state(pose)
    np.testing.assert_allclose(plant.unpack(s)["X"], pose, atol=0)
    out = plant.outputs(s)
    weight = CONFIG["object.mass"] * CONFIG["gravity"]
    assert out["F_ground"] == 0.0
    assert float(np.sum(out["lift"])) == pytest.approx(weight, rel=1e-9)
    alphas = np.array([r["alpha"] for r in CONFIG["robots"]])
    np.testing.assert_allclose(out["lift"], alphas * weight, rtol=1e-9)
    # the contact wrenches balance the whole weight: F_ext = W F_c = (0, m g, 0)
    np.testing.assert_allclose(out["F_ext"], [0.0, weight, 0.0], rtol=0, atol=1e-9 * weight)
    # and the state is static: no acceleration, no pressure change
    ds = plant.derivative(s, np.zeros(N_CYL))
    assert np.max(np.abs(ds[3:6])) < 1e-9
    assert np.max(np.abs(ds[6 : 6 + 2 * N_CYL])) <= 1e-6


def test_short_simulation_lifts_the_object() -> None:
    res = simulate("magnum3", duration=0.5, progress=False)
    assert len(res) == 501
    for name in res.channels:
        assert np.all(np.isfinite(res[name])), f"non-finite values in {name}"
    assert res["F_c"].shape == (501, N_ROBOTS, 3)
    assert res["lift"].shape == (501, N_ROBOTS)
    assert res["u"].shape == (501, N_CYL)
    y = res["X"][:, 1]
    # measured: y rises by 21 mm in 0.5 s (the lift target is +0.2 m); require 5 mm
    assert y[-1] - y[0] > 5e-3, f"object rose by {y[-1] - y[0]:.4f} m only"
    assert np.max(y) <= -0.55 + 0.2 + 1e-3  # no overshoot past the target in 0.5 s
    # the ground no longer carries the object at the end
    assert res["F_ground"][-1] == 0.0
