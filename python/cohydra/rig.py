"""The experimental rig of thesis Ch. 8 (SPEC §5) as a scenario kind.

Two single-axis double-rod cylinders on one line hold a two-part object joined
by a spring; two workstations, one per actuator, run the same controller and
exchange their readings over a link with a configurable delay. The Rust core
simulates it (``_core.simulate_rig``); this module holds the Python side:

* :class:`RigConfig`: the validated, normalized rig configuration (the rig's
  counterpart of :class:`cohydra.Config`: item access by dotted path,
  :meth:`~RigConfig.with_changes`, :meth:`~RigConfig.save`);
* :func:`cohydra._scenario_schema.check_rig_loop`: the ``[rig]`` table of a scenario (sensors, network);
* :func:`run_rig`: run a rig scenario (what :func:`cohydra.run` calls for
  ``plant.kind = "rig"``), with a progress bar;
* :func:`rig_metrics`, :func:`rig_summary`: the scalar metrics and the text summary
  of a rig result (the derived channels, piston speeds, the dry-friction part F_fc of
  LuGre and the DSC's estimate F̂_fc with workstation 1's speeds, come recorded by the core).

Rig results carry the channels of a planar run where they make sense: ``X``,
``X_d``, ``e`` (only column 0, the object position along the line = actuator 1's
side, is used), ``u``, ``p_in``, ``p_out``, ``z``, ``x_piston``, ``F``, ``F_fr``,
``F_int`` (column 0 = the spring tension, the internal force; negative =
squeezed), the controller states, and the loop's channels ``x_measured``,
``xdot_measured`` (the object position and velocity workstation 1 uses: with the default
``rig.object_position = "actuator1"`` its own encoder and filtered velocity),
``x_measured_ws2`` (the object position workstation 2 uses: with ``"actuator1"`` the one it
receives, delayed), ``load_cell``
(the noisy load-cell reading: the force of rod 1 on plate A, F_c¹ = m_AC Ẍ₁ − T, so that the
controllers take F_int ≈ −F_c¹ (8.3)), ``p_s`` (the nominal supply the controllers use),
``p_s_true`` (the plant's supply) and ``xdot_piston_ws1_1``, ``xdot_piston_ws1_2`` (the piston
speeds workstation 1's controller uses: its own filtered difference and actuator 2's, received
over the network; ``F_fc_hat`` is computed with them). The planar lifting forces and ground
reaction have no meaning on the horizontal rig and are dropped.

The ``[rig]`` table (:func:`cohydra._scenario_schema.check_rig_loop`, checked by the core's ``RigLoopConfig``;
its defaults: ``RIG_LOOP_DEFAULTS``, the same as ``check_rig_loop({})``) sets the
sensors (``sensors.encoder_scale_error``: the relative scale error of each encoder, default
``[0.005, 0.002]`` from Section 8.1), the network delay, where the object position comes from
(``object_position = "actuator1" | "actuator2" | "local"``) and where the receiving workstation
takes X^d from (``reference_source = "sender" | "clock"``). The linearization of the loop's
one-sample map (``_core.rig_loop_jacobian``, Rust ``sim::rig_loop::loop_jacobian``) is not part
of this module's API.
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any
from collections.abc import Mapping

import numpy as np

from . import _native
from .cancel import CancelToken
from .cancel import inner as cancel_inner
from .errors import ConfigError
from .result import SimResult
from .rig_config import (RigConfig, default_rig_config, is_rig_config_file, load_rig_config,
                         nominal_values)
from .rig_metrics import rig_metrics, rig_summary
from ._scenario_schema import check_rig_loop

if TYPE_CHECKING:  # pragma: no cover
    from .scenario_spec import Scenario

__all__ = ["RigConfig", "RIG_LOOP_DEFAULTS", "check_reference_in_strokes", "check_rig_loop", "default_rig_config", "is_rig_config_file",
           "load_rig_config", "nominal_values", "rig_metrics", "rig_summary", "run_rig"]


def __getattr__(name: str) -> Any:
    """``RIG_LOOP_DEFAULTS``: the ``[rig]`` table with every default filled in (the core's, computed on use)."""
    if name == "RIG_LOOP_DEFAULTS":
        return check_rig_loop({})
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------- running


def check_reference_in_strokes(cfg: RigConfig, reference: Mapping[str, Any], duration: float) -> None:
    """Raise :class:`ConfigError` (field ``reference``) if the reference would drive a piston out of its
    stroke: piston k follows x_k⁰ + d_k X^d(t) (checked every millisecond over the run)."""
    n = max(2, int(round(duration * 1000.0)) + 1)
    text, chunk, step = json.dumps(dict(reference)), 1_000_000, duration / (n - 1)
    xd_lo, xd_hi = math.inf, -math.inf
    for start in range(0, n, chunk):  # in chunks: bounded memory for a long run
        t = np.linspace(0.0, duration, n) if n <= chunk else (start + np.arange(min(chunk, n - start), dtype=np.float64)) * step
        xd = np.asarray(_native.ext.reference_eval(text, t)["x"])[:, 0]
        xd_lo, xd_hi = min(xd_lo, float(xd.min())), max(xd_hi, float(xd.max()))
    for k, act in enumerate(cfg["actuators"]):
        # x0 + d X^d is monotone in X^d (d = ±1): its extremes are those of X^d mapped
        ends = [float(act["x0"]) + float(act["direction"]) * v for v in (xd_lo, xd_hi)]
        lo, hi = min(ends), max(ends)
        if lo < 0.0 or hi > float(act["stroke"]):
            raise ConfigError(f"drives the piston of actuator {k + 1} to [{lo:.4f}, {hi:.4f}] m, outside its stroke "
                              f"0 … {act['stroke']} m (x0 = {act['x0']} m, direction {act['direction']:+g})",
                              field="reference")


def run_rig(sc: Scenario, progress: bool = True, cancel: CancelToken | None = None) -> SimResult:
    """Run a rig scenario through ``_core.simulate_rig`` (at rest at the start, as the thesis's runs);
    ``cancel`` as for :func:`cohydra.run`."""
    from tqdm import tqdm

    from ._common import progress_callback as _progress_callback

    cfg: RigConfig = sc.plant_config
    spec, opts, loop = sc.controller_spec(), sc.options(), sc.rig
    check_reference_in_strokes(cfg, spec["reference"], float(opts["duration"]))
    bar = tqdm(total=100, disable=not progress, desc=f"simulating {sc.id} (rig)", unit="%", leave=False)
    try:
        raw = _native.ext.simulate_rig(cfg.to_json(), json.dumps(spec), json.dumps(opts), json.dumps(loop),
                                       None, _progress_callback(bar), json.dumps(spec["reference"]), cancel_inner(cancel))
    finally:
        bar.close()
    x0, _ = _native.ext.rig_initial_state(cfg.to_json())
    ctrl_info = {k: v for k, v in spec.items() if k != "nominal"}
    if "nominal" in spec:
        ctrl_info["nominal"] = spec["nominal"].get("name")
    info = {
        "scenario": sc.to_dict(),
        "plant_kind": "rig",
        "config": cfg.name,
        "controller": ctrl_info,
        "options": {**opts, "mode": "sampled"},
        "rig": loop,
        "x0": [float(v) for v in np.asarray(x0)],
    }
    return SimResult(dict(raw), cfg, info, scenario=sc)


# --------------------------------------------------------------------------- derived channels
