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


def test_r5_transient_error_grows_with_the_adaptation_gain() -> None:
    base = load_scenario("R5")
    errs = [st.motion_error(st.scale_gammas(base, s))["max_mm"] for s in (0.1, 1.0, 3.0)]
    # measured: 0.044, 0.33 and more at 3× — increasing
    assert errs[0] < errs[1] < errs[2]
    assert errs[1] == pytest.approx(0.329, rel=0.1)  # the shipped R5 (report: 0.329 mm)
    assert errs[0] < 0.25 * errs[1]


def test_r5_adaptation_off_removes_most_of_the_transient_error() -> None:
    base = load_scenario("R5")
    on = st.motion_error(base)["max_mm"]
    off = st.motion_error(base.with_changes({"controller.adapt": False}))["max_mm"]
    # the transient is the adaptation's own: holding the 50 %-off estimates is better than adapting them
    assert off < on
