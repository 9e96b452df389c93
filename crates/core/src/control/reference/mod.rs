//! Object reference trajectories X^d(t) with analytic time derivatives up to
//! third order (SPEC §6, "References").
//!
//! A [`ReferenceConfig`] is the serde description (the same field names are
//! used in scenario TOML files, with `type = "step" | "steps" | "ptp" | "sine" | "travel"`);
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
//!
//! Files: [`config`] (the serde description), [`scenarios`] (SPEC §6 data),
//! `sample`, `validate`, `steps`, `ptp`, `sine` (each kind's maths),
//! [`trajectory`] (the validated [`Reference`]) and [`segments`] (report segments).

pub mod config;
mod ptp;
mod sample;
pub mod scenarios;
pub mod segments;
mod sine;
mod steps;
pub mod trajectory;
mod validate;

#[cfg(test)]
mod test_util;

pub use config::ReferenceConfig;
pub use sample::RefSample;
pub use scenarios::{lift, r3_step_series, REST_POSE};
pub use segments::START_TRANSIENT;
pub use steps::DEFAULT_HOLD;
pub use trajectory::Reference;
