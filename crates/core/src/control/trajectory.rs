//! Object reference trajectories X^d(t) with analytic time derivatives up to
//! third order (SPEC §6, "References").
//!
//! A [`ReferenceConfig`] is the serde description (the same field names are
//! used in scenario TOML files, with `type = "step" | "steps" | "ptp" | "sine"`);
//! [`Reference::new`] validates it and precomputes the timing, and
//! [`Reference::eval`] gives one [`RefSample`] (pose, velocity, acceleration,
//! jerk) at any time without allocating. [`Reference::eval_dual`] packs the
//! same numbers as dual numbers whose ε parts are the time derivatives, so
//! that controllers can differentiate along time exactly.
//!
//! Poses are (x, y, ψ) in (m, m, rad). Where a reference moves along a
//! direction in (x, y, ψ) space (the `ptp` segment, the `sine` axis) lengths
//! and speeds are Euclidean in that space, with 1 rad counted as 1 m: for the
//! purely translational references of SPEC §6 this is the ordinary length.
//!
//! Continuity of the references:
//! - `step`, `steps`: piecewise constant, the pose jumps at each step time
//!   (right-continuous: at `times[k]` the value is already `poses[k]`);
//!   all derivatives are zero.
//! - `ptp`: C³ everywhere (in fact C⁴), including the start and the end of the
//!   motion, where it joins the held poses.
//! - `sine`: C² at the joins between segments and at the end (position,
//!   velocity and acceleration continuous; the jerk jumps), discontinuous in
//!   velocity at t = 0 (the start transient of SPEC §6).

use nalgebra::Vector3;
use num_dual::Dual64;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Rest pose X0 of the canonical benchmark (SPEC §2): object centre (m, m, rad).
pub const REST_POSE: [f64; 3] = [1.15, -0.55, 0.0];

/// Length of the "start transient" reported separately for the sine (s, SPEC §6).
pub const START_TRANSIENT: f64 = 1.0;

/// How long the last (or only) pose of a `step`/`steps` reference is held in
/// [`Reference::duration_hint`] when there is no previous step interval to copy (s).
pub const DEFAULT_HOLD: f64 = 10.0;

/// Object-centre offsets (Δx, Δy) of the step series R3 from the rest pose (m, SPEC §6).
const R3_OFFSETS: [[f64; 2]; 7] = [[0.0, 0.2], [0.1, 0.2], [0.1, 0.3], [-0.1, 0.3], [-0.1, 0.1], [0.05, 0.05], [0.0, 0.2]];

/// How long each pose of the step series R3 is held (s, SPEC §6).
const R3_HOLD: f64 = 10.0;

/// Largest value of S′ for the 7th-order smoothstep S: S′(1/2) = 140/64 = 35/16.
const SMOOTHSTEP_PEAK_SLOPE: f64 = 35.0 / 16.0;

/// One sample of a reference: pose X^d and its first three time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// Pose X^d (m, m, rad).
    pub x: Vector3<f64>,
    /// Velocity Ẋ^d (m/s, m/s, rad/s).
    pub v: Vector3<f64>,
    /// Acceleration Ẍ^d (m/s², m/s², rad/s²).
    pub a: Vector3<f64>,
    /// Jerk X^d‴ (m/s³, m/s³, rad/s³).
    pub j: Vector3<f64>,
}

impl RefSample {
    /// A pose held still: all derivatives zero.
    fn hold(x: Vector3<f64>) -> Self {
        RefSample { x, v: Vector3::zeros(), a: Vector3::zeros(), j: Vector3::zeros() }
    }
}

/// Serde description of a reference trajectory (the same field names are used
/// in scenario TOML files; `type` selects the variant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ReferenceConfig {
    /// Hold a pose (regulation): X^d(t) = pose.
    Step {
        /// The pose to hold (m, m, rad).
        pose: [f64; 3],
    },
    /// Piecewise-constant poses: `poses[k]` from `times[k]` on.
    Steps {
        /// Switching times (s): `times[0] = 0`, strictly increasing.
        times: Vec<f64>,
        /// The poses (m, m, rad), one per entry of `times`.
        poses: Vec<[f64; 3]>,
    },
    /// C³ point-to-point motion along the straight segment from `start` to
    /// `start + delta`: the speed along the path rises from 0 to a cruise
    /// speed with a 7th-order-smoothstep ramp, cruises, and falls back to 0
    /// with the mirror-image ramp (see [`Reference`] for the timing).
    Ptp {
        /// Start pose (m, m, rad), held before `t0`.
        start: [f64; 3],
        /// Displacement (m, m, rad); must be non-zero.
        delta: [f64; 3],
        /// Peak speed along the path (m/s); reached only if the path is long enough.
        v_max: f64,
        /// Peak acceleration along the path (m/s²).
        a_max: f64,
        /// Time at which the motion starts (s, ≥ 0).
        #[serde(default)]
        t0: f64,
    },
    /// Sequence of sinusoidal segments about `center` along `axis`: segment k
    /// is X^d = center + axis·A_k sin(2π f_k (t − t_k)), starting at its own
    /// phase 0 (at the centre) at t_k and lasting `periods[k]` whole periods.
    /// Positions (at the centre) and accelerations (zero) always join; the
    /// velocities join when A_k f_k is the same for all segments (SPEC §6:
    /// 2π·0.1·0.2 = 2π·0.02·1 = 0.04π m/s); the jerks jump. At t = 0 the
    /// reference starts at the centre with velocity axis·2π A_0 f_0 (a plant at
    /// rest sees a start transient); after the last segment the centre is held.
    Sine {
        /// Centre pose (m, m, rad).
        center: [f64; 3],
        /// Direction of the oscillation in (x, y, ψ) space; normalized when built.
        axis: [f64; 3],
        /// Amplitude of each segment (m, ≥ 0).
        amplitudes: Vec<f64>,
        /// Frequency of each segment (Hz, > 0).
        frequencies: Vec<f64>,
        /// Duration of each segment in periods (a positive whole number).
        periods: Vec<f64>,
    },
    /// Back-and-forth travel from rest (the rig reference of thesis Section
    /// 8.3): X^d(t) = start + axis · (travel/2)(1 − cos 2πf t) for
    /// 0 ≤ t ≤ periods/f, then the start pose is held. Starts and ends at rest
    /// (the acceleration jumps to (travel/2)(2πf)² at t = 0).
    Travel {
        /// Start pose (m, m, rad).
        start: [f64; 3],
        /// Direction of the travel in (x, y, ψ) space; normalized when built.
        axis: [f64; 3],
        /// Travel distance, the peak-to-peak amplitude (m, ≥ 0).
        travel: f64,
        /// Frequency (Hz, > 0).
        frequency: f64,
        /// Duration in periods (a positive whole number).
        periods: f64,
    },
}

/// The step series R3 of SPEC §6: object-centre offsets (0, +0.2), (+0.1, +0.2),
/// (+0.1, +0.3), (−0.1, +0.3), (−0.1, +0.1), (+0.05, +0.05), (0, +0.2) m from
/// the rest pose [`REST_POSE`], ψ = 0, each held 10 s (times 0, 10, …, 60 s).
pub fn r3_step_series() -> ReferenceConfig {
    let times = (0..R3_OFFSETS.len()).map(|k| k as f64 * R3_HOLD).collect();
    let poses = R3_OFFSETS.iter().map(|d| [REST_POSE[0] + d[0], REST_POSE[1] + d[1], 0.0]).collect();
    ReferenceConfig::Steps { times, poses }
}

/// The "lift" reference of SPEC §6: a step to `rest + (0, dy, 0)` (m), measured
/// from the rest pose (not from the settled pose).
pub fn lift(rest: [f64; 3], dy: f64) -> ReferenceConfig {
    ReferenceConfig::Step { pose: [rest[0], rest[1] + dy, rest[2]] }
}

/// Precomputed point-to-point motion.
#[derive(Debug, Clone, PartialEq)]
struct Ptp {
    start: Vector3<f64>,
    delta: Vector3<f64>,
    /// Path length |delta|.
    len: f64,
    t0: f64,
    /// Cruise speed (= v_max when the path is long enough).
    v_c: f64,
    /// Duration of each ramp.
    t_a: f64,
    /// Duration of the cruise (0 when v_max is not reached).
    t_c: f64,
}

/// Precomputed sine segment.
#[derive(Debug, Clone, PartialEq)]
struct SineSegment {
    /// Start time t_k (s).
    t_start: f64,
    /// End time t_k + periods_k / f_k (s).
    t_end: f64,
    /// Amplitude (m).
    amp: f64,
    /// Frequency (Hz), for labels.
    freq: f64,
    /// Angular frequency 2π f (rad/s).
    omega: f64,
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Steps { times: Vec<f64>, poses: Vec<Vector3<f64>>, hold: f64 },
    Ptp(Ptp),
    Sine { center: Vector3<f64>, axis: Vector3<f64>, segs: Vec<SineSegment> },
    Travel { start: Vector3<f64>, axis: Vector3<f64>, half: f64, omega: f64, freq: f64, t_end: f64 },
}

/// A validated reference trajectory, built from a [`ReferenceConfig`].
///
/// Point-to-point timing. Let L = |delta|, e = delta / L, and let
/// S(u) = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷ be the 7th-order smoothstep (S(0) = 0,
/// S(1) = 1, S′, S″, S‴ zero at both ends, S(u) + S(1 − u) = 1). Its
/// derivatives are S′(u) = 140u³(1 − u)³ (largest at u = ½: 35/16) and
/// S″(u) = 420u²(1 − u)²(1 − 2u), and its integral is
/// I(u) = ∫₀ᵘ S = 7u⁵ − 14u⁶ + 10u⁷ − (5/2)u⁸, I(1) = ½.
/// With τ = t − t0 and the ramp time T_a, the speed along the path is
/// - ramp up, 0 ≤ τ < T_a: ṡ = v_c S(τ/T_a), so s = v_c T_a I(τ/T_a),
///   s̈ = v_c S′/T_a, s⃛ = v_c S″/T_a²; it covers v_c T_a / 2;
/// - cruise, T_a ≤ τ < T_a + T_c: ṡ = v_c, covering v_c T_c;
/// - ramp down, the mirror image: s(t) = L − s_up(T − τ) with T = 2T_a + T_c.
///
/// The peak acceleration is v_c (35/16) / T_a, so T_a = 35 v_c / (16 a_max)
/// makes it exactly a_max, and the distance is v_c T_a + v_c T_c = L.
/// With v_c = v_max this needs L ≥ 35 v_max² / (16 a_max) (so that T_c ≥ 0).
/// For a shorter path there is no cruise (T_c = 0) and v_c is lowered until
/// the two ramps alone cover L: v_c T_a = 35 v_c² / (16 a_max) = L, i.e.
/// v_c = √(16 a_max L / 35) < v_max; the peak acceleration is still exactly
/// a_max (and this is the fastest motion of this shape within both limits).
/// Both cases are v_c = min(v_max, √(16 a_max L / 35)), T_c = L / v_c − T_a.
/// X^d = start + delta·(s / L), so the end pose start + delta is reached exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    cfg: ReferenceConfig,
    kind: Kind,
}

/// `Error::config` for a field of the reference.
fn err(field: &str, message: impl Into<String>) -> Error {
    Error::config(format!("reference.{field}"), message)
}

fn check_vec3(field: &str, v: &[f64; 3]) -> Result<Vector3<f64>> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(err(&format!("{field}[{i}]"), format!("must be finite, got {}", v[i])));
    }
    Ok(Vector3::from(*v))
}

fn check_positive(field: &str, x: f64) -> Result<f64> {
    if !(x.is_finite() && x > 0.0) {
        return Err(err(field, format!("must be positive and finite, got {x}")));
    }
    Ok(x)
}

/// Up-ramp of the point-to-point profile at time τ into the ramp:
/// (s, ṡ, s̈, s⃛) along the path.
#[inline]
fn ramp_up(v_c: f64, t_a: f64, tau: f64) -> [f64; 4] {
    let u = tau / t_a;
    let w = 1.0 - u;
    let u2 = u * u;
    let u3 = u2 * u;
    let u4 = u2 * u2;
    let u5 = u4 * u;
    // I(u) = 7u⁵ − 14u⁶ + 10u⁷ − 5/2 u⁸, S = I′, S′ = 140u³(1−u)³, S″ = 420u²(1−u)²(1−2u)
    let i = u5 * (7.0 + u * (-14.0 + u * (10.0 - 2.5 * u)));
    let s = u4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
    let ds = 140.0 * u3 * w * w * w;
    let dds = 420.0 * u2 * w * w * (1.0 - 2.0 * u);
    [v_c * t_a * i, v_c * s, v_c * ds / t_a, v_c * dds / (t_a * t_a)]
}

impl Ptp {
    fn new(start: Vector3<f64>, delta: Vector3<f64>, v_max: f64, a_max: f64, t0: f64) -> Result<Self> {
        let len = delta.norm();
        if len == 0.0 {
            return Err(err("delta", "must be non-zero"));
        }
        // See the doc comment of `Reference`: the two ramps at v_max cover
        // 35 v_max² / (16 a_max); if that is not shorter than L there is no
        // cruise (T_c = 0 exactly) and v_c = √(16 a_max L / 35).
        let (v_c, t_c) = if SMOOTHSTEP_PEAK_SLOPE * v_max * v_max / a_max < len {
            (v_max, len / v_max - SMOOTHSTEP_PEAK_SLOPE * v_max / a_max)
        } else {
            ((a_max * len / SMOOTHSTEP_PEAK_SLOPE).sqrt(), 0.0)
        };
        let t_a = SMOOTHSTEP_PEAK_SLOPE * v_c / a_max;
        if !(t0 + 2.0 * t_a + t_c).is_finite() || t_a <= 0.0 {
            return Err(err("v_max", format!("gives a motion time that is not finite (v_max {v_max}, a_max {a_max}, |delta| {len})")));
        }
        Ok(Ptp { start, delta, len, t0, v_c, t_a, t_c })
    }

    fn duration(&self) -> f64 {
        2.0 * self.t_a + self.t_c
    }

    fn eval(&self, t: f64) -> RefSample {
        let tau = t - self.t0;
        let total = self.duration();
        if tau <= 0.0 {
            return RefSample::hold(self.start);
        }
        if tau >= total || tau.is_nan() {
            return RefSample::hold(self.start + self.delta);
        }
        let [s, ds, dds, ddds] = if tau < self.t_a {
            ramp_up(self.v_c, self.t_a, tau)
        } else if tau < self.t_a + self.t_c {
            [self.v_c * (0.5 * self.t_a + (tau - self.t_a)), self.v_c, 0.0, 0.0]
        } else {
            let [s, ds, dds, ddds] = ramp_up(self.v_c, self.t_a, total - tau);
            [self.len - s, ds, -dds, ddds]
        };
        let e = self.delta / self.len;
        RefSample { x: self.start + self.delta * (s / self.len), v: e * ds, a: e * dds, j: e * ddds }
    }
}

impl Reference {
    /// Validate `cfg` and precompute the timing. Errors name the offending
    /// field, e.g. `reference.v_max` or `reference.poses[2][1]`.
    pub fn new(cfg: &ReferenceConfig) -> Result<Self> {
        let kind = match cfg {
            ReferenceConfig::Step { pose } => {
                let pose = check_vec3("pose", pose)?;
                Kind::Steps { times: vec![0.0], poses: vec![pose], hold: DEFAULT_HOLD }
            }
            ReferenceConfig::Steps { times, poses } => {
                if times.is_empty() {
                    return Err(err("times", "must not be empty"));
                }
                if poses.len() != times.len() {
                    return Err(err("poses", format!("has {} entries, `times` has {}", poses.len(), times.len())));
                }
                if times[0] != 0.0 {
                    return Err(err("times[0]", format!("must be 0, got {}", times[0])));
                }
                for k in 1..times.len() {
                    if !(times[k].is_finite() && times[k] > times[k - 1]) {
                        return Err(err(
                            &format!("times[{k}]"),
                            format!("must be finite and greater than times[{}] = {}, got {}", k - 1, times[k - 1], times[k]),
                        ));
                    }
                }
                let poses = poses
                    .iter()
                    .enumerate()
                    .map(|(k, p)| check_vec3(&format!("poses[{k}]"), p))
                    .collect::<Result<Vec<_>>>()?;
                let n = times.len();
                let hold = if n >= 2 { times[n - 1] - times[n - 2] } else { DEFAULT_HOLD };
                Kind::Steps { times: times.clone(), poses, hold }
            }
            ReferenceConfig::Ptp { start, delta, v_max, a_max, t0 } => {
                let start = check_vec3("start", start)?;
                let delta = check_vec3("delta", delta)?;
                let v_max = check_positive("v_max", *v_max)?;
                let a_max = check_positive("a_max", *a_max)?;
                if !(t0.is_finite() && *t0 >= 0.0) {
                    return Err(err("t0", format!("must be finite and ≥ 0, got {t0}")));
                }
                Kind::Ptp(Ptp::new(start, delta, v_max, a_max, *t0)?)
            }
            ReferenceConfig::Sine { center, axis, amplitudes, frequencies, periods } => {
                let center = check_vec3("center", center)?;
                let axis = check_vec3("axis", axis)?;
                let norm = axis.norm();
                if !(norm > 0.0 && norm.is_finite()) {
                    return Err(err("axis", "must be a non-zero vector"));
                }
                let axis = axis / norm;
                if amplitudes.is_empty() {
                    return Err(err("amplitudes", "must not be empty"));
                }
                if frequencies.len() != amplitudes.len() {
                    return Err(err(
                        "frequencies",
                        format!("has {} entries, `amplitudes` has {}", frequencies.len(), amplitudes.len()),
                    ));
                }
                if periods.len() != amplitudes.len() {
                    return Err(err("periods", format!("has {} entries, `amplitudes` has {}", periods.len(), amplitudes.len())));
                }
                let mut segs = Vec::with_capacity(amplitudes.len());
                let mut t = 0.0;
                for k in 0..amplitudes.len() {
                    let amp = amplitudes[k];
                    if !(amp.is_finite() && amp >= 0.0) {
                        return Err(err(&format!("amplitudes[{k}]"), format!("must be finite and ≥ 0, got {amp}")));
                    }
                    let freq = check_positive(&format!("frequencies[{k}]"), frequencies[k])?;
                    let per = check_positive(&format!("periods[{k}]"), periods[k])?;
                    if per.fract() != 0.0 {
                        return Err(err(&format!("periods[{k}]"), format!("must be a whole number of periods, got {per}")));
                    }
                    let t_end = t + per / freq;
                    if !t_end.is_finite() {
                        return Err(err(&format!("periods[{k}]"), "gives a segment end time that is not finite"));
                    }
                    segs.push(SineSegment { t_start: t, t_end, amp, freq, omega: 2.0 * std::f64::consts::PI * freq });
                    t = t_end;
                }
                Kind::Sine { center, axis, segs }
            }
            ReferenceConfig::Travel { start, axis, travel, frequency, periods } => {
                let start = check_vec3("start", start)?;
                let axis = check_vec3("axis", axis)?;
                let norm = axis.norm();
                if !(norm > 0.0 && norm.is_finite()) {
                    return Err(err("axis", "must be a non-zero vector"));
                }
                if !(travel.is_finite() && *travel >= 0.0) {
                    return Err(err("travel", format!("must be finite and ≥ 0, got {travel}")));
                }
                let freq = check_positive("frequency", *frequency)?;
                let per = check_positive("periods", *periods)?;
                if per.fract() != 0.0 {
                    return Err(err("periods", format!("must be a whole number of periods, got {per}")));
                }
                Kind::Travel { start, axis: axis / norm, half: 0.5 * travel, omega: 2.0 * std::f64::consts::PI * freq, freq, t_end: per / freq }
            }
        };
        Ok(Reference { cfg: cfg.clone(), kind })
    }

    /// The configuration this reference was built from.
    pub fn config(&self) -> &ReferenceConfig {
        &self.cfg
    }

    /// Pose and its first three time derivatives at time `t` (s); allocation-free.
    ///
    /// Before the start (t < 0, or t < t0 for `ptp`) the start pose is held
    /// with zero derivatives; after the end the end pose (`ptp`), the last
    /// pose (`steps`) or the centre (`sine`) is held with zero derivatives.
    /// Step references are right-continuous: at `times[k]` the value is `poses[k]`.
    pub fn eval(&self, t: f64) -> RefSample {
        match &self.kind {
            Kind::Steps { times, poses, .. } => {
                let k = times.partition_point(|&tk| tk <= t).saturating_sub(1);
                RefSample::hold(poses[k])
            }
            Kind::Ptp(p) => p.eval(t),
            Kind::Sine { center, axis, segs } => {
                // segment k covers [t_start, t_end); NaN or out-of-range times hold the centre
                let k = segs.partition_point(|s| s.t_end <= t);
                match segs.get(k) {
                    Some(s) if t >= s.t_start => {
                        let (sin, cos) = (s.omega * (t - s.t_start)).sin_cos();
                        let w = s.omega;
                        let a = s.amp;
                        RefSample {
                            x: center + axis * (a * sin),
                            v: axis * (a * w * cos),
                            a: axis * (-a * w * w * sin),
                            j: axis * (-a * w * w * w * cos),
                        }
                    }
                    _ => RefSample::hold(*center),
                }
            }
            Kind::Travel { start, axis, half, omega, t_end, .. } => {
                if !(t >= 0.0 && t <= *t_end) {
                    return RefSample::hold(*start);
                }
                let (sin, cos) = (omega * t).sin_cos();
                let (h, w) = (*half, *omega);
                RefSample {
                    x: start + axis * (h * (1.0 - cos)),
                    v: axis * (h * w * sin),
                    a: axis * (h * w * w * cos),
                    j: axis * (-h * w * w * w * sin),
                }
            }
        }
    }

    /// (X^d, Ẋ^d, Ẍ^d) at time `t` as dual numbers whose ε parts are their time
    /// derivatives (Ẋ^d, Ẍ^d, X^d‴), for exact differentiation along time.
    pub fn eval_dual(&self, t: f64) -> [Vector3<Dual64>; 3] {
        let s = self.eval(t);
        let d = |re: &Vector3<f64>, eps: &Vector3<f64>| Vector3::from_fn(|i, _| Dual64::new(re[i], eps[i]));
        [d(&s.x, &s.v), d(&s.v, &s.a), d(&s.a, &s.j)]
    }

    /// Time intervals (start, end, label) for reporting metrics per segment:
    /// - `step`/`steps`: one per pose, `"step 1"`, `"step 2"`, …; the last lasts
    ///   to the end of the run (∞ here);
    /// - `ptp`: `(t0, t0 + T, "motion")`, `(t0 + T, ∞, "hold")`, preceded by
    ///   `(0, t0, "rest")` when t0 > 0;
    /// - `sine`: `(0, 1, "start transient")` (the first [`START_TRANSIENT`]
    ///   seconds, cut at the end of the first segment), then one interval per
    ///   segment labelled by its frequency, e.g. `"0.2 Hz"` (the first one
    ///   starting after the transient; a repeated label gets a suffix `" (2)"`, …).
    pub fn segments(&self) -> Vec<(f64, f64, String)> {
        match &self.kind {
            // the last step lasts to the end of the run (as the ptp hold)
            Kind::Steps { times, .. } => (0..times.len())
                .map(|k| (times[k], times.get(k + 1).copied().unwrap_or(f64::INFINITY), format!("step {}", k + 1)))
                .collect(),
            Kind::Ptp(p) => {
                let t1 = p.t0 + p.duration();
                let mut out = Vec::with_capacity(3);
                if p.t0 > 0.0 {
                    out.push((0.0, p.t0, "rest".to_string()));
                }
                out.push((p.t0, t1, "motion".to_string()));
                out.push((t1, f64::INFINITY, "hold".to_string()));
                out
            }
            Kind::Sine { segs, .. } => {
                let transient_end = START_TRANSIENT.min(segs[0].t_end);
                let mut out = vec![(0.0, transient_end, "start transient".to_string())];
                let mut labels: Vec<String> = Vec::with_capacity(segs.len());
                for s in segs {
                    let base = format!("{} Hz", s.freq);
                    let seen = labels.iter().filter(|l| **l == base).count();
                    let label = if seen == 0 { base.clone() } else { format!("{base} ({})", seen + 1) };
                    labels.push(base);
                    let t_start = s.t_start.max(transient_end);
                    if s.t_end > t_start {
                        out.push((t_start, s.t_end, label));
                    }
                }
                out
            }
            Kind::Travel { freq, t_end, .. } => vec![(0.0, *t_end, format!("{freq} Hz")), (*t_end, f64::INFINITY, "hold".to_string())],
        }
    }

    /// Natural end time (s): the last step time plus a hold (the last step
    /// interval, or [`DEFAULT_HOLD`] for a single pose), the end of the `ptp`
    /// motion, or the end of the last sine segment.
    pub fn duration_hint(&self) -> f64 {
        match &self.kind {
            Kind::Steps { times, hold, .. } => times[times.len() - 1] + hold,
            Kind::Ptp(p) => p.t0 + p.duration(),
            Kind::Sine { segs, .. } => segs[segs.len() - 1].t_end,
            Kind::Travel { t_end, .. } => *t_end,
        }
    }

    /// The reference's start point X^d(0) (m, m, rad).
    pub fn start(&self) -> Vector3<f64> {
        self.eval(0.0).x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn spec_ptp() -> ReferenceConfig {
        ReferenceConfig::Ptp { start: REST_POSE, delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 }
    }

    fn spec_sine() -> ReferenceConfig {
        ReferenceConfig::Sine {
            center: [1.15, -0.40, 0.0],
            axis: [0.0, 1.0, 0.0],
            amplitudes: vec![0.1, 0.02],
            frequencies: vec![0.2, 1.0],
            periods: vec![2.0, 5.0],
        }
    }

    fn field_of(e: Error) -> String {
        match e {
            Error::Config { field, .. } => field,
            other => panic!("expected a config error, got {other:?}"),
        }
    }

    /// 5-point central difference of `f` at `t` with step `h`.
    fn d5(f: &dyn Fn(f64) -> Vector3<f64>, t: f64, h: f64) -> Vector3<f64> {
        (f(t - 2.0 * h) - f(t - h) * 8.0 + f(t + h) * 8.0 - f(t + 2.0 * h)) / (12.0 * h)
    }

    /// Check v, a, j against finite differences of x, v, a at `times`;
    /// tolerances are relative to the largest magnitude of each derivative seen,
    /// plus the round-off of the stencil (≈ 10 ε |f| / h).
    fn check_derivatives(r: &Reference, times: &[f64]) {
        let h = 1e-4;
        let scale = |g: &dyn Fn(&RefSample) -> Vector3<f64>| {
            times.iter().map(|&t| g(&r.eval(t)).norm()).fold(0.0, f64::max).max(1e-12)
        };
        let (sx, sv, sa, sj) = (scale(&|s| s.x), scale(&|s| s.v), scale(&|s| s.a), scale(&|s| s.j));
        let round = |f: f64| 10.0 * f64::EPSILON * f / h;
        for &t in times {
            let s = r.eval(t);
            let fv = d5(&|t| r.eval(t).x, t, h);
            let fa = d5(&|t| r.eval(t).v, t, h);
            let fj = d5(&|t| r.eval(t).a, t, h);
            assert!((fv - s.v).norm() <= 1e-7 * sv + round(sx), "t = {t}: dx/dt {fv:?} vs v {:?}", s.v);
            assert!((fa - s.a).norm() <= 1e-7 * sa + round(sv), "t = {t}: dv/dt {fa:?} vs a {:?}", s.a);
            assert!((fj - s.j).norm() <= 1e-6 * sj + round(sa), "t = {t}: da/dt {fj:?} vs j {:?}", s.j);
        }
    }

    /// Phase boundaries of a ptp reference (start, end of ramp up, end of cruise, end).
    fn ptp_boundaries(r: &Reference) -> Vec<f64> {
        match &r.kind {
            Kind::Ptp(p) => vec![p.t0, p.t0 + p.t_a, p.t0 + p.t_a + p.t_c, p.t0 + p.duration()],
            _ => panic!("not a ptp"),
        }
    }

    /// Largest |v| and |a| sampled every `dt` over [0, t_end].
    fn peaks(r: &Reference, t_end: f64, dt: f64) -> (f64, f64) {
        let n = (t_end / dt).ceil() as usize;
        (0..=n).map(|i| r.eval(i as f64 * dt)).fold((0.0, 0.0), |(v, a), s| (f64::max(v, s.v.norm()), f64::max(a, s.a.norm())))
    }

    #[test]
    fn smoothstep_integral_and_derivatives() {
        // ramp_up with v_c = T_a = 1 gives (I, S, S′, S″); check against the polynomial S and by differences
        let s = |u: f64| 35.0 * u.powi(4) - 84.0 * u.powi(5) + 70.0 * u.powi(6) - 20.0 * u.powi(7);
        assert_eq!(ramp_up(1.0, 1.0, 1.0), [0.5, 1.0, 0.0, 0.0]);
        assert_eq!(ramp_up(1.0, 1.0, 0.0), [0.0, 0.0, 0.0, 0.0]);
        let peak = ramp_up(1.0, 1.0, 0.5)[2];
        assert!((peak - SMOOTHSTEP_PEAK_SLOPE).abs() < 1e-15);
        for i in 1..20 {
            let u = i as f64 / 20.0;
            let [ii, ss, ds, dds] = ramp_up(1.0, 1.0, u);
            assert!((ss - s(u)).abs() < 1e-14);
            let h = 1e-4;
            let fd = |f: &dyn Fn(f64) -> f64| (f(u - 2.0 * h) - 8.0 * f(u - h) + 8.0 * f(u + h) - f(u + 2.0 * h)) / (12.0 * h);
            assert!((fd(&|u| ramp_up(1.0, 1.0, u)[0]) - ss).abs() < 1e-10, "I' != S at {u} ({ii})");
            assert!((fd(&s) - ds).abs() < 1e-9);
            assert!((fd(&|u| ramp_up(1.0, 1.0, u)[2]) - dds).abs() < 1e-8);
        }
    }

    #[test]
    fn ptp_derivatives_match_finite_differences() {
        for cfg in [
            spec_ptp(),
            // short path (never reaches v_max), oblique in (x, y, ψ), delayed start
            ReferenceConfig::Ptp { start: [1.0, -0.5, 0.1], delta: [0.03, -0.04, 0.02], v_max: 0.15, a_max: 0.6, t0: 0.5 },
        ] {
            let r = Reference::new(&cfg).unwrap();
            let mut times: Vec<f64> = (0..400).map(|i| -0.1 + i as f64 * (r.duration_hint() + 0.5) / 400.0).collect();
            for tb in ptp_boundaries(&r) {
                // right on and next to the phase boundaries (the stencil straddles them: the profile is C³)
                times.extend([tb - 3e-4, tb - 1e-5, tb, tb + 1e-5, tb + 3e-4]);
            }
            check_derivatives(&r, &times);
        }
    }

    #[test]
    fn ptp_spec_case_travel_and_peaks() {
        let r = Reference::new(&spec_ptp()).unwrap();
        let start = Vector3::from(REST_POSE);
        let end = start + Vector3::new(0.0, 0.3, 0.0);
        let t_end = r.duration_hint();
        // T_a = 35·0.15/(16·0.6) = 0.546875 s, cruise 0.3/0.15 − T_a = 1.453125 s
        assert!((t_end - 2.546875).abs() < 1e-12, "T = {t_end}");
        assert_eq!(r.start(), start);
        assert_eq!(r.eval(t_end).x, end);
        assert_eq!(r.eval(t_end + 5.0), RefSample::hold(end));
        assert_eq!(r.eval(-1.0), RefSample::hold(start));
        assert!((r.eval(t_end - 1e-9).x - end).norm() < 1e-15);
        // symmetric profile: half-way at half-time
        assert!((r.eval(t_end / 2.0).x - (start + end) / 2.0).norm() < 1e-14);
        let (v_peak, a_peak) = peaks(&r, t_end, 1e-4);
        assert!((v_peak / 0.15 - 1.0).abs() < 1e-3 && v_peak <= 0.15 * (1.0 + 1e-12), "peak speed {v_peak}");
        assert!((a_peak / 0.6 - 1.0).abs() < 1e-3 && a_peak <= 0.6 * (1.0 + 1e-12), "peak acceleration {a_peak}");
        // motion is along +y only
        for i in 0..100 {
            let s = r.eval(i as f64 * t_end / 100.0);
            assert!(s.v.x == 0.0 && s.v.z == 0.0 && s.v.y >= 0.0);
        }
    }

    #[test]
    fn ptp_is_c3_at_phase_boundaries() {
        for cfg in [
            spec_ptp(),
            ReferenceConfig::Ptp { start: [0.0; 3], delta: [0.05, 0.0, 0.0], v_max: 0.15, a_max: 0.6, t0: 1.0 },
        ] {
            let r = Reference::new(&cfg).unwrap();
            for tb in ptp_boundaries(&r) {
                let eps = 1e-12 * tb.abs().max(1.0);
                let (lo, hi) = (r.eval(tb - eps), r.eval(tb + eps));
                assert!((lo.x - hi.x).norm() < 1e-12, "x jumps at {tb}");
                assert!((lo.v - hi.v).norm() < 1e-10, "v jumps at {tb}");
                assert!((lo.a - hi.a).norm() < 1e-9, "a jumps at {tb}");
                assert!((lo.j - hi.j).norm() < 1e-9, "j jumps at {tb}: {:?} vs {:?}", lo.j, hi.j);
            }
        }
    }

    #[test]
    fn ptp_short_distance_never_reaches_v_max() {
        // 35 v_max² / (16 a_max) = 0.0820 m > 0.05 m: no cruise
        let cfg = ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.05, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 };
        let r = Reference::new(&cfg).unwrap();
        let end = Vector3::new(1.15, -0.50, 0.0);
        let t_end = r.duration_hint();
        assert_eq!(r.eval(t_end).x, end);
        assert_eq!(r.eval(t_end + 1.0).x, end);
        let Kind::Ptp(p) = &r.kind else { unreachable!() };
        assert_eq!(p.t_c, 0.0);
        let v_c = (16.0 * 0.6 * 0.05 / 35.0_f64).sqrt();
        assert!((p.v_c - v_c).abs() < 1e-15);
        let (v_peak, a_peak) = peaks(&r, t_end, 1e-5);
        assert!(v_peak < 0.15 && (v_peak / v_c - 1.0).abs() < 1e-6, "peak speed {v_peak}");
        assert!(a_peak <= 0.6 * (1.0 + 1e-12) && a_peak > 0.6 * (1.0 - 1e-3), "peak acceleration {a_peak}");
        // distance also by integrating the speed (trapezoidal rule)
        let n = 20000;
        let dt = t_end / n as f64;
        let dist: f64 = (0..n).map(|i| 0.5 * (r.eval(i as f64 * dt).v.y + r.eval((i + 1) as f64 * dt).v.y) * dt).sum();
        assert!((dist - 0.05).abs() < 1e-9, "integrated distance {dist}");
    }

    #[test]
    fn ptp_with_rotation_travels_delta() {
        let cfg = ReferenceConfig::Ptp { start: [1.0, -0.5, 0.1], delta: [0.2, 0.1, -0.3], v_max: 0.2, a_max: 0.5, t0: 0.25 };
        let r = Reference::new(&cfg).unwrap();
        let (start, delta) = (Vector3::new(1.0, -0.5, 0.1), Vector3::new(0.2, 0.1, -0.3));
        assert_eq!(r.start(), start);
        assert_eq!(r.eval(0.2), RefSample::hold(start));
        assert_eq!(r.eval(r.duration_hint()).x, start + delta);
        // on the segment: X − start parallel to delta
        let s = r.eval(1.0);
        assert!((s.x - start).cross(&delta).norm() < 1e-15);
        assert!(s.v.cross(&delta).norm() < 1e-15);
        let seg = r.segments();
        assert_eq!(seg.len(), 3);
        assert_eq!(seg[0], (0.0, 0.25, "rest".to_string()));
        assert_eq!((seg[1].0, seg[1].1, seg[1].2.as_str()), (0.25, r.duration_hint(), "motion"));
        assert_eq!((seg[2].0, seg[2].1, seg[2].2.as_str()), (r.duration_hint(), f64::INFINITY, "hold"));
    }

    #[test]
    fn ptp_segments() {
        let r = Reference::new(&spec_ptp()).unwrap();
        let t = r.duration_hint();
        assert_eq!(r.segments(), vec![(0.0, t, "motion".to_string()), (t, f64::INFINITY, "hold".to_string())]);
    }

    #[test]
    fn sine_spec_case() {
        let r = Reference::new(&spec_sine()).unwrap();
        let center = Vector3::new(1.15, -0.40, 0.0);
        let v_join = 0.04 * PI;
        assert_eq!(r.start(), center);
        assert_eq!(r.duration_hint(), 15.0);
        let s0 = r.eval(0.0);
        assert!((s0.v - Vector3::new(0.0, v_join, 0.0)).norm() < 1e-15, "v(0) = {:?}", s0.v);
        assert_eq!(r.eval(-0.5), RefSample::hold(center));
        // amplitude 0.1 m at t = 1.25 s (quarter period of 0.2 Hz)
        assert!((r.eval(1.25).x.y - (-0.30)).abs() < 1e-14);
        // the join at 10 s: positions at the centre, velocities 0.04π, accelerations 0 on both sides
        let t1 = 10.0;
        let (lo, hi) = (r.eval(t1 - 1e-12), r.eval(t1));
        assert!((lo.x - hi.x).norm() < 1e-12 && (hi.x - center).norm() < 1e-15);
        assert!((lo.v.y - v_join).abs() < 1e-12 && (hi.v.y - v_join).abs() < 1e-15);
        assert!(lo.a.norm() < 1e-9 && hi.a.norm() < 1e-15);
        // the jerk jumps there (from −A0 ω0³ to −A1 ω1³), as documented
        assert!((lo.j.y - hi.j.y).abs() > 1.0);
        // 1 Hz segment: amplitude 0.02 m at 10.25 s
        assert!((r.eval(10.25).x.y - (-0.38)).abs() < 1e-13);
        // end at 15 s: continuous into the held centre
        let before = r.eval(15.0 - 1e-12);
        assert!((before.x - center).norm() < 1e-12 && before.a.norm() < 1e-9);
        for t in [15.0, 15.5, 100.0] {
            assert_eq!(r.eval(t), RefSample::hold(center));
        }
    }

    #[test]
    fn sine_segments() {
        let r = Reference::new(&spec_sine()).unwrap();
        assert_eq!(
            r.segments(),
            vec![
                (0.0, 1.0, "start transient".to_string()),
                (1.0, 10.0, "0.2 Hz".to_string()),
                (10.0, 15.0, "1 Hz".to_string())
            ]
        );
        // first segment shorter than the transient; repeated frequency
        let cfg = ReferenceConfig::Sine {
            center: [0.0; 3],
            axis: [1.0, 0.0, 0.0],
            amplitudes: vec![0.01, 0.02, 0.01],
            frequencies: vec![2.0, 1.0, 2.0],
            periods: vec![1.0, 1.0, 2.0],
        };
        let seg = Reference::new(&cfg).unwrap().segments();
        assert_eq!(
            seg,
            vec![
                (0.0, 0.5, "start transient".to_string()),
                (0.5, 1.5, "1 Hz".to_string()),
                (1.5, 2.5, "2 Hz (2)".to_string())
            ]
        );
    }

    #[test]
    fn sine_derivatives_match_finite_differences() {
        let r = Reference::new(&spec_sine()).unwrap();
        let h = 1e-4;
        // away from the jerk jumps at 0, 10 and 15 s by more than the stencil half-width 2h
        let mut times: Vec<f64> = (1..300).map(|i| i as f64 * 0.05 + 0.0123).filter(|t| (t - 10.0f64).abs() > 3.0 * h).collect();
        times.extend([3.0 * h, 10.0 - 3.0 * h, 10.0 + 3.0 * h, 15.0 - 3.0 * h, 15.0 + 3.0 * h, 20.0]);
        check_derivatives(&r, &times);
    }

    #[test]
    fn sine_axis_is_normalized() {
        let ReferenceConfig::Sine { center, amplitudes, frequencies, periods, .. } = spec_sine() else { unreachable!() };
        let scaled = ReferenceConfig::Sine { center, axis: [0.0, 2.5, 0.0], amplitudes, frequencies, periods };
        let (a, b) = (Reference::new(&spec_sine()).unwrap(), Reference::new(&scaled).unwrap());
        for t in [0.3, 4.0, 11.1] {
            assert_eq!(a.eval(t), b.eval(t));
        }
        let oblique = ReferenceConfig::Sine {
            center: [0.0; 3],
            axis: [3.0, 4.0, 0.0],
            amplitudes: vec![0.1],
            frequencies: vec![0.25],
            periods: vec![1.0],
        };
        let s = Reference::new(&oblique).unwrap().eval(1.0); // quarter period: full amplitude
        assert!((s.x - Vector3::new(0.06, 0.08, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn r3_step_series_values_and_segments() {
        let r = Reference::new(&r3_step_series()).unwrap();
        let offsets = [[0.0, 0.2], [0.1, 0.2], [0.1, 0.3], [-0.1, 0.3], [-0.1, 0.1], [0.05, 0.05], [0.0, 0.2]];
        let x0 = Vector3::new(1.15, -0.55, 0.0);
        for (k, d) in offsets.iter().enumerate() {
            let target = x0 + Vector3::new(d[0], d[1], 0.0);
            for t in [10.0 * k as f64, 10.0 * k as f64 + 5.0, 10.0 * k as f64 + 9.999] {
                let s = r.eval(t);
                assert!((s.x - target).norm() < 1e-15, "t = {t}: {:?} vs {target:?}", s.x);
                assert_eq!((s.v, s.a, s.j), (Vector3::zeros(), Vector3::zeros(), Vector3::zeros()));
            }
        }
        assert_eq!(r.eval(-1.0).x, r.start());
        assert!((r.start() - (x0 + Vector3::new(0.0, 0.2, 0.0))).norm() < 1e-15);
        assert!((r.eval(1e3).x - (x0 + Vector3::new(0.0, 0.2, 0.0))).norm() < 1e-15);
        assert_eq!(r.duration_hint(), 70.0);
        let expected: Vec<(f64, f64, String)> =
            (0..7).map(|k| (10.0 * k as f64, 10.0 * (k + 1) as f64, format!("step {}", k + 1))).collect();
        assert_eq!(r.segments(), expected);
    }

    #[test]
    fn step_and_lift() {
        let cfg = lift(REST_POSE, 0.2);
        assert_eq!(cfg, ReferenceConfig::Step { pose: [1.15, -0.55 + 0.2, 0.0] });
        let r = Reference::new(&cfg).unwrap();
        let target = Vector3::new(1.15, -0.35, 0.0);
        for t in [-1.0, 0.0, 3.0, 1e4] {
            let s = r.eval(t);
            assert!((s.x - target).norm() < 1e-15);
            assert_eq!(s, RefSample::hold(s.x));
        }
        assert_eq!(r.duration_hint(), DEFAULT_HOLD);
        assert_eq!(r.segments(), vec![(0.0, DEFAULT_HOLD, "step 1".to_string())]);
    }

    #[test]
    fn steps_derivatives_zero_between_jumps() {
        let r = Reference::new(&r3_step_series()).unwrap();
        check_derivatives(&r, &[1.0, 5.0, 12.5, 33.3, 69.0]);
        // right-continuous jumps
        assert!((r.eval(10.0).x - r.eval(10.5).x).norm() == 0.0);
        assert!((r.eval(10.0 - 1e-9).x - r.eval(10.0).x).norm() > 0.05);
    }

    #[test]
    fn eval_dual_carries_time_derivatives() {
        for (cfg, t) in [(spec_ptp(), 0.3), (spec_ptp(), 2.2), (spec_sine(), 12.1)] {
            let r = Reference::new(&cfg).unwrap();
            let s = r.eval(t);
            let [x, v, a] = r.eval_dual(t);
            for i in 0..3 {
                assert_eq!((x[i].re, x[i].eps), (s.x[i], s.v[i]));
                assert_eq!((v[i].re, v[i].eps), (s.v[i], s.a[i]));
                assert_eq!((a[i].re, a[i].eps), (s.a[i], s.j[i]));
            }
            assert!(v[1].eps != 0.0 && a[1].eps != 0.0);
        }
    }

    #[test]
    fn validation_errors_name_the_field() {
        let ptp = |start: [f64; 3], delta: [f64; 3], v_max: f64, a_max: f64, t0: f64| ReferenceConfig::Ptp { start, delta, v_max, a_max, t0 };
        let sine = |axis: [f64; 3], amplitudes: Vec<f64>, frequencies: Vec<f64>, periods: Vec<f64>| ReferenceConfig::Sine {
            center: [0.0; 3],
            axis,
            amplitudes,
            frequencies,
            periods,
        };
        let steps = |times: Vec<f64>, poses: Vec<[f64; 3]>| ReferenceConfig::Steps { times, poses };
        let y = [0.0, 1.0, 0.0];
        let cases: Vec<(ReferenceConfig, &str)> = vec![
            (ReferenceConfig::Step { pose: [0.0, f64::NAN, 0.0] }, "reference.pose[1]"),
            (ptp([0.0; 3], y, 0.0, 0.6, 0.0), "reference.v_max"),
            (ptp([0.0; 3], y, -0.1, 0.6, 0.0), "reference.v_max"),
            (ptp([0.0; 3], y, f64::INFINITY, 0.6, 0.0), "reference.v_max"),
            (ptp([0.0; 3], y, 0.15, 0.0, 0.0), "reference.a_max"),
            (ptp([0.0; 3], y, 0.15, f64::NAN, 0.0), "reference.a_max"),
            (ptp([0.0; 3], [0.0; 3], 0.15, 0.6, 0.0), "reference.delta"),
            (ptp([0.0; 3], [0.0, f64::INFINITY, 0.0], 0.15, 0.6, 0.0), "reference.delta[1]"),
            (ptp([f64::NAN, 0.0, 0.0], y, 0.15, 0.6, 0.0), "reference.start[0]"),
            (ptp([0.0; 3], y, 0.15, 0.6, -1.0), "reference.t0"),
            (ptp([0.0; 3], y, 1e-310, 0.6, 0.0), "reference.v_max"),
            (steps(vec![], vec![]), "reference.times"),
            (steps(vec![0.0, 1.0], vec![[0.0; 3]]), "reference.poses"),
            (steps(vec![0.5, 1.0], vec![[0.0; 3]; 2]), "reference.times[0]"),
            (steps(vec![0.0, 2.0, 2.0], vec![[0.0; 3]; 3]), "reference.times[2]"),
            (steps(vec![0.0, 2.0, 1.0], vec![[0.0; 3]; 3]), "reference.times[2]"),
            (steps(vec![0.0, f64::NAN], vec![[0.0; 3]; 2]), "reference.times[1]"),
            (steps(vec![0.0, 1.0, 3.0], vec![[0.0; 3], [0.0; 3], [0.0, 0.0, f64::NAN]]), "reference.poses[2][2]"),
            (sine([0.0; 3], vec![0.1], vec![1.0], vec![1.0]), "reference.axis"),
            (sine([0.0, f64::NAN, 0.0], vec![0.1], vec![1.0], vec![1.0]), "reference.axis[1]"),
            (sine(y, vec![], vec![], vec![]), "reference.amplitudes"),
            (sine(y, vec![0.1, 0.1], vec![1.0], vec![1.0, 1.0]), "reference.frequencies"),
            (sine(y, vec![0.1, 0.1], vec![1.0, 1.0], vec![1.0]), "reference.periods"),
            (sine(y, vec![0.1, -0.1], vec![1.0, 1.0], vec![1.0, 1.0]), "reference.amplitudes[1]"),
            (sine(y, vec![0.1, 0.1], vec![1.0, 0.0], vec![1.0, 1.0]), "reference.frequencies[1]"),
            (sine(y, vec![0.1, 0.1], vec![1.0, 1.0], vec![1.0, -2.0]), "reference.periods[1]"),
            (sine(y, vec![0.1], vec![1.0], vec![1.5]), "reference.periods[0]"),
            (sine(y, vec![f64::NAN], vec![1.0], vec![1.0]), "reference.amplitudes[0]"),
        ];
        for (cfg, field) in cases {
            let e = Reference::new(&cfg).expect_err(&format!("{cfg:?} should be rejected"));
            assert_eq!(field_of(e), field, "for {cfg:?}");
        }
        // zero amplitude is allowed
        assert!(Reference::new(&sine(y, vec![0.0], vec![1.0], vec![1.0])).is_ok());
    }

    #[test]
    fn toml_round_trip() {
        let text = r#"
            type = "ptp"
            start = [1.15, -0.55, 0.0]
            delta = [0.0, 0.3, 0.0]
            v_max = 0.15
            a_max = 0.6
        "#;
        let cfg: ReferenceConfig = toml::from_str(text).unwrap();
        assert_eq!(cfg, spec_ptp());
        for cfg in [spec_ptp(), spec_sine(), r3_step_series(), lift(REST_POSE, 0.2)] {
            let s = toml::to_string(&cfg).unwrap();
            assert_eq!(toml::from_str::<ReferenceConfig>(&s).unwrap(), cfg, "{s}");
        }
        let sine: ReferenceConfig = toml::from_str(
            "type = \"sine\"\ncenter = [1.15, -0.4, 0]\naxis = [0, 1, 0]\namplitudes = [0.1, 0.02]\nfrequencies = [0.2, 1]\nperiods = [2, 5]\n",
        )
        .unwrap();
        assert_eq!(sine, spec_sine());
        // unknown keys and unknown types are rejected
        assert!(toml::from_str::<ReferenceConfig>(&format!("{text}\nvmax = 1.0")).is_err());
        assert!(toml::from_str::<ReferenceConfig>("type = \"ramp\"\npose = [0, 0, 0]").is_err());
    }

    /// The rig's travel reference: starts and ends at rest at `start`, peaks
    /// at start + travel, and its derivatives are those of its position
    /// (central differences, independent of the analytic forms).
    #[test]
    fn travel_starts_at_rest_and_derivatives_agree() {
        let cfg = ReferenceConfig::Travel { start: [0.2, 0.0, 0.0], axis: [2.0, 0.0, 0.0], travel: 0.12, frequency: 0.2, periods: 2.0 };
        let r = Reference::new(&cfg).unwrap();
        assert!((r.duration_hint() - 10.0).abs() < 1e-12);
        let s0 = r.eval(0.0);
        assert!((s0.x[0] - 0.2).abs() < 1e-15 && s0.v.norm() < 1e-15);
        assert!((r.eval(2.5).x[0] - 0.32).abs() < 1e-12);
        assert!((r.eval(10.0).x[0] - 0.2).abs() < 1e-12 && r.eval(10.0).v.norm() < 1e-12);
        assert_eq!(r.eval(12.0).x, Vector3::new(0.2, 0.0, 0.0));
        let h = 1e-5;
        for &t in &[0.3, 1.7, 4.2, 8.9] {
            let (p, m, c) = (r.eval(t + h), r.eval(t - h), r.eval(t));
            assert!(((p.x - m.x) / (2.0 * h) - c.v).norm() < 1e-8);
            assert!(((p.v - m.v) / (2.0 * h) - c.a).norm() < 1e-7);
            assert!(((p.a - m.a) / (2.0 * h) - c.j).norm() < 1e-6);
        }
        let bad = ReferenceConfig::Travel { start: [0.0; 3], axis: [1.0, 0.0, 0.0], travel: 0.1, frequency: 0.2, periods: 1.5 };
        assert_eq!(field_of(Reference::new(&bad).unwrap_err()), "reference.periods");
    }
}
