"""Derived channels, metrics and summary of a rig result (thesis Ch. 8; see :mod:`cohydra.rig`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ._common import by_name as _by_name
from ._common import fmt as _fmt
from ._common import json_safe as _json_safe
from ._metrics import _tail, reference_segments
from .rig_config import START_TRANSIENT, RigConfig, nominal_values
from .rig_config import stribeck as _stribeck

if TYPE_CHECKING:  # pragma: no cover
    from .result import SimResult

__all__ = ["rig_channels", "rig_metrics", "rig_summary"]


def rig_channels(channels: Mapping[str, np.ndarray], cfg: RigConfig, nominal: RigConfig | None
                 ) -> dict[str, np.ndarray]:
    """``F_fc_hat`` = σ̂0 ẑ0 − σ̂1 (|ẋ|/g_nom) ẑ1 (6.11), the DSC's estimate of the dry-friction part of
    LuGre per cylinder (N), with ẋ the piston speeds workstation 1's controller used
    (``xdot_piston_ws1_*``, when recorded; else ``xdot_piston``). ``xdot_piston`` and the plant's
    ``F_fc`` are recorded by the core. Empty without the DSC's friction states."""
    if not all(k in channels for k in ("sigma0_hat", "sigma1_hat", "z0_hat", "z1_hat", "z", "xdot_piston")):
        return {}
    nfr = (nominal or cfg).to_dict()["friction"]
    # the estimate with the piston speeds the controller used (workstation 1's measured ones) where
    # recorded: with the true speeds a 50 Hz-filtered controller's F̂_fc is misreported many times over
    # in the bursts (the true speed reaches 0.76 m/s where the filtered one is 0.1 m/s)
    vm = np.asarray(channels["xdot_piston"], dtype=np.float64)
    if "xdot_piston_ws1_1" in channels and "xdot_piston_ws1_2" in channels:
        vm = np.column_stack([np.asarray(channels["xdot_piston_ws1_1"], dtype=np.float64),
                              np.asarray(channels["xdot_piston_ws1_2"], dtype=np.float64)])
    rate = np.abs(vm) * float(nfr["sigma0"]) / _stribeck(nfr, vm)
    est = (np.asarray(channels["sigma0_hat"]) * np.asarray(channels["z0_hat"])
           - np.asarray(channels["sigma1_hat"]) * rate * np.asarray(channels["z1_hat"]))
    return {"F_fc_hat": est} if est.shape == np.shape(channels["z"]) else {}


# --------------------------------------------------------------------------- metrics


def _stats_mm(e: np.ndarray) -> dict[str, float]:
    a = np.abs(e) * 1e3
    return {"max_position_error_mm": float(np.max(a)), "rms_position_error_mm": float(np.sqrt(np.mean(a**2)))}


def rig_metrics(channels: Mapping[str, np.ndarray], cfg: RigConfig, reference: Mapping[str, Any] | None,
                wall_time: float | None, nominal: RigConfig | None = None) -> dict[str, Any]:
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
    """

    t = np.asarray(channels["t"], dtype=np.float64)
    out: dict[str, Any] = {"duration": float(t[-1] - t[0]) if t.size else 0.0, "samples": int(t.size)}
    if t.size == 0:
        return _json_safe(out)
    sim_time = out["duration"]
    t_end = float(t[-1])
    tail = _tail(t, float(t[0]), t_end)
    if "e" in channels:
        e3 = np.asarray(channels["e"], dtype=np.float64).reshape(t.size, -1)
        e = e3[:, 0]
        out["max_abs_error"] = _by_name(("x", "y", "psi"), np.max(np.abs(e3), axis=0))
        out["rms_error"] = _by_name(("x", "y", "psi"), np.sqrt(np.mean(e3**2, axis=0)))
        out["final_abs_error"] = _by_name(("x", "y", "psi"), np.abs(e3[-1]))
        out["error"] = _stats_mm(e)
        late = t > START_TRANSIENT
        if np.any(late):
            out["error_after_start"] = {"t0": START_TRANSIENT, **_stats_mm(e[late])}
        out["steady_state"] = {"position_error_mm": float(np.mean(np.abs(e[tail])) * 1e3),
                               "max_position_error_mm": float(np.max(np.abs(e[tail])) * 1e3)}
        if reference is not None:
            segs = []
            for a, b, label in reference_segments(reference, t_end):
                mask = (t >= a) & ((t <= b) if b >= t_end else (t < b))
                if not np.any(mask):
                    continue
                end = _tail(t, a, b) & mask
                segs.append({"label": label, "t0": a, "t1": b, **_stats_mm(e[mask]),
                             "steady_position_error_mm": float(np.mean(np.abs(e[end])) * 1e3)})
            out["segments"] = segs

    def _force_stats(f: np.ndarray) -> dict[str, float]:
        return {"min": float(np.min(f)), "max": float(np.max(f)), "mean": float(np.mean(f)),
                "range": float(np.max(f) - np.min(f)), "max_abs": float(np.max(np.abs(f))),
                "steady": float(np.mean(f[tail]))}

    if "F_int" in channels:
        f = np.asarray(channels["F_int"], dtype=np.float64).reshape(t.size, -1)[:, 0]
        out["internal_force_N"] = _force_stats(f)
        out["steady_internal_force_N"] = out["internal_force_N"]["steady"]
        out["max_abs_internal_force_N"] = out["internal_force_N"]["max_abs"]
    if "load_cell" in channels:
        out["load_cell_N"] = _force_stats(np.asarray(channels["load_cell"], dtype=np.float64).ravel())
    if "u" in channels:
        u = np.abs(np.asarray(channels["u"], dtype=np.float64)).reshape(t.size, -1)
        u_max = float(cfg["hydraulics"]["u_max"])
        out["peak_abs_u"] = float(np.max(u)) if u.size else 0.0
        out["peak_abs_u_per_valve"] = [float(v) for v in np.max(u, axis=0)]
        saturated = np.any(u >= u_max - 1e-9, axis=1)
        out["saturation_time"] = float(np.sum(np.diff(t) * saturated[:-1])) if t.size > 1 else 0.0
    pressures = [np.asarray(channels[k], dtype=np.float64) for k in ("p_in", "p_out") if k in channels]
    if pressures:
        out["p_min"] = float(min(np.min(p) for p in pressures))
        out["p_max"] = float(max(np.max(p) for p in pressures))
    if "p_s_true" in channels:
        ps = np.asarray(channels["p_s_true"], dtype=np.float64)
        p0 = float(cfg["hydraulics"]["supply_pressure"])
        out["supply_pressure_Pa"] = {"min": float(ps.min()), "max": float(ps.max()), "mean": float(ps.mean())}
        out["supply_variation"] = [float(ps.min() / p0 - 1.0), float(ps.max() / p0 - 1.0)]
    out.update(_estimate_metrics(channels, nominal or cfg))
    if wall_time is not None:
        out["wall_time"] = float(wall_time)
        out["real_time_factor"] = sim_time / wall_time if wall_time > 0 else float("inf")
    return _json_safe(out)


def _estimate_metrics(channels: Mapping[str, np.ndarray], nominal: RigConfig) -> dict[str, Any]:
    out: dict[str, Any] = {}
    nom = nominal_values(nominal)
    for name, key in (("theta_hat", "theta"), ("phi_hat", "phi"), ("sigma0_hat", "sigma0"), ("sigma1_hat", "sigma1")):
        if name in channels:
            est = np.asarray(channels[name])[-1]
            if est.shape == nom[key].shape:
                ratio = est / nom[key]
                out[f"{name}_ratio_final"] = ratio.tolist()
                out[f"{name}_ratio_range"] = [float(np.min(ratio)), float(np.max(ratio))]
    if "F_fc" in channels and "F_fc_hat" in channels:
        f, fh = np.asarray(channels["F_fc"]), np.asarray(channels["F_fc_hat"])
        rms = np.sqrt(np.mean(f**2, axis=0))
        err = np.sqrt(np.mean((fh - f) ** 2, axis=0))
        out["friction_estimate"] = {
            "rms_F_fc_N": rms.tolist(), "rms_error_N": err.tolist(),
            "relative_rms_error": (err / np.where(rms > 0, rms, np.nan)).tolist(),
            "correlation": [float(np.corrcoef(f[:, c], fh[:, c])[0, 1]) if np.std(f[:, c]) > 0 and np.std(fh[:, c]) > 0
                            else float("nan") for c in range(f.shape[1])],
        }
    return out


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
    timing = f"  simulated {m['duration']:.3f} s in {len(res)} samples"
    if m.get("wall_time") is not None:
        rtf = m.get("real_time_factor")
        timing += f"; wall time {m['wall_time']:.3f} s" + (f" ({rtf:.3g}x real time)" if rtf else "")
    lines.append(timing)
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
    for key, label in (("theta_hat_ratio_range", "θ̂/θ"), ("phi_hat_ratio_range", "φ̂/φ"),
                       ("sigma0_hat_ratio_range", "σ̂0/σ0"), ("sigma1_hat_ratio_range", "σ̂1/σ1")):
        if key in m:
            lo, hi = m[key]
            lines.append(f"  final {label} in [{_fmt(lo)}, {_fmt(hi)}]")
    if "friction_estimate" in m:
        rel = [v for v in m["friction_estimate"]["relative_rms_error"] if v is not None]
        if rel:
            lines.append(f"  dry-friction estimate: rms |F̂_fc − F_fc| / rms F_fc in [{_fmt(min(rel))}, {_fmt(max(rel))}]")
    if m.get("stopped"):
        lines.append(f"  STOPPED EARLY at t = {_fmt(m['stopped'].get('t'))} s: {m['stopped'].get('reason')}")
    return "\n".join(lines)
