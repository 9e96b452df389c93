"""Bad states and inputs raise clear cohydra errors, never a panic or a silent NaN (SPEC §8).

Complements tests/test_plant_api.py, which already covers: NaN in p_in[1] given
to `derivative`; u of length n + 1 (`derivative`) and of shape (3, 3)
(`outputs`); a state one entry short (`derivative`); t = NaN; an infinite pose
given to `static_state`.

Here: every state entry and every input entry, NaN and ±inf, through both
`derivative` and `outputs`; other wrong input shapes; an unreachable object
pose through every method that needs the joint angles.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from cohydra import CohydraError, Plant, StateError, load_config

NON_FINITE = [np.nan, np.inf, -np.inf]


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant(load_config("magnum"))


@pytest.fixture(scope="module")
def s0(plant: Plant) -> np.ndarray:
    return plant.initial_state()


def _methods(plant: Plant):
    return {"derivative": plant.derivative, "outputs": plant.outputs}


def _assert_names_entry(err: BaseException, label: str, index: int) -> None:
    assert isinstance(err, StateError) and isinstance(err, ValueError) and isinstance(err, CohydraError)
    text = str(err)
    assert label in text, f"message {text!r} does not name {label}"
    assert re.search(rf"\b{index}\b", text), f"message {text!r} does not give the index {index}"


@pytest.mark.parametrize("method", ["derivative", "outputs"])
@pytest.mark.parametrize("value", NON_FINITE, ids=["nan", "inf", "-inf"])
def test_every_non_finite_state_entry_is_named(plant: Plant, s0: np.ndarray, method: str, value: float) -> None:
    call = _methods(plant)[method]
    u = np.zeros(plant.n_cylinders)
    for k, name in enumerate(plant.state_names):
        s = s0.copy()
        s[k] = value
        with pytest.raises(StateError) as info:
            call(s, u)
        _assert_names_entry(info.value, name, k)


@pytest.mark.parametrize("method", ["derivative", "outputs"])
@pytest.mark.parametrize("value", NON_FINITE, ids=["nan", "inf", "-inf"])
def test_every_non_finite_input_entry_is_named(plant: Plant, s0: np.ndarray, method: str, value: float) -> None:
    call = _methods(plant)[method]
    for k in range(plant.n_cylinders):
        u = np.zeros(plant.n_cylinders)
        u[k] = value
        with pytest.raises(StateError) as info:
            call(s0, u)
        _assert_names_entry(info.value, f"u[{k}]", k)
        # the per-robot form (n_robots, 3) is flattened robot-major: same entry
        with pytest.raises(StateError) as info:
            call(s0, u.reshape(plant.n_robots, 3))
        _assert_names_entry(info.value, f"u[{k}]", k)


@pytest.mark.parametrize("method", ["derivative", "outputs"])
@pytest.mark.parametrize("shape", [(0,), (5,), (7,), (12,), (3, 2), (2, 3, 1), (6, 1), ()])
def test_wrong_input_shape_raises(plant: Plant, s0: np.ndarray, method: str, shape: tuple) -> None:
    with pytest.raises(StateError, match=r"\bu\b.*shape"):
        _methods(plant)[method](s0, np.zeros(shape))


@pytest.mark.parametrize("method", ["derivative", "outputs"])
def test_non_numeric_input_raises(plant: Plant, s0: np.ndarray, method: str) -> None:
    with pytest.raises(StateError, match=r"\bu\b"):
        _methods(plant)[method](s0, ["a"] * plant.n_cylinders)
    if method == "derivative":  # outputs(s, None) means u = 0 (documented)
        with pytest.raises(StateError, match=r"\bu\b"):
            plant.derivative(s0, None)


def test_outputs_rejects_wrong_state_length(plant: Plant, s0: np.ndarray) -> None:
    u = np.zeros(plant.n_cylinders)
    for s in (s0[:-1], np.append(s0, 0.0), s0.reshape(4, -1)):
        with pytest.raises(StateError, match="state"):
            plant.outputs(s, u)


def test_accepts_lists_and_other_float_types(plant: Plant, s0: np.ndarray) -> None:
    """The checks convert rather than reject valid numbers (control for the tests above)."""
    ref = plant.derivative(s0, np.zeros(plant.n_cylinders))
    np.testing.assert_array_equal(plant.derivative(list(s0), [0] * plant.n_cylinders), ref)
    np.testing.assert_array_equal(plant.derivative(s0, np.zeros(plant.n_cylinders, dtype=np.float32)), ref)


# ---------------------------------------------------------------- unreachable poses


UNREACHABLE = {
    "x_o = 5 m": (0, 5.0),  # 2.7 m beyond robot 2's base, reach is 1.479 m
    "y_o = 3 m": (1, 3.0),
    "x_o = -3 m": (0, -3.0),
}


@pytest.mark.parametrize("case", list(UNREACHABLE))
def test_unreachable_state_raises_a_clear_error(plant: Plant, s0: np.ndarray, case: str) -> None:
    index, value = UNREACHABLE[case]
    s = s0.copy()
    s[index] = value
    u = np.zeros(plant.n_cylinders)
    calls = {
        "derivative": lambda: plant.derivative(s, u),
        "outputs": lambda: plant.outputs(s, u),
        "energy": lambda: plant.energy(s),
        "static_state": lambda: plant.static_state(s[:3], on_ground=False),
        "piston_positions": lambda: plant.piston_positions(s[:3]),
    }
    for name, call in calls.items():
        # pytest.raises(CohydraError) would not catch a pyo3 PanicException (a BaseException)
        try:
            call()
        except CohydraError as err:
            text = str(err)
            assert "reach" in text, f"{name}: unclear message {text!r}"
            assert re.search(r"robot \d", text), f"{name}: message {text!r} does not name the robot"
            assert isinstance(err, ValueError), f"{name}: {type(err).__name__} is not a ValueError"
        except BaseException as err:  # noqa: BLE001 - a panic or a foreign error is the failure under test
            pytest.fail(f"{name} with {case}: raised {type(err).__module__}.{type(err).__name__}: {err}")
        else:
            pytest.fail(f"{name} with {case}: no error for an unreachable pose")


def test_unreachable_pose_is_not_reported_as_reachable_nearby(plant: Plant, s0: np.ndarray) -> None:
    """Control: a pose 0.2 m above the rest pose is reachable and gives a finite derivative."""
    s = s0.copy()
    s[1] = -0.35
    ds = plant.derivative(s, np.zeros(plant.n_cylinders))
    assert np.all(np.isfinite(ds))


def test_energy_reference_and_arm_dynamics_name_bad_entries(plant: Plant, s0: np.ndarray) -> None:
    ref = s0.copy()
    ref[9] = np.inf
    with pytest.raises(StateError, match=r"reference.*p_in\[3\]"):
        plant.energy(s0, ref)
    with pytest.raises(StateError, match=r"q\[2\]"):
        plant.arm_dynamics(0, [0.0, 1.0, np.nan], [0.0, 0.0, 0.0])
    with pytest.raises(StateError, match=r"qdot\[0\]"):
        plant.arm_dynamics(1, [0.0, 1.0, -1.0], [-np.inf, 0.0, 0.0])
    with pytest.raises(StateError, match="robot"):
        plant.arm_dynamics(True, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])


def test_absurd_but_finite_state_is_an_error_not_a_silent_nan(plant: Plant, s0: np.ndarray) -> None:
    """A finite state whose derivative overflows (ẋ_o = 1e200) raises, naming the derivative entry."""
    s = s0.copy()
    s[3] = 1e200
    with pytest.raises(StateError, match="derivative"):
        plant.derivative(s, np.zeros(plant.n_cylinders))
