"""Derived channels, metrics and summary of a rig result (thesis Ch. 8; see :mod:`cohydra.rig`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._common import fmt as _fmt
from ._common import json_safe as _json_safe
from ._metrics import by_prefix, core_metrics, estimate_lines, final_estimates, friction_estimate_of, tail_mask, timing_line
from .rig_config import START_TRANSIENT, RigConfig, nominal_values

if TYPE_CHECKING:  # pragma: no cover
    from .result import SimResult

__all__ = ["rig_metrics", "rig_summary"]


# --------------------------------------------------------------------------- metrics


def _stats_mm(e: np.ndarray) -> dict[str, float]:
    a = np.abs(e) * 1e3
    return {"max_position_error_mm": float(np.max(a)), "rms_position_error_mm": float(np.sqrt(np.mean(a**2)))}


#: The core's error statistics a rig result reports (the rig moves along x only: |e| = |e_x|).
_LINE_STATS = ("max_position_error_mm", "rms_position_error_mm")


def _pick(values: Mapping[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    return {k: values[k] for k in keys}


def rig_metrics(channels: Mapping[str, np.ndarray], cfg: RigConfig, reference: Mapping[str, Any] | None,
                wall_time: float | None, nominal: RigConfig | None = None,
                raw: Sequence[tuple[str, float]] | None = None) -> dict[str, Any]:
    """Scalar metrics of a rig run (JSON-safe; see :meth:`cohydra.SimResult.metrics`).

    Keys: ``duration``, ``samples``; ``error`` (max/RMS |e_x| in mm over the run),
    ``error_after_start`` (the same for t > 0.5 s: the first half second is the start from
    rest with the estimates' initial errors), ``segments`` (per reference segment, with
    ``steady_position_error_mm``, the mean |e| over its last 10 %), ``steady_state``,
    ``max_abs_error``/``rms_error``/``final_abs_error`` ({x, y, psi}, m — y and ψ are 0 on the line);
    ``internal_force_N`` ({min, max, mean, range, max_abs, steady} of the spring tension, steady =
    mean over the last 10 %), ``load_cell_N`` (the same of the load-cell reading),
    ``steady_internal_force_N`` and ``max_abs_internal_force_N`` (scalars); ``load_cell_N`` is of the raw
    reading F_c¹ (≈ −F_int); ``peak_abs_u`` (V),
    ``saturation_time`` (s with any |u| ≥ u_max); ``p_min``/``p_max`` (chamber pressures, Pa),
    ``supply_pressure_Pa`` ({min, max, mean} of the true supply), ``supply_variation`` (its
    [min, max] relative to the nominal − 1); DSC runs: ``theta_hat_ratio_final``
    (θ̂/θ for (m_rod1, m_rod2, m_o, σ12, σ12)), ``phi_hat_ratio_final`` (2 × 2), ``sigma0_hat_ratio_final``,
    ``sigma1_hat_ratio_final`` with ``*_range``, ``friction_estimate`` (per cylinder: ``rms_F_fc_N``,
    ``rms_error_N``, ``relative_rms_error``, ``correlation``); ``wall_time``, ``real_time_factor``.

    The keys the planar results share (duration, samples, the errors over the run, per segment and
    in the steady state, peak input, saturation time, chamber pressures, real-time factor) come from
    the core (:func:`cohydra._metrics.core_metrics`; ``raw``: the values returned with the run); ``error_after_start``, the force statistics,
    the supply pressure, ``peak_abs_u_per_valve`` and the estimate ratios are computed here, their
    only implementation.
    """

    t = np.asarray(channels["t"], dtype=np.float64)
    if t.size == 0:
        return {"duration": 0.0, "samples": 0}
    values, segments = core_metrics(channels, float(cfg["hydraulics"]["u_max"]), reference, wall_time, raw)
    out: dict[str, Any] = {"duration": values["duration"], "samples": int(values["samples"])}
    tail = tail_mask(t)
    if "e" in channels:
        e = np.asarray(channels["e"], dtype=np.float64).reshape(t.size, -1)[:, 0]
        for key in ("max_abs_error", "rms_error", "final_abs_error"):
            out[key] = by_prefix(values, key)
        out["error"] = _pick(by_prefix(values, "error"), _LINE_STATS)
        late = t > START_TRANSIENT
        if np.any(late):
            out["error_after_start"] = {"t0": START_TRANSIENT, **_stats_mm(e[late])}
        out["steady_state"] = _pick(by_prefix(values, "steady_state"), ("position_error_mm", "max_position_error_mm"))
        if reference is not None:
            out["segments"] = [_pick(seg, ("label", "t0", "t1", *_LINE_STATS, "steady_position_error_mm"))
                               for seg in segments]

    def _force_stats(f: np.ndarray) -> dict[str, float]:
        return {"min": float(np.min(f)), "max": float(np.max(f)), "mean": float(np.mean(f)),
                "range": float(np.max(f) - np.min(f)), "max_abs": float(np.max(np.abs(f))),
                "steady": float(np.mean(f[tail]))}

    if "F_int" in channels:
        f = np.asarray(channels["F_int"], dtype=np.float64).reshape(t.size, -1)[:, 0]
        out["internal_force_N"] = _force_stats(f)
        out["steady_internal_force_N"] = out["internal_force_N"]["steady"]
        out["max_abs_internal_force_N"] = values["max_abs_internal_force.fx"]
    if "load_cell" in channels:
        out["load_cell_N"] = _force_stats(np.asarray(channels["load_cell"], dtype=np.float64).ravel())
    if "u" in channels:
        u = np.abs(np.asarray(channels["u"], dtype=np.float64)).reshape(t.size, -1)
        out["peak_abs_u"] = values["peak_abs_u"]
        out["peak_abs_u_per_valve"] = [float(v) for v in np.max(u, axis=0)]
        out["saturation_time"] = values["saturation_time"]
    if "p_in" in channels or "p_out" in channels:
        out["p_min"], out["p_max"] = values["p_min"], values["p_max"]
    if "p_s_true" in channels:
        ps = np.asarray(channels["p_s_true"], dtype=np.float64)
        p0 = float(cfg["hydraulics"]["supply_pressure"])
        out["supply_pressure_Pa"] = {"min": float(ps.min()), "max": float(ps.max()), "mean": float(ps.mean())}
        out["supply_variation"] = [float(ps.min() / p0 - 1.0), float(ps.max() / p0 - 1.0)]
    nom = nominal_values(nominal or cfg)
    out.update(final_estimates(channels, {f"{k}_hat": nom[k] for k in ("theta", "phi", "sigma0", "sigma1")}))
    friction = friction_estimate_of(values)
    if friction is not None:
        out["friction_estimate"] = friction
    if wall_time is not None:
        out["wall_time"] = float(wall_time)
        out["real_time_factor"] = values["real_time_factor"]
    safe: dict[str, Any] = _json_safe(out)
    return safe


def rig_summary(res: SimResult) -> str:
    """A short report of a rig run's metrics."""

    m = res.metrics
    sc = res.info.get("scenario") or {}
    ctrl = res.info.get("controller", {})
    loop = res.info.get("rig", {})
    lines = [f"cohydra rig run {sc.get('id', '')}: {sc.get('title', '')}".rstrip()]
    h = res.config["hydraulics"]
    lines.append(f"  rig {res.config.name!r}: {ctrl.get('type', '?')} controller, sampled "
                 f"{res.info.get('options', {}).get('period', 1e-3) * 1e3:g} ms, network delay "
                 f"{loop.get('network_delay', '?')} sample(s), sensor seed {loop.get('sensors', {}).get('seed', '?')}, "
                 f"valve lag {'on' if h['valve_lag'] else 'off'}, object {'rigid' if res.config['object']['rigid'] else 'spring'}")
    ref = res.reference
    if ref is not None and ref.get("type") == "travel":
        lines.append(f"  reference: travel {ref['travel']:g} m at {ref['frequency']:g} Hz, {ref['periods']:g} periods")
    lines.append(timing_line(m, len(res), ".3g"))
    if "error" in m:
        lines.append(f"  position error: max {_fmt(m['error']['max_position_error_mm'])} mm, "
                     f"rms {_fmt(m['error']['rms_position_error_mm'])} mm")
    if "error_after_start" in m:
        lines.append(f"  after {START_TRANSIENT:g} s: max {_fmt(m['error_after_start']['max_position_error_mm'])} mm, "
                     f"rms {_fmt(m['error_after_start']['rms_position_error_mm'])} mm")
    for seg in m.get("segments", []):
        lines.append(f"  {seg['label']:<10} [{seg['t0']:6.2f}, {seg['t1']:6.2f}] s: max |e| "
                     f"{_fmt(seg['max_position_error_mm'])} mm (rms {_fmt(seg['rms_position_error_mm'])}), "
                     f"end {_fmt(seg['steady_position_error_mm'])} mm")
    if "internal_force_N" in m:
        f = m["internal_force_N"]
        lines.append(f"  internal force (spring): [{_fmt(f['min'])}, {_fmt(f['max'])}] N, mean {_fmt(f['mean'])} N, "
                     f"last 10 % {_fmt(f['steady'])} N")
    if "peak_abs_u" in m:
        lines.append(f"  peak |u| = {_fmt(m['peak_abs_u'])} V, saturated for {_fmt(m['saturation_time'])} s")
    if "supply_pressure_Pa" in m:
        p = m["supply_pressure_Pa"]
        lo, hi = m["supply_variation"]
        lines.append(f"  supply pressure (true) in [{_fmt(p['min'], 1e-6)}, {_fmt(p['max'], 1e-6)}] MPa "
                     f"({_fmt(lo, 100)} % … {_fmt(hi, 100)} % of nominal)")
    if "p_min" in m:
        lines.append(f"  chamber pressures in [{_fmt(m['p_min'], 1e-6)}, {_fmt(m['p_max'], 1e-6)}] MPa")
    lines += estimate_lines(m, (("theta_hat_ratio_range", "θ̂/θ"), ("phi_hat_ratio_range", "φ̂/φ"),
                                ("sigma0_hat_ratio_range", "σ̂0/σ0"), ("sigma1_hat_ratio_range", "σ̂1/σ1")))
    return "\n".join(lines)
