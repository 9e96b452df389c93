# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""Conventions and missing pieces: the error sign, the control signals with friction, the tanh form
(6.87) against the thesis form, and the DSC gain conditions (7.41), (7.60)–(7.61).

* The error channel ``e`` is the thesis's e = X − X^d (7.1); :func:`sign_check` verifies it on a run.
* R7 (Figs 5.2 against 3.3): the thesis finds the control signals with friction "slightly higher" than
  without. :func:`friction_signal_runs` switches the friction off at fixed gains, at R7's and at R1's.
* §6.3: "|ẋ_r| replaced with ẋ_r tanh(ẋ_r/ε) … no significant differences". :func:`tanh_runs` runs R10 and
  R12 with the tanh form over ε (K_ds = 0: the one changed factor), and the complete (6.87) variant
  (K_d → K_d + K_ds) against the thesis form with the same K_d + K_ds; :func:`tanh_verdict` applies
  :data:`SIGNIFICANT` to every metric.
* (7.41) and (7.60)–(7.61): :func:`gain_conditions` evaluates them for the shipped gains of R13, R15 and
  R16 with σ̄(J_a) over the run and a lower estimate of C3 = max γ_F from the run's F̄.

Report interface: :func:`prepare`, :func:`md`, :func:`explains`; the analysis functions are public for
``tests/test_settle_conventions.py``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..plant import Plant
from ..result import SimResult
from ..scenario import Scenario, load_scenario, run
from .format import table_section
from .model import REL_MATCH

__all__ = ["AFTER_START", "EPS_GRID", "HEADING", "K_DS", "SIGNIFICANT", "explains", "friction_signal_runs",
           "gain_conditions", "observer_study", "GAMMA_Z1_GRID", "GAMMA_SAMPLE_FRACTION",
           "adaptation_constants",
           "ja_sigma_max", "md", "prepare", "radius_lower_bound", "run_summary", "sign_check", "tanh_runs",
           "tanh_verdict"]

#: The ``## `` heading of the report section.
HEADING = "Conventions: error sign, control signals with friction, the tanh form (6.87), DSC gain conditions"
#: A metric differs *significantly* when its relative difference exceeds this (the report's matching tolerance).
SIGNIFICANT = REL_MATCH
#: ε of ẋ_r tanh(ẋ_r/ε) (m/s): the thesis prints none; a decade either side of ẋ_s/2 = 1e-3 m/s.
EPS_GRID: tuple[float, ...] = (1e-4, 1e-3, 1e-2)
#: K_ds of (6.87) (N s/m, object space) for the complete variant; unprinted, 1/7 of §6.3's K_d = 700.
K_DS = 100.0
#: The measured ‖s‖, ‖F̃‖, ‖F̃^d‖ are taken after this time (s): F^d(0) = F̄(0) starts far from the plant's forces.
AFTER_START = 1.0
#: Samples enter the γ estimates only where ‖s‖ (or ‖F̃‖) is at least this fraction of its maximum (0/0 otherwise).
GAMMA_SAMPLE_FRACTION = 0.1
#: The metrics compared (key → label).
METRICS: dict[str, str] = {"max_e": "max |e| (mm)", "rms_e": "RMS |e| (mm)", "max_fint": "max |F_int,x| (N)",
                           "peak_u": "peak |u| (V)"}


# =========================================================================== error sign


def sign_check(res: SimResult) -> float:
    """max |e − (X − X^d)| over the run (m): zero when the channel has the thesis's sign (7.1)."""
    return float(np.max(np.abs(np.asarray(res["e"]) - (np.asarray(res["X"]) - np.asarray(res["X_d"])))))


# =========================================================================== summaries


def run_summary(res: SimResult) -> dict[str, Any]:
    """Max and RMS position error |e| (mm), max |F_int,x| (N), peak |u| (V), saturated time (s), end time (s)
    and the stop reason (None for a completed run)."""
    e = np.hypot(res["e"][:, 0], res["e"][:, 1]) * 1e3
    m = res.metrics
    stopped = res.info.get("stopped")
    return {"max_e": float(e.max()), "rms_e": float(np.sqrt(np.mean(e**2))),
            "max_fint": float(np.max(np.abs(res["F_int"][:, 0]))), "peak_u": float(m["peak_abs_u"]),
            "sat": float(m["saturation_time"]), "t_end": float(res.t[-1]),
            "stopped": stopped.get("reason") if isinstance(stopped, dict) else None}


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b) if b != 0.0 else (0.0 if a == 0.0 else math.inf)


# =========================================================================== R7: control signals with friction


#: What the control-signal comparison runs (the paragraph before its table).
_SIGNALS_INTRO = ("The thesis: with friction the control signals are \"slightly higher than the control signals when "
                  "there is no actuator friction (see Figure 3.3), which is expected\" — a comparison across two runs "
                  "whose gains differ (\"the best performing gains\", unprinted). Here the friction alone is switched "
                  "off (`plant.changes.friction.model = \"none\"`) at fixed gains, R7's and R1's, over R7's duration; "
                  "robot 1's three cylinders.")


def _u_stats(res: SimResult) -> dict[str, float]:
    u = np.abs(np.asarray(res["u"])[:, :3])
    return {"peak_u": float(u.max()), "rms_u": float(np.sqrt(np.mean(u**2))),
            "sat": float(res.metrics["saturation_time"]),
            "final_mm": float(res.metrics["steady_state"]["position_error_mm"])}


def friction_signal_runs(r7: SimResult | None = None) -> dict[str, dict[str, Any]]:
    """Robot 1's control signals (peak and RMS |u| over its three cylinders, V) with and without friction at
    fixed gains: R7's retuned gains and R1's, both over R7's duration. Keys ``R7 gains`` / ``R1 gains``, each
    with ``friction`` and ``none`` (:func:`_u_stats`) and the gains."""
    base = load_scenario("R7")
    r1 = load_scenario("R1").to_dict()["controller"]
    out: dict[str, dict[str, Any]] = {}
    for label, gains in (("R7 gains", {}), ("R1 gains", {"controller.k_p": r1["k_p"], "controller.k_i": r1["k_i"]})):
        sc = base.with_changes(gains)
        with_f = r7 if (r7 is not None and not gains) else run(sc, progress=False)
        without = run(sc.with_changes({"plant.changes.friction.model": "none"}), progress=False)
        c = sc.to_dict()["controller"]
        out[label] = {"friction": _u_stats(with_f), "none": _u_stats(without), "k_p": c["k_p"], "k_i": c["k_i"]}
    return out


# =========================================================================== rig friction-state observers


#: Γ_z1 values of the observer study on R16 (Table 8.1: 1).
GAMMA_Z1_GRID: tuple[float, ...] = (1.0, 10.0, 100.0)
#: What the observer study shows and why (the paragraph before its table).
_OBSERVERS_INTRO = ("The new `friction_states` figure of R16 shows ẑ1 far from the plant's bristle state z, while ẑ0's "
                    "error stays of the size of z itself. By (7.24) ẑ1's error is driven by (|ẋ|/g) Γ_z1⁻¹ J_aᵀ s: "
                    "with Table 8.1's Γ_z1 = 1 every m/s of s injects a metre-scale bristle error. Changing Γ_z1 "
                    "alone on R16:")


def _observer_stats(res: SimResult) -> dict[str, float]:
    z = np.asarray(res["z"])[:, 0]
    return {"max_z": float(np.max(np.abs(z))),
            "z0_err": float(np.max(np.abs(np.asarray(res["z0_hat"])[:, 0] - z))),
            "z1_err": float(np.max(np.abs(np.asarray(res["z1_hat"])[:, 0] - z))),
            "max_ffc_hat": float(np.max(np.abs(np.asarray(res["F_fc_hat"])[:, 0]))),
            "max_ffc": float(np.max(np.abs(np.asarray(res["F_fc"])[:, 0]))),
            "max_e": float(np.max(np.abs(np.asarray(res["e"])[:, 0])) * 1e3)}


def observer_study(r16: SimResult | None = None, grid: Sequence[float] = GAMMA_Z1_GRID,
                   duration: float | None = None) -> dict[float, dict[str, float]]:
    """Actuator 1's bristle observers on R16 over Γ_z1 (one factor): max |z| (m), max |ẑ0 − z|, max |ẑ1 − z|
    (m), max |F̂_fc| and max |F_fc| (N), max |e| (mm). By (7.24) ẑ1 is driven by (|ẋ|/g) Γ_z1⁻¹ J_aᵀ s, so
    its error should scale with 1/Γ_z1. ``r16`` (the shipped run) is reused for Γ_z1 = 1; ``duration``
    shortens the runs (tests)."""
    extra: dict[str, Any] = {} if duration is None else {"duration": duration}
    out = {}
    for g in grid:
        res = r16 if (r16 is not None and g == 1.0) else run(
            load_scenario("R16").with_changes({"controller.gamma_z1": [g]}), progress=False, **extra)
        out[g] = _observer_stats(res)
    return out


# =========================================================================== tanh form (6.87)


def _tanh(sc: Scenario, eps: float, k_ds: float) -> Scenario:
    return sc.with_changes({"controller.abs_form": {"type": "tanh", "eps": eps, "k_ds": k_ds}})


def tanh_runs(sid: str, base: SimResult | None = None, eps_grid: Sequence[float] = EPS_GRID,
              k_ds: float = K_DS) -> dict[str, Any]:
    """The thesis form and the tanh form of ``sid`` (a 6.2 friction_tracking scenario).

    ``thesis``: the shipped run; ``tanh``: ε → summary with K_ds = 0 (only |ẋ_r| changed);
    ``kd_plus``: the thesis form with K_d + K_ds; ``tanh_kds``: (6.87) complete, ε = 1e-3 with K_ds
    (compared with ``kd_plus``: only |ẋ_r| differs).
    """
    sc = load_scenario(sid)
    k_d = [float(v) for v in sc.to_dict()["controller"]["k_d"]]
    thesis = base if base is not None else run(sc, progress=False)
    return {
        "sid": sid, "k_d": k_d, "k_ds": k_ds, "eps_kds": 1e-3,
        "thesis": run_summary(thesis),
        "tanh": {eps: run_summary(run(_tanh(sc, eps, 0.0), progress=False)) for eps in eps_grid},
        "kd_plus": run_summary(run(sc.with_changes({"controller.k_d": [v + k_ds for v in k_d]}), progress=False)),
        "tanh_kds": run_summary(run(_tanh(sc, 1e-3, k_ds), progress=False)),
    }


def tanh_verdict(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Relative differences of ``a`` against the reference ``b`` for every metric of :data:`METRICS`, the
    largest one, and ``significant`` (a run that stopped early, or any difference above :data:`SIGNIFICANT`)."""
    rel = {k: _rel(a[k], b[k]) for k in METRICS}
    worst = max(rel, key=lambda k: rel[k])
    incomplete = a["stopped"] is not None or b["stopped"] is not None
    return {"rel": rel, "worst": worst, "max_rel": rel[worst], "significant": incomplete or rel[worst] > SIGNIFICANT}


# =========================================================================== DSC gain conditions


def ja_sigma_max(res: SimResult, stride: int = 10) -> tuple[float, float]:
    """(max, min) over the run of σ̄(J_a), the largest singular value of J_a = EᵀWJ⁻ᵀJ̄.

    Planar: J_aᵀ maps Ẋ to the piston speeds ((6.37)); its column k is the plant's ``xdot_piston`` at
    Ẋ = e_k. Rig: J_a = (d₁, d₂) with the actuators' directions (the controller's rigid line model)."""
    if getattr(res, "is_rig", False):
        d = np.array([float(a["direction"]) for a in res.config["actuators"]])
        s = float(np.linalg.norm(d))
        return s, s
    plant = Plant(res.config)
    vel = plant.layout["Xdot"]
    vals = []
    for k in range(0, len(res), stride):
        cols = []
        for j in range(3):
            probe = np.array(res["state"][k], dtype=np.float64)
            probe[vel] = 0.0
            probe[vel[j]] = 1.0
            cols.append(np.asarray(plant.outputs(probe)["xdot_piston"], dtype=np.float64))
        vals.append(float(np.linalg.svd(np.stack(cols, axis=-1), compute_uv=False)[0]))
    return max(vals), min(vals)


def radius_lower_bound(margin_kd: float, kf_gf: float, a: float, c3: float, c1: float = 0.0,
                       c2: float = 0.0) -> float:
    """A lower bound on the radius √(ε/η) of the set outside which (7.40) gives V̇₂ ≤ 0.

    η = min(m₁ − C1²/4ε1, m₂ − C2²/4ε2, m₃ − C3²/4ε3) with m₁ = K_d − σ̄/2 (``margin_kd``), m₂ = K_FΓ_F
    (``kf_gf``), m₃ = Γ_F/τ0 − σ̄/2 (``a``), and ε = ε1 + ε2 + ε3. For a target η < min mᵢ the smallest
    admissible εᵢ is bᵢ/(mᵢ − η), bᵢ = Cᵢ²/4, so √(ε/η) ≥ √(min over η of Σ bᵢ/(mᵢ − η) / η), minimized on a
    fine grid of η. C1, C2 default to 0, their smallest possible value. NaN when a condition fails."""
    m = np.array([margin_kd, kf_gf, a], dtype=np.float64)
    b = np.array([c1, c2, c3], dtype=np.float64) ** 2 / 4.0
    if np.min(m) <= 0.0:
        return math.nan
    if not np.any(b > 0.0):
        return 0.0
    eta = np.min(m) * np.concatenate([np.geomspace(1e-9, 0.5, 20001), 1.0 - np.geomspace(0.5, 1e-9, 20001)])
    total = np.sum(b[:, None] / (m[:, None] - eta[None, :]), axis=0)
    return float(math.sqrt(np.min(total / eta)))


def _weights(w: Sequence[float], n: int) -> np.ndarray:
    """A weight list broadcast to ``n`` entries (one value for all, or a pattern that tiles)."""
    v = np.asarray(w, dtype=np.float64).ravel()
    return np.resize(v, n) if n % v.size == 0 else np.full(n, v[0])


def adaptation_constants(res: SimResult, s: np.ndarray, f_tilde: np.ndarray, late: np.ndarray) -> dict[str, Any]:
    """Lower estimates of C1 = max θ_Mγ_θ + max σ0_Mγ_σ0 + max σ1_Mγ_σ1 and C2 = max φ_Mγ_φ (7.38) from a
    planar DSC run with ideal measurements (so the controller's s and F̃ are the recorded ones).

    The update laws are μ̂' = Proj(w_μ Y_μ), so inside the bounds Y_μ = μ̂'/w_μ (numerical derivative of the
    recorded estimate, entry by entry), and γ_μ ≥ ‖Y_μ‖/‖s‖ (θ, σ0, σ1; (7.19), (7.21)–(7.22)) or ‖Y_φ‖/‖F̃‖
    ((7.29)). μ_M = ‖μ_U − μ_L‖ from the projection bounds (bound_lower_scale … bound_upper_scale × the
    nominal). Samples with ‖s‖ or ‖F̃‖ below 10 % of its maximum after the start are left out (0/0); an
    estimate held at its bound contributes 0: both keep these lower estimates."""
    from .._metrics import true_friction, true_phi, true_theta

    c = res.scenario.to_dict()["controller"]
    nominal = res.scenario.nominal_config or res.config
    lo, hi = float(c.get("bound_lower_scale", 0.1)), float(c.get("bound_upper_scale", 10.0))
    span = hi - lo
    t = np.asarray(res.t)
    th = np.asarray(res["theta_hat"])
    n_c = np.asarray(res["F_d"]).shape[1]
    n_rob = th.shape[1] - 2 - n_c
    w_th = np.concatenate([_weights(c["w_theta_robot"], n_rob), _weights(c["w_theta_object"], 2),
                           _weights(c["w_theta_sigma12"], n_c)])
    fr = true_friction(nominal)
    spans = {"theta": span * float(np.linalg.norm(true_theta(nominal, sigma12=True))),
             "sigma0": span * float(np.linalg.norm(fr["sigma0"])), "sigma1": span * float(np.linalg.norm(fr["sigma1"])),
             "phi": span * float(np.linalg.norm(true_phi(nominal)))}
    ns, nf = np.linalg.norm(s, axis=1), np.linalg.norm(f_tilde, axis=1)
    use_s = late & (ns >= GAMMA_SAMPLE_FRACTION * np.max(ns[late]))
    use_f = late & (nf >= GAMMA_SAMPLE_FRACTION * np.max(nf[late]))

    def gamma(ch: str, w: np.ndarray, norm: np.ndarray, use: np.ndarray) -> float:
        est = np.asarray(res[ch]).reshape(len(t), -1)
        y = np.gradient(est, t, axis=0) / w[None, :]
        return float(np.max(np.linalg.norm(y[use], axis=1) / norm[use]))

    g_th = gamma("theta_hat", w_th, ns, use_s)
    g_s0 = gamma("sigma0_hat", _weights(c["w_sigma0"], n_c), ns, use_s)
    g_s1 = gamma("sigma1_hat", _weights(c["w_sigma1"], n_c), ns, use_s)
    g_phi = gamma("phi_hat", _weights(c["w_phi"], 2 * n_c), nf, use_f)
    return {"bounds": (lo, hi), "gamma_theta": g_th, "gamma_sigma0": g_s0, "gamma_sigma1": g_s1, "gamma_phi": g_phi, **{
        f"{k}_M": v for k, v in spans.items()},
        "c1": spans["theta"] * g_th + spans["sigma0"] * g_s0 + spans["sigma1"] * g_s1, "c2": spans["phi"] * g_phi}


def _cyl(v: Sequence[float], n: int) -> np.ndarray:
    arr = np.asarray(v, dtype=np.float64).ravel()
    return np.full(n, arr[0]) if arr.size == 1 else arr[:n]


def gain_conditions(res: SimResult) -> dict[str, Any]:
    """(7.60), (7.61), the C3-free part of (7.44) and the radius of (7.40) for a DSC run ``res``
    (recorded at the controller's rate or finer: F̄ is rebuilt from the recorded F^d).

    F̄ = F^d + τ0 Ḟ^d (filter (7.6)), Ḟ^d and Ḟ̄ by central differences; C3 = max γ_F ≥ max ‖Γ_F Ḟ̄‖ over the
    run (from (7.35)); the measured ‖s‖ (s = ė + λe, ė = Ẋ − Ẋ^d), ‖F̃‖ = ‖F − F^d‖ and ‖F̃^d‖ = ‖F^d − F̄‖
    (maxima for t ≥ :data:`AFTER_START`) for comparison with the radius."""
    c = res.scenario.to_dict()["controller"]
    nc = np.asarray(res["F_d"]).shape[1]
    k_d = float(min(c["k_d"]))
    lam = _cyl(c["lambda"], 3)
    k_f, g_f, tau0 = _cyl(c["k_f"], nc), _cyl(c["gamma_f"], nc), _cyl(c["tau0"], nc)
    s_max, s_min = ja_sigma_max(res)
    t = np.asarray(res.t)
    f_d = np.asarray(res["F_d"])
    fd_dot = np.gradient(f_d, t, axis=0)
    f_bar = f_d + tau0 * fd_dot
    fbar_dot = np.gradient(f_bar, t, axis=0)
    c3 = float(np.max(np.linalg.norm(g_f * fbar_dot, axis=1)))
    kf_gf = float(np.min(k_f * g_f))
    a = float(np.min(g_f / tau0)) - s_max / 2.0
    margin_kd = k_d - s_max / 2.0
    e = np.asarray(res["e"])
    edot = np.asarray(res["Xdot"]) - np.asarray(res["Xdot_d"])
    s = edot + lam * e
    if getattr(res, "is_rig", False):
        s = s[:, :1]  # the line: only x moves
    f_tilde = np.asarray(res["F"])[:, :nc] - f_d
    late = t >= AFTER_START
    rig = getattr(res, "is_rig", False)
    ad = None if rig else adaptation_constants(res, s, f_tilde, late)
    c1, c2 = (ad["c1"], ad["c2"]) if ad else (0.0, 0.0)
    return {
        "adaptation": ad, "c1": c1 if ad else math.nan, "c2": c2 if ad else math.nan,
        "radius_c1c2": radius_lower_bound(margin_kd, kf_gf, a, c3, c1, c2) if ad else math.nan,
        "k_d": k_d, "sigma_ja": s_max, "sigma_ja_min": s_min, "margin_760": margin_kd, "holds_760": margin_kd > 0.0,
        "kf_gf": kf_gf, "holds_761": kf_gf > 0.0,
        "tau0": float(np.max(tau0)), "tau0_limit": float(np.min(2.0 * g_f / s_max)),
        "holds_tau0": bool(np.all(tau0 < 2.0 * g_f / s_max)), "a": a,
        "c3": c3, "eps3_min": c3 * c3 / (4.0 * a) if a > 0 else math.nan,
        "radius": radius_lower_bound(margin_kd, kf_gf, a, c3),
        "max_s": float(np.max(np.linalg.norm(s[late], axis=1))),
        "max_f_tilde": float(np.max(np.linalg.norm(f_tilde[late], axis=1))),
        "max_fd_tilde": float(np.max(np.linalg.norm((f_d - f_bar)[late], axis=1))),
        "dt": float(np.median(np.diff(t))),
    }


# =========================================================================== report interface

_TANH_SIDS = ("R10", "R12")
_DSC_SIDS = ("R13", "R15", "R16")


def prepare(ctx: Any) -> None:
    """The runs of the section: R7 with and without friction, R10/R12 tanh variants, DSC runs at 1 ms."""
    out: dict[str, Any] = {}
    out["sign"] = {sid: sign_check(ctx.res(sid)) for sid in ("R13", "R16")}
    out["signals"] = friction_signal_runs(ctx.res("R7"))
    out["observers"] = observer_study(ctx.res("R16"))
    out["tanh"] = {sid: tanh_runs(sid, ctx.res(sid)) for sid in _TANH_SIDS}
    gains = {}
    for sid in _DSC_SIDS:
        sc = load_scenario(sid)
        fine = sc.simulation.get("mode") != "sampled" and int(sc.simulation.get("record_every", 1)) > 1
        res = run(sc.with_changes({"simulation.record_every": 1}), progress=False) if fine else ctx.res(sid)
        gains[sid] = gain_conditions(res)
    out["gains"] = gains
    ctx.extra["conventions"] = out


def _g(x: float, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"


def _signals_md(sig: dict[str, dict[str, Any]]) -> list[str]:
    lines = table_section(
        "R7: control signals with and without friction (Figs 5.2 and 3.3)", _SIGNALS_INTRO,
        ("gains", "friction", "peak \\|u\\| (V)", "RMS \\|u\\| (V)", "saturated (s)", "final error (mm)"))
    for label, row in sig.items():
        for key, name in (("friction", "LuGre (R7)"), ("none", "none")):
            v = row[key]
            lines.append(f"| {label} (K_p {row['k_p'][0]:g}, K_I {row['k_i'][0]:g}) | {name} | {v['peak_u']:.3g} | "
                         f"{v['rms_u']:.3g} | {v['sat']:.3g} | {_g(v['final_mm'], 2)} |")
    r7, r1 = sig["R7 gains"], sig["R1 gains"]
    up7 = r7["friction"]["rms_u"] > r7["none"]["rms_u"]
    up1 = r1["friction"]["rms_u"] > r1["none"]["rms_u"]
    lines += ["", f"At R1's gains friction makes the RMS control signal {'higher' if up1 else 'lower'} "
              f"({r1['friction']['rms_u']:.3g} V against {r1['none']['rms_u']:.3g} V) and the valves saturate "
              f"{r1['friction']['sat']:.3g} s against {r1['none']['sat']:.3g} s; at R7's retuned gains it makes them "
              f"{'higher' if up7 else 'lower'} ({r7['friction']['rms_u']:.3g} V against {r7['none']['rms_u']:.3g} V; "
              "peak "
              f"{r7['friction']['peak_u']:.3g} V against {r7['none']['peak_u']:.3g} V). "
              + ("The thesis's \"slightly higher\" therefore holds at fixed gains for one gain set and not the other: "
                 "it is a property of the gains, not of friction alone."
                 if up1 != up7 else
                 f"The thesis's \"slightly higher\" {'holds' if up1 else 'does not hold'} at both gain sets."), ""]
    return lines


def _observers_md(obs: dict[float, dict[str, float]]) -> list[str]:
    lines = table_section(
        "Rig friction-state observers ẑ0, ẑ1 (Figs 8.11, 8.21)", _OBSERVERS_INTRO,
        ("Γ_z1", "max \\|z\\| (mm)", "max \\|ẑ0 − z\\| (mm)", "max \\|ẑ1 − z\\| (mm)", "max \\|F̂_fc\\| (N)",
         "max \\|F_fc\\| (N)", "max \\|e\\| (mm)"))
    for g, v in obs.items():
        lines.append(f"| {g:g} | {v['max_z'] * 1e3:.3g} | {v['z0_err'] * 1e3:.3g} | {v['z1_err'] * 1e3:.3g} | "
                     f"{v['max_ffc_hat']:.3g} | {v['max_ffc']:.3g} | {v['max_e']:.3g} |")
    gs = sorted(obs)
    ratio = obs[gs[0]]["z1_err"] / obs[gs[-1]]["z1_err"]
    lines += ["", f"From Γ_z1 = {gs[0]:g} to {gs[-1]:g} (×{gs[-1] / gs[0]:g}) the ẑ1 error falls {ratio:.3g}× and the "
              f"peak of F̂_fc from {obs[gs[0]]['max_ffc_hat']:.3g} N to {obs[gs[-1]]['max_ffc_hat']:.3g} N "
              "(the plant's "
              f"|F_fc| stays below {max(v['max_ffc'] for v in obs.values()):.3g} N), with max |e| "
              + " / ".join(f"{obs[g]['max_e']:.3g}" for g in gs)
              + " mm: the small observer gain Γ_z1 sets ẑ1's excursion and most of F̂_fc's kN-scale peak.", ""]
    return lines


def _tanh_md(tanh: dict[str, dict[str, Any]]) -> list[str]:
    lines = table_section(
        "The tanh form (6.87) against the thesis form (§6.3)",
        "§6.3: simulations with |ẋ_r| replaced by ẋ_r tanh(ẋ_r/ε) in the friction compensation of F^d showed "
        "\"no significant differences\". ε and K_ds are not printed. One factor at a time: (a) the tanh form "
        "with K_ds = 0 against the shipped thesis form, for ε "
        + ", ".join(f"{e:g}" for e in EPS_GRID)
        + " m/s (a decade either side of half the Stribeck velocity ẋ_s = 0.002 m/s); (b) the complete (6.87) "
        f"variant, tanh with ε = 1e-3 m/s and K_d → K_d + K_ds (K_ds = {K_DS:g} N s/m), against the thesis form "
        f"with the same K_d + K_ds, so that again only |ẋ_r| differs. A difference is *significant* when a "
        f"metric's relative difference exceeds {SIGNIFICANT:.0%} (the report's matching tolerance) or a run "
        "stops early.",
        ("scenario", "variant", "max \\|e\\| (mm)", "RMS \\|e\\| (mm)", "max \\|F_int,x\\| (N)", "peak \\|u\\| (V)",
         "largest relative difference", "significant"))
    verdicts: list[bool] = []
    for sid, t in tanh.items():
        rows = [("thesis form", t["thesis"], None)]
        rows += [(f"tanh, ε = {eps:g} m/s", v, t["thesis"]) for eps, v in t["tanh"].items()]
        rows += [(f"thesis form, K_d + {t['k_ds']:g}", t["kd_plus"], None),
                 (f"tanh ε = {t['eps_kds']:g}, K_d + K_ds (6.87)", t["tanh_kds"], t["kd_plus"])]
        for label, v, ref in rows:
            if ref is None:
                cmp_txt, sig_txt = "(reference)", ""
            else:
                vd = tanh_verdict(v, ref)
                verdicts.append(vd["significant"])
                cmp_txt = f"{vd['max_rel']:.2%} ({METRICS[vd['worst']]})".replace("|", "\\|")
                sig_txt = "yes" if vd["significant"] else "no"
            stop = f" (stopped at {v['t_end']:.3g} s: {v['stopped']})" if v["stopped"] else ""
            lines.append(f"| {sid} | {label}{stop} | {v['max_e']:.4g} | {v['rms_e']:.4g} | {v['max_fint']:.4g} | "
                         f"{v['peak_u']:.3g} | {cmp_txt} | {sig_txt} |")
    n_sig = sum(verdicts)
    kd_eff = {sid: tanh_verdict(t["kd_plus"], t["thesis"]) for sid, t in tanh.items()}
    lines += ["", f"Verdict: {n_sig} of {len(verdicts)} tanh runs differ significantly from the thesis form — the "
              f"thesis's \"no significant differences\" {'holds' if n_sig == 0 else 'does not hold'}. K_ds itself "
              "(the thesis form with K_d + K_ds against the shipped one) changes the largest metric by "
              + ", ".join(f"{kd_eff[sid]['max_rel']:.1%} ({sid}, {METRICS[kd_eff[sid]['worst']]})" for sid in tanh)
              + f". Before this comparison the tanh form returned a non-finite valve input once |ẋ_r|/ε exceeded "
              f"ln(f64::MAX) = {math.log(sys.float_info.max):.1f} (with ε = 1e-4 m/s both runs stopped): num_dual's "
              f"tanh is sinh/cosh, ∞/∞ there; it is now clamped at |ẋ_r|/ε = 20, where 1 − tanh = "
              f"{1.0 - math.tanh(20.0):.0e} in double precision (`friction_comp::tanh_safe`).", ""]
    return lines


def _gains_md(gains: dict[str, dict[str, Any]]) -> list[str]:
    lines = ["### DSC gain conditions (7.41), (7.60)–(7.61) for the shipped gains", "",
             "(7.41) asks η = min(K_d − σ̄(J_a)/2 − C1²/4ε1, K_FΓ_F − C2²/4ε2, Γ_F/τ0 − σ̄(J_a)/2 − C3²/4ε3) > 0. "
             "Since "
             "ε1, ε2, ε3 > 0 are free, it can be met exactly when K_d > σ̄(J_a)/2 (7.60), K_FΓ_F > 0 (7.61) and "
             "τ0 < 2Γ_F/σ̄(J_a) (the C3-free part of (7.44), the last term of (7.59)); what C1–C3 decide is the size "
             "of the set {‖r‖² < ε/η}, r = (s, F̃, F̃^d), outside which V̇₂ ≤ 0. σ̄(J_a) is taken over the run "
             "(planar: J_aᵀ from the plant's piston speeds at Ẋ = e_k; rig: J_a = (d₁, d₂)). C1 and C2 are maxima "
             "of θ_Mγ_θ, σ0_Mγ_σ0, σ1_Mγ_σ1 and φ_Mγ_φ over the level set {V₂ ≤ r_ε}: the thesis proves the functions "
             "γ exist but gives neither them nor r_ε, so they cannot be evaluated exactly. Lower estimates come from "
             "the runs: the update laws are μ̂' = Proj(w_μY_μ), so Y_μ = μ̂'/w_μ from the recorded estimates, "
             "γ_μ ≥ ‖Y_μ‖/‖s‖ (‖Y_φ‖/‖F̃‖ for φ) over the run after the start (samples with ‖s‖ or ‖F̃‖ above "
             f"{GAMMA_SAMPLE_FRACTION:.0%} of its maximum), μ_M = ‖μ_U − μ_L‖ from the projection bounds "
             + ", ".join(f"[{g['adaptation']['bounds'][0]:g}, {g['adaptation']['bounds'][1]:g}] × nominal ({sid})"
                         for sid, g in gains.items() if g["adaptation"])
             + ". On the rig the "
             "controller's s and F̃ come from quantized, filtered and delayed measurements that are not recorded, "
             "so C1 and C2 are not estimated there (set to 0, their smallest possible value). "
             "C3 = max γ_F ≥ max ‖Γ_F dF̄/dt‖ (7.35) is "
             "estimated from the run: F̄ = F^d + τ0 Ḟ^d from the recorded filter state F^d ((7.6)), differentiated "
             "numerically at the recording interval (a lower estimate of a maximum; finer sampling of a run with "
             "friction kinks raises it). The conditions compare quantities of different units — Young's "
             "inequality sᵀJ_aF̃^d ≤ σ̄(J_a)(‖s‖² + ‖F̃^d‖²)/2 adds (m/s)² to N² — so they hold in SI units only.",
             "", "| scenario | K_d | σ̄(J_a) max (min) | (7.60) K_d > σ̄/2 | (7.61) min K_FΓ_F | τ0 < 2Γ_F/σ̄ | "
             "C1 ≥, C2 ≥ | C3 ≥ (run, dt) | ε3 needed > | √(ε/η) ≥ (C3 only) | √(ε/η) ≥ (C1–C3) | "
             f"measured max ‖s‖ (m/s), ‖F̃‖ (N), ‖F̃^d‖ (N), t ≥ {AFTER_START:g} s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for sid, g in gains.items():
        def yn(ok: bool) -> str:
            return "holds" if ok else "fails"

        lines.append(
            f"| {sid} | {g['k_d']:g} | {g['sigma_ja']:.3g} ({g['sigma_ja_min']:.3g}) | {yn(g['holds_760'])} "
            f"({g['k_d']:g} > {g['sigma_ja'] / 2:.3g}) | {g['kf_gf']:.3g}: {yn(g['holds_761'])} | "
            f"{yn(g['holds_tau0'])} "
            f"({g['tau0']:g} < {g['tau0_limit']:.3g} s) | {_g(g['c1'])}, {_g(g['c2'])} | {g['c3']:.3g} "
            f"({g['dt'] * 1e3:g} ms) | {g['eps3_min']:.3g} | {_g(g['radius'])} | {_g(g['radius_c1c2'])} | "
            f"{g['max_s']:.3g}, {g['max_f_tilde']:.3g}, {g['max_fd_tilde']:.3g} |")
    ok = all(g["holds_760"] and g["holds_761"] and g["holds_tau0"] for g in gains.values())
    radius = {sid: g["radius"] for sid, g in gains.items()}
    over_s = {sid: g["radius"] / g["max_s"] for sid, g in gains.items()}
    over_f = {sid: g["radius"] / max(g["max_f_tilde"], g["max_fd_tilde"]) for sid, g in gains.items()}
    kd_margin = min(g["margin_760"] / g["k_d"] for g in gains.values())
    verdict = "hold for every shipped gain set" if ok else "fail somewhere (see the table)"
    lines += ["", f"(7.60), (7.61) and the τ0 condition {verdict}"
              f"; K_d exceeds σ̄(J_a)/2 by at least {kd_margin:.1%} of K_d. What they guarantee is weak: with C3 from "
              "the run, the thesis's set outside which V̇₂ ≤ 0 has a radius of at least "
              + ", ".join(f"{_g(r)} ({sid})" for sid, r in radius.items())
              + " in the mixed units of r, "
              + ", ".join(f"{_g(over_s[sid])}×" for sid in gains)
              + " the measured max ‖s‖ and "
              + ", ".join(f"{_g(over_f[sid])}×" for sid in gains)
              + " the larger measured force error; the second entry of η, K_FΓ_F, is "
              + ", ".join(f"{gains[sid]['kf_gf']:.3g}" for sid in gains)
              + ", which keeps ε/η large. "
              + ("With the estimated C1 and C2 the radius grows to "
                 + ", ".join(f"{_g(g['radius_c1c2'])} ({sid})" for sid, g in gains.items() if g["adaptation"])
                 + ": C2 = φ_M·γ_φ carries φ's bulk-modulus scale (φ_M = "
                 + ", ".join(f"{g['adaptation']['phi_M']:.3g}" for g in gains.values() if g["adaptation"])
                 + "), so the guarantee says nothing about the size of the error. "
                 if any(g["adaptation"] for g in gains.values()) else "")
              + (f"In ‖s‖ the runs stay at least {_g(min(over_s.values()), 2)}× inside that radius, so (7.40) "
                 "guarantees far less than the tracking achieves; "
                 if min(over_s.values()) > 10.0 else "")
              + "the conditions are what the proof needs, not a prediction of the error.", ""]
    return lines


def md(ctx: Any) -> list[str]:
    """The Markdown lines of the section."""
    x = ctx.extra["conventions"]
    lines = [f"## {HEADING}", "",
             "### Error sign", "",
             "Every error channel, metric and figure uses the thesis's e = X − X^d (7.1): a positive e_y means the "
             "object is above its reference. Check on the shipped runs: max |e − (X − X^d)| = "
             + ", ".join(f"{v:.1e} m ({sid})" for sid, v in x["sign"].items())
             + ". Added figures of the thesis: R1's chamber pressures of the link 1 actuator (Fig. 3.7, "
             "`cylinder_pressures`), R6's control signals (Fig. 4.10), R7's control signals and load sharing "
             "(Figs 5.2–5.3), and the rig's friction-state observers ẑ0, ẑ1 against the plant's bristle state z "
             "(Figs 8.11 and 8.21, `friction_states`, in R16 and R18).", ""]
    lines += _signals_md(x["signals"])
    lines += _observers_md(x["observers"])
    lines += _tanh_md(x["tanh"])
    lines += _gains_md(x["gains"])
    return lines


def explains() -> dict[str, str]:
    """No scenario row is explained here."""
    return {}
