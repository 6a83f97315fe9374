//! The simulation behind the FMU, free of the C API: parameters, the DEM world built from
//! the scene, one communication step (fluid velocity in, void fraction and momentum source
//! out, the particle side of `dem_node::coupling::port`), the scalar outputs, and the FMU
//! state (a clone in memory; serialized self-contained: the world's and the participant's
//! dynamic state as a checkpoint holds them, so its size does not grow with the run and a
//! restore in a new process continues in the same bits without re-running from t = 0).
use crate::variables::{self as v, Var};
use dem_node::checkpoint::WorldState;
use dem_node::coupling::participant::{DemParticipant, ParticipantState, Unobserved};
use dem_node::coupling::port::{FluidPort, FluidSetup, PortError};
use dem_node::coupling::CouplingPlan;
use dem_node::coupling::FluidGrid;
use dem_node::drag::FluidProps;
use dem_node::energy::Energies;
use dem_node::metrics::CloudMetrics;
use dem_node::scene::{LoadedScene, SceneInfo};
use dem_node::world::DemWorld;
use dem_node::Vec3;
use plunge_proto::{FluidFields, ParticleFields};
use std::path::PathBuf;

/// Parameters (settable before initialization ends).
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Path of the scene file, relative to the FMU's resources folder or absolute.
    pub scene: String,
    /// Fluid density ρ_f (kg/m³).
    pub fluid_density: f64,
    /// Fluid kinematic viscosity ν (m²/s).
    pub fluid_viscosity: f64,
    /// [nx, ny, nz].
    pub dims: [u64; 3],
    /// Which fields the FMU exchanges.
    pub exchange: Exchange,
}

/// The fields an FMU exchanges with its master (the `exchange` parameter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exchange {
    /// Cell-centred velocity in, cell-centred momentum source out (the default: the arrays
    /// any master can fill).
    Cells,
    /// The protocol's MAC-face fields (`plunge_proto::FluidFields` in,
    /// `ParticleFields` out), as the fluid FMU takes and gives them.
    Faces,
}

impl Exchange {
    /// The parameter's text.
    pub fn name(self) -> &'static str {
        match self {
            Exchange::Cells => "cells",
            Exchange::Faces => "faces",
        }
    }

    /// Parse the parameter's text, naming the allowed values.
    pub fn parse(s: &str) -> Result<Self, ModelError> {
        match s {
            "cells" => Ok(Exchange::Cells),
            "faces" => Ok(Exchange::Faces),
            other => Err(format!(
                "exchange = {other:?}; allowed: \"cells\", \"faces\""
            )),
        }
    }
}

/// The built simulation.
#[derive(Debug, Clone)]
pub struct Sim {
    /// The DEM world.
    pub world: DemWorld,
    /// What the scene derived (step, particle sets, output interval).
    pub info: SceneInfo,
    /// The fluid grid the arrays live on.
    pub grid: FluidGrid,
    /// The DEM participant (a scene with `[coupling]`), or none (dry).
    pub participant: Option<DemParticipant>,
    /// Void fraction ε per cell, the last output.
    pub void_fraction: Vec<f64>,
    /// Momentum source per cell (x, y, z interleaved), the last output.
    pub momentum_source: Vec<f64>,
    /// The particle fields on the faces (ε rate, source, drag coefficient), the last output
    /// (a coupled scene).
    pub faces_out: Option<ParticleFields>,
    /// Communication steps taken.
    pub steps: u64,
}

/// Everything an instance holds besides its C-side bookkeeping.
#[derive(Debug, Clone)]
pub struct Model {
    /// The parameters.
    pub params: Params,
    /// The FMU's resources folder.
    pub resources: PathBuf,
    /// The fluid velocity input, as last set.
    pub fluid_velocity: Vec<f64>,
    /// The face velocity and pressure-gradient inputs (exchange = "faces"), as last set.
    pub faces_in: FacesIn,
    /// The simulation, once built.
    pub sim: Option<Sim>,
}

pub use fmu_kit::ModelError;

/// The face inputs: velocity and pressure gradient, one array per axis.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FacesIn {
    /// Interstitial velocity normal to the faces (m/s).
    pub velocity: [Vec<f64>; 3],
    /// Gradient of the pressure departure from hydrostatic (Pa/m).
    pub pressure_gradient: [Vec<f64>; 3],
}

impl FacesIn {
    /// Zeros for grid `dims`.
    pub fn zeros(dims: [u64; 3]) -> Self {
        let z = |a: usize| vec![0.0; v::size(var_of(v::FACE_VELOCITY[a]), dims)];
        FacesIn {
            velocity: [z(0), z(1), z(2)],
            pressure_gradient: [z(0), z(1), z(2)],
        }
    }
}

impl Model {
    /// A model with the packaged defaults; `resources` is the FMU's resources folder.
    pub fn new(resources: PathBuf, dims: [u64; 3]) -> Self {
        let n = v::size(var_of(v::FLUID_VELOCITY), dims);
        Model {
            params: Params {
                scene: String::new(),
                fluid_density: 998.2,
                fluid_viscosity: 1.0016e-3,
                dims,
                exchange: Exchange::Cells,
            },
            resources,
            fluid_velocity: vec![0.0; n],
            faces_in: FacesIn::zeros(dims),
            sim: None,
        }
    }

    fn scene_path(&self) -> PathBuf {
        fmu_kit::scene_path(&self.resources, &self.params.scene)
    }

    /// Build (or rebuild) the simulation from the scene and the parameters.
    pub fn build(&mut self) -> Result<(), ModelError> {
        let path = self.scene_path();
        let scene = LoadedScene::load(&path).map_err(|e| e.to_string())?;
        let (world, info) = scene.build().map_err(|e| e.to_string())?;
        let [nx, ny, nz] = self.params.dims;
        let n = [nx as usize, ny as usize, nz as usize];
        if n.contains(&0) {
            return Err(format!("nx, ny, nz are {n:?}; each must be ≥ 1"));
        }
        let fluid = FluidProps {
            density: self.params.fluid_density,
            viscosity: self.params.fluid_viscosity,
        };
        if !(fluid.density > 0.0 && fluid.viscosity > 0.0) {
            return Err(format!(
                "fluid_density {} and fluid_viscosity {} must be > 0",
                fluid.density, fluid.viscosity
            ));
        }
        let (grid, participant) = match (&scene.scene.coupling, scene.expected_fluid_grid()) {
            (Some(spec), Some(grid)) => {
                if grid.n != n {
                    return Err(format!(
                        "{}: the scene's fluid grid has {:?} cells, this FMU's nx, ny, nz are {n:?}",
                        path.display(),
                        grid.n
                    ));
                }
                let setup = FluidSetup {
                    grid,
                    grid_id: 0,
                    fluid,
                };
                // The master chooses each communication step; the plan's interval is only
                // the first frame's (which has no rate or drag yet).
                let plan = CouplingPlan::new(world.dt, spec.substeps, info.steps);
                (
                    grid,
                    Some(DemParticipant::initialize(spec.clone(), setup, plan)),
                )
            }
            (Some(_), None) => {
                return Err(format!(
                    "{}: [fluid] must give `cells` and `size` for the FMU's grid",
                    path.display()
                ))
            }
            // A dry scene: the void fraction on the DEM box split into nx × ny × nz cells.
            (None, _) => {
                let lo = world.domain_lo;
                let size = world.domain_hi - lo;
                let grid = FluidGrid {
                    origin: lo,
                    h: Vec3::new(size.x / nx as f64, size.y / ny as f64, size.z / nz as f64),
                    n,
                };
                (grid, None)
            }
        };
        let cells = grid.cells();
        let mut sim = Sim {
            world,
            info,
            grid,
            participant,
            void_fraction: vec![1.0; cells],
            momentum_source: vec![0.0; 3 * cells],
            faces_out: None,
            steps: 0,
        };
        match &mut sim.participant {
            // The participant's first frame: ε at t = 0 (and no drag yet).
            Some(p) => {
                let fields = p.outgoing(&mut sim.world).clone();
                sim.void_fraction = fields.void_fraction.clone();
                sim.faces_out = Some(fields);
            }
            None => sim.update_void_fraction(),
        }
        self.sim = Some(sim);
        Ok(())
    }

    /// One communication step from `t` to `t + h`: whole DEM steps up to the DEM step
    /// nearest `t + h`, with the fluid velocity input frozen over the step.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("communication step size {h} must be > 0"));
        }
        let exchange = self.params.exchange;
        let sim = self.sim.as_mut().ok_or("the model is not initialized")?;
        let dt = sim.world.dt;
        if (t - sim.world.time).abs() > 0.5 * dt + 1e-12 * t.abs() {
            return Err(format!(
                "the communication point {t} s is not this FMU's time {} s (no rollback without SetFMUState)",
                sim.world.time
            ));
        }
        let target = ((t + h) / dt).round() as u64;
        let n = target.saturating_sub(sim.world.step);
        match &mut sim.participant {
            Some(p) => {
                // The master's input is the fluid's frame of this step; the outputs are the
                // fields at t + h (the drag impulse of these n steps over their duration).
                let (velocity, pressure_gradient) = match exchange {
                    Exchange::Cells => (faces_from_cells(&sim.grid, &self.fluid_velocity), None),
                    Exchange::Faces => (
                        self.faces_in.velocity.clone(),
                        Some(self.faces_in.pressure_gradient.clone()),
                    ),
                };
                let mut port = MasterInput(Some(FluidFields {
                    step: sim.steps,
                    time: t,
                    dt: h,
                    velocity,
                    pressure_gradient,
                }));
                p.advance(&mut sim.world, &mut port, n, &mut Unobserved)
                    .map_err(|e| e.to_string())?;
                let fields = p.outgoing(&mut sim.world).clone();
                sim.void_fraction = fields.void_fraction.clone();
                sim.momentum_source = cells_from_faces(&sim.grid, &fields.momentum_source);
                sim.faces_out = Some(fields);
            }
            None => {
                sim.world.run_steps(n).map_err(|e| e.to_string())?;
                sim.update_void_fraction();
            }
        }
        sim.steps += 1;
        Ok(())
    }

    /// A scalar output.
    pub fn scalar(&self, vr: u32) -> Result<f64, ModelError> {
        let sim = self.sim.as_ref().ok_or("the model is not initialized")?;
        let p = &sim.world.particles;
        let m = CloudMetrics::of(p, sim.info.reference_z);
        Ok(match vr {
            v::TIME => sim.world.time,
            v::FLUID_DENSITY => self.params.fluid_density,
            v::FLUID_VISCOSITY => self.params.fluid_viscosity,
            v::FRONT_DEPTH => m.front_depth,
            v::CENTROID_DEPTH => m.centroid_depth,
            v::SETTLING_SPEED => m.settling_speed,
            v::SPREAD_X => m.spread_x,
            v::SPREAD_Y => m.spread_y,
            v::ROUNDNESS => m.roundness_diagonal,
            v::ANISOTROPY => m.anisotropy,
            v::KINETIC_ENERGY => Energies::of(&sim.world).kinetic(),
            v::MEAN_VELOCITY_Z => p.v.iter().map(|v| v.z).sum::<f64>() / p.len().max(1) as f64,
            v::COUPLING_INTERVAL => sim
                .participant
                .as_ref()
                .map_or(sim.world.dt, |c| c.plan().interval()),
            _ => return Err(format!("value reference {vr} is not a Float64 scalar")),
        })
    }

    /// The state as bytes: a header, then the parameters, the scene's hash, the dynamic
    /// state of the world and the participant, the outputs and the input (postcard).
    pub fn serialize(&self) -> Result<Vec<u8>, ModelError> {
        let scene_hash = self.scene_hash()?;
        let saved = Saved {
            params: (
                self.params.scene.clone(),
                self.params.fluid_density,
                self.params.fluid_viscosity,
                self.params.dims,
                self.params.exchange.name().to_string(),
            ),
            scene_hash,
            sim: self.sim.as_ref().map(|s| SavedSim {
                world: WorldState::of(&s.world),
                participant: s.participant.as_ref().map(|p| p.state()),
                void_fraction: s.void_fraction.clone(),
                momentum_source: s.momentum_source.clone(),
                faces_out: s.faces_out.clone(),
                steps: s.steps,
            }),
            fluid_velocity: self.fluid_velocity.clone(),
            faces_in: self.faces_in.clone(),
        };
        let mut out = MAGIC.to_vec();
        out.extend(postcard::to_allocvec(&saved).map_err(|e| e.to_string())?);
        Ok(out)
    }

    /// Rebuild a model from [`Model::serialize`]'s bytes: the world is built from the scene
    /// (which must be the one the state was saved with), then its state is put back.
    pub fn deserialize(bytes: &[u8], resources: PathBuf) -> Result<Model, ModelError> {
        let body = bytes
            .strip_prefix(MAGIC)
            .ok_or("not a Plunge DEM FMU state (of this version)")?;
        let saved: Saved = postcard::from_bytes(body)
            .map_err(|e| format!("the serialized state does not decode: {e}"))?;
        let (scene, fluid_density, fluid_viscosity, dims, exchange) = saved.params;
        let mut m = Model::new(resources, dims);
        m.params = Params {
            scene,
            fluid_density,
            fluid_viscosity,
            dims,
            exchange: Exchange::parse(&exchange)?,
        };
        if m.scene_hash()? != saved.scene_hash {
            return Err(format!(
                "{} has changed since the state was saved",
                m.scene_path().display()
            ));
        }
        if let Some(s) = saved.sim {
            m.build()?;
            let sim = m.sim.as_mut().ok_or("the model did not build")?;
            s.world.restore(&mut sim.world)?;
            match (&mut sim.participant, s.participant) {
                (Some(p), Some(state)) => p.restore(state),
                (None, None) => {}
                _ => return Err("the state and the scene disagree on [coupling]".into()),
            }
            if s.void_fraction.len() != sim.void_fraction.len()
                || s.momentum_source.len() != sim.momentum_source.len()
            {
                return Err("the state's output arrays do not fit this FMU's grid".into());
            }
            sim.void_fraction = s.void_fraction;
            sim.momentum_source = s.momentum_source;
            sim.faces_out = s.faces_out;
            sim.steps = s.steps;
        }
        let fits = |a: &[Vec<f64>; 3], b: &[Vec<f64>; 3]| (0..3).all(|k| a[k].len() == b[k].len());
        if saved.fluid_velocity.len() != m.fluid_velocity.len()
            || !fits(&saved.faces_in.velocity, &m.faces_in.velocity)
            || !fits(
                &saved.faces_in.pressure_gradient,
                &m.faces_in.pressure_gradient,
            )
        {
            return Err("the state's inputs do not fit this FMU's grid".into());
        }
        m.fluid_velocity = saved.fluid_velocity;
        m.faces_in = saved.faces_in;
        Ok(m)
    }

    /// FNV-1a of the scene file's text (ties a saved state to its scene).
    fn scene_hash(&self) -> Result<u64, ModelError> {
        let path = self.scene_path();
        std::fs::read_to_string(&path)
            .map(|t| plunge_proto::checkpoint::scene_hash(&t))
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// A serialized FMU state.
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    /// Scene, fluid density, viscosity, dims, exchange.
    params: (String, f64, f64, [u64; 3], String),
    scene_hash: u64,
    sim: Option<SavedSim>,
    fluid_velocity: Vec<f64>,
    faces_in: FacesIn,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct SavedSim {
    world: WorldState,
    participant: Option<ParticipantState>,
    void_fraction: Vec<f64>,
    momentum_source: Vec<f64>,
    faces_out: Option<ParticleFields>,
    steps: u64,
}

/// The master's fluid input as the participant's port: the exchange hands back the frame
/// the master set (the outgoing fields are read as the FMU's outputs instead).
struct MasterInput(Option<FluidFields>);

impl FluidPort for MasterInput {
    fn exchange(&mut self, _out: plunge_proto::ParticleFields) -> Result<FluidFields, PortError> {
        self.0
            .take()
            .ok_or_else(|| PortError("the master's input was already used".into()))
    }
    fn finish(&mut self, _steps: u64) -> Result<(), PortError> {
        Ok(())
    }
    fn abort(&mut self, _reason: &str) {}
}

impl Sim {
    fn update_void_fraction(&mut self) {
        let solid = dem_node::coupling::void_fraction::solid_volume(
            &self.world.particles,
            &self.grid,
            dem_node::coupling::void_fraction::VoidFractionMethod::Analytic,
        );
        let vc = self.grid.cell_volume();
        self.void_fraction = solid.iter().map(|s| 1.0 - s / vc).collect();
    }
}

fn var_of(vr: u32) -> &'static Var {
    v::var(vr).unwrap_or(&v::VARIABLES[0])
}

/// Version 2: the state itself (version 1 was a replay log).
const MAGIC: &[u8] = b"PLUNGE-DEM-FMU-STATE-3\n";

/// Cell-centred velocities `[nz][ny][nx][3]` to MAC face values: the mean of the two cells
/// of a face, the one cell's value on a boundary face.
pub fn faces_from_cells(g: &FluidGrid, cells: &[f64]) -> [Vec<f64>; 3] {
    let n = g.n;
    let cell = |i: usize, j: usize, k: usize, a: usize| cells[3 * (i + n[0] * (j + n[1] * k)) + a];
    [0, 1, 2].map(|a| {
        let mut d = n;
        d[a] += 1;
        let mut out = vec![0.0; d[0] * d[1] * d[2]];
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let idx = [i, j, k];
                    let mut lo = idx;
                    let hi = idx;
                    let has_lo = idx[a] > 0;
                    let has_hi = idx[a] < n[a];
                    if has_lo {
                        lo[a] -= 1;
                    }
                    let value = match (has_lo, has_hi) {
                        (true, true) => {
                            0.5 * (cell(lo[0], lo[1], lo[2], a) + cell(hi[0], hi[1], hi[2], a))
                        }
                        (true, false) => cell(lo[0], lo[1], lo[2], a),
                        (false, true) => cell(hi[0], hi[1], hi[2], a),
                        (false, false) => 0.0,
                    };
                    out[i + d[0] * (j + d[1] * k)] = value;
                }
            }
        }
        out
    })
}

/// Face values to cells `[nz][ny][nx][3]`: each face gives half to each of its two cells
/// (all to its one cell on the boundary), so Σ cells = Σ faces: the total is conserved.
pub fn cells_from_faces(g: &FluidGrid, faces: &[Vec<f64>; 3]) -> Vec<f64> {
    let n = g.n;
    let mut out = vec![0.0; 3 * g.cells()];
    for (a, comp) in faces.iter().enumerate() {
        let mut d = n;
        d[a] += 1;
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let x = comp[i + d[0] * (j + d[1] * k)];
                    if x == 0.0 {
                        continue;
                    }
                    let idx = [i, j, k];
                    let has_lo = idx[a] > 0;
                    let has_hi = idx[a] < n[a];
                    let w = if has_lo && has_hi { 0.5 } else { 1.0 };
                    if has_hi {
                        out[3 * (i + n[0] * (j + n[1] * k)) + a] += w * x;
                    }
                    if has_lo {
                        let mut lo = idx;
                        lo[a] -= 1;
                        out[3 * (lo[0] + n[0] * (lo[1] + n[1] * lo[2])) + a] += w * x;
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_cell_conversions_keep_totals_and_uniform_fields() {
        let g = FluidGrid {
            origin: Vec3::zeros(),
            h: Vec3::repeat(0.01),
            n: [3, 2, 4],
        };
        let cells: Vec<f64> = (0..3 * g.cells())
            .map(|c| [0.5, -1.0, 2.0][c % 3])
            .collect();
        let faces = faces_from_cells(&g, &cells);
        assert!(faces[2].iter().all(|&u| u == 2.0));
        let back = cells_from_faces(&g, &faces);
        for (a, comp) in faces.iter().enumerate() {
            let total: f64 = back.iter().skip(a).step_by(3).sum();
            let f: f64 = comp.iter().sum();
            assert!((total - f).abs() < 1e-12);
        }
    }
}

#[cfg(test)]
mod step_tests {
    use super::*;

    /// Speed of a 3 mm glass bead released at rest in still water after `t`: the equation
    /// `(ρ_p + C_m ρ_f) V dv/dt = (ρ_p − ρ_f) V g − F_SN(v)` (Schiller–Naumann drag,
    /// C_m = 0.5, the bead scene's model) by RK4 with 10⁴ steps.
    fn bead_speed_by_ode(t: f64, rho_f: f64, mu: f64) -> f64 {
        let (d, rho_p, c_m, g) = (0.003, 2420.0, 0.5, 9.81);
        let v_p = std::f64::consts::PI / 6.0 * d * d * d;
        let m_eff = (rho_p + c_m * rho_f) * v_p;
        let f = |v: f64| {
            let re = rho_f * v * d / mu;
            let drag = 3.0 * std::f64::consts::PI * mu * d * v * (1.0 + 0.15 * re.powf(0.687));
            ((rho_p - rho_f) * v_p * g - drag) / m_eff
        };
        let (n, mut v) = (10_000, 0.0);
        let h = t / n as f64;
        for _ in 0..n {
            let k1 = f(v);
            let k2 = f(v + 0.5 * h * k1);
            let k3 = f(v + 0.5 * h * k2);
            let k4 = f(v + h * k3);
            v += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        v
    }

    #[test]
    fn a_bead_scene_steps_at_the_speed_of_its_equation_of_motion() {
        let scene = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../launch/scenes/bead_settling.toml"
        );
        let mut m = Model::new(PathBuf::from("/nonexistent"), [8, 8, 40]);
        m.params.scene = scene.to_string();
        m.build().expect("build");
        for k in 0..5 {
            m.do_step(k as f64 * 0.01, 0.01).expect("step");
        }
        // Still water in (the inputs' defaults): after 0.05 s the bead falls at the speed of
        // its equation of motion, within 2 % (the drag lags by one 1e-4 s DEM step).
        let v = -m.scalar(crate::variables::MEAN_VELOCITY_Z).expect("v");
        let expected = bead_speed_by_ode(0.05, m.params.fluid_density, m.params.fluid_viscosity);
        assert!(
            (v / expected - 1.0).abs() < 0.02,
            "speed {v} m/s after 0.05 s, equation of motion {expected}"
        );
    }

    /// The face exchange (the protocol's fields, as the fluid FMU gives them) and the cell
    /// exchange are one model: a uniform upward flow given either way moves the bead in the
    /// same bits, and an unknown `exchange` is refused naming the allowed values.
    #[test]
    fn face_and_cell_inputs_of_one_uniform_flow_step_alike() {
        let scene = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../launch/scenes/bead_settling.toml"
        );
        let run = |exchange: Exchange| {
            let mut m = Model::new(PathBuf::from("/nonexistent"), [8, 8, 40]);
            m.params.scene = scene.to_string();
            m.params.exchange = exchange;
            m.build().expect("build");
            for c in m.fluid_velocity.chunks_mut(3) {
                c[2] = 0.1;
            }
            m.faces_in.velocity[2].fill(0.1);
            for k in 0..10 {
                m.do_step(k as f64 * 0.002, 0.002).expect("step");
            }
            let sim = m.sim.as_ref().expect("built");
            (sim.world.particles.v[0], sim.momentum_source.clone())
        };
        let (cells, faces) = (run(Exchange::Cells), run(Exchange::Faces));
        assert!(cells.0.z < 0.0 && cells.0.z > -0.2, "{:?}", cells.0);
        assert_eq!(cells, faces);
        let e = Exchange::parse("edges").expect_err("refused");
        assert!(e.contains("\"cells\", \"faces\""), "{e}");
    }
}
