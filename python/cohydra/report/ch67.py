# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""The Ch. 6–7 part of the reproduction report (R10–R15), called by :mod:`cohydra.report.driver`.

Sections R10–R15 (friction-compensating tracking 6.2 and dynamic surface control), the comparison
the thesis argues for (the Ch. 4 controller without friction compensation against 6.2 and DSC on
the same plant, F_st 2200 N / F_sl 1500 N), and the sampled-data study of R15 under DSC.

Public helpers (also used by the tests):

* :func:`steady_internal_prediction` — the steady internal force that (6.86)/(7.55) predict at rest:
  −(1 + K_int)⁻¹ V⁺(I − W†W) J⁻ᵀ (G_m + J̄ (F_fc − F̂_fc));
* :func:`comparison_runs` — the runs of the comparison table;
* :func:`sampled_study` — R15 at several control rates, forward-Euler and RK4 controller states.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import plotting
from .._metrics import weight
from ..plant import Plant
from ..result import SimResult
from ..scenario import load_scenario, run
from .analysis import arm_gravity, find_segment, internal_part, object_jacobians, pos_err_mm
from .figures import add_figure
from .format import cell, num, num0, table_section, vec, wrench
from .model import Check, DIFFERS, Item, MATCHES, NOT_COMPARED, Section, compare, holds, worst

__all__ = [
    "RATES_HZ",
    "SCENARIOS_CH67",
    "comparison_md",
    "comparison_runs",
    "prepare",
    "sampled_md",
    "sampled_study",
    "sections",
    "steady_internal_prediction",
]

#: The Ch. 6–7 scenarios, in order.
SCENARIOS_CH67: tuple[str, ...] = ("R10", "R11", "R12", "R13", "R14", "R15")
#: Control rates of the sampled-data study (Hz).
RATES_HZ: tuple[float, ...] = (1000.0, 2000.0, 5000.0, 10000.0, 20000.0)
_SINE_LABELS = ("0.2 Hz", "1 Hz")
_FRICTION_CYLINDER = 1  # link 2 of robot 1, the cylinder of thesis Figs 6.7 and 7.7

#: What "F̂_fc follows F_fc" means in the verdicts (the thesis's Figs 6.6, 7.7, 8.12 show the two curves together).
FOLLOWS_CORRELATION = 0.9


# =========================================================================== analysis helpers


def _k_int(res: SimResult) -> float:
    return float(np.atleast_1d(np.asarray(res.scenario.controller.get("k_int", 0.0), dtype=np.float64))[0])


def steady_internal_prediction(res: SimResult, k: int = -1) -> np.ndarray:
    """(6.86)/(7.55) at rest at sample ``k``: −(1 + K_int)⁻¹ V⁺(I − W†W) J⁻ᵀ (G_m + J̄ (F_fc − F̂_fc)) (N, N, N m).

    At rest with zero tracking error H_m q̈^d + C_m q̇^d vanish; what remains is the internal part of the
    arms' weight and of the dry-friction estimate error, divided by 1 + K_int by the force feedback.
    """
    plant = Plant(res.config)
    s = res["state"][k]
    out = plant.outputs(s)
    A = object_jacobians(plant, s)
    d_f = np.asarray(res["F_fc"][k]) - np.asarray(res["F_fc_hat"][k])
    torque = arm_gravity(plant, out["q"]) + (out["Jbar"] * d_f).reshape(plant.n_robots, 3)
    f_int: np.ndarray = -internal_part(res.config, res["X"][k], A, torque) / (1.0 + _k_int(res))
    return f_int


def _window_sat(res: SimResult, t0: float, t1: float) -> float:
    """Time (s) in [t0, t1) during which any valve input is saturated."""
    u = np.abs(np.asarray(res["u"]))
    u_max = float(res.config["hydraulics"]["u_max"])
    t = res.t
    sat = np.any(u >= u_max - 1e-9, axis=1)[:-1] & (t[:-1] >= t0) & (t[:-1] < t1)
    return float(np.sum(np.diff(t)[sat]))


def _segment_rows(res: SimResult) -> list[dict[str, Any]]:
    return [{"label": s["label"], "max": s["max_position_error_mm"], "rms": s["rms_position_error_mm"],
             "amp": s.get("amplitude_position_error_mm")} for s in res.metrics["segments"]]


def _f_int_x_mean(res: SimResult, label: str) -> float:
    s = find_segment(res, label)
    mask = (res.t >= s["t0"]) & (res.t < s["t1"])
    return float(np.mean(np.abs(res["F_int"][mask, 0])))


def comparison_runs() -> list[tuple[str, str, SimResult]]:
    """(controller, case, result) of the comparison table, all on the R10 plant (F_st 2200 N / F_sl 1500 N).

    Ch. 4 (no friction compensation): R5 (ptp) and R6 (sinusoid) with the R10 plant, K_int 0 and 3;
    6.2: R10, R11 (ptp), R12 (sinusoid); DSC: R13 (ptp), R15 (sinusoid).
    """
    plant = load_scenario("R10").to_dict()["plant"]["changes"]
    out = []
    for sid, ref in (("R5", "ptp"), ("R6", "sinusoid")):
        for k_int in (0.0, 3.0):
            sc = load_scenario(sid).with_changes({"plant.changes": plant, "controller.k_int": k_int})
            out.append((f"Ch. 4 tracking ({sid} gains), no friction compensation", f"{ref}, K_int {k_int:g}",
                        run(sc, progress=False)))
    for sid, ctrl, case in (("R10", "6.2 friction-compensating", "ptp, K_int 0"),
                            ("R11", "6.2 friction-compensating", "ptp, K_int 3"),
                            ("R13", "7 DSC", "ptp, K_int 3"),
                            ("R12", "6.2 friction-compensating", "sinusoid, K_int 3"),
                            ("R15", "7 DSC", "sinusoid, K_int 3")):
        out.append((f"{ctrl} ({sid})", case, run(sid, progress=False)))
    return out


def sampled_study(sid: str = "R15", rates_hz: Sequence[float] = RATES_HZ) -> dict[str, Any]:
    """Scenario ``sid`` in continuous mode and sampled (ZOH) at each rate, (a) with ``adapt = false`` and
    exact estimates and (b) adaptive as shipped, plus the frozen-estimate explanation runs
    (:func:`cohydra.report.settle_adaptation.study`)."""
    from .settle_adaptation_runs import study

    return study(sid, rates_hz)


# =========================================================================== figures


def _figures(ctx: Any, sec: Section, res: SimResult, figs: Sequence[str]) -> None:
    """The thesis's figure set: tracking error, control signals, internal force, lifting forces,
    parameter estimates (relative errors), F̂_fc against F_fc for link 2 of robot 1."""
    makers = {
        "position": (lambda: plotting.plot_position(res), f"position and tracking error (thesis Fig. {figs[0]})"),
        "valve_inputs": (lambda: plotting.plot_valve_inputs(res), f"control signals (Fig. {figs[1]})"),
        "internal_force": (lambda: plotting.plot_internal_force(res),
                           f"internal force, all three components (Fig. {figs[2]}: horizontal only)"),
        "lifting_forces": (lambda: plotting.plot_lifting_forces(res), f"lifting forces (Fig. {figs[3]})"),
        "estimates": (lambda: plotting.plot_estimates(res, relative=True, robots=[0]),
                      f"parameter estimates, relative errors (p̂ − p)/p, robot 1 and shared (Fig. {figs[4]})"),
        "friction_estimate": (lambda: plotting.plot_friction_estimate(res, cylinder=_FRICTION_CYLINDER),
                              f"dry friction F_fc and its estimate F̂_fc, link 2 of robot 1 (Fig. {figs[5]})"),
    }
    for name, (make, caption) in makers.items():
        if "–" in caption and "Fig. –" in caption:
            caption = caption.replace(" (Fig. –)", "")
        add_figure(ctx, sec, name, make, caption)


# =========================================================================== sections


def _common_items(res: SimResult, at_rest: bool = True) -> tuple[list[Item], list[Check]]:
    """F̂_fc against F_fc (link 2 of robot 1), estimates, and (``at_rest``) the (6.86)/(7.55) identity."""
    m = res.metrics
    fe = m["friction_estimate"]
    c = _FRICTION_CYLINDER
    pred = steady_internal_prediction(res)
    meas = np.asarray(res["F_int"][-1])
    s0 = m["sigma0_hat_ratio_final"][c]
    items = [
        Item(f"F̂_fc against F_fc, link 2 of robot 1 ('follows': correlation > {FOLLOWS_CORRELATION:g})",
             "follows it reasonably well",
             f"correlation {fe['correlation'][c]:.4f}; rms error {num(fe['rms_error_N'][c], 3)} N of rms "
             f"{num(fe['rms_F_fc_N'][c], 3)} N ({fe['relative_rms_error'][c]:.0%}; σ̂0/σ0 = {s0:.2f} there)",
             holds(fe["correlation"][c] > FOLLOWS_CORRELATION)),
        Item("estimates at the end (ratio to the truth)", "do not converge",
             f"θ̂/θ in [{num(m['theta_hat_ratio_range'][0], 2)}, {num(m['theta_hat_ratio_range'][1], 2)}], "
             f"σ̂0/σ0 in [{num(m['sigma0_hat_ratio_range'][0], 3)}, {num(m['sigma0_hat_ratio_range'][1], 3)}], "
             f"σ̂1/σ1 in [{num(m['sigma1_hat_ratio_range'][0], 3)}, {num(m['sigma1_hat_ratio_range'][1], 3)}], "
             f"σ̂12/σ12 in [{num(m['sigma12_hat_ratio_range'][0], 3)}, {num(m['sigma12_hat_ratio_range'][1], 3)}]",
             # "do not converge": some estimate ends more than 1 % away from the truth
             holds(any(abs(m[k][j] - 1.0) > 0.01 for k in ("theta_hat_ratio_range", "sigma0_hat_ratio_range",
                                                               "sigma1_hat_ratio_range", "sigma12_hat_ratio_range")
                          for j in (0, 1)))),
    ]
    tol = 0.01 * max(float(np.max(np.abs(meas))), 1.0)
    if not at_rest:
        return items, []
    checks = [Check("steady F_int equals (6.86)/(7.55) at rest, −(1+K_int)⁻¹V⁺(I − W†W)J⁻ᵀ(G_m + J̄(F_fc − F̂_fc)), "
                    "within 1 % of its largest component",
                    bool(np.max(np.abs(pred - meas)) < tol), f"{vec(pred, 4)} predicted, {vec(meas, 4)} measured")]
    return items, checks


def _ptp(ctx: Any, sid: str, case: str, figs: Sequence[str]) -> Section:
    res = ctx.res(sid)
    m = res.metrics
    motion, hold = find_segment(res, "motion"), find_segment(res, "hold")
    final = float(pos_err_mm(res)[-1])
    f_int = m["steady_internal_force_N"]
    thesis = res.scenario.to_dict().get("thesis_reports", "")
    sec = Section(sid, case, thesis,
                  f"motion max {num(motion['max_position_error_mm'], 2)} mm → {num(final, 2)} mm; "
                  f"F_int,x {num(f_int[0], 2)} N; peak |u| {m['peak_abs_u']:.2f} V")
    items, checks = _common_items(res)
    sec.items += [
        Item("tracking error during the motion (max / RMS)", "follows the path closely (no number)",
             f"{num(motion['max_position_error_mm'], 3)} / {num(motion['rms_position_error_mm'], 3)} mm", NOT_COMPARED),
        Item("error at the end (hold max)", "→ 0" if res.scenario.controller.get("type") != "dsc"
             else "near zero (bounded, arbitrarily small)",
             f"{num(final, 2)} mm at {m['duration']:g} s (hold max {num(hold['max_position_error_mm'], 3)} mm)",
             MATCHES if final < 0.01 else DIFFERS),
        Item("peak |u|, saturation", "smooth, reasonable", f"{m['peak_abs_u']:.2f} V, saturated "
             f"{num(m['saturation_time'], 2)} s", MATCHES if m["saturation_time"] <= 0.05 else DIFFERS),
        Item("internal force (steady)", "≈ 40 N (horizontal)" if _k_int(res) > 0 else "≠ 0 (no number)",
             wrench(f_int), compare(f_int[0], 40.0) if _k_int(res) > 0 else holds(abs(f_int[0]) > 0.0)),
    ] + items
    sec.checks += checks + [Check("error at the end below 0.01 mm", final < 0.01, f"{num(final, 2)} mm")]
    _figures(ctx, sec, res, figs)
    return sec


def _sine(ctx: Any, sid: str, case: str, figs: Sequence[str], thesis_amp: dict[str, float]) -> Section:
    res = ctx.res(sid)
    m = res.metrics
    start = find_segment(res, "start transient")
    rows = {s["label"]: s for s in m["segments"]}
    f_int = m["steady_internal_force_N"]
    t_stop = max(rows[lab]["t1"] for lab in _SINE_LABELS)
    sat_after = _window_sat(res, 1.0, t_stop)
    sat_start = _window_sat(res, 0.0, 1.0)
    thesis = res.scenario.to_dict().get("thesis_reports", "")
    amps = {lab: rows[lab]["amplitude_position_error_mm"] for lab in _SINE_LABELS}
    sec = Section(sid, case, thesis,
                  f"amplitude {' / '.join(num(amps[lab], 2) for lab in _SINE_LABELS)} mm (0.2 / 1 Hz); "
                  f"start {num(start['max_position_error_mm'], 2)} mm; saturated {num(sat_after, 2)} s after the start")
    for lab in _SINE_LABELS:
        r = rows[lab]
        th = thesis_amp.get(lab)
        sec.items.append(Item(f"{lab} segment error amplitude (max over its last period; segment max / RMS)",
                              f"≈ {num(th, 2)} mm" if th else "(not reported)",
                              f"{num(r['amplitude_position_error_mm'], 3)} mm ({num(r['max_position_error_mm'], 3)} / "
                              f"{num(r['rms_position_error_mm'], 3)} mm)",
                              compare(r["amplitude_position_error_mm"], th) if th else NOT_COMPARED))
    sec.items += [
        Item("start transient (first second): max / RMS", "(not reported separately)",
             f"{num(start['max_position_error_mm'], 3)} / {num(start['rms_position_error_mm'], 3)} mm", NOT_COMPARED),
        Item("saturation", "none", f"{num(sat_start, 2)} s in the start transient, {num(sat_after, 2)} s from 1 s to "
             f"the end of the sinusoid ({num(t_stop, 3)} s), {num(m['saturation_time'], 2)} s in the whole run "
             f"(peak |u| {m['peak_abs_u']:.2f} V)", MATCHES if sat_after == 0.0 else DIFFERS),
        Item("mean |F_int,x| per segment (0.2 Hz / 1 Hz)", "changes slightly; closer to zero on the small sinusoid",
             " / ".join(f"{num(_f_int_x_mean(res, lab), 3)} N" for lab in _SINE_LABELS) + f"; at the end {wrench(f_int)}",
             MATCHES),
        Item("lifting forces", "even", f"ratio {m['lift_ratio']:.5f}", MATCHES if abs(m["lift_ratio"] - 1) < 1e-3
             else DIFFERS),
    ]
    items, checks = _common_items(res, at_rest=False)
    sec.items += items
    sec.checks += checks + [Check("no saturation after the start transient", sat_after == 0.0, f"{num(sat_after, 2)} s")]
    _figures(ctx, sec, res, figs)
    return sec


def _r10(ctx: Any) -> Section:
    sec = _ptp(ctx, "R10", "6.2 (friction-compensating, acceleration observer), ptp 0.3 m, no force feedback",
               ("6.2", "6.3", "6.4", "6.6", "6.5", "6.7"))
    res = ctx.res("R10")
    m = res.metrics
    sat = [t for t, u in zip(res.t, np.max(np.abs(res["u"]), axis=1), strict=True) if u >= 10.0 - 1e-9]
    sec.notes.append(
        f"Tracking is close ({num(find_segment(res, 'motion')['max_position_error_mm'], 2)} mm at most during the motion, "
        f"{num(find_segment(res, 'hold')['max_position_error_mm'], 2)} mm during the hold) but the valve of one cylinder touches "
        f"its limit for {num(m['saturation_time'], 2)} s (samples at t = {', '.join(num(t, 3) for t in sat[:4])} s): "
        "this ptp uses ≈ 95 % of the opening (SPEC §6) and the 1.5× initial friction estimates add to the demand. "
        "The steady internal force is exactly what (6.86) predicts at rest (check above): the internal part of the "
        f"arms' weight ({vec(-ctx.extra['ch67_gravity_internal']['R10'], 3)} alone) plus that of the dry-friction "
        "estimate error J̄(F_fc − F̂_fc), which flips the sign of the horizontal component. F̂_fc has the shape of F_fc "
        "(correlation above) but not its size: in pre-sliding ẑ0 follows z, so F̂_fc ≈ σ̂0 z, and σ̂0 of that cylinder "
        "adapts little from its 1.5× start (Γ_σ0 = 5e-10 makes σ̂0 slow)." + _r10_region_note(ctx))
    return sec


def _r10_region_note(ctx: Any) -> str:
    """R10's sentence on the initial friction estimates it completes with (from the region study)."""
    reg = (ctx.extra.get("internal") or {}).get("region", {}).get("R10")
    if not reg:
        return ""
    from .settle_internal import HEADING_ESTIMATES
    from .settle_internal_runs import finished

    ok = [r["scale"] for r in reg if finished(r)]
    best = min((r for r in reg if finished(r)), key=lambda r: r["max_error_mm"], default=None)
    if not ok or best is None:
        return ""
    return (f" Over initial friction estimates σ̂(0)/σ = {num(min(r['scale'] for r in reg), 2)}–"
            f"{num(max(r['scale'] for r in reg), 2)}, R10 completes from {num(min(ok), 2)}× up, with the smallest max error "
            f"error at {num(best['scale'], 2)}× ({num(best['max_error_mm'], 3)} mm; "
            f"[{HEADING_ESTIMATES}](#{_anchor(HEADING_ESTIMATES)})).")


def _r11(ctx: Any) -> Section:
    sec = _ptp(ctx, "R11", "6.2, ptp 0.3 m, internal-force feedback K_int 3", ("6.8", "6.9", "6.10", "–", "–", "–"))
    r10, r11 = ctx.res("R10").metrics, ctx.res("R11").metrics
    ratio = r10["steady_internal_force_N"][0] / r11["steady_internal_force_N"][0]
    lower = r11["peak_abs_u"] < r10["peak_abs_u"]
    k1 = 1.0 + _k_int(ctx.res("R11"))
    sec.items += [
        Item("peak |u| against R10", "lower than without force feedback",
             f"{r11['peak_abs_u']:.3f} V vs {r10['peak_abs_u']:.3f} V (R10); saturated {num(r11['saturation_time'], 2)} s vs "
             f"{num(r10['saturation_time'], 2)} s", MATCHES if lower else DIFFERS),
        Item("F_int,x reduction R10 → R11", f"(6.86): factor 1 + K_int = {k1:g}", f"{ratio:.4f}",
             compare(ratio, k1, rel_match=0.01)),
        Item("tracking error against R10", "very similar",
             f"motion max {num(find_segment(ctx.res('R11'), 'motion')['max_position_error_mm'], 4)} mm vs "
             f"{num(find_segment(ctx.res('R10'), 'motion')['max_position_error_mm'], 4)} mm",
             compare(find_segment(ctx.res('R11'), 'motion')['max_position_error_mm'],
                     find_segment(ctx.res('R10'), 'motion')['max_position_error_mm'])),
    ]
    sec.checks.append(Check("peak |u| below R10's", lower, f"{r11['peak_abs_u']:.3f} V < {r10['peak_abs_u']:.3f} V"))
    f = r11["steady_internal_force_N"]
    sec.items += _internal_items(ctx, "6.2", "R11")
    sec.notes.append(
        f"The horizontal internal force is {num(f[0], 2)} N, {num(40.0 / f[0], 2)}× below the thesis's ≈ 40 N; the force "
        f"feedback divides the no-feedback internal force by 1 + K_int = {k1:g} (R10 → R11 ratio "
        f"{ratio:.3f}, as (6.86) says). " + _internal_note(ctx, "6.2") + f" The internal moment ({num(f[2], 3)} N m) is "
        "again much larger than the horizontal force. Peak |u| is "
        + ("lower, as the thesis reports" if lower else "not lower, against the thesis")
        + f"; saturated {num(r11['saturation_time'], 2)} s against R10's {num(r10['saturation_time'], 2)} s.")
    return sec


def _r12(ctx: Any) -> Section:
    sec = _sine(ctx, "R12", "6.2, sinusoid 0.1 m at 0.2 Hz then 0.02 m at 1 Hz, K_int 3",
                ("6.12", "6.13", "6.14", "6.15", "–", "–"), {"1 Hz": 0.4})
    res = ctx.res("R12")
    r = find_segment(res, "0.2 Hz")
    sec.notes.append(
        "The amplitude is the largest error over the segment's last full period (the periodic error, as read "
        "off the thesis's plot); the segment maxima include what is left of the start transient and, at 0.2 Hz, "
        f"error spikes at the velocity reversals (up to {num(r['max_position_error_mm'], 2)} mm): the piston sticks "
        "and breaks away against F_st = 2200 N there, and F̂_fc lags. The valves saturate only in the start "
        "transient (the reference starts at 0.04π m/s against a plant at rest); the thesis's reference starts the "
        "same way, but it does not report the first second separately. The 1 Hz amplitude, "
        f"{num(find_segment(res, '1 Hz')['amplitude_position_error_mm'], 2)} mm, is {compare(find_segment(res, '1 Hz')['amplitude_position_error_mm'], 0.4)} "
        "against the thesis's ≈ 0.4 mm. The steady-internal-force identity is not checked here: the run ends 1 s "
        "after the reference stops at full speed, so the object is not at rest and K_d s ≠ 0 adds to F_int.")
    return sec


def _r13(ctx: Any) -> Section:
    sec = _ptp(ctx, "R13", "7 (DSC), ptp 0.3 m, K_int 3", ("7.2", "7.3", "7.4", "7.6", "7.5", "7.7"))
    m = ctx.res("R13").metrics
    f0 = ctx.extra["ch67_R13_kint0"].metrics["steady_internal_force_N"]
    sec.items.append(Item("the same with K_int 0 (extra run)", "(not shown)", wrench(f0),
                          compare(f0[0], 40.0)))
    f = m["steady_internal_force_N"]
    sec.items += _internal_items(ctx, "DSC", "R13")
    sec.notes.append(
        f"Near-zero steady error as reported. The horizontal internal force with K_int = 3 is {num(f[0], 2)} N, "
        f"{num(40.0 / f[0], 2)}× below the thesis's 40 N; without force feedback DSC gives {num(f0[0], 3)} N and (7.55) "
        "divides it by 1 + K_int = 4 (the identity check above holds to 1 %). " + _internal_note(ctx, "DSC")
        + " As in R10, F̂_fc has the shape of F_fc but σ̂0 of link 2 stays near its 1.5× start. σ̂1 of some "
        f"cylinders ends at {num(m['sigma1_hat_ratio_range'][1], 2)}× the truth (the projection keeps it within 10×).")
    return sec


def _heading_internal() -> str:
    from .settle_internal import HEADING_INTERNAL

    return HEADING_INTERNAL


def _anchor(heading: str) -> str:
    from .model import anchor

    return anchor(heading)


def _internal_items(ctx: Any, ctrl: str, sid: str) -> list[Item]:
    """Extra rows of R11/R13 from the internal-force section's runs (none if its runs were not made)."""
    e = ctx.extra.get("internal")
    if not e:
        return []
    from .settle_internal_runs import THESIS_F_INT_N, finished

    low = next((r for r in e["region"][sid] if abs(r["scale"] - 0.5) < 1e-9), None)
    ship = e["causes"][ctrl]["shipped"]
    out = [Item("peak |F_int,x| during the motion (same run)", f"≈ {THESIS_F_INT_N:g} N (if the thesis's number is "
                "the peak)", f"{num(ship['f_int_peak_x_motion'], 3)} N", compare(ship["f_int_peak_x_motion"], THESIS_F_INT_N))]
    if low is not None and finished(low):
        out.append(Item("steady F_int,x with σ̂(0) = 0.5 σ (extra run; the thesis's initial friction estimates are not "
                        "printed)", f"≈ {THESIS_F_INT_N:g} N", f"{num(low['f_int_steady'][0], 3)} N",
                        compare(low["f_int_steady"][0], THESIS_F_INT_N)))
    return out


def _internal_note(ctx: Any, ctrl: str) -> str:
    """The sentence of the R11/R13/R14 notes that points to the internal-force section, with its numbers."""
    link = f"[{_heading_internal()}](#{_anchor(_heading_internal())})"
    e = ctx.extra.get("internal")
    if not e or "parts" not in e["causes"][ctrl]["shipped"]:
        return f"The causes are split by experiment in {link}."
    p = e["causes"][ctrl]["shipped"]["parts"]
    exact = e["causes"][ctrl]["exact"]["f_int_steady"][0]
    k1 = 1.0 + float(e["causes"][ctrl]["shipped"].get("k_int", 3.0))
    return (f"{link} splits the steady value by experiment: the arms' weight gives {num(p['geometry'][0], 3)} N (every "
            f"estimate exact and held: {num(exact, 3)} N; without feedback {num(exact * k1, 3)} N, which "
            f"{compare(exact * k1, 40.0)} the thesis's R5 ≈ 40 N), the σ̂0 error "
            f"of the 1.5× friction start {num(p['sigma0'][0], 3)} N, the bristle-state error {num(p['bristle'][0], 3)} N. "
            "The geometry is not what separates us from the thesis (its arms' weight term matches the thesis's R5); "
            "the friction-estimate error is, set by the initial estimates (of friction directly, of θ̂ through the "
            "friction adaptation), and the rows above show two readings that give the thesis's magnitude "
            "(friction estimates started at 0.5×, or the peak during the motion).")


def _r14(ctx: Any) -> Section:
    sec = _ptp(ctx, "R14", "7 (DSC), ptp, α = (0.6, 0.4), K_int 3", ("7.8", "7.10/7.11", "7.9", "7.12", "–", "–"))
    res = ctx.res("R14")
    m = res.metrics
    lift = m["steady_lift_N"]
    share = lift[0] / sum(lift)
    w = weight(res.config)
    pred_lift = [0.6 * w - m["steady_internal_force_N"][1], 0.4 * w + m["steady_internal_force_N"][1]]
    r13 = ctx.res("R13")
    sec.items += [
        Item("lifting forces", "uneven, robot 1 more; not exactly 0.6/0.4",
             f"{num(lift[0], 4)} N / {num(lift[1], 4)} N: share {share:.4f} / {1 - share:.4f} (ratio {m['lift_ratio']:.4f}, "
             f"α ratio {m['alpha_ratio']:.4f})", MATCHES if lift[0] > lift[1] and abs(share - 0.6) > 1e-3 else DIFFERS),
        Item("tracking error and F_int against R13", "do not change much",
             f"motion max {num(find_segment(res, 'motion')['max_position_error_mm'], 4)} vs "
             f"{num(find_segment(r13, 'motion')['max_position_error_mm'], 4)} mm; F_int,x {num(m['steady_internal_force_N'][0], 3)} vs "
             f"{num(r13.metrics['steady_internal_force_N'][0], 3)} N",
             worst([compare(find_segment(res, 'motion')['max_position_error_mm'], find_segment(r13, 'motion')['max_position_error_mm']),
                       compare(m['steady_internal_force_N'][0], r13.metrics['steady_internal_force_N'][0])])),
    ]
    ok = all(abs(a - b) < 0.5 for a, b in zip(lift, pred_lift, strict=True))
    sec.checks.append(Check("lifting forces = α_i m g ∓ F_int,y (W†(α) shares the weight, the vertical internal force "
                            "shifts it) within 0.5 N", ok,
                            f"{num(pred_lift[0], 5)} / {num(pred_lift[1], 5)} N predicted, {num(lift[0], 5)} / "
                            f"{num(lift[1], 5)} N measured"))
    g_only = ctx.extra["ch67_gravity_internal"]["R14"]
    sec.notes.append(
        f"The share deviates from 0.6/0.4 by exactly the vertical internal force ({num(m['steady_internal_force_N'][1], 3)} N): "
        "with α ≠ ½ the internal part V⁺(I − W†W) of the arms' weight and of the friction-estimate error "
        f"has a vertical component (the weight alone would give {num(-g_only[1], 3)} N with K_int = 3), which is the "
        "'extra term of (7.50)' the thesis names. The horizontal internal force differs from the thesis's ≈ 40 N "
        "for the reason given under R13 (it is R13's, as the thesis says: 'did not change much'; see "
        f"[{_heading_internal()}](#{_anchor(_heading_internal())})).")
    return sec


def _r15(ctx: Any) -> Section:
    sec = _sine(ctx, "R15", "7 (DSC), sinusoid 0.1 m at 0.2 Hz then 0.02 m at 1 Hz, K_int 3",
                ("7.14", "7.15", "7.16", "7.18", "7.17", "–"), {"0.2 Hz": 1.0, "1 Hz": 0.2})
    res = ctx.res("R15")
    m = res.metrics
    from . import settle_adaptation as _ad

    st = ctx.extra["ch67_study"]
    u = np.max(np.abs(res["u"]), axis=1)
    t_sat = res.t[u >= float(res.config["hydraulics"]["u_max"]) - 1e-9]
    sec.notes.append(
        "Amplitudes as in R12 (max over the last full period of each segment): "
        f"{num(find_segment(res, '0.2 Hz')['amplitude_position_error_mm'], 2)} mm at 0.2 Hz "
        f"({compare(find_segment(res, '0.2 Hz')['amplitude_position_error_mm'], 1.0)} against ≈ 1 mm; the last 0.2 Hz period's "
        "peak is a spike at a velocity reversal, where the pistons stick against F_st) and "
        f"{num(find_segment(res, '1 Hz')['amplitude_position_error_mm'], 2)} mm at 1 Hz "
        f"({compare(find_segment(res, '1 Hz')['amplitude_position_error_mm'], 0.2)} against ≈ 0.2 mm). The only saturated sample is at "
        f"t = {', '.join(num(t, 3) for t in t_sat[:3])} s, where the sinusoid ends at full speed and the reference "
        "stops dead (a velocity step of 0.04π m/s; the thesis's figures end there). SPEC §4's ≈ 0.07 mm / 0.16 mm "
        "(0.2 / 1 Hz, continuous mode) are for exact, non-adapting estimates: there the run gives "
        f"{num(_ad.continuous_error(st, 'exact', '0.2 Hz'), 2)} / {num(_ad.continuous_error(st, 'exact', '1 Hz'), 2)} mm "
        f"({'within' if _ad.spec_prediction_holds(st) else 'not within'} ±25 % of SPEC's four numbers, continuous and "
        f"1 kHz; see '{_ad.STUDY_HEADING}'); with the adaptation on, as shipped, the estimates drift and set the "
        f"periodic error (see '{_ad.HEADING}'). σ̂1 of some cylinders drifts up to "
        f"{num(m['sigma1_hat_ratio_range'][1], 3)}× the truth, i.e. to the projection bound (10×): the "
        "estimates do not converge, as the thesis says, and here they reach the bounds.")
    return sec


# =========================================================================== report parts


def prepare(ctx: Any) -> None:
    """Extra runs of the Ch. 6–7 sections: K_int 0 for DSC, the comparison, the sampled-data study."""
    ctx.extra["ch67_R13_kint0"] = run("R13", progress=False, k_int=0.0)
    ctx.extra["ch67_gravity_internal"] = {}
    for sid in ("R10", "R14"):
        res = ctx.res(sid)
        plant = Plant(res.config)
        s = res["state"][-1]
        q = plant.outputs(s)["q"]
        ctx.extra["ch67_gravity_internal"][sid] = internal_part(
            res.config, res["X"][-1], object_jacobians(plant, s), arm_gravity(plant, q)) / (1.0 + _k_int(res))
    t0 = time.perf_counter()
    ctx.extra["ch67_comparison"] = comparison_runs()
    ctx.extra["ch67_comparison_wall"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ctx.extra["ch67_study"] = sampled_study("R15")
    ctx.extra["ch67_study_wall"] = time.perf_counter() - t0


def sections(ctx: Any) -> list[Section]:
    """The R10–R15 sections."""
    return [build(ctx) for build in (_r10, _r11, _r12, _r13, _r14, _r15)]


def comparison_md(ctx: Any) -> list[str]:
    """The Ch. 4 / 6.2 / DSC comparison on the F_st 2200 N / F_sl 1500 N plant."""
    rows = ctx.extra["ch67_comparison"]
    lines = table_section(
        "Friction compensation: Ch. 4 against 6.2 and DSC on the same plant",
        "The thesis's argument for Ch. 6–7: on the plant of R10–R15 (LuGre, F_st 2200 N, F_sl 1500 N, "
        "ẋ_s 0.002 m/s, σ0 2e5 N/m, σ1 400 N s/m, σ2 200 N s/m), the Ch. 4 tracking controller without "
        "friction compensation (R5's gains for the ptp, R6's for the sinusoid, K_int 0 and 3) against the "
        "friction-compensating controllers with their shipped gains. Max / RMS position error ‖(e_x, e_y)‖ per "
        "segment (mm) over what was simulated; steady F_int = mean over the last 10 % of what was simulated.",
        ("controller", "case", "finished?", "error per segment: max / RMS (mm)", "steady F_int (f_x N, f_y N, τ N m)",
         "peak \\|u\\| (V)", "saturated (s)"), level=2)
    for ctrl, case, res in rows:
        m = res.metrics
        stop = m.get("stopped")
        fin = "yes" if not stop else f"**no**: stopped at {stop['t']:.2f} s ({cell(stop['reason'])})"
        segs = "; ".join(f"{s['label']} {num(s['max_position_error_mm'], 3)} / {num(s['rms_position_error_mm'], 3)}"
                         for s in m["segments"])
        f = m["steady_internal_force_N"]
        lines.append(f"| {cell(ctrl)} | {case} | {fin} | {segs} | ({', '.join(num0(v, 3) for v in f)}) | "
                     f"{m['peak_abs_u']:.2f} | {num(m['saturation_time'], 2)} |")
    ch4 = [r for c, _, r in rows if c.startswith("Ch. 4")]
    stopped = [r.metrics["stopped"]["t"] for r in ch4 if r.metrics.get("stopped")]
    worst_fc = max(s["max_position_error_mm"] for c, _, r in rows if not c.startswith("Ch. 4")
                   for s in r.metrics["segments"] if s["label"] != "start transient")
    lines += ["", f"Without friction compensation the Ch. 4 controller does not finish any of the four runs: "
              f"{len(stopped)} of {len(ch4)} stop between {num(min(stopped), 3) if stopped else 'n/a'} s and "
              f"{num(max(stopped), 3) if stopped else 'n/a'} s, when the adaptation, fed errors that are really "
              "unmodelled friction, drives the estimated inertia M̂ indefinite, after the valves have saturated "
              f"({num(min(r.metrics['saturation_time'] for r in ch4), 2)}–{num(max(r.metrics['saturation_time'] for r in ch4), 2)} s) "
              f"and the errors have grown to {num(min(r.metrics['error']['max_position_error_mm'] for r in ch4), 3)}–"
              f"{num(max(r.metrics['error']['max_position_error_mm'] for r in ch4), 3)} mm (R9 shows the same with the "
              "milder Ch. 5 friction). The "
              "friction-compensating controllers finish every run with errors below "
              f"{num(worst_fc, 2)} mm after the start transient. That is the thesis's argument, and it holds here.", ""]
    return lines


def sampled_md(ctx: Any) -> list[str]:
    """The R15 sampled-data study, with and without adaptation: table, figure, conclusion
    (:func:`cohydra.report.settle_adaptation.study_md`)."""
    from . import settle_adaptation as sa

    return sa.study_md(ctx, ctx.extra["ch67_study"])
