"""Regression tests of the thesis scenarios (SPEC §6) on their key metrics.

Each scenario runs once per module (``runs`` fixture); every run takes well
under 10 s of wall time (≈ 0.05–1.7 s), so none is marked slow — only the
end-to-end report is.

How the tolerances are chosen:

* where theory fixes a number (ratios set by α, equilibrium identities such as
  ĝ_o = W J⁻ᵀ J̄ F_fr + g_o, limits such as F_int → 0 with the exact model), the
  test asserts it tightly, with the tolerance justified next to it;
* where the thesis gives a number that is only "of the same size" (SPEC §6: the
  geometry differs), the test bounds the value within a factor of 2 of what
  cohydra gives today (stated as "measured …"), so that a change of the physics
  or of a controller shows up, while the thesis's own value is in the comment.

docs/reproduction.md (``python -m cohydra.reproduce``) explains every mismatch.
"""

from __future__ import annotations

import cohydra
import numpy as np
import pytest
from cohydra._metrics import true_theta, weight
from cohydra.report import analysis, ch67, driver


@pytest.fixture(scope="module")
def runs():
    """``runs(sid, **overrides)``: the scenario's result, run once per module and argument set."""
    cache: dict[tuple, cohydra.SimResult] = {}

    def get(sid: str, **overrides):
        key = (sid, tuple(sorted((k, repr(v)) for k, v in overrides.items())))
        if key not in cache:
            cache[key] = cohydra.run(sid, progress=False, **overrides)
        return cache[key]

    return get


def _within_factor(value: float, measured: float, factor: float = 2.0) -> bool:
    """|value| within a factor of ``factor`` of |measured| (the same-size band)."""
    return abs(measured) / factor <= abs(value) <= abs(measured) * factor


def _pos_err_mm(res) -> np.ndarray:
    return np.hypot(res["e"][:, 0], res["e"][:, 1]) * 1e3


def _seg(res, label: str) -> dict:
    return next(s for s in res.metrics["segments"] if s["label"] == label)


# --------------------------------------------------------------------------- helpers of the report


def test_object_jacobians_reproduce_the_plants_friction_wrench(runs) -> None:
    # Σ A_iᵀ (J̄ F_fr)_i from q̇ = A Ẋ must equal the core's F_fr_object = W J⁻ᵀ J̄ F_fr (same map, two routes).
    res = runs("R7")
    plant = cohydra.Plant(res.config)
    s = res["state"][-1]
    out = plant.outputs(s)
    A = analysis.object_jacobians(plant, s)
    mine = analysis.joint_to_object(A, (out["Jbar"] * out["F_fr"]).reshape(plant.n_robots, 3))
    np.testing.assert_allclose(mine, out["F_fr_object"], rtol=1e-9, atol=1e-6)


def test_internal_part_recovers_a_held_internal_force() -> None:
    # At rest F_c = J⁻ᵀ(T − G): the internal part of T − G must be the internal force the static state holds.
    plant = cohydra.Plant(cohydra.load_config("magnum").with_changes({"ground.enabled": False}))
    pose, f_int = [1.15, -0.40, 0.05], [120.0, 0.0, -30.0]
    s = plant.static_state(pose, f_int=f_int, on_ground=False)
    out = plant.outputs(s)
    torque = (out["Jbar"] * out["F"]).reshape(plant.n_robots, 3)
    got = analysis.internal_part(plant.config, pose, analysis.object_jacobians(plant, s), torque - analysis.arm_gravity(plant, out["q"]))
    np.testing.assert_allclose(got, f_int, atol=1e-6)
    np.testing.assert_allclose(out["F_int"], f_int, atol=1e-6)


# --------------------------------------------------------------------------- R1, R1t


def test_r1_payload_identified_and_load_shared(runs) -> None:
    res = runs("R1")
    m = res.metrics
    # Without friction the equilibrium of (3.43) has q̃ = 0, hence ĝ_o = g_o exactly: 1 % allows for the
    # finite run (measured 1.00000).
    assert m["g_hat_over_weight"] == pytest.approx(1.0, rel=0.01)
    # Exact model, F_int^d = 0: F_int → 0 (measured < 1e-4 N); 1 N / 1 N m is far below any physical effect.
    assert max(abs(v) for v in m["steady_internal_force_N"]) < 1.0
    # Mirror-symmetric plant, α = (½, ½): equal lifting forces that carry the weight (off the ground).
    lifts = m["final_lift"]
    assert lifts[0] == pytest.approx(lifts[1], rel=1e-3)
    assert sum(lifts) == pytest.approx(weight(res.config), rel=1e-3)
    # Integral action removes the error (measured 6e-5 mm); 0.1 mm is the "reached" bound.
    assert _pos_err_mm(res)[-1] < 0.1


def test_r1_retuned_loop_is_stable_at_the_lifted_target() -> None:
    sc = cohydra.load_scenario("R1")
    lin = analysis.linearize_point(sc, analysis.lifted_equilibrium(sc))
    assert lin is not None and lin.stable


def test_r1t_linearization_matches_spec() -> None:
    # SPEC §4: the thesis gains linearized at the lifted target give ≈ +0.82 ± 2.26j 1/s (within 0.01).
    sc = cohydra.load_scenario("R1t")
    lin = analysis.linearize_point(sc, analysis.lifted_equilibrium(sc))
    assert lin is not None
    top = lin.slowest(1)[0]
    assert top["re"] == pytest.approx(0.82, abs=0.01)
    assert abs(top["im"]) == pytest.approx(2.26, abs=0.01)
    assert not lin.stable


def test_r1t_limit_cycle(runs) -> None:
    res = runs("R1t")
    target_y = res.scenario.targets()[0][1][1]
    overshoot = float(np.max(res["X"][:, 1]) - target_y)
    # SPEC §4 / scenario notes: overshoot ≈ 0.4 m (measured 0.400 m); same-size band.
    assert 0.2 <= overshoot <= 0.8
    # "U saturated about half the time" (measured 56 %).
    frac = res.metrics["saturation_time"] / res.metrics["duration"]
    assert 0.25 <= frac <= 0.75
    # A limit cycle, not a settled lift: the object is still far from the target at the end.
    assert abs(res["e"][-1, 1]) > 0.05


# --------------------------------------------------------------------------- R2, R3


def test_r2_lifting_forces_follow_alpha(runs) -> None:
    m = runs("R2").metrics
    # W†(α) fixes the ratio α¹/α² = 2 (measured 2.0000); the thesis's 523 N / 261 N within 1 %.
    assert m["lift_ratio"] == pytest.approx(2.0, rel=0.02)
    assert m["steady_lift_N"][0] == pytest.approx(523.0, rel=0.01)
    assert m["steady_lift_N"][1] == pytest.approx(261.0, rel=0.01)
    assert m["g_hat_over_weight"] == pytest.approx(1.0, rel=0.01)


def test_r3_every_step_reached(runs) -> None:
    res = runs("R3")
    ends = [s["steady_position_error_mm"] for s in res.metrics["segments"]]
    assert len(ends) == 7
    # "Reached": error at the end of each 10 s step below 5 mm (5 % of the smallest step; measured ≤ 4.3 mm,
    # the residual of K_I = 0.1 1/s, see the report).
    assert max(ends) < 5.0
    # The first step still has K_I = 1 1/s and settles (measured 0.135 mm; bound 2× that).
    assert ends[0] < 0.27
    assert res.metrics["g_hat_over_weight"] == pytest.approx(1.0, rel=0.01)


# --------------------------------------------------------------------------- R4


def test_r4_external_part_of_the_gravity_error_vanishes(runs) -> None:
    res = runs("R4", duration=80.0)
    plant = cohydra.Plant(res.config)
    g = analysis.gravity_error(res, plant)
    # (3.56) at equilibrium: q̃ = 0 ⇒ W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o)) = 0 (thesis Fig. 3.18); R4 converges slowly,
    # at 80 s it is 0.02 N (measured); 1 % of m g is the bound.
    assert np.linalg.norm(g["external"]) < 0.01 * weight(res.config)
    # (5.8) with K_int = 0 at rest: F_int is the internal part of J⁻ᵀ(Ĝ_E − G_m) (identity; 1 %).
    np.testing.assert_allclose(g["internal"][[0, 2]], res["F_int"][-1][[0, 2]], rtol=0.01)


def test_r4_internal_force_size(runs) -> None:
    # The thesis reports ≈ 10 N; here the internal part of Ĝ_E built up during the slow lift gives
    # measured 735 N (f_x) and 261 N m (τ) at 40 s — same-size band around today's values.
    f = runs("R4").metrics["steady_internal_force_N"]
    assert _within_factor(f[0], 735.5)
    assert _within_factor(f[2], 261.0)


def _r4_thesis_gains() -> cohydra.Scenario:
    # The printed Ch. 3.3 gains, explicitly, so the instability tests do not depend on a later retune of R4.toml.
    return cohydra.load_scenario("R4").with_changes(
        {"controller.k_p": 12.0, "controller.gamma": 0.01, "controller.k_f": 40.0, "controller.k_i": 2.0})


def test_r4_thesis_gains_have_a_static_divergence() -> None:
    sc = _r4_thesis_gains()
    stiff = analysis.gravity_stiffness(sc)
    # A constant Ĝ_E has a destabilizing geometric stiffness in x (measured −4310 N/m) that K_p = 12 N m/rad
    # (measured +435 N/m) cannot hold: sym(K) has a negative eigenvalue.
    assert stiff["K_geo"][0, 0] < -stiff["K_pos"][0, 0]
    assert stiff["eig"][0] < 0.0
    # K_p needed for a positive-definite stiffness: measured 120 N m/rad (factor-2 band).
    assert _within_factor(stiff["k_p_min"], 120.0)
    # The linearization at the lifted equilibrium has a real positive eigenvalue (measured +5.28 1/s).
    lin = analysis.linearize_point(sc, analysis.lifted_equilibrium(sc))
    assert lin is not None
    top = lin.slowest(1)[0]
    assert abs(top["im"]) < 1e-6 and _within_factor(top["re"], 5.28)


def test_r4_symmetric_run_hides_the_unstable_mode() -> None:
    sc = _r4_thesis_gains()
    res = cohydra.run(sc, progress=False)
    # Exactly mirror-symmetric: the antisymmetric (x, ψ) mode is never excited.
    assert np.max(np.abs(res["e"][:, 0])) < 1e-9
    shifted = sc.with_changes({"reference.pose": [1.1501, -0.35, 0.0]})
    res = cohydra.run(shifted, progress=False)
    # A 0.1 mm asymmetry diverges: the run stops early or ends far off in x (measured: stops at 13.9 s, 312 mm).
    assert res.metrics.get("stopped") or res.metrics["max_abs_error"]["x"] > 0.01


# --------------------------------------------------------------------------- R5, R6


def test_r5_ptp(runs) -> None:
    res = runs("R5")
    m = res.metrics
    trans = _seg(res, "motion")["max_position_error_mm"]
    # Thesis ≈ 1 mm; measured 0.33 mm — same-size band around the measured value.
    assert _within_factor(trans, 0.329)
    # Position error → 0 (Ch. 4 proof): measured 2e-6 mm at 6 s.
    assert _pos_err_mm(res)[-1] < 0.01
    # SPEC §6: the motion uses ≈ 95 % of the valve opening without saturating (measured 94.3 %).
    assert 0.90 <= m["peak_abs_u"] / res.config["hydraulics"]["u_max"] < 1.0
    # Thesis ≈ 40 N (measured 41.0 N): same-size band around 40 N.
    assert _within_factor(m["steady_internal_force_N"][0], 40.0)
    # (4.36): without force feedback F_int → −V⁺(I − W†W)J⁻ᵀ(H_m q̈ + C_m q̇ + G_m) (identity at zero error; 1 %).
    pred = analysis.arm_dynamics_internal(res, cohydra.Plant(res.config))
    np.testing.assert_allclose(pred[[0, 2]], res["F_int"][-1][[0, 2]], rtol=0.01)
    assert m["lift_ratio"] == pytest.approx(1.0, rel=1e-3)


def test_r6_sinusoid(runs) -> None:
    res = runs("R6")
    start = _seg(res, "start transient")["max_position_error_mm"]
    # Thesis ≈ 3 mm; measured 2.48 mm.
    assert _within_factor(start, 2.48)
    # Thesis < 0.2 mm after the transient; measured 0.32 mm (both segments) — same size.
    for label in ("0.2 Hz", "1 Hz"):
        assert _seg(res, label)["max_position_error_mm"] < 2 * 0.322
    # F_int,x offsets per segment: thesis 20 N / 10 N; measured 14.0 N / 13.3 N (factor-2 band).
    t, fx = res.t, res["F_int"][:, 0]
    for label, measured in (("0.2 Hz", 14.0), ("1 Hz", 13.3)):
        s = _seg(res, label)
        assert _within_factor(float(np.mean(fx[(t >= s["t0"]) & (t < s["t1"])])), measured)
    # (4.36) along the trajectory after the start transient: within 2 N (measured max deviation 1.0 N).
    plant = cohydra.Plant(res.config)
    ks = [k for k in range(0, len(res), 20) if res.t[k] >= 1.0]
    dev = max(abs(analysis.arm_dynamics_internal(res, plant, k)[0] - fx[k]) for k in ks)
    assert dev < 2.0


def test_r5_sampled_1khz_penalty_is_small(runs) -> None:
    # SPEC §4 sampled-data loop: for the Ch. 4 controller 1 kHz ZOH changes the ptp error little
    # (measured 0.95× of continuous); bound 1.5×.
    cont = _seg(runs("R5"), "motion")["max_position_error_mm"]
    res = runs("R5", mode="sampled", period=1e-3, integrator="rk4", dt=1e-4)
    assert _seg(res, "motion")["max_position_error_mm"] < 1.5 * cont


# --------------------------------------------------------------------------- R7


def test_r7_friction_over_estimate_identity(runs) -> None:
    res = runs("R7")
    ident = analysis.friction_identity(res, cohydra.Plant(res.config))
    # Equilibrium of 3.2 with friction: ĝ_o − g_o = W J⁻ᵀ J̄ F_fr (thesis §5.1.2); relative 1e-2
    # (measured 3e-4 at 40 s: the run is still creeping).
    assert ident["rel"] < 1e-2
    m = res.metrics
    assert m["g_hat_over_weight"] > 1.0  # over-estimated
    assert abs(m["steady_internal_force_N"][0]) > 10.0  # F_int ≠ 0 (5.4); measured −327 N
    assert _pos_err_mm(res)[-1] < 1.0  # target reached (measured 0.11 mm)


# --------------------------------------------------------------------------- R8, R8b


def test_r8_internal_force_and_identity(runs) -> None:
    res = runs("R8")
    f = res.metrics["steady_internal_force_N"]
    # Thesis ≈ 240 N; measured 733 N (f_x), 315 N m (τ): same-size band around the measured values.
    assert _within_factor(f[0], 732.9)
    assert _within_factor(f[2], 315.1)
    # (5.8) at (near) rest: F_int = internal part of J⁻ᵀ(Ĝ_E − G_m − J̄F_fr) within 2 % (still creeping at 40 s).
    g = analysis.gravity_error(res, cohydra.Plant(res.config), friction=True)
    np.testing.assert_allclose(g["internal"][[0, 2]], res["F_int"][-1][[0, 2]], rtol=0.02)


def test_r8b_force_feedback_reduces_internal_force(runs) -> None:
    f = runs("R8").metrics["steady_internal_force_N"]
    fb = runs("R8b").metrics["steady_internal_force_N"]
    k_int = float(runs("R8b").scenario.controller["k_int"])
    ratio = abs(f[0] / fb[0])
    # Brief: at least a 5× reduction (thesis 240 N → 10 N = 24×).
    assert ratio >= 5.0 and abs(f[2] / fb[2]) >= 5.0
    # (5.8): F_int = (1 + K_int)⁻¹ × the Ĝ_E error, which barely changes between the runs: measured 21.0 vs 21.
    assert ratio == pytest.approx(1.0 + k_int, rel=0.25)


# --------------------------------------------------------------------------- R9, R9b


def test_r9_runs_away(runs) -> None:
    res = runs("R9")
    m = res.metrics
    stop = m.get("stopped")
    # The run ends when the drifting θ̂ makes M̂ indefinite (measured 1.52 s).
    assert stop is not None and "positive definite" in stop["reason"]
    assert _within_factor(stop["t"], 1.52)
    # Saturation before the stop (measured 58 % of the run).
    assert m["saturation_time"] / m["duration"] > 0.25
    # Internal force built up (measured max 596 N, 1366 N m) with pressures at the supply/relief and
    # cavitation limits (measured 8.42 MPa ≥ P_s, −0.097 MPa).
    assert m["max_abs_internal_force_N"][0] > 596.0 / 2 and m["max_abs_internal_force_N"][2] > 1366.0 / 2
    assert m["p_max"] >= res.config["hydraulics"]["supply_pressure"]
    assert m["p_min"] < 0.1e6
    # Parameter drift: the object-mass estimate (θ index 16) far above the truth (measured 10.4 m_o).
    assert res["theta_hat"][-1, 16] / true_theta(res.config)[16] > 2.0


def test_r9b_force_feedback_smaller_internal_force(runs) -> None:
    a, b = runs("R9"), runs("R9b")
    stop = b.metrics.get("stopped")
    assert stop is not None and stop["t"] > a.metrics["stopped"]["t"]  # K_int 3 delays the stop (2.18 s vs 1.52 s)
    # At R9's stop time the internal force with K_int = 3 is smaller (measured 7.1× in f_x, 3.7× in τ).
    k = int(np.argmin(np.abs(b.t - a.t[-1])))
    assert abs(b["F_int"][k][0]) < abs(a["F_int"][-1][0]) / 2
    assert abs(b["F_int"][k][2]) < abs(a["F_int"][-1][2]) / 2
    # The same drift of the object-mass estimate (measured 5.3 m_o at the stop).
    assert b["theta_hat"][-1, 16] / true_theta(b.config)[16] > 2.0


# --------------------------------------------------------------------------- R10–R15 (Ch. 6–7)


def _fc_corr(res, c: int = 1) -> float:
    return float(np.corrcoef(res["F_fc"][:, c], res["F_fc_hat"][:, c])[0, 1])


def _assert_steady_internal_identity(res) -> None:
    # (6.86)/(7.55) at rest: F_int = −(1+K_int)⁻¹ V⁺(I − W†W) J⁻ᵀ (G_m + J̄(F_fc − F̂_fc)); 1 % of the largest
    # component (measured agreement 0.1 % for DSC, where the filter leaves a small ε̃, 1e-5 for 6.2).
    pred, meas = ch67.steady_internal_prediction(res), res["F_int"][-1]
    np.testing.assert_allclose(pred, meas, atol=0.01 * np.max(np.abs(meas)))


def test_r10_ptp_tracks_and_friction_estimate_follows(runs) -> None:
    res = runs("R10")
    m = res.metrics
    # Thesis: "follows the path closely" (no number); measured motion max 3.33 mm, hold max 0.0054 mm.
    assert _within_factor(_seg(res, "motion")["max_position_error_mm"], 3.33)
    # 6.2 proves e → 0 (Barbalat): measured 2e-6 mm at 6 s.
    assert _pos_err_mm(res)[-1] < 0.01
    # Thesis: internal force ≠ 0 without force feedback; measured (31.1 N, 0, −252 N m).
    assert _within_factor(m["steady_internal_force_N"][0], 31.1)
    assert _within_factor(m["steady_internal_force_N"][2], -251.6)
    _assert_steady_internal_identity(res)
    # F̂_fc follows F_fc for link 2 of robot 1 (Fig. 6.7): measured correlation 0.99994.
    assert _fc_corr(res) > 0.99
    # Touches the valve limit briefly (measured 0.01 s at ≈ 95 % opening); a longer saturation is a change.
    assert m["saturation_time"] <= 0.05
    assert m["lift_ratio"] == pytest.approx(1.0, rel=1e-3)


def test_r11_force_feedback_divides_internal_force(runs) -> None:
    a, b = runs("R10").metrics, runs("R11").metrics
    # (6.86): the steady F_int is divided by 1 + K_int = 4 (measured 4.0004 in f_x and τ); 1 %.
    for j in (0, 2):
        assert a["steady_internal_force_N"][j] / b["steady_internal_force_N"][j] == pytest.approx(4.0, rel=0.01)
    # Thesis ≈ 40 N; measured 7.76 N (the arms' internal weight term is ≈ 4× smaller here, see the report).
    assert _within_factor(b["steady_internal_force_N"][0], 7.76)
    # Lower peak control signals than R10 (measured 9.75 V against 10 V = u_max), no saturation.
    assert b["peak_abs_u"] < a["peak_abs_u"] and b["saturation_time"] == 0.0
    _assert_steady_internal_identity(runs("R11"))


def _sat_after_start(res) -> float:
    t_end = max(s["t1"] for s in res.metrics["segments"] if s["label"] in ("0.2 Hz", "1 Hz"))
    return ch67._window_sat(res, 1.0, t_end)


def test_r12_sinusoid_amplitudes(runs) -> None:
    res = runs("R12")
    # Thesis: 1 Hz amplitude ≈ 0.4 mm; measured 0.337 mm (max over the last period).
    assert _within_factor(_seg(res, "1 Hz")["amplitude_position_error_mm"], 0.337)
    # Not reported by the thesis; measured 0.2 Hz amplitude 1.43 mm (a stick–slip spike at the reversal in its
    # last period), start transient max 4.54 mm.
    assert _within_factor(_seg(res, "0.2 Hz")["amplitude_position_error_mm"], 1.43)
    assert _within_factor(_seg(res, "start transient")["max_position_error_mm"], 4.54)
    # "No saturation": none after the start transient (measured 0.14 s inside the first second).
    assert _sat_after_start(res) == 0.0
    assert res.metrics["lift_ratio"] == pytest.approx(1.0, rel=1e-3)


def test_r13_dsc_ptp(runs) -> None:
    res = runs("R13")
    m = res.metrics
    # Thesis: near-zero steady error; measured 7e-6 mm at 6 s (motion max 0.81 mm).
    assert _pos_err_mm(res)[-1] < 0.01
    assert _within_factor(_seg(res, "motion")["max_position_error_mm"], 0.814)
    # Thesis ≈ 40 N with K_int 3; measured 9.88 N (K_int 0 gives 39.5 N, see below and the report).
    assert _within_factor(m["steady_internal_force_N"][0], 9.88)
    _assert_steady_internal_identity(res)
    assert _fc_corr(res) > 0.99  # Fig. 7.7; measured 0.9999
    assert m["saturation_time"] == 0.0  # measured peak 9.55 V
    # (7.55): K_int 3 divides the K_int 0 internal force by 4 (measured 3.99 in f_x); 2 % (filter residual ε̃).
    f0 = runs("R13", k_int=0.0).metrics["steady_internal_force_N"]
    assert f0[0] / m["steady_internal_force_N"][0] == pytest.approx(4.0, rel=0.02)


def test_r14_uneven_lifting_forces(runs) -> None:
    res = runs("R14")
    m = res.metrics
    lift, w, f_y = m["steady_lift_N"], weight(res.config), m["steady_internal_force_N"][1]
    # In the commanded direction, not exactly 0.6/0.4 (measured 492.5 N / 292.3 N, ratio 1.685 vs 1.5).
    assert lift[0] > lift[1] and m["lift_ratio"] > 1.0
    assert abs(lift[0] / (lift[0] + lift[1]) - 0.6) > 0.01
    # The offset is the vertical internal force: lift_i = α_i m g ∓ F_int,y (W†(α) plus V F_int); 0.5 N.
    assert lift[0] == pytest.approx(0.6 * w - f_y, abs=0.5)
    assert lift[1] == pytest.approx(0.4 * w + f_y, abs=0.5)
    assert _within_factor(f_y, -21.6)
    _assert_steady_internal_identity(res)


def test_r15_dsc_sinusoid(runs) -> None:
    res = runs("R15")
    # Thesis ≈ 1 mm (0.2 Hz) and ≈ 0.2 mm (1 Hz); measured amplitudes 0.632 mm and 0.245 mm.
    assert _within_factor(_seg(res, "0.2 Hz")["amplitude_position_error_mm"], 0.632)
    assert _within_factor(_seg(res, "1 Hz")["amplitude_position_error_mm"], 0.245)
    # Start transient (first second) reported separately: measured 3.30 mm.
    assert _within_factor(_seg(res, "start transient")["max_position_error_mm"], 3.30)
    # No saturation during the sinusoid (measured: one sample at 15.0 s, where the reference stops at full speed).
    assert _sat_after_start(res) == 0.0
    # σ̂1 ends at the projection bound 10× on some cylinder (measured 9.996): estimates stay inside [0.1, 10]×.
    assert 0.1 - 1e-9 <= res.metrics["sigma1_hat_ratio_range"][0] <= res.metrics["sigma1_hat_ratio_range"][1] <= 10 + 1e-9


def test_r15_sampled_1khz_penalty_is_small(runs) -> None:
    # SPEC §4 predicts ≈ 0.6 / 1.7 mm at 1 kHz ZOH with forward-Euler controller states (≈ 10× continuous);
    # that is for exact, non-adapting estimates (tests/test_settle_adaptation.py checks it). With the shipped
    # adaptation, measured here 0.44 / 0.063 mm (0.2 Hz / 1 Hz amplitudes) against 0.63 / 0.245 mm continuous: the
    # estimates this run drifts to happen to give a smaller error than continuous mode's (report: 'What the
    # adaptation does to R15's periodic error'). Bound: not above continuous mode; factor-2 band on the 1 kHz values.
    base = cohydra.load_scenario("R15").with_changes({"simulation.record_every": 1})
    cont = cohydra.run(base, progress=False)
    sc = base.with_changes({"simulation.mode": "sampled", "simulation.period": 1e-3, "simulation.h_max": 1e-3,
                            "simulation.xc_method": "euler"})
    res = cohydra.run(sc, progress=False)
    assert res.metrics.get("stopped") is None
    for label, measured in (("0.2 Hz", 0.442), ("1 Hz", 0.063)):
        amp = _seg(res, label)["amplitude_position_error_mm"]
        assert amp < _seg(cont, label)["amplitude_position_error_mm"]
        assert _within_factor(amp, measured)


def test_ch4_without_friction_compensation_fails_on_the_r10_plant() -> None:
    # The thesis's argument: the Ch. 4 controller (R5 gains) on the F_st 2200 / F_sl 1500 plant does not
    # finish (measured: M̂ indefinite at 1.49 s, 0.82 s saturated, 25 mm error) while 6.2 and DSC do.
    plant = cohydra.load_scenario("R10").to_dict()["plant"]["changes"]
    res = cohydra.run(cohydra.load_scenario("R5").with_changes({"plant.changes": plant}), progress=False)
    stop = res.metrics.get("stopped")
    assert stop is not None and _within_factor(stop["t"], 1.49)
    assert res.metrics["max_abs_error"]["y"] > 0.005


# --------------------------------------------------------------------------- R16–R19 (the rig, Ch. 8)


def test_rig_period_metrics_cover_the_run() -> None:
    from cohydra.report import ch8 as c8

    res = cohydra.run("R16", progress=False)
    p1, p2 = c8.period_metrics(res, 0), c8.period_metrics(res, 1)
    e = np.abs(np.asarray(res["e"])[:, 0]) * 1e3
    f = np.asarray(res["F_int"])[:, 0]
    assert max(p1["max_e"], p2["max_e"]) == pytest.approx(float(e.max()), rel=1e-12)
    assert min(p1["f_min"], p2["f_min"]) == pytest.approx(float(f.min()), rel=1e-12)
    # the adaptation transient and the bursts of Table 8.1's Γ_z = 1 are in period 1: period 2's error is
    # well below it (measured 3.52 / 1.25 mm with Section 8.1's encoder scale errors; the rig section of the
    # report explains why period 2 is not within the thesis's 1 mm)
    assert p2["max_e"] < 0.5 * p1["max_e"] and p1["max_e"] > 1.0


def test_rig_network_delay_sweep_builds_internal_force() -> None:
    # The sweep of the report, two points and one seed: the delayed object position paired with the
    # receiver's own X^d (reference_source = "clock") builds the internal force through the σ̂0
    # adaptation (measured 23 N at 0 samples, 1417 N at 2); with X^d travelling with the position (the
    # shipped "sender") the same delay gives 119 N. An order-of-magnitude effect, so a factor-5 bound.
    from cohydra.report import ch8 as c8

    clock = c8.sweep("network_delay_clock", (0.0, 2.0), seeds=(0,))
    sender = c8.sweep("network_delay", (2.0,), seeds=(0,))
    f0, f2, fs = clock[0]["runs"][0]["f2"], clock[1]["runs"][0]["f2"], sender[0]["runs"][0]["f2"]
    assert f2 > 5 * f0 and f2 > 5 * fs, (f0, f2, fs)


def test_planar_valve_lag_degrades_the_dsc_sinusoid() -> None:
    # The thesis's first open problem: DSC on R15 with a spool lag the controller does not model.
    # Measured 1 Hz amplitudes: 0.245 mm (ideal valve), 1.59 mm (τ = 2 ms).
    from cohydra.report import ch8 as c8

    st = c8.planar_valve_study(("R15",), (0.0, 2.0))["R15"]
    a0, a2 = (r["segments"]["1 Hz"][1] for r in st)
    assert a0 == pytest.approx(0.245, rel=0.15)
    assert a2 > 4 * a0


# --------------------------------------------------------------------------- the report


def test_cli_has_reproduce() -> None:
    from cohydra.cli import build_parser

    args = build_parser().parse_args(["reproduce", "--out", "x", "--no-figures", "--quiet"])
    assert args.command == "reproduce" and args.out == "x" and args.no_figures and args.quiet


@pytest.mark.slow
def test_reproduce_report_without_figures(tmp_path) -> None:
    path = driver.reproduce(tmp_path, figures=False, log=lambda s: None)
    text = path.read_text(encoding="utf-8")
    assert "failed: 0" in text
    for sid in driver.SCENARIOS:
        assert f"## {sid}\n" in text
