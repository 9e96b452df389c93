"""Simulation results: named channels, scalar metrics, figures and files.

Channels (``nt`` recorded samples, ``nc`` cylinders, ``n`` robots; SI units)::

    t (nt,)              time (s)
    state (nt, ns)       flat plant state (see cohydra.plant)
    u (nt, nc)           valve inputs (V)
    X, Xdot (nt, 3)      object pose (m, m, rad) and velocity
    X_d (nt, 3)          reference pose
    e (nt, 3)            tracking error X − X_d (the thesis's sign, (7.1))
    p_in, p_out (nt, nc) chamber pressures (Pa)
    z (nt, nc)           LuGre bristle states (m)
    x_piston (nt, nc)    piston positions (m)
    F, F_fr (nt, nc)     actuator and friction forces (N)
    F_c (nt, n, 3)       contact wrenches on the object (N, N, N m)
    F_int, F_ext (nt, 3) internal and external wrench (N, N, N m)
    lift (nt, n)         vertical contact force of each robot (N)
    F_ground (nt,)       ground reaction (N)
    xc (nt, nxc)         controller states, named by ``SimResult.xc_names``

and, grouped from ``xc`` by name when the controller has them::

    g_hat (nt, 3)        payload gravity-wrench estimate ĝ_o (N, N, N m), controller 3.2
    G_E_hat (nt, 3n)     joint-space gravity estimate Ĝ_E (N m), controller 3.3
    phi_hat (nt, nc, 2)  hydraulic estimates φ̂ = (βKK_sp, β) per cylinder
    theta_hat (nt, nθ)   dynamic-parameter estimates θ̂ (SPEC §4 order), Ch. 4; in Ch. 6–7
                         followed by σ̂12 per cylinder
    X_hat, Xdot_hat      acceleration-observer states (nt, 3), Ch. 4 and 6.2
    sigma0_hat, sigma1_hat (nt, nc)  LuGre estimates σ̂0, σ̂1 per cylinder, Ch. 6–7
    z0_hat, z1_hat (nt, nc)          bristle-state observers ẑ0, ẑ1, Ch. 6–7
    F_d (nt, nc)         filtered desired actuator force, DSC (Ch. 7)

and, for LuGre plants (from the state, through the plant's kinematics)::

    xdot_piston (nt, nc) piston speeds ẋ (m/s)
    F_fc (nt, nc)        dry-friction part σ0 z − σ1 (|ẋ|/g(ẋ)) z of F_fr (N); F_fr = F_fc + (σ1 + σ2) ẋ
    F_fc_hat (nt, nc)    its estimate σ̂0 ẑ0 − σ̂1 (|ẋ|/g(ẋ)) ẑ1 (6.11), Ch. 6–7 controllers, with g
                         of the controller's nominal model (recorded by the core as the run streams)

plus ``Xdot_d``, ``Xddot_d`` (nt, 3) for moving (ptp, sine, travel) references, and the
scalar ``wall_time`` (s) of the run.

Results of the test rig (thesis Ch. 8, ``plant.kind = "rig"``) have a
:class:`cohydra.rig.RigConfig` as :attr:`SimResult.config`, use column 0 of the
pose channels and of ``F_int`` (the spring tension), add the loop's channels
``x_measured``, ``xdot_measured``, ``x_measured_ws2``, ``load_cell``, ``p_s``,
``p_s_true``, ``xdot_piston_ws1_1``, ``xdot_piston_ws1_2`` (the piston speeds
workstation 1's controller uses, m/s; the rig's ``F_fc_hat`` is computed with them)
and have no lifting forces; see :mod:`cohydra.rig`.

A run that ends early (a failure inside the run, or the dopri5 step budget
``simulation.max_steps``: reason "step limit (N) reached ...") keeps the
channels up to that point and reports ``stopped`` ({t, reason}) in its metrics.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._common import json_safe as _json_safe
from ._kinds import kind_of, load_saved_config
from .config import Config

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .rig_config import RigConfig

__all__ = ["SimResult"]

class SimResult:
    """The recorded channels of a simulation, with metrics, figures and files.

    Channels are read by name (``res["e"]``, ``res["F_int"]``); :attr:`channels`
    lists them and the module docstring gives their shapes and units.
    """

    def __init__(self, channels: Mapping[str, Any], config: Config | RigConfig, info: Mapping[str, Any] | None = None,
                 scenario: Any = None) -> None:
        data = dict(channels)
        # the core's scalar metrics of the run, (name, value) pairs, when it was given the reference
        self._core_metrics: list[tuple[str, float]] | None = data.pop("metrics", None)
        wall = data.pop("wall_time", None)
        names = data.pop("xc_names", None)
        if "t" not in data:
            raise ValueError("a result needs a `t` channel")
        self.info: dict[str, Any] = dict(info or {})
        # the core reports an early end as stopped_at (s) / stopped_reason, both None otherwise
        stopped_at, reason = data.pop("stopped_at", None), data.pop("stopped_reason", None)
        stopped = data.pop("stopped", None if stopped_at is None and reason is None else (stopped_at, reason))
        if stopped is not None and not (isinstance(stopped, np.ndarray) and stopped.size == 0):
            self.info["stopped"] = _stopped(stopped)
        for key in [k for k, v in data.items() if _is_text(v)]:
            self.info.setdefault("notes", {})[key] = _json_safe(data.pop(key))
        #: Scalar run statistics returned with the channels (e.g. integrator step counts).
        self.stats: dict[str, Any] = {k: np.asarray(v).item() for k, v in data.items() if np.ndim(v) == 0}
        self._channels: dict[str, np.ndarray] = {
            k: np.asarray(v) for k, v in data.items() if k not in self.stats
        }
        #: Names of the controller states, one per column of the ``xc`` channel.
        self.xc_names: list[str] = [] if names is None else [str(n) for n in np.asarray(names).ravel()]
        if "xc" in self._channels and self.xc_names:
            from ._metrics import controller_channel_bases, controller_channels

            taken = set(self._channels) - controller_channel_bases(self.xc_names)
            self._channels.update(controller_channels(self._channels["xc"], self.xc_names, taken))
        self.wall_time: float | None = None if wall is None else float(np.asarray(wall))
        self.config: Any = config
        self._scenario = scenario
        self._metrics: dict[str, Any] | None = None
        #: The plant kind (planar benchmark or test rig), which the result delegates to.
        self.kind = kind_of(config)
        self.kind.adopt(self)
        self._add_reference_channels()

    @property
    def is_rig(self) -> bool:
        """Whether this is a run of the test rig (thesis Ch. 8)."""
        return self.kind.name == "rig"

    # ------------------------------------------------------------------ scenario

    @property
    def scenario(self) -> Any:
        """The :class:`~cohydra.Scenario` this run came from, or ``None``."""
        if self._scenario is None and isinstance(self.info.get("scenario"), Mapping):
            from .scenario_spec import Scenario

            self._scenario = Scenario(self.info["scenario"])
        return self._scenario

    @property
    def reference(self) -> dict[str, Any] | None:
        """The run's reference (a ReferenceConfig dict): the scenario's, or a step to the target."""
        sc = self.info.get("scenario")
        if isinstance(sc, Mapping) and isinstance(sc.get("reference"), Mapping):
            return dict(sc["reference"])
        target = self.info.get("controller", {}).get("target")
        return None if target is None else {"type": "step", "pose": list(target)}

    def _add_reference_channels(self) -> None:
        """``Xdot_d``, ``Xddot_d`` of a moving reference, from ``_core.reference_eval``."""
        ref = self.reference
        if ref is None or ref.get("type") not in ("ptp", "sine", "travel") or "Xdot_d" in self._channels:
            return
        from ._native import core

        func = getattr(core(), "reference_eval", None)
        if func is None:
            return
        ev = func(json.dumps(ref), np.ascontiguousarray(self.t, dtype=np.float64))
        self._channels.setdefault("X_d", np.asarray(ev["x"]))
        self._channels["Xdot_d"] = np.asarray(ev["v"])
        self._channels["Xddot_d"] = np.asarray(ev["a"])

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
        """Scalar metrics of the run, computed once (JSON-safe).

        Computed by the core (``cohydra_core::sim::metrics``) except where noted (see
        :mod:`cohydra._metrics`). Keys (units): ``duration`` (s), ``samples``; ``max_abs_error``,
        ``rms_error``, ``final_abs_error`` (dicts over x (m), y (m), psi (rad));
        ``steady_internal_force`` (mean of F_int over the last 10 % of the run; fx (N), fy (N),
        tau (N m)); ``final_lift`` (N, one per robot); ``peak_abs_u`` (V); ``saturation_time``
        (s during which any cylinder has |u| ≥ u_max); ``p_min``, ``p_max`` (Pa, over both
        chambers of every cylinder); ``wall_time`` (s); ``real_time_factor`` (simulated time /
        wall time); ``error`` (max/RMS position error in mm as
        the Euclidean norm of (e_x, e_y), angle error in mrad, over the run); ``segments``
        (the same per reference segment: the steps of a step series, ptp motion/hold, sine
        start transient and segments; a single step is the whole run), each with
        ``steady_position_error_mm`` (mean over its last 10 %); ``steady_state`` (errors over
        the last 10 % of the run); ``steady_internal_force_N`` (3 components) and
        ``max_abs_internal_force_N``; ``steady_lift_N`` per robot, ``lift_ratio`` (robot 1 /
        robot 2) and ``alpha_ratio`` (Python); final estimates (Python) ``g_hat_final`` and ``g_hat_over_weight``
        (ĝ_o,y / m g), ``G_E_hat_final``, ``phi_hat_ratio_final`` (φ̂/φ per cylinder),
        ``theta_hat_ratio_final`` (θ̂/θ, with σ̂12/σ12 last for Ch. 6–7), ``sigma0_hat_ratio_final``,
        ``sigma1_hat_ratio_final``, ``sigma12_hat_ratio_final`` (per cylinder; ``*_range`` their min/max),
        ``friction_estimate`` (per cylinder: ``rms_F_fc_N``, ``rms_error_N`` of F̂_fc − F_fc,
        ``relative_rms_error``, ``correlation``), ``max_observer_error_mm``; sine segments also
        carry ``amplitude_position_error_mm`` (max over the segment's last full period); ``stopped`` if the run
        ended early; ``scenario`` and ``expect`` (what the thesis reports) for scenario runs.
        """
        if self._metrics is not None:
            return self._metrics
        metrics = self.kind.metrics(self)
        metrics.update(_json_safe(self.stats))
        if self.info.get("stopped"):
            metrics["stopped"] = _json_safe(self.info["stopped"])
        sc = self.info.get("scenario")
        if isinstance(sc, Mapping):
            metrics["scenario"] = sc.get("id")
            if sc.get("expect"):
                metrics["expect"] = _json_safe(sc["expect"])
        self._metrics = metrics
        return self._metrics

    # ------------------------------------------------------------------ output

    def plot(self, show: bool = False) -> dict[str, Figure]:
        """Draw the standard figure set; return ``{name: matplotlib Figure}``.

        Figures: ``position`` (pose and error), ``valve_inputs``,
        ``internal_force``, ``lifting_forces``, ``estimates`` (when the controller
        estimates parameters), ``pressures`` and ``friction`` (LuGre runs); see
        :mod:`cohydra.plotting`.
        """
        from .plotting import make_figures

        return make_figures(self, show=show)

    def animate(self, path: str | os.PathLike[str] | None = None, *, speed: float = 1.0, fps: int = 25,
                max_frames: int | None = None) -> Any:
        """Animate the run: the arms with their cylinders, the object, the reference as a ghost, a clock
        and the internal force (the rig: its two actuators and the spring-coupled object).

        ``path`` (``.gif``, or ``.mp4`` with ffmpeg) is written and returned; without it the matplotlib
        animation is returned. ``speed``: simulated seconds per second of playback. See
        :mod:`cohydra.animate`.
        """
        from .animate import animate

        return animate(self, path, speed=speed, fps=fps, max_frames=max_frames)

    def save(self, directory: str | os.PathLike[str], figures: bool = True) -> Path:
        """Write the run into ``directory``; return its path.

        Files: ``channels.npz`` (every channel, ``xc_names``, the scalar statistics and
        ``wall_time``), ``metrics.json``, ``run.json`` (controller and solver settings and,
        for scenario runs, the scenario), ``config.toml`` (the plant configuration),
        ``scenario.toml`` (scenario runs; ``cohydra run DIR/scenario.toml`` repeats the run)
        and one PNG per figure.
        """
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        # Any: numpy's stub lets the `**arrays` of savez_compressed fill its `allow_pickle` (numpy ≥ 2.1)
        arrays: dict[str, Any] = dict(self._channels)
        arrays.update({k: np.asarray(v) for k, v in self.stats.items()})
        if self.wall_time is not None:
            arrays["wall_time"] = np.asarray(self.wall_time)
        if self.xc_names:
            arrays["xc_names"] = np.asarray(self.xc_names, dtype=str)
        np.savez_compressed(out / "channels.npz", **arrays)
        (out / "metrics.json").write_text(json.dumps(self.metrics, indent=2) + "\n", encoding="utf-8")
        (out / "run.json").write_text(json.dumps(_json_safe(self.info), indent=2) + "\n", encoding="utf-8")
        self.config.save(out / "config.toml")
        if self.scenario is not None:
            self.scenario.save(out / "scenario.toml")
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
        return cls(channels, load_saved_config(src / "config.toml", info), info)

    def _repr_html_(self) -> str:
        """The notebook view: what the run is, its key metrics with units, and the position figure."""
        from ._html import result_html

        return result_html(self)

    def summary(self) -> str:
        """A short human-readable report of the run's metrics."""
        return self.kind.summary(self)

    def __repr__(self) -> str:
        """Short description."""
        span = f"{float(self.t[-1]):.3f}" if len(self) else "0"
        return (f"SimResult(config={self.config.name!r}, samples={len(self)}, t_end={span} s, "
                f"channels={len(self._channels)})")


def _is_text(value: Any) -> bool:
    """Whether a returned value is metadata (text, or a tuple holding text) rather than a channel."""
    if value is None or isinstance(value, str):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "USO"
    if isinstance(value, (list, tuple)):
        return any(_is_text(v) for v in value)
    return False


def _stopped(value: Any) -> dict[str, Any]:
    """Normalize the core's early-stop record ((t, reason), a dict or a message) to ``{t, reason}``."""
    if isinstance(value, Mapping):
        return {"t": value.get("t"), "reason": value.get("reason", value.get("message"))}
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) == 2:
        t, reason = value
        try:
            return {"t": float(t), "reason": str(reason)}
        except (TypeError, ValueError):
            pass
    return {"t": None, "reason": str(value)}
