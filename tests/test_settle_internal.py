"""Regression tests of the internal-force decomposition, the initial-estimate region and the projection runs
(python/cohydra/report/settle_internal.py; report sections on R11/R13 and R9b)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cohydra.report import analysis, model
from cohydra.report import settle_internal as si
from cohydra.report import settle_internal_runs as sir
from cohydra.scenario import load_scenario, run

EXACT = {k.split(".", 1)[1]: v for k, v in sir.EXACT.items()}


def _parts(sid: str, **kw: object) -> dict[str, np.ndarray]:
    return sir.decompose(run(sid, progress=False, **kw))


@pytest.mark.parametrize("sid", ["R11", "R13"])
def test_parts_add_up_to_the_measured_internal_force(sid: str) -> None:
    p = _parts(sid)
    scale = max(float(np.max(np.abs(p["measured"]))), 1.0)
    # (6.86)/(7.55) at rest: all three components, 0.5 % of the largest (DSC's filter leaves ~1e-4 relative)
    assert np.max(np.abs(p["residual"])) < 5e-3 * scale
    # the shipped 1.5x friction start: the σ̂0 error's internal part opposes the arms' weight's in f_x
    assert p["geometry"][0] < 0.0 < p["sigma0"][0]
    assert abs(p["sigma0"][0]) > abs(p["bristle"][0])


@pytest.mark.parametrize("sid", ["R11", "R13"])
def test_exact_estimates_leave_only_the_arms_weight(sid: str) -> None:
    p = _parts(sid, **EXACT)
    p0 = _parts(sid, **EXACT, k_int=0.0)
    np.testing.assert_allclose(p["measured"], p["geometry"], atol=1e-2)
    np.testing.assert_allclose(p0["measured"], p0["geometry"], atol=1e-1)
    # 1 + K_int = 4 exactly (to the rest assumption)
    assert p0["measured"][0] / p["measured"][0] == pytest.approx(4.0, rel=1e-3)
    # the arms' weight term of the end pose, computed statically: the thesis's R5 value (≈ 40 N) without feedback
    ref = load_scenario(sid).to_dict()["reference"]
    end = (np.asarray(ref["start"]) + np.asarray(ref["delta"])).tolist()
    static = analysis.static_arm_internal(load_scenario(sid).plant_config, end)
    np.testing.assert_allclose(p0["geometry"], static, atol=1e-3)
    assert model.compare(static[0], sir.THESIS_F_INT_N) == model.MATCHES
    assert model.compare(p["measured"][0], sir.THESIS_F_INT_N) == model.DIFFERS


def test_theta_has_no_direct_share() -> None:
    exact = _parts("R13", **EXACT)
    held = _parts("R13", **{**EXACT, "theta_hat0_scale_robot": 1.5, "theta_hat0_scale_object": 0.5,
                            "phi_hat0_scale": 0.5})
    # the same arms' weight term: only the (small) steady position error of the held model moves the pose
    np.testing.assert_allclose(held["geometry"], exact["geometry"], atol=1e-3)
    np.testing.assert_allclose(held["sigma0"], 0.0, atol=1e-9)  # σ̂0 = σ0 held
    # what θ̂ changes goes through the bristle state only
    np.testing.assert_allclose(held["measured"] - exact["measured"], held["bristle"] - exact["bristle"], atol=2e-2)
    assert abs(held["measured"][0] - exact["measured"][0]) > 1.0


@pytest.mark.parametrize("sid", ["R11", "R13"])
def test_under_estimated_friction_start_gives_the_thesis_40_newton(sid: str) -> None:
    low = run(sid, progress=False, friction_hat0_scale=0.5).metrics
    shipped = run(sid, progress=False).metrics
    assert not low.get("stopped")
    assert model.compare(low["steady_internal_force_N"][0], sir.THESIS_F_INT_N) == model.MATCHES
    assert model.compare(shipped["steady_internal_force_N"][0], sir.THESIS_F_INT_N) == model.DIFFERS
    assert low["steady_internal_force_N"][0] < 0.0 < shipped["steady_internal_force_N"][0]


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(min_value=0.5, max_value=1.5))
def test_dsc_completes_and_decomposes_at_any_friction_start(scale: float) -> None:
    res = run("R13", progress=False, friction_hat0_scale=scale)
    assert not res.metrics.get("stopped")
    p = sir.decompose(res)
    assert np.max(np.abs(p["residual"])) < 0.05
    # linear in the start between the grid's ends (−32.2 N at 0.5, 9.9 N at 1.5 measured): monotone bracket
    assert -40.0 < p["measured"][0] < 15.0


def test_six_two_needs_no_one_and_a_half_start() -> None:
    for sid, scale in (("R10", 0.9), ("R11", 0.5), ("R12", 0.5)):
        m = run(sid, progress=False, friction_hat0_scale=scale).metrics
        assert not m.get("stopped"), (sid, scale)
    # the exact start tracks best on the ptp
    e1 = run("R10", progress=False, friction_hat0_scale=1.0).metrics["error"]["max_position_error_mm"]
    e15 = run("R10", progress=False).metrics["error"]["max_position_error_mm"]
    assert e1 < 0.2 * e15


def test_projection_on_r9_and_r9b() -> None:
    r9 = sir.summarize(run("R9", progress=False, projection=True))
    r9b = sir.summarize(run("R9b", progress=False, projection=True))
    long = sir.summarize(run("R9b", progress=False, projection=True, duration=sir.R9B_LONG_S))
    plain = run("R9", progress=False).metrics["stopped"]["t"]
    assert r9["stopped"] and "positive definite" in r9["stopped"]["reason"]
    assert r9["t_end"] > plain  # the projection delays R9's stop
    assert sir.finished(r9b) and sir.finished(long)
    v = si.r9b_verdict({"R9_proj": r9, "R9b_proj": r9b, "R9b_proj_long": long})
    assert v["smaller"] and v["f9b"] < 0.2 * v["f9"]
    assert not v["steady_large"]  # the thesis's 'large steady-state error' is not reproduced
    assert v["peak"] > 10.0 and v["final"] < 0.01


def test_projection_does_not_touch_r11() -> None:
    # With the projection the loop is integrated period by period, clamped at every sample; without it
    # the explicit pair steps freely with dense output (Controller::clamps_state), so the two runs agree
    # to the integration accuracy, not bit for bit (measured: max error 2.3e-9 relative, steady internal
    # force 2.3e-5 of its norm). The bounds are 100× that: an active clamp would move them by far more.
    a = run("R11", progress=False).metrics
    b = run("R11", progress=False, projection=True).metrics
    assert b["error"]["max_position_error_mm"] == pytest.approx(a["error"]["max_position_error_mm"], rel=1e-6)
    fa, fb = np.asarray(a["steady_internal_force_N"]), np.asarray(b["steady_internal_force_N"])
    assert np.max(np.abs(fa - fb)) < 2.3e-3 * np.linalg.norm(fa)


def test_guarded_run_matches_a_direct_run() -> None:
    got = sir.guarded_run("R13", {"simulation.duration": 1.0})
    direct = sir.summarize(run("R13", progress=False, duration=1.0))
    assert sir.finished(got)
    assert got["max_error_mm"] == direct["max_error_mm"]
    assert got["f_int_end"] == direct["f_int_end"]
    assert sir.outcome({"stalled": 1.6}).startswith("integrator stalled")


def test_explains_names_the_section_headings() -> None:
    ex = si.explains()
    assert ex["R11"] == ex["R13"] == si.HEADING_INTERNAL
    assert ex["R9b"] == si.HEADING_ESTIMATES


def test_sections_render_from_a_reduced_study(tmp_path) -> None:
    from types import SimpleNamespace

    reg = si.region(sids=("R10", "R11", "R13"), scales=(0.5, 1.5))
    e = {"causes": si.cause_runs(), "region": reg, "theta_region": si.theta_region(("R11", "R13"), (0.5, 1.5)),
         "projection": si.projection_runs(("R9", "R9b", "R11"), low_scales=()), "pose_scan": si.pose_scan(
             ys=(-0.5, -0.25, 0.0)), "stall": si.stall_probe(reg), "wall": 0.0}
    low = reg["R10"][0]  # σ̂(0)/σ = 0.5: 6.2 without feedback fails; rerun with RK4 if dopri5 stalled
    assert not sir.finished(low)
    end = low.get("rk4", low)
    assert end["stopped"] and "positive definite" in end["stopped"]["reason"]
    ctx = SimpleNamespace(extra={"internal": e}, figures=False)
    lines = si.md(ctx)
    text = "\n".join(lines)
    headings = [ln[3:] for ln in lines if ln.startswith("## ")]
    assert headings == [si.HEADING_INTERNAL, si.HEADING_ESTIMATES]
    assert set(si.explains().values()) <= set(headings)
    assert "nan" not in text and "n/a" not in text.split("### Which reading")[1].split("###")[0]
    # the 6.2 / DSC readings table has one row per reading
    assert text.count("| steady, K_int") == 6
