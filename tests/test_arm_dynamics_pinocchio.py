"""Arm dynamics H, C, G of one planar 3R arm against Pinocchio (SPEC §3, thesis Appendix D).

`Plant.arm_dynamics(robot, q, qdot)` must give the joint-space dynamics
H(q) q̈ + C(q, q̇) q̇ + G(q) = T of one arm. Pinocchio builds the same arm
independently from the link data of the configuration: three revolute-z joints,
the first rotated by the base angle θ_b, each next one placed at the previous
link's tip, link inertias about the centre of mass at a_j along the link, and
gravity along −y of the world.

Both sides use the Christoffel form of the Coriolis matrix (Pinocchio's
`computeCoriolisMatrix` satisfies Ḣ − 2C skew, like Appendix D), so C is
compared as a matrix, not only through the product C q̇.

Tolerances: the two computations are different closed-form evaluations of the
same double-precision formulas; their difference is rounding only. We compare
with an absolute tolerance of 1e-10 times the size of the quantity being
compared (entries of H are ≈ 1–30 kg m², of G ≈ 10–400 N m); observed
differences are ≤ 1e-13 absolute, i.e. ≈ 1e-15 relative, so 1e-10 leaves a
margin of ~1e4 for other summation orders but still catches any modelling
error (a wrong inertia or lever shifts entries by ≥ 1e-3 relative).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from cohydra import Plant, load_config
from hypothesis import given, settings
from hypothesis import strategies as st

# relative tolerance (see the module docstring): rounding only
RTOL = 1e-10

angles = st.floats(min_value=-np.pi, max_value=np.pi, allow_nan=False, allow_infinity=False)
rates = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False, allow_infinity=False)
q_strategy = st.tuples(angles, angles, angles).map(np.array)
qd_strategy = st.tuples(rates, rates, rates).map(np.array)

CONFIG = load_config("magnum")
PLANT = Plant(CONFIG)
CONFIG3 = load_config("magnum3")
PLANT3 = Plant(CONFIG3)


def _base_angle(robot: dict) -> float:
    if "base_angle_deg" in robot:
        return float(np.deg2rad(robot["base_angle_deg"]))
    return float(robot["base_angle"])


def build_model(config, index: int) -> pin.Model:
    """A Pinocchio model of robot `index` of `config`, from its configured link data."""
    robot = config["robots"][index]
    lengths = [float(v) for v in robot["link_lengths"]]
    masses = [float(v) for v in robot["link_masses"]]
    inertias = [float(v) for v in robot["link_inertias"]]
    coms = [float(v) for v in robot["link_com"]]
    base = [float(v) for v in robot["base"]]
    model = pin.Model()
    parent = 0
    for j in range(3):
        if j == 0:
            placement = pin.SE3(pin.utils.rotate("z", _base_angle(robot)), np.array([base[0], base[1], 0.0]))
        else:
            placement = pin.SE3(np.eye(3), np.array([lengths[j - 1], 0.0, 0.0]))
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{j + 1}")
        inertia = np.diag([0.0, 0.0, inertias[j]])
        model.appendBodyToJoint(joint, pin.Inertia(masses[j], np.array([coms[j], 0.0, 0.0]), inertia), pin.SE3.Identity())
        parent = joint
    model.gravity.linear = np.array([0.0, -float(config["gravity"]), 0.0])
    return model


MODELS = {("magnum", i): build_model(CONFIG, i) for i in range(2)}
MODELS[("magnum3", 2)] = build_model(CONFIG3, 2)
PLANTS = {"magnum": PLANT, "magnum3": PLANT3}
CASES = [("magnum", 0), ("magnum", 1), ("magnum3", 2)]


def _close(actual: np.ndarray, expected: np.ndarray, what: str) -> None:
    scale = max(1.0, float(np.max(np.abs(expected))))
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=RTOL * scale, err_msg=what)


def test_link_data_is_table_3_1() -> None:
    """The configuration holds the Table 3.1 data the brief states (guards against a silent config change)."""
    for robot in CONFIG["robots"]:
        np.testing.assert_allclose(robot["link_lengths"], [0.537, 0.336, 0.606])
        np.testing.assert_allclose(robot["link_masses"], [22.5, 15.7, 22.5])
        np.testing.assert_allclose(robot["link_inertias"], [0.5407, 0.1477, 0.6886])
        np.testing.assert_allclose(robot["link_com"], np.array(robot["link_lengths"]) / 2)
    assert _base_angle(CONFIG["robots"][0]) == 0.0
    assert _base_angle(CONFIG["robots"][1]) == pytest.approx(np.pi, abs=1e-15)
    np.testing.assert_allclose(CONFIG["robots"][1]["base"], [2.3, 0.0])
    assert CONFIG["gravity"] == 9.81


@pytest.mark.parametrize(("config", "robot"), CASES)
@settings(max_examples=40, deadline=None)
@given(q=q_strategy, qd=qd_strategy)
def test_matches_pinocchio(config: str, robot: int, q: np.ndarray, qd: np.ndarray) -> None:
    model = MODELS[(config, robot)]
    data = model.createData()
    dyn = PLANTS[config].arm_dynamics(robot, q, qd)
    H, C, G = (np.asarray(dyn[k], dtype=np.float64) for k in ("H", "C", "G"))
    assert H.shape == (3, 3) and C.shape == (3, 3) and G.shape == (3,)

    H_pin = np.triu(pin.crba(model, data, q))
    H_pin = H_pin + np.triu(H_pin, 1).T
    C_pin = np.array(pin.computeCoriolisMatrix(model, data, q, qd))
    G_pin = np.array(pin.computeGeneralizedGravity(model, data, q))
    tau_pin = np.array(pin.rnea(model, data, q, qd, np.zeros(3)))

    _close(H, H_pin, "H vs pin.crba")
    _close(G, G_pin, "G vs pin.computeGeneralizedGravity")
    # the product first: if only the matrices differed, the factorization would be the issue
    _close(C @ qd, C_pin @ qd, "C qdot vs Pinocchio C qdot")
    scale_c = max(1.0, float(np.max(np.abs(H_pin)))) * max(1.0, float(np.max(np.abs(qd))))
    np.testing.assert_allclose(C, C_pin, rtol=0.0, atol=RTOL * scale_c, err_msg="C vs pin.computeCoriolisMatrix")
    _close(C @ qd + G, tau_pin, "C qdot + G vs pin.rnea(q, qdot, 0)")


@pytest.mark.parametrize(("config", "robot"), CASES)
def test_base_angle_enters_gravity_only(config: str, robot: int) -> None:
    """H and C depend on relative angles only; G uses the absolute link angles.

    For a base angle of π (robot 1) the printed (D.20)–(D.22), which assume
    θ_b = 0, give exactly −G (SPEC §3): compare with robot 0 at the same q.
    """
    q = np.array([-1.0, 2.1, -1.8])
    qd = np.array([0.3, -0.7, 1.1])
    plant = PLANTS[config]
    ref = PLANT.arm_dynamics(0, q, qd)
    dyn = plant.arm_dynamics(robot, q, qd)
    _close(dyn["H"], ref["H"], "H independent of the base")
    _close(dyn["C"], ref["C"], "C independent of the base")
    theta_b = _base_angle(plant.config["robots"][robot])
    if abs(theta_b - np.pi) < 1e-12:
        _close(dyn["G"], -ref["G"], "G of the robot with base angle pi is -G of base angle 0")
    else:
        _close(dyn["G"], ref["G"], "G for the same base angle")
