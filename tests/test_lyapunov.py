"""Lyapunov function of the full-knowledge regulating controller 3.1 (thesis (3.22), (3.26)).

On the exact model with viscous friction, in continuous mode,
V2 = ½ẊᵀM(X)Ẋ + ½q̃ᵀK_p q̃ + ½F̃ᵀΓF̃ is non-increasing along trajectories and
dV2/dt = −Σ K_damp ẋ_k² − F̃ᵀΓK_F F̃, for hypothesis-generated initial
conditions and gains. Conditions (stated, and asserted per example): no valve
saturates (3.25 cancels the hydraulics only while U is applied as computed),
pressures stay in the normal region (no cavitation softening or relief), and
the controller's valve law is the plant's (both use the regularized orifice).
The Rust suite (crates/core/tests/lyapunov.rs) checks the same identity
pointwise with exact derivatives.
"""

from __future__ import annotations

import json

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import cohydra
from cohydra import _core

CFG = cohydra.load_config("magnum").with_changes({"ground.enabled": False, "friction.model": "viscous"})
PLANT = cohydra.Plant(CFG)
K_DAMP = CFG["friction"]["k_damp"]
U_MAX = CFG["hydraulics"]["u_max"]
P_S = CFG["hydraulics"]["supply_pressure"]
START = np.array([1.15, -0.45, 0.0])


@settings(max_examples=12, deadline=None)
@given(
    kp=st.floats(20.0, 200.0),
    gamma=st.floats(1e-5, 1e-3),
    kf=st.floats(2.0, 50.0),
    dx=st.floats(-0.01, 0.01),
    dy=st.floats(-0.01, 0.01),
    v0=st.floats(-0.01, 0.01),
    dp=st.floats(-2e5, 2e5),
)
def test_v2_decreases_at_the_rate_of_3_26(kp: float, gamma: float, kf: float, dx: float, dy: float, v0: float, dp: float) -> None:
    target = START + np.array([dx, dy, 0.0])
    x0 = PLANT.static_state(START, on_ground=False)
    x0[4] = v0
    n = PLANT.n_cylinders
    # move both chambers of each cylinder so that the force changes by at most ~100 N
    x0[6:6 + n] += dp * CFG["robots"][0]["actuators"][0]["area_out"] / CFG["robots"][0]["actuators"][0]["area_in"]
    x0[6 + n:6 + 2 * n] += dp
    x0[6:6 + n] += np.linspace(-1.0, 1.0, n) * 100.0 / CFG["robots"][0]["actuators"][0]["area_in"]
    ctrl = {"type": "regulating", "variant": "full", "k_p": [kp], "gamma": [gamma], "k_f": [kf],
            "targets": [[0.0, list(target)]]}
    opts = {"duration": 1.0, "period": 1e-3, "integrator": "dopri5", "rtol": 1e-10, "atol": 1e-8,
            "record_every": 1, "mode": "continuous"}
    res = _core.simulate(PLANT._inner, x0, json.dumps(ctrl), json.dumps(opts))
    assume(np.abs(res["u"]).max() < U_MAX - 1e-6)  # (3.25) is exact only without saturation
    p = np.concatenate([res["p_in"], res["p_out"]], axis=1)
    assert p.min() > 0.2e6 and p.max() < P_S  # the normal pressure region
    q_d = PLANT.outputs(PLANT.static_state(target, on_ground=False))["q"].reshape(-1)
    v2, diss = [], []
    for s in res["state"]:
        out = PLANT.outputs(s)
        fd, _ = _core.regulating_desired_force(PLANT._inner, json.dumps(ctrl), s, [], 0.0)
        f_err = out["F"] - fd
        q_err = out["q"].reshape(-1) - q_d
        kin = PLANT.energy(s)["kinetic"]
        v2.append(kin + 0.5 * kp * q_err @ q_err + 0.5 * gamma * f_err @ f_err)
        diss.append(K_DAMP * out["xdot_piston"] @ out["xdot_piston"] + gamma * kf * f_err @ f_err)
    v2, diss = np.array(v2), np.array(diss)
    # non-increasing up to the integration tolerance (rtol 1e-10 over 1000 periods)
    assert np.max(np.diff(v2)) <= 1e-8 * v2[0] + 1e-12
    # dV2/dt = −D: central differences over h = 1 ms (truncation ~ h²·V2''' / 6), compared where
    # the dissipation is well resolved; 2 % of the local dissipation plus 1e-4 of its peak
    h = 1e-3
    rate = (v2[2:] - v2[:-2]) / (2 * h)
    err = np.abs(rate + diss[1:-1])
    assert np.all(err <= 0.02 * diss[1:-1] + 1e-4 * diss.max()), float(np.max(err / (diss[1:-1] + 1e-12)))
