# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Reproduction report, Ch. 4–5 (R5–R9b): tracking, and the controllers of Ch. 3–4 with LuGre friction.

Section builders of :mod:`cohydra.report.driver` for R5, R6 (Ch. 4 tracking), R7, R8, R8b (Ch. 3 controllers
with friction, Ch. 5) and R9, R9b (Ch. 4 with friction).
"""

from __future__ import annotations

import numpy as np

from .._metrics import true_theta, weight
from ..plant import Plant
from ..result import SimResult
from .analysis import (arm_dynamics_internal, find_segment, friction_identity, gravity_error, pos_err_mm,
                       sat_fraction, settle_time, static_arm_internal)
from .ch3 import gravity_figure
from .context import Context
from .figures import new_figure, standard_figures
from .format import gains_text, num, vec, wrench
from .model import Check, DIFFERS, Item, MATCHES, NOT_COMPARED, Section, anchor, bound, compare, holds, worst


def sections(ctx: Context) -> list[Section]:
    """The R5, R6, R7, R8, R8b, R9 and R9b sections."""
    return [_r5(ctx), _r6(ctx), _r7(ctx), *_r8(ctx), *_r9(ctx)]


def _r5(ctx: Context) -> Section:
    res = ctx.res("R5")
    m = res.metrics
    motion, hold = find_segment(res, "motion"), find_segment(res, "hold")
    trans = motion["max_position_error_mm"]
    final = float(pos_err_mm(res)[-1])
    f_int = m["steady_internal_force_N"]
    u_max = float(res.config["hydraulics"]["u_max"])
    peak = m["peak_abs_u"] / u_max
    pred = arm_dynamics_internal(res, ctx.plant("R5"))
    sec = Section("R5", "4 (tracking + acceleration observer), ptp 0.3 m, estimates ≥ 50 % off, no force feedback",
                  "transient error ≈ 1 mm → 0; F_int ≈ 40 N",
                  f"transient {num(trans, 2)} mm → {num(final, 2)} mm; F_int,x {num(f_int[0], 2)} N; peak |u| {peak:.0%}")
    sec.items += [
        Item("transient position error", "≈ 1 mm", f"{num(trans, 3)} mm (max during the motion)", compare(trans, 1.0)),
        Item("final error", "→ 0", f"{num(final, 2)} mm at {m['duration']:g} s (hold max {num(hold['max_position_error_mm'], 2)} mm)",
             holds(final < 0.01)),
        Item("internal force (steady)", "≈ 40 N (horizontal)", wrench(f_int), compare(f_int[0], 40.0)),
        Item("F_int against (4.36): −V⁺(I − W†W)J⁻ᵀ(H_m q̈ + C_m q̇ + G_m)", "bounded error (4.37)",
             f"{vec(pred)} predicted, {vec(res['F_int'][-1])} measured at the end",
             holds(all(abs(pred[j] - res["F_int"][-1][j]) < 0.01 * abs(res["F_int"][-1][j]) for j in (0, 2)))),
        Item("peak |u|", "(SPEC §6: ≈ 95 % of the opening)", f"{m['peak_abs_u']:.2f} V = {peak:.1%} of u_max, "
             f"saturated {m['saturation_time']:g} s", NOT_COMPARED),
    ]
    sec.checks += [
        Check("error → 0 (final < 0.01 mm)", final < 0.01, f"{num(final, 2)} mm"),
        Check("lifting forces shared equally (ratio within 0.1 % of 1)", abs(m["lift_ratio"] - 1) < 1e-3,
              f"{m['lift_ratio']:.5f}"),
        Check("final F_int equals (4.36) within 1 % (f_x and τ)",
              all(abs(pred[j] - res["F_int"][-1][j]) < 0.01 * abs(res["F_int"][-1][j]) for j in (0, 2)),
              f"{vec(pred, 4)} vs {vec(res['F_int'][-1], 4)}"),
    ]
    _tracking_figures(ctx, sec, res, "ptp: position and error (thesis Figs 4.2–4.3)",
                      "valve inputs of robot 1 (Fig. 4.4): near the limit at the peak velocity", ("4.5", "4.6", "4.7"))
    sec.notes.append(
        f"The steady internal force is exactly what (4.36) predicts for this controller without force feedback: "
        "the internal part of the arms' own weight (and, while moving, of H_m q̈ + C_m q̇), which T^d = W†(…) does "
        f"not compensate. Its horizontal component, {num(f_int[0], 3)} N, happens to match the thesis's ≈ 40 N; it is "
        "fixed by the arm geometry at the end pose, which differs from the thesis's, so the agreement is partly "
        f"luck. The internal moment ({num(f_int[2], 3)} N m) is far larger, as SPEC §6 warns (the thesis plots only "
        "the horizontal force). The transient error is "
        f"{num(1.0 / trans, 2)}× smaller than the thesis's ≈ 1 mm; K_F, Γ_F, Γ_θ and Γ_φ are not printed in Ch. 4 (the "
        "Ch. 6 values are used, SPEC §4). The error follows Γ_θ: with Γ_θ "
        f"{num(ctx.extra['settle_tracking']['scale_1mm'], 2)}× the Ch. 6 values the run gives the thesis's 1 mm "
        "(see the study below). The error is insensitive to K_F ("
        + ", ".join(f"K_F {kf:g}: {num(v, 3)} mm" for kf, v in ctx.extra["R5_kf"].items())
        + f", against {num(trans, 3)} mm with the Ch. 6 value {num(float(np.atleast_1d(res.scenario.controller['k_f'])[0]), 3)}). "
        "The continuous-mode simulation also removes the sampling penalty, which is small here (see "
        "'Sampled-data penalty').")
    return sec


def _r6(ctx: Context) -> Section:
    res = ctx.res("R6")
    m = res.metrics
    start = find_segment(res, "start transient")
    later = [s for s in m["segments"] if s["label"] not in ("start transient", "hold")]
    later_max = max(s["max_position_error_mm"] for s in later)
    t, fx = res.t, res["F_int"][:, 0]
    stats = []
    for s in later:
        mask = (t >= s["t0"]) & (t < s["t1"])
        stats.append((s["label"], float(np.mean(fx[mask])), float(0.5 * (np.max(fx[mask]) - np.min(fx[mask])))))
    plant = ctx.plant("R6")
    ks = [k for k in range(0, len(res), 5) if res.t[k] >= 1.0]
    pred = np.array([arm_dynamics_internal(res, plant, k) for k in ks])
    dev = float(np.max(np.abs(pred[:, 0] - res["F_int"][ks, 0])))
    center = np.asarray(res.scenario.reference["center"], dtype=np.float64)
    axis = np.asarray(res.scenario.reference.get("axis", [0.0, 1.0, 0.0]), dtype=np.float64)
    amps = [float(a) for a in res.scenario.reference["amplitudes"]]
    quasi = [(a, static_arm_internal(res.config, center - a * axis)[0], static_arm_internal(res.config, center + a * axis)[0])
             for a in amps]
    sec = Section("R6", "4, sinusoid 0.1 m at 0.2 Hz then 0.02 m at 1 Hz", "≈ 3 mm transient, < 0.2 mm after; "
                  "F_int offsets 20 N / 10 N", f"start {num(start['max_position_error_mm'], 2)} mm, after ≤ "
                  f"{num(later_max, 2)} mm; F_int,x offsets {' / '.join(num(o, 2) for _, o, _ in stats)} N")
    sec.items += [
        Item("start transient (first second)", "≈ 3 mm", f"{num(start['max_position_error_mm'], 3)} mm",
             compare(start["max_position_error_mm"], 3.0)),
        Item("error after the transient", "< 0.2 mm", ", ".join(f"{s['label']}: {num(s['max_position_error_mm'], 3)} mm"
                                                                 for s in later), bound(later_max, 0.2)),
        Item("F_int,x offsets (mean per segment)", "20 N / 10 N", " / ".join(f"{num(o, 3)} N" for _, o, _ in stats),
             worst([compare(stats[0][1], 20.0), compare(stats[-1][1], 10.0)])),
        (amplitude := Item("F_int,x amplitudes (half peak-to-peak)", "10 N / 5 N",
                           " / ".join(f"{num(a, 3)} N" for _, _, a in stats),
                           worst([compare(stats[0][2], 10.0), compare(stats[-1][2], 5.0)]))),
        Item("internal moment (steady)", "(not reported)", f"{num(m['steady_internal_force_N'][2], 3)} N m",
             NOT_COMPARED),
        Item("F_int against (4.36) along the trajectory", "bounded error (4.37)",
             f"max |F_int,x − (4.36)| = {num(dev, 2)} N over t ≥ 1 s", holds(dev < 2.0)),
    ]
    sec.checks += [
        Check("F_int,x follows (4.36) within 2 N after the start transient", dev < 2.0, f"max deviation {num(dev, 3)} N"),
    ]
    _tracking_figures(ctx, sec, res, "sinusoid: position and error (thesis Figs 4.8–4.9)",
                      "control signals of robot 1 (Fig. 4.10)", ("4.11", "4.12", "4.13"))
    sec.notes.append(
        f"The start transient (the reference starts at 0.04π m/s, the plant at rest) matches; after it the error "
        f"stays below {num(later_max, 2)} mm, {num(later_max / 0.2, 2)}× the thesis's bound — the same size.")
    # the amplitude the arms' weight alone predicts: half the swing of its internal part between the segment's ends
    pred_amp = [abs(hi - lo) / 2.0 for _, lo, hi in quasi]
    amp = [a for _, _, a in stats]
    sec.body += [f"### {_R6_AMP_HEADING}", "",
                 "The internal force follows (4.36) to within "
                 f"{num(dev, 2)} N: it is the internal part of the arms' own H_m q̈ + C_m q̇ + G_m, which T^d = W†(…) "
                 "does not distribute, not a controller error. Its slow part is the arms' weight: the internal part "
                 "of the arms' static weight alone (the object held still at the segment's extremes) is "
                 + "; ".join(f"{num(lo, 3)} N / {num(hi, 3)} N at ∓{a * 1e3:g} mm from the centre" for a, lo, hi in quasi)
                 + ", so it predicts F_int,x amplitudes of "
                 + " / ".join(f"{num(v, 3)} N" for v in pred_amp)
                 + " against the measured " + " / ".join(f"{num(v, 3)} N" for v in amp)
                 + " (0.2 Hz / 1 Hz; the rest is H_m q̈ + C_m q̇). The size of this swing is set by how the "
                 "arms' weight projects onto internal wrenches along the stroke — the mounting, base positions and "
                 "grasp of SPEC §2, which the thesis does not give — so the thesis's 10 N / 5 N belong to its own "
                 "geometry.", ""]
    if amplitude.agreement == DIFFERS:
        sec.explained_by.append(_R6_AMP_HEADING)  # the study explains the amplitude row, not any other
    return sec


def _tracking_figures(ctx: Context, sec: Section, res: SimResult, position: str, valve_inputs: str,
                      figs: tuple[str, str, str]) -> None:
    """The Ch. 4 tracking runs' figures: position and valve inputs captioned as given, then internal force,
    parameter estimates and lifting forces with their thesis figure numbers ``figs``."""
    internal, estimates, lifting = figs
    standard_figures(ctx, sec, res, ("position", "valve_inputs", "internal_force", "estimates", "lifting_forces"),
                     {"position": position, "valve_inputs": valve_inputs, "internal_force": f"internal force (Fig. {internal})",
                      "estimates": f"parameter estimates (Fig. {estimates})", "lifting_forces": f"lifting forces (Fig. {lifting})"})


def _r7(ctx: Context) -> Section:
    res = ctx.res("R7")
    plant = ctx.plant("R7")
    m = res.metrics
    ident = friction_identity(res, plant)
    final = float(pos_err_mm(res)[-1])
    f_int = m["steady_internal_force_N"]
    sec = Section("R7", "3.2 with LuGre friction (F_sl 900, F_st 1100 N), gains retuned for friction",
                  "target reached; payload over-estimated; F_int ≠ 0",
                  f"error {num(final, 2)} mm; ĝ_o,y/mg = {m['g_hat_over_weight']:.3f}; ĝ_o − g_o = friction wrench "
                  f"within {ident['rel']:.1e}; F_int,x {num(f_int[0], 3)} N")
    sec.items += [
        Item("target reached", "yes (Fig. 5.1)", f"error {num(final, 3)} mm at {m['duration']:g} s", MATCHES),
        Item("payload estimate", "over-estimated: ĝ_o = W J⁻ᵀ J̄ F_fr + g_o",
             f"ĝ_o,y = {num(m['g_hat_final'][1], 4)} N = {m['g_hat_over_weight']:.3f} m g; ĝ_o − g_o = "
             f"{vec(ident['excess'], 4)}, W J⁻ᵀ J̄ F_fr = {vec(ident['friction_wrench'], 4)} "
             f"(relative difference {ident['rel']:.1e})", MATCHES if ident["rel"] < 1e-2 else DIFFERS),
        Item("internal force (steady)", "≠ 0 (Fig. 5.5, (5.4))", wrench(f_int), MATCHES),
    ]
    sec.checks += [
        Check("ĝ_o − g_o equals the friction wrench W J⁻ᵀ J̄ F_fr (relative 1e-2)", ident["rel"] < 1e-2,
              f"{ident['rel']:.2e}"),
        Check("payload over-estimated (ĝ_o,y > m g)", m["g_hat_over_weight"] > 1.0, f"{m['g_hat_over_weight']:.4f}"),
        Check("F_int ≠ 0 (|F_int,x| > 10 N)", abs(f_int[0]) > 10.0, f"{num(f_int[0], 3)} N"),
        Check("target reached (error < 1 mm)", final < 1.0, f"{num(final, 3)} mm"),
    ]
    fig, ax = new_figure(1, height=3.2)
    fr_series = np.array([plant.outputs(res["state"][k], res["u"][k])["F_fr_object"] for k in range(0, len(res), 5)])
    ts = res.t[::5]
    ax[0].plot(res.t, res["g_hat"][:, 1] - weight(res.config), color="tab:orange", label="ĝ_o,y − m g")
    ax[0].plot(ts, fr_series[:, 1], "--", color="k", label="(W J⁻ᵀ J̄ F_fr)_y")
    ax[0].set_ylabel("N")
    ax[0].set_title("payload over-estimate against the friction wrench (equal at the equilibrium)")
    for a in ax:
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    ax[-1].set_xlabel("time (s)")
    fig.suptitle("R7: ĝ_o = W J⁻ᵀ J̄ F_fr + g_o (thesis §5.1.2); the x and ψ components are zero by symmetry")
    sec.figures.append((ctx.save("R7", "friction_identity", fig), "ĝ_o − g_o against the friction wrench"))
    standard_figures(ctx, sec, res, ("position", "valve_inputs", "lifting_forces", "estimates", "internal_force", "friction"),
                     {"position": "position and error (thesis Fig. 5.1)",
                      "valve_inputs": "control signals of robot 1 (Fig. 5.2)",
                      "lifting_forces": "load sharing: the lifting forces of the two robots (Fig. 5.3)",
                      "estimates": "payload estimate (Fig. 5.4)",
                      "internal_force": "internal force (Fig. 5.5)", "friction": "actuator friction forces"})
    sec.notes.append(
        f"Friction holds {num(ident['friction_wrench'][1], 4)} N of the object's weight in the final rest state "
        f"(stiction: each cylinder stops with up to F_st = {res.config['friction']['f_st']:g} N of friction), so the "
        "integrator ĝ_o ends at "
        f"{m['g_hat_over_weight']:.2f} m g — the thesis's equilibrium relation holds to {ident['rel']:.0e}. How "
        "much friction remains locked in depends on the approach, so only the identity (not the size) is "
        "comparable with the thesis, whose gains for this run are not printed ('the best performing gains'; "
        f"ours: {gains_text(res.scenario, ('k_p', 'k_i'))}).")
    sig = ctx.extra.get("conventions", {}).get("signals")
    if sig:
        r7g, r1g = sig["R7 gains"], sig["R1 gains"]
        sec.notes.append(
            "Control signals (Fig. 5.2, \"slightly higher\" than without friction): with the friction switched off "
            f"at fixed gains the RMS |u| of robot 1 is {r1g['none']['rms_u']:.3g} V against {r1g['friction']['rms_u']:.3g} V "
            f"with friction at R1's gains, and {r7g['none']['rms_u']:.3g} V against {r7g['friction']['rms_u']:.3g} V at "
            "R7's (report section \"Conventions\"): "
            + ("whether friction raises the signals depends on the gains."
               if (r1g["friction"]["rms_u"] > r1g["none"]["rms_u"]) != (r7g["friction"]["rms_u"] > r7g["none"]["rms_u"])
               else "the same direction at both gain sets."))
    return sec


def _r8(ctx: Context) -> tuple[Section, Section]:
    res, resb = ctx.res("R8"), ctx.res("R8b")
    plant = ctx.plant("R8")
    m, mb = res.metrics, resb.metrics
    f, fb = m["steady_internal_force_N"], mb["steady_internal_force_N"]
    ratio_x, ratio_t = abs(f[0] / fb[0]), abs(f[2] / fb[2])
    k_int = float(resb.scenario.controller["k_int"])
    ge = gravity_error(res, plant, friction=True)
    long, longb = ctx.extra["R8_long"], ctx.extra["R8b_long"]
    ml, mlb = long.metrics, longb.metrics
    ge_long = gravity_error(long, plant, friction=True)
    final, finalb = float(pos_err_mm(res)[-1]), float(pos_err_mm(resb)[-1])
    sec = Section("R8", "3.3 with LuGre friction, gains of R4, K_int 0", "F_int error ≈ 240 N",
                  f"F_int = {vec(f, 3)}; error {num(final, 2)} mm at {m['duration']:g} s")
    secb = Section("R8b", "as R8 with K_int = 20", "F_int error ≈ 10 N (from ≈ 240 N)",
                   f"F_int = {vec(fb, 3)}; reduction {ratio_x:.1f}× (f_x), {ratio_t:.1f}× (τ); 1 + K_int = {1 + k_int:g}")
    sec.items += [
        Item("internal force error (steady)", "≈ 240 N", wrench(f), compare(f[0], 240.0)),
        Item("W J⁻ᵀ(Ĝ_E − (G_m + J̄F_fr + JᵀW†g_o))", "→ 0 (Fig. 5.9)",
             f"{vec(ge['external'], 2)} at {m['duration']:g} s; {vec(ge_long['external'], 2)} at {ml['duration']:g} s",
             MATCHES if np.linalg.norm(ge_long["external"]) < 0.01 * weight(res.config) else DIFFERS),
        Item("target reached", "yes (Fig. 5.6)", f"error {num(final, 3)} mm at {m['duration']:g} s, "
             f"{num(float(pos_err_mm(long)[-1]), 3)} mm at {ml['duration']:g} s (slow)",
             MATCHES if float(pos_err_mm(long)[-1]) < 1.0 else DIFFERS),
    ]
    secb.items += [
        Item("internal force error (steady)", "≈ 10 N", wrench(fb), compare(fb[0], 10.0)),
        Item("reduction by K_int = 20", "240 N → 10 N (24×)", f"{ratio_x:.1f}× (f_x), {ratio_t:.1f}× (τ); (5.8): "
             f"1 + K_int = {1 + k_int:g}", compare(ratio_x, 24.0)),
        Item("position", "unchanged from R8", f"error {num(finalb, 3)} mm at {mb['duration']:g} s "
             f"(R8: {num(final, 3)} mm), {num(float(pos_err_mm(longb)[-1]), 3)} mm at {mlb['duration']:g} s",
             compare(finalb, final)),
    ]
    secb.checks += [
        Check("K_int = 20 reduces F_int at least 5×", ratio_x >= 5.0 and ratio_t >= 5.0, f"{ratio_x:.2f}×, {ratio_t:.2f}×"),
        Check("reduction within 2 % of 1 + K_int ((5.8), exact at rest)", abs(ratio_x / (1 + k_int) - 1) < 0.02,
              f"{ratio_x:.2f} vs {1 + k_int:g}"),
    ]
    sec.checks += [
        Check("F_int equals the internal part of J⁻ᵀ(Ĝ_E − G_m − J̄F_fr) (5.8) within 2 %",
              abs(ge["internal"][0] - res["F_int"][-1][0]) < 0.02 * abs(res["F_int"][-1][0]),
              f"{num(ge['internal'][0], 4)} N predicted vs {num(res['F_int'][-1][0], 4)} N"),
        Check(f"W J⁻ᵀ(Ĝ_E − …) → 0: below 1 % of m g at {ml['duration']:g} s",
              bool(np.linalg.norm(ge_long["external"]) < 0.01 * weight(res.config)),
              f"|·| = {num(float(np.linalg.norm(ge_long['external'])), 3)} N"),
    ]
    sec.body += [
        "Parts of the internal force at the end (N, N, N m), V⁺(I − W†W) J⁻ᵀ(·) of:", "",
        "| run | F_int measured | Ĝ_E | −G_m (arms) | −J̄F_fr (friction) |", "|---|---|---|---|---|",
        f"| R8, {m['duration']:g} s | {vec(res['F_int'][-1], 3)} | {vec(ge['internal_G_E'], 3)} | "
        f"{vec(ge['internal_arms'], 3)} | {vec(ge['internal_friction'], 3)} |",
        f"| R8, {ml['duration']:g} s | {vec(long['F_int'][-1], 3)} | {vec(ge_long['internal_G_E'], 3)} | "
        f"{vec(ge_long['internal_arms'], 3)} | {vec(ge_long['internal_friction'], 3)} |", "",
        f"Long runs ({ml['duration']:g} s): R8 F_int = {vec(ml['steady_internal_force_N'], 3)}, R8b F_int = "
        f"{vec(mlb['steady_internal_force_N'], 3)}; ratio {abs(ml['steady_internal_force_N'][0] / mlb['steady_internal_force_N'][0]):.1f}×.", "",
    ]
    fig = gravity_figure(res, plant, friction=True, title="R8: Ĝ_E error with friction, external and internal parts")
    sec.figures.append((ctx.save("R8", "gravity_error", fig), "top: W J⁻ᵀ(Ĝ_E − (G_m + J̄F_fr + JᵀW†g_o)) "
                        "(thesis Fig. 5.9); bottom: F_int against the internal part"))
    standard_figures(ctx, sec, res, ("position", "internal_force", "valve_inputs"),
                     {"position": "position and error (thesis Fig. 5.6)", "internal_force": "internal force (Fig. 5.8)",
                      "valve_inputs": "valve inputs of robot 1 (Fig. 5.7)"})
    # R8b: internal force of both runs in one figure
    fig, ax = new_figure(2)
    for row, (k, unit) in enumerate(((0, "N"), (2, "N m"))):
        ax[row].plot(res.t, res["F_int"][:, k], label="R8, K_int = 0")
        ax[row].plot(resb.t, resb["F_int"][:, k], label=f"R8b, K_int = {k_int:g}")
        ax[row].set_ylabel(("F_int,x" if k == 0 else "τ_int") + f" ({unit})")
        ax[row].legend(loc="best", fontsize="small")
        ax[row].grid(True, alpha=0.3)
    ax[-1].set_xlabel("time (s)")
    fig.suptitle("R8 / R8b: internal force without and with internal-force feedback (thesis Figs 5.8, 5.10)")
    secb.figures.append((ctx.save("R8b", "internal_force_compare", fig), "internal force, K_int = 0 against K_int = 20 "
                         "(thesis Fig. 5.10)"))
    standard_figures(ctx, secb, resb, ("internal_force", "position"),
                     {"internal_force": "internal force with K_int = 20 (Fig. 5.10)", "position": "position and error"})
    gb = gravity_error(resb, Plant(resb.config), friction=True)
    sec.notes.append(
        f"**Internal force ≈ {num(f[0] / 240.0, 2)}× the thesis's 240 N — the mechanism of R4.** Friction adds the "
        f"J̄F_fr term of (5.7)–(5.8), but most of the internal force is again the internal part of Ĝ_E that "
        f"(3.56) builds up during the lift (the table above: {num(ge['internal_G_E'][0], 3)} N from Ĝ_E, "
        f"{num(ge['internal_friction'][0], 3)} N from −J̄F_fr, {num(ge['internal_arms'][0], 3)} N from −G_m at "
        f"{m['duration']:g} s). The error stays below 1 mm from t ≈ {num(settle_time(res, 1.0), 3)} s on "
        f"(R4: {num(settle_time(ctx.res('R4'), 1.0), 3)} s); F_int,x is {num(f[0], 3)} N at {m['duration']:g} s and "
        f"{num(ml['steady_internal_force_N'][0], 3)} N at {ml['duration']:g} s. (5.8) holds: F_int is the internal "
        "part of J⁻ᵀ(Ĝ_E − G_m − J̄F_fr)." + _thesis_gain_note(ctx, "R8"))
    secb.notes.append(
        f"(5.8) predicts F_int = (1 + K_int)⁻¹ × (the same Ĝ_E error): the measured reduction {ratio_x:.1f}× is "
        f"1 + K_int = {1 + k_int:g} to within {abs(ratio_x / (1 + k_int) - 1):.1%}, and the thesis's 240 N → 10 N is 24×. "
        f"The absolute value is {num(fb[0] / 10.0, 2)}× the thesis's because R8's is (see R8). The internal part "
        f"of the Ĝ_E error in R8b is {vec(gb['internal'], 3)}, (1 + K_int) F_int = {vec(np.asarray(fb) * (1 + k_int), 3)}."
        + _thesis_gain_note(ctx, "R8b"))
    return sec, secb


def _thesis_gain_note(ctx: Context, sid: str) -> str:
    """A sentence on ``sid`` run with the thesis's 3.3 gains (from the stability section), or ''."""
    st = ctx.extra.get("stability")
    if st is None or f"{sid} thesis long" not in st["runs"]:
        return ""
    from .settle_stability import HEADING, SAME_REL, STABLE_TOL

    r, sh = st["runs"][f"{sid} thesis long"], st["runs"][f"{sid} shipped"]
    lin_ok = st["sweeps"][("3.3 LuGre", "N m/rad")][st["grid"].index(st["shipped_k_damp"])] <= STABLE_TOL
    shifts_ok = all(v["converged"] for k, v in st["runs"].items() if k.startswith("R8 thesis shift"))
    same = r["converged"] and abs(r["F_int"][0] - sh["F_int"][0]) <= SAME_REL * abs(sh["F_int"][0])
    return (" With the thesis's own gains"
            + (", which are stable on this LuGre plant (linearization at rest and shifted targets)" if lin_ok and shifts_ok else "")
            + f" (section \"{HEADING}\"), the run {'converges' if r['converged'] else 'does not converge'} (error "
            f"{num(r['err_mm'], 2)} mm at {r['t_end']:g} s); F_int,x = {num(r['F_int'][0], 3)} N against "
            f"{num(sh['F_int'][0], 3)} N shipped" + (f" (within {SAME_REL:.0%}): the retune is not the cause of the "
                                                    "internal force." if same else "."))


def _r9(ctx: Context) -> tuple[Section, Section]:
    out = []
    ref = ctx.res("R9")
    for sid in ("R9", "R9b"):
        res = ctx.res(sid)
        m = res.metrics
        stop = m.get("stopped") or {}
        th = res["theta_hat"]
        truth = true_theta(res.config)
        ratio = th[-1, : truth.size] / truth
        neg = int(np.argmin(ratio))
        n_rob = res.config.n_robots

        def both(k: int, ratio: np.ndarray = ratio, n_rob: int = n_rob) -> bool:
            """Whether parameter k is a link parameter with the same ratio for both (mirrored) robots."""
            return n_rob == 2 and k < 16 and abs(ratio[k % 8] - ratio[k % 8 + 8]) < 1e-6 * abs(ratio[k % 8])
        names = [f"θ{k}" for k in range(truth.size)]
        labels = ("I1+m1a1²", "I2+m2a2²", "I3+m3a3²", "m2", "m3", "m1a1", "m2a2", "m3a3")
        n = res.config.n_robots
        for i in range(n):
            for j, lab in enumerate(labels):
                names[8 * i + j] = f"robot {i + 1} {lab}"
        if both(neg):
            names[neg] = f"{labels[neg % 8]} (both robots)"
        big = int(np.argmax(ratio))
        if both(big):
            names[big] = f"{labels[big % 8]} (both robots)"
        names[8 * n], names[8 * n + 1] = "object mass m_o", "object inertia I_o"
        f_max = m["max_abs_internal_force_N"]
        f_end = res["F_int"][-1]
        sat = sat_fraction(res)
        hyd = res.config["hydraulics"]
        k_int = float(res.scenario.controller["k_int"])
        e_end = float(pos_err_mm(res)[-1])
        sec = Section(sid, "4 with LuGre friction, ptp as R5" + (f", K_int {k_int:g}" if k_int else ", no force feedback"),
                      "internal force runs away (saturation)" if sid == "R9" else
                      "smaller F_int, large steady position error",
                      f"stops at {stop.get('t', float('nan')):.2f} s (M̂ indefinite); F_int {vec(f_end, 3)}; "
                      f"saturated {sat:.0%}")
        # the thesis's statements, judged from the run: R9 runs away (the run ends at the limits: stopped with the
        # valves saturated), R9b reaches a steady state (the run finishes) with a large error (> 1 mm at the end)
        limits = sat > 0.25 or m["p_min"] <= hyd["p_cav"] + 0.05 * hyd["supply_pressure"] \
            or m["p_max"] >= hyd["p_relief"] - 0.05 * hyd["supply_pressure"]
        steady_large = not stop and e_end > 1.0
        sec.items += [
            Item("run", "runs away" if sid == "R9" else "steady state with a large error",
                 f"stopped at t = {num(stop.get('t'), 3)} s: {stop.get('reason', 'did not stop')}",
                 holds(bool(stop) and limits) if sid == "R9" else holds(steady_large)),
            Item("internal force at the stop", "built up until the limits" if sid == "R9" else "smaller than R9",
                 f"{wrench(f_end)} (max |·| {num(f_max[0], 3)} N, {num(f_max[2], 3)} N m)",
                 holds(limits) if sid == "R9" else holds(abs(f_end[0]) < abs(ref["F_int"][-1][0]))),
            Item("valve saturation / pressures", "limits reached", f"saturated {m['saturation_time']:.2f} s of "
                 f"{m['duration']:.2f} s ({sat:.0%}); pressures {m['p_min'] / 1e6:.2f}–{m['p_max'] / 1e6:.2f} MPa "
                 f"(P_s {hyd['supply_pressure'] / 1e6:.2f}, floor {hyd['p_cav'] / 1e6:.2f}, relief "
                 f"{hyd['p_relief'] / 1e6:.2f} MPa)", holds(limits)),
            Item("position error at the stop", "—" if sid == "R9" else "large (steady state)", f"{num(e_end, 3)} mm",
                 NOT_COMPARED if sid == "R9" else holds(steady_large)),
        ]
        sec.checks.append(Check("valves saturated before the stop (> 25 % of the run)", sat > 0.25, f"{sat:.0%}"))
        sec.body += [f"Parameter estimates at the stop (θ̂/θ): object mass {ratio[8 * n]:.2f}, object inertia "
                     f"{ratio[8 * n + 1]:.2f}; most negative: {names[neg]} {ratio[neg]:.1f}; largest: "
                     f"{names[big]} {np.max(ratio):.1f}. Friction at the stop: "
                     f"{', '.join(num(v, 3) for v in res['F_fr'][-1])} N per cylinder (F_sl = "
                     f"{res.config['friction']['f_sl']:g} N).", ""]
        if sid == "R9b":
            k_same = int(np.argmin(np.abs(res.t - ref.t[-1])))
            f_same, f_ref = res["F_int"][k_same], ref["F_int"][-1]
            sec.items.append(Item(f"internal force at R9's stop time (t = {ref.t[-1]:.2f} s)", "smaller than R9",
                                  f"{vec(f_same)} against R9's {vec(f_ref)} "
                                  f"({abs(f_ref[0] / f_same[0]):.1f}× in f_x, {abs(f_ref[2] / f_same[2]):.1f}× in τ)",
                                  MATCHES if abs(f_same[0]) < abs(f_ref[0]) and abs(f_same[2]) < abs(f_ref[2]) else DIFFERS))
            sec.checks.append(Check("K_int 3: smaller internal force than R9 at the same time (f_x and τ)",
                                    abs(f_same[0]) < abs(f_ref[0]) and abs(f_same[2]) < abs(f_ref[2]),
                                    f"{vec(f_same)} vs {vec(f_ref)}"))
            sec.items += _r9b_projection_items(ctx)
        figs = ("position", "internal_force", "valve_inputs", "estimates", "pressures") if sid == "R9" else \
            ("position", "internal_force", "estimates", "valve_inputs")
        standard_figures(ctx, sec, res, figs,
                         {"position": "position and error (thesis Figs 5.11, 5.14)",
                          "internal_force": "internal force (Figs 5.12, 5.13)", "valve_inputs": "valve inputs of robot 1",
                          "estimates": "parameter estimates: θ̂ drifts (object mass, link inertias)",
                          "pressures": "chamber pressures at the supply, relief and cavitation limits"})
        mo = th[:, 8 * n] / truth[8 * n]
        t_double = float(res.t[int(np.argmax(mo >= 1.0))]) if np.any(mo >= 1.0) else float("nan")
        sec.notes.append(
            f"The run ends early: at t = {num(stop.get('t'), 3)} s the estimated inertia matrix M̂(θ̂) is no longer "
            f"positive definite, so the controller (4.8) is undefined and the core stops. The cause is parameter "
            "drift: the Ch. 4 adaptation laws as printed have no projection, and the unmodelled friction (≈ F_sl per "
            "cylinder once sliding) is a persistent disturbance the gradient laws try to explain with θ̂. The "
            f"object-mass estimate starts at 0.5 m_o, passes the true mass at t ≈ {num(t_double, 2)} s and reaches "
            f"{ratio[8 * n]:.1f} m_o (friction against the upward motion looks like extra payload, as in R7); "
            f"{names[neg]} goes negative ({ratio[neg]:.1f}×), which makes M̂ indefinite. "
            + ("Before the stop the internal force runs away and the valves saturate with chamber pressures at the "
               "supply/relief and cavitation limits — the thesis's 'the robots lost their capability to do the job'. "
               f"The acceleration observer diverges with the estimates (max |X − X̂| "
               f"{num(m.get('max_observer_error_mm'), 3)} mm)."
               if sid == "R9" else
               f"Internal-force feedback K_int = 3 reduces the internal force (at R9's stop time F_int,x "
               f"{num(res['F_int'][int(np.argmin(np.abs(res.t - ref.t[-1])))][0], 3)} N against R9's "
               f"{num(ref['F_int'][-1][0], 3)} N) and delays the stop to {num(stop.get('t'), 3)} s, but the same "
               "drift ends the run before a steady state, so the thesis's 'large steady-state error' cannot be "
               "observed without a bound on the estimates."))
        sec.notes.append(_r9_projection_note(ctx, sid))
        out.append(sec)
    return out[0], out[1]


def _r9b_projection_items(ctx: Context) -> list[Item]:
    """R9b rows from the runs with the projection (7.10) (none if those runs were not made)."""
    proj = (ctx.extra.get("internal") or {}).get("projection")
    if not proj:
        return []
    from .settle_internal import r9b_verdict
    from .settle_internal_runs import R9B_LONG_S, outcome

    v = r9b_verdict(proj)
    return [
        Item("with the projection (7.10) (extra run): run and position error", "steady state with a large error",
             f"{outcome(proj['R9b_proj'])}; error peaks at {num(v['peak'], 3)} mm (t = {num(v['t_peak'], 3)} s), "
             f"{num(v['final'], 2)} mm at 6 s, {num(v['final_long'], 2)} mm at {num(R9B_LONG_S, 3)} s",
             MATCHES if v["r9b_finished"] and v["steady_large"] else DIFFERS),
        Item("with the projection: max |F_int,x| up to R9's stop (R9 with the projection too)", "smaller than R9",
             f"{num(v['f9b'], 3)} N against {num(v['f9'], 3)} N (R9 stops at {num(v['t9'], 3)} s)",
             MATCHES if v["smaller"] else DIFFERS),
    ]


def _r9_projection_note(ctx: Context, sid: str) -> str:
    """The R9/R9b note sentence on the projection (7.10), linking the section that runs it."""
    from .settle_internal import HEADING_ESTIMATES
    from .settle_internal_runs import outcome

    link = f"[{HEADING_ESTIMATES}](#{anchor(HEADING_ESTIMATES)})"
    proj = (ctx.extra.get("internal") or {}).get("projection")
    if not proj:
        return f"The runs with the projection (7.10) are in {link}."
    r = proj[f"{sid}_proj"]
    text = (f"With the discontinuous projection (7.10) on the Ch. 4 laws (`controller.projection = true`, bounds "
            f"[0.1, 10] × nominal; {link}) {sid} {outcome(r)}")
    if "max_error_mm" not in r:
        return text + "."
    if r.get("stopped"):
        return text + f", the error reaching {num(r['max_error_mm'], 3)} mm by then."
    text += f", with a max error of {num(r['max_error_mm'], 3)} mm and {num(r['final_error_mm'], 2)} mm at the end."
    if sid == "R9b":
        from .settle_internal import r9b_verdict

        v = r9b_verdict(proj)
        text += (" Against R9 with the projection, the internal force is "
                 + ("smaller, as the thesis says" if v["smaller"] else "not smaller")
                 + "; the thesis's 'large steady-state position error' "
                 + ("is reproduced." if v["steady_large"] else
                    f"is not: the error is a transient (peak {num(v['peak'], 3)} mm) that converges "
                    f"({num(v['final_long'], 2)} mm at the end of a longer run)."))
    return text


_R6_AMP_HEADING = "R6: the internal-force amplitude is the arms' weight along the stroke"
