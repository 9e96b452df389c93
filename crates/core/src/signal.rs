//! What crosses between the plant and the rest: the [`Measurement`] an
//! ideal (or noisy) sensor set gives a controller at one instant, and the
//! plant's [`Outputs`] the loop records.
//!
//! A leaf of the crate (nalgebra and the crate's capacity constants only), so
//! that the plant side (`model`, `sim`) builds measurements and the control
//! side reads them without either depending on the other. The constructors
//! that measure a plant live with the plant interface
//! ([`crate::model::plant_model`]); those that ask a controller what it reads
//! live with the controller interface ([`crate::control::traits`]).

use nalgebra::{RealField, Vector3};

use crate::{MAX_CYL, MAX_ROBOTS};

/// What a measurement holds beyond the kinematics, pressures and supply every controller reads: what
/// the controller asks for ([`Needs::of`]), so that nothing else is computed on the per-step path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    /// The contact wrenches F_c (they need Ẍ, hence the plant's dynamics).
    pub forces: bool,
    /// The object acceleration Ẍ.
    pub acceleration: bool,
    /// The joint angles q (an acos and two atan2 an arm; only the joint-space laws of Ch. 3 read
    /// them). Without, [`Measurement::q`] is NaN.
    pub angles: bool,
}

impl Needs {
    /// Contact forces and acceleration as given, with the joint angles.
    pub const fn new(forces: bool, acceleration: bool) -> Self {
        Needs { forces, acceleration, angles: true }
    }
}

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
    /// Joint angles per robot (rad); NaN in a measurement taken for a controller that does not read
    /// them ([`Needs::angles`]).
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
    /// Not a measured signal but the command that comes with it: the host's shift δ of the reference
    /// pose (m, m, rad). Every controller follows X^d(t) + δ, with δ held between the host's updates
    /// (its time derivatives are zero). Zero unless a host sets it (an FMU's reference inputs, the
    /// `reference` input of a linear model); the sensors always give zero.
    pub x_d_offset: Vector3<T>,
}

/// Per-step outputs of the plant at a state and input (fixed capacity, no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outputs {
    /// Number of robots in use.
    pub n: usize,
    /// Joint angles per robot (rad).
    pub q: [Vector3<f64>; MAX_ROBOTS],
    /// Joint rates per robot (rad/s).
    pub qd: [Vector3<f64>; MAX_ROBOTS],
    /// Joint accelerations per robot (rad/s²).
    pub qdd: [Vector3<f64>; MAX_ROBOTS],
    /// Contact wrench of each end-effector on the object (N, N, N m), world axes at the grasp.
    pub f_c: [Vector3<f64>; MAX_ROBOTS],
    /// Object pose X (m, m, rad); the rig: the object's position in the first entry, zeros after.
    pub pose: Vector3<f64>,
    /// Object velocity Ẋ (m/s, m/s, rad/s), laid out as `pose`.
    pub pose_rate: Vector3<f64>,
    /// Blind-side chamber pressures P_I (Pa).
    pub p_in: [f64; MAX_CYL],
    /// Rod-side chamber pressures P_O (Pa).
    pub p_out: [f64; MAX_CYL],
    /// LuGre bristle states z (m); the state's z block, zero-rate for other friction models.
    pub z: [f64; MAX_CYL],
    /// Dry-friction part F_fc = σ0 z − σ1 (|ẋ|/g(ẋ)) z of a LuGre friction force (N)
    /// ([`crate::model::friction::LuGre::dry_part`]); `None` for other friction models.
    pub f_fc: Option<[f64; MAX_CYL]>,
    /// Piston positions (m).
    pub x_piston: [f64; MAX_CYL],
    /// Piston speeds (m/s).
    pub xd_piston: [f64; MAX_CYL],
    /// J̄ per cylinder (m/rad).
    pub jbar: [f64; MAX_CYL],
    /// Actuator forces A_I P_I − A_O P_O (N).
    pub force: [f64; MAX_CYL],
    /// Friction forces (N).
    pub f_fr: [f64; MAX_CYL],
    /// Saturated valve inputs (V).
    pub u_sat: [f64; MAX_CYL],
    /// Object acceleration Ẍ.
    pub xdd: Vector3<f64>,
    /// Internal force F_int = V⁺(I − W†W)F_c (2.13).
    pub f_int: Vector3<f64>,
    /// External wrench F_ext = W F_c (2.12).
    pub f_ext: Vector3<f64>,
    /// Vertical ground reaction (N).
    pub f_ground: f64,
    /// The cylinders' friction as a wrench on the object, Σ A_iᵀ (J̄_i F_fr,i) = W J⁻ᵀ J̄ F_fr (N, N, N m).
    pub f_fr_object: Vector3<f64>,
}

impl Outputs {
    /// All outputs zero (and no LuGre dry-friction part) for `n` robots; the plants fill them in.
    pub fn zeros(n: usize) -> Self {
        Outputs {
            n,
            pose: Vector3::zeros(),
            pose_rate: Vector3::zeros(),
            p_in: [0.0; MAX_CYL],
            p_out: [0.0; MAX_CYL],
            z: [0.0; MAX_CYL],
            f_fc: None,
            q: [Vector3::zeros(); MAX_ROBOTS],
            qd: [Vector3::zeros(); MAX_ROBOTS],
            qdd: [Vector3::zeros(); MAX_ROBOTS],
            f_c: [Vector3::zeros(); MAX_ROBOTS],
            x_piston: [0.0; MAX_CYL],
            xd_piston: [0.0; MAX_CYL],
            jbar: [0.0; MAX_CYL],
            force: [0.0; MAX_CYL],
            f_fr: [0.0; MAX_CYL],
            u_sat: [0.0; MAX_CYL],
            xdd: Vector3::zeros(),
            f_int: Vector3::zeros(),
            f_ext: Vector3::zeros(),
            f_ground: 0.0,
            f_fr_object: Vector3::zeros(),
        }
    }
}
