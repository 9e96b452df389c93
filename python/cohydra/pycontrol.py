"""Controllers written in Python, driving the core's closed loop.

A Python controller is a callable ``controller(m, xc)`` taking the measurement
dict ``m`` and the controller state ``xc`` (a float64 array) and returning the
valve voltages ``u`` (length n_cylinders) — or ``(u, dxc)`` when it has states.
The measurement has ``t``, ``X``, ``Xdot``, ``q`` and ``qdot`` (n × 3),
``x_piston``, ``xdot_piston``, ``p_in``, ``p_out``, ``p_s`` and, with
``contact_forces=True``, ``F_c`` (n × 3) — the same quantities the built-in
controllers may use (SPEC §4), never the plant's true parameters.

The loop, the integrators, the zero-order hold (sampled mode) or the joint
integration of the controller states (continuous mode) are the core's, so a
prototype runs on exactly the plant the built-in Rust controllers see; those
remain the fast path (a Python call per sample or per right-hand side).

Example::

    xd = plant.piston_positions([1.15, -0.35, 0.0])
    res = cohydra.simulate_python("magnum", lambda m, xc: 30.0 * (xd - m["x_piston"]), duration=2.0)
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from .cancel import CancelToken
from .cancel import inner as cancel_inner
from . import _native
from .config import ConfigSource
from .errors import ConfigError
from .plant import Plant
from .result import SimResult
from ._common import progress_callback as _progress_callback
from .simulate import INTEGRATORS, _positive

__all__ = ["simulate_python"]


def simulate_python(
    config: ConfigSource | Plant,
    controller: Callable[..., Any],
    *,
    duration: float,
    x0: ArrayLike | None = None,
    period: float = 1e-3,
    mode: str = "sampled",
    integrator: str = "rk4",
    dt: float | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    record_every: int = 1,
    n_states: int | None = None,
    xc0: ArrayLike | None = None,
    reference: Callable[[float], Any] | None = None,
    contact_forces: bool | None = None,
    progress: bool = True,
    cancel: CancelToken | None = None,
) -> SimResult:
    """Run the closed loop with a Python controller.

    ``controller`` may also be an object with attributes ``n_states``, ``xc0``,
    ``reference(t)`` and ``contact_forces``; explicit arguments win.
    ``reference(t)`` returns the desired pose (for the error channels). ``cancel`` (a
    :class:`~cohydra.CancelToken`) stops the run with :class:`~cohydra.errors.Interrupted`.
    """
    plant = config if isinstance(config, Plant) else Plant(config)
    if not callable(controller):
        raise ConfigError("the controller must be callable as controller(measurement, xc)", field="controller")
    n_states = int(getattr(controller, "n_states", 0) if n_states is None else n_states)
    if n_states < 0:
        raise ConfigError(f"must be non-negative, got {n_states}", field="n_states")
    xc0 = getattr(controller, "xc0", None) if xc0 is None else xc0
    xc0 = np.zeros(n_states) if xc0 is None else np.asarray(xc0, dtype=float).reshape(-1)
    if xc0.size != n_states or not np.all(np.isfinite(xc0)):
        raise ConfigError(f"needs {n_states} finite values", field="xc0")
    reference = getattr(controller, "reference", None) if reference is None else reference
    contact_forces = bool(getattr(controller, "contact_forces", False) if contact_forces is None else contact_forces)
    if mode not in ("sampled", "continuous"):
        raise ConfigError(f"unknown mode {mode!r} (sampled or continuous)", field="mode")
    if integrator not in INTEGRATORS:
        raise ConfigError(f"unknown integrator {integrator!r}; known: {', '.join(INTEGRATORS)}", field="integrator")
    duration = _positive("duration", duration)
    period = _positive("period", period)
    options: dict[str, Any] = {"duration": duration, "period": period, "integrator": integrator,
                               "record_every": int(record_every), "mode": mode,
                               "rtol": _positive("rtol", rtol), "atol": _positive("atol", atol)}
    if integrator == "rk4":
        options["dt"] = period / 10.0 if dt is None else _positive("dt", dt)
    state0 = plant.initial_state() if x0 is None else plant._check_state(x0, "x0")
    bar = tqdm(total=100, disable=not progress, desc="simulating (Python controller)", unit="%", leave=False)
    try:
        raw = _native.ext.simulate_callback(plant._inner, state0, controller, json.dumps(options), n_states,
                                            list(map(float, xc0)), reference, contact_forces, _progress_callback(bar),
                                            cancel_inner(cancel))
    finally:
        bar.close()
    info = {"config": plant.config.name, "controller": {"type": "python", "callable": repr(controller)},
            "options": options, "x0": [float(v) for v in state0]}
    return SimResult(dict(raw), plant.config, info)
