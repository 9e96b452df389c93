//! The rig's distributed sampled-data loop (thesis Section 8.2, Fig. 8.3):
//! two workstations, one per actuator, each running the same controller on
//! its own copy of the controller state and applying only its own valve
//! input. Each reads its own encoder (quantized), velocity (filtered
//! difference), chamber pressures (noisy) and — workstation 1 — the load cell
//! (noisy); the other side's readings arrive over the network after a delay
//! of `network_delay` samples. By default the object position is actuator 1's
//! encoder (Section 8.2.3: the more accurate one), so workstation 2 sees it
//! delayed; `object_position = "actuator2"` is the literal reading of
//! Section 8.2.1 (workstation 2 has the object position and sends it to
//! workstation 1, which sees it delayed), and `"local"` gives each
//! workstation its own encoder. Each encoder has a relative scale error
//! (`sensors.encoder_scale_error`, Section 8.1). The supply pressure the
//! controllers use is the nominal one.
//!
//! With ideal sensors and no delay both workstations see the plant's ideal
//! measurement, their states stay equal, and the loop is the plain sampled
//! loop of [`crate::sim::sampled`] (a test checks it).
//!
//! Sensor and network states (encoder zero, filter states, delay buffers,
//! the noise generator) are explicit and owned by the loop; the run is
//! reproducible from `sensors.seed`.

use serde::{Deserialize, Serialize};

use crate::control::{Controller, Measurement, Needs};
use crate::error::{Error, Result};
use crate::model::plant_model::PlantModel;
use crate::model::rig::RigPlant;
use crate::config::check::{check_all, limits, num, Domain};
use crate::config::{IntegratorKind, Mode, SimOptions, XcMethod};
use crate::sim::sampled::{rk4_xc, sample_loop, sim_err, Held, RecordSample, Recorder, Stepper, Trajectory};
use crate::sim::sensors::{encoder, DelayLine, FilteredDifference, Message, Rng, SensorConfig, MAX_DELAY};
use crate::MAX_CYL;

fn d_delay() -> usize {
    1
}

/// Sensors and network of the rig loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigLoopConfig {
    /// Sensor models.
    #[serde(default)]
    pub sensors: SensorConfig,
    /// Delay of the link between the workstations (samples).
    #[serde(default = "d_delay")]
    pub network_delay: usize,
    /// Where each workstation takes the object position from.
    #[serde(default)]
    pub object_position: ObjectPosition,
    /// Where the workstation that receives the object position over the
    /// network takes the desired trajectory from.
    #[serde(default)]
    pub reference_source: ReferenceSource,
}

/// The desired-trajectory source of the workstation that receives the object
/// position over the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceSource {
    /// The desired trajectory travels with the object position (Section
    /// 8.2.1: "desired and actual positions and velocities, and desired
    /// accelerations" are sent in one message): the receiver evaluates X^d of
    /// the sample whose position it holds, t − d·T, so both workstations see
    /// the same error e, one of them `d` samples late.
    #[default]
    Sender,
    /// Each workstation evaluates X^d at its own clock t: the receiver pairs a
    /// position d samples old with the current X^d, an error offset of
    /// about −Ẋ·d·T between the two workstations.
    Clock,
}

/// The object-position source of the workstations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectPosition {
    /// Actuator 1's encoder for both (Section 8.2.3: the more accurate one);
    /// workstation 2 receives it over the network.
    #[default]
    Actuator1,
    /// Each workstation its own encoder (X = d_i(x_i − x_i⁰); the two differ
    /// by the spring deflection, but neither waits for the network).
    Local,
    /// Actuator 2's encoder for both (Section 8.2.1: workstation 2 "has the
    /// object position" and sends it to workstation 1, which receives it
    /// over the network).
    Actuator2,
}

impl Default for RigLoopConfig {
    fn default() -> Self {
        RigLoopConfig { sensors: SensorConfig::default(), network_delay: 1, object_position: ObjectPosition::Actuator1, reference_source: ReferenceSource::Sender }
    }
}

impl RigLoopConfig {
    /// Ideal sensors, no delay.
    pub fn ideal() -> Self {
        RigLoopConfig { sensors: SensorConfig::ideal(), network_delay: 0, object_position: ObjectPosition::Actuator1, reference_source: ReferenceSource::Sender }
    }

    /// Check the settings against their domains ([`SENSOR_DOMAINS`]); errors name the field.
    pub fn validate(&self) -> Result<()> {
        let s = &self.sensors;
        let [d_res, d_cut, d_p, d_f] = SENSOR_DOMAINS;
        check_all("sensors.", &[
            ("encoder_resolution", s.encoder_resolution, d_res),
            ("velocity_cutoff_hz", s.velocity_cutoff_hz, d_cut),
            ("pressure_noise", s.pressure_noise, d_p),
            ("load_cell_noise", s.load_cell_noise, d_f),
        ])?;
        for (k, e) in s.encoder_scale_error.iter().enumerate() {
            if !(e.is_finite() && e.abs() < 0.5) {
                return Err(Error::config(format!("sensors.encoder_scale_error[{k}]"), format!("must be finite with |ε| < 0.5, got {}", num(*e))));
            }
        }
        if self.network_delay > MAX_DELAY {
            return Err(Error::config("network_delay", format!("at most {MAX_DELAY} samples, got {}", self.network_delay)));
        }
        Ok(())
    }
}

/// Domains of the sensor settings: the encoder resolution in [0, 0.1] m (a tenth of a metre, some
/// 2600 times the rig's 0.038 mm), the velocity filter's cut-off in [0, 1e5] Hz (0: ideal), the
/// pressure noise in [0, 1e8] Pa (an order above any supply pressure) and the load-cell noise in
/// [0, 1e7] N (the configuration's largest force), as standard deviations.
pub const SENSOR_DOMAINS: [Domain; 4] = [
    Domain::Range(0.0, 0.1, "m"),
    Domain::Range(0.0, 1e5, "Hz"),
    Domain::Range(0.0, 1e8, "Pa"),
    Domain::Range(0.0, limits::FORCE, "N"),
];

/// Names of the extra channels the rig loop records.
/// `xdot_piston_ws1_1`, `xdot_piston_ws1_2` are the piston speeds workstation 1's controller uses
/// (its filtered difference, actuator 2's received over the network).
pub const RIG_CHANNELS: [&str; 8] = ["x_measured", "xdot_measured", "x_measured_ws2", "load_cell", "p_s", "p_s_true", "xdot_piston_ws1_1", "xdot_piston_ws1_2"];

/// The sensor and network state of the loop.
#[derive(Clone)]
struct Sensors {
    cfg: SensorConfig,
    rng: Rng,
    filters: [FilteredDifference; 2],
    /// 1 → 2 and 2 → 1.
    links: [DelayLine; 2],
}

impl Sensors {
    /// One sample: each workstation's own message, and what it received.
    fn read(&mut self, plant: &RigPlant, t: f64, x: &[f64], m_true: &Measurement) -> ([Message; 2], [Message; 2]) {
        let _ = t;
        let mut own = [Message::default(); 2];
        for k in 0..2 {
            let enc = encoder(m_true.x_piston[k], plant.x0[k], self.cfg.encoder_resolution, self.cfg.encoder_scale_error[k]);
            let v = if self.cfg.velocity_cutoff_hz > 0.0 { self.filters[k].step(enc) } else { m_true.xd_piston[k] };
            let (n1, n2) = (self.rng.normal(), self.rng.normal());
            own[k] = Message { x: enc, v, p_in: x[plant.p_in() + k] + self.cfg.pressure_noise * n1, p_out: x[plant.p_out() + k] + self.cfg.pressure_noise * n2, load: 0.0 };
        }
        let n3 = self.rng.normal();
        own[0].load = m_true.f_c.map_or(0.0, |f| f[0][0]) + self.cfg.load_cell_noise * n3;
        let at2 = self.links[0].push(own[0]);
        let at1 = self.links[1].push(own[1]);
        (own, [at1, at2])
    }
}

/// The measurement workstation `w` assembles from its own and the received message.
fn assemble(plant: &RigPlant, t: f64, w: usize, own: &[Message; 2], recv: &[Message; 2], forces: bool, source: ObjectPosition) -> Measurement {
    let msgs = if w == 0 { [own[0], recv[0]] } else { [recv[1], own[1]] };
    let j = match source {
        ObjectPosition::Actuator1 => 0,
        ObjectPosition::Local => w,
        ObjectPosition::Actuator2 => 1,
    };
    let dj = plant.dir[j];
    plant.line_measurement(
        t,
        (dj * (msgs[j].x - plant.x0[j]), dj * msgs[j].v),
        ([msgs[0].x, msgs[1].x], [msgs[0].v, msgs[1].v]),
        ([msgs[0].p_in, msgs[1].p_in], [msgs[0].p_out, msgs[1].p_out]),
        forces.then_some(msgs[0].load),
    )
}

/// Run `controller` on the rig through the two-workstation loop from `x0`.
/// The recorded controller state is workstation 1's. `opts.mode` must be
/// sampled (the rig models real computers).
pub fn simulate_rig(plant: &RigPlant, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, rig: &RigLoopConfig, progress: &mut dyn FnMut(f64) -> bool) -> Result<Trajectory> {
    opts.validate()?;
    let mut tr = Trajectory::for_run(plant, controller, opts)?;
    simulate_rig_into(plant, controller, x0, opts, rig, progress, &mut tr)?;
    Ok(tr)
}

/// The whole state of the two-workstation loop at the start of a sample:
/// the plant, both workstations' controller states, the velocity filters and
/// the delay lines (and the noise generator), with scratch space, allocated
/// once per run.
#[derive(Clone)]
struct LoopState {
    x: Vec<f64>,
    xc: [Vec<f64>; 2],
    dxc: [Vec<f64>; 2],
    st: Vec<Vec<f64>>,
    u: [f64; 2],
    sensors: Sensors,
}

impl LoopState {
    /// The loop at rest at `x0` before its first sample.
    fn new(plant: &RigPlant, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, rig: &RigLoopConfig) -> Result<Self> {
        let nxc = controller.n_states();
        let m0 = plant.measure(0.0, x0, Needs::new(true, false))?;
        // before the first message the receivers hold the start reading (encoder and true velocity), and
        // the velocity filters start at rest at the start encoder reading
        let enc0 = |k: usize| encoder(m0.x_piston[k], plant.x0[k], rig.sensors.encoder_resolution, rig.sensors.encoder_scale_error[k]);
        let fill = |k: usize| Message { x: enc0(k), v: m0.xd_piston[k], p_in: x0[plant.p_in() + k], p_out: x0[plant.p_out() + k], load: m0.f_c.map_or(0.0, |f| f[0][0]) };
        let mut filters = [FilteredDifference::new(rig.sensors.velocity_cutoff_hz, opts.period, enc0(0)), FilteredDifference::new(rig.sensors.velocity_cutoff_hz, opts.period, enc0(1))];
        for k in 0..2 {
            filters[k].v = m0.xd_piston[k];
        }
        let sensors = Sensors { cfg: rig.sensors, rng: Rng::new(rig.sensors.seed), filters, links: [DelayLine::new(rig.network_delay, fill(0))?, DelayLine::new(rig.network_delay, fill(1))?] };
        Ok(LoopState {
            x: x0.to_vec(),
            xc: [vec![0.0; nxc], vec![0.0; nxc]],
            dxc: [vec![0.0; nxc], vec![0.0; nxc]],
            st: if opts.xc_method == XcMethod::Rk4 { vec![vec![0.0; nxc]; 4] } else { Vec::new() },
            u: [0.0; 2],
            sensors,
        })
    }

    /// Sample `k`: read the sensors, exchange the messages, run both
    /// workstations (initializing their states at k = 0) and set the held
    /// valve inputs. Returns the two workstations' measurements and the
    /// workstations' own messages.
    fn control(&mut self, plant: &RigPlant, controller: &dyn Controller, rig: &RigLoopConfig, opts: &SimOptions, k: usize) -> Result<([Measurement; 2], [Message; 2])> {
        let t = k as f64 * opts.period;
        // the clock each workstation evaluates the reference at: the receiver of the object position
        // uses the sample its position comes from when the reference travels with it
        let t_late = if k >= rig.network_delay { (k - rig.network_delay) as f64 * opts.period } else { 0.0 };
        let t_ws = match (rig.reference_source, rig.object_position) {
            (ReferenceSource::Sender, ObjectPosition::Actuator1) => [t, t_late],
            (ReferenceSource::Sender, ObjectPosition::Actuator2) => [t_late, t],
            _ => [t, t],
        };
        let forces = controller.needs_contact_forces();
        PlantModel::check_inputs(plant, &self.x, &self.u).map_err(|e| sim_err(t, e))?;
        let m_true = plant.measure(t, &self.x, Needs::new(true, false)).map_err(|e| sim_err(t, e))?;
        let (own, recv) = self.sensors.read(plant, t, &self.x, &m_true);
        let ms = [assemble(plant, t_ws[0], 0, &own, &recv, forces, rig.object_position), assemble(plant, t_ws[1], 1, &own, &recv, forces, rig.object_position)];
        let mut uw = [0.0; MAX_CYL];
        for w in 0..2 {
            if k == 0 {
                controller.init_state(&ms[w], &mut self.xc[w])?;
                controller.project_state(&mut self.xc[w]);
            }
            controller.update(&ms[w], &self.xc[w], &mut uw[..2], &mut self.dxc[w]).map_err(|e| sim_err(t, e))?;
            if !uw[w].is_finite() {
                return Err(Error::Simulation { t, message: format!("workstation {} returned a non-finite valve input", w + 1) });
            }
            self.u[w] = plant.saturate(uw[w]);
        }
        Ok((ms, own))
    }

    /// Advance both controller states and the plant over the sample period after [`LoopState::control`].
    fn advance(&mut self, plant: &RigPlant, controller: &dyn Controller, opts: &SimOptions, stepper: &mut Stepper, t: f64, ms: &[Measurement; 2]) -> Result<()> {
        for w in 0..2 {
            match opts.xc_method {
                XcMethod::Euler => {
                    for (a, b) in self.xc[w].iter_mut().zip(&self.dxc[w]) {
                        *a += opts.period * b;
                    }
                }
                XcMethod::Rk4 => rk4_xc(controller, &ms[w], 2, t, opts.period, &mut self.xc[w], &self.dxc[w], &mut self.st)?,
            }
            controller.project_state(&mut self.xc[w]);
        }
        let sys = Held { plant, u: &self.u };
        stepper.advance(&sys, t, t + opts.period, &mut self.x, true)?;
        if let Some(i) = self.x.iter().position(|v| !v.is_finite()) {
            return Err(Error::Simulation { t: t + opts.period, message: format!("state {} became non-finite", PlantModel::state_names(plant)[i]) });
        }
        Ok(())
    }

    /// Length of [`LoopState::flat`].
    fn n_flat(&self) -> usize {
        self.x.len() + 2 * self.xc[0].len() + 4 + 2 * 5 * self.sensors.links[0].slots().len()
    }

    /// The loop state as one vector (plant, controller states of workstations 1 and 2, the filters'
    /// last position and velocity, every slot of both delay lines), read (`set = false`) into `v`
    /// or written from it.
    fn flat(&mut self, v: &mut [f64], set: bool) {
        let mut i = 0;
        let mut io = |a: &mut f64| {
            if set {
                *a = v[i];
            } else {
                v[i] = *a;
            }
            i += 1;
        };
        self.x.iter_mut().for_each(&mut io);
        self.xc[0].iter_mut().for_each(&mut io);
        self.xc[1].iter_mut().for_each(&mut io);
        for f in self.sensors.filters.iter_mut() {
            io(&mut f.last);
            io(&mut f.v);
        }
        for l in self.sensors.links.iter_mut() {
            for m in l.slots_mut() {
                for a in [&mut m.x, &mut m.v, &mut m.p_in, &mut m.p_out, &mut m.load] {
                    io(a);
                }
            }
        }
    }
}

/// [`simulate_rig`], sending every recorded sample (and the rig's extra channels [`RIG_CHANNELS`])
/// to `tr` (e.g. the streaming metrics of a Monte-Carlo batch).
pub fn simulate_rig_into<R: Recorder + ?Sized>(
    plant: &RigPlant,
    controller: &dyn Controller,
    x0: &[f64],
    opts: &SimOptions,
    rig: &RigLoopConfig,
    progress: &mut dyn FnMut(f64) -> bool,
    tr: &mut R,
) -> Result<()> {
    check(plant, x0, opts, rig)?;
    tr.extra_names(&RIG_CHANNELS);
    let ns = PlantModel::n_states(plant);
    let nxc = controller.n_states();
    let n_samples = (opts.duration / opts.period).round().max(1.0) as usize;
    let mut ls = LoopState::new(plant, controller, x0, opts, rig)?;
    let mut yrec = vec![0.0; ns + nxc];
    let mut stepper = Stepper::new(opts, PlantModel::state_names(plant), false);
    let ps_i = plant.p_s();
    sample_loop(n_samples, opts.period, tr, progress, |k, t, tr| {
        Ok((|| -> Result<()> {
            let (ms, own) = ls.control(plant, controller, rig, opts, k)?;
            if k % opts.record_every == 0 {
                yrec[..ns].copy_from_slice(&ls.x);
                yrec[ns..].copy_from_slice(&ls.xc[0]);
                let extra = [ms[0].pose[0], ms[0].vel[0], ms[1].pose[0], own[0].load, ms[0].p_s, ls.x[ps_i], ms[0].xd_piston[0], ms[0].xd_piston[1]];
                // F̂_fc with the piston speeds workstation 1's controller used (its measured ones)
                let speeds = &ms[0].xd_piston[..ls.u.len()];
                tr.record(plant, &RecordSample { t, x_d: &controller.reference(t), y: &yrec, u: &ls.u, controller, speeds: Some(speeds) })?;
                tr.record_extra(&extra);
            }
            if k == n_samples {
                return Ok(());
            }
            ls.advance(plant, controller, opts, &mut stepper, t, &ms)
        })())
    })?;
    progress(1.0);
    tr.finish(stepper.steps(n_samples, opts.period));
    Ok(())
}

fn check(plant: &RigPlant, x0: &[f64], opts: &SimOptions, rig: &RigLoopConfig) -> Result<()> {
    opts.validate()?;
    rig.validate()?;
    if opts.mode != Mode::Sampled {
        return Err(Error::config("simulation.mode", "the rig loop is sampled (its controllers run on real computers)"));
    }
    PlantModel::check_inputs(plant, x0, &[0.0; 2])
}

/// The one-sample map of the whole loop, linearized at sample `k_star` of a
/// run from `x0`: the loop runs to the start of sample `k_star`, then each
/// component of its state (plant, both controller states, velocity filters,
/// delay-line slots: `n` numbers) is perturbed by ±δ_i = ±(`rel` |s_i| + 1e-12)
/// and the loop advanced by one sample; the central differences give the
/// Jacobian J (n × n, row-major), whose eigenvalues z are the loop's local
/// discrete-time modes (frequency arg z / 2πT, decay ln|z| / T). Sensor noise
/// and quantization must be off (the map must be smooth); returns (J, n).
/// Not on any per-step path (it clones the loop state 2n times).
pub fn loop_jacobian(plant: &RigPlant, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, rig: &RigLoopConfig, k_star: usize, rel: f64) -> Result<(Vec<f64>, usize)> {
    check(plant, x0, opts, rig)?;
    let s = &rig.sensors;
    if s.encoder_resolution != 0.0 || s.pressure_noise != 0.0 || s.load_cell_noise != 0.0 {
        return Err(Error::config("rig.sensors", "the linearization needs encoder_resolution = pressure_noise = load_cell_noise = 0"));
    }
    if !(rel.is_finite() && rel > 0.0) {
        return Err(Error::config("rel", format!("must be positive, got {rel}")));
    }
    // every perturbed evaluation must start from the same integrator state: a fixed-step method has none, an
    // adaptive one would carry its step size (and step count) from one evaluation into the next
    if !matches!(opts.integrator, IntegratorKind::Rk4 { .. }) {
        return Err(Error::config("integrator", "the linearization needs the fixed-step rk4 integrator"));
    }
    // the first sample initializes the controller states, which would overwrite the perturbed ones
    if k_star == 0 {
        return Err(Error::config("k_star", "must be at least 1 (sample 0 initializes the controller states)"));
    }
    let mut ls = LoopState::new(plant, controller, x0, opts, rig)?;
    let mut stepper = Stepper::new(opts, PlantModel::state_names(plant), false);
    for k in 0..k_star {
        let (ms, _) = ls.control(plant, controller, rig, opts, k)?;
        ls.advance(plant, controller, opts, &mut stepper, k as f64 * opts.period, &ms)?;
    }
    let n = ls.n_flat();
    let mut s0 = vec![0.0; n];
    ls.flat(&mut s0, false);
    let t = k_star as f64 * opts.period;
    let mut step = |v: &[f64], out: &mut [f64]| -> Result<()> {
        let mut l = ls.clone();
        l.flat(&mut v.to_vec(), true);
        let (ms, _) = l.control(plant, controller, rig, opts, k_star)?;
        l.advance(plant, controller, opts, &mut stepper, t, &ms)?;
        l.flat(out, false);
        Ok(())
    };
    let mut jac = vec![0.0; n * n];
    let (mut v, mut fp, mut fm) = (s0.clone(), vec![0.0; n], vec![0.0; n]);
    for j in 0..n {
        let d = rel * s0[j].abs() + 1e-12;
        v[j] = s0[j] + d;
        step(&v, &mut fp)?;
        v[j] = s0[j] - d;
        step(&v, &mut fm)?;
        v[j] = s0[j];
        for i in 0..n {
            jac[i * n + j] = (fp[i] - fm[i]) / (2.0 * d);
        }
    }
    Ok((jac, n))
}
