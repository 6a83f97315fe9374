//! A fluid participant with two planted defects, the known-bad fixture of the conformance
//! suite (issue 16 item 3): `plunge protocol conform --role fluid --command
//! "plunge-broken-fluid SCENE --run-id {run_id} --connect {endpoint}"` must fail exactly
//! the rules these defects break, and pass every other one.
//!
//! It is the fluid node's coupling loop (the real solver, the real [`Link`]) except that
//! 1. it re-stamps each DEM frame's checksum before decoding it, so a frame whose content
//!    does not match its checksum is taken (breaks rules `frame.checksum`, `frame.header`
//!    and `frame.ledger`), and
//! 2. it never compares the frame's step with the one due (breaks `frame.step-skip` and
//!    `frame.duplicate`).
//!
//! Not a product: it exists so that the suite is shown to catch what it claims to.
use clap::Parser;
use fluid_node::coupled::{grid_spec, FluidSide};
use fluid_node::scene::CoupledFluidScene;
use fluid_node::solver::FluidSolver;
use plunge_proto::cli::LinkArgs;
use plunge_proto::frame::checksum;
use plunge_proto::msg::{
    ControlKind, FieldFrame, FluidProperties, GridDescription, Handshake, Role,
};
use plunge_proto::transport::Link;
use plunge_proto::{GridDims, ParticleFields};
use prost::Message;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(about = "A fluid participant with planted defects (conformance-suite fixture)")]
struct Args {
    /// Coupled scene whose [fluid] table gives the grid.
    scene: PathBuf,
    #[command(flatten)]
    link: LinkArgs,
}

/// Defect 1: make the checksum match whatever the frame carries.
fn restamp(bytes: Vec<u8>) -> Vec<u8> {
    match FieldFrame::decode(bytes.as_slice()) {
        Ok(mut f) => {
            f.checksum = checksum(&f);
            f.encode_to_vec()
        }
        Err(_) => bytes,
    }
}

fn run(a: &Args) -> Result<(), (u8, String)> {
    let file = a.scene.display().to_string();
    let text = std::fs::read_to_string(&a.scene).map_err(|e| (2, format!("{file}: {e}")))?;
    let sc = CoupledFluidScene::parse(&text, &file).map_err(|e| (2, e))?;
    let mut cfg = sc.config();
    cfg.dt = None;
    let s = FluidSolver::new(cfg).map_err(|e| (2, e.to_string()))?;
    let link_cfg = a.link.config(Role::Fluid, Role::Dem).map_err(|e| (2, e))?;
    let mut link = Link::open(link_cfg).map_err(|e| (3, e.to_string()))?;
    let grid = GridDescription::from(&grid_spec(&s));
    let grid_id = grid.grid_id;
    let dims = GridDims(s.cfg.grid.n);
    let theirs = link
        .handshake(Handshake {
            software: "plunge-broken-fluid (a conformance fixture)".into(),
            grid: Some(grid),
            fluid: Some(FluidProperties {
                density: sc.fluid.density,
                kinematic_viscosity: s.cfg.viscosity,
                gravity: vec![],
            }),
            ..Default::default()
        })
        .map_err(|e| (3, e.to_string()))?;
    let refuse = |why: String| {
        let _ = link.send_control(ControlKind::ControlError, 0, &why);
        (3, why)
    };
    if !(theirs.dt.is_finite() && theirs.dt > 0.0) || theirs.steps == 0 {
        return Err(refuse(format!(
            "the DEM node asks for {} steps of {} s",
            theirs.steps, theirs.dt
        )));
    }
    let parallel = match theirs.scheme.as_str() {
        "serial" | "" => false,
        "parallel" => true,
        other => return Err(refuse(format!("unknown scheme {other:?}"))),
    };
    let run_id = link.run_id().to_string();
    let mut side = FluidSide {
        solver: s,
        density: sc.fluid.density,
        interval: theirs.dt,
        ramp: None,
    };
    let result = (|| -> Result<(), (u8, String)> {
        for k in 0..theirs.steps {
            if parallel {
                link.send_frame(side.frame(k).encode(&run_id, grid_id))
                    .map_err(|e| (1, e.to_string()))?;
            }
            let bytes = restamp(link.recv_frame().map_err(|e| (1, e.to_string()))?);
            let p = ParticleFields::decode(bytes, &run_id, grid_id, dims)
                .map_err(|e| (1, format!("bad frame from the DEM node: {e}")))?;
            // Defect 2: p.step is not compared with k.
            side.take(p).map_err(|e| (1, e.to_string()))?;
            if !parallel {
                link.send_frame(side.frame(k).encode(&run_id, grid_id))
                    .map_err(|e| (1, e.to_string()))?;
            }
        }
        Ok(())
    })();
    match result {
        Ok(()) => {
            let _ = link.finish(theirs.steps, Duration::from_secs(2));
            Ok(())
        }
        Err((code, msg)) => {
            let _ = link.send_control(ControlKind::ControlError, 0, &msg);
            let _ = link.close();
            Err((code, msg))
        }
    }
}

fn main() -> ExitCode {
    let a = Args::parse();
    match run(&a) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, msg)) => {
            eprintln!("plunge-broken-fluid: {msg}");
            ExitCode::from(code)
        }
    }
}
