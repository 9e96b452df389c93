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
    integrator = "dopri5"          # "rk4" (step dt) | "dopri5" (rtol, atol, h_max and the step limits below); default dopri5
    #                                | "tsit5": Tsitouras 5(4), the same keys as dopri5, other coefficients
    #                                | "rodas4": linearly implicit, L-stable, for stiff loops (a high gain such as
    #                                k_int = 1e6, whose explicit step collapses); same keys as dopri5; one exact
    #                                Jacobian and LU per step, so slower than dopri5 on non-stiff runs; planar plant only
    #                                step limits of dopri5, tsit5 and rodas4 (a collapsing step ends the run instead of crawling):
    #                                max_steps: steps over the run, accepted and rejected (default 0: no limit);
    #                                max_steps_per_period: steps within one period (default 1000);
    #                                h_min: smallest step after a rejection (default 1e-10 s);
    #                                on_step_limit: "stop" (default; the run keeps what it recorded and
    #                                metrics["stopped"]["reason"] reads "step limit (N) reached ... at t = ...;
    #                                the largest error estimate is in state p_in[2]") or "raise" (SimulationError)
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

import json
from typing import Any

from tqdm import tqdm

from . import _native
from .plant import Plant
from .cancel import CancelToken
from .cancel import inner as cancel_inner
from .result import SimResult
from .scenario_spec import Scenario, ScenarioSource, list_scenarios, load_scenario

__all__ = ["Scenario", "ScenarioSource", "list_scenarios", "load_scenario", "run"]


def run(scenario: ScenarioSource, *, progress: bool = True, mode: str | None = None,
        period: float | None = None, duration: float | None = None, cancel: CancelToken | None = None,
        **overrides: Any) -> SimResult:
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
    cancel:
        A :class:`~cohydra.CancelToken`: cancelling it (or its ``at_time`` trigger) stops the run with
        :class:`~cohydra.errors.Interrupted`; Ctrl-C cancels it too.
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
    Interrupted
        If ``cancel`` was cancelled during the run.
    """
    token = cancel_inner(cancel)
    sc = Scenario.load(scenario)
    changes = {f"simulation.{k}": v for k, v in (("mode", mode), ("period", period), ("duration", duration))
               if v is not None}
    sc = sc.with_overrides(changes, overrides)
    if sc.plant_kind == "rig":
        from .rig import run_rig

        return run_rig(sc, progress=progress, cancel=cancel)
    plant = Plant(sc.plant_config)
    x0 = sc.initial_state(plant)
    spec, opts = sc.controller_spec(), sc.options()
    from ._common import progress_callback as _progress_callback

    bar = tqdm(total=100, disable=not progress, desc=f"simulating {sc.id}", unit="%", leave=False)
    try:
        raw = _native.ext.simulate(plant._inner, x0, json.dumps(spec), json.dumps(opts), _progress_callback(bar),
                                   json.dumps(sc.reference), token)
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
