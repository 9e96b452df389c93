"""R5's transient error against the unprinted Ch. 4 adaptation gains (cohydra._settle_tracking)."""

from __future__ import annotations

import numpy as np
import pytest

from cohydra import _settle_tracking as st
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
