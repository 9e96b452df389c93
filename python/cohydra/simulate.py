"""Closed-loop simulation of a plant under a sampled-data controller.

The controller runs at a fixed ``period`` with a zero-order hold on the valve
inputs; between samples the plant is integrated by the chosen integrator
(``"rk4"``: fixed step ``dt``; ``"dopri5"``: adaptive, error-controlled with
``rtol``/``atol``). The loop itself runs in the Rust core.

The baseline controller is the uncoordinated proportional position controller
of the thesis's Ch. 8: each cylinder gets ``u = K_P (x_d − x)``, with x_d the
piston positions at the target pose. A critically lapped valve gives no
pressure damping at u = 0 (SPEC §4), so the ≈ 43 Hz hydraulic mode is damped
only by the viscous friction: linearized at the lifted target, the loop is
unstable above ≈ 34 V/m (at the thesis rig's 2000 V/m: ≈ +7.6 ± 272.7j 1/s;
`cargo test --release --test baseline_linearization -- --nocapture` prints
both). The demo therefore uses the stable :data:`DEMO_GAIN` = 30 V/m, which is
slow (time constant ≈ 5 s) and lets the cylinders fight each other with
internal forces of kN, which is the motivation for coordinated control.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from .cancel import CancelToken
from .cancel import inner as cancel_inner
from ._common import progress_callback as _progress_callback
from . import _native
from .config import Config, ConfigSource
from .errors import ConfigError
from .plant import Plant
from .result import SimResult

__all__ = ["simulate", "lift_target", "DEMO_GAIN", "DEMO_DURATION", "LIFT_HEIGHT", "INTEGRATORS", "CONTROLLERS"]

#: Proportional gain of the demo (V/m): below the ≈ 34 V/m stability limit of the benchmark.
DEMO_GAIN: float = 30.0
#: Simulated time of the demo (s): about four time constants of the slow lift.
DEMO_DURATION: float = 20.0
#: Height of the lift step (m) above the rest pose X0 (SPEC §6).
LIFT_HEIGHT: float = 0.2
#: Integrators the core offers.
INTEGRATORS: tuple[str, ...] = ("rk4", "dopri5", "tsit5", "rodas4")
#: Controllers the core offers.
CONTROLLERS: tuple[str, ...] = ("proportional",)


def lift_target(config: Config) -> np.ndarray:
    """The lift target: rest pose X0 + (0, 0.2 m, 0), as (x (m), y (m), ψ (rad)).

    X0 is ``initial.pose`` of the configuration (ψ in radians), not the
    pose settled on the ground.
    """
    x, y, psi = (float(v) for v in config["initial"]["pose"])
    return np.array([x, y + LIFT_HEIGHT, psi])


def _positive(name: str, value: Any) -> float:
    """``value`` as a finite positive float, else ConfigError naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"must be a number, got {value!r}", field=name) from None
    if isinstance(value, bool) or not math.isfinite(out) or out <= 0.0:
        raise ConfigError(f"must be a finite positive number, got {value!r}", field=name)
    return out


def _vector3(name: str, value: Any) -> list[float]:
    """``value`` as three finite floats, else ConfigError naming ``name``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"must be three numbers, got {value!r}", field=name) from None
    if arr.shape != (3,):
        raise ConfigError(f"must have shape (3,), got {arr.shape}", field=name)
    for k, v in enumerate(arr):
        if not math.isfinite(v):
            raise ConfigError(f"must be finite, got {v}", field=f"{name}[{k}]")
    return [float(v) for v in arr]


def simulate(
    config: ConfigSource | Plant = "magnum",
    *,
    controller: str = "proportional",
    gain: float = DEMO_GAIN,
    target: ArrayLike | None = None,
    duration: float = DEMO_DURATION,
    period: float = 1e-3,
    integrator: str = "rk4",
    dt: float | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    record_every: int = 1,
    x0: ArrayLike | None = None,
    progress: bool = True,
    cancel: CancelToken | None = None,
) -> SimResult:
    """Simulate the closed loop and return the recorded channels and metrics.

    Parameters
    ----------
    config:
        A :class:`~cohydra.Plant`, a :class:`~cohydra.Config`, or anything
        :func:`~cohydra.load_config` accepts (default: the ``"magnum"`` benchmark).
    controller:
        Controller type; ``"proportional"`` (per-cylinder P control on piston position).
    gain:
        Proportional gain K_P (V/m).
    target:
        Target object pose (x (m), y (m), ψ (rad)); default :func:`lift_target`.
    duration:
        Simulated time (s).
    period:
        Controller sampling period (s); the valve input is held between samples.
    integrator:
        ``"rk4"`` (fixed step), ``"dopri5"`` or ``"tsit5"`` (adaptive, explicit 5(4) pairs) or ``"rodas4"``
        (adaptive, linearly implicit: for stiff loops).
    dt:
        Integration step (s) for ``"rk4"`` (default ``period / 10``, at most
        ``period``); initial step for ``"dopri5"`` (default: chosen by the core).
    rtol, atol:
        Tolerances of the adaptive integrator.
    record_every:
        Record one sample every ``record_every`` controller periods.
    x0:
        Initial state (flat, see :class:`~cohydra.Plant`); default
        :meth:`Plant.initial_state`.
    progress:
        Show a progress bar.
    cancel:
        A :class:`~cohydra.CancelToken` that stops the run (:class:`~cohydra.errors.Interrupted`).

    Raises
    ------
    ConfigError
        For an invalid argument (naming it) or configuration.
    SimulationError
        If the simulation cannot continue.
    """
    plant = config if isinstance(config, Plant) else Plant(config)
    if controller not in CONTROLLERS:
        raise ConfigError(f"unknown controller {controller!r}; known: {', '.join(CONTROLLERS)}", field="controller")
    if integrator not in INTEGRATORS:
        raise ConfigError(f"unknown integrator {integrator!r}; known: {', '.join(INTEGRATORS)}", field="integrator")
    gain = _positive("gain", gain)
    duration = _positive("duration", duration)
    period = _positive("period", period)  # period ≤ duration and dt ≤ period: the core's SimOptions::validate
    rtol = _positive("rtol", rtol)
    atol = _positive("atol", atol)
    if isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise ConfigError(f"must be a positive integer, got {record_every!r}", field="record_every")
    if dt is None:
        step = period / 10.0 if integrator == "rk4" else None
    else:
        step = _positive("dt", dt)
    goal = [float(v) for v in lift_target(plant.config)] if target is None else _vector3("target", target)
    state0 = plant.initial_state() if x0 is None else plant._check_state(x0, "x0")

    controller_spec = {"type": controller, "gain": gain, "target": goal}
    options = {
        "duration": duration,
        "period": period,
        "integrator": integrator,
        "dt": step,
        "rtol": rtol,
        "atol": atol,
        "record_every": int(record_every),
    }
    bar = tqdm(total=100, disable=not progress, desc="simulating", unit="%", leave=False)
    try:
        raw = _native.ext.simulate(plant._inner, state0, json.dumps(controller_spec), json.dumps(options),
                                   _progress_callback(bar), json.dumps({"type": "step", "pose": goal}), cancel_inner(cancel))
    finally:
        bar.close()
    info = {
        "config": plant.config.name,
        "controller": controller_spec,
        "options": options,
        "x0": [float(v) for v in state0],
    }
    return SimResult(dict(raw), plant.config, info)
