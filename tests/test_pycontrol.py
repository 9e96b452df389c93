"""Python controllers drive the core's closed loop (cohydra.simulate_python)."""

from __future__ import annotations

import numpy as np
import pytest

import cohydra
from cohydra import ConfigError


@pytest.fixture(scope="module")
def plant() -> cohydra.Plant:
    return cohydra.Plant(cohydra.load_config("magnum"))


def test_python_proportional_controller_matches_the_rust_one(plant: cohydra.Plant) -> None:
    """The same law in Python and in Rust gives the same trajectory.

    Both run the same loop, integrator and plant; the only difference is where
    u = K_P (x_d − x) is evaluated, so the states agree to rounding: 1e-12
    relative to each state's scale (pressures ~1e6 Pa differ by ~1e-8 Pa).
    """
    target = cohydra.lift_target(plant.config)
    x_d = plant.piston_positions(target)
    gain = cohydra.DEMO_GAIN

    def law(m: dict, xc: np.ndarray) -> np.ndarray:
        return gain * (x_d - m["x_piston"])

    py = cohydra.simulate_python(plant, law, duration=1.0, reference=lambda t: target, progress=False)
    rs = cohydra.simulate(plant, gain=gain, duration=1.0, progress=False)
    scale = np.maximum(np.abs(rs["state"]).max(axis=0), 1.0)
    assert np.max(np.abs(py["state"] - rs["state"]) / scale) < 1e-12
    np.testing.assert_allclose(py["u"], rs["u"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(py["X_d"], rs["X_d"])


def test_python_controller_with_states_in_continuous_mode(plant: cohydra.Plant) -> None:
    """A controller state integrated with the plant: an integrator of the lift error."""
    target = cohydra.lift_target(plant.config)
    x_d = plant.piston_positions(target)

    def law(m: dict, xc: np.ndarray):
        err = x_d - m["x_piston"]
        return 30.0 * err + xc, 5.0 * err  # u, d/dt xc

    res = cohydra.simulate_python(plant, law, duration=0.5, n_states=6, mode="continuous",
                                  integrator="dopri5", progress=False)
    xc = res["xc"]
    assert xc.shape == (res.t.size, 6)
    # xc(t) is the integral of 5 (x_d − x): check it against the trapezoid rule of the recorded errors
    err = x_d[None, :] - res["x_piston"]
    integral = np.concatenate([np.zeros((1, 6)), np.cumsum(0.5 * (err[1:] + err[:-1]) * np.diff(res.t)[:, None], axis=0)])
    np.testing.assert_allclose(xc, 5.0 * integral, rtol=0, atol=2e-6)


def test_python_controller_errors_surface(plant: cohydra.Plant) -> None:
    def bad_shape(m: dict, xc: np.ndarray) -> np.ndarray:
        return np.zeros(3)

    with pytest.raises(ValueError, match="length 3, expected 6"):
        cohydra.simulate_python(plant, bad_shape, duration=0.01, progress=False)

    def raises(m: dict, xc: np.ndarray) -> np.ndarray:
        raise RuntimeError("boom at t=%g" % m["t"])

    with pytest.raises(RuntimeError, match="boom"):
        cohydra.simulate_python(plant, raises, duration=0.01, progress=False)
    with pytest.raises(ConfigError) as info:
        cohydra.simulate_python(plant, lambda m, xc: np.zeros(6), duration=0.01, mode="fast", progress=False)
    assert info.value.field == "mode"


def test_linearize_r1t_shows_the_instability_of_the_thesis_gains() -> None:
    """SPEC §4: R1t (Kp 8, Γ 0.01, K_F 40, K_I 5) is unstable; R1's retuned gains are not.

    Linearized early in the lift (t = 1 s, still on the ground, estimate growing)
    the R1t loop already has a growing oscillation; the R1 loop has none.
    """
    lin = cohydra.linearize("R1t", t=1.0)
    assert not lin.stable
    top = lin.slowest(1)[0]
    assert top["re"] > 0.5 and 1.0 < abs(top["im"]) < 4.0
    assert "UNSTABLE" in lin.summary()
    lin1 = cohydra.linearize("R1", t=1.0)
    assert lin1.stable, lin1.summary()
    assert len(lin1.names) == lin1.A.shape[0] == lin1.A.shape[1]
