//! The DEM participant of a coupled run: one home for the DEM half of a coupling step,
//! with preCICE's lifecycle (`initialize` → `advance` … → `finalize`). The node binary
//! (`run::run_coupled`, over Zenoh), the in-process port (`launch`) and the FMU
//! (`dem-fmu`, the master's inputs as the port) all step through [`DemParticipant::advance`];
//! `run.rs` keeps only the outputs and the progress, as a [`StepObserver`].
//!
//! # States
//!
//! ```text
//!  initialize ──► Ready { k = 0 } ──advance──► Ready { k = 1 } ── … ──► Ready { k = K }
//!                    │                                                      │
//!                    └──────────────── finalize(outcome) ◄──────────────────┘
//! ```
//!
//! One `advance` is coupling step k (docs/protocol.md "One coupling step"):
//! 1. the outgoing fields at t_k: ε, ∂ε/∂t over the interval just ended, the momentum source
//!    (the mean drag of that interval), the ledger — computed once per state
//!    ([`DemParticipant::outgoing`] may show them earlier, e.g. as FMU outputs);
//! 2. the port sends them and returns the fluid's frame k (a frame of another step is an
//!    error);
//! 3. the frame is frozen and the DEM takes the interval's steps, re-evaluating drag from the
//!    frozen fluid at every one.
//!
//! The fluid side decides the serial or parallel order (which frame its step reads); from
//! here both schemes are the same exchange.
use super::plan::CouplingPlan;
use super::port::{FluidPort, FluidSetup, ParticleSide, PortError, SideState};
use super::spec::CouplingSpec;
use crate::error::DemError;
use crate::world::DemWorld;
use plunge_proto::ParticleFields;

/// Why a coupling step failed: the transport, or the DEM solver.
#[derive(Debug, thiserror::Error)]
pub enum ParticipantError {
    #[error("{0}")]
    /// The exchange failed (peer gone, bad frame, timeout).
    Port(#[from] PortError),
    #[error("{0}")]
    /// The DEM solver failed (a particle escaped, a value became non-finite).
    Solver(#[from] DemError),
}

/// What the caller does around a coupling step (outputs, progress, an interrupt flag). Its
/// error type says how the caller wants failures back.
pub trait StepObserver {
    /// The observer's own error; a participant error converts into it.
    type Error: From<ParticipantError>;
    /// The fields of a coupling step are about to go out (e.g. write the ledger row).
    fn sending(&mut self, _world: &DemWorld, _fields: &ParticleFields) -> Result<(), Self::Error> {
        Ok(())
    }
    /// One DEM step has been taken.
    fn stepped(&mut self, _world: &DemWorld) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// An observer that does nothing (the FMU, tests).
pub struct Unobserved;

impl StepObserver for Unobserved {
    type Error = ParticipantError;
}

/// A [`DemParticipant`] between two coupling steps, for a checkpoint.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ParticipantState {
    /// Coupling steps completed: the run resumes at this step.
    pub completed: u64,
    since_fields: u64,
    side: SideState,
    /// The fields of the next step when computed but not sent (they reset the particles'
    /// drag impulse, so they are part of the state).
    outgoing: Option<ParticleFields>,
}

/// The DEM side of a coupled run.
#[derive(Debug, Clone)]
pub struct DemParticipant {
    side: ParticleSide,
    plan: CouplingPlan,
    /// Coupling steps completed (the next exchange is step `completed`).
    completed: u64,
    /// DEM steps since the last outgoing fields were computed.
    since_fields: u64,
    /// The outgoing fields of the present state, once computed.
    outgoing: Option<ParticleFields>,
    /// Wall time spent computing the outgoing fields (ε, its rate, the momentum source).
    fields_time: std::time::Duration,
    /// Wall time spent freezing the received frames (the kernel's filter, own solid).
    receive_time: std::time::Duration,
}

impl DemParticipant {
    /// Initialize from the scene's `[coupling]` table, the fluid's setup and the plan of the
    /// run (built once from the scene and the DEM step).
    pub fn initialize(spec: CouplingSpec, setup: FluidSetup, plan: CouplingPlan) -> Self {
        DemParticipant {
            side: ParticleSide::new(spec, setup, plan.dem_dt),
            plan,
            completed: 0,
            since_fields: 0,
            outgoing: None,
            fields_time: std::time::Duration::ZERO,
            receive_time: std::time::Duration::ZERO,
        }
    }

    /// The state to checkpoint: between two coupling steps (the node), or with the
    /// outgoing fields of the next step already computed (the FMU, whose outputs they are).
    pub fn state(&self) -> ParticipantState {
        ParticipantState {
            completed: self.completed,
            since_fields: self.since_fields,
            side: self.side.state(),
            outgoing: self.outgoing.clone(),
        }
    }

    /// Take the state of a checkpoint back (the participant was initialized from the same
    /// scene and the fluid's handshake).
    pub fn restore(&mut self, s: ParticipantState) {
        self.completed = s.completed;
        self.since_fields = s.since_fields;
        self.outgoing = s.outgoing;
        self.side.restore(s.side);
    }

    /// The plan this participant runs.
    pub fn plan(&self) -> &CouplingPlan {
        &self.plan
    }

    /// The particle side (spec, setup, ledger maxima).
    pub fn side(&self) -> &ParticleSide {
        &self.side
    }

    /// Coupling steps completed.
    pub fn completed(&self) -> u64 {
        self.completed
    }

    /// All of the plan's coupling steps are done.
    pub fn done(&self) -> bool {
        self.completed >= self.plan.steps
    }

    /// The fields of coupling step `completed` at the world's present state. Computed once
    /// (this resets the particles' drag impulse) and kept until the next `advance` sends
    /// them. The interval of the rate and the mean drag is the DEM time since the last
    /// fields (the plan's interval for the node; the master's step for the FMU).
    pub fn outgoing(&mut self, world: &mut DemWorld) -> &ParticleFields {
        if self.outgoing.is_none() {
            self.side.interval = if self.since_fields == 0 {
                self.plan.interval()
            } else {
                world.dt * self.since_fields as f64
            };
            let t = std::time::Instant::now();
            let fields = self.side.fields(world, self.completed);
            self.fields_time += t.elapsed();
            self.since_fields = 0;
            self.outgoing = Some(fields);
        }
        match &self.outgoing {
            Some(f) => f,
            None => unreachable!("set above"),
        }
    }

    /// Coupling step k: send the outgoing fields, freeze the fluid's frame k, take
    /// `dem_steps` DEM steps (the plan's `substeps` for the node; whatever reaches the
    /// master's next communication point for the FMU).
    pub fn advance<P, O>(
        &mut self,
        world: &mut DemWorld,
        port: &mut P,
        dem_steps: u64,
        observer: &mut O,
    ) -> Result<(), O::Error>
    where
        P: FluidPort + ?Sized,
        O: StepObserver,
    {
        let k = self.completed;
        self.outgoing(world);
        let Some(fields) = self.outgoing.take() else {
            unreachable!("outgoing() sets the fields")
        };
        observer.sending(world, &fields)?;
        let frame = port.exchange(fields).map_err(ParticipantError::from)?;
        if frame.step != k {
            return Err(ParticipantError::Port(PortError(format!(
                "the fluid answered step {} to step {k}",
                frame.step
            )))
            .into());
        }
        let t = std::time::Instant::now();
        self.side.receive(world, frame);
        self.receive_time += t.elapsed();
        let since_fields = &mut self.since_fields;
        world
            .run_steps_with(dem_steps, |w| {
                *since_fields += 1;
                observer.stepped(w)
            })
            .map_err(|stop| stop.into_error(|e| ParticipantError::from(e).into()))?;
        self.completed += 1;
        Ok(())
    }

    /// End the run: a normal end tells the peer how many steps were taken; a failure of
    /// this side tells the peer why (a failed transport has no one left to tell). Returns
    /// the lines for the run log.
    pub fn finalize<P: FluidPort + ?Sized>(
        &mut self,
        port: &mut P,
        failure: Option<Failure>,
    ) -> Vec<String> {
        let mut log = Vec::new();
        match failure {
            None => {
                if let Err(e) = port.finish(self.completed) {
                    log.push(format!("coupling: closing: {e}"));
                }
            }
            Some(Failure::Transport) => {}
            Some(Failure::Here(why)) => port.abort(&format!("the DEM node stopped: {why}")),
        }
        log.push(format!(
            "coupling ledger: largest momentum imbalance {:.3e} (relative), largest clipped solid volume {:.3e} m³",
            self.side.ledger_max, self.side.clipped_max
        ));
        log.push(format!(
            "coupling fields: {:.3} s computing the particle fields (ε, ∂ε/∂t, source), {:.3} s taking the fluid's frames",
            self.fields_time.as_secs_f64(),
            self.receive_time.as_secs_f64()
        ));
        let report = port.report();
        if !report.is_empty() {
            log.push(report);
        }
        log
    }
}

/// How a run ended early, for [`DemParticipant::finalize`].
#[derive(Debug, Clone)]
pub enum Failure {
    /// The transport failed (the peer is gone or refused).
    Transport,
    /// This side stopped (solver error, interrupt), with the reason for the peer.
    Here(String),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::spec::{ForceUpdate, MomentumExchange, Scheme};
    use crate::coupling::void_fraction::VoidFractionMethod;
    use crate::coupling::FluidGrid;
    use crate::drag::{DragLaw, FluidProps};
    use crate::material::Material;
    use crate::particles::{NewParticle, Particles};
    use crate::world::WorldConfig;
    use crate::Vec3;
    use plunge_proto::FluidFields;

    const DT: f64 = 1e-4;

    /// One 3 mm glass bead falling in a 4 × 4 × 40 cm column of still water.
    fn bead() -> (DemWorld, CouplingSpec, FluidSetup) {
        let mut p = Particles::default();
        p.push(NewParticle {
            x: Vec3::new(0.02, 0.02, 0.38),
            v: Vec3::zeros(),
            omega: Vec3::zeros(),
            radius: 1.5e-3,
            density: 2500.0,
            material: 0,
            set: 0,
        });
        let glass = Material::glass(7e10, 0.23, 2500.0);
        let world = DemWorld::new(
            WorldConfig {
                materials: vec![glass],
                models: Default::default(),
                domain_lo: Vec3::zeros(),
                domain_hi: Vec3::new(0.04, 0.04, 0.4),
                walls: vec![],
                gravity: Vec3::new(0.0, 0.0, -9.81),
                dt: DT,
                skin: 3e-4,
                max_initial_overlap: 0.05,
                plates: Vec::new(),
            },
            p,
        )
        .expect("world");
        let spec = CouplingSpec {
            scheme: Scheme::Serial,
            substeps: 4,
            drag: Some(DragLaw::SchillerNaumann),
            buoyancy: false,
            pressure_gradient: false,
            added_mass: 0.0,
            void_fraction: VoidFractionMethod::Analytic,
            momentum: MomentumExchange::Explicit,
            min_void_fraction: 0.05,
            fluid_forces: ForceUpdate::EveryStep,
            coarse_grain: Vec::new(),
            kernel: None,
        };
        let setup = FluidSetup {
            grid: FluidGrid {
                origin: Vec3::zeros(),
                h: Vec3::repeat(0.01),
                n: [4, 4, 40],
            },
            grid_id: 0,
            fluid: FluidProps {
                density: 998.2,
                viscosity: 1.0016e-3,
            },
        };
        (world, spec, setup)
    }

    /// Still water; answers step `k + skew` to step k; records the ledger drag it got.
    struct StillWater {
        grid: FluidGrid,
        skew: u64,
        drag: Vec<[f64; 3]>,
    }

    impl FluidPort for StillWater {
        fn exchange(&mut self, out: ParticleFields) -> Result<FluidFields, PortError> {
            self.drag.push(out.ledger.drag_on_particles);
            let [nx, ny, nz] = self.grid.n;
            Ok(FluidFields {
                step: out.step + self.skew,
                time: out.time,
                dt: out.dt,
                velocity: [
                    vec![0.0; (nx + 1) * ny * nz],
                    vec![0.0; nx * (ny + 1) * nz],
                    vec![0.0; nx * ny * (nz + 1)],
                ],
                pressure_gradient: None,
            })
        }
        fn finish(&mut self, _: u64) -> Result<(), PortError> {
            Ok(())
        }
        fn abort(&mut self, _: &str) {}
    }

    #[test]
    fn a_frame_of_another_step_is_refused_before_any_dem_step() {
        let (mut world, spec, setup) = bead();
        let plan = CouplingPlan::new(DT, spec.substeps, 40);
        let mut port = StillWater {
            grid: setup.grid,
            skew: 1,
            drag: vec![],
        };
        let mut p = DemParticipant::initialize(spec, setup, plan);
        let err = p
            .advance(&mut world, &mut port, 4, &mut Unobserved)
            .expect_err("step 1 answered to step 0");
        assert!(
            err.to_string().contains("answered step 1 to step 0"),
            "{err}"
        );
        assert_eq!((world.step, p.completed()), (0, 0));
    }

    /// The ledger's drag is the mean over the DEM time since the last frame, whatever the
    /// intervals (the node's fixed substeps, or an FMU master's varying steps): the bead's
    /// momentum change equals gravity's impulse plus Σ drag_k × interval_k to round-off.
    #[test]
    fn the_drag_sent_is_the_mean_over_each_interval_fixed_or_varying() {
        let varying: Vec<u64> = [30u64, 70, 10, 50, 90, 20, 60, 40, 80, 30]
            .iter()
            .cycle()
            .take(40)
            .copied()
            .collect();
        for steps in [vec![40u64; 50], varying] {
            let (mut world, spec, setup) = bead();
            let plan = CouplingPlan::new(DT, spec.substeps, 2000);
            let mut port = StillWater {
                grid: setup.grid,
                skew: 0,
                drag: vec![],
            };
            let mut p = DemParticipant::initialize(spec, setup, plan);
            let m = world.particles.mass[0];
            for &n in &steps {
                p.advance(&mut world, &mut port, n, &mut Unobserved)
                    .expect("coupling step");
            }
            port.drag
                .push(p.outgoing(&mut world).ledger.drag_on_particles);
            assert_eq!(world.step, steps.iter().sum::<u64>());
            assert_eq!(p.completed(), steps.len() as u64);
            // Frame k + 1 carries the mean drag of interval k (frame 0 has none).
            assert_eq!(port.drag[0], [0.0; 3]);
            let impulse: f64 = steps
                .iter()
                .zip(&port.drag[1..])
                .map(|(&n, d)| d[2] * DT * n as f64)
                .sum();
            let t = world.time;
            let dp = m * world.particles.v[0].z;
            let expected = -m * 9.81 * t + impulse;
            // 0.2 s: the bead is near its terminal speed, drag near its weight.
            assert!(impulse > 0.3 * m * 9.81 * t, "drag acted: {impulse:e}");
            assert!(
                (dp - expected).abs() < 1e-9 * dp.abs(),
                "m Δv = {dp:e}, gravity + Σ drag·Δt = {expected:e} (steps {steps:?})"
            );
        }
    }
}
