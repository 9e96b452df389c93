"""The figures of the internal-force and initial-estimate studies (:mod:`cohydra.report.settle_internal`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .settle_internal_runs import CAUSES, REGION_SIDS, THESIS_F_INT_N, finished

__all__ = ["causes_figure", "projection_figure", "region_figure"]


def _err_or_nan(row: Mapping[str, Any]) -> float:
    return float(row["max_error_mm"]) if finished(row) else float("nan")


def region_figure(reg: Mapping[str, Sequence[Mapping[str, Any]]], theta: Mapping[str, Sequence[Mapping[str, Any]]],
                  proj: Mapping[str, Mapping[str, Any]]) -> Figure:
    """Max position error and steady F_int,x against σ̂(0)/σ, and max error against θ̂(0)/θ; failed runs marked."""
    fig = Figure(figsize=(10.0, 8.2), layout="constrained")
    ax = fig.subplots(3, 1, squeeze=False)[:, 0]
    styles = {"R10": ("tab:red", "o-"), "R11": ("tab:orange", "s-"), "R12": ("tab:brown", "^-"),
              "R13": ("tab:blue", "o--"), "R15": ("tab:cyan", "^--")}
    top = max((_err_or_nan(r) for rows in reg.values() for r in rows if finished(r)), default=1.0) * 3.0
    for sid, rows in reg.items():
        color, style = styles.get(sid, ("k", "x-"))
        ctrl, case = REGION_SIDS.get(sid, ("?", ""))
        sc = [r["scale"] for r in rows]
        ax[0].semilogy(sc, [_err_or_nan(r) for r in rows], style, color=color, label=f"{sid} ({ctrl}, {case})")
        bad = [r["scale"] for r in rows if not finished(r)]
        if bad:
            ax[0].plot(bad, [top] * len(bad), "x", color=color, ms=10, mew=2)
        ax[1].plot(sc, [r["f_int_steady"][0] if finished(r) else np.nan for r in rows], style, color=color, label=sid)
    pbad = [float(k.split("fr")[1]) for k, r in proj.items() if k.startswith("R10_proj_fr") and not finished(r)]
    if pbad:
        ax[0].plot(pbad, [top / 1.8] * len(pbad), "+", color="tab:red", ms=11, mew=2,
                   label="R10 with the projection (7.10): also fails")
    ax[0].set_ylabel("max ‖(e_x, e_y)‖ (mm)")
    ax[0].set_title("× at the top: the run did not finish (M̂ indefinite; see the table); "
                    "σ̂0(0), σ̂1(0), σ̂12(0) as a multiple of the truth", fontsize="medium")
    ax[0].legend(fontsize="small", ncol=2)
    for s in (1.0, -1.0):
        ax[1].axhspan(s * THESIS_F_INT_N * 0.75, s * THESIS_F_INT_N * 1.25, color="0.85", zorder=0)
    ax[1].axhline(0.0, color="k", lw=0.8)
    ax[1].set_ylabel("steady F_int,x (N)")
    ax[1].set_title(f"grey bands: the thesis's ≈ {THESIS_F_INT_N:g} N ± 25 % (either sign)", fontsize="medium")
    ax[1].legend(fontsize="small", ncol=5)
    ax[1].set_xlabel("initial friction estimates σ̂(0)/σ")
    for sid, rows in theta.items():
        color, style = styles.get(sid, ("k", "x-"))
        ax[2].semilogy([r["scale"] for r in rows], [_err_or_nan(r) for r in rows], style, color=color,
                       label=f"{sid} (σ̂ 1.5×, θ̂_object 0.5×, φ̂ 0.5×)")
    ax[2].set_xlabel("initial robot-parameter estimates θ̂(0)/θ")
    ax[2].set_ylabel("max ‖(e_x, e_y)‖ (mm)")
    ax[2].legend(fontsize="small")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    return fig


def causes_figure(causes: Mapping[str, Mapping[str, Mapping[str, Any]]], scan: Mapping[str, Any]) -> Figure:
    """Stacked parts of the steady F_int,x per cause run and controller, and the arms' weight term over poses."""
    fig = Figure(figsize=(10.0, 7.6), layout="constrained")
    ax = fig.subplots(2, 1, squeeze=False)[:, 0]
    keys = [k for k, _, _ in CAUSES]
    width = 0.38
    colors = {"geometry": "tab:gray", "sigma0": "tab:orange", "bristle": "tab:green"}
    names = {"geometry": "arms' weight (geometry)", "sigma0": "σ̂0 error (σ0 − σ̂0) ẑ0", "bristle": "bristle state σ0 (z − ẑ0)"}
    for c, (ctrl, rows) in enumerate(causes.items()):
        x = np.arange(len(keys)) + (c - 0.5) * width
        pos, neg = np.zeros(len(keys)), np.zeros(len(keys))
        for part in ("geometry", "sigma0", "bristle"):
            v = np.array([rows[k]["parts"][part][0] if "parts" in rows[k] else np.nan for k in keys])
            base = np.where(v >= 0, pos, neg)
            ax[0].bar(x, v, width, bottom=base, color=colors[part], edgecolor="k" if c else "none",
                      hatch="//" if c else None, label=f"{names[part]}" if c == 0 else None)
            pos, neg = np.where(v >= 0, pos + v, pos), np.where(v < 0, neg + v, neg)
        ax[0].plot(x, [rows[k]["f_int_steady"][0] if finished(rows[k]) else np.nan for k in keys], "D", color="k",
                   ms=5, label="measured (plain: 6.2 R11 base, hatched: DSC R13 base)" if c == 0 else None)
    ax[0].axhline(0.0, color="k", lw=0.8)
    for s in (1.0, -1.0):
        ax[0].axhspan(s * THESIS_F_INT_N * 0.75, s * THESIS_F_INT_N * 1.25, color="0.9", zorder=0)
    ax[0].set_xticks(np.arange(len(keys)), [lab.replace(", ", ",\n", 1) for _, lab, _ in CAUSES], fontsize=6.5,
                     rotation=20, ha="right")
    ax[0].set_ylabel("steady F_int,x (N)")
    ax[0].legend(fontsize="small", ncol=2)
    ax[0].set_title("the steady internal force split by (6.86)/(7.55); grey: the thesis's ≈ 40 N ± 25 %",
                    fontsize="medium")
    f = np.asarray(scan["f"])
    for i, x in enumerate(scan["xs"]):
        ax[1].plot(scan["ys"], f[i, :, 0], label=f"x = {x:g} m, no feedback")
        ax[1].plot(scan["ys"], f[i, :, 0] / 4.0, ":", color=ax[1].lines[-1].get_color(), label="÷ (1 + 3)")
    ax[1].plot([scan["end"][1]], [scan["f_end"][0]], "ko", label="R5/R10/R11/R13 end pose")
    for s in (1.0, -1.0):
        ax[1].axhline(s * THESIS_F_INT_N, color="0.5", ls="--", lw=1)
        ax[1].axhline(s * 4 * THESIS_F_INT_N, color="tab:red", ls="--", lw=1)
    ax[1].set_xlabel("object height y (m), ψ = 0")
    ax[1].set_ylabel("arms' weight term F_int,x (N)")
    ax[1].set_title("−V⁺(I − W†W)J⁻ᵀG_m over poses; dashed: ±40 N and ±160 N (= 40 N × (1 + K_int))",
                    fontsize="medium")
    ax[1].legend(fontsize="x-small", ncol=4)
    for a in ax:
        a.grid(True, alpha=0.3)
    return fig


def projection_figure(proj: Mapping[str, Mapping[str, Any]]) -> Figure:
    """Position error and F_int,x over time: R9 and R9b without and with the projection."""
    fig = Figure(figsize=(10.0, 5.6), layout="constrained")
    ax = fig.subplots(2, 1, sharex=True, squeeze=False)[:, 0]
    for key, color, style in (("R9", "tab:red", "-"), ("R9_proj", "tab:red", "--"), ("R9b", "tab:blue", "-"),
                              ("R9b_proj_long", "tab:blue", "--")):
        r = proj.get(key, {})
        if "series" not in r:
            continue
        lab = key.replace("_proj_long", " + projection").replace("_proj", " + projection")
        t = np.asarray(r["series"]["t"])
        ax[0].semilogy(t, np.maximum(np.asarray(r["series"]["e_mm"]), 1e-6), style, color=color, label=lab)
        ax[1].plot(t, r["series"]["f_int_x"], style, color=color, label=lab)
    ax[0].set_ylabel("‖(e_x, e_y)‖ (mm)")
    ax[1].set_ylabel("F_int,x (N)")
    ax[1].set_xlabel("t (s)")
    ax[0].legend(fontsize="small", ncol=2)
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    fig.suptitle("Ch. 4 tracking with LuGre friction (R9: K_int 0, R9b: K_int 3), without and with (7.10)")
    return fig
