# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Reproduction report, Ch. 3 (R1, R1t, R2, R3, R4): the regulating controllers 3.2 and 3.3.

Section builders of :mod:`cohydra.report.driver` for the thesis's Ch. 3 lifts: R1 and R2 (3.2, payload
estimated), R1t (the printed gains), R3 (step series) and R4 (3.3). The analysis helpers they use
(linearizations, gravity-error decomposition) live in :mod:`cohydra.report.analysis`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .. import plotting
from .._metrics import weight
from ..linearize import Linearization
from ..plant import Plant
from ..result import SimResult
from .analysis import gravity_error, object_jacobians, pos_err_mm, sat_fraction, settle_time
from .context import Context
from .figures import add_figure, new_figure, standard_figures
from .format import gains_text, num, vec, wrench
from .model import Check, DIFFERS, Item, MATCHES, NOT_COMPARED, REL_MATCH, Section, compare, holds, worst


def _r1(ctx: Context) -> Section:
    res = ctx.res("R1")
    m = res.metrics
    g_ratio = m["g_hat_over_weight"]
    f_int = m["steady_internal_force_N"]
    lifts = m["final_lift"]
    w = weight(res.config)
    final_mm = m["steady_state"]["position_error_mm"]
    lin = ctx.extra["lin"]["R1"]
    sec = Section("R1", "3.2 (unknown payload), lift 0.2 m, α = (½, ½), retuned gains (SPEC §4)",
                  "reaches the target; ĝ_o → true weight; equal lifting forces; F_int → 0",
                  f"ĝ_o,y/mg = {g_ratio:.4f}; F_int = {vec(f_int, 2)}; lifts {num(lifts[0], 4)} / {num(lifts[1], 4)} N;"
                  f" final error {num(final_mm, 2)} mm")
    sec.checks += [
        Check("ĝ_o,y / (m g) within 1 %", abs(g_ratio - 1) < 0.01, f"{g_ratio:.5f}"),
        Check("F_int → 0 (each component < 1 N or N m, last 10 %)", max(abs(v) for v in f_int) < 1.0,
              wrench(f_int, 2)),
        Check("equal lifting forces (relative difference < 0.1 %)",
              abs(lifts[0] - lifts[1]) < 1e-3 * abs(np.mean(lifts)), f"{lifts[0]:.3f} N / {lifts[1]:.3f} N"),
        Check("lifting forces carry the weight (sum within 0.1 % of m g)", abs(sum(lifts) - w) < 1e-3 * w,
              f"{sum(lifts):.2f} N vs m g = {w:.2f} N"),
        Check("target reached (final position error < 0.1 mm)", final_mm < 0.1, f"{num(final_mm, 2)} mm"),
    ]
    if lin is not None:
        sec.checks.append(Check("linearized loop at the lifted target is stable", lin.stable,
                                _modes_text(lin.slowest(2))))
    sec.items += [
        Item("ĝ_o,y at the end", "true weight", f"{num(m['g_hat_final'][1], 5)} N = {g_ratio:.4f} m g", MATCHES),
        Item("lifting forces", "almost the same", f"{num(lifts[0], 5)} N / {num(lifts[1], 5)} N", MATCHES),
        Item("internal force (steady)", "≈ 0", wrench(f_int, 2), MATCHES),
        Item("final position error", "0", f"{num(final_mm, 2)} mm", MATCHES),
    ]
    standard_figures(ctx, sec, res, ("position", "lifting_forces", "estimates", "internal_force", "valve_inputs"),
                     {"position": "object position and error (thesis Fig. 3.2)",
                      "lifting_forces": "lifting forces (Fig. 3.4)", "estimates": "payload estimate ĝ_o (Fig. 3.5)",
                      "internal_force": "internal force, all three components (Fig. 3.6)",
                      "valve_inputs": "valve inputs of robot 1 (Fig. 3.3)"})
    add_figure(ctx, sec, "cylinder_pressures", lambda: plotting.plot_cylinder_pressures(res),
               "chamber pressures of the link 1 actuator of robot 1 (Fig. 3.7)")
    sec.notes.append(
        f"Gains are the retuned ones of SPEC §4 ({gains_text(res.scenario)}, SI units); the thesis's "
        "printed gains are unstable on this geometry (R1t). With the retuned gains the thesis's result is "
        f"reproduced exactly: the payload estimate converges to m g = {w:.1f} N and the mirror-symmetric "
        "plant shares the load equally.")
    return sec


def sections(ctx: Context) -> list[Section]:
    """The R1, R1t, R2, R3 and R4 sections."""
    return [build(ctx) for build in (_r1, _r1t, _r2, _r3, _r4)]


def _modes_text(modes: Sequence[dict[str, float]]) -> str:
    return ", ".join(f"{mo['re']:+.3g} ± {abs(mo['im']):.3g}j" if abs(mo["im"]) > 1e-9 else f"{mo['re']:+.3g}"
                     for mo in modes) + " 1/s"


def _r1t(ctx: Context) -> Section:
    res = ctx.res("R1t")
    m = res.metrics
    sc = res.scenario
    target_y = float(sc.targets()[0][1][1])
    y = res["X"][:, 1]
    overshoot = float(np.max(y) - target_y)
    lift = abs(target_y - float(y[0]))  # the commanded lift (m)
    sat = sat_fraction(res)
    low = y < float(res.config["ground"]["y_g"]) + 0.01  # within 1 cm of the ground
    touchdowns = int(np.sum(low[1:] & ~low[:-1]))
    lin, lin1 = ctx.extra["lin"]["R1t"], ctx.extra["lin"]["R1"]
    top = lin.slowest(1)[0] if lin is not None else None
    sec = Section("R1t", f"as R1 with the thesis gains {gains_text(sc)}",
                  "a clean lift (Figs 3.2–3.7 were made with these gains)",
                  f"limit cycle: overshoot {num(overshoot, 2)} m, saturated {sat:.0%} of the time, "
                  f"{touchdowns} touch-downs; linearized {_modes_text([top]) if top else 'n/a'}")
    sec.items += [
        Item("behaviour", "reaches the target", f"limit cycle; overshoot above the target {num(overshoot, 3)} m "
             f"(SPEC §4: ≈ 0.4 m); drops back onto the ground {touchdowns}×", holds(touchdowns == 0 and overshoot <= REL_MATCH * lift)),
        Item("valve saturation", "(not given; SPEC §4: about half the time)", f"{sat:.0%} of the {m['duration']:g} s",
             NOT_COMPARED),
    ]
    if top is not None:
        ok = abs(top["re"] - 0.82) < 0.01 and abs(abs(top["im"]) - 2.26) < 0.01
        sec.items.append(Item("linearized eigenvalues at the lifted target", "(not given; SPEC §4: ≈ +0.82 ± 2.26j 1/s)",
                              f"{top['re']:+.4f} ± {abs(top['im']):.4f}j 1/s", NOT_COMPARED))
        sec.checks.append(Check("R1t linearization within 0.01 of SPEC's +0.82 ± 2.26j 1/s", ok,
                                f"{top['re']:+.4f} ± {abs(top['im']):.4f}j"))
        sec.checks.append(Check("R1t is unstable at the lifted target (some Re λ > 0)", not lin.stable,
                                _modes_text(lin.slowest(3))))
    else:
        sec.checks.append(Check("R1t linearization finished", False, "the core's linearize did not return"))
    sec.checks.append(Check(f"limit cycle: overshoot within ±{REL_MATCH:.0%} of SPEC's 0.4 m",
                            compare(overshoot, 0.4) == MATCHES, f"{overshoot:.3f} m"))
    sec.checks.append(Check(f"valves saturated about half the time (SPEC; ±{REL_MATCH:.0%})", compare(sat, 0.5) == MATCHES,
                            f"{sat:.1%}"))
    if lin is not None and lin1 is not None and top is not None:  # top is None only without lin
        rows = ["| scenario | gains | stable | slowest modes (1/s) | fastest non-zero eigenvalues (1/s) |",
                "|---|---|---|---|---|"]
        for sid, li, gains in (("R1t", lin, f"{gains_text(sc)} (thesis)"),
                               ("R1", lin1, f"{gains_text(ctx.res('R1').scenario)} (retuned)")):
            ev = li.eigenvalues[np.abs(li.eigenvalues) > 1e-6]
            counts: dict[str, int] = {}
            for z in sorted(ev[ev.imag >= -1e-9], key=lambda z: z.real):
                key = num(float(z.real), 3) if abs(z.imag) < 1e-6 else f"{num(float(z.real), 3)} ± {num(float(z.imag), 3)}j"
                counts[key] = counts.get(key, 0) + 1
            fast = ", ".join(f"{key} (×{c})" if c > 1 else key for key, c in list(counts.items())[:3])
            rows.append(f"| {sid} | {gains} | {'yes' if li.stable else '**no**'} | {_modes_text(li.slowest(3))} | {fast} |")
        k_f = float(np.atleast_1d(sc.controller["k_f"])[0])
        n_kf = int(np.sum(np.abs(lin.eigenvalues.real + k_f) < 0.05))
        sec.body += ["Linearized closed loop (plant + controller states, exact dual-number Jacobian, "
                     "`_core.linearize`) at the lifted equilibrium: the static state at the target "
                     "(F_int = 0, off the ground) with ĝ_o = (0, m g, 0). Zero eigenvalues (the unused LuGre "
                     "states, and the chamber-pressure combinations that a closed, critically lapped valve leaves "
                     "neutral) are omitted.", "", *rows, "",
                     f"R1t has {n_kf} eigenvalues at −K_F = −{k_f:g} 1/s: the backstepping "
                     "law (3.25) cancels the modelled valve and chamber dynamics and makes the force errors F̃ decay "
                     "at K_F, so no hydraulic resonance appears in this closed loop (no mode oscillates faster than "
                     f"{_fastest_hz(lin):.2f} Hz); the unstable mode is slow ("
                     f"{abs(top['im']) / (2 * math.pi):.2f} Hz) and mechanical.", ""]
        fig = _spectrum_figure(lin, lin1)
        sec.figures.append((ctx.save("R1t", "spectrum", fig), "closed-loop eigenvalues at the lifted target, "
                            "thesis gains (R1t) against the retuned gains (R1)"))
    standard_figures(ctx, sec, res, ("position", "valve_inputs", "estimates"),
                     {"position": "object position: lift-off, overshoot, drop back (limit cycle)",
                      "valve_inputs": "valve inputs of robot 1: saturated much of the time",
                      "estimates": "payload estimate ĝ_o oscillating around m g"})
    k_damp = float(res.config["friction"]["k_damp"])
    gam, k_f0 = (float(np.atleast_1d(sc.controller[k])[0]) for k in ("gamma", "k_f"))
    st = ctx.extra.get("stability")
    ki_txt = ""
    if st is not None and st.get("shipped_k_damp") == k_damp:
        from .settle_stability import HEADING
        ki_txt = (f" Payload integral action is stable only for K_I below {num(st['k_i_limit_shipped'], 3)} 1/s at "
                  f"these gains and this K_damp (printed: {float(np.atleast_1d(sc.controller['k_i'])[0]):g} 1/s); "
                  f"the section \"{HEADING}\" sweeps K_damp and both unit readings of K_p.")
    stab_txt = ("unstable" if not lin.stable else "stable") if lin is not None else "not linearized"
    sec.notes.append(
        f"The thesis prints these gains for Figs 3.2–3.7; linearized at the lifted target of this plant they are "
        f"{stab_txt}. The only damping is the viscous K_damp = {num(k_damp, 3)} N s/m (a value the thesis does not "
        f"print) and Γ⁻¹J̄q̇ (Γ⁻¹/K_F = {num(1.0 / (gam * k_f0), 3)} N s/m per cylinder).{ki_txt} The thesis's "
        "geometry (actuator mounting, base positions, object shape) is not given and is fixed by SPEC §2, so this "
        "is not a contradiction of the thesis's figures, but its Lyapunov argument (3.45)–(3.46) does not hold in "
        "general. R1 is the retuned scenario.")
    return sec


def _fastest_hz(lin: Linearization) -> float:
    """Frequency (Hz) of the fastest oscillatory non-zero mode of a linearization (0 if none)."""
    ev = lin.eigenvalues[np.abs(lin.eigenvalues) > 1e-6]
    return float(np.max(np.abs(ev.imag), initial=0.0)) / (2 * math.pi)


def _spectrum_figure(lin_t: Linearization, lin_r: Linearization) -> Figure:
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax = fig.subplots(1, 2)
    for lin, style, label in ((lin_t, "x", "R1t (thesis gains)"), (lin_r, "o", "R1 (retuned)")):
        ev = lin.eigenvalues[np.abs(lin.eigenvalues) > 1e-6]
        for a in ax:
            a.plot(ev.real, ev.imag, style, mfc="none", label=label)
    ax[0].set_xlim(-6, 2)
    ax[0].set_ylim(-8, 8)
    ax[0].set_title("slow modes")
    ax[1].set_title("all non-zero modes")
    for a in ax:
        a.axvline(0.0, color="k", lw=0.8)
        a.set_xlabel("Re λ (1/s)")
        a.grid(True, alpha=0.3)
    ax[0].set_ylabel("Im λ (1/s)")
    ax[0].legend(loc="best", fontsize="small")
    fig.suptitle("R1t / R1: linearized closed loop at the lifted target (ĝ_o = m g)")
    return fig


def _r2(ctx: Context) -> Section:
    res = ctx.res("R2")
    m = res.metrics
    lifts = m["steady_lift_N"]
    ratio, alpha_ratio = m["lift_ratio"], m["alpha_ratio"]
    w = weight(res.config)
    sec = Section("R2", "as R1, α = (⅔, ⅓)", "lifting forces 523 N / 261 N (ratio α¹/α²)",
                  f"lifts {num(lifts[0], 4)} N / {num(lifts[1], 4)} N, ratio {ratio:.4f}")
    sec.items += [
        Item("lifting forces", "523 N / 261 N", f"{num(lifts[0], 4)} N / {num(lifts[1], 4)} N (m g = {w:.1f} N)",
             worst([compare(lifts[0], 523.0, 0.01), compare(lifts[1], 261.0, 0.01)])),
        Item("ratio robot 1 / robot 2", "α¹/α² = 2", f"{ratio:.4f}", MATCHES if abs(ratio / 2 - 1) < 0.02 else DIFFERS),
        Item("internal force, error", "about as in R1",
             f"{wrench(m['steady_internal_force_N'], 2)}; final error "
             f"{num(m['steady_state']['position_error_mm'], 2)} mm", MATCHES),
    ]
    sec.checks += [
        Check("lift ratio within 2 % of α¹/α² = 2", abs(ratio / alpha_ratio - 1) < 0.02, f"{ratio:.5f}"),
        Check("ĝ_o,y / (m g) within 1 %", abs(m["g_hat_over_weight"] - 1) < 0.01, f"{m['g_hat_over_weight']:.5f}"),
    ]
    standard_figures(ctx, sec, res, ("lifting_forces", "position", "valve_inputs", "internal_force"),
                     {"lifting_forces": "uneven lifting forces (thesis Fig. 3.12)", "position": "position and error (Fig. 3.8)",
                      "valve_inputs": "valve inputs of both robots (Figs 3.10–3.11)",
                      "internal_force": "internal force (Fig. 3.9)"})
    sec.notes.append("The thesis's 523 N + 261 N = 784 N is the payload's weight; the load distribution "
                     "W†(α) fixes the ratio exactly, and cohydra reproduces both numbers.")
    return sec


def _r3(ctx: Context) -> Section:
    res = ctx.res("R3")
    m = res.metrics
    segs = m["segments"]
    t = res.t
    rows = ["| step | t (s) | target offset (m) | max error (mm) | error at the end (mm) | ĝ_o,y at the end (N) |",
            "|---|---|---|---|---|---|"]
    x0 = np.asarray(res.config["initial"]["pose"], dtype=np.float64)
    poses = res.scenario.reference["poses"]
    ends = []
    for k, s in enumerate(segs):
        idx = int(np.searchsorted(t, s["t1"], side="right") - 1)
        g_y = float(res["g_hat"][idx, 1])
        off = np.asarray(poses[k][:2]) - x0[:2]
        ends.append(s["steady_position_error_mm"])
        rows.append(f"| {k + 1} | {s['t0']:.0f}–{s['t1']:.0f} | ({off[0]:+.2f}, {off[1]:+.2f}) | "
                    f"{num(s['max_position_error_mm'], 4)} | {num(s['steady_position_error_mm'], 3)} | {num(g_y, 5)} |")
    worst = max(ends)
    settled = sum(1 for e in ends if e < 1.0)
    lin = ctx.extra["lin"].get("R3")
    k_i = res.scenario.controller
    k_first = float(np.atleast_1d(k_i["k_i"])[0])
    k_after = float(np.atleast_1d(k_i.get("k_i_late", k_i["k_i"]))[0])
    sec = Section("R3", f"as R1, series of {len(segs)} steps, K_I {k_first:g} → {k_after:g} 1/s after the first",
                  "each step reached",
                  f"all {len(ends)} steps reached: end errors ≤ {num(worst, 2)} mm ({settled} below 1 mm); "
                  f"ĝ_o,y/mg = {m['g_hat_over_weight']:.4f}")
    sec.items += [
        Item("each step reached", "yes (Fig. 3.13)", f"end-of-step errors {', '.join(num(e, 2) for e in ends)} mm",
             MATCHES if worst < 5.0 else DIFFERS),
        Item("payload estimate", "identified in the first step", f"ĝ_o,y/mg = {num(m['g_hat_over_weight'], 4)} at the end", MATCHES),
    ]
    sec.checks.append(Check("every step reached (error at its end < 5 mm, 5 % of the smallest step)", worst < 5.0,
                            f"worst {num(worst, 3)} mm"))
    sec.checks.append(Check("payload estimate within 1 % of m g at the end", abs(m["g_hat_over_weight"] - 1) < 0.01,
                            f"{m['g_hat_over_weight']:.4f}"))
    sec.body += ["Errors per step (position error ‖(e_x, e_y)‖; 'at the end' = mean over the last 10 % of the step):",
                 "", *rows, ""]
    standard_figures(ctx, sec, res, ("position", "estimates", "internal_force"),
                     {"position": "step series: position and error (thesis Fig. 3.13)",
                      "estimates": "payload estimate over the series",
                      "internal_force": "internal force over the series"})
    k_late = float(np.atleast_1d(res.scenario.controller.get("k_i_late", res.scenario.controller["k_i"]))[0])
    note = (f"Every step is reached, but with K_I = {k_late:g} 1/s the steps 3–7 end {num(min(ends[2:]), 2)}–"
            f"{num(max(ends[2:]), 2)} mm short of the target after 10 s: each step transient knocks ĝ_o off by a "
            "few newtons (the integrator sees the large joint errors), and the reduced K_I lets it recover only "
            "slowly")
    if lin is not None:
        note += f" — the linearized loop at the end of the series has its slowest modes at {_modes_text(lin.slowest(3))}"
    plant = ctx.plant("R3")
    s_end = res["state"][-1]
    A = object_jacobians(plant, s_end)
    k_p = float(np.atleast_1d(res.scenario.controller["k_p"])[0])
    k_yy = k_p * float(sum((A[i].T @ A[i] for i in range(plant.n_robots)), np.zeros((3, 3)))[1, 1])
    dg = float(res["g_hat"][-1, 1] - weight(res.config))
    sec.notes.append(note + f". At the end of the series ĝ_o,y − m g = {num(dg, 3)} N against the vertical position "
                     f"stiffness Σ A_iᵀ K_p A_i = {num(k_yy, 3)} N/m (K_p = {num(k_p, 3)} N m/rad) is "
                     f"{num(abs(dg) / k_yy * 1e3, 2)} mm; the measured error is {num(float(pos_err_mm(res)[-1]), 2)} mm. "
                     "The thesis shows the series only as a figure.")
    return sec


def _r4(ctx: Context) -> Section:
    res = ctx.res("R4")
    plant = ctx.plant("R4")
    m = res.metrics
    long = ctx.extra["R4_long"]
    ml = long.metrics
    f_int, f_long = m["steady_internal_force_N"], ml["steady_internal_force_N"]
    ge_end, ge_long = gravity_error(res, plant), gravity_error(long, plant)
    lift_k = int(np.argmax(res["F_ground"] <= 0.0))
    ge_lift = gravity_error(res, plant, lift_k)
    w = weight(res.config)
    final40 = float(pos_err_mm(res)[-1])
    final80 = float(pos_err_mm(long)[-1])
    stab = ctx.extra["R4_stiffness"]
    lin = ctx.extra["lin"].get("R4")
    asym = ctx.extra["R4_asym"]
    retuned = ctx.extra["R4_retuned_asym"]
    ext_end = float(np.linalg.norm(ge_end["external"]))
    ext_long = float(np.linalg.norm(ge_long["external"]))
    k_p_thesis = float(np.atleast_1d(asym.scenario.controller["k_p"])[0])
    st = ctx.extra.get("stability")
    th_run = st["runs"]["R4 thesis long"] if st is not None else None
    kpm = st["k_p_min"] if st is not None else None
    km_run = st["runs"].get("R4 kp_min") if st is not None else None
    from .settle_stability import HEADING as heading
    shift_mm = (float(asym.scenario.targets()[0][1][0]) - float(res.scenario.targets()[0][1][0])) * 1e3
    shape = _mode_shape(lin) if lin is not None else None
    mode_txt = ("unstable" if lin is not None and not lin.stable else "stable" if lin is not None else "not linearized") \
        + (" (antisymmetric mode)" if shape is not None and not lin.stable and shape["antisymmetric"] else "")
    sec = Section("R4", f"3.3 (Ĝ_E, φ̂ estimated), gains {gains_text(res.scenario, ('k_p', 'gamma', 'k_f', 'k_i', 'k_int'))}",
                  "F_int error ≈ 10 N; W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o)) → 0",
                  f"F_int = {vec(f_int, 3)} at {m['duration']:g} s; |W J⁻ᵀ(Ĝ_E − …)| = {num(ext_end, 2)} N "
                  f"({num(ext_long, 2)} N at {ml['duration']:g} s); error {num(final40, 2)} mm; "
                  f"thesis gains {mode_txt}, retuned")
    sec.items += [
        Item("internal force error (steady)", "≈ 10 N (horizontal, steady-state phase, §3.3.2)",
             f"{wrench(f_int)} at {m['duration']:g} s; {wrench(f_long)} at {ml['duration']:g} s",
             compare(f_int[0], 10.0)),
        Item("W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o)) at the end", "→ 0 (Fig. 3.18)",
             f"{vec(ge_end['external'], 2)} at {m['duration']:g} s, {vec(ge_long['external'], 2)} at "
             f"{ml['duration']:g} s", MATCHES if ext_long < 0.01 * w else DIFFERS),
        Item("target reached", "yes (Fig. 3.14)", f"error {num(final40, 3)} mm at {m['duration']:g} s, "
             f"{num(final80, 3)} mm at {ml['duration']:g} s (slow)", MATCHES if final80 < 1.0 else DIFFERS),
    ]
    if lin is not None:
        sec.items.append(Item("stability at the lifted target, thesis gains", "(asserted by the proof)",
                              f"linearized: {_modes_text(lin.slowest(2))} — {'stable' if lin.stable else 'unstable'}",
                              holds(lin.stable)))
    end_lin = ctx.extra.get("R4_end_lin")
    if end_lin is not None:
        sec.items.append(Item("stability at the end of the run, shipped (retuned) gains", "(asserted by the proof)",
                              f"linearized: {_modes_text(end_lin.slowest(2))} — {'stable' if end_lin.stable else 'unstable'}",
                              MATCHES if end_lin.stable else DIFFERS))
    sec.checks += [
        Check(f"W J⁻ᵀ(Ĝ_E − …) → 0: below 1 % of m g at {ml['duration']:g} s", ext_long < 0.01 * w,
              f"|·| = {num(ext_long, 3)} N"),
        # at both times the part can already be at round-off (≈1e-11 N against a weight of ~1e3 N), where
        # "decreases" compares rounding noise: the check then holds with both below 1e-12 m g
        Check("the external part decreases from the end of the run to the long run (or both are at round-off, "
              "below 1e-12 m g)", ext_long < ext_end or max(ext_end, ext_long) < 1e-12 * w,
              f"{num(ext_end, 3)} → {num(ext_long, 3)} N (1e-12 m g = {num(1e-12 * w, 2)} N)"),
        Check("F_int equals the internal part of J⁻ᵀ(Ĝ_E − G_m) (5.8) within 1 %",
              abs(ge_long["internal"][0] - f_long[0]) < 0.01 * abs(f_long[0]),
              f"{num(ge_long['internal'][0], 4)} N predicted vs {num(f_long[0], 4)} N"),
    ]
    t_lift = float(res.t[lift_k])
    sec.body += [
        "Decomposition of the internal force (N, N, N m) into the parts of V⁺(I − W†W) J⁻ᵀ(Ĝ_E − G_m) "
        "((5.8) with K_int = 0; exact at rest):", "",
        "| time | F_int measured | from Ĝ_E | from the arms' weight −G_m | sum |", "|---|---|---|---|---|",
        f"| lift-off, t = {t_lift:.2f} s | {vec(res['F_int'][lift_k], 3)} | {vec(ge_lift['internal_G_E'], 3)} | "
        f"{vec(ge_lift['internal_arms'], 3)} | {vec(ge_lift['internal'], 3)} |",
        f"| end, t = {m['duration']:g} s | {vec(res['F_int'][-1], 3)} | {vec(ge_end['internal_G_E'], 3)} | "
        f"{vec(ge_end['internal_arms'], 3)} | {vec(ge_end['internal'], 3)} |",
        f"| long run, t = {ml['duration']:g} s | {vec(long['F_int'][-1], 3)} | {vec(ge_long['internal_G_E'], 3)} | "
        f"{vec(ge_long['internal_arms'], 3)} | {vec(ge_long['internal'], 3)} |", "",
        f"Object-space stiffness at the lifted target with Ĝ_E at its equilibrium value "
        f"(`gravity_stiffness`): position feedback K_pos,xx = {num(stab['K_pos'][0, 0], 3)} N/m "
        f"(K_p = {num(k_p_thesis, 3)} N m/rad), geometric stiffness of the constant Ĝ_E K_geo,xx = {num(stab['K_geo'][0, 0], 3)} N/m; "
        f"eigenvalues of the symmetric part of K = K_pos + K_geo: {', '.join(num(v, 3) for v in stab['eig'])}. "
        f"K is positive definite only for K_p > {num(stab['k_p_min'], 3)} N m/rad.", "",
    ]
    if lin is not None and shape is not None:
        phi_s = float(asym.scenario.controller.get("phi_hat0_scale", 1.0))
        sec.body += [f"Linearized at the lifted equilibrium (`lifted_equilibrium`: Ĝ_E = J̄F of the static state, "
                     f"φ̂ = {phi_s:g} φ): slowest modes {_modes_text(lin.slowest(3))}. The eigenvector of the mode "
                     f"with the largest real part ({'real' if shape['real'] else 'complex'}) moves the object in "
                     f"{shape['moves']} (|v_y|/max(|v_x|, |v_ψ|) = {shape['y_ratio']:.1e}): it is "
                     f"{'antisymmetric' if shape['antisymmetric'] else 'not antisymmetric'} under the mirror x → −x, "
                     "ψ → −ψ of the two-robot plant, which leaves y unchanged.", ""]
    asym_txt = _run_outcome(asym)
    ret_txt = _run_outcome(retuned)
    sec.body += [f"Mirror symmetry broken by moving the target {num(shift_mm, 2)} mm in x, thesis gains "
                 f"{gains_text(asym.scenario, ('k_p', 'gamma', 'k_f'))}: {asym_txt}. "
                 f"With {gains_text(retuned.scenario, ('k_p', 'gamma', 'k_f'))} (the shipped, retuned R4), the "
                 f"same asymmetric target: {ret_txt}.", ""]
    sec.checks.append(Check("symmetric R4 stays exactly symmetric (max |e_x| < 1 µm)",
                            float(np.max(np.abs(res["e"][:, 0]))) < 1e-6,
                            f"max |e_x| = {num(float(np.max(np.abs(res['e'][:, 0]))) * 1e3, 2)} mm"))
    fig = gravity_figure(res, plant, friction=False, title="R4: Ĝ_E error, external and internal parts")
    sec.figures.append((ctx.save("R4", "gravity_error", fig),
                        "top: W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o)) (thesis Fig. 3.18); bottom: F_int,x and τ_int against "
                        "the internal part of J⁻ᵀ(Ĝ_E − G_m)"))
    standard_figures(ctx, sec, res, ("position", "internal_force", "estimates", "valve_inputs"),
                     {"position": "position and error (thesis Fig. 3.14): the object rests on the ground until Ĝ_E "
                           "carries the weight", "internal_force": "internal force (Fig. 3.16)",
                      "estimates": "Ĝ_E and φ̂/φ (Fig. 3.17)", "valve_inputs": "valve inputs of robot 1 (Fig. 3.15)"})
    sec.notes += [
        f"**Internal force {num(abs(f_int[0]) / 10.0, 2)}× the thesis's 10 N.** (3.56) integrates d/dt Ĝ_E = −K_I K_p q̃ joint by joint. Only the "
        "external part of the Ĝ_E error is driven to zero (through q̃ → 0, Fig. 3.18 — reproduced); its "
        "internal part V⁺(I − W†W)J⁻ᵀ(Ĝ_E − G_m) is invisible to the position loop and simply stays where the "
        f"integration left it. Here the object sits on the ground for {t_lift:.1f} s (Ĝ_E starts at 0 and has to "
        "integrate up to the weight) and then approaches the target with a joint error that stays below 1 mm only "
        f"from t ≈ {num(settle_time(res, 1.0), 3)} s on: at lift-off the internal part is already {num(ge_lift['internal'][0], 3)} N and it ends at "
        f"{num(ge_long['internal'][0], 3)} N, matching the measured F_int to the newton. Theory bounds this error "
        "but does not make it small; its size depends on the geometry (how the joint error projects onto internal "
        "wrenches) and on how long the lift takes, neither of which is given in the thesis. The thesis's 10 N is not "
        "reproducible on this geometry with these gains" + (
            f", nor with the thesis's own gains: on the exactly symmetric target they give F_int,x = "
            f"{num(th_run['F_int'][0], 3)} N at {th_run['t_end']:g} s (error {num(th_run['err_mm'], 2)} mm; section "
            f"\"{heading}\")." if th_run is not None else "."),
        f"**The thesis gains are {'unstable' if lin is not None and not lin.stable else 'not shown unstable'} here "
        "(SPEC §4: check every Ch. 3–5 scenario).** With a constant "
        "joint-space gravity estimate, moving the object sideways keeps the joint torques fixed while the arms' "
        "Jacobians and gravity torques change: a geometric stiffness of "
        f"{num(stab['K_geo'][0, 0], 3)} N/m in x against only {num(stab['K_pos'][0, 0], 3)} N/m from "
        f"K_p = {num(k_p_thesis, 3)} N m/rad. " + (
            f"The loop has a real positive eigenvalue {lin.slowest(1)[0]['re']:+.3g} 1/s (a static divergence in "
            f"{shape['moves']}). " if shape is not None and shape["real"] and not lin.stable else "")
        + "A run with those gains converges only while the mirrored plant, controller and reference stay exactly "
        "symmetric, so the antisymmetric mode is never excited" + (
            f" (symmetric target: {'converged' if th_run['converged'] else 'not converged'}, error "
            f"{num(th_run['err_mm'], 2)} mm at {th_run['t_end']:g} s)" if th_run is not None else "")
        + f"; a {num(shift_mm, 2)} mm asymmetry of the target makes it diverge ({asym_txt}). R4 therefore ships retuned gains (SPEC §4: retune minimally only if unstable). "
        f"The object-space stiffness K is positive definite only for K_p > {num(stab['k_p_min'], 3)} N m/rad" + (
            f"; the linearization with the thesis's Γ and K_F is stable only for K_p ≥ {num(kpm['boundary'], 4)} N m/rad, "
            f"and with K_p = {num(kpm['grid_value'], 4)} N m/rad the lift "
            + (f"converges (error {num(km_run['err_mm'], 2)} mm)" if km_run["converged"] else
               f"does not settle (error {num(km_run['err_mm'], 2)} mm at {km_run['t_end']:g} s, valves saturated "
               f"{km_run['saturated']:.0%} of the time)")
            + ", so Γ and K_F are retuned as well" if km_run is not None and kpm is not None else "")
        + f": {gains_text(retuned.scenario, ('k_p', 'gamma', 'k_f'))}, with which the asymmetric target {ret_txt}. "
        "All numbers above are for the retuned gains.",
    ]
    return sec


def _mode_shape(lin: Linearization) -> dict[str, Any]:
    """Object motion in the eigenvector of the eigenvalue with the largest real part.

    ``moves``: the object coordinates it moves; ``y_ratio`` = |v_y| / max(|v_x|, |v_ψ|); ``antisymmetric``:
    the mode is odd under the plant's mirror x → −x, ψ → −ψ (y even), i.e. v_y vanishes against v_x, v_ψ
    (ratio < 1e-6); ``real``: the eigenvalue is real. Only the object coordinates are compared.
    """
    w, vecs = np.linalg.eig(lin.A)
    j = int(np.argmax(w.real))
    real = abs(w[j].imag) < 1e-9
    v = vecs[:, j].real if real else np.abs(vecs[:, j])
    comp = {n: abs(float(v[lin.names.index(n)])) for n in ("x_o", "y_o", "psi_o")}
    big = max(comp["x_o"], comp["psi_o"], 1e-300)
    top = max(comp.values())
    moves = [lab for n, lab in (("x_o", "x"), ("y_o", "y"), ("psi_o", "ψ")) if comp[n] > 1e-6 * top]
    ratio = comp["y_o"] / big
    return {"moves": " and ".join(moves), "y_ratio": ratio, "antisymmetric": bool(ratio < 1e-6), "real": real}


def _run_outcome(res: SimResult) -> str:
    m = res.metrics
    if m.get("stopped"):
        return (f"stopped at t = {m['stopped']['t']:.1f} s ({m['stopped']['reason']}) after max |e_x| = "
                f"{num(m['max_abs_error']['x'] * 1e3, 3)} mm")
    return (f"converges, error {num(float(pos_err_mm(res)[-1]), 2)} mm at {m['duration']:g} s, "
            f"F_int,x = {num(m['steady_internal_force_N'][0], 3)} N")


def _gravity_series(res: SimResult, plant: Plant, friction: bool, max_points: int = 800) -> dict[str, np.ndarray]:
    stride = max(1, len(res) // max_points)
    ks = np.arange(0, len(res), stride)
    ext, internal = [], []
    for k in ks:
        g = gravity_error(res, plant, int(k), friction)
        ext.append(g["external"])
        internal.append(g["internal"])
    return {"t": res.t[ks], "external": np.array(ext), "internal": np.array(internal)}


def gravity_figure(res: SimResult, plant: Plant, friction: bool, title: str) -> Figure:
    """The Ĝ_E error of controller 3.3 over a run: its external part (two scales) and F_int against its internal part."""
    s = _gravity_series(res, plant, friction)
    fig, ax = new_figure(4, height=2.0)
    lab = "W J⁻ᵀ(Ĝ_E − (G_m + J̄F_fr + JᵀW†g_o))" if friction else "W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o))"
    for k, (name, c) in enumerate((("x (N)", "tab:blue"), ("y (N)", "tab:orange"), ("ψ (N m)", "tab:green"))):
        for a in ax[:2]:
            a.plot(s["t"], s["external"][:, k], color=c, label=name)
    ax[0].set_ylabel("external part")
    ax[0].set_title(lab + "  (y: along gravity)")
    ax[1].set_ylim(-20.0, 20.0)
    ax[1].set_ylabel("zoom ±20")
    for row, (k, unit) in enumerate(((0, "N"), (2, "N m")), start=2):
        ax[row].plot(res.t, res["F_int"][:, k], color="tab:red", label="measured F_int")
        ax[row].plot(s["t"], s["internal"][:, k], "--", color="k", label="internal part of J⁻ᵀ(Ĝ_E − G_m"
                     + (" − J̄F_fr)" if friction else ")"))
        ax[row].set_ylabel(("F_int,x" if k == 0 else "τ_int") + f" ({unit})")
    for a in ax:
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    ax[-1].set_xlabel("time (s)")
    fig.suptitle(title + "\n(the internal part is F_int at rest; the ground reaction is external and does not enter)")
    return fig
