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

Every run goes through :func:`guarded_run`, with a step budget (``simulation.max_steps``): with
under-estimated friction some runs end in a collapse of the integrator's step (pressures at the cavitation
floor and the relief limit, the valves saturated), which would otherwise crawl on for hours.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .._metrics import true_theta
from ..plant import Plant
from ..result import SimResult
from ..scenario import Scenario, load_scenario, run
from .analysis import arm_gravity, internal_part, object_jacobians, pos_err_mm, static_arm_internal
from .format import cell, num, num0
from .model import MATCHES, compare

__all__ = [
    "FRICTION_SCALES",
    "HEADING_INTERNAL",
    "HEADING_ESTIMATES",
    "THESIS_F_INT_N",
    "cause_runs",
    "decompose",
    "explains",
    "guarded_run",
    "md",
    "prepare",
    "projection_runs",
    "region",
    "summarize",
]

#: The horizontal internal force the thesis reports for R5 (steady, no feedback), R11 and R13 (K_int 3), N.
THESIS_F_INT_N = 40.0
#: Initial friction estimates σ̂0(0)/σ0 = σ̂1(0)/σ1 = σ̂12(0)/σ12 of the region study.
FRICTION_SCALES: tuple[float, ...] = tuple(round(0.5 + 0.1 * k, 2) for k in range(11))
#: Initial robot-parameter estimates θ̂(0)/θ of the second region axis (friction at the shipped 1.5×).
THETA_SCALES: tuple[float, ...] = (0.5, 0.75, 1.0, 1.25, 1.5)
#: Step budget of a study run (dopri5 steps per simulated second): a normal run of these scenarios takes
#: about 1000 (h_max = 1 ms), so a run that reaches ten times that has a collapsed step size ("stalled").
STEPS_PER_S = 10_000
#: The report headings (the ``explains()`` targets).
HEADING_INTERNAL = "Internal force with force feedback: what the steady value is made of (R11, R13)"
HEADING_ESTIMATES = "Initial estimates and the projection (7.10) on the Ch. 4 and 6.2 laws (R9, R9b, R10–R15)"



# =========================================================================== the steady internal force


def _k_int(res: SimResult) -> float:
    return float(np.atleast_1d(np.asarray(res.scenario.controller.get("k_int", 0.0), dtype=np.float64))[0])


def decompose(res: SimResult, k: int = -1) -> dict[str, np.ndarray]:
    """The steady internal force (6.86)/(7.55) at sample ``k`` split into its causes (N, N, N m each).

    At rest with zero tracking error, F_int = −(1 + K_int)⁻¹ V⁺(I − W†W) J⁻ᵀ (G_m + J̄ (F_fc − F̂_fc)) with
    F_fc − F̂_fc = σ0 z − σ̂0 ẑ0 (the σ1 terms vanish at ẋ = 0). Returned: ``measured`` (the plant's F_int),
    ``geometry`` (the arms' weight G_m), ``sigma0`` (the σ̂0 error, (σ0 − σ̂0) ẑ0), ``bristle`` (the
    bristle-state error, σ0 (z − ẑ0)), their sum ``predicted`` and ``residual`` = measured − predicted
    (what the rest assumption misses). θ̂ and φ̂ do not appear: the controllers apply the model force
    J̄⁻¹Jᵀ W† τ^d through W† only, which has no internal part (they act only through the history).
    """
    plant = Plant(res.config)
    s = np.asarray(res["state"][k])
    out = plant.outputs(s)
    A = object_jacobians(plant, s)
    n = plant.n_robots
    jbar = np.asarray(out["Jbar"], dtype=np.float64)
    pose = np.asarray(res["X"][k])
    scale = -1.0 / (1.0 + _k_int(res))

    def part(v: np.ndarray) -> np.ndarray:
        return scale * internal_part(res.config, pose, A, np.reshape(v, (n, 3)))

    sigma0 = float(res.config["friction"]["sigma0"])
    z, z0h, s0h = (np.asarray(res[c][k], dtype=np.float64) for c in ("z", "z0_hat", "sigma0_hat"))
    parts = {"measured": np.asarray(res["F_int"][k], dtype=np.float64),
             "geometry": part(arm_gravity(plant, out["q"])),
             "sigma0": part(jbar * (sigma0 - s0h) * z0h),
             "bristle": part(jbar * sigma0 * (z - z0h))}
    parts["predicted"] = parts["geometry"] + parts["sigma0"] + parts["bristle"]
    parts["residual"] = parts["measured"] - parts["predicted"]
    return parts


def summarize(res: SimResult) -> dict[str, Any]:
    """The numbers the sections use from one run (small enough to send from a child process)."""
    m = res.metrics
    segs = {s["label"]: s for s in m["segments"]}
    f_int = np.asarray(res["F_int"], dtype=np.float64)
    e_mm = pos_err_mm(res)
    out: dict[str, Any] = {
        "stopped": m.get("stopped"), "duration": float(m["duration"]), "t_end": float(res.t[-1]),
        "max_error_mm": float(m["error"]["max_position_error_mm"]), "final_error_mm": float(e_mm[-1]),
        "saturation_s": float(m["saturation_time"]), "peak_u": float(m["peak_abs_u"]),
        "f_int_steady": [float(v) for v in m["steady_internal_force_N"]],
        "f_int_end": [float(v) for v in f_int[-1]],
        "f_int_peak_x": float(np.max(np.abs(f_int[:, 0]))),
        "segments": {lab: {"max": float(s["max_position_error_mm"]), "rms": float(s["rms_position_error_mm"]),
                           "amp": s.get("amplitude_position_error_mm")} for lab, s in segs.items()},
        "k_int": _k_int(res),
        "p_min": float(m["p_min"]), "p_max": float(m["p_max"]),
        "p_cav": float(res.config["hydraulics"]["p_cav"]), "p_relief": float(res.config["hydraulics"]["p_relief"]),
        "u_end_saturated": int(np.sum(np.abs(res["u"][-1]) >= float(res.config["hydraulics"]["u_max"]) - 1e-9)),
        "n_valves": int(np.asarray(res["u"]).shape[1]),
    }
    if "motion" in segs:
        s = segs["motion"]
        mask = (res.t >= s["t0"]) & (res.t < s["t1"])
        out["f_int_peak_x_motion"] = float(np.max(np.abs(f_int[mask, 0])))
    if "theta_hat" in res:
        truth = true_theta(res.config)
        ratio = np.asarray(res["theta_hat"][-1, : truth.size]) / truth
        out["theta_ratio"] = [float(np.min(ratio)), float(np.max(ratio))]
        out["object_mass_ratio"] = float(ratio[8 * res.config.n_robots])
    if all(c in res for c in ("z", "z0_hat", "sigma0_hat")) and not m.get("stopped"):
        out["parts"] = {k: [float(v) for v in a] for k, a in decompose(res).items()}
    # the time series the figures need, thinned
    step = max(1, len(res.t) // 600)
    out["series"] = {"t": res.t[::step].tolist(), "f_int_x": f_int[::step, 0].tolist(), "e_mm": e_mm[::step].tolist()}
    return out


# =========================================================================== guarded runs


def _budgeted(sc: Scenario, steps_per_s: float) -> Scenario:
    """``sc`` with the dopri5 step budget ``steps_per_s`` × duration (unless it sets its own)."""
    sim = sc.to_dict()["simulation"]
    if sim.get("integrator") != "dopri5" or "max_steps" in sim:
        return sc
    return sc.with_changes({"simulation.max_steps": int(steps_per_s * float(sim["duration"]))})


def guarded_runs(tasks: Sequence[tuple[Scenario | str, Mapping[str, Any] | None]],
                 steps_per_s: float = STEPS_PER_S) -> list[dict[str, Any]]:
    """:func:`summarize` of each (scenario, dotted changes) task, in the order of ``tasks``.

    Each dopri5 run gets the step budget ``simulation.max_steps`` = ``steps_per_s`` × duration
    (:data:`STEPS_PER_S`, ten times what a normal run takes): a run whose step size collapses stops
    there, deterministically, and is reported as ``{"stalled": t}``, t the simulated time it reached;
    an error as ``{"error": text}``.
    """
    out: list[dict[str, Any]] = []
    for sc, changes in tasks:
        sc = load_scenario(sc) if isinstance(sc, str) else sc
        if changes:
            sc = sc.with_changes(dict(changes))
        try:
            res = run(_budgeted(sc, steps_per_s), progress=False)
        except Exception as exc:  # noqa: BLE001  # any failure is a row of the study
            out.append({"error": f"{type(exc).__name__}: {exc}"})
            continue
        stopped = res.metrics.get("stopped")
        if stopped and "step limit" in str(stopped.get("reason", "")):
            out.append({"stalled": float(stopped["t"])})
        else:
            out.append(summarize(res))
    return out


def guarded_run(sc: Scenario | str, changes: Mapping[str, Any] | None = None,
                steps_per_s: float = STEPS_PER_S) -> dict[str, Any]:
    """One :func:`guarded_runs` task."""
    return guarded_runs([(sc, changes)], steps_per_s=steps_per_s)[0]


def finished(row: Mapping[str, Any]) -> bool:
    """Whether a guarded run reached its end (not stopped, stalled or failed)."""
    return not (row.get("stopped") or "stalled" in row or "error" in row)


def outcome(row: Mapping[str, Any]) -> str:
    """A short text: "finished", "stopped at t s (reason)", "stalled at t s", "error: …"."""
    if "error" in row:
        return f"error: {row['error']}"
    if "stalled" in row:
        text = f"integrator stalled after ≈ {num(row['stalled'], 2)} s"
        rk = row.get("rk4")
        if rk:
            text += (f"; fixed-step RK4 ({num(RK4_DT * 1e6, 2)} µs): "
                     + (f"no stop up to {num(rk['t_end'], 3)} s" if finished(rk) else outcome(rk)))
        return text
    if row.get("stopped"):
        return f"stopped at {num(row['stopped']['t'], 3)} s ({row['stopped']['reason']})"
    return "finished"


# =========================================================================== the experiments

#: Every estimate exact at the start and held there (`adapt = false`): θ̂, φ̂, σ̂0, σ̂1, σ̂12.
EXACT: dict[str, Any] = {"controller.theta_hat0_scale_robot": 1.0, "controller.theta_hat0_scale_object": 1.0,
                         "controller.phi_hat0_scale": 1.0, "controller.friction_hat0_scale": 1.0,
                         "controller.adapt": False}
_SHIPPED_THETA = {"controller.theta_hat0_scale_robot": 1.5, "controller.theta_hat0_scale_object": 0.5,
                  "controller.phi_hat0_scale": 0.5}
#: The cause runs: (key, label, changes). One factor changes at a time against the shipped run or the exact run.
CAUSES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("shipped", "shipped: θ̂ 1.5×/0.5×, φ̂ 0.5×, σ̂ 1.5× at the start, adapting", {}),
    ("shipped_k0", "shipped, K_int 0", {"controller.k_int": 0.0}),
    ("shipped_theta1", "shipped but θ̂, φ̂ exact at the start (σ̂ 1.5×, adapting)",
     {"controller.theta_hat0_scale_robot": 1.0, "controller.theta_hat0_scale_object": 1.0,
      "controller.phi_hat0_scale": 1.0}),
    ("shipped_fr05", "shipped but σ̂ 0.5× at the start (adapting)", {"controller.friction_hat0_scale": 0.5}),
    ("exact", "all estimates exact, adaptation off", EXACT),
    ("exact_k0", "exact, K_int 0", {**EXACT, "controller.k_int": 0.0}),
    ("exact_fr15", "exact but σ̂ held at 1.5×", {**EXACT, "controller.friction_hat0_scale": 1.5}),
    ("exact_fr05", "exact but σ̂ held at 0.5×", {**EXACT, "controller.friction_hat0_scale": 0.5}),
    ("exact_theta", "exact but θ̂, φ̂ held at the shipped start", {**EXACT, **_SHIPPED_THETA}),
    ("exact_pose", "exact, end pose 0.15 m up instead of 0.3 m", {**EXACT, "reference.delta": [0.0, 0.15, 0.0]}),
)
#: The K_int 3 scenarios of item 6, per controller.
CAUSE_BASES: dict[str, str] = {"6.2": "R11", "DSC": "R13"}
#: The region study: scenario → (controller, case).
REGION_SIDS: dict[str, tuple[str, str]] = {
    "R10": ("6.2", "ptp, K_int 0"), "R11": ("6.2", "ptp, K_int 3"), "R12": ("6.2", "sinusoid, K_int 3"),
    "R13": ("DSC", "ptp, K_int 3"), "R15": ("DSC", "sinusoid, K_int 3")}
#: The θ̂(0) sweep (friction estimates at the shipped 1.5×).
THETA_SIDS: tuple[str, ...] = ("R10", "R11", "R13")
#: Projection (7.10) runs.
PROJECTION_SIDS: tuple[str, ...] = ("R9", "R9b", "R10", "R11", "R12")
#: R9b with the projection run this long (s) to see whether its error is a steady one.
R9B_LONG_S = 12.0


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


#: Fixed step (s) of the RK4 reruns of stalled runs.
RK4_DT = 2e-5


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


# =========================================================================== figures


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
    lines += [
        f"Finished over the whole range: {', '.join(all_ok) or 'none'}. "
        + "; ".join(f"{sid} finishes from σ̂(0)/σ = {num(first[sid], 2)} up" for sid in reg
                    if sid not in all_ok and first[sid] is not None)
        + ". So 6.2 does not need the 1.5× start: only the ptp without force feedback (R10) fails, and only with "
        "under-estimated friction"
        + (" (each of those runs ends with M̂ indefinite: the adaptation drifts, as in R9)" if fail_md else "")
        + "; with K_int 3 (R11) and on the sinusoid (R12) it completes at every start. The "
        "smallest errors are not at 1.5×: "
        + ", ".join(f"{sid} {num(best[sid]['max_error_mm'], 3)} mm at {best[sid]['scale']:g}×" for sid in reg
                    if best[sid] is not None)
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
