//! Serde defaults shared by the controller configurations: the Section 6.3
//! gains (used by 6.1 and 6.2, by Ch. 4 for its adaptation gains, and by DSC
//! for the common ones), the initial-estimate scales and the projection
//! bounds. A configuration names them in `#[serde(default = "…")]`.

/// λ = 50 (1/s).
pub(crate) fn d50() -> Vec<f64> {
    vec![50.0]
}
/// K_p = 1000.
pub(crate) fn d_kp() -> Vec<f64> {
    vec![1000.0]
}
/// L_p = 300.
pub(crate) fn d_lp() -> Vec<f64> {
    vec![300.0]
}
/// K_d = K'_d = 700.
pub(crate) fn d700() -> Vec<f64> {
    vec![700.0]
}
/// K_F = 200 (1/s).
pub(crate) fn d_kf() -> Vec<f64> {
    vec![200.0]
}
/// Γ_F = 0.05.
pub(crate) fn d_gf() -> Vec<f64> {
    vec![0.05]
}
/// Γ_θ of one robot's 8 inertial parameters.
pub(crate) fn d_g_robot() -> Vec<f64> {
    vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 5.0, 1.0]
}
/// Γ_θ of the object's (m, I_o).
pub(crate) fn d_g_object() -> Vec<f64> {
    vec![0.02, 1.0]
}
/// Γ_θ of σ12.
pub(crate) fn d_g_s12() -> Vec<f64> {
    vec![1e-4]
}
/// Γ_φ of (βKK_sp, β).
pub(crate) fn d_g_phi() -> Vec<f64> {
    vec![4.2e8, 5e-7]
}
/// Γ_σ0.
pub(crate) fn d_g_s0() -> Vec<f64> {
    vec![5e-10]
}
/// Γ_σ1.
pub(crate) fn d_g_s1() -> Vec<f64> {
    vec![1e-5]
}
/// Γ_z0 = Γ_z1 = 10.
pub(crate) fn d_gz() -> Vec<f64> {
    vec![10.0]
}
/// θ̂(0) of the robots (and the friction estimates) at 1.5 × nominal.
pub(crate) fn d_1_5() -> f64 {
    1.5
}
/// θ̂(0) of the object and φ̂(0) at 0.5 × nominal.
pub(crate) fn d_half() -> f64 {
    0.5
}
/// Default lower projection bound as a multiple of the nominal value (0.1; the
/// thesis prints no bounds, so the DSC scenarios use [0.1, 10] × nominal).
pub(crate) fn d_lower_scale() -> f64 {
    0.1
}
/// Default upper projection bound as a multiple of the nominal value (10).
pub(crate) fn d_upper_scale() -> f64 {
    10.0
}
/// Serde default `true` (the `adapt` switch of the adaptive controllers).
pub(crate) fn d_true() -> bool {
    true
}
