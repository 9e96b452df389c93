//! The FMU's variables: every input, output and parameter a flat real scalar with a value reference,
//! a unit and a description. One table, built from the plant's size, serves the binary (which value
//! a reference reads or writes) and `modelDescription.xml` (what the host is told), so the two
//! cannot disagree.

use serde::Serialize;

/// What a variable is to the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Causality {
    /// Set by the host before initialization (fixed afterwards).
    Parameter,
    /// Set by the host at any communication point.
    Input,
    /// Computed by the FMU.
    Output,
}

/// Where a variable's value lives in an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// A parameter, by [`Param`].
    Param(Param),
    /// Valve voltage k (V).
    Valve(usize),
    /// External wrench component i (N, N, N m).
    Wrench(usize),
    /// The closed loop's shift δ of the reference pose, component i (m, m, rad).
    Shift(usize),
    /// An output, by [`Out`].
    Out(Out),
}

/// The parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// Payload (object) mass (kg).
    PayloadMass,
    /// Supply pressure P_s (Pa).
    SupplyPressure,
    /// Factor on every friction force (viscous k_damp; LuGre F_st, F_sl and σ2).
    FrictionScale,
    /// The internal integrator's (largest) step (s), independent of the communication step.
    SolverStep,
    /// The internal integrator's relative tolerance: 0 for fixed-step RK4, > 0 for an adaptive
    /// method (the plant: tsit5 with an absolute tolerance of 1 % of it; the closed loop: the
    /// scenario's method with its ratio of absolute to relative tolerance) with the solver step as
    /// its largest step.
    SolverTolerance,
}

/// The outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Out {
    /// Object pose component i (m, m, rad).
    Pose(usize),
    /// Object velocity component i (m/s, m/s, rad/s).
    Velocity(usize),
    /// Piston position of cylinder k (m).
    Piston(usize),
    /// Inlet chamber pressure of cylinder k (Pa).
    PIn(usize),
    /// Outlet chamber pressure of cylinder k (Pa).
    POut(usize),
    /// Contact wrench of robot i on the object, component j (N, N, N m).
    Contact(usize, usize),
    /// Internal force component j (2.13) (N, N, N m).
    Internal(usize),
    /// Lifting force of robot i: the vertical contact force (N).
    Lift(usize),
    /// The closed loop's reference pose X^d(t) + δ, component i (m, m, rad).
    Reference(usize),
    /// The closed loop's (saturated) valve voltage of cylinder k (V).
    Valve(usize),
}

/// One scalar variable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variable {
    /// Flat name (`u[0]`, `x_o`, `F_c[1].y`).
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Causality.
    pub causality: Causality,
    /// Unit, declared in the model description's unit definitions.
    pub unit: &'static str,
    /// What it is.
    pub description: String,
    /// Start value (parameters and inputs).
    pub start: Option<f64>,
    /// Where its value lives.
    #[serde(skip)]
    pub slot: Slot,
}

/// Default parameter values that do not come from the configuration.
pub const DEFAULT_SOLVER_STEP: f64 = 1e-4;

/// The parameters' start values for a configuration: its payload mass and supply pressure, friction
/// scale 1, RK4 at [`DEFAULT_SOLVER_STEP`].
pub fn default_params(cfg: &cohydra_core::PlantConfig) -> [f64; 5] {
    [cfg.object.mass, cfg.hydraulics.supply_pressure, 1.0, DEFAULT_SOLVER_STEP, 0.0]
}

/// The table being built: each pushed variable gets the next value reference.
struct Table(Vec<Variable>);

impl Table {
    fn push(&mut self, name: String, causality: Causality, unit: &'static str, description: String, start: Option<f64>, slot: Slot) {
        let vr = self.0.len() as u32;
        self.0.push(Variable { name, vr, causality, unit, description, start, slot });
    }

    /// The five parameters, started at `params`.
    fn parameters(&mut self, params: [f64; 5], solver: &str) {
        let p = Causality::Parameter;
        self.push("payload_mass".into(), p, "kg", "mass of the carried object".into(), Some(params[0]), Slot::Param(Param::PayloadMass));
        self.push("supply_pressure".into(), p, "Pa", "supply pressure P_s of every valve".into(), Some(params[1]), Slot::Param(Param::SupplyPressure));
        self.push("friction_scale".into(), p, "1", "factor on every friction force (viscous k_damp; LuGre F_st, F_sl, sigma2)".into(), Some(params[2]), Slot::Param(Param::FrictionScale));
        self.push("solver_step".into(), p, "s", "largest step of the internal integrator (independent of the communication step)".into(), Some(params[3]), Slot::Param(Param::SolverStep));
        self.push("solver_tolerance".into(), p, "1", format!("relative tolerance of the internal integrator: 0 for fixed-step RK4, > 0 for {solver}"), Some(params[4]), Slot::Param(Param::SolverTolerance));
    }

    /// The plant's outputs (pose, velocity, pistons, pressures, contact, internal and lifting forces).
    fn plant_outputs(&mut self, n: usize) {
        let (nc, o) = (3 * n, Causality::Output);
        for (i, (c, unit)) in [("x_o", "m"), ("y_o", "m"), ("psi_o", "rad")].into_iter().enumerate() {
            self.push(c.into(), o, unit, format!("object pose: {}", ["x position", "y position (up)", "angle"][i]), None, Slot::Out(Out::Pose(i)));
        }
        for (i, (c, unit)) in [("xdot_o", "m/s"), ("ydot_o", "m/s"), ("psidot_o", "rad/s")].into_iter().enumerate() {
            self.push(c.into(), o, unit, format!("object velocity: {}", ["x", "y", "angular"][i]), None, Slot::Out(Out::Velocity(i)));
        }
        for k in 0..nc {
            self.push(format!("x_piston[{k}]"), o, "m", format!("piston position of cylinder {k}"), None, Slot::Out(Out::Piston(k)));
        }
        for k in 0..nc {
            self.push(format!("p_in[{k}]"), o, "Pa", format!("inlet chamber pressure of cylinder {k}"), None, Slot::Out(Out::PIn(k)));
        }
        for k in 0..nc {
            self.push(format!("p_out[{k}]"), o, "Pa", format!("outlet chamber pressure of cylinder {k}"), None, Slot::Out(Out::POut(k)));
        }
        for i in 0..n {
            for (j, (c, unit)) in [("x", "N"), ("y", "N"), ("z", "N.m")].into_iter().enumerate() {
                self.push(format!("F_c[{i}].{c}"), o, unit, format!("contact wrench of robot {i} on the object, {}", ["x force", "y force", "moment"][j]), None, Slot::Out(Out::Contact(i, j)));
            }
        }
        for (j, (c, unit)) in [("F_int_x", "N"), ("F_int_y", "N"), ("M_int_z", "N.m")].into_iter().enumerate() {
            self.push(c.into(), o, unit, format!("internal force V+(I - W+W) F_c (2.13), {}", ["x force", "y force", "moment"][j]), None, Slot::Out(Out::Internal(j)));
        }
        for i in 0..n {
            self.push(format!("lift[{i}]"), o, "N", format!("lifting force of robot {i} (vertical contact force)"), None, Slot::Out(Out::Lift(i)));
        }
    }
}

/// The pose components' names and units.
const POSE: [(&str, &str, &str); 3] = [("x", "m", "x position"), ("y", "m", "y position (up)"), ("psi", "rad", "angle")];

/// The variable table of a plant FMU with `n` robots (3 cylinders each), parameters started at
/// `params` (payload mass, supply pressure, friction scale, solver step, solver tolerance).
pub fn plant_variables(n: usize, params: [f64; 5]) -> Vec<Variable> {
    let mut t = Table(Vec::new());
    t.parameters(params, "adaptive tsit5 (absolute tolerance 1 % of it)");
    for k in 0..3 * n {
        t.push(format!("u[{k}]"), Causality::Input, "V", format!("valve voltage of cylinder {k} (robot {}, joint {})", k / 3, k % 3), Some(0.0), Slot::Valve(k));
    }
    for (i, (c, unit)) in [("F_ext_x", "N"), ("F_ext_y", "N"), ("M_ext_z", "N.m")].into_iter().enumerate() {
        t.push(c.into(), Causality::Input, unit, format!("external wrench on the object at its centre, {} (world axes)", ["x force", "y force", "moment about z"][i]), Some(0.0), Slot::Wrench(i));
    }
    t.plant_outputs(n);
    t.0
}

/// The variable table of a closed-loop FMU with `n` robots: the parameters of the plant FMU
/// (`solver_tolerance` > 0 selects `adaptive`, the scenario's method), the reference shift as
/// input, and as outputs the reference pose, the plant's outputs and the controller's valve voltages.
pub fn loop_variables(n: usize, params: [f64; 5], adaptive: &str) -> Vec<Variable> {
    let mut t = Table(Vec::new());
    t.parameters(params, adaptive);
    for (i, (c, unit, what)) in POSE.into_iter().enumerate() {
        let description = format!("shift of the reference pose, {what}: the controller follows the scenario's X^d(t) plus this shift (held between communication points)");
        t.push(format!("d{c}_d"), Causality::Input, unit, description, Some(0.0), Slot::Shift(i));
    }
    for (i, (c, unit, what)) in POSE.into_iter().enumerate() {
        t.push(format!("{c}_d"), Causality::Output, unit, format!("reference pose the controller follows (scenario X^d(t) + shift), {what}"), None, Slot::Out(Out::Reference(i)));
    }
    t.plant_outputs(n);
    for k in 0..3 * n {
        t.push(format!("u[{k}]"), Causality::Output, "V", format!("valve voltage of cylinder {k} the controller applies (saturated)"), None, Slot::Out(Out::Valve(k)));
    }
    t.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_are_unique_names_unique_and_every_slot_appears_once() {
        let v = plant_variables(2, [80.0, 2e7, 1.0, 1e-4, 0.0]);
        for (k, var) in v.iter().enumerate() {
            assert_eq!(var.vr as usize, k);
        }
        let mut names: Vec<_> = v.iter().map(|x| x.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), v.len());
        let count = |c: Causality| v.iter().filter(|x| x.causality == c).count();
        assert_eq!(count(Causality::Parameter), 5);
        assert_eq!(count(Causality::Input), 6 + 3);
        assert_eq!(count(Causality::Output), 6 + 6 * 3 + 2 * 3 + 3 + 2);
        assert!(v.iter().all(|x| (x.causality == Causality::Output) == x.start.is_none()));
    }

    #[test]
    fn the_loop_table_has_the_shift_inputs_and_the_plant_outputs_plus_reference_and_valves() {
        let (p, l) = (plant_variables(2, [80.0, 2e7, 1.0, 1e-4, 0.0]), loop_variables(2, [80.0, 2e7, 1.0, 1e-4, 1e-5], "dopri5"));
        for (k, var) in l.iter().enumerate() {
            assert_eq!(var.vr as usize, k);
        }
        let outs = |v: &[Variable]| v.iter().filter(|x| x.causality == Causality::Output).map(|x| x.name.clone()).collect::<Vec<_>>();
        let (po, lo) = (outs(&p), outs(&l));
        assert_eq!(lo.len(), po.len() + 3 + 6);
        assert!(po.iter().all(|n| lo.contains(n)));
        let inputs: Vec<_> = l.iter().filter(|x| x.causality == Causality::Input).map(|x| x.name.as_str()).collect();
        assert_eq!(inputs, ["dx_d", "dy_d", "dpsi_d"]);
        assert!(l.iter().all(|x| (x.causality == Causality::Output) == x.start.is_none()));
        assert!(l[4].description.ends_with("> 0 for dopri5"));
    }
}
