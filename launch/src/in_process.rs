//! Both nodes in one process: the fluid side of a coupling step called directly behind the
//! DEM node's `FluidPort`, with the same code the `fluid-node couple` loop runs (serial
//! scheme). Used to measure what the transport costs and to check that a run over Zenoh
//! gives the same bits.
use dem_node::coupling::port::{FluidPort, FluidSetup, PortError};
use dem_node::coupling::FluidGrid;
use dem_node::drag::FluidProps;
use dem_node::run::{run_coupled, RunError, RunOptions, RunSummary};
use dem_node::scene::LoadedScene;
use dem_node::Vec3;
use fluid_node::coupled::{grid_spec, FluidSide};
use fluid_node::scene::CoupledFluidScene;
use fluid_node::solver::FluidSolver;
use plunge_proto::{FluidFields, ParticleFields};
use std::path::Path;

/// The fluid side as a [`FluidPort`] (serial scheme).
pub struct InProcessFluid(pub FluidSide);

impl FluidPort for InProcessFluid {
    fn exchange(&mut self, out: ParticleFields) -> Result<FluidFields, PortError> {
        let k = out.step;
        self.0.take(out).map_err(|e| PortError(e.to_string()))?;
        Ok(self.0.frame(k))
    }
    fn finish(&mut self, _: u64) -> Result<(), PortError> {
        Ok(())
    }
    fn abort(&mut self, _: &str) {}
}

/// Run a coupled scene with both sides in this process, outputs of the DEM side in `out`.
pub fn run_in_process(scene: &Path, out: &Path) -> Result<RunSummary, String> {
    let loaded = LoadedScene::load(scene).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(scene)
        .map_err(|e| format!("{}: cannot read: {e}", scene.display()))?;
    let fluid = CoupledFluidScene::parse(&text, &scene.display().to_string())?;
    let substeps = loaded
        .scene
        .coupling
        .as_ref()
        .map(|c| c.substeps)
        .ok_or_else(|| format!("{}: no [coupling] table", scene.display()))?;
    let mut cfg = fluid.config();
    cfg.dt = None;
    let solver = FluidSolver::new(cfg).map_err(|e| e.to_string())?;
    let g = grid_spec(&solver);
    let setup = FluidSetup {
        grid: FluidGrid {
            origin: Vec3::from(g.origin),
            h: Vec3::from(g.spacing),
            n: g.cells,
        },
        grid_id: g.grid_id(),
        fluid: FluidProps {
            density: fluid.fluid.density,
            viscosity: fluid.fluid.viscosity * fluid.fluid.density,
        },
    };
    let dt = loaded.build().map_err(|e| e.to_string())?.1.step.dt;
    let mut port = InProcessFluid(FluidSide {
        solver,
        density: fluid.fluid.density,
        interval: dem_node::coupling::plan::coupling_interval(dt, substeps),
        ramp: fluid.fluid.inflow_ramp.clone(),
    });
    run_coupled(&loaded, &RunOptions::new(out), &mut port, setup)
        .map_err(|e: RunError| e.to_string())
}
