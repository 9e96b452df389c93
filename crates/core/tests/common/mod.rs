//! Shared helpers of the integration tests.
#![allow(dead_code)]

use cohydra_core::config::{magnum, FrictionModel, PlantConfig};
use cohydra_core::Plant;

/// The canonical benchmark.
pub fn benchmark() -> Plant {
    Plant::new(&magnum()).unwrap()
}

/// The benchmark with a modified configuration.
pub fn benchmark_with(f: impl FnOnce(&mut PlantConfig)) -> Plant {
    let mut cfg = magnum();
    f(&mut cfg);
    Plant::new(&cfg).unwrap()
}

/// Benchmark without ground, with the given friction model.
pub fn free_benchmark(model: FrictionModel) -> Plant {
    benchmark_with(|c| {
        c.ground.enabled = false;
        c.friction.model = model;
    })
}

/// The three-robot variant of the benchmark (`magnum3.toml`).
pub fn magnum3() -> PlantConfig {
    PlantConfig::from_toml_str(include_str!("../../../../python/cohydra/data/magnum3.toml")).unwrap()
}

/// Settings of a regulating controller with scalar gains and one target pose.
pub fn regulating_cfg(
    variant: cohydra_core::control::regulating::RegulatingVariant,
    k_p: f64,
    gamma: f64,
    k_f: f64,
    k_i: f64,
    target: [f64; 3],
) -> cohydra_core::control::regulating::RegulatingConfig {
    cohydra_core::control::regulating::RegulatingConfig::new(variant, k_p, gamma, k_f, k_i, target)
}

/// The Ch. 4 tracking controller settings of R5 (λ 50, K_p 1e4, L_p 3e3,
/// K_d = K'_d 700, Ch. 6 K_F / Γ_F / Γ_θ / Γ_φ, estimates ≥ 50 % off).
pub fn tracking_cfg(reference: cohydra_core::control::trajectory::ReferenceConfig) -> cohydra_core::control::tracking::TrackingConfig {
    cohydra_core::control::tracking::TrackingConfig::chapter4(reference)
}

/// The R5 point-to-point reference: 0.3 m up from (1.15, −0.55, 0) at 0.15 m/s, 0.6 m/s².
pub fn ptp_reference() -> cohydra_core::control::trajectory::ReferenceConfig {
    cohydra_core::control::trajectory::ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 }
}

/// Continuous-mode options: dopri5 with the given tolerances, 1 ms period, every sample recorded.
pub fn continuous(duration: f64, rtol: f64, atol: f64, record_every: usize) -> cohydra_core::sim::SimOptions {
    cohydra_core::sim::SimOptions {
        duration,
        period: 1e-3,
        integrator: cohydra_core::sim::IntegratorKind::Dopri5 { rtol, atol, h_max: 1e-3 },
        record_every,
        mode: cohydra_core::sim::Mode::Continuous,
        xc_method: Default::default(), limits: Default::default(),
    }
}

/// Row `k` of a row-major array of width `w`.
pub fn row(v: &[f64], k: usize, w: usize) -> &[f64] {
    &v[k * w..(k + 1) * w]
}

/// The Ch. 6 plant (LuGre F_st 2200 N, F_sl 1500 N, σ0 2e5 N/m, σ1 400 N s/m,
/// σ2 200 N s/m, ẋ_s 0.002 m/s; no ground), as in R10–R15.
pub fn chapter6_config() -> PlantConfig {
    let mut c = magnum();
    c.ground.enabled = false;
    c.friction.model = FrictionModel::Lugre;
    c.friction.f_st = 2200.0;
    c.friction.f_sl = 1500.0;
    c.friction.sigma0 = 2.0e5;
    c.friction.sigma1 = 400.0;
    c.friction.sigma2 = 200.0;
    c.friction.v_s = 0.002;
    c
}

/// The Lyapunov function (6.19)–(6.20) of controller 6.1 and the right-hand
/// side of (6.30), at a closed-loop state y = (plant state, controller state).
/// The controller's nominal configuration must be the plant's, so that the
/// true θ (with σ12 = σ1 + σ2), φ, σ0, σ1 are the controller's nominal values.
pub mod accel_v2 {
    use cohydra_core::control::accel_feedback::AccelFeedback;
    /// Room for the internal-force command (3(n − 1) for the full basis).
    const MAX_INT: usize = 3 * (cohydra_core::MAX_ROBOTS - 1);
    use cohydra_core::control::friction_comp::{ja_t, lever_arms, obj_gains, theta_nominal_f};
    use cohydra_core::control::{Controller, Measurement};
    use cohydra_core::model::friction::Friction;
    use cohydra_core::{Plant, MAX_CYL};
    use nalgebra::{RealField, Vector3};
    use num_dual::Dual64;

    fn cst<T: RealField + Copy>(x: f64) -> T {
        nalgebra::convert(x)
    }

    /// The blocks of V2 (for the mutation checks).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Block {
        Theta,
        Phi,
        Sigma0,
        Sigma1,
        Z0,
        Z1,
        Force,
    }
    pub const BLOCKS: [Block; 7] = [Block::Theta, Block::Phi, Block::Sigma0, Block::Sigma1, Block::Z0, Block::Z1, Block::Force];

    /// True parameters and the gains V2 uses.
    #[derive(Debug, Clone)]
    pub struct Lyap {
        pub theta: Vec<f64>,
        pub phi: Vec<f64>,
        pub sigma0: f64,
        pub sigma1: f64,
        pub g_theta: Vec<f64>,
        pub g_phi: Vec<f64>,
        pub g_s0: Vec<f64>,
        pub g_s1: Vec<f64>,
        pub g_z0: Vec<f64>,
        pub g_z1: Vec<f64>,
        pub g_f: Vec<f64>,
        pub k_f: Vec<f64>,
        pub k_d: Vector3<f64>,
        pub lambda: Vector3<f64>,
    }

    impl Lyap {
        /// From the controller (its nominal must be the plant).
        pub fn new(ctrl: &AccelFeedback) -> Self {
            let (g_theta, g_phi, g_s0, g_s1, g_z0, g_z1, g_f, k_f, k_d) = ctrl.gains();
            let (sigma0, sigma1) = match ctrl.model.plant.friction {
                Friction::LuGre(p) => (p.sigma0, p.sigma1),
                _ => panic!("6.1 needs LuGre"),
            };
            Lyap {
                theta: theta_nominal_f(&ctrl.model),
                phi: ctrl.model.phi_nominal(),
                sigma0,
                sigma1,
                g_theta,
                g_phi,
                g_s0,
                g_s1,
                g_z0,
                g_z1,
                g_f,
                k_f,
                k_d,
                lambda: obj_gains("lambda", &ctrl.cfg.lambda).unwrap(),
            }
        }

        /// The same with one block's Γ in V2 scaled by `factor` (the controller is unchanged).
        pub fn mutated(&self, b: Block, factor: f64) -> Self {
            let mut l = self.clone();
            let v = match b {
                Block::Theta => &mut l.g_theta,
                Block::Phi => &mut l.g_phi,
                Block::Sigma0 => &mut l.g_s0,
                Block::Sigma1 => &mut l.g_s1,
                Block::Z0 => &mut l.g_z0,
                Block::Z1 => &mut l.g_z1,
                Block::Force => &mut l.g_f,
            };
            v.iter_mut().for_each(|g| *g *= factor);
            l
        }
    }

    /// The terms of V2, on any scalar, and what they are made of.
    #[derive(Debug, Clone)]
    pub struct Parts<T> {
        /// ½ sᵀ M s, ½θ̃ᵀΓ_θθ̃, ½φ̃ᵀΓ_φφ̃, ½σ̃0ᵀΓ_σ0σ̃0, ½σ̃1ᵀΓ_σ1σ̃1,
        /// ½z̃0ᵀΓ_z0[σ0]z̃0, ½z̃1ᵀΓ_z1[σ1]z̃1, ½F̃ᵀΓ_F F̃.
        pub terms: [T; 8],
        /// s, Ẋ, Ẋ_r and M(X).
        pub s: Vector3<T>,
        pub vel: Vector3<T>,
        pub xdr: Vector3<T>,
        pub m: nalgebra::Matrix3<T>,
        /// Every scalar error of the quadratic terms as (weight, error, estimate,
        /// true value): error = estimate − true value, term = ½ weight error².
        pub errors: Vec<(f64, T, T, T)>,
    }

    impl<T: RealField + Copy> Parts<T> {
        pub fn total(&self) -> T {
            self.terms.iter().fold(T::zero(), |a, b| a + *b)
        }
    }

    /// V2's terms at y = (plant state, controller state) and the reference (X^d, Ẋ^d, Ẍ^d).
    pub fn parts<T: RealField + Copy>(plant: &Plant, ctrl: &AccelFeedback, l: &Lyap, y: &[T], rf: &[Vector3<T>; 3]) -> Parts<T> {
        let (ns, nc) = (plant.n_states(), plant.n_cyl());
        let lay = ctrl.layout();
        let pl = plant.layout;
        let xc = &y[ns..ns + lay.end()];
        let pose = Vector3::new(y[0], y[1], y[2]);
        let vel = Vector3::new(y[3], y[4], y[5]);
        let lam = l.lambda.map(cst::<T>);
        let xdr = rf[1] - lam.component_mul(&(pose - rf[0]));
        let s = vel - xdr;
        let m = plant.chain(&pose, &vel).unwrap().m;
        let half = cst::<T>(0.5);
        let mut t = [T::zero(); 8];
        t[0] = (s.transpose() * m * s)[(0, 0)] * half;
        let mut errors = Vec::with_capacity(lay.end() + nc);
        let mut add = |slot: usize, w: f64, hat: T, tru: T, errors: &mut Vec<(f64, T, T, T)>| {
            let e = hat - tru;
            t[slot] += half * cst::<T>(w) * e * e;
            errors.push((w, e, hat, tru));
        };
        for k in 0..lay.nt {
            add(1, l.g_theta[k], xc[lay.th + k], cst::<T>(l.theta[k]), &mut errors);
        }
        for k in 0..2 * nc {
            add(2, l.g_phi[k], xc[lay.phi() + k], cst::<T>(l.phi[k]), &mut errors);
        }
        let fd = ctrl.desired_force(&pose, &vel, xc, rf, &[T::zero(); MAX_INT]).unwrap();
        for k in 0..nc {
            add(3, l.g_s0[k], xc[lay.s0() + k], cst::<T>(l.sigma0), &mut errors);
            add(4, l.g_s1[k], xc[lay.s1() + k], cst::<T>(l.sigma1), &mut errors);
            let z = y[pl.z() + k];
            add(5, l.g_z0[k] * l.sigma0, xc[lay.z0() + k], z, &mut errors);
            add(6, l.g_z1[k] * l.sigma1, xc[lay.z1() + k], z, &mut errors);
            let f = plant.robots[k / 3].actuators[k % 3].force(y[pl.p_in() + k], y[pl.p_out() + k]);
            add(7, l.g_f[k], f, fd[k], &mut errors);
        }
        Parts { terms: t, s, vel, xdr, m, errors }
    }

    /// The closed-loop vector field at (t, y) as the loop applies it:
    /// (ẏ, unsaturated u).
    pub fn closed_loop(plant: &Plant, ctrl: &dyn Controller, t: f64, y: &[f64]) -> (Vec<f64>, [f64; MAX_CYL]) {
        let (ns, nc) = (plant.n_states(), plant.n_cyl());
        let m = Measurement::for_controller(plant, t, &y[..ns], ctrl).unwrap();
        let mut u = [0.0; MAX_CYL];
        let mut dy = vec![0.0; y.len()];
        ctrl.update(&m, &y[ns..], &mut u[..nc], &mut dy[ns..]).unwrap();
        let us: Vec<f64> = u[..nc].iter().map(|v| plant.hydraulics.saturate(*v)).collect();
        plant.derivative(&y[..ns], &us, &mut dy[..ns]).unwrap();
        (dy, u)
    }

    /// One pointwise evaluation.
    #[derive(Debug, Clone, Copy)]
    pub struct Point {
        /// V2 (J).
        pub v2: f64,
        /// dV2/dt along the closed-loop vector field, exact (dual numbers) (W).
        pub v2_dot: f64,
        /// The right-hand side of (6.30) (W).
        pub rhs: f64,
        /// −sᵀD(X, s)Ẋ_r (W).
        pub coriolis: f64,
        /// The size of what cancels in V̇2 (W): for every ½w e² with e = â − a,
        /// w|e|(|â'| + |a'|); for ½sᵀMs, |Ms|ᵀ(|Ẍ| + |Ẍ_r|) + ½|s|ᵀ|Ṁ||s|;
        /// plus |(6.30)| and |sᵀD(X, s)Ẋ_r|.
        pub scale: f64,
    }

    /// V2, its exact rate and (6.30) at (t, y). `lv` is the V2 to differentiate
    /// (possibly mutated); `l` gives (6.30) and the true values.
    pub fn point(plant: &Plant, ctrl: &AccelFeedback, l: &Lyap, lv: &Lyap, t: f64, y: &[f64]) -> Point {
        let (ns, nc) = (plant.n_states(), plant.n_cyl());
        let lay = ctrl.layout();
        let pl = plant.layout;
        let (dy, _) = closed_loop(plant, ctrl, t, y);
        let yd: Vec<Dual64> = y.iter().zip(&dy).map(|(a, b)| Dual64::new(*a, *b)).collect();
        let rf = ctrl.reference.eval_dual(t);
        let p = parts(plant, ctrl, lv, &yd, &rf);
        let v2_dot = p.total().eps;
        // (6.30)
        let r = ctrl.reference.eval(t);
        let pose = Vector3::new(y[0], y[1], y[2]);
        let vel = Vector3::new(y[3], y[4], y[5]);
        let xdr = r.v - l.lambda.component_mul(&(pose - r.x));
        let s = vel - xdr;
        let terms = ctrl.model.terms(&pose, &vel).unwrap();
        let n = plant.n_robots();
        let jbar = lever_arms(&ctrl.model, &terms[..n]);
        let js = ja_t(&terms[..n], &jbar, &s);
        let xp = ja_t(&terms[..n], &jbar, &vel);
        let xc = &y[ns..];
        let fd = ctrl.desired_force(&pose, &vel, &xc[..lay.end()], &[r.x, r.v, r.a], &[0.0; MAX_INT]).unwrap();
        let coriolis = -s.dot(&d_times(ctrl, l, &pose, &s, &xdr));
        let mut rhs = -s.dot(&l.k_d.component_mul(&s));
        for k in 0..nc {
            let s12 = l.theta[lay.nt - nc + k];
            let f = plant.robots[k / 3].actuators[k % 3].force(y[pl.p_in() + k], y[pl.p_out() + k]);
            let ft = f - fd[k];
            let rk = ctrl.bristle.ratio(xp[k]);
            let z = y[pl.z() + k];
            let (z0, z1) = (xc[lay.z0() + k] - z, xc[lay.z1() + k] - z);
            rhs -= s12 * js[k] * js[k] + l.k_f[k] * l.g_f[k] * ft * ft + rk * l.sigma0 * l.g_z0[k] * z0 * z0 + rk * l.sigma1 * l.g_z1[k] * z1 * z1;
        }
        let sr = p.s.map(|v| v.re);
        let ms = (p.m.map(|v| v.re) * sr).abs();
        let mut scale = ms.dot(&(p.vel.map(|v| v.eps.abs()) + p.xdr.map(|v| v.eps.abs()))) + 0.5 * sr.abs().dot(&(p.m.map(|v| v.eps.abs()) * sr.abs()));
        for (w, e, hat, tru) in &p.errors {
            scale += w * e.re.abs() * (hat.eps.abs() + tru.eps.abs());
        }
        let scale = scale + rhs.abs() + coriolis.abs();
        Point { v2: p.total().re, v2_dot, rhs, coriolis, scale }
    }

    /// D(X, w) v with the true θ: Θ(X, w, v, 0)θ − G(X).
    pub fn d_times(ctrl: &AccelFeedback, l: &Lyap, pose: &Vector3<f64>, w: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let n = ctrl.model.n();
        let nt = ctrl.model.n_theta();
        let terms = ctrl.model.terms(pose, w).unwrap();
        let z = Vector3::zeros();
        ctrl.model.dynamics_theta(&terms[..n], &l.theta[..nt], w, v, &z) - ctrl.model.dynamics_theta(&terms[..n], &l.theta[..nt], w, &z, &z)
    }
}
