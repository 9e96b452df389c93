"""Linearization of a scenario's continuous closed loop.

``cohydra.linearize(scenario, t=None)`` runs the scenario (continuous mode) to
its end, or to time ``t``, and linearizes plant + controller states there with
exact forward-mode derivatives (dual numbers in the Rust core; the
controllers' own Ḟ^d uses a second, independent dual direction). Users tune
gains with it: an eigenvalue with a positive real part is a growing mode.

At an equilibrium the valve inputs are 0, where the flow law changes with the
sign of u ((2.22)–(2.23)); the linearization takes the u ≥ 0 side there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._native import core
from .plant import Plant
from .scenario import Scenario, ScenarioSource, run

__all__ = ["Linearization", "linearize"]


@dataclass
class Linearization:
    """State matrix of the closed loop at one point.

    Attributes
    ----------
    A:
        ∂f/∂y with y = [plant state, controller state] (SI units).
    names:
        Names of y's entries.
    eigenvalues:
        Complex eigenvalues (1/s), largest real part first.
    t:
        Time of the linearization point (s).
    """

    A: np.ndarray
    names: list[str]
    eigenvalues: np.ndarray
    t: float
    scenario: str = ""
    point: np.ndarray = field(default_factory=lambda: np.zeros(0))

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


def linearize(scenario: ScenarioSource, t: float | None = None, *, progress: bool = False, **overrides: Any) -> Linearization:
    """Linearize a scenario's continuous closed loop at its final state or at time ``t``.

    Parameters
    ----------
    scenario:
        A shipped id, TOML path, mapping or :class:`Scenario`.
    t:
        Time of the linearization point (s); default: the end of the scenario
        (its final equilibrium, if it has one).
    **overrides:
        As for :func:`cohydra.run` (e.g. ``k_p=60``).
    """
    sc = Scenario.load(scenario)
    duration = float(sc.simulation["duration"]) if t is None else float(t)
    res = run(sc, progress=progress, mode="continuous", duration=duration, **overrides)
    sc_used = res.scenario if getattr(res, "scenario", None) is not None else sc
    plant = Plant(sc_used.plant_config)
    y = np.concatenate([res["state"][-1], res["xc"][-1] if res["xc"].size else np.zeros(0)])
    t_lin = float(res.t[-1])
    raw = core().linearize(plant._inner, json.dumps(sc_used.controller_spec()), y, t_lin)
    eig = np.asarray(raw["eigenvalues_re"]) + 1j * np.asarray(raw["eigenvalues_im"])
    return Linearization(A=np.asarray(raw["A"]), names=list(raw["names"]), eigenvalues=eig, t=t_lin, scenario=sc_used.id, point=y)
