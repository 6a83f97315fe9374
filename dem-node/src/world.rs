//! The DEM world: owns the stores (particles, neighbour list with pair history, walls) and
//! advances them one step at a time.
//!
//! One step (velocity Verlet, see [`crate::integrate`]): half kick + drift, neighbour-list
//! check/rebuild, contact forces per pair (parallel map into a per-pair buffer), gather per
//! particle in a fixed order (pairs as first member, then as second, then walls), half kick,
//! state check. Each force domain does its particles' second half kick right after its sweep
//! (decision 87) and, inside a batch of steps, the next step's first half kick and drift
//! (decision 90). No atomics or locks: bit-identical results for any thread count.

use crate::contact::{ContactHistory, ContactModels};
use crate::coupling::fluid_forces::ForceUpdate;
use crate::error::DemError;
use crate::integrate;
use crate::material::{Material, PairTable};
use crate::neighbor::NeighborList;
use crate::parallel::{trace, Region};
use crate::particles::Particles;
use crate::walls::{Face, Walls};
use crate::Vec3;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Everything but the particles that defines a world.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    /// Materials of particles and walls.
    pub materials: Vec<Material>,
    /// The contact model per slot.
    pub models: ContactModels,
    /// Domain box; a particle whose centre leaves it stops the run.
    pub domain_lo: Vec3,
    /// Domain upper corner (m).
    pub domain_hi: Vec3,
    /// Box faces that are walls, with the wall material index.
    pub walls: Vec<(Face, u16)>,
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// Time step (s).
    pub dt: f64,
    /// Neighbour skin (m).
    pub skin: f64,
    /// Largest initial overlap allowed, as a fraction of the smaller radius.
    pub max_initial_overlap: f64,
    /// Bounded walls besides the domain's: the plates of a container that opens as a gate
    /// (`container::plates`); empty for a release at once.
    pub plates: Vec<crate::walls::Wall>,
}

/// Wall-clock time per stage, summed over the run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Counters {
    /// Time in the neighbour search (the displacement check is in `integrate`: it runs
    /// in the drift).
    pub neighbor: Duration,
    /// Time in the fluid hooks between exchanges: drag coefficient, buoyancy and the fluid
    /// velocity at each particle, every step (zero in a dry scene).
    pub fluid_forces: Duration,
    /// Time in the contact forces, with the second half kick fused into them (decision 87)
    /// and, but on the last step of a batch, the next step's first half kick and drift
    /// (decision 90).
    pub contacts: Duration,
    /// Time in the integration: the first half kick and the drift where the step before did
    /// not make them (the first step of a batch of [`DemWorld::run_steps_with`], or
    /// [`DemWorld::step`]), else taking the ones it made.
    pub integrate: Duration,
    /// Time in the per-step checks.
    pub checks: Duration,
}

/// The next step's first half kick and drift, made by this step's force domains right after
/// their second kick (decision 90), and taken by the next step in place of its own. Only
/// [`DemWorld::run_steps_with`] asks for it, between two of its own steps, so nothing can
/// change the particles in between; the state between the steps is not touched by it.
#[derive(Debug, Default)]
pub(crate) struct LookAhead {
    /// The drifted positions.
    pub x: Vec<Vec3>,
    /// The half-kicked velocities.
    pub v: Vec<Vec3>,
    /// The half-kicked spins.
    pub omega: Vec<Vec3>,
    /// The drag impulses with the kick's (in a fluid; empty when dry).
    pub drag_impulse: Vec<Vec3>,
    /// What [`integrate::kick_drift`] would have returned: a rebuild is due.
    pub moved: bool,
    /// Made (in this medium) and not yet taken.
    pub ready: Option<integrate::Medium>,
    /// Look-aheads taken so far.
    pub taken: u64,
}

/// A copy of a world taken between two steps of a batch (by what the batch calls after
/// each step) starts with no look-ahead: it may be changed before its next step.
impl Clone for LookAhead {
    fn clone(&self) -> Self {
        LookAhead {
            taken: self.taken,
            ..Default::default()
        }
    }
}

/// Why [`DemWorld::run_steps_with`] stopped before its last step.
#[derive(Debug)]
pub enum Stopped<E> {
    /// A step failed.
    Step(DemError),
    /// What was called after a step failed.
    After(E),
}

impl<E> Stopped<E> {
    /// One error: a step's, converted by `step`, or the caller's own.
    pub fn into_error(self, step: impl FnOnce(DemError) -> E) -> E {
        match self {
            Stopped::Step(e) => step(e),
            Stopped::After(e) => e,
        }
    }
}

/// The particle system and its contact state.
#[derive(Debug, Clone)]
pub struct DemWorld {
    /// The particles.
    pub particles: Particles,
    /// The neighbour list with contact histories.
    pub neighbors: NeighborList,
    /// The box walls.
    pub walls: Walls,
    /// The contact model per slot.
    pub models: ContactModels,
    /// The materials.
    pub materials: Vec<Material>,
    /// Pair coefficients per material pair.
    pub pairs: PairTable,
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// DEM step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Domain lower corner (m).
    pub domain_lo: Vec3,
    /// Domain upper corner (m).
    pub domain_hi: Vec3,
    /// Energy dissipated since t = 0 (J).
    pub dissipated: f64,
    /// Time per stage.
    pub counters: Counters,
    /// The parallel force pass's cross pairs (`forces`): found per domain, all of them
    /// (list indices, ascending), and their outputs; kept for reuse.
    pub(crate) cross_found: Vec<Vec<u32>>,
    /// The parallel force pass's domain bounds and what they were chosen for (list build,
    /// threads, particles).
    pub(crate) domains: ((u64, usize, usize), Vec<usize>),
    /// The radius, mass and material all particles share, if they do (`contact::batch`),
    /// found with the domains.
    pub(crate) uniform: Option<crate::contact::batch::Uniform>,
    /// Never use `uniform`: the pair constants are gathered per pair even for equal beads
    /// (the tests' reference; false otherwise).
    pub(crate) gather_pair_constants: bool,
    pub(crate) cross_k: Vec<u32>,
    pub(crate) cross_out: Vec<crate::forces::CrossOut>,
    /// Per thread, the sweep's touching pairs and their outputs, kept from step to step.
    pub(crate) sweep_scratch: Vec<crate::forces::SweepScratch>,
    pub(crate) particle_dissipated: Vec<f64>,
    /// The velocities and spins the fused second kick writes, swapped with the particles'
    /// after it (decision 87); their values between steps mean nothing.
    pub(crate) kick_spare: (Vec<Vec3>, Vec<Vec3>),
    /// Fluid forces from the frozen fluid state (none in a dry scene).
    pub fluid: Option<crate::coupling::fluid_forces::FluidForces>,
    /// The next step's first kick and drift, when this step made it.
    pub(crate) ahead: LookAhead,
    /// The force domains' static costs and measured times, for their next bounds
    /// (decision 91).
    pub(crate) load: crate::load_balance::DomainLoad,
    /// Each force domain's state check, rebuild flag and time of the last pass.
    pub(crate) domain_outcomes: Vec<(bool, bool, f64)>,
}

impl DemWorld {
    /// Drop the force pass's domains and cross pairs, kept from the list's last build, so
    /// that the next force pass finds them again (after the list is replaced from outside).
    pub(crate) fn forget_domains(&mut self) {
        self.domains = ((u64::MAX, 0, 0), Vec::new());
        self.cross_k.clear();
        self.load.clear();
    }

    /// Build a world, check the initial state and compute the forces at t = 0.
    pub fn new(config: WorldConfig, particles: Particles) -> Result<Self, DemError> {
        let pairs = PairTable::new(&config.materials, &config.models);
        let mut walls = Walls::for_box(&config.walls, config.domain_lo, config.domain_hi);
        walls.walls.extend(config.plates.iter().copied());
        walls.resize(particles.len());
        let n = particles.len();
        let mut world = DemWorld {
            particles,
            neighbors: NeighborList::new(config.skin),
            walls,
            models: config.models,
            materials: config.materials,
            pairs,
            gravity: config.gravity,
            dt: config.dt,
            time: 0.0,
            step: 0,
            domain_lo: config.domain_lo,
            domain_hi: config.domain_hi,
            dissipated: 0.0,
            counters: Counters::default(),
            cross_found: Vec::new(),
            domains: ((u64::MAX, 0, 0), Vec::new()),
            uniform: None,
            gather_pair_constants: false,
            cross_k: Vec::new(),
            cross_out: Vec::new(),
            sweep_scratch: Vec::new(),
            particle_dissipated: vec![0.0; n],
            kick_spare: (Vec::new(), Vec::new()),
            fluid: None,
            ahead: LookAhead::default(),
            load: Default::default(),
            domain_outcomes: Vec::new(),
        };
        world.check_initial(config.max_initial_overlap)?;
        world.neighbors.build(&world.particles);
        world.check_initial_overlaps(config.max_initial_overlap)?;
        world.compute_forces();
        // The t = 0 evaluation must not leave spring increments behind.
        // (Fluid forces are set by `set_fluid`, which re-evaluates the t = 0 forces.)
        world.neighbors.history.fill(ContactHistory::default());
        world.walls.history.fill(ContactHistory::default());
        world.walls.maybe_engaged.fill(false);
        world.walls.clear_loads();
        world.dissipated = 0.0;
        Ok(world)
    }

    fn check_initial(&self, max_overlap: f64) -> Result<(), DemError> {
        let p = &self.particles;
        for i in 0..p.len() {
            let x = p.x[i];
            if !(x.iter().all(|c| c.is_finite())) {
                return Err(DemError::InitialState(format!(
                    "particle {i} has a non-finite position"
                )));
            }
            for a in 0..3 {
                if x[a] < self.domain_lo[a] || x[a] > self.domain_hi[a] {
                    return Err(DemError::InitialState(format!(
                        "particle {i} at ({:.6}, {:.6}, {:.6}) m is outside the domain box",
                        x.x, x.y, x.z
                    )));
                }
            }
            for w in self.walls.walls.iter().filter(|w| w.covers(x)) {
                let gap = (x - w.point).dot(&w.normal);
                if p.radius[i] - gap > max_overlap * p.radius[i] {
                    return Err(DemError::InitialState(format!(
                        "particle {i} overlaps wall {} by {:.1} % of its radius at t = 0 \
                         (allowed: {:.1} %, key `run.max_initial_overlap`)",
                        w.name,
                        100.0 * (p.radius[i] - gap) / p.radius[i],
                        100.0 * max_overlap
                    )));
                }
            }
        }
        Ok(())
    }

    fn check_initial_overlaps(&self, max_overlap: f64) -> Result<(), DemError> {
        let p = &self.particles;
        for k in 0..self.neighbors.len() {
            let (i, j) = (
                self.neighbors.pair_i[k] as usize,
                self.neighbors.pair_j[k] as usize,
            );
            let delta = p.radius[i] + p.radius[j] - (p.x[j] - p.x[i]).norm();
            let rmin = p.radius[i].min(p.radius[j]);
            if delta > max_overlap * rmin {
                return Err(DemError::InitialState(format!(
                    "particles {i} and {j} overlap by {:.1} % of the smaller radius at t = 0 \
                     (allowed: {:.1} %, key `run.max_initial_overlap`)",
                    100.0 * delta / rmin,
                    100.0 * max_overlap
                )));
            }
        }
        Ok(())
    }

    /// Put the particles in a fluid (or take them out with `None`) and re-evaluate the
    /// forces of the current state with it.
    pub fn set_fluid(&mut self, fluid: Option<crate::coupling::fluid_forces::FluidForces>) {
        self.fluid = fluid;
        match &self.fluid {
            Some(f) => f.apply(&mut self.particles, self.gravity),
            None => {
                let p = &mut self.particles;
                p.ext_force.iter_mut().for_each(|f| *f = Vec3::zeros());
                p.drag_coeff.iter_mut().for_each(|b| *b = 0.0);
                p.added_mass.iter_mut().for_each(|m| *m = 0.0);
            }
        }
        let (springs, walls, diss) = (
            self.neighbors.history.clone(),
            self.walls.history.clone(),
            self.dissipated,
        );
        let loads = (self.walls.load_sum.clone(), self.walls.load_evaluations);
        self.compute_forces();
        self.neighbors.history = springs;
        self.walls.set_history(walls);
        (self.walls.load_sum, self.walls.load_evaluations) = loads;
        self.dissipated = diss;
    }

    /// Replace the frozen fluid between two exchanges: the hooks (buoyancy, β, u_f, added
    /// mass) are re-evaluated at the current positions; contact forces are not recomputed.
    /// The first call (no fluid yet) does the full [`DemWorld::set_fluid`].
    pub fn update_fluid(&mut self, fluid: crate::coupling::fluid_forces::FluidForces) {
        if self.fluid.is_none() {
            return self.set_fluid(Some(fluid));
        }
        fluid.apply(&mut self.particles, self.gravity);
        self.fluid = Some(fluid);
    }

    /// Advance one time step.
    pub fn step(&mut self) -> Result<(), DemError> {
        self.advance(false)
    }

    /// Take the look-ahead's first kick and drift (decision 90) if it was made in the
    /// medium of now, as the step's own; returns its rebuild flag.
    fn take_ahead(&mut self, medium: integrate::Medium) -> Option<bool> {
        let made = self.ahead.ready.take()?;
        if made != medium || self.ahead.x.len() != self.particles.len() {
            return None;
        }
        let (p, a) = (&mut self.particles, &mut self.ahead);
        std::mem::swap(&mut p.x, &mut a.x);
        std::mem::swap(&mut p.v, &mut a.v);
        std::mem::swap(&mut p.omega, &mut a.omega);
        if made == integrate::Medium::Fluid {
            std::mem::swap(&mut p.drag_impulse, &mut a.drag_impulse);
        }
        a.taken += 1;
        Some(a.moved)
    }

    /// One time step; with `look_ahead`, its force pass also makes the next step's first
    /// kick and drift, which the next call takes.
    fn advance(&mut self, look_ahead: bool) -> Result<(), DemError> {
        let started = trace::now();
        let t0 = Instant::now();
        let lim2 = 0.25 * self.neighbors.skin * self.neighbors.skin;
        // Decided before each kick when the fluid's hooks, which may set β or added mass,
        // run in between.
        let medium = integrate::Medium::of(&self.particles);
        let moved = match self.take_ahead(medium) {
            Some(moved) => moved,
            None => integrate::kick_drift(
                &mut self.particles,
                self.dt,
                self.neighbors.build_positions(),
                lim2,
                medium,
            ),
        };
        let t1 = Instant::now();
        if moved {
            let build = trace::now();
            self.neighbors.build(&self.particles);
            trace::span(Region::Build, build);
        }
        let t1f = Instant::now();
        self.walls.place(self.time + self.dt);
        if let Some(fluid) = &self.fluid {
            if fluid.update == ForceUpdate::EveryStep {
                fluid.apply(&mut self.particles, self.gravity);
            }
        }
        let medium = match &self.fluid {
            Some(f) if f.update == ForceUpdate::EveryStep => integrate::Medium::of(&self.particles),
            _ => medium,
        };
        let t2 = Instant::now();
        let second = integrate::SecondKick {
            dt: self.dt,
            lo: self.domain_lo,
            hi: self.domain_hi,
            medium,
        };
        let first = look_ahead.then_some(integrate::FirstKick { lim2 });
        let ok = self.compute_forces_and_kick(second, first);
        self.time += self.dt;
        self.step += 1;
        let t3 = Instant::now();
        let check = if ok { Ok(()) } else { self.check_state() };
        let t4 = Instant::now();
        self.counters.integrate += t1 - t0;
        self.counters.neighbor += t1f - t1;
        self.counters.fluid_forces += t2 - t1f;
        self.counters.contacts += t3 - t2;
        self.counters.checks += t4 - t3;
        trace::span(Region::Step, started);
        check
    }

    /// Advance `n` steps.
    pub fn run_steps(&mut self, n: u64) -> Result<(), DemError> {
        self.run_steps_with(n, |_| Ok::<(), DemError>(()))
            .map_err(|stop| stop.into_error(|e| e))
    }

    /// Advance `n` steps, calling `after` with the world after each one. Each step but the
    /// last makes the next one's first half kick and drift in its force pass (decision 90):
    /// `after` sees the state it would see after [`DemWorld::step`], and cannot change it.
    pub fn run_steps_with<E>(
        &mut self,
        n: u64,
        mut after: impl FnMut(&DemWorld) -> Result<(), E>,
    ) -> Result<(), Stopped<E>> {
        let mut done = Ok(());
        for k in 0..n {
            done = match self.advance(k + 1 < n) {
                Ok(()) => after(self).map_err(Stopped::After),
                Err(e) => Err(Stopped::Step(e)),
            };
            if done.is_err() {
                break;
            }
        }
        self.ahead.ready = None;
        done
    }

    /// Number of closed contacts (pairs and walls) now.
    pub fn contact_count(&self) -> usize {
        let p = &self.particles;
        let pairs = (0..self.neighbors.len())
            .into_par_iter()
            .filter(|&k| {
                let (i, j) = (
                    self.neighbors.pair_i[k] as usize,
                    self.neighbors.pair_j[k] as usize,
                );
                let r = p.radius[i] + p.radius[j];
                (p.x[j] - p.x[i]).norm_squared() < r * r
            })
            .count();
        let walls = (0..p.len())
            .into_par_iter()
            .map(|i| {
                self.walls
                    .walls
                    .iter()
                    .filter(|w| (p.x[i] - w.point).dot(&w.normal) < p.radius[i])
                    .count()
            })
            .sum::<usize>();
        pairs + walls
    }

    /// Stop on non-finite state or a particle outside the domain (the fused check in the
    /// second half kick found one; name the first offender).
    fn check_state(&self) -> Result<(), DemError> {
        let p = &self.particles;
        let (lo, hi) = (self.domain_lo, self.domain_hi);
        let ok = |i: usize| integrate::state_ok(p.x[i], p.v[i], p.omega[i], lo, hi);
        let bad = (0..p.len()).position(|i| !ok(i));
        let Some(i) = bad else { return Ok(()) };
        let (step, time) = (self.step, self.time);
        for (name, val) in [
            ("position", p.x[i]),
            ("velocity", p.v[i]),
            ("angular velocity", p.omega[i]),
        ] {
            if !val.iter().all(|c| c.is_finite()) {
                return Err(DemError::NonFinite {
                    step,
                    time,
                    particle: i,
                    quantity: name,
                });
            }
        }
        Err(DemError::LeftDomain {
            step,
            time,
            particle: i,
            position: p.x[i],
            lo,
            hi,
        })
    }
}
