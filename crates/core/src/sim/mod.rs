//! Time integration: integrators and the sampled-data loop.

pub mod batch;
pub mod cancel;
pub mod erk;
pub mod estimate_metrics;
pub mod integrator;
pub mod linear_model;
pub mod linearize;
pub mod metric_names;
pub mod metrics;
pub mod rig_loop;
pub mod rosenbrock;
pub mod sampled;
pub mod scenario;
pub mod sensors;
pub mod session;
pub mod step_control;

pub use cancel::CancelToken;
pub use erk::{Dopri5, Erk54, Tableau54, DOPRI5, TSIT5};
pub use integrator::{DualScratch, Rk4, System};
pub use linear_model::{closed_loop_linear_model, plant_linear_model, LinInput, LinOutput, LinearModel, ValveSide};
pub use linearize::{linearize, Linearization};
pub use metric_names::{describe as describe_metric, MetricInfo};
pub use metrics::{planned_end, run_metrics, Channels, RunMetrics};
pub use rosenbrock::Rodas4;
pub use rig_loop::{simulate_rig, ObjectPosition, ReferenceSource, RigLoopConfig};
pub use crate::config::{IntegratorKind, Mode, OnStepLimit, SimOptions, StepLimits, XcMethod};
pub use sampled::{RecordSample, Recorder, Trajectory};
pub use session::{simulate, simulate_into, Session};
pub use step_control::StepControl;
