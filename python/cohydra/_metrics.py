"""Metrics of a run: the core's values arranged as :attr:`cohydra.SimResult.metrics`, and what only Python computes.

The error, segment, steady-state, internal-force, lift, input, pressure and dry-friction estimate
(``friction_estimate``) metrics are computed by the core (``cohydra_core::sim::metrics``, one call per
run: :func:`core_metrics`); :func:`run_metrics` arranges them in the nested dicts of a planar result.
Computed here, as their only implementation: the final-estimate ratios against the true parameters
(ĝ_o, Ĝ_E, φ̂, θ̂, σ̂0, σ̂1), the observer error, the α ratio of the configuration and a sine
segment's ``amplitude_position_error_mm``. All values are JSON-safe; units are in the key names
(``_mm``, ``_mrad``, ``_N``) or documented in :meth:`SimResult.metrics`.
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ._common import fmt, json_safe
from . import _native
from ._native import lugre_stribeck, pure
from .config import Config

__all__ = [
    "controller_channel_bases",
    "controller_channels",
    "n_cylinders",
    "reference_segments",
    "add_ratio",
    "core_metrics",
    "timing_line",
    "estimate_lines",
    "final_estimates",
    "friction_estimate_of",
    "by_prefix",
    "tail_mask",
    "run_metrics",
    "stribeck",
    "true_friction",
    "true_phi",
    "true_theta",
    "weight",
]

_XC_NAME = re.compile(r"^([A-Za-z_]\w*)\[(\d+)(?:,(\d+))?\]$")
_HZ_LABEL = re.compile(r"^([0-9.]+) Hz")


# --------------------------------------------------------------------------- true values


def _peek(config: Config, key: str) -> Any:
    """``config[key]`` without the copy (read-only use here); a plain mapping is read as it is."""
    return config._peek(key) if hasattr(config, "_peek") else config[key]


def weight(config: Config) -> float:
    """The payload's weight m g (N)."""
    return float(_peek(config, "object")["mass"]) * float(_peek(config, "gravity"))


def true_phi(config: Config) -> np.ndarray:
    """φ = (β K K_sp, β) per cylinder, shape (n_c, 2) (SPEC §4)."""
    rows = [(a["bulk_modulus"] * a["valve_gain"] * a["spool_gain"], a["bulk_modulus"])
            for r in _peek(config, "robots") for a in r["actuators"]]
    return np.asarray(rows, dtype=np.float64).reshape(-1, 2)


def n_cylinders(config: Config) -> int:
    """Number of cylinders (valve inputs) of a configuration."""
    return sum(len(r["actuators"]) for r in _peek(config, "robots"))


def true_theta(config: Config, sigma12: bool = False) -> np.ndarray:
    """θ in the SPEC §4 order: per robot (I1+m1a1², I2+m2a2², I3+m3a3², m2, m3, m1a1, m2a2, m3a3), then (m_o, I_o).

    With ``sigma12`` (the controllers of Ch. 6–7, whose θ has one more entry per cylinder) the
    combined viscous coefficient σ12 = σ1 + σ2 of every cylinder follows (:func:`true_friction`).
    """
    out: list[float] = []
    for r in _peek(config, "robots"):
        m, inertia, a = (np.asarray(r[k], dtype=np.float64) for k in ("link_masses", "link_inertias", "link_com"))
        out += list(inertia + m * a**2) + [m[1], m[2]] + list(m * a)
    out += [float(_peek(config, "object")["mass"]), float(_peek(config, "object")["inertia"])]
    if sigma12:
        out += list(true_friction(config)["sigma12"])
    return np.asarray(out)


def true_friction(config: Config) -> dict[str, np.ndarray]:
    """The plant's friction parameters per cylinder: ``sigma0`` (N/m), ``sigma1``, ``sigma12`` (N s/m).

    σ12 = σ1 + σ2 is the viscous part J_a[σ12]J_aᵀẊ that joins θ in Ch. 6 (6.4). A viscous-only
    plant (F_fr = k_damp ẋ) has σ0 = σ1 = 0 and σ12 = k_damp; a friction-free one all zeros.
    """
    f = _peek(config, "friction")
    n = n_cylinders(config)
    if f["model"] == "lugre":
        s0, s1, s12 = float(f["sigma0"]), float(f["sigma1"]), float(f["sigma1"]) + float(f["sigma2"])
    elif f["model"] == "viscous":
        s0, s1, s12 = 0.0, 0.0, float(f["k_damp"])
    else:
        s0 = s1 = s12 = 0.0
    return {"sigma0": np.full(n, s0), "sigma1": np.full(n, s1), "sigma12": np.full(n, s12)}


def stribeck(config: Config, v: np.ndarray) -> np.ndarray:
    """s(ẋ) = σ0 g(ẋ) = F_sl + (F_st − F_sl) exp(−(ẋ/ẋ_s)²) (N) of a LuGre configuration (2.33a)."""
    return lugre_stribeck(_peek(config, "friction"), v)


# --------------------------------------------------------------------------- controller states


@functools.lru_cache(maxsize=256)
def _xc_groups(names: tuple[str, ...]) -> tuple[tuple[str, tuple[int, ...], tuple[int, ...], tuple[int, ...]], ...]:
    """How controller states named ``base[i]`` / ``base[i,j]`` group: per base, the trailing shape,
    the flat positions and the ``xc`` columns (computed once per list of names; a study's runs share it)."""
    groups: dict[str, list[tuple[int, int | None, int]]] = {}
    for col, name in enumerate(names):
        match = _XC_NAME.match(name)
        if match:
            j = None if match.group(3) is None else int(match.group(3))
            groups.setdefault(match.group(1), []).append((int(match.group(2)), j, col))
    plan = []
    for base, entries in groups.items():
        if all(j is None for _, j, _ in entries):
            shape: tuple[int, ...] = (1 + max(i for i, _, _ in entries),)
            flat = tuple(i for i, _, _ in entries)
        elif all(j is not None for _, j, _ in entries):
            shape = (1 + max(i for i, _, _ in entries), 1 + max(int(j) for _, j, _ in entries if j is not None))
            flat = tuple(i * shape[1] + int(j) for i, j, _ in entries if j is not None)
        else:
            continue
        plan.append((base, shape, flat, tuple(col for _, _, col in entries)))
    return tuple(plan)


def controller_channel_bases(names: Sequence[str]) -> set[str]:
    """The channel names :func:`controller_channels` forms from these controller-state names."""
    return {base for base, _, _, _ in _xc_groups(tuple(str(n) for n in names))}


def controller_channels(xc: np.ndarray, names: list[str], taken: set[str]) -> dict[str, np.ndarray]:
    """Group controller states named ``base[i]`` / ``base[i,j]`` into arrays (nt, n) / (nt, n, m).

    ``g_hat[0..2]`` → ``g_hat`` (nt, 3); ``phi_hat[k,0..1]`` → ``phi_hat`` (nt, n_c, 2). Names that do
    not parse, or whose base collides with a name in ``taken``, are left in ``xc`` only; entries a
    name list does not give are NaN.
    """
    xc = np.asarray(xc, dtype=np.float64)
    if xc.ndim != 2 or xc.shape[1] != len(names):
        return {}
    out: dict[str, np.ndarray] = {}
    for base, shape, flat, cols in _xc_groups(tuple(str(n) for n in names)):
        if base in taken:
            continue
        size = int(np.prod(shape))
        if flat == tuple(range(size)) and cols == tuple(range(cols[0], cols[0] + size)):
            arr = xc[:, cols[0]:cols[0] + size]  # a complete group in order: a view, not a copy
        else:
            arr = np.full((xc.shape[0], size), np.nan)
            arr[:, list(flat)] = xc[:, list(cols)]
        out[base] = arr.reshape((xc.shape[0], *shape))
    return out


# --------------------------------------------------------------------------- segments


def reference_segments(ref: Mapping[str, Any], t_end: float) -> list[tuple[float, float, str]]:
    """Reporting intervals (t0, t1, label) of a reference over a run ending at ``t_end``, from the core.

    A single step is the whole run; steps are the step intervals (the last one up to ``t_end``);
    ptp: rest, motion, hold; sine: the start transient and one interval per frequency
    (``Reference::segments`` in the core, the same intervals the Monte-Carlo metrics use).
    """
    raw = pure("reference_segments", json.dumps(dict(ref)), float(t_end))
    out = []
    for a, b, label in raw:
        a, b = max(float(a), 0.0), min(float(b), t_end)
        if b > a:
            out.append((a, b, str(label)))
    return out


# --------------------------------------------------------------------------- metrics


def tail_mask(t: np.ndarray, fraction: float = 0.1) -> np.ndarray:
    """Mask of the samples in the last ``fraction`` of the run, the steady-state window of the core's metrics."""
    mask: np.ndarray = (t >= t[-1] - fraction * (t[-1] - t[0])) & (t <= t[-1])
    return mask


def core_metrics(channels: Mapping[str, np.ndarray], u_max: float, reference: Mapping[str, Any] | None,
                 wall_time: float | None, raw: Sequence[tuple[str, float]] | None = None
                 ) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """The core's scalar metrics of a run (``cohydra_core::sim::metrics``, their only implementation).

    ``raw``: the (name, value) pairs the core returned with the run (``metrics`` of the result dict,
    computed with the segments of ``reference``); without them, one call into the core with the
    channels ``t``, ``e``, ``F_int``, ``lift``, ``u``, ``p_in`` and ``p_out`` (a missing one is passed
    empty) and the reference's reporting segments (a loaded or hand-made result). Returns the flat
    values by name (``max_abs_error.x``, ``error.rms_position_error_mm``, ``steady_lift.0``, …; NaN
    where missing) and the segments in order, each a dict with ``label``, ``t0``, ``t1``, the error
    statistics and ``steady_position_error_mm``.
    """
    if raw is None:
        raw = _run_metrics(channels, u_max, reference, wall_time)
    values: dict[str, float] = {}
    segments: dict[str, dict[str, Any]] = {}
    for name, value in raw:
        if name.startswith("segments."):
            label, key = name[len("segments."):].rsplit(".", 1)  # labels may hold dots ("0.2 Hz")
            segments.setdefault(label, {"label": label})[key] = float(value)
        else:
            values[name] = float(value)
    return values, list(segments.values())


def _run_metrics(channels: Mapping[str, np.ndarray], u_max: float, reference: Mapping[str, Any] | None,
                 wall_time: float | None) -> list[tuple[str, float]]:
    """``_core.run_metrics`` of a result's channels (see :func:`core_metrics`)."""
    def flat(name: str) -> np.ndarray:
        if name not in channels:
            return np.empty(0)
        return np.ascontiguousarray(channels[name], dtype=np.float64).ravel()

    t = flat("t")
    segs = [] if reference is None or t.size == 0 else list(reference_segments(reference, float(t[-1])))
    both = "F_fc" in channels and "F_fc_hat" in channels
    return _native.ext.run_metrics(t, flat("e"), flat("F_int"), flat("lift"), flat("u"), flat("p_in"), flat("p_out"),
                                   float(u_max), segs, float("nan") if wall_time is None else float(wall_time),
                                   flat("F_fc") if both else None, flat("F_fc_hat") if both else None)


def by_prefix(values: Mapping[str, float], prefix: str) -> dict[str, float]:
    """The entries ``prefix.<key>`` of the core's flat metrics, as ``{key: value}`` in order."""
    head = prefix + "."
    return {k[len(head):]: v for k, v in values.items() if k.startswith(head)}


def run_metrics(channels: Mapping[str, np.ndarray], config: Config, reference: Mapping[str, Any] | None,
                wall_time: float | None, raw: Sequence[tuple[str, float]] | None = None) -> dict[str, Any]:
    """Scalar metrics of a planar run, JSON-safe (see :attr:`cohydra.SimResult.metrics`).

    Every error, segment, steady-state, internal-force, lift, input and pressure value comes from
    the core (:func:`core_metrics`); computed here, as their only implementation, are what the
    core does not know: the α ratio of the configuration, a sine segment's
    ``amplitude_position_error_mm`` and the final-estimate ratios (:func:`_estimate_metrics`).
    """
    t = np.asarray(channels["t"], dtype=np.float64)
    if t.size == 0:
        return {"duration": 0.0, "samples": 0}
    values, segments = core_metrics(channels, float(_peek(config, "hydraulics")["u_max"]), reference, wall_time, raw)
    out: dict[str, Any] = {"duration": values["duration"], "samples": int(values["samples"])}
    has_e, has_f, has_lift = "e" in channels, "F_int" in channels, "lift" in channels
    if has_e:
        for key in ("max_abs_error", "rms_error", "final_abs_error"):
            out[key] = by_prefix(values, key)
    if has_f:
        out["steady_internal_force"] = by_prefix(values, "steady_internal_force")
    if has_lift:
        out["final_lift"] = list(by_prefix(values, "final_lift").values())
    if "u" in channels:
        out["peak_abs_u"] = values["peak_abs_u"]
        out["saturation_time"] = values["saturation_time"]
    if "p_in" in channels or "p_out" in channels:
        out["p_min"], out["p_max"] = values["p_min"], values["p_max"]
    if wall_time is not None:
        out["wall_time"] = float(wall_time)
        out["real_time_factor"] = values["real_time_factor"]
    if has_e:
        out["error"] = by_prefix(values, "error")
        out["steady_state"] = by_prefix(values, "steady_state")
        if reference is not None:
            out["segments"] = [_with_amplitude(seg, t, np.asarray(channels["e"], dtype=np.float64))
                               for seg in segments]
    if has_f:
        out["steady_internal_force_N"] = list(out["steady_internal_force"].values())
        out["max_abs_internal_force_N"] = list(by_prefix(values, "max_abs_internal_force").values())
    if has_lift:
        steady_lift = list(by_prefix(values, "steady_lift").values())
        out["steady_lift_N"] = steady_lift
        if len(steady_lift) >= 2 and steady_lift[-1] != 0.0:
            out["lift_ratio"] = values["lift_ratio"]
            alphas = [float(r["alpha"]) for r in _peek(config, "robots")]
            out["alpha_ratio"] = alphas[0] / alphas[1]
    out.update(_estimate_metrics(channels, config))
    friction = friction_estimate_of(values)
    if friction is not None:
        out["friction_estimate"] = friction
    safe: dict[str, Any] = json_safe(out)
    return safe


def friction_estimate_of(values: Mapping[str, float]) -> dict[str, list[float]] | None:
    """The core's ``friction_estimate.<stat>.<k>`` values as ``{stat: [per cylinder]}`` (``rms_F_fc_N``,
    ``rms_error_N``, ``relative_rms_error``, ``correlation``: F̂_fc against F_fc), or None when the run
    has no estimate of the dry friction."""
    out: dict[str, list[float]] = {}
    for key, value in by_prefix(values, "friction_estimate").items():
        stat, _ = key.rsplit(".", 1)  # the core emits cylinder 0, 1, … in order
        out.setdefault(stat, []).append(value)
    return out or None


def add_ratio(out: dict[str, Any], name: str, est: np.ndarray, truth: np.ndarray) -> None:
    """Put ``<name>_ratio_final`` (est / truth) and ``<name>_ratio_range`` ([min, max] of it) into ``out``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = est / truth
    out[f"{name}_ratio_final"] = ratio.tolist()
    out[f"{name}_ratio_range"] = [float(np.min(ratio)), float(np.max(ratio))]


def final_estimates(channels: Mapping[str, np.ndarray], truths: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """The ratios (:func:`add_ratio`) of the last sample of every estimate channel named in ``truths`` to
    its true value (when the shapes match)."""
    out: dict[str, Any] = {}
    for name, truth in truths.items():
        if name in channels:
            est = np.asarray(channels[name])[-1]
            if est.shape == truth.shape:
                add_ratio(out, name, est, truth)
    return out


def timing_line(m: Mapping[str, Any], samples: int, rtf_format: str) -> str:
    """The summary line of a run's simulated and wall time (real-time factor formatted by ``rtf_format``)."""
    timing = f"  simulated {m['duration']:.3f} s in {samples} samples"
    if m.get("wall_time") is not None:
        rtf = m.get("real_time_factor")
        timing += f"; wall time {m['wall_time']:.3f} s" + (f" ({rtf:{rtf_format}}x real time)" if rtf else "")
    return timing


def estimate_lines(m: Mapping[str, Any], ranges: tuple[tuple[str, str], ...]) -> list[str]:
    """Summary lines of a run's metrics ``m``: the final-estimate ranges ``ranges`` ((key, label), in
    order), the dry-friction estimate and an early stop."""
    lines = []
    for key, label in ranges:
        if key in m:
            lo, hi = m[key]
            lines.append(f"  final {label} in [{fmt(lo)}, {fmt(hi)}]")
    if "friction_estimate" in m:
        rel = [v for v in m["friction_estimate"]["relative_rms_error"] if v is not None]
        if rel:
            lines.append(f"  dry-friction estimate: rms |F̂_fc − F_fc| / rms F_fc in [{fmt(min(rel))}, {fmt(max(rel))}]")
    if m.get("stopped"):
        lines.append(f"  STOPPED EARLY at t = {fmt(m['stopped'].get('t'))} s: {m['stopped'].get('reason')}")
    return lines


def _with_amplitude(seg: dict[str, Any], t: np.ndarray, e: np.ndarray) -> dict[str, Any]:
    """A sine segment (label ``"<f> Hz"``) with ``amplitude_position_error_mm``: the max of |e_xy| over
    its last full period (computed only here)."""
    hz = _HZ_LABEL.match(seg["label"])
    if hz and float(hz.group(1)) > 0:
        a, b = seg["t0"], seg["t1"]
        mask = (t >= a) & ((t <= b) if b >= t[-1] else (t < b)) & (t >= max(a, b - 1.0 / float(hz.group(1))))
        seg = {**seg, "amplitude_position_error_mm": float(np.max(np.hypot(e[mask, 0], e[mask, 1])) * 1e3)}
    return seg


def _estimate_metrics(channels: Mapping[str, np.ndarray], config: Config) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if "g_hat" in channels:
        g = np.asarray(channels["g_hat"])[-1]
        out["g_hat_final"] = [float(v) for v in g]
        out["weight_N"] = weight(config)
        out["g_hat_over_weight"] = float(g[1] / weight(config))
    if "G_E_hat" in channels:
        out["G_E_hat_final"] = [float(v) for v in np.asarray(channels["G_E_hat"])[-1]]
    if "phi_hat" in channels:
        phi = np.asarray(channels["phi_hat"])[-1]
        truth = true_phi(config)
        if phi.shape == truth.shape:
            add_ratio(out, "phi_hat", phi, truth)
    if "theta_hat" in channels:
        th = np.asarray(channels["theta_hat"])[-1]
        n_c = n_cylinders(config)
        truth = true_theta(config, sigma12=th.size == true_theta(config).size + n_c)
        k = min(th.size, truth.size)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = th[:k] / truth[:k]
        out["theta_hat_ratio_final"] = ratio.tolist()
        out["theta_hat_ratio_range"] = [float(np.nanmin(ratio)), float(np.nanmax(ratio))]
        if th.size == truth.size and truth.size == true_theta(config).size + n_c:
            add_ratio(out, "sigma12_hat", th[-n_c:], truth[-n_c:])
    truth_f = true_friction(config)
    out.update(final_estimates(channels, {f"{key}_hat": truth_f[key] for key in ("sigma0", "sigma1")
                                          if np.all(truth_f[key] != 0.0)}))
    if "X_hat" in channels and "X" in channels:
        err = np.asarray(channels["X"]) - np.asarray(channels["X_hat"])
        out["max_observer_error_mm"] = float(np.max(np.hypot(err[:, 0], err[:, 1])) * 1e3)
    return out
