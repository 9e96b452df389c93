"""The runs of the internal-force and initial-estimate studies (:mod:`cohydra.report.settle_internal`).

The steady internal force at rest split into its causes (:func:`decompose`), the numbers the sections take
from one run (:func:`summarize`), and every run through :func:`guarded_run`, with a step budget
(``simulation.max_steps``): with under-estimated friction some runs end in a collapse of the integrator's
step, which would otherwise crawl on for hours. Also the studies' settings (cases, scenarios, scales).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._metrics import true_theta
from ..plant import Plant
from ..result import SimResult
from ..scenario import Scenario, load_scenario, run
from .analysis import arm_gravity, internal_part, object_jacobians, pos_err_mm
from .format import num

__all__ = ["CAUSES", "CAUSE_BASES", "EXACT", "FRICTION_SCALES", "PROJECTION_SIDS", "R9B_LONG_S", "REGION_SIDS",
           "RK4_DT", "STEPS_PER_S", "THESIS_F_INT_N", "THETA_SCALES", "THETA_SIDS", "decompose", "finished",
           "guarded_run", "guarded_runs", "outcome", "summarize"]

#: The horizontal internal force the thesis reports for R5 (steady, no feedback), R11 and R13 (K_int 3), N.
THESIS_F_INT_N = 40.0
#: Initial friction estimates σ̂0(0)/σ0 = σ̂1(0)/σ1 = σ̂12(0)/σ12 of the region study.
FRICTION_SCALES: tuple[float, ...] = tuple(round(0.5 + 0.1 * k, 2) for k in range(11))
#: Initial robot-parameter estimates θ̂(0)/θ of the second region axis (friction at the shipped 1.5×).
THETA_SCALES: tuple[float, ...] = (0.5, 0.75, 1.0, 1.25, 1.5)
#: Step budget of a study run (dopri5 steps per simulated second): a normal run of these scenarios takes
#: about 1000 (h_max = 1 ms), so a run that reaches ten times that has a collapsed step size ("stalled").
STEPS_PER_S = 10_000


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
        f_int: np.ndarray = scale * internal_part(res.config, pose, A, np.reshape(v, (n, 3)))
        return f_int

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
    """``sc`` with the adaptive step budget ``steps_per_s`` × duration (unless it sets its own)."""
    sim = sc.to_dict()["simulation"]
    if sim.get("integrator") not in ("dopri5", "tsit5") or "max_steps" in sim:
        return sc
    return sc.with_changes({"simulation.max_steps": int(steps_per_s * float(sim["duration"]))})


def guarded_runs(tasks: Sequence[tuple[Scenario | str, Mapping[str, Any] | None]],
                 steps_per_s: float = STEPS_PER_S) -> list[dict[str, Any]]:
    """:func:`summarize` of each (scenario, dotted changes) task, in the order of ``tasks``.

    Each dopri5 or tsit5 run gets the step budget ``simulation.max_steps`` = ``steps_per_s`` × duration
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


# =========================================================================== the experiments' settings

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


#: Fixed step (s) of the RK4 reruns of stalled runs.
RK4_DT = 2e-5
