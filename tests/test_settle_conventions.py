"""Regression tests of the conventions section: the error sign, the added figures, the control signals with
friction (R7), the tanh form (6.87) against the thesis form, and the DSC gain conditions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cohydra
from cohydra.report import settle_conventions as conv
from cohydra import load_scenario, plotting


@pytest.fixture(scope="module")
def r13_fine() -> cohydra.SimResult:
    return cohydra.run(load_scenario("R13").with_changes({"simulation.record_every": 1}), progress=False)


@pytest.fixture(scope="module")
def r16() -> cohydra.SimResult:
    return cohydra.run("R16", progress=False, duration=2.0)


# --------------------------------------------------------------------------- error sign


def test_error_is_plant_minus_reference_on_both_plants(r13_fine, r16) -> None:
    # the thesis's e = X − X^d (7.1); the reference − plant sign would give −e here
    for res in (r13_fine, r16):
        assert conv.sign_check(res) == 0.0
        assert np.max(np.abs(res["e"])) > 1e-6  # a non-trivial error, so the check can fail


def test_error_sign_on_a_lift_below_its_target() -> None:
    # R1 lifts the object 0.2 m up from rest: at the start the object is below X^d → e_y < 0
    res = cohydra.run("R1", progress=False, duration=0.5)
    k = int(np.argmax(np.abs(res["e"][:, 1])))
    assert res["X"][k, 1] < res["X_d"][k, 1] and res["e"][k, 1] < 0.0


# --------------------------------------------------------------------------- figures


def test_added_figures_are_registered_and_labelled(r16) -> None:
    planar = cohydra.run("R1", progress=False, duration=0.2)
    figs = planar.plot()
    assert "cylinder_pressures" in figs
    rig_figs = r16.plot()
    assert "friction_states" in rig_figs
    for fig in (figs["cylinder_pressures"], rig_figs["friction_states"]):
        assert fig.axes and all(ax.get_ylabel() for ax in fig.axes)
    # the friction-state figure draws z, ẑ0 and ẑ1 of actuator 1
    lines = rig_figs["friction_states"].axes[0].get_lines()
    assert len(lines) == 3
    np.testing.assert_allclose(lines[1].get_ydata(), r16["z0_hat"][:, 0] * 1e3)
    assert "friction_states" not in cohydra.run("R17", progress=False, duration=0.1).plot()  # P-control: no ẑ


def test_rig_z1_error_follows_the_observer_gain(r16) -> None:
    obs = conv.observer_study(r16, grid=(1.0, 10.0), duration=2.0)
    lo, hi = obs[1.0], obs[10.0]
    # Table 8.1's Γ_z1 = 1: ẑ1 strays far beyond the plant's bristle state (measured 192 mm against 5.5 mm over
    # the full run); ×10 in Γ_z1 cuts the error by about that factor (measured 8.3× over the full run)
    assert lo["z1_err"] > 10 * lo["max_z"]
    assert hi["z1_err"] < lo["z1_err"] / 4
    assert hi["max_ffc_hat"] < lo["max_ffc_hat"]


def test_cylinder_pressures_show_the_requested_cylinder() -> None:
    res = cohydra.run("R1", progress=False, duration=0.2)
    fig = plotting.plot_cylinder_pressures(res, cylinder=4)
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), res["p_in"][:, 4] * 1e-6)


# --------------------------------------------------------------------------- R7 control signals


def test_friction_raises_the_signals_at_r1_gains_but_not_at_r7_gains() -> None:
    sig = conv.friction_signal_runs()
    r1, r7 = sig["R1 gains"], sig["R7 gains"]
    # measured: R1 gains 1.23 V with friction against 0.885 V without; R7 gains 0.468 V against 0.648 V
    assert r1["friction"]["rms_u"] > 1.2 * r1["none"]["rms_u"]
    assert r7["friction"]["rms_u"] < 0.85 * r7["none"]["rms_u"]
    assert r7["friction"]["peak_u"] < 0.5 * r7["none"]["peak_u"]  # 2.70 V against 8.66 V


# --------------------------------------------------------------------------- tanh form (6.87)


def test_tanh_form_has_no_significant_difference_on_r10() -> None:
    t = conv.tanh_runs("R10")
    for eps, summ in t["tanh"].items():
        vd = conv.tanh_verdict(summ, t["thesis"])
        assert not vd["significant"], (eps, vd)
        # measured: at most 0.15 % (ε = 1e-2 m/s); far inside the 25 % of "significant"
        assert vd["max_rel"] < 0.01, (eps, vd)
    assert conv.tanh_verdict(t["tanh_kds"], t["kd_plus"])["max_rel"] < 0.01
    # K_ds is a real change: the thesis form with K_d + K_ds differs by a few per cent (measured 2.6 %)
    assert conv.tanh_verdict(t["kd_plus"], t["thesis"])["max_rel"] > 0.01


def test_tanh_form_stays_finite_for_a_small_eps() -> None:
    # ẋ_r/ε ≫ 710 from the first step of R12 (0.126 m/s / 1e-4 m/s): num_dual's sinh/cosh was NaN here
    sc = load_scenario("R12").with_changes({"controller.abs_form": {"type": "tanh", "eps": 1e-4, "k_ds": 0.0}})
    res = cohydra.run(sc, progress=False, duration=0.5)
    assert res.info.get("stopped") is None and np.all(np.isfinite(res["u"]))


def test_tanh_verdict_flags_a_stop_and_a_large_difference() -> None:
    ref = {"max_e": 1.0, "rms_e": 0.5, "max_fint": 10.0, "peak_u": 5.0, "stopped": None}
    assert not conv.tanh_verdict(dict(ref), ref)["significant"]
    assert conv.tanh_verdict({**ref, "max_fint": 12.6}, ref)["significant"]  # 26 % > 25 %
    assert not conv.tanh_verdict({**ref, "max_fint": 12.4}, ref)["significant"]
    assert conv.tanh_verdict({**ref, "stopped": "diverged"}, ref)["significant"]


# --------------------------------------------------------------------------- DSC gain conditions


def test_planar_dsc_gains_meet_760_761_and_the_tau0_bound(r13_fine) -> None:
    g = conv.gain_conditions(r13_fine)
    # σ̄(J_a) over R13: measured 0.552–0.637 (translational entries are lever ratios of order 1)
    assert 0.5 < g["sigma_ja_min"] <= g["sigma_ja"] < 0.7
    assert g["holds_760"] and g["holds_761"] and g["holds_tau0"]
    assert g["kf_gf"] == pytest.approx(2.0 * 0.05)
    assert g["tau0_limit"] == pytest.approx(2 * 0.05 / g["sigma_ja"])
    # the guaranteed set is far larger than the measured ‖s‖ (measured radius 1.38e3 against 0.163 m/s)
    assert g["radius"] > 1e3 * g["max_s"]


def test_estimated_c1_c2_make_the_bound_vacuous(r13_fine) -> None:
    g = conv.gain_conditions(r13_fine)
    ad = g["adaptation"]
    assert ad["bounds"] == (0.1, 10.0)
    assert all(ad[k] > 0.0 for k in ("gamma_theta", "gamma_sigma0", "gamma_sigma1", "gamma_phi"))
    # measured C1 5.5e5, C2 1.6e14 (φ_M carries the bulk modulus, 1.67e10): the radius grows from 1.4e3 to 1.6e15
    assert g["c2"] > 1e6 * g["c1"] > 0.0
    assert g["radius_c1c2"] > 1e9 * g["radius"]


def test_rig_ja_is_the_direction_vector(r16) -> None:
    g = conv.gain_conditions(r16)
    assert g["sigma_ja"] == pytest.approx(math.sqrt(2.0), abs=1e-15)
    assert g["holds_760"] and g["holds_761"] and g["holds_tau0"]
    assert g["tau0_limit"] == pytest.approx(2 * 0.01 / math.sqrt(2.0))


def test_a_failing_condition_is_reported() -> None:
    assert math.isnan(conv.radius_lower_bound(-1.0, 0.1, 4.0, 10.0))
    assert math.isnan(conv.radius_lower_bound(10.0, 0.1, -0.5, 10.0))
    assert conv.radius_lower_bound(10.0, 0.1, 4.0, 0.0) == 0.0


@settings(max_examples=40, deadline=None)
@given(st.floats(0.01, 1e4), st.floats(1e-3, 1e2), st.floats(1e-2, 1e2), st.floats(1e-2, 1e5))
def test_radius_matches_its_closed_form(margin: float, kf: float, a: float, c3: float) -> None:
    # min over ε3 of ε3 / min(k, a − b/ε3), k = min(margin, kf), b = C3²/4:
    # 4b/a² when k > a/2 (interior minimum at ε3 = 2b/a), else b/((a − k) k) (where a − b/ε3 = k)
    k, b = min(margin, kf), c3 * c3 / 4.0
    closed = 4 * b / a**2 if k > a / 2 else b / ((a - k) * k)
    assert conv.radius_lower_bound(margin, kf, a, c3) == pytest.approx(math.sqrt(closed), rel=2e-3)
    # C1, C2 > 0 only enlarge it
    assert conv.radius_lower_bound(margin, kf, a, c3, c1=c3, c2=c3) > conv.radius_lower_bound(margin, kf, a, c3)
