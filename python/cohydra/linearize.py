"""Linear models of a scenario's closed loop and of the plant, with inputs and outputs.

``cohydra.linearize(scenario, t=None)`` runs the scenario (continuous mode) to
its end, or to time ``t``, and linearizes plant + controller states there with
exact forward-mode derivatives (dual numbers in the Rust core; the
controllers' own Ḟ^d uses a second, independent dual direction). Users tune
gains with it: an eigenvalue with a positive real part is a growing mode.
``cohydra.linearize_plant(config, pose)`` linearizes the plant alone, held at
rest at a pose by closed valves (pressures in static equilibrium).

Both give ``A, B, C, D`` of δẏ = A δy + B δw, δz = C δy + D δw for named
input groups (``"valves"``: valve voltages, added to the controller's output in
a closed loop; ``"wrench"``: an external wrench on the object; ``"reference"``, closed loops
only: a shift (δx_d, δy_d, δψ_d) of the reference pose every controller follows) and output groups
(``"pose"``, ``"velocity"``, ``"pistons"``, ``"pressures"``, ``"internal_force"``,
``"valves"``: applied voltages), and :meth:`Linearization.to_control` turns them
into a ``control.StateSpace`` with named signals (``pip install 'cohydra[control]'``).

At an equilibrium the valve inputs are 0, where the flow law changes with the
sign of u ((2.22)–(2.23)): ``valve_side`` picks the u ≥ 0 side
(``"positive"``, the closed loop's default), the u < 0 side, or their mean
(``"mean"``, the plant's default: what small oscillations through u = 0 see).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _native
from .config import ConfigSource
from .plant import Plant
from .scenario import Scenario, ScenarioSource, run

__all__ = ["Linearization", "linearize", "linearize_plant", "INPUTS", "DEFAULT_INPUTS", "OUTPUTS"]

#: Input groups, in the order of their columns in B and D (``"reference"``: closed loops only, and not
#: the regulating controller's, whose joint targets come from an iterative inverse kinematics).
INPUTS = ("valves", "wrench", "reference")
#: The default input groups (those every closed loop and the plant have).
DEFAULT_INPUTS = ("valves", "wrench")
#: Output groups (the default rows of C and D: pose, pistons, pressures, internal force).
OUTPUTS = ("pose", "velocity", "pistons", "pressures", "internal_force", "valves")
_DEFAULT_OUTPUTS = ("pose", "pistons", "pressures", "internal_force")


@dataclass
class Linearization:
    """A linear model δẏ = A δy + B δw, δz = C δy + D δw at one point (SI units).

    Attributes
    ----------
    A:
        ∂f/∂y with y the state: [plant state, controller state] for a closed loop.
    names:
        Names of y's entries (the states).
    eigenvalues:
        Complex eigenvalues of A (1/s), largest real part first.
    t:
        Time of the linearization point (s; 0 for the plant alone).
    B, C, D:
        Input, output and feedthrough matrices for :attr:`inputs` and :attr:`outputs`.
    inputs, outputs:
        Names of the input and output signals (e.g. ``u[0]``, ``F_ext_y``; ``y_o``, ``x_piston[2]``,
        ``p_in[0]``, ``F_int_x``).
    """

    A: np.ndarray
    names: list[str]
    eigenvalues: np.ndarray
    t: float
    scenario: str = ""
    point: np.ndarray = field(default_factory=lambda: np.zeros(0))
    B: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    C: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    D: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    inputs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)

    def to_control(self) -> Any:
        """This model as a ``control.StateSpace`` (python-control) with named states, inputs and outputs.

        Needs python-control: ``pip install 'cohydra[control]'``.
        """
        try:
            import control
        except ImportError as e:  # pragma: no cover - the test extra installs it
            raise ImportError("Linearization.to_control() needs python-control: pip install 'cohydra[control]'") from e
        return control.ss(self.A, self.B, self.C, self.D, states=list(self.names), inputs=list(self.inputs),
                          outputs=list(self.outputs), name=self.scenario or "cohydra")

    @property
    def stable(self) -> bool:
        """No eigenvalue has a positive real part (beyond 1e-6 1/s of round-off)."""
        return bool(np.all(self.eigenvalues.real <= 1e-6))

    def modes(self, tol: float = 1e-6) -> list[dict[str, float]]:
        """Non-zero modes (one per complex pair): real part, frequency (Hz), damping ratio, time constant."""
        out = []
        for lam in self.eigenvalues:
            if abs(lam) <= tol or lam.imag < -tol:
                continue
            wn = abs(lam)
            out.append({
                "re": float(lam.real),
                "im": float(lam.imag),
                "freq_hz": float(abs(lam.imag) / (2 * np.pi)),
                "damping": float(-lam.real / wn),
                "time_constant_s": float(-1.0 / lam.real) if lam.real < 0 else float("inf"),
            })
        return out

    def slowest(self, k: int = 3) -> list[dict[str, float]]:
        """The k decaying modes closest to the imaginary axis (largest real part first)."""
        return sorted(self.modes(), key=lambda m: -m["re"])[:k]

    def least_damped(self, k: int = 3) -> list[dict[str, float]]:
        """The k oscillatory modes with the smallest damping ratio."""
        osc = [m for m in self.modes() if m["im"] > 1e-6]
        return sorted(osc, key=lambda m: m["damping"])[:k]

    def _repr_html_(self) -> str:
        """The notebook view: the point, the signals, the least damped eigenvalues and the pole map."""
        from ._html import linearization_html

        return linearization_html(self)

    def summary(self) -> str:
        """A short text report: stability, slowest and least-damped modes."""
        lines = [f"{self.scenario}: linearized at t = {self.t:.3f} s, {len(self.names)} states, "
                 f"{'stable' if self.stable else 'UNSTABLE'}"]
        for title, modes in (("slowest modes", self.slowest()), ("least-damped modes", self.least_damped())):
            lines.append(f"  {title}:")
            for m in modes:
                lines.append(f"    {m['re']:+.4g} ± {abs(m['im']):.4g}j 1/s  ({m['freq_hz']:.3g} Hz, ζ = {m['damping']:.3g})")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (eigenvalues as [re, im] pairs)."""
        return {
            "scenario": self.scenario,
            "t": self.t,
            "stable": self.stable,
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "slowest": self.slowest(),
            "least_damped": self.least_damped(),
        }


def _groups(groups: Sequence[str] | str) -> list[str]:
    """Input or output groups as a list (the core checks the names: a ConfigError naming the field)."""
    return [groups] if isinstance(groups, str) else [str(g) for g in groups]


def _model(raw: dict[str, Any], t: float, scenario: str, point: np.ndarray) -> Linearization:
    eig = np.asarray(raw["eigenvalues_re"]) + 1j * np.asarray(raw["eigenvalues_im"])
    return Linearization(A=np.asarray(raw["A"]), names=list(raw["states"]), eigenvalues=eig, t=t, scenario=scenario,
                         point=point, B=np.asarray(raw["B"]), C=np.asarray(raw["C"]), D=np.asarray(raw["D"]),
                         inputs=list(raw["inputs"]), outputs=list(raw["outputs"]))


def linearize(scenario: ScenarioSource, t: float | None = None, *, progress: bool = False,
              inputs: Sequence[str] | str = DEFAULT_INPUTS, outputs: Sequence[str] | str = _DEFAULT_OUTPUTS,
              valve_side: str = "positive", **overrides: Any) -> Linearization:
    """Linearize a scenario's continuous closed loop at its final state or at time ``t``.

    Parameters
    ----------
    scenario:
        A shipped id, TOML path, mapping or :class:`Scenario`.
    t:
        Time of the linearization point (s); default: the end of the scenario
        (its final equilibrium, if it has one).
    inputs, outputs:
        Signal groups of B, C, D (:data:`INPUTS`, :data:`OUTPUTS`); the valve input is an offset
        added to the controller's output before the saturation, the reference input a shift of the
        reference pose (its columns: the loop's response to a small step of the commanded pose).
    valve_side:
        ``"positive"`` (u ≥ 0 at u = 0, the default), ``"negative"`` or ``"mean"``.
    **overrides:
        As for :func:`cohydra.run` (e.g. ``k_p=60``).
    """
    ins, outs = _groups(inputs), _groups(outputs)
    _native.ext.check_linear_groups(ins, outs, valve_side)  # before the run, not after it
    sc = Scenario.load(scenario)
    duration = float(sc.simulation["duration"]) if t is None else float(t)
    res = run(sc, progress=progress, mode="continuous", duration=duration, **overrides)
    sc_used = res.scenario if getattr(res, "scenario", None) is not None else sc
    plant = Plant(sc_used.plant_config)
    y = np.concatenate([res["state"][-1], res["xc"][-1] if res["xc"].size else np.zeros(0)])
    t_lin = float(res.t[-1])
    raw = _native.ext.closed_loop_linear(plant._inner, json.dumps(sc_used.controller_spec()), y, t_lin, ins, outs,
                                         valve_side)
    return _model(raw, t_lin, sc_used.id, y)


def linearize_plant(config: ConfigSource | Plant = "magnum", pose: ArrayLike = (1.15, -0.35, 0.0), *,
                    f_int: ArrayLike = (0.0, 0.0, 0.0), inputs: Sequence[str] | str = DEFAULT_INPUTS,
                    outputs: Sequence[str] | str = _DEFAULT_OUTPUTS, valve_side: str = "mean",
                    state: ArrayLike | None = None, u: ArrayLike | None = None) -> Linearization:
    """Linearize the plant alone, at rest at ``pose`` held by closed valves (u = 0).

    The pressures are in static equilibrium holding the object and the internal force ``f_int``
    (N, N, N m) (:meth:`Plant.static_state`, object off the ground); or give ``state`` and ``u``
    for any other point.

    Parameters
    ----------
    config:
        A configuration (shipped name, TOML path, mapping) or a :class:`Plant`.
    pose:
        Object pose (m, m, rad) of the operating point.
    inputs, outputs:
        Signal groups of B, C, D (:data:`DEFAULT_INPUTS`: the plant alone has no reference; :data:`OUTPUTS`).
    valve_side:
        ``"mean"`` (the default: the mean of the one-sided Jacobians at u = 0, what small
        oscillations through u = 0 see), ``"positive"`` or ``"negative"``.
    """
    ins, outs = _groups(inputs), _groups(outputs)
    plant = config if isinstance(config, Plant) else Plant(config)
    x = plant.static_state(pose, f_int, on_ground=False) if state is None else plant._check_state(state)
    uu = np.zeros(plant.n_cylinders) if u is None else plant._check_u(u)
    raw = _native.ext.plant_linear(plant._inner, x, uu, ins, outs, valve_side)
    return _model(raw, 0.0, "", x)
