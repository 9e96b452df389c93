"""The Python API of the plant: state layout, packing, checks and basic calls."""

from __future__ import annotations

import numpy as np
import pytest
from cohydra import CohydraError, Plant, StateError, load_config


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant(load_config("magnum"))


def test_layout(plant: Plant) -> None:
    names = plant.state_names
    assert plant.n_states == len(names) == 6 + 3 * plant.n_cylinders == 24
    assert len(set(names)) == len(names)
    assert names[7] == "p_in[1]"
    assert plant.n_robots == 2 and plant.n_cylinders == 6
    assert plant.config.name == "magnum"


def test_pack_unpack_round_trip(plant: Plant) -> None:
    rng = np.random.default_rng(1)
    nc = plant.n_cylinders
    parts = {
        "X": rng.normal(size=3),
        "Xdot": rng.normal(size=3),
        "p_in": rng.uniform(0, 6e6, size=nc),
        "p_out": rng.uniform(0, 6e6, size=nc),
        "z": rng.normal(size=nc) * 1e-3,
    }
    s = plant.pack(**parts)
    assert s.shape == (plant.n_states,) and s.dtype == np.float64
    back = plant.unpack(s)
    assert set(back) >= set(parts)
    for key, val in parts.items():
        np.testing.assert_array_equal(back[key], val)
    np.testing.assert_array_equal(plant.pack(**back), s)


def test_pack_accepts_per_robot_rows_and_default_z(plant: Plant) -> None:
    p = np.arange(6.0).reshape(2, 3)
    s = plant.pack(X=[1.0, 2.0, 0.1], Xdot=np.zeros(3), p_in=p, p_out=p + 10)
    out = plant.unpack(s)
    np.testing.assert_array_equal(out["p_in"], np.arange(6.0))
    np.testing.assert_array_equal(out["p_out"], np.arange(6.0) + 10)
    np.testing.assert_array_equal(out["z"], np.zeros(6))


def test_pack_rejects_bad_parts(plant: Plant) -> None:
    with pytest.raises(StateError, match="X"):
        plant.pack(X=[1.0, 2.0], Xdot=np.zeros(3), p_in=np.zeros(6), p_out=np.zeros(6))
    with pytest.raises(StateError, match=r"p_out"):
        plant.pack(X=np.zeros(3), Xdot=np.zeros(3), p_in=np.zeros(6), p_out=[0, 0, np.nan, 0, 0, 0])


def test_nan_state_names_the_entry(plant: Plant) -> None:
    s = plant.initial_state()
    s[7] = np.nan
    with pytest.raises(StateError) as info:
        plant.derivative(s, np.zeros(plant.n_cylinders))
    assert "7" in str(info.value) and "p_in[1]" in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, CohydraError)


def test_wrong_shape_u(plant: Plant) -> None:
    s = plant.initial_state()
    with pytest.raises(StateError, match="u"):
        plant.derivative(s, np.zeros(plant.n_cylinders + 1))
    with pytest.raises(StateError, match="u"):
        plant.outputs(s, np.zeros((3, 3)))
    with pytest.raises(StateError):
        plant.derivative(s[:-1], np.zeros(plant.n_cylinders))
    with pytest.raises(StateError):
        plant.derivative(s, np.zeros(plant.n_cylinders), t=float("nan"))


def test_initial_state_is_settled_and_at_rest(plant: Plant) -> None:
    s = plant.initial_state()
    parts = plant.unpack(s)
    cfg = plant.config
    y_settled = cfg["ground.y_g"] - cfg["object.mass"] * cfg["gravity"] / cfg["ground.k_g"]
    np.testing.assert_allclose(parts["X"], [1.15, y_settled, 0.0], atol=1e-12)
    np.testing.assert_array_equal(parts["Xdot"], np.zeros(3))
    p_s = cfg["hydraulics.supply_pressure"]
    assert np.all((parts["p_in"] >= 0.0) & (parts["p_in"] <= p_s))
    np.testing.assert_allclose(parts["p_out"], p_s / 2)
    ds = plant.derivative(s, np.zeros(plant.n_cylinders))
    assert ds.shape == s.shape and np.all(np.isfinite(ds))
    # static equilibrium with closed valves: nothing moves
    np.testing.assert_allclose(ds[:6], 0.0, atol=1e-6)


def test_outputs(plant: Plant) -> None:
    out = plant.outputs(plant.initial_state())
    for key in ("q", "qdot", "x_piston", "F", "F_fr", "F_c", "F_int", "F_ext"):
        assert key in out, key
    assert np.shape(out["q"]) == (2, 3)
    assert np.shape(out["F_c"]) == (2, 3)
    assert np.shape(out["F_int"]) == (3,)
    assert np.shape(out["x_piston"]) == (plant.n_cylinders,)


def test_piston_positions_inside_strokes(plant: Plant) -> None:
    x = plant.piston_positions([1.15, -0.35, 0.0])
    strokes = [a["stroke"] for r in plant.config["robots"] for a in r["actuators"]]
    assert x.shape == (plant.n_cylinders,)
    assert np.all(x >= 0.0) and np.all(x <= np.array(strokes))


def test_static_state_off_ground(plant: Plant) -> None:
    s = plant.static_state([1.15, -0.45, 0.0], on_ground=False)
    np.testing.assert_allclose(plant.unpack(s)["X"], [1.15, -0.45, 0.0])
    with pytest.raises(StateError):
        plant.static_state([1.15, np.inf, 0.0])


def test_arm_dynamics(plant: Plant) -> None:
    dyn = plant.arm_dynamics(0, [-1.0, 2.1, -1.8], [0.1, -0.2, 0.3])
    H = np.asarray(dyn["H"])
    assert H.shape == (3, 3)
    np.testing.assert_allclose(H, H.T, rtol=1e-12, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(H) > 0)
    with pytest.raises(StateError):
        plant.arm_dynamics(5, [0, 0, 0], [0, 0, 0])


def test_energy_is_finite(plant: Plant) -> None:
    e = plant.energy(plant.initial_state())
    values = e.values() if isinstance(e, dict) else [e]
    assert all(np.isfinite(v) for v in values)


def test_grasp_matrices_satisfy_the_grasp_identities() -> None:
    """W W† = I (Σα = 1) and W V = 0 (Σb = 0), and W_i maps a wrench at the grasp to the object centre."""
    plant = Plant("magnum")
    pose = [1.12, -0.38, 0.15]
    w_blocks, w_dag, v = plant.grasp_matrices(pose)
    n = plant.n_robots
    assert w_blocks.shape == (n, 3, 3) and w_dag.shape == (3 * n, 3) and v.shape == (3 * n, 3)
    w = np.hstack(list(w_blocks))
    np.testing.assert_allclose(w @ w_dag, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(w @ v, np.zeros((3, 3)), atol=1e-12)
    # a force f at the grasp offset r = R(ψ) p_grasp gives the moment r × f = r_x f_y − r_y f_x at the centre
    c, s = np.cos(pose[2]), np.sin(pose[2])
    for i, robot in enumerate(plant.config["robots"]):
        rx, ry = np.array([[c, -s], [s, c]]) @ np.asarray(robot["grasp_point"])
        f = np.array([3.0, -2.0, 0.0])
        np.testing.assert_allclose(w_blocks[i] @ f, [3.0, -2.0, rx * -2.0 - ry * 3.0], atol=1e-12)
