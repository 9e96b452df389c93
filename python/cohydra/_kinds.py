"""The two plant kinds a result can come from — the planar benchmark (Ch. 2–7) and the test rig
(Ch. 8) — as objects: what a result of that kind adds to its channels, its metrics, its text
summary, its figure set and how its saved configuration is read. :class:`cohydra.SimResult`
delegates to ``res.kind`` instead of branching on the plant.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._common import fmt as _fmt
from ._metrics import estimate_lines, run_metrics, timing_line
from .config import load_config
from .rig_config import RigConfig, is_rig_config_file, load_rig_config
from .rig_metrics import rig_metrics, rig_summary

if TYPE_CHECKING:  # pragma: no cover
    from .result import SimResult

__all__ = ["PLANAR", "RIG", "PlanarKind", "RigKind", "kind_of", "load_saved_config"]


class PlanarKind:
    """The planar benchmark: robots carrying one object (thesis Ch. 2–7)."""

    name = "planar"

    def adopt(self, res: SimResult) -> None:
        """Adjust a freshly built result's channels and info (nothing to do for the planar plant)."""

    def metrics(self, res: SimResult) -> dict[str, Any]:
        """The core's metrics in nested form plus the estimate metrics (:func:`cohydra._metrics.run_metrics`)."""
        return run_metrics(res._channels, res.config, res.reference, res.wall_time, res._core_metrics)

    def summary(self, res: SimResult) -> str:
        """A short human-readable report of the run's metrics."""
        m = res.metrics
        ctrl = res.info.get("controller", {})
        lines = [f"cohydra run: configuration {res.config.name!r}"]
        sc = res.info.get("scenario")
        if isinstance(sc, Mapping):
            lines[0] = f"cohydra run {sc.get('id')}: {sc.get('title', '')}"
            kind = ctrl.get("type", "") + (f"/{ctrl['variant']}" if ctrl.get("variant") else "")
            mode = res.info.get("options", {}).get("mode", "sampled")
            lines.append(f"  configuration {res.config.name!r}, {kind} controller, {mode} mode")
        elif ctrl:
            lines[0] += f", {ctrl.get('type')} controller (gain {ctrl.get('gain')} V/m)"
        ref = res.reference if isinstance(sc, Mapping) else None
        if ref is not None and ref.get("type") != "step":
            desc = {"steps": lambda r: f"{len(r['times'])} steps",
                    "ptp": lambda r: f"ptp by {r['delta']} from {r['start']}",
                    "sine": lambda r: f"sine about {r['center']}, {r['amplitudes']} m at {r['frequencies']} Hz",
                    "travel": lambda r: f"travel {r['travel']} m from {r['start']} at {r['frequency']} Hz"}
            lines.append(f"  reference: {desc[ref['type']](ref)}")
        target = ctrl.get("target") if ctrl.get("target") is not None else (ref or {}).get("pose")
        if target is not None:
            ctrl = {**ctrl, "target": target}
        if ctrl.get("target") is not None:
            x, y, psi = ctrl["target"]
            lines.append(f"  target pose: x = {x:.4f} m, y = {y:.4f} m, psi = {psi:.4f} rad")
        lines.append(timing_line(m, len(res), ".2f"))
        if "max_abs_error" in m:
            lines.append("  error          max |e|        rms e    final |e|")
            for comp, scale, unit in (("x", 1e3, "mm"), ("y", 1e3, "mm"), ("psi", 1e3, "mrad")):
                vals = [m[k][comp] for k in ("max_abs_error", "rms_error", "final_abs_error")]
                text = "".join(f"{'n/a' if v is None else f'{v * scale:.4g}':>13}" for v in vals)
                lines.append(f"  {comp:<5}{text}  {unit}")
        if "steady_internal_force" in m:
            f = m["steady_internal_force"]
            lines.append(
                "  steady internal force (last 10 %): "
                f"fx = {_fmt(f['fx'])} N, fy = {_fmt(f['fy'])} N, tau = {_fmt(f['tau'])} N m"
            )
        if "final_lift" in m:
            names = [r.get("name") or f"robot {i + 1}" for i, r in enumerate(res.config["robots"])]
            lifts = ", ".join(f"{n} {_fmt(v)} N" for n, v in zip(names, m["final_lift"], strict=False))
            lines.append(f"  final lifting forces: {lifts}")
        for seg in m.get("segments", []) if len(m.get("segments", [])) > 1 else []:
            lines.append(f"  {seg['label']:<16} [{seg['t0']:7.2f}, {seg['t1']:7.2f}] s: max |e| "
                         f"{_fmt(seg['max_position_error_mm'])} mm (rms {_fmt(seg['rms_position_error_mm'])}), "
                         f"end {_fmt(seg['steady_position_error_mm'])} mm, max |e_ψ| "
                         f"{_fmt(seg['max_angle_error_mrad'])} mrad")
        if "lift_ratio" in m:
            lines.append(f"  lift ratio (last 10 %) {_fmt(m['lift_ratio'])} (α ratio {_fmt(m['alpha_ratio'])})")
        if "g_hat_over_weight" in m:
            lines.append(f"  payload estimate ĝ_o,y / m g = {_fmt(m['g_hat_over_weight'])}")
        lines += estimate_lines(m, (("phi_hat_ratio_range", "φ̂/φ"), ("theta_hat_ratio_range", "θ̂/θ"),
                                    ("sigma0_hat_ratio_range", "σ̂0/σ0"), ("sigma1_hat_ratio_range", "σ̂1/σ1"),
                                    ("sigma12_hat_ratio_range", "σ̂12/σ12")))
        if "peak_abs_u" in m:
            lines.append(f"  peak |u| = {_fmt(m['peak_abs_u'])} V, saturated for {_fmt(m['saturation_time'])} s")
        if "p_min" in m:
            lines.append(f"  chamber pressures in [{_fmt(m['p_min'], 1e-6)}, {_fmt(m['p_max'], 1e-6)}] MPa")
        return "\n".join(lines)


class RigKind:
    """The test rig: two single-axis actuators and a spring-coupled object (thesis Ch. 8)."""

    name = "rig"

    def adopt(self, res: SimResult) -> None:
        """Record the plant kind and the rig's state names; drop the vertical forces (the rig is horizontal)."""
        res.info["plant_kind"] = "rig"
        notes = res.info.get("notes", {})
        names = notes.pop("state_names", None) if isinstance(notes, dict) else None
        if isinstance(notes, dict) and not notes:
            res.info.pop("notes", None)
        if names is not None:
            res.info["state_names"] = [str(n) for n in names]
        for key in ("lift", "F_ground"):
            res._channels.pop(key, None)

    def metrics(self, res: SimResult) -> dict[str, Any]:
        """The rig's metrics (:func:`cohydra.rig_metrics.rig_metrics`)."""
        return rig_metrics(res._channels, res.config, res.reference, res.wall_time, self.nominal(res), res._core_metrics)

    def summary(self, res: SimResult) -> str:
        """The rig's text summary (:func:`cohydra.rig_metrics.rig_summary`)."""
        return rig_summary(res)

    @staticmethod
    def nominal(res: SimResult) -> RigConfig | None:
        """The rig controller's nominal configuration (None: the plant's)."""
        sc = res.info.get("scenario")
        nom = sc.get("controller", {}).get("nominal") if isinstance(sc, Mapping) else None
        return RigConfig(nom) if isinstance(nom, Mapping) else None


#: The two kinds (stateless; shared).
PLANAR = PlanarKind()
RIG = RigKind()


def kind_of(config: Any) -> PlanarKind | RigKind:
    """The kind of a configuration: a :class:`~cohydra.rig_config.RigConfig` is the rig."""
    return RIG if getattr(config, "kind", None) == "rig" else PLANAR


def load_saved_config(path: Path, info: Mapping[str, Any]) -> Any:
    """The configuration a saved result was run on (``config.toml`` of :meth:`SimResult.save`)."""
    if info.get("plant_kind") == "rig" or is_rig_config_file(path):
        return load_rig_config(path)
    return load_config(path)
