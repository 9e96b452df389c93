//! Simulation options: what a run integrates, how and for how long.
//!
//! [`SimOptions`] is what the loops take; [`SimulationTable`] is the flat
//! `[simulation]` table of a scenario (and the options document of the
//! bindings), with the defaults below, converted by [`SimulationTable::to_options`].
//! The one place these options are checked is [`SimOptions::validate`].

use serde::{Deserialize, Serialize};

use crate::config::check::{self, num};
use crate::error::{Error, Result};

/// Which integrator advances the plant between samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "integrator", rename_all = "lowercase", deny_unknown_fields)]
pub enum IntegratorKind {
    /// Fixed-step RK4 with step `dt` (s), rounded down to divide the period.
    Rk4 {
        /// Step (s).
        dt: f64,
    },
    /// Adaptive Dormand–Prince 5(4).
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step (s).
        h_max: f64,
    },
    /// Adaptive Tsitouras 5(4) (`sim::erk`): the same tolerances, largest step and
    /// [`StepLimits`] as dopri5, other coefficients.
    Tsit5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step (s).
        h_max: f64,
    },
    /// Adaptive linearly implicit Rodas4 (order 4(3), L-stable; `sim::rosenbrock`) for stiff
    /// loops: the same tolerances, largest step and [`StepLimits`] as dopri5; needs the plant's
    /// exact Jacobian (the planar plant, not the rig).
    Rodas4 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step (s).
        h_max: f64,
    },
}

/// What a run does when the adaptive integrator hits one of its [`StepLimits`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OnStepLimit {
    /// End the run early, keeping what was recorded (`stopped_reason` names the limit, the time and
    /// the state with the largest error estimate).
    #[default]
    Stop,
    /// Fail the run with [`Error::StepLimit`] (`cohydra.SimulationError`).
    Raise,
}

/// Guards of the adaptive integrator against a step size that collapses (a stiff or unstable closed
/// loop): the run ends, deterministically and with the reason, instead of crawling for hours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepLimits {
    /// Smallest step the step-size controller may propose after a rejected step (s).
    pub h_min: f64,
    /// Most steps (accepted and rejected) over the whole run; 0 is no limit.
    pub max_steps: u64,
    /// Most steps (accepted and rejected) within one controller period; 0 is no limit.
    pub max_steps_per_period: u64,
    /// Stop the run (default) or raise when a limit is hit.
    pub on_step_limit: OnStepLimit,
}

/// Default [`StepLimits::h_min`]: 1e-10 s, seven orders below the 1 ms controller period.
pub const DEFAULT_H_MIN: f64 = 1e-10;
/// Default [`StepLimits::max_steps_per_period`]: 1000 steps (an average step of a microsecond at the 1 ms
/// period; the shipped scenarios take 1 to 20).
pub const DEFAULT_MAX_STEPS_PER_PERIOD: u64 = 1000;

impl Default for StepLimits {
    fn default() -> Self {
        StepLimits { h_min: DEFAULT_H_MIN, max_steps: 0, max_steps_per_period: DEFAULT_MAX_STEPS_PER_PERIOD, on_step_limit: OnStepLimit::Stop }
    }
}

/// Sampled-data or continuous closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Zero-order hold at the controller period, forward-Euler controller states.
    #[default]
    Sampled,
    /// Controller states integrated with the plant, inputs evaluated continuously.
    Continuous,
}

/// How a sampled-data controller advances its states over one period, with
/// the sampled measurement held (a digital controller can do either).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum XcMethod {
    /// x_c ← x_c + T f(m_k, x_c).
    #[default]
    Euler,
    /// One classical RK4 step of ẋ_c = f(m_k, x_c) over the period (for a
    /// linear filter such as the DSC's (7.6) this is its exact update to
    /// O((T/τ0)⁵)).
    Rk4,
}

/// Options of a simulation run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimOptions {
    /// Simulated time (s).
    pub duration: f64,
    /// Controller period (s).
    pub period: f64,
    /// Integrator.
    #[serde(flatten)]
    pub integrator: IntegratorKind,
    /// Record every k-th sample.
    pub record_every: usize,
    /// Sampled or continuous.
    #[serde(default)]
    pub mode: Mode,
    /// Controller-state update in sampled mode.
    #[serde(default)]
    pub xc_method: XcMethod,
    /// Step-size guards of the adaptive integrator.
    #[serde(default)]
    pub limits: StepLimits,
}

impl SimOptions {
    /// Check the options against their domains (below; the error names the field and the limit), and
    /// refuse a run of more than [`MAX_PERIODS`] controller periods before it starts.
    ///
    /// | field | domain |
    /// |---|---|
    /// | `duration` | (0, 1e7] s (116 days) |
    /// | `period` | [1e-7, 10] s, ≤ `duration` |
    /// | `record_every` | [1, [`MAX_PERIODS`]] |
    /// | `dt` (rk4) | [`period` / 1e6, `period`] s (at most a million steps per period) |
    /// | `rtol` | [1e-14, 1] |
    /// | `atol` | [1e-20, 1e3] (in the units of each state: m, rad, Pa, …) |
    /// | `h_max` | (0, 10] s |
    /// | `h_min` | [1e-15, min(`h_max`, `period`)) s |
    /// | `max_steps` | [0, 1e15] (0: no limit) |
    /// | `max_steps_per_period` | [0, 1e9] (0: no limit) |
    pub fn validate(&self) -> Result<()> {
        check::positive_upto("duration", self.duration, MAX_DURATION, "s")?;
        check::in_range("period", self.period, MIN_PERIOD, MAX_PERIOD, "s")?;
        if self.period > self.duration {
            return Err(Error::config("period", format!("the period {} s exceeds the duration {} s", num(self.period), num(self.duration))));
        }
        let periods = self.duration / self.period;
        if periods.round() > MAX_PERIODS as f64 {
            return Err(Error::config("duration", format!(
                "the run would take {} controller periods, more than the limit {}: shorten the duration or lengthen the period",
                num(periods.round()), num(MAX_PERIODS as f64))));
        }
        check::count_in("record_every", self.record_every as u64, 1, MAX_PERIODS)?;
        match self.integrator {
            IntegratorKind::Rk4 { dt } => {
                check::in_range("dt", dt, self.period / MAX_RK4_STEPS_PER_PERIOD, self.period, "s")?;
            }
            IntegratorKind::Dopri5 { rtol, atol, h_max } | IntegratorKind::Tsit5 { rtol, atol, h_max } | IntegratorKind::Rodas4 { rtol, atol, h_max } => {
                check::in_range("rtol", rtol, 1e-14, 1.0, "")?;
                check::in_range("atol", atol, 1e-20, 1e3, "")?;
                check::positive_upto("h_max", h_max, MAX_PERIOD, "s")?;
                check::in_range("h_min", self.limits.h_min, 1e-15, MAX_PERIOD, "s")?;
                if self.limits.h_min >= h_max.min(self.period) {
                    // name the field that was set: with h_min at its default, the largest step is too small
                    let largest = if h_max <= self.period { "h_max" } else { "period" };
                    let field = if self.limits.h_min == DEFAULT_H_MIN { largest } else { "h_min" };
                    return Err(Error::config(field, format!("the smallest step h_min = {} s must be below the largest step {largest} = {} s",
                        num(self.limits.h_min), num(h_max.min(self.period)))));
                }
                check::count_in("max_steps", self.limits.max_steps, 0, 1_000_000_000_000_000)?;
                check::count_in("max_steps_per_period", self.limits.max_steps_per_period, 0, 1_000_000_000)?;
            }
        }
        Ok(())
    }

    /// The number of controller periods of the run, `duration / period` rounded (at least 1); at
    /// most [`MAX_PERIODS`] for options that passed [`SimOptions::validate`].
    pub fn n_periods(&self) -> usize {
        (self.duration / self.period).round().clamp(1.0, MAX_PERIODS as f64) as usize
    }

    /// Refuse a recorded trajectory of `row_width` channels (numbers per recorded sample) that needs more
    /// than [`MAX_TRAJECTORY_BYTES`]: (periods / `record_every` + 1) rows × `row_width` × 8 bytes. The error
    /// names `record_every` with the estimate and the limit.
    pub fn check_trajectory_memory(&self, row_width: usize) -> Result<()> {
        let rows = (self.n_periods() / self.record_every.max(1) + 1) as f64;
        let bytes = rows * row_width as f64 * 8.0;
        if bytes > MAX_TRAJECTORY_BYTES as f64 {
            let gib = |b: f64| b / (1u64 << 30) as f64;
            return Err(Error::config("record_every", format!(
                "the recorded trajectory would need {:.3} GiB ({} rows × {row_width} channels × 8 bytes), more than the limit of {} GiB: raise record_every (to at least {}) or shorten the run",
                gib(bytes), num(rows), gib(MAX_TRAJECTORY_BYTES as f64),
                (self.record_every as f64 * bytes / MAX_TRAJECTORY_BYTES as f64).ceil() as u64)));
        }
        Ok(())
    }
}

/// Longest simulated run (s): 1e7 s, 116 days.
pub const MAX_DURATION: f64 = 1e7;
/// Shortest controller period (s): 0.1 µs, far faster than any digital controller.
pub const MIN_PERIOD: f64 = 1e-7;
/// Longest controller period and largest adaptive step (s).
pub const MAX_PERIOD: f64 = 10.0;
/// Most controller periods of one run: 1e10 (116 days at 1 ms; at a few µs of computation per
/// period, several hours of wall time). A longer run is refused before it starts.
pub const MAX_PERIODS: u64 = 10_000_000_000;
/// Largest recorded trajectory of one run (bytes): 4 GiB. A run that records more (a long run with a
/// small `record_every`) is refused before it starts ([`SimOptions::check_trajectory_memory`]); the
/// Monte-Carlo batch without traces streams its metrics and records no trajectory.
pub const MAX_TRAJECTORY_BYTES: u64 = 4 << 30;
/// Most fixed RK4 steps per controller period (`dt` ≥ `period` / 1e6).
pub const MAX_RK4_STEPS_PER_PERIOD: f64 = 1e6;

/// Name of an integrator in a [`SimulationTable`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorName {
    /// Fixed-step RK4 ([`IntegratorKind::Rk4`]).
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4) ([`IntegratorKind::Dopri5`]).
    Dopri5,
    /// Adaptive Tsitouras 5(4) ([`IntegratorKind::Tsit5`]).
    Tsit5,
    /// Adaptive linearly implicit Rodas4 for stiff loops ([`IntegratorKind::Rodas4`]).
    Rodas4,
}

fn d_period() -> f64 {
    1e-3
}
fn d_rtol() -> f64 {
    1e-6
}
fn d_atol() -> f64 {
    1e-8
}
fn d_max_steps_per_period() -> u64 {
    DEFAULT_MAX_STEPS_PER_PERIOD
}
fn d_h_min() -> f64 {
    DEFAULT_H_MIN
}
fn d_record_every() -> usize {
    1
}

/// The flat `[simulation]` table: every option by name, with defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationTable {
    /// Simulated time (s); required.
    pub duration: f64,
    /// Controller period (s); default 1 ms.
    #[serde(default = "d_period")]
    pub period: f64,
    /// `"rk4"` (default), `"dopri5"`, `"tsit5"` or `"rodas4"` (stiff loops).
    #[serde(default)]
    pub integrator: IntegratorName,
    /// RK4 step (s); default a tenth of the period.
    #[serde(default)]
    pub dt: Option<f64>,
    /// dopri5 relative tolerance; default 1e-6.
    #[serde(default = "d_rtol")]
    pub rtol: f64,
    /// dopri5 absolute tolerance; default 1e-8.
    #[serde(default = "d_atol")]
    pub atol: f64,
    /// Largest step of the adaptive methods (s); default the period in sampled mode and
    /// [`DEFAULT_CONTINUOUS_H_MAX`] (at least the period) in continuous mode, where dopri5 and tsit5
    /// step on their own and interpolate the samples (dense output) instead of ending a step at each.
    #[serde(default)]
    pub h_max: Option<f64>,
    /// dopri5 step budget over the run (0, the default: no limit).
    #[serde(default)]
    pub max_steps: u64,
    /// dopri5 step budget per controller period (0: no limit); default 1000.
    #[serde(default = "d_max_steps_per_period")]
    pub max_steps_per_period: u64,
    /// dopri5 smallest step after a rejection (s); default 1e-10.
    #[serde(default = "d_h_min")]
    pub h_min: f64,
    /// `"stop"` (default: the run ends early with the reason) or `"raise"` when a step limit is hit.
    #[serde(default)]
    pub on_step_limit: OnStepLimit,
    /// Record every k-th sample; default 1.
    #[serde(default = "d_record_every")]
    pub record_every: usize,
    /// `"sampled"` (default) or `"continuous"`.
    #[serde(default)]
    pub mode: Mode,
    /// `"euler"` (default) or `"rk4"`.
    #[serde(default)]
    pub xc_method: XcMethod,
}

/// The largest step of dopri5 and tsit5 in continuous mode unless `h_max` is given (s). Their steps
/// are chosen by the error control (R13 and R15 at rtol 1e-6 average 4 and 3 ms, with the same step
/// counts under a bound of 5 or 20 ms); the bound keeps a step from crossing a contact event whole:
/// R1t's limit cycle with touch-downs collapsed below h_min at t = 27.3 s with 20 ms and runs to the
/// end with 5 or 10 ms.
pub const DEFAULT_CONTINUOUS_H_MAX: f64 = 0.005;

impl SimulationTable {
    /// `h_max`, or its default for the mode.
    fn h_max_or_default(&self) -> f64 {
        self.h_max.unwrap_or(match self.mode {
            Mode::Sampled => self.period,
            Mode::Continuous => DEFAULT_CONTINUOUS_H_MAX.max(self.period),
        })
    }

    /// The options of a run, checked ([`SimOptions::validate`]).
    pub fn to_options(&self) -> Result<SimOptions> {
        let integrator = match self.integrator {
            IntegratorName::Rk4 => IntegratorKind::Rk4 { dt: self.dt.unwrap_or(self.period / 10.0) },
            IntegratorName::Dopri5 => IntegratorKind::Dopri5 { rtol: self.rtol, atol: self.atol, h_max: self.h_max_or_default() },
            IntegratorName::Tsit5 => IntegratorKind::Tsit5 { rtol: self.rtol, atol: self.atol, h_max: self.h_max_or_default() },
            IntegratorName::Rodas4 => IntegratorKind::Rodas4 { rtol: self.rtol, atol: self.atol, h_max: self.h_max_or_default() },
        };
        let limits = StepLimits { h_min: self.h_min, max_steps: self.max_steps, max_steps_per_period: self.max_steps_per_period, on_step_limit: self.on_step_limit };
        let o = SimOptions { duration: self.duration, period: self.period, integrator, record_every: self.record_every, mode: self.mode, xc_method: self.xc_method, limits };
        o.validate()?;
        // the fields of the other integrator family are unused by this run, but a bad value there is
        // still a mistake in the table: check them with the same domains
        let other = match self.integrator {
            IntegratorName::Rk4 => Some(IntegratorKind::Dopri5 { rtol: self.rtol, atol: self.atol, h_max: self.h_max_or_default() }),
            IntegratorName::Dopri5 | IntegratorName::Tsit5 | IntegratorName::Rodas4 => self.dt.map(|dt| IntegratorKind::Rk4 { dt }),
        };
        if let Some(integrator) = other {
            SimOptions { integrator, ..o }.validate()?;
        }
        Ok(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(json: &str) -> SimulationTable {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn defaults_fill_a_minimal_table() {
        let o = table(r#"{"duration": 2.0}"#).to_options().unwrap();
        assert_eq!(o.period, 1e-3);
        assert_eq!(o.integrator, IntegratorKind::Rk4 { dt: 1e-4 });
        assert_eq!((o.record_every, o.mode, o.xc_method), (1, Mode::Sampled, XcMethod::Euler));
        let d = table(r#"{"duration": 2.0, "integrator": "dopri5", "period": 0.002}"#).to_options().unwrap();
        assert_eq!(d.integrator, IntegratorKind::Dopri5 { rtol: 1e-6, atol: 1e-8, h_max: 0.002 });
        assert_eq!(d.limits, StepLimits::default());
        let c = table(r#"{"duration": 2.0, "integrator": "tsit5", "mode": "continuous"}"#).to_options().unwrap();
        assert_eq!(c.integrator, IntegratorKind::Tsit5 { rtol: 1e-6, atol: 1e-8, h_max: DEFAULT_CONTINUOUS_H_MAX });
        let slow = table(r#"{"duration": 2.0, "integrator": "dopri5", "mode": "continuous", "period": 0.05}"#).to_options().unwrap();
        assert_eq!(slow.integrator, IntegratorKind::Dopri5 { rtol: 1e-6, atol: 1e-8, h_max: 0.05 });
    }

    #[test]
    fn an_overlong_recorded_run_is_refused_before_it_starts() {
        // 1e9 periods × 100 channels × 8 bytes = 745 GiB: refused, naming record_every with the estimate
        let o = table(r#"{"duration": 1e6}"#).to_options().unwrap();
        let (field, message) = crate::config::check::config_error(o.check_trajectory_memory(100));
        assert_eq!(field, "record_every");
        assert!(message.contains("745.") && message.contains("limit of 4 GiB") && message.contains("at least 187"), "{message}");
        // the suggested record_every fits
        let fits = table(r#"{"duration": 1e6, "record_every": 187}"#).to_options().unwrap();
        assert!(fits.check_trajectory_memory(100).is_ok());
        assert_eq!(fits.n_periods(), 1_000_000_000);
        // the limit of periods holds for any duration the range admits
        let longest = table(r#"{"duration": 1e7, "period": 1e-3}"#).to_options().unwrap();
        assert_eq!(longest.n_periods() as u64, MAX_PERIODS);
    }

    #[test]
    fn bad_tables_name_the_field() {
        assert!(serde_json::from_str::<SimulationTable>(r#"{"duration": 1.0, "bogus": 1}"#).is_err());
        assert!(serde_json::from_str::<SimulationTable>(r#"{"duration": 1.0, "integrator": "euler"}"#).is_err());
        for (json, field) in [
            (r#"{"duration": -1.0}"#, "duration"),
            (r#"{"duration": 1.0, "period": 0.0}"#, "period"),
            (r#"{"duration": 1.0, "dt": 0.0}"#, "dt"),
            (r#"{"duration": 1.0, "record_every": 0}"#, "record_every"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "rtol": -1e-6}"#, "rtol"),
            // a field of the other integrator family is checked too
            (r#"{"duration": 1.0, "integrator": "rk4", "rtol": -1e-6}"#, "rtol"),
            (r#"{"duration": 1.0, "integrator": "rk4", "h_min": 1.0}"#, "h_min"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "dt": -1.0}"#, "dt"),
            (r#"{"duration": 1e300}"#, "duration"),
            (r#"{"duration": 1e7, "period": 1e-7}"#, "duration"),
            (r#"{"duration": 100.0, "period": 20.0}"#, "period"),
            (r#"{"duration": 1.0, "dt": 1e-12}"#, "dt"),
            (r#"{"duration": 1.0, "record_every": 100000000000}"#, "record_every"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "rtol": 2.0}"#, "rtol"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "atol": 1e300}"#, "atol"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "h_max": 1e300}"#, "h_max"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "h_min": 1e-300}"#, "h_min"),
            // a largest step below the default smallest names the largest step, not h_min
            (r#"{"duration": 1.0, "integrator": "dopri5", "h_max": 1e-12}"#, "h_max"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "h_max": 2.2e-311}"#, "h_max"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "h_max": 1e-3, "h_min": 1e-3}"#, "h_min"),
            (r#"{"duration": 1.0, "integrator": "dopri5", "max_steps_per_period": 10000000000}"#, "max_steps_per_period"),
        ] {
            match table(json).to_options() {
                Err(Error::Config { field: f, .. }) => assert_eq!(f, field, "{json}"),
                other => panic!("{json}: {other:?}"),
            }
        }
    }
}
