//! `effects = [...]`: the scene's list of the effects in the loop. When a scene gives the
//! list, it is authoritative: a slot or force that is not named is switched off (its table
//! may stay in the file), a named one whose table leaves it off gets its default model, and
//! without `"fluid"` the scene is dry (no fluid node is started). Unknown names are refused
//! with the allowed list. Without the list, the tables alone say what runs.
use crate::contact::{DampingModel, RollingModel, TangentialModel, TwistingModel};
use crate::scene::Scene;

/// Every effect name a scene may list, with what it switches on.
pub const EFFECTS: &[(&str, &str)] = &[
    ("hertz", "Hertz normal spring (eqs. 6-7, 11); cannot be off"),
    ("damping", "Tsuji delta^1/4 normal dashpot (eqs. 12, 25)"),
    (
        "tangential",
        "Mindlin tangential spring, dashpot and Coulomb slider (eqs. 14-19, 26)",
    ),
    ("twisting", "twisting spring and dashpot (eqs. 20-24)"),
    ("rolling", "EPSD rolling resistance (Ai et al. 2011)"),
    (
        "fluid",
        "the fluid node: volume-averaged flow with void fraction",
    ),
    (
        "drag",
        "drag law of [coupling].drag (default standard_ergun)",
    ),
    ("buoyancy", "hydrostatic buoyancy -rho_f V g"),
    (
        "pressure_gradient",
        "dynamic pressure-gradient force -V grad p'",
    ),
    ("added_mass", "added mass C_m rho_f V (the paper's M term)"),
];

/// The effects that act through the fluid (each needs `"fluid"` in the list).
pub const FLUID_FORCES: [&str; 4] = ["drag", "buoyancy", "pressure_gradient", "added_mass"];

/// Names that are known but not offered, with the reason.
const NOT_OFFERED: &[(&str, &str)] = &[(
    "lift",
    "lift is not implemented (MODEL.md §3 makes it optional; the paper has none)",
)];

fn allowed_list() -> String {
    EFFECTS
        .iter()
        .map(|(n, _)| format!("\"{n}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Apply the scene's `effects` list to its tables. `Err((key, message))` for an unknown,
/// repeated or contradictory name.
pub fn apply(scene: &mut Scene) -> Result<(), (String, String)> {
    let Some(list) = scene.effects.clone() else {
        return Ok(());
    };
    for (k, name) in list.iter().enumerate() {
        let key = format!("effects[{k}]");
        if let Some((_, why)) = NOT_OFFERED.iter().find(|(n, _)| n == name) {
            return Err((
                key,
                format!("\"{name}\": {why}; allowed: {}", allowed_list()),
            ));
        }
        if !EFFECTS.iter().any(|(n, _)| n == name) {
            return Err((
                key,
                format!("unknown effect \"{name}\"; allowed: {}", allowed_list()),
            ));
        }
        if list[..k].contains(name) {
            return Err((key, format!("\"{name}\" is listed twice")));
        }
    }
    let on = |n: &str| list.iter().any(|x| x == n);
    if !on("hertz") {
        return Err((
            "effects".into(),
            "\"hertz\" must be listed: the normal contact spring cannot be off".into(),
        ));
    }
    let c = &mut scene.contact;
    c.damping = match (on("damping"), c.damping) {
        (false, _) => DampingModel::None,
        (true, DampingModel::None) => DampingModel::default(),
        (true, d) => d,
    };
    c.tangential = match (on("tangential"), c.tangential) {
        (false, _) => TangentialModel::None,
        (true, TangentialModel::None) => TangentialModel::default(),
        (true, t) => t,
    };
    c.twisting = match (on("twisting"), c.twisting) {
        (false, _) => TwistingModel::None,
        (true, TwistingModel::None) => TwistingModel::default(),
        (true, t) => t,
    };
    c.rolling = match (on("rolling"), c.rolling) {
        (false, _) => RollingModel::None,
        (true, RollingModel::None) => RollingModel::Epsd,
        (true, r) => r,
    };
    if !on("fluid") {
        if let Some(f) = FLUID_FORCES.iter().find(|f| on(f)) {
            return Err((
                "effects".into(),
                format!("\"{f}\" needs \"fluid\" in the list (a dry scene has no fluid forces)"),
            ));
        }
        scene.coupling = None;
        scene.fluid = None;
        return Ok(());
    }
    let Some(coupling) = scene.coupling.as_mut() else {
        return Err((
            "effects".into(),
            "\"fluid\" needs the [coupling] and [fluid] tables (see docs/scene.md)".into(),
        ));
    };
    coupling.drag = match (on("drag"), coupling.drag) {
        (false, _) => None,
        (true, None) => Some(crate::drag::DragLaw::StandardErgun),
        (true, d) => d,
    };
    coupling.buoyancy = on("buoyancy");
    coupling.pressure_gradient = on("pressure_gradient");
    coupling.added_mass = match (on("added_mass"), coupling.added_mass) {
        (false, _) => 0.0,
        (true, cm) if cm > 0.0 => cm,
        (true, _) => 0.5,
    };
    Ok(())
}

/// The effects that are on in a scene (after [`apply`]), in the order of [`EFFECTS`].
pub fn resolved(scene: &Scene) -> Vec<&'static str> {
    let c = &scene.contact;
    let coupling = scene.coupling.as_ref();
    let on = [
        true,
        c.damping != DampingModel::None,
        c.tangential != TangentialModel::None,
        c.twisting != TwistingModel::None,
        c.rolling != RollingModel::None,
        coupling.is_some(),
        coupling.is_some_and(|k| k.drag.is_some()),
        coupling.is_some_and(|k| k.buoyancy),
        coupling.is_some_and(|k| k.pressure_gradient),
        coupling.is_some_and(|k| k.added_mass > 0.0),
    ];
    EFFECTS
        .iter()
        .zip(on)
        .filter_map(|((n, _), on)| on.then_some(*n))
        .collect()
}

#[cfg(test)]
mod tests {
    use crate::scene::LoadedScene;

    const WET: &str = r#"
effects = EFFECTS
[run]
duration = 0.1
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.1]
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
restitution = 0.9
[[particles]]
material = "glass"
diameter = 0.003
release = { kind = "list", positions = [[0.05, 0.05, 0.05]] }
[coupling]
substeps = 10
[fluid]
cells = [5, 5, 5]
size = [0.1, 0.1, 0.1]
viscosity = 1e-6
"#;

    fn load(effects: &str) -> Result<LoadedScene, String> {
        LoadedScene::from_str(&WET.replace("EFFECTS", effects), "wet.toml")
            .map_err(|e| e.to_string())
    }

    #[test]
    fn an_unknown_effect_is_refused_with_the_allowed_list() {
        let e = load(r#"["hertz", "magnetism"]"#).unwrap_err();
        assert!(e.contains("wet.toml:2"), "{e}");
        assert!(e.contains("effects[1]"), "{e}");
        assert!(e.contains("unknown effect \"magnetism\""), "{e}");
        for (name, _) in super::EFFECTS {
            assert!(
                e.contains(&format!("\"{name}\"")),
                "{name} missing from: {e}"
            );
        }
        let lift = load(r#"["hertz", "lift"]"#).unwrap_err();
        assert!(lift.contains("lift is not implemented"), "{lift}");
        let twice = load(r#"["hertz", "drag", "fluid", "drag"]"#).unwrap_err();
        assert!(twice.contains("listed twice"), "{twice}");
        let no_hertz = load(r#"["fluid"]"#).unwrap_err();
        assert!(no_hertz.contains("cannot be off"), "{no_hertz}");
    }

    #[test]
    fn only_the_named_effects_are_on() {
        let s = load(r#"["hertz", "fluid", "drag"]"#).expect("loads");
        assert_eq!(super::resolved(&s.scene), ["hertz", "fluid", "drag"]);
        let c = s.scene.coupling.as_ref().expect("coupled");
        assert!(!c.buoyancy && !c.pressure_gradient && c.added_mass == 0.0);
        // Without "fluid" the scene is dry: no coupling, no fluid table, no fluid node.
        let dry = load(r#"["hertz", "damping", "tangential"]"#).expect("loads");
        assert!(dry.scene.coupling.is_none() && dry.scene.fluid.is_none());
        assert_eq!(
            super::resolved(&dry.scene),
            ["hertz", "damping", "tangential"]
        );
        let refused = load(r#"["hertz", "buoyancy"]"#).unwrap_err();
        assert!(refused.contains("needs \"fluid\""), "{refused}");
        // A named slot that its table leaves off gets its default model.
        let rolling = load(r#"["hertz", "rolling"]"#).expect("loads");
        assert_eq!(
            rolling.scene.contact.rolling,
            crate::contact::RollingModel::Epsd
        );
    }

    #[test]
    fn without_a_list_the_tables_decide() {
        let text = WET.replace("effects = EFFECTS\n", "");
        let s = LoadedScene::from_str(&text, "wet.toml").expect("loads");
        assert_eq!(
            super::resolved(&s.scene),
            [
                "hertz",
                "damping",
                "tangential",
                "twisting",
                "fluid",
                "drag",
                "buoyancy",
                "pressure_gradient",
                "added_mass"
            ]
        );
    }
}
