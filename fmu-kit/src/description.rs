//! `modelDescription.xml` (FMI 3.0 co-simulation), generated from a value-reference table:
//! the same rows the getters and setters dispatch on.
use crate::variables::{Dim, Kind, Role, Var};
use std::fmt::Write as _;

/// What the XML says about the FMU besides its variables.
#[derive(Debug, Clone)]
pub struct Header<'a> {
    /// `modelName`.
    pub model_name: &'a str,
    /// `modelIdentifier`: the shared object is `binaries/<platform>/<id>.so`.
    pub model_identifier: &'a str,
    /// `instantiationToken`.
    pub token: &'a str,
    /// `description`.
    pub description: &'a str,
    /// `generationTool`.
    pub generation_tool: &'a str,
    /// `fixedInternalStepSize` (s), if the FMU has one.
    pub fixed_internal_step: Option<f64>,
    /// The default experiment's stop time (s).
    pub stop_time: f64,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The XML document.
/// The XML document: `start` gives each parameter's and structural parameter's start value
/// (an input it gives none starts at 0).
pub fn model_description(
    h: &Header,
    variables: &[Var],
    start: impl Fn(&Var) -> Option<String>,
) -> String {
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{}" instantiationToken="{}" description="{}" generationTool="{}" variableNamingConvention="flat">"#,
        esc(h.model_name),
        esc(h.token),
        esc(h.description),
        esc(h.generation_tool)
    );
    let step = h
        .fixed_internal_step
        .map(|dt| format!(r#" fixedInternalStepSize="{dt:e}""#))
        .unwrap_or_default();
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true"{step} canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" canBeInstantiatedOnlyOncePerProcess="false" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false"/>"#,
        h.model_identifier
    );
    let units: Vec<&str> = {
        let mut u: Vec<&str> = variables.iter().filter_map(|v| v.unit).collect();
        u.sort_unstable();
        u.dedup();
        u
    };
    x.push_str("  <UnitDefinitions>\n");
    for u in &units {
        let _ = writeln!(x, r#"    <Unit name="{}"/>"#, esc(u));
    }
    x.push_str("  </UnitDefinitions>\n  <TypeDefinitions>\n");
    for u in &units {
        let _ = writeln!(
            x,
            r#"    <Float64Type name="{}" unit="{}"/>"#,
            type_name(u),
            esc(u)
        );
    }
    x.push_str("  </TypeDefinitions>\n");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0" stopTime="{}"/>"#,
        h.stop_time
    );
    x.push_str("  <ModelVariables>\n");
    for v in variables {
        let tag = match v.kind {
            Kind::Float64 => "Float64",
            Kind::UInt64 => "UInt64",
            Kind::String => "String",
        };
        let (causality, variability, initial) = match (v.role, v.kind) {
            (Role::Independent, _) => ("independent", "continuous", None),
            (Role::Parameter, _) => ("parameter", "fixed", Some("exact")),
            (Role::Structural, _) => ("structuralParameter", "fixed", Some("exact")),
            (Role::Input, _) => ("input", "continuous", None),
            (Role::Output, _) => ("output", "continuous", Some("calculated")),
            (Role::DiscreteOutput, _) => ("output", "discrete", Some("calculated")),
        };
        let mut attrs = format!(
            r#"name="{}" valueReference="{}" causality="{causality}" variability="{variability}" description="{}""#,
            v.name,
            v.vr,
            esc(v.description)
        );
        if let Some(i) = initial {
            let _ = write!(attrs, r#" initial="{i}""#);
        }
        if let (Some(u), Kind::Float64) = (v.unit, v.kind) {
            let _ = write!(attrs, r#" declaredType="{}""#, type_name(u));
        }
        let start = start(v).or_else(|| (v.role == Role::Input).then(|| "0".to_string()));
        let dims: String = v
            .dims
            .iter()
            .map(|d| match d {
                Dim::Of(vr) => format!(r#"      <Dimension valueReference="{vr}"/>"#),
                Dim::Fixed(n) => format!(r#"      <Dimension start="{n}"/>"#),
            })
            .collect::<Vec<_>>()
            .join("\n");
        match (v.kind, start) {
            (Kind::String, s) => {
                let _ = writeln!(
                    x,
                    "    <String {attrs}>\n      <Start value=\"{}\"/>\n    </String>",
                    esc(&s.unwrap_or_default())
                );
            }
            (_, Some(s)) if dims.is_empty() => {
                let _ = writeln!(x, r#"    <{tag} {attrs} start="{s}"/>"#);
            }
            (_, Some(s)) => {
                let _ = writeln!(x, "    <{tag} {attrs} start=\"{s}\">\n{dims}\n    </{tag}>");
            }
            (_, None) if dims.is_empty() => {
                let _ = writeln!(x, r#"    <{tag} {attrs}/>"#);
            }
            (_, None) => {
                let _ = writeln!(x, "    <{tag} {attrs}>\n{dims}\n    </{tag}>");
            }
        }
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    for v in variables {
        if matches!(v.role, Role::Output | Role::DiscreteOutput) {
            let _ = writeln!(x, r#"    <Output valueReference="{}"/>"#, v.vr);
        }
    }
    for v in variables {
        if matches!(v.role, Role::Output | Role::DiscreteOutput) {
            let _ = writeln!(x, r#"    <InitialUnknown valueReference="{}"/>"#, v.vr);
        }
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// A type name for a unit: `Float64_m_per_s` for "m/s".
fn type_name(unit: &str) -> String {
    let body: String = unit
        .chars()
        .map(|c| match c {
            '/' => 'p',
            '.' => '_',
            c if c.is_ascii_alphanumeric() => c,
            _ => '_',
        })
        .collect();
    format!("Quantity_{body}")
}
