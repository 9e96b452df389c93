//! The serde description of a reference trajectory: the same field names are
//! used in scenario TOML files, with `type = "step" | "steps" | "ptp" | "sine" | "travel"`.

use serde::{Deserialize, Serialize};

/// Serde description of a reference trajectory (the same field names are used
/// in scenario TOML files; `type` selects the variant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ReferenceConfig {
    /// Hold a pose (regulation): X^d(t) = pose.
    Step {
        /// The pose to hold (m, m, rad; each within ±1e3).
        pose: [f64; 3],
    },
    /// Piecewise-constant poses: `poses[k]` from `times[k]` on.
    Steps {
        /// Switching times (s): `times[0] = 0`, strictly increasing, at most 1e7 s.
        times: Vec<f64>,
        /// The poses (m, m, rad; within ±1e3), one per entry of `times`.
        poses: Vec<[f64; 3]>,
    },
    /// C³ point-to-point motion along the straight segment from `start` to
    /// `start + delta`: the speed along the path rises from 0 to a cruise
    /// speed with a 7th-order-smoothstep ramp, cruises, and falls back to 0
    /// with the mirror-image ramp (see [`crate::control::reference::Reference`] and the `ptp` module for the timing).
    Ptp {
        /// Start pose (m, m, rad; within ±1e3), held before `t0`.
        start: [f64; 3],
        /// Displacement (m, m, rad; within ±1e3); must be non-zero.
        delta: [f64; 3],
        /// Peak speed along the path (m/s, in (0, 100]); reached only if the path is long enough.
        v_max: f64,
        /// Peak acceleration along the path (m/s², in (0, 1e4]).
        a_max: f64,
        /// Time at which the motion starts (s, in [0, 1e7]).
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
        /// Centre pose (m, m, rad; within ±1e3).
        center: [f64; 3],
        /// Direction of the oscillation in (x, y, ψ) space; normalized when built.
        axis: [f64; 3],
        /// Amplitude of each segment (m, in [0, 1e3]).
        amplitudes: Vec<f64>,
        /// Frequency of each segment (Hz, in [1e-6, 1e3]; in a sampled run at most the Nyquist
        /// frequency 1/(2 period)).
        frequencies: Vec<f64>,
        /// Duration of each segment in periods (a whole number in (0, 1e6]).
        periods: Vec<f64>,
    },
    /// Back-and-forth travel from rest (the rig reference of thesis Section
    /// 8.3): X^d(t) = start + axis · (travel/2)(1 − cos 2πf t) for
    /// 0 ≤ t ≤ periods/f, then the start pose is held. Starts and ends at rest
    /// (the acceleration jumps to (travel/2)(2πf)² at t = 0).
    Travel {
        /// Start pose (m, m, rad; within ±1e3).
        start: [f64; 3],
        /// Direction of the travel in (x, y, ψ) space; normalized when built.
        axis: [f64; 3],
        /// Travel distance, the peak-to-peak amplitude (m, in [0, 1e3]).
        travel: f64,
        /// Frequency (Hz, in [1e-6, 1e3]; in a sampled run at most 1/(2 period)).
        frequency: f64,
        /// Duration in periods (a whole number in (0, 1e6]).
        periods: f64,
    },
}
