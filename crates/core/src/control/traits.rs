//! The controller interface.
//!
//! A controller maps a [`Measurement`] to valve inputs. Anything of it that
//! evolves in time lives in an explicit state vector `xc` owned by the
//! simulation loop (never in hidden fields): the controller gives its
//! initial value and its rate, and the loop integrates it.

use nalgebra::{RealField, Vector3};
use num_dual::Dual64;

use crate::error::Result;
use crate::model::plant_model::PlantModel;
use crate::model::Plant;
/// The measurement a controller reads (defined in [`crate::signal`]; also here under its former path).
pub use crate::signal::{Measurement, Needs};

impl Needs {
    /// What `controller` reads ([`Controller::needs_contact_forces`], [`Controller::needs_acceleration`],
    /// [`Controller::needs_joint_angles`]).
    #[inline]
    pub fn of(controller: &dyn Controller) -> Self {
        Needs { forces: controller.needs_contact_forces(), acceleration: controller.needs_acceleration(), angles: controller.needs_joint_angles() }
    }
}

impl Measurement<f64> {
    /// What `controller` reads of any plant ([`Needs::of`]) at state `x` (unchecked).
    pub fn for_model<P: PlantModel + ?Sized>(plant: &P, t: f64, x: &[f64], controller: &dyn Controller) -> Result<Self> {
        plant.measure(t, x, Needs::of(controller))
    }
}

impl<T: RealField + Copy> Measurement<T> {
    /// Measure what `controller` reads ([`Needs::of`]) at state `x`, any scalar (unchecked).
    pub fn for_controller(plant: &Plant, t: f64, x: &[T], controller: &dyn Controller) -> Result<Self> {
        Self::measure_plant(plant, t, x, Needs::of(controller))
    }
}

/// A feedback law with explicit state.
///
/// The loop owns the controller state `xc`: [`Controller::init_state`] gives
/// its initial value and [`Controller::update`] returns, at one instant, both
/// the valve inputs and the rate of `xc`. In the sampled-data loop `xc`
/// advances by forward Euler over each period; in continuous mode it is
/// integrated together with the plant.
pub trait Controller: Send + Sync {
    /// Number of controller states (estimates, observers, filters).
    fn n_states(&self) -> usize {
        0
    }
    /// Names of the controller states (e.g. `g_hat[1]`, `theta_hat[4]`).
    fn state_names(&self) -> Vec<String> {
        (0..self.n_states()).map(|k| format!("xc[{k}]")).collect()
    }
    /// Initial controller state (may evaluate the control law, e.g. a filter
    /// started at its input, hence fallible).
    fn init_state(&self, _m: &Measurement, _xc: &mut [f64]) -> Result<()> {
        Ok(())
    }
    /// Valve inputs u (V) and controller-state rate for measurement `m` and state `xc`.
    fn update(&self, m: &Measurement, xc: &[f64], u: &mut [f64], dxc: &mut [f64]) -> Result<()>;
    /// The same on dual numbers, for the exact linearization of the closed
    /// loop (`sim::linearize`). Controllers that cannot be linearized say so.
    fn update_dual(&self, _m: &Measurement<Dual64>, _xc: &[Dual64], _u: &mut [Dual64], _dxc: &mut [Dual64]) -> Result<()> {
        Err(crate::error::Error::config("controller", "this controller cannot be linearized"))
    }
    /// Desired object pose X_d(t), for the error channels.
    fn reference(&self, t: f64) -> Vector3<f64>;
    /// Whether the controller reads contact forces.
    fn needs_contact_forces(&self) -> bool {
        false
    }
    /// Whether the controller reads the object acceleration (only 6.1).
    fn needs_acceleration(&self) -> bool {
        false
    }
    /// Whether the controller reads the joint angles [`Measurement::q`] (the joint-space laws of
    /// Ch. 3 do; the object-space laws do not, and their measurements skip an acos and two atan2 an
    /// arm, q being NaN). Default: true.
    fn needs_joint_angles(&self) -> bool {
        true
    }
    /// Keep the controller state in its admissible set after an integration
    /// step (the discontinuous projection (7.10) clamps estimates to their
    /// bounds; its rate law already stops at a bound, the clamp removes the
    /// overshoot of a finite step). Default: nothing to do.
    fn project_state(&self, _xc: &mut [f64]) {}
    /// Whether [`Controller::project_state`] clamps anything (a projection with bounds). In
    /// continuous mode such a loop integrates period by period with the clamp at every sample (the
    /// discrete projection the analysis of Ch. 7 was run with) instead of stepping freely with dense
    /// output: the clamped runs are sensitive to where the clamp acts (R9b with the projection ends
    /// with M̂ not positive definite at 2.6 s when clamped at free step ends at rtol 1e-6, and runs
    /// to the end clamped at the samples, or at free step ends with rtol 1e-9). Default: false.
    fn clamps_state(&self) -> bool {
        false
    }
    /// The controller's estimate of the dry-friction part of LuGre per cylinder, F̂_fc = σ̂0 ẑ0 −
    /// σ̂1 (|ẋ|/g(ẋ)) ẑ1 (6.11), from its state `xc` at piston speeds `xd_piston`, into `out`
    /// (length n_cyl); false (and `out` untouched) for a controller that does not estimate it.
    /// The loops record it with the plant's F_fc (the `F_fc_hat` channel and the
    /// `friction_estimate.*` metrics). Default: false.
    fn friction_estimate(&self, _xd_piston: &[f64], _xc: &[f64], _out: &mut [f64]) -> bool {
        false
    }
}

/// Writes [`Controller`] methods that several controllers share, inside their
/// `impl Controller` (each entry ends with `;`):
/// - `update: law` (or `update: law(extra, …)`): `update` and `update_dual`
///   both call the one generic law `self.law(m, xc, u, dxc, extra, …)` (f64 to
///   run, `Dual64` to linearize);
/// - `follows_reference`: the error channels compare with `self.reference`,
///   contact forces are read when the internal-force feedback is on
///   (`self.cfg.k_int > 0`), and joint angles never (an object-space law);
/// - `clamps_from: offset`: `project_state` clamps the estimates from
///   `xc[offset]` on into `self.bounds` (an `Option<Bounds>`; nothing without).
macro_rules! controller_methods {
    () => {};
    (update: $law:ident $(($($extra:expr),*))?; $($rest:tt)*) => {
        fn update(&self, m: &$crate::signal::Measurement, xc: &[f64], u: &mut [f64], dxc: &mut [f64]) -> $crate::error::Result<()> {
            self.$law(m, xc, u, dxc $($(, $extra)*)?)
        }

        fn update_dual(
            &self,
            m: &$crate::signal::Measurement<num_dual::Dual64>,
            xc: &[num_dual::Dual64],
            u: &mut [num_dual::Dual64],
            dxc: &mut [num_dual::Dual64],
        ) -> $crate::error::Result<()> {
            self.$law(m, xc, u, dxc $($(, $extra)*)?)
        }

        $crate::control::traits::controller_methods!($($rest)*);
    };
    (follows_reference; $($rest:tt)*) => {
        fn reference(&self, t: f64) -> nalgebra::Vector3<f64> {
            self.reference.eval(t).x
        }

        fn needs_contact_forces(&self) -> bool {
            self.cfg.k_int > 0.0
        }

        fn needs_joint_angles(&self) -> bool {
            false
        }

        $crate::control::traits::controller_methods!($($rest)*);
    };
    (clamps_from: $offset:expr; $($rest:tt)*) => {
        fn project_state(&self, xc: &mut [f64]) {
            $crate::control::projection::clamp_block(self.bounds.as_ref(), &mut xc[$offset..]);
        }

        fn clamps_state(&self) -> bool {
            self.bounds.is_some()
        }

        $crate::control::traits::controller_methods!($($rest)*);
    };
}
pub(crate) use controller_methods;
