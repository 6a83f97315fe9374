//! Energy bookkeeping: kinetic (translation, rotation), gravitational potential, elastic
//! (springs) and dissipated (dashpots and sliders, integrated every step).
use crate::parallel::det_sum;
use crate::world::DemWorld;

/// Energies of the system at one instant (J).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energies {
    /// Translational kinetic energy Σ ½ m v² (J).
    pub kinetic_translation: f64,
    /// Rotational kinetic energy Σ ½ I ω² (J).
    pub kinetic_rotation: f64,
    /// `−Σ m g·x` (zero at the origin).
    pub potential: f64,
    /// Springs: Hertz `(2/5) K_n δ^{5/2}` plus tangential, twisting and rolling springs.
    pub elastic: f64,
    /// Dissipated since t = 0 by dashpots and sliders.
    pub dissipated: f64,
}

impl Energies {
    /// Kinetic energy.
    pub fn kinetic(&self) -> f64 {
        self.kinetic_translation + self.kinetic_rotation
    }

    /// Mechanical energy: kinetic + potential + elastic.
    pub fn mechanical(&self) -> f64 {
        self.kinetic() + self.potential + self.elastic
    }

    /// Mechanical + dissipated: constant for a closed system (up to integration error and
    /// the work of coupling forces).
    pub fn total(&self) -> f64 {
        self.mechanical() + self.dissipated
    }

    /// Energies of `world` now.
    pub fn of(world: &DemWorld) -> Self {
        let p = &world.particles;
        let n = p.len();
        let g = world.gravity;
        Energies {
            kinetic_translation: det_sum(n, |i| 0.5 * p.mass[i] * p.v[i].norm_squared()),
            kinetic_rotation: det_sum(n, |i| 0.5 * p.inertia[i] * p.omega[i].norm_squared()),
            potential: det_sum(n, |i| -p.mass[i] * g.dot(&p.x[i])),
            elastic: world.elastic_energy(),
            dissipated: world.dissipated,
        }
    }
}
