//! The Lyapunov function (6.19)–(6.20) of controller 6.1 (Ch. 6, acceleration feedback with
//! LuGre friction compensation) and the right-hand side of (6.30) at closed-loop states: what the
//! property tests check along simulated trajectories (`tests/test_lyapunov_friction.py` through
//! the bindings; `crates/core/tests/lyapunov_friction.rs` computes its own V2 independently).

use nalgebra::{Matrix3, RealField, Vector3};
use num_dual::Dual64;
use serde_json::Value;

use crate::config::from_json_value;
use crate::control::accel_feedback::{AccelFeedback, AccelFeedbackConfig};
use crate::control::friction_comp::{ja_t, lever_arms, obj_gains, theta_nominal_f};
use crate::control::{Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::friction::Friction;
use crate::{Plant, MAX_CYL, MAX_ROBOTS};

const MAX_INT: usize = 3 * (MAX_ROBOTS - 1);

fn cst<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

struct Lyap {
    theta: Vec<f64>,
    phi: Vec<f64>,
    sigma0: f64,
    sigma1: f64,
    g: [Vec<f64>; 7],
    k_f: Vec<f64>,
    k_d: Vector3<f64>,
    lambda: Vector3<f64>,
}

/// The terms of V2 and, per scalar error, (weight, error, estimate, true value).
struct Parts<T> {
    terms: [T; 8],
    vel: Vector3<T>,
    xdr: Vector3<T>,
    s: Vector3<T>,
    m: Matrix3<T>,
    errors: Vec<(f64, T, T, T)>,
}

fn parts<T: RealField + Copy>(plant: &Plant, ctrl: &AccelFeedback, l: &Lyap, y: &[T], rf: &[Vector3<T>; 3]) -> Result<Parts<T>> {
    let (ns, nc) = (plant.n_states(), plant.n_cyl());
    let lay = ctrl.layout();
    let pl = plant.layout;
    let xc = &y[ns..ns + lay.end()];
    let pose = Vector3::new(y[0], y[1], y[2]);
    let vel = Vector3::new(y[3], y[4], y[5]);
    let xdr = rf[1] - l.lambda.map(cst::<T>).component_mul(&(pose - rf[0]));
    let s = vel - xdr;
    let m = plant.chain(&pose, &vel)?.m;
    let half = cst::<T>(0.5);
    let mut t = [T::zero(); 8];
    t[0] = (s.transpose() * m * s)[(0, 0)] * half;
    let mut errors = Vec::new();
    let mut add = |slot: usize, w: f64, hat: T, tru: T| {
        let e = hat - tru;
        t[slot] += half * cst::<T>(w) * e * e;
        errors.push((w, e, hat, tru));
    };
    let [g_th, g_phi, g_s0, g_s1, g_z0, g_z1, g_f] = &l.g;
    for k in 0..lay.nt {
        add(1, g_th[k], xc[lay.th + k], cst(l.theta[k]));
    }
    for k in 0..2 * nc {
        add(2, g_phi[k], xc[lay.phi() + k], cst(l.phi[k]));
    }
    let fd = ctrl.desired_force(&pose, &vel, xc, rf, &[T::zero(); MAX_INT])?;
    for k in 0..nc {
        add(3, g_s0[k], xc[lay.s0() + k], cst(l.sigma0));
        add(4, g_s1[k], xc[lay.s1() + k], cst(l.sigma1));
        let z = y[pl.z() + k];
        add(5, g_z0[k] * l.sigma0, xc[lay.z0() + k], z);
        add(6, g_z1[k] * l.sigma1, xc[lay.z1() + k], z);
        let f = plant.robots[k / 3].actuators[k % 3].force(y[pl.p_in() + k], y[pl.p_out() + k]);
        add(7, g_f[k], f, fd[k]);
    }
    Ok(Parts { terms: t, vel, xdr, s, m, errors })
}

/// The columns [`lyapunov_accel_feedback`] returns, in order.
pub const COLUMNS: [&str; 9] = ["v2", "v2_dot", "rate_6_30", "coriolis", "scale", "u_max", "orifice_margin", "volume_ratio", "phi1_min"];

/// V2 (6.19)–(6.20), its exact rate along the closed loop (dual numbers), the right-hand side of
/// (6.30), −sᵀD(X, s)Ẋ_r and the size of what cancels in the rate, at every row of `state`
/// (plant states, row-major) and `xc` (controller states) at times `t`, for the controller 6.1
/// described by `spec` (its `[controller]` table). Also, per row, the largest unsaturated |u|,
/// the smallest orifice value on the open lands over the controller's flow floor, the smallest
/// chamber volume over its dead volume and the smallest φ̂1 (the conditions of (6.30)).
/// `gamma_scale` multiplies one block's Γ in V2 only (`"theta"`, `"phi"`, `"sigma0"`,
/// `"sigma1"`, `"z0"`, `"z1"`, `"force"`), for mutation checks. Returns one column per
/// [`COLUMNS`] entry. The controller's nominal configuration must be the plant's (no `nominal`):
/// its nominal θ (with σ12 = σ1 + σ2), φ, σ0, σ1 are then the true values.
pub fn lyapunov_accel_feedback(p: &Plant, spec: &Value, t: &[f64], state: &[f64], xc: &[f64], gamma_scale: Option<(&str, f64)>) -> Result<Vec<Vec<f64>>> {
    let mut obj = spec.as_object().cloned().ok_or_else(|| Error::config("controller", "must be a table"))?;
    if obj.remove("type").and_then(|t| t.as_str().map(str::to_string)).as_deref() != Some("accel_feedback") {
        return Err(Error::config("controller.type", "only controller 6.1 (accel_feedback)"));
    }
    if obj.contains_key("nominal") {
        return Err(Error::config("controller.nominal", "V2 needs the true parameters: the nominal must be the plant"));
    }
    let cfg: AccelFeedbackConfig = from_json_value("controller", Value::Object(obj))?;
    let ctrl = AccelFeedback::new(&p.config, cfg)?;
    let (sigma0, sigma1) = match p.friction {
        Friction::LuGre(f) => (f.sigma0, f.sigma1),
        _ => return Err(Error::config("friction.model", "needs LuGre")),
    };
    let (g_th, g_phi, g_s0, g_s1, g_z0, g_z1, g_f, k_f, k_d) = ctrl.gains();
    let l = Lyap {
        theta: theta_nominal_f(&ctrl.model),
        phi: ctrl.model.phi_nominal(),
        sigma0,
        sigma1,
        g: [g_th, g_phi, g_s0, g_s1, g_z0, g_z1, g_f],
        k_f,
        k_d,
        lambda: obj_gains("controller.lambda", &ctrl.cfg.lambda)?,
    };
    let mut lv_g = l.g.clone();
    if let Some((block, f)) = gamma_scale {
        let names = ["theta", "phi", "sigma0", "sigma1", "z0", "z1", "force"];
        let i = names.iter().position(|n| *n == block).ok_or_else(|| Error::config("gamma_scale", format!("unknown block {block:?} ({names:?})")))?;
        lv_g[i].iter_mut().for_each(|g| *g *= f);
    }
    let (ns, nc, nx) = (p.n_states(), p.n_cyl(), ctrl.n_states());
    if state.len() != ns * t.len() || xc.len() != nx * t.len() {
        return Err(Error::config("state", format!("needs {} rows of {ns} plant and {nx} controller states", t.len())));
    }
    let mut out = vec![Vec::with_capacity(t.len()); COLUMNS.len()];
    let h = &p.hydraulics;
    let floor = (1e-3 * h.p_s).sqrt();
    let lay = ctrl.layout();
    for (r, &tr) in t.iter().enumerate() {
        let mut y: Vec<f64> = state[r * ns..(r + 1) * ns].to_vec();
        y.extend_from_slice(&xc[r * nx..(r + 1) * nx]);
        // the closed-loop vector field as the loop applies it
        let m = Measurement::for_controller(p, tr, &y[..ns], &ctrl)?;
        let mut u = [0.0; MAX_CYL];
        let mut dy = vec![0.0; y.len()];
        ctrl.update(&m, &y[ns..], &mut u[..nc], &mut dy[ns..])?;
        let us: Vec<f64> = u[..nc].iter().map(|v| h.saturate(*v)).collect();
        p.derivative(&y[..ns], &us, &mut dy[..ns])?;
        let yd: Vec<Dual64> = y.iter().zip(&dy).map(|(a, b)| Dual64::new(*a, *b)).collect();
        let lv = Lyap { g: lv_g.clone(), theta: l.theta.clone(), phi: l.phi.clone(), lambda: l.lambda, k_d: l.k_d, k_f: l.k_f.clone(), sigma0, sigma1 };
        let pd = parts(p, &ctrl, &lv, &yd, &ctrl.reference.eval_dual(tr)).map_err(|e| Error::Simulation { t: tr, message: e.to_string() })?;
        let v2_dot = pd.terms.iter().map(|x| x.eps).sum::<f64>();
        let v2 = pd.terms.iter().map(|x| x.re).sum::<f64>();
        // (6.30) and −sᵀD(X, s)Ẋ_r
        let s = pd.s.map(|v| v.re);
        let xdr = pd.xdr.map(|v| v.re);
        let pose = Vector3::new(y[0], y[1], y[2]);
        let vel = Vector3::new(y[3], y[4], y[5]);
        let terms = ctrl.model.terms(&pose, &vel)?;
        let n = p.n_robots();
        let jbar = lever_arms(&ctrl.model, &terms[..n]);
        let js = ja_t(&terms[..n], &jbar, &s);
        let mut rhs = -s.dot(&l.k_d.component_mul(&s));
        let [_, _, _, _, g_z0, g_z1, g_f] = &l.g;
        for k in 0..nc {
            let s12 = l.theta[lay.nt - nc + k];
            let f = &pd.errors[lay.nt + 2 * nc + 5 * k + 4];
            let zt0 = pd.errors[lay.nt + 2 * nc + 5 * k + 2].1.re;
            let zt1 = pd.errors[lay.nt + 2 * nc + 5 * k + 3].1.re;
            let rk = ctrl.bristle.ratio(m.xd_piston[k]);
            let ft = f.1.re;
            rhs -= s12 * js[k] * js[k] + l.k_f[k] * g_f[k] * ft * ft + rk * sigma0 * g_z0[k] * zt0 * zt0 + rk * sigma1 * g_z1[k] * zt1 * zt1;
        }
        let nt = ctrl.model.n_theta();
        let tw = ctrl.model.terms(&pose, &s)?;
        let z3 = Vector3::zeros();
        let dsx = ctrl.model.dynamics_theta(&tw[..n], &l.theta[..nt], &s, &xdr, &z3) - ctrl.model.dynamics_theta(&tw[..n], &l.theta[..nt], &s, &z3, &z3);
        let coriolis = -s.dot(&dsx);
        let ms = (pd.m.map(|v| v.re) * s).abs();
        let mut scale = ms.dot(&(pd.vel.map(|v| v.eps.abs()) + pd.xdr.map(|v| v.eps.abs()))) + 0.5 * s.abs().dot(&(pd.m.map(|v| v.eps.abs()) * s.abs()));
        for (w, e, hat, tru) in &pd.errors {
            scale += w * e.re.abs() * (hat.eps.abs() + tru.eps.abs());
        }
        scale += rhs.abs() + coriolis.abs();
        // the conditions
        let (mut umax, mut orif, mut vol, mut phi1) = (0.0f64, f64::INFINITY, f64::INFINITY, f64::INFINITY);
        for k in 0..nc {
            let act = &p.robots[k / 3].actuators[k % 3];
            let (pi, po) = (m.p_in[k], m.p_out[k]);
            umax = umax.max(u[k].abs());
            let (d1, d2) = if u[k] >= 0.0 { (h.p_s - pi, po - h.p_e) } else { (pi - h.p_e, h.p_s - po) };
            orif = orif.min(h.orifice(d1.min(d2)) / floor);
            let x = m.x_piston[k];
            vol = vol.min((act.dead_in + act.area_in * x) / act.dead_in).min((act.dead_out - act.area_out * x) / act.dead_out);
            phi1 = phi1.min(y[ns + lay.phi() + 2 * k]);
        }
        for (o, v) in out.iter_mut().zip([v2, v2_dot, rhs, coriolis, scale, umax, orif, vol, phi1]) {
            o.push(v);
        }
    }
    Ok(out)
}
