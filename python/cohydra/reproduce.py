# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Reproduction report: run every thesis scenario (SPEC §6) and compare with the thesis.

``python -m cohydra.reproduce --out docs`` (or ``cohydra reproduce --out docs``)
runs R1, R1t, R2, R3, R4, R5, R6, R7, R8, R8b, R9, R9b and R10–R15 in continuous mode
(dopri5, rtol 1e-6, as the scenario files say), computes the checks and numbers
the thesis reports, writes selected figures to ``<out>/figures/<id>/`` and the
report ``<out>/reproduction.md``. Every number in the report is computed here
from the runs; nothing is typed in by hand except what the thesis reports.
The numbers are deterministic; only the wall times vary between machines.
The Ch. 6–7 sections (R10–R15, the friction-compensation comparison and the
R15 sampled-data study) live in :mod:`cohydra._reproduce_ch67`.

The analysis helpers are public so that the tests (``tests/test_reproduction.py``)
check the same quantities:

* :func:`object_jacobians` — A_i = J_i⁻¹ W_iᵀ per robot, from the plant's own
  kinematics (q̇_i = A_i Ẋ), so that Σ A_iᵀ v_i = W J⁻ᵀ v for any joint-space v;
* :func:`internal_part` — V⁺(I − W†W) J⁻ᵀ v, the internal wrench a joint-torque
  error v produces at rest (SPEC §1);
* :func:`gravity_error` — the external and internal components of the Ĝ_E error
  of controller 3.3 (thesis Figs 3.18 and 5.9, equations (5.7)–(5.8));
* :func:`friction_identity` — ĝ_o − g_o against the friction wrench W J⁻ᵀ J̄ F_fr (R7);
* :func:`lifted_equilibrium` and :func:`linearize_point` — the closed loop
  linearized at the lifted target (R1t: SPEC §4's ≈ +0.82 ± 2.26j 1/s);
* :func:`gravity_stiffness` — the object-space stiffness of controller 3.3 at the
  target: the position gain against the geometric stiffness of a constant Ĝ_E.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import multiprocessing
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from . import plotting
from ._metrics import true_phi, true_theta, weight
from ._native import core
from .config import Config
from .linearize import linearize, Linearization
from .plant import Plant
from .result import SimResult
from .scenario import Scenario, run
from ._verdicts import (DIFFERS, EXPLAINED, MATCHES, NOT_COMPARED, REL_MATCH, SAME, UNEXPLAINED, Check, Item, Section,
                        anchor, bound, compare, holds, row_class, rule_text, tally, worst)

__all__ = [
    "SCENARIOS",
    "arm_dynamics_internal",
    "arm_gravity",
    "friction_identity",
    "grasp_matrices",
    "gravity_error",
    "gravity_stiffness",
    "internal_part",
    "joint_to_object",
    "lifted_equilibrium",
    "linearize_point",
    "main",
    "object_jacobians",
    "reproduce",
    "sampled_penalty",
    "static_arm_internal",
]

#: The thesis scenarios of SPEC §6 that this report covers, in order.
SCENARIOS: tuple[str, ...] = ("R1", "R1t", "R2", "R3", "R4", "R5", "R6", "R7", "R8", "R8b", "R9", "R9b",
                               "R10", "R11", "R12", "R13", "R14", "R15", "R16", "R17", "R17b", "R18", "R19")

# The agreement rule and the row structure (one rule for every row; see cohydra._verdicts).
_compare, _worst = compare, worst
_DPI = 80
_SAMPLED_RATES_HZ = (20000.0, 5000.0, 1000.0)
_LIN_TIMEOUT_S = 60.0


# =========================================================================== analysis helpers


def object_jacobians(plant: Plant, state: np.ndarray) -> np.ndarray:
    """A_i = J_i⁻¹ W_iᵀ for every robot, shape (n, 3, 3), at the pose of ``state``.

    Taken from the plant itself: q̇_i = A_i Ẋ (2.8), so column k of A_i is the
    joint velocity of robot i for the object velocity Ẋ = e_k. Then
    Σ_i A_iᵀ v_i = W J⁻ᵀ v maps joint torques v to an object wrench.
    """
    s = np.array(state, dtype=np.float64)
    vel = plant.layout["Xdot"]
    cols = []
    for k in range(3):
        probe = s.copy()
        probe[vel] = 0.0
        probe[vel[k]] = 1.0
        cols.append(np.asarray(plant.outputs(probe)["qdot"], dtype=np.float64))
    return np.stack(cols, axis=-1)


def joint_to_object(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Σ_i A_iᵀ v_i = W J⁻ᵀ v (object wrench, N, N, N m) for joint torques v of shape (n, 3)."""
    v = np.asarray(v, dtype=np.float64).reshape(A.shape[0], 3)
    return np.sum(np.einsum("ijk,ij->ik", A, v), axis=0)


def grasp_matrices(config: Config, pose: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The planar grasp blocks of SPEC §1 at an object pose: W_i (n, 3, 3), W† (3n, 3), V (3n, 3)."""
    psi = float(pose[2])
    rot = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
    w_blocks, w_dag, v_blocks = [], [], []
    for robot in config["robots"]:
        rx, ry = rot @ np.asarray(robot["grasp_point"], dtype=np.float64)
        w_blocks.append(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-ry, rx, 1.0]]))
        s = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [ry, -rx, 1.0]])
        w_dag.append(float(robot["alpha"]) * s)
        v_blocks.append(float(robot["b"]) * s)
    return np.stack(w_blocks), np.vstack(w_dag), np.vstack(v_blocks)


def internal_part(config: Config, pose: Sequence[float], A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """V⁺(I − W†W) J⁻ᵀ v: the internal wrench (N, N, N m) that joint torques v (n, 3) put on the object at rest.

    J_i⁻ᵀ v_i = W_i⁻¹ A_iᵀ v_i (W_i is invertible); the projection is SPEC §1's F_int = V⁺(I − W†W) F_c.
    """
    w_blocks, w_dag, vmat = grasp_matrices(config, pose)
    v = np.asarray(v, dtype=np.float64).reshape(A.shape[0], 3)
    f_c = np.concatenate([np.linalg.solve(w_blocks[i], A[i].T @ v[i]) for i in range(A.shape[0])])
    w = np.hstack(list(w_blocks))
    return np.linalg.pinv(vmat) @ ((np.eye(f_c.size) - w_dag @ w) @ f_c)


def arm_gravity(plant: Plant, q: np.ndarray) -> np.ndarray:
    """G_i(q_i) of every arm (n, 3) (N m), from the plant's arm dynamics."""
    return np.array([plant.arm_dynamics(i, q[i], np.zeros(3))["G"] for i in range(plant.n_robots)])


def gravity_error(res: SimResult, plant: Plant, k: int = -1, friction: bool = False) -> dict[str, np.ndarray]:
    """Components of the Ĝ_E error of controller 3.3 at sample ``k``.

    ``external`` = W J⁻ᵀ(Ĝ_E − (G_m + [J̄F_fr] + Jᵀ W† g_o)) = W J⁻ᵀ Ĝ_E − Σ A_iᵀ G_i − [W J⁻ᵀ J̄ F_fr] − g_o
    (thesis Fig. 3.18, and with ``friction`` Fig. 5.9 / (5.7); exact at any state since W W† = I);
    ``internal`` = V⁺(I − W†W) J⁻ᵀ(Ĝ_E − G_m − [J̄F_fr]), the internal force this error holds at rest
    ((5.8) with K_int = 0), split into ``internal_G_E`` (from Ĝ_E), ``internal_arms`` (from −G_m) and
    ``internal_friction`` (from −J̄F_fr).
    """
    state = res["state"][k]
    out = plant.outputs(state, res["u"][k])
    A = object_jacobians(plant, state)
    n = plant.n_robots
    g_arm = arm_gravity(plant, out["q"])
    g_e = np.asarray(res["G_E_hat"][k], dtype=np.float64).reshape(n, 3)
    fr = (np.asarray(out["Jbar"]) * np.asarray(out["F_fr"])).reshape(n, 3) if friction else np.zeros((n, 3))
    g_o = np.array([0.0, weight(plant.config), 0.0])
    pose = state[:3]
    parts = {
        "internal_G_E": internal_part(plant.config, pose, A, g_e),
        "internal_arms": internal_part(plant.config, pose, A, -g_arm),
        "internal_friction": internal_part(plant.config, pose, A, -fr),
    }
    return {
        "external": joint_to_object(A, g_e) - joint_to_object(A, g_arm) - joint_to_object(A, fr) - g_o,
        "internal": parts["internal_G_E"] + parts["internal_arms"] + parts["internal_friction"],
        **parts,
    }


def arm_dynamics_internal(res: SimResult, plant: Plant, k: int = -1) -> np.ndarray:
    """−V⁺(I − W†W) J⁻ᵀ (H_m q̈ + C_m q̇ + G_m) at sample ``k`` (N, N, N m).

    The internal force the Ch. 4 tracking controller leaves at zero tracking error, (4.36)–(4.37) (the sign
    of (4.36); (4.37) as printed has the opposite sign): the controller distributes T^d through W† only, so
    the internal part of the arms' own dynamics is not compensated. With K_int it is divided by 1 + K_int (4.39).
    """
    state = res["state"][k]
    out = plant.outputs(state, res["u"][k])
    A = object_jacobians(plant, state)
    v = []
    for i in range(plant.n_robots):
        d = plant.arm_dynamics(i, out["q"][i], out["qdot"][i])
        v.append(d["H"] @ out["qddot"][i] + d["C"] @ out["qdot"][i] + d["G"])
    return internal_part(plant.config, state[:3], A, -np.asarray(v))


def static_arm_internal(config: Config, pose: Sequence[float]) -> np.ndarray:
    """−V⁺(I − W†W) J⁻ᵀ G_m at rest at ``pose``: the internal force of the arms' weight alone (N, N, N m)."""
    plant = Plant(config)
    s = plant.static_state(list(pose), on_ground=False)
    q = plant.outputs(s)["q"]
    return internal_part(config, pose, object_jacobians(plant, s), -arm_gravity(plant, q))


def friction_identity(res: SimResult, plant: Plant, k: int = -1) -> dict[str, Any]:
    """R7: ĝ_o − g_o against the friction wrench W J⁻ᵀ J̄ F_fr = ``outputs()["F_fr_object"]`` at sample ``k``.

    At the equilibrium of controller 3.2 with friction, ĝ_o = W J⁻ᵀ J̄ F_fr + g_o (thesis §5.1.2).
    Returns ``excess`` (ĝ_o − g_o), ``friction_wrench`` and their relative difference ``rel``.
    """
    out = plant.outputs(res["state"][k], res["u"][k])
    excess = np.asarray(res["g_hat"][k], dtype=np.float64) - np.array([0.0, weight(plant.config), 0.0])
    fw = np.asarray(out["F_fr_object"], dtype=np.float64)
    rel = float(np.linalg.norm(excess - fw) / max(np.linalg.norm(fw), 1e-12))
    return {"excess": excess, "friction_wrench": fw, "rel": rel}


def lifted_equilibrium(scenario: Scenario) -> np.ndarray:
    """y = [plant state, controller state] at rest at the scenario's (first) target, off the ground.

    The plant holds the pose with F_int = 0 (``Plant.static_state``); controller 3.2 gets the true
    payload ĝ_o = (0, m g, 0); controller 3.3 gets Ĝ_E = the joint torques J̄F of that state (the true
    combined gravity G_m + JᵀW†g_o) and φ̂ = φ̂(0) (its rate is zero at rest). This is an equilibrium
    of the closed loop; ``linearize_point`` linearizes there.
    """
    plant = Plant(scenario.plant_config)
    target = scenario.targets()[0][1]
    s = plant.static_state(target, on_ground=False)
    ctrl = scenario.controller
    variant = ctrl.get("variant")
    if variant == "payload":
        xc = np.array([0.0, weight(plant.config), 0.0])
    elif variant == "general":
        out = plant.outputs(s)
        g_e = np.asarray(out["Jbar"]) * np.asarray(out["F"])
        phi = true_phi(plant.config) * float(ctrl.get("phi_hat0_scale", 1.0))
        xc = np.concatenate([g_e, phi.ravel()])
    elif variant == "full":
        xc = np.zeros(0)
    else:
        raise ValueError(f"no lifted equilibrium for a {ctrl['type']}/{variant} controller")
    return np.concatenate([s, xc])


def _linearize_child(conn: Any, data: dict[str, Any], y: list[float], t: float) -> None:
    try:
        sc = Scenario(data)
        plant = Plant(sc.plant_config)
        raw = core().linearize(plant._inner, json.dumps(sc.controller_spec()), np.asarray(y), t)
        conn.send({k: (np.asarray(v).tolist() if k != "names" else list(v)) for k, v in dict(raw).items()})
    except Exception as exc:  # noqa: BLE001  # pragma: no cover - any failure is reported to the parent
        conn.send({"error": f"{type(exc).__name__}: {exc}"})
    finally:
        conn.close()


def linearize_point(scenario: Scenario, y: np.ndarray, t: float = 1.0,
                    timeout: float | None = _LIN_TIMEOUT_S) -> Linearization | None:
    """Linearize the continuous closed loop of ``scenario`` at the point ``y`` (``_core.linearize``).

    Runs in a child process with a ``timeout`` (s): the core's eigenvalue routine has been seen not to
    return for some matrices. Returns ``None`` on a timeout; raises ``RuntimeError`` on an error.
    ``timeout=None`` calls the core directly in this process.
    """
    if timeout is None:
        plant = Plant(scenario.plant_config)
        raw = dict(core().linearize(plant._inner, json.dumps(scenario.controller_spec()), np.asarray(y), float(t)))
    else:
        ctx = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        parent, child = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_linearize_child, args=(child, scenario.to_dict(), list(map(float, y)), float(t)))
        proc.start()
        child.close()
        raw = parent.recv() if parent.poll(timeout) else None
        if raw is None:
            proc.kill()
        proc.join()
        if raw is None:
            return None
        if "error" in raw:
            raise RuntimeError(raw["error"])
    eig = np.asarray(raw["eigenvalues_re"]) + 1j * np.asarray(raw["eigenvalues_im"])
    return Linearization(A=np.asarray(raw["A"]), names=list(raw["names"]), eigenvalues=eig, t=float(t),
                         scenario=scenario.id, point=np.asarray(y))


def gravity_stiffness(scenario: Scenario, h: float = 1e-6) -> dict[str, Any]:
    """Object-space stiffness of controller 3.3 at its lifted target, K = K_pos + K_geo (N/m, N/rad …).

    K_pos = Σ A_iᵀ K_p A_i is the position feedback (−W J⁻ᵀ K_p q̃ with q̃ ≈ A δX, through W W† = I).
    K_geo = −∂/∂X [W(X) J(X)⁻ᵀ Ĝ_E − G(X)] holds Ĝ_E at its equilibrium value while the object moves:
    a constant joint-torque vector mapped through changing Jacobians, against the true gravity
    G(X) = Σ A_iᵀ G_i + g_o. Returns both matrices, the eigenvalues of the symmetric part of K, and
    ``k_p_min``: the smallest joint gain K_p (N m/rad, all joints) that makes sym(K) positive definite.
    """
    plant = Plant(scenario.plant_config)
    target = np.asarray(scenario.targets()[0][1], dtype=np.float64)
    s0 = plant.static_state(target, on_ground=False)
    out0 = plant.outputs(s0)
    n = plant.n_robots
    g_e = (np.asarray(out0["Jbar"]) * np.asarray(out0["F"])).reshape(n, 3)
    g_o = np.array([0.0, weight(plant.config), 0.0])

    def mismatch(pose: np.ndarray) -> np.ndarray:
        s = plant.static_state(pose, on_ground=False)
        A = object_jacobians(plant, s)
        q = plant.outputs(s)["q"]
        return joint_to_object(A, g_e) - joint_to_object(A, arm_gravity(plant, q)) - g_o

    k_geo = np.zeros((3, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = h
        k_geo[:, k] = -(mismatch(target + d) - mismatch(target - d)) / (2 * h)
    A0 = object_jacobians(plant, s0)
    k_p = np.broadcast_to(np.atleast_1d(np.asarray(scenario.controller["k_p"], dtype=np.float64)), (3 * n,))
    unit = sum(A0[i].T @ A0[i] for i in range(n))  # K_pos per unit K_p (same gain on every joint)
    k_pos = sum(A0[i].T @ np.diag(k_p[3 * i:3 * i + 3]) @ A0[i] for i in range(n))

    def min_eig(kp: float) -> float:
        m = kp * unit + k_geo
        return float(np.min(np.linalg.eigvalsh(0.5 * (m + m.T))))

    lo, hi = 0.0, 1.0
    while min_eig(hi) <= 0.0 and hi < 1e7:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if min_eig(mid) <= 0.0 else (lo, mid)
    total = k_pos + k_geo
    return {"K_pos": k_pos, "K_geo": k_geo, "K": total,
            "eig": np.sort(np.linalg.eigvalsh(0.5 * (total + total.T))), "k_p_min": hi}


def sampled_penalty(sid: str, rates_hz: Sequence[float] = _SAMPLED_RATES_HZ) -> list[dict[str, Any]]:
    """Max position error per segment of scenario ``sid``: continuous, then sampled at each rate.

    Sampled runs: zero-order hold, forward-Euler controller states (the core's sampled loop), RK4 with
    dt = period/10. Every run is recorded on a 1 ms grid so that the maxima are comparable.
    """
    rows = []
    cont = run(sid, progress=False, record_every=1)
    rows.append(_penalty_row("continuous (dopri5)", cont))
    for rate in rates_hz:
        period = 1.0 / rate
        res = run(sid, progress=False, mode="sampled", period=period, integrator="rk4", dt=period / 10.0,
                  record_every=max(1, round(1e-3 / period)))
        rows.append(_penalty_row(f"sampled {rate / 1e3:g} kHz", res))
    return rows


def _penalty_row(label: str, res: SimResult) -> dict[str, Any]:
    m = res.metrics
    return {"label": label, "segments": [(s["label"], s["max_position_error_mm"]) for s in m["segments"]],
            "peak_abs_u": m["peak_abs_u"], "wall_time": m.get("wall_time"), "stopped": m.get("stopped")}


# =========================================================================== small utilities


def _g(x: float | None, digits: int = 3) -> str:
    """A number with ``digits`` significant digits (plain notation where sensible)."""
    if x is None or not np.isfinite(x):
        return "n/a"
    x = float(x)
    if x == 0.0:
        return "0"
    mag = math.floor(math.log10(abs(x)))
    if -3 <= mag < 6:
        return f"{x:.{max(digits - 1 - mag, 0)}f}"
    return f"{x:.{digits - 1}e}"


def _z(x: float, digits: int) -> str:
    """Like :func:`_g`, but round-off below 1e-8 (a component that is zero by symmetry) prints as 0."""
    return "0" if x is not None and np.isfinite(x) and abs(x) < 1e-8 else _g(x, digits)


def _vec(v: Sequence[float], digits: int = 3) -> str:
    """A wrench (x, y, ψ components) as "(a, b, c) N, N, N m"."""
    return "(" + ", ".join(_z(float(a), digits) for a in v) + ") N, N, N m"


def _wrench(v: Sequence[float], digits: int = 3) -> str:
    return f"f_x {_z(v[0], digits)} N, f_y {_z(v[1], digits)} N, τ {_z(v[2], digits)} N m"


def _cell(text: str) -> str:
    """Escape a Markdown table cell."""
    return str(text).replace("|", "\\|")


def _seg(res: SimResult, label: str) -> dict[str, Any]:
    for s in res.metrics["segments"]:
        if s["label"] == label:
            return s
    raise KeyError(label)


def _settle_time(res: SimResult, tol_mm: float) -> float:
    """First time after which the position error stays below ``tol_mm`` (nan if never)."""
    above = np.flatnonzero(_pos_err_mm(res) >= tol_mm)
    if above.size == 0:
        return float(res.t[0])
    k = int(above[-1]) + 1
    return float(res.t[k]) if k < len(res) else float("nan")


def _gains(sc: Scenario, keys: Sequence[str] = ("k_p", "gamma", "k_f", "k_i")) -> str:
    """The regulating gains of a scenario as text ("K_p 50, Γ 1e-4, K_F 10, K_I 1"), read from its file."""
    names = {"k_p": "K_p", "gamma": "Γ", "k_f": "K_F", "k_i": "K_I", "k_int": "K_int"}
    ctrl = sc.controller
    out = []
    for k in keys:
        v = np.atleast_1d(np.asarray(ctrl.get(k, 0.0), dtype=np.float64))
        out.append(f"{names[k]} {f'{v[0]:g}' if np.all(v == v[0]) else [float(x) for x in v]}")
    return ", ".join(out)


def _sat_fraction(res: SimResult) -> float:
    m = res.metrics
    return m["saturation_time"] / m["duration"] if m["duration"] > 0 else 0.0


def _pos_err_mm(res: SimResult) -> np.ndarray:
    e = res["e"]
    return np.hypot(e[:, 0], e[:, 1]) * 1e3


# =========================================================================== report structure


class _Context:
    """Runs (cached), plants and figure output of one report."""

    def __init__(self, out: Path | None, figures: bool, log: Callable[[str], None]) -> None:
        self.out = out
        self.figures = figures and out is not None
        self.log = log
        self.results: dict[str, SimResult] = {}
        self.extra: dict[str, Any] = {}
        self.walls: dict[str, float] = {}

    def res(self, sid: str) -> SimResult:
        if sid not in self.results:
            t0 = time.perf_counter()
            self.results[sid] = run(sid, progress=False)
            self.walls[sid] = time.perf_counter() - t0
        return self.results[sid]

    def plant(self, sid: str) -> Plant:
        return Plant(self.res(sid).config)

    def save(self, sid: str, name: str, fig: Figure) -> str:
        """Write ``fig`` to figures/<sid>/<name>.png (dpi 80, palette PNG); return the relative link."""
        rel = f"figures/{sid}/{name}.png"
        if self.figures:
            assert self.out is not None
            path = self.out / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            _write_png(fig, path)
        return rel


def _write_png(fig: Figure, path: Path) -> None:
    """Save as an optimized palette PNG (antialiased line plots survive 128 colours; ~3× smaller)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow ships with matplotlib
        path.write_bytes(buf.getvalue())
        return
    buf.seek(0)
    with Image.open(buf) as im:
        im.convert("RGB").quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
            path, format="PNG", optimize=True)


def _figure(nrows: int, height: float = 2.4) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(10.0, height * nrows + 1.0), layout="constrained")
    return fig, np.asarray(fig.subplots(nrows, 1, sharex=True, squeeze=False))[:, 0]


def _standard(ctx: _Context, sec: Section, res: SimResult, names: Sequence[str], captions: dict[str, str]) -> None:
    funcs = {"position": plotting.plot_position, "valve_inputs": plotting.plot_valve_inputs,
             "internal_force": plotting.plot_internal_force, "lifting_forces": plotting.plot_lifting_forces,
             "estimates": plotting.plot_estimates, "pressures": plotting.plot_pressures,
             "friction": plotting.plot_friction}
    for name in names:
        link = ctx.save(sec.sid, name, funcs[name](res)) if ctx.figures else f"figures/{sec.sid}/{name}.png"
        sec.figures.append((link, captions.get(name, name.replace("_", " "))))


# =========================================================================== the scenarios


def _r1(ctx: _Context) -> Section:
    res = ctx.res("R1")
    m = res.metrics
    g_ratio = m["g_hat_over_weight"]
    f_int = m["steady_internal_force_N"]
    lifts = m["final_lift"]
    w = weight(res.config)
    final_mm = m["steady_state"]["position_error_mm"]
    lin = ctx.extra["lin"]["R1"]
    sec = Section("R1", "3.2 (unknown payload), lift 0.2 m, α = (½, ½), retuned gains (SPEC §4)",
                  "reaches the target; ĝ_o → true weight; equal lifting forces; F_int → 0",
                  f"ĝ_o,y/mg = {g_ratio:.4f}; F_int = {_vec(f_int, 2)}; lifts {_g(lifts[0], 4)} / {_g(lifts[1], 4)} N;"
                  f" final error {_g(final_mm, 2)} mm")
    sec.checks += [
        Check("ĝ_o,y / (m g) within 1 %", abs(g_ratio - 1) < 0.01, f"{g_ratio:.5f}"),
        Check("F_int → 0 (each component < 1 N or N m, last 10 %)", max(abs(v) for v in f_int) < 1.0,
              _wrench(f_int, 2)),
        Check("equal lifting forces (relative difference < 0.1 %)",
              abs(lifts[0] - lifts[1]) < 1e-3 * abs(np.mean(lifts)), f"{lifts[0]:.3f} N / {lifts[1]:.3f} N"),
        Check("lifting forces carry the weight (sum within 0.1 % of m g)", abs(sum(lifts) - w) < 1e-3 * w,
              f"{sum(lifts):.2f} N vs m g = {w:.2f} N"),
        Check("target reached (final position error < 0.1 mm)", final_mm < 0.1, f"{_g(final_mm, 2)} mm"),
    ]
    if lin is not None:
        sec.checks.append(Check("linearized loop at the lifted target is stable", lin.stable,
                                _modes_text(lin.slowest(2))))
    sec.items += [
        Item("ĝ_o,y at the end", "true weight", f"{_g(m['g_hat_final'][1], 5)} N = {g_ratio:.4f} m g", MATCHES),
        Item("lifting forces", "almost the same", f"{_g(lifts[0], 5)} N / {_g(lifts[1], 5)} N", MATCHES),
        Item("internal force (steady)", "≈ 0", _wrench(f_int, 2), MATCHES),
        Item("final position error", "0", f"{_g(final_mm, 2)} mm", MATCHES),
    ]
    _standard(ctx, sec, res, ("position", "lifting_forces", "estimates", "internal_force", "valve_inputs"),
              {"position": "object position and error (thesis Fig. 3.2)",
               "lifting_forces": "lifting forces (Fig. 3.4)", "estimates": "payload estimate ĝ_o (Fig. 3.5)",
               "internal_force": "internal force, all three components (Fig. 3.6)",
               "valve_inputs": "valve inputs of robot 1 (Fig. 3.3)"})
    link = (ctx.save("R1", "cylinder_pressures", plotting.plot_cylinder_pressures(res)) if ctx.figures
            else "figures/R1/cylinder_pressures.png")
    sec.figures.append((link, "chamber pressures of the link 1 actuator of robot 1 (Fig. 3.7)"))
    sec.notes.append(
        f"Gains are the retuned ones of SPEC §4 ({_gains(res.scenario)}, SI units); the thesis's "
        "printed gains are unstable on this geometry (R1t). With the retuned gains the thesis's result is "
        f"reproduced exactly: the payload estimate converges to m g = {w:.1f} N and the mirror-symmetric "
        "plant shares the load equally.")
    return sec


def _modes_text(modes: Sequence[dict[str, float]]) -> str:
    return ", ".join(f"{mo['re']:+.3g} ± {abs(mo['im']):.3g}j" if abs(mo["im"]) > 1e-9 else f"{mo['re']:+.3g}"
                     for mo in modes) + " 1/s"


def _r1t(ctx: _Context) -> Section:
    res = ctx.res("R1t")
    m = res.metrics
    sc = res.scenario
    target_y = float(sc.targets()[0][1][1])
    y = res["X"][:, 1]
    overshoot = float(np.max(y) - target_y)
    lift = abs(target_y - float(y[0]))  # the commanded lift (m)
    sat = _sat_fraction(res)
    low = y < float(res.config["ground"]["y_g"]) + 0.01  # within 1 cm of the ground
    touchdowns = int(np.sum(low[1:] & ~low[:-1]))
    lin, lin1 = ctx.extra["lin"]["R1t"], ctx.extra["lin"]["R1"]
    top = lin.slowest(1)[0] if lin is not None else None
    sec = Section("R1t", f"as R1 with the thesis gains {_gains(sc)}",
                  "a clean lift (Figs 3.2–3.7 were made with these gains)",
                  f"limit cycle: overshoot {_g(overshoot, 2)} m, saturated {sat:.0%} of the time, "
                  f"{touchdowns} touch-downs; linearized {_modes_text([top]) if top else 'n/a'}")
    sec.items += [
        Item("behaviour", "reaches the target", f"limit cycle; overshoot above the target {_g(overshoot, 3)} m "
             f"(SPEC §4: ≈ 0.4 m); drops back onto the ground {touchdowns}×", holds(touchdowns == 0 and overshoot <= REL_MATCH * lift)),
        Item("valve saturation", "(not given; SPEC §4: about half the time)", f"{sat:.0%} of the {m['duration']:g} s",
             NOT_COMPARED),
    ]
    if top is not None:
        ok = abs(top["re"] - 0.82) < 0.01 and abs(abs(top["im"]) - 2.26) < 0.01
        sec.items.append(Item("linearized eigenvalues at the lifted target", "(not given; SPEC §4: ≈ +0.82 ± 2.26j 1/s)",
                              f"{top['re']:+.4f} ± {abs(top['im']):.4f}j 1/s", NOT_COMPARED))
        sec.checks.append(Check("R1t linearization within 0.01 of SPEC's +0.82 ± 2.26j 1/s", ok,
                                f"{top['re']:+.4f} ± {abs(top['im']):.4f}j"))
        sec.checks.append(Check("R1t is unstable at the lifted target (some Re λ > 0)", not lin.stable,
                                _modes_text(lin.slowest(3))))
    else:
        sec.checks.append(Check("R1t linearization finished", False, "the core's linearize did not return"))
    sec.checks.append(Check(f"limit cycle: overshoot within ±{REL_MATCH:.0%} of SPEC's 0.4 m",
                            compare(overshoot, 0.4) == MATCHES, f"{overshoot:.3f} m"))
    sec.checks.append(Check(f"valves saturated about half the time (SPEC; ±{REL_MATCH:.0%})", compare(sat, 0.5) == MATCHES,
                            f"{sat:.1%}"))
    if lin is not None and lin1 is not None:
        rows = ["| scenario | gains | stable | slowest modes (1/s) | fastest non-zero eigenvalues (1/s) |",
                "|---|---|---|---|---|"]
        for sid, li, gains in (("R1t", lin, f"{_gains(sc)} (thesis)"),
                               ("R1", lin1, f"{_gains(ctx.res('R1').scenario)} (retuned)")):
            ev = li.eigenvalues[np.abs(li.eigenvalues) > 1e-6]
            counts: dict[str, int] = {}
            for z in sorted(ev[ev.imag >= -1e-9], key=lambda z: z.real):
                key = _g(float(z.real), 3) if abs(z.imag) < 1e-6 else f"{_g(float(z.real), 3)} ± {_g(float(z.imag), 3)}j"
                counts[key] = counts.get(key, 0) + 1
            fast = ", ".join(f"{key} (×{c})" if c > 1 else key for key, c in list(counts.items())[:3])
            rows.append(f"| {sid} | {gains} | {'yes' if li.stable else '**no**'} | {_modes_text(li.slowest(3))} | {fast} |")
        k_f = float(np.atleast_1d(sc.controller["k_f"])[0])
        n_kf = int(np.sum(np.abs(lin.eigenvalues.real + k_f) < 0.05))
        sec.body += ["Linearized closed loop (plant + controller states, exact dual-number Jacobian, "
                     "`_core.linearize`) at the lifted equilibrium: the static state at the target "
                     "(F_int = 0, off the ground) with ĝ_o = (0, m g, 0). Zero eigenvalues (the unused LuGre "
                     "states, and the chamber-pressure combinations that a closed, critically lapped valve leaves "
                     "neutral) are omitted.", "", *rows, "",
                     f"R1t has {n_kf} eigenvalues at −K_F = −{k_f:g} 1/s: the backstepping "
                     "law (3.25) cancels the modelled valve and chamber dynamics and makes the force errors F̃ decay "
                     "at K_F, so no hydraulic resonance appears in this closed loop (no mode oscillates faster than "
                     f"{_fastest_hz(lin):.2f} Hz); the unstable mode is slow ("
                     f"{abs(top['im']) / (2 * math.pi):.2f} Hz) and mechanical.", ""]
        fig = _spectrum_figure(lin, lin1)
        sec.figures.append((ctx.save("R1t", "spectrum", fig), "closed-loop eigenvalues at the lifted target, "
                            "thesis gains (R1t) against the retuned gains (R1)"))
    _standard(ctx, sec, res, ("position", "valve_inputs", "estimates"),
              {"position": "object position: lift-off, overshoot, drop back (limit cycle)",
               "valve_inputs": "valve inputs of robot 1: saturated much of the time",
               "estimates": "payload estimate ĝ_o oscillating around m g"})
    k_damp = float(res.config["friction"]["k_damp"])
    gam, k_f0 = (float(np.atleast_1d(sc.controller[k])[0]) for k in ("gamma", "k_f"))
    st = ctx.extra.get("stability")
    ki_txt = ""
    if st is not None and st.get("shipped_k_damp") == k_damp:
        from ._settle_stability import HEADING
        ki_txt = (f" Payload integral action is stable only for K_I below {_g(st['k_i_limit_shipped'], 3)} 1/s at "
                  f"these gains and this K_damp (printed: {float(np.atleast_1d(sc.controller['k_i'])[0]):g} 1/s); "
                  f"the section \"{HEADING}\" sweeps K_damp and both unit readings of K_p.")
    stab_txt = ("unstable" if not lin.stable else "stable") if lin is not None else "not linearized"
    sec.notes.append(
        f"The thesis prints these gains for Figs 3.2–3.7; linearized at the lifted target of this plant they are "
        f"{stab_txt}. The only damping is the viscous K_damp = {_g(k_damp, 3)} N s/m (a value the thesis does not "
        f"print) and Γ⁻¹J̄q̇ (Γ⁻¹/K_F = {_g(1.0 / (gam * k_f0), 3)} N s/m per cylinder).{ki_txt} The thesis's "
        "geometry (actuator mounting, base positions, object shape) is not given and is fixed by SPEC §2, so this "
        "is not a contradiction of the thesis's figures, but its Lyapunov argument (3.45)–(3.46) does not hold in "
        "general. R1 is the retuned scenario.")
    return sec


def _fastest_hz(lin: Linearization) -> float:
    """Frequency (Hz) of the fastest oscillatory non-zero mode of a linearization (0 if none)."""
    ev = lin.eigenvalues[np.abs(lin.eigenvalues) > 1e-6]
    return float(np.max(np.abs(ev.imag), initial=0.0)) / (2 * math.pi)


def _spectrum_figure(lin_t: Linearization, lin_r: Linearization) -> Figure:
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax = fig.subplots(1, 2)
    for lin, style, label in ((lin_t, "x", "R1t (thesis gains)"), (lin_r, "o", "R1 (retuned)")):
        ev = lin.eigenvalues[np.abs(lin.eigenvalues) > 1e-6]
        for a in ax:
            a.plot(ev.real, ev.imag, style, mfc="none", label=label)
    ax[0].set_xlim(-6, 2)
    ax[0].set_ylim(-8, 8)
    ax[0].set_title("slow modes")
    ax[1].set_title("all non-zero modes")
    for a in ax:
        a.axvline(0.0, color="k", lw=0.8)
        a.set_xlabel("Re λ (1/s)")
        a.grid(True, alpha=0.3)
    ax[0].set_ylabel("Im λ (1/s)")
    ax[0].legend(loc="best", fontsize="small")
    fig.suptitle("R1t / R1: linearized closed loop at the lifted target (ĝ_o = m g)")
    return fig


def _r2(ctx: _Context) -> Section:
    res = ctx.res("R2")
    m = res.metrics
    lifts = m["steady_lift_N"]
    ratio, alpha_ratio = m["lift_ratio"], m["alpha_ratio"]
    w = weight(res.config)
    sec = Section("R2", "as R1, α = (⅔, ⅓)", "lifting forces 523 N / 261 N (ratio α¹/α²)",
                  f"lifts {_g(lifts[0], 4)} N / {_g(lifts[1], 4)} N, ratio {ratio:.4f}")
    sec.items += [
        Item("lifting forces", "523 N / 261 N", f"{_g(lifts[0], 4)} N / {_g(lifts[1], 4)} N (m g = {w:.1f} N)",
             _worst([_compare(lifts[0], 523.0, 0.01), _compare(lifts[1], 261.0, 0.01)])),
        Item("ratio robot 1 / robot 2", "α¹/α² = 2", f"{ratio:.4f}", MATCHES if abs(ratio / 2 - 1) < 0.02 else DIFFERS),
        Item("internal force, error", "about as in R1",
             f"{_wrench(m['steady_internal_force_N'], 2)}; final error "
             f"{_g(m['steady_state']['position_error_mm'], 2)} mm", MATCHES),
    ]
    sec.checks += [
        Check("lift ratio within 2 % of α¹/α² = 2", abs(ratio / alpha_ratio - 1) < 0.02, f"{ratio:.5f}"),
        Check("ĝ_o,y / (m g) within 1 %", abs(m["g_hat_over_weight"] - 1) < 0.01, f"{m['g_hat_over_weight']:.5f}"),
    ]
    _standard(ctx, sec, res, ("lifting_forces", "position", "valve_inputs", "internal_force"),
              {"lifting_forces": "uneven lifting forces (thesis Fig. 3.12)", "position": "position and error (Fig. 3.8)",
               "valve_inputs": "valve inputs of both robots (Figs 3.10–3.11)",
               "internal_force": "internal force (Fig. 3.9)"})
    sec.notes.append("The thesis's 523 N + 261 N = 784 N is the payload's weight; the load distribution "
                     "W†(α) fixes the ratio exactly, and cohydra reproduces both numbers.")
    return sec


def _r3(ctx: _Context) -> Section:
    res = ctx.res("R3")
    m = res.metrics
    segs = m["segments"]
    t = res.t
    rows = ["| step | t (s) | target offset (m) | max error (mm) | error at the end (mm) | ĝ_o,y at the end (N) |",
            "|---|---|---|---|---|---|"]
    x0 = np.asarray(res.config["initial"]["pose"], dtype=np.float64)
    poses = res.scenario.reference["poses"]
    ends = []
    for k, s in enumerate(segs):
        idx = int(np.searchsorted(t, s["t1"], side="right") - 1)
        g_y = float(res["g_hat"][idx, 1])
        off = np.asarray(poses[k][:2]) - x0[:2]
        ends.append(s["steady_position_error_mm"])
        rows.append(f"| {k + 1} | {s['t0']:.0f}–{s['t1']:.0f} | ({off[0]:+.2f}, {off[1]:+.2f}) | "
                    f"{_g(s['max_position_error_mm'], 4)} | {_g(s['steady_position_error_mm'], 3)} | {_g(g_y, 5)} |")
    worst = max(ends)
    settled = sum(1 for e in ends if e < 1.0)
    lin = ctx.extra["lin"].get("R3")
    k_i = res.scenario.controller
    k_first = float(np.atleast_1d(k_i["k_i"])[0])
    k_after = float(np.atleast_1d(k_i.get("k_i_late", k_i["k_i"]))[0])
    sec = Section("R3", f"as R1, series of {len(segs)} steps, K_I {k_first:g} → {k_after:g} 1/s after the first",
                  "each step reached",
                  f"all {len(ends)} steps reached: end errors ≤ {_g(worst, 2)} mm ({settled} below 1 mm); "
                  f"ĝ_o,y/mg = {m['g_hat_over_weight']:.4f}")
    sec.items += [
        Item("each step reached", "yes (Fig. 3.13)", f"end-of-step errors {', '.join(_g(e, 2) for e in ends)} mm",
             MATCHES if worst < 5.0 else DIFFERS),
        Item("payload estimate", "identified in the first step", f"ĝ_o,y/mg = {_g(m['g_hat_over_weight'], 4)} at the end", MATCHES),
    ]
    sec.checks.append(Check("every step reached (error at its end < 5 mm, 5 % of the smallest step)", worst < 5.0,
                            f"worst {_g(worst, 3)} mm"))
    sec.checks.append(Check("payload estimate within 1 % of m g at the end", abs(m["g_hat_over_weight"] - 1) < 0.01,
                            f"{m['g_hat_over_weight']:.4f}"))
    sec.body += ["Errors per step (position error ‖(e_x, e_y)‖; 'at the end' = mean over the last 10 % of the step):",
                 "", *rows, ""]
    _standard(ctx, sec, res, ("position", "estimates", "internal_force"),
              {"position": "step series: position and error (thesis Fig. 3.13)",
               "estimates": "payload estimate over the series",
               "internal_force": "internal force over the series"})
    k_late = float(np.atleast_1d(res.scenario.controller.get("k_i_late", res.scenario.controller["k_i"]))[0])
    note = (f"Every step is reached, but with K_I = {k_late:g} 1/s the steps 3–7 end {_g(min(ends[2:]), 2)}–"
            f"{_g(max(ends[2:]), 2)} mm short of the target after 10 s: each step transient knocks ĝ_o off by a "
            "few newtons (the integrator sees the large joint errors), and the reduced K_I lets it recover only "
            "slowly")
    if lin is not None:
        note += f" — the linearized loop at the end of the series has its slowest modes at {_modes_text(lin.slowest(3))}"
    plant = ctx.plant("R3")
    s_end = res["state"][-1]
    A = object_jacobians(plant, s_end)
    k_p = float(np.atleast_1d(res.scenario.controller["k_p"])[0])
    k_yy = k_p * float(sum(A[i].T @ A[i] for i in range(plant.n_robots))[1, 1])
    dg = float(res["g_hat"][-1, 1] - weight(res.config))
    sec.notes.append(note + f". At the end of the series ĝ_o,y − m g = {_g(dg, 3)} N against the vertical position "
                     f"stiffness Σ A_iᵀ K_p A_i = {_g(k_yy, 3)} N/m (K_p = {_g(k_p, 3)} N m/rad) is "
                     f"{_g(abs(dg) / k_yy * 1e3, 2)} mm; the measured error is {_g(float(_pos_err_mm(res)[-1]), 2)} mm. "
                     "The thesis shows the series only as a figure.")
    return sec


def _r4(ctx: _Context) -> Section:
    res = ctx.res("R4")
    plant = ctx.plant("R4")
    m = res.metrics
    long = ctx.extra["R4_long"]
    ml = long.metrics
    f_int, f_long = m["steady_internal_force_N"], ml["steady_internal_force_N"]
    ge_end, ge_long = gravity_error(res, plant), gravity_error(long, plant)
    lift_k = int(np.argmax(res["F_ground"] <= 0.0))
    ge_lift = gravity_error(res, plant, lift_k)
    w = weight(res.config)
    final40 = float(_pos_err_mm(res)[-1])
    final80 = float(_pos_err_mm(long)[-1])
    stab = ctx.extra["R4_stiffness"]
    lin = ctx.extra["lin"].get("R4")
    asym = ctx.extra["R4_asym"]
    retuned = ctx.extra["R4_retuned_asym"]
    ext_end = float(np.linalg.norm(ge_end["external"]))
    ext_long = float(np.linalg.norm(ge_long["external"]))
    k_p_thesis = float(np.atleast_1d(asym.scenario.controller["k_p"])[0])
    st = ctx.extra.get("stability")
    th_run = st["runs"]["R4 thesis long"] if st is not None else None
    kpm = st["k_p_min"] if st is not None else None
    km_run = st["runs"].get("R4 kp_min") if st is not None else None
    from ._settle_stability import HEADING as heading
    shift_mm = (float(asym.scenario.targets()[0][1][0]) - float(res.scenario.targets()[0][1][0])) * 1e3
    shape = _mode_shape(lin) if lin is not None else None
    mode_txt = ("unstable" if lin is not None and not lin.stable else "stable" if lin is not None else "not linearized") \
        + (" (antisymmetric mode)" if shape is not None and not lin.stable and shape["antisymmetric"] else "")
    sec = Section("R4", f"3.3 (Ĝ_E, φ̂ estimated), gains {_gains(res.scenario, ('k_p', 'gamma', 'k_f', 'k_i', 'k_int'))}",
                  "F_int error ≈ 10 N; W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o)) → 0",
                  f"F_int = {_vec(f_int, 3)} at {m['duration']:g} s; |W J⁻ᵀ(Ĝ_E − …)| = {_g(ext_end, 2)} N "
                  f"({_g(ext_long, 2)} N at {ml['duration']:g} s); error {_g(final40, 2)} mm; "
                  f"thesis gains {mode_txt}, retuned")
    sec.items += [
        Item("internal force error (steady)", "≈ 10 N (horizontal, steady-state phase, §3.3.2)",
             f"{_wrench(f_int)} at {m['duration']:g} s; {_wrench(f_long)} at {ml['duration']:g} s",
             _compare(f_int[0], 10.0)),
        Item("W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o)) at the end", "→ 0 (Fig. 3.18)",
             f"{_vec(ge_end['external'], 2)} at {m['duration']:g} s, {_vec(ge_long['external'], 2)} at "
             f"{ml['duration']:g} s", MATCHES if ext_long < 0.01 * w else DIFFERS),
        Item("target reached", "yes (Fig. 3.14)", f"error {_g(final40, 3)} mm at {m['duration']:g} s, "
             f"{_g(final80, 3)} mm at {ml['duration']:g} s (slow)", MATCHES if final80 < 1.0 else DIFFERS),
    ]
    if lin is not None:
        sec.items.append(Item("stability at the lifted target, thesis gains", "(asserted by the proof)",
                              f"linearized: {_modes_text(lin.slowest(2))} — {'stable' if lin.stable else 'unstable'}",
                              holds(lin.stable)))
    end_lin = ctx.extra.get("R4_end_lin")
    if end_lin is not None:
        sec.items.append(Item("stability at the end of the run, shipped (retuned) gains", "(asserted by the proof)",
                              f"linearized: {_modes_text(end_lin.slowest(2))} — {'stable' if end_lin.stable else 'unstable'}",
                              MATCHES if end_lin.stable else DIFFERS))
    sec.checks += [
        Check(f"W J⁻ᵀ(Ĝ_E − …) → 0: below 1 % of m g at {ml['duration']:g} s", ext_long < 0.01 * w,
              f"|·| = {_g(ext_long, 3)} N"),
        Check("the external part decreases from the end of the run to the long run", ext_long < ext_end,
              f"{_g(ext_end, 3)} → {_g(ext_long, 3)} N"),
        Check("F_int equals the internal part of J⁻ᵀ(Ĝ_E − G_m) (5.8) within 1 %",
              abs(ge_long["internal"][0] - f_long[0]) < 0.01 * abs(f_long[0]),
              f"{_g(ge_long['internal'][0], 4)} N predicted vs {_g(f_long[0], 4)} N"),
    ]
    t_lift = float(res.t[lift_k])
    sec.body += [
        "Decomposition of the internal force (N, N, N m) into the parts of V⁺(I − W†W) J⁻ᵀ(Ĝ_E − G_m) "
        "((5.8) with K_int = 0; exact at rest):", "",
        "| time | F_int measured | from Ĝ_E | from the arms' weight −G_m | sum |", "|---|---|---|---|---|",
        f"| lift-off, t = {t_lift:.2f} s | {_vec(res['F_int'][lift_k], 3)} | {_vec(ge_lift['internal_G_E'], 3)} | "
        f"{_vec(ge_lift['internal_arms'], 3)} | {_vec(ge_lift['internal'], 3)} |",
        f"| end, t = {m['duration']:g} s | {_vec(res['F_int'][-1], 3)} | {_vec(ge_end['internal_G_E'], 3)} | "
        f"{_vec(ge_end['internal_arms'], 3)} | {_vec(ge_end['internal'], 3)} |",
        f"| long run, t = {ml['duration']:g} s | {_vec(long['F_int'][-1], 3)} | {_vec(ge_long['internal_G_E'], 3)} | "
        f"{_vec(ge_long['internal_arms'], 3)} | {_vec(ge_long['internal'], 3)} |", "",
        f"Object-space stiffness at the lifted target with Ĝ_E at its equilibrium value "
        f"(`gravity_stiffness`): position feedback K_pos,xx = {_g(stab['K_pos'][0, 0], 3)} N/m "
        f"(K_p = {_g(k_p_thesis, 3)} N m/rad), geometric stiffness of the constant Ĝ_E K_geo,xx = {_g(stab['K_geo'][0, 0], 3)} N/m; "
        f"eigenvalues of the symmetric part of K = K_pos + K_geo: {', '.join(_g(v, 3) for v in stab['eig'])}. "
        f"K is positive definite only for K_p > {_g(stab['k_p_min'], 3)} N m/rad.", "",
    ]
    if lin is not None and shape is not None:
        phi_s = float(asym.scenario.controller.get("phi_hat0_scale", 1.0))
        sec.body += [f"Linearized at the lifted equilibrium (`lifted_equilibrium`: Ĝ_E = J̄F of the static state, "
                     f"φ̂ = {phi_s:g} φ): slowest modes {_modes_text(lin.slowest(3))}. The eigenvector of the mode "
                     f"with the largest real part ({'real' if shape['real'] else 'complex'}) moves the object in "
                     f"{shape['moves']} (|v_y|/max(|v_x|, |v_ψ|) = {shape['y_ratio']:.1e}): it is "
                     f"{'antisymmetric' if shape['antisymmetric'] else 'not antisymmetric'} under the mirror x → −x, "
                     "ψ → −ψ of the two-robot plant, which leaves y unchanged.", ""]
    asym_txt = _run_outcome(asym)
    ret_txt = _run_outcome(retuned)
    sec.body += [f"Mirror symmetry broken by moving the target {_g(shift_mm, 2)} mm in x, thesis gains "
                 f"{_gains(asym.scenario, ('k_p', 'gamma', 'k_f'))}: {asym_txt}. "
                 f"With {_gains(retuned.scenario, ('k_p', 'gamma', 'k_f'))} (the shipped, retuned R4), the "
                 f"same asymmetric target: {ret_txt}.", ""]
    sec.checks.append(Check("symmetric R4 stays exactly symmetric (max |e_x| < 1 µm)",
                            float(np.max(np.abs(res["e"][:, 0]))) < 1e-6,
                            f"max |e_x| = {_g(float(np.max(np.abs(res['e'][:, 0]))) * 1e3, 2)} mm"))
    fig = _gravity_figure(res, plant, friction=False, title="R4: Ĝ_E error, external and internal parts")
    sec.figures.append((ctx.save("R4", "gravity_error", fig),
                        "top: W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o)) (thesis Fig. 3.18); bottom: F_int,x and τ_int against "
                        "the internal part of J⁻ᵀ(Ĝ_E − G_m)"))
    _standard(ctx, sec, res, ("position", "internal_force", "estimates", "valve_inputs"),
              {"position": "position and error (thesis Fig. 3.14): the object rests on the ground until Ĝ_E "
                           "carries the weight", "internal_force": "internal force (Fig. 3.16)",
               "estimates": "Ĝ_E and φ̂/φ (Fig. 3.17)", "valve_inputs": "valve inputs of robot 1 (Fig. 3.15)"})
    sec.notes += [
        f"**Internal force {_g(abs(f_int[0]) / 10.0, 2)}× the thesis's 10 N.** (3.56) integrates d/dt Ĝ_E = −K_I K_p q̃ joint by joint. Only the "
        "external part of the Ĝ_E error is driven to zero (through q̃ → 0, Fig. 3.18 — reproduced); its "
        "internal part V⁺(I − W†W)J⁻ᵀ(Ĝ_E − G_m) is invisible to the position loop and simply stays where the "
        f"integration left it. Here the object sits on the ground for {t_lift:.1f} s (Ĝ_E starts at 0 and has to "
        "integrate up to the weight) and then approaches the target with a joint error that stays below 1 mm only "
        f"from t ≈ {_g(_settle_time(res, 1.0), 3)} s on: at lift-off the internal part is already {_g(ge_lift['internal'][0], 3)} N and it ends at "
        f"{_g(ge_long['internal'][0], 3)} N, matching the measured F_int to the newton. Theory bounds this error "
        "but does not make it small; its size depends on the geometry (how the joint error projects onto internal "
        "wrenches) and on how long the lift takes, neither of which is given in the thesis. The thesis's 10 N is not "
        "reproducible on this geometry with these gains" + (
            f", nor with the thesis's own gains: on the exactly symmetric target they give F_int,x = "
            f"{_g(th_run['F_int'][0], 3)} N at {th_run['t_end']:g} s (error {_g(th_run['err_mm'], 2)} mm; section "
            f"\"{heading}\")." if th_run is not None else "."),
        f"**The thesis gains are {'unstable' if lin is not None and not lin.stable else 'not shown unstable'} here "
        "(SPEC §4: check every Ch. 3–5 scenario).** With a constant "
        "joint-space gravity estimate, moving the object sideways keeps the joint torques fixed while the arms' "
        "Jacobians and gravity torques change: a geometric stiffness of "
        f"{_g(stab['K_geo'][0, 0], 3)} N/m in x against only {_g(stab['K_pos'][0, 0], 3)} N/m from "
        f"K_p = {_g(k_p_thesis, 3)} N m/rad. " + (
            f"The loop has a real positive eigenvalue {lin.slowest(1)[0]['re']:+.3g} 1/s (a static divergence in "
            f"{shape['moves']}). " if shape is not None and shape["real"] and not lin.stable else "")
        + "A run with those gains converges only while the mirrored plant, controller and reference stay exactly "
        "symmetric, so the antisymmetric mode is never excited" + (
            f" (symmetric target: {'converged' if th_run['converged'] else 'not converged'}, error "
            f"{_g(th_run['err_mm'], 2)} mm at {th_run['t_end']:g} s)" if th_run is not None else "")
        + f"; a {_g(shift_mm, 2)} mm asymmetry of the target makes it diverge ({asym_txt}). R4 therefore ships retuned gains (SPEC §4: retune minimally only if unstable). "
        f"The object-space stiffness K is positive definite only for K_p > {_g(stab['k_p_min'], 3)} N m/rad" + (
            f"; the linearization with the thesis's Γ and K_F is stable only for K_p ≥ {_g(kpm['boundary'], 4)} N m/rad, "
            f"and with K_p = {_g(kpm['grid_value'], 4)} N m/rad the lift "
            + (f"converges (error {_g(km_run['err_mm'], 2)} mm)" if km_run["converged"] else
               f"does not settle (error {_g(km_run['err_mm'], 2)} mm at {km_run['t_end']:g} s, valves saturated "
               f"{km_run['saturated']:.0%} of the time)")
            + ", so Γ and K_F are retuned as well" if km_run is not None else "")
        + f": {_gains(retuned.scenario, ('k_p', 'gamma', 'k_f'))}, with which the asymmetric target {ret_txt}. "
        "All numbers above are for the retuned gains.",
    ]
    return sec


def _mode_shape(lin: Linearization) -> dict[str, Any]:
    """Object motion in the eigenvector of the eigenvalue with the largest real part.

    ``moves``: the object coordinates it moves; ``y_ratio`` = |v_y| / max(|v_x|, |v_ψ|); ``antisymmetric``:
    the mode is odd under the plant's mirror x → −x, ψ → −ψ (y even), i.e. v_y vanishes against v_x, v_ψ
    (ratio < 1e-6); ``real``: the eigenvalue is real. Only the object coordinates are compared.
    """
    w, vecs = np.linalg.eig(lin.A)
    j = int(np.argmax(w.real))
    real = abs(w[j].imag) < 1e-9
    v = vecs[:, j].real if real else np.abs(vecs[:, j])
    comp = {n: abs(float(v[lin.names.index(n)])) for n in ("x_o", "y_o", "psi_o")}
    big = max(comp["x_o"], comp["psi_o"], 1e-300)
    top = max(comp.values())
    moves = [lab for n, lab in (("x_o", "x"), ("y_o", "y"), ("psi_o", "ψ")) if comp[n] > 1e-6 * top]
    ratio = comp["y_o"] / big
    return {"moves": " and ".join(moves), "y_ratio": ratio, "antisymmetric": bool(ratio < 1e-6), "real": real}


def _run_outcome(res: SimResult) -> str:
    m = res.metrics
    if m.get("stopped"):
        return (f"stopped at t = {m['stopped']['t']:.1f} s ({m['stopped']['reason']}) after max |e_x| = "
                f"{_g(m['max_abs_error']['x'] * 1e3, 3)} mm")
    return (f"converges, error {_g(float(_pos_err_mm(res)[-1]), 2)} mm at {m['duration']:g} s, "
            f"F_int,x = {_g(m['steady_internal_force_N'][0], 3)} N")


def _gravity_series(res: SimResult, plant: Plant, friction: bool, max_points: int = 800) -> dict[str, np.ndarray]:
    stride = max(1, len(res) // max_points)
    ks = np.arange(0, len(res), stride)
    ext, internal = [], []
    for k in ks:
        g = gravity_error(res, plant, int(k), friction)
        ext.append(g["external"])
        internal.append(g["internal"])
    return {"t": res.t[ks], "external": np.array(ext), "internal": np.array(internal)}


def _gravity_figure(res: SimResult, plant: Plant, friction: bool, title: str) -> Figure:
    s = _gravity_series(res, plant, friction)
    fig, ax = _figure(4, height=2.0)
    lab = "W J⁻ᵀ(Ĝ_E − (G_m + J̄F_fr + JᵀW†g_o))" if friction else "W J⁻ᵀ(Ĝ_E − (G_m + JᵀW†g_o))"
    for k, (name, c) in enumerate((("x (N)", "tab:blue"), ("y (N)", "tab:orange"), ("ψ (N m)", "tab:green"))):
        for a in ax[:2]:
            a.plot(s["t"], s["external"][:, k], color=c, label=name)
    ax[0].set_ylabel("external part")
    ax[0].set_title(lab + "  (y: along gravity)")
    ax[1].set_ylim(-20.0, 20.0)
    ax[1].set_ylabel("zoom ±20")
    for row, (k, unit) in enumerate(((0, "N"), (2, "N m")), start=2):
        ax[row].plot(res.t, res["F_int"][:, k], color="tab:red", label="measured F_int")
        ax[row].plot(s["t"], s["internal"][:, k], "--", color="k", label="internal part of J⁻ᵀ(Ĝ_E − G_m"
                     + (" − J̄F_fr)" if friction else ")"))
        ax[row].set_ylabel(("F_int,x" if k == 0 else "τ_int") + f" ({unit})")
    for a in ax:
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    ax[-1].set_xlabel("time (s)")
    fig.suptitle(title + "\n(the internal part is F_int at rest; the ground reaction is external and does not enter)")
    return fig


def _r5(ctx: _Context) -> Section:
    res = ctx.res("R5")
    m = res.metrics
    motion, hold = _seg(res, "motion"), _seg(res, "hold")
    trans = motion["max_position_error_mm"]
    final = float(_pos_err_mm(res)[-1])
    f_int = m["steady_internal_force_N"]
    u_max = float(res.config["hydraulics"]["u_max"])
    peak = m["peak_abs_u"] / u_max
    pred = arm_dynamics_internal(res, ctx.plant("R5"))
    sec = Section("R5", "4 (tracking + acceleration observer), ptp 0.3 m, estimates ≥ 50 % off, no force feedback",
                  "transient error ≈ 1 mm → 0; F_int ≈ 40 N",
                  f"transient {_g(trans, 2)} mm → {_g(final, 2)} mm; F_int,x {_g(f_int[0], 2)} N; peak |u| {peak:.0%}")
    sec.items += [
        Item("transient position error", "≈ 1 mm", f"{_g(trans, 3)} mm (max during the motion)", _compare(trans, 1.0)),
        Item("final error", "→ 0", f"{_g(final, 2)} mm at {m['duration']:g} s (hold max {_g(hold['max_position_error_mm'], 2)} mm)",
             holds(final < 0.01)),
        Item("internal force (steady)", "≈ 40 N (horizontal)", _wrench(f_int), _compare(f_int[0], 40.0)),
        Item("F_int against (4.36): −V⁺(I − W†W)J⁻ᵀ(H_m q̈ + C_m q̇ + G_m)", "bounded error (4.37)",
             f"{_vec(pred)} predicted, {_vec(res['F_int'][-1])} measured at the end",
             holds(all(abs(pred[j] - res["F_int"][-1][j]) < 0.01 * abs(res["F_int"][-1][j]) for j in (0, 2)))),
        Item("peak |u|", "(SPEC §6: ≈ 95 % of the opening)", f"{m['peak_abs_u']:.2f} V = {peak:.1%} of u_max, "
             f"saturated {m['saturation_time']:g} s", NOT_COMPARED),
    ]
    sec.checks += [
        Check("error → 0 (final < 0.01 mm)", final < 0.01, f"{_g(final, 2)} mm"),
        Check("lifting forces shared equally (ratio within 0.1 % of 1)", abs(m["lift_ratio"] - 1) < 1e-3,
              f"{m['lift_ratio']:.5f}"),
        Check("final F_int equals (4.36) within 1 % (f_x and τ)",
              all(abs(pred[j] - res["F_int"][-1][j]) < 0.01 * abs(res["F_int"][-1][j]) for j in (0, 2)),
              f"{_vec(pred, 4)} vs {_vec(res['F_int'][-1], 4)}"),
    ]
    _standard(ctx, sec, res, ("position", "valve_inputs", "internal_force", "estimates", "lifting_forces"),
              {"position": "ptp: position and error (thesis Figs 4.2–4.3)",
               "valve_inputs": "valve inputs of robot 1 (Fig. 4.4): near the limit at the peak velocity",
               "internal_force": "internal force (Fig. 4.5)", "estimates": "parameter estimates (Fig. 4.6)",
               "lifting_forces": "lifting forces (Fig. 4.7)"})
    sec.notes.append(
        f"The steady internal force is exactly what (4.36) predicts for this controller without force feedback: "
        "the internal part of the arms' own weight (and, while moving, of H_m q̈ + C_m q̇), which T^d = W†(…) does "
        f"not compensate. Its horizontal component, {_g(f_int[0], 3)} N, happens to match the thesis's ≈ 40 N; it is "
        "fixed by the arm geometry at the end pose, which differs from the thesis's, so the agreement is partly "
        f"luck. The internal moment ({_g(f_int[2], 3)} N m) is far larger, as SPEC §6 warns (the thesis plots only "
        "the horizontal force). The transient error is "
        f"{_g(1.0 / trans, 2)}× smaller than the thesis's ≈ 1 mm; K_F, Γ_F, Γ_θ and Γ_φ are not printed in Ch. 4 (the "
        "Ch. 6 values are used, SPEC §4). The error follows Γ_θ: with Γ_θ "
        f"{_g(ctx.extra['settle_tracking']['scale_1mm'], 2)}× the Ch. 6 values the run gives the thesis's 1 mm "
        "(see the study below). The error is insensitive to K_F ("
        + ", ".join(f"K_F {kf:g}: {_g(v, 3)} mm" for kf, v in ctx.extra["R5_kf"].items())
        + f", against {_g(trans, 3)} mm with the Ch. 6 value {_g(float(np.atleast_1d(res.scenario.controller['k_f'])[0]), 3)}). "
        "The continuous-mode simulation also removes the sampling penalty, which is small here (see "
        "'Sampled-data penalty').")
    return sec


def _r6(ctx: _Context) -> Section:
    res = ctx.res("R6")
    m = res.metrics
    start = _seg(res, "start transient")
    later = [s for s in m["segments"] if s["label"] not in ("start transient", "hold")]
    later_max = max(s["max_position_error_mm"] for s in later)
    t, fx = res.t, res["F_int"][:, 0]
    stats = []
    for s in later:
        mask = (t >= s["t0"]) & (t < s["t1"])
        stats.append((s["label"], float(np.mean(fx[mask])), float(0.5 * (np.max(fx[mask]) - np.min(fx[mask])))))
    plant = ctx.plant("R6")
    ks = [k for k in range(0, len(res), 5) if res.t[k] >= 1.0]
    pred = np.array([arm_dynamics_internal(res, plant, k) for k in ks])
    dev = float(np.max(np.abs(pred[:, 0] - res["F_int"][ks, 0])))
    center = np.asarray(res.scenario.reference["center"], dtype=np.float64)
    axis = np.asarray(res.scenario.reference.get("axis", [0.0, 1.0, 0.0]), dtype=np.float64)
    amps = [float(a) for a in res.scenario.reference["amplitudes"]]
    quasi = [(a, static_arm_internal(res.config, center - a * axis)[0], static_arm_internal(res.config, center + a * axis)[0])
             for a in amps]
    sec = Section("R6", "4, sinusoid 0.1 m at 0.2 Hz then 0.02 m at 1 Hz", "≈ 3 mm transient, < 0.2 mm after; "
                  "F_int offsets 20 N / 10 N", f"start {_g(start['max_position_error_mm'], 2)} mm, after ≤ "
                  f"{_g(later_max, 2)} mm; F_int,x offsets {' / '.join(_g(o, 2) for _, o, _ in stats)} N")
    sec.items += [
        Item("start transient (first second)", "≈ 3 mm", f"{_g(start['max_position_error_mm'], 3)} mm",
             _compare(start["max_position_error_mm"], 3.0)),
        Item("error after the transient", "< 0.2 mm", ", ".join(f"{s['label']}: {_g(s['max_position_error_mm'], 3)} mm"
                                                                 for s in later), bound(later_max, 0.2)),
        Item("F_int,x offsets (mean per segment)", "20 N / 10 N", " / ".join(f"{_g(o, 3)} N" for _, o, _ in stats),
             _worst([_compare(stats[0][1], 20.0), _compare(stats[-1][1], 10.0)])),
        Item("F_int,x amplitudes (half peak-to-peak)", "10 N / 5 N", " / ".join(f"{_g(a, 3)} N" for _, _, a in stats),
             _worst([_compare(stats[0][2], 10.0), _compare(stats[-1][2], 5.0)])),
        Item("internal moment (steady)", "(not reported)", f"{_g(m['steady_internal_force_N'][2], 3)} N m",
             NOT_COMPARED),
        Item("F_int against (4.36) along the trajectory", "bounded error (4.37)",
             f"max |F_int,x − (4.36)| = {_g(dev, 2)} N over t ≥ 1 s", holds(dev < 2.0)),
    ]
    sec.checks += [
        Check("F_int,x follows (4.36) within 2 N after the start transient", dev < 2.0, f"max deviation {_g(dev, 3)} N"),
    ]
    _standard(ctx, sec, res, ("position", "valve_inputs", "internal_force", "estimates", "lifting_forces"),
              {"position": "sinusoid: position and error (thesis Figs 4.8–4.9)",
               "valve_inputs": "control signals of robot 1 (Fig. 4.10)",
               "internal_force": "internal force (Fig. 4.11)", "estimates": "parameter estimates (Fig. 4.12)",
               "lifting_forces": "lifting forces (Fig. 4.13)"})
    sec.notes.append(
        f"The start transient (the reference starts at 0.04π m/s, the plant at rest) matches; after it the error "
        f"stays below {_g(later_max, 2)} mm, {_g(later_max / 0.2, 2)}× the thesis's bound — the same size.")
    # the amplitude the arms' weight alone predicts: half the swing of its internal part between the segment's ends
    pred = [abs(hi - lo) / 2.0 for _, lo, hi in quasi]
    amp = [a for _, _, a in stats]
    sec.body += [f"### {_R6_AMP_HEADING}", "",
                 "The internal force follows (4.36) to within "
                 f"{_g(dev, 2)} N: it is the internal part of the arms' own H_m q̈ + C_m q̇ + G_m, which T^d = W†(…) "
                 "does not distribute, not a controller error. Its slow part is the arms' weight: the internal part "
                 "of the arms' static weight alone (the object held still at the segment's extremes) is "
                 + "; ".join(f"{_g(lo, 3)} N / {_g(hi, 3)} N at ∓{a * 1e3:g} mm from the centre" for a, lo, hi in quasi)
                 + ", so it predicts F_int,x amplitudes of "
                 + " / ".join(f"{_g(v, 3)} N" for v in pred)
                 + " against the measured " + " / ".join(f"{_g(v, 3)} N" for v in amp)
                 + " (0.2 Hz / 1 Hz; the rest is H_m q̈ + C_m q̇). The size of this swing is set by how the "
                 "arms' weight projects onto internal wrenches along the stroke — the mounting, base positions and "
                 "grasp of SPEC §2, which the thesis does not give — so the thesis's 10 N / 5 N belong to its own "
                 "geometry.", ""]
    if any(i.agreement == DIFFERS and i.quantity.startswith("F_int,x amplitudes") for i in sec.items):
        sec.explained_by.append(_R6_AMP_HEADING)  # the study explains the amplitude row, not any other
    return sec


_R6_AMP_HEADING = "R6: the internal-force amplitude is the arms' weight along the stroke"


def _r7(ctx: _Context) -> Section:
    res = ctx.res("R7")
    plant = ctx.plant("R7")
    m = res.metrics
    ident = friction_identity(res, plant)
    final = float(_pos_err_mm(res)[-1])
    f_int = m["steady_internal_force_N"]
    sec = Section("R7", "3.2 with LuGre friction (F_sl 900, F_st 1100 N), gains retuned for friction",
                  "target reached; payload over-estimated; F_int ≠ 0",
                  f"error {_g(final, 2)} mm; ĝ_o,y/mg = {m['g_hat_over_weight']:.3f}; ĝ_o − g_o = friction wrench "
                  f"within {ident['rel']:.1e}; F_int,x {_g(f_int[0], 3)} N")
    sec.items += [
        Item("target reached", "yes (Fig. 5.1)", f"error {_g(final, 3)} mm at {m['duration']:g} s", MATCHES),
        Item("payload estimate", "over-estimated: ĝ_o = W J⁻ᵀ J̄ F_fr + g_o",
             f"ĝ_o,y = {_g(m['g_hat_final'][1], 4)} N = {m['g_hat_over_weight']:.3f} m g; ĝ_o − g_o = "
             f"{_vec(ident['excess'], 4)}, W J⁻ᵀ J̄ F_fr = {_vec(ident['friction_wrench'], 4)} "
             f"(relative difference {ident['rel']:.1e})", MATCHES if ident["rel"] < 1e-2 else DIFFERS),
        Item("internal force (steady)", "≠ 0 (Fig. 5.5, (5.4))", _wrench(f_int), MATCHES),
    ]
    sec.checks += [
        Check("ĝ_o − g_o equals the friction wrench W J⁻ᵀ J̄ F_fr (relative 1e-2)", ident["rel"] < 1e-2,
              f"{ident['rel']:.2e}"),
        Check("payload over-estimated (ĝ_o,y > m g)", m["g_hat_over_weight"] > 1.0, f"{m['g_hat_over_weight']:.4f}"),
        Check("F_int ≠ 0 (|F_int,x| > 10 N)", abs(f_int[0]) > 10.0, f"{_g(f_int[0], 3)} N"),
        Check("target reached (error < 1 mm)", final < 1.0, f"{_g(final, 3)} mm"),
    ]
    fig, ax = _figure(1, height=3.2)
    fr_series = np.array([plant.outputs(res["state"][k], res["u"][k])["F_fr_object"] for k in range(0, len(res), 5)])
    ts = res.t[::5]
    ax[0].plot(res.t, res["g_hat"][:, 1] - weight(res.config), color="tab:orange", label="ĝ_o,y − m g")
    ax[0].plot(ts, fr_series[:, 1], "--", color="k", label="(W J⁻ᵀ J̄ F_fr)_y")
    ax[0].set_ylabel("N")
    ax[0].set_title("payload over-estimate against the friction wrench (equal at the equilibrium)")
    for a in ax:
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    ax[-1].set_xlabel("time (s)")
    fig.suptitle("R7: ĝ_o = W J⁻ᵀ J̄ F_fr + g_o (thesis §5.1.2); the x and ψ components are zero by symmetry")
    sec.figures.append((ctx.save("R7", "friction_identity", fig), "ĝ_o − g_o against the friction wrench"))
    _standard(ctx, sec, res, ("position", "valve_inputs", "lifting_forces", "estimates", "internal_force", "friction"),
              {"position": "position and error (thesis Fig. 5.1)",
               "valve_inputs": "control signals of robot 1 (Fig. 5.2)",
               "lifting_forces": "load sharing: the lifting forces of the two robots (Fig. 5.3)",
               "estimates": "payload estimate (Fig. 5.4)",
               "internal_force": "internal force (Fig. 5.5)", "friction": "actuator friction forces"})
    sec.notes.append(
        f"Friction holds {_g(ident['friction_wrench'][1], 4)} N of the object's weight in the final rest state "
        f"(stiction: each cylinder stops with up to F_st = {res.config['friction']['f_st']:g} N of friction), so the "
        "integrator ĝ_o ends at "
        f"{m['g_hat_over_weight']:.2f} m g — the thesis's equilibrium relation holds to {ident['rel']:.0e}. How "
        "much friction remains locked in depends on the approach, so only the identity (not the size) is "
        "comparable with the thesis, whose gains for this run are not printed ('the best performing gains'; "
        f"ours: {_gains(res.scenario, ('k_p', 'k_i'))}).")
    sig = ctx.extra.get("conventions", {}).get("signals")
    if sig:
        r7g, r1g = sig["R7 gains"], sig["R1 gains"]
        sec.notes.append(
            "Control signals (Fig. 5.2, \"slightly higher\" than without friction): with the friction switched off "
            f"at fixed gains the RMS |u| of robot 1 is {r1g['none']['rms_u']:.3g} V against {r1g['friction']['rms_u']:.3g} V "
            f"with friction at R1's gains, and {r7g['none']['rms_u']:.3g} V against {r7g['friction']['rms_u']:.3g} V at "
            "R7's (report section \"Conventions\"): "
            + ("whether friction raises the signals depends on the gains."
               if (r1g["friction"]["rms_u"] > r1g["none"]["rms_u"]) != (r7g["friction"]["rms_u"] > r7g["none"]["rms_u"])
               else "the same direction at both gain sets."))
    return sec


def _r8(ctx: _Context) -> Section:
    res, resb = ctx.res("R8"), ctx.res("R8b")
    plant = ctx.plant("R8")
    m, mb = res.metrics, resb.metrics
    f, fb = m["steady_internal_force_N"], mb["steady_internal_force_N"]
    ratio_x, ratio_t = abs(f[0] / fb[0]), abs(f[2] / fb[2])
    k_int = float(resb.scenario.controller["k_int"])
    ge = gravity_error(res, plant, friction=True)
    long, longb = ctx.extra["R8_long"], ctx.extra["R8b_long"]
    ml, mlb = long.metrics, longb.metrics
    ge_long = gravity_error(long, plant, friction=True)
    final, finalb = float(_pos_err_mm(res)[-1]), float(_pos_err_mm(resb)[-1])
    sec = Section("R8", "3.3 with LuGre friction, gains of R4, K_int 0", "F_int error ≈ 240 N",
                  f"F_int = {_vec(f, 3)}; error {_g(final, 2)} mm at {m['duration']:g} s")
    secb = Section("R8b", "as R8 with K_int = 20", "F_int error ≈ 10 N (from ≈ 240 N)",
                   f"F_int = {_vec(fb, 3)}; reduction {ratio_x:.1f}× (f_x), {ratio_t:.1f}× (τ); 1 + K_int = {1 + k_int:g}")
    sec.items += [
        Item("internal force error (steady)", "≈ 240 N", _wrench(f), _compare(f[0], 240.0)),
        Item("W J⁻ᵀ(Ĝ_E − (G_m + J̄F_fr + JᵀW†g_o))", "→ 0 (Fig. 5.9)",
             f"{_vec(ge['external'], 2)} at {m['duration']:g} s; {_vec(ge_long['external'], 2)} at {ml['duration']:g} s",
             MATCHES if np.linalg.norm(ge_long["external"]) < 0.01 * weight(res.config) else DIFFERS),
        Item("target reached", "yes (Fig. 5.6)", f"error {_g(final, 3)} mm at {m['duration']:g} s, "
             f"{_g(float(_pos_err_mm(long)[-1]), 3)} mm at {ml['duration']:g} s (slow)",
             MATCHES if float(_pos_err_mm(long)[-1]) < 1.0 else DIFFERS),
    ]
    secb.items += [
        Item("internal force error (steady)", "≈ 10 N", _wrench(fb), _compare(fb[0], 10.0)),
        Item("reduction by K_int = 20", "240 N → 10 N (24×)", f"{ratio_x:.1f}× (f_x), {ratio_t:.1f}× (τ); (5.8): "
             f"1 + K_int = {1 + k_int:g}", _compare(ratio_x, 24.0)),
        Item("position", "unchanged from R8", f"error {_g(finalb, 3)} mm at {mb['duration']:g} s "
             f"(R8: {_g(final, 3)} mm), {_g(float(_pos_err_mm(longb)[-1]), 3)} mm at {mlb['duration']:g} s",
             _compare(finalb, final)),
    ]
    secb.checks += [
        Check("K_int = 20 reduces F_int at least 5×", ratio_x >= 5.0 and ratio_t >= 5.0, f"{ratio_x:.2f}×, {ratio_t:.2f}×"),
        Check("reduction within 2 % of 1 + K_int ((5.8), exact at rest)", abs(ratio_x / (1 + k_int) - 1) < 0.02,
              f"{ratio_x:.2f} vs {1 + k_int:g}"),
    ]
    sec.checks += [
        Check("F_int equals the internal part of J⁻ᵀ(Ĝ_E − G_m − J̄F_fr) (5.8) within 2 %",
              abs(ge["internal"][0] - res["F_int"][-1][0]) < 0.02 * abs(res["F_int"][-1][0]),
              f"{_g(ge['internal'][0], 4)} N predicted vs {_g(res['F_int'][-1][0], 4)} N"),
        Check(f"W J⁻ᵀ(Ĝ_E − …) → 0: below 1 % of m g at {ml['duration']:g} s",
              np.linalg.norm(ge_long["external"]) < 0.01 * weight(res.config),
              f"|·| = {_g(float(np.linalg.norm(ge_long['external'])), 3)} N"),
    ]
    sec.body += [
        "Parts of the internal force at the end (N, N, N m), V⁺(I − W†W) J⁻ᵀ(·) of:", "",
        "| run | F_int measured | Ĝ_E | −G_m (arms) | −J̄F_fr (friction) |", "|---|---|---|---|---|",
        f"| R8, {m['duration']:g} s | {_vec(res['F_int'][-1], 3)} | {_vec(ge['internal_G_E'], 3)} | "
        f"{_vec(ge['internal_arms'], 3)} | {_vec(ge['internal_friction'], 3)} |",
        f"| R8, {ml['duration']:g} s | {_vec(long['F_int'][-1], 3)} | {_vec(ge_long['internal_G_E'], 3)} | "
        f"{_vec(ge_long['internal_arms'], 3)} | {_vec(ge_long['internal_friction'], 3)} |", "",
        f"Long runs ({ml['duration']:g} s): R8 F_int = {_vec(ml['steady_internal_force_N'], 3)}, R8b F_int = "
        f"{_vec(mlb['steady_internal_force_N'], 3)}; ratio {abs(ml['steady_internal_force_N'][0] / mlb['steady_internal_force_N'][0]):.1f}×.", "",
    ]
    fig = _gravity_figure(res, plant, friction=True, title="R8: Ĝ_E error with friction, external and internal parts")
    sec.figures.append((ctx.save("R8", "gravity_error", fig), "top: W J⁻ᵀ(Ĝ_E − (G_m + J̄F_fr + JᵀW†g_o)) "
                        "(thesis Fig. 5.9); bottom: F_int against the internal part"))
    _standard(ctx, sec, res, ("position", "internal_force", "valve_inputs"),
              {"position": "position and error (thesis Fig. 5.6)", "internal_force": "internal force (Fig. 5.8)",
               "valve_inputs": "valve inputs of robot 1 (Fig. 5.7)"})
    # R8b: internal force of both runs in one figure
    fig, ax = _figure(2)
    for row, (k, unit) in enumerate(((0, "N"), (2, "N m"))):
        ax[row].plot(res.t, res["F_int"][:, k], label="R8, K_int = 0")
        ax[row].plot(resb.t, resb["F_int"][:, k], label=f"R8b, K_int = {k_int:g}")
        ax[row].set_ylabel(("F_int,x" if k == 0 else "τ_int") + f" ({unit})")
        ax[row].legend(loc="best", fontsize="small")
        ax[row].grid(True, alpha=0.3)
    ax[-1].set_xlabel("time (s)")
    fig.suptitle("R8 / R8b: internal force without and with internal-force feedback (thesis Figs 5.8, 5.10)")
    secb.figures.append((ctx.save("R8b", "internal_force_compare", fig), "internal force, K_int = 0 against K_int = 20 "
                         "(thesis Fig. 5.10)"))
    _standard(ctx, secb, resb, ("internal_force", "position"),
              {"internal_force": "internal force with K_int = 20 (Fig. 5.10)", "position": "position and error"})
    gb = gravity_error(resb, Plant(resb.config), friction=True)
    sec.notes.append(
        f"**Internal force ≈ {_g(f[0] / 240.0, 2)}× the thesis's 240 N — the mechanism of R4.** Friction adds the "
        f"J̄F_fr term of (5.7)–(5.8), but most of the internal force is again the internal part of Ĝ_E that "
        f"(3.56) builds up during the lift (the table above: {_g(ge['internal_G_E'][0], 3)} N from Ĝ_E, "
        f"{_g(ge['internal_friction'][0], 3)} N from −J̄F_fr, {_g(ge['internal_arms'][0], 3)} N from −G_m at "
        f"{m['duration']:g} s). The error stays below 1 mm from t ≈ {_g(_settle_time(res, 1.0), 3)} s on "
        f"(R4: {_g(_settle_time(ctx.res('R4'), 1.0), 3)} s); F_int,x is {_g(f[0], 3)} N at {m['duration']:g} s and "
        f"{_g(ml['steady_internal_force_N'][0], 3)} N at {ml['duration']:g} s. (5.8) holds: F_int is the internal "
        "part of J⁻ᵀ(Ĝ_E − G_m − J̄F_fr)." + _thesis_gain_note(ctx, "R8"))
    secb.notes.append(
        f"(5.8) predicts F_int = (1 + K_int)⁻¹ × (the same Ĝ_E error): the measured reduction {ratio_x:.1f}× is "
        f"1 + K_int = {1 + k_int:g} to within {abs(ratio_x / (1 + k_int) - 1):.1%}, and the thesis's 240 N → 10 N is 24×. "
        f"The absolute value is {_g(fb[0] / 10.0, 2)}× the thesis's because R8's is (see R8). The internal part "
        f"of the Ĝ_E error in R8b is {_vec(gb['internal'], 3)}, (1 + K_int) F_int = {_vec(np.asarray(fb) * (1 + k_int), 3)}."
        + _thesis_gain_note(ctx, "R8b"))
    return sec, secb  # type: ignore[return-value]


def _thesis_gain_note(ctx: _Context, sid: str) -> str:
    """A sentence on ``sid`` run with the thesis's 3.3 gains (from the stability section), or ''."""
    st = ctx.extra.get("stability")
    if st is None or f"{sid} thesis long" not in st["runs"]:
        return ""
    from ._settle_stability import HEADING, SAME_REL, STABLE_TOL

    r, sh = st["runs"][f"{sid} thesis long"], st["runs"][f"{sid} shipped"]
    lin_ok = st["sweeps"][("3.3 LuGre", "N m/rad")][st["grid"].index(st["shipped_k_damp"])] <= STABLE_TOL
    shifts_ok = all(v["converged"] for k, v in st["runs"].items() if k.startswith("R8 thesis shift"))
    same = r["converged"] and abs(r["F_int"][0] - sh["F_int"][0]) <= SAME_REL * abs(sh["F_int"][0])
    return (" With the thesis's own gains"
            + (", which are stable on this LuGre plant (linearization at rest and shifted targets)" if lin_ok and shifts_ok else "")
            + f" (section \"{HEADING}\"), the run {'converges' if r['converged'] else 'does not converge'} (error "
            f"{_g(r['err_mm'], 2)} mm at {r['t_end']:g} s); F_int,x = {_g(r['F_int'][0], 3)} N against "
            f"{_g(sh['F_int'][0], 3)} N shipped" + (f" (within {SAME_REL:.0%}): the retune is not the cause of the "
                                                    "internal force." if same else "."))


def _r9(ctx: _Context) -> tuple[Section, Section]:
    out = []
    ref = ctx.res("R9")
    for sid in ("R9", "R9b"):
        res = ctx.res(sid)
        m = res.metrics
        stop = m.get("stopped") or {}
        th = res["theta_hat"]
        truth = true_theta(res.config)
        ratio = th[-1, : truth.size] / truth
        neg = int(np.argmin(ratio))
        n_rob = res.config.n_robots

        def both(k: int, ratio: np.ndarray = ratio, n_rob: int = n_rob) -> bool:
            """Whether parameter k is a link parameter with the same ratio for both (mirrored) robots."""
            return n_rob == 2 and k < 16 and abs(ratio[k % 8] - ratio[k % 8 + 8]) < 1e-6 * abs(ratio[k % 8])
        names = [f"θ{k}" for k in range(truth.size)]
        labels = ("I1+m1a1²", "I2+m2a2²", "I3+m3a3²", "m2", "m3", "m1a1", "m2a2", "m3a3")
        n = res.config.n_robots
        for i in range(n):
            for j, lab in enumerate(labels):
                names[8 * i + j] = f"robot {i + 1} {lab}"
        if both(neg):
            names[neg] = f"{labels[neg % 8]} (both robots)"
        big = int(np.argmax(ratio))
        if both(big):
            names[big] = f"{labels[big % 8]} (both robots)"
        names[8 * n], names[8 * n + 1] = "object mass m_o", "object inertia I_o"
        f_max = m["max_abs_internal_force_N"]
        f_end = res["F_int"][-1]
        sat = _sat_fraction(res)
        hyd = res.config["hydraulics"]
        k_int = float(res.scenario.controller["k_int"])
        e_end = float(_pos_err_mm(res)[-1])
        sec = Section(sid, "4 with LuGre friction, ptp as R5" + (f", K_int {k_int:g}" if k_int else ", no force feedback"),
                      "internal force runs away (saturation)" if sid == "R9" else
                      "smaller F_int, large steady position error",
                      f"stops at {stop.get('t', float('nan')):.2f} s (M̂ indefinite); F_int {_vec(f_end, 3)}; "
                      f"saturated {sat:.0%}")
        sec.items += [
            Item("run", "runs away" if sid == "R9" else "steady state with a large error",
                 f"stopped at t = {_g(stop.get('t'), 3)} s: {stop.get('reason', 'did not stop')}",
                 MATCHES if sid == "R9" else DIFFERS),
            Item("internal force at the stop", "built up until the limits" if sid == "R9" else "smaller than R9",
                 f"{_wrench(f_end)} (max |·| {_g(f_max[0], 3)} N, {_g(f_max[2], 3)} N m)",
                 MATCHES if sid == "R9" or abs(f_end[0]) < abs(ref["F_int"][-1][0]) else DIFFERS),
            Item("valve saturation / pressures", "limits reached", f"saturated {m['saturation_time']:.2f} s of "
                 f"{m['duration']:.2f} s ({sat:.0%}); pressures {m['p_min'] / 1e6:.2f}–{m['p_max'] / 1e6:.2f} MPa "
                 f"(P_s {hyd['supply_pressure'] / 1e6:.2f}, floor {hyd['p_cav'] / 1e6:.2f}, relief "
                 f"{hyd['p_relief'] / 1e6:.2f} MPa)", MATCHES),
            Item("position error at the stop", "—" if sid == "R9" else "large (steady state)", f"{_g(e_end, 3)} mm",
                 MATCHES if sid == "R9" else DIFFERS),
        ]
        sec.checks.append(Check("valves saturated before the stop (> 25 % of the run)", sat > 0.25, f"{sat:.0%}"))
        sec.body += [f"Parameter estimates at the stop (θ̂/θ): object mass {ratio[8 * n]:.2f}, object inertia "
                     f"{ratio[8 * n + 1]:.2f}; most negative: {names[neg]} {ratio[neg]:.1f}; largest: "
                     f"{names[big]} {np.max(ratio):.1f}. Friction at the stop: "
                     f"{', '.join(_g(v, 3) for v in res['F_fr'][-1])} N per cylinder (F_sl = "
                     f"{res.config['friction']['f_sl']:g} N).", ""]
        if sid == "R9b":
            k_same = int(np.argmin(np.abs(res.t - ref.t[-1])))
            f_same, f_ref = res["F_int"][k_same], ref["F_int"][-1]
            sec.items.append(Item(f"internal force at R9's stop time (t = {ref.t[-1]:.2f} s)", "smaller than R9",
                                  f"{_vec(f_same)} against R9's {_vec(f_ref)} "
                                  f"({abs(f_ref[0] / f_same[0]):.1f}× in f_x, {abs(f_ref[2] / f_same[2]):.1f}× in τ)",
                                  MATCHES if abs(f_same[0]) < abs(f_ref[0]) and abs(f_same[2]) < abs(f_ref[2]) else DIFFERS))
            sec.checks.append(Check("K_int 3: smaller internal force than R9 at the same time (f_x and τ)",
                                    abs(f_same[0]) < abs(f_ref[0]) and abs(f_same[2]) < abs(f_ref[2]),
                                    f"{_vec(f_same)} vs {_vec(f_ref)}"))
            sec.items += _r9b_projection_items(ctx)
        figs = ("position", "internal_force", "valve_inputs", "estimates", "pressures") if sid == "R9" else \
            ("position", "internal_force", "estimates", "valve_inputs")
        _standard(ctx, sec, res, figs,
                  {"position": "position and error (thesis Figs 5.11, 5.14)",
                   "internal_force": "internal force (Figs 5.12, 5.13)", "valve_inputs": "valve inputs of robot 1",
                   "estimates": "parameter estimates: θ̂ drifts (object mass, link inertias)",
                   "pressures": "chamber pressures at the supply, relief and cavitation limits"})
        mo = th[:, 8 * n] / truth[8 * n]
        t_double = float(res.t[int(np.argmax(mo >= 1.0))]) if np.any(mo >= 1.0) else float("nan")
        sec.notes.append(
            f"The run ends early: at t = {_g(stop.get('t'), 3)} s the estimated inertia matrix M̂(θ̂) is no longer "
            f"positive definite, so the controller (4.8) is undefined and the core stops. The cause is parameter "
            "drift: the Ch. 4 adaptation laws as printed have no projection, and the unmodelled friction (≈ F_sl per "
            "cylinder once sliding) is a persistent disturbance the gradient laws try to explain with θ̂. The "
            f"object-mass estimate starts at 0.5 m_o, passes the true mass at t ≈ {_g(t_double, 2)} s and reaches "
            f"{ratio[8 * n]:.1f} m_o (friction against the upward motion looks like extra payload, as in R7); "
            f"{names[neg]} goes negative ({ratio[neg]:.1f}×), which makes M̂ indefinite. "
            + ("Before the stop the internal force runs away and the valves saturate with chamber pressures at the "
               "supply/relief and cavitation limits — the thesis's 'the robots lost their capability to do the job'. "
               f"The acceleration observer diverges with the estimates (max |X − X̂| "
               f"{_g(m.get('max_observer_error_mm'), 3)} mm)."
               if sid == "R9" else
               f"Internal-force feedback K_int = 3 reduces the internal force (at R9's stop time F_int,x "
               f"{_g(res['F_int'][int(np.argmin(np.abs(res.t - ref.t[-1])))][0], 3)} N against R9's "
               f"{_g(ref['F_int'][-1][0], 3)} N) and delays the stop to {_g(stop.get('t'), 3)} s, but the same "
               "drift ends the run before a steady state, so the thesis's 'large steady-state error' cannot be "
               "observed without a bound on the estimates."))
        sec.notes.append(_r9_projection_note(ctx, sid))
        out.append(sec)
    return out[0], out[1]


def _r9b_projection_items(ctx: _Context) -> list[Item]:
    """R9b rows from the runs with the projection (7.10) (none if those runs were not made)."""
    proj = (ctx.extra.get("internal") or {}).get("projection")
    if not proj:
        return []
    from ._settle_internal import R9B_LONG_S, outcome, r9b_verdict

    v = r9b_verdict(proj)
    return [
        Item("with the projection (7.10) (extra run): run and position error", "steady state with a large error",
             f"{outcome(proj['R9b_proj'])}; error peaks at {_g(v['peak'], 3)} mm (t = {_g(v['t_peak'], 3)} s), "
             f"{_g(v['final'], 2)} mm at 6 s, {_g(v['final_long'], 2)} mm at {_g(R9B_LONG_S, 3)} s",
             MATCHES if v["r9b_finished"] and v["steady_large"] else DIFFERS),
        Item("with the projection: max |F_int,x| up to R9's stop (R9 with the projection too)", "smaller than R9",
             f"{_g(v['f9b'], 3)} N against {_g(v['f9'], 3)} N (R9 stops at {_g(v['t9'], 3)} s)",
             MATCHES if v["smaller"] else DIFFERS),
    ]


def _r9_projection_note(ctx: _Context, sid: str) -> str:
    """The R9/R9b note sentence on the projection (7.10), linking the section that runs it."""
    from ._settle_internal import HEADING_ESTIMATES, outcome

    link = f"[{HEADING_ESTIMATES}](#{anchor(HEADING_ESTIMATES)})"
    proj = (ctx.extra.get("internal") or {}).get("projection")
    if not proj:
        return f"The runs with the projection (7.10) are in {link}."
    r = proj[f"{sid}_proj"]
    text = (f"With the discontinuous projection (7.10) on the Ch. 4 laws (`controller.projection = true`, bounds "
            f"[0.1, 10] × nominal; {link}) {sid} {outcome(r)}")
    if "max_error_mm" not in r:
        return text + "."
    if r.get("stopped"):
        return text + f", the error reaching {_g(r['max_error_mm'], 3)} mm by then."
    text += f", with a max error of {_g(r['max_error_mm'], 3)} mm and {_g(r['final_error_mm'], 2)} mm at the end."
    if sid == "R9b":
        from ._settle_internal import r9b_verdict

        v = r9b_verdict(proj)
        text += (" Against R9 with the projection, the internal force is "
                 + ("smaller, as the thesis says" if v["smaller"] else "not smaller")
                 + "; the thesis's 'large steady-state position error' "
                 + ("is reproduced." if v["steady_large"] else
                    f"is not: the error is a transient (peak {_g(v['peak'], 3)} mm) that converges "
                    f"({_g(v['final_long'], 2)} mm at the end of a longer run)."))
    return text


# =========================================================================== report


def _intro(ctx: _Context, sections: list[Section]) -> list[str]:
    failed = [(s.sid, c) for s in sections for c in s.checks if not c.passed]
    lines = [
        "# Reproduction of the thesis simulations and rig experiments (SPEC §6, R1–R19)",
        "",
        "*Generated by `python -m cohydra.reproduce --out docs` (also `cohydra reproduce --out docs`); "
        "do not edit by hand. Every number below is computed by that script from the runs; only the "
        "'thesis reports' column is quoted from the thesis (Ch. 3–8) and SPEC §6.*",
        "",
        "## How to reproduce",
        "",
        "```",
        "pip install .",
        "python -m cohydra.reproduce --out docs",
        "```",
        "",
        "Each scenario is the shipped TOML file (`python/cohydra/scenarios/<id>.toml`), run by `cohydra.run(id)` "
        "in **continuous mode** (controller states integrated with the plant, as the thesis's simulations were "
        "continuous-time; SPEC §4) with the adaptive **dopri5** integrator at **rtol 1e-6**, atol 1e-8, recorded "
        "every 10 ms. The rig scenarios R16–R19 (thesis Ch. 8, SPEC §5) are **sampled** at 1 kHz on two simulated "
        "workstations with the rig's sensors and network (RK4 plant steps of 0.1 ms), recorded every 1 ms. "
        "Conventions (SPEC §1, §4): SI units; y up; F_int = V⁺(I − W†W)F_c with positive horizontal "
        "F_int pulling the object apart; the 'lifting force' of robot i is f_y of its contact wrench; valve inputs "
        "saturate at ±10 V; the lift target is the rest pose X0 + (0, 0.2 m, 0); gains the thesis does not print "
        "take the Ch. 6 values; the Ch. 3 gains are retuned where they are unstable on this geometry (SPEC §4). "
        "All three internal-force components are reported — the thesis plots only the horizontal one, and the "
        "internal moment is often far larger.",
        "",
        rule_text(),
        "",
        f"Checks computed: {sum(len(s.checks) for s in sections)}, failed: {len(failed)}"
        + ("." if not failed else ": " + "; ".join(f"{sid}: {c.name} ({c.detail})" for sid, c in failed) + "."),
        "",
        "## Summary",
        "",
        "| id | controller / case | thesis reports | cohydra | agreement |",
        "|---|---|---|---|---|",
    ]
    for s in sections:
        lines.append(f"| [{s.sid}](#{s.sid.lower()}) | {_cell(s.case)} | {_cell(s.thesis)} | {_cell(s.summary)} | "
                     f"{_row_verdict(s)} |")
    counts = tally(sections)
    unexplained = [s.sid for s in sections if row_class(s) == UNEXPLAINED]
    lines += ["", f"Rows: {len(sections)} — **{counts[MATCHES]} match**, **{counts[SAME]} same size**, "
              f"**{counts[EXPLAINED]} differ with a computed explanation**, **{counts[UNEXPLAINED]} unexplained**"
              + (f" ({', '.join(unexplained)})" if unexplained else "")
              + (f", {counts[NOT_COMPARED]} without a thesis number" if counts[NOT_COMPARED] else "") + ".", ""]
    return lines


def _row_verdict(sec: Section) -> str:
    """The summary cell: the class, and for a *differs* row the links to the experiments that explain it."""
    cls = row_class(sec)
    if cls == EXPLAINED:
        return "differs — explained by " + ", ".join(f"[{h}](#{anchor(h)})" for h in sec.explained_by)
    if cls == UNEXPLAINED:
        return "**unexplained**"
    return cls


def _section_md(sec: Section, sc: Scenario) -> list[str]:
    lines = [f"## {sec.sid}", "", f"**{sc.title}** — thesis Figs {sc.to_dict().get('thesis_figures', '')}; "
             f"`python/cohydra/scenarios/{sec.sid}.toml`", "",
             f"Thesis: {sc.to_dict().get('thesis_reports', sec.thesis)}", "",
             "| quantity | thesis | cohydra | agreement |", "|---|---|---|---|"]
    lines += [f"| {_cell(i.quantity)} | {_cell(i.thesis)} | {_cell(i.cohydra)} | {i.agreement} |" for i in sec.items]
    lines.append("")
    if sec.checks:
        lines += ["Checks:", ""]
        lines += [f"- {'✅' if c.passed else '❌ **FAILED**'} {c.name}: {c.detail}" for c in sec.checks]
        lines.append("")
    if sec.agreement == DIFFERS:
        lines += ["Why it differs: " + (", ".join(f"[{h}](#{anchor(h)})" for h in sec.explained_by)
                                        if sec.explained_by else "**unexplained** (no experiment in this report "
                                        "isolates the cause)") + ".", ""]
    lines += sec.body
    for link, caption in sec.figures:
        lines += [f"![{sec.sid}: {caption}]({link})", "", f"*{caption}*", ""]
    if sec.notes:
        lines += ["**Notes.**", ""]
        lines += [f"- {n}" for n in sec.notes]
        lines.append("")
    notes = (sc.to_dict().get("notes") or "").strip()
    if notes:
        lines += ["Scenario notes (from the scenario file):", ""]
        lines += ["> " + " ".join(notes.split()), ""]
    return lines


def _penalty_md(ctx: _Context) -> list[str]:
    lines = ["## Sampled-data penalty", "",
             "SPEC §4: the thesis's simulations were continuous-time; a real controller runs at a fixed period "
             "with zero-order hold on U. R5 and R6 in sampled mode (forward-Euler controller states, the default "
             "`xc_method`; RK4 plant steps of period/10), every run recorded on a 1 ms grid, "
             "max position error ‖(e_x, e_y)‖ per segment (mm):", ""]
    for sid in ("R5", "R6"):
        rows = ctx.extra["penalty"][sid]
        labels = [s for s, _ in rows[0]["segments"]]
        lines += [f"**{sid}**", "", "| loop | " + " | ".join(labels) + " | peak \\|u\\| (V) | wall (s) |",
                  "|---|" + "---|" * (len(labels) + 2)]
        base = dict(rows[0]["segments"])
        for r in rows:
            cells = []
            for lab, v in r["segments"]:
                rel = "" if r is rows[0] else f" ({v / base[lab]:.2f}×)"
                cells.append(f"{_g(v, 3)}{rel}")
            stop = " (stopped)" if r["stopped"] else ""
            lines.append(f"| {r['label']}{stop} | " + " | ".join(cells) + f" | {r['peak_abs_u']:.2f} | {_g(r['wall_time'], 2)} |")
        lines.append("")
    worst = max(v / dict(ctx.extra["penalty"][sid][0]["segments"])[lab]
                for sid in ("R5", "R6") for r in ctx.extra["penalty"][sid][1:] for lab, v in r["segments"])
    best = min(v / dict(ctx.extra["penalty"][sid][0]["segments"])[lab]
               for sid in ("R5", "R6") for r in ctx.extra["penalty"][sid][1:] for lab, v in r["segments"])
    lines += [f"For the Ch. 4 controller the penalty is small: no segment's error grows by more than {worst:.2f}× even "
              f"at 1 kHz, and some shrink (down to {best:.2f}×: the sampled loop changes the late part of the "
              "transients; we have not analysed which controller state causes that). SPEC §4 expects the dynamic "
              "surface controller of Ch. 7 to be much more sensitive; the R15 study below (both forward-Euler "
              "and RK4 controller states) measures it.", ""]
    return lines


def _timing_md(ctx: _Context) -> list[str]:
    lines = ["## Run times", "",
             "Wall time of each shipped run and its real-time factor (simulated / wall time), from the run's "
             "metrics (these vary between machines; everything else in this report is deterministic):", "",
             "| id | simulated (s) | wall (s) | real-time factor | integrator steps |", "|---|---|---|---|---|"]
    for sid in SCENARIOS:
        m = ctx.res(sid).metrics
        steps = m.get("steps_accepted")
        lines.append(f"| {sid} | {m['duration']:.2f} | {m['wall_time']:.2f} | {m['real_time_factor']:.1f} | "
                     f"{steps if steps is not None else 'n/a'} |")
    total = ctx.extra["total_wall"]
    lines += ["", f"Generating the whole report (all runs, the extra runs of the notes, the sampled-data runs and "
              f"the figures) took {total:.0f} s.", ""]
    return lines


def _prepare(ctx: _Context) -> None:
    """Runs and analyses the sections need beyond the shipped runs."""
    ctx.extra["lin"] = {}
    thesis_r4 = {"controller.k_p": 12.0, "controller.gamma": 0.01, "controller.k_f": 40.0}
    for sid in ("R1t", "R1", "R4"):
        sc = ctx.res(sid).scenario
        if sid == "R4":  # the thesis's printed gains (the shipped R4 is retuned)
            sc = sc.with_changes(thesis_r4)
        ctx.extra["lin"][sid] = linearize_point(sc, lifted_equilibrium(sc))
    r3 = ctx.res("R3")
    sc3 = r3.scenario
    y3 = np.concatenate([r3["state"][-1], r3["xc"][-1]])
    ctx.extra["lin"]["R3"] = linearize_point(sc3, y3, t=float(r3.t[-1]))
    ctx.extra["R4_long"] = run("R4", progress=False, duration=2 * float(ctx.res("R4").metrics["duration"]))
    ctx.extra["R4_stiffness"] = gravity_stiffness(ctx.res("R4").scenario.with_changes(thesis_r4))
    target = list(ctx.res("R4").scenario.targets()[0][1])
    shifted = [target[0] + 1e-4, target[1], target[2]]
    ctx.extra["R4_asym"] = run("R4", progress=False, reference__pose=shifted, k_p=12.0, gamma=0.01, k_f=40.0)
    ctx.extra["R4_retuned_asym"] = run("R4", progress=False, reference__pose=shifted)
    ctx.extra["R4_end_lin"] = linearize("R4")
    for sid in ("R8", "R8b"):
        ctx.extra[f"{sid}_long"] = run(sid, progress=False, duration=3 * float(ctx.res(sid).metrics["duration"]))
    ctx.extra["penalty"] = {sid: sampled_penalty(sid) for sid in ("R5", "R6")}
    ctx.extra["R5_kf"] = {kf: _seg(run("R5", progress=False, k_f=kf), "motion")["max_position_error_mm"]
                          for kf in (40.0, 100.0)}
    from . import _reproduce_ch67

    _reproduce_ch67.prepare(ctx)
    from . import _reproduce_ch8

    _reproduce_ch8.prepare(ctx)
    for mod in _settle_modules():
        t0 = time.perf_counter()
        mod.prepare(ctx)
        ctx.log(f"  {mod.__name__.rsplit('.', 1)[-1]}: {time.perf_counter() - t0:.1f} s")


#: The report's experiments that settle the disagreements with the thesis (issue-by-issue studies), in order.
SETTLE_MODULES: tuple[str, ...] = ("_settle_stability", "_settle_tracking", "_settle_internal",
                                   "_settle_adaptation", "_settle_rig", "_settle_conventions")


def _settle_modules() -> list[Any]:
    """The settle modules (each has ``prepare(ctx)``, ``md(ctx)`` and ``explains()``)."""
    import importlib

    return [importlib.import_module(f".{name}", __package__) for name in SETTLE_MODULES]


def _headings(lines: Sequence[str]) -> set[str]:
    return {anchor(line) for line in lines if line.startswith("## ") or line.startswith("### ")}


def _attach_explanations(sections: Sequence[Section]) -> None:
    """Record, for each scenario row, the settle sections that explain why it differs."""
    by_sid = {s.sid: s for s in sections}
    for mod in _settle_modules():
        for sid, heading in mod.explains().items():
            if sid not in by_sid:
                raise KeyError(f"{mod.__name__}.explains() names an unknown scenario {sid!r}")
            if heading not in by_sid[sid].explained_by:
                by_sid[sid].explained_by.append(heading)


def reproduce(out: str | Path = "docs", figures: bool = True, log: Callable[[str], None] | None = None) -> Path:
    """Run every thesis scenario and write ``<out>/reproduction.md`` and ``<out>/figures/<id>/*.png``.

    Returns the path of the report. ``log`` receives one progress line per step (default: print).
    """
    t_start = time.perf_counter()
    log = log or (lambda s: print(s, flush=True))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if figures:
        for sid in SCENARIOS:
            shutil.rmtree(out / "figures" / sid, ignore_errors=True)
    ctx = _Context(out, figures, log)
    for k, sid in enumerate(SCENARIOS, start=1):
        res = ctx.res(sid)
        m = res.metrics
        stop = f", stopped at {m['stopped']['t']:.2f} s" if m.get("stopped") else ""
        log(f"[{k:2d}/{len(SCENARIOS)}] {sid:<4} {m['duration']:6.2f} s simulated in {m['wall_time']:.2f} s "
            f"({m['real_time_factor']:.0f}x real time){stop}")
    log("extra runs: linearizations, R4/R8 long and asymmetric runs, sampled-data runs, Ch. 4 on the R10 plant, "
        "the R15 sampled-data study, the rig sweeps …")
    t0 = time.perf_counter()
    _prepare(ctx)
    log(f"  done in {time.perf_counter() - t0:.1f} s")
    from . import _reproduce_ch8, _reproduce_ch67

    builders: list[Callable[[_Context], Any]] = [_r1, _r1t, _r2, _r3, _r4, _r5, _r6, _r7, _r8, _r9,
                                                 _reproduce_ch67.sections, _reproduce_ch8.sections]
    sections: list[Section] = []
    for build in builders:
        t0 = time.perf_counter()
        got = build(ctx)
        got = list(got) if isinstance(got, (tuple, list)) else [got]
        sections += got
        log(f"analysed {', '.join(s.sid for s in got)}: {', '.join(s.agreement for s in got)} "
            f"({time.perf_counter() - t0:.1f} s)")
    _attach_explanations(sections)
    body: list[str] = []
    for sec in sections:
        body += _section_md(sec, ctx.res(sec.sid).scenario)
    body += _penalty_md(ctx)
    body += _reproduce_ch67.comparison_md(ctx)
    body += _reproduce_ch67.sampled_md(ctx)
    body += _reproduce_ch8.comparison_md(ctx)
    body += _reproduce_ch8.sweeps_md(ctx)
    body += _reproduce_ch8.planar_valve_md(ctx)
    for mod in _settle_modules():
        body += mod.md(ctx)
    missing = [(s.sid, h) for s in sections for h in s.explained_by if anchor(h) not in _headings(body)]
    if missing:
        raise RuntimeError(f"explanations name headings that the report does not have: {missing}")
    ctx.extra["total_wall"] = time.perf_counter() - t_start
    lines = _intro(ctx, sections) + body
    lines += _timing_md(ctx)
    path = out / "reproduction.md"
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    failed = sum(1 for s in sections for c in s.checks if not c.passed)
    size = sum(p.stat().st_size for p in (out / "figures").rglob("*.png")) if figures else 0
    log(f"wrote {path} ({len(sections)} scenarios, {failed} failed checks); figures {size / 1024:.0f} KB; "
        f"total {ctx.extra['total_wall']:.1f} s")
    return path


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """Arguments of ``cohydra reproduce`` / ``python -m cohydra.reproduce``."""
    parser = parser or argparse.ArgumentParser(prog="python -m cohydra.reproduce", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", metavar="DIR",
                        help="output directory: DIR/reproduction.md and DIR/figures/<id>/ (default docs)")
    parser.add_argument("--no-figures", action="store_true", help="write the report without (re)drawing figures")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m cohydra.reproduce``."""
    args = build_parser().parse_args(argv)
    reproduce(args.out, figures=not args.no_figures, log=(lambda s: None) if args.quiet else None)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
