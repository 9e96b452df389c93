"""Stability of the thesis's printed Ch. 3 gains over the unprinted K_damp and both readings of K_p.

Regression tests of cohydra.report.settle_stability: the linearization at the lifted target over K_damp,
the K_I limit of 3.2, the K_p-only retune of 3.3, and the R4/R8 runs with the thesis gains.
Measured values are in the comments; bands are stated where they are used.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cohydra
from cohydra.report import analysis, ch3
from cohydra.report import settle_stability as ss

SHIPPED_K_DAMP = 200.0


def test_thesis_gains_unstable_at_the_shipped_damping_in_both_readings() -> None:
    # max Re λ at K_damp 200: 3.2 +0.818 (rad) / +1.95 (deg); 3.3 +5.28 (rad) / +0.293 (deg).
    for case in ("3.2", "3.3"):
        for reading in ss.READINGS:
            assert ss.max_real(ss.thesis_scenario(case, reading, SHIPPED_K_DAMP)) > 0.1, (case, reading)


def test_the_degree_reading_scales_k_p() -> None:
    sc = ss.thesis_scenario("3.3", "N m/deg")
    assert float(np.atleast_1d(sc.controller["k_p"])[0]) == pytest.approx(12.0 * 180.0 / math.pi)
    assert float(ss.thesis_scenario("3.2", "N m/rad", 1234.0).plant_config["friction"]["k_damp"]) == 1234.0


@settings(max_examples=6, deadline=None)
@given(st.floats(min_value=math.log(50.0), max_value=math.log(5000.0)))
def test_33_in_n_m_per_rad_is_unstable_over_the_whole_damping_range(log_kd: float) -> None:
    # Measured: max Re λ falls from +5.39 (50 N s/m) to +2.94 1/s (5000 N s/m) and stays positive.
    assert ss.max_real(ss.thesis_scenario("3.3", "N m/rad", math.exp(log_kd))) > 1.0


def test_large_damping_stabilizes_32_and_the_crossing_is_bracketed() -> None:
    # Measured crossing 3876 N s/m (N m/rad): unstable at 3155, stable at 5000.
    grid = (3155.0, 5000.0)
    vals = ss.damping_sweep("3.2", "N m/rad", grid)
    assert vals[0] > 0.0 and vals[1] < 0.0
    (b,) = ss.damping_boundary("3.2", "N m/rad", grid, sweep=vals)
    assert 3155.0 < b < 5000.0
    assert ss.max_real(ss.thesis_scenario("3.2", "N m/rad", 1.05 * b)) <= ss.STABLE_TOL
    assert ss.max_real(ss.thesis_scenario("3.2", "N m/rad", 0.95 * b)) > ss.STABLE_TOL


def test_33_in_n_m_per_degree_is_stable_above_a_moderate_damping() -> None:
    # Measured: unstable at 315 N s/m (+0.174), stable at 792 (−0.315); crossing 485 N s/m.
    assert ss.max_real(ss.thesis_scenario("3.3", "N m/deg", 315.0)) > 0.0
    assert ss.max_real(ss.thesis_scenario("3.3", "N m/deg", 792.0)) < 0.0


def test_k_i_limit_of_32_is_far_below_the_printed_gain_and_grows_with_damping() -> None:
    lim = ss.k_i_limit(SHIPPED_K_DAMP)
    # Measured 0.370 1/s (SPEC §4 quoted ≈ 0.42); the printed K_I is 5 1/s.
    assert 0.3 < lim < 0.45
    assert ss.max_real(ss.thesis_scenario("3.2", "N m/rad", SHIPPED_K_DAMP, k_i=0.9 * lim)) <= ss.STABLE_TOL
    assert ss.max_real(ss.thesis_scenario("3.2", "N m/rad", SHIPPED_K_DAMP, k_i=1.1 * lim)) > ss.STABLE_TOL
    # Measured 0.688 at 500 N s/m: more damping allows more integral action.
    assert ss.k_i_limit(500.0) > 1.5 * lim


def test_k_p_alone_stabilizes_33_only_far_above_the_stiffness_bound() -> None:
    # The object-space stiffness needs K_p > 120 N m/rad; the linearization with the thesis's Γ, K_F
    # needs K_p ≥ 1219 N m/rad (measured): unstable at 1000 (+0.125), stable at 1500 (−0.165).
    out = ss.k_p_min("3.3", grid=(1000.0, 1500.0, 2000.0))
    assert out["grid_value"] == 1500.0
    assert 1000.0 < out["boundary"] < 1500.0
    assert analysis.gravity_stiffness(ss.thesis_scenario("3.3"))["k_p_min"] < 0.5 * out["boundary"]


def test_k_p_only_retune_does_not_settle_the_lift() -> None:
    # K_p 1500 with Γ 0.01, K_F 40: stable at the target, but the run saturates the valves (63 % of
    # the time) and ends 14.9 mm off at 40 s.
    res = cohydra.run("R4", progress=False, k_p=1500.0, gamma=0.01, k_f=40.0)
    out = ss._outcome(res)
    assert not out["converged"] and out["saturated"] > 0.2


def test_r4_thesis_gains_on_the_symmetric_target_give_the_shipped_internal_force() -> None:
    # Measured: thesis gains 753 N at 120 s (error 0.0017 mm), shipped 714 N: the retune is not the cause.
    # The symmetric run holds the unstable antisymmetric equilibrium only with steps ≤ 1 ms (ss.SYMMETRIC).
    th = ss._outcome(cohydra.run("R4", progress=False, k_p=12.0, gamma=0.01, k_f=40.0, duration=120.0, **ss.SYMMETRIC))
    sh = ss._outcome(cohydra.run("R4", progress=False))
    assert th["converged"] and sh["converged"]
    assert abs(th["F_int"][0] - sh["F_int"][0]) < ss.SAME_REL * abs(sh["F_int"][0])
    assert abs(th["F_int"][1]) < 1e-6  # exactly symmetric: no vertical internal force


def test_r8_thesis_gains_are_stable_with_lugre_friction() -> None:
    # The linearization at rest (bristles as springs σ0) is stable (measured −0.00567 1/s) and a
    # target 10 mm off in x converges (0.444 mm at 120 s): R8 would not need R4's retune.
    assert ss.max_real(ss.thesis_scenario("3.3 LuGre", "N m/rad")) < 0.0
    target = list(cohydra.load_scenario("R8").targets()[0][1])
    res = cohydra.run("R8", progress=False, k_p=12.0, gamma=0.01, k_f=40.0, duration=120.0,
                      reference__pose=[target[0] + 0.01, target[1], target[2]])
    out = ss._outcome(res)
    assert out["converged"], out


def test_r4_symmetric_run_with_thesis_gains_leaves_the_equilibrium_with_long_steps() -> None:
    # The other side of ss.SYMMETRIC: with the default continuous steps (up to 5 ms) rounding breaks the
    # mirror symmetry and the unstable antisymmetric mode grows (measured: e_x leaves 0 near 63 s, the run
    # stops out of reach at 70 s). If this ever converges, the pin in ss.SYMMETRIC is no longer needed.
    res = cohydra.run("R4", progress=False, k_p=12.0, gamma=0.01, k_f=40.0, duration=120.0)
    assert not ss._outcome(res)["converged"]
    assert np.max(np.abs(res["e"][:, 0])) > 1e-3


def test_r4_unstable_mode_is_antisymmetric() -> None:
    sc = ss.thesis_scenario("3.3")
    lin = analysis.linearize_point(sc, analysis.lifted_equilibrium(sc))
    shape = ch3._mode_shape(lin)
    # Real eigenvalue +5.28 1/s moving x and ψ only (|v_y|/max(|v_x|, |v_ψ|) measured 2.7e-14).
    assert shape["real"] and shape["antisymmetric"] and shape["moves"] == "x and ψ"


def test_verdict_from_sweeps() -> None:
    grid = [50.0, 200.0, 1000.0, 5000.0]
    data = {"grid": grid, "sweeps": {}, "bounds": {}}
    for case in ss.CASES:
        for r in ss.READINGS:
            data["sweeps"][(case, r)] = [1.0, 1.0, 1.0, 1.0]
            data["bounds"][(case, r)] = []
    data["sweeps"][("3.2", "N m/deg")] = [1.0, 1.0, -1.0, -1.0]
    data["bounds"][("3.2", "N m/deg")] = [600.0]
    data["sweeps"][("3.3", "N m/deg")] = [1.0, -1.0, -1.0, -1.0]
    data["bounds"][("3.3", "N m/deg")] = [100.0]
    assert ss.stable_interval(data, "3.2", "N m/deg") == (600.0, 5000.0)
    assert ss.stable_interval(data, "3.3", "N m/rad") is None
    v = ss._verdict(data)
    assert v == {"N m/rad": None, "N m/deg": (600.0, 5000.0)}
    assert set(ss.explains()) == {"R1t", "R4", "R8", "R8b"}
    assert all(h == ss.HEADING for h in ss.explains().values())


def test_the_stabilizing_reading_lifts_with_an_overshoot_larger_than_the_lift() -> None:
    # 3.2 with K_p in N m/deg at K_damp 5000 N s/m (stable, max Re λ −0.672 1/s): the run converges
    # (2.6e-9 mm at 30 s) but overshoots the target by 251 mm on a 201 mm lift, valves saturated 27 %.
    sc = ss.thesis_scenario("3.2", "N m/deg", 5000.0)
    res = cohydra.run(sc, progress=False)
    out = ss._outcome(res)
    y_t = float(sc.targets()[0][1][1])
    overshoot = float(np.max(res["X"][:, 1])) - y_t
    lift = y_t - float(res["X"][0, 1])
    assert out["converged"] and overshoot > 0.5 * lift
