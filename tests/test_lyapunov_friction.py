"""Lyapunov function of controller 6.1 (thesis (6.19)–(6.20), (6.30)) with LuGre friction.

Hypothesis generates the initial conditions (pose and velocity offsets, bristle states and
observer errors), the initial parameter errors (θ̂, σ̂, φ̂) and the gains; the plant is the
Ch. 6 one (LuGre F_st 2200 N, F_sl 1500 N, σ0 2e5, σ1 400, σ2 200, ẋ_s 0.002; no ground) and
the controller's nominal is the plant, so the true θ (with σ12 = σ1 + σ2), φ, σ0, σ1 and z
are known to the test. In continuous mode with the exact Ḟ^d and the true acceleration:

- with the default Slotine–Li τ^d, V2 is non-increasing and its exact rate (dual numbers
  along the closed-loop vector field, `_core.lyapunov_accel_feedback`) equals (6.30);
- with the printed τ^d (``coriolis = "reference"``) the rate is (6.30) − sᵀD(X, s)Ẋ_r: the
  thesis's (6.21)–(6.30) miss that term;
- scaling one Γ of V2 by 1.5 breaks the identity (the check can fail).

Conditions (the proposition needs them; examples outside are discarded, not passed): no
valve input saturates, the controller's orifice floor is inactive, pressures stay in
[0.2 MPa, P_s], no chamber volume reaches its floor, φ̂1 > 0. They are checked here at
the recorded samples; the Rust twin (crates/core/tests/lyapunov_friction.rs) checks them
at every right-hand-side evaluation.
"""

from __future__ import annotations

import json

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import cohydra
from cohydra import _core

CFG = cohydra.load_config("magnum").with_changes({
    "ground.enabled": False, "friction.model": "lugre", "friction.f_st": 2200.0, "friction.f_sl": 1500.0,
    "friction.sigma0": 2.0e5, "friction.sigma1": 400.0, "friction.sigma2": 200.0, "friction.v_s": 0.002,
})
PLANT = cohydra.Plant(CFG)
U_MAX = CFG["hydraulics"]["u_max"]
P_S = CFG["hydraulics"]["supply_pressure"]
START = np.array([1.15, -0.5, 0.0])
N = PLANT.n_cylinders
# An exact identity evaluated in f64: agreement to rounding relative to what cancels (the
# binding's `scale`, plus 1 µW for states where every error is at rounding level). The Rust
# twin measures ≤ 8e-14; a saturated run gives 0.1–1, a Γ scaled by 1.5 ≥ 3e-10.
TOL = 1e-10
OPTS = {"duration": 0.2, "period": 1e-3, "integrator": "dopri5", "rtol": 1e-10, "atol": 1e-10,
        "record_every": 1, "mode": "continuous"}


def _run(p: dict, coriolis: str) -> tuple[dict, dict, str]:
    ctrl = {
        "type": "accel_feedback", "coriolis": coriolis,
        "lambda": [p["lam"]], "k_d": [p["kd"]], "k_f": [p["kf"]], "gamma_f": [p["gf"]],
        "gamma_z0": [p["gz"]], "gamma_z1": [p["gz"]],
        "theta_hat0_scale_robot": p["th_r"], "theta_hat0_scale_object": p["th_o"],
        "friction_hat0_scale": p["fr"], "phi_hat0_scale": p["phi"],
        "z_hat0": list(np.asarray(p["z"]) + np.asarray(p["dz"])),
        "reference": {"type": "ptp", "start": list(START), "delta": [p["rx"], p["ry"], 0.0],
                      "v_max": p["vmax"], "a_max": 0.5, "t0": 0.0},
    }
    x0 = PLANT.static_state(START + np.array([p["dx"], p["dy"], 0.0]), on_ground=False)
    x0[4] = p["vy"]
    x0[6 + 2 * N:6 + 3 * N] = p["z"]
    text = json.dumps(ctrl)
    res = _core.simulate(PLANT._inner, x0, text, json.dumps(OPTS))
    assert res["stopped_reason"] is None, res["stopped_reason"]
    out = _core.lyapunov_accel_feedback(PLANT._inner, text, res["t"], res["state"], res["xc"])
    return res, out, text


def _assume_conditions(res: dict, out: dict) -> None:
    assume(out["u_max"].max() < U_MAX)
    p = np.concatenate([res["p_in"], res["p_out"]], axis=1)
    assume(p.min() >= 0.2e6 and p.max() <= P_S)
    assume(out["orifice_margin"].min() > 1.0)
    assume(out["volume_ratio"].min() > 0.05)
    assume(out["phi1_min"].min() > 0.0)


def _mismatch(out: dict, expected: np.ndarray) -> float:
    return float(np.max(np.abs(out["v2_dot"] - expected) / (out["scale"] + 1e-6)))


PARAMS = st.fixed_dictionaries({
    "dx": st.floats(-2e-3, 2e-3), "dy": st.floats(-2e-3, 2e-3), "vy": st.floats(-5e-3, 5e-3),
    "z": st.lists(st.floats(-2e-3, 2e-3), min_size=N, max_size=N),
    "dz": st.lists(st.floats(-5e-4, 5e-4), min_size=N, max_size=N),
    "th_r": st.floats(0.7, 1.3), "th_o": st.floats(0.7, 1.3), "fr": st.floats(0.7, 1.3), "phi": st.floats(0.95, 1.05),
    "lam": st.floats(20.0, 60.0), "kd": st.floats(300.0, 1200.0), "kf": st.floats(50.0, 300.0),
    "gf": st.floats(0.01, 0.1), "gz": st.floats(2.0, 30.0),
    "rx": st.floats(-0.03, 0.03), "ry": st.floats(0.005, 0.03), "vmax": st.floats(0.02, 0.05),
})


@settings(max_examples=40, deadline=None)
@given(p=PARAMS)
def test_v2_of_6_1_decreases_at_the_rate_of_6_30(p: dict) -> None:
    res, out, _ = _run(p, "measured")
    _assume_conditions(res, out)
    v2 = out["v2"]
    assert _mismatch(out, out["rate_6_30"]) < TOL
    # between 1 ms samples V2 falls by ∫−(6.30) > 0; rtol 1e-10 on states whose quadratic
    # terms make V2 ~ 1e8–1e10 J bounds the integration error by ~1e-9 V2(0)
    assert np.max(np.diff(v2)) <= 1e-9 * v2[0]
    assert v2[-1] < v2[0]
    assert np.all(out["rate_6_30"] <= 0.0)


@settings(max_examples=15, deadline=None)
@given(p=PARAMS)
def test_printed_tau_d_adds_minus_s_d_s_xr(p: dict) -> None:
    res, out, _ = _run(p, "reference")
    _assume_conditions(res, out)
    # the exact rate is (6.30) − sᵀD(X, s)Ẋ_r, not (6.30)
    assert _mismatch(out, out["rate_6_30"] + out["coriolis"]) < TOL
    assert _mismatch(out, out["rate_6_30"]) > 10 * TOL


FIXED = {"dx": 1.5e-3, "dy": -1e-3, "vy": 3e-3, "z": [1.5e-3, -9e-4] * 3, "dz": [4e-4, -2e-4] * 3,
         "th_r": 1.2, "th_o": 0.8, "fr": 1.2, "phi": 1.03, "lam": 40.0, "kd": 700.0, "kf": 200.0,
         "gf": 0.05, "gz": 10.0, "rx": 0.02, "ry": 0.03, "vmax": 0.04}


def test_a_mutated_gamma_fails_the_rate_check() -> None:
    res, out, text = _run(FIXED, "measured")
    assert out["u_max"].max() < U_MAX
    assert _mismatch(out, out["rate_6_30"]) < TOL
    for block in ["theta", "phi", "sigma0", "sigma1", "z0", "z1", "force"]:
        bad = _core.lyapunov_accel_feedback(PLANT._inner, text, res["t"], res["state"], res["xc"], (block, 1.5))
        assert _mismatch(bad, bad["rate_6_30"]) > 2 * TOL, block
