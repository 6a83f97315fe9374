//! Shared helpers of the dem-node behaviour tests: small worlds built directly.
#![allow(dead_code)]

use dem_node::contact::{ContactModels, DampingModel, TensionRule};
use dem_node::material::Material;
use dem_node::particles::{NewParticle, Particles};
use dem_node::walls::Face;
use dem_node::world::{DemWorld, WorldConfig};
use dem_node::Vec3;

/// A material with the given constants.
pub fn material(name: &str, e: f64, nu: f64, rho: f64, mu: f64, rest: f64) -> Material {
    Material {
        name: name.into(),
        youngs_modulus: e,
        poisson_ratio: nu,
        density: rho,
        friction: mu,
        restitution: rest,
        tangential_restitution: None,
        rolling_friction: 0.0,
        rigid: false,
    }
}

/// The same material, infinitely stiff (a rigid wall).
pub fn rigid(m: &Material) -> Material {
    Material {
        name: format!("{}-rigid", m.name),
        rigid: true,
        ..m.clone()
    }
}

/// The paper's full model (Hertz, Tsuji clamped, Mindlin, Marshall twisting).
pub fn paper_models() -> ContactModels {
    ContactModels {
        damping: DampingModel::Tsuji {
            tension: TensionRule::Clamp,
            integration: Default::default(),
        },
        ..ContactModels::default()
    }
}

/// One particle of material `mat`.
pub fn particle(x: Vec3, v: Vec3, omega: Vec3, radius: f64, density: f64, mat: u16) -> NewParticle {
    NewParticle {
        x,
        v,
        omega,
        radius,
        density,
        material: mat,
        set: 0,
    }
}

/// A world from parts; panics on an invalid initial state (tests construct valid ones).
#[allow(clippy::too_many_arguments)]
pub fn world(
    materials: Vec<Material>,
    models: ContactModels,
    walls: Vec<(Face, u16)>,
    lo: Vec3,
    hi: Vec3,
    gravity: Vec3,
    dt: f64,
    particles: Vec<NewParticle>,
) -> DemWorld {
    let mut p = Particles::default();
    let rmax = particles.iter().map(|q| q.radius).fold(0.0, f64::max);
    for q in particles {
        p.push(q);
    }
    DemWorld::new(
        WorldConfig {
            materials,
            models,
            domain_lo: lo,
            domain_hi: hi,
            walls,
            gravity,
            dt,
            skin: 0.3 * rmax,
            max_initial_overlap: 0.05,
            plates: Vec::new(),
        },
        p,
    )
    .expect("valid test world")
}

/// Closed-form Hertz impact (VALIDATION.md D1/D2): (δ_max, F_max, t_c) for effective
/// modulus `e_star`, radius `r_star`, mass `m_star` and approach speed `v`.
pub fn hertz_impact(e_star: f64, r_star: f64, m_star: f64, v: f64) -> (f64, f64, f64) {
    let d = (15.0 * m_star * v * v / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    let f = 4.0 / 3.0 * e_star * r_star.sqrt() * d.powf(1.5);
    (d, f, 2.9433 * d / v)
}

/// Record of one contact: times of first and last overlap (interpolated), peak overlap.
#[derive(Debug, Default, Clone, Copy)]
pub struct ImpactRecord {
    pub start: f64,
    pub end: f64,
    pub delta_max: f64,
}

impl ImpactRecord {
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }
}

/// Step `world` until the overlap given by `overlap(world)` has been positive and returned
/// to ≤ 0, recording the contact. Start and end are interpolated linearly between steps and
/// the peak overlap by a parabola through the three samples around the largest one (the
/// peak of the sampled trajectory, not just its largest sample: at t_c/10 the largest
/// sample may sit up to dt/2 from the peak, 1.2 % low in δ).
pub fn run_impact(
    world: &mut DemWorld,
    overlap: impl Fn(&DemWorld) -> f64,
    max_steps: u64,
) -> ImpactRecord {
    let mut rec = ImpactRecord::default();
    let mut prev = (world.time, overlap(world));
    let mut started = prev.1 > 0.0;
    let mut samples: Vec<f64> = Vec::new();
    for _ in 0..max_steps {
        world.step().expect("stable step");
        let d = overlap(world);
        let t = world.time;
        if !started && d > 0.0 {
            started = true;
            rec.start = prev.0 + (t - prev.0) * (-prev.1) / (d - prev.1);
        }
        if started {
            samples.push(d);
            rec.delta_max = rec.delta_max.max(d);
            if d <= 0.0 {
                let k = samples
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map(|(k, _)| k)
                    .unwrap_or(0);
                if k > 0 && k + 1 < samples.len() {
                    let (ym, y0, yp) = (samples[k - 1], samples[k], samples[k + 1]);
                    let curv = ym - 2.0 * y0 + yp;
                    if curv < 0.0 {
                        let off = 0.5 * (ym - yp) / curv;
                        rec.delta_max = y0 - 0.25 * (ym - yp) * off;
                    }
                }
                rec.end = prev.0 + (t - prev.0) * prev.1 / (prev.1 - d);
                // A few more steps so that no force is left in the state.
                world.step().expect("stable step");
                return rec;
            }
        }
        prev = (t, d);
    }
    panic!("contact did not end within {max_steps} steps");
}

/// Relative deviation |a − b| / |b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// [`paper_models`] with the dashpot stepped by its exact impulse and the discrete α′.
pub fn exact_dashpot_models() -> ContactModels {
    ContactModels {
        damping: DampingModel::Tsuji {
            tension: TensionRule::Clamp,
            integration: dem_node::contact::damping::DashpotIntegration::Exact,
        },
        ..ContactModels::default()
    }
}
