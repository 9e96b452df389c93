//! The plant interface of the closed loop: what the sampled-data loop needs of
//! a plant, so that the planar closed chain ([`Plant`]) and the single-axis
//! test rig ([`crate::model::rig::RigPlant`]) run through the same loop,
//! controllers and recorders.
//!
//! A plant gives the derivative of its state under a held valve input, what an
//! ideal sensor set measures, and its outputs (forces, internal force) for the
//! recorders. Everything that evolves in time is in the state vector.

use nalgebra::Vector3;

use crate::control::traits::Measurement;
use crate::error::Result;
use crate::model::plant::{Outputs, Plant};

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
    /// What ideal sensors read at (t, x); contact forces and the acceleration only when asked for.
    fn measure(&self, t: f64, x: &[f64], with_forces: bool, with_acc: bool) -> Result<Measurement>;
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
    fn measure(&self, t: f64, x: &[f64], with_forces: bool, with_acc: bool) -> Result<Measurement> {
        Measurement::measure_plant(self, t, x, with_forces, with_acc)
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
}
