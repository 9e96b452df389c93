# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Stability of the thesis's printed Ch. 3 gains over the unprinted damping and both readings of K_p.

The thesis prints the gains of controllers 3.2 (K_p 8, Γ 0.01, K_F 40, K_I 5) and 3.3 (K_p 12,
Γ 0.01, K_F 40, K_I 2) but never the viscous damping K_damp of its cylinders, and prints K_p in
"Nm" without an angle unit. This module linearizes the closed loop at the lifted target
(:func:`cohydra.reproduce.lifted_equilibrium` / :func:`cohydra.reproduce.linearize_point`) over a
log grid of K_damp and under both readings of K_p (N m/rad, as shipped, and N m per degree), finds
the K_damp where the largest real part crosses zero, the largest stable K_I of 3.2 as a function of
K_damp, and the smallest K_p that alone (thesis Γ, K_F, K_I) stabilizes 3.3. It then runs the
thesis gains of R4/R8/R8b on the exactly symmetric target and the K_p-only retune, so that the
internal force of the shipped (retuned) R4/R8 can be attributed to the retune or not.

Report interface: :func:`prepare`, :func:`md`, :func:`explains`. The analysis functions are public
for the tests (``tests/test_settle_stability.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..result import SimResult
from ..scenario import Scenario, load_scenario, run
from .analysis import lifted_equilibrium, linearize_point, pos_err_mm
from .format import gains_text, num, vec

__all__ = ["CASES", "HEADING", "SYMMETRIC", "K_DAMP_GRID", "READINGS", "THESIS_GAINS", "damping_boundary", "damping_sweep",
           "explains", "k_i_limit", "k_p_min", "max_real", "md", "prepare", "thesis_scenario"]

#: The ``## `` heading of the report section.
HEADING = "Ch. 3/5 thesis gains: stability over the unprinted damping K_damp and the unit of K_p"
#: The printed gains (Ch. 3.2.2 and 3.3.2; K_p in the thesis's "Nm", Γ in m/N, K_F and K_I in 1/s).
THESIS_GAINS: dict[str, dict[str, float]] = {
    "3.2": {"k_p": 8.0, "gamma": 0.01, "k_f": 40.0, "k_i": 5.0},
    "3.3": {"k_p": 12.0, "gamma": 0.01, "k_f": 40.0, "k_i": 2.0},
}
#: case → (scenario the plant and reference come from, friction parameter that is "K_damp", label).
#: R8's LuGre plant has no k_damp; its viscous coefficient is σ2.
CASES: dict[str, tuple[str, str, str]] = {
    "3.2": ("R1t", "k_damp", "3.2 (R1t plant, viscous)"),
    "3.3": ("R4", "k_damp", "3.3 (R4 plant, viscous)"),
    "3.3 LuGre": ("R8", "sigma2", "3.3 (R8 plant, LuGre, K_damp = σ2)"),
}
#: The two readings of "K_p = 8 Nm": label → factor to N m/rad.
READINGS: dict[str, float] = {"N m/rad": 1.0, "N m/deg": 180.0 / math.pi}
#: The K_damp grid (N s/m): 11 log-spaced points over 50–5000, the one nearest the shipped 200 moved onto it.
K_DAMP_GRID: tuple[float, ...] = tuple(200.0 if abs(math.log(v / 200.0)) < 0.1 else float(v)
                                       for v in np.geomspace(50.0, 5000.0, 11))
#: |λ| below this is a structural zero (unused LuGre states, pressure combinations a closed valve leaves neutral).
ZERO_TOL = 1e-6
#: Stable: the largest real part of the non-zero eigenvalues is at most this (1/s), as Linearization.stable.
STABLE_TOL = 1e-6
#: K_p grid (N m/rad) for the K_p-only retune of 3.3; the smallest stable value is run.
K_P_GRID: tuple[float, ...] = (12.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0,
                               4000.0, 5000.0, 7000.0, 10000.0)
#: Asymmetric target shifts in x (m) for the R8 runs with the thesis gains.
R8_SHIFTS: tuple[float, ...] = (1e-4, 1e-2)
#: A position error below this (mm) at the end of a run counts as converged.
CONVERGED_MM = 1.0
#: Internal forces within this relative difference count as "the same" in the attribution.
SAME_REL = 0.25
#: The long runs (thesis gains, shifted R8 targets) last this many times the scenario's duration.
LONG = 3
#: k_i_limit searches K_I up to this (1/s).
K_I_MAX = 1e3



# =========================================================================== analysis


def thesis_scenario(case: str, reading: str = "N m/rad", k_damp: float | None = None,
                    **gains: float) -> Scenario:
    """The case's scenario (plant, reference) with the thesis gains, K_p read in ``reading``.

    ``k_damp`` (N s/m) replaces the plant's viscous coefficient (``friction.k_damp``, or σ2 for the
    LuGre plant of R8); ``gains`` (``k_p`` in the thesis's unit, ``gamma``, ``k_f``, ``k_i``) replace
    single printed gains.
    """
    sid, damp_key, _ = CASES[case]
    g = dict(THESIS_GAINS["3.2" if case == "3.2" else "3.3"])
    g.update(gains)
    changes: dict[str, Any] = {f"controller.{k}": float(v) for k, v in g.items()}
    changes["controller.k_p"] = float(g["k_p"]) * READINGS[reading]
    if k_damp is not None:
        changes[f"plant.changes.friction.{damp_key}"] = float(k_damp)
    return load_scenario(sid).with_changes(changes)


def max_real(sc: Scenario) -> float:
    """Largest real part (1/s) of the non-zero eigenvalues of the closed loop at the lifted target."""
    lin = linearize_point(sc, lifted_equilibrium(sc))
    if lin is None:
        raise RuntimeError(f"{sc.id}: the core's linearize did not return")
    ev = lin.eigenvalues[np.abs(lin.eigenvalues) > ZERO_TOL]
    return float(np.max(ev.real))


def damping_sweep(case: str, reading: str, grid: Sequence[float] = K_DAMP_GRID) -> np.ndarray:
    """max Re λ at the lifted target for each K_damp of ``grid`` (thesis gains of ``case``)."""
    return np.array([max_real(thesis_scenario(case, reading, kd)) for kd in grid])


def _bisect(f: Callable[[float], float], lo: float, hi: float, n: int = 30, log: bool = True) -> float:
    """The crossing of f = 0 between lo and hi (f(lo), f(hi) of opposite sign), bisected n times."""
    f_lo = f(lo)
    for _ in range(n):
        mid = math.sqrt(lo * hi) if log else 0.5 * (lo + hi)
        f_mid = f(mid)
        if (f_mid > 0) == (f_lo > 0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return math.sqrt(lo * hi) if log else 0.5 * (lo + hi)


def damping_boundary(case: str, reading: str, grid: Sequence[float] = K_DAMP_GRID,
                     sweep: Sequence[float] | np.ndarray | None = None) -> list[float]:
    """K_damp values (N s/m) where max Re λ crosses STABLE_TOL between neighbouring grid points."""
    vals = damping_sweep(case, reading, grid) if sweep is None else np.asarray(sweep)
    f = lambda kd: max_real(thesis_scenario(case, reading, kd)) - STABLE_TOL  # noqa: E731
    out = []
    for k in range(len(grid) - 1):
        if (vals[k] > STABLE_TOL) != (vals[k + 1] > STABLE_TOL):
            out.append(_bisect(f, float(grid[k]), float(grid[k + 1]), n=14))
    return out


def k_i_limit(k_damp: float, reading: str = "N m/rad", hi_max: float = K_I_MAX) -> float:
    """Largest stable K_I (1/s) of 3.2 with the thesis's K_p (in ``reading``), Γ and K_F at ``k_damp``.

    0 if the loop is unstable already for K_I → 0 (K_I = 1e-4 1/s); ``inf`` if stable up to
    ``hi_max``. Assumes one crossing (stable below, unstable above), found by bisection in log K_I.
    """
    def f(ki: float) -> float:
        return max_real(thesis_scenario("3.2", reading, k_damp, k_i=ki)) - STABLE_TOL

    lo = 1e-4
    if f(lo) > 0:
        return 0.0
    hi = THESIS_GAINS["3.2"]["k_i"]
    while f(hi) <= 0:
        lo, hi = hi, 4.0 * hi
        if hi > hi_max:
            return math.inf
    return _bisect(f, lo, hi, n=16)


def k_p_min(case: str = "3.3", k_damp: float | None = None, grid: Sequence[float] = K_P_GRID) -> dict[str, Any]:
    """Smallest K_p (N m/rad) that alone makes ``case`` stable at the target (thesis Γ, K_F, K_I).

    Returns ``grid_value`` (the smallest stable value of ``grid``, from which on every larger grid
    value is stable), ``boundary`` (the crossing bisected between it and the grid value below) and the
    max Re λ over the grid (``sweep``). ``grid_value`` is None if none is stable.
    """
    sweep = [max_real(thesis_scenario(case, "N m/rad", k_damp, k_p=kp)) for kp in grid]
    stable = [v <= STABLE_TOL for v in sweep]
    first = next((k for k in range(len(grid)) if all(stable[k:])), None)
    if first is None:
        return {"grid_value": None, "boundary": None, "sweep": sweep, "grid": list(grid)}
    boundary = float(grid[0]) if first == 0 else _bisect(
        lambda kp: max_real(thesis_scenario(case, "N m/rad", k_damp, k_p=kp)) - STABLE_TOL,
        float(grid[first - 1]), float(grid[first]), n=14)
    return {"grid_value": float(grid[first]), "boundary": boundary, "sweep": sweep, "grid": list(grid)}


def stabilized_runs(st: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
    """Run the viscous cases (3.2 on R1t, 3.3 on R4) at the smallest grid K_damp that makes them stable.

    For each (case, reading) with a stable interval: the run's outcome (:func:`_outcome`) plus
    ``k_damp``, ``overshoot_mm`` (highest y above the target) and ``lift_mm`` (target y − start y).
    """
    out = {}
    for case in ("3.2", "3.3"):
        for reading in READINGS:
            iv = stable_interval(st, case, reading)
            if iv is None:
                continue
            kd = min(k for k, x in zip(st["grid"], st["sweeps"][(case, reading)]) if k >= iv[0] and x <= STABLE_TOL)
            sc = thesis_scenario(case, reading, kd)
            res = run(sc, progress=False)
            y_t = float(sc.targets()[0][1][1])
            o = _outcome(res)
            o.update(k_damp=kd, overshoot_mm=(float(np.max(res["X"][:, 1])) - y_t) * 1e3,
                     lift_mm=(y_t - float(res["X"][0, 1])) * 1e3)
            out[(case, reading)] = o
    return out


def _outcome(res: SimResult, t: float | None = None) -> dict[str, Any]:
    """Internal force (all components), position error, max |e_x| and stop reason of a run, at its end
    or at the last record at or before ``t`` (s)."""
    m = res.metrics
    k = len(res) - 1 if t is None else int(np.searchsorted(res.t, t + 1e-9)) - 1
    err = float(pos_err_mm(res)[k])
    stopped = m["stopped"]["reason"] if m.get("stopped") and float(m["stopped"]["t"]) <= float(res.t[k]) + 1e-9 else None
    u = np.abs(np.asarray(res["u"][: k + 1]))
    sat = float(np.mean(np.any(u >= float(res.config["hydraulics"]["u_max"]) - 1e-9, axis=1)))
    return {"F_int": [float(v) for v in res["F_int"][k]], "err_mm": err, "t_end": float(res.t[k]),
            "max_ex_mm": float(np.max(np.abs(res["e"][: k + 1, 0]))) * 1e3, "stopped": stopped,
            "converged": stopped is None and err < CONVERGED_MM, "saturated": sat}


#: Steps of at most one period for the runs on the exactly symmetric target. With the thesis gains the
#: lifted equilibrium has an unstable antisymmetric mode (+5.28 1/s, x and ψ): a symmetric run stays
#: on it only while the integration keeps the mirror symmetry exact. With the continuous-mode default
#: of steps up to 5 ms, rounding breaks it (R4: e_x leaves 0 at t ≈ 63 s and the run stops out of
#: reach at 70 s; with 20 ms at 50 and 57 s); with steps of at most 1 ms it stays exact, as the
#: analysis assumes.
SYMMETRIC: dict[str, Any] = {"h_max": 1e-3}


def _run(sid: str, gains: dict[str, Any], **kw: Any) -> dict[str, Any]:
    return _outcome(run(sid, progress=False, **gains, **kw))


# =========================================================================== report interface


def prepare(ctx: Any) -> None:
    """Linearize over K_damp × reading, bisect the boundaries and the K_I limit, do the R4/R8 runs."""
    out: dict[str, Any] = {"grid": list(K_DAMP_GRID)}
    sweeps: dict[tuple[str, str], list[float]] = {}
    bounds: dict[tuple[str, str], list[float]] = {}
    for case in CASES:
        for reading in READINGS:
            vals = damping_sweep(case, reading)
            sweeps[(case, reading)] = [float(v) for v in vals]
            bounds[(case, reading)] = damping_boundary(case, reading, sweep=vals)
    out["sweeps"], out["bounds"] = sweeps, bounds
    out["checks"] = stabilized_runs(out)
    out["k_i_limit"] = {r: [k_i_limit(kd, r) for kd in K_DAMP_GRID] for r in READINGS}
    shipped_kd = float(load_scenario("R1t").plant_config["friction"]["k_damp"])
    out["shipped_k_damp"] = shipped_kd
    out["k_i_limit_shipped"] = k_i_limit(shipped_kd)
    # R4/R8 (and R8b) on the exactly symmetric target: thesis gains, K_p-only retune, one factor at a time
    thesis: dict[str, Any] = {k: v for k, v in THESIS_GAINS["3.3"].items() if k != "k_i"}  # K_I 2 is already the shipped one
    kpm = k_p_min("3.3")
    out["k_p_min"] = kpm
    runs: dict[str, dict[str, Any]] = {}
    for sid in ("R4", "R8", "R8b"):
        dur = float(ctx.res(sid).metrics["duration"])
        sh = ctx.res(sid)
        runs[f"{sid} shipped"] = _outcome(sh)
        long = run(sid, progress=False, **thesis, duration=LONG * dur, **SYMMETRIC)
        runs[f"{sid} thesis"] = _outcome(long, dur)
        runs[f"{sid} thesis long"] = _outcome(long)
        if kpm["grid_value"] is not None:
            runs[f"{sid} kp_min"] = _run(sid, {**thesis, "k_p": kpm["grid_value"]}, **SYMMETRIC)
        shipped_kp = float(np.atleast_1d(sh.scenario.controller["k_p"])[0])
        runs[f"{sid} kp_shipped"] = _run(sid, {**thesis, "k_p": shipped_kp}, **SYMMETRIC)
    out["shipped_k_p"] = float(np.atleast_1d(ctx.res("R4").scenario.controller["k_p"])[0])
    out["shipped_gains"] = gains_text(ctx.res("R4").scenario, ("k_p", "gamma", "k_f"))
    target = list(ctx.res("R8").scenario.targets()[0][1])
    for dx in R8_SHIFTS:
        runs[f"R8 thesis shift {dx:g}"] = _run("R8", thesis, reference__pose=[target[0] + dx, target[1], target[2]],
                                               duration=LONG * float(ctx.res("R8").metrics["duration"]))
    out["runs"] = runs
    out["durations"] = {sid: float(ctx.res(sid).metrics["duration"]) for sid in ("R4", "R8", "R8b")}
    ctx.extra["stability"] = out


def stable_interval(st: dict[str, Any], case: str, reading: str) -> tuple[float, float] | None:
    """The K_damp interval (N s/m) of the grid range on which ``case`` is stable, from the sweep and
    the bisected crossings (one crossing at most; None if unstable over the whole range, or if the
    stable set is not one interval)."""
    grid, vals = st["grid"], st["sweeps"][(case, reading)]
    ok = [x <= STABLE_TOL for x in vals]
    b = st["bounds"][(case, reading)]
    if all(ok):
        return (grid[0], grid[-1])
    if not any(ok) or len(b) != 1:
        return None
    return (b[0], grid[-1]) if ok[-1] else (grid[0], b[0])


def _verdict(st: dict[str, Any]) -> dict[str, tuple[float, float] | None]:
    """Per reading: the K_damp interval on which the printed 3.2 and 3.3 gains are both stable."""
    out: dict[str, tuple[float, float] | None] = {}
    for reading in READINGS:
        a, b = stable_interval(st, "3.2", reading), stable_interval(st, "3.3", reading)
        out[reading] = None if a is None or b is None or max(a[0], b[0]) > min(a[1], b[1]) else \
            (max(a[0], b[0]), min(a[1], b[1]))
    return out


def _region(st: dict[str, Any], case: str, reading: str) -> str:
    grid = st["grid"]
    iv = stable_interval(st, case, reading)
    if iv is None:
        return f"unstable on the whole range {num(grid[0], 3)}–{num(grid[-1], 3)} N s/m"
    if iv == (grid[0], grid[-1]):
        return "stable on the whole range"
    return f"stable for K_damp ≥ {num(iv[0], 4)} N s/m" if iv[1] == grid[-1] else f"stable for K_damp ≤ {num(iv[1], 4)} N s/m"


def _figure(st: dict[str, Any]) -> Figure:
    fig = Figure(figsize=(10.0, 6.4), layout="constrained")
    ax = fig.subplots(2, 1, sharex=True)
    grid = st["grid"]
    styles = {"N m/rad": "-", "N m/deg": "--"}
    colors = {"3.2": "tab:blue", "3.3": "tab:red", "3.3 LuGre": "tab:green"}
    for (case, reading), vals in st["sweeps"].items():
        ax[0].plot(grid, vals, styles[reading], marker="o", ms=3, color=colors[case],
                   label=f"{CASES[case][2]}, K_p in {reading}")
    ax[0].axhline(0.0, color="k", lw=0.8)
    ax[0].axvline(st["shipped_k_damp"], color="0.5", lw=0.8, ls=":")
    ax[0].set_ylabel("max Re λ (1/s)")
    ax[0].set_title("thesis gains linearized at the lifted target (> 0: unstable)")
    ax[0].legend(loc="best", fontsize="small")
    for reading, vals in st["k_i_limit"].items():
        y = [v if np.isfinite(v) else np.nan for v in vals]
        ax[1].plot(grid, y, styles[reading], marker="o", ms=3, color="tab:blue", label=f"3.2, K_p in {reading}")
    ax[1].axhline(THESIS_GAINS["3.2"]["k_i"], color="k", lw=0.8, ls="--", label="thesis K_I")
    ax[1].axvline(st["shipped_k_damp"], color="0.5", lw=0.8, ls=":", label="shipped K_damp")
    ax[1].set_yscale("log")
    ax[1].set_ylabel("largest stable K_I (1/s)")
    ax[1].set_xlabel("K_damp (N s/m)")
    ax[1].set_xscale("log")
    ax[1].legend(loc="best", fontsize="small")
    for a in ax:
        a.grid(True, alpha=0.3, which="both")
    fig.suptitle("Thesis Ch. 3 gains: stability against the unprinted viscous damping and the unit of K_p")
    return fig


def _run_cells(r: dict[str, Any]) -> str:
    f = r["F_int"]
    end = f"stopped ({r['stopped']})" if r["stopped"] else f"{num(r['err_mm'], 3)} mm"
    return (f"{vec(f, 3)} | {end} at {num(r['t_end'], 3)} s | {r['saturated']:.0%} | "
            f"{'yes' if r['converged'] else 'no'}")


def md(ctx: Any) -> list[str]:
    """The section's Markdown lines."""
    st = ctx.extra["stability"]
    grid = st["grid"]
    v = _verdict(st)
    g32, g33 = THESIS_GAINS["3.2"], THESIS_GAINS["3.3"]
    fac = READINGS["N m/deg"]
    lines = [f"## {HEADING}", "",
             f"The thesis prints K_p = {g32['k_p']:g} (3.2) and {g33['k_p']:g} (3.3) in \"Nm\" with no angle unit, and "
             "never prints the cylinders' viscous coefficient K_damp of (3.6). Two readings of K_p: N m/rad (as "
             "shipped; the only one that makes ½ q̃ᵀK_p q̃ in (3.41) an energy) and N m per degree (the thesis gives "
             f"the joint ranges of Table 3.1 in degrees), i.e. K_p × {num(fac, 4)} N m/rad. Γ (\"mN⁻¹\" = m/N, "
             "½ F̃ᵀΓF̃ is an energy), K_F and K_I (1/s) have no second reading. Every value below is the largest "
             "real part of the non-zero eigenvalues of the closed loop linearized at the lifted target "
             "(`lifted_equilibrium`, `linearize_point`), with the thesis gains; > 0 is unstable. R8's LuGre plant "
             "has no K_damp; its viscous coefficient σ2 is swept instead (the bristles linearize as springs σ0 at "
             "rest).", ""]
    cols = [(c, r) for c in CASES for r in READINGS]
    lines += ["| K_damp (N s/m) | " + " | ".join(f"{CASES[c][2]}, K_p in {r}" for c, r in cols) + " |",
              "|---" * (len(cols) + 1) + "|"]
    for k, kd in enumerate(grid):
        cells = []
        for c, r in cols:
            x = st["sweeps"][(c, r)][k]
            cells.append(f"**{x:+.3g}**" if x > STABLE_TOL else f"{x:+.3g}")
        shipped = " (shipped)" if kd == st["shipped_k_damp"] else ""
        lines.append(f"| {num(kd, 3)}{shipped} | " + " | ".join(cells) + " |")
    lines += ["", "Stability regions (crossings bisected on the linearization):", ""]
    for c, r in cols:
        lines.append(f"- {CASES[c][2]}, K_p {THESIS_GAINS['3.2' if c == '3.2' else '3.3']['k_p'] * READINGS[r]:.4g} "
                     f"N m/rad ({r} reading): {_region(st, c, r)}.")
    link = ctx.save("stability", "damping", _figure(st))
    lines += ["", f"![stability of the thesis gains against K_damp, and the K_I limit of 3.2]({link})", "",
              "*top: max Re λ at the lifted target against K_damp, one curve per case and reading; bottom: the "
              "largest stable K_I of 3.2 (thesis K_p, Γ, K_F) against K_damp; dotted: the shipped K_damp*", ""]
    # K_I limit
    kil = st["k_i_limit"]
    lines += ["### K_I limit of 3.2", "",
              f"Largest stable K_I (1/s) of controller 3.2 with the thesis's K_p {g32['k_p']:g}, Γ {g32['gamma']:g} m/N, "
              f"K_F {g32['k_f']:g} 1/s on R1t's plant, by bisection on the linearization (0: unstable even for "
              f"K_I → 0; the thesis uses K_I = {g32['k_i']:g} 1/s):", "",
              "| K_damp (N s/m) | " + " | ".join(f"K_p in {r}" for r in READINGS) + " |", "|---" * (len(READINGS) + 1) + "|"]
    for k, kd in enumerate(grid):
        lines.append(f"| {num(kd, 3)} | " + " | ".join(
            (f"> {K_I_MAX:g}" if not np.isfinite(kil[r][k]) else num(kil[r][k], 3)) for r in READINGS) + " |")
    lines += ["", f"At the shipped K_damp = {num(st['shipped_k_damp'], 3)} N s/m and K_p in N m/rad the limit is "
              f"K_I < {num(st['k_i_limit_shipped'], 3)} 1/s, against the printed {g32['k_i']:g} 1/s.", ""]
    # verdict
    lines += ["### Verdict", ""]
    for r in READINGS:
        iv = v[r]
        lines.append(f"- K_p in {r}: the printed 3.2 and 3.3 gains are both stable "
                     + (f"for {num(iv[0], 4)} ≤ K_damp ≤ {num(iv[1], 4)} N s/m." if iv is not None
                        else f"for no K_damp in {num(grid[0], 3)}–{num(grid[-1], 3)} N s/m."))
    k_ship = grid.index(st["shipped_k_damp"])
    ship = [c for c in ("3.2", "3.3") if st["sweeps"][(c, "N m/rad")][k_ship] <= STABLE_TOL]
    ok = {r: iv for r, iv in v.items() if iv is not None}
    lugre_ok = all(x <= STABLE_TOL for r in READINGS for x in st["sweeps"][("3.3 LuGre", r)])
    lines += ["", ("**A reading exists that makes the printed gains stable**, but only " + "; ".join(
        f"with K_p in {r} and K_damp ≥ {num(iv[0], 4)} N s/m ({iv[0] / st['shipped_k_damp']:.1f}× the shipped "
        f"{num(st['shipped_k_damp'], 3)} N s/m)" for r, iv in ok.items()) + "." if ok else
        "**No reading in the range makes both printed gain sets stable.**")
        + f" At the shipped reading (N m/rad, K_damp {num(st['shipped_k_damp'], 3)} N s/m) "
        + (f"only {', '.join(ship)} is stable." if ship else "neither is stable.")
        + " On R8's LuGre plant the linearization at rest is "
        + ("stable for every σ2 and both readings" if lugre_ok else "unstable for some σ2")
        + " — a statement about the sticking (presliding) regime only; the shifted-target runs below test it.", ""]
    if st["checks"]:
        lines += ["Runs (continuous, as the scenarios) of the viscous cases at the smallest grid K_damp that makes "
                  "them stable:", "",
                  "| case | K_p reading | K_damp (N s/m) | final error | overshoot above the target (lift) | "
                  "valves saturated | F_int at the end | converged |", "|---|---|---|---|---|---|---|---|"]
        for (c, r), o in st["checks"].items():
            end = f"stopped ({o['stopped']})" if o["stopped"] else f"{num(o['err_mm'], 3)} mm at {num(o['t_end'], 3)} s"
            lines.append(f"| {CASES[c][2]} | {r} | {num(o['k_damp'], 4)} | {end} | {num(o['overshoot_mm'], 3)} mm "
                         f"({num(o['lift_mm'], 3)} mm) | {o['saturated']:.0%} | {vec(o['F_int'], 3)} | "
                         f"{'yes' if o['converged'] else 'no'} |")
        lines += ["", "The thesis describes Fig. 3.2 only as \"the object was moved to the desired position\"; the "
                  "table shows how the printed gains lift under these readings.", ""]
    # R4 / R8 runs
    runs = st["runs"]
    kpm = st["k_p_min"]
    thesis_txt = f"K_p {g33['k_p']:g}, Γ {g33['gamma']:g}, K_F {g33['k_f']:g}, K_I {g33['k_i']:g}"
    lines += ["### R4 / R8 on the exactly symmetric target", "",
              f"Runs (continuous, as shipped) with the thesis's 3.3 gains ({thesis_txt}), with the smallest K_p that "
              "alone stabilizes the linearization of R4's plant (thesis Γ, K_F, K_I; shipped K_damp), with the shipped "
              f"K_p and the thesis Γ, K_F (one factor at a time), and the shipped runs ({st['shipped_gains']}). "
              f"\"converged\": no stop and position error < {CONVERGED_MM:g} mm at the end.", ""]
    if kpm["grid_value"] is None:
        lines += [f"No K_p of the grid {', '.join(num(k, 3) for k in kpm['grid'])} N m/rad stabilizes R4's plant "
                  "with the thesis Γ, K_F, K_I.", ""]
    else:
        lines += [f"K_p-only retune: max Re λ over K_p = {', '.join(num(k, 3) for k in kpm['grid'])} N m/rad is "
                  f"{', '.join(f'{x:+.3g}' for x in kpm['sweep'])} 1/s; the boundary is K_p = "
                  f"{num(kpm['boundary'], 4)} N m/rad (bisection), the smallest stable grid value "
                  f"{num(kpm['grid_value'], 4)} N m/rad is run.", ""]
    lines += ["| run | gains | F_int at the end | position error | valves saturated | converged |",
              "|---|---|---|---|---|---|"]
    labels = [("thesis", thesis_txt), ("thesis long", thesis_txt + f" ({LONG}× duration)"),
              ("kp_min", f"K_p {num(kpm['grid_value'], 4)}, Γ {g33['gamma']:g}, K_F {g33['k_f']:g}"),
              ("kp_shipped", f"K_p {num(st['shipped_k_p'], 4)}, Γ {g33['gamma']:g}, K_F {g33['k_f']:g}"),
              ("shipped", st["shipped_gains"] + " (shipped)")]
    for sid in ("R4", "R8", "R8b"):
        for key, lab in labels:
            r = runs.get(f"{sid} {key}")
            if r is not None:
                lines.append(f"| {sid} | {lab} | {_run_cells(r)} |")
    for dx in R8_SHIFTS:
        r = runs[f"R8 thesis shift {dx:g}"]
        lines.append(f"| R8, target +{num(dx * 1e3, 3)} mm in x | {thesis_txt} | {_run_cells(r)} |")
    lines.append("")
    lines += _attribution(st)
    return lines


def _attribution(st: dict[str, Any]) -> list[str]:
    """Computed sentences: does the retune cause the shipped R4/R8 internal force?"""
    runs = st["runs"]
    kpm = st["k_p_min"]
    out = []
    for sid in ("R4", "R8", "R8b"):
        sh, th, thl = runs[f"{sid} shipped"], runs[f"{sid} thesis"], runs[f"{sid} thesis long"]
        rel = abs(thl["F_int"][0] - sh["F_int"][0]) / max(abs(sh["F_int"][0]), 1e-12)
        parts = [f"{sid}: the thesis gains give F_int,x = {num(th['F_int'][0], 3)} N at {num(th['t_end'], 3)} s "
                 f"(error {num(th['err_mm'], 3)} mm) and {num(thl['F_int'][0], 3)} N at {num(thl['t_end'], 3)} s "
                 f"(error {num(thl['err_mm'], 3)} mm), against {num(sh['F_int'][0], 3)} N shipped ({rel:.0%} apart)"]
        km = runs.get(f"{sid} kp_min")
        if km is not None:
            parts.append(f"the K_p-only retune (K_p {num(kpm['grid_value'], 4)}) gives {num(km['F_int'][0], 3)} N, "
                         + ("converged" if km["converged"] else
                            f"not converged (error {num(km['err_mm'], 3)} mm, valves saturated {km['saturated']:.0%} "
                            "of the time)"))
        ks = runs[f"{sid} kp_shipped"]
        parts.append(f"K_p {num(st['shipped_k_p'], 4)} with the thesis Γ, K_F gives "
                     + (f"a stop ({ks['stopped']})" if ks["stopped"] else
                        f"{num(ks['F_int'][0], 3)} N ({'converged' if ks['converged'] else 'not converged'})"))
        out.append("- " + "; ".join(parts) + ".")
    km4 = runs.get("R4 kp_min")
    if km4 is not None and not km4["converged"]:
        out += ["", f"A K_p-only retune does not work: K_p ≥ {num(kpm['boundary'], 4)} N m/rad makes the "
                "linearization at the target stable, but with Γ⁻¹/K_F of the thesis the lift saturates the valves "
                "and the run does not settle, so the retune also needs Γ and K_F (the shipped "
                f"{st['shipped_gains']}); its internal force cannot be compared."]
    pairs = [(sid, runs[f"{sid} shipped"], runs[f"{sid} thesis long"]) for sid in ("R4", "R8", "R8b")]
    same = all(t["converged"] and abs(t["F_int"][0] - s_["F_int"][0]) <= SAME_REL * abs(s_["F_int"][0])
               for _, s_, t in pairs)
    txt = ", ".join(f"{num(t['F_int'][0], 3)} vs {num(s_['F_int'][0], 3)} N for {sid}" for sid, s_, t in pairs)
    out += ["", (f"**The shipped internal force is not caused by the retune**: with the thesis's own gains on the "
                 f"exactly symmetric target, F_int,x converges to within {SAME_REL:.0%} of the retuned runs' ({txt})."
                 if same else f"**The retune changes the internal force by more than {SAME_REL:.0%}, or the thesis "
                 f"gains do not converge** ({txt}).")]
    shifted = [runs[f"R8 thesis shift {dx:g}"] for dx in R8_SHIFTS]
    k_ship = st["grid"].index(st["shipped_k_damp"])
    r8_lin = st["sweeps"][("3.3 LuGre", "N m/rad")][k_ship]
    if r8_lin <= STABLE_TOL and all(r["converged"] for r in shifted):
        out += ["", f"R8/R8b were retuned like R4, but with LuGre friction the thesis gains are stable: the "
                f"linearization at rest has max Re λ = {r8_lin:+.3g} 1/s, and the targets shifted by "
                f"{', '.join(f'{num(dx * 1e3, 3)} mm' for dx in R8_SHIFTS)} in x converge (errors "
                f"{', '.join(num(r['err_mm'], 3) + ' mm' for r in shifted)} at {num(shifted[0]['t_end'], 3)} s). By "
                "SPEC §4's rule R8 needs no retune; the retune only speeds the lift up (thesis gains: error "
                f"{num(runs['R8 thesis']['err_mm'], 3)} mm at {num(runs['R8 thesis']['t_end'], 3)} s)."]
    out.append("")
    return out


def explains() -> dict[str, str]:
    """Scenario id → the heading of this section, for the rows whose difference it explains."""
    return {sid: HEADING for sid in ("R1t", "R4", "R8", "R8b")}
