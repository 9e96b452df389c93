"""Standard figures of a simulation run (matplotlib).

Each function takes a :class:`~cohydra.SimResult` and returns one figure:

* :func:`plot_position`: object pose X against the reference X_d, and the error e;
* :func:`plot_valve_inputs`: valve voltages per cylinder with the saturation limits;
* :func:`plot_internal_force`: all three internal-force components (the internal
  moment is typically far larger than the horizontal force, SPEC §6);
* :func:`plot_lifting_forces`: vertical contact force of each robot, the ground
  reaction and the payload's weight;
* :func:`plot_pressures`: chamber pressures with the cavitation floor and the supply;
* :func:`plot_cylinder_pressures`: both chambers of one cylinder (link 1 of robot 1 by default,
  thesis Fig. 3.7);
* :func:`plot_estimates`: the controller's parameter estimates: ĝ_o against the true
  weight, Ĝ_E, φ̂/φ and θ̂/θ (1 = the true value) and the observer error;
* :func:`plot_friction`: actuator friction forces (LuGre runs);
* :func:`plot_friction_estimate`: the dry-friction part F_fc of one cylinder against the
  controller's estimate F̂_fc (Ch. 6–7 controllers; thesis Figs 6.7 and 7.7).

The test rig (thesis Ch. 8, Figs 8.4–8.25) has its own set: :func:`plot_rig_position`,
:func:`plot_rig_internal_force`, :func:`plot_rig_valve_inputs`, :func:`plot_rig_pressures`,
:func:`plot_rig_estimates`, :func:`plot_rig_friction_states` (ẑ0, ẑ1) and :func:`plot_rig_friction`;
:func:`make_figures` picks it for rig results.

For scenario runs the figures carry the scenario's id and title, and the
control signals show robot 1 only (as the thesis does) unless the load shares
α differ, when every robot is shown.

Without ``show`` the figures are plain :class:`matplotlib.figure.Figure`
objects, not registered with pyplot, so they need no display and no closing.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:  # pragma: no cover
    from .result import SimResult

__all__ = [
    "make_figures",
    "plot_position",
    "plot_valve_inputs",
    "plot_internal_force",
    "plot_lifting_forces",
    "plot_pressures",
    "plot_cylinder_pressures",
    "plot_estimates",
    "plot_friction",
    "plot_friction_estimate",
    "plot_rig_position",
    "plot_rig_internal_force",
    "plot_rig_valve_inputs",
    "plot_rig_pressures",
    "plot_rig_estimates",
    "plot_rig_friction_states",
    "plot_rig_friction",
]

_JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green")


def _headless() -> bool:
    """Whether no graphical display is available (Linux without X11/Wayland)."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _figure(show: bool, nrows: int, ncols: int = 1, **kw: Any) -> tuple[Figure, np.ndarray]:
    """A figure with a 2-D array of axes; through pyplot only when it is to be shown."""
    size = kw.pop("figsize", (10.0, 2.6 * nrows + 1.0))
    if show:
        import matplotlib

        if _headless() and "MPLBACKEND" not in os.environ:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=size, layout="constrained")
    else:
        fig = Figure(figsize=size, layout="constrained")
    axes = np.asarray(fig.subplots(nrows, ncols, sharex=True, squeeze=False, **kw))
    return fig, axes


def _min_span(ax: Any, data: np.ndarray, span: float) -> None:
    """Keep a y-axis at least ``span`` tall, so round-off (1e-13 of a
    quantity that is zero by symmetry) is not blown up to fill the panel."""
    data = np.asarray(data, dtype=float)
    finite = data[np.isfinite(data)]
    if finite.size == 0:
        return
    lo, hi = float(finite.min()), float(finite.max())
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - span / 2, mid + span / 2)


def _robot_names(res: SimResult) -> list[str]:
    return [r.get("name") or f"robot {i + 1}" for i, r in enumerate(res.config["robots"])]


def _done(fig: Figure, ax: Any, res: SimResult, what: str) -> Figure:
    """Label the time axis of the bottom panel, title the figure with the run and ``what``; return it."""
    ax[-1, 0].set_xlabel("time (s)")
    fig.suptitle(_title(res, what))
    return fig


def _title(res: SimResult, what: str) -> str:
    sc = res.info.get("scenario")
    if isinstance(sc, dict) and sc.get("id"):
        figs = f" (thesis Figs {sc['thesis_figures']})" if sc.get("thesis_figures") else ""
        return f"{sc['id']}: {what}{figs}\n{sc.get('title', '')}"
    ctrl = res.info.get("controller", {})
    tail = f" — {ctrl['type']} control, K_P = {ctrl['gain']:g} V/m" if ctrl.get("type") and "gain" in ctrl else ""
    return f"{res.config.name or 'cohydra'}: {what}{tail}"


def plot_position(res: SimResult, show: bool = False) -> Figure:
    """Object pose (x, y in m; ψ in rad) with its reference, and the error e = X − X^d (mm, mrad), the
    thesis's sign (7.1)."""
    fig, ax = _figure(show, 3, 2)
    t, X = res.t, res["X"]
    X_d = res["X_d"] if "X_d" in res else None
    e = res["e"] if "e" in res else (X - X_d if X_d is not None else None)
    labels = (("x_o", "m", "e_x", "mm", 1e3), ("y_o", "m", "e_y", "mm", 1e3), ("ψ_o", "rad", "e_ψ", "mrad", 1e3))
    for k, (name, unit, ename, eunit, scale) in enumerate(labels):
        ax[k, 0].plot(t, X[:, k], label=f"{name} (plant)")
        if X_d is not None:
            ax[k, 0].plot(t, X_d[:, k], "--", label=f"{name} reference")
        ax[k, 0].set_ylabel(f"{name} ({unit})")
        _min_span(ax[k, 0], np.concatenate([X[:, k], X_d[:, k]]) if X_d is not None else X[:, k], 1e-3)
        ax[k, 0].legend(loc="best", fontsize="small")
        ax[k, 0].grid(True, alpha=0.3)
        if e is not None:
            ax[k, 1].plot(t, e[:, k] * scale, color="tab:red", label=f"{ename} = X − X^d")
            ax[k, 1].legend(loc="best", fontsize="small")
            _min_span(ax[k, 1], e[:, k] * scale, 1e-3)
        ax[k, 1].set_ylabel(f"{ename} ({eunit})")
        ax[k, 1].grid(True, alpha=0.3)
    for a in ax[-1]:
        a.set_xlabel("time (s)")
    ax[0, 0].set_title("object pose")
    ax[0, 1].set_title("tracking error")
    fig.suptitle(_title(res, "object position and error"))
    return fig


def plot_valve_inputs(res: SimResult, show: bool = False) -> Figure:
    """Valve inputs u (V) of every cylinder, one panel per robot, with ±u_max.

    For a scenario run with equal load shares only robot 1 is drawn (the thesis's figures).
    """
    names = _robot_names(res)
    alphas = {float(r["alpha"]) for r in res.config["robots"]}
    robots = [0] if "scenario" in res.info and len(alphas) == 1 else list(range(len(names)))
    fig, ax = _figure(show, len(robots))
    t, u = res.t, res["u"]
    u_max = float(res.config["hydraulics"]["u_max"])
    for row, i in enumerate(robots):
        name = names[i]
        a = ax[row, 0]
        for j in range(3):
            k = 3 * i + j
            if k < u.shape[1]:
                a.plot(t, u[:, k], color=_JOINT_COLORS[j], label=f"cylinder {k} (joint {j + 1})")
        for level in (u_max, -u_max):
            a.axhline(level, color="k", ls=":", lw=1.0)
        a.set_ylabel("u (V)")
        a.set_title(f"{name}: valve inputs (dotted: ±u_max = {u_max:g} V)")
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    return _done(fig, ax, res, "control signals")


def plot_internal_force(res: SimResult, show: bool = False) -> Figure:
    """All three components of the internal wrench F_int (N, N, N m)."""
    fig, ax = _figure(show, 3)
    t, f = res.t, res["F_int"]
    for k, (name, unit) in enumerate((("F_int,x", "N"), ("F_int,y", "N"), ("τ_int", "N m"))):
        ax[k, 0].plot(t, f[:, k], color=_JOINT_COLORS[k], label=name)
        ax[k, 0].set_ylabel(f"{name} ({unit})")
        _min_span(ax[k, 0], f[:, k], 1.0)
        ax[k, 0].legend(loc="best", fontsize="small")
        ax[k, 0].grid(True, alpha=0.3)
    ax[0, 0].set_title("internal force (x > 0: the robots pull the object apart)")
    return _done(fig, ax, res, "internal force")


def plot_lifting_forces(res: SimResult, show: bool = False) -> Figure:
    """Vertical contact force of each robot (N), the ground reaction and the weight m g."""
    fig, ax = _figure(show, 1, figsize=(10.0, 4.5))
    a = ax[0, 0]
    t, lift = res.t, res["lift"]
    styles = ("-", "--", "-.", ":")
    for i, name in enumerate(_robot_names(res)):
        a.plot(t, lift[:, i], ls=styles[i % len(styles)], label=f"{name} (α = {res.config['robots'][i]['alpha']:g})")
    if "F_ground" in res and np.any(res["F_ground"] != 0.0):
        a.plot(t, res["F_ground"], color="tab:brown", label="ground reaction")
    weight = float(res.config["object"]["mass"]) * float(res.config["gravity"])
    a.axhline(weight, color="k", ls="--", lw=1.0, label=f"payload weight m g = {weight:.1f} N")
    a.set_xlabel("time (s)")
    a.set_ylabel("vertical force on the object (N)")
    a.legend(loc="best", fontsize="small")
    a.grid(True, alpha=0.3)
    fig.suptitle(_title(res, "lifting forces"))
    return fig


def plot_pressures(res: SimResult, show: bool = False) -> Figure:
    """Chamber pressures (MPa) per robot: p_in solid, p_out dashed, with p_cav and P_s."""
    names = _robot_names(res)
    fig, ax = _figure(show, len(names), figsize=(11.5, 2.8 * len(names) + 1.0))
    t, p_in, p_out = res.t, res["p_in"], res["p_out"]
    hyd = res.config["hydraulics"]
    p_s, p_cav = float(hyd["supply_pressure"]), float(hyd["p_cav"])
    for i, name in enumerate(names):
        a = ax[i, 0]
        for j in range(3):
            k = 3 * i + j
            if k < p_in.shape[1]:
                a.plot(t, p_in[:, k] * 1e-6, color=_JOINT_COLORS[j], label=f"p_in, cylinder {k}")
                a.plot(t, p_out[:, k] * 1e-6, color=_JOINT_COLORS[j], ls="--", label=f"p_out, cylinder {k}")
        a.axhline(p_s * 1e-6, color="k", ls=":", lw=1.0, label=f"supply P_s = {p_s * 1e-6:.3f} MPa")
        a.axhline(p_cav * 1e-6, color="tab:red", ls=":", lw=1.0, label=f"cavitation floor {p_cav * 1e-6:.2f} MPa")
        a.set_ylabel("pressure (MPa)")
        a.set_title(f"{name}: chamber pressures")
        a.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="x-small")
        a.grid(True, alpha=0.3)
    return _done(fig, ax, res, "chamber pressures")


def plot_cylinder_pressures(res: SimResult, show: bool = False, cylinder: int = 0) -> Figure:
    """Both chamber pressures (MPa) of one cylinder with P_s and p_cav; the default cylinder 0 is the link 1
    actuator of robot 1, the one the thesis shows (Fig. 3.7)."""
    fig, ax = _figure(show, 1, figsize=(10.0, 4.0))
    a = ax[0, 0]
    hyd = res.config["hydraulics"]
    p_s, p_cav = float(hyd["supply_pressure"]), float(hyd["p_cav"])
    robot, joint = divmod(cylinder, 3)
    a.plot(res.t, res["p_in"][:, cylinder] * 1e-6, color="tab:blue", label="P_I (extending chamber)")
    a.plot(res.t, res["p_out"][:, cylinder] * 1e-6, color="tab:orange", label="P_O (retracting chamber)")
    a.axhline(p_s * 1e-6, color="k", ls=":", lw=1.0, label=f"supply P_s = {p_s * 1e-6:.3f} MPa")
    a.axhline(p_cav * 1e-6, color="tab:red", ls=":", lw=1.0, label=f"cavitation floor {p_cav * 1e-6:.2f} MPa")
    a.set_ylabel("pressure (MPa)")
    a.set_xlabel("time (s)")
    a.set_title(f"cylinder {cylinder}: link {joint + 1} actuator of robot {robot + 1} ({_robot_names(res)[robot]})")
    a.legend(loc="best", fontsize="small")
    a.grid(True, alpha=0.3)
    fig.suptitle(_title(res, "chamber pressures of one actuator"))
    return fig


_ESTIMATES = ("g_hat", "G_E_hat", "phi_hat", "theta_hat", "X_hat", "sigma0_hat", "sigma1_hat")


def _has_sigma12(res: SimResult) -> bool:
    from ._metrics import n_cylinders, true_theta

    return "theta_hat" in res and res["theta_hat"].shape[1] == true_theta(res.config).size + n_cylinders(res.config)


def _estimate_panels(res: SimResult, robots: list[int] | None = None) -> list[str]:
    panels = []
    robots = list(range(res.config.n_robots)) if robots is None else robots
    if "g_hat" in res:
        panels.append("g_hat")
    if "G_E_hat" in res:
        panels += [f"G_E_hat:{i}" for i in robots]
    if "phi_hat" in res:
        panels += ["phi_hat:0", "phi_hat:1"]
    if "theta_hat" in res:
        panels += [f"theta_hat:{i}" for i in robots] + ["theta_hat:object"]
        if _has_sigma12(res):
            panels.append("theta_hat:sigma12")
    for name in ("sigma0_hat", "sigma1_hat"):
        if name in res:
            panels.append(name)
    if "X_hat" in res and "X" in res:
        panels.append("observer")
    return panels


def plot_estimates(res: SimResult, show: bool = False, relative: bool = False, robots: list[int] | None = None
                   ) -> Figure:
    """Parameter estimates: ĝ_o (N) with the true weight, Ĝ_E (N m), φ̂/φ, θ̂/θ (with σ̂12/σ12 for Ch. 6–7),
    σ̂0/σ0, σ̂1/σ1, observer error X − X̂.

    With ``relative`` the ratios are drawn as relative errors (p̂ − p)/p (0 = the true value), as the
    thesis's Figs 6.5 and 7.5 do; ``robots`` limits the per-robot panels (default: every robot).
    """
    from ._metrics import true_friction, true_phi, true_theta, weight

    panels = _estimate_panels(res, robots)
    fig, ax = _figure(show, len(panels), figsize=(10.0, 2.4 * len(panels) + 1.0))
    t, names = res.t, _robot_names(res)
    shift = 1.0 if relative else 0.0
    rlabel = "relative error" if relative else "ratio"
    for row, panel in enumerate(panels):
        a = ax[row, 0]
        kind, _, which = panel.partition(":")
        if kind == "g_hat":
            g = res["g_hat"]
            for k, label in enumerate(("ĝ_o,x (N)", "ĝ_o,y (N)", "ĝ_o,ψ (N m)")):
                a.plot(t, g[:, k], color=_JOINT_COLORS[k], label=label)
            w = weight(res.config)
            a.axhline(w, color="k", ls="--", lw=1.0, label=f"true weight m g = {w:.1f} N")
            a.set_ylabel("ĝ_o")
            a.set_title("payload estimate (3.43)")
        elif kind == "G_E_hat":
            i = int(which)
            g = res["G_E_hat"]
            for j in range(3):
                if 3 * i + j < g.shape[1]:
                    a.plot(t, g[:, 3 * i + j], color=_JOINT_COLORS[j], label=f"joint {j + 1}")
            a.set_ylabel("Ĝ_E (N m)")
            a.set_title(f"{names[i]}: gravity estimate Ĝ_E (3.56)")
        elif kind == "phi_hat":
            k = int(which)
            ratio = res["phi_hat"][:, :, k] / true_phi(res.config)[None, :, k]
            for c in range(ratio.shape[1]):
                a.plot(t, ratio[:, c] - shift, lw=1.0, label=f"cylinder {c}")
            a.axhline(1.0 - shift, color="k", ls="--", lw=1.0)
            a.set_ylabel("(φ̂ − φ)/φ" if relative else "φ̂/φ")
            a.set_title(("βKK_sp" if k == 0 else "β") + f" estimate: {rlabel} to the true value")
        elif kind == "theta_hat":
            th = res["theta_hat"]
            truth = true_theta(res.config, sigma12=_has_sigma12(res))
            n_obj = 8 * res.config.n_robots
            if which == "object":
                labels: tuple[str, ...] = ("m_o", "I_o")
                cols = range(n_obj, n_obj + 2)
            elif which == "sigma12":
                cols = range(n_obj + 2, th.shape[1])
                labels = tuple(f"σ12, cylinder {c}" for c in range(len(cols)))
            else:
                cols = range(8 * int(which), 8 * int(which) + 8)
                labels = ("I1+m1a1²", "I2+m2a2²", "I3+m3a3²", "m2", "m3", "m1a1", "m2a2", "m3a3")
            for label, col in zip(labels, cols, strict=False):
                if col < min(th.shape[1], truth.size):
                    a.plot(t, th[:, col] / truth[col] - shift, lw=1.0, label=label)
            a.axhline(1.0 - shift, color="k", ls="--", lw=1.0)
            a.set_ylabel("(θ̂ − θ)/θ" if relative else "θ̂/θ")
            a.set_title({"object": "object parameters", "sigma12": "viscous friction σ12 = σ1 + σ2 per cylinder"}.get(
                which, f"{names[int(which)] if which.isdigit() else which}: link parameters"))
        elif kind in ("sigma0_hat", "sigma1_hat"):
            key = kind.removesuffix("_hat")
            truth = true_friction(res.config)[key]
            est = res[kind]
            for c in range(min(est.shape[1], truth.size)):
                if truth[c] != 0.0:
                    a.plot(t, est[:, c] / truth[c] - shift, lw=1.0, label=f"cylinder {c}")
            a.axhline(1.0 - shift, color="k", ls="--", lw=1.0)
            sym = "σ0" if key == "sigma0" else "σ1"
            hat = f"σ̂{key[-1]}"
            a.set_ylabel(f"({hat} − {sym})/{sym}" if relative else f"{hat}/{sym}")
            a.set_title(f"LuGre {'bristle stiffness' if key == 'sigma0' else 'bristle damping'} estimate "
                        f"σ̂{key[-1]}: {rlabel} to the true value")
        else:
            err = (res["X"] - res["X_hat"]) * 1e3
            for k, label in enumerate(("x (mm)", "y (mm)", "ψ (mrad)")):
                a.plot(t, err[:, k], color=_JOINT_COLORS[k], label=label)
            a.set_ylabel("X − X̂")
            a.set_title("acceleration-observer error")
        a.legend(loc="best", fontsize="x-small", ncol=2)
        a.grid(True, alpha=0.3)
    return _done(fig, ax, res, "parameter estimates")


def plot_friction(res: SimResult, show: bool = False) -> Figure:
    """Actuator friction forces F_fr (N), one panel per robot."""
    names = _robot_names(res)
    fig, ax = _figure(show, len(names))
    t, f = res.t, res["F_fr"]
    for i, name in enumerate(names):
        a = ax[i, 0]
        for j in range(3):
            if 3 * i + j < f.shape[1]:
                a.plot(t, f[:, 3 * i + j], color=_JOINT_COLORS[j], label=f"cylinder {3 * i + j} (joint {j + 1})")
        a.set_ylabel("F_fr (N)")
        a.set_title(f"{name}: friction force ({res.config['friction']['model']})")
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    return _done(fig, ax, res, "friction")


def plot_friction_estimate(res: SimResult, show: bool = False, cylinder: int = 1) -> Figure:
    """Dry friction F_fc = σ0 z − σ1 (|ẋ|/g) z of one cylinder against its estimate F̂_fc (N), and the error.

    The default cylinder 1 is link 2 of robot 1, the one the thesis shows (Figs 6.7, 7.7).
    """
    fig, ax = _figure(show, 2, figsize=(10.0, 6.0))
    t, f, fh = res.t, res["F_fc"][:, cylinder], res["F_fc_hat"][:, cylinder]
    robot, joint = divmod(cylinder, 3)
    where = f"cylinder {cylinder} (link {joint + 1} of {_robot_names(res)[robot]})"
    ax[0, 0].plot(t, f, color="k", label="F_fc (plant)")
    ax[0, 0].plot(t, fh, color="tab:red", ls="--", label="F̂_fc (controller)")
    if "F_fr" in res:
        ax[0, 0].plot(t, res["F_fr"][:, cylinder], color="tab:gray", lw=0.8, alpha=0.6,
                      label="F_fr = F_fc + (σ1 + σ2) ẋ (plant)")
    ax[0, 0].set_ylabel("force (N)")
    ax[0, 0].set_title(f"dry friction and its estimate, {where}")
    ax[1, 0].plot(t, fh - f, color="tab:red", label="F̂_fc − F_fc")
    ax[1, 0].set_ylabel("estimate error (N)")
    for a in ax[:, 0]:
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    return _done(fig, ax, res, "friction and its estimate")


def _has_estimates(res: SimResult) -> bool:
    return any(ch in res for ch in _ESTIMATES)


def _lugre(res: SimResult) -> bool:
    return "F_fr" in res and res.config["friction"]["model"] == "lugre"


_FIGURES: dict[str, tuple[Callable[[SimResult, bool], Figure], Callable[[SimResult], bool]]] = {
    "position": (plot_position, lambda r: "X" in r),
    "valve_inputs": (plot_valve_inputs, lambda r: "u" in r),
    "internal_force": (plot_internal_force, lambda r: "F_int" in r),
    "lifting_forces": (plot_lifting_forces, lambda r: "lift" in r),
    "estimates": (plot_estimates, _has_estimates),
    "pressures": (plot_pressures, lambda r: "p_in" in r and "p_out" in r),
    "cylinder_pressures": (plot_cylinder_pressures, lambda r: "p_in" in r and "p_out" in r),
    "friction": (plot_friction, _lugre),
    "friction_estimate": (plot_friction_estimate, lambda r: "F_fc" in r and "F_fc_hat" in r and r["F_fc"].shape[1] > 1),
}


# --------------------------------------------------------------------------- the test rig (Ch. 8)


def _rig_axes(ax: Any, ylabel: str) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def plot_rig_position(res: SimResult, show: bool = False) -> Figure:
    """Rig: desired and actual object position (m) and the position error (mm) (thesis Figs 8.4–8.5)."""
    fig, ax = _figure(show, 2, figsize=(10.0, 6.0))
    t = res.t
    ax[0, 0].plot(t, res["X_d"][:, 0], "--", label="desired X^d")
    ax[0, 0].plot(t, res["X"][:, 0], label="actual X (actuator 1 side)")
    if "x_measured" in res:
        ax[0, 0].plot(t, res["x_measured"], ":", lw=0.8, label="encoder (workstation 1)")
    _rig_axes(ax[0, 0], "object position (m)")
    ax[1, 0].plot(t, res["e"][:, 0] * 1e3, color="tab:red", label="e = X − X^d")
    _min_span(ax[1, 0], res["e"][:, 0] * 1e3, 1e-3)
    _rig_axes(ax[1, 0], "position error (mm)")
    return _done(fig, ax, res, "object position and error")


def plot_rig_internal_force(res: SimResult, show: bool = False) -> Figure:
    """Rig: the internal force, true spring tension and the load-cell reading (N) (Figs 8.6, 8.14, 8.17, …)."""
    fig, ax = _figure(show, 1, figsize=(10.0, 3.8))
    a = ax[0, 0]
    if "load_cell" in res:
        a.plot(res.t, -res["load_cell"], color="tab:gray", lw=0.6, alpha=0.8,
               label="load cell, −F_c¹ (measured; F_int ≈ −F_c¹, (8.3))")
    a.plot(res.t, res["F_int"][:, 0], color="tab:blue", label="spring tension F_int (true)")
    target = (res.info.get("scenario") or {}).get("controller", {}).get("f_int_d")
    if target:
        a.axhline(float(target[0]), color="k", ls="--", lw=0.8, label="F_int^d")
    _rig_axes(a, "internal force (N)")
    a.set_xlabel("time (s)")
    fig.suptitle(_title(res, "internal force (negative = squeezed)"))
    return fig


def plot_rig_valve_inputs(res: SimResult, show: bool = False) -> Figure:
    """Rig: control signals of both valves (V) with ±u_max (Figs 8.7–8.8)."""
    fig, ax = _figure(show, 2, figsize=(10.0, 5.5))
    u_max = float(res.config["hydraulics"]["u_max"])
    for k in range(2):
        a = ax[k, 0]
        a.plot(res.t, res["u"][:, k], color=_JOINT_COLORS[k], label=f"u{k + 1} (actuator {k + 1})")
        for level in (u_max, -u_max):
            a.axhline(level, color="k", ls=":", lw=0.8)
        _rig_axes(a, "valve input (V)")
    return _done(fig, ax, res, "control signals")


def plot_rig_pressures(res: SimResult, show: bool = False) -> Figure:
    """Rig: the true supply pressure against the nominal one the controllers use, and actuator 1's
    chamber pressures (MPa) (Figs 8.9–8.10)."""
    fig, ax = _figure(show, 2, figsize=(10.0, 5.5))
    t = res.t
    if "p_s_true" in res:
        ax[0, 0].plot(t, res["p_s_true"] / 1e6, label="supply P_s (true)")
    if "p_s" in res:
        ax[0, 0].plot(t, res["p_s"] / 1e6, "--", label="supply used by the controllers (nominal)")
    _rig_axes(ax[0, 0], "supply (MPa)")
    ax[1, 0].plot(t, res["p_in"][:, 0] / 1e6, label="P_I (actuator 1)")
    ax[1, 0].plot(t, res["p_out"][:, 0] / 1e6, label="P_O (actuator 1)")
    _rig_axes(ax[1, 0], "chamber pressure (MPa)")
    return _done(fig, ax, res, "supply and chamber pressures")


def plot_rig_estimates(res: SimResult, show: bool = False) -> Figure:
    """Rig, DSC: parameter estimates relative to their nominal values (1 = nominal) (Fig. 8.11)."""
    from ._kinds import RigKind
    from .rig_config import nominal_values

    nominal = RigKind.nominal(res) or res.config
    nom = nominal_values(nominal)
    panels = [("theta_hat", "theta", ("m_rod1", "m_rod2", "m_o", "σ12 (1)", "σ12 (2)"), "θ̂ / θ"),
              ("phi_hat", "phi", ("βKK_sp (1)", "β (1)", "βKK_sp (2)", "β (2)"), "φ̂ / φ"),
              ("sigma0_hat", "sigma0", ("σ0 (1)", "σ0 (2)"), "σ̂0 / σ0"),
              ("sigma1_hat", "sigma1", ("σ1 (1)", "σ1 (2)"), "σ̂1 / σ1")]
    panels = [p for p in panels if p[0] in res]
    fig, ax = _figure(show, max(len(panels), 1), figsize=(10.0, 2.3 * max(len(panels), 1) + 1.0))
    for row, (ch, key, labels, ylabel) in enumerate(panels):
        est = np.asarray(res[ch]).reshape(len(res), -1)
        ref = np.asarray(nom[key]).ravel()
        for j in range(min(est.shape[1], ref.size)):
            ax[row, 0].plot(res.t, est[:, j] / ref[j], label=labels[j] if j < len(labels) else f"{j}")
        _min_span(ax[row, 0], est / ref[: est.shape[1]], 0.1)
        _rig_axes(ax[row, 0], ylabel)
    return _done(fig, ax, res, "parameter estimates relative to nominal")


def plot_rig_friction(res: SimResult, show: bool = False) -> Figure:
    """Rig: friction of actuator 1: the LuGre force F_fr and its dry part F_fc, with the DSC's estimate
    F̂_fc when the controller has one (Fig. 8.12)."""
    fig, ax = _figure(show, 1, figsize=(10.0, 3.8))
    a = ax[0, 0]
    if "F_fr" in res:
        a.plot(res.t, res["F_fr"][:, 0], color="tab:gray", lw=0.8, label="friction F_fr (true)")
    if "F_fc" in res:
        a.plot(res.t, res["F_fc"][:, 0], color="tab:blue", label="dry part F_fc (true)")
    if "F_fc_hat" in res:
        a.plot(res.t, res["F_fc_hat"][:, 0], "--", color="tab:red", label="estimate F̂_fc")
    _rig_axes(a, "actuator 1 friction (N)")
    a.set_xlabel("time (s)")
    fig.suptitle(_title(res, "friction of actuator 1 and its estimate"))
    return fig


def plot_rig_friction_states(res: SimResult, show: bool = False, actuator: int = 0) -> Figure:
    """Rig, DSC: the bristle-state observers ẑ0, ẑ1 of one actuator (default actuator 1) against the plant's
    bristle state z (mm), and their errors (Figs 8.11 and 8.21)."""
    fig, ax = _figure(show, 2, figsize=(10.0, 6.0))
    t, k = res.t, actuator
    z = np.asarray(res["z"])[:, k] * 1e3 if "z" in res else None
    if z is not None:
        ax[0, 0].plot(t, z, color="k", lw=1.0, label="z (plant)")
    for name, style, color in (("z0_hat", "--", "tab:blue"), ("z1_hat", ":", "tab:red")):
        if name in res:
            est = np.asarray(res[name])[:, k] * 1e3
            sym = "ẑ0" if name == "z0_hat" else "ẑ1"
            ax[0, 0].plot(t, est, ls=style, color=color, label=f"{sym} (observer)")
            if z is not None:
                ax[1, 0].plot(t, est - z, color=color, lw=0.8, label=f"{sym} − z")
    _rig_axes(ax[0, 0], f"actuator {k + 1} bristle state (mm)")
    ax[1, 0].set_ylabel("observer error (mm)")
    ax[1, 0].grid(True, alpha=0.3)
    if ax[1, 0].get_legend_handles_labels()[0]:
        ax[1, 0].legend(loc="best", fontsize="small")
    ax[-1, 0].set_xlabel("time (s)")
    fig.suptitle(_title(res, f"friction-state estimates of actuator {k + 1}"))
    return fig


_RIG_FIGURES: dict[str, tuple[Callable[[SimResult, bool], Figure], Callable[[SimResult], bool]]] = {
    "position": (plot_rig_position, lambda r: "X" in r and "X_d" in r and "e" in r),
    "internal_force": (plot_rig_internal_force, lambda r: "F_int" in r),
    "valve_inputs": (plot_rig_valve_inputs, lambda r: "u" in r),
    "pressures": (plot_rig_pressures, lambda r: "p_in" in r and "p_out" in r),
    "estimates": (plot_rig_estimates, lambda r: any(k in r for k in ("theta_hat", "phi_hat", "sigma0_hat"))),
    "friction_states": (plot_rig_friction_states, lambda r: "z0_hat" in r or "z1_hat" in r),
    "friction": (plot_rig_friction, lambda r: "F_fr" in r or "F_fc" in r),
}


def make_figures(res: SimResult, show: bool = False) -> dict[str, Figure]:
    """Every standard figure whose channels the result has; shown with pyplot if ``show``.

    Rig results (thesis Ch. 8) get the rig's set: ``position``, ``internal_force`` (spring tension
    and load cell), ``valve_inputs`` (both valves), ``pressures`` (true and nominal supply, actuator 1's
    chambers), ``estimates`` (DSC, relative to nominal), ``friction_states`` (DSC: ẑ0, ẑ1 against z)
    and ``friction`` (actuator 1, with F̂_fc).
    """
    table = _RIG_FIGURES if getattr(res, "is_rig", False) else _FIGURES  # by the result's plant kind
    figures = {
        name: func(res, show)
        for name, (func, wanted) in table.items()
        if wanted(res)
    }
    if show and figures:
        import matplotlib.pyplot as plt

        plt.show()
    return figures
