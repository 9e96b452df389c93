"""Field schema and validation of scenario documents (see :mod:`cohydra.scenario`).

Every check raises :class:`~cohydra.errors.ConfigError` naming the dotted
field (``controller.k_p``, ``reference.poses[2][1]``, ``simulation.mode``).
Gains that may be one value or a list are returned as lists (the form the
Rust core reads); the counts that depend on the plant (3n joints, n_c
cylinders) are checked against the plant's configuration.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from .errors import ConfigError
from .rig_config import MAX_DELAY, RIG_LOOP_DEFAULTS, RigConfig

__all__ = ["TOP_KEYS", "CONTROLLER_TYPES", "REFERENCE_TYPES", "SIMULATION_DEFAULTS",
           "PLANT_KINDS", "RIG_CONTROLLER_TYPES", "RIG_SIMULATION_DEFAULTS",
           "check_top", "check_plant", "check_controller", "check_reference", "check_simulation", "check_expect",
           "check_rig_controller", "check_rig_simulation", "plant_kind"]

#: Top-level keys of a scenario document; True marks the required ones.
TOP_KEYS: dict[str, bool] = {
    "id": True, "title": True, "chapter": False, "thesis_figures": False, "thesis_reports": False,
    "notes": False, "plant": False, "rig": False, "controller": True, "reference": True, "simulation": True,
    "expect": False,
}
CONTROLLER_TYPES = ("proportional", "regulating", "tracking", "accel_feedback", "friction_tracking", "dsc")
#: Controllers that track a reference in object space and start at rest at its start point.
TRACKING_TYPES = ("tracking", "accel_feedback", "friction_tracking", "dsc")
REFERENCE_TYPES = ("step", "steps", "ptp", "sine", "travel")
#: Plant kinds: the planar benchmark (Ch. 2–7) and the single-axis rig (Ch. 8, :mod:`cohydra.rig`).
PLANT_KINDS = ("planar", "rig")
#: Controllers on the rig.
RIG_CONTROLLER_TYPES = ("dsc", "proportional")
#: Defaults of ``[simulation]`` for the rig (its loop is sampled only; 1 kHz, RK4 with 0.1 ms).
RIG_SIMULATION_DEFAULTS: dict[str, Any] = {"mode": "sampled", "period": 1e-3, "integrator": "rk4", "dt": 1e-4}
#: Defaults of the ``[simulation]`` table (the thesis scenarios are continuous-time, SPEC §4).
SIMULATION_DEFAULTS: dict[str, Any] = {
    "mode": "continuous", "period": 1e-3, "integrator": "dopri5", "rtol": 1e-6, "atol": 1e-8, "record_every": 1,
}


# --------------------------------------------------------------------------- primitive checks


def table(value: Any, field: str) -> dict[str, Any]:
    """A mapping with string keys, else ConfigError."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"must be a table, got {type(value).__name__}", field=field)
    for key in value:
        if not isinstance(key, str):
            raise ConfigError(f"keys must be strings, got {key!r}", field=field)
    return dict(value)


def known_keys(data: Mapping[str, Any], allowed: Mapping[str, Any] | tuple[str, ...], prefix: str) -> None:
    """Reject the first key of ``data`` that is not in ``allowed``."""
    for key in data:
        if key not in allowed:
            names = ", ".join(sorted(allowed))
            raise ConfigError(f"unknown field `{key}` (known: {names})", field=f"{prefix}{key}")


def number(value: Any, field: str, kind: str = "any") -> float:
    """A finite float; ``kind`` is ``"pos"`` (> 0), ``"nonneg"`` (≥ 0) or ``"any"``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"must be a number, got {value!r}", field=field)
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f"must be finite, got {value!r}", field=field)
    if kind == "pos" and out <= 0.0:
        raise ConfigError(f"must be positive, got {value!r}", field=field)
    if kind == "nonneg" and out < 0.0:
        raise ConfigError(f"must be non-negative, got {value!r}", field=field)
    return out


def integer(value: Any, field: str, minimum: int = 1) -> int:
    """An integer ≥ ``minimum`` (floats with no fraction are accepted)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
        raise ConfigError(f"must be an integer, got {value!r}", field=field)
    if int(value) < minimum:
        raise ConfigError(f"must be at least {minimum}, got {value!r}", field=field)
    return int(value)


def string(value: Any, field: str, choices: tuple[str, ...] | None = None) -> str:
    """A string, optionally one of ``choices``."""
    if not isinstance(value, str):
        raise ConfigError(f"must be a string, got {value!r}", field=field)
    if choices is not None and value not in choices:
        raise ConfigError(f"unknown value {value!r} (use one of: {', '.join(choices)})", field=field)
    return value


def boolean(value: Any, field: str) -> bool:
    """A boolean."""
    if not isinstance(value, bool):
        raise ConfigError(f"must be true or false, got {value!r}", field=field)
    return value


def vector(value: Any, field: str, lengths: tuple[int, ...] | None = None, kind: str = "any",
           scalar_ok: bool = False) -> list[float]:
    """A list of finite floats whose length is in ``lengths``; a scalar becomes ``[x]`` if allowed."""
    if scalar_ok and not isinstance(value, (list, tuple)):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"must be a list of numbers, got {value!r}", field=field)
    out = [number(v, f"{field}[{k}]", kind) for k, v in enumerate(value)]
    if lengths is not None and len(out) not in lengths:
        want = " or ".join(str(n) for n in sorted(set(lengths)))
        raise ConfigError(f"needs {want} values, got {len(out)}", field=field)
    return out


def pose(value: Any, field: str) -> list[float]:
    """A pose (x m, y m, ψ rad)."""
    return vector(value, field, (3,))


# --------------------------------------------------------------------------- tables


def check_top(data: Mapping[str, Any]) -> dict[str, Any]:
    """Top-level keys and the descriptive fields."""
    data = table(data, "<root>")
    known_keys(data, TOP_KEYS, "")
    for key, required in TOP_KEYS.items():
        if required and key not in data:
            raise ConfigError("is required", field=key)
    out = dict(data)
    out["id"] = string(data["id"], "id")
    if not out["id"]:
        raise ConfigError("must not be empty", field="id")
    for key in ("title", "thesis_figures", "thesis_reports", "notes"):
        if key in data:
            out[key] = string(data[key], key)
    if "chapter" in data:
        out["chapter"] = integer(data["chapter"], "chapter", minimum=1)
    return out


def plant_kind(data: Any) -> str:
    """``plant.kind``: ``"planar"`` (default) or ``"rig"``."""
    if not isinstance(data, Mapping):
        return "planar"
    return string(data.get("kind", "planar"), "plant.kind", PLANT_KINDS)


def check_plant(data: Any) -> dict[str, Any]:
    """``[plant]``: ``config`` (shipped name or path) and ``changes`` (dotted path → value)."""
    data = table(data if data is not None else {}, "plant")
    if plant_kind(data) == "rig":
        raise ConfigError("a rig plant is checked by cohydra.rig", field="plant.kind")
    data.pop("kind", None)
    known_keys(data, ("config", "changes"), "plant.")
    out = {"config": string(data.get("config", "magnum"), "plant.config")}
    out["changes"] = table(data.get("changes", {}), "plant.changes")
    return out


_Spec = Callable[[Any, str, dict[str, int]], Any]


def _gains(counts: Callable[[dict[str, int]], tuple[int, ...]], kind: str) -> _Spec:
    return lambda v, f, ctx: vector(v, f, counts(ctx), kind, scalar_ok=True)


def _num(kind: str) -> _Spec:
    return lambda v, f, ctx: number(v, f, kind)


def _choice(*choices: str) -> _Spec:
    return lambda v, f, ctx: string(v, f, choices)


def _f_int_d(v: Any, f: str, ctx: dict[str, int]) -> list[float]:
    n_int = 3 * (ctx["n"] - 1) if ctx.get("basis") == "full" else 3
    return vector(v, f, (0, n_int))


def _k_i(v: Any, f: str, ctx: dict[str, int]) -> list[float]:
    counts = {"payload": (1, 3), "general": (1, 3 * ctx["n"])}.get(ctx.get("variant", ""), (1, 3, 3 * ctx["n"]))
    return vector(v, f, counts, "nonneg", scalar_ok=True)


def _nominal(v: Any, f: str, ctx: dict[str, int]) -> dict[str, Any]:
    v = table(v, f)
    known_keys(v, ("config", "changes"), f + ".")
    return {"config": string(v.get("config", "magnum"), f + ".config"),
            "changes": table(v.get("changes", {}), f + ".changes")}


_JOINTS = lambda ctx: (1, 3 * ctx["n"])  # noqa: E731
_bool: _Spec = lambda v, f, ctx: boolean(v, f)  # noqa: E731
#: Robot adaptation gains (Γ_θ / w_θ): 8 values (every robot) or 8 n (robot by robot).
_robot_gains: _Spec = lambda v, f, ctx: vector(v, f, (8, 8 * ctx["n"]), "pos")  # noqa: E731
_CYLS = lambda ctx: (1, ctx["nc"])  # noqa: E731
_OBJ = lambda ctx: (1, 3)  # noqa: E731

REGULATING: dict[str, tuple[_Spec, bool]] = {
    "variant": (_choice("full", "payload", "general"), True),
    "k_p": (_gains(_JOINTS, "pos"), True),
    "gamma": (_gains(_CYLS, "pos"), True),
    "k_f": (_gains(_CYLS, "pos"), True),
    "k_i": (_k_i, False),
    "k_i_late": (_k_i, False),
    "k_i_switch_time": (_num("nonneg"), False),
    "k_int": (_num("nonneg"), False),
    "gamma_phi": (_gains(lambda ctx: (2, 2 * ctx["nc"]), "pos"), False),
    "f_int_d": (_f_int_d, False),
    "internal_basis": (_choice("thesis", "full"), False),
    "g_hat0": (lambda v, f, ctx: vector(v, f, (3,)), False),
    "g_e_hat0": (_gains(_JOINTS, "any"), False),
    "phi_hat0_scale": (_num("pos"), False),
    "adapt_on_applied_u": (lambda v, f, ctx: boolean(v, f), False),
    "adapt": (_bool, False),
    "nominal": (_nominal, False),
}
TRACKING: dict[str, tuple[_Spec, bool]] = {
    **{k: (_gains(_OBJ, "pos"), True) for k in ("lambda1", "lambda2", "k_p", "l_p", "k_d", "k_d2")},
    "k_f": (_gains(_CYLS, "pos"), True),
    "gamma_f": (_gains(_CYLS, "pos"), True),
    "gamma_theta_robot": (_robot_gains, False),
    "gamma_theta_object": (lambda v, f, ctx: vector(v, f, (2,), "pos"), False),
    "gamma_phi": (lambda v, f, ctx: vector(v, f, (2,), "pos"), False),
    "k_int": (_num("nonneg"), False),
    "f_int_d": (_f_int_d, False),
    "internal_basis": (_choice("thesis", "full"), False),
    "theta_hat0_scale_robot": (_num("pos"), False),
    "theta_hat0_scale_object": (_num("pos"), False),
    "phi_hat0_scale": (_num("pos"), False),
    "adapt": (_bool, False),
    "projection": (_bool, False),
    "bound_lower_scale": (_num("pos"), False),
    "bound_upper_scale": (_num("pos"), False),
    **{f"{p}_{w}": (_gains(lambda ctx: (1, 2 * ctx["nc"], 8 * ctx["n"] + 2), "any"), False)
       for p in ("theta", "phi") for w in ("lower", "upper")},
    "nominal": (_nominal, False),
}


def _abs_form(v: Any, f: str, ctx: dict[str, int]) -> dict[str, Any]:
    v = table(v, f)
    kind = string(v.get("type", "thesis"), f + ".type", ("thesis", "tanh"))
    if kind == "thesis":
        known_keys(v, ("type",), f + ".")
        return {"type": "thesis"}
    known_keys(v, ("type", "eps", "k_ds"), f + ".")
    for key in ("eps", "k_ds"):
        if key not in v:
            raise ConfigError("is required", field=f"{f}.{key}")
    return {"type": "tanh", "eps": number(v["eps"], f + ".eps", "pos"), "k_ds": number(v["k_ds"], f + ".k_ds", "nonneg")}


_PHI = lambda ctx: (2, 2 * ctx["nc"])  # noqa: E731
_FRICTION_COMMON: dict[str, tuple[_Spec, bool]] = {
    "k_f": (_gains(_CYLS, "pos"), False),
    "gamma_f": (_gains(_CYLS, "pos"), False),
    "k_int": (_num("nonneg"), False),
    "f_int_d": (_f_int_d, False),
    "internal_basis": (_choice("thesis", "full"), False),
    "theta_hat0_scale_robot": (_num("pos"), False),
    "theta_hat0_scale_object": (_num("pos"), False),
    "friction_hat0_scale": (_num("pos"), False),
    "phi_hat0_scale": (_num("pos"), False),
    "adapt": (_bool, False),
    "nominal": (_nominal, False),
}
_CH6_ADAPT: dict[str, tuple[_Spec, bool]] = {
    "gamma_theta_robot": (_robot_gains, False),
    "gamma_theta_object": (lambda v, f, ctx: vector(v, f, (2,), "pos"), False),
    "gamma_theta_sigma12": (_gains(_CYLS, "pos"), False),
    "gamma_phi": (_gains(_PHI, "pos"), False),
    **{k: (_gains(_CYLS, "pos"), False) for k in ("gamma_sigma0", "gamma_sigma1", "gamma_z0", "gamma_z1")},
}
ACCEL_FEEDBACK: dict[str, tuple[_Spec, bool]] = {
    **{k: (_gains(_OBJ, "pos"), False) for k in ("lambda", "k_d")},
    **_CH6_ADAPT, **_FRICTION_COMMON,
    "coriolis": (_choice("measured", "reference"), False),
    "z_hat0": (_gains(_CYLS, "any"), False),
}
_BOUNDS = {f"{p}_{w}": (_gains(lambda ctx: (1, 2 * ctx["nc"], 8 * ctx["n"] + 2 + ctx["nc"], ctx["nc"]), "any"), False)
           for p in ("theta", "phi", "sigma0", "sigma1") for w in ("lower", "upper")}
FRICTION_TRACKING: dict[str, tuple[_Spec, bool]] = {
    **{k: (_gains(_OBJ, "pos"), False) for k in ("lambda1", "lambda2", "k_p", "l_p", "k_d", "k_d2")},
    **_CH6_ADAPT, **_FRICTION_COMMON,
    "abs_form": (_abs_form, False),
    "projection": (_bool, False),
    "bound_lower_scale": (_num("pos"), False),
    "bound_upper_scale": (_num("pos"), False),
    **_BOUNDS,
}
DSC: dict[str, tuple[_Spec, bool]] = {
    **{k: (_gains(_OBJ, "pos"), False) for k in ("lambda", "k_d")},
    "tau0": (_gains(_CYLS, "pos"), False),
    "w_theta_robot": (_robot_gains, False),
    "w_theta_object": (lambda v, f, ctx: vector(v, f, (2,), "pos"), False),
    "w_theta_sigma12": (_gains(_CYLS, "pos"), False),
    "w_phi": (_gains(_PHI, "pos"), False),
    **{k: (_gains(_CYLS, "pos"), False) for k in ("w_sigma0", "w_sigma1", "gamma_z0", "gamma_z1")},
    "bound_lower_scale": (_num("pos"), False),
    "bound_upper_scale": (_num("pos"), False),
    **_BOUNDS,
    **_FRICTION_COMMON,
    "estimates_hat0": (lambda v, f, ctx: vector(v, f, (8 * ctx["n"] + 2 + 5 * ctx["nc"],)), False),
}
PROPORTIONAL: dict[str, tuple[_Spec, bool]] = {"gain": (_num("pos"), True)}
_CONTROLLERS = {"regulating": REGULATING, "tracking": TRACKING, "proportional": PROPORTIONAL,
                "accel_feedback": ACCEL_FEEDBACK, "friction_tracking": FRICTION_TRACKING, "dsc": DSC}


def _rig_nominal(v: Any, f: str, ctx: dict[str, int]) -> dict[str, Any]:
    v = dict(table(v, f))
    v.pop("kind", None)
    return RigConfig(v, field=f).to_dict()


_RIG_CYL = lambda ctx: (1, 2)  # noqa: E731
_RIG_COMMON: dict[str, tuple[_Spec, bool]] = {
    "nominal": (_rig_nominal, False),
    "alpha": (lambda v, f, ctx: vector(v, f, (2,), "nonneg"), False),
}
#: The DSC on the rig (thesis Table 8.1): θ = (m_rod1, m_rod2, m_o, σ12 per cylinder), so
#: w_theta_robot and w_theta_object take one value each; per-cylinder gains 1 or 2 values.
RIG_DSC: dict[str, tuple[_Spec, bool]] = {
    **{k: (_gains(lambda ctx: (1, 3), "pos"), False) for k in ("lambda", "k_d")},
    **{k: (_gains(_RIG_CYL, "pos"), False)
       for k in ("tau0", "k_f", "gamma_f", "w_theta_sigma12", "w_sigma0", "w_sigma1", "gamma_z0", "gamma_z1")},
    "w_theta_robot": (lambda v, f, ctx: vector(v, f, (1,), "pos", scalar_ok=True), False),
    "w_theta_object": (lambda v, f, ctx: vector(v, f, (1,), "pos", scalar_ok=True), False),
    "w_phi": (_gains(lambda ctx: (2, 4), "pos"), False),
    "k_int": (_num("nonneg"), False),
    "adapt": (_bool, False),
    # explicit initial [θ̂ (m_rod1, m_rod2, m_o, σ̂12 ×2), φ̂ (4), σ̂0 (2), σ̂1 (2)]
    "estimates_hat0": (lambda v, f, ctx: vector(v, f, (13,)), False),
    "f_int_d": (lambda v, f, ctx: vector(v, f, (0, 1), scalar_ok=True), False),
    **{k: (_num("pos"), False) for k in ("theta_hat0_scale_robot", "theta_hat0_scale_object", "friction_hat0_scale",
                                         "phi_hat0_scale", "bound_lower_scale", "bound_upper_scale")},
    **{f"{p}_{w}": (_gains(lambda ctx: (1, 2, 4, 5), "any"), False)
       for p in ("theta", "phi", "sigma0", "sigma1") for w in ("lower", "upper")},
    **_RIG_COMMON,
}
RIG_PROPORTIONAL: dict[str, tuple[_Spec, bool]] = {"gain": (_num("pos"), True), **_RIG_COMMON}
RIG_CONTROLLERS = {"dsc": RIG_DSC, "proportional": RIG_PROPORTIONAL}


def check_rig_controller(data: Any) -> dict[str, Any]:
    """``[controller]`` of a rig scenario: ``type`` = ``"dsc"`` | ``"proportional"`` and its gains."""
    data = table(data, "controller")
    if "type" not in data:
        raise ConfigError("is required", field="controller.type")
    kind = string(data["type"], "controller.type", RIG_CONTROLLER_TYPES)
    spec = RIG_CONTROLLERS[kind]
    known_keys(data, {"type": None, **spec}, "controller.")
    out: dict[str, Any] = {"type": kind}
    for key, (check, required) in spec.items():
        if key in data:
            out[key] = check(data[key], f"controller.{key}", {})
        elif required:
            raise ConfigError("is required", field=f"controller.{key}")
    if "alpha" in out and abs(sum(out["alpha"]) - 1.0) > 1e-9:
        raise ConfigError(f"load shares must sum to 1, got {out['alpha']}", field="controller.alpha")
    return out


def check_rig_simulation(data: Any) -> dict[str, Any]:
    """``[simulation]`` of a rig scenario: the rig's defaults, and the loop must be sampled."""
    data = table(data, "simulation")
    out = check_simulation({**RIG_SIMULATION_DEFAULTS, **data})
    if out["mode"] != "sampled":
        raise ConfigError("the rig's two-workstation loop is sampled only", field="simulation.mode")
    return out


def check_controller(data: Any, n_robots: int, n_cyl: int) -> dict[str, Any]:
    """``[controller]``: ``type`` and that type's gains (see :mod:`cohydra.scenario`)."""
    data = table(data, "controller")
    if "type" not in data:
        raise ConfigError("is required", field="controller.type")
    kind = string(data["type"], "controller.type", CONTROLLER_TYPES)
    spec = _CONTROLLERS[kind]
    known_keys(data, {"type": None, **spec}, "controller.")
    ctx: dict[str, Any] = {"n": n_robots, "nc": n_cyl, "variant": data.get("variant"),
                           "basis": data.get("internal_basis", "thesis")}
    out: dict[str, Any] = {"type": kind}
    for key, (check, required) in spec.items():
        if key in data:
            out[key] = check(data[key], f"controller.{key}", ctx)
        elif required:
            raise ConfigError("is required", field=f"controller.{key}")
    if ("k_i_late" in out) != ("k_i_switch_time" in out):
        missing = "k_i_switch_time" if "k_i_late" in out else "k_i_late"
        raise ConfigError("k_i_late and k_i_switch_time go together", field=f"controller.{missing}")
    return out


def check_reference(data: Any) -> dict[str, Any]:
    """``[reference]``: a ReferenceConfig of the Rust core, tagged by ``type``."""
    data = table(data, "reference")
    if "type" not in data:
        raise ConfigError("is required", field="reference.type")
    kind = string(data["type"], "reference.type", REFERENCE_TYPES)
    keys = {"step": ("pose",), "steps": ("times", "poses"), "ptp": ("start", "delta", "v_max", "a_max", "t0"),
            "sine": ("center", "axis", "amplitudes", "frequencies", "periods"),
            "travel": ("start", "axis", "travel", "frequency", "periods")}[kind]
    known_keys(data, ("type",) + keys, "reference.")
    for key in keys:
        if key not in data and key not in ("t0", "axis"):
            raise ConfigError("is required", field=f"reference.{key}")
    out: dict[str, Any] = {"type": kind}
    if kind == "step":
        out["pose"] = pose(data["pose"], "reference.pose")
    elif kind == "steps":
        out["times"] = vector(data["times"], "reference.times", kind="nonneg")
        if not out["times"]:
            raise ConfigError("must not be empty", field="reference.times")
        if out["times"][0] != 0.0:
            raise ConfigError(f"must be 0, got {out['times'][0]}", field="reference.times[0]")
        for k in range(1, len(out["times"])):
            if out["times"][k] <= out["times"][k - 1]:
                raise ConfigError("switching times must increase", field=f"reference.times[{k}]")
        if not isinstance(data["poses"], (list, tuple)) or len(data["poses"]) != len(out["times"]):
            raise ConfigError(f"needs one pose per entry of `times` ({len(out['times'])})", field="reference.poses")
        out["poses"] = [pose(p, f"reference.poses[{k}]") for k, p in enumerate(data["poses"])]
    elif kind == "ptp":
        out["start"] = pose(data["start"], "reference.start")
        out["delta"] = pose(data["delta"], "reference.delta")
        if not any(out["delta"]):
            raise ConfigError("must be non-zero", field="reference.delta")
        out["v_max"] = number(data["v_max"], "reference.v_max", "pos")
        out["a_max"] = number(data["a_max"], "reference.a_max", "pos")
        out["t0"] = number(data.get("t0", 0.0), "reference.t0", "nonneg")
    elif kind == "travel":
        out["start"] = pose(data["start"], "reference.start")
        out["axis"] = pose(data.get("axis", [1.0, 0.0, 0.0]), "reference.axis")
        if not any(out["axis"]):
            raise ConfigError("must be a non-zero vector", field="reference.axis")
        out["travel"] = number(data["travel"], "reference.travel", "nonneg")
        out["frequency"] = number(data["frequency"], "reference.frequency", "pos")
        out["periods"] = number(data["periods"], "reference.periods", "pos")
        if out["periods"] != int(out["periods"]):
            raise ConfigError(f"must be a whole number of periods, got {out['periods']}", field="reference.periods")
    else:
        out["center"] = pose(data["center"], "reference.center")
        out["axis"] = pose(data.get("axis", [0.0, 1.0, 0.0]), "reference.axis")
        if not any(out["axis"]):
            raise ConfigError("must be a non-zero vector", field="reference.axis")
        out["amplitudes"] = vector(data["amplitudes"], "reference.amplitudes", kind="nonneg")
        n = len(out["amplitudes"])
        if n == 0:
            raise ConfigError("must not be empty", field="reference.amplitudes")
        out["frequencies"] = vector(data["frequencies"], "reference.frequencies", (n,), "pos")
        out["periods"] = vector(data["periods"], "reference.periods", (n,), "pos")
        for k, p in enumerate(out["periods"]):
            if p != int(p):
                raise ConfigError(f"must be a whole number of periods, got {p}", field=f"reference.periods[{k}]")
    return out


def check_simulation(data: Any) -> dict[str, Any]:
    """``[simulation]``: duration and solver settings, defaults filled in."""
    data = table(data, "simulation")
    keys = ("duration", "mode", "period", "integrator", "dt", "rtol", "atol", "h_max", "max_steps", "record_every",
            "xc_method")
    known_keys(data, keys, "simulation.")
    if "duration" not in data:
        raise ConfigError("is required", field="simulation.duration")
    out = {**SIMULATION_DEFAULTS, **data}
    out["duration"] = number(out["duration"], "simulation.duration", "pos")
    out["mode"] = string(out["mode"], "simulation.mode", ("sampled", "continuous"))
    out["integrator"] = string(out["integrator"], "simulation.integrator", ("rk4", "dopri5"))
    if "xc_method" in out:
        out["xc_method"] = string(out["xc_method"], "simulation.xc_method", ("euler", "rk4"))
    for key in ("period", "dt", "rtol", "atol", "h_max"):
        if key in out:
            out[key] = number(out[key], f"simulation.{key}", "pos")
    out["record_every"] = integer(out["record_every"], "simulation.record_every")
    if "max_steps" in out:  # dopri5: stop the run after this many steps (0: no limit)
        out["max_steps"] = integer(out["max_steps"], "simulation.max_steps", minimum=0)
    if out["period"] > out["duration"]:
        raise ConfigError(f"the period {out['period']} s exceeds the duration {out['duration']} s",
                          field="simulation.period")
    if "dt" in out and out["dt"] > out["period"]:
        raise ConfigError(f"the step {out['dt']} s exceeds the period {out['period']} s", field="simulation.dt")
    return out


def _plain(value: Any, field: str) -> Any:
    if isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return number(value, field)
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{field}[{k}]") for k, v in enumerate(value)]
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{field}.{k}") for k, v in table(value, field).items()}
    raise ConfigError(f"unsupported value {value!r}", field=field)


def check_expect(data: Any) -> dict[str, Any]:
    """``[expect]``: free-form numbers and strings that the thesis reports."""
    return _plain(table(data if data is not None else {}, "expect"), "expect")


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
    data = table(data if data is not None else {}, "rig")
    known_keys(data, RIG_LOOP_DEFAULTS, "rig.")
    sensors = table(data.get("sensors", {}), "rig.sensors")
    known_keys(sensors, RIG_LOOP_DEFAULTS["sensors"], "rig.sensors.")
    out_s: dict[str, Any] = {}
    for key, default in RIG_LOOP_DEFAULTS["sensors"].items():
        value = sensors.get(key, default)
        field = f"rig.sensors.{key}"
        if key == "seed":
            out_s[key] = integer(value, field, minimum=0)
        elif key == "encoder_scale_error":
            eps = vector(value, field, lengths=(2,))
            for k, e in enumerate(eps):
                if abs(e) >= 0.5:
                    raise ConfigError(f"must satisfy |ε| < 0.5 (actuator {k + 1}), got {e!r}", field=f"{field}[{k}]")
            out_s[key] = eps
        else:
            out_s[key] = number(value, field, "nonneg")
    delay = integer(data.get("network_delay", RIG_LOOP_DEFAULTS["network_delay"]), "rig.network_delay", minimum=0)
    if delay > MAX_DELAY:
        raise ConfigError(f"at most {MAX_DELAY} samples, got {delay}", field="rig.network_delay")
    source = string(data.get("object_position", "actuator1"), "rig.object_position", ("actuator1", "actuator2", "local"))
    ref_source = string(data.get("reference_source", "sender"), "rig.reference_source", ("sender", "clock"))
    return {"sensors": out_s, "network_delay": delay, "object_position": source, "reference_source": ref_source}
