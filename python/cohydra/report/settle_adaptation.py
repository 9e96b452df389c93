# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""R15 under DSC at several control rates, with and without adaptation, and what the adaptation does.

The earlier sampled-data study compared adaptive runs only, so the control rate and the course of
the (non-converging) estimates changed together. Here the rate sweep runs twice with the same
integrator settings: (a) ``adapt = false`` with exact estimates (every ``*_hat0_scale`` at 1; the
nominal is the plant, so the estimates are the plant's values) and (b) with adaptation on, as
shipped. The explanation runs then freeze the estimates (``adapt = false``, ``estimates_hat0``) at
the values each adaptive run reached, and at mixtures of those and the exact values, in continuous
mode and at 1 kHz, so that the rate and the estimate values are switched one at a time.

The runs are in :mod:`cohydra.report.settle_adaptation_runs` (its :func:`study` is called by
``ch67.sampled_study``); :func:`study_md` renders
the sampled-data section (called by ``ch67.sampled_md``); the report interface
:func:`prepare` / :func:`md` / :func:`explains` adds the section on what the adaptation does.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from ..result import SimResult
from ..scenario import Scenario, load_scenario, run
from .figures import figure_link
from .format import cell, num
from .model import REL_MATCH
from .settle_adaptation_runs import AT_BOUND, EXACT, SEGMENT_LABELS, at_time, estimate_blocks, short_name, study

__all__ = ["HEADING", "R18_HEADING", "ROBOT2_GAINS", "SPEC_PREDICTION", "STUDY_HEADING", "continuous_error", "explains",
           "md", "prepare", "r18_comparison", "r18_figure", "r18_frozen_study", "r18_md", "robot2_md", "robot2_study",
           "sampled_figure", "scenario_differences", "spec_prediction_holds", "study_md"]

#: Heading of the section on what the adaptation does.
HEADING = "What the adaptation does to R15's periodic error"
#: Heading of the sampled-data section (rendered by ``ch67.sampled_md``).
STUDY_HEADING = "Sampled-data study: R15 under DSC, with and without adaptation"



# =========================================================================== rendering


def _val(st: dict[str, Any], case: str, rate: float, lab: str, key: str = "amp") -> float:
    value: float = st[case]["sampled"]["euler"][st["rates"].index(rate)]["segments"][lab][key]
    return value


def continuous_error(st: dict[str, Any], case: str, lab: str, key: str = "amp") -> float:
    """The continuous-mode run's error ``key`` (default: the amplitude) in segment ``lab`` of study case ``case``."""
    value: float = st[case]["continuous"]["segments"][lab][key]
    return value


#: SPEC §4's prediction for R15 with exact, non-adapting estimates (mm): amplitudes at (0.2 Hz, 1 Hz),
#: continuous and 1 kHz with forward-Euler controller states.
SPEC_PREDICTION: dict[str, tuple[float, float]] = {"continuous": (0.07, 0.16), "1 kHz": (0.6, 1.7)}


def spec_prediction_holds(st: dict[str, Any]) -> bool:
    """Whether case (a) gives SPEC §4's four amplitudes, each within the report's ±25 %."""
    got = {"continuous": (continuous_error(st, "exact", "0.2 Hz"), continuous_error(st, "exact", "1 Hz")),
           "1 kHz": (_val(st, "exact", 1000.0, "0.2 Hz"), _val(st, "exact", 1000.0, "1 Hz"))}
    return all(abs(v / p - 1.0) <= REL_MATCH for k, ps in SPEC_PREDICTION.items() for v, p in zip(got[k], ps, strict=True))


def sampled_figure(st: dict[str, Any]) -> Figure:
    """Error against control rate, both cases, continuous mode as horizontal lines."""
    fig = Figure(figsize=(10.5, 4.6), layout="constrained")
    axes = fig.subplots(1, 3, squeeze=False)[0]
    rates = np.asarray(st["rates"]) / 1e3
    panels = (("start transient", "max", "start transient\n(max over the first second)"),
              ("0.2 Hz", "amp", "0.2 Hz segment\n(amplitude: max over the last period)"),
              ("1 Hz", "amp", "1 Hz segment\n(amplitude: max over the last period)"))
    styles = {"exact": ("tab:red", "o-", "adapt = false, exact estimates"),
              "adaptive": ("tab:blue", "s-", "adaptation on (as shipped)")}
    for a, (lab, key, title) in zip(axes, panels, strict=True):
        vals = []
        for case, (color, style, name) in styles.items():
            ys = [_val(st, case, r, lab, key) for r in st["rates"]]
            c = continuous_error(st, case, lab, key)
            a.loglog(rates, ys, style, color=color, label=f"{name}, sampled")
            a.axhline(c, color=color, lw=1.2, ls="--", label=f"{name}, continuous")
            vals += ys + [c]
        a.set_ylim(min(vals) / 1.2, max(vals) * 1.2)
        a.yaxis.set_major_formatter(ScalarFormatter())
        a.yaxis.set_minor_formatter(ScalarFormatter())
        a.tick_params(axis="y", which="minor", labelsize="x-small")
        a.set_xlabel("control rate (kHz)")
        a.set_title(title, fontsize="medium")
        a.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("position error ‖(e_x, e_y)‖ (mm)")
    axes[2].legend(loc="upper right", fontsize="x-small")
    fig.suptitle("R15 (DSC, sinusoid): error against control rate (zero-order hold), with and without adaptation")
    return fig


def study_md(ctx: Any, st: dict[str, Any]) -> list[str]:
    """The sampled-data section: both sweeps, the figure and the conclusion."""
    rates = st["rates"]
    lo, hi = min(rates), max(rates)
    lines = [f"## {STUDY_HEADING}", "",
             "SPEC §4: the thesis's simulations were continuous-time. R15 runs here with a zero-order hold on U at "
             f"{', '.join(f'{r / 1e3:g}' for r in rates)} kHz (plant by dopri5, rtol 1e-6, h_max = period; controller "
             "states advanced once per period by forward Euler) and in continuous mode, in two cases that differ in "
             "one factor: **(a)** `adapt = false` with exact estimates (every `*_hat0_scale` = 1; the nominal is the "
             "plant, so θ̂, φ̂, σ̂0, σ̂1 are the plant's values and stay there) and **(b)** adaptation on, as shipped "
             "(θ̂ 1.5×/0.5×, φ̂ 0.5×, friction 1.5×, projection to [0.1, 10] × nominal). Every run is recorded on a "
             "1 ms grid. Errors ‖(e_x, e_y)‖ in mm; amplitude = max over the segment's last full period.", "",
             "| case | loop | start transient max | 0.2 Hz amplitude / max | 1 Hz amplitude / max | peak \\|u\\| (V) "
             "| saturated (s) |", "|---|---|---|---|---|---|---|"]

    def cells(row: dict[str, Any]) -> str:
        s = row["segments"]
        out = [num(s["start transient"]["max"], 3)]
        out += [f"{num(s[lab]['amp'], 3)} / {num(s[lab]['max'], 3)}" for lab in SEGMENT_LABELS[1:]]
        stop = " (stopped)" if row["stopped"] else ""
        return " | ".join(out) + f" | {row['peak_abs_u']:.2f} | {num(row['sat'], 2)}{stop}"

    for case, name in (("exact", "(a) adapt = false, exact"), ("adaptive", "(b) adaptive (shipped)")):
        lines.append(f"| {name} | continuous | {cells(st[case]['continuous'])} |")
        for row in st[case]["sampled"]["euler"]:
            lines.append(f"| {name} | {row['label']} | {cells(row)} |")
        lines.append(f"| {name} | 1 kHz, RK4 controller states | {cells(st['rk4'][case])} |")
    lines.append("")
    link = figure_link(ctx, "R15", "sampled_rates", lambda: sampled_figure(st))
    lines += [f"![R15: error against control rate, with and without adaptation]({link})", "",
              "*R15 error against control rate (log-log): red, adaptation off with exact estimates; blue, adaptation "
              "on; dashed, continuous mode of the same case.*", ""]
    a_c, a_lo, a_hi = continuous_error(st, "exact", "1 Hz"), _val(st, "exact", lo, "1 Hz"), _val(st, "exact", hi, "1 Hz")
    a_c2, a_lo2 = continuous_error(st, "exact", "0.2 Hz"), _val(st, "exact", lo, "0.2 Hz")
    b_c, b_lo = continuous_error(st, "adaptive", "1 Hz"), _val(st, "adaptive", lo, "1 Hz")
    b_c2, b_lo2 = continuous_error(st, "adaptive", "0.2 Hz"), _val(st, "adaptive", lo, "0.2 Hz")
    mono_a = all(_val(st, "exact", x, "1 Hz") > _val(st, "exact", y, "1 Hz") > a_c for x, y in zip(rates, rates[1:]))
    spec_ok = spec_prediction_holds(st)
    rk = max(abs(st["rk4"][c]["segments"][lab]["amp"] / _val(st, c, lo, lab) - 1.0)
             for c in ("exact", "adaptive") for lab in SEGMENT_LABELS[1:])
    lines += [
        f"**(a) The hold alone.** With exact, non-adapting estimates the zero-order hold makes the periodic error "
        f"*larger*: at {lo / 1e3:g} kHz the 1 Hz amplitude is {num(a_lo, 3)} mm against {num(a_c, 3)} mm in continuous "
        f"mode ({num(a_lo / a_c, 2)}×), the 0.2 Hz amplitude {num(a_lo2, 3)} against {num(a_c2, 3)} mm "
        f"({num(a_lo2 / a_c2, 2)}×); "
        + ("the sampled error falls monotonically towards the continuous value as the rate grows "
           if mono_a else "the sampled error approaches the continuous value as the rate grows ")
        + f"({num(a_hi, 3)} mm at {hi / 1e3:g} kHz). SPEC §4 predicted ≈ 0.07 / 0.16 mm continuous and ≈ 0.6 / 1.7 mm "
        f"at 1 kHz (0.2 Hz / 1 Hz) for this case: measured {num(a_c2, 2)} / {num(a_c, 2)} and {num(a_lo2, 2)} / "
        f"{num(a_lo, 2)} mm — " + (f"the prediction **holds** (each within {REL_MATCH:.0%})." if spec_ok
                                  else f"the prediction does **not** hold within {REL_MATCH:.0%}."),
        "",
        f"**(b) With adaptation** (as shipped) the order is reversed: {num(b_lo, 3)} mm at {lo / 1e3:g} kHz against "
        f"{num(b_c, 3)} mm continuous at 1 Hz ({num(b_lo / b_c, 2)}×), {num(b_lo2, 3)} against {num(b_c2, 3)} mm at 0.2 Hz. "
        "The next section separates the rate from the estimate values by switching them one at a time. RK4 sub-stepping of the controller states at 1 kHz changes the amplitudes by at most "
        f"{rk:.0%} in either case, so what separates the sampled loop from the continuous one is the hold on U and "
        "the held measurement, not the integration of the controller states.", ""]
    return lines


def _drift_figure(ex: dict[str, Any]) -> Figure:
    fig = Figure(figsize=(10.5, 6.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True, squeeze=False)
    lo_s, hi_s = ex["bounds"]
    rate = ex["rate"]
    for col, key in enumerate(("continuous", rate)):
        d = ex["drift"][key]
        for row, block in enumerate(("sigma12", "sigma1")):
            a = axes[row][col]
            k = 0
            for i, b in enumerate(ex["blocks"]):
                if b == block:
                    a.semilogy(d["t"], d["ratio"][:, i], lw=1.2, color=f"C{k % 3}", ls="-" if k < 3 else "--",
                               label=short_name(ex["names"][i]))
                    k += 1
            for v in (lo_s, 1.0, hi_s):
                a.axhline(v, color="k", lw=0.8, ls=":" if v == 1.0 else "--")
            a.axvline(ex["t_1hz"], color="0.5", lw=0.8)
            a.set_title(f"{'σ̂12' if block == 'sigma12' else 'σ̂1'}, "
                        f"{'continuous' if key == 'continuous' else f'{rate / 1e3:g} kHz'}", fontsize="medium")
            a.set_ylabel("estimate / true value")
            a.grid(True, which="both", alpha=0.3)
    for a in axes[1]:
        a.set_xlabel("t (s)")
    axes[0][1].legend(fontsize="x-small", loc="lower right")
    fig.suptitle("R15 adaptive: friction estimates relative to the truth; dashed: projection bounds; "
                 "grey: start of the 1 Hz segment")
    return fig


def md(ctx: Any) -> list[str]:
    """The section on what the adaptation does to the periodic error."""
    st = ctx.extra["ch67_study"]
    ex = st["explain"]
    rate = ex["rate"]
    lo_s, hi_s = ex["bounds"]
    dc, dr = ex["drift"]["continuous"], ex["drift"][rate]
    lines = [f"## {HEADING}", "",
             "The DSC estimates of R15 do not converge (the thesis says so too); several run into the projection "
             f"bounds [{num(lo_s, 2)}, {num(hi_s, 2)}] × truth. Estimates at a bound at the end of the run:", "",
             "| loop | estimates at a bound at t_end |", "|---|---|",
             "| continuous | " + (cell(", ".join(f"{n} ({w})" for n, w in dc["at_bound_end"])) or "none") + " |",
             f"| {rate / 1e3:g} kHz | " + (cell(", ".join(f"{n} ({w})" for n, w in dr["at_bound_end"])) or "none")
             + " |", ""]
    s12 = [i for i, b in enumerate(ex["blocks"]) if b == "sigma12"]

    def course(d: dict[str, Any], i: int) -> str:
        return f"{num(d['ratio_1hz_start'][i], 2)}× → {num(d['ratio_end'][i], 2)}×"

    flips = [short_name(ex["names"][i]) for i in s12
             if np.isclose(dc["ratio_1hz_start"][i], hi_s, rtol=AT_BOUND)
             and np.isclose(dc["ratio_end"][i], lo_s, rtol=AT_BOUND)]
    first = [t for n, t in dr["first_bound_t"].items() if n.startswith("σ̂12")]
    lines += [
        "How σ̂12 (the viscous coefficient σ1 + σ2 of each cylinder) moves over the 1 Hz segment "
        f"(t = {num(ex['t_1hz'], 3)} s → end), continuous / {rate / 1e3:g} kHz: "
        + "; ".join(f"{short_name(ex['names'][i])}: {course(dc, i)} / {course(dr, i)}" for i in s12) + ". "
        + (f"σ̂12 first reaches a bound at t = {num(min(first), 2)} s in the {rate / 1e3:g} kHz run. " if first else "")
        + (f"In continuous mode σ̂12 of {', '.join(flips)} leaves the upper bound during the 1 Hz segment and swings "
           f"down to the lower bound (the figure); at {rate / 1e3:g} kHz it stays at the upper bound. " if flips else "")
        + "The two adaptive runs therefore meet the 1 Hz segment with different estimates.", ""]
    link = figure_link(ctx, "R15", "adaptation_drift", lambda: _drift_figure(ex))
    lines += [f"![R15: friction estimates against time]({link})", "",
              "*σ̂12 and σ̂1 of the six cylinders relative to the truth, adaptive R15 in continuous mode and at "
              f"{rate / 1e3:g} kHz.*", "",
              "Frozen estimates (`adapt = false`, `estimates_hat0`), each in continuous mode and at "
              f"{rate / 1e3:g} kHz; the adaptive runs for reference. Amplitudes (mm):", "",
              f"| estimates | 0.2 Hz: continuous / {rate / 1e3:g} kHz | 1 Hz: continuous / {rate / 1e3:g} kHz "
              "| hold effect at 1 Hz |", "|---|---|---|---|"]
    ad = ex["adaptive"]
    rows = [("adaptation on (shipped)", ad["continuous"], ad[rate])] + \
        [(f["label"], f["continuous"], f["sampled"]) for f in ex["frozen"]]
    for label, c, s in rows:
        lines.append(f"| {cell(label)} | {num(c['0.2 Hz'], 3)} / {num(s['0.2 Hz'], 3)} | {num(c['1 Hz'], 3)} / "
                     f"{num(s['1 Hz'], 3)} | {num(s['1 Hz'] / c['1 Hz'], 2)}× |")
    fz = {f["key"]: f for f in ex["frozen"]}
    rep_c = abs(fz["cont"]["continuous"]["1 Hz"] / ad["continuous"]["1 Hz"] - 1.0)
    rep_s = abs(fz["rate"]["sampled"]["1 Hz"] / ad[rate]["1 Hz"] - 1.0)
    reproduces = max(rep_c, rep_s) <= REL_MATCH
    h_cont = fz["cont"]["sampled"]["1 Hz"] / fz["cont"]["continuous"]["1 Hz"]
    h_rate = fz["rate"]["sampled"]["1 Hz"] / fz["rate"]["continuous"]["1 Hz"]
    h_d12 = fz["diff12"]["sampled"]["1 Hz"] / fz["diff12"]["continuous"]["1 Hz"]
    h_no12 = fz["rate_no12"]["sampled"]["1 Hz"] / fz["rate_no12"]["continuous"]["1 Hz"]
    h_ex = fz["exact"]["sampled"]["1 Hz"] / fz["exact"]["continuous"]["1 Hz"]
    lines += ["",
              "What the two show: "
              + (f"frozen at the values each adaptive run had at t = {num(ex['t_freeze'], 3)} s, the non-adapting loop "
                 f"reproduces that run's 1 Hz error (continuous {num(fz['cont']['continuous']['1 Hz'], 3)} against "
                 f"{num(ad['continuous']['1 Hz'], 3)} mm, {rate / 1e3:g} kHz {num(fz['rate']['sampled']['1 Hz'], 3)} against "
                 f"{num(ad[rate]['1 Hz'], 3)} mm), so it is the estimate values, not the adaptation's own dynamics, "
                 "that set the periodic error. " if reproduces else
                 f"frozen at the values each adaptive run had at t = {num(ex['t_freeze'], 3)} s, the non-adapting loop "
                 f"does not reproduce the adaptive errors within {REL_MATCH:.0%} ({rep_c:.0%}, {rep_s:.0%}): the "
                 "adaptation's "
                 "own dynamics contribute. ")
              + f"With the same frozen estimates the hold multiplies the 1 Hz error by {num(h_ex, 2)} (exact), "
              f"{num(h_cont, 2)} (the continuous run's estimates) and {num(h_rate, 2)} (the {rate / 1e3:g} kHz run's). "
              f"Setting only σ̂12 of {', '.join(short_name(n) for n in ex['diff12']) or '—'} to the upper bound (the "
              f"difference between the two runs' σ̂12) gives {num(h_d12, 2)}×, and the {rate / 1e3:g} kHz run's "
              f"estimates with every σ̂12 exact {num(h_no12, 2)}×: "
              + ("the hold reduces the error only for the particular combination of drifted estimates the "
                 f"{rate / 1e3:g} kHz run reached (σ̂12 at its upper bound together with the other drifted estimates); "
                 "neither part alone does it." if h_rate < 1.0 and h_d12 > 1.0 and h_no12 > 1.0 else
                 "see the table for which part of the drift carries the reversal."),
              "",
              "**Conclusion.** "
              + (f"The zero-order hold by itself makes DSC's periodic error larger, not smaller: with exact, "
                 f"non-adapting estimates the 1 Hz amplitude at {rate / 1e3:g} kHz is {num(h_ex, 2)}× the continuous one"
                 + (", as SPEC §4 predicts. " if spec_prediction_holds(st) else ". ")
                 + "With adaptation the estimates do not converge, run into the projection bounds "
                 "and drift differently in the two loops; the periodic error is set by the values they reach "
                 + ("(frozen, they reproduce each run's error)" if reproduces else "(and by the adaptation's dynamics)")
                 + f", and the hold's effect depends on those values ({num(h_cont, 2)}× with the continuous run's, "
                 f"{num(h_rate, 2)}× with the {rate / 1e3:g} kHz run's). The smaller 1 kHz error of the shipped run is a "
                 "property of the particular estimates that run drifted to, not of sampled control." if h_ex > 1.0 else
                 f"Even with exact, non-adapting estimates the hold does not enlarge the 1 Hz error "
                 f"({num(h_ex, 2)}×)."), ""]
    if "adaptation_robot2" in ctx.extra:
        lines += robot2_md(ctx.extra["adaptation_robot2"])
    if "adaptation_r18" in ctx.extra:
        lines += r18_md(ctx.extra["adaptation_r18"])
    return lines


# =========================================================================== R18 against R17b

#: Keys of a scenario that describe it rather than configure the run.
_DESCRIPTIVE = ("id", "title", "chapter", "thesis_figures", "thesis_reports", "notes", "expect")


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def scenario_differences(a: Scenario, b: Scenario) -> list[str]:
    """Dotted keys in which two scenarios' run configurations differ (descriptive fields ignored)."""
    fa = {k: v for k, v in _flat(a.to_dict()).items() if k.split(".")[0] not in _DESCRIPTIVE}
    fb = {k: v for k, v in _flat(b.to_dict()).items() if k.split(".")[0] not in _DESCRIPTIVE}
    return sorted(k for k in set(fa) | set(fb) if fa.get(k) != fb.get(k))


def r18_comparison(r18: SimResult, r17b: SimResult) -> dict[str, Any]:
    """R18 (no adaptation) against R17b (adaptation), both K_int = 0, period by period.

    Per period: the rig metrics (``ch8.period_metrics``) plus the RMS internal force;
    ``f_ratio`` = max |F_int| of R18 / R17b and ``f_unchanged`` = that ratio within the report's
    ±25 % (:data:`cohydra.report.model.REL_MATCH`). Also the largest change of any parameter estimate
    in R18 (0 with ``adapt = false``) and the scenario keys in which the two differ.
    """
    from .analysis import PERIOD, period_metrics
    from .model import REL_MATCH

    n = int(round(float(r18.t[-1]) / PERIOD))
    per = []
    for k in range(n):
        row: dict[str, Any] = {}
        for sid, res in (("R18", r18), ("R17b", r17b)):
            q = period_metrics(res, k)
            t = np.asarray(res.t)
            m = (t >= k * PERIOD) & (t <= (k + 1) * PERIOD + 1e-9)
            q["f_rms"] = float(np.sqrt(np.mean(np.asarray(res["F_int"])[m, 0] ** 2)))
            row[sid] = q
        row["f_ratio"] = row["R18"]["f_abs"] / row["R17b"]["f_abs"]
        row["f_rms_ratio"] = row["R18"]["f_rms"] / row["R17b"]["f_rms"]
        row["f_unchanged"] = abs(row["f_ratio"] - 1.0) <= REL_MATCH
        per.append(row)
    names = list(r18.xc_names)
    est = [j for j, _, _ in estimate_blocks(names)]
    xc = np.asarray(r18["xc"])[:, est]
    return {"periods": per, "estimate_change": float(np.max(np.abs(xc - xc[0]))) if est else 0.0,
            "differences": scenario_differences(r18.scenario, r17b.scenario)}


def r18_figure(r18: SimResult, r17b: SimResult) -> Figure:
    """Position error and internal force of R18 and R17b against time."""
    fig = Figure(figsize=(10.0, 5.2), layout="constrained")
    a, b = fig.subplots(2, 1, sharex=True)
    for res, name, color in ((r17b, "R17b: DSC, K_int 0, adaptation", "tab:blue"),
                             (r18, "R18: DSC, K_int 0, no adaptation", "tab:red")):
        a.plot(res.t, np.asarray(res["e"])[:, 0] * 1e3, color=color, lw=0.8, label=name)
        b.plot(res.t, np.asarray(res["F_int"])[:, 0], color=color, lw=0.8, label=name)
    a.set_ylabel("e = X − X^d (mm)")
    b.set_ylabel("F_int (N)")
    b.set_xlabel("t (s)")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
    a.legend(fontsize="small")
    fig.suptitle("Rig Experiments 3 and 4: the same DSC with and without adaptation")
    return fig


#: Heading of the section on what sets R18's internal force.
R18_HEADING = "Rig Experiment 4 without adaptation: the estimate values set its internal force"


def r18_frozen_study(r17b: SimResult, r18: SimResult) -> dict[str, Any]:
    """R18 (no adaptation) with its initial estimates replaced: exact (nominal) values, and frozen at
    the values the adaptive R17b had at the end of each period. Per period max |e| and max |F_int|."""
    from .analysis import PERIOD, period_metrics

    cols = [j for j, _, _ in estimate_blocks(r17b.xc_names)]
    n = int(round(float(r18.t[-1]) / PERIOD))
    cases: list[tuple[str, SimResult]] = [("R17b: adaptation on (Experiment 3)", r17b),
                                          ("R18 as shipped: the default initial estimates", r18)]
    base = load_scenario("R18")
    cases.append(("R18 with exact estimates (every *_hat0_scale = 1)", run(base.with_changes(EXACT), progress=False)))
    for k in range(1, n + 1):
        est = [float(v) for v in at_time(r17b, k * PERIOD, cols)]
        cases.append((f"R18 frozen at R17b's estimates at t = {num(k * PERIOD, 3)} s",
                      run(base.with_changes({"controller.estimates_hat0": est}), progress=False)))
    rows = [{"label": lab, "periods": [period_metrics(res, k) for k in range(n)]} for lab, res in cases]
    return {"rows": rows, "n": n}


def r18_md(st: dict[str, Any]) -> list[str]:
    """The section on what sets R18's internal force."""
    from .model import REL_MATCH

    n = st["n"]
    rows = st["rows"]
    head = " | ".join(f"period {k + 1}: max \\|e\\| (mm) / max \\|F_int\\| (N)" for k in range(n))
    lines = [f"## {R18_HEADING}", "",
             "R18 differs from R17b in `adapt` only, yet its internal force in period 2 is several times R17b's. "
             "The experiment that switches the suspected cause off: R18 (no adaptation) started from other "
             "estimates — the exact ones, and those the adaptive R17b had reached at the end of each period "
             "(`estimates_hat0`).", "", f"| run | {head} |", "|---|" + "---|" * n]
    for r in rows:
        lines.append(f"| {cell(r['label'])} | "
                     + " | ".join(f"{num(p['max_e'], 3)} / {p['f_abs']:.0f}" for p in r["periods"]) + " |")
    r17b, shipped, last = rows[0], rows[1], rows[-1]
    f17, f18, ffz = (r["periods"][-1]["f_abs"] for r in (r17b, shipped, last))
    removed = ffz <= (1.0 + REL_MATCH) * f17
    lines += ["", f"In the last period R18 as shipped carries {f18:.0f} N against R17b's {f17:.0f} N; frozen at R17b's "
              f"final estimates, the same non-adapting controller gives {ffz:.0f} N "
              f"({num(last['periods'][-1]['max_e'], 3)} mm). "
              + ("The period-2 difference between Experiments 3 and 4 is therefore the estimate values, not the "
                 "adaptation running: R18 keeps its (unprinted, assumed) initial estimates. Started from the estimates "
                 f"R17b ended with, Experiment 4's internal force is {num(ffz / f17, 2)}× Experiment 3's, no larger "
                 f"(from the default initial estimates {num(f18 / f17, 2)}×): the thesis's \"the internal force seems "
                 "not to change significantly\" fits a run started from adapted estimates, not one started from the "
                 "initial ones; which estimates the thesis's Experiment 4 ran with is not printed. Estimates taken "
                 f"earlier in the run ({cell(rows[3]['label'][4:])}: {rows[3]['periods'][-1]['f_abs']:.0f} N in the "
                 "last period) do not all do it: the values matter, not merely that they came from an adaptive run."
                 if removed else
                 "Freezing R17b's estimates does not remove the difference: the adaptation's own dynamics matter."), ""]
    return lines


# =========================================================================== robot 2's w_θ entry

#: Scenarios whose robot gains give robot 2 its own printed entries, and the field.
ROBOT2_GAINS: dict[str, str] = {"R10": "gamma_theta_robot", "R11": "gamma_theta_robot", "R12": "gamma_theta_robot",
                                "R13": "w_theta_robot", "R14": "w_theta_robot", "R15": "w_theta_robot"}


def _summary(res: SimResult) -> dict[str, Any]:
    m = res.metrics
    return {"segments": {s["label"]: s["max_position_error_mm"] for s in m["segments"]},
            "amp": {s["label"]: s["amplitude_position_error_mm"] for s in m["segments"]
                    if s.get("amplitude_position_error_mm") is not None},
            "f_int": list(m["steady_internal_force_N"]), "peak_u": m["peak_abs_u"]}


def robot2_study(ctx: Any) -> dict[str, Any]:
    """Each of :data:`ROBOT2_GAINS` as shipped (robot 2's own printed entries) against robot 1's
    eight for both robots. Where the two robots' lists are equal the runs are identical by
    construction (8 values mean the same 8 for every robot) and are not repeated."""
    out: dict[str, Any] = {}
    for sid, key in ROBOT2_GAINS.items():
        gains = list(load_scenario(sid).controller[key])
        r1, r2 = gains[:8], gains[8:16] if len(gains) == 16 else gains[:8]
        row: dict[str, Any] = {"field": key, "robot1": r1, "robot2": r2, "same": r1 == r2}
        if not row["same"]:
            new = ctx.res(sid)
            change: dict[str, Any] = {key: r1}
            old = run(sid, progress=False, **change)
            row["new"], row["old"] = _summary(new), _summary(old)
            rel = [abs(row["new"]["segments"][k] / row["old"]["segments"][k] - 1.0) for k in row["old"]["segments"]]
            rel += [abs(row["new"]["amp"][k] / row["old"]["amp"][k] - 1.0) for k in row["old"]["amp"]]
            row["max_rel_error_change"] = max(rel)
            row["max_f_int_change"] = max(abs(a - b) for a, b in zip(row["new"]["f_int"], row["old"]["f_int"], strict=True))
        out[sid] = row
    return out


def robot2_md(r2: dict[str, Any]) -> list[str]:
    """The subsection on robot 2's own printed entries."""
    lines = ["### Robot 2's own printed Γ_θ / w_θ entries (R10–R15)", "",
             "The printed lists (Γ_θ of Section 6.3, w_θ of Section 7.2) have 8 robot-1 entries but 7 / 6 for robot 2. "
             "Read right-aligned (a robot's last entries are the printed ones, so its distinct value falls on m2a2 "
             "as robot 1's does), robot 2 has its own printed w_θ = 0.25 for m2a2 in Ch. 7 (robot 1: 0.2); the "
             "unprinted entries take robot 1's values. The scenarios now give both robots' eight (16 values):", "",
             "| scenario | field | robot 1 | robot 2 | change against robot 1's eight for both |", "|---|---|---|---|---|"]
    for sid, row in r2.items():
        if row["same"]:
            change = "none: robot 2's printed entries equal robot 1's, the gains are identical"
        else:
            change = (f"position errors (max per segment, amplitudes) by at most {row['max_rel_error_change']:.2%}, "
                      f"steady F_int components by at most {num(row['max_f_int_change'], 2)} (N, N m)")
        lines.append(f"| {sid} | `{row['field']}` | {', '.join(num(v, 2) for v in row['robot1'])} | "
                     f"{', '.join(num(v, 2) for v in row['robot2'])} | {change} |")
    lines.append("")
    return lines


def prepare(ctx: Any) -> None:
    """The sampled-data study with the explanation runs (shared with ``ch67``)."""
    if "ch67_study" not in ctx.extra:
        t0 = time.perf_counter()
        ctx.extra["ch67_study"] = study("R15")
        ctx.extra["ch67_study_wall"] = time.perf_counter() - t0
    ctx.extra["adaptation"] = ctx.extra["ch67_study"]["explain"]
    ctx.extra["adaptation_robot2"] = robot2_study(ctx)
    ctx.extra["adaptation_r18"] = r18_frozen_study(ctx.res("R17b"), ctx.res("R18"))


def explains() -> dict[str, str]:
    """R18's internal-force difference from the thesis is explained by :data:`R18_HEADING`'s experiment."""
    return {"R18": R18_HEADING}
