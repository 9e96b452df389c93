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
use crate::{MAX_CYL, MAX_ROBOTS};

/// What a controller may measure (SPEC §4): positions, velocities, chamber and
/// supply pressures, and contact forces where force sensing is on. Never the
/// plant's true parameters, the bristle states, or accelerations. Generic over
/// the scalar so that the closed loop can be linearized with dual numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<T: RealField + Copy = f64> {
    /// Time (s).
    pub t: f64,
    /// Number of robots.
    pub n: usize,
    /// Object pose X (m, m, rad).
    pub pose: Vector3<T>,
    /// Object velocity Ẋ.
    pub vel: Vector3<T>,
    /// Joint angles per robot (rad).
    pub q: [Vector3<T>; MAX_ROBOTS],
    /// Joint rates per robot (rad/s).
    pub qd: [Vector3<T>; MAX_ROBOTS],
    /// Piston positions (m).
    pub x_piston: [T; MAX_CYL],
    /// Piston speeds (m/s).
    pub xd_piston: [T; MAX_CYL],
    /// Blind-side pressures (Pa).
    pub p_in: [T; MAX_CYL],
    /// Rod-side pressures (Pa).
    pub p_out: [T; MAX_CYL],
    /// Supply pressure (Pa).
    pub p_s: f64,
    /// Contact wrenches from force sensors (only when the controller asks for them).
    pub f_c: Option<[Vector3<T>; MAX_ROBOTS]>,
    /// Object acceleration Ẍ (only for the controller that is allowed to
    /// measure it, 6.1 of the thesis; SPEC §4).
    pub acc: Option<Vector3<T>>,
}

impl Measurement<f64> {
    /// What `controller` reads of any plant (contact forces, acceleration) at state `x` (unchecked).
    pub fn for_model<P: PlantModel + ?Sized>(plant: &P, t: f64, x: &[f64], controller: &dyn Controller) -> Result<Self> {
        plant.measure(t, x, controller.needs_contact_forces(), controller.needs_acceleration())
    }

    /// Measure the plant at state `x` (no noise: the ideal sensors of Ch. 3–7).
    pub fn from_plant(plant: &Plant, t: f64, x: &[f64], with_forces: bool) -> Result<Self> {
        let nc = plant.n_cyl();
        plant.check_inputs(x, &[0.0; MAX_CYL][..nc])?;
        Self::from_plant_t(plant, t, x, with_forces)
    }
}

impl<T: RealField + Copy> Measurement<T> {
    /// Measure the plant at state `x`, any scalar (unchecked).
    pub fn from_plant_t(plant: &Plant, t: f64, x: &[T], with_forces: bool) -> Result<Self> {
        Self::measure_plant(plant, t, x, with_forces, false)
    }

    /// Measure what `controller` reads (contact forces, acceleration) at state `x`, any scalar (unchecked).
    pub fn for_controller(plant: &Plant, t: f64, x: &[T], controller: &dyn Controller) -> Result<Self> {
        Self::measure_plant(plant, t, x, controller.needs_contact_forces(), controller.needs_acceleration())
    }

    /// The ideal sensors of the planar plant at state `x` (unchecked): the
    /// dynamics (Ẍ, and F_c which needs Ẍ) only when asked for.
    pub fn measure_plant(plant: &Plant, t: f64, x: &[T], with_forces: bool, with_acc: bool) -> Result<Self> {
        let nc = plant.n_cyl();
        let l = plant.layout;
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        // kinematics always; the dynamics (Ẍ, and F_c which needs Ẍ) only when asked for
        let terms = plant.robot_terms(&pose, &vel)?;
        let mut q = [Vector3::zeros(); MAX_ROBOTS];
        let mut qd = [Vector3::zeros(); MAX_ROBOTS];
        let mut x_piston = [T::zero(); MAX_CYL];
        let mut xd_piston = [T::zero(); MAX_CYL];
        for i in 0..plant.n_robots() {
            q[i] = terms[i].q;
            qd[i] = terms[i].qd;
            for j in 0..3 {
                x_piston[3 * i + j] = terms[i].xp[j];
                xd_piston[3 * i + j] = terms[i].jbar[j] * terms[i].qd[j];
            }
        }
        let (acc, f_c) = if with_forces || with_acc {
            let (xdd, f_c) = plant.accel_and_contacts_from_terms(x, &terms)?;
            (with_acc.then_some(xdd), with_forces.then_some(f_c))
        } else {
            (None, None)
        };
        let mut p_in = [T::zero(); MAX_CYL];
        let mut p_out = [T::zero(); MAX_CYL];
        p_in[..nc].copy_from_slice(&x[l.p_in()..l.p_in() + nc]);
        p_out[..nc].copy_from_slice(&x[l.p_out()..l.p_out() + nc]);
        Ok(Measurement { t, n: plant.n_robots(), pose, vel, q, qd, x_piston, xd_piston, p_in, p_out, p_s: plant.hydraulics.p_s, f_c, acc })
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
    /// Keep the controller state in its admissible set after an integration
    /// step (the discontinuous projection (7.10) clamps estimates to their
    /// bounds; its rate law already stops at a bound, the clamp removes the
    /// overshoot of a finite step). Default: nothing to do.
    fn project_state(&self, _xc: &mut [f64]) {}
}
