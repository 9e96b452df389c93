"""R5's transient error against the unprinted Ch. 4 adaptation gains (cohydra.report.settle_tracking)."""

from __future__ import annotations

import numpy as np
import pytest

from cohydra.report import settle_tracking as st
from cohydra.scenario import load_scenario


def test_scale_gammas_scales_exactly_the_adaptation_gains() -> None:
    base = load_scenario("R5")
    sc = st.scale_gammas(base, 3.0, 0.5)
    for key, s in (("gamma_theta_robot", 3.0), ("gamma_theta_object", 3.0), ("gamma_phi", 0.5)):
        np.testing.assert_allclose(np.asarray(sc.controller[key], float), s * np.asarray(base.controller[key], float))
    for key in ("k_f", "gamma_f", "k_p", "lambda1"):
        assert sc.controller[key] == base.controller[key]


def test_r5_transient_error_grows_as_the_adaptation_slows() -> None:
    # the Ch. 4 laws adapt with Γ_θ⁻¹: a larger Γ_θ is slower adaptation and a larger transient error
    base = load_scenario("R5")
    errs = [st.motion_error(st.scale_gammas(base, s))["max_mm"] for s in (0.1, 1.0, 10.0)]
    # measured: 0.044, 0.329, 1.47 mm
    assert errs[0] < errs[1] < errs[2]
    assert errs[1] == pytest.approx(0.329, rel=0.1)  # the shipped R5 (report: 0.329 mm)
    assert errs[0] < 0.25 * errs[1] and errs[2] > 3.0 * errs[1]


def test_r5_adaptation_off_leaves_the_initial_model_error() -> None:
    base = load_scenario("R5")
    on = st.motion_error(base)["max_mm"]
    off = st.motion_error(base.with_changes({"controller.adapt": False}))["max_mm"]
    exact = {"controller.theta_hat0_scale_robot": 1.0, "controller.theta_hat0_scale_object": 1.0,
             "controller.phi_hat0_scale": 1.0}
    off_exact = st.motion_error(base.with_changes({"controller.adapt": False, **exact}))["max_mm"]
    # measured: adapting 0.33 mm, held at the 50 % initial errors 2.97 mm, held exact 0.35 mm
    assert off > 5.0 * on
    assert off_exact < 0.25 * off


def test_r6_slow_internal_force_swing_is_the_arms_weight_along_the_stroke() -> None:
    """R6's 0.2 Hz F_int,x amplitude (the row that differs from the thesis's 10 N) is predicted by the internal part of
    the arms' static weight at the segment's extremes (report: 'R6: the internal-force amplitude …')."""
    import cohydra
    from cohydra.report import analysis

    res = cohydra.run("R6", progress=False)
    seg = analysis.find_segment(res, "0.2 Hz")
    mask = (res.t >= seg["t0"]) & (res.t < seg["t1"])
    fx = res["F_int"][mask, 0]
    measured = 0.5 * (np.max(fx) - np.min(fx))
    ref = res.scenario.reference
    center, a = np.asarray(ref["center"], float), float(ref["amplitudes"][0])
    axis = np.asarray(ref.get("axis", [0.0, 1.0, 0.0]), float)
    lo = analysis.static_arm_internal(res.config, center - a * axis)[0]
    hi = analysis.static_arm_internal(res.config, center + a * axis)[0]
    predicted = abs(hi - lo) / 2.0
    # measured 35.9 N against 35.3 N predicted: the slow swing is the weight, the rest the arms' H q̈ + C q̇
    assert predicted == pytest.approx(measured, rel=0.05)
    assert measured > 2.0 * 10.0  # the thesis's 10 N: a factor > 2, the row's 'differs'
