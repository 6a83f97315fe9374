//! The coupling port: what the particle side sends and receives each coupling step, with
//! the transport behind a trait. The node binary implements it over Zenoh; tests and the
//! FMU implement it in-process. The solver core sees only plain field sets.
//!
//! One coupling step k (both schemes look the same from here):
//! 1. [`ParticleSide::fields`]: ε and ∂ε/∂t at t_k, the momentum source (the mean drag of
//!    the last interval, so the fluid receives exactly the impulse the particles got), the
//!    ledger;
//! 2. the port sends them and returns the fluid's velocity frame k;
//! 3. [`ParticleSide::receive`] freezes that fluid; the DEM then takes `substeps` steps,
//!    re-evaluating drag from the frozen fluid at every one (implicit in v).
use super::fluid_forces::{FluidForces, FrozenFluid};
use super::interpolate::FaceVelocity;
use super::kernel::{Filter, Kernel, Shares};
use super::momentum_source::momentum_source;
use super::spec::{CouplingSpec, MomentumExchange};
use super::void_fraction::{solid_volume, void_fraction};
use super::FluidGrid;
use crate::drag::FluidProps;
use crate::world::DemWorld;
use crate::Vec3;
use plunge_proto::{FluidFields, LedgerValues, ParticleFields};

/// What the fluid side announced in its handshake.
#[derive(Debug, Clone, PartialEq)]
pub struct FluidSetup {
    /// The fluid's grid.
    pub grid: FluidGrid,
    /// Its grid id (checked in every frame).
    pub grid_id: u64,
    /// Fluid density and viscosity.
    pub fluid: FluidProps,
}

/// A failed exchange, with the transport's message (peer gone, refused, timeout…).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct PortError(pub String);

/// The transport seen from the particle side.
pub trait FluidPort {
    /// Send frame k and return the fluid's frame k.
    fn exchange(&mut self, out: ParticleFields) -> Result<FluidFields, PortError>;
    /// The run ended normally after `steps` coupling steps.
    fn finish(&mut self, steps: u64) -> Result<(), PortError>;
    /// The run stops on an error: tell the peer why (best effort).
    fn abort(&mut self, reason: &str);
    /// Counters for the run report (exchange time, bytes).
    fn report(&self) -> String {
        String::new()
    }
}

/// The particle side of the exchange: fields out, frozen fluid in.
#[derive(Debug, Clone)]
pub struct ParticleSide {
    /// The scene's `[coupling]` table.
    pub spec: CouplingSpec,
    /// The fluid's grid and properties from the handshake.
    pub setup: FluidSetup,
    /// Coupling interval (s).
    pub interval: f64,
    eps: Vec<f64>,
    eps_old: Option<Vec<f64>>,
    /// Largest solid volume clipped from a too-full cell in any step (m³).
    pub clipped_max: f64,
    /// Largest relative momentum imbalance of a frame's ledger.
    pub ledger_max: f64,
    /// The face velocities of the last fluid frame (for the semi-implicit ledger).
    last_velocity: Option<[Vec<f64>; 3]>,
    /// The exchange kernel and its filter, when `[coupling].kernel` is given.
    kernel: Option<Box<(Kernel, Filter)>>,
    /// The kernel's shares of the positions the last fields were made at: the fluid's
    /// answer is taken at the same positions, and the particles' own solid fraction reads
    /// them again (not part of a checkpoint: recomputed when missing or stale).
    shares: Option<Shares>,
}

/// What a [`ParticleSide`] carries from one coupling step to the next, for a checkpoint
/// (the rest follows from the scene and the fluid's handshake).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SideState {
    interval: f64,
    eps: Vec<f64>,
    eps_old: Option<Vec<f64>>,
    clipped_max: f64,
    ledger_max: f64,
    last_velocity: Option<[Vec<f64>; 3]>,
}

impl ParticleSide {
    /// The state to checkpoint.
    pub fn state(&self) -> SideState {
        SideState {
            interval: self.interval,
            eps: self.eps.clone(),
            eps_old: self.eps_old.clone(),
            clipped_max: self.clipped_max,
            ledger_max: self.ledger_max,
            last_velocity: self.last_velocity.clone(),
        }
    }

    /// Take the state of a checkpoint back.
    pub fn restore(&mut self, s: SideState) {
        self.interval = s.interval;
        self.eps = s.eps;
        self.eps_old = s.eps_old;
        self.clipped_max = s.clipped_max;
        self.ledger_max = s.ledger_max;
        self.last_velocity = s.last_velocity;
    }

    /// `dem_dt` is the DEM step; the interval is `spec.substeps` of them.
    ///
    /// A `kernel` must carry σ in metres (`LoadedScene::load` resolves `sigma_diameters`).
    pub fn new(spec: CouplingSpec, setup: FluidSetup, dem_dt: f64) -> Self {
        let interval = super::plan::coupling_interval(dem_dt, spec.substeps);
        let kernel = spec.kernel.and_then(|k| k.sigma).map(|sigma| {
            let k = Kernel::new(sigma, setup.grid);
            let f = Filter::new(&k);
            Box::new((k, f))
        });
        ParticleSide {
            kernel,
            spec,
            setup,
            interval,
            eps: Vec::new(),
            eps_old: None,
            clipped_max: 0.0,
            ledger_max: 0.0,
            last_velocity: None,
            shares: None,
        }
    }

    /// The fields of coupling step `step` at the world's current state; resets the drag
    /// impulse ledger of the particles.
    pub fn fields(&mut self, world: &mut DemWorld, step: u64) -> ParticleFields {
        let grid = &self.setup.grid;
        let p = &mut world.particles;
        // With the kernel, every deposit of this step reads one table of shares.
        let shares = self.kernel.as_ref().map(|k| Shares::of(&k.0, &p.x, true));
        let solid = match (&self.kernel, &shares) {
            (Some(k), Some(s)) => k.0.solid_volume_with(s, p),
            _ => solid_volume(p, grid, self.spec.void_fraction),
        };
        let spread = |x: &[Vec3], f: &[Vec3]| match (&self.kernel, &shares) {
            (Some(k), Some(s)) if s.is_for(x, true) => k.0.momentum_source_with(s, f),
            (Some(k), _) => k.0.momentum_source(x, f),
            _ => momentum_source(grid, x, f),
        };
        let (eps, clipped) = void_fraction(&solid, grid, self.spec.min_void_fraction);
        self.clipped_max = self.clipped_max.max(clipped);
        let rate = match &self.eps_old {
            Some(old) => eps
                .iter()
                .zip(old)
                .map(|(e, o)| (e - o) / self.interval)
                .collect(),
            None => vec![0.0; eps.len()],
        };
        // Mean drag over the last interval: impulse / interval (zero before the first).
        let drag: Vec<Vec3> = p.drag_impulse.iter().map(|j| j / self.interval).collect();
        p.drag_impulse.iter_mut().for_each(|j| *j = Vec3::zeros());
        let total = drag.iter().fold(Vec3::zeros(), |a, f| a + f);
        let magnitude = drag.iter().fold(Vec3::zeros(), |a, f| a + f.abs());
        let vc = grid.cell_volume();
        let (source, coefficient, given) = match self.spec.momentum {
            MomentumExchange::Explicit => {
                let source = spread(&p.x, &drag);
                let given = [0, 1, 2].map(|a| source[a].iter().sum::<f64>() * vc);
                (source, None, given)
            }
            MomentumExchange::SemiImplicit => {
                // K v_p and K on the faces, with the same linear weights: momentum_source
                // spreads −F/V, so pass F = −β v and F = −β (per axis).
                let beta_v: Vec<Vec3> = (0..p.len()).map(|i| -p.drag_coeff[i] * p.v[i]).collect();
                let beta: Vec<Vec3> = p.drag_coeff.iter().map(|b| Vec3::repeat(-b)).collect();
                let kv = spread(&p.x, &beta_v);
                let k = spread(&p.x, &beta);
                // What the fluid gets at the velocity it last sent: Σ (K v_p − K u) V.
                let given = [0, 1, 2].map(|a| {
                    let u = self.last_velocity.as_ref().map(|u| &u[a]);
                    kv[a]
                        .iter()
                        .zip(&k[a])
                        .enumerate()
                        .map(|(f, (kv, k))| kv - k * u.map_or(0.0, |u| u[f]))
                        .sum::<f64>()
                        * vc
                });
                (kv, Some(k), given)
            }
        };
        let ledger = LedgerValues {
            drag_on_particles: [total.x, total.y, total.z],
            source_to_fluid: given,
            particle_volume: (0..p.len()).map(|i| p.volume(i)).sum(),
            solid_volume_from_eps: eps.iter().map(|e| (1.0 - e) * vc).sum(),
            drag_magnitude: [magnitude.x, magnitude.y, magnitude.z],
        };
        if total.norm() > 0.0 {
            self.ledger_max = self.ledger_max.max(ledger.imbalance().0);
        }
        self.eps_old = Some(eps.clone());
        self.eps = eps.clone();
        self.shares = shares;
        ParticleFields {
            step,
            time: world.time,
            dt: self.interval,
            void_fraction_rate: rate,
            void_fraction: eps,
            momentum_source: source,
            drag_coefficient: coefficient,
            ledger,
        }
    }

    /// Freeze the fluid of `frame` for the next sub-steps.
    pub fn receive(&mut self, world: &mut DemWorld, frame: FluidFields) {
        let cm = self.spec.added_mass;
        if self.spec.momentum == MomentumExchange::SemiImplicit {
            self.last_velocity = Some(frame.velocity.clone());
        }
        // With the kernel the particles see the fluid averaged over the kernel's width, and
        // their drag the ε of the others (their own volume taken out).
        let p = &world.particles;
        let own_solid = self.kernel.as_ref().map(|k| match &self.shares {
            Some(s) if s.is_for(&p.x, false) => k.0.own_solid_fraction_with(s, p),
            _ => k.0.own_solid_fraction(p),
        });
        let (velocity, pressure_gradient) = match &self.kernel {
            Some(k) => (
                k.1.faces(&frame.velocity),
                frame.pressure_gradient.map(|g| k.1.faces(&g)),
            ),
            None => (frame.velocity, frame.pressure_gradient),
        };
        world.update_fluid(FluidForces {
            fluid: self.setup.fluid,
            drag: self.spec.drag,
            buoyancy: self.spec.buoyancy,
            pressure_gradient: self.spec.pressure_gradient,
            added_mass: (cm > 0.0).then_some(cm),
            coarse_grain: self.spec.coarse_grain.clone(),
            update: self.spec.fluid_forces,
            state: FrozenFluid::Grid {
                grid: self.setup.grid,
                velocity: FaceVelocity { u: velocity },
                void_fraction: self.eps.clone(),
                own_solid,
                pressure_gradient: pressure_gradient.map(|u| Box::new(FaceVelocity { u })),
            },
        });
    }
}
