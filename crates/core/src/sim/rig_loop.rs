//! The rig's distributed sampled-data loop (thesis Section 8.2, Fig. 8.3):
//! two workstations, one per actuator, each running the same controller on
//! its own copy of the controller state and applying only its own valve
//! input. Each reads its own encoder (quantized), velocity (filtered
//! difference), chamber pressures (noisy) and — workstation 1 — the load cell
//! (noisy); the other side's readings arrive over the network after a delay
//! of `network_delay` samples. The object position is actuator 1's encoder
//! (Section 8.2.3: the more accurate one), so workstation 2 sees it delayed
//! (`object_position = "local"`: each workstation uses its own encoder
//! instead). Section 8.2.1 says the opposite (workstation 2 has the object
//! position and sends it to workstation 1); the thesis contradicts itself
//! there, and this follows 8.2.3 and SPEC §5. The supply pressure the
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

use crate::control::{Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::plant_model::PlantModel;
use crate::model::rig::RigPlant;
use crate::sim::sampled::{rk4_xc, sim_err, Held, Mode, Recorder, SimOptions, Stepper, Trajectory, XcMethod};
use crate::sim::sensors::{quantize, DelayLine, FilteredDifference, Message, Rng, SensorConfig, MAX_DELAY};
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
}

impl Default for RigLoopConfig {
    fn default() -> Self {
        RigLoopConfig { sensors: SensorConfig::default(), network_delay: 1, object_position: ObjectPosition::Actuator1 }
    }
}

impl RigLoopConfig {
    /// Ideal sensors, no delay.
    pub fn ideal() -> Self {
        RigLoopConfig { sensors: SensorConfig::ideal(), network_delay: 0, object_position: ObjectPosition::Actuator1 }
    }

    /// Check the settings; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let s = &self.sensors;
        for (f, v) in [
            ("sensors.encoder_resolution", s.encoder_resolution),
            ("sensors.velocity_cutoff_hz", s.velocity_cutoff_hz),
            ("sensors.pressure_noise", s.pressure_noise),
            ("sensors.load_cell_noise", s.load_cell_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::config(f, format!("must be non-negative and finite, got {v}")));
            }
        }
        if self.network_delay > MAX_DELAY {
            return Err(Error::config("network_delay", format!("at most {MAX_DELAY} samples, got {}", self.network_delay)));
        }
        Ok(())
    }
}

/// Names of the extra channels the rig loop records.
pub const RIG_CHANNELS: [&str; 6] = ["x_measured", "xdot_measured", "x_measured_ws2", "load_cell", "p_s", "p_s_true"];

/// The sensor and network state of the loop.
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
            let enc = plant.x0[k] + quantize(m_true.x_piston[k] - plant.x0[k], self.cfg.encoder_resolution);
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
    let mut tr = Trajectory::for_run(plant, controller, opts);
    simulate_rig_into(plant, controller, x0, opts, rig, progress, &mut tr)?;
    Ok(tr)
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
    opts.validate()?;
    rig.validate()?;
    if opts.mode != Mode::Sampled {
        return Err(Error::config("simulation.mode", "the rig loop is sampled (its controllers run on real computers)"));
    }
    tr.extra_names(&RIG_CHANNELS);
    let nc = 2;
    let ns = PlantModel::n_states(plant);
    let nxc = controller.n_states();
    PlantModel::check_inputs(plant, x0, &[0.0; 2])?;
    let n_samples = (opts.duration / opts.period).round().max(1.0) as usize;
    let mut x = x0.to_vec();
    let mut xc = [vec![0.0; nxc], vec![0.0; nxc]];
    let mut dxc = [vec![0.0; nxc], vec![0.0; nxc]];
    let mut yrec = vec![0.0; ns + nxc];
    let mut uw = [0.0; MAX_CYL];
    let mut u = [0.0; 2];
    let mut st: Vec<Vec<f64>> = if opts.xc_method == XcMethod::Rk4 { vec![vec![0.0; nxc]; 4] } else { Vec::new() };
    let mut stepper = Stepper::new(opts.integrator, ns, opts.period);
    let forces = controller.needs_contact_forces();
    let m0 = plant.measure(0.0, &x, true, false)?;
    // before the first message the receivers hold the start reading (encoder and true velocity), and
    // the velocity filters start at rest at the start encoder reading
    let enc0 = |k: usize| plant.x0[k] + quantize(m0.x_piston[k] - plant.x0[k], rig.sensors.encoder_resolution);
    let fill = |k: usize| Message { x: enc0(k), v: m0.xd_piston[k], p_in: x0[plant.p_in() + k], p_out: x0[plant.p_out() + k], load: m0.f_c.map_or(0.0, |f| f[0][0]) };
    let mut filters = [FilteredDifference::new(rig.sensors.velocity_cutoff_hz, opts.period, enc0(0)), FilteredDifference::new(rig.sensors.velocity_cutoff_hz, opts.period, enc0(1))];
    for k in 0..2 {
        filters[k].v = m0.xd_piston[k];
    }
    let mut sensors = Sensors { cfg: rig.sensors, rng: Rng::new(rig.sensors.seed), filters, links: [DelayLine::new(rig.network_delay, fill(0))?, DelayLine::new(rig.network_delay, fill(1))?] };
    let report_every = (n_samples / 100).max(1);
    let mut extra = [0.0; RIG_CHANNELS.len()];
    let ps_i = plant.p_s();
    for k in 0..=n_samples {
        let t = k as f64 * opts.period;
        let step = (|| -> Result<()> {
            PlantModel::check_inputs(plant, &x, &u).map_err(|e| sim_err(t, e))?;
            let m_true = plant.measure(t, &x, true, false).map_err(|e| sim_err(t, e))?;
            let (own, recv) = sensors.read(plant, t, &x, &m_true);
            let ms = [assemble(plant, t, 0, &own, &recv, forces, rig.object_position), assemble(plant, t, 1, &own, &recv, forces, rig.object_position)];
            for w in 0..2 {
                if k == 0 {
                    controller.init_state(&ms[w], &mut xc[w])?;
                    controller.project_state(&mut xc[w]);
                }
                controller.update(&ms[w], &xc[w], &mut uw[..nc], &mut dxc[w]).map_err(|e| sim_err(t, e))?;
                if !uw[w].is_finite() {
                    return Err(Error::Simulation { t, message: format!("workstation {} returned a non-finite valve input", w + 1) });
                }
                u[w] = plant.saturate(uw[w]);
            }
            if k % opts.record_every == 0 {
                yrec[..ns].copy_from_slice(&x);
                yrec[ns..].copy_from_slice(&xc[0]);
                extra = [ms[0].pose[0], ms[0].vel[0], ms[1].pose[0], own[0].load, ms[0].p_s, x[ps_i]];
                tr.record(plant, controller, t, &yrec, &u)?;
                tr.record_extra(&extra);
            }
            if k == n_samples {
                return Ok(());
            }
            for w in 0..2 {
                match opts.xc_method {
                    XcMethod::Euler => {
                        for (a, b) in xc[w].iter_mut().zip(&dxc[w]) {
                            *a += opts.period * b;
                        }
                    }
                    XcMethod::Rk4 => rk4_xc(controller, &ms[w], nc, t, opts.period, &mut xc[w], &dxc[w], &mut st)?,
                }
                controller.project_state(&mut xc[w]);
            }
            let sys = Held { plant, u: &u };
            stepper.advance(&sys, t, t + opts.period, &mut x, true)?;
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(Error::Simulation { t: t + opts.period, message: format!("state {} became non-finite", PlantModel::state_names(plant)[i]) });
            }
            Ok(())
        })();
        if let Err(e) = step {
            match e {
                Error::Simulation { t, message } if !tr.is_empty() && message != "interrupted" => {
                    tr.stop(t, message);
                    break;
                }
                other => return Err(other),
            }
        }
        if k % report_every == 0 && !progress(k as f64 / n_samples as f64) {
            return Err(Error::Simulation { t, message: "interrupted".into() });
        }
    }
    let _ = extra;
    progress(1.0);
    tr.finish(stepper.steps(n_samples, opts.period));
    Ok(())
}
