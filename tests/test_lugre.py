"""LuGre friction properties (SPEC §7 (a)–(d)) and the counterexample to the thesis's (5.14).

Model (2.31)–(2.33): F_fr = σ0 z + σ1 ż + σ2 ẋ, ż = ẋ − σ0 |ẋ| z / s(ẋ),
s(ẋ) = F_sl + (F_st − F_sl) exp(−(ẋ/ẋ_s)²) (= σ0 g(ẋ) in the thesis's notation).

With the storage S = ½ σ0 z² one has, from the model alone,

    ẋ σ0 z − Ṡ = σ0² |ẋ| z² / s(ẋ) ≥ 0                                    (b)
    ẋ F_fr − Ṡ = (σ1 + σ2 − σ1 w) ẋ² + s(ẋ) |ẋ| w²,  w = sgn(ẋ) σ0 z / s(ẋ)   (d)

and |z| ≤ F_st/σ0 gives w ≤ F_st/F_sl, so (d) is ≥ 0 whenever σ2 ≥ σ1 (F_st − F_sl)/F_sl
(Barabanov–Ortega). Nothing makes ẋ F_fr itself ≥ 0 at every instant: the thesis's (5.12)
ẋ z ≥ 0, on which (5.14) rests, fails right after every velocity reversal.

The profiles are sampled on a grid of dt = τ/100, with τ = F_sl/(σ0 max|ẋ|) the fastest
bristle time constant; the Rust integrator (RK4, ẋ linear between samples, sub-stepped so
that h σ0 |ẋ| / F_sl ≤ 0.25) has a relative error ≲ 1e-5 per sub-step on that scale.

Quadrature tolerance of the integral checks (b) and (d): the trapezoid rule is second order;
on an interval where ẋ and z are both linear its error is exactly σ0 dt Δẋ Δz / 6, which
scales with the bristle storage rather than with the supply (it is not small relative to
∫|ẋσ0z| dt when most of the supply happens while z is still small). At 100 samples per τ the
observed error is ≤ 2e-4 of Q = ∫|ẋ σ0 z| dt + ½ σ0 max z² (≤ 1e-3 at 50 per τ, shrinking 4×
per halving of dt), so the tests allow 1e-3 Q.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cohydra import _core
from hypothesis import given, settings
from hypothesis import strategies as st

#: Thesis Chapter 5 values (§5.1.2).
CH5 = {"sigma0": 2.0e5, "sigma1": 400.0, "sigma2": 200.0, "f_st": 1100.0, "f_sl": 900.0, "v_s": 0.002}

#: Samples per fastest bristle time constant.
PER_TAU = 100


def stribeck(p: dict, v: float | np.ndarray) -> float | np.ndarray:
    """s(ẋ) = F_sl + (F_st − F_sl) exp(−(ẋ/ẋ_s)²), written out independently of the Rust model."""
    return p["f_sl"] + (p["f_st"] - p["f_sl"]) * np.exp(-((np.asarray(v) / p["v_s"]) ** 2))


def bo_threshold(p: dict) -> float:
    """σ1 (F_st − F_sl)/F_sl: the Barabanov–Ortega condition is σ2 ≥ this (`LuGre::is_passive`)."""
    return p["sigma1"] * (p["f_st"] - p["f_sl"]) / p["f_sl"]


def is_passive(p: dict) -> bool:
    return p["sigma2"] >= bo_threshold(p)


def trapz(y: np.ndarray, dt: float) -> float:
    return float(dt * (y[1:] + y[:-1]).sum() / 2.0) if len(y) > 1 else 0.0


def supply_minus_storage_rate(p: dict, v: float, z: float) -> tuple[float, float]:
    """(ẋF_fr − Ṡ, rounding scale), with F_fr and ż from the model (`lugre_eval`)."""
    f, zd = _core.lugre_eval(p, v, z)
    s0 = p["sigma0"]
    scale = abs(v) * (abs(s0 * z) + abs(p["sigma1"] * zd) + abs(p["sigma2"] * v))
    scale += abs(s0 * z) * (abs(v) + s0 * abs(v * z) / float(stribeck(p, v)))
    return v * f - s0 * z * zd, scale


@st.composite
def lugre_params(draw: st.DrawFn, passive: bool = False) -> dict:
    """F_st ≥ F_sl > 0, σ0, ẋ_s > 0, σ1, σ2 ≥ 0 over several decades; `passive`: σ2 ≥ σ1 (F_st − F_sl)/F_sl."""
    f_sl = 10.0 ** draw(st.floats(1.0, 3.3))
    p = {
        "sigma0": 10.0 ** draw(st.floats(3.0, 6.0)),
        "sigma1": draw(st.floats(0.0, 1e4)),
        "sigma2": draw(st.floats(0.0, 1e4)),
        "f_st": f_sl * draw(st.floats(1.0, 2.0)),
        "f_sl": f_sl,
        "v_s": 10.0 ** draw(st.floats(-4.0, -1.0)),
    }
    if passive:
        # includes the boundary σ2 = σ1 (F_st − F_sl)/F_sl exactly (factor 1)
        p["sigma2"] = bo_threshold(p) * draw(st.floats(1.0, 3.0))
    return p


@st.composite
def velocity_profile(draw: st.DrawFn, tau: float, vmax: float) -> np.ndarray:
    """Piecewise-smooth ẋ(t) on the grid dt = tau/PER_TAU, with at least one reversal.

    Segments (durations 0.5–40 τ): linear ramps, half-cosine blends, holds (steady sliding,
    or sticking at 0), jumps and sinusoidal oscillations about the current value. A jump is a
    ramp over τ/2 followed by a hold: a change within one sample would leave the
    trapezoid rule of (b)/(d) blind to the supply during that sample (z moves, the end values
    of ẋσ0z need not), which is a quadrature artefact, not a property of the model.
    """
    v0 = draw(st.floats(-1.0, 1.0)) * vmax
    segs = draw(
        st.lists(
            st.tuples(
                st.sampled_from(["ramp", "cosine", "hold", "jump", "sine"]),
                st.floats(-1.0, 1.0),
                st.floats(0.5, 40.0),
                st.floats(0.2, 5.0),
            ),
            min_size=2,
            max_size=8,
        )
    )
    parts = [np.array([v0])]
    cur = v0
    for kind, target, dur, cycles in segs:
        n = max(2, int(dur * PER_TAU))
        x = np.arange(1, n + 1) / n
        tgt = target * vmax
        if kind == "ramp":
            seg = cur + (tgt - cur) * x
        elif kind == "cosine":
            seg = cur + (tgt - cur) * (1.0 - np.cos(np.pi * x)) / 2.0
        elif kind == "hold":
            seg = np.full(n, cur)
        elif kind == "jump":
            k = min(n, PER_TAU // 2)
            seg = np.concatenate([cur + (tgt - cur) * np.arange(1, k + 1) / k, np.full(n - k, tgt)])
        else:  # sine about cur, amplitude |target| vmax, crosses zero if larger than |cur|
            cycles = min(cycles, dur / 4.0)  # period ≥ 4 τ
            seg = np.clip(cur + abs(tgt) * np.sin(2.0 * np.pi * cycles * x), -vmax, vmax)
        parts.append(seg)
        cur = float(seg[-1])
    v = np.concatenate(parts)
    if not (v.max() > 0.0 > v.min()):  # force reversals: half-cosine to one side, then to the other
        x = np.arange(1, 10 * PER_TAU + 1) / (10 * PER_TAU)
        a = -math.copysign(draw(st.floats(0.01, 1.0)) * vmax, cur or float(v.sum()) or -1.0)
        blend = [cur + (a - cur) * (1.0 - np.cos(np.pi * x)) / 2.0, np.full(5 * PER_TAU, a)]
        blend += [a - 2.0 * a * (1.0 - np.cos(np.pi * x)) / 2.0, np.full(5 * PER_TAU, -a)]
        v = np.concatenate([v, *blend])
    return v


@st.composite
def case(draw: st.DrawFn, passive: bool = False) -> tuple[dict, float, float, np.ndarray]:
    """(params, z0 with |z0| ≤ F_st/σ0, dt, profile)."""
    p = draw(lugre_params(passive=passive))
    vmax = 10.0 ** draw(st.floats(-4.0, 0.0))
    tau = p["f_sl"] / (p["sigma0"] * vmax)
    z0 = draw(st.floats(-1.0, 1.0)) * p["f_st"] / p["sigma0"]
    v = draw(velocity_profile(tau, vmax))
    return p, z0, tau / PER_TAU, v


# ---------------------------------------------------------------- (a) invariance


@settings(max_examples=80, deadline=None)
@given(case())
def test_bristle_bound_is_invariant(c: tuple) -> None:
    """|z(0)| ≤ F_st/σ0 ⇒ |z(t)| ≤ F_st/σ0. On the boundary ż = ẋ (1 − F_st/s(ẋ)) points
    inwards (s ≤ F_st), and an RK4 sub-step with |λh| ≤ 0.25 is a convex combination of z and
    z_ss for frozen ẋ, so the only allowance is rounding: 1e-12 relative."""
    p, z0, dt, v = c
    z, f = _core.lugre_response(p, z0, dt, v)
    assert z.shape == f.shape == v.shape and z[0] == z0
    zmax = p["f_st"] / p["sigma0"]
    assert np.max(np.abs(z)) <= zmax * (1.0 + 1e-12)


def test_bound_is_reached_and_kept_in_stick() -> None:
    """At the boundary with ẋ → 0 (s → F_st) the bound is attained but not crossed."""
    p = CH5
    zmax = p["f_st"] / p["sigma0"]
    v = np.concatenate([np.full(1000, 1e-5), np.linspace(1e-5, 0.0, 1000), np.zeros(100), np.full(1000, -1e-5)])
    z, _ = _core.lugre_response(p, zmax, 1e-3, v)
    assert np.max(np.abs(z)) <= zmax * (1.0 + 1e-12)
    assert z[2000] > 0.999 * zmax  # slow creep keeps z near F_st/σ0 (presliding)


# ---------------------------------------------------------------- (b) passivity of ẋ → σ0 z


@settings(max_examples=80, deadline=None)
@given(case())
def test_bristle_map_is_passive(c: tuple) -> None:
    """∫ ẋ σ0 z dt ≥ −½ σ0 z0², for every parameter set (no condition needed: ẋσ0z − Ṡ =
    σ0²|ẋ|z²/s ≥ 0). Trapezoid quadrature on the dt = τ/100 grid, tolerance 1e-3 Q (module
    docstring); the storage balance ∫ẋσ0z − [S] = ∫σ0²|ẋ|z²/s is checked to the same tolerance."""
    p, z0, dt, v = c
    z, _ = _core.lugre_response(p, z0, dt, v)
    s0 = p["sigma0"]
    y = v * s0 * z
    supply = trapz(y, dt)
    tol = 1e-3 * (trapz(np.abs(y), dt) + 0.5 * s0 * np.max(z**2))
    assert supply >= -0.5 * s0 * z0**2 - tol
    dissipated = trapz(s0**2 * np.abs(v) * z**2 / stribeck(p, v), dt)
    balance = supply - 0.5 * s0 * (z[-1] ** 2 - z0**2) - dissipated
    assert abs(balance) <= tol


# ---------------------------------------------------------------- (c) steady sliding


@settings(max_examples=80, deadline=None)
@given(lugre_params(), st.floats(1e-4, 2.0), st.booleans(), st.floats(-1.0, 1.0))
def test_steady_sliding_dissipates(p: dict, speed: float, negative: bool, z0_frac: float) -> None:
    """Constant ẋ for 40 time constants s/(σ0|ẋ|): z → sgn(ẋ) s/σ0, F_fr → sgn(ẋ) s + σ2 ẋ,
    hence ẋ F_fr = s|ẋ| + σ2 ẋ² ≥ 0 — for any parameters, passive or not."""
    v = -speed if negative else speed
    s = float(stribeck(p, v))
    tau = s / (p["sigma0"] * speed)
    z, f = _core.lugre_response(p, z0_frac * p["f_st"] / p["sigma0"], tau / 20.0, np.full(801, v))
    assert z[-1] == pytest.approx(math.copysign(s / p["sigma0"], v), rel=1e-9)
    assert f[-1] == pytest.approx(math.copysign(s, v) + p["sigma2"] * v, rel=1e-7)
    assert v * f[-1] > 0.0


# ---------------------------------------------------------------- (d) dissipation / passivity of ẋ → F_fr


@settings(max_examples=80, deadline=None)
@given(case(passive=True))
def test_friction_map_is_passive_under_barabanov_ortega(c: tuple) -> None:
    """With σ2 ≥ σ1 (F_st − F_sl)/F_sl: ∫ ẋ F_fr dt ≥ −½ σ0 z0² along any profile, and the
    balance ∫ ẋF_fr − [S] = ∫ (ẋF_fr − Ṡ) with the integrand ≥ 0 (same quadrature tolerance as
    (b), with ∫|ẋ F_fr| dt in Q)."""
    p, z0, dt, v = c
    assert is_passive(p)
    z, f = _core.lugre_response(p, z0, dt, v)
    s0 = p["sigma0"]
    y = v * f
    supply = trapz(y, dt)
    tol = 1e-3 * (trapz(np.abs(y), dt) + 0.5 * s0 * np.max(z**2))
    assert supply >= -0.5 * s0 * z0**2 - tol
    zdot = v - s0 * np.abs(v) * z / stribeck(p, v)
    rate = y - s0 * z * zdot  # ẋF_fr − Ṡ along the trajectory
    assert rate.min() >= -1e-9 * (np.abs(y).max() + np.abs(v * s0 * z).max())  # rounding
    assert abs(supply - 0.5 * s0 * (z[-1] ** 2 - z0**2) - trapz(rate, dt)) <= tol


@settings(max_examples=100, deadline=None)
@given(lugre_params(passive=True), st.floats(-30.0, 30.0, allow_subnormal=False), st.floats(-1.0, 1.0))
def test_pointwise_dissipation_inequality(p: dict, v: float, z_frac: float) -> None:
    """ẋ F_fr ≥ Ṡ = σ0 z ż at every admissible state (|z| ≤ F_st/σ0) under Barabanov–Ortega,
    up to rounding of the cancelling terms; and ẋF_fr − Ṡ equals (d)'s right-hand side."""
    z = z_frac * p["f_st"] / p["sigma0"]
    lhs, scale = supply_minus_storage_rate(p, v, z)
    assert lhs >= -1e-12 * scale
    s = float(stribeck(p, v))
    w = math.copysign(1.0, v) * p["sigma0"] * z / s if v else 0.0
    assert w <= p["f_st"] / p["f_sl"] * (1 + 1e-15)
    rhs = (p["sigma1"] + p["sigma2"] - p["sigma1"] * w) * v * v + s * abs(v) * w * w
    assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-12 * scale)


def test_thesis_parameter_sets_satisfy_barabanov_ortega() -> None:
    """SPEC §7 (d): Ch. 5 88.9 ≤ 200; Ch. 6 (§6.3: F_st 2200, F_sl 1500, σ1 400, σ2 200) 186.7 ≤ 200."""
    assert bo_threshold(CH5) == pytest.approx(800.0 / 9.0) and is_passive(CH5)
    ch6 = {**CH5, "f_st": 2200.0, "f_sl": 1500.0}
    assert bo_threshold(ch6) == pytest.approx(186.666, rel=1e-5) and is_passive(ch6)


# ---------------------------------------------------------------- the thesis's (5.14) is false


def test_counterexample_to_pointwise_claim_5_14() -> None:
    """(5.14) claims ẋ F_fr ≥ 0 at every instant, from (5.12) ẋ z ≥ 0. Both are false.

    Slide steadily at +0.05 m/s (z = s/σ0 ≈ 4.5 mm, F_fr ≈ +910 N), then reverse smoothly,
    ẋ = 0.05 cos(π t). When ẋ crosses zero the bristles still carry the old, positive
    deflection: z relaxes only at the rate σ0|ẋ|/s, which vanishes at the reversal. So just
    after it ẋ < 0 while z > 0 and F_fr ≈ σ0 z ≈ +1000 N: ẋ z < 0 and ẋ F_fr < 0 — the
    friction pushes the piston along its new motion, returning energy stored in the bristles.
    The dissipation inequality (d) still holds (ẋ F_fr ≥ Ṡ with Ṡ < 0 there), and so does
    the integral passivity ∫ ẋ F_fr ≥ −½ σ0 z0²; only the pointwise claim fails.
    """
    p = CH5
    dt = 1e-4
    t = np.arange(0, 20001) * dt  # 2 s: reversals at 0.5 s and 1.5 s
    v = 0.05 * np.cos(np.pi * t)
    z0 = float(stribeck(p, 0.05)) / p["sigma0"]
    z, f = _core.lugre_response(p, z0, dt, v)
    power = v * f
    bad = np.flatnonzero(power < 0.0)
    assert bad.size > 0
    k = int(bad[0])
    assert 0.5 < t[k] < 0.6, "right after the first reversal"
    assert v[k] < 0.0 < z[k] and f[k] > 0.0 and v[k] * z[k] < 0.0  # (5.12) fails as well
    assert power.min() < -5.0  # watts: not a rounding effect
    assert np.any(power[t > 1.5] < 0.0)  # and again after the second reversal
    for i in bad[:: max(1, bad.size // 50)]:
        assert supply_minus_storage_rate(p, float(v[i]), float(z[i]))[0] >= 0.0
    assert trapz(power, dt) >= -0.5 * p["sigma0"] * z0**2


def test_violating_parameters_fail_dissipation_above_the_bound() -> None:
    """σ2 = 0 with F_st > F_sl fails σ2 ≥ σ1 (F_st − F_sl)/F_sl. By (d), ẋF_fr − Ṡ < 0 exactly when
    |ẋ| > s(ẋ) w² / (σ1 (w − 1) − σ2) (with w > 1 + σ2/σ1). For |ẋ| ≫ ẋ_s, s = F_sl, and over the
    admissible w ≤ F_st/F_sl the threshold F_sl w²/(σ1(w − 1) − σ2) is smallest at w = F_st/F_sl
    (it decreases up to w = 2(1 + σ2/σ1) = 2 > 11/9). For Ch. 5 values with σ2 = 0 it is
    900 (11/9)² / (400 · 2/9) = 15.125 m/s — SPEC's "≈ 15 m/s" is right. The bad state is
    z = F_st/σ0 (the edge of the invariant set) at ẋ just above 15.125 m/s."""
    p = {**CH5, "sigma2": 0.0}
    assert not is_passive(p)
    w = p["f_st"] / p["f_sl"]
    bound = p["f_sl"] * w**2 / (p["sigma1"] * (w - 1.0) - p["sigma2"])
    assert bound == pytest.approx(15.125, rel=1e-12)
    zmax = p["f_st"] / p["sigma0"]
    for sign in (1.0, -1.0):
        above, below = sign * 1.001 * bound, sign * 0.999 * bound
        assert sign * p["sigma0"] * (sign * zmax) / float(stribeck(p, above)) == pytest.approx(w, rel=1e-15)
        assert supply_minus_storage_rate(p, above, sign * zmax)[0] < 0.0  # ẋ F_fr < Ṡ
        assert supply_minus_storage_rate(p, below, sign * zmax)[0] > 0.0  # same w, below the bound
        # below the bound the inequality holds at every admissible z (every w)
        for z in np.linspace(-zmax, zmax, 201):
            lhs, scale = supply_minus_storage_rate(p, below, float(z))
            assert lhs >= -1e-12 * scale
    # the same state is fine for the thesis's σ2 = 200 (condition satisfied)
    assert supply_minus_storage_rate(CH5, 1.001 * bound, zmax)[0] > 0.0
    # and for slower speeds with the violating set there is no admissible bad state at all
    for speed in (0.01, 1.0, 10.0, 15.0):
        for z in np.linspace(-zmax, zmax, 101):
            lhs, scale = supply_minus_storage_rate(p, speed, float(z))
            assert lhs >= -1e-12 * scale


# ---------------------------------------------------------------- bindings


@pytest.mark.parametrize("key", ["sigma0", "sigma1", "sigma2", "f_st", "f_sl", "v_s"])
def test_bad_parameters_raise_value_error_naming_the_key(key: str) -> None:
    missing = {k: v for k, v in CH5.items() if k != key}
    with pytest.raises(ValueError, match=key):
        _core.lugre_eval(missing, 0.1, 0.0)
    negative = {**CH5, key: -1.0}
    with pytest.raises(ValueError, match=key):
        _core.lugre_response(negative, 0.0, 1e-3, np.zeros(3))
    with pytest.raises(ValueError, match=key):
        _core.lugre_eval({**CH5, key: "abc"}, 0.1, 0.0)


def test_binding_arguments() -> None:
    with pytest.raises(ValueError, match="sigma_0"):
        _core.lugre_eval({**CH5, "sigma_0": 1.0}, 0.1, 0.0)
    with pytest.raises(ValueError, match="dt"):
        _core.lugre_response(CH5, 0.0, 0.0, np.zeros(3))
    with pytest.raises(ValueError):
        _core.lugre_response(CH5, 0.0, 1e-3, np.array([0.0, np.nan]))
    z, f = _core.lugre_response(CH5, 1e-3, 1e-3, np.zeros(0))
    assert z.shape == f.shape == (0,)
    # non-contiguous input and F_fr consistent with lugre_eval at every sample
    v = np.linspace(-0.1, 0.1, 41)[::2]
    z, f = _core.lugre_response(CH5, 0.0, 1e-3, v)
    for vk, zk, fk in zip(v, z, f):
        assert fk == _core.lugre_eval(CH5, float(vk), float(zk))[0]
    f0, zd0 = _core.lugre_eval(CH5, 0.0, 1e-3)
    assert (f0, zd0) == (200.0, 0.0)
