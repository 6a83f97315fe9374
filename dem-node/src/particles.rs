//! Particle store: struct of arrays in f64 (rapier-style separate store).
use crate::contact::geometry::Body;
use crate::Vec3;

/// All particles of a world. Index = particle id.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    /// Centre positions (m).
    pub x: Vec<Vec3>,
    /// Velocities (m/s).
    pub v: Vec<Vec3>,
    /// Angular velocities (rad/s).
    pub omega: Vec<Vec3>,
    /// Contact + body force of the current step (N).
    pub force: Vec<Vec3>,
    /// Contact torque of the current step (N·m).
    pub torque: Vec<Vec3>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// Moment of inertia `2/5 m r²` (solid sphere).
    pub inertia: Vec<f64>,
    /// Material index into the scene's materials.
    pub material: Vec<u16>,
    /// Index of the particle set the particle came from (for output and metrics).
    pub set: Vec<u16>,
    /// Coupling hook: explicit external force (N), e.g. buoyancy or pressure gradient.
    pub ext_force: Vec<Vec3>,
    /// Coupling hook: drag coefficient β (kg/s), treated implicitly: `F = β (u_f − v)`.
    pub drag_coeff: Vec<f64>,
    /// Coupling hook: fluid velocity at the particle used with `drag_coeff`.
    pub fluid_velocity: Vec<Vec3>,
    /// Coupling hook: added mass `C_m ρ_f V` (kg) of the fluid dragged along, treated
    /// implicitly in the translational update (the paper's inertia term M).
    pub added_mass: Vec<f64>,
    /// Coupling ledger: drag impulse `∫ β (u_f − v) dt` (N·s) received since the last
    /// exchange reset it; divided by the interval it is the drag the fluid gets back.
    pub drag_impulse: Vec<Vec3>,
}

/// One particle to add.
#[derive(Debug, Clone, Copy)]
pub struct NewParticle {
    /// Centre position (m).
    pub x: Vec3,
    /// Velocity (m/s).
    pub v: Vec3,
    /// Angular velocity (rad/s).
    pub omega: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// Density (kg/m³).
    pub density: f64,
    /// Material index.
    pub material: u16,
    /// Index of the particle set it belongs to.
    pub set: u16,
}

impl Particles {
    /// A store holding `new`, in order.
    pub fn from_new(new: impl IntoIterator<Item = NewParticle>) -> Self {
        let mut p = Particles::default();
        for n in new {
            p.push(n);
        }
        p
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append one sphere.
    pub fn push(&mut self, p: NewParticle) {
        let mass = p.density * 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3);
        self.x.push(p.x);
        self.v.push(p.v);
        self.omega.push(p.omega);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.radius.push(p.radius);
        self.mass.push(mass);
        self.inertia.push(0.4 * mass * p.radius * p.radius);
        self.material.push(p.material);
        self.set.push(p.set);
        self.ext_force.push(Vec3::zeros());
        self.drag_coeff.push(0.0);
        self.fluid_velocity.push(Vec3::zeros());
        self.added_mass.push(0.0);
        self.drag_impulse.push(Vec3::zeros());
    }

    /// Kinematic view of particle `i` for the contact geometry.
    #[inline(always)]
    pub fn body(&self, i: usize) -> Body {
        self.view().body(i)
    }

    /// Read-only view of the fields the contact law reads.
    pub fn view(&self) -> ParticleView<'_> {
        ParticleView {
            x: &self.x,
            v: &self.v,
            omega: &self.omega,
            radius: &self.radius,
            mass: &self.mass,
            material: &self.material,
        }
    }

    /// Largest radius (0 when empty).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    /// Volume of particle `i`.
    pub fn volume(&self, i: usize) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * self.radius[i].powi(3)
    }
}

/// Borrowed view of the fields the contact law reads, so that the force passes can read
/// particles while writing their forces.
#[derive(Clone, Copy)]
pub struct ParticleView<'a> {
    /// Centre positions (m).
    pub x: &'a [Vec3],
    /// Velocities (m/s).
    pub v: &'a [Vec3],
    /// Angular velocities (rad/s).
    pub omega: &'a [Vec3],
    /// Radii (m).
    pub radius: &'a [f64],
    /// Masses (kg).
    pub mass: &'a [f64],
    /// Material indices.
    pub material: &'a [u16],
}

impl ParticleView<'_> {
    /// Kinematic view of particle `i`.
    #[inline(always)]
    pub fn body(&self, i: usize) -> Body {
        Body {
            x: self.x[i],
            v: self.v[i],
            omega: self.omega[i],
            radius: self.radius[i],
            mass: self.mass[i],
        }
    }
}
