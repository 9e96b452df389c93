"""Thesis scenarios (SPEC §6): TOML files that fix a plant, a controller, a reference and the solver.

``cohydra.run("R1")`` loads the shipped scenario ``cohydra/scenarios/R1.toml``,
builds the plant, the initial state and the controller, runs the closed loop
in the Rust core and returns a :class:`~cohydra.SimResult` that knows its
scenario (figures, metrics, files).

Schema (SI units; unknown keys and bad values raise
:class:`~cohydra.ConfigError` naming the dotted field, e.g. ``controller.k_p``)::

    id = "R1"                      # required; shipped files are named <id>.toml
    title = "..."                  # required, one line
    chapter = 3                    # thesis chapter (selects the figure set)
    thesis_figures = "3.2–3.7"     # the thesis figures reproduced
    thesis_reports = "..."         # what the thesis reports
    notes = "..."                  # choices made here (gains, assumptions)

    [plant]
    config = "magnum"              # shipped configuration name, or a TOML path
                                   # (relative to the scenario file's folder)
    changes = { "friction.model" = "lugre", "robots[0].alpha" = 0.6 }
                                   # dotted overrides, see Config.with_changes

    [controller]
    type = "regulating"            # "proportional" | "regulating" | "tracking" | "accel_feedback" |
                                   # "friction_tracking" | "dsc"
    # proportional: gain (V/m)
    # regulating (Ch. 3, joint space): variant = "full" | "payload" | "general",
    #   k_p (N m/rad; 1 or 3n), gamma (m/N; 1 or n_c), k_f (1/s; 1 or n_c),
    #   k_i (1/s; payload: 1 or 3 object-space values, general: 1 or 3n),
    #   k_i_late + k_i_switch_time (s) (K_I from that time on), k_int, gamma_phi (2 or 2 n_c),
    #   f_int_d ([] or 3 values), internal_basis = "thesis" | "full", g_hat0 (3),
    #   g_e_hat0 (1 or 3n), phi_hat0_scale, adapt_on_applied_u, adapt
    # tracking (Ch. 4, object space): lambda1, lambda2, k_p, l_p, k_d, k_d2 (1 or 3 values),
    #   k_f, gamma_f (1 or n_c), gamma_theta_robot (8 = every robot, or 8n = robot by robot),
    #   gamma_theta_object (2), gamma_phi (2), k_int, f_int_d, internal_basis,
    #   theta_hat0_scale_robot, theta_hat0_scale_object, phi_hat0_scale,
    #   projection = true|false (default false: the discontinuous projection (7.10) on θ̂, φ̂),
    #   bound_lower_scale / bound_upper_scale (× nominal; default 0.1 / 10),
    #   theta_lower/theta_upper, phi_lower/phi_upper (explicit bounds)
    # every adaptive controller (regulating payload/general, tracking, accel_feedback,
    #   friction_tracking, dsc, rig dsc): adapt = true|false (default true; false holds every
    #   parameter estimate at its initial value exactly, state observers keep running;
    #   *_hat0_scale = 1 then gives exact estimates when the nominal is the plant)
    # accel_feedback (6.1), friction_tracking (6.2), dsc (Ch. 7): every gain has the thesis's
    #   default (Sections 6.3 and 7.2); see the Rust docs of AccelFeedbackConfig,
    #   FrictionTrackingConfig and DscConfig for the field list (lambda, lambda1/2, k_p, l_p,
    #   k_d, k_d2, tau0, k_f, gamma_f, gamma_theta_* / w_theta_*, gamma_phi / w_phi,
    #   gamma_sigma0/1 / w_sigma0/1, gamma_z0/1, k_int, f_int_d, abs_form = {type = "tanh",
    #   eps, k_ds}, coriolis = "measured" | "reference", projection bounds *_lower/*_upper,
    #   bound_lower_scale/bound_upper_scale, *_hat0_scale; friction_tracking also
    #   projection = true|false (default false) with theta_/phi_/sigma0_/sigma1_lower/upper;
    #   gamma_theta_robot / w_theta_robot take 8 or 8n values; dsc also estimates_hat0: explicit
    #   initial [θ̂, φ̂, σ̂0, σ̂1] in state order, 8n + 2 + 5 n_c values, default the scales).
    # Scalars are wrapped into lists where the core takes a list.
    [controller.nominal]           # optional: the configuration the controller's model is
    config = "magnum"              # built from (default: the plant's own configuration)
    changes = {}

    [reference]                    # the core's ReferenceConfig, tagged by type:
    type = "step"                  # step: pose | steps: times, poses
    pose = [1.15, -0.35, 0.0]      # ptp: start, delta, v_max, a_max, t0 (0)
                                   # sine: center, axis ([0, 1, 0]), amplitudes, frequencies, periods
                                   # Regulating controllers take step/steps (they become the
                                   # controller's `targets`); proportional takes a step.

    [simulation]
    duration = 20.0                # s (required)
    mode = "continuous"            # "sampled" | "continuous" (default continuous, SPEC §4)
    period = 1e-3                  # controller period; in continuous mode the output grid (s)
    integrator = "dopri5"          # "rk4" (step dt) | "dopri5" (rtol, atol, h_max, max_steps); default dopri5
    #                                max_steps: stop the run after that many dopri5 steps, accepted and
    #                                rejected (default 0: no limit); the run keeps what it recorded and
    #                                metrics["stopped"]["reason"] reads "step limit (N) reached ..."
    rtol = 1e-6
    atol = 1e-8
    record_every = 10              # record every k-th period
    xc_method = "euler"            # sampled mode: controller states by "euler" or "rk4" (measurement held)

    [expect]                       # free-form numbers/strings the thesis reports (report table)

Initial state: regulating and proportional scenarios start from the
configuration's initial state (at rest on the ground, SPEC §2); tracking ones
at rest at the reference's start pose, off the ground.

The test rig (thesis Ch. 8, SPEC §5; :mod:`cohydra.rig`) is a second plant kind.
Its fields sit directly under ``[plant]`` (partial tables are laid over the rig's
defaults; the validated scenario holds the full normalized rig), so dotted paths
such as ``plant.hydraulics.valve_lag`` or ``plant.actuators[0].x0`` work in
:meth:`Scenario.with_changes`::

    [plant]
    kind = "rig"                   # default "planar" (the [plant] config/changes form above)
    name = "rig"
    hydraulics = { supply_droop = 0.1, supply_ripple = 0.08, valve_lag = true }
                                   # supply_pressure, return_pressure, u_max, bulk_modulus,
                                   # line_volume, supply_ripple_hz, supply_tau
    # actuators = [{ ... }, { ... }]  stroke, area, rated_flow_lpm, rise_time, moving_mass,
    #                                 direction (+1/−1), x0
    # friction = { ... }              LuGre sigma0, sigma1, sigma2, f_st, f_sl, v_s
    # object = { ... }                mass_1, mass_2, stiffness, damping, rigid, f_int0

    [rig]                          # the two-workstation loop (defaults shown)
    network_delay = 1              # samples (0–64)
    object_position = "actuator1"  # both use actuator 1's encoder, workstation 2 receives it late
                                   # (Section 8.2.3); "actuator2": actuator 2's, workstation 1
                                   # receives it late (Section 8.2.1); "local": each its own encoder
    reference_source = "sender"    # the receiver of the object position evaluates X^d of the sample
                                   # the position comes from (X^d travels with it, Section 8.2.1);
                                   # "clock": X^d at the receiver's own clock (no effect with "local")
    sensors = { encoder_resolution = 3.8e-5, velocity_cutoff_hz = 50.0, pressure_noise = 2.0e4,
                load_cell_noise = 2.0, seed = 0, encoder_scale_error = [0.005, 0.002] }
                                   # 0 = ideal sensor; encoder_scale_error: the relative scale error
                                   # ε_i of each encoder (Section 8.1), it reads (1 + ε_i)(x_i − x_i⁰);
                                   # |ε_i| < 0.5, [0, 0] = exact scale

    [controller]
    type = "dsc"                   # or "proportional" (gain, V/m per actuator)
    # dsc: the DscConfig fields with the rig's θ = (m_rod1, m_rod2, m_o, σ12 ×2):
    #   w_theta_robot (1 value), w_theta_object (1), w_theta_sigma12 (1 or 2), w_phi (2 or 4),
    #   per-cylinder gains (tau0, k_f, gamma_f, w_sigma0/1, gamma_z0/1) 1 or 2 values, f_int_d (1),
    #   adapt = true|false (default true: false holds every estimate at its initial value),
    #   estimates_hat0 (13: explicit initial θ̂ (m_rod1, m_rod2, m_o, σ̂12 ×2), φ̂ (4), σ̂0, σ̂1 (2 each));
    # both: optional alpha = [a1, a2] (load shares; default the plate masses) and a
    #   [controller.nominal] rig table (default: the plant's own rig)

    [reference]
    type = "travel"                # X^d = start + axis · travel/2 · (1 − cos 2πft); also sine, ptp
    start = [0.0, 0.0, 0.0]
    axis = [1.0, 0.0, 0.0]
    travel = 0.12
    frequency = 0.2
    periods = 2.0

    [simulation]                   # rig defaults: mode "sampled" (the only one), period 1e-3,
    duration = 10.0                # integrator "rk4", dt 1e-4

A rig scenario starts at rest at the rig's initial state (the reference's start
is the object displacement 0).
"""

from __future__ import annotations

import copy
import json
import os
import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, Union

import numpy as np
from tqdm import tqdm

from . import _scenario_schema as schema
from . import _toml
from ._native import core, pure
from .config import Config, _read_toml, available_configs, load_config, parse_path
from .errors import ConfigError
from .plant import Plant
from .result import SimResult

__all__ = ["Scenario", "list_scenarios", "load_scenario", "run"]

ScenarioSource = Union[str, "os.PathLike[str]", Mapping[str, Any], "Scenario"]
_ID = re.compile(r"^[A-Za-z0-9_-]+$")
_SHIPPED_DIR = "scenarios"


def _natural(name: str) -> list[Any]:
    return [int(tok) if tok.isdigit() else tok for tok in re.split(r"(\d+)", name)]


def list_scenarios() -> list[str]:
    """Ids of the shipped scenarios (``R1``, ``R1t``, ``R2``, …), in natural order."""
    folder = resources.files("cohydra").joinpath(_SHIPPED_DIR)
    if not folder.is_dir():
        return []
    return sorted((p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")), key=_natural)


def _config_from(spec: Mapping[str, Any], base_dir: Path | None, field: str) -> Config:
    """Load ``spec["config"]`` (name or path) and apply ``spec["changes"]``; errors name ``field``."""
    src = spec["config"]
    if base_dir is not None and src not in available_configs() and not Path(src).is_absolute():
        candidate = base_dir / src
        if candidate.is_file():
            src = str(candidate)
    try:
        cfg = load_config(src)
    except ConfigError as err:
        raise ConfigError(err.message, field=f"{field}.config") from None
    if not spec["changes"]:
        return cfg
    try:
        return cfg.with_changes(spec["changes"])
    except ConfigError as err:
        sub = f"{field}.changes" + (f".{err.field}" if err.field else "")
        raise ConfigError(err.message, field=sub) from None


def _set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set (or, for ``None``, remove) a dotted path in nested dicts/lists."""
    for prefix in ("plant.changes.", "controller.nominal.changes."):
        if path.startswith(prefix):  # the rest is one key of a `changes` table (it has dots itself)
            node = data
            for key in prefix.strip(".").split("."):
                node = node.setdefault(key, {})
            key = path[len(prefix):]
            if value is None:
                node.pop(key, None)
            else:
                node[key] = value
            return
    tokens = parse_path(path)
    node: Any = data
    for tok, nxt in zip(tokens[:-1], tokens[1:], strict=True):
        if isinstance(tok, int):
            if not isinstance(node, list) or not 0 <= tok < len(node):
                raise ConfigError("index out of range", field=path)
            node = node[tok]
        else:
            if not isinstance(node, dict):
                raise ConfigError("is not a table", field=path)
            if node.get(tok) is None:
                node[tok] = [] if isinstance(nxt, int) else {}
            node = node[tok]
    last = tokens[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not 0 <= last < len(node):
            raise ConfigError("index out of range", field=path)
        node[last] = value
    elif not isinstance(node, dict):
        raise ConfigError("is not a table", field=path)
    elif value is None:
        node.pop(last, None)
    else:
        node[last] = value


class Scenario:
    """A validated scenario: plant, controller, reference, solver settings and expectations.

    Parameters
    ----------
    data:
        A mapping shaped like the TOML document (see the module docstring).
    source:
        Where it came from (shipped id or file path), for messages.
    base_dir:
        Folder against which a relative ``plant.config`` path is resolved.
    """

    def __init__(self, data: Mapping[str, Any], source: str | None = None, base_dir: Path | None = None) -> None:
        top = schema.check_top(data)
        self._source = source
        self._base_dir = base_dir
        if schema.plant_kind(top.get("plant")) == "rig":
            self._init_rig(top)
            return
        if "rig" in top:
            raise ConfigError('the [rig] table belongs to a rig scenario (plant.kind = "rig")', field="rig")
        plant = schema.check_plant(top.get("plant"))
        self._config = _config_from(plant, base_dir, "plant")
        n, nc = self._config.n_robots, self._config.n_cylinders
        controller = schema.check_controller(top["controller"], n, nc)
        self._nominal = _config_from(controller["nominal"], base_dir, "controller.nominal") \
            if "nominal" in controller else None
        reference = schema.check_reference(top["reference"])
        kind, rtype = controller["type"], reference["type"]
        allowed = {"proportional": ("step",), "regulating": ("step", "steps")}.get(kind, schema.REFERENCE_TYPES)
        if rtype not in allowed:
            raise ConfigError(f"a {kind} controller takes a reference of type {' or '.join(allowed)}, "
                              f"got {rtype!r}", field="reference.type")
        self._data: dict[str, Any] = {
            **{k: top[k] for k in ("id", "title", "chapter", "thesis_figures", "thesis_reports", "notes") if k in top},
            "plant": plant, "controller": controller, "reference": reference,
            "simulation": schema.check_simulation(top["simulation"]),
            "expect": schema.check_expect(top.get("expect")),
        }
        self._check_reference_in_core()

    def _init_rig(self, top: dict[str, Any]) -> None:
        """A rig scenario (``plant.kind = "rig"``, thesis Ch. 8; see :mod:`cohydra.rig`)."""
        from .rig import RigConfig, check_rig_loop

        raw = schema.table(top["plant"], "plant")
        fields = {k: v for k, v in raw.items() if k != "kind"}
        known_keys = ("name", "hydraulics", "actuators", "friction", "object")
        schema.known_keys(fields, known_keys, "plant.")
        self._config = RigConfig(fields)
        controller = schema.check_rig_controller(top["controller"])
        self._nominal = RigConfig(controller["nominal"], field="controller.nominal") if "nominal" in controller else None
        reference = schema.check_reference(top["reference"])
        if reference["type"] in ("step", "steps"):
            raise ConfigError("the rig's controllers track a moving reference (travel, sine or ptp)",
                              field="reference.type")
        self._data = {
            **{k: top[k] for k in ("id", "title", "chapter", "thesis_figures", "thesis_reports", "notes") if k in top},
            "plant": {"kind": "rig", **self._config.to_dict()},
            "rig": check_rig_loop(top.get("rig")),
            "controller": controller, "reference": reference,
            "simulation": schema.check_rig_simulation(top["simulation"]),
            "expect": schema.check_expect(top.get("expect")),
        }
        self._check_reference_in_core()

    def _check_reference_in_core(self) -> None:
        """Let the core validate the reference too (timing limits)."""
        pure("reference_segments", json.dumps(self._data["reference"]), float(self._data["simulation"]["duration"]))

    # ------------------------------------------------------------------ loading

    @classmethod
    def load(cls, source: ScenarioSource) -> Scenario:
        """A shipped id (``"R1"``), a TOML path, a mapping or a Scenario (returned unchanged)."""
        if isinstance(source, Scenario):
            return source
        if isinstance(source, Mapping):
            return cls(source)
        if not isinstance(source, (str, os.PathLike)):
            raise ConfigError(f"cannot load a scenario from a {type(source).__name__}")
        text = os.fspath(source)
        if _ID.match(text) and text in list_scenarios():
            res = resources.files("cohydra").joinpath(_SHIPPED_DIR, f"{text}.toml")
            return cls(_read_toml(res.read_text(encoding="utf-8"), f"{text}.toml"), source=text)
        path = Path(text)
        if not path.is_file():
            raise ConfigError(f"no scenario file {text!r}, and no shipped scenario of that name "
                              f"(shipped: {', '.join(list_scenarios())})")
        try:
            raw = _read_toml(path.read_text(encoding="utf-8"), str(path))
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"cannot read {path}: {exc}") from None
        return cls(raw, source=str(path), base_dir=path.parent)

    # ------------------------------------------------------------------ access

    @property
    def id(self) -> str:
        """Scenario id (``"R1"``)."""
        return self._data["id"]

    @property
    def title(self) -> str:
        """One-line title."""
        return self._data["title"]

    @property
    def chapter(self) -> int | None:
        """Thesis chapter, if given."""
        return self._data.get("chapter")

    @property
    def source(self) -> str | None:
        """Shipped id or file path it was loaded from."""
        return self._source

    @property
    def controller(self) -> dict[str, Any]:
        """The validated ``[controller]`` table (a copy)."""
        return copy.deepcopy(self._data["controller"])

    @property
    def reference(self) -> dict[str, Any]:
        """The validated ``[reference]`` table (a copy)."""
        return copy.deepcopy(self._data["reference"])

    @property
    def simulation(self) -> dict[str, Any]:
        """The ``[simulation]`` table with defaults filled in (a copy)."""
        return copy.deepcopy(self._data["simulation"])

    @property
    def expect(self) -> dict[str, Any]:
        """The ``[expect]`` table (a copy)."""
        return copy.deepcopy(self._data["expect"])

    @property
    def plant_kind(self) -> str:
        """``"planar"`` (the benchmark of Ch. 2–7) or ``"rig"`` (the test rig of Ch. 8)."""
        return "rig" if self._data["plant"].get("kind") == "rig" else "planar"

    @property
    def rig(self) -> dict[str, Any] | None:
        """The validated ``[rig]`` table (sensors, network_delay) of a rig scenario, else ``None``."""
        return copy.deepcopy(self._data["rig"]) if "rig" in self._data else None

    @property
    def plant_config(self) -> Any:
        """The plant configuration: a :class:`~cohydra.Config` (``plant.config`` with ``plant.changes``
        applied), or for a rig scenario a :class:`cohydra.rig.RigConfig`."""
        return self._config

    @property
    def nominal_config(self) -> Any:
        """The controller's nominal configuration, or ``None`` (= the plant's)."""
        return self._nominal

    def to_dict(self) -> dict[str, Any]:
        """The validated scenario as nested dicts (defaults filled in); ``Scenario(d)`` rebuilds it."""
        return copy.deepcopy(self._data)

    def with_changes(self, changes: Mapping[str, Any]) -> Scenario:
        """A new validated Scenario with dotted paths changed.

        ``{"controller.k_i": 0.5, "simulation.duration": 5.0, "plant.changes.object.mass": 90.0}``;
        below ``plant.changes.`` (and ``controller.nominal.changes.``) the rest of the path is one
        key of that table. A value of ``None`` removes the key (its default applies).
        """
        data = self.to_dict()
        for path, value in changes.items():
            _set_path(data, path, copy.deepcopy(value))
        return Scenario(data, source=self._source, base_dir=self._base_dir)

    def to_toml(self) -> str:
        """The validated scenario as TOML text."""
        return _toml.dumps(self._data, f"cohydra scenario {self.id} (validated, defaults filled in).")

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_toml` to ``path``; return it."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(self.to_toml(), encoding="utf-8")
        return target

    # ------------------------------------------------------------------ what the core reads

    def reference_start(self) -> list[float]:
        """The reference's start pose X^d(0) (m, m, rad)."""
        ref = self._data["reference"]
        return list({"step": lambda: ref["pose"], "steps": lambda: ref["poses"][0],
                     "ptp": lambda: ref["start"], "sine": lambda: ref["center"],
                     "travel": lambda: ref["start"]}[ref["type"]]())

    def targets(self) -> list[list[Any]]:
        """Step/steps reference as the regulating controllers' ``targets``: ``[[t_start, pose], …]``."""
        ref = self._data["reference"]
        if ref["type"] == "step":
            return [[0.0, list(ref["pose"])]]
        if ref["type"] == "steps":
            return [[float(t), list(p)] for t, p in zip(ref["times"], ref["poses"], strict=True)]
        raise ConfigError(f"a {ref['type']!r} reference has no step targets", field="reference.type")

    def controller_spec(self) -> dict[str, Any]:
        """The controller JSON document for ``_core.simulate``."""
        spec = {k: v for k, v in self.controller.items() if k != "nominal"}
        kind = spec["type"]
        if self.plant_kind == "rig":
            spec["reference"] = self.reference
            if self._nominal is not None:
                spec["nominal"] = self._nominal.to_dict()
            return spec
        if kind == "regulating":
            spec["targets"] = self.targets()
        elif kind in schema.TRACKING_TYPES:
            spec["reference"] = self.reference
        else:
            spec["target"] = list(self._data["reference"]["pose"])
        if self._nominal is not None:
            spec["nominal"] = self._nominal.to_dict()
        return spec

    def options(self) -> dict[str, Any]:
        """The options JSON document for ``_core.simulate``."""
        sim = self.simulation
        opts = {k: sim[k] for k in ("duration", "period", "integrator", "record_every")}
        keys = ("dt",) if sim["integrator"] == "rk4" else ("rtol", "atol", "h_max", "max_steps")
        opts.update({k: sim[k] for k in keys if k in sim})
        if sim["mode"] != "sampled":  # sampled is the core's default (and all an older core knows)
            opts["mode"] = sim["mode"]
        if sim.get("xc_method", "euler") != "euler":
            opts["xc_method"] = sim["xc_method"]
        return opts

    def initial_state(self, plant: Plant) -> np.ndarray:
        """x0: the configured initial state (regulating/proportional) or rest at the reference start (tracking)."""
        if self._data["controller"]["type"] in schema.TRACKING_TYPES:
            return plant.static_state(self.reference_start(), on_ground=False)
        return plant.initial_state()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self._data == other._data

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        ctrl = self._data["controller"]
        kind = ctrl["type"] + (f"/{ctrl['variant']}" if "variant" in ctrl else "")
        if self.plant_kind == "rig":
            kind += ", plant=rig"
        return (f"Scenario(id={self.id!r}, controller={kind}, reference={self._data['reference']['type']}, "
                f"duration={self._data['simulation']['duration']:g} s, mode={self._data['simulation']['mode']})")


def load_scenario(source: ScenarioSource) -> Scenario:
    """Same as :meth:`Scenario.load`."""
    return Scenario.load(source)


def _override_path(key: str, scenario: Scenario) -> str:
    """Map a keyword of :func:`run` to a dotted scenario path."""
    if "__" in key:
        return key.replace("__", ".")
    if key in ("integrator", "dt", "rtol", "atol", "h_max", "max_steps", "record_every"):
        return f"simulation.{key}"
    if scenario.plant_kind == "rig":
        if key in schema.RIG_CONTROLLERS[scenario.controller["type"]]:
            return f"controller.{key}"
        if key in ("network_delay", "sensors"):
            return f"rig.{key}"
    elif key in schema._CONTROLLERS[scenario.controller["type"]]:
        return f"controller.{key}"
    raise ConfigError(f"unknown override {key!r}: use a simulation or controller field, "
                      "or a dotted path with `__` (e.g. plant__changes__object__mass)", field=key)


def run(scenario: ScenarioSource, *, progress: bool = True, mode: str | None = None,
        period: float | None = None, duration: float | None = None, **overrides: Any) -> SimResult:
    """Run a scenario and return its result.

    Parameters
    ----------
    scenario:
        A shipped id (``"R1"``; see :func:`list_scenarios`), a TOML path, a mapping or a :class:`Scenario`.
    progress:
        Show a progress bar.
    mode, period, duration:
        Override ``simulation.mode`` (``"sampled"`` / ``"continuous"``), ``simulation.period`` (s)
        and ``simulation.duration`` (s).
    **overrides:
        Further changes: simulation fields (``rtol=1e-7``), controller fields of the scenario's
        controller type (``k_i=0.5``), or any dotted path written with ``__``
        (``controller__k_p=60``, ``reference__pose=[1.15, -0.3, 0]``,
        ``plant__changes__object__mass=90.0``). For paths with list indices
        (``robots[0].alpha``) use :meth:`Scenario.with_changes`.

    Raises
    ------
    ConfigError
        For an invalid scenario or override (naming the field).
    SimulationError
        If the simulation cannot start or continue.
    """
    sc = Scenario.load(scenario)
    changes = {f"simulation.{k}": v for k, v in (("mode", mode), ("period", period), ("duration", duration))
               if v is not None}
    changes.update({_override_path(k, sc): v for k, v in overrides.items()})
    if changes:
        sc = sc.with_changes(changes)
    if sc.plant_kind == "rig":
        from .rig import run_rig

        return run_rig(sc, progress=progress)
    plant = Plant(sc.plant_config)
    x0 = sc.initial_state(plant)
    spec, opts = sc.controller_spec(), sc.options()
    from ._common import progress_callback as _progress_callback

    bar = tqdm(total=100, disable=not progress, desc=f"simulating {sc.id}", unit="%", leave=False)
    try:
        raw = core().simulate(plant._inner, x0, json.dumps(spec), json.dumps(opts), _progress_callback(bar))
    finally:
        bar.close()
    ctrl_info = {k: v for k, v in spec.items() if k != "nominal"}
    if "nominal" in spec:
        ctrl_info["nominal"] = sc.nominal_config.name if sc.nominal_config is not None else None
    info = {
        "scenario": sc.to_dict(),
        "config": plant.config.name,
        "controller": ctrl_info,
        "options": opts,
        "x0": [float(v) for v in x0],
    }
    return SimResult(dict(raw), plant.config, info, scenario=sc)
