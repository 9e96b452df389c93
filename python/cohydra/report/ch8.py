# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""The Ch. 8 part of the reproduction report (the test rig, R16–R19), called by :mod:`cohydra.report.driver`.

Sections R16, R17, R17b, R18, R19; the side-by-side comparison of the thesis's experiments 2 and 3
(proportional control 2000 V/m against DSC without force feedback); and what the thesis could not
do on its hardware — sweeps over the valve time constant, the network delay and the encoder
resolution, each over several noise seeds, showing where the DSC's tracking error and internal force
degrade.

Every rig scenario runs two periods of the 0.2 Hz travel (10 s). The first period carries the
adaptation transient from the initial estimates (θ̂ 1.5×/0.5×, friction 1.5×, φ̂ 0.5×) and the first
velocity reversals; the report gives both periods separately.

Public helpers (also used by the tests): :func:`period_metrics`, :func:`sweep`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..result import SimResult
from ..rig import default_rig_config
from ..scenario import load_scenario, run
from . import ch67 as _ch67
from .analysis import period_metrics
from .figures import RIG_PLOTS, add_figure, standard_figures
from .format import cell, num, section_head, table_head
from .model import Check, DIFFERS, Item, MATCHES, NOT_COMPARED, REL_MATCH, Section, bound, compare, holds

__all__ = ["PLANAR_VALVE_TAUS_MS", "SCENARIOS_CH8", "SWEEPS", "comparison_md", "period_metrics", "planar_valve_md",
           "planar_valve_study", "prepare", "sections", "sweep", "sweeps_md"]

#: The Ch. 8 scenarios, in order.
SCENARIOS_CH8: tuple[str, ...] = ("R16", "R17", "R17b", "R18", "R19")
#: The sweeps: (key, label, unit, values, nominal, log axis). Valve: the spool time constant of
#: actuator 1 (τ = rise time / 2.2; actuator 2's scales with it, 1.5/2 of it), 0 = ideal valves.
SWEEPS: tuple[tuple[str, str, str, tuple[float, ...], float, bool], ...] = (
    ("valve_tau", "spool time constant τ₁ (actuator 2: 0.75 τ₁)", "ms", (0.0, 0.25, 0.5, 0.909, 2.0, 4.0, 8.0), 0.909, False),
    ("network_delay", "network delay", "samples of 1 ms", (0.0, 1.0, 2.0, 3.0, 5.0, 8.0), 1.0, False),
    ("encoder", "encoder resolution", "mm", (0.0, 0.0095, 0.038, 0.15, 0.6, 2.4), 0.038, False),
    ("velocity_cutoff", "velocity-filter cut-off (0: ideal velocity sensor)", "Hz", (0.0, 12.5, 25.0, 50.0, 100.0, 200.0, 400.0), 50.0, False),
)
#: Spool time constants of the planar study (ms); 0.909 ms is the D765's 2 ms rise time / 2.2.
PLANAR_VALVE_TAUS_MS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.909, 2.0, 4.0)
#: Noise seeds of every sweep point.
SEEDS: tuple[int, ...] = (0, 1, 2)



# =========================================================================== analysis helpers




def _rig_changes(key: str, value: float) -> dict[str, Any]:
    if key == "valve_tau":
        if value == 0.0:
            return {"plant.hydraulics.valve_lag": False}
        acts = default_rig_config()["actuators"]
        acts = [dict(a) for a in acts]
        acts[0]["rise_time"] = 2.2 * value * 1e-3
        acts[1]["rise_time"] = 2.2 * 0.75 * value * 1e-3
        return {"plant.hydraulics.valve_lag": True, "plant.actuators": acts}
    if key == "network_delay":
        return {"rig.network_delay": int(value)}
    if key == "network_delay_local":
        return {"rig.network_delay": int(value), "rig.object_position": "local"}
    if key == "network_delay_clock":
        return {"rig.network_delay": int(value), "rig.reference_source": "clock"}
    if key == "encoder":
        return {"rig.sensors.encoder_resolution": value * 1e-3}
    if key == "velocity_cutoff":
        return {"rig.sensors.velocity_cutoff_hz": value}
    raise KeyError(key)


def sweep(key: str, values: Sequence[float], seeds: Sequence[int] = SEEDS, sid: str = "R16") -> list[dict[str, Any]]:
    """R16 with one rig parameter swept, over noise seeds: per value the second-period max |e| (mm)
    and max |F_int| (N) for every seed, and the first-period max |e|."""
    base = load_scenario(sid)
    rows = []
    for v in values:
        per_seed = []
        for seed in seeds:
            sc = base.with_changes({**_rig_changes(key, v), "rig.sensors.seed": int(seed)})
            res = run(sc, progress=False)
            p1, p2 = period_metrics(res, 0), period_metrics(res, 1)
            per_seed.append({"seed": seed, "e1": p1["max_e"], "e2": p2["max_e"], "rms2": p2["rms_e"], "f2": p2["f_abs"],
                             "sat": p1["sat"] + p2["sat"], "stopped": bool(res.metrics.get("stopped"))})
        rows.append({"value": v, "runs": per_seed})
    return rows


def planar_valve_study(sids: Sequence[str] = ("R13", "R15"), taus_ms: Sequence[float] = PLANAR_VALVE_TAUS_MS
                       ) -> dict[str, list[dict[str, Any]]]:
    """The planar benchmark with the spool lag ``hydraulics.valve_tau``: per scenario and τ the
    per-segment max / amplitude of the position error (mm), peak |u|, saturated time and whether it finished."""
    out: dict[str, list[dict[str, Any]]] = {}
    for sid in sids:
        sc = load_scenario(sid)
        changes = dict(sc.to_dict()["plant"].get("changes", {}))
        rows = []
        for tau in taus_ms:
            res = run(sc.with_changes({"plant.changes": {**changes, "hydraulics.valve_tau": tau * 1e-3}}), progress=False)
            m = res.metrics
            rows.append({"tau_ms": tau, "stopped": m.get("stopped"), "peak_u": m["peak_abs_u"], "sat": m["saturation_time"],
                         "segments": {seg["label"]: (seg["max_position_error_mm"], seg.get("amplitude_position_error_mm"))
                                      for seg in m["segments"]}})
        out[sid] = rows
    return out


#: What the planar valve study runs (the paragraph under its heading).
_PLANAR_VALVE_INTRO = ("The thesis's controllers assume an ideal valve (x_sp = K_sp sat(u)) and name the neglected "
                       "valve dynamics first among the open problems (Ch. 9). R13 (DSC, ptp) and R15 (DSC, sinusoid) "
                       "as shipped (continuous mode) with the spool a first-order lag τ ẋ_sp = sat(u) − x_sp "
                       "(`hydraulics.valve_tau`; the controllers still assume the ideal valve). Position error "
                       "‖(e_x, e_y)‖ per segment, max (mm); for the sinusoid's segments also the amplitude over the "
                       "last full period.")


def planar_valve_md(ctx: Any) -> list[str]:
    """Valve dynamics on the planar benchmark: table and figure."""
    st = ctx.extra["ch8_planar_valve"]
    lines = section_head("Valve dynamics on the planar benchmark (the thesis's first open problem)",
                         _PLANAR_VALVE_INTRO, level=2)
    for sid, rows in st.items():
        labels = list(rows[0]["segments"])
        head = ["τ (ms)"] + [f"{lab}: max" + (" / amplitude" if rows[0]["segments"][lab][1] is not None else "")
                             for lab in labels] + ["peak \\|u\\| (V)", "saturated (s)", "finished?"]
        lines += [f"**{sid}**", "", *table_head(head)]
        for r in rows:
            cells = [num(r["tau_ms"], 3)]
            for lab in labels:
                mx, amp = r["segments"].get(lab, (float("nan"), None))
                cells.append(num(mx, 3) + (f" / {num(amp, 3)}" if amp is not None else ""))
            stop = r["stopped"]
            cells += [f"{r['peak_u']:.2f}", num(r["sat"], 2), "yes" if not stop else f"no: {cell(stop['reason'])}"]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax = fig.subplots(1, 1)
    for sid, rows in st.items():
        taus = [r["tau_ms"] for r in rows]
        for lab in rows[0]["segments"]:
            if lab == "start transient":
                continue
            ys = [r["segments"].get(lab, (np.nan, None)) for r in rows]
            ys = [a if a is not None else m for m, a in ys]
            ax.plot(taus, ys, "o-", label=f"{sid} {lab}")
    ax.axvline(0.909, color="k", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_xlabel("spool time constant τ (ms)")
    ax.set_ylabel("position error (mm): amplitude (sine) or max")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle("DSC on the planar benchmark with valve dynamics the controller does not model (dashed: 2 ms rise time)",
                 fontsize=10)
    link = ctx.save("R15", "valve_dynamics", fig)
    r15 = {r["tau_ms"]: r for r in st.get("R15", [])}
    lines += [f"![valve dynamics on the planar benchmark]({link})", "",
              "*Error against the spool time constant, DSC on R13 and R15.*", ""]
    if 0.0 in r15 and 2.0 in r15:
        a0, a2 = r15[0.0]["segments"]["1 Hz"][1], r15[2.0]["segments"]["1 Hz"][1]
        lines += [f"The 1 Hz amplitude of R15 grows from {num(a0, 3)} mm (ideal valve) to {num(a2, 3)} mm at τ = 2 ms "
                  f"({a2 / a0:.1f}×)."]
        small = min((r for r in st["R15"] if 0.0 < r["tau_ms"] < 2.0), key=lambda r: r["segments"]["1 Hz"][1], default=None)
        if small is not None and small["segments"]["1 Hz"][1] < a0:
            lines[-1] += (f" Not monotonic: a small lag reduces it (τ = {num(small['tau_ms'], 3)} ms: "
                          f"{num(small['segments']['1 Hz'][1], 3)} mm), like the zero-order hold in the sampled-data study "
                          "above (not explained here).")
        lines += ["", "A controller that models the spool is the natural next step.", ""]
    return lines


# =========================================================================== sections


def _periods_items(sec: Section, res: SimResult, e_thesis: str, e_ok: float, f_thesis: str, f_ok: float | None) -> None:
    p1, p2 = period_metrics(res, 0), period_metrics(res, 1)
    sec.items.append(Item("max |e| (mm): period 1 / period 2", e_thesis, f"{num(p1['max_e'], 3)} / {num(p2['max_e'], 3)}",
                          bound(p2["max_e"], e_ok)))
    sec.items.append(Item("RMS |e| (mm): period 1 / period 2", "—", f"{num(p1['rms_e'], 3)} / {num(p2['rms_e'], 3)}",
                          NOT_COMPARED))
    agreement = NOT_COMPARED  # a qualitative thesis statement is judged by its own item
    if f_ok is not None:
        agreement = bound(p2["f_abs"], f_ok)
    sec.items.append(Item("F_int (N): period 1 [min, max] / period 2 [min, max], mean", f_thesis,
                          f"[{p1['f_min']:.0f}, {p1['f_max']:.0f}] / [{p2['f_min']:.0f}, {p2['f_max']:.0f}], "
                          f"{p2['f_mean']:.0f}", agreement))
    sec.items.append(Item("peak |u| (V), saturated (s): period 1 / period 2", "—",
                          f"{p1['peak_u']:.2f}, {num(p1['sat'], 2)} / {p2['peak_u']:.2f}, {num(p2['sat'], 2)}",
                          NOT_COMPARED))


_CAPTIONS = {
    "position": "desired and actual object position, position error (Figs 8.4–8.5)",
    "internal_force": "internal force: the spring tension and the load-cell reading (Fig. 8.6)",
    "valve_inputs": "control signals of both valves (Figs 8.7–8.8)",
    "pressures": "true supply pressure (the controllers use the nominal 8 MPa) and actuator 1's chambers (Fig. 8.9)",
    "estimates": "parameter estimates relative to nominal (Fig. 8.10)",
    "friction_states": "friction-state estimates ẑ0, ẑ1 of actuator 1 against the plant's bristle state z (Fig. 8.11)",
    "friction": "friction of actuator 1: F_fc and its estimate F̂_fc (Fig. 8.12)",
}


def _r16(ctx: Any) -> Section:
    res = ctx.res("R16")
    m = res.metrics
    p1, p2 = period_metrics(res, 0), period_metrics(res, 1)
    sec = Section("R16", "rig, DSC, Table 8.1, F_int^d = 0", "error < 1 mm; F_int within ±200 N",
                  f"period 2: {num(p2['max_e'], 3)} mm, F_int within ±{p2['f_abs']:.0f} N; period 1 (adaptation transient, "
                  f"first reversals): {num(p1['max_e'], 3)} mm, ±{p1['f_abs']:.0f} N")
    _periods_items(sec, res, "< 1", 1.0, "within ±200", 200.0)
    var = m.get("supply_variation", [float("nan")] * 2)
    sec.items.append(Item("supply pressure variation", "±10 % (Fig. 8.9)", f"{100 * var[0]:+.1f} % … {100 * var[1]:+.1f} %",
                          compare(max(abs(var[0]), abs(var[1])), 0.10)))
    fe = m.get("friction_estimate")
    if fe:
        sec.items.append(Item("F̂_fc vs F_fc of actuator 1: correlation, relative RMS error ('follows': correlation "
                              f"> {_ch67.FOLLOWS_CORRELATION:g})", "follows (Fig. 8.12)",
                              f"{fe['correlation'][0]:.3f}, {fe['relative_rms_error'][0]:.2f}",
                              holds(fe["correlation"][0] > _ch67.FOLLOWS_CORRELATION)))
    # the thesis's "< 1 mm" is an item of _periods_items (the bound rule), not a check: with Section 8.1's encoder
    # scale errors and Table 8.1's Γ_z = 1 period 2 is above it (the rig study explains why)
    ideal = ctx.extra["ch8_ideal"]
    pi1, pi2 = period_metrics(ideal, 0), period_metrics(ideal, 1)
    sec.body += [f"The ideal rig (ideal sensors, no delay, ideal valves, rigid object, constant supply) under the same "
                 f"controller: max |e| {num(pi1['max_e'], 3)} / {num(pi2['max_e'], 3)} mm, F_int within ±{pi2['f_abs']:.0f} N "
                 "in period 2 — the non-idealities, not the controller, set the size of the rig's internal force; "
                 "the sweeps below say which.", ""]
    we = ctx.extra["ch8_R16_w_entry"]
    w1, w2 = period_metrics(we, 0), period_metrics(we, 1)
    sec.body += ["Table 8.1's w_θ = diag(1, 1e5) is read as the gains of (M, σ12): on the line the three mass columns "
                 "of the regressor are equal (and the two σ12 columns), so only the sums adapt, with the sum of their "
                 "weights, and the scenarios use 1/3 per mass and ½·1e5 per σ12. Read per entry instead (1 per mass, "
                 "1e5 per σ12: 3× and 2× the effective gains) the adaptation is faster: max |e| "
                 f"{num(w1['max_e'], 3)} / {num(w2['max_e'], 3)} mm, F_int within ±{w1['f_abs']:.0f} / ±{w2['f_abs']:.0f} N.", ""]
    gz = ctx.extra["ch8_R16_gz10"]
    q1, q2 = period_metrics(gz, 0), period_metrics(gz, 1)
    fz = gz.metrics.get("friction_estimate", {}).get("correlation", [float("nan")])[0]
    f16 = (m.get("friction_estimate") or {}).get("correlation", [float("nan")])[0]
    sec.body += ["The first period's bursts (at the start and at the first reversal) come from the bristle observers: "
                 "Table 8.1's Γ_z0 = Γ_z1 = 1 make their correction Γ_z⁻¹J_aᵀs ten times that of Ch. 7 (Γ_z = 10), and "
                 f"F̂_fc overshoots the friction by kN (correlation with F_fc {f16:.2f}). With Γ_z0 = Γ_z1 = 10 and everything "
                 f"else as R16: max |e| {num(q1['max_e'], 3)} / {num(q2['max_e'], 3)} mm, F_int within ±{q1['f_abs']:.0f} / "
                 f"±{q2['f_abs']:.0f} N (periods 1 / 2), correlation {fz:.2f}, saturated {num(q1['sat'] + q2['sat'], 2)} s.", ""]
    standard_figures(ctx, sec, res, ["position", "internal_force", "valve_inputs", "pressures", "estimates",
                                     "friction_states", "friction"], _CAPTIONS, RIG_PLOTS)
    return sec


_PLAIN = {k: v.split(" (Fig")[0] for k, v in _CAPTIONS.items()}


def _r17(ctx: Any) -> Section:
    res = ctx.res("R17")
    p2 = period_metrics(res, 1)
    sec = Section("R17", "rig, proportional control 2000 V/m per actuator (Experiment 2)",
                  "error < 1 mm; much larger internal force than DSC",
                  f"{num(p2['max_e'], 3)} mm, F_int within ±{p2['f_abs']:.0f} N (see the comparison)")
    _periods_items(sec, res, "< 1", 1.0, "larger than DSC's (Fig. 8.13)", None)
    standard_figures(ctx, sec, res, ["position", "internal_force", "valve_inputs"], _PLAIN, RIG_PLOTS)
    return sec


def _r17b(ctx: Any) -> Section:
    res = ctx.res("R17b")
    p, d = period_metrics(ctx.res("R17"), 1), period_metrics(res, 1)
    # "much smaller" read as at most half of P-control's maximum
    smaller = d["f_abs"] <= 0.5 * p["f_abs"]
    sec = Section("R17b", "rig, DSC without force feedback, K_int = 0 (Experiment 3)",
                  "error < 1 mm; much smaller internal force than P-control",
                  f"{num(d['max_e'], 3)} mm, F_int within ±{d['f_abs']:.0f} N, below half of P-control's ±{p['f_abs']:.0f} N"
                  if smaller else
                  f"{num(d['max_e'], 3)} mm, F_int within ±{d['f_abs']:.0f} N against P-control's ±{p['f_abs']:.0f} N: not "
                  "much smaller with Table 8.1's Γ_z = 1 (see the note)")
    _periods_items(sec, res, "< 1", 1.0, "much smaller than P-control's (Fig. 8.15)", None)
    sec.items.append(Item("max |F_int| period 2: DSC K_int 0 vs P 2000 V/m", "DSC much smaller (≤ ½)",
                          f"{d['f_abs']:.0f} N vs {p['f_abs']:.0f} N", MATCHES if smaller else DIFFERS))
    if not smaller:
        gz = ctx.extra["ch8_R17b_gz10"]
        loc = ctx.extra["ch8_R17b_local"]
        sec.notes.append("With Table 8.1's bristle-observer gains Γ_z0 = Γ_z1 = 1 the DSC's internal force is set by the "
                         "bursts at the velocity reversals and the persistent oscillation of the loop mode those gains leave weakly "
                         "damped; with "
                         f"Ch. 7's Γ_z = 10 the same controller gives ±{gz['f_abs']:.0f} N and {num(gz['max_e'], 3)} mm, "
                         f"below half of P-control's ±{p['f_abs']:.0f} N (each workstation on its own encoder: "
                         f"±{loc['f_abs']:.0f} N). The kilonewton force of the earlier model came from pairing the delayed "
                         "object position with the receiver's own X^d; see the section on the rig's encoder scale errors "
                         "and the network delay's mechanism.")
    standard_figures(ctx, sec, res, ["position", "internal_force", "valve_inputs"], _PLAIN, RIG_PLOTS)
    return sec


def _r18(ctx: Any) -> Section:
    """Experiment 4 (DSC, K_int 0, adaptation off) against Experiment 3 (R17b: the same with adaptation)."""
    from . import model as vd
    from .settle_adaptation import R18_HEADING, r18_comparison, r18_figure

    res, r17b = ctx.res("R18"), ctx.res("R17b")
    cmp = r18_comparison(res, r17b)
    per = cmp["periods"]
    whole = max(p["R18"]["max_e"] for p in per)
    sec = Section("R18", "rig, DSC without adaptation and without force feedback, K_int = 0 (Experiment 4)",
                  "max error ≈ 3 mm, larger than with adaptation; internal force not significantly changed "
                  "from Experiment 3",
                  f"max error {num(whole, 3)} mm; max |F_int| per period "
                  + " / ".join(f"{p['R18']['f_abs']:.0f}" for p in per) + " N against R17b's "
                  + " / ".join(f"{p['R17b']['f_abs']:.0f}" for p in per) + " N")
    sec.items.append(Item("max |e| (mm), whole run", "≈ 3", num(whole, 3), vd.compare(whole, 3.0)))
    sec.items.append(Item("max |e| period 2 (mm): R18 / R17b (with adaptation)", "larger without adaptation",
                          f"{num(per[1]['R18']['max_e'], 3)} / {num(per[1]['R17b']['max_e'], 3)}",
                          vd.holds(per[1]["R18"]["max_e"] > per[1]["R17b"]["max_e"])))
    for k, p in enumerate(per):
        sec.items.append(Item(f"max |F_int| period {k + 1} (N): R18 / R17b", "not significantly changed",
                              f"{p['R18']['f_abs']:.0f} / {p['R17b']['f_abs']:.0f} ({num(p['f_ratio'], 2)}×; "
                              f"RMS {num(p['f_rms_ratio'], 2)}×)",
                              vd.holds(p["f_unchanged"])))
    sec.checks.append(Check("adapt = false: every parameter estimate stays at its initial value",
                            cmp["estimate_change"] == 0.0, f"largest change {num(cmp['estimate_change'], 3)}"))
    sec.checks.append(Check("R18 differs from R17b in controller.adapt only", cmp["differences"] == ["controller.adapt"],
                            ", ".join(cmp["differences"]) or "none"))
    rows = ["| period | scenario | max \\|e\\| (mm) | RMS e (mm) | F_int [min, max] (N) | RMS F_int (N) |",
            "|---|---|---|---|---|---|"]
    for k, p in enumerate(per):
        for sid in ("R17b", "R18"):
            q = p[sid]
            rows.append(f"| {k + 1} | {sid} | {num(q['max_e'], 3)} | {num(q['rms_e'], 3)} | [{q['f_min']:.0f}, {q['f_max']:.0f}] "
                        f"| {q['f_rms']:.0f} |")
    sec.body += ["Thesis Fig. 8.18's caption: \"desired internal force set to zero, no force feedback, no adaptation\"; "
                 "the thesis compares it with Experiment 3 (R17b, the same with adaptation): \"the internal force seems "
                 "not to change significantly\". R18 is R17b with `adapt = false` (every estimate held at its initial "
                 "value; the bristle observers and the filter F^d run). Per period of the travel:", "", *rows, "",
                 f"Verdict (max |F_int| within ±{REL_MATCH:.0%} of R17b's, the report's rule): "
                 + "; ".join(f"period {k + 1}: {num(p['f_ratio'], 2)}× — "
                             + ("not significantly changed" if p["f_unchanged"] else "**changed**")
                             for k, p in enumerate(per)) + ". "
                 + ("The thesis's statement holds." if all(p["f_unchanged"] for p in per) else
                    "The thesis's statement holds only where both runs still carry their initial estimates "
                    f"(period 1, {num(per[0]['f_ratio'], 2)}×); in period 2 the adaptive R17b's internal force has fallen "
                    f"to {per[1]['R17b']['f_abs']:.0f} N while R18 keeps {per[1]['R18']['f_abs']:.0f} N. Adaptation is the "
                    "one factor that differs; the section \"" + R18_HEADING + "\" shows that it acts through the "
                    "estimate values it reaches, not through the adaptation running."), ""]
    add_figure(ctx, sec, "vs_R17b", lambda: r18_figure(res, r17b),
               "position error and internal force: R18 (no adaptation) against R17b (adaptation), both K_int = 0")
    standard_figures(ctx, sec, res, ["position", "internal_force", "valve_inputs", "friction_states", "friction"],
                     _PLAIN, RIG_PLOTS)
    return sec


def _r19(ctx: Any) -> Section:
    res = ctx.res("R19")
    p2, r16 = period_metrics(res, 1), period_metrics(ctx.res("R16"), 1)
    shift = p2["f_mean"] - r16["f_mean"]
    sec = Section("R19", "rig, DSC, F_int^d = −444.8 N (Experiment 5)", "F_int shifts ≈ −400 N; error unchanged",
                  f"mean F_int shifts by {shift:.0f} N; period-2 error {num(p2['max_e'], 3)} mm (R16 {num(r16['max_e'], 3)} mm)")
    sec.items.append(Item("shift of the mean internal force, period 2 (N)", "≈ −400", f"{shift:.0f}",
                          compare(shift, -400.0, signed=True)))
    sec.items.append(Item("max |e| period 2 (mm), R19 / R16", "unchanged", f"{num(p2['max_e'], 3)} / {num(r16['max_e'], 3)}",
                          compare(p2["max_e"], r16["max_e"])))
    _periods_items(sec, res, "< 1", 1.0, "around −444.8 (Fig. 8.23)", None)
    standard_figures(ctx, sec, res, ["position", "internal_force", "valve_inputs"], _PLAIN, RIG_PLOTS)
    return sec


def prepare(ctx: Any) -> None:
    """Extra runs of the Ch. 8 sections: the ideal rig, R17b with local positions, and the sweeps."""
    ideal = load_scenario("R16").with_changes({
        "rig.network_delay": 0, "rig.sensors.encoder_resolution": 0.0, "rig.sensors.velocity_cutoff_hz": 0.0,
        "rig.sensors.encoder_scale_error": [0.0, 0.0],
        "rig.sensors.pressure_noise": 0.0, "rig.sensors.load_cell_noise": 0.0, "plant.hydraulics.valve_lag": False,
        "plant.hydraulics.supply_droop": 0.0, "plant.hydraulics.supply_ripple": 0.0, "plant.object.rigid": True})
    ctx.extra["ch8_ideal"] = run(ideal, progress=False)
    ctx.extra["ch8_R16_w_entry"] = run(load_scenario("R16").with_changes({
        "controller.w_theta_robot": [1.0], "controller.w_theta_object": [1.0], "controller.w_theta_sigma12": [1e5]}), progress=False)
    ctx.extra["ch8_R16_gz10"] = run(load_scenario("R16").with_changes({"controller.gamma_z0": 10.0, "controller.gamma_z1": 10.0}),
                                    progress=False)
    ctx.extra["ch8_R17b_local"] = period_metrics(
        run(load_scenario("R17b").with_changes({"rig.object_position": "local"}), progress=False), 1)
    ctx.extra["ch8_R17b_gz10"] = period_metrics(
        run(load_scenario("R17b").with_changes({"controller.gamma_z0": 10.0, "controller.gamma_z1": 10.0}), progress=False), 1)
    ctx.extra["ch8_planar_valve"] = planar_valve_study()
    t0 = time.perf_counter()
    sweeps = {s[0]: sweep(s[0], s[3]) for s in SWEEPS}
    sweeps["network_delay_local"] = sweep("network_delay_local", SWEEPS[1][3])
    ctx.extra["ch8_sweeps"] = sweeps
    ctx.extra["ch8_sweeps_wall"] = time.perf_counter() - t0


def sections(ctx: Any) -> list[Section]:
    """The R16–R19 sections."""
    return [build(ctx) for build in (_r16, _r17, _r17b, _r18, _r19)]


def comparison_md(ctx: Any) -> list[str]:
    """Experiments 2 and 3 side by side (P-control against DSC without force feedback), with R16."""
    lines = ["## Rig: proportional control against DSC (thesis Experiments 2 and 3)", "",
             "Thesis Section 8.3: with the same reference, proportional control at 2000 V/m per actuator and the DSC "
             "controller without force feedback (K_int = 0) both keep the error below 1 mm, and DSC gives a much "
             "smaller internal force. Per period of the 0.2 Hz travel (period 1 includes the adaptation transient):",
             "", "| run | max \\|e\\| (mm) p1 / p2 | RMS \\|e\\| (mm) p2 | F_int (N) p2 [min, max] | peak \\|u\\| (V) | "
             "saturated (s) |", "|---|---|---|---|---|---|"]
    rows = [("R17: P 2000 V/m", ctx.res("R17")), ("R17b: DSC, K_int 0", ctx.res("R17b")),
            ("R16: DSC, K_int 2.25", ctx.res("R16"))]
    for label, res in rows:
        p1, p2 = period_metrics(res, 0), period_metrics(res, 1)
        lines.append(f"| {label} | {num(p1['max_e'], 3)} / {num(p2['max_e'], 3)} | {num(p2['rms_e'], 3)} | "
                     f"[{p2['f_min']:.0f}, {p2['f_max']:.0f}] | {max(p1['peak_u'], p2['peak_u']):.2f} | "
                     f"{num(p1['sat'] + p2['sat'], 2)} |")
    loc = ctx.extra["ch8_R17b_local"]
    lines += [f"| R17b with `object_position = \"local\"` | — / {num(loc['max_e'], 3)} | {num(loc['rms_e'], 3)} | "
              f"[{loc['f_min']:.0f}, {loc['f_max']:.0f}] | {loc['peak_u']:.2f} | {num(loc['sat'], 2)} |"]
    gz = ctx.extra["ch8_R17b_gz10"]
    lines += [f"| R17b with Ch. 7's Γ_z0 = Γ_z1 = 10 | — / {num(gz['max_e'], 3)} | {num(gz['rms_e'], 3)} | "
              f"[{gz['f_min']:.0f}, {gz['f_max']:.0f}] | {gz['peak_u']:.2f} | {num(gz['sat'], 2)} |", ""]
    fig = Figure(figsize=(10.0, 6.0), layout="constrained")
    ax = fig.subplots(2, 1, sharex=True)
    for label, res in rows[:2]:
        t = np.asarray(res.t)
        ax[0].plot(t, np.asarray(res["e"])[:, 0] * 1e3, lw=0.8, label=label)
        ax[1].plot(t, np.asarray(res["F_int"])[:, 0], lw=0.8, label=label)
    ax[0].set_ylabel("position error (mm)")
    ax[1].set_ylabel("internal force (N)")
    ax[1].set_xlabel("t (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    fig.suptitle("Experiments 2 and 3: P-control 2000 V/m against DSC with K_int = 0")
    link = ctx.save("R17", "comparison", fig)
    lines += [f"![P-control against DSC without force feedback]({link})", "",
              "*Position error and internal force of Experiment 2 (P-control) and Experiment 3 (DSC, K_int 0).*", ""]
    return lines


def _sweep_figure(key: str, label: str, unit: str, rows: list[dict[str, Any]], nominal: float,
                  extra: list[dict[str, Any]] | None = None) -> Figure:
    fig = Figure(figsize=(10.0, 5.5), layout="constrained")
    ax = fig.subplots(2, 1, sharex=True)
    sets = [("DSC, R16", rows, "C0")] + ([("DSC, each workstation on its own encoder", extra, "C1")] if extra else [])
    for name, rr, color in sets:
        x = np.array([r["value"] for r in rr])
        for j, (field, a) in enumerate((("e2", ax[0]), ("f2", ax[1]))):
            vals = np.array([[s[field] for s in r["runs"]] for r in rr])
            a.plot(x, vals.mean(axis=1), "o-", color=color, label=name if j == 0 else None)
            a.fill_between(x, vals.min(axis=1), vals.max(axis=1), color=color, alpha=0.2)
    for a in ax:
        a.axvline(nominal, color="k", lw=0.8, ls="--")
        a.grid(True, alpha=0.3)
    ax[0].axhline(1.0, color="r", lw=0.8, ls=":")
    ax[1].axhline(200.0, color="r", lw=0.8, ls=":")
    ax[0].set_ylabel("max |e|, period 2 (mm)")
    ax[1].set_ylabel("max |F_int|, period 2 (N)")
    ax[1].set_xlabel(f"{label} ({unit})")
    ax[0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"R16 with the {label} swept\nmean and min–max over {len(rows[0]['runs'])} noise seeds; "
                 "dashed: the rig's value; dotted: the thesis's bounds (1 mm, 200 N)", fontsize=10)
    return fig


def sweeps_md(ctx: Any) -> list[str]:
    """The three sweeps: tables and a figure each."""
    sw = ctx.extra["ch8_sweeps"]
    lines = ["## Rig: where the DSC degrades (valve time constant, network delay, encoder resolution, velocity filter)", "",
             "What the thesis could not vary on its hardware (and the velocity filter, which it does not describe). R16 (DSC, Table 8.1, every other non-ideality at its "
             f"default) with one parameter swept, {len(SEEDS)} noise seeds per point (seeds {', '.join(map(str, SEEDS))}); "
             "max |e| and max |F_int| over the second period (after the adaptation transient), mean [min, max] over "
             f"the seeds. {sum(len(v) for v in sw.values()) * len(SEEDS)} runs in {ctx.extra['ch8_sweeps_wall']:.1f} s.", ""]
    for key, label, unit, _values, nominal, _log in SWEEPS:
        rows = sw[key]
        extra = sw.get("network_delay_local") if key == "network_delay" else None
        cols = [f"{label} ({unit})", "max \\|e\\| p2 (mm)", "max \\|F_int\\| p2 (N)", "max \\|e\\| p1 (mm)", "saturated (s)"]
        if extra:
            cols += ["local encoders: max \\|e\\| p2 (mm)", "local: max \\|F_int\\| p2 (N)"]
        lines += [f"### {label[0].upper() + label[1:]}", "", "| " + " | ".join(cols) + " |", "|---" * len(cols) + "|"]

        def stat(r: dict[str, Any], f: str, d: int = 3) -> str:
            v = [s[f] for s in r["runs"]]
            return f"{num(float(np.mean(v)), d)} [{num(min(v), d)}, {num(max(v), d)}]"

        for i, r in enumerate(rows):
            mark = " (rig)" if abs(r["value"] - nominal) < 1e-12 else ""
            row = (f"| {num(r['value'], 3)}{mark} | {stat(r, 'e2')} | {stat(r, 'f2', 3)} | {stat(r, 'e1')} | "
                   f"{num(float(np.mean([s['sat'] for s in r['runs']])), 2)} |")
            if extra:
                row += f" {stat(extra[i], 'e2')} | {stat(extra[i], 'f2', 3)} |"
            lines.append(row)
        fig = _sweep_figure(key, label, unit, rows, nominal, extra)
        link = ctx.save("R16", f"sweep_{key}", fig)
        lines += ["", f"![R16: {label} swept]({link})", "", f"*R16 with the {label} swept.*", ""]
    lines += _sweep_findings(sw)
    return lines


def _sweep_findings(sw: dict[str, list[dict[str, Any]]]) -> list[str]:
    def mean(r: dict[str, Any], f: str) -> float:
        return float(np.mean([s[f] for s in r["runs"]]))

    def nominal_row(rows: list[dict[str, Any]], value: float) -> dict[str, Any]:
        return min(rows, key=lambda r: abs(r["value"] - value))

    def first_above(rows: list[dict[str, Any]], f: str, limit: float) -> str:
        for r in rows:
            if mean(r, f) > limit:
                return num(r["value"], 3)
        return "none in the range"

    v, d, e, dl, vc = sw["valve_tau"], sw["network_delay"], sw["encoder"], sw["network_delay_local"], sw["velocity_cutoff"]
    filters = [r for r in vc if r["value"] > 0]
    calm = [mean(r, "e2") for r in v[:-2] + e[:3] + vc[:5] + d[:3]]
    lo_e, hi_e = min(calm), max(calm)
    best = min(filters, key=lambda r: mean(r, "e2"))
    worst = max(filters, key=lambda r: mean(r, "e2"))
    return ["**Findings.**", "",
            f"- Network delay is what builds the internal force: at 0 samples max |F_int| is {mean(d[0], 'f2'):.0f} N, at one "
            f"sample (the rig) {mean(d[1], 'f2'):.0f} N; the first delay above ±200 N: {first_above(d, 'f2', 200.0)} samples. "
            "The delayed quantity is the object position (with its X^d) workstation 2 receives from actuator 1's encoder; "
            f"with each workstation on its own encoder the same delays give {mean(dl[1], 'f2'):.0f} N (1 sample) and "
            f"{mean(dl[-1], 'f2'):.0f} N ({num(dl[-1]['value'], 3)} samples). Why a delay acts through the adaptation, "
            "and the pairing of the delayed position with X^d, are in the section on the network delay's mechanism.",
            f"- Valve lag: max |e| in period 2 is {num(mean(v[0], 'e2'), 3)} mm with ideal valves and "
            f"{num(mean(nominal_row(v, 0.909), 'e2'), 3)} mm at the rig's τ₁ = 0.909 ms; the first τ₁ where it exceeds twice "
            f"the rig's value: {first_above(v, 'e2', 2 * mean(nominal_row(v, 0.909), 'e2'))} ms "
            f"({num(mean(v[-1], 'e2'), 3)} mm, {mean(v[-1], 'f2'):.0f} N at {num(v[-1]['value'], 3)} ms).",
            f"- Encoder resolution: at the rig's {num(e[2]['value'], 3)} mm max |e| is {num(mean(e[2], 'e2'), 3)} mm (ideal "
            f"encoder {num(mean(e[0], 'e2'), 3)} mm); the first resolution where it exceeds twice the rig's value: "
            f"{first_above(e, 'e2', 2 * mean(e[2], 'e2'))} mm; at {num(e[-1]['value'], 3)} mm max |F_int| is "
            f"{mean(e[-1], 'f2'):.0f} N.",
            f"- Velocity filter: the cut-off trades the filter's lag against the encoder's quantization noise in the "
            f"difference ({num(e[2]['value'], 3)} mm per 1 ms sample is {num(e[2]['value'], 3)} m/s). Ideal velocity sensor: "
            f"max |e| {num(mean(vc[0], 'e2'), 3)} mm (period 2); among the filters the best is "
            f"{num(best['value'], 3)} Hz ({num(mean(best, 'e2'), 3)} mm), the worst {num(worst['value'], 3)} Hz "
            f"({num(mean(worst, 'e2'), 3)} mm, {mean(worst, 'f2'):.0f} N); the 50 Hz assumed here gives "
            f"{num(mean(vc[3], 'e2'), 3)} mm. The thesis does not describe its filter.",
            f"- Resolution of these sweeps: below the degradation thresholds the period-2 error moves between "
            f"{num(lo_e, 3)} and {num(hi_e, 3)} mm (means over the seeds) without a trend — with Table 8.1's adaptation gains "
            "the estimates are still moving in the second period and small changes shift where the bursts fall — so "
            "only the large effects (the network delay on the internal force; long valve lags; coarse encoders) are "
            "resolved; the error differences of a few tenths of a millimetre are not.", ""]
