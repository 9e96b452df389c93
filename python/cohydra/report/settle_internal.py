# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Report part: the internal force under force feedback and the initial estimates of Ch. 4 / 6.2 / DSC.

Two sections of the reproduction report (called by :mod:`cohydra.report.driver`):

* **the internal force with force feedback** (R11, R13): the steady internal force at rest,
  (6.86)/(7.55), split into the internal part of the arms' weight (the geometry), of the σ̂0 error and
  of the bristle-state error ẑ0 − z, each divided by 1 + K_int (:func:`decompose`); runs that switch each
  cause off one at a time from an all-exact run (:func:`cause_runs`); and which reading of the thesis's
  ≈ 40 N the numbers are consistent with;
* **initial estimates and the projection** (R9, R9b, R10–R13, R15): the region of initial friction
  estimates σ̂(0)/σ (and θ̂(0)/θ) for which 6.2 and DSC complete their runs (:func:`region`), and the
  Ch. 4 / 6.2 adaptation laws with the discontinuous projection (7.10) (`controller.projection = true`,
  :func:`projection_runs`).

The runs, their summaries and the studies' settings are in :mod:`cohydra.report.settle_internal_runs`, the
figures in :mod:`cohydra.report.settle_internal_figures`. Every run goes through :func:`guarded_run`, with a step budget (``simulation.max_steps``): with
under-estimated friction some runs end in a collapse of the integrator's step (pressures at the cavitation
floor and the relief limit, the valves saturated), which would otherwise crawl on for hours.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..scenario import load_scenario
from .analysis import static_arm_internal
from .format import cell, num, num0
from .model import MATCHES, compare
from .settle_internal_figures import causes_figure, projection_figure, region_figure
from .settle_internal_runs import (CAUSE_BASES, CAUSES, FRICTION_SCALES, PROJECTION_SIDS, R9B_LONG_S, REGION_SIDS,
                                   RK4_DT, STEPS_PER_S, THESIS_F_INT_N, THETA_SCALES, THETA_SIDS, finished,
                                   guarded_run, guarded_runs, outcome)

__all__ = ["HEADING_ESTIMATES", "HEADING_INTERNAL", "cause_runs", "explains", "md", "pose_scan", "prepare",
           "projection_runs", "r9b_verdict", "region", "resolve_stalls", "stall_probe", "theta_region"]

#: The report headings (the ``explains()`` targets).
HEADING_INTERNAL = "Internal force with force feedback: what the steady value is made of (R11, R13)"
HEADING_ESTIMATES = "Initial estimates and the projection (7.10) on the Ch. 4 and 6.2 laws (R9, R9b, R10–R15)"




def cause_runs(bases: Mapping[str, str] = CAUSE_BASES) -> dict[str, dict[str, dict[str, Any]]]:
    """Per controller, :data:`CAUSES` on its K_int 3 scenario: {controller: {key: summary}}."""
    tasks = [(sid, changes) for sid in bases.values() for _, _, changes in CAUSES]
    rows = iter(guarded_runs(tasks))
    return {ctrl: {key: next(rows) for key, _, _ in CAUSES} for ctrl in bases}


def region(sids: Sequence[str] = tuple(REGION_SIDS), scales: Sequence[float] = FRICTION_SCALES
           ) -> dict[str, list[dict[str, Any]]]:
    """Each scenario at each initial friction estimate σ̂(0)/σ (σ̂0, σ̂1, σ̂12 alike): {sid: [summary per scale]}."""
    rows = iter(guarded_runs([(sid, {"controller.friction_hat0_scale": float(s)}) for sid in sids for s in scales]))
    out = {sid: [{"scale": float(s), "sid": sid, **next(rows)} for s in scales] for sid in sids}
    resolve_stalls([r for v in out.values() for r in v], lambda r: r["sid"],
                   lambda r: {"controller.friction_hat0_scale": r["scale"]})
    return out


def theta_region(sids: Sequence[str] = THETA_SIDS, scales: Sequence[float] = THETA_SCALES
                 ) -> dict[str, list[dict[str, Any]]]:
    """Each scenario at each θ̂(0)/θ of the robots (object and friction estimates as shipped)."""
    rows = iter(guarded_runs([(sid, {"controller.theta_hat0_scale_robot": float(s)}) for sid in sids for s in scales]))
    return {sid: [{"scale": float(s), **next(rows)} for s in scales] for sid in sids}


def projection_runs(sids: Sequence[str] = PROJECTION_SIDS, low_scales: Sequence[float] = (0.5, 0.6, 0.7, 0.8)
                    ) -> dict[str, dict[str, Any]]:
    """Each scenario without and with `controller.projection = true` (bounds: the default
    [0.1, 10] × nominal of every estimate, as DSC's), R9b with the projection also over
    :data:`R9B_LONG_S`, and R10 with the projection at the initial friction estimates where it
    fails without (0.5–0.8×). Keys ``{sid}``, ``{sid}_proj``, ``R9b_proj_long``, ``R10_proj_fr{s}``."""
    proj = {"controller.projection": True}
    tasks: dict[str, tuple[str, dict[str, Any] | None]] = {}
    for sid in sids:
        tasks[sid] = (sid, None)
        tasks[f"{sid}_proj"] = (sid, proj)
    tasks["R9b_proj_long"] = ("R9b", {**proj, "simulation.duration": R9B_LONG_S})
    for s in low_scales:
        tasks[f"R10_proj_fr{s:g}"] = ("R10", {**proj, "controller.friction_hat0_scale": s})
    out = dict(zip(tasks, guarded_runs(list(tasks.values())), strict=True))
    for key, row in out.items():
        row["task"] = tasks[key]
    resolve_stalls(list(out.values()), lambda r: r["task"][0], lambda r: dict(r["task"][1] or {}))
    return out




def resolve_stalls(rows: Sequence[dict[str, Any]], sid_of: Any, changes_of: Any, extra_s: float = 1.0) -> None:
    """Rerun every stalled row with fixed-step RK4 (:data:`RK4_DT`) up to ``extra_s`` past the stall, in place
    (``row["rk4"]``): the outcome the adaptive integrator could not reach. ``sid_of(row)``, ``changes_of(row)``
    give the row's scenario and changes."""
    todo = [r for r in rows if "stalled" in r]
    tasks = [(sid_of(r), {**changes_of(r), "simulation.integrator": "rk4", "simulation.dt": RK4_DT,
                          "simulation.duration": round(float(r["stalled"]) + extra_s, 3)}) for r in todo]
    for r, got in zip(todo, guarded_runs(tasks), strict=True):
        r["rk4"] = got


def stall_probe(reg: Mapping[str, Sequence[Mapping[str, Any]]], before: float = 0.1) -> dict[str, Any] | None:
    """The first stalled run of the region study, rerun to ``before`` s ahead of where it stalled: its
    pressure range and valves at the end (what the plant is doing when the step size collapses)."""
    for sid, rows in reg.items():
        for r in rows:
            if "stalled" in r and r["stalled"] > before:
                t = round(float(r["stalled"]) - before, 3)
                got = guarded_run(sid, {"controller.friction_hat0_scale": r["scale"], "simulation.duration": t})
                return {"sid": sid, "scale": r["scale"], "t": t, "row": got}
    return None


def pose_scan(sid: str = "R11", xs: Sequence[float] = (1.0, 1.15, 1.3),
              ys: Sequence[float] = tuple(np.linspace(-0.7, 0.1, 33))) -> dict[str, Any]:
    """The arms' weight's internal force −V⁺(I − W†W)J⁻ᵀG_m (no feedback, N, N, N m) at rest over object poses
    (x, y, ψ = 0) of the scenario's plant; poses the arms cannot reach are nan."""
    cfg = load_scenario(sid).plant_config
    f = np.full((len(xs), len(ys), 3), np.nan)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            try:
                f[i, j] = static_arm_internal(cfg, [float(x), float(y), 0.0])
            except Exception:  # noqa: BLE001  # an unreachable pose
                continue
    ref = load_scenario(sid).to_dict()["reference"]
    end = np.asarray(ref["start"], dtype=np.float64) + np.asarray(ref["delta"], dtype=np.float64)
    return {"xs": list(xs), "ys": list(ys), "f": f, "end": end.tolist(),
            "f_end": static_arm_internal(cfg, end.tolist()).tolist()}


def prepare(ctx: Any) -> None:
    """All runs of the two sections into ``ctx.extra["internal"]``."""
    import time

    t0 = time.perf_counter()
    reg = region()
    ctx.extra["internal"] = {"causes": cause_runs(), "region": reg, "theta_region": theta_region(),
                             "projection": projection_runs(), "pose_scan": pose_scan(), "stall": stall_probe(reg)}
    ctx.extra["internal"]["wall"] = time.perf_counter() - t0


# =========================================================================== report text


def _w(v: Sequence[float] | None, digits: int = 3) -> str:
    return "n/a" if v is None else "(" + ", ".join(num0(float(a), digits) for a in v) + ")"


def _cell(row: Mapping[str, Any]) -> str:
    if finished(row):
        return f"✓ {num(row['max_error_mm'], 3)} mm, sat {num(row['saturation_s'], 2)} s, F_int,x {num(row['f_int_steady'][0], 3)} N"
    return "✗ " + outcome(row)


def _thesis_readings(e: Mapping[str, Any]) -> list[tuple[str, float, float]]:
    """(reading, 6.2 value, DSC value) of the horizontal internal force for each reading of the thesis's 40 N."""
    c = e["causes"]
    reg = e["region"]

    def at(sid: str, s: float) -> float:
        row = next((r for r in reg.get(sid, []) if abs(r["scale"] - s) < 1e-9), None)
        return row["f_int_steady"][0] if row is not None and finished(row) else float("nan")

    def at_theta(sid: str, s: float) -> float:
        row = next((r for r in e["theta_region"].get(sid, []) if abs(r["scale"] - s) < 1e-9), None)
        return row["f_int_steady"][0] if row is not None and finished(row) else float("nan")

    f = np.asarray(e["pose_scan"]["f"])[:, :, 0]
    geo_max = float(np.nanmax(np.abs(f))) / 4.0
    return [
        ("steady, K_int 3, shipped estimates (the R11 / R13 rows)",
         c["6.2"]["shipped"]["f_int_steady"][0], c["DSC"]["shipped"]["f_int_steady"][0]),
        ("steady, K_int 3, every estimate exact (the arms' weight alone)",
         c["6.2"]["exact"]["f_int_steady"][0], c["DSC"]["exact"]["f_int_steady"][0]),
        ("steady, K_int 3, the arms' weight alone at the most favourable pose scanned (max |·| ÷ 4)", geo_max, geo_max),
        ("steady, K_int 0, shipped estimates", c["6.2"]["shipped_k0"]["f_int_steady"][0],
         c["DSC"]["shipped_k0"]["f_int_steady"][0]),
        ("steady, K_int 3, σ̂(0) = 0.5 σ (adapting; θ̂, φ̂ as shipped)", at("R11", 0.5), at("R13", 0.5)),
        ("steady, K_int 3, θ̂(0) = 0.5 θ for the robots (adapting; σ̂ 1.5×)", at_theta("R11", 0.5), at_theta("R13", 0.5)),
        ("peak |F_int,x| during the motion, K_int 3, shipped estimates",
         c["6.2"]["shipped"]["f_int_peak_x_motion"], c["DSC"]["shipped"]["f_int_peak_x_motion"]),
    ]


def _internal_md(ctx: Any, e: Mapping[str, Any]) -> list[str]:
    c = e["causes"]
    s62, sdsc = c["6.2"]["shipped"], c["DSC"]["shipped"]
    lines = [f"## {HEADING_INTERNAL}", "",
             f"The thesis reports a horizontal internal force of ≈ {THESIS_F_INT_N:g} N three times: for R5 (Ch. 4, no "
             "force feedback, steady), for R11 (6.2, K_int 3: 'noticeably reduced to 40N') and for R13 (DSC, K_int 3). "
             f"cohydra gives {num(s62['f_int_steady'][0], 3)} N (R11) and {num(sdsc['f_int_steady'][0], 3)} N (R13). At rest "
             "(6.86)/(7.55) say F_int = −(1 + K_int)⁻¹ V⁺(I − W†W) J⁻ᵀ (G_m + J̄ (F_fc − F̂_fc)), and with "
             "F_fc − F̂_fc = σ0 z − σ̂0 ẑ0 at ẋ = 0 that is the sum of three parts, each divided by 1 + K_int: the "
             "internal part of the arms' weight G_m (fixed by the geometry at the end pose), of the σ̂0 error "
             "(σ0 − σ̂0) ẑ0 and of the bristle-state error σ0 (z − ẑ0). θ̂ and φ̂ have no share: the controllers apply "
             "their model through W† only (J̄⁻¹Jᵀ W† τ^d), which has no internal part; they can act only through the "
             "history (the steady error, the friction states). All runs below are R11 (6.2) and R13 (DSC) with one "
             "change each; 'exact' = θ̂, φ̂, σ̂0, σ̂1, σ̂12 started at the truth with `adapt = false`.", "",
             "### The steady internal force part by part", "",
             "| controller | case | measured F_int at the end (f_x N, f_y N, τ N m) | arms' weight | σ̂0 error | bristle state | "
             "residual |", "|---|---|---|---|---|---|---|"]
    worst_res = 0.0
    for ctrl in c:
        for key, label, _ in CAUSES:
            row = c[ctrl][key]
            if "parts" not in row:
                lines.append(f"| {ctrl} | {label} | {outcome(row)} | | | | |")
                continue
            p = row["parts"]
            worst_res = max(worst_res, float(np.max(np.abs(p["residual"]))))
            lines.append(f"| {ctrl} | {label} | {_w(p['measured'])} | {_w(p['geometry'])} | {_w(p['sigma0'])} | "
                         f"{_w(p['bristle'])} | {_w(p['residual'], 2)} |")
    ex62, exd = c["6.2"]["exact"], c["DSC"]["exact"]
    k0 = c["6.2"]["exact_k0"]["f_int_end"][0] / ex62["f_int_end"][0]
    d_theta = [c[k]["exact_theta"]["f_int_end"][0] - c[k]["exact"]["f_int_end"][0] for k in c]
    d_theta_ad = [c[k]["shipped"]["f_int_end"][0] - c[k]["shipped_theta1"]["f_int_end"][0] for k in c]
    p62 = s62["parts"]
    spans = []
    for sid, ctrl in (("R11", "6.2"), ("R13", "DSC")):
        rows = [r for r in e["theta_region"].get(sid, []) if finished(r) and "parts" in r]
        if rows:
            fx = [r["f_int_steady"][0] for r in rows]
            sg = [r["parts"]["sigma0"][0] for r in rows]
            spans.append(f"{num(min(fx), 3)} to {num(max(fx), 3)} N for {ctrl} ({sid}; σ̂0 part {num(min(sg), 3)} to "
                         f"{num(max(sg), 3)} N)")
    theta_span = "; ".join(spans) or "n/a"
    lines += ["", f"The three parts add up to the measured force in every run: the largest residual component is "
              f"{num(worst_res, 2)} (N or N m). What they show, one factor at a time:", "",
              f"- **All estimates exact**: F_int = {_w(ex62['f_int_end'])} (6.2) and {_w(exd['f_int_end'])} (DSC) "
              f"— the arms' weight alone, {_w(ex62['parts']['geometry'])} ÷ (1 + 3); with K_int 0 it is "
              f"{_w(c['6.2']['exact_k0']['f_int_end'])}, {num(k0, 4)}× as much, and "
              f"{num(abs(c['6.2']['exact_k0']['f_int_end'][0]), 3)} N "
              f"{compare(c['6.2']['exact_k0']['f_int_end'][0], THESIS_F_INT_N)} the thesis's R5 value (≈ 40 N, at the "
              "same end pose without feedback): the arms' weight term of the thesis's geometry and ours agree.",
              f"- **K_int**: divides everything by 1 + K_int (shipped runs: {num(c['6.2']['shipped_k0']['f_int_end'][0], 3)} → "
              f"{num(s62['f_int_end'][0], 3)} N for 6.2, {num(c['DSC']['shipped_k0']['f_int_end'][0], 3)} → "
              f"{num(sdsc['f_int_end'][0], 3)} N for DSC).",
              f"- **θ̂, φ̂ (initial estimates, drift)**: no direct share. Held at the shipped start with exact friction "
              f"and no adaptation, F_int,x moves by {' / '.join(num(d, 2) for d in d_theta)} N (6.2 / DSC), all of it "
              "through the bristle part (the wrong model leaves a steady position error, and the bristle observer's "
              "correction Γ_z⁻¹J_aᵀ(s1 + s2) moves ẑ0 away from z). With adaptation on, θ̂ acts through the friction "
              "adaptation, which s1 + s2 drives: starting θ̂, φ̂ exact instead of as shipped changes F_int,x by "
              f"{' / '.join(num(d, 2) for d in d_theta_ad)} N, but the robots' θ̂(0)/θ over "
              f"{num(min(THETA_SCALES), 2)}–{num(max(THETA_SCALES), 2)} (next section) spans {theta_span} — "
              "in its σ̂0 part, not in the arms' weight part.",
              f"- **Friction estimates**: this is what moves the force. In the shipped R11 the σ̂0 error adds "
              f"{num(p62['sigma0'][0], 3)} N to the arms' weight's {num(p62['geometry'][0], 3)} N (the 1.5× start over-compensates "
              "the dry friction, σ̂0 adapts slowly, and the internal part of that error has the opposite sign), so the "
              "two nearly cancel; held at 1.5× from an exact start: "
              f"{num(c['6.2']['exact_fr15']['f_int_end'][0], 3)} N, held at 0.5×: "
              f"{num(c['6.2']['exact_fr05']['f_int_end'][0], 3)} N (6.2); DSC {num(c['DSC']['exact_fr15']['f_int_end'][0], 3)} "
              f"and {num(c['DSC']['exact_fr05']['f_int_end'][0], 3)} N.",
              f"- **End pose**: 0.15 m up instead of 0.3 m, the arms' weight term is "
              f"{num(c['6.2']['exact_pose']['parts']['geometry'][0], 3)} N (K_int 3) instead of {num(ex62['parts']['geometry'][0], 3)} N; "
              "the lower panel of the figure shows it over heights and three x positions.", ""]
    if ctx.figures:
        link = ctx.save("R11", "internal_causes", causes_figure(c, e["pose_scan"]))
    else:
        link = "figures/R11/internal_causes.png"
    lines += [f"![the steady internal force split into its causes]({link})", "",
              "*Top: steady F_int,x of each run (diamonds) and its three parts (bars; plain 6.2, hatched DSC). Bottom: the "
              "arms' weight term over object poses, without feedback (solid) and divided by 1 + K_int = 4 (dotted).*", ""]
    readings = _thesis_readings(e)
    lines += ["### Which reading of the thesis's 40 N the numbers fit", "",
              "| reading | 6.2 (N) | verdict | DSC (N) | verdict |", "|---|---|---|---|---|"]
    for lab, a, b in readings:
        lines.append(f"| {cell(lab)} | {num(a, 3)} | {compare(a, THESIS_F_INT_N)} | {num(b, 3)} | "
                     f"{compare(b, THESIS_F_INT_N)} |")
    fits = [lab for lab, a, b in readings if compare(a, THESIS_F_INT_N) == MATCHES
            and compare(b, THESIS_F_INT_N) == MATCHES]
    reg = e["region"]
    ok = {sid: [r["scale"] for r in reg[sid] if finished(r)
                and compare(r["f_int_steady"][0], THESIS_F_INT_N) == MATCHES] for sid in ("R11", "R13")}
    r10_low = [r["scale"] for r in reg["R10"] if not finished(r)]
    geo_max = readings[2][1]
    lines += ["", f"Readings that match the thesis's ≈ {THESIS_F_INT_N:g} N (within 25 %) for both controllers: "
              + "; ".join(f"*{f}*" for f in fits) + ". " +
              f"The geometry is not the cause: at the end pose the arms' weight alone gives "
              f"{num(abs(readings[1][1]), 3)} N with K_int 3, no pose scanned gives more than {num(geo_max, 3)} N, and the "
              "thesis's own R5 fixes its term at this pose at ≈ 40 N without feedback, as ours. θ̂ has no direct share, "
              f"but through the friction adaptation a start at 0.5× (robots) gives {num(readings[5][1], 3)} N (6.2, "
              f"{compare(readings[5][1], THESIS_F_INT_N)}) and {num(readings[5][2], 3)} N (DSC, "
              f"{compare(readings[5][2], THESIS_F_INT_N)}). With K_int = 3 and a steady value, as the thesis states, the 40 N needs a "
              "friction-estimate error of the other sign than the shipped 1.5× start: of the σ̂(0)/σ grid (next "
              f"section), {', '.join(f'{s:g}' for s in ok['R11']) or 'none'} give a match for 6.2 (R11) and "
              f"{', '.join(f'{s:g}' for s in ok['R13']) or 'none'} for DSC (R13) — friction estimates started low, as "
              "the thesis's 'at least 50 % off' of Ch. 4 would have them at 0.5×. The thesis does not print these "
              "initial estimates, so this is the reading its numbers are consistent with, not a proof; it "
              "has a cost here: started that low, 6.2 without feedback (R10) does not complete "
              f"(σ̂(0)/σ ≤ {num(max(r10_low), 2) if r10_low else 'n/a'} fails), while the thesis shows R10. The 'great "
              "improvement' from R10 to R11 in the thesis's words fits the motion peak too (R10 → R11 peak "
              f"{num(c['6.2']['shipped_k0']['f_int_peak_x_motion'], 3)} → {num(s62['f_int_peak_x_motion'], 3)} N).", ""]
    return lines


def _first_ok(rows: Sequence[Mapping[str, Any]]) -> float | None:
    """The smallest scale from which every larger scale of ``rows`` finished (None if the largest failed)."""
    best = None
    for r in sorted(rows, key=lambda r: -r["scale"]):
        if not finished(r):
            break
        best = r["scale"]
    return best


def _proj_row(key: str, r: Mapping[str, Any]) -> str:
    if "error" in r or "stalled" in r:
        return f"| {key} | {outcome(r)} | | | | | | |"
    th = r.get("theta_ratio")
    return (f"| {key} | {outcome(r)} | {num(r['max_error_mm'], 3)} | {num(r['final_error_mm'], 2)} | "
            f"{_w(r['f_int_end'])} | {num(r['f_int_peak_x'], 3)} | {num(r['saturation_s'], 2)} | "
            f"{'n/a' if th is None else f'[{num(th[0], 2)}, {num(th[1], 2)}]'} |")


def r9b_verdict(proj: Mapping[str, Mapping[str, Any]], large_mm: float = 1.0) -> dict[str, Any]:
    """The thesis's R9b statement 'smaller F_int, large steady position error' against R9, both with the projection.

    Smaller F_int: max |F_int,x| of R9b below R9's over R9's run (R9 up to its stop). Steady error: the error
    at the end of R9b (6 s and :data:`R9B_LONG_S`) above ``large_mm`` (the thesis's transient error of R5 is ≈ 1 mm).
    """
    r9, r9b, long = proj["R9_proj"], proj["R9b_proj"], proj["R9b_proj_long"]
    t9 = float(r9["t_end"])
    t, f = np.asarray(r9b["series"]["t"]), np.abs(np.asarray(r9b["series"]["f_int_x"]))
    f9b = float(np.max(f[t <= t9])) if np.any(t <= t9) else float("nan")
    f9 = float(np.max(np.abs(r9["series"]["f_int_x"])))
    te, ee = np.asarray(r9b["series"]["t"]), np.asarray(r9b["series"]["e_mm"])
    return {"r9_finished": finished(r9), "r9b_finished": finished(r9b), "t9": t9, "f9": f9, "f9b": f9b,
            "smaller": f9b < f9, "final": float(r9b["final_error_mm"]), "final_long": float(long["final_error_mm"]),
            "peak": float(np.max(ee)), "t_peak": float(te[int(np.argmax(ee))]),
            "steady_large": finished(r9b) and r9b["final_error_mm"] > large_mm and long["final_error_mm"] > large_mm,
            "large_mm": large_mm}


def _stall_text(probe: Mapping[str, Any] | None) -> str:
    if not probe or not finished(probe["row"]):
        return ""
    r = probe["row"]
    return (f" ({probe['sid']} at σ̂(0)/σ = {probe['scale']:g}, rerun to "
            f"{num(probe['t'], 3)} s, just before its stall: {r['u_end_saturated']} of {r['n_valves']} valves saturated "
            f"at the end, max error {num(r['max_error_mm'], 3)} mm, chamber pressures "
            f"{num(r['p_min'] / 1e6, 3)}–{num(r['p_max'] / 1e6, 3)} MPa over the run against the cavitation floor "
            f"{num(r['p_cav'] / 1e6, 3)} MPa and the relief pressure {num(r['p_relief'] / 1e6, 3)} MPa)")


def _estimates_md(ctx: Any, e: Mapping[str, Any]) -> list[str]:
    reg, th, proj = e["region"], e["theta_region"], e["projection"]
    lines = [f"## {HEADING_ESTIMATES}", "",
             "The shipped R10–R15 start σ̂0, σ̂1, σ̂12 at 1.5× the truth; the scenario notes say that under-estimated "
             "friction fails. The thesis does not print its initial friction estimates. Below: every Ch. 6–7 "
             f"scenario at σ̂(0)/σ = {', '.join(f'{s:g}' for s in FRICTION_SCALES)} (σ̂0, σ̂1, σ̂12 alike; θ̂, φ̂ as "
             "shipped), then the robots' θ̂(0)/θ at the shipped friction start, then the Ch. 4 and 6.2 laws with "
             "the projection (7.10). ✓ = finished (max ‖(e_x, e_y)‖ over the run, saturated time, steady F_int,x); "
             "✗ = did not. 'Integrator stalled' = the adaptive integrator's step size collapsed: the run used up "
             f"its budget of {STEPS_PER_S:,} steps per simulated second (a normal run takes about 1,000) and was "
             "stopped there (`simulation.max_steps`)"
             + _stall_text(e.get("stall")) + f"; each such run is rerun with fixed-step RK4 ({num(RK4_DT * 1e6, 2)} µs) "
             "to a second past that point, which shows how it ends.", "",
             "### Initial friction estimates: where 6.2 and DSC complete", "",
             "| σ̂(0)/σ | " + " | ".join(f"{sid} ({REGION_SIDS[sid][0]}, {REGION_SIDS[sid][1]})" for sid in reg) + " |",
             "|---|" + "---|" * len(reg)]
    for k, row in enumerate(next(iter(reg.values()))):
        lines.append(f"| {row['scale']:g} | " + " | ".join(_cell(reg[sid][k]) for sid in reg) + " |")
    if ctx.figures:
        link = ctx.save("R10", "friction_start_region", region_figure(reg, th, proj))
    else:
        link = "figures/R10/friction_start_region.png"
    lines += ["", f"![region of initial estimates]({link})", "",
              "*Top: max position error against σ̂(0)/σ (× at the top: not finished; + : R10 with the projection; R10 and R11 coincide where both finish). "
              "Middle: steady F_int,x; grey: the thesis's ≈ 40 N ± 25 %. Bottom: max error against θ̂(0)/θ.*", ""]
    first = {sid: _first_ok(rows) for sid, rows in reg.items()}
    failed = [r.get("rk4", r) for rows in reg.values() for r in rows if not finished(r)]
    fail_md = bool(failed) and all(f.get("stopped") and "positive definite" in f["stopped"]["reason"] for f in failed)
    all_ok = [sid for sid, rows in reg.items() if all(finished(r) for r in rows)]
    best = {sid: min((r for r in rows if finished(r)), key=lambda r: r["max_error_mm"], default=None)
            for sid, rows in reg.items()}
    found = {sid: b for sid, b in best.items() if b is not None}
    lines += [
        f"Finished over the whole range: {', '.join(all_ok) or 'none'}. "
        + "; ".join(f"{sid} finishes from σ̂(0)/σ = {num(first[sid], 2)} up" for sid in reg
                    if sid not in all_ok and first[sid] is not None)
        + ". So 6.2 does not need the 1.5× start: only the ptp without force feedback (R10) fails, and only with "
        "under-estimated friction"
        + (" (each of those runs ends with M̂ indefinite: the adaptation drifts, as in R9)" if fail_md else "")
        + "; with K_int 3 (R11) and on the sinusoid (R12) it completes at every start. The "
        "smallest errors are not at 1.5×: "
        + ", ".join(f"{sid} {num(found[sid]['max_error_mm'], 3)} mm at {found[sid]['scale']:g}×" for sid in reg
                    if sid in found)
        + ". The steady internal force is linear in the start (middle panel), which is the friction part of the "
        "previous section.", ""]
    lines += ["| θ̂(0)/θ (robots) | " + " | ".join(th) + " |", "|---|" + "---|" * len(th)]
    for k, row in enumerate(next(iter(th.values()))):
        lines.append(f"| {row['scale']:g} | " + " | ".join(_cell(th[sid][k]) for sid in th) + " |")
    th_ok = all(finished(r) for rows in th.values() for r in rows)
    lines += ["", ("Every θ̂(0)/θ start completes for both controllers" if th_ok else
                   "Not every θ̂(0)/θ start completes (table)") + " at the shipped friction start.", ""]
    v = r9b_verdict(proj)
    lines += ["### The projection (7.10) on the Ch. 4 and 6.2 adaptation laws", "",
              "Thesis Remark 6.2.2(i): the discontinuous projection 'is also applicable for previously developed "
              "controllers'. `controller.projection = true` on the Ch. 4 (`tracking`) and 6.2 (`friction_tracking`) laws "
              "stops an estimate's update at its bound while the update points outwards; the bounds are DSC's "
              "defaults, [0.1, 10] × the nominal value of every estimate (the thesis prints none).", "",
              "| run | outcome | max error (mm) | error at the end (mm) | F_int at the end (f_x N, f_y N, τ N m) | "
              "max \\|F_int,x\\| (N) | saturated (s) | θ̂/θ at the end |", "|---|---|---|---|---|---|---|---|"]
    for key, r in proj.items():
        lines.append(_proj_row(key.replace("_proj_long", f" + projection, {num(R9B_LONG_S, 3)} s")
                               .replace("_proj_fr", " + projection, σ̂(0)/σ = ").replace("_proj", " + projection"), r))
    same = [sid for sid in ("R10", "R11", "R12") if sid in proj and finished(proj[sid]) and finished(proj[f"{sid}_proj"])
            and abs(proj[sid]["max_error_mm"] - proj[f"{sid}_proj"]["max_error_mm"]) < 1e-9]
    rescued = [k for k, r in proj.items() if k.startswith("R10_proj_fr") and finished(r)]
    lines += ["", f"Identical with and without the projection: {', '.join(same) or 'none'} (there it never acts: no "
              "estimate reaches a bound). "
              + (f"R9 still stops, at {num(v['t9'], 3)} s instead of {num(proj['R9']['t_end'], 3)} s: with every θ̂ element "
                 "inside its box M̂(θ̂) can still be indefinite (box bounds on the elements do not keep the combination "
                 "physically consistent)"
                 + (f"; θ̂/θ ends in [{num(proj['R9_proj']['theta_ratio'][0], 2)}, {num(proj['R9_proj']['theta_ratio'][1], 2)}], "
                    + ("both bounds reached. " if proj["R9_proj"]["theta_ratio"][0] <= 0.1 + 1e-9
                       and proj["R9_proj"]["theta_ratio"][1] >= 10.0 - 1e-9 else "inside the bounds. ")
                    if "theta_ratio" in proj["R9_proj"] else ". ") if not v["r9_finished"] else
                 "R9 now finishes. ")
              + (f"R9b, which without it {outcome(proj['R9b'])}, now finishes. " if v["r9b_finished"]
                 else "R9b still stops. ")
              + ("The projection does not rescue 6.2 on R10 with under-estimated friction ("
                 + "; ".join(f"σ̂(0)/σ = {k.split('fr')[1]}: {outcome(r)}" for k, r in proj.items()
                             if k.startswith("R10_proj_fr")) + ")."
                 if not rescued else f"With the projection R10 completes at {', '.join(rescued)}."), "",
              f"**R9b against the thesis** ('smaller F_int, large steady position error'), both with the projection: "
              f"max |F_int,x| up to R9's stop ({num(v['t9'], 3)} s) is {num(v['f9b'], 3)} N for R9b against {num(v['f9'], 3)} N "
              f"for R9 — {'smaller, as the thesis says' if v['smaller'] else 'not smaller'}. The position error of R9b "
              f"peaks at {num(v['peak'], 3)} mm (t = {num(v['t_peak'], 3)} s) and is {num(v['final'], 2)} mm at 6 s and "
              f"{num(v['final_long'], 2)} mm at {num(R9B_LONG_S, 3)} s: "
              + ("a large steady error, as the thesis says." if v["steady_large"] else
                 f"a large transient, not a steady error (criterion: above {num(v['large_mm'], 2)} mm at both ends). The "
                 "thesis's 'large steady-state position error' is not reproduced: with the projection the error "
                 "converges after the transient."), ""]
    if ctx.figures:
        link = ctx.save("R9b", "projection", projection_figure(proj))
    else:
        link = "figures/R9b/projection.png"
    lines += [f"![R9 and R9b with the projection]({link})", "",
              "*R9 (K_int 0) and R9b (K_int 3) without (solid) and with (dashed) the projection (7.10): position "
              "error (log, floored at 1e-6 mm) and F_int,x.*", "", f"(The runs of these two sections took {num(e['wall'], 3)} s.)", ""]
    return lines


def md(ctx: Any) -> list[str]:
    """The two sections (Markdown lines)."""
    e = ctx.extra["internal"]
    return _internal_md(ctx, e) + _estimates_md(ctx, e)


def explains() -> dict[str, str]:
    """Scenario → heading of the section that explains its *differs* row."""
    return {"R11": HEADING_INTERNAL, "R13": HEADING_INTERNAL, "R14": HEADING_INTERNAL, "R9b": HEADING_ESTIMATES}
