//! The plant interface of the closed loop: what the sampled-data loop needs of
//! a plant, so that the planar closed chain ([`Plant`]) and the single-axis
//! test rig ([`crate::model::rig::RigPlant`]) run through the same loop,
//! controllers and recorders.
//!
//! A plant gives the derivative of its state under a held valve input, what an
//! ideal sensor set measures, and its outputs (forces, internal force) for the
//! recorders. Everything that evolves in time is in the state vector. The
//! ideal sensors of the planar plant ([`Measurement::measure_plant`]) are here.

use nalgebra::{RealField, Vector3};

use crate::error::Result;
use crate::model::closed_chain::{RobotTerms, TermsNeed};
use crate::model::evaluation::PlantEval;
use crate::model::plant::Plant;
use crate::signal::Outputs;
use crate::signal::{Measurement, Needs};
use crate::{MAX_CYL, MAX_ROBOTS};

/// A plant for the closed loop.
pub trait PlantModel: Send + Sync {
    /// Number of states.
    fn n_states(&self) -> usize;
    /// Number of cylinders (valve inputs).
    fn n_cyl(&self) -> usize;
    /// Number of robots.
    fn n_robots(&self) -> usize;
    /// State names, in state order.
    fn state_names(&self) -> Vec<String>;
    /// Check lengths and finiteness of a state and an input.
    fn check_inputs(&self, x: &[f64], u: &[f64]) -> Result<()>;
    /// State derivative at time `t` for the held input `u` (unchecked lengths).
    fn derivative_at(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()>;
    /// What ideal sensors read at (t, x); contact forces, the acceleration and the joint angles only
    /// when `needs` asks for them.
    fn measure(&self, t: f64, x: &[f64], needs: Needs) -> Result<Measurement>;
    /// Outputs at (x, u) (checked).
    fn outputs_at(&self, x: &[f64], u: &[f64]) -> Result<Outputs>;
    /// Valve input saturation.
    fn saturate(&self, u: f64) -> f64;
    /// Input saturation level (V).
    fn u_max(&self) -> f64;
    /// The object pose the error channels compare with the reference.
    fn pose(&self, x: &[f64]) -> Vector3<f64>;
    /// Offsets of the blind- and rod-side pressure blocks (n_cyl entries each).
    fn pressure_offsets(&self) -> (usize, usize);
    /// One closed-loop right-hand side: measure at (t, x) as [`PlantModel::measure`] does, let
    /// `law` set the input `u` from that measurement, and write ẋ(x, u) to `dx` (unchecked lengths).
    /// The planar plant evaluates its kinematics, dynamics and factorization once for both
    /// ([`Plant::evaluate`]); the default measures and differentiates separately.
    fn measured_derivative(&self, t: f64, x: &[f64], needs: Needs, u: &mut [f64], law: &mut dyn FnMut(&Measurement, &mut [f64]) -> Result<()>, dx: &mut [f64]) -> Result<()> {
        let m = self.measure(t, x, needs)?;
        law(&m, u)?;
        self.derivative_at(t, x, u, dx)
    }
    /// The planar plant, whose derivative is generic over the scalar (exact Jacobians by dual
    /// numbers, as the rodas4 integrator needs); `None` (the default) for a plant whose model is
    /// f64-only (the rig).
    fn as_planar(&self) -> Option<&Plant> {
        None
    }
}

impl PlantModel for Plant {
    fn n_states(&self) -> usize {
        Plant::n_states(self)
    }
    fn n_cyl(&self) -> usize {
        Plant::n_cyl(self)
    }
    fn n_robots(&self) -> usize {
        Plant::n_robots(self)
    }
    fn state_names(&self) -> Vec<String> {
        self.layout.names()
    }
    fn check_inputs(&self, x: &[f64], u: &[f64]) -> Result<()> {
        Plant::check_inputs(self, x, u)
    }
    #[inline]
    fn derivative_at(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
        self.derivative_t(x, u, dx)
    }
    #[inline]
    fn measure(&self, t: f64, x: &[f64], needs: Needs) -> Result<Measurement> {
        Measurement::measure_plant(self, t, x, needs)
    }
    fn outputs_at(&self, x: &[f64], u: &[f64]) -> Result<Outputs> {
        self.outputs(x, u)
    }
    #[inline]
    fn saturate(&self, u: f64) -> f64 {
        self.hydraulics.saturate(u)
    }
    fn u_max(&self) -> f64 {
        self.hydraulics.u_max
    }
    fn pose(&self, x: &[f64]) -> Vector3<f64> {
        Vector3::new(x[0], x[1], x[2])
    }
    fn pressure_offsets(&self) -> (usize, usize) {
        (self.layout.p_in(), self.layout.p_out())
    }
    fn measured_derivative(&self, t: f64, x: &[f64], needs: Needs, u: &mut [f64], law: &mut dyn FnMut(&Measurement, &mut [f64]) -> Result<()>, dx: &mut [f64]) -> Result<()> {
        let mut ev = PlantEval::zeros();
        if needs.angles {
            self.evaluate_into(x, &mut ev)?;
        } else {
            self.evaluate_rate_into(x, &mut ev)?;
        }
        law(&Measurement::from_eval(self, t, x, &ev, needs.forces, needs.acceleration), u)?;
        self.derivative_from(x, u, &ev, dx);
        Ok(())
    }
    fn as_planar(&self) -> Option<&Plant> {
        Some(self)
    }
}

impl Measurement<f64> {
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
        Self::measure_plant(plant, t, x, Needs::new(with_forces, false))
    }

    /// The ideal sensors of the planar plant at state `x` (unchecked): the
    /// dynamics (Ẍ, and F_c which needs Ẍ) and the joint angles only when `needs` asks for them.
    pub fn measure_plant(plant: &Plant, t: f64, x: &[T], needs: Needs) -> Result<Self> {
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        let (with_forces, with_acc) = (needs.forces, needs.acceleration);
        let mut terms = [RobotTerms::zeros(); MAX_ROBOTS];
        plant.robot_terms_into(&pose, &vel, TermsNeed { angles: needs.angles, dynamics: with_forces || with_acc }, &mut terms)?;
        if with_forces || with_acc {
            let ev = plant.evaluate_from_terms(x, &terms)?;
            Ok(Self::from_eval(plant, t, x, &ev, with_forces, with_acc))
        } else {
            Ok(Self::from_terms(plant, t, x, &terms, None, None))
        }
    }

    /// The ideal sensors from an evaluation of the plant at `x` (the one its derivative uses).
    pub fn from_eval(plant: &Plant, t: f64, x: &[T], ev: &PlantEval<T>, with_forces: bool, with_acc: bool) -> Self {
        let f_c = with_forces.then(|| plant.contact_forces_from(ev));
        Self::from_terms(plant, t, x, &ev.terms, with_acc.then_some(ev.xdd), f_c)
    }

    fn from_terms(plant: &Plant, t: f64, x: &[T], terms: &[RobotTerms<T>; MAX_ROBOTS], acc: Option<Vector3<T>>, f_c: Option<[Vector3<T>; MAX_ROBOTS]>) -> Self {
        let nc = plant.n_cyl();
        let l = plant.layout;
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
        let mut p_in = [T::zero(); MAX_CYL];
        let mut p_out = [T::zero(); MAX_CYL];
        p_in[..nc].copy_from_slice(&x[l.p_in()..l.p_in() + nc]);
        p_out[..nc].copy_from_slice(&x[l.p_out()..l.p_out() + nc]);
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        Measurement { t, n: plant.n_robots(), pose, vel, q, qd, x_piston, xd_piston, p_in, p_out, p_s: plant.hydraulics.p_s, f_c, acc, x_d_offset: Vector3::zeros() }
    }
}
