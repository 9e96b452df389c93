"""The default solver agrees with a tight-tolerance reference (SPEC §4, "Integrators").

Runs: the `magnum` lift under the proportional baseline for 1 s, sampled at the
default period of 1 ms (zero-order hold), recorded every period (1001 samples).

* default: fixed-step RK4, dt = period / 10 = 1e-4 s;
* reference: adaptive Dormand–Prince 5(4), rtol = 1e-10, atol = 1e-8;
* dopri5 at its default rtol = 1e-6 (atol 1e-8);
* a check of the reference itself at rtol = 1e-12, atol = 1e-10.

The gain is passed explicitly, so that the measured numbers below stay tied to
the scenario they were measured on: 30 V/m (the demo gain when this file was
written; u stays below 2.5 V, no saturation, the object rises 39 mm) and
200 V/m (the valves saturate for 0.44 s, the object rises 148 mm: the
non-smooth saturation is crossed by the integrators).

Measured maxima over all 1001 samples (|ΔX| over x, y in m; ψ differs by
< 1e-17 rad by the mirror symmetry; |Δp| over all p_in, p_out, relative to P_s):

=====================  ==============  ==============  ==============  ==============
comparison             |ΔX| (30 V/m)   |Δp|/P_s (30)   |ΔX| (200 V/m)  |Δp|/P_s (200)
=====================  ==============  ==============  ==============  ==============
rk4 vs ref 1e-10       4.7e-11         2.9e-7          1.2e-9          3.8e-7
dopri5 1e-6 vs ref     1.75e-8         8.2e-6          2.6e-9          4.3e-6
ref 1e-10 vs 1e-12     2.5e-10         1.2e-7          2.5e-10         8.3e-8
=====================  ==============  ==============  ==============  ==============

The bounds asserted are those numbers rounded up with a margin of 7–10×
(BOUNDS below). Note that in the 30 V/m case the rtol = 1e-10 "reference" is
itself only about as accurate as RK4 (its error against rtol = 1e-12 is
2.5e-10 m in X, larger than the RK4–reference difference): the tolerance
controls the local error per step, and ~2700 steps accumulate it.
"""

from __future__ import annotations

import numpy as np
import pytest
from cohydra import simulate

DURATION = 1.0
PERIOD = 1e-3

# (gain) -> {comparison: (bound on max |ΔX| (m), bound on max |Δp| / P_s)}; see the docstring
BOUNDS = {
    30.0: {
        "rk4": (4e-10, 2e-6),
        "dopri5_1e-6": (1.5e-7, 6e-5),
        "reference": (2e-9, 1e-6),
    },
    200.0: {
        "rk4": (1e-8, 3e-6),
        "dopri5_1e-6": (2.5e-8, 4e-5),
        "reference": (2e-9, 8e-7),
    },
}
PSI_BOUND = 1e-12  # rad: ψ stays 0 up to rounding (mirror symmetry); measured < 1e-17


def _run(gain: float, **options):
    return simulate("magnum", gain=gain, duration=DURATION, progress=False, **options)


@pytest.fixture(scope="module", params=sorted(BOUNDS))
def runs(request):
    gain = request.param
    return gain, {
        "rk4": _run(gain),
        "dopri5_1e-6": _run(gain, integrator="dopri5", rtol=1e-6),
        "ref": _run(gain, integrator="dopri5", rtol=1e-10, atol=1e-8),
        "ref_tight": _run(gain, integrator="dopri5", rtol=1e-12, atol=1e-10),
    }


def _differences(a, b) -> tuple[float, float, float]:
    """max |ΔX| over x, y (m); max |Δψ| (rad); max |Δp| / P_s over both chambers."""
    np.testing.assert_array_equal(a.t, b.t)
    p_s = float(a.config["hydraulics.supply_pressure"])
    dx = np.abs(a["X"] - b["X"])
    dp = max(float(np.max(np.abs(a[k] - b[k]))) for k in ("p_in", "p_out"))
    return float(np.max(dx[:, :2])), float(np.max(dx[:, 2])), dp / p_s


def _check(a, b, bounds: tuple[float, float], what: str) -> None:
    for res in (a, b):
        for key in ("X", "p_in", "p_out"):
            assert np.all(np.isfinite(res[key])), f"{what}: non-finite {key}"
    dx, dpsi, dp = _differences(a, b)
    assert dx <= bounds[0], f"{what}: max |ΔX| = {dx:.3e} m > {bounds[0]:.1e} m"
    assert dpsi <= PSI_BOUND, f"{what}: max |Δψ| = {dpsi:.3e} rad"
    assert dp <= bounds[1], f"{what}: max |Δp|/P_s = {dp:.3e} > {bounds[1]:.1e}"


def test_the_scenario_is_not_trivial(runs) -> None:
    """The compared runs actually move: otherwise agreement would prove nothing."""
    _, r = runs
    lift = float(np.ptp(r["ref"]["X"][:, 1]))
    assert lift > 0.03, f"object rose only {lift:.4f} m"
    assert len(r["ref"]) == round(DURATION / PERIOD) + 1
    p_range = max(float(np.ptp(r["ref"][k])) for k in ("p_in", "p_out"))
    assert p_range > 1e6, "pressures barely change"


def test_default_rk4_agrees_with_reference(runs) -> None:
    gain, r = runs
    _check(r["rk4"], r["ref"], BOUNDS[gain]["rk4"], f"rk4 vs dopri5(1e-10), gain {gain}")


def test_dopri5_default_tolerance_agrees_with_reference(runs) -> None:
    gain, r = runs
    _check(r["dopri5_1e-6"], r["ref"], BOUNDS[gain]["dopri5_1e-6"], f"dopri5(1e-6) vs dopri5(1e-10), gain {gain}")


def test_reference_is_converged(runs) -> None:
    gain, r = runs
    _check(r["ref"], r["ref_tight"], BOUNDS[gain]["reference"], f"dopri5(1e-10) vs dopri5(1e-12), gain {gain}")


def test_step_statistics(runs) -> None:
    """`res.stats` (and `res.metrics`) report the integrator's accepted and rejected steps."""
    _, r = runs
    for res in r.values():
        for key in ("steps_accepted", "steps_rejected"):
            assert key in res.stats, f"{key} missing from stats {res.stats}"
            assert res.metrics[key] == res.stats[key]
            assert isinstance(res.stats[key], int) and res.stats[key] >= 0
    # RK4: fixed step dt = period / 10, never rejects
    assert r["rk4"].stats["steps_accepted"] == round(DURATION / (PERIOD / 10))
    assert r["rk4"].stats["steps_rejected"] == 0
    # adaptive: tighter tolerances take more steps (measured 1076 < 2686 < 5206 at 30 V/m)
    n = [r[k].stats["steps_accepted"] for k in ("dopri5_1e-6", "ref", "ref_tight")]
    assert 0 < n[0] < n[1] < n[2], n
    # at least one step per sampling period (the ZOH input changes at every sample)
    assert n[0] >= round(DURATION / PERIOD)


def test_defaults_are_rk4_at_a_tenth_of_the_period() -> None:
    """`simulate` without solver options is RK4 with dt = period / 10 (what the brief calls the default solver)."""
    res = simulate("magnum", duration=0.1, progress=False)
    assert res.info["options"]["integrator"] == "rk4"
    assert res.info["options"]["dt"] == pytest.approx(PERIOD / 10, rel=1e-15)
    assert res.stats["steps_accepted"] == round(0.1 / (PERIOD / 10))


def test_dopri5_step_budget_stops_a_run_deterministically() -> None:
    """`simulation.max_steps` (dopri5): the run stops with 'step limit' after that many steps, the same every time;
    0 is no limit; a negative or fractional budget is a ConfigError naming the field."""
    import cohydra
    from cohydra.errors import ConfigError

    sc = cohydra.load_scenario("R13").with_changes({"simulation.duration": 1.0})
    free = cohydra.run(sc.with_changes({"simulation.max_steps": 0}), progress=False)
    assert free.metrics.get("stopped") is None
    limited = [cohydra.run(sc.with_changes({"simulation.max_steps": 200}), progress=False) for _ in range(2)]
    for res in limited:
        stop = res.metrics["stopped"]
        assert "step limit (200)" in stop["reason"]
    assert limited[0].metrics["stopped"]["t"] == limited[1].metrics["stopped"]["t"]
    assert 0.0 < limited[0].metrics["stopped"]["t"] < 1.0
    for bad in (-1, 2.5, "many"):
        with pytest.raises(ConfigError, match="simulation.max_steps"):
            cohydra.run(sc.with_changes({"simulation.max_steps": bad}), progress=False)


# --- rodas4, the stiff integrator --------------------------------------------------------------------------------
#
# The stiff case: R5 with the internal-force gain K_int = 1e6 for 0.05 s (continuous mode). Its linearization has a
# mode near −4e8 1/s, so the explicit dopri5 step falls to ~2e-7 s and the run stops at the default budget of 1000
# steps per period after 0.16 ms; without the budget dopri5 takes 434 000 steps (25 s) and stops at h_min at
# t = 0.047 s. Rodas4 (linearly implicit, L-stable) runs the 50 periods in 56 steps (measured, 0.07 s).

def _stiff_r5():
    import cohydra

    return cohydra.Scenario.load("R5").with_changes(
        {"controller.k_int": 1e6, "simulation.duration": 0.05, "simulation.record_every": 1})


def _max_differences(a, b) -> tuple[float, float]:
    """max |ΔX| (m) over the pose; max |Δp| / P_s over both chambers."""
    np.testing.assert_array_equal(a.t, b.t)
    p_s = float(a.config["hydraulics.supply_pressure"])
    dp = max(float(np.max(np.abs(a[k] - b[k]))) for k in ("p_in", "p_out"))
    return float(np.max(np.abs(a["X"] - b["X"]))), dp / p_s


def test_rodas4_runs_the_stiff_loop_where_dopri5_stops() -> None:
    """The stiff R5 case: dopri5 stops at its step limit per period; rodas4 reaches the end in few steps with finite
    channels, and agrees with itself at tighter tolerances (measured: |ΔX| 1.7e-12 m, |Δp| 4.7e-6 P_s between
    rtol 1e-6 and 1e-9; the bounds are 10× that)."""
    import cohydra

    sc = _stiff_r5()
    explicit = cohydra.run(sc, progress=False)
    assert "step limit per period (1000)" in explicit.metrics["stopped"]["reason"]
    stiff = cohydra.run(sc.with_changes({"simulation.integrator": "rodas4"}), progress=False)
    assert stiff.metrics.get("stopped") is None
    assert stiff.t[-1] == pytest.approx(0.05, rel=1e-12) and len(stiff) == 51
    for key in ("X", "p_in", "p_out", "F_int"):
        assert np.all(np.isfinite(stiff[key])), key
    steps = stiff.stats["steps_accepted"] + stiff.stats["steps_rejected"]
    # at least one step per period (50); measured 56, against dopri5's 1000 within the first period
    assert 50 <= steps < 200, stiff.stats
    tight = cohydra.run(sc.with_changes({"simulation.integrator": "rodas4", "simulation.rtol": 1e-9,
                                         "simulation.atol": 1e-11}), progress=False)
    dx, dp = _max_differences(stiff, tight)
    assert dx < 2e-11, f"max |ΔX| = {dx:.3e} m"
    assert dp < 5e-5, f"max |Δp|/P_s = {dp:.3e}"


def test_rodas4_agrees_with_dopri5_on_a_normal_scenario() -> None:
    """R13 (DSC with LuGre friction, K_int 3) for 0.3 s at rtol 1e-9, atol 1e-11, every period recorded: rodas4 and
    dopri5 agree (measured: |ΔX| 5.0e-14 m, |Δp| 9.2e-9 P_s; the bounds are 10× that). The object moves
    (8 mm in 0.3 s), so agreement is not trivial."""
    import cohydra

    sc = cohydra.Scenario.load("R13").with_changes(
        {"simulation.duration": 0.3, "simulation.record_every": 1, "simulation.rtol": 1e-9, "simulation.atol": 1e-11})
    ro = cohydra.run(sc.with_changes({"simulation.integrator": "rodas4"}), progress=False)
    dp5 = cohydra.run(sc.with_changes({"simulation.integrator": "dopri5"}), progress=False)
    assert ro.metrics.get("stopped") is None and dp5.metrics.get("stopped") is None
    assert float(np.ptp(dp5["X"][:, 1])) > 5e-3
    dx, dp = _max_differences(ro, dp5)
    assert dx < 5e-13, f"max |ΔX| = {dx:.3e} m"
    assert dp < 1e-7, f"max |Δp|/P_s = {dp:.3e}"


def test_rodas4_step_limits_and_the_rig() -> None:
    """rodas4 obeys the same step budget as dopri5 (the stopped reason names the limit and a state), and the rig,
    whose model has no exact Jacobian, refuses it with a ConfigError naming simulation.integrator."""
    import cohydra
    from cohydra.errors import ConfigError

    limited = cohydra.run(_stiff_r5().with_changes({"simulation.integrator": "rodas4", "simulation.max_steps": 20}),
                          progress=False)
    reason = limited.metrics["stopped"]["reason"]
    assert "step limit (20)" in reason and "the largest error estimate is in state" in reason, reason
    assert limited.stats["steps_accepted"] + limited.stats["steps_rejected"] == 20
    with pytest.raises(ConfigError, match="simulation.integrator") as err:
        cohydra.Scenario.load("R17").with_changes({"simulation.integrator": "rodas4"})
    assert "rig" in str(err.value)


# --- tsit5, the second explicit pair ------------------------------------------------------------------------------


def test_tsit5_agrees_with_dopri5_on_a_normal_scenario() -> None:
    """R13 for 0.3 s at rtol 1e-9, atol 1e-11, every period recorded: tsit5 (Tsitouras 5(4)) and dopri5 give the same
    trajectory to the accuracy asked for. The bounds are those of the rodas4 comparison above (the same tolerances)."""
    import cohydra

    sc = cohydra.Scenario.load("R13").with_changes(
        {"simulation.duration": 0.3, "simulation.record_every": 1, "simulation.rtol": 1e-9, "simulation.atol": 1e-11})
    ts = cohydra.run(sc.with_changes({"simulation.integrator": "tsit5"}), progress=False)
    dp5 = cohydra.run(sc.with_changes({"simulation.integrator": "dopri5"}), progress=False)
    assert ts.metrics.get("stopped") is None and dp5.metrics.get("stopped") is None
    assert ts.info["scenario"]["simulation"]["integrator"] == "tsit5"
    dx, dp = _max_differences(ts, dp5)
    assert dx < 5e-13, f"max |ΔX| = {dx:.3e} m"
    assert dp < 1e-7, f"max |Δp|/P_s = {dp:.3e}"
    assert ts.stats["steps_accepted"] > 0


def test_tsit5_obeys_the_step_limits() -> None:
    """The stiff R5 case stops tsit5 at the run's step budget as it stops dopri5, naming a state."""
    import cohydra

    limited = cohydra.run(_stiff_r5().with_changes({"simulation.integrator": "tsit5", "simulation.max_steps": 30}),
                          progress=False)
    reason = limited.metrics["stopped"]["reason"]
    assert "step limit (30)" in reason and "the largest error estimate is in state" in reason, reason
    assert limited.stats["steps_accepted"] + limited.stats["steps_rejected"] == 30
