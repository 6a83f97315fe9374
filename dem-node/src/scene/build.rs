//! Building a [`DemWorld`] from a validated scene: particles placed (poured fills
//! settled first), walls set, step chosen.

use super::{Fill, LoadedScene, SceneError, SceneInfo};
use crate::particles::{NewParticle, Particles};
use crate::pour;
use crate::release;
use crate::timestep::StepChoice;
use crate::walls::Face;
use crate::world::{DemWorld, WorldConfig};
use crate::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

impl LoadedScene {
    /// The world's configuration from the scene, with these walls, step and skin (the
    /// main world, and the poured fill's, which replaces domain and walls).
    fn world_config(
        &self,
        walls: Vec<(Face, u16)>,
        plates: Vec<crate::walls::Wall>,
        dt: f64,
        skin: f64,
    ) -> WorldConfig {
        let s = &self.scene;
        WorldConfig {
            materials: s.materials.clone(),
            models: s.contact,
            domain_lo: Vec3::from(s.domain.lo),
            domain_hi: Vec3::from(s.domain.hi),
            walls,
            gravity: Vec3::from(s.domain.gravity),
            dt,
            skin,
            max_initial_overlap: s.run.max_initial_overlap,
            plates,
        }
    }

    /// Neighbour skin: `neighbor.skin`, else two thirds of the largest radius of `p`.
    fn skin(&self, p: &Particles) -> f64 {
        self.scene
            .neighbor
            .skin
            .unwrap_or(2.0 * p.max_radius() / 3.0)
    }

    /// Build the world (particles placed, step chosen, walls set). Poured fills come from
    /// the fill cache the environment names when it holds them (`fill_cache`).
    pub fn build(&self) -> Result<(DemWorld, SceneInfo), SceneError> {
        self.build_with_fills(None)
    }

    /// [`LoadedScene::build`] that pours every poured fill, whatever the cache holds.
    pub fn build_uncached(&self) -> Result<(DemWorld, SceneInfo), SceneError> {
        self.build_from(None, None)
    }

    /// [`LoadedScene::build`] with the fill cache in `dir` instead of the environment's.
    pub fn build_with_cache(&self, dir: &Path) -> Result<(DemWorld, SceneInfo), SceneError> {
        self.build_from(None, Some(dir))
    }

    /// [`LoadedScene::build`], taking the poured fills from `saved` (already checked
    /// against this scene's hash) instead of pouring them again.
    pub fn build_with_fills(
        &self,
        saved: Option<&pour::SavedFills>,
    ) -> Result<(DemWorld, SceneInfo), SceneError> {
        let cache = crate::fill_cache::default_dir();
        self.build_from(saved, cache.as_deref())
    }

    /// The build itself: fills from `saved`, else from the cache in `cache`, else poured.
    fn build_from(
        &self,
        saved: Option<&pour::SavedFills>,
        cache: Option<&Path>,
    ) -> Result<(DemWorld, SceneInfo), SceneError> {
        let s = &self.scene;
        let mut sets: Vec<Vec<NewParticle>> = Vec::new();
        let mut set_names = Vec::new();
        let mut poured_sets = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(s.run.seed);
        for (k, set) in s.particles.iter().enumerate() {
            let mat = self.material_index(&format!("particles[{k}].material"), &set.material)?;
            let density = s.scene_material(mat).density;
            let r0 = set.simulated_diameter() / 2.0;
            let spread = set.diameter_spread;
            let r_max = r0 * (1.0 + spread);
            let draw = |rng: &mut ChaCha8Rng| {
                if spread > 0.0 {
                    r0 * (1.0 + rng.gen_range(-spread..spread))
                } else {
                    r0
                }
            };
            let placed = release::place(&set.release, r_max, draw, &mut rng)
                .map_err(|m| self.err(&format!("particles[{k}].release"), m))?;
            let v0 = Vec3::from(set.velocity);
            let w0 = Vec3::from(set.angular_velocity);
            let mut members = Vec::with_capacity(placed.x.len());
            for (n, x) in placed.x.iter().enumerate() {
                members.push(NewParticle {
                    x: *x,
                    v: placed.v.get(n).copied().unwrap_or(v0),
                    omega: placed.omega.get(n).copied().unwrap_or(w0),
                    radius: placed.radius[n],
                    density,
                    material: mat,
                    set: k as u16,
                });
            }
            if let Some(c) = set.release.poured_container() {
                poured_sets.push((k, c));
            }
            sets.push(members);
            set_names.push(set.name.clone().unwrap_or_else(|| format!("set{k}")));
        }
        let wall_mat = match &s.domain.wall_material {
            Some(name) => self.material_index("domain.wall_material", name)?,
            None => 0,
        };
        let mut fills = Vec::new();
        if !poured_sets.is_empty() {
            // The pour runs with the step of the column (a higher fall than after it).
            let column = Particles::from_new(sets.iter().flatten().copied());
            let step = self.choose_step(&column)?;
            let template = self.world_config(Vec::new(), Vec::new(), step.dt, self.skin(&column));
            for (k, container) in poured_sets {
                let set = &mut sets[k];
                let Some(first) = set.first().copied() else {
                    continue;
                };
                let x: Vec<Vec3> = set.iter().map(|p| p.x).collect();
                let r: Vec<f64> = set.iter().map(|p| p.radius).collect();
                let given = saved.and_then(|f| f.sets.iter().find(|s| s.set == k));
                let (poured, cached) = match given {
                    Some(s) => (s.fill.clone(), false),
                    None => pour::settle_cached(
                        cache,
                        &pour::PourInputs {
                            template: &template,
                            container,
                            wall_material: wall_mat,
                            material: first.material,
                            density: first.density,
                            x: &x,
                            radius: &r,
                        },
                    )
                    .map_err(|m| self.err(&format!("particles[{k}].release"), m))?,
                };
                *set = poured
                    .x
                    .iter()
                    .zip(&poured.radius)
                    .map(|(x, r)| NewParticle {
                        x: *x,
                        radius: *r,
                        ..first
                    })
                    .collect();
                fills.push((k, poured, cached));
            }
        }
        let set_counts: Vec<usize> = sets.iter().map(Vec::len).collect();
        let particles = Particles::from_new(sets.into_iter().flatten());
        if s.output.trajectory && particles.len() > 100 {
            return Err(self.err(
                "output.trajectory",
                format!(
                    "is only for scenes of ≤ 100 particles (this one has {})",
                    particles.len()
                ),
            ));
        }

        let step = self.choose_step(&particles)?;
        let mut walls: Vec<(Face, u16)> = Vec::new();
        for f in &s.domain.walls {
            if walls.iter().any(|(g, _)| g == f) {
                return Err(self.err(
                    "domain.walls",
                    format!("face \"{}\" is listed twice", f.name()),
                ));
            }
            walls.push((*f, wall_mat));
        }
        let skin = self.skin(&particles);
        let top = particles
            .x
            .iter()
            .map(|x| x.z)
            .fold(f64::NEG_INFINITY, f64::max);
        // A box that opens as a gate stays in the run (`container.rs`): its sides reach a
        // diameter above the fill line.
        let mut plates = Vec::new();
        let mut gates = Vec::new();
        for (k, set) in s.particles.iter().enumerate() {
            if let Some((container, gate)) = set.release.gate() {
                gates.push((
                    k,
                    format!(
                        "opens as a slide gate: its floor slides out through {} at {} m/s, \
                         the box is open after {:.3} s",
                        gate.direction.name(),
                        gate.speed,
                        gate.opening_time(&container)
                    ),
                ));
                let top = container.hi.z + set.simulated_diameter() * (1.0 + set.diameter_spread);
                plates.extend(
                    crate::container::plates(&container, top, &gate, wall_mat)
                        .map_err(|m| self.err(&format!("particles[{k}].release.gate"), m))?,
                );
            }
        }
        let config = self.world_config(walls, plates, step.dt, skin);
        let world =
            DemWorld::new(config, particles).map_err(|e| self.err("particles", e.to_string()))?;
        let output_interval = s.output.interval.unwrap_or(s.run.duration / 100.0);
        // Frames fall on whole steps; when the duration is a whole number of intervals the
        // run ends on a frame (the simulated time may differ from `duration` by < 1 step
        // per frame).
        let every = ((output_interval / step.dt).round() as u64).max(1);
        let frames = s.run.duration / output_interval;
        let steps = if (frames - frames.round()).abs() < 1e-9 {
            (frames.round() as u64).max(1) * every
        } else {
            (s.run.duration / step.dt).ceil() as u64
        };
        Ok((
            world,
            SceneInfo {
                step,
                set_counts,
                set_names,
                parcels: self
                    .scene
                    .particles
                    .iter()
                    .map(|s| (s.coarse_grain != 1.0).then_some((s.coarse_grain, s.diameter)))
                    .collect(),
                skin,
                reference_z: s.output.reference_z.unwrap_or(top),
                output_interval,
                steps,
                scales: self.cloud_scales(),
                poured: fills
                    .iter()
                    .map(|(k, p, _)| pour::SavedFill {
                        set: *k,
                        fill: p.clone(),
                    })
                    .collect(),
                fills: fills
                    .into_iter()
                    .map(|(k, p, cached)| Fill {
                        set: k,
                        packing: p.packing,
                        poured: p.poured,
                        struck_off: p.struck_off,
                        time: p.time,
                        final_speed: p.final_speed,
                        cached,
                    })
                    .collect(),
                gates,
            },
        ))
    }

    /// The DEM step: `fraction × t_c` (eq. 27) for the smallest radius of each set, at the
    /// scene's impact speed, or the fixed `dt`.
    fn choose_step(&self, p: &Particles) -> Result<StepChoice, SceneError> {
        let s = &self.scene;
        let g = Vec3::from(s.domain.gravity);
        let speed = match s.timestep.impact_speed {
            Some(v) => v,
            None => {
                let v0 = p.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
                let gn = g.norm();
                let fall = if gn > 0.0 {
                    let down = g / gn;
                    let lo = Vec3::from(s.domain.lo);
                    let hi = Vec3::from(s.domain.hi);
                    // Lowest point of the box along gravity, highest particle against it.
                    let floor = [lo.x, hi.x]
                        .iter()
                        .flat_map(|&x| [lo.y, hi.y].map(|y| (x, y)))
                        .flat_map(|(x, y)| [lo.z, hi.z].map(|z| Vec3::new(x, y, z)))
                        .map(|c| c.dot(&down))
                        .fold(f64::NEG_INFINITY, f64::max);
                    let h = p.x.iter().map(|x| floor - x.dot(&down)).fold(0.0, f64::max);
                    (2.0 * gn * h).sqrt()
                } else {
                    0.0
                };
                let v = (v0 * v0 + fall * fall).sqrt();
                if v <= 0.0 {
                    return Err(self.err(
                        "timestep.impact_speed",
                        "cannot be derived (no gravity and no initial speed): give it",
                    ));
                }
                v
            }
        };
        let mut tc = f64::INFINITY;
        for (k, set) in s.particles.iter().enumerate() {
            let Some(m) = s.materials.iter().find(|m| m.name == set.material) else {
                return Err(self.err(&format!("particles[{k}].material"), "unknown material"));
            };
            let r = set.simulated_diameter() / 2.0 * (1.0 - set.diameter_spread);
            tc = tc.min(s.contact.normal.contact_time(m, r, speed));
        }
        let (dt, fixed) = match s.timestep.dt {
            Some(dt) => (dt, true),
            None => (s.timestep.fraction * tc, false),
        };
        // Runaway settings (issue 14), refused before the run starts.
        let key = if fixed {
            "timestep.dt"
        } else {
            "timestep.fraction"
        };
        let steps = s.run.duration / dt;
        if steps.is_nan() || steps > super::validate::MAX_STEPS {
            return Err(self.err(
                if fixed { key } else { "run.duration" },
                format!(
                    "{steps:.3e} DEM steps of {dt:.3e} s for {} s, more than {:.0e}: shorten the run or lengthen the step",
                    s.run.duration,
                    super::validate::MAX_STEPS
                ),
            ));
        }
        Ok(StepChoice {
            contact_time: tc,
            impact_speed: speed,
            fraction: s.timestep.fraction,
            dt,
            fixed,
        })
    }
}
