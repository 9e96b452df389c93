"""The dry-friction channels of a LuGre run (``xdot_piston``, ``F_fc``, ``F_fc_hat``) against the plant.

``F_fc`` = σ0 z − σ1 (|ẋ|/g(ẋ)) z is recorded by the core (``LuGre::dry_part``) from the bristle
states, next to the plant's friction force ``F_fr`` (``Friction::eval``). With ż = ẋ − (|ẋ|/g) z the
plant has F_fr = σ0 z + σ1 ż + σ2 ẋ = F_fc + (σ1 + σ2) ẋ, so the identity checks the two routes, g
and the sign conventions against each other. The piston speed is checked
on its own (an independent route through the object Jacobians, and finite differences of the
piston positions), so that the identity is not a tautology of one shared speed.
"""

from __future__ import annotations

import cohydra
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from cohydra.report import analysis
from cohydra._metrics import true_friction, true_theta


@pytest.fixture(scope="module")
def r13():
    return cohydra.run("R13", progress=False)


def test_f_fr_equals_f_fc_plus_viscous_part(r13) -> None:
    f = true_friction(r13.config)
    fr, fc, v = r13["F_fr"], r13["F_fc"], r13["xdot_piston"]
    assert fc.shape == fr.shape == v.shape == (len(r13), 6)
    # the run must exercise the identity: sliding speeds well above ẋ_s and dry friction of the F_sl size
    assert np.max(np.abs(v)) > 20 * r13.config["friction"]["v_s"]
    assert np.max(np.abs(fc)) > 0.5 * r13.config["friction"]["f_sl"]
    # F_fr = F_fc + (σ1 + σ2) ẋ: exact up to round-off of forces of ~1e3 N (1e-9 relative)
    np.testing.assert_allclose(fr, fc + f["sigma12"][None, :] * v, rtol=0, atol=1e-6)


def test_identity_detects_a_wrong_friction_model(r13) -> None:
    # The same identity with a perturbed Stribeck curve (F_sl off by 10 %) or σ1 off by 10 % must fail,
    # by far more than the 1e-6 N tolerance above (the term σ1 (|ẋ|/g) z is ≈ σ1 |ẋ| ≈ 40 N while sliding).
    # (F_st alone is not a useful probe: it only matters below ẋ_s, where |ẋ| z/g is tiny, measured 0.03 N.)
    fr, v = r13["F_fr"], r13["xdot_piston"]
    s12 = true_friction(r13.config)["sigma12"][None, :]
    for change in ({"friction.f_sl": 1.1 * r13.config["friction"]["f_sl"]},
                   {"friction.sigma1": 1.1 * r13.config["friction"]["sigma1"]}):
        wrong = cohydra.Plant(r13.config.with_changes(change))
        rows = range(0, len(r13), 7)
        fc = np.array([wrong.outputs(r13["state"][k])["F_fc"] for k in rows])
        assert np.max(np.abs(fr[rows] - fc - s12 * v[rows])) > 1.0


def test_piston_speed_by_two_independent_routes() -> None:
    res = cohydra.run("R13", progress=False, record_every=1, duration=1.5)
    plant = cohydra.Plant(res.config)
    v = res["xdot_piston"]
    # (1) ẋ = J̄ q̇ with q̇_i = A_i Ẋ from the object Jacobians (not from the plant's piston-speed output)
    for k in range(0, len(res), 97):
        s = res["state"][k]
        A = analysis.object_jacobians(plant, s)
        qdot = np.einsum("ijk,k->ij", A, res["Xdot"][k]).ravel()
        np.testing.assert_allclose(plant.outputs(s)["Jbar"] * qdot, v[k], rtol=1e-8, atol=1e-10)
    # (2) central differences of the recorded piston positions (1 ms grid): O(h²) ≈ 1e-5 m/s here
    t, x = res.t, res["x_piston"]
    fd = (x[2:] - x[:-2]) / (t[2:] - t[:-2])[:, None]
    assert np.max(np.abs(fd - v[1:-1])) < 2e-3 * np.max(np.abs(v))


def test_f_fc_hat_from_the_controller_states(r13) -> None:
    # F̂_fc = σ̂0 ẑ0 − σ̂1 (|ẋ|/g) ẑ1 (6.11) recomputed here from the raw xc columns by name.
    names = r13.xc_names
    col = {n: i for i, n in enumerate(names)}
    xc, v, c = r13["xc"], r13["xdot_piston"], 1
    f = r13.config["friction"]
    s0 = f["sigma0"]
    s = f["f_sl"] + (f["f_st"] - f["f_sl"]) * np.exp(-((v[:, c] / f["v_s"]) ** 2))  # (2.33a), written out here
    rate = np.abs(v[:, c]) * s0 / s
    est = xc[:, col[f"sigma0_hat[{c}]"]] * xc[:, col[f"z0_hat[{c}]"]] \
        - xc[:, col[f"sigma1_hat[{c}]"]] * rate * xc[:, col[f"z1_hat[{c}]"]]
    np.testing.assert_allclose(r13["F_fc_hat"][:, c], est, rtol=1e-12, atol=1e-9)
    # the estimate follows the true dry friction in shape (thesis Fig. 7.7); measured correlation 0.9999
    assert np.corrcoef(r13["F_fc"][:, c], r13["F_fc_hat"][:, c])[0, 1] > 0.99


def test_true_theta_learns_sigma12(r13) -> None:
    th = r13["theta_hat"]
    truth = true_theta(r13.config, sigma12=True)
    assert th.shape[1] == truth.size == 24  # 8 per robot, m_o, I_o, then σ12 per cylinder
    np.testing.assert_allclose(truth[18:], 600.0)  # σ1 + σ2 = 400 + 200 N s/m
    m = r13.metrics
    assert len(m["theta_hat_ratio_final"]) == 24
    # σ̂12(0) = 1.5 σ12 (friction_hat0_scale): the ratio metric starts there
    np.testing.assert_allclose(th[0, 18:] / truth[18:], 1.5, rtol=1e-12)
    np.testing.assert_allclose(m["sigma12_hat_ratio_final"], th[-1, 18:] / 600.0, rtol=1e-12)
    np.testing.assert_allclose(m["sigma0_hat_ratio_final"], r13["sigma0_hat"][-1] / 2e5, rtol=1e-12)
    np.testing.assert_allclose(m["sigma1_hat_ratio_final"], r13["sigma1_hat"][-1] / 400.0, rtol=1e-12)


def test_no_friction_channels_without_lugre() -> None:
    res = cohydra.run("R5", progress=False, duration=0.2)
    assert "F_fc" not in res and "F_fc_hat" not in res
    assert "friction_estimate" not in res.metrics


def _numpy_friction_estimate(f: np.ndarray, fh: np.ndarray) -> dict[str, list[float]]:
    """The dry-friction estimate statistics as NumPy computes them over the whole arrays (the oracle
    the core's ``friction_estimate.*`` metrics are checked against)."""
    rms = np.sqrt(np.mean(f**2, axis=0))
    err = np.sqrt(np.mean((fh - f) ** 2, axis=0))
    corr = [np.corrcoef(f[:, c], fh[:, c])[0, 1] if np.ptp(f[:, c]) > 0 and np.ptp(fh[:, c]) > 0 else np.nan
            for c in range(f.shape[1])]
    return {"rms_F_fc_N": list(rms), "rms_error_N": list(err), "relative_rms_error": list(err / rms),
            "correlation": corr}


def _core_friction_estimate(f: np.ndarray, fh: np.ndarray) -> dict[str, list[float]]:
    """The core's statistics of F̂_fc against F_fc (single-run mode, from the arrays)."""
    from cohydra import _native
    from cohydra._metrics import friction_estimate_of

    n = f.shape[0]
    t = np.arange(n, dtype=np.float64)
    flat = lambda a: np.ascontiguousarray(a, dtype=np.float64).ravel()  # noqa: E731
    raw = _native.ext.run_metrics(t, np.zeros(3 * n), np.empty(0), np.empty(0), np.empty(0), np.empty(0),
                                  np.empty(0), 10.0, [], float("nan"), flat(f), flat(fh))
    out = friction_estimate_of(dict(raw))
    assert out is not None
    return out


def test_friction_estimate_metrics_of_a_run_are_numpys(r13) -> None:
    """R13's ``friction_estimate`` (computed by the core as the run was recorded) against NumPy over the
    recorded F_fc and F̂_fc channels."""
    want = _numpy_friction_estimate(r13["F_fc"], r13["F_fc_hat"])
    got = r13.metrics["friction_estimate"]
    assert set(got) == set(want)
    for key in want:
        np.testing.assert_allclose(got[key], want[key], rtol=1e-12, err_msg=key)
    # the estimate follows F_fc in this run (thesis Fig. 7.7): correlations near 1 on every cylinder
    assert min(got["correlation"]) > 0.95


def test_a_monte_carlo_sample_streams_the_friction_estimate_of_the_run(r13) -> None:
    """The batch folds F̂_fc against F_fc sample by sample (running sums, no channels kept); the row of
    a sample that is the nominal run equals the single run's two-pass values to rounding."""
    mass = float(r13.config["object"]["mass"])
    study = cohydra.montecarlo("R13", cases=[{"plant.object.mass": mass}], seed=1, progress=False)
    row = study.table.iloc[0]
    m = r13.metrics["friction_estimate"]
    for stat in ("rms_F_fc_N", "rms_error_N", "relative_rms_error", "correlation"):
        got = [row[f"friction_estimate.{stat}.{k}"] for k in range(6)]
        np.testing.assert_allclose(got, m[stat], rtol=1e-9, err_msg=stat)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 200), constant=st.integers(-1, 2))
def test_friction_estimate_correlation_is_pearsons(seed: int, n: int, constant: int) -> None:
    """The core's ``friction_estimate`` (from arrays) equals NumPy's statistics column by column: the
    correlation ``np.corrcoef``'s, NaN for a constant column (an independent computation)."""
    rng = np.random.default_rng(seed)
    f = rng.normal(size=(n, 3)) * rng.uniform(0.1, 1e3, size=3)
    fh = 0.6 * f + rng.normal(size=(n, 3)) * rng.uniform(0.1, 1e3, size=3)
    if constant >= 0:
        fh[:, constant] = 4.0
    core = _core_friction_estimate(f, fh)
    want = _numpy_friction_estimate(f, fh)
    for key in ("rms_F_fc_N", "rms_error_N", "relative_rms_error"):
        np.testing.assert_allclose(core[key], want[key], rtol=1e-12, err_msg=key)
    got = np.array(core["correlation"])
    for c in range(3):
        if c == constant:
            assert np.isnan(got[c])
        else:
            assert got[c] == pytest.approx(np.corrcoef(f[:, c], fh[:, c])[0, 1], abs=1e-12)
