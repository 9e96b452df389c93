"""Simulation results: named channels, scalar metrics, figures and files.

Channels (``nt`` recorded samples, ``nc`` cylinders, ``n`` robots; SI units)::

    t (nt,)              time (s)
    state (nt, ns)       flat plant state (see cohydra.plant)
    u (nt, nc)           valve inputs (V)
    X, Xdot (nt, 3)      object pose (m, m, rad) and velocity
    X_d (nt, 3)          reference pose
    e (nt, 3)            tracking error X_d − X
    p_in, p_out (nt, nc) chamber pressures (Pa)
    z (nt, nc)           LuGre bristle states (m)
    x_piston (nt, nc)    piston positions (m)
    F, F_fr (nt, nc)     actuator and friction forces (N)
    F_c (nt, n, 3)       contact wrenches on the object (N, N, N m)
    F_int, F_ext (nt, 3) internal and external wrench (N, N, N m)
    lift (nt, n)         vertical contact force of each robot (N)
    F_ground (nt,)       ground reaction (N)

plus the scalar ``wall_time`` (s) of the run.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config, load_config

__all__ = ["SimResult", "compute_metrics"]

_COMPONENTS = ("x", "y", "psi")
_WRENCH = ("fx", "fy", "tau")
_SAT_TOL = 1e-9


def _json_safe(value: Any) -> Any:
    """Convert NumPy values to plain Python and non-finite floats to ``None``."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        out = float(value)
        return out if math.isfinite(out) else None
    return value


def _by_name(names: tuple[str, ...], values: np.ndarray) -> dict[str, float]:
    return {n: float(v) for n, v in zip(names, values, strict=True)}


def compute_metrics(channels: Mapping[str, Any], config: Config, wall_time: float | None = None) -> dict[str, Any]:
    """Scalar metrics of a run (JSON-safe: non-finite values become ``None``).

    Keys (units): ``duration`` (s); ``max_abs_error``, ``rms_error``,
    ``final_abs_error`` (dicts over x (m), y (m), psi (rad)); ``steady_internal_force``
    (mean of F_int over the last 10 % of the run; fx (N), fy (N), tau (N m));
    ``final_lift`` (N, one per robot); ``peak_abs_u`` (V); ``saturation_time``
    (s during which any cylinder has |u| ≥ u_max); ``p_min``, ``p_max`` (Pa,
    over both chambers of every cylinder); ``wall_time`` (s);
    ``real_time_factor`` (simulated time / wall time).
    """
    t = np.asarray(channels["t"], dtype=np.float64)
    sim_time = float(t[-1] - t[0]) if t.size else 0.0
    out: dict[str, Any] = {"duration": sim_time, "samples": int(t.size)}
    if "e" in channels:
        e = np.asarray(channels["e"], dtype=np.float64).reshape(t.size, -1)
        out["max_abs_error"] = _by_name(_COMPONENTS, np.max(np.abs(e), axis=0))
        out["rms_error"] = _by_name(_COMPONENTS, np.sqrt(np.mean(e**2, axis=0)))
        out["final_abs_error"] = _by_name(_COMPONENTS, np.abs(e[-1]))
    if "F_int" in channels:
        f_int = np.asarray(channels["F_int"], dtype=np.float64).reshape(t.size, -1)
        tail = t >= t[-1] - 0.1 * sim_time
        if not np.any(tail):
            tail[-1] = True
        out["steady_internal_force"] = _by_name(_WRENCH, np.mean(f_int[tail], axis=0))
    if "lift" in channels:
        out["final_lift"] = [float(v) for v in np.asarray(channels["lift"])[-1]]
    if "u" in channels:
        u = np.abs(np.asarray(channels["u"], dtype=np.float64)).reshape(t.size, -1)
        u_max = float(config["hydraulics"]["u_max"])
        out["peak_abs_u"] = float(np.max(u)) if u.size else 0.0
        saturated = np.any(u >= u_max - _SAT_TOL, axis=1)
        out["saturation_time"] = float(np.sum(np.diff(t) * saturated[:-1])) if t.size > 1 else 0.0
    pressures = [np.asarray(channels[k], dtype=np.float64) for k in ("p_in", "p_out") if k in channels]
    if pressures:
        out["p_min"] = float(min(np.min(p) for p in pressures))
        out["p_max"] = float(max(np.max(p) for p in pressures))
    if wall_time is not None:
        out["wall_time"] = float(wall_time)
        out["real_time_factor"] = sim_time / wall_time if wall_time > 0 else float("inf")
    return _json_safe(out)


class SimResult:
    """The recorded channels of a simulation, with metrics, figures and files.

    Channels are read by name (``res["e"]``, ``res["F_int"]``); :attr:`channels`
    lists them and the module docstring gives their shapes and units.
    """

    def __init__(self, channels: Mapping[str, Any], config: Config, info: Mapping[str, Any] | None = None) -> None:
        data = dict(channels)
        wall = data.pop("wall_time", None)
        if "t" not in data:
            raise ValueError("a result needs a `t` channel")
        #: Scalar run statistics returned with the channels (e.g. integrator step counts).
        self.stats: dict[str, Any] = {k: np.asarray(v).item() for k, v in data.items() if np.ndim(v) == 0}
        self._channels: dict[str, np.ndarray] = {
            k: np.asarray(v) for k, v in data.items() if k not in self.stats
        }
        self.wall_time: float | None = None if wall is None else float(np.asarray(wall))
        self.config: Config = config
        self.info: dict[str, Any] = dict(info or {})
        self._metrics: dict[str, Any] | None = None

    # ------------------------------------------------------------------ access

    @property
    def t(self) -> np.ndarray:
        """Sample times (s), shape (nt,)."""
        return self._channels["t"]

    @property
    def channels(self) -> list[str]:
        """Names of the recorded channels."""
        return list(self._channels)

    def __getitem__(self, name: str) -> np.ndarray:
        """The channel called ``name`` (see the module docstring)."""
        try:
            return self._channels[name]
        except KeyError:
            raise KeyError(f"no channel {name!r}; channels: {', '.join(self._channels)}") from None

    def __contains__(self, name: object) -> bool:
        """Whether a channel exists."""
        return name in self._channels

    def __iter__(self) -> Iterator[str]:
        """Iterate over channel names."""
        return iter(self._channels)

    def __len__(self) -> int:
        """Number of recorded samples."""
        return int(self.t.size)

    @property
    def metrics(self) -> dict[str, Any]:
        """Scalar metrics of the run (see :func:`compute_metrics`), computed once."""
        if self._metrics is None:
            metrics = compute_metrics(self._channels, self.config, self.wall_time)
            metrics.update(_json_safe(self.stats))
            self._metrics = metrics
        return self._metrics

    # ------------------------------------------------------------------ output

    def plot(self, show: bool = False) -> dict[str, Any]:
        """Draw the standard figure set; return ``{name: matplotlib Figure}``.

        Figures: ``position`` (pose and error), ``valve_inputs``,
        ``internal_force``, ``lifting_forces`` and ``pressures``.
        """
        from .plotting import make_figures

        return make_figures(self, show=show)

    def save(self, directory: str | os.PathLike[str], figures: bool = True) -> Path:
        """Write the run into ``directory``; return its path.

        Files: ``channels.npz`` (every channel, the scalar statistics and ``wall_time``),
        ``metrics.json``, ``run.json`` (controller and solver settings),
        ``config.toml`` (the plant configuration) and one PNG per figure.
        """
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        arrays = dict(self._channels)
        arrays.update({k: np.asarray(v) for k, v in self.stats.items()})
        if self.wall_time is not None:
            arrays["wall_time"] = np.asarray(self.wall_time)
        np.savez_compressed(out / "channels.npz", **arrays)
        (out / "metrics.json").write_text(json.dumps(self.metrics, indent=2) + "\n", encoding="utf-8")
        (out / "run.json").write_text(json.dumps(_json_safe(self.info), indent=2) + "\n", encoding="utf-8")
        self.config.save(out / "config.toml")
        if figures:
            for name, fig in self.plot(show=False).items():
                fig.savefig(out / f"{name}.png", dpi=120)
        return out

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> SimResult:
        """Read a run written by :meth:`save`."""
        src = Path(directory)
        with np.load(src / "channels.npz") as npz:
            channels = {k: npz[k] for k in npz.files}
        info_path = src / "run.json"
        info = json.loads(info_path.read_text(encoding="utf-8")) if info_path.exists() else {}
        return cls(channels, load_config(src / "config.toml"), info)

    def summary(self) -> str:
        """A short human-readable report of the run's metrics."""
        m = self.metrics
        ctrl = self.info.get("controller", {})
        lines = [f"cohydra run: configuration {self.config.name!r}"]
        if ctrl:
            lines[0] += f", {ctrl.get('type')} controller (gain {ctrl.get('gain')} V/m)"
        if ctrl.get("target") is not None:
            x, y, psi = ctrl["target"]
            lines.append(f"  target pose: x = {x:.4f} m, y = {y:.4f} m, psi = {psi:.4f} rad")
        timing = f"  simulated {m['duration']:.3f} s in {len(self)} samples"
        if m.get("wall_time") is not None:
            rtf = m.get("real_time_factor")
            timing += f"; wall time {m['wall_time']:.3f} s" + (f" ({rtf:.2f}x real time)" if rtf else "")
        lines.append(timing)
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
            names = [r.get("name") or f"robot {i + 1}" for i, r in enumerate(self.config["robots"])]
            lifts = ", ".join(f"{n} {_fmt(v)} N" for n, v in zip(names, m["final_lift"], strict=False))
            lines.append(f"  final lifting forces: {lifts}")
        if "peak_abs_u" in m:
            lines.append(f"  peak |u| = {_fmt(m['peak_abs_u'])} V, saturated for {_fmt(m['saturation_time'])} s")
        if "p_min" in m:
            lines.append(f"  chamber pressures in [{_fmt(m['p_min'], 1e-6)}, {_fmt(m['p_max'], 1e-6)}] MPa")
        return "\n".join(lines)

    def __repr__(self) -> str:
        """Short description."""
        span = f"{float(self.t[-1]):.3f}" if len(self) else "0"
        return (f"SimResult(config={self.config.name!r}, samples={len(self)}, t_end={span} s, "
                f"channels={len(self._channels)})")


def _fmt(value: float | None, scale: float = 1.0) -> str:
    """Format a metric (``n/a`` for a missing value)."""
    return "n/a" if value is None else f"{value * scale:.4g}"
