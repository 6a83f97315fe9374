//! The `poured` container fill (issue 13, item 3). A real container is filled by pouring:
//! the beads settle into a random packing near 0.6 (glass beads: 0.58–0.64 between random
//! loose and random close packing; Scott & Kilgour 1969), and the paper's V₀ is that bulk
//! volume. Random sequential addition jams near 0.38 and cannot get there. Here the beads of
//! a loose column (`release::Packing::Poured`) fall into the closed container under the
//! scene's gravity, with the scene's materials and contact models and no fluid, until they
//! are at rest; the fill is then struck off at the bulk-volume line (every bead whose
//! centre lies above it is removed, as a straight edge does) and the container opens at
//! t = 0. The packing reached is `Σ V_kept / V₀`.
use crate::particles::{NewParticle, Particles};
use crate::walls::Face;
use crate::world::{DemWorld, WorldConfig};
use crate::Vec3;

/// The container of a poured set: plan `lo..hi` (x, y), floor `lo.z`, fill line `hi.z`.
#[derive(Debug, Clone, Copy)]
pub struct Container {
    /// Lower corner of the container (m).
    pub lo: Vec3,
    /// Upper corner of the container (m).
    pub hi: Vec3,
}

/// What a pour gave.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Poured {
    /// Settled centre positions (m).
    pub x: Vec<Vec3>,
    /// Their radii (m).
    pub radius: Vec<f64>,
    /// Solid volume kept over the bulk volume.
    pub packing: f64,
    /// Beads poured and beads struck off.
    pub poured: usize,
    /// Beads removed above the fill line.
    pub struck_off: usize,
    /// Simulated pour time (s) and the largest bead speed at its end (m/s).
    pub time: f64,
    /// Largest bead speed when the settling stopped (m/s).
    pub final_speed: f64,
}

/// Speed under which every bead counts as at rest (m/s).
pub const AT_REST: f64 = 5e-3;

/// Everything a pour depends on: the beads at `x` (radii `radius`, material `material` of
/// `density`), the `container` (walls of `wall_material`), and the `template` that gives
/// materials, contact models, gravity, step and skin.
#[derive(Debug, Clone, Copy)]
pub struct PourInputs<'a> {
    /// Materials, contact models, gravity, step and skin.
    pub template: &'a WorldConfig,
    /// The container the beads are poured into.
    pub container: Container,
    /// Material of the container's walls.
    pub wall_material: u16,
    /// Material of the beads.
    pub material: u16,
    /// Density of the beads (kg/m³).
    pub density: f64,
    /// Start positions of the beads (m).
    pub x: &'a [Vec3],
    /// Their radii (m).
    pub radius: &'a [f64],
}

/// Pour the beads of `input` into its container; the pour's own box is the container,
/// walled on all sides, up to the column top.
pub fn settle(input: &PourInputs) -> Result<Poured, String> {
    let PourInputs {
        template,
        container,
        wall_material,
        material,
        density,
        x,
        radius,
    } = *input;
    let g = template.gravity.norm();
    if g <= 0.0 {
        return Err("a poured fill needs gravity (`domain.gravity`)".into());
    }
    let top = x
        .iter()
        .zip(radius)
        .map(|(p, r)| p.z + r)
        .fold(container.hi.z, f64::max);
    let mut particles = Particles::default();
    for (p, r) in x.iter().zip(radius) {
        particles.push(NewParticle {
            x: *p,
            v: Vec3::zeros(),
            omega: Vec3::zeros(),
            radius: *r,
            density,
            material,
            set: 0,
        });
    }
    let config = WorldConfig {
        domain_lo: container.lo,
        domain_hi: Vec3::new(container.hi.x, container.hi.y, top + 1e-9),
        walls: Face::ALL.iter().map(|f| (*f, wall_material)).collect(),
        plates: Vec::new(),
        ..template.clone()
    };
    let mut world = DemWorld::new(config, particles).map_err(|e| format!("the pour: {e}"))?;
    // The last bead falls the column in √(2H/g); then wait for rest, at most one second more.
    let fall = (2.0 * (top - container.lo.z) / g).sqrt();
    let limit = fall + 1.0;
    let chunk = ((0.01 / world.dt).round() as u64).max(1);
    let max_speed = |w: &DemWorld| w.particles.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    // A small pour on one thread, as a small run (`run::SMALL_SCENE`): on rayon's global
    // pool the workers of 734 beads spent most of the pour yielding to each other between
    // steps (box30_v16.2: 3.8 s wall of which 2.9 s system time; issue 17). The same bits
    // on any thread count (fixed chunks).
    let threads = if world.particles.len() < crate::run::SMALL_SCENE {
        1
    } else {
        0
    };
    crate::parallel::with_threads(threads, || loop {
        world
            .run_steps(chunk)
            .map_err(|e| format!("the pour: {e}"))?;
        if (world.time > fall && max_speed(&world) < AT_REST) || world.time > limit {
            return Ok::<(), String>(());
        }
    })?;
    let p = &world.particles;
    let line = container.hi.z;
    let mut kept_x = Vec::new();
    let mut kept_r = Vec::new();
    let mut solid = 0.0;
    for i in 0..p.len() {
        if p.x[i].z <= line {
            kept_x.push(p.x[i]);
            kept_r.push(p.radius[i]);
            solid += p.volume(i);
        }
    }
    let bulk = (container.hi - container.lo).product();
    Ok(Poured {
        poured: p.len(),
        struck_off: p.len() - kept_x.len(),
        x: kept_x,
        radius: kept_r,
        packing: solid / bulk,
        time: world.time,
        final_speed: max_speed(&world),
    })
}

/// [`settle`] through the fill cache in `cache` (`fill_cache`; `None`: no cache): a fill
/// cached for the same inputs under the same code is returned as it is (the bits the pour
/// gives), else the beads are poured and the result kept. The flag says it came from the
/// cache. A cache that cannot be written costs only the next run's pour.
pub fn settle_cached(
    cache: Option<&std::path::Path>,
    input: &PourInputs,
) -> Result<(Poured, bool), String> {
    let Some(dir) = cache else {
        return settle(input).map(|p| (p, false));
    };
    let key = crate::fill_cache::FillKey::of(input);
    if let Some(p) = crate::fill_cache::load(dir, &key) {
        return Ok((p, true));
    }
    let p = settle(input)?;
    let _ = crate::fill_cache::store(dir, &key, &p);
    Ok((p, false))
}

/// Poured fills as a file (`dem-node couple --fill FILE`): the launcher pours when it
/// checks the scene and hands the result to the DEM node, which then does not pour again
/// (the same deterministic pour: the same bits). Tied to the scene's text by its hash.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SavedFills {
    /// `plunge_proto::checkpoint::scene_hash` of the scene text it was poured for, in hex
    /// (TOML's integers are signed 64-bit).
    pub scene_hash: String,
    /// One per poured set.
    pub sets: Vec<SavedFill>,
}

/// One set's poured fill.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SavedFill {
    /// Index of the particle set.
    pub set: usize,
    /// The pour's result.
    #[serde(flatten)]
    pub fill: Poured,
}

impl SavedFills {
    /// Write as TOML (floats in their shortest exact form).
    pub fn save(&self, path: &std::path::Path) -> Result<(), String> {
        let text = toml::to_string(self).map_err(|e| format!("{}: {e}", path.display()))?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Read one written by [`SavedFills::save`], refused unless poured for the scene text
    /// whose hash is `scene_hash`.
    pub fn load(path: &std::path::Path, scene_hash: u64) -> Result<SavedFills, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("--fill {}: cannot read: {e}", path.display()))?;
        let f: SavedFills =
            toml::from_str(&text).map_err(|e| format!("--fill {}: {e}", path.display()))?;
        if f.scene_hash != format!("{scene_hash:016x}") {
            return Err(format!(
                "--fill {}: poured for another scene (scene hash {}, this scene's {scene_hash:016x})",
                path.display(),
                f.scene_hash,
            ));
        }
        for s in &f.sets {
            let p = &s.fill;
            if p.x.len() != p.radius.len() || p.x.iter().flatten().any(|c| !c.is_finite()) {
                return Err(format!(
                    "--fill {}: set {}: {} centres, {} radii, all finite needed",
                    path.display(),
                    s.set,
                    p.x.len(),
                    p.radius.len()
                ));
            }
        }
        Ok(f)
    }
}
