//! `modelDescription.xml` (FMI 3.0 co-simulation), generated from the value-reference table
//! in [`crate::variables`]: the same rows the getters and setters dispatch on.
use crate::variables::{Dim, Kind, Role, VARIABLES};
use std::fmt::Write as _;

/// The model identifier: the shared object is `binaries/<platform>/PlungeDEM.so`.
pub const MODEL_IDENTIFIER: &str = "PlungeDEM";

/// Instantiation token; an instance made with another token is refused.
pub const INSTANTIATION_TOKEN: &str =
    concat!("{plunge-dem-fmu-", env!("CARGO_PKG_VERSION"), "-vr1}");

/// What the packager knows from the scene.
#[derive(Debug, Clone)]
pub struct Packaged {
    /// [nx, ny, nz] of the scene's fluid grid (1, 1, 1 for a dry scene).
    pub dims: [u64; 3],
    /// The DEM step of the packaged scene (s).
    pub dem_step: f64,
    /// Its duration (s), the default stop time.
    pub stop_time: f64,
    /// Density of the water the FMU assumes by default (kg/m³).
    pub fluid_density: f64,
    /// Kinematic viscosity of that water by default (m²/s).
    pub fluid_viscosity: f64,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The XML document.
pub fn model_description(p: &Packaged) -> String {
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="Plunge DEM node" instantiationToken="{}" description="Hertz-Mindlin DEM of glass beads with drag, buoyancy and added mass from a prescribed fluid velocity field; void fraction and momentum source out" generationTool="plunge dem-fmu {}" variableNamingConvention="flat">"#,
        INSTANTIATION_TOKEN,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true" fixedInternalStepSize="{:e}" canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" canBeInstantiatedOnlyOncePerProcess="false" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false"/>"#,
        p.dem_step
    );
    let units: Vec<&str> = {
        let mut u: Vec<&str> = VARIABLES.iter().filter_map(|v| v.unit).collect();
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
        p.stop_time
    );
    x.push_str("  <ModelVariables>\n");
    for v in VARIABLES {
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
        let start = match (v.role, v.vr) {
            (Role::Parameter, crate::variables::FLUID_DENSITY) => Some(p.fluid_density.to_string()),
            (Role::Parameter, crate::variables::FLUID_VISCOSITY) => {
                Some(format!("{:e}", p.fluid_viscosity))
            }
            (Role::Structural, crate::variables::NX) => Some(p.dims[0].to_string()),
            (Role::Structural, crate::variables::NY) => Some(p.dims[1].to_string()),
            (Role::Structural, crate::variables::NZ) => Some(p.dims[2].to_string()),
            (Role::Input, _) => Some("0".to_string()),
            _ => None,
        };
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
            (Kind::String, _) => {
                let _ = writeln!(
                    x,
                    "    <String {attrs}>\n      <Start value=\"\"/>\n    </String>"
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
    for v in VARIABLES {
        if matches!(v.role, Role::Output | Role::DiscreteOutput) {
            let _ = writeln!(x, r#"    <Output valueReference="{}"/>"#, v.vr);
        }
    }
    for v in VARIABLES {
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
