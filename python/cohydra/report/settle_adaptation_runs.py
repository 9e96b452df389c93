"""The runs of the R15 sampled-data study (:mod:`cohydra.report.settle_adaptation`): each control rate with and
without adaptation (:func:`sweep`, :func:`study`) and the explanation runs that freeze the estimates at the
values the adaptive runs reached (:func:`explain`)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..result import SimResult
from ..scenario import Scenario, load_scenario, run
from .format import num

__all__ = ["AT_BOUND", "EXACT", "RATES_HZ", "SEGMENT_LABELS", "at_time", "estimate_blocks", "explain", "sampled_run",
           "short_name", "study", "study_row", "sweep"]

#: Control rates (Hz).
RATES_HZ: tuple[float, ...] = (1000.0, 2000.0, 5000.0, 10000.0, 20000.0)
#: Exact, non-adapting estimates: adaptation off, every initial estimate at its nominal (= the plant's) value.
EXACT: dict[str, Any] = {"controller.adapt": False, "controller.theta_hat0_scale_robot": 1.0,
                         "controller.theta_hat0_scale_object": 1.0, "controller.friction_hat0_scale": 1.0,
                         "controller.phi_hat0_scale": 1.0}
#: The segments of R15 the study reports.
SEGMENT_LABELS = ("start transient", "0.2 Hz", "1 Hz")
#: Relative distance from a bound within which an estimate counts as at the bound.
AT_BOUND = 1e-3
#: The rate of the explanation runs (Hz).
_EXPLAIN_RATE = 1000.0


def sampled_run(base: Scenario, rate: float, method: str = "euler") -> SimResult:
    """``base`` sampled at ``rate`` (ZOH on U), plant by dopri5 with h_max = period, recorded every 1 ms."""
    period = 1.0 / rate
    sc = base.with_changes({"simulation.mode": "sampled", "simulation.period": period,
                            "simulation.integrator": "dopri5", "simulation.h_max": period,
                            "simulation.xc_method": method,
                            "simulation.record_every": max(1, round(1e-3 / period))})
    return run(sc, progress=False)


def study_row(label: str, res: SimResult, wall: float) -> dict[str, Any]:
    """Per-segment max / RMS / amplitude (max over the last full period) of ‖(e_x, e_y)‖ (mm)."""
    m = res.metrics
    row: dict[str, Any] = {"label": label, "peak_abs_u": m["peak_abs_u"], "sat": m["saturation_time"],
                           "wall": wall, "stopped": m.get("stopped"), "segments": {}}
    for s in m["segments"]:
        row["segments"][s["label"]] = {"max": s["max_position_error_mm"], "rms": s["rms_position_error_mm"],
                                       "amp": s.get("amplitude_position_error_mm")}
    return row


def sweep(base: Scenario, rates_hz: Sequence[float] = RATES_HZ, methods: Sequence[str] = ("euler",),
          keep: bool = False) -> dict[str, Any]:
    """``base`` in continuous mode and sampled at each rate with each ``xc_method``.

    Returns ``{"continuous": row, "sampled": {method: [row per rate]}, "rates": [...]}``; with
    ``keep`` also ``"runs": {"continuous": res, rate: res}`` (first method) for the explanation.
    """
    t0 = time.perf_counter()
    cont = run(base, progress=False)
    out: dict[str, Any] = {"continuous": study_row("continuous", cont, time.perf_counter() - t0),
                           "sampled": {}, "rates": list(rates_hz)}
    runs: dict[Any, SimResult] = {"continuous": cont}
    for k, method in enumerate(methods):
        rows = []
        for rate in rates_hz:
            t0 = time.perf_counter()
            res = sampled_run(base, rate, method)
            rows.append(study_row(f"{rate / 1e3:g} kHz", res, time.perf_counter() - t0))
            if k == 0 and rate == _EXPLAIN_RATE:
                runs[rate] = res
        out["sampled"][method] = rows
    if keep:
        out["runs"] = runs
    return out


def estimate_blocks(names: Sequence[str]) -> list[tuple[int, str, str]]:
    """(index, block, readable name) of every parameter estimate among the controller-state names.

    Blocks: ``robot`` (θ̂ of the robots' inertial parameters), ``object`` (m_o, I_o), ``sigma12``,
    ``phi``, ``sigma0``, ``sigma1``; cylinder k is robot k // 3, link k % 3 + 1. Observers (ẑ0,
    ẑ1) and the filter F^d are not estimates and are left out.
    """
    n_s12 = sum(1 for s in names if s.startswith("sigma0_hat["))
    n_theta = sum(1 for s in names if s.startswith("theta_hat["))
    n_rob = n_theta - 2 - n_s12
    out = []
    for j, s in enumerate(names):
        if s.startswith("theta_hat["):
            k = int(s[10:-1])
            if k < n_rob:
                out.append((j, "robot", f"θ̂ robot {k // 8 + 1}[{k % 8}]"))
            elif k < n_rob + 2:
                out.append((j, "object", "m̂_o" if k == n_rob else "Î_o"))
            else:
                c = k - n_rob - 2
                out.append((j, "sigma12", f"σ̂12 robot {c // 3 + 1} link {c % 3 + 1}"))
        elif s.startswith("phi_hat["):
            cyl, w = s[8:-1].split(",")
            out.append((j, "phi", f"φ̂{int(w) + 1} cyl {cyl}"))
        elif s.startswith(("sigma0_hat[", "sigma1_hat[")):
            c = int(s.split("[")[1][:-1])
            out.append((j, s[:6], f"σ̂{s[5]} robot {c // 3 + 1} link {c % 3 + 1}"))
    return out


def short_name(name: str) -> str:
    """``"σ̂12 robot 1 link 1"`` → ``"robot 1 link 1"``."""
    return name.split(" ", 1)[1]


def at_time(res: SimResult, t: float, cols: Sequence[int]) -> np.ndarray:
    i = min(int(np.searchsorted(res.t, t - 1e-9)), len(res.t) - 1)
    return np.asarray(res["xc"][i, list(cols)], dtype=float)


def _amp(res: SimResult) -> dict[str, float]:
    return {s["label"]: (s.get("amplitude_position_error_mm") if s.get("amplitude_position_error_mm") is not None
                         else s["max_position_error_mm"]) for s in res.metrics["segments"]}


def explain(base: Scenario, exact_cont: SimResult, adaptive_runs: dict[Any, SimResult],
            rate: float = _EXPLAIN_RATE) -> dict[str, Any]:
    """Where the adaptive estimates go, and frozen-estimate runs in continuous mode and at ``rate``.

    The nominal values are the exact run's initial estimates; the bounds are the scenario's
    ``bound_lower_scale`` / ``bound_upper_scale`` × nominal. The estimates are frozen at
    ``t_freeze`` = the start of the last 1 Hz period (the amplitude's window).
    """
    names = list(exact_cont.xc_names)
    blocks = estimate_blocks(names)
    cols = [j for j, _, _ in blocks]
    nominal = np.asarray(exact_cont["xc"][0, cols], dtype=float)
    ctrl = base.controller
    lo_s, hi_s = float(ctrl.get("bound_lower_scale", 0.1)), float(ctrl.get("bound_upper_scale", 10.0))
    ref = base.to_dict()["reference"]
    t_end = float(exact_cont.t[-1])
    t_freeze = t_end - 1.0 / float(ref["frequencies"][-1])
    t_1hz = t_end - float(ref["periods"][-1]) / float(ref["frequencies"][-1])
    drift: dict[str | float, Any] = {}  # by run: "continuous" or a sampling rate
    for key, res in adaptive_runs.items():
        ratio = np.asarray(res["xc"][:, cols], dtype=float) / nominal
        # at a bound: within 0.1 % of it (the projection holds an estimate exactly at the bound; a
        # tolerance keeps an estimate that has just left it counted)
        at_hi = np.isclose(ratio, hi_s, rtol=AT_BOUND)
        at_lo = np.isclose(ratio, lo_s, rtol=AT_BOUND)
        w = res.t >= t_1hz
        drift[key] = {
            "t": np.asarray(res.t)[::10], "ratio": ratio[::10],
            "freeze": at_time(res, t_freeze, cols),
            "at_bound_end": [(blocks[i][2], "upper" if at_hi[-1, i] else "lower")
                             for i in range(len(cols)) if at_hi[-1, i] or at_lo[-1, i]],
            "frac_at_bound_1hz": (at_hi[w] | at_lo[w]).mean(axis=0),
            "ratio_1hz_start": ratio[int(np.argmax(w))], "ratio_end": ratio[-1],
            "first_bound_t": {blocks[i][2]: float(res.t[int(np.argmax(at_hi[:, i] | at_lo[:, i]))])
                              for i in range(len(cols)) if (at_hi[:, i] | at_lo[:, i]).any()},
        }
    s12 = [i for i, (_, b, _) in enumerate(blocks) if b == "sigma12"]
    f_cont, f_rate = drift["continuous"]["freeze"], drift[rate]["freeze"]
    # the σ̂12 whose frozen value separates the two adaptive runs: at the upper bound in the sampled
    # run's freeze and not in the continuous run's
    diff12 = [i for i in s12 if np.isclose(f_rate[i] / nominal[i], hi_s, rtol=AT_BOUND)
              and not np.isclose(f_cont[i] / nominal[i], hi_s, rtol=AT_BOUND)]
    e_diff12 = nominal.copy()
    e_diff12[diff12] = f_rate[diff12]
    rate_no12 = f_rate.copy()
    rate_no12[s12] = nominal[s12]
    cases = [
        ("exact", "exact (= case a)", nominal),
        ("diff12", "exact, except σ̂12 of " + ", ".join(short_name(blocks[i][2]) for i in diff12)
         + f" at the {rate / 1e3:g} kHz run's value (upper bound)", e_diff12),
        ("cont", f"frozen at the continuous adaptive run's values at t = {num(t_freeze, 3)} s", f_cont),
        ("rate", f"frozen at the {rate / 1e3:g} kHz adaptive run's values at t = {num(t_freeze, 3)} s", f_rate),
        ("rate_no12", f"the {rate / 1e3:g} kHz run's values with every σ̂12 exact", rate_no12),
    ]
    frozen = []
    for key, label, est in cases:
        sc = base.with_changes({"controller.adapt": False, "controller.estimates_hat0": [float(v) for v in est]})
        rc = run(sc, progress=False) if key != "exact" else exact_cont
        rs = sampled_run(sc, rate)
        frozen.append({"key": key, "label": label, "continuous": _amp(rc), "sampled": _amp(rs)})
    return {"names": [b[2] for b in blocks], "blocks": [b[1] for b in blocks], "nominal": nominal,
            "bounds": (lo_s, hi_s), "t_freeze": t_freeze, "t_1hz": t_1hz, "drift": drift, "frozen": frozen,
            "rate": rate, "diff12": [blocks[i][2] for i in diff12],
            "adaptive": {k: _amp(r) for k, r in adaptive_runs.items()}}


def study(sid: str = "R15", rates_hz: Sequence[float] = RATES_HZ) -> dict[str, Any]:
    """Both rate sweeps (forward-Euler controller states), RK4 controller states at 1 kHz for both
    cases, and :func:`explain`."""
    base = load_scenario(sid).with_changes({"simulation.record_every": 1})
    exact_base = base.with_changes(EXACT)
    out: dict[str, Any] = {"rates": list(rates_hz)}
    out["exact"] = sweep(exact_base, rates_hz, keep=True)
    out["adaptive"] = sweep(base, rates_hz, keep=True)
    out["rk4"] = {case: study_row("1 kHz", sampled_run(b, _EXPLAIN_RATE, "rk4"), 0.0)
                  for case, b in (("exact", exact_base), ("adaptive", base))}
    out["explain"] = explain(base, out["exact"]["runs"]["continuous"], out["adaptive"]["runs"])
    for case in ("exact", "adaptive"):
        out[case].pop("runs")
    return out
