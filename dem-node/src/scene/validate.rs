//! Scene validation: every key checked before anything is allocated, each error naming
//! the file, key and line (`SceneError`).

use super::{LoadedScene, SceneError, BYTES_PER_PARTICLE};

/// Most worker threads a scene may ask for.
pub const MAX_THREADS: usize = 4096;
/// Most output frames a run may write.
pub const MAX_FRAMES: f64 = 1.0e5;
/// Most DEM steps a run may take (10¹¹: days at the bench's 10⁶–10⁷ particle-steps/s
/// for one particle); more is a runaway setting, not a simulation.
pub const MAX_STEPS: f64 = 1.0e11;
use crate::release::{Packing, Release};

impl LoadedScene {
    /// Validate the `[coupling].kernel` table: exactly one width, positive, and wide enough
    /// for the largest particle (`kernel::MIN_SIGMA_DIAMETERS`).
    fn validate_kernel(&self, k: &crate::coupling::kernel::KernelSpec) -> Result<(), SceneError> {
        use crate::coupling::kernel::MIN_SIGMA_DIAMETERS;
        let key = match (k.sigma, k.sigma_diameters) {
            (Some(_), None) => "coupling.kernel.sigma",
            (None, Some(_)) => "coupling.kernel.sigma_diameters",
            _ => {
                return Err(self.err(
                    "coupling.kernel",
                    "give exactly one of `sigma` (m) or `sigma_diameters` (diameters of the largest particle set)",
                ))
            }
        };
        let d = self.largest_diameter();
        let sigma = k
            .sigma_for(self.largest_nominal_diameter())
            .unwrap_or(f64::NAN);
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(self.err(
                key,
                format!("gives σ = {sigma} m; must be a finite number > 0"),
            ));
        }
        if sigma < MIN_SIGMA_DIAMETERS * d {
            return Err(self.err(
                key,
                format!(
                    "gives σ = {sigma:.4e} m, under {MIN_SIGMA_DIAMETERS} × the largest particle diameter ({d:.4e} m): a lone particle would fill more than half the kernel's core; use σ ≥ {:.4e} m",
                    MIN_SIGMA_DIAMETERS * d
                ),
            ));
        }
        Ok(())
    }

    /// Check every key; the first error names the file, key, line and allowed values.
    pub fn validate(&self) -> Result<(), SceneError> {
        let s = &self.scene;
        let positive = |key: &str, v: f64| -> Result<(), SceneError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(self.err(key, format!("is {v}; must be a finite number > 0")))
            }
        };
        positive("run.duration", s.run.duration)?;
        let finite = |key: &str, v: &[f64]| -> Result<(), SceneError> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(self.err(
                    key,
                    format!("is {v:?}; every component must be a finite number"),
                ))
            }
        };
        finite("domain.lo", &s.domain.lo)?;
        finite("domain.hi", &s.domain.hi)?;
        finite("domain.gravity", &s.domain.gravity)?;
        if s.run.threads > MAX_THREADS {
            return Err(self.err(
                "run.threads",
                format!(
                    "is {}; must be at most {MAX_THREADS} (0 = all cores; more than the machine's cores are clipped to them)",
                    s.run.threads
                ),
            ));
        }
        match (&s.coupling, &s.fluid) {
            (Some(_), None) => {
                return Err(self.err(
                    "coupling",
                    "a scene with [coupling] needs a [fluid] table for the fluid node",
                ))
            }
            (None, Some(_)) => {
                return Err(self.err(
                    "fluid",
                    "a scene with [fluid] needs [coupling] (substeps, drag, …) for the particles",
                ))
            }
            _ => {}
        }
        if let Some(c) = &s.coupling {
            if c.substeps == 0 {
                return Err(self.err(
                    "coupling.substeps",
                    "must be ≥ 1 (DEM steps per fluid step)",
                ));
            }
            if !(c.added_mass >= 0.0 && c.added_mass.is_finite()) {
                return Err(self.err(
                    "coupling.added_mass",
                    format!("is {}; must be ≥ 0 (0 turns the effect off)", c.added_mass),
                ));
            }
            if !(c.min_void_fraction > 0.0 && c.min_void_fraction < 1.0) {
                return Err(self.err("coupling.min_void_fraction", "must be in (0, 1)"));
            }
            if let Some(k) = &c.kernel {
                self.validate_kernel(k)?;
            }
            if let crate::coupling::void_fraction::VoidFractionMethod::Divided { divisions } =
                c.void_fraction
            {
                if !(2..=20).contains(&divisions) {
                    return Err(self.err(
                        "coupling.void_fraction.divisions",
                        format!("is {divisions}; must be in 2..=20"),
                    ));
                }
            }
        }
        // Before anything is placed: the particles' memory by estimate.
        if !(s.run.max_memory_gib.is_finite() && s.run.max_memory_gib > 0.0) {
            return Err(self.err(
                "run.max_memory_gib",
                format!("is {}; must be a number > 0 (GiB)", s.run.max_memory_gib),
            ));
        }
        let n = self.particle_estimate_f64();
        let gib = n * BYTES_PER_PARTICLE / 2f64.powi(30);
        if !n.is_finite() || gib > s.run.max_memory_gib {
            return Err(self.err(
                "particles",
                format!(
                    "about {n:.3e} particles, about {gib:.3e} GiB at {BYTES_PER_PARTICLE} bytes each, over `run.max_memory_gib` = {} GiB; release fewer or larger particles, or raise that limit",
                    s.run.max_memory_gib
                ),
            ));
        }
        if !(0.0..1.0).contains(&s.run.max_initial_overlap) {
            return Err(self.err("run.max_initial_overlap", "must be in [0, 1)"));
        }
        for a in 0..3 {
            if s.domain.hi[a].partial_cmp(&s.domain.lo[a]) != Some(std::cmp::Ordering::Greater) {
                return Err(self.err(
                    "domain.hi",
                    format!("must be above `domain.lo` on every axis (axis {a})"),
                ));
            }
        }
        if s.materials.is_empty() {
            return Err(self.err("materials", "at least one [[materials]] entry is needed"));
        }
        for (k, m) in s.materials.iter().enumerate() {
            let key = |f: &str| format!("materials[{k}].{f}");
            if !m.rigid {
                positive(&key("youngs_modulus"), m.youngs_modulus)?;
            }
            positive(&key("density"), m.density)?;
            if !(-1.0 < m.poisson_ratio && m.poisson_ratio < 0.5) {
                return Err(self.err(
                    &key("poisson_ratio"),
                    format!("is {}; must be in (-1, 0.5)", m.poisson_ratio),
                ));
            }
            if !(m.friction >= 0.0 && m.friction.is_finite()) {
                return Err(self.err(&key("friction"), "must be ≥ 0"));
            }
            if !(m.restitution > 0.0 && m.restitution <= 1.0) {
                return Err(self.err(
                    &key("restitution"),
                    format!("is {}; must be in (0, 1]", m.restitution),
                ));
            }
            if let Some(et) = m.tangential_restitution {
                if !(et > 0.0 && et <= 1.0) {
                    return Err(self.err(&key("tangential_restitution"), "must be in (0, 1]"));
                }
            }
            if m.rolling_friction.is_nan() || m.rolling_friction < 0.0 {
                return Err(self.err(&key("rolling_friction"), "must be ≥ 0"));
            }
            if s.materials[..k].iter().any(|o| o.name == m.name) {
                return Err(self.err(
                    &key("name"),
                    format!("material \"{}\" is defined twice", m.name),
                ));
            }
        }
        if let Some(w) = &s.domain.wall_material {
            self.material_index("domain.wall_material", w)?;
        }
        positive("timestep.fraction", s.timestep.fraction)?;
        if let Some(v) = s.timestep.impact_speed {
            positive("timestep.impact_speed", v)?;
        }
        if let Some(dt) = s.timestep.dt {
            positive("timestep.dt", dt)?;
        }
        if let Some(skin) = s.neighbor.skin {
            positive("neighbor.skin", skin)?;
        }
        s.contact
            .validate()
            .map_err(|(key, message)| self.err(key, message))?;
        if s.particles.is_empty() {
            return Err(self.err("particles", "at least one [[particles]] set is needed"));
        }
        for (k, set) in s.particles.iter().enumerate() {
            let key = |f: &str| format!("particles[{k}].{f}");
            self.material_index(&key("material"), &set.material)?;
            positive(&key("diameter"), set.diameter)?;
            if !(set.coarse_grain.is_finite() && (1.0..=100.0).contains(&set.coarse_grain)) {
                return Err(self.err(
                    &key("coarse_grain"),
                    format!(
                        "is {}; must be a number in [1, 100] (beads across one parcel; 1 = no coarse graining)",
                        set.coarse_grain
                    ),
                ));
            }
            finite(&key("velocity"), &set.velocity)?;
            finite(&key("angular_velocity"), &set.angular_velocity)?;
            if !(0.0..1.0).contains(&set.diameter_spread) {
                return Err(self.err(&key("diameter_spread"), "must be in [0, 1)"));
            }
            match &set.release {
                Release::Box {
                    center,
                    size,
                    bottom,
                    bulk_volume,
                    packing,
                    packing_fraction,
                    gap,
                    gate,
                } => {
                    if let Some(g) = gate {
                        g.validate()
                            .map_err(|m| self.err(&key("release.gate"), m))?;
                    }
                    finite(&key("release.center"), center)?;
                    finite(&key("release.bottom"), &[*bottom])?;
                    finite(&key("release.size"), size)?;
                    positive(&key("release.size"), size[0].min(size[1]))?;
                    positive(&key("release.bulk_volume"), *bulk_volume)?;
                    if !(0.0..1.0).contains(gap) {
                        return Err(self.err(&key("release.gap"), "must be in [0, 1)"));
                    }
                    if let Some(phi) = packing_fraction {
                        if *packing != Packing::Random {
                            return Err(self.err(
                                &key("release.packing_fraction"),
                                "applies only to packing = \"random\"",
                            ));
                        }
                        if !(*phi > 0.0 && *phi < 0.45) {
                            return Err(self.err(
                                &key("release.packing_fraction"),
                                format!(
                                    "is {phi}; must be in (0, 0.45) for random sequential addition"
                                ),
                            ));
                        }
                    }
                }
                Release::Lattice {
                    origin,
                    spacing,
                    counts,
                    jitter,
                    ..
                } => {
                    finite(&key("release.origin"), origin)?;
                    positive(&key("release.spacing"), *spacing)?;
                    if counts.contains(&0) {
                        return Err(self.err(&key("release.counts"), "every count must be ≥ 1"));
                    }
                    if jitter.is_nan() || *jitter < 0.0 {
                        return Err(self.err(&key("release.jitter"), "must be ≥ 0"));
                    }
                }
                Release::List {
                    positions,
                    velocities,
                    angular_velocities,
                } => {
                    if positions.is_empty() {
                        return Err(self.err(&key("release.positions"), "is empty"));
                    }
                    for (name, list) in [
                        ("positions", positions),
                        ("velocities", velocities),
                        ("angular_velocities", angular_velocities),
                    ] {
                        for (i, v) in list.iter().enumerate() {
                            finite(&key(&format!("release.{name}[{i}]")), v)?;
                        }
                    }
                }
            }
        }
        if let Some(i) = s.output.interval {
            positive("output.interval", i)?;
            let frames = s.run.duration / i;
            if frames > MAX_FRAMES {
                return Err(self.err(
                    "output.interval",
                    format!(
                        "is {i:e} s: {frames:.3e} frames of {} s, more than {MAX_FRAMES:.0e} (each writes a file per node); raise it",
                        s.run.duration
                    ),
                ));
            }
        }
        Ok(())
    }
}
