# ruff: noqa: ISC004  (the report is prose: long messages built from adjacent literals inside lists)
"""The rig's open disagreements with thesis Ch. 8, settled by experiment (report section).

Three changes to the rig loop, each switched on and off one at a time here:

* ``rig.sensors.encoder_scale_error`` — the cable encoders' relative scale errors of Section 8.1
  (about 0.5 % and 0.2 %): the uncoordinated P-control then fights (each actuator servoes its own,
  differently scaled reading), the DSC, whose object position is one encoder, does not;
* ``rig.reference_source`` — the receiving workstation evaluates X^d of the sample whose position it
  holds (``"sender"``, Section 8.2.1: desired and actual values travel in one message) instead of its
  own clock (``"clock"``, the model before): with ``"clock"`` the workstations disagree on the error by
  −Ẋ·T, and the σ̂0 adaptation (w_σ0 = 1e9) integrates that into a friction-estimate difference that
  grows over the run — the mechanism behind the kilonewton internal force of R17b;
* the F̂_fc channel evaluated with the piston speeds the controller used (the filtered ones), not the
  true speeds.

The persistent 14–19 Hz line and the first-period bursts are physics of the printed Γ_z = 1: the
loop linearized about the trajectory (:func:`loop_modes`, the one-sample map of the whole two-workstation
loop by central differences) has a marginal mode in that band without the delay; with the delay the line
is a large-amplitude cycle of the observers' bilinear terms; Γ_z = 10 (Ch. 7) removes it.

``prepare(ctx)`` does the runs and stores them in ``ctx.extra["rig"]``; ``md(ctx)`` writes the section.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .. import _native
from ..rig import check_rig_loop
from ..scenario import load_scenario, run
from .analysis import PERIOD, period_metrics
from .figures import new_figure

__all__ = ["HEADING", "OLD_MODEL", "explains", "far_end_force", "fft_peak", "loop_modes", "md", "measured_error", "p_gain_sweep", "prepare",
           "sigma0_drift_estimate", "slow_fast"]

HEADING = "Rig (Ch. 8): encoder scale errors, the network delay's mechanism and the artefacts"
#: The rig loop before this study: no encoder scale errors, X^d at the receiver's own clock.
OLD_MODEL: dict[str, Any] = {"rig.sensors.encoder_scale_error": [0.0, 0.0], "rig.reference_source": "clock"}
NO_SCALE: dict[str, Any] = {"rig.sensors.encoder_scale_error": [0.0, 0.0]}
CLOCK: dict[str, Any] = {"rig.reference_source": "clock"}
GZ10: dict[str, Any] = {"controller.gamma_z0": 10.0, "controller.gamma_z1": 10.0}
SMOOTH: dict[str, Any] = {"rig.sensors.encoder_resolution": 0.0, "rig.sensors.pressure_noise": 0.0,
                          "rig.sensors.load_cell_noise": 0.0}
NO_ADAPT: dict[str, Any] = {"controller.w_theta_robot": [1e-30], "controller.w_theta_object": [1e-30],
                            "controller.w_theta_sigma12": 1e-30, "controller.w_phi": [1e-30] * 4,
                            "controller.w_sigma0": 1e-30, "controller.w_sigma1": 1e-30}
P_GAINS: tuple[float, ...] = (500.0, 1000.0, 2000.0, 3000.0, 4000.0)
EPS_CASES: tuple[tuple[str, list[float]], ...] = (("ε = (0, 0)", [0.0, 0.0]), ("ε = (+0.5 %, +0.2 %)", [0.005, 0.002]),
                                                   ("ε = (−0.5 %, +0.2 %)", [-0.005, 0.002]))
SIDS = ("R16", "R17", "R17b", "R18", "R19")
#: Linearization instants along the first stroke (s) and the band searched for the oscillatory mode (Hz).
LIN_TIMES: tuple[float, ...] = tuple(float(v) for v in np.round(np.arange(0.1, 4.95, 0.2), 3))
BAND = (3.0, 60.0)
#: The band of the persistent line as the issue reports it (Hz), shaded in the spectrum figure.
LINE_BAND = (14.0, 19.0)
#: Band searched for the largest spectral line (Hz), moving-average window of the slow part (samples at 1 kHz),
#: and the margin around the reversals excluded from the "sliding" linearization points (s).
FFT_BAND = (3.0, 200.0)
SLOW_WINDOW = 101
REVERSAL_MARGIN = 0.4


# =========================================================================== analysis helpers


def _run(sid: str, ch: Mapping[str, Any] | None = None) -> Any:
    return run(load_scenario(sid).with_changes(dict(ch or {})), progress=False)


def measured_error(res: Any, k: int = 1) -> float:
    """max |X_measured − X^d| (mm) over period ``k``: the error workstation 1's encoder shows (what the thesis could
    plot), against the true error of ``period_metrics``."""
    t = np.asarray(res.t)
    m = (t >= k * PERIOD) & (t <= (k + 1) * PERIOD + 1e-9)
    em = np.asarray(res["x_measured"]) - np.asarray(res["X_d"])[:, 0]
    return float(np.abs(em[m]).max() * 1e3)


def _pm(res: Any) -> dict[str, Any]:
    return {"p1": period_metrics(res, 0), "p2": period_metrics(res, 1), "e2_meas": measured_error(res, 1)}


def slow_fast(f: np.ndarray, n: int = SLOW_WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """Split a 1 kHz signal into its 0.1 s moving average (slow part) and the rest (fast part)."""
    k = np.ones(n) / n
    slow = np.convolve(f, k, mode="same")
    return slow, f - slow


def fft_peak(t: np.ndarray, y: np.ndarray, f_min: float = 3.0, f_max: float = 200.0) -> tuple[float, float]:
    """Frequency (Hz) and amplitude of the largest spectral line of ``y`` in [f_min, f_max] after a 9th-order
    trend is removed (Hann window, amplitude-corrected)."""
    y = y - np.polyval(np.polyfit(t - t[0], y, 9), t - t[0])
    w = np.hanning(y.size)
    amp = np.abs(np.fft.rfft(y * w)) * 2.0 / w.sum()
    fr = np.fft.rfftfreq(y.size, float(t[1] - t[0]))
    sel = (fr >= f_min) & (fr <= f_max)
    i = int(np.argmax(np.where(sel, amp, 0.0)))
    return float(fr[i]), float(amp[i])


def _spectrum(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y = y - np.polyval(np.polyfit(t - t[0], y, 9), t - t[0])
    w = np.hanning(y.size)
    return np.fft.rfftfreq(y.size, float(t[1] - t[0])), np.abs(np.fft.rfft(y * w)) * 2.0 / w.sum()


def loop_modes(sid: str, ch: Mapping[str, Any] | None = None, t_lin: float = 1.25,
               band: tuple[float, float] = BAND) -> dict[str, float]:
    """The least-damped oscillatory mode in ``band`` of the whole two-workstation loop (plant, both
    controller states, velocity filters, delay slots) linearized at ``t_lin`` on the trajectory of
    ``sid`` (noise and quantization off so that the one-sample map is smooth): its frequency (Hz),
    the modulus of its discrete eigenvalue |z| (> 1: unstable), the damping ratio, and the largest
    |z| of all modes except the integrators (|z − 1| > 1e-6)."""
    sc = load_scenario(sid).with_changes({**SMOOTH, **dict(ch or {})})
    opts = sc.options()
    k = int(round(t_lin / float(opts["period"])))
    jac = np.asarray(_native.ext.rig_loop_jacobian(sc.plant_config.to_json(), json.dumps(sc.controller_spec()),
                                                   json.dumps(opts), json.dumps(sc.rig), k))
    z = np.linalg.eigvals(jac)
    z = z[np.abs(z) > 1e-9]
    s = np.log(z.astype(complex)) / float(opts["period"])
    f = np.abs(s.imag) / (2.0 * np.pi)
    zeta = -s.real / np.maximum(np.abs(s), 1e-12)
    sel = (f >= band[0]) & (f <= band[1])
    moving = np.abs(z - 1.0) > 1e-6
    out = {"t": float(t_lin), "f": float("nan"), "abs_z": float("nan"), "zeta": float("nan"),
           "max_abs_z": float(np.abs(z[moving]).max()), "n": int(jac.shape[0])}
    if np.any(sel):
        i = int(np.argmax(np.where(sel, np.abs(z), -1.0)))
        out.update(f=float(f[i]), abs_z=float(abs(z[i])), zeta=float(zeta[i]))
    return out


def sigma0_drift_estimate(sid: str = "R17b") -> dict[str, float]:
    """With X^d at the receiver's own clock the two workstations' errors differ by Δs ≈ −λ Ẋ T; each
    σ̂0' = −w_σ0 ẑ0 s then drifts apart by w_σ0 λ T (F_sl/σ0) per metre travelled (ẑ0 ≈ sgn(ẋ) F_sl/σ0 in
    sliding, so the product has one sign in both directions), and F̂_fc = σ̂0 ẑ0 by w_σ0 λ T F_sl² D/σ0²
    after a distance D. Returns the per-stroke value (D = travel) and the value after the three strokes
    before period 2's last."""
    sc = load_scenario(sid)
    c, fr = sc.controller_spec(), sc.plant_config.to_dict()["friction"]
    w = float(np.atleast_1d(c["w_sigma0"])[0])
    lam = float(np.atleast_1d(c["lambda"])[0])
    per = float(sc.options()["period"])
    travel = float(sc.reference["travel"])
    f_sl, s0 = float(fr["f_sl"]), float(fr["sigma0"])
    per_stroke = w * lam * per * f_sl**2 * travel / s0**2
    return {"w": w, "lambda": lam, "T": per, "f_sl": f_sl, "sigma0": s0, "travel": travel,
            "per_stroke": per_stroke, "after_3": 3.0 * per_stroke}


def far_end_force(res: Any) -> float:
    """Mean F_int (N) at the far end of the travel in period 2 (X^d within 0.3 mm of its maximum, 7.4–7.6 s)."""
    t, f = np.asarray(res.t), np.asarray(res["F_int"])[:, 0]
    return float(f[np.abs(t - 1.5 * PERIOD) <= 0.1].mean())


def p_gain_sweep(gains: Sequence[float] = P_GAINS, eps_cases: Sequence[tuple[str, list[float]]] = EPS_CASES
                 ) -> list[dict[str, Any]]:
    """R17 (P-control) over the gain for each encoder scale-error case: second-period max |F_int| (N),
    mean F_int at the far end of the travel in period 2 (7.4–7.6 s, N) and max |e| (mm)."""
    rows = []
    for label, eps in eps_cases:
        for g in gains:
            res = _run("R17", {"controller.gain": float(g), "rig.sensors.encoder_scale_error": list(eps)})
            far = far_end_force(res)
            p2 = period_metrics(res, 1)
            rows.append({"case": label, "eps": list(eps), "gain": float(g), "f2": p2["f_abs"], "far": far,
                         "e2": p2["max_e"]})
    return rows


# =========================================================================== prepare


def prepare(ctx: Any) -> None:
    """All runs of the section (about 100 rig runs and 30 linearizations, ≈ 20 s)."""
    out: dict[str, Any] = {}
    ctx.log("rig: before/after, experiments 2 vs 3, P-gain sweep, object-position paths, spectra, modes")
    # 1. before/after, one factor at a time
    steps = {"before (ε = 0, X^d at the receiver's clock)": OLD_MODEL, "+ encoder scale errors": CLOCK,
             "+ X^d with the position (Section 8.2.1)": NO_SCALE, "after (both; shipped)": {}}
    out["steps"] = {sid: {lab: _pm(_run(sid, ch)) for lab, ch in steps.items()} for sid in SIDS}
    # 2. experiments 2 vs 3
    exp = {"P-control 2000 V/m (R17)": ("R17", {}), "P-control, ε = 0": ("R17", NO_SCALE),
           "DSC K_int 0 (R17b)": ("R17b", {}), "DSC K_int 0, ε = 0": ("R17b", NO_SCALE),
           "DSC K_int 0, X^d at the receiver's clock": ("R17b", CLOCK), "DSC K_int 0, Γ_z = 10": ("R17b", GZ10)}
    runs = {lab: _run(sid, ch) for lab, (sid, ch) in exp.items()}
    out["exp"] = {lab: _pm(r) for lab, r in runs.items()}
    out["exp_traces"] = {lab: (np.asarray(runs[lab].t), np.asarray(runs[lab]["F_int"])[:, 0], np.asarray(runs[lab]["e"])[:, 0])
                         for lab in ("P-control 2000 V/m (R17)", "DSC K_int 0 (R17b)", "DSC K_int 0, X^d at the receiver's clock",
                                     "DSC K_int 0, Γ_z = 10")}
    out["pgain"] = p_gain_sweep()
    out["dsc_far"] = {lab: far_end_force(_run("R17b", {**GZ10, **ch})) for lab, ch in (("on", {}), ("off", NO_SCALE))}
    k_spring = float(load_scenario("R17").plant_config.to_dict()["object"]["stiffness"])
    out["k_spring"] = k_spring
    # 3. the object-position paths
    paths = {"actuator 1's encoder, X^d with it (shipped)": {},
             "actuator 1's encoder, X^d at the receiver's clock": CLOCK,
             "actuator 2's encoder (WS 2 → WS 1), X^d with it": {"rig.object_position": "actuator2"},
             "actuator 2's encoder, X^d at the receiver's clock": {"rig.object_position": "actuator2", **CLOCK},
             "each workstation its own encoder": {"rig.object_position": "local"}}
    out["paths"] = {sid: {lab: _pm(_run(sid, ch)) for lab, ch in paths.items()} for sid in ("R16", "R17b")}
    # 4. the σ̂0 drift: switched off
    drift = {}
    for lab, ch in {"X^d at the receiver's clock": CLOCK, "clock, σ̂0 not adapted": {**CLOCK, "controller.w_sigma0": 1e-30},
                    "clock, no delay": {**CLOCK, "rig.network_delay": 0}, "X^d with the position": {}}.items():
        r = _run("R17b", {**GZ10, **ch})
        t, f = np.asarray(r.t), np.asarray(r["F_int"])[:, 0]
        slow, _ = slow_fast(f)
        m = (t >= PERIOD) & (t <= 2 * PERIOD - 0.06)
        drift[lab] = float(np.abs(slow[m]).max())
    out["drift"] = drift
    out["drift_est"] = sigma0_drift_estimate()
    # 5. the 14–19 Hz line: spectra and switch-offs
    spec_cases = {"R16 (shipped)": ("R16", {}), "R16 before": ("R16", OLD_MODEL), "R16, Γ_z = 10": ("R16", GZ10),
                  "R16, velocity filter 500 Hz": ("R16", {"rig.sensors.velocity_cutoff_hz": 500.0}),
                  "R16, no delay": ("R16", {"rig.network_delay": 0}), "R16, no adaptation": ("R16", NO_ADAPT),
                  "R16, no noise or quantization": ("R16", SMOOTH), "R16, Γ_z = 10, no noise or quantization": ("R16", {**GZ10, **SMOOTH}),
                  "R17b (shipped)": ("R17b", {}), "R17 P-control": ("R17", {})}
    spec, traces = {}, {}
    for lab, (sid, ch) in spec_cases.items():
        r = _run(sid, ch)
        t = np.asarray(r.t)
        m = t >= PERIOD
        e, f, u = np.asarray(r["e"])[m, 0], np.asarray(r["F_int"])[m, 0], np.asarray(r["u"])[m, 0]
        fe, ae = fft_peak(t[m], e, *FFT_BAND)
        ff, af = fft_peak(t[m], f, *FFT_BAND)
        fu, au = fft_peak(t[m], u, *FFT_BAND)
        spec[lab] = {"fe": fe, "ae": ae * 1e6, "ff": ff, "af": af, "fu": fu, "au": au, **_pm(r)}
        if lab in ("R16 (shipped)", "R16, Γ_z = 10", "R17 P-control"):
            traces[lab] = (_spectrum(t[m], e), _spectrum(t[m], f))
    out["spec"], out["spec_traces"] = spec, traces
    # the size of the cycle: piston-speed modulation at mid-stroke (6–7 s) of the smooth loop
    r = _run("R16", SMOOTH)
    t, v = np.asarray(r.t), np.abs(np.asarray(r["xdot_piston"])[:, 0])
    w = (t > PERIOD + 1.0) & (t < PERIOD + 2.0)
    slow, fast = slow_fast(v)
    out["cycle"] = {"v_mean": float(slow[w].mean()), "v_fast_std": float(fast[w].std()), "v_min": float(v[w].min())}
    # 6. the linearized loop: along the first stroke, and the factors at mid-stroke
    out["modes_t"] = {lab: [loop_modes("R16", ch, tl) for tl in LIN_TIMES]
                      for lab, ch in {"R16 (shipped)": {}, "R16, Γ_z = 10": GZ10, "R16, no delay": {"rig.network_delay": 0}}.items()}
    mode_cases = {"R16 (shipped)": ("R16", {}), "R16, Γ_z = 10": ("R16", GZ10), "R16, no delay": ("R16", {"rig.network_delay": 0}),
                  "R16, velocity filter 500 Hz": ("R16", {"rig.sensors.velocity_cutoff_hz": 500.0}),
                  "R16, ideal velocity": ("R16", {"rig.sensors.velocity_cutoff_hz": 0.0}),
                  "R16, X^d at the receiver's clock": ("R16", CLOCK), "R17b (shipped)": ("R17b", {}),
                  "R17 P-control": ("R17", {})}
    out["modes"] = {lab: loop_modes(sid, ch, 1.25) for lab, (sid, ch) in mode_cases.items()}
    # the tool checked where the answer is known: P-control's lightly damped mode above the band against its line
    out["p_mode"] = loop_modes("R17", {}, 1.25, band=(BAND[1], FFT_BAND[1]))
    # 7. artefacts of R16: F̂_fc, finer encoder, first-period bursts
    fh = {}
    for lab, ch in {"before": OLD_MODEL, "shipped": {}, "shipped, Γ_z = 10": GZ10}.items():
        r = _run("R16", ch)
        est = np.asarray(r["F_fc_hat"])
        i = np.unravel_index(int(np.argmax(np.abs(est))), est.shape)
        v_true = np.asarray(r["xdot_piston"])[i[0], i[1]]
        v_meas = np.asarray(r[f"xdot_piston_ws1_{i[1] + 1}"])[i[0]]
        # the same estimate with the true piston speeds (how the channel was computed before)
        nfr = r.config.to_dict()["friction"]
        vt = np.asarray(r["xdot_piston"])
        g = float(nfr["f_sl"]) + (float(nfr["f_st"]) - float(nfr["f_sl"])) * np.exp(-((vt / float(nfr["v_s"])) ** 2))
        est_true = (np.asarray(r["sigma0_hat"]) * np.asarray(r["z0_hat"])
                    - np.asarray(r["sigma1_hat"]) * np.abs(vt) * float(nfr["sigma0"]) / g * np.asarray(r["z1_hat"]))
        fh[lab] = {"peak": float(est[i]), "t": float(np.asarray(r.t)[i[0]]), "cyl": int(i[1]) + 1,
                   "peak_true_speed": float(est_true.flat[int(np.argmax(np.abs(est_true)))]),
                   "v_true": float(v_true), "v_meas": float(v_meas),
                   "z1_max": float(np.abs(np.asarray(r["z1_hat"])).max()),
                   "ffc_max": float(np.abs(np.asarray(r["F_fc"])).max()),
                   "s0_rel": (float(np.min(np.asarray(r["sigma0_hat"]))) / float(nfr["sigma0"]),
                              float(np.max(np.asarray(r["sigma0_hat"]))) / float(nfr["sigma0"])),
                   "s1_rel": (float(np.min(np.asarray(r["sigma1_hat"]))) / float(nfr["sigma1"]),
                              float(np.max(np.asarray(r["sigma1_hat"]))) / float(nfr["sigma1"]))}
    out["fhat"] = fh
    r16 = _run("R16")
    out["n_plant"], out["n_xc"] = len(r16.info["state_names"]), len(r16.xc_names)
    area = float(load_scenario("R16").plant_config.to_dict()["actuators"][0]["area"])
    out["a_ps"] = area * float(load_scenario("R16").plant_config.to_dict()["hydraulics"]["supply_pressure"])
    enc = {}
    for model, base in (("before", OLD_MODEL), ("shipped", {})):
        for res_m in (3.8e-5, 1e-7, 0.0):
            enc[(model, res_m)] = _pm(_run("R16", {**base, "rig.sensors.encoder_resolution": res_m}))
    out["encoder"] = enc
    bursts = {}
    for lab, ch in {"shipped": {}, "before": OLD_MODEL, "Γ_z = 10": GZ10, "no delay": {"rig.network_delay": 0},
                    "velocity filter 500 Hz": {"rig.sensors.velocity_cutoff_hz": 500.0}, "no adaptation": NO_ADAPT,
                    "Γ_z = 10, no adaptation": {**GZ10, **NO_ADAPT}}.items():
        bursts[lab] = _pm(_run("R16", ch))
    out["bursts"] = bursts
    ctx.extra["rig"] = out


# =========================================================================== report


def _f(m: Mapping[str, float]) -> str:
    return f"[{m['f_min']:.0f}, {m['f_max']:.0f}]"


def _figure() -> tuple[Figure, np.ndarray]:
    """Two stacked axes (own x axes)."""
    return new_figure(2, height=2.6, sharex=False)


def _finish(ax: np.ndarray, ylabels: Sequence[str], xlabel: str) -> None:
    """Label the stacked axes (the x label on the lowest), with a grid and a legend on each."""
    for a, lab in zip(ax, ylabels, strict=True):
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    ax[-1].set_xlabel(xlabel)


def _fig_spectrum(d: Mapping[str, Any]) -> Figure:
    fig, ax = _figure()
    for lab, ((fe, ae), (ff, af)) in d["spec_traces"].items():
        ax[0].semilogy(fe, np.maximum(ae * 1e6, 1e-3), lw=0.8, label=lab)
        ax[1].semilogy(ff, np.maximum(af, 1e-3), lw=0.8, label=lab)
    for a in ax:
        a.set_xlim(0, 60)
        a.axvspan(*LINE_BAND, color="0.9", zorder=0)
    _finish(ax, ("|e| line amplitude (µm)", "F_int line amplitude (N)"),
            f"frequency (Hz), period 2 (grey: {LINE_BAND[0]:g}–{LINE_BAND[1]:g} Hz)")
    return fig


def _fig_modes(d: Mapping[str, Any]) -> Figure:
    fig, ax = _figure()
    for lab, rows in d["modes_t"].items():
        t = [r["t"] for r in rows]
        ax[0].plot(t, [r["f"] for r in rows], "o-", ms=3, label=lab)
        ax[1].plot(t, [r["abs_z"] for r in rows], "o-", ms=3, label=lab)
    ax[1].axhline(1.0, color="k", lw=0.8)
    _finish(ax, ("frequency of the least-\ndamped mode 3–60 Hz (Hz)", "|z| of that mode\n(> 1: unstable)"),
            "linearization instant t (s); reversals at 0, 2.5, 5 s")
    return fig


def _fig_pgain(d: Mapping[str, Any]) -> Figure:
    fig, ax = _figure()
    for label, _ in EPS_CASES:
        rows = [r for r in d["pgain"] if r["case"] == label]
        ax[0].plot([r["gain"] for r in rows], [r["f2"] for r in rows], "o-", label=f"P-control, {label}")
        ax[1].plot([r["gain"] for r in rows], [r["far"] for r in rows], "o-", label=f"P-control, {label}")
    dsc = d["exp"]["DSC K_int 0 (R17b)"]["p2"]["f_abs"]
    ax[0].axhline(dsc, color="k", ls="--", label="DSC K_int 0 (R17b)")
    _finish(ax, ("max |F_int|, period 2 (N)", "F_int at the far end\n(7.4–7.6 s, N)"), "proportional gain (V/m)")
    return fig


def _fig_exp23(d: Mapping[str, Any]) -> Figure:
    fig, ax = _figure()
    for lab, (t, f, e) in d["exp_traces"].items():
        ax[0].plot(t, e * 1e3, lw=0.6, label=lab)
        ax[1].plot(t, f, lw=0.6, label=lab)
    _finish(ax, ("e (mm)", "F_int (N)"), "t (s)")
    return fig


def md(ctx: Any) -> list[str]:
    """The section's Markdown."""
    d = ctx.extra["rig"]
    eps0 = check_rig_loop({})["sensors"]["encoder_scale_error"]
    link = {name: ctx.save("rig", name, fn(d)) for name, fn in
            (("spectrum", _fig_spectrum), ("modes", _fig_modes), ("p_gain", _fig_pgain), ("exp2_vs_3", _fig_exp23))}
    L = [f"## {HEADING}", ""]
    L += ["Three changes to the rig loop, each switched on alone here (all numbers: seed 0, period 2 unless said): "
          "`rig.sensors.encoder_scale_error` (relative scale error of each cable encoder, the reading is "
          f"(1 + ε_i)(x_i − x_i⁰); default ({eps0[0]:g}, {eps0[1]:g}) from Section 8.1's \"about 0.5 % and 0.2 %\" — a fixed "
          "calibration error of each cable drum, so deterministic, not drawn per run; the thesis does not give the "
          "signs, both are reported), `rig.reference_source` (`\"sender\"`, the default: the workstation that "
          "receives the object position receives X^d with it and evaluates the error of that sample, as Section "
          "8.2.1's message of \"desired and actual positions and velocities, and desired accelerations\"; "
          "`\"clock\"`: it evaluates X^d at its own clock — the model before this study), and `rig.object_position "
          "= \"actuator2\"` (the literal reading of 8.2.1's direction, Workstation 2 → 1) beside `\"actuator1\"` and "
          "`\"local\"`.", ""]
    # ---- before/after
    L += ["### R16–R19 before and after", "",
          "| scenario | step | max \\|e\\| p1 (mm) | max \\|e\\| p2 (mm) | encoder's max \\|e\\| p2 (mm) | F_int p2 (N) "
          "| mean F_int p2 (N) |", "|---|---|---|---|---|---|---|"]
    for sid, steps in d["steps"].items():
        for lab, m in steps.items():
            L.append(f"| {sid} | {lab} | {m['p1']['max_e']:.2f} | {m['p2']['max_e']:.2f} | {m['e2_meas']:.2f} | "
                     f"{_f(m['p2'])} | {m['p2']['f_mean']:.0f} |")
    L += ["", "e is the true error; the encoder's error is X_measured − X^d on workstation 1, what the thesis's figures "
          "could show: with a scale error ε1 the servoed reading reaches X^d while the true position is short by "
          "≈ ε1·X^d, so the two differ most where X^d is large and the error small (P-control, R19).", ""]
    # ---- experiments 2 vs 3 and the P gain
    ex = d["exp"]
    p, pz = ex["P-control 2000 V/m (R17)"]["p2"], ex["P-control, ε = 0"]["p2"]
    q, qz = ex["DSC K_int 0 (R17b)"]["p2"], ex["DSC K_int 0, ε = 0"]["p2"]
    qc, qg = ex["DSC K_int 0, X^d at the receiver's clock"]["p2"], ex["DSC K_int 0, Γ_z = 10"]["p2"]
    rows = d["pgain"]
    on = [r for r in rows if r["eps"] == [0.005, 0.002]]
    off = [r for r in rows if r["eps"] == [0.0, 0.0]]
    neg = [r for r in rows if r["eps"] == [-0.005, 0.002]]
    k = d["k_spring"]
    travel = float(load_scenario("R17").reference["travel"])
    eps_on, eps_neg = EPS_CASES[1][1], EPS_CASES[2][1]
    pred_on, pred_neg = k * (eps_on[0] - eps_on[1]) * travel, k * (eps_neg[0] - eps_neg[1]) * travel
    g_nom = float(load_scenario("R17").controller_spec()["gain"])
    g_lo, g_hi = P_GAINS[1], P_GAINS[-1]
    def far(rs: Sequence[Mapping[str, Any]], g: float) -> float:
        value: float = next(r["far"] for r in rs if r["gain"] == g)
        return value

    L += ["### Experiments 2 vs 3 with the encoder scale errors; the P gain", "",
          "| run | max \\|e\\| p2 (mm) | F_int p2 (N) |", "|---|---|---|"]
    for lab, m in ex.items():
        L.append(f"| {lab} | {m['p2']['max_e']:.2f} | {_f(m['p2'])} |")
    L += ["",
          f"*Hypothesis confirmed for P-control:* with the scale errors each actuator servoes its own reading to X^d, "
          f"the pistons differ by (ε1 − ε2)·X^d and the {k / 1e3:.1f} N/mm object turns that into k(ε1 − ε2)X^d = "
          f"{pred_on:.0f} N at the far end of the travel ({EPS_CASES[1][0]}; {pred_neg:.0f} N with {EPS_CASES[2][0]}). "
          f"The run gives {far(on, g_nom):.0f} N and {far(neg, g_nom):.0f} N there at {g_nom:.0f} V/m, and the far-end "
          f"force is gain-independent as the thesis observed: {far(on, g_lo):.0f} … {far(on, g_hi):.0f} N from "
          f"{g_lo:.0f} to {g_hi:.0f} V/m (the valve integrates the position error, so the steady fight is set by the "
          f"encoders, not the gain); without scale errors it is {far(off, g_lo):.0f} … {far(off, g_hi):.0f} N. The maximum over "
          f"the period (which includes the velocity-error part that falls with the gain) goes from "
          f"{on[0]['f2']:.0f} N at {on[0]['gain']:.0f} V/m to {on[-1]['f2']:.0f} N at {on[-1]['gain']:.0f} V/m with the "
          f"scale errors, against {off[0]['f2']:.0f} → {off[-1]['f2']:.0f} N without. The DSC without force feedback "
          f"does not fight (its object position is one encoder; its position stiffness K_d λ is far below the "
          f"object's): with Γ_z = 10, so that the cycle of the printed gains does not mask it, its far-end force is "
          f"{d['dsc_far']['on']:.0f} N with the scale errors and {d['dsc_far']['off']:.0f} N without. It is *not* much "
          f"smaller than P-control with "
          f"Table 8.1's Γ_z = 1: {_f(q)} N against {_f(p)} N (without scale errors {_f(qz)} vs {_f(pz)} N). The "
          f"kilonewton force of the model before ({_f(qc)} N) is gone with X^d travelling with the position (next "
          f"subsection); what remains is the bursts at the velocity reversals and the persistent line of Γ_z = 1 (below): with Ch. 7's "
          f"Γ_z = 10 the DSC gives {_f(qg)} N, {max(p['f_abs'], 1) / max(qg['f_abs'], 1):.0f}× smaller than P-control — "
          f"the thesis's ordering.", "",
          f"![P gain sweep: max |F_int| and the far-end F_int against the gain, scale errors on/off]({link['p_gain']})", "",
          f"![Experiments 2 vs 3: P-control against DSC K_int 0 (shipped, with X^d at the receiver's clock, and with Γ_z = 10)]({link['exp2_vs_3']})", ""]
    # ---- the delay's mechanism
    de = d["drift_est"]
    dr = d["drift"]
    before17b = d["steps"]["R17b"]["before (ε = 0, X^d at the receiver's clock)"]["p2"]["f_abs"]
    L += [f"### Why one sample of delay gave {before17b / 1e3:.1f} kN: the σ̂0 adaptation integrates a pairing offset", "",
          "Each workstation runs its own copy of the controller and adapts its own estimates. With X^d at the "
          "receiver's own clock, workstation 2 pairs a position one sample old with the current X^d, so its error "
          "is off by −Ẋ·T and its s = ė + λe by ≈ −λẊT. A lag alone through K_d gives K_d λ Ẋ T ≈ a newton; but the "
          "friction-parameter law σ̂0' = −w_σ0 ẑ0 s integrates the offset with ẑ0 ≈ sgn(ẋ) F_sl/σ0, a product of one "
          "sign in both directions, so the two copies' σ̂0 drift apart by w_σ0 λ T (F_sl/σ0) per metre travelled and "
          f"their F̂_fc = σ̂0 ẑ0 by w_σ0 λ T F_sl² D/σ0² = {de['per_stroke']:.0f} N per {de['travel']:.2f} m stroke "
          f"(w_σ0 = {de['w']:.0e}, λ = {de['lambda']:.0f}, T = {de['T'] * 1e3:.0f} ms, F_sl = {de['f_sl']:.0f} N, "
          f"σ0 = {de['sigma0']:.0e}), {de['after_3']:.0f} N after three strokes. Measured (R17b with Γ_z = 10 so that "
          f"the persistent line does not mask it; the slow part of F_int, its {SLOW_WINDOW}-sample moving mean, period 2): "
          + ", ".join(f"{lab} ±{v:.0f} N" for lab, v in dr.items())
          + ". Switching off σ̂0's adaptation or the delay removes it, and so does pairing X^d with the position: "
          "the mechanism is an integrator fed by a constant-sign error offset, not the lag.", "",
          "*Which path the rig had.* Section 8.2.3 takes actuator 1's encoder as the object position (\"better "
          "accuracy\"); 8.2.1 says Workstation 2 \"has the object position\" and sends desired and actual positions, "
          f"velocities and desired accelerations to Workstation 1 (8.1's round-trip errors, {100 * eps0[0]:g} % for "
          f"actuator 1 and {100 * eps0[1]:g} % for actuator 2, would favour actuator 2, contradicting 8.2.3). What 8.2.1 "
          "does fix is that X^d "
          "travels with the position (`reference_source = \"sender\"`, now the default). For the sensor, the runs "
          "decide:", "",
          "| scenario | object position | max \\|e\\| p1 (mm) | max \\|e\\| p2 (mm) | F_int p2 (N) |", "|---|---|---|---|---|"]
    for sid, v in d["paths"].items():
        for lab, m in v.items():
            L.append(f"| {sid} | {lab} | {m['p1']['max_e']:.2f} | {m['p2']['max_e']:.2f} | {_f(m['p2'])} |")
    pa = d["paths"]["R16"]
    L += ["", f"Actuator 2's encoder as the object position (fed back non-collocated to actuator 1 over the network) "
          f"gives {pa['actuator 2' + chr(39) + 's encoder (WS 2 → WS 1), X^d with it']['p2']['max_e']:.1f} mm and "
          f"{_f(pa['actuator 2' + chr(39) + 's encoder (WS 2 → WS 1), X^d with it']['p2'])} N in R16, far from the "
          f"thesis's < 1 mm and ±200 N; actuator 1's with X^d travelling with it gives "
          f"{pa['actuator 1' + chr(39) + 's encoder, X^d with it (shipped)']['p2']['max_e']:.2f} mm and "
          f"{_f(pa['actuator 1' + chr(39) + 's encoder, X^d with it (shipped)']['p2'])} N. The scenarios therefore keep "
          "8.2.3's sensor (`object_position = \"actuator1\"`) with 8.2.1's message content (`reference_source = "
          "\"sender\"`); the other paths stay options.", ""]
    # ---- the 14–19 Hz line
    sp, mo = d["spec"], d["modes"]
    L += [f"### The {LINE_BAND[0]:g}–{LINE_BAND[1]:g} Hz line: a limit cycle of the printed Γ_z = 1 (physics)", "",
          f"Largest spectral line of e, F_int and u₁ in period 2 ({FFT_BAND[0]:g}–{FFT_BAND[1]:g} Hz, 9th-order trend "
          "removed):", "",
          "| run | e: Hz | e: µm | F_int: Hz | F_int: N | u₁: Hz | u₁: V |", "|---|---|---|---|---|---|---|"]
    for lab, s in sp.items():
        L.append(f"| {lab} | {s['fe']:.1f} | {s['ae']:.0f} | {s['ff']:.1f} | {s['af']:.1f} | {s['fu']:.1f} | {s['au']:.2f} |")
    def split(rows: list[dict[str, float]]) -> tuple[list[dict[str, float]], list[dict[str, float]]]:
        mid = [r for r in rows if REVERSAL_MARGIN <= r["t"] % (PERIOD / 2) <= PERIOD / 2 - REVERSAL_MARGIN]
        return mid, [r for r in rows if r not in mid]

    r16t, r16r = split(d["modes_t"]["R16 (shipped)"])
    nd, ndr = split(d["modes_t"]["R16, no delay"])
    gz, gzr = split(d["modes_t"]["R16, Γ_z = 10"])
    L += ["", f"The whole loop ({d['n_plant']} plant states with spools and bristles, both workstations' "
          f"{d['n_xc']} controller states each, velocity filters, delay slots: {r16t[0]['n']} states) linearized by "
          "central differences of its one-sample map about the R16 "
          f"trajectory (noise and quantization off) gives, away from the reversals (at least {REVERSAL_MARGIN:g} s from them), a mode "
          f"whose eigenvalue sits at |z| ≈ 1: with the delay {min(r['f'] for r in r16t):.1f}–{max(r['f'] for r in r16t):.1f} Hz, "
          f"|z| {min(r['abs_z'] for r in r16t):.4f}–{max(r['abs_z'] for r in r16t):.4f}; without it "
          f"{min(r['f'] for r in nd):.1f}–{max(r['f'] for r in nd):.1f} Hz, |z| {min(r['abs_z'] for r in nd):.4f}–"
          f"{max(r['abs_z'] for r in nd):.4f}; with Γ_z = 10 {min(r['f'] for r in gz):.1f}–{max(r['f'] for r in gz):.1f} Hz, "
          f"|z| {min(r['abs_z'] for r in gz):.4f}–{max(r['abs_z'] for r in gz):.4f}. Near the reversals, where the "
          "observers' leak |ẋ|/g vanishes and ẑ0 integrates −s/Γ_z0 through σ̂0 (an integral position feedback of gain "
          f"σ̂0λ/Γ_z0), the largest |z| of the band's mode is {max(r['abs_z'] for r in r16r):.4f} with the delay, "
          f"{max(r['abs_z'] for r in ndr):.4f} without it and {max(r['abs_z'] for r in gzr):.4f} with Γ_z = 10. "
          "At mid-stroke (t = 1.25 s): "
          + "; ".join(f"{lab} {m['f']:.1f} Hz, |z| {m['abs_z']:.4f}" if np.isfinite(m["f"]) else
                      f"{lab} none in the band (largest |z| {m['max_abs_z']:.4f})" for lab, m in mo.items())
          + f". The tool reproduces a line where the answer is plain: P-control's least-damped mode above the band is "
          f"at {d['p_mode']['f']:.1f} Hz (|z| {d['p_mode']['abs_z']:.4f}), its simulated e line at "
          f"{sp['R17 P-control']['fe']:.1f} Hz. Without the delay the small-signal mode is the line (marginal, in its "
          "band). With the delay the small-signal mode is slower and at most marginal, yet the simulated line persists even without noise and quantization "
          f"({sp['R16, no noise or quantization']['fe']:.1f} Hz, {sp['R16, no noise or quantization']['ae']:.0f} µm): "
          "it is a large-amplitude cycle, not a small-signal instability — at mid-stroke piston 1's speed swings by "
          f"{d['cycle']['v_fast_std']:.3f} m/s (standard deviation) about {d['cycle']['v_mean']:.3f} m/s (minimum "
          f"{d['cycle']['v_min']:.3f} m/s), so the rate |ẋ|/g in the observers' bilinear terms (|ẋ|/g)ẑ swings by "
          f"{100 * d['cycle']['v_fast_std'] / d['cycle']['v_mean']:.0f} % of its operating value. The switch-offs decide: without noise or quantization and with Γ_z = 10 the line is gone "
          f"({sp['R16, Γ_z = 10, no noise or quantization']['ae']:.0f} µm, {sp['R16, Γ_z = 10, no noise or quantization']['au']:.2f} V; "
          f"with noise, Γ_z = 10 leaves a noise-driven {sp['R16, Γ_z = 10']['fe']:.1f} Hz component of "
          f"{sp['R16, Γ_z = 10']['ae']:.0f} µm); it is absent under P-control ({sp['R17 P-control']['ae']:.0f} µm), "
          "there with or without the delay "
          f"({sp['R16 (shipped)']['ae']:.0f} vs {sp['R16, no delay']['ae']:.0f} µm), a 500 Hz velocity filter "
          f"reduces it to {sp['R16, velocity filter 500 Hz']['ae']:.0f} µm, and Γ_z = 10 reduces its valve and force "
          f"content from {sp['R16 (shipped)']['au']:.2f} V / {sp['R16 (shipped)']['af']:.1f} N to "
          f"{sp['R16, Γ_z = 10']['au']:.2f} V / {sp['R16, Γ_z = 10']['af']:.1f} N. Verdict: physics of Table 8.1's "
          "observer gains with a 50 Hz velocity filter, not a code defect.", "",
          f"![Spectra of e and F_int in period 2]({link['spectrum']})", "",
          f"![Least-damped mode of the linearized loop along the first period]({link['modes']})", ""]
    # ---- artefacts
    fh, enc, bu = d["fhat"], d["encoder"], d["bursts"]
    L += ["### The other artefacts of R16", "",
          f"*F̂_fc of {fh['before']['peak_true_speed'] / 1e3:.1f} kN — a reporting defect, fixed, plus physics.* The channel evaluated σ̂1(|ẋ|/g)ẑ1 with the "
          f"plant's true piston speed, while the controller uses its filtered measurement: in the model before, the "
          f"peak was {fh['before']['peak_true_speed']:.0f} N with the true speed and {fh['before']['peak']:.0f} N with "
          f"the speed the controller used (t = {fh['before']['t']:.2f} s). The channel now uses the recorded "
          f"`xdot_piston_ws1_*`. What remains is the design with Γ_z1 = 1: in a burst ẑ1 → ≈ s/Γ_z1 (|ẑ1| up to "
          f"{fh['before']['z1_max']:.2f} m, against a physical bristle deflection of a few mm), so F̂_fc carries "
          f"−σ̂1(|ẋ|/g)s/Γ_z1; shipped R16 peaks at {fh['shipped']['peak']:.0f} N (true speed "
          f"{fh['shipped']['v_true']:+.2f} m/s, measured {fh['shipped']['v_meas']:+.2f} m/s) against A·P_s = "
          f"{d['a_ps']:.0f} N and |F_fc| ≤ {fh['shipped']['ffc_max']:.0f} N; with Γ_z = 10 it peaks at "
          f"{fh['shipped, Γ_z = 10']['peak']:.0f} N. The estimates are not at their projection bounds "
          f"(the DSC defaults, a decade either side of nominal): σ̂0 spans {fh['shipped']['s0_rel'][0]:.2f}–{fh['shipped']['s0_rel'][1]:.2f} × "
          f"nominal and σ̂1 {fh['shipped']['s1_rel'][0]:.2f}–{fh['shipped']['s1_rel'][1]:.2f} × nominal over the run, "
          "and the observer laws are those of the friction_comp tests (error dynamics of (7.11)–(7.12)); no controller "
          "code was changed.", "",
          "*Finer encoder worse — an effect of the pairing defect, gone.* Period 2 of R16:", "",
          "| model | encoder | max \\|e\\| (mm) | max \\|F_int\\| (N) |", "|---|---|---|---|"]
    for (model, res_m), m in enc.items():
        L.append(f"| {model} | {res_m * 1e3:g} mm | {m['p2']['max_e']:.2f} | {m['p2']['f_abs']:.0f} |")
    L += ["", "With X^d at the receiver's clock the σ̂0 copies drift apart at a rate set by the whole run's history, so "
          "small changes (the encoder) moved the outcome by hundreds of newtons; with X^d travelling with the "
          "position the resolution changes little.", "",
          f"*First-period bursts (±{bu['before']['p1']['max_e']:.1f} mm, bang-bang ±{bu['before']['p1']['peak_u']:.0f} V) "
          "— physics of Γ_z = 1.* Period 1 of R16:", "",
          "| variant | max \\|e\\| p1 (mm) | saturated time p1 (s) | peak \\|u\\| p1 (V) | max \\|e\\| p2 (mm) |", "|---|---|---|---|---|"]
    for lab, m in bu.items():
        L.append(f"| {lab} | {m['p1']['max_e']:.2f} | {m['p1']['sat']:.3f} | {m['p1']['peak_u']:.1f} | {m['p2']['max_e']:.2f} |")
    L += ["", f"Only Γ_z = 10 removes the saturation ({bu['Γ_z = 10']['p1']['sat']:.3f} s, "
          f"{bu['Γ_z = 10']['p1']['max_e']:.2f} mm); neither the delay, the velocity filter nor the adaptation does: "
          "the bursts are the unstable phases of the observer mode at the reversals (previous subsection), with the "
          "initial estimates' errors as their trigger. The printed Γ_z = 1 stays in the scenarios (it is Table 8.1); "
          "the report shows Γ_z = 10 beside it.", ""]
    return L


def explains() -> dict[str, str]:
    """The rig rows this section explains."""
    return {sid: HEADING for sid in ("R16", "R17", "R17b", "R19")}
