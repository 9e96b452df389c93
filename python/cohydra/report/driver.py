# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Reproduction report: run every thesis scenario (SPEC §6) and compare with the thesis.

``python -m cohydra.reproduce --out docs`` (or ``cohydra reproduce --out docs``)
runs R1, R1t, R2, R3, R4, R5, R6, R7, R8, R8b, R9, R9b and R10–R15 in continuous mode
(dopri5, rtol 1e-6, as the scenario files say), computes the checks and numbers
the thesis reports, writes selected figures to ``<out>/figures/<id>/`` and the
report ``<out>/reproduction.md``. Every number in the report is computed here
from the runs; nothing is typed in by hand except what the thesis reports.
The numbers are deterministic; only the wall times vary between machines.
The scenario sections live beside it: Ch. 3 (R1–R4) in :mod:`cohydra._reproduce_ch3`,
Ch. 4–5 (R5–R9b) in :mod:`cohydra._reproduce_ch45`, Ch. 6–7 (R10–R15, the
friction-compensation comparison and the R15 sampled-data study) in
:mod:`cohydra._reproduce_ch67`, the rig (R16–R19) in :mod:`cohydra._reproduce_ch8`;
the studies that settle each disagreement with the thesis in the ``_settle_*``
modules (:data:`SETTLE_MODULES`), and the agreement rule in :mod:`cohydra._verdicts`.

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
from ._metrics import true_phi, weight
from ._native import core
from .config import Config
from .linearize import linearize, Linearization
from .plant import Plant
from .result import SimResult
from .scenario import Scenario, run
# the verdict names are re-exported for the section modules (rp.Item, rp.bound, …)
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
    from . import _reproduce_ch3, _reproduce_ch8, _reproduce_ch45, _reproduce_ch67

    c3, c45 = _reproduce_ch3, _reproduce_ch45
    builders: list[Callable[[_Context], Any]] = [c3._r1, c3._r1t, c3._r2, c3._r3, c3._r4, c45._r5, c45._r6, c45._r7,
                                                 c45._r8, c45._r9, _reproduce_ch67.sections, _reproduce_ch8.sections]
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
    present = _headings(body)
    missing = [(s.sid, h) for s in sections for h in s.explained_by if anchor(h) not in present]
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
