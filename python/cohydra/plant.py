"""The plant: n hydraulic 3R arms rigidly grasping one planar object.

:class:`Plant` wraps the Rust model (``cohydra._core.Plant``). All quantities
are SI: positions in m, angles in rad (the configuration's ``_deg`` keys are
converted when the plant is built), forces in N, moments in N m, pressures in
Pa (gauge), valve inputs in V.

State layout (flat float64 vector, ``n_states = 6 + 3 n_cylinders``)::

    X      (3)            object pose x_o (m), y_o (m), psi_o (rad)
    Xdot   (3)            object velocity (m/s, m/s, rad/s)
    p_in   (n_cylinders)  blind-side chamber pressures P_I (Pa)
    p_out  (n_cylinders)  rod-side chamber pressures P_O (Pa)
    z      (n_cylinders)  LuGre bristle states (m); unused without LuGre

Cylinders are numbered robot-major: cylinder ``3 i + j`` drives joint ``j`` of
robot ``i``. :attr:`Plant.state_names` names every entry: ``x_o``, ``y_o``,
``psi_o``, ``xdot_o``, ``ydot_o``, ``psidot_o``, then ``p_in[k]``, ``p_out[k]``
and ``z[k]`` for every cylinder k.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _native
from .config import Config, ConfigSource, load_config
from .errors import StateError

__all__ = ["Plant"]

_NAME = re.compile(r"^([A-Za-z_]\w*)\[(\d+)\]$")
_REQUIRED = ("X", "Xdot", "p_in", "p_out", "z")


def _attr(obj: Any, name: str) -> Any:
    """Read an attribute of the native object that may be a property or a method."""
    value = getattr(obj, name)
    return value() if callable(value) else value


def _check_vector(name: str, value: ArrayLike, n: int, labels: Sequence[str], *, rows: int | None = None,
                  finite: bool = True) -> np.ndarray:
    """Return ``value`` as a contiguous float64 vector of length ``n``.

    With ``rows`` set, an array of shape ``(rows, n // rows)`` is accepted and
    flattened row-major. Raises :class:`StateError` naming ``name`` and, for a
    non-finite entry, its index and label.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise StateError(f"{name} must be a numeric array: {exc}") from None
    if rows is not None and rows > 0 and arr.shape == (rows, n // rows):
        arr = arr.reshape(n)
    if arr.shape != (n,):
        expected = f"({n},)" + (f" or ({rows}, {n // rows})" if rows else "")
        raise StateError(f"{name} has shape {arr.shape}, expected {expected}")
    if finite:
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            k = int(bad[0])
            what = "NaN" if np.isnan(arr[k]) else f"infinite ({arr[k]})"
            raise StateError(f"{name} entry {k} ({labels[k]}) is {what}")
    return np.ascontiguousarray(arr)


def _layout(names: list[str], n_cyl: int) -> dict[str, np.ndarray]:
    """Map each state group (``X``, ``p_in``, ...) to the indices of its entries.

    The names are parsed as ``group[k]``; names that do not parse fall back to
    the documented block layout X, Xdot, p_in, p_out, z (, spool).
    """
    groups: dict[str, list[tuple[int, int]]] = {}
    parsed = True
    for idx, name in enumerate(names):
        match = _NAME.match(name)
        if not match:
            parsed = False
            break
        groups.setdefault(match.group(1), []).append((int(match.group(2)), idx))
    sizes = {"X": 3, "Xdot": 3, "p_in": n_cyl, "p_out": n_cyl, "z": n_cyl}
    if parsed and all(g in groups and len(groups[g]) == sizes[g] for g in _REQUIRED):
        return {g: np.array([i for _, i in sorted(v)], dtype=np.intp) for g, v in groups.items()}
    order = [("X", 3), ("Xdot", 3), ("p_in", n_cyl), ("p_out", n_cyl), ("z", n_cyl)]
    if len(names) == 6 + 4 * n_cyl:
        order.append(("spool", n_cyl))
    if sum(n for _, n in order) != len(names):
        raise RuntimeError(f"cannot interpret the plant's state layout: {names}")
    out, start = {}, 0
    for group, n in order:
        out[group] = np.arange(start, start + n, dtype=np.intp)
        start += n
    return out


class Plant:
    """A Rust-backed model of co-operating hydraulic manipulators.

    Parameters
    ----------
    config:
        A :class:`~cohydra.config.Config`, or anything :func:`~cohydra.load_config`
        accepts (a shipped name such as ``"magnum"``, a TOML path, a mapping).

    Notes
    -----
    The state layout is described in the module docstring and by
    :attr:`state_names`. Every method checks the shapes and finiteness of its
    array arguments and raises :class:`~cohydra.StateError` naming the argument
    and the offending entry (e.g. ``state entry 7 (p_in[1]) is NaN``).
    """

    def __init__(self, config: ConfigSource = "magnum") -> None:
        self._config: Config = load_config(config)
        self._inner = _native.ext.Plant(self._config.to_json())
        self._state_names: list[str] = [str(n) for n in _attr(self._inner, "state_names")]
        self._n_cyl = self._config.n_cylinders
        self._layout = _layout(self._state_names, self._n_cyl)
        self._u_labels = [f"u[{k}]" for k in range(self._n_cyl)]

    # ------------------------------------------------------------------ layout

    @property
    def config(self) -> Config:
        """The validated configuration of this plant."""
        return self._config

    @property
    def state_names(self) -> list[str]:
        """Name of every state entry, in order (``x_o``, ..., ``p_in[1]``, ...)."""
        return list(self._state_names)

    @property
    def n_states(self) -> int:
        """Length of the flat state vector."""
        return len(self._state_names)

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return self._config.n_robots

    @property
    def n_cylinders(self) -> int:
        """Number of cylinders (= number of valve inputs)."""
        return self._n_cyl

    @property
    def layout(self) -> dict[str, np.ndarray]:
        """Indices of each state group in the flat state (``{"X": [0, 1, 2], ...}``)."""
        return {g: idx.copy() for g, idx in self._layout.items()}

    def _labels(self, group: str) -> list[str]:
        return [self._state_names[i] for i in self._layout[group]]

    def _check_state(self, s: ArrayLike, name: str = "state", finite: bool = True) -> np.ndarray:
        return _check_vector(name, s, self.n_states, self._state_names, finite=finite)

    def _check_u(self, u: ArrayLike, name: str = "u") -> np.ndarray:
        return _check_vector(name, u, self._n_cyl, self._u_labels, rows=self.n_robots)

    @staticmethod
    def _check_pose(pose: ArrayLike, name: str = "pose") -> np.ndarray:
        return _check_vector(name, pose, 3, [f"{name}[{k}]" for k in range(3)])

    # ------------------------------------------------------------------ packing

    def pack(self, X: ArrayLike, Xdot: ArrayLike, p_in: ArrayLike, p_out: ArrayLike,
             z: ArrayLike | None = None, spool: ArrayLike | None = None) -> np.ndarray:
        """Assemble a flat state vector.

        Parameters
        ----------
        X, Xdot:
            Object pose (m, m, rad) and velocity (m/s, m/s, rad/s), shape (3,).
        p_in, p_out:
            Chamber pressures (Pa), shape (n_cylinders,) or (n_robots, 3).
        z:
            LuGre bristle states (m), same shapes; zeros when omitted.
        spool:
            Spool states, only for plants with valve dynamics; zeros when omitted.
        """
        s = np.zeros(self.n_states)
        parts = {"X": X, "Xdot": Xdot, "p_in": p_in, "p_out": p_out, "z": z, "spool": spool}
        for group, value in parts.items():
            if group not in self._layout:
                if value is not None:
                    raise StateError(f"this plant has no `{group}` states")
                continue
            if value is None:
                continue
            idx = self._layout[group]
            rows = self.n_robots if len(idx) == self._n_cyl else None
            s[idx] = _check_vector(group, value, len(idx), self._labels(group), rows=rows)
        return s

    def unpack(self, s: ArrayLike) -> dict[str, np.ndarray]:
        """Split a flat state (or state derivative) into named arrays.

        Returns a dict with keys ``X``, ``Xdot`` (shape (3,)), ``p_in``, ``p_out``,
        ``z`` (shape (n_cylinders,)) and ``spool`` when present. Non-finite
        entries are allowed here, so that a bad state can be inspected.
        """
        arr = self._check_state(s, finite=False)
        return {group: arr[idx].copy() for group, idx in self._layout.items()}

    # ------------------------------------------------------------------ model

    def derivative(self, s: ArrayLike, u: ArrayLike, t: float = 0.0) -> np.ndarray:
        """Time derivative of the state for valve inputs ``u`` (V, shape (n_cylinders,)) at time ``t`` (s)."""
        state = self._check_state(s)
        inputs = self._check_u(u)
        t = float(t)
        if not np.isfinite(t):
            raise StateError(f"t is not finite: {t}")
        return np.asarray(self._inner.derivative(t=t, x=state, u=inputs), dtype=np.float64)

    def outputs(self, s: ArrayLike, u: ArrayLike | None = None) -> dict[str, Any]:
        """Derived quantities at a state.

        Returns a dict with ``q``, ``qdot``, ``qddot`` (n_robots, 3): joint
        angles (rad), rates (rad/s) and accelerations (rad/s²); per cylinder
        ``x_piston`` (m), ``xdot_piston`` (m/s), ``Jbar`` (m/rad), ``F`` and
        ``F_fr`` (N), ``u_sat`` (V), ``p_in``, ``p_out`` (Pa), ``z`` (m);
        ``F_c`` (n_robots, 3) contact wrenches on the object (N, N, N m) and
        ``lift`` (n_robots,) their vertical components (N); ``Xddot`` (3,),
        ``F_int`` and ``F_ext`` (3,) and the ground reaction ``F_ground`` (N).
        ``u`` defaults to zeros.
        """
        state = self._check_state(s)
        inputs = np.zeros(self._n_cyl) if u is None else self._check_u(u)
        raw = self._inner.outputs(x=state, u=inputs)
        return {k: (np.asarray(v) if isinstance(v, (list, tuple, np.ndarray)) else v) for k, v in dict(raw).items()}

    def initial_state(self) -> np.ndarray:
        """The configured initial state: at rest, pressures in static equilibrium (SPEC §2)."""
        return np.asarray(self._inner.initial_state(), dtype=np.float64)

    def static_state(self, pose: ArrayLike, f_int: ArrayLike = (0.0, 0.0, 0.0),
                     on_ground: bool | None = None) -> np.ndarray:
        """A state at rest at ``pose`` (m, m, rad) holding internal force ``f_int`` (N, N, N m).

        With ``on_ground`` the object is settled on the ground (y_o replaced by
        y_g − m g / k_g) and the ground carries its weight; ``None`` follows the
        configuration (``ground.enabled`` and ``initial.settle_on_ground``).
        An infeasible load (a chamber pressure outside [P_e, P_s]) raises an error.
        """
        p = self._check_pose(pose)
        f = _check_vector("f_int", f_int, 3, [f"f_int[{k}]" for k in range(3)])
        if on_ground is None:
            on_ground = bool(self._config["ground"]["enabled"]) and bool(self._config["initial"]["settle_on_ground"])
        return np.asarray(self._inner.static_state(p.tolist(), f.tolist(), bool(on_ground)), dtype=np.float64)

    def piston_positions(self, pose: ArrayLike) -> np.ndarray:
        """Piston positions x ∈ [0, stroke] (m) of every cylinder at object pose (m, m, rad)."""
        return np.asarray(self._inner.piston_positions(self._check_pose(pose).tolist()), dtype=np.float64)

    def energy(self, s: ArrayLike, reference: ArrayLike | None = None) -> dict[str, float]:
        """Energies at a state (J).

        Returns a dict with ``kinetic`` and ``potential`` (gravity, robots and
        object) and, when a ``reference`` state is given, ``oil``: the energy
        stored by compressing the oil of every chamber relative to the
        reference, E = β (V ln(V/V0) − V + V0) − P0 (V − V0) per chamber (SPEC §7).
        ``total`` is the sum of the entries present.
        """
        state = self._check_state(s)
        if reference is None:
            raw = self._inner.energy(state)
        else:
            raw = self._inner.energy(state, self._check_state(reference, "reference"))
        out = {k: float(v) for k, v in dict(raw).items()}
        out["total"] = sum(out.values())
        return out

    def grasp_matrices(self, pose: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The grasp blocks of SPEC §1 at an object pose (x m, y m, ψ rad), from the core's grasp model:
        ``W`` (n, 3, 3) with W_i of (2.12), ``W_dagger`` (3n, 3) of (2.14) and ``V`` (3n, 3) of (2.15)."""
        x = _check_vector("pose", pose, 3, [f"pose[{k}]" for k in range(3)])
        w, w_dag, v = self._inner.grasp_matrices(x.tolist())
        return np.asarray(w), np.asarray(w_dag), np.asarray(v)

    def arm_dynamics(self, robot: int, q: ArrayLike, qdot: ArrayLike) -> dict[str, np.ndarray]:
        """Joint-space dynamics of one arm: ``H`` (3, 3), ``C`` (3, 3) and ``G`` (3,).

        ``H(q) q̈ + C(q, q̇) q̇ + G(q) = T`` with q in rad, q̇ in rad/s, torques in N m.
        """
        if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or not 0 <= robot < self.n_robots:
            raise StateError(f"robot must be an index in [0, {self.n_robots}), got {robot!r}")
        qv = _check_vector("q", q, 3, [f"q[{k}]" for k in range(3)])
        qd = _check_vector("qdot", qdot, 3, [f"qdot[{k}]" for k in range(3)])
        raw = self._inner.arm_dynamics(int(robot), qv.tolist(), qd.tolist())
        if isinstance(raw, dict):
            return {k: np.asarray(v, dtype=np.float64) for k, v in raw.items()}
        H, C, G = raw
        return {"H": np.asarray(H, dtype=np.float64), "C": np.asarray(C, dtype=np.float64),
                "G": np.asarray(G, dtype=np.float64)}

    def __repr__(self) -> str:
        """Short description."""
        return (f"Plant(config={self._config.name!r}, robots={self.n_robots}, "
                f"cylinders={self.n_cylinders}, states={self.n_states})")
