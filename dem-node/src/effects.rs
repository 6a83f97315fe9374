//! `effects = [...]`: the scene's list of the effects in the loop. When a scene gives the
//! list, it is authoritative: a slot or force that is not named is switched off (its table
//! may stay in the file), a named one whose table leaves it off gets its default model, and
//! without `"fluid"` the scene is dry (no fluid node is started). Unknown names are refused
//! with the allowed list. Without the list, the tables alone say what runs.
//!
//! One table, [`EFFECTS`], has a row per effect (with what it switches on as a comment): its
//! name, whether it acts through the fluid, how to read it from the tables and how to set it. [`apply`],
//! [`resolved`], `plunge check` and `plunge bench effects` all read that table.
use crate::contact::{DampingModel, RollingModel, TangentialModel, TwistingModel};
use crate::coupling::spec::CouplingSpec;
use crate::scene::Scene;

/// One effect a scene may list.
pub struct Effect {
    /// The name in `effects = [...]`.
    pub name: &'static str,
    /// Whether it acts through the fluid (and so needs `"fluid"` in the list).
    pub through_fluid: bool,
    /// Whether the scene's tables have it on.
    pub is_on: fn(&Scene) -> bool,
    /// Switch it on (keeping the table's model, else the default one) or off.
    set: fn(&mut Scene, bool),
    /// The setting behind "on", for `plunge check` (the model or coefficient), if any.
    detail: Option<fn(&Scene) -> String>,
}

impl Effect {
    /// `"off"`, `"on"`, or the setting that is on (e.g. the drag law), for reports.
    pub fn state(&self, scene: &Scene) -> String {
        match ((self.is_on)(scene), self.detail) {
            (false, _) => "off".into(),
            (true, Some(detail)) => detail(scene),
            (true, None) => "on".into(),
        }
    }
}

/// Set a contact slot from the list: off → `none`, on with the table off → `default`.
fn slot<T: PartialEq + Copy>(current: T, none: T, default: T, on: bool) -> T {
    match (on, current == none) {
        (false, _) => none,
        (true, true) => default,
        (true, false) => current,
    }
}

fn coupling(s: &Scene) -> Option<&CouplingSpec> {
    s.coupling.as_ref()
}

/// Apply `f` to the coupling table (present whenever a fluid force is set: `apply` checks).
fn with_coupling(s: &mut Scene, f: impl FnOnce(&mut CouplingSpec)) {
    if let Some(c) = s.coupling.as_mut() {
        f(c);
    }
}

/// Every effect a scene may list, in report order.
pub const EFFECTS: &[Effect] = &[
    Effect {
        name: "hertz",
        // Hertz normal spring (eqs. 6-7, 11); cannot be off
        through_fluid: false,
        is_on: |_| true,
        set: |_, _| {},
        detail: None,
    },
    Effect {
        name: "damping",
        // Tsuji delta^1/4 normal dashpot (eqs. 12, 25)
        through_fluid: false,
        is_on: |s| s.contact.damping != DampingModel::None,
        set: |s, on| {
            let c = &mut s.contact;
            c.damping = slot(c.damping, DampingModel::None, DampingModel::default(), on);
        },
        detail: None,
    },
    Effect {
        name: "tangential",
        // Mindlin tangential spring, dashpot and Coulomb slider (eqs. 14-19, 26)
        through_fluid: false,
        is_on: |s| s.contact.tangential != TangentialModel::None,
        set: |s, on| {
            let c = &mut s.contact;
            c.tangential = slot(
                c.tangential,
                TangentialModel::None,
                TangentialModel::default(),
                on,
            );
        },
        detail: None,
    },
    Effect {
        name: "twisting",
        // twisting spring and dashpot (eqs. 20-24)
        through_fluid: false,
        is_on: |s| s.contact.twisting != TwistingModel::None,
        set: |s, on| {
            let c = &mut s.contact;
            c.twisting = slot(
                c.twisting,
                TwistingModel::None,
                TwistingModel::default(),
                on,
            );
        },
        detail: None,
    },
    Effect {
        name: "rolling",
        // EPSD rolling resistance (Ai et al. 2011)
        through_fluid: false,
        is_on: |s| s.contact.rolling != RollingModel::None,
        set: |s, on| {
            let c = &mut s.contact;
            c.rolling = slot(c.rolling, RollingModel::None, RollingModel::Epsd, on);
        },
        detail: None,
    },
    Effect {
        name: "fluid",
        // the fluid node: volume-averaged flow with void fraction
        through_fluid: false,
        is_on: |s| s.coupling.is_some(),
        set: |s, on| {
            if !on {
                s.coupling = None;
                s.fluid = None;
            }
        },
        detail: None,
    },
    Effect {
        name: "drag",
        // drag law of [coupling].drag (default standard_ergun)
        through_fluid: true,
        is_on: |s| coupling(s).is_some_and(|k| k.drag.is_some()),
        set: |s, on| {
            with_coupling(s, |c| {
                c.drag = match (on, c.drag) {
                    (false, _) => None,
                    (true, None) => Some(crate::drag::DragLaw::StandardErgun),
                    (true, d) => d,
                }
            })
        },
        detail: Some(|s| {
            coupling(s)
                .and_then(|k| k.drag)
                .map_or("off".into(), |d| format!("{d:?}"))
        }),
    },
    Effect {
        name: "buoyancy",
        // hydrostatic buoyancy -rho_f V g
        through_fluid: true,
        is_on: |s| coupling(s).is_some_and(|k| k.buoyancy),
        set: |s, on| with_coupling(s, |c| c.buoyancy = on),
        detail: None,
    },
    Effect {
        name: "pressure_gradient",
        // dynamic pressure-gradient force -V grad p'
        through_fluid: true,
        is_on: |s| coupling(s).is_some_and(|k| k.pressure_gradient),
        set: |s, on| with_coupling(s, |c| c.pressure_gradient = on),
        detail: None,
    },
    Effect {
        name: "added_mass",
        // added mass C_m rho_f V (the paper's M term)
        through_fluid: true,
        is_on: |s| coupling(s).is_some_and(|k| k.added_mass > 0.0),
        set: |s, on| {
            with_coupling(s, |c| {
                c.added_mass = match (on, c.added_mass) {
                    (false, _) => 0.0,
                    (true, cm) if cm > 0.0 => cm,
                    (true, _) => 0.5,
                }
            })
        },
        detail: Some(|s| coupling(s).map_or("off".into(), |k| format!("C_m = {}", k.added_mass))),
    },
];

/// The names of the effects that act through the fluid (each needs `"fluid"` in the list).
pub fn fluid_forces() -> impl Iterator<Item = &'static str> {
    EFFECTS.iter().filter(|e| e.through_fluid).map(|e| e.name)
}

/// Names that are known but not offered, with the reason.
const NOT_OFFERED: &[(&str, &str)] = &[(
    "lift",
    "lift is not implemented (MODEL.md §3 makes it optional; the paper has none)",
)];

fn allowed_list() -> String {
    EFFECTS
        .iter()
        .map(|e| format!("\"{}\"", e.name))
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
        if !EFFECTS.iter().any(|e| e.name == name) {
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
    if on("fluid") {
        if scene.coupling.is_none() {
            return Err((
                "effects".into(),
                "\"fluid\" needs the [coupling] and [fluid] tables (see docs/scene.md)".into(),
            ));
        }
    } else if let Some(f) = fluid_forces().find(|f| on(f)) {
        return Err((
            "effects".into(),
            format!("\"{f}\" needs \"fluid\" in the list (a dry scene has no fluid forces)"),
        ));
    }
    for effect in EFFECTS {
        (effect.set)(scene, on(effect.name));
    }
    Ok(())
}

/// The effects that are on in a scene (after [`apply`]), in the order of [`EFFECTS`].
pub fn resolved(scene: &Scene) -> Vec<&'static str> {
    EFFECTS
        .iter()
        .filter(|e| (e.is_on)(scene))
        .map(|e| e.name)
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
        for name in super::EFFECTS.iter().map(|e| e.name) {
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
