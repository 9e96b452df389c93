//! Field groups that several controller configurations share, written once.
//!
//! `controller_config!` declares a configuration struct as written, except
//! that a marker `@group,` in its field list stands for the fields of that
//! group (in order, with their docs and serde defaults, which must be in scope
//! where the struct is declared: `control::defaults`). The struct stays one
//! flat serde struct, so `deny_unknown_fields` and the field-naming errors
//! work as for any other (a flattened sub-struct would lose both).
//!
//! Groups: `@theta_gains` (Γ_θ of robots and object), `@observer_gains`
//! (Γ_z0, Γ_z1), `@friction_gains` (the Section 6.3 gains of 6.1 and 6.2),
//! `@internal_force(<serde attribute of k_int>)` (K_int, F_int^d, basis),
//! `@theta_scales` and `@friction_scales` (initial-estimate scales),
//! `@bounds` and `@sigma_bounds` (projection bounds).
//!
//! The domain of every numeric field is in [`crate::control::domain::CONTROLLER_DOMAINS`] (the
//! docs here repeat it); the factories check the table against it as written.

/// Declares a controller configuration struct with the shared field groups
/// of this module expanded in place (see the module doc).
macro_rules! controller_config {
    ($(#[$m:meta])* pub struct $name:ident { $($body:tt)* }) => {
        $crate::control::fields::controller_config!(@fields {$(#[$m])* pub struct $name} [] $($body)*);
    };
    (@fields $head:tt [$($done:tt)*] @theta_gains, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*
            /// Γ_θ of the robots' inertial parameters: 8 values (the same for every
            /// robot) or 8 n (robot 1's 8, then robot 2's, …); each in [1e-40, 1e40].
            #[serde(default = "d_g_robot")]
            pub gamma_theta_robot: Vec<f64>,
            /// Γ_θ of the object's (m, I_o); each in [1e-40, 1e40].
            #[serde(default = "d_g_object")]
            pub gamma_theta_object: Vec<f64>,
        ] $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] @observer_gains, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*
            /// Γ_z0 per cylinder (1/s, in (0, 1e9]).
            #[serde(default = "d_gz")]
            pub gamma_z0: Vec<f64>,
            /// Γ_z1 per cylinder (1/s, in (0, 1e9]).
            #[serde(default = "d_gz")]
            pub gamma_z1: Vec<f64>,
        ] $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] @friction_gains, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*
            /// K_F per cylinder (1/s, in (0, 1e9]).
            #[serde(default = "d_kf")]
            pub k_f: Vec<f64>,
            /// Γ_F per cylinder (in [1e-40, 1e40]).
            #[serde(default = "d_gf")]
            pub gamma_f: Vec<f64>,
        ] @theta_gains,
            /// Γ_θ of σ12 (1 or n_c values, in [1e-40, 1e40]).
            #[serde(default = "d_g_s12")]
            pub gamma_theta_sigma12: Vec<f64>,
            /// Γ_φ of (βKK_sp, β) (2 or 2 n_c values, in [1e-40, 1e40]).
            #[serde(default = "d_g_phi")]
            pub gamma_phi: Vec<f64>,
            /// Γ_σ0 per cylinder (in [1e-40, 1e40]).
            #[serde(default = "d_g_s0")]
            pub gamma_sigma0: Vec<f64>,
            /// Γ_σ1 per cylinder (in [1e-40, 1e40]).
            #[serde(default = "d_g_s1")]
            pub gamma_sigma1: Vec<f64>,
        @observer_gains, $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] @internal_force($k_int:meta), $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*
            /// Internal-force feedback gain K_int (dimensionless, in [0, 1e6]).
            #[$k_int]
            pub k_int: f64,
            /// Desired internal force (N, N m; each within ±1e7).
            #[serde(default)]
            pub f_int_d: Vec<f64>,
            /// Internal-force basis.
            #[serde(default)]
            pub internal_basis: InternalBasis,
        ] $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] @theta_scales, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*
            /// θ̂(0) of the robots as a multiple of the nominal (in (0, 1e6]).
            #[serde(default = "d_1_5")]
            pub theta_hat0_scale_robot: f64,
            /// θ̂(0) of the object as a multiple of the nominal (in (0, 1e6]).
            #[serde(default = "d_half")]
            pub theta_hat0_scale_object: f64,
        ] $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] @friction_scales, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*] @theta_scales,
            /// σ̂12(0), σ̂0(0), σ̂1(0) as multiples of the nominal (over-estimated by
            /// default: with the ptp at ≈ 95 % valve opening, under-compensated
            /// friction saturates the valves; see the scenario notes). In (0, 1e6].
            #[serde(default = "d_1_5")]
            pub friction_hat0_scale: f64,
            /// φ̂(0) as a multiple of the nominal (in (0, 1e6]).
            #[serde(default = "d_half")]
            pub phi_hat0_scale: f64,
        $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] @bounds, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*
            /// Default lower projection bound as a multiple of the nominal value (0.1; in (0, 1e6]).
            #[serde(default = "d_lower_scale")]
            pub bound_lower_scale: f64,
            /// Default upper projection bound as a multiple of the nominal value (10; in (0, 1e6]).
            #[serde(default = "d_upper_scale")]
            pub bound_upper_scale: f64,
            /// Explicit lower θ bounds, in θ order (empty: the scales; 1 value: every element; each
            /// within ±1e15, as every explicit bound).
            #[serde(default)]
            pub theta_lower: Vec<f64>,
            /// Explicit upper θ bounds.
            #[serde(default)]
            pub theta_upper: Vec<f64>,
            /// Explicit lower φ bounds (2 n_c, in φ order).
            #[serde(default)]
            pub phi_lower: Vec<f64>,
            /// Explicit upper φ bounds.
            #[serde(default)]
            pub phi_upper: Vec<f64>,
        ] $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] @sigma_bounds, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)*
            /// Explicit lower σ0 bounds (N/m).
            #[serde(default)]
            pub sigma0_lower: Vec<f64>,
            /// Explicit upper σ0 bounds (N/m).
            #[serde(default)]
            pub sigma0_upper: Vec<f64>,
            /// Explicit lower σ1 bounds (N s/m).
            #[serde(default)]
            pub sigma1_lower: Vec<f64>,
            /// Explicit upper σ1 bounds (N s/m).
            #[serde(default)]
            pub sigma1_upper: Vec<f64>,
        ] $($rest)*);
    };
    (@fields $head:tt [$($done:tt)*] $(#[$fm:meta])* pub $field:ident: $ty:ty, $($rest:tt)*) => {
        $crate::control::fields::controller_config!(@fields $head [$($done)* $(#[$fm])* pub $field: $ty,] $($rest)*);
    };
    (@fields {$($head:tt)*} [$($done:tt)*]) => {
        $($head)* { $($done)* }
    };
}
pub(crate) use controller_config;
