# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Ch. 4 tracking (R5, R6): what sets the transient error the thesis reports.

R5's transient error (max during the point-to-point motion) is 3× below the
thesis's ≈ 1 mm. The Ch. 4 adaptation gains Γ_θ, Γ_φ (and K_F, Γ_F) are not
printed; SPEC §4 takes the Ch. 6 values. This study changes one factor at a time
on R5 — the adaptation gains (scaled together and separately), the initial
estimates, the adaptation switched off, the force-loop gains and the
sampled-data loop — and finds which one the error follows. It then solves for
the Γ_θ scale at which R5 reproduces the thesis's 1 mm and runs R6 with that
scale (one factor changed against the shipped R6).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..scenario import Scenario, load_scenario, run
from .analysis import find_segment
from .figures import new_figure
from .format import num
from .model import MATCHES, bound

__all__ = ["GAMMA_SCALES", "THESIS_TRANSIENT_MM", "explains", "md", "motion_error", "prepare", "scale_gammas"]

#: Scale factors of the adaptation gains swept on R5.
GAMMA_SCALES: tuple[float, ...] = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
#: The thesis's R5 transient error (Section 4.3, Fig. 4.3), mm.
THESIS_TRANSIENT_MM = 1.0
_HEADING = "Ch. 4 tracking: the transient error follows the unprinted adaptation gains"


def scale_gammas(sc: Scenario, s_theta: float = 1.0, s_phi: float = 1.0) -> Scenario:
    """``sc`` with Γ_θ (robots and object) scaled by ``s_theta`` and Γ_φ by ``s_phi``."""
    c = sc.controller
    return sc.with_changes({
        "controller.gamma_theta_robot": [float(x) * s_theta for x in c["gamma_theta_robot"]],
        "controller.gamma_theta_object": [float(x) * s_theta for x in c["gamma_theta_object"]],
        "controller.gamma_phi": [float(x) * s_phi for x in c["gamma_phi"]],
    })


def motion_error(sc: Scenario) -> dict[str, Any]:
    """Max position error during R5's motion (mm), peak |u| and whether the run finished."""
    res = run(sc, progress=False)
    seg = find_segment(res, "motion")
    return {"max_mm": float(seg["max_position_error_mm"]), "peak_u": float(res.metrics["peak_abs_u"]),
            "stopped": res.metrics.get("stopped") is not None}


def _solve_scale(base: Scenario, target_mm: float, lo: float, hi: float, steps: int = 10) -> float:
    """The Γ_θ scale (log bisection in [lo, hi]) at which the motion error equals ``target_mm``."""
    f_lo = motion_error(scale_gammas(base, lo))["max_mm"] - target_mm
    f_hi = motion_error(scale_gammas(base, hi))["max_mm"] - target_mm
    if f_lo * f_hi > 0:
        return float("nan")
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        f_mid = motion_error(scale_gammas(base, mid))["max_mm"] - target_mm
        if f_mid * f_lo <= 0:
            hi = mid
        else:
            lo, f_lo = mid, f_mid
    return math.sqrt(lo * hi)


def _r6_row(sc: Scenario) -> dict[str, float]:
    res = run(sc, progress=False)
    segs = {s["label"]: s for s in res.metrics["segments"]}
    later = [s for s in res.metrics["segments"] if s["label"] != "start transient"]
    return {"start": float(segs["start transient"]["max_position_error_mm"]),
            "after": max(float(s["max_position_error_mm"]) for s in later)}


def prepare(ctx: Any) -> None:
    """The R5 one-factor study, the Γ_θ scale that gives the thesis's 1 mm, and R6 at that scale."""
    base = load_scenario("R5")
    out: dict[str, Any] = {"sweep": [], "factors": []}
    for s in GAMMA_SCALES:
        out["sweep"].append({"scale": s, "both": motion_error(scale_gammas(base, s, s))["max_mm"],
                             "theta": motion_error(scale_gammas(base, s, 1.0))["max_mm"],
                             "phi": motion_error(scale_gammas(base, 1.0, s))["max_mm"]})
    c = base.controller
    factors: list[tuple[str, Scenario]] = [
        ("shipped R5 (Ch. 6 adaptation gains, θ̂(0) 1.5×/0.5×, φ̂(0) 0.5×)", base),
        ("exact initial estimates (θ̂(0) = θ, φ̂(0) = φ), adaptation on",
         base.with_changes({"controller.theta_hat0_scale_robot": 1.0, "controller.theta_hat0_scale_object": 1.0,
                            "controller.phi_hat0_scale": 1.0})),
        ("adaptation off (`adapt = false`), estimates held at the shipped initial errors",
         base.with_changes({"controller.adapt": False})),
        ("adaptation off, exact estimates",
         base.with_changes({"controller.adapt": False, "controller.theta_hat0_scale_robot": 1.0,
                            "controller.theta_hat0_scale_object": 1.0, "controller.phi_hat0_scale": 1.0})),
        (f"K_F ×0.2 ({float(np.atleast_1d(c['k_f'])[0]) * 0.2:g} 1/s)",
         base.with_changes({"controller.k_f": float(np.atleast_1d(c["k_f"])[0]) * 0.2})),
        (f"Γ_F ×10 ({float(np.atleast_1d(c['gamma_f'])[0]) * 10:g})",
         base.with_changes({"controller.gamma_f": float(np.atleast_1d(c["gamma_f"])[0]) * 10})),
        ("sampled 1 kHz, zero-order hold (RK4 plant steps of 0.1 ms)",
         base.with_changes({"simulation.mode": "sampled", "simulation.integrator": "rk4", "simulation.dt": 1e-4})),
    ]
    for label, sc in factors:
        out["factors"].append({"label": label, **motion_error(sc)})
    out["scale_1mm"] = _solve_scale(base, THESIS_TRANSIENT_MM, 1.0, 10.0)
    r6 = load_scenario("R6")
    out["r6"] = {"shipped": _r6_row(r6)}
    if math.isfinite(out["scale_1mm"]):
        out["r6"]["scaled"] = _r6_row(scale_gammas(r6, out["scale_1mm"], 1.0))
    ctx.extra["settle_tracking"] = out


def _figure(out: dict[str, Any]) -> Figure:
    fig, ax = new_figure(1, 3.2)
    a = ax[0]
    s = [r["scale"] for r in out["sweep"]]
    a.loglog(s, [r["both"] for r in out["sweep"]], "o-", label="Γ_θ and Γ_φ scaled")
    a.loglog(s, [r["theta"] for r in out["sweep"]], "s--", label="Γ_θ scaled")
    a.loglog(s, [r["phi"] for r in out["sweep"]], "^:", label="Γ_φ scaled")
    a.axhline(THESIS_TRANSIENT_MM, color="k", lw=0.8, label="thesis ≈ 1 mm")
    if math.isfinite(out["scale_1mm"]):
        a.axvline(out["scale_1mm"], color="tab:red", lw=0.8, ls="--", label=f"Γ_θ × {out['scale_1mm']:.2g}")
    a.set_xlabel("scale of Γ (the laws adapt with Γ⁻¹: larger is slower; 1 = the Ch. 6 values SPEC §4 uses)")
    a.set_ylabel("R5 max error during the motion (mm)")
    a.legend(fontsize=8)
    a.grid(True, which="both", alpha=0.3)
    return fig


def _label(verdict: str) -> str:
    return verdict.replace(" — see note", "")


def md(ctx: Any) -> list[str]:
    """The section: the one-factor table, the sweep figure and the conclusion."""
    out = ctx.extra["settle_tracking"]
    lines = [f"## {_HEADING}", "",
             "R5 (Ch. 4 tracking with the acceleration observer, ptp 0.3 m) with one factor changed per run. The "
             "Ch. 4 adaptation gains Γ_θ, Γ_φ and the force-loop gains K_F, Γ_F are not printed (SPEC §4: the Ch. 6 "
             "values are used). Max position error during the motion, mm:", "",
             "| R5 with | max error (mm) | peak \\|u\\| (V) | finished |", "|---|---|---|---|"]
    for r in out["factors"]:
        lines.append(f"| {r['label']} | {num(r['max_mm'], 3)} | {r['peak_u']:.2f} | {'no' if r['stopped'] else 'yes'} |")
    lines += ["", "| scale of the adaptation gains | Γ_θ and Γ_φ | Γ_θ only | Γ_φ only |", "|---|---|---|---|"]
    for r in out["sweep"]:
        lines.append(f"| {r['scale']:g} | {num(r['both'], 3)} | {num(r['theta'], 3)} | {num(r['phi'], 3)} |")
    link = ctx.save("R5", "adaptation_gain", _figure(out))
    lines += ["", f"![R5 transient error against the adaptation gains]({link})", "",
              "*R5: max error during the motion against the scale of the unprinted adaptation gains.*", ""]
    f = {r["label"]: r for r in out["factors"]}
    keys = list(f)
    shipped, exact, off, off_exact = (f[k]["max_mm"] for k in keys[:4])
    others = [f[k]["max_mm"] for k in keys[4:]]
    sw = out["sweep"]
    lo, hi = sw[0], sw[-1]
    spread_others = max(abs(v / shipped - 1.0) for v in others)
    lines.append(
        "What the error follows: the adaptation rate. The laws (4.12)–(4.15) adapt with Γ_θ⁻¹ and Γ_φ⁻¹, so a "
        f"smaller scale is faster adaptation. Scaling Γ_θ moves the error from {num(lo['theta'], 2)} mm "
        f"(×{lo['scale']:g}, fast) to {num(hi['theta'], 3)} mm (×{hi['scale']:g}, slow); scaling Γ_φ alone changes it "
        f"by at most {max(abs(r['phi'] / shipped - 1.0) for r in sw):.0%}. With the adaptation switched off the "
        f"estimates' 50 % initial errors give {num(off, 3)} mm, and exact estimates without adaptation give "
        f"{num(off_exact, 3)} mm (exact estimates with the adaptation on: {num(exact, 3)} mm): the transient error is "
        "the model error that the adaptation has not yet removed while the object moves, so it is set by how fast "
        f"the unprinted Γ_θ lets θ̂ move. K_F, Γ_F and the 1 kHz hold each change it by at most {spread_others:.0%}.")
    lines.append("")
    if math.isfinite(out["scale_1mm"]):
        r6 = out["r6"]
        lines.append(
            f"The thesis's ≈ {THESIS_TRANSIENT_MM:g} mm is reproduced with Γ_θ = {out['scale_1mm']:.2g} × the Ch. 6 "
            "values (log bisection on the run), i.e. with a θ̂ adaptation that many times slower than Ch. 6's. The "
            "thesis's R5 number is therefore consistent with slower Ch. 4 adaptation gains; with the gains "
            f"unprinted, the difference is a choice of SPEC §4, not a model error. R6 with the same Γ_θ scale: start "
            "transient "
            f"{num(r6['scaled']['start'], 3)} mm (shipped {num(r6['shipped']['start'], 3)} mm, thesis ≈ 3 mm), after "
            f"the transient {num(r6['scaled']['after'], 3)} mm (shipped {num(r6['shipped']['after'], 3)} mm, thesis "
            f"< 0.2 mm: {_label(bound(r6['scaled']['after'], 0.2))}, against the shipped run's "
            f"{_label(bound(r6['shipped']['after'], 0.2))}). "
            + ("One Γ_θ therefore does not reproduce both chapters' numbers on this geometry: the slower adaptation "
               "that gives R5's 1 mm makes R6's tracking after the transient worse than the thesis's bound. The "
               "shipped Ch. 6 values stay; R5's row differs for a known, unprinted cause."
               if bound(r6["scaled"]["after"], 0.2) != MATCHES and r6["scaled"]["after"] > r6["shipped"]["after"]
               else
               "The same scale also keeps R6 within the thesis's size."))
    else:
        lines.append("No Γ_θ scale between 1 and 10 reproduces the thesis's ≈ 1 mm: the difference stays unexplained.")
    lines.append("")
    return lines


def explains() -> dict[str, str]:
    """R5's transient-error row is explained by this study."""
    return {"R5": _HEADING}
