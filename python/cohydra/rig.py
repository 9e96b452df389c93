"""The experimental rig of thesis Ch. 8 (SPEC §5) as a scenario kind.

Two single-axis double-rod cylinders on one line hold a two-part object joined
by a spring; two workstations, one per actuator, run the same controller and
exchange their readings over a link with a configurable delay. The Rust core
simulates it (``_core.simulate_rig``); this module holds the Python side:

* :class:`RigConfig`: the validated, normalized rig configuration (the rig's
  counterpart of :class:`cohydra.Config`: item access by dotted path,
  :meth:`~RigConfig.with_changes`, :meth:`~RigConfig.save`);
* :func:`check_rig_loop`: the ``[rig]`` table of a scenario (sensors, network);
* :func:`run_rig`: run a rig scenario (what :func:`cohydra.run` calls for
  ``plant.kind = "rig"``), with a progress bar;
* :func:`rig_channels`, :func:`rig_metrics`, :func:`rig_summary`: the derived
  channels (piston speeds, the dry-friction part F_fc of LuGre and its DSC estimate
  F̂_fc), the scalar metrics and the text summary of a rig result.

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

The ``[rig]`` table (:func:`check_rig_loop`, defaults :data:`RIG_LOOP_DEFAULTS`) sets the
sensors (``sensors.encoder_scale_error``: the relative scale error of each encoder, default
``[0.005, 0.002]`` from Section 8.1), the network delay, where the object position comes from
(``object_position = "actuator1" | "actuator2" | "local"``) and where the receiving workstation
takes X^d from (``reference_source = "sender" | "clock"``). The linearization of the loop's
one-sample map (``_core.rig_loop_jacobian``, Rust ``sim::rig_loop::loop_jacobian``) is not part
of this module's API.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _toml
from ._native import core, pure
from .config import _Dotted, format_path, parse_path
from .errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from .result import SimResult
    from .scenario import Scenario

__all__ = ["RigConfig", "RIG_LOOP_DEFAULTS", "check_rig_loop", "default_rig_config", "load_rig_config",
           "rig_channels", "rig_metrics", "rig_summary", "run_rig"]

#: Defaults of the ``[rig]`` table (thesis Section 8.1 where it says; noise levels assumed).
RIG_LOOP_DEFAULTS: dict[str, Any] = {
    "sensors": {"encoder_resolution": 3.8e-5, "encoder_scale_error": [0.005, 0.002], "velocity_cutoff_hz": 50.0,
                "pressure_noise": 2.0e4, "load_cell_noise": 2.0, "seed": 0},
    "network_delay": 1,
    "object_position": "actuator1",
    "reference_source": "sender",
}
_MAX_DELAY = 64
#: Samples after which the rig's errors are reported as ``error_after_start`` (s).
START_TRANSIENT = 0.5


# --------------------------------------------------------------------------- configuration


def _merge(base: Any, over: Any) -> Any:
    """``over`` laid over ``base``: tables key by key, lists of tables element by element."""
    if isinstance(base, dict) and isinstance(over, Mapping):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merge(base[k], v) if k in base else v
        return out
    if isinstance(base, list) and isinstance(over, (list, tuple)) and len(base) == len(over) \
            and all(isinstance(b, dict) for b in base):
        return [_merge(b, o) for b, o in zip(base, over, strict=True)]
    return over


def default_rig_config() -> dict[str, Any]:
    """The core's default rig (SPEC §5) as nested dicts."""
    return json.loads(pure("rig_config_normalized", "{}"))


def _normalize(data: Mapping[str, Any], prefix: str = "plant") -> dict[str, Any]:
    """Fill defaults (partial tables are laid over the default rig) and validate in the core."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"must be a table, got {type(data).__name__}", field=prefix)
    merged = _merge(default_rig_config(), dict(data))
    acts = merged.get("actuators")
    if isinstance(acts, list) and len(acts) != 2:
        raise ConfigError(f"the rig has 2 actuators, got {len(acts)}", field=f"{prefix}.actuators")
    try:
        text = pure("rig_config_normalized", json.dumps(merged, allow_nan=True))
    except ConfigError as err:
        field = err.field or prefix
        if prefix != "plant" and field.startswith("plant"):
            field = prefix + field[len("plant"):]
        raise ConfigError(err.message, field=field) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc), field=prefix) from None
    return json.loads(text)


class RigConfig(_Dotted):
    """A validated, normalized rig configuration (``[plant]`` of a rig scenario without ``kind``).

    Fields (SI units; defaults of SPEC §5): ``name``; ``hydraulics`` (supply_pressure,
    return_pressure, u_max, bulk_modulus, line_volume, valve_lag, supply_ripple,
    supply_ripple_hz, supply_droop, supply_tau); ``actuators`` (2 × stroke, area,
    rated_flow_lpm, rise_time, moving_mass, direction, x0); ``friction`` (LuGre sigma0,
    sigma1, sigma2, f_st, f_sl, v_s); ``object`` (mass_1, mass_2, stiffness, damping,
    rigid, f_int0). Partial tables are laid over the defaults.
    """

    kind = "rig"
    __slots__ = ("_data", "_source")

    def __init__(self, data: Mapping[str, Any] | None = None, source: str | None = None, field: str = "plant") -> None:
        self._data = _normalize(data or {}, field)
        self._source = source

    @property
    def name(self) -> str:
        """The ``name`` field."""
        return str(self._data.get("name") or "rig")

    @property
    def source(self) -> str | None:
        """Where it came from, if known."""
        return self._source

    @property
    def n_cylinders(self) -> int:
        """Number of cylinders (2)."""
        return 2

    @property
    def n_robots(self) -> int:
        """Number of "robots" (one cylinder each: 2)."""
        return 2

    def with_changes(self, changes: Mapping[str, Any]) -> RigConfig:
        """A new RigConfig with dotted paths changed (``"hydraulics.valve_lag"``, ``"actuators[0].x0"``)."""
        data = self.to_dict()
        for path, value in changes.items():
            tokens = parse_path(path)
            node: Any = data
            for depth, tok in enumerate(tokens[:-1]):
                try:
                    node = node[tok]
                except (KeyError, IndexError, TypeError):
                    raise ConfigError("no such field", field="plant." + format_path(tokens[: depth + 1])) from None
            last = tokens[-1]
            if isinstance(last, int):
                if not isinstance(node, list) or not 0 <= last < len(node):
                    raise ConfigError("index out of range", field="plant." + path)
                node[last] = value
            elif value is None:
                node.pop(last, None)
            else:
                node[last] = value
        return RigConfig(data, self._source)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the normalized configuration as TOML (``kind = "rig"`` first); return the path."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        header = f"cohydra rig configuration {self.name!r} (thesis Ch. 8; normalized, defaults filled in). SI units."
        target.write_text(_toml.dumps({"kind": "rig", **self._data}, header), encoding="utf-8")
        return target

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RigConfig):
            return NotImplemented
        return self._data == other._data

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        h, o = self._data["hydraulics"], self._data["object"]
        return (f"RigConfig(name={self.name!r}, supply={h['supply_pressure'] / 1e6:g} MPa, "
                f"droop={h['supply_droop']:g}, ripple={h['supply_ripple']:g}, valve_lag={h['valve_lag']}, "
                f"object={o['mass_1'] + o['mass_2']:g} kg, rigid={o['rigid']})")


def load_rig_config(source: str | os.PathLike[str] | Mapping[str, Any]) -> RigConfig:
    """A rig configuration from a mapping or a TOML file written by :meth:`RigConfig.save`."""
    if isinstance(source, Mapping):
        data = dict(source)
        label = None
    else:
        from .config import _read_toml

        path = Path(source)
        data = _read_toml(path.read_text(encoding="utf-8"), str(path))
        label = str(path)
    data.pop("kind", None)
    return RigConfig(data, label)


def is_rig_config_file(path: str | os.PathLike[str]) -> bool:
    """Whether a saved ``config.toml`` holds a rig configuration."""
    import tomllib

    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8")).get("kind") == "rig"
    except (OSError, ValueError):
        return False


def check_rig_loop(data: Any) -> dict[str, Any]:
    """The ``[rig]`` table: ``sensors`` (encoder_resolution m, velocity_cutoff_hz Hz, pressure_noise Pa,
    load_cell_noise N, all ≥ 0 (0 = ideal); encoder_scale_error, the relative scale error of each actuator's
    cable encoder (two numbers, |ε| < 0.5; the reading is (1 + ε_i)(x_i − x_i⁰), Section 8.1: about 0.5 % and
    0.2 %, the default ``[0.005, 0.002]``; ``[0, 0]`` is the exact scale); seed, an integer ≥ 0),
    ``network_delay`` (samples, 0–64), ``object_position`` (``"actuator1"``, the default: both workstations
    use actuator 1's encoder, workstation 2 over the network, Section 8.2.3; ``"actuator2"``: both use
    actuator 2's, workstation 1 over the network, Section 8.2.1; ``"local"``: each its own encoder) and
    ``reference_source`` (``"sender"``, the default: the workstation that receives the object position
    receives the desired trajectory with it, Section 8.2.1, so it evaluates X^d of that sample; ``"clock"``:
    it evaluates X^d at its own clock, pairing a delayed position with the current X^d; no effect with
    ``"local"``). Returns the table with every default filled in."""
    from . import _scenario_schema as schema

    data = schema.table(data if data is not None else {}, "rig")
    schema.known_keys(data, RIG_LOOP_DEFAULTS, "rig.")
    sensors = schema.table(data.get("sensors", {}), "rig.sensors")
    schema.known_keys(sensors, RIG_LOOP_DEFAULTS["sensors"], "rig.sensors.")
    out_s: dict[str, Any] = {}
    for key, default in RIG_LOOP_DEFAULTS["sensors"].items():
        value = sensors.get(key, default)
        field = f"rig.sensors.{key}"
        if key == "seed":
            out_s[key] = schema.integer(value, field, minimum=0)
        elif key == "encoder_scale_error":
            eps = schema.vector(value, field, lengths=(2,))
            for k, e in enumerate(eps):
                if abs(e) >= 0.5:
                    raise ConfigError(f"must satisfy |ε| < 0.5 (actuator {k + 1}), got {e!r}", field=f"{field}[{k}]")
            out_s[key] = eps
        else:
            out_s[key] = schema.number(value, field, "nonneg")
    delay = schema.integer(data.get("network_delay", RIG_LOOP_DEFAULTS["network_delay"]), "rig.network_delay", minimum=0)
    if delay > _MAX_DELAY:
        raise ConfigError(f"at most {_MAX_DELAY} samples, got {delay}", field="rig.network_delay")
    source = schema.string(data.get("object_position", "actuator1"), "rig.object_position", ("actuator1", "actuator2", "local"))
    ref_source = schema.string(data.get("reference_source", "sender"), "rig.reference_source", ("sender", "clock"))
    return {"sensors": out_s, "network_delay": delay, "object_position": source, "reference_source": ref_source}


# --------------------------------------------------------------------------- running


def check_reference_in_strokes(cfg: RigConfig, reference: Mapping[str, Any], duration: float) -> None:
    """Raise :class:`ConfigError` (field ``reference``) if the reference would drive a piston out of its
    stroke: piston k follows x_k⁰ + d_k X^d(t) (checked every millisecond over the run)."""
    t = np.linspace(0.0, duration, max(2, int(round(duration * 1000.0)) + 1))
    xd = np.asarray(core().reference_eval(json.dumps(dict(reference)), t)["x"])[:, 0]
    for k, act in enumerate(cfg["actuators"]):
        xp = float(act["x0"]) + float(act["direction"]) * xd
        lo, hi = float(xp.min()), float(xp.max())
        if lo < 0.0 or hi > float(act["stroke"]):
            raise ConfigError(f"drives the piston of actuator {k + 1} to [{lo:.4f}, {hi:.4f}] m, outside its stroke "
                              f"0 … {act['stroke']} m (x0 = {act['x0']} m, direction {act['direction']:+g})",
                              field="reference")


def run_rig(sc: Scenario, progress: bool = True) -> SimResult:
    """Run a rig scenario through ``_core.simulate_rig`` (at rest at the start, as the thesis's runs)."""
    from tqdm import tqdm

    from .result import SimResult
    from ._common import progress_callback as _progress_callback

    cfg: RigConfig = sc.plant_config
    spec, opts, loop = sc.controller_spec(), sc.options(), sc.rig
    check_reference_in_strokes(cfg, spec["reference"], float(opts["duration"]))
    bar = tqdm(total=100, disable=not progress, desc=f"simulating {sc.id} (rig)", unit="%", leave=False)
    try:
        raw = core().simulate_rig(cfg.to_json(), json.dumps(spec), json.dumps(opts), json.dumps(loop),
                                  None, _progress_callback(bar))
    finally:
        bar.close()
    x0, _ = core().rig_initial_state(cfg.to_json())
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


def _stribeck(fr: Mapping[str, Any], v: np.ndarray) -> np.ndarray:
    return float(fr["f_sl"]) + (float(fr["f_st"]) - float(fr["f_sl"])) * np.exp(-((v / float(fr["v_s"])) ** 2))


def nominal_values(cfg: RigConfig) -> dict[str, np.ndarray]:
    """The nominal parameters the DSC adapts, from a rig configuration.

    ``theta`` = (m_rod1, m_rod2, m_o, σ12, σ12) (σ12 = σ1 + σ2 per cylinder), ``phi`` (2, 2) =
    (β K K_sp, β) per cylinder (K = rated flow / √(10.5 MPa), K_sp = 1/u_max), ``sigma0``, ``sigma1`` (2).
    """
    d = cfg.to_dict()
    acts, fr, h = d["actuators"], d["friction"], d["hydraulics"]
    s12 = float(fr["sigma1"]) + float(fr["sigma2"])
    theta = [acts[0]["moving_mass"], acts[1]["moving_mass"], d["object"]["mass_1"] + d["object"]["mass_2"], s12, s12]
    phi = [[h["bulk_modulus"] * a["rated_flow_lpm"] / 60000.0 / np.sqrt(10.5e6) / h["u_max"], h["bulk_modulus"]]
           for a in acts]
    return {"theta": np.asarray(theta, float), "phi": np.asarray(phi, float),
            "sigma0": np.full(2, float(fr["sigma0"])), "sigma1": np.full(2, float(fr["sigma1"]))}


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
    from ._metrics import _tail, reference_segments
    from ._common import by_name as _by_name
    from ._common import json_safe as _json_safe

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
    from ._common import fmt as _fmt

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
