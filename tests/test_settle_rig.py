"""Regression tests of the rig study (cohydra.report.settle_rig): encoder scale errors, the pairing of the
delayed object position with X^d, the linearized loop, and the F̂_fc channel."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cohydra
from cohydra import ConfigError
from cohydra.report import settle_rig as sr
from cohydra._native import core
from cohydra.report.analysis import period_metrics
from cohydra.rig import check_rig_loop
from cohydra.scenario import load_scenario


def _run(sid: str, ch: dict | None = None):
    return cohydra.run(load_scenario(sid).with_changes(ch or {}), progress=False)


# --------------------------------------------------------------------------- configuration


def test_rig_loop_defaults_and_new_fields() -> None:
    out = check_rig_loop({})
    assert out["sensors"]["encoder_scale_error"] == [0.005, 0.002]  # Section 8.1
    assert out["reference_source"] == "sender" and out["object_position"] == "actuator1"
    assert check_rig_loop({"object_position": "actuator2", "reference_source": "clock"})["object_position"] == "actuator2"
    for sid in ("R16", "R17", "R17b", "R19"):
        assert load_scenario(sid).rig["sensors"]["encoder_scale_error"] == [0.005, 0.002]


@pytest.mark.parametrize("bad", [[0.005], [0.005, 0.002, 0.0], [0.5, 0.0], [0.0, -0.7], "x", [0.0, float("nan")]])
def test_encoder_scale_error_is_validated(bad) -> None:
    with pytest.raises(ConfigError) as ei:
        check_rig_loop({"sensors": {"encoder_scale_error": bad}})
    assert "rig.sensors.encoder_scale_error" in str(ei.value)


def test_reference_source_is_validated() -> None:
    with pytest.raises(ConfigError) as ei:
        check_rig_loop({"reference_source": "own"})
    assert "rig.reference_source" in str(ei.value)


# --------------------------------------------------------------------------- encoder scale errors


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-0.02, 0.02), st.floats(-0.02, 0.02))
def test_workstation_1_reads_the_scaled_encoder(e1: float, e2: float) -> None:
    res = _run("R17", {"rig.sensors.encoder_scale_error": [e1, e2], "rig.sensors.encoder_resolution": 0.0,
                       "simulation.duration": 1.5})
    x = np.asarray(res["X"])[:, 0]
    xm = np.asarray(res["x_measured"])
    m = np.abs(x) > 1e-3
    # x_measured = d₁(enc₁ − x₁⁰) = (1 + ε₁)X exactly (no quantization)
    assert np.allclose(xm[m] / x[m], 1.0 + e1, rtol=0, atol=1e-9)


def test_scale_errors_make_p_control_fight_independently_of_the_gain() -> None:
    k = float(load_scenario("R17").plant_config.to_dict()["object"]["stiffness"])
    rows = sr.p_gain_sweep(gains=(1000.0, 4000.0), eps_cases=(("on", [0.005, 0.002]), ("off", [0.0, 0.0]),
                                                               ("neg", [-0.005, 0.002])))
    get = {(r["case"], r["gain"]): r["far"] for r in rows}
    for case, eps in (("on", 0.003), ("neg", -0.007)):
        predicted = k * eps * 0.12
        for g in (1000.0, 4000.0):
            # within 20 % of k(ε1 − ε2)X^d at the far end (measured 187/211 N and −516/−509 N)
            assert get[(case, g)] == pytest.approx(predicted, rel=0.2)
        # gain-independent: 4× the gain changes it by less than 15 % of the prediction
        assert abs(get[(case, 1000.0)] - get[(case, 4000.0)]) < 0.15 * abs(predicted)
    assert abs(get[("off", 1000.0)]) < 0.2 * k * 0.003 * 0.12 and abs(get[("off", 4000.0)]) < 0.05 * k * 0.003 * 0.12


# --------------------------------------------------------------------------- the pairing offset and σ̂0


def _slow_max(res) -> float:
    t, f = np.asarray(res.t), np.asarray(res["F_int"])[:, 0]
    slow, _ = sr.slow_fast(f)
    m = (t >= 5.0) & (t <= 9.94)
    return float(np.abs(slow[m]).max())


def test_clock_pairing_drives_the_internal_force_through_sigma0_adaptation() -> None:
    clock = _slow_max(_run("R17b", {**sr.GZ10, **sr.CLOCK}))
    sender = _slow_max(_run("R17b", sr.GZ10))
    no_s0 = _slow_max(_run("R17b", {**sr.GZ10, **sr.CLOCK, "controller.w_sigma0": 1e-30}))
    no_delay = _slow_max(_run("R17b", {**sr.GZ10, **sr.CLOCK, "rig.network_delay": 0}))
    # measured ±675 N against ±25, ±53, ±26 N
    assert clock > 300.0
    assert clock > 8 * sender and clock > 5 * no_s0 and clock > 8 * no_delay
    est = sr.sigma0_drift_estimate()
    assert est["per_stroke"] == pytest.approx(1e9 * 100 * 1e-3 * 1100.0**2 * 0.12 / 2e5**2)
    # the order of magnitude: between one and three strokes' worth of drift
    assert est["per_stroke"] < clock < est["after_3"]


def test_thesis_ordering_of_experiments_2_and_3_with_chapter_7_observer_gains() -> None:
    p = period_metrics(_run("R17"), 1)["f_abs"]
    dsc_gz10 = period_metrics(_run("R17b", sr.GZ10), 1)["f_abs"]
    dsc_clock = period_metrics(_run("R17b", sr.CLOCK), 1)["f_abs"]
    assert dsc_gz10 < p / 4  # "much smaller internal force" (measured 37 vs 294 N)
    assert dsc_clock > 3 * p  # the model before: reversed (measured 1508 vs 294 N)


def test_actuator2_object_position_is_far_from_the_thesis() -> None:
    a2 = period_metrics(_run("R16", {"rig.object_position": "actuator2"}), 1)
    a1 = period_metrics(_run("R16"), 1)
    assert a2["max_e"] > 2 * a1["max_e"] and a2["f_abs"] > 5 * a1["f_abs"]


# --------------------------------------------------------------------------- the linearized loop


def test_loop_jacobian_dimensions_and_p_control_stability() -> None:
    sc = load_scenario("R16").with_changes(sr.SMOOTH)
    n_plant = len(_run("R16").info["state_names"])
    n_xc = len(_run("R16").xc_names)
    for d in (0, 1, 2):
        m = sr.loop_modes("R16", {"rig.network_delay": d}, 1.25)
        assert m["n"] == n_plant + 2 * n_xc + 4 + 2 * 5 * (d + 1)
    p = sr.loop_modes("R17", {}, 1.25)
    assert p["max_abs_z"] < 1.0  # P-control on the rig: every moving mode decays
    # the Jacobian is a derivative: a smaller step gives the same matrix
    args = (sc.plant_config.to_json(), json.dumps(sc.controller_spec()), json.dumps(sc.options()), json.dumps(sc.rig), 1250)
    j1 = np.asarray(core().rig_loop_jacobian(*args, 1e-6))
    j2 = np.asarray(core().rig_loop_jacobian(*args, 1e-7))
    big = np.abs(j1) > 1e-3 * np.abs(j1).max()
    assert np.median(np.abs(j1[big] - j2[big]) / np.abs(j1[big])) < 1e-4


def test_loop_jacobian_refuses_noise_and_quantization() -> None:
    sc = load_scenario("R16")
    with pytest.raises(ConfigError):
        core().rig_loop_jacobian(sc.plant_config.to_json(), json.dumps(sc.controller_spec()), json.dumps(sc.options()),
                                 json.dumps(sc.rig), 100)


def test_linearized_mode_without_delay_is_in_the_14_to_19_hz_band() -> None:
    # away from the reversals the band's least-damped mode sits at |z| ≈ 1 (measured 13.0–18.1 Hz, |z| 0.985–1.007)
    for t in (0.9, 1.5, 3.5):
        m = sr.loop_modes("R16", {"rig.network_delay": 0}, t)
        assert 12.0 < m["f"] < 20.0 and abs(m["abs_z"] - 1.0) < 0.02, m


# --------------------------------------------------------------------------- artefacts


def test_f_fc_hat_channel_uses_the_measured_speeds() -> None:
    res = _run("R16", sr.OLD_MODEL)
    est = np.asarray(res["F_fc_hat"])
    nfr = res.config.to_dict()["friction"]
    vm = np.column_stack([res["xdot_piston_ws1_1"], res["xdot_piston_ws1_2"]])
    g = nfr["f_sl"] + (nfr["f_st"] - nfr["f_sl"]) * np.exp(-((vm / nfr["v_s"]) ** 2))
    want = res["sigma0_hat"] * res["z0_hat"] - res["sigma1_hat"] * np.abs(vm) * nfr["sigma0"] / g * res["z1_hat"]
    assert np.allclose(est, want, rtol=1e-12, atol=1e-9)
    vt = np.asarray(res["xdot_piston"])
    gt = nfr["f_sl"] + (nfr["f_st"] - nfr["f_sl"]) * np.exp(-((vt / nfr["v_s"]) ** 2))
    true_speed = res["sigma0_hat"] * res["z0_hat"] - res["sigma1_hat"] * np.abs(vt) * nfr["sigma0"] / gt * res["z1_hat"]
    # the old channel (true speeds) overstated the peak (measured −33.8 kN against −15.3 kN)
    assert np.abs(true_speed).max() > 1.5 * np.abs(est).max()


def test_finer_encoder_no_longer_makes_r16_worse_and_bursts_come_from_gamma_z() -> None:
    base = period_metrics(_run("R16"), 1)
    fine = period_metrics(_run("R16", {"rig.sensors.encoder_resolution": 1e-7}), 1)
    assert fine["max_e"] < 1.2 * base["max_e"] and fine["f_abs"] < 1.2 * base["f_abs"]
    old_fine = period_metrics(_run("R16", {**sr.OLD_MODEL, "rig.sensors.encoder_resolution": 1e-7}), 1)
    assert old_fine["f_abs"] > 5 * fine["f_abs"]  # the model before: 608 N against 45 N
    assert period_metrics(_run("R16"), 0)["sat"] > 0.02
    assert period_metrics(_run("R16", sr.GZ10), 0)["sat"] == 0.0


def test_encoder_error_differs_from_the_true_error_by_the_scale_error() -> None:
    # P-control servoes the scaled reading to X^d: the true position falls short by ≈ ε1·X^d (0.6 mm at the far
    # end), so the true error exceeds the encoder's (measured 1.17 vs 0.85 mm); without scale errors they agree
    # to the encoder resolution (0.038 mm)
    on = _run("R17")
    assert period_metrics(on, 1)["max_e"] > sr.measured_error(on, 1) + 0.2
    off = _run("R17", sr.NO_SCALE)
    assert abs(period_metrics(off, 1)["max_e"] - sr.measured_error(off, 1)) < 0.05


def test_the_line_is_a_cycle_of_gamma_z_1_without_noise() -> None:
    # without noise and quantization the line stays with Γ_z = 1 (measured 18 Hz, 92 µm) and vanishes with
    # Γ_z = 10 (6 µm, the trend residue)
    def line(ch):
        r = _run("R16", {**sr.SMOOTH, **ch})
        t = np.asarray(r.t)
        m = t >= 5.0
        return sr.fft_peak(t[m], np.asarray(r["e"])[m, 0], *sr.FFT_BAND)
    f1, a1 = line({})
    f10, a10 = line(sr.GZ10)
    assert 12.0 < f1 < 20.0 and a1 > 50e-6
    assert a10 < 0.2 * a1


def test_dsc_does_not_fight_through_the_scale_errors() -> None:
    # with Γ_z = 10 (no cycle masking it) the far-end force moves by a few newtons with the scale errors
    # (measured 2.5 vs 6.3 N), against ≈ 210 N for P-control
    on = sr.far_end_force(_run("R17b", sr.GZ10))
    off = sr.far_end_force(_run("R17b", {**sr.GZ10, **sr.NO_SCALE}))
    p_on = sr.far_end_force(_run("R17"))
    assert abs(on - off) < 0.1 * abs(p_on)


def test_linearization_predicts_the_p_control_line() -> None:
    # where the answer is plain: P-control's lightly damped mode (measured 116.7 Hz, |z| 0.976) is its e line (115.2 Hz)
    mode = sr.loop_modes("R17", {}, 1.25, band=(sr.BAND[1], sr.FFT_BAND[1]))
    r = _run("R17")
    t = np.asarray(r.t)
    m = t >= 5.0
    f_line, _ = sr.fft_peak(t[m], np.asarray(r["e"])[m, 0], *sr.FFT_BAND)
    assert abs(mode["f"] - f_line) < 5.0 and mode["abs_z"] < 1.0
    assert np.isnan(sr.loop_modes("R17", {}, 1.25)["f"])  # nothing oscillatory in 3–60 Hz under P-control
