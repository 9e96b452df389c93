"""Scenario-level metrics of a run: per reference segment, steady state, load sharing, estimates.

Used by :class:`~cohydra.SimResult` when the run knows its scenario (or at
least its reference). All values are JSON-safe; units are in the key names
(``_mm``, ``_mrad``, ``_N``) or documented in :meth:`SimResult.metrics`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._native import pure
from .config import Config

__all__ = [
    "controller_channels",
    "friction_channels",
    "n_cylinders",
    "reference_segments",
    "scenario_metrics",
    "stribeck",
    "true_friction",
    "true_phi",
    "true_theta",
    "weight",
]

_XC_NAME = re.compile(r"^([A-Za-z_]\w*)\[(\d+)(?:,(\d+))?\]$")
_HZ_LABEL = re.compile(r"^([0-9.]+) Hz")


# --------------------------------------------------------------------------- true values


def weight(config: Config) -> float:
    """The payload's weight m g (N)."""
    return float(config["object"]["mass"]) * float(config["gravity"])


def true_phi(config: Config) -> np.ndarray:
    """φ = (β K K_sp, β) per cylinder, shape (n_c, 2) (SPEC §4)."""
    rows = [(a["bulk_modulus"] * a["valve_gain"] * a["spool_gain"], a["bulk_modulus"])
            for r in config["robots"] for a in r["actuators"]]
    return np.asarray(rows, dtype=np.float64).reshape(-1, 2)


def n_cylinders(config: Config) -> int:
    """Number of cylinders (valve inputs) of a configuration."""
    return sum(len(r["actuators"]) for r in config["robots"])


def true_theta(config: Config, sigma12: bool = False) -> np.ndarray:
    """θ in the SPEC §4 order: per robot (I1+m1a1², I2+m2a2², I3+m3a3², m2, m3, m1a1, m2a2, m3a3), then (m_o, I_o).

    With ``sigma12`` (the controllers of Ch. 6–7, whose θ has one more entry per cylinder) the
    combined viscous coefficient σ12 = σ1 + σ2 of every cylinder follows (:func:`true_friction`).
    """
    out: list[float] = []
    for r in config["robots"]:
        m, inertia, a = (np.asarray(r[k], dtype=np.float64) for k in ("link_masses", "link_inertias", "link_com"))
        out += list(inertia + m * a**2) + [m[1], m[2]] + list(m * a)
    out += [float(config["object"]["mass"]), float(config["object"]["inertia"])]
    if sigma12:
        out += list(true_friction(config)["sigma12"])
    return np.asarray(out)


def true_friction(config: Config) -> dict[str, np.ndarray]:
    """The plant's friction parameters per cylinder: ``sigma0`` (N/m), ``sigma1``, ``sigma12`` (N s/m).

    σ12 = σ1 + σ2 is the viscous part J_a[σ12]J_aᵀẊ that joins θ in Ch. 6 (6.4). A viscous-only
    plant (F_fr = k_damp ẋ) has σ0 = σ1 = 0 and σ12 = k_damp; a friction-free one all zeros.
    """
    f = config["friction"]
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
    f = config["friction"]
    v = np.asarray(v, dtype=np.float64)
    return float(f["f_sl"]) + (float(f["f_st"]) - float(f["f_sl"])) * np.exp(-((v / float(f["v_s"])) ** 2))


def friction_channels(channels: Mapping[str, np.ndarray], config: Config, nominal: Config | None = None
                      ) -> dict[str, np.ndarray]:
    """The controllers' estimate of the dry-friction part of LuGre, per cylinder (nt, n_c), N.

    ``F_fc_hat`` = σ̂0 ẑ0 − σ̂1 (|ẋ|/g(ẋ)) ẑ1 (6.11) from the controller states, with g(ẋ) = s(ẋ)/σ0
    of the controller's ``nominal`` configuration (the controllers take g as known) and ẋ =
    ``xdot_piston``. The plant's own ``F_fc`` = σ0 z − σ1 (|ẋ|/g(ẋ)) z, with
    F_fr = σ0 z + σ1 ż + σ2 ẋ = F_fc + (σ1 + σ2) ẋ, is recorded by the core. Empty unless the plant
    is LuGre and the channels have ``xdot_piston``, ``z``, σ̂0, σ̂1, ẑ0 and ẑ1.
    """
    needed = ("xdot_piston", "z", "sigma0_hat", "sigma1_hat", "z0_hat", "z1_hat")
    if config["friction"]["model"] != "lugre" or not all(k in channels for k in needed):
        return {}
    v = np.asarray(channels["xdot_piston"], dtype=np.float64)
    nom = nominal if nominal is not None and nominal["friction"]["model"] == "lugre" else config
    rate = np.abs(v) * float(nom["friction"]["sigma0"]) / stribeck(nom, v)  # |ẋ|/g(ẋ), 1/s
    est = (np.asarray(channels["sigma0_hat"]) * np.asarray(channels["z0_hat"])
           - np.asarray(channels["sigma1_hat"]) * rate * np.asarray(channels["z1_hat"]))
    return {"F_fc_hat": est} if est.shape == np.shape(channels["z"]) else {}


# --------------------------------------------------------------------------- controller states


def controller_channels(xc: np.ndarray, names: list[str], taken: set[str]) -> dict[str, np.ndarray]:
    """Group controller states named ``base[i]`` / ``base[i,j]`` into arrays (nt, n) / (nt, n, m).

    ``g_hat[0..2]`` → ``g_hat`` (nt, 3); ``phi_hat[k,0..1]`` → ``phi_hat`` (nt, n_c, 2). Names that do
    not parse, or whose base collides with a name in ``taken``, are left in ``xc`` only.
    """
    xc = np.asarray(xc, dtype=np.float64)
    if xc.ndim != 2 or xc.shape[1] != len(names):
        return {}
    groups: dict[str, list[tuple[int, int | None, int]]] = {}
    for col, name in enumerate(names):
        match = _XC_NAME.match(str(name))
        if match and match.group(1) not in taken:
            j = None if match.group(3) is None else int(match.group(3))
            groups.setdefault(match.group(1), []).append((int(match.group(2)), j, col))
    out: dict[str, np.ndarray] = {}
    for base, entries in groups.items():
        if all(j is None for _, j, _ in entries):
            arr = np.full((xc.shape[0], 1 + max(i for i, _, _ in entries)), np.nan)
            for i, _, col in entries:
                arr[:, i] = xc[:, col]
        elif all(j is not None for _, j, _ in entries):
            shape = (xc.shape[0], 1 + max(i for i, _, _ in entries), 1 + max(j for _, j, _ in entries))
            arr = np.full(shape, np.nan)
            for i, j, col in entries:
                arr[:, i, j] = xc[:, col]
        else:
            continue
        out[base] = arr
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


def _tail(t: np.ndarray, t0: float, t1: float, fraction: float = 0.1) -> np.ndarray:
    """Mask of the samples in the last ``fraction`` of [t0, t1] (at least one sample)."""
    mask = (t >= t1 - fraction * (t1 - t0)) & (t <= t1)
    if not np.any(mask):
        mask[int(np.argmin(np.abs(t - t1)))] = True
    return mask


def _error_stats(e: np.ndarray) -> dict[str, float]:
    pos = np.hypot(e[:, 0], e[:, 1]) * 1e3
    ang = np.abs(e[:, 2]) * 1e3
    return {
        "max_position_error_mm": float(np.max(pos)),
        "rms_position_error_mm": float(np.sqrt(np.mean(pos**2))),
        "max_angle_error_mrad": float(np.max(ang)),
        "rms_angle_error_mrad": float(np.sqrt(np.mean(ang**2))),
    }


def scenario_metrics(channels: Mapping[str, np.ndarray], config: Config, reference: Mapping[str, Any] | None
                     ) -> dict[str, Any]:
    """Segment errors, steady state, load sharing and final estimates (see SimResult.metrics)."""
    t = np.asarray(channels["t"], dtype=np.float64)
    if t.size == 0:
        return {}
    out: dict[str, Any] = {}
    t_end = float(t[-1])
    tail = _tail(t, float(t[0]), t_end)
    if "e" in channels:
        e = np.asarray(channels["e"], dtype=np.float64)
        whole = _error_stats(e)
        steady = _error_stats(e[tail])
        out["error"] = whole
        out["steady_state"] = {
            "position_error_mm": float(np.mean(np.hypot(e[tail, 0], e[tail, 1])) * 1e3),
            "angle_error_mrad": float(np.mean(np.abs(e[tail, 2])) * 1e3),
            "max_position_error_mm": steady["max_position_error_mm"],
        }
        if reference is not None:
            segs = []
            for a, b, label in reference_segments(reference, t_end):
                last = b >= t_end
                mask = (t >= a) & ((t <= b) if last else (t < b))
                if not np.any(mask):
                    continue
                seg = {"label": label, "t0": a, "t1": b, **_error_stats(e[mask])}
                end = _tail(t, a, b) & mask
                seg["steady_position_error_mm"] = float(np.mean(np.hypot(e[end, 0], e[end, 1])) * 1e3)
                hz = _HZ_LABEL.match(label)
                if hz and float(hz.group(1)) > 0:
                    # the periodic error amplitude: max over the segment's last full period
                    last = mask & (t >= max(a, b - 1.0 / float(hz.group(1))))
                    seg["amplitude_position_error_mm"] = float(np.max(np.hypot(e[last, 0], e[last, 1])) * 1e3)
                segs.append(seg)
            out["segments"] = segs
    if "F_int" in channels:
        f = np.asarray(channels["F_int"], dtype=np.float64)
        out["steady_internal_force_N"] = [float(v) for v in np.mean(f[tail], axis=0)]
        out["max_abs_internal_force_N"] = [float(v) for v in np.max(np.abs(f), axis=0)]
    if "lift" in channels:
        lift = np.asarray(channels["lift"], dtype=np.float64)
        steady_lift = np.mean(lift[tail], axis=0)
        out["steady_lift_N"] = [float(v) for v in steady_lift]
        if lift.shape[1] >= 2 and steady_lift[-1] != 0.0:
            out["lift_ratio"] = float(steady_lift[0] / steady_lift[1])
            alphas = [float(r["alpha"]) for r in config["robots"]]
            out["alpha_ratio"] = alphas[0] / alphas[1]
    out.update(_estimate_metrics(channels, config))
    return out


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
            ratio = phi / truth
            out["phi_hat_ratio_final"] = ratio.tolist()
            out["phi_hat_ratio_range"] = [float(np.min(ratio)), float(np.max(ratio))]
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
            s12 = ratio[-n_c:]
            out["sigma12_hat_ratio_final"] = s12.tolist()
            out["sigma12_hat_ratio_range"] = [float(np.min(s12)), float(np.max(s12))]
    truth_f = true_friction(config)
    for name, key in (("sigma0_hat", "sigma0"), ("sigma1_hat", "sigma1")):
        if name in channels and np.all(truth_f[key] != 0.0):
            est = np.asarray(channels[name])[-1]
            if est.shape == truth_f[key].shape:
                ratio = est / truth_f[key]
                out[f"{name}_ratio_final"] = ratio.tolist()
                out[f"{name}_ratio_range"] = [float(np.min(ratio)), float(np.max(ratio))]
    if "F_fc" in channels and "F_fc_hat" in channels:
        f, fh = np.asarray(channels["F_fc"]), np.asarray(channels["F_fc_hat"])
        rms = np.sqrt(np.mean(f**2, axis=0))
        err = np.sqrt(np.mean((fh - f) ** 2, axis=0))
        out["friction_estimate"] = {
            "rms_F_fc_N": rms.tolist(),
            "rms_error_N": err.tolist(),
            "relative_rms_error": (err / np.where(rms > 0, rms, np.nan)).tolist(),
            "correlation": [float(np.corrcoef(f[:, c], fh[:, c])[0, 1]) if np.std(f[:, c]) > 0 and np.std(fh[:, c]) > 0
                            else float("nan") for c in range(f.shape[1])],
        }
    if "X_hat" in channels and "X" in channels:
        err = np.asarray(channels["X"]) - np.asarray(channels["X_hat"])
        out["max_observer_error_mm"] = float(np.max(np.hypot(err[:, 0], err[:, 1])) * 1e3)
    return out
