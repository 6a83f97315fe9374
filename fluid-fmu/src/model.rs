//! The fluid side of one coupling step behind the C API: the scene's `[fluid]` table makes
//! the solver (as `fluid-node couple` makes it), the master's particle fields are one
//! `plunge_proto::ParticleFields` frame, and `fluid_node::coupled::FluidSide` takes it and
//! advances one communication step in as many sub-steps as stability needs (the node's own
//! code path, so the pair steps as `plunge run` does). The FMU state is the solver's
//! checkpoint state (`fluid_node::solver::state`), the inputs and the counters.
use crate::variables::{self as v, Var};
use fluid_node::coupled::FluidSide;
use fluid_node::scene::CoupledFluidScene;
use fluid_node::solver::SolverState;
use fluid_node::FluidSolver;
use plunge_proto::{LedgerValues, ParticleFields};
use std::path::PathBuf;

pub use fmu_kit::ModelError;

/// The master's particle fields, as last set.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleIn {
    /// ε per cell.
    pub void_fraction: Vec<f64>,
    /// ∂ε/∂t per cell (1/s).
    pub void_fraction_rate: Vec<f64>,
    /// Force per unit volume on the fluid on the faces (N/m³), per axis.
    pub momentum_source: [Vec<f64>; 3],
    /// Drag coefficient per unit volume on the faces (kg/(m³·s)), per axis (0: explicit).
    pub drag_coefficient: [Vec<f64>; 3],
}

impl ParticleIn {
    /// Clear water for grid `dims`: ε = 1, no rate, no source, no drag.
    pub fn clear(dims: [u64; 3]) -> Self {
        let n = |vr: u32| vec![0.0; v::size(var_of(vr), dims)];
        ParticleIn {
            void_fraction: vec![1.0; v::size(var_of(v::VOID_FRACTION), dims)],
            void_fraction_rate: n(v::VOID_FRACTION_RATE),
            momentum_source: v::FACE_MOMENTUM_SOURCE.map(n),
            drag_coefficient: v::DRAG_COEFFICIENT.map(n),
        }
    }
}

/// The built simulation.
#[derive(Debug, Clone)]
pub struct Sim {
    /// The fluid side of the coupling (solver, density, interval, inflow ramp).
    pub side: FluidSide,
    /// Communication steps taken.
    pub steps: u64,
    /// Fluid sub-steps the last communication step took.
    pub last_substeps: u32,
}

/// Everything an instance holds besides its C-side bookkeeping.
#[derive(Debug, Clone)]
pub struct Model {
    /// Path of the scene file (empty: the packaged one).
    pub scene: String,
    /// [nx, ny, nz].
    pub dims: [u64; 3],
    /// The FMU's resources folder.
    pub resources: PathBuf,
    /// The particle inputs.
    pub input: ParticleIn,
    /// The simulation, once built.
    pub sim: Option<Sim>,
}

impl Model {
    /// A model with the packaged defaults.
    pub fn new(resources: PathBuf, dims: [u64; 3]) -> Self {
        Model {
            scene: String::new(),
            dims,
            resources,
            input: ParticleIn::clear(dims),
            sim: None,
        }
    }

    fn scene_path(&self) -> PathBuf {
        fmu_kit::scene_path(&self.resources, &self.scene)
    }

    fn scene_text(&self) -> Result<(PathBuf, String), ModelError> {
        let path = self.scene_path();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        Ok((path, text))
    }

    /// Build (or rebuild) the solver from the scene's `[fluid]` table.
    pub fn build(&mut self) -> Result<(), ModelError> {
        let (path, text) = self.scene_text()?;
        let file = path.display().to_string();
        let sc = CoupledFluidScene::parse(&text, &file)?;
        let n = sc.fluid.cells.map(|n| n as u64);
        if n != self.dims {
            return Err(format!(
                "{file}: [fluid].cells is {n:?}; this FMU's nx, ny, nz are {:?}",
                self.dims
            ));
        }
        let mut cfg = sc.config();
        // The step follows the flow (CFL and diffusion limits), as in `fluid-node couple`.
        cfg.dt = None;
        let solver = FluidSolver::new(cfg).map_err(|e| format!("{file}: {e}"))?;
        self.sim = Some(Sim {
            side: FluidSide {
                solver,
                density: sc.fluid.density,
                interval: 0.0,
                ramp: sc.fluid.inflow_ramp.clone(),
            },
            steps: 0,
            last_substeps: 0,
        });
        Ok(())
    }

    /// One communication step from `t` to `t + h`: the particle fields as set are frame
    /// `steps` of the coupling, the solver advances exactly `h`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("communication step size {h} must be > 0"));
        }
        let sim = self.sim.as_mut().ok_or("the model is not initialized")?;
        let now = sim.side.solver.time;
        if (t - now).abs() > 1e-9 * h.max(now.abs()) {
            return Err(format!(
                "the communication point {t} s is not this FMU's time {now} s (no rollback without SetFMUState)"
            ));
        }
        let i = &self.input;
        let frame = ParticleFields {
            step: sim.steps,
            time: t,
            dt: h,
            void_fraction: i.void_fraction.clone(),
            void_fraction_rate: i.void_fraction_rate.clone(),
            momentum_source: i.momentum_source.clone(),
            drag_coefficient: Some(i.drag_coefficient.clone()),
            ledger: LedgerValues::default(),
        };
        sim.side.interval = h;
        sim.last_substeps = sim.side.take(frame).map_err(|e| e.to_string())?;
        sim.steps += 1;
        Ok(())
    }

    /// A scalar output.
    pub fn scalar(&self, vr: u32) -> Result<f64, ModelError> {
        let sim = self.sim.as_ref().ok_or("the model is not initialized")?;
        let s = &sim.side.solver;
        Ok(match vr {
            v::TIME => s.time,
            v::FLUID_DENSITY => sim.side.density,
            v::FLUID_VISCOSITY => s.cfg.viscosity * sim.side.density,
            v::KINETIC_ENERGY => s.kinetic_energy(),
            v::MAX_SPEED => s.fastest_face().0,
            v::MAX_CONTINUITY_ERROR => s.max_continuity_error(),
            _ => return Err(format!("value reference {vr} is not a Float64 scalar")),
        })
    }

    /// The state as bytes: a header, then the scene path and its hash, the dims, the
    /// solver's checkpoint state, the counters and the inputs (postcard).
    pub fn serialize(&self) -> Result<Vec<u8>, ModelError> {
        let (_, text) = self.scene_text()?;
        let saved = Saved {
            scene: self.scene.clone(),
            scene_hash: plunge_proto::checkpoint::scene_hash(&text),
            dims: self.dims,
            sim: self.sim.as_ref().map(|s| SavedSim {
                solver: s.side.solver.state(),
                interval: s.side.interval,
                steps: s.steps,
                last_substeps: s.last_substeps,
            }),
            input: self.input.clone(),
        };
        let mut out = MAGIC.to_vec();
        out.extend(postcard::to_allocvec(&saved).map_err(|e| e.to_string())?);
        Ok(out)
    }

    /// Rebuild a model from [`Model::serialize`]'s bytes: the solver is built from the
    /// scene (which must be the one the state was saved with), then its state is put back.
    pub fn deserialize(bytes: &[u8], resources: PathBuf) -> Result<Model, ModelError> {
        let body = bytes
            .strip_prefix(MAGIC)
            .ok_or("not a Plunge fluid FMU state (of this version)")?;
        let saved: Saved = postcard::from_bytes(body)
            .map_err(|e| format!("the serialized state does not decode: {e}"))?;
        let mut m = Model::new(resources, saved.dims);
        m.scene = saved.scene;
        let (path, text) = m.scene_text()?;
        if plunge_proto::checkpoint::scene_hash(&text) != saved.scene_hash {
            return Err(format!(
                "{} has changed since the state was saved",
                path.display()
            ));
        }
        let c = ParticleIn::clear(m.dims);
        let fits = |a: &[Vec<f64>], b: &[Vec<f64>]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.len() == y.len())
        };
        let i = &saved.input;
        if !(fits(&i.momentum_source, &c.momentum_source)
            && fits(&i.drag_coefficient, &c.drag_coefficient)
            && i.void_fraction.len() == c.void_fraction.len()
            && i.void_fraction_rate.len() == c.void_fraction_rate.len())
        {
            return Err("the state's inputs do not fit this FMU's grid".into());
        }
        m.input = saved.input;
        if let Some(s) = saved.sim {
            m.build()?;
            let sim = m.sim.as_mut().ok_or("the model did not build")?;
            sim.side
                .solver
                .restore(s.solver)
                .map_err(|e| format!("the state {e}"))?;
            sim.side.interval = s.interval;
            sim.steps = s.steps;
            sim.last_substeps = s.last_substeps;
        }
        Ok(m)
    }
}

/// A serialized FMU state.
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    scene: String,
    scene_hash: u64,
    dims: [u64; 3],
    sim: Option<SavedSim>,
    input: ParticleIn,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct SavedSim {
    solver: SolverState,
    interval: f64,
    steps: u64,
    last_substeps: u32,
}

/// The first bytes of a serialized state; 2 since the solver state holds φ of two steps
/// (decision 69), so that a state of version 1 is refused by name.
const MAGIC: &[u8] = b"PLUNGE-FLUID-FMU-STATE-2\n";

fn var_of(vr: u32) -> &'static Var {
    match v::var(vr) {
        Some(x) => x,
        None => unreachable!("value reference {vr} is in the table"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bead_tank() -> Model {
        let scene = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../launch/scenes/bead_settling.toml"
        );
        let mut m = Model::new(PathBuf::from("/nonexistent"), [8, 8, 40]);
        m.scene = scene.to_string();
        m.build().expect("the bead scene's [fluid] builds");
        m
    }

    /// A uniform downward force on the water of the closed tank is held by pressure alone
    /// (hydrostatic balance): the water stays at rest to round-off, and the pressure gradient
    /// it reports is the force per volume. Clear water without a force stays exactly at rest.
    #[test]
    fn a_uniform_force_in_a_closed_tank_is_balanced_by_pressure() {
        let mut m = bead_tank();
        for k in 0..5 {
            m.do_step(k as f64 * 2e-3, 2e-3).expect("step");
        }
        let s = &m.sim.as_ref().expect("built").side.solver;
        assert!(s.u.iter().flatten().all(|&u| u == 0.0));
        assert!((s.time - 0.01).abs() < 1e-15, "{}", s.time);

        let mut m = bead_tank();
        let f = -50.0; // N/m³, downward
        m.input.momentum_source[2].fill(f);
        for k in 0..10 {
            m.do_step(k as f64 * 2e-3, 2e-3).expect("step");
        }
        let sim = m.sim.as_ref().expect("built");
        let speed = sim.side.solver.fastest_face().0;
        assert!(speed < 1e-9, "the water moves at {speed} m/s");
        // −∇p′ balances the force: ∇p′ = f on the interior z faces.
        let g = sim.side.solver.pressure_gradient(sim.side.density);
        let [nx, ny, nz] = [8, 8, 40];
        let mid = nx / 2 + nx * (ny / 2 + ny * (nz / 2));
        assert!(
            (g[2][mid] / f - 1.0).abs() < 1e-6,
            "∇p′ {} against the force {f}",
            g[2][mid]
        );
    }

    /// The serialized state continues in the same bits, and a communication point other
    /// than the FMU's time is refused.
    #[test]
    fn a_serialized_state_continues_in_the_same_bits() {
        let mut m = bead_tank();
        m.input.momentum_source[0].fill(3.0);
        for k in 0..3 {
            m.do_step(k as f64 * 2e-3, 2e-3).expect("step");
        }
        let bytes = m.serialize().expect("serialize");
        let mut back = Model::deserialize(&bytes, m.resources.clone()).expect("deserialize");
        for k in 3..6 {
            m.do_step(k as f64 * 2e-3, 2e-3).expect("step");
            back.do_step(k as f64 * 2e-3, 2e-3).expect("step");
        }
        let u = |m: &Model| m.sim.as_ref().expect("built").side.solver.u.clone();
        assert_eq!(u(&m), u(&back));
        assert!(u(&m)[0].iter().any(|&x| x != 0.0));
        let e = m.do_step(1.0, 2e-3).expect_err("not its time");
        assert!(e.contains("not this FMU's time"), "{e}");
    }
}
