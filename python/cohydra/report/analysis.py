"""Analysis helpers the report's chapter and settle modules share (public, so that the tests check the same
quantities, ``tests/test_reproduction.py``).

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
  target: the position gain against the geometric stiffness of a constant Ĝ_E;
* :func:`sampled_penalty` — the sampled-data penalty of a scenario's segments;
* run summaries: :func:`find_segment`, :func:`settle_time`, :func:`sat_fraction`, :func:`pos_err_mm`, and
  :func:`period_metrics` (one period of the rig's travel, :data:`PERIOD`).
"""

from __future__ import annotations

import json
import multiprocessing
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._metrics import true_phi, weight
from .. import _native
from ..config import Config
from ..linearize import Linearization
from ..plant import Plant
from ..result import SimResult
from ..scenario import Scenario, run

__all__ = ["PERIOD", "arm_dynamics_internal", "arm_gravity", "find_segment", "friction_identity", "grasp_matrices",
           "gravity_error", "gravity_stiffness", "internal_part", "joint_to_object", "lifted_equilibrium",
           "linearize_point", "object_jacobians", "period_metrics", "pos_err_mm", "sampled_penalty", "sat_fraction",
           "settle_time", "static_arm_internal"]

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
    wrench: np.ndarray = np.sum(np.einsum("ijk,ij->ik", A, v), axis=0)
    return wrench


def grasp_matrices(config: Config, pose: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The planar grasp blocks of SPEC §1 at an object pose: W_i (n, 3, 3), W† (3n, 3), V (3n, 3) (the core's)."""
    return Plant(config).grasp_matrices(pose)


def internal_part(config: Config, pose: Sequence[float] | np.ndarray, A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """V⁺(I − W†W) J⁻ᵀ v: the internal wrench (N, N, N m) that joint torques v (n, 3) put on the object at rest.

    J_i⁻ᵀ v_i = W_i⁻¹ A_iᵀ v_i (W_i is invertible); the projection is SPEC §1's F_int = V⁺(I − W†W) F_c.
    """
    w_blocks, w_dag, vmat = grasp_matrices(config, pose)
    v = np.asarray(v, dtype=np.float64).reshape(A.shape[0], 3)
    f_c = np.concatenate([np.linalg.solve(w_blocks[i], A[i].T @ v[i]) for i in range(A.shape[0])])
    w = np.hstack(list(w_blocks))
    f_int: np.ndarray = np.linalg.pinv(vmat) @ ((np.eye(f_c.size) - w_dag @ w) @ f_c)
    return f_int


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


def static_arm_internal(config: Config, pose: Sequence[float] | np.ndarray) -> np.ndarray:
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
    rel = float(np.linalg.norm(excess - fw) / max(float(np.linalg.norm(fw)), 1e-12))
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
        raw = _native.ext.linearize(plant._inner, json.dumps(sc.controller_spec()), np.asarray(y), t)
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
    raw: dict[str, Any] | None
    if timeout is None:
        plant = Plant(scenario.plant_config)
        raw = dict(_native.ext.linearize(plant._inner, json.dumps(scenario.controller_spec()), np.asarray(y), float(t)))
    else:
        ctx = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else multiprocessing.get_context("spawn")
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
        out: np.ndarray = joint_to_object(A, g_e) - joint_to_object(A, arm_gravity(plant, q)) - g_o
        return out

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



def find_segment(res: SimResult, label: str) -> dict[str, Any]:
    """The metrics of the segment labelled ``label`` of a run (KeyError if it has none)."""
    segments: list[dict[str, Any]] = res.metrics["segments"]
    for s in segments:
        if s["label"] == label:
            return s
    raise KeyError(label)


def settle_time(res: SimResult, tol_mm: float) -> float:
    """First time after which the position error stays below ``tol_mm`` (nan if never)."""
    above = np.flatnonzero(pos_err_mm(res) >= tol_mm)
    if above.size == 0:
        return float(res.t[0])
    k = int(above[-1]) + 1
    return float(res.t[k]) if k < len(res) else float("nan")



def sat_fraction(res: SimResult) -> float:
    """The fraction of the run's duration during which some valve input was saturated."""
    m = res.metrics
    return m["saturation_time"] / m["duration"] if m["duration"] > 0 else 0.0


def pos_err_mm(res: SimResult) -> np.ndarray:
    """The position error ‖(e_x, e_y)‖ of every recorded sample (mm)."""
    e = res["e"]
    err: np.ndarray = np.hypot(e[:, 0], e[:, 1]) * 1e3
    return err



#: Period of the rig's reference (s).
PERIOD = 5.0


def period_metrics(res: SimResult, k: int) -> dict[str, float]:
    """Metrics over period ``k`` (0-based) of the travel: max and RMS |e| (mm), internal force min /
    max / mean / max |·| (N), peak |u| (V), saturated time (s)."""
    t = np.asarray(res.t)
    m = (t >= k * PERIOD) & ((t < (k + 1) * PERIOD) if k == 0 else (t <= (k + 1) * PERIOD + 1e-9))
    e = np.abs(np.asarray(res["e"])[m, 0]) * 1e3
    f = np.asarray(res["F_int"])[m, 0]
    u = np.abs(np.asarray(res["u"])[m])
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    u_max = float(res.config["hydraulics"]["u_max"])
    return {"max_e": float(e.max()), "rms_e": float(np.sqrt(np.mean(e**2))), "f_min": float(f.min()),
            "f_max": float(f.max()), "f_mean": float(f.mean()), "f_abs": float(np.abs(f).max()),
            "peak_u": float(u.max()), "sat": float(np.sum(np.any(u >= u_max - 1e-9, axis=1)) * dt)}
