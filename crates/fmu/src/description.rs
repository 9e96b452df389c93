//! `modelDescription.xml` (FMI 2.0) from the variable table the binary uses: every variable a flat
//! real scalar with its unit (declared in `UnitDefinitions` with SI base units), description,
//! causality, variability and start value; `ModelStructure` lists every output, and every output
//! again as an initial unknown (a co-simulation FMU exposes no derivatives).

use crate::variables::{Causality, Variable};

/// The model identifier: the binary's file name (`binaries/linux64/cohydra_plant.so`).
pub const PLANT_IDENTIFIER: &str = "cohydra_plant";

/// SI base-unit exponents of each unit the variables use (kg, m, s, A, rad).
const UNITS: [(&str, [i32; 5]); 10] = [
    ("kg", [1, 0, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0]),
    ("s", [0, 0, 1, 0, 0]),
    ("rad", [0, 0, 0, 0, 1]),
    ("m/s", [0, 1, -1, 0, 0]),
    ("rad/s", [0, 0, -1, 0, 1]),
    ("V", [1, 2, -3, -1, 0]),
    ("Pa", [1, -1, -2, 0, 0]),
    ("N", [1, 1, -2, 0, 0]),
    ("N.m", [1, 2, -2, 0, 0]),
];

/// XML text with `&`, `<`, `>` and `"` escaped.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A real number as XML text (shortest round-trip form).
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// What the model description says besides the variables.
#[derive(Debug, Clone)]
pub struct DescriptionInfo<'a> {
    /// Model name (e.g. "cohydra plant (magnum)").
    pub model_name: &'a str,
    /// What the model is.
    pub description: &'a str,
    /// GUID shared with the binary's resources.
    pub guid: &'a str,
    /// Generating tool and version.
    pub tool: &'a str,
    /// Default experiment: stop time (s) and communication step (s).
    pub stop_time: f64,
    /// Default communication step (s).
    pub step: f64,
}

/// The model description of a co-simulation FMU with these variables.
pub fn model_description(info: &DescriptionInfo, variables: &[Variable]) -> String {
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{}\" description=\"{}\" generationTool=\"{}\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n",
        esc(info.model_name),
        esc(info.guid),
        esc(info.description),
        esc(info.tool)
    ));
    x.push_str(&format!(
        "  <CoSimulation modelIdentifier=\"{PLANT_IDENTIFIER}\" needsExecutionTool=\"false\" canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"false\" canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\"/>\n"
    ));
    x.push_str("  <UnitDefinitions>\n");
    for (name, e) in UNITS {
        let attrs: String = ["kg", "m", "s", "A", "rad"].iter().zip(e).filter(|(_, v)| *v != 0).map(|(k, v)| format!(" {k}=\"{v}\"")).collect();
        x.push_str(&format!("    <Unit name=\"{}\"><BaseUnit{attrs}/></Unit>\n", esc(name)));
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str(&format!("  <DefaultExperiment startTime=\"0.0\" stopTime=\"{}\" stepSize=\"{}\"/>\n", num(info.stop_time), num(info.step)));
    x.push_str("  <ModelVariables>\n");
    for v in variables {
        let (causality, variability, initial) = match v.causality {
            Causality::Parameter => ("parameter", "fixed", " initial=\"exact\""),
            Causality::Input => ("input", "continuous", ""),
            Causality::Output => ("output", "continuous", " initial=\"calculated\""),
        };
        let unit = if v.unit == "1" { String::new() } else { format!(" unit=\"{}\"", esc(v.unit)) };
        let start = v.start.map_or(String::new(), |s| format!(" start=\"{}\"", num(s)));
        x.push_str(&format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{causality}\" variability=\"{variability}\"{initial}>\n      <Real{unit}{start}/>\n    </ScalarVariable>\n",
            esc(&v.name),
            v.vr,
            esc(&v.description)
        ));
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    let outputs: Vec<usize> = variables.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output).map(|(k, _)| k + 1).collect();
    for k in &outputs {
        x.push_str(&format!("      <Unknown index=\"{k}\"/>\n"));
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for k in &outputs {
        x.push_str(&format!("      <Unknown index=\"{k}\"/>\n"));
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::plant_variables;

    #[test]
    fn every_variable_is_declared_once_with_a_declared_unit() {
        let vars = plant_variables(2, [80.0, 2e7, 1.0, 1e-4, 0.0]);
        let info = DescriptionInfo { model_name: "m <&>", description: "d", guid: "{g}", tool: "t", stop_time: 1.0, step: 1e-3 };
        let xml = model_description(&info, &vars);
        assert!(xml.contains("modelName=\"m &lt;&amp;&gt;\""));
        assert_eq!(xml.matches("<ScalarVariable ").count(), vars.len());
        for v in &vars {
            assert_eq!(xml.matches(&format!("name=\"{}\"", v.name)).count(), 1, "{}", v.name);
            if v.unit != "1" {
                assert!(xml.contains(&format!("<Unit name=\"{}\">", v.unit)), "unit {} of {} is declared", v.unit, v.name);
            }
        }
        let n_out = vars.iter().filter(|v| v.causality == Causality::Output).count();
        assert_eq!(xml.matches("<Unknown ").count(), 2 * n_out);
    }
}
