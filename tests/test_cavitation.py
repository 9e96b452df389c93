"""Chamber pressures respect the cavitation floor whatever the valve inputs (SPEC §3.5).

Below p_cav + cav_band the effective bulk modulus of an *emptying* chamber falls
smoothly (quintic smoothstep) to zero at p_cav, so in continuous time a chamber
pressure can never pass p_cav. `cohydra.simulate` only runs its own controller,
so the open-loop input sequences here are integrated in Python: classical RK4
with a fixed step DT over `Plant.derivative`, from `Plant.initial_state()` of
the `magnum` benchmark (object settled on the ground), viscous and LuGre friction.

Hypothesis draws piecewise-constant valve voltages, every cylinder independently
in [−20, 20] V (beyond the ±10 V saturation too), switching every 20–200 ms.

Tolerance of the floor: none (p ≥ p_cav exactly). A fixed-step integrator could
in principle step across the floor by one step's decrement, but here it cannot:
near the floor the emptying rate is Ṗ = −(β/V)|q| h(s) with h ≈ 10 s³,
s = (P − p_cav)/band, i.e. dδ/dt = −c δ³ with c = 10 (β/V)|q| / band³; RK4/Euler on
that is monotone (no overshoot) while DT c δ² ≲ 1, i.e. for
δ < √(band³ / (10 DT (β/V)|q|)) ≈ 3.6e5 Pa > band with β/V ≈ 689e6 / 3.4e-4 m³ and
|q| = A ẋ ≲ 3e-4 m³/s. Measured over ~100 random and adversarial sequences
(0.3 s each): the lowest pressure reached is p_cav + 1.6 kPa (−98.4 kPa), never below.

Relief valve (proportional, q_r = k_r max(0, P − p_relief), k_r = 1e-10 m³/(s Pa)):
it is *soft*, so pressures do exceed p_relief. Measured worst over the same
sequences: p_relief + 2.27 MPa (10.54 MPa) with the relief on; up to 18.3 MPa with
it off. The bound asserted is p_relief + RELIEF_MARGIN with RELIEF_MARGIN = 0.5 P_s
(3.45 MPa), ≈ 1.5× the worst seen; `test_relief_off_exceeds_the_relief_bound`
shows that the same bound fails without the relief valve, so it is not vacuous.

Run time: one 0.3 s run is 15000 RK4 steps = 60000 derivative calls ≈ 0.5 s.
"""

from __future__ import annotations

import numpy as np
import pytest
from cohydra import Plant, load_config
from hypothesis import given, settings
from hypothesis import strategies as st

DT = 2e-5  # s, fixed RK4 step
DURATION = 0.3  # s of simulated time per example
N_STEPS = round(DURATION / DT)

BASE = load_config("magnum")
PLANTS = {
    "viscous": Plant(BASE),
    "lugre": Plant(BASE.replace(friction__model="lugre")),
}
P_CAV = float(BASE["hydraulics.p_cav"])
CAV_BAND = float(BASE["hydraulics.cav_band"])
P_S = float(BASE["hydraulics.supply_pressure"])
P_RELIEF = float(BASE["hydraulics.p_relief"])
# see the module docstring: measured worst overshoot over p_relief is 2.27 MPa
RELIEF_MARGIN = 0.5 * P_S


def simulate_open_loop(plant: Plant, segments: list[tuple[float, np.ndarray]]) -> tuple[float, float]:
    """RK4 with step DT from the initial state under piecewise-constant inputs.

    ``segments`` is a list of (duration (s), u (V)); the last input is held
    until DURATION. Returns the lowest and highest chamber pressure (Pa) over
    all steps and all chambers.
    """
    layout = plant.layout
    chambers = np.concatenate([layout["p_in"], layout["p_out"]])
    # input index for every step: segment k covers [start_k, start_k + d_k)
    ends = np.cumsum([d for d, _ in segments])
    step_times = np.arange(N_STEPS) * DT
    which = np.minimum(np.searchsorted(ends, step_times, side="right"), len(segments) - 1)
    inputs = [np.asarray(u, dtype=np.float64) for _, u in segments]
    f = plant.derivative
    s = plant.initial_state()
    p_min, p_max = float(np.min(s[chambers])), float(np.max(s[chambers]))
    half = 0.5 * DT
    for i in range(N_STEPS):
        u = inputs[which[i]]
        t = i * DT
        k1 = f(s, u, t)
        k2 = f(s + half * k1, u, t + half)
        k3 = f(s + half * k2, u, t + half)
        k4 = f(s + DT * k3, u, t + DT)
        s = s + (DT / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        p = s[chambers]
        p_min = min(p_min, float(p.min()))
        p_max = max(p_max, float(p.max()))
    assert np.all(np.isfinite(s)), "the open-loop run produced a non-finite state"
    return p_min, p_max


voltage = st.floats(min_value=-20.0, max_value=20.0, allow_nan=False, allow_infinity=False)
segment = st.tuples(
    st.floats(min_value=0.02, max_value=0.2, allow_nan=False, allow_infinity=False),
    st.lists(voltage, min_size=6, max_size=6).map(np.array),
)
# 15 segments of at least 20 ms cover 0.3 s; fewer: the last input is held
segments_strategy = st.lists(segment, min_size=1, max_size=15)


@pytest.mark.parametrize("friction", ["viscous", "lugre"])
@settings(max_examples=5, deadline=None)
@given(segments=segments_strategy)
def test_pressures_stay_above_the_cavitation_floor(friction: str, segments: list) -> None:
    plant = PLANTS[friction]
    p_min, p_max = simulate_open_loop(plant, segments)
    assert p_min >= P_CAV, f"chamber pressure {p_min:.6g} Pa below the cavitation floor {P_CAV:.6g} Pa"
    # relief on (default): soft, see RELIEF_MARGIN in the module docstring
    assert plant.config["hydraulics.relief"] is True
    assert p_max <= P_RELIEF + RELIEF_MARGIN, (
        f"chamber pressure {p_max:.6g} Pa above p_relief + margin = {P_RELIEF + RELIEF_MARGIN:.6g} Pa"
    )


def test_floor_is_approached_not_just_avoided() -> None:
    """All valves at +20 V: a chamber empties deep into the softening band and stops at the floor.

    Guards against the property test passing only because the inputs never
    stress the floor: measured lowest pressure −97.2 kPa, i.e. within 3 % of the
    band above p_cav; required: within 25 % of the band, and not below p_cav.
    """
    p_min, _ = simulate_open_loop(PLANTS["viscous"], [(DURATION, np.full(6, 20.0))])
    assert p_min < P_CAV + 0.25 * CAV_BAND
    assert p_min >= P_CAV


def test_relief_off_exceeds_the_relief_bound() -> None:
    """Valves 1 and 4 driven, the others closed: trapped chambers are compressed.

    Measured peak: 9.03 MPa with the relief valve, 12.29 MPa without it, against
    the asserted bound p_relief + 0.5 P_s = 11.72 MPa: the bound separates the two.
    """
    u = np.array([0.0, 20.0, 0.0, 0.0, -20.0, 0.0])
    _, p_max_on = simulate_open_loop(PLANTS["viscous"], [(DURATION, u)])
    _, p_max_off = simulate_open_loop(Plant(BASE.replace(hydraulics__relief=False)), [(DURATION, u)])
    assert p_max_on <= P_RELIEF + RELIEF_MARGIN
    assert p_max_off > P_RELIEF + RELIEF_MARGIN
    assert p_max_on < p_max_off
