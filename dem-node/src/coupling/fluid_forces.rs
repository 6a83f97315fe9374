//! Fluid forces on the particles from a frozen fluid state (the last frame received), set
//! as the integrator's coupling hooks before every DEM step, so drag is re-evaluated each
//! sub-step and treated implicitly:
//! - buoyancy `−ρ_f V g` (the hydrostatic part of the pressure force) and, when the fluid
//!   sends it, the pressure-gradient force `−V ∇p′` of the departure p′ from hydrostatic
//!   (the dynamic part; the two add up to `−V ∇p` and no part is counted twice; the set II
//!   particle force of Zhou et al. 2010, JFM 661),
//! - drag `β (u_f − v)` with β from the scene's drag law at the particle's slip and the void
//!   fraction of its cell (MODEL.md §3),
//! - added mass `C_m ρ_f V` in the particle's inertia (the paper's M; C_m = 0.5 for a
//!   sphere), exact for still fluid.
use super::grid::FluidGrid;
use super::interpolate::FaceVelocity;
pub use super::spec::ForceUpdate;
use crate::drag::{DragLaw, FluidProps};
use crate::particles::Particles;
use crate::Vec3;
use rayon::prelude::*;

/// The fluid the particles see between two exchanges.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum FrozenFluid {
    /// Uniform velocity and void fraction everywhere (still water: zero velocity, ε = 1).
    Uniform {
        /// Fluid velocity (m/s).
        velocity: Vec3,
        /// Void fraction ε.
        void_fraction: f64,
    },
    /// Fields on the fluid grid: face velocities and ε per cell.
    Grid {
        /// The fluid grid.
        grid: FluidGrid,
        /// Face velocities (the MAC grid's).
        velocity: FaceVelocity,
        /// Void fraction ε per cell.
        void_fraction: Vec<f64>,
        /// With the exchange kernel: ε is interpolated trilinearly between cell centres (the
        /// kernel's smooth ε) instead of read from the particle's cell, and this holds, per
        /// particle, the solid fraction of its own volume in that ε, taken out again for its
        /// drag law (`kernel::Kernel::own_solid_fraction`). `None`: the cell-based exchange.
        own_solid: Option<Vec<f64>>,
        /// ∇p′ on the faces (Pa/m), interpolated like the velocity.
        pressure_gradient: Option<Box<FaceVelocity>>,
    },
}

impl FrozenFluid {
    /// Velocity, void fraction and ∇p′ at `x`.
    fn at(&self, x: Vec3) -> (Vec3, f64, Vec3) {
        match self {
            FrozenFluid::Uniform {
                velocity,
                void_fraction,
            } => (*velocity, *void_fraction, Vec3::zeros()),
            FrozenFluid::Grid {
                grid,
                velocity,
                void_fraction,
                own_solid,
                pressure_gradient,
            } => {
                // One division per axis, and one stencil per axis and lattice, for the three
                // components, ∇p′ and ε.
                let s = super::interpolate::lattice(grid, x);
                let st = super::interpolate::stencils(grid, s);
                let (u, grad_p) = match pressure_gradient.as_deref() {
                    Some(g) => velocity.at_with_stencils(g, grid, &st),
                    None => (velocity.at(grid, x), Vec3::zeros()),
                };
                let eps = if own_solid.is_some() {
                    super::kernel::cell_value_at_stencils(grid, void_fraction, &st)
                } else {
                    void_fraction[grid.cell_of(x)]
                };
                (u, eps, grad_p)
            }
        }
    }
}

/// Which fluid forces are in the loop (only these are computed).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FluidForces {
    /// Fluid density and viscosity.
    pub fluid: FluidProps,
    /// Drag law, or `None` when drag is off.
    pub drag: Option<DragLaw>,
    /// Hydrostatic buoyancy −ρ_f V g.
    pub buoyancy: bool,
    /// The pressure-gradient force −V ∇p′ (needs ∇p′ from the fluid).
    pub pressure_gradient: bool,
    /// Added-mass coefficient C_m, or `None` when the effect is off.
    pub added_mass: Option<f64>,
    /// The fluid state the forces are computed from (frozen over a coupling step).
    pub state: FrozenFluid,
    /// Beads across one parcel, per particle set (empty: beads). A parcel of `l` beads
    /// across gets `l³` times the drag of one bead of its diameter over `l` at the
    /// parcel's slip, so that it settles at the bead's speed (Sakai & Koshizuka 2009,
    /// Chem. Eng. Sci. 64:533; Radl, Radeke, Khinast & Sundaresan 2011, "Parcel-based
    /// approach for the simulation of gas–particle flows"). Buoyancy, ∇p′ and added mass
    /// scale with its volume, which is the beads' own.
    #[serde(default)]
    pub coarse_grain: Vec<f64>,
    /// Evaluated at every DEM step, or once when the frame arrives and held until the next
    /// (`coupling.fluid_forces`). Not in a checkpoint: every frame sets it from the scene,
    /// and a checkpoint is taken after an interval's last step, before the next frame.
    #[serde(skip)]
    pub update: ForceUpdate,
}

impl FluidForces {
    /// Set every particle's external force, drag coefficient, fluid velocity and added mass.
    pub fn apply(&self, p: &mut Particles, gravity: Vec3) {
        let rho_f = self.fluid.density;
        let Particles {
            x,
            v,
            radius,
            ext_force,
            drag_coeff,
            fluid_velocity,
            added_mass,
            set,
            ..
        } = p;
        ext_force
            .par_iter_mut()
            .zip(drag_coeff.par_iter_mut())
            .zip(fluid_velocity.par_iter_mut().zip(added_mass.par_iter_mut()))
            .enumerate()
            .for_each(|(i, ((f, beta), (uf, ma)))| {
                let vol = 4.0 / 3.0 * std::f64::consts::PI * radius[i].powi(3);
                let (u, eps, grad_p) = self.state.at(x[i]);
                let grain = self
                    .coarse_grain
                    .get(set[i] as usize)
                    .copied()
                    .unwrap_or(1.0);
                let beads = grain.powi(3);
                // A parcel's drag is its beads' drag: each bead sees the others, the rest
                // of its parcel included, so only one bead's volume is taken out.
                let eps = match &self.state {
                    FrozenFluid::Grid {
                        own_solid: Some(own),
                        ..
                    } => (eps + own[i] / beads).min(1.0),
                    _ => eps,
                };
                *f = if self.buoyancy {
                    -rho_f * vol * gravity
                } else {
                    Vec3::zeros()
                };
                if self.pressure_gradient {
                    *f -= vol * grad_p;
                }
                *uf = u;
                *beta = match self.drag {
                    Some(law) if grain == 1.0 => {
                        law.coefficient(&self.fluid, 2.0 * radius[i], eps, (u - v[i]).norm())
                    }
                    Some(law) => {
                        let bead = 2.0 * radius[i] / grain;
                        beads * law.coefficient(&self.fluid, bead, eps, (u - v[i]).norm())
                    }
                    None => 0.0,
                };
                *ma = self.added_mass.map_or(0.0, |cm| cm * rho_f * vol);
            });
    }
}
