"""The benchmark plant in python-control: Bode plot and the proportional baseline's margins.

    pip install 'cohydra[control]'
    python docs/examples/python_control.py

linearizes the benchmark plant (``magnum``) held at the lift pose by closed valves
(:func:`cohydra.linearize_plant`, exact dual-number Jacobians, the mean of the one-sided valve
Jacobians at u = 0), turns it into a ``control.StateSpace`` with named signals
(:meth:`cohydra.Linearization.to_control`), and

* draws the Bode plot from the first valve voltage to the object's height and to its own piston,
  where the lightly damped hydraulic modes stand out;
* finds the largest stable gain of the proportional baseline ``u = K_P (x_d − x)``, the same gain on
  all six cylinders, from the poles of python-control's closed loop ``feedback(P, K_P I)``;
* gives the gain margin at the demo gain (that limit over the demo gain, at the frequency of the
  mode that goes unstable) and the phase margin of the characteristic loci (the eigenvalues of
  L(jω) = K_P P(jω), the multivariable Nyquist criterion with one gain on all loops).

It writes ``docs/control.md`` (every number in it computed here) and
``docs/figures/control/bode.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

import cohydra

ROOT = Path(__file__).resolve().parents[2]
LIFT_POSE = (1.15, -0.35, 0.0)


def plant_model(config: str = "magnum", pose: tuple[float, float, float] = LIFT_POSE) -> Any:
    """Valve voltages → piston positions and pose, as a python-control StateSpace."""
    lin = cohydra.linearize_plant(config, pose, inputs="valves", outputs=("pose", "pistons"))
    return lin, lin.to_control()


def pistons_only(sys: Any) -> Any:
    """The subsystem valve voltages → piston positions (the loop the proportional baseline closes)."""
    import control

    rows = [i for i, name in enumerate(sys.output_labels) if name.startswith("x_piston")]
    return control.ss(sys.A, sys.B, sys.C[rows, :], sys.D[rows, :], inputs=sys.input_labels,
                      outputs=[sys.output_labels[i] for i in rows], states=sys.state_labels)


def unstable_mode(p: Any, k: float) -> complex:
    """The oscillatory closed-loop pole of ``feedback(P, k I)`` with the largest real part."""
    import control

    poles = control.poles(control.feedback(p, k * np.eye(p.ninputs)))
    osc = poles[np.abs(poles.imag) > 1.0]
    return complex(osc[np.argmax(osc.real)])


def gain_limit(p: Any, lo: float = 1.0, hi: float = 2000.0, iterations: int = 50) -> tuple[float, complex]:
    """The largest stable uniform proportional gain (V/m) by bisection, and the marginal mode there."""
    if unstable_mode(p, lo).real >= 0 or unstable_mode(p, hi).real < 0:
        raise ValueError(f"the stability limit is not inside [{lo}, {hi}] V/m")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if unstable_mode(p, mid).real < 0:
            lo = mid
        else:
            hi = mid
    return lo, unstable_mode(p, hi)


def phase_margin(p: Any, k: float, w: np.ndarray | None = None) -> tuple[float, float]:
    """Phase margin (deg) of the characteristic loci of k P(jω), and the crossover frequency (Hz).

    The loci are the eigenvalues of L(jω), sorted by magnitude at each frequency (order statistics are
    continuous in ω); the margin is the smallest 180° − |arg λ| where a locus crosses |λ| = 1.
    """
    w = np.logspace(-2, 4, 60001) if w is None else w
    resp = np.asarray(p(1j * w))  # (outputs, inputs, frequencies)
    lam = np.linalg.eigvals(np.moveaxis(resp, -1, 0) * k)
    order = np.argsort(-np.abs(lam), axis=1)
    lam = np.take_along_axis(lam, order, axis=1)
    best = (np.inf, np.nan)
    mag = np.abs(lam)
    for j in range(lam.shape[1]):
        cross = np.where((mag[:-1, j] - 1.0) * (mag[1:, j] - 1.0) < 0)[0]
        for i in cross:
            pm = 180.0 - abs(np.degrees(np.angle(lam[i, j])))
            if pm < best[0]:
                best = (float(pm), float(w[i] / (2 * np.pi)))
    return best


def resonance_peaks(f: np.ndarray, h: np.ndarray, k: int = 3) -> list[float]:
    """Frequencies of the k largest local maxima of |h| (ascending)."""
    a = np.abs(h)
    i = np.where((a[1:-1] > a[:-2]) & (a[1:-1] > a[2:]))[0] + 1
    top = i[np.argsort(-a[i])][:k]
    return sorted(float(f[j]) for j in top)


def bode_figure(sys: Any, path: Path) -> dict[str, list[float]]:
    """Bode plot u[0] → y_o and u[0] → x_piston[0]; returns each curve's resonance peaks (Hz)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = np.linspace(1.0, 100.0, 40000)
    w = 2 * np.pi * f
    resp = np.asarray(sys(1j * w))
    outs = {"y_o": sys.output_labels.index("y_o"), "x_piston[0]": sys.output_labels.index("x_piston[0]")}
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    peaks = {}
    for name, i in outs.items():
        h = resp[i, 0, :]
        ax_m.loglog(f, np.abs(h), label=f"u[0] → {name}")
        ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(h))), label=f"u[0] → {name}")
        peaks[name] = resonance_peaks(f, h)
    ax_m.set_ylabel("|G| (m/V)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    ax_m.legend()
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.grid(True, which="both", alpha=0.3)
    ax_m.set_title(f"benchmark at the lift pose {LIFT_POSE}, valves closed (linearized)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return peaks


def analyse(demo_gain: float = cohydra.DEMO_GAIN) -> dict[str, Any]:
    """Every number of the page: modes, the gain limit, the margins at the demo gain."""
    lin, sys = plant_model()
    p = pistons_only(sys)
    k_max, mode = gain_limit(p)
    pm, f_c = phase_margin(p, demo_gain)
    osc = [m for m in lin.modes() if m["im"] > 1.0]
    return {"lin": lin, "sys": sys, "k_max": k_max, "mode": mode, "gm": k_max / demo_gain, "pm": pm, "f_c": f_c,
            "modes": sorted(osc, key=lambda m: m["freq_hz"]), "demo_gain": demo_gain}


def page(r: dict[str, Any], peaks: dict[str, list[float]]) -> str:
    """docs/control.md from :func:`analyse`'s numbers."""
    modes = ", ".join(f"{m['freq_hz']:.1f} Hz (ζ = {m['damping']:.1e})" for m in r["modes"])
    lam = r["mode"]
    hz = {name: ", ".join(f"{v:.1f}" for v in fs) for name, fs in peaks.items()}
    return f"""# cohydra in python-control

*Generated by `python docs/examples/python_control.py`; every number below is computed by that script.*

`cohydra.linearize_plant` linearizes the plant with exact (dual-number) Jacobians and returns
`A, B, C, D` for named inputs and outputs; `Linearization.to_control()` makes it a
`control.StateSpace` (install with `pip install 'cohydra[control]'`):

```python
import cohydra, control
lin = cohydra.linearize_plant("magnum", (1.15, -0.35, 0.0), inputs="valves", outputs=("pose", "pistons"))
sys = lin.to_control()            # inputs u[0]…u[5], outputs x_o, y_o, psi_o, x_piston[0]…
control.bode_plot(sys[sys.output_labels.index("y_o"), 0])
```

The benchmark (`magnum`) is held at the lift pose {LIFT_POSE} by closed valves, the chamber
pressures in static equilibrium. At u = 0 the valve's flow law has a kink (which orifice opens
depends on the sign of u); the model is the mean of the two one-sided Jacobians, what small
oscillations through u = 0 see. Its oscillatory modes: {modes}: a critically lapped valve adds
no pressure damping, only the viscous friction damps them.

![Bode plot](figures/control/bode.png)

The largest resonance peaks of the figure: u[0] → y_o at {hz['y_o']} Hz; u[0] → x_piston[0] at
{hz['x_piston[0]']} Hz.

## The proportional baseline's margins

The baseline closes u = K_P (x_d − x) on every cylinder with one gain. From the poles of
`control.feedback(P, K_P * I)` (P: valves → pistons), bisection gives the largest stable gain,
**{r['k_max']:.2f} V/m**; the mode that goes unstable there is {lam.real:+.3g} ± {abs(lam.imag):.1f}j 1/s
({abs(lam.imag) / (2 * np.pi):.1f} Hz). The core's own test of the baseline
(`cargo test --release --test baseline_linearization -- --nocapture`) bisects the eigenvalues of
its closed-loop Jacobian instead and prints the same limit to its one decimal.

At the demo gain K_P = {r['demo_gain']:g} V/m:

| margin | value |
|---|---|
| gain margin (one gain on all loops) | {r['gm']:.3f} ({20 * np.log10(r['gm']):.2f} dB), at {abs(lam.imag) / (2 * np.pi):.1f} Hz |
| phase margin of the characteristic loci of K_P P(jω) | {r['pm']:.1f}° at {r['f_c']:.3g} Hz |

The gain margin is small because the hydraulic mode is almost undamped: the loop tolerates only
{100 * (r['gm'] - 1):.0f} % more gain, while its phase margin at the slow position-loop crossover is large.
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    args = ap.parse_args()
    r = analyse()
    peaks = bode_figure(r["sys"], args.out / "figures" / "control" / "bode.png")
    (args.out / "control.md").write_text(page(r, peaks), encoding="utf-8")
    print(f"largest stable gain {r['k_max']:.2f} V/m; at {r['demo_gain']:g} V/m gain margin {r['gm']:.3f}, "
          f"phase margin {r['pm']:.1f}°; wrote {args.out / 'control.md'}")


if __name__ == "__main__":
    main()
