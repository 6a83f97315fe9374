//! `fluid-node couple`: the fluid side of a coupled run over Zenoh. The DEM node sets the
//! coupling interval, the number of steps and the scheme in its handshake; this node
//! announces the grid and the fluid properties. A run that stops keeps its snapshots and
//! `exchange.csv`, and tells the peer why.

/// `eprintln!` that does not panic when the launcher's end of the pipe is gone (issue 14:
/// a dead launcher made the nodes exit 101 and lose their last log lines).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}
use fluid_node::checkpoint::FluidCheckpoint;
use fluid_node::coupled::{grid_spec, FluidSide};
use fluid_node::output::{layer_rows, VtrSeries, LAYERS_HEADER};
use fluid_node::scene::CoupledFluidScene;
use fluid_node::solver::FluidSolver;
use plunge_proto::cli::{CheckpointArgs, LinkArgs};
use plunge_proto::msg::{ControlKind, FluidProperties, GridDescription, Handshake, Role};
use plunge_proto::transport::Link;
use plunge_proto::{GridDims, ParticleFields};
use std::io::{Seek, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

type Failure = (u8, String);

/// Run the coupled fluid side of `scene` into `out`.
/// Grids below this many cells run on one thread by default: measured on the 15 x 15 x 25
/// paper grid, two rayon threads took 37.3 s against 22.7 s on one (the same bits; the
/// pool's hand-overs and yields on two cores shared with the DEM node cost more than the
/// split saves), docs/benchmarks.md.
pub const ONE_THREAD_BELOW_CELLS: usize = 32_768;

/// The automatic thread count of `fluid-node couple`: 1 on small grids, 0 (all cores) else
/// (also when the scene cannot be read: the run itself will say why).
pub fn default_threads(scene: &Path) -> usize {
    let cells = std::fs::read_to_string(scene)
        .ok()
        .and_then(|t| CoupledFluidScene::parse(&t, "").ok())
        .map(|s| s.fluid.cells.iter().product::<usize>());
    match cells {
        Some(n) if n < ONE_THREAD_BELOW_CELLS => 1,
        _ => 0,
    }
}

pub fn run(scene: &Path, out: &Path, args: &LinkArgs, ck: &CheckpointArgs) -> Result<(), Failure> {
    let file = scene.display().to_string();
    let text =
        std::fs::read_to_string(scene).map_err(|e| (2, format!("{file}: cannot read: {e}")))?;
    let sc = CoupledFluidScene::parse(&text, &file).map_err(|e| (2, e))?;
    let density = sc.fluid.density;
    let mut cfg = sc.config();
    cfg.dt = None;
    let mut s = FluidSolver::new(cfg).map_err(|e| (2, format!("{file}: {e}")))?;
    let checkpoints = ck.plan(out).map_err(|e| (2, e))?;
    let scene_hash = plunge_proto::checkpoint::scene_hash(&text);
    let restart = match &ck.restart {
        Some(path) => {
            let (info, state) = FluidCheckpoint::load(path, scene_hash).map_err(|e| (2, e))?;
            Some((info.step, state))
        }
        None => None,
    };
    let first_step = restart.as_ref().map_or(0, |r| r.0);
    let link_cfg = args.config(Role::Fluid, Role::Dem).map_err(|e| (2, e))?;
    std::fs::create_dir_all(out).map_err(|e| (1, format!("{}: {e}", out.display())))?;

    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        say!("warning: cannot catch Ctrl-C: {e}");
    }

    say!(
        "fluid-node: run {:?}, grid {:?} cells, waiting for the DEM node",
        link_cfg.run_id,
        s.cfg.grid.n
    );
    let mut link = Link::open(link_cfg).map_err(|e| (3, e.to_string()))?;
    // The prost messages are made here, at the binary's edge (issue 12).
    let grid = GridDescription::from(&grid_spec(&s));
    let grid_id = grid.grid_id;
    let dims = GridDims(s.cfg.grid.n);
    let theirs = link
        .handshake(Handshake {
            software: format!("plunge fluid-node {}", env!("CARGO_PKG_VERSION")),
            capabilities: vec!["void_fraction_rate".into()],
            grid: Some(grid),
            fluid: Some(FluidProperties {
                density,
                kinematic_viscosity: s.cfg.viscosity,
                gravity: vec![],
            }),
            first_step,
            ..Default::default()
        })
        .map_err(|e| (3, e.to_string()))?;
    let refuse = |link: &Link, why: String| -> Failure {
        let _ = link.send_control(ControlKind::ControlError, 0, &why);
        (3, format!("handshake refused: {why}"))
    };
    let interval = theirs.dt;
    if !(interval.is_finite() && interval > 0.0) || theirs.steps == 0 {
        return Err(refuse(
            &link,
            format!(
                "the DEM node asks for {} steps of {interval} s; need ≥ 1 step of > 0 s",
                theirs.steps
            ),
        ));
    }
    // An interval the grid cannot step in MAX_SUBSTEPS steps even at rest (its diffusion
    // limit) is refused here, naming the numbers, rather than failing at step 0.
    let needed = interval / s.diffusion_limit();
    if needed > f64::from(fluid_node::coupled::MAX_SUBSTEPS) {
        return Err(refuse(
            &link,
            format!(
                "the DEM node asks for a coupling interval of {interval:e} s; this grid's diffusion limit of {:.3e} s needs {needed:.3e} fluid steps for it, more than {}",
                s.diffusion_limit(),
                fluid_node::coupled::MAX_SUBSTEPS
            ),
        ));
    }
    let parallel = match theirs.scheme.as_str() {
        "serial" | "" => false,
        "parallel" => true,
        other => {
            return Err(refuse(
                &link,
                format!("unknown scheme {other:?}; allowed: \"serial\", \"parallel\""),
            ))
        }
    };
    let run_id = link.run_id().to_string();
    // The DEM's frames are checked and decoded as they arrive, on Zenoh's thread (decision
    // 89): in the parallel scheme they are there before this node asks.
    {
        let run_id = run_id.clone();
        link.decode_on_arrival(move |b| ParticleFields::decode(b, &run_id, grid_id, dims))
            .map_err(|e| (1, e.to_string()))?;
    }

    let io = |e: std::io::Error| (1, format!("{}: {e}", out.display()));
    let snapshot = sc
        .fluid
        .snapshot_interval
        .unwrap_or(interval * theirs.steps as f64 / 20.0);
    let (mut series, mut layers, mut log, mut next_snapshot, mut substeps_total, mut most_substeps) =
        match restart {
            Some((_, state)) => {
                s.restore(state.solver)
                    .map_err(|e| (2, format!("checkpoint: {e}")))?;
                (
                    VtrSeries::resume(out, state.snapshots).map_err(io)?,
                    plunge_proto::checkpoint::reopen_at(&out.join("layers.csv"), state.layers_len)
                        .map_err(io)?,
                    plunge_proto::checkpoint::reopen_at(
                        &out.join("exchange.csv"),
                        state.exchange_len,
                    )
                    .map_err(io)?,
                    state.next_snapshot,
                    state.substeps_total,
                    state.most_substeps,
                )
            }
            None => {
                let mut series = VtrSeries::new(out);
                series.write(&s).map_err(io)?;
                let mut layers = std::fs::File::create(out.join("layers.csv")).map_err(io)?;
                writeln!(layers, "{}", LAYERS_HEADER).map_err(io)?;
                layers
                    .write_all(layer_rows(&s, density).as_bytes())
                    .map_err(io)?;
                let mut log = std::fs::File::create(out.join("exchange.csv")).map_err(io)?;
                writeln!(
                    log,
                    "step,t,fluid_substeps,pressure_iterations,max_continuity_error,ledger_momentum_imbalance,ledger_volume_imbalance,kinetic_energy,max_speed"
                )
                .map_err(io)?;
                (series, layers, log, snapshot, 0u64, 0u32)
            }
        };
    let checkpoints =
        checkpoints.map(|(dir, t)| (dir, plunge_proto::checkpoint::period(t, interval)));
    let start = Instant::now();
    let mut side = FluidSide {
        solver: s,
        density,
        interval,
        ramp: sc.fluid.inflow_ramp.clone(),
    };

    // Wall time of the node's work outside the solver's stages, per part.
    let mut rest = RestTimes::default();
    let result = (|| -> Result<(), Failure> {
        for k in first_step..theirs.steps {
            if stop.load(Ordering::Relaxed) {
                return Err((130, "interrupted".into()));
            }
            if parallel {
                let t = Instant::now();
                let frame = side.frame(k);
                rest.frames += t.elapsed();
                // The DEM's frame of this step is (usually) here: take it while ours is
                // encoded, sealed and put on the link's thread.
                let run_id = run_id.clone();
                link.send_behind(move || frame.encode(&run_id, grid_id))
                    .map_err(|e| (1, e.to_string()))?;
            }
            let p = link
                .recv_decoded::<Result<ParticleFields, plunge_proto::FrameError>>()
                .map_err(|e| (1, e.to_string()))?
                .map_err(|e| (1, format!("bad frame from the DEM node: {e}")))?;
            if p.step != k {
                return Err((
                    1,
                    format!(
                        "bad frame from the DEM node: step {} where step {k} was due",
                        p.step
                    ),
                ));
            }
            let (dm, dv) = p.ledger.imbalance();
            let t = Instant::now();
            let stages = side.solver.timings.total();
            let m = side.take(p).map_err(|e| (1, e.to_string()))?;
            rest.setup += t
                .elapsed()
                .saturating_sub(side.solver.timings.total() - stages);
            let s = &side.solver;
            substeps_total += u64::from(m);
            if m > most_substeps {
                if k > 0 {
                    let (speed, at) = s.fastest_face();
                    say!(
                        "fluid-node: step {k} (t = {:.4} s) took {m} fluid sub-steps (was at most {most_substeps}): \
                         the water reached {speed:.3} m/s at ({:.3}, {:.3}, {:.3}) m",
                        s.time, at[0], at[1], at[2]
                    );
                }
                most_substeps = m;
            }
            if !parallel {
                let t = Instant::now();
                let frame = side.frame(k).encode(&run_id, grid_id);
                rest.frames += t.elapsed();
                link.send_frame(frame).map_err(|e| (1, e.to_string()))?;
            }
            let t = Instant::now();
            let umax =
                s.u.iter()
                    .flat_map(|c| c.iter())
                    .fold(0.0f64, |a, x| a.max(x.abs()));
            writeln!(
                log,
                "{k},{:.9e},{m},{},{:.3e},{:.3e},{:.3e},{:.9e},{:.6e}",
                s.time,
                s.last_pressure.iterations,
                s.max_continuity_error(),
                dm,
                dv,
                s.kinetic_energy(),
                umax
            )
            .map_err(io)?;
            rest.diagnostics += t.elapsed();
            let t = Instant::now();
            if s.time >= next_snapshot - 1e-12 {
                series.write(s).map_err(io)?;
                layers
                    .write_all(layer_rows(s, density).as_bytes())
                    .map_err(io)?;
                next_snapshot += snapshot;
            }
            if let Some((dir, n)) = &checkpoints {
                let next = k + 1;
                if next % n == 0 && next < theirs.steps {
                    let state = FluidCheckpoint {
                        solver: s.state(),
                        next_snapshot,
                        substeps_total,
                        most_substeps,
                        snapshots: series.entries().to_vec(),
                        layers_len: file_len(&mut layers).map_err(io)?,
                        exchange_len: file_len(&mut log).map_err(io)?,
                    };
                    let path = plunge_proto::checkpoint::step_dir(dir, next)
                        .join(plunge_proto::checkpoint::Kind::Fluid.file_name());
                    state.save(&path, next, scene_hash).map_err(|e| (1, e))?;
                }
            }
            rest.outputs += t.elapsed();
        }
        Ok(())
    })();
    let _ = log.flush();
    let wall = start.elapsed().as_secs_f64();
    let st = link.stats;
    let s = &side.solver;
    say!(
        "fluid-node: {} coupling steps ({substeps_total} fluid steps) to t = {:.4} s in {wall:.2} s wall; \
         waiting for the DEM {:.2} s (unpacking and decoding its frames {:.3} s; checked and decoded on arrival {:.3} s), in put {:.3} s (in the background {:.3} s); max continuity error {:.2e} 1/s",
        st.frames_received,
        s.time,
        st.wait.as_secs_f64(),
        st.unpack.as_secs_f64(),
        st.on_arrival.as_secs_f64(),
        st.send.as_secs_f64(),
        st.behind.as_secs_f64(),
        s.max_continuity_error()
    );
    say!("fluid-node: stages: {}", s.timings.summary());
    say!("fluid-node: besides the stages: {}", rest.summary());
    match result {
        Ok(()) => {
            let _ = link.finish(theirs.steps, Duration::from_secs(2));
            Ok(())
        }
        Err((code, msg)) => {
            let _ = link.send_control(
                ControlKind::ControlError,
                0,
                &format!("the fluid node stopped: {msg}"),
            );
            let _ = link.close();
            Err((
                code,
                format!(
                    "{msg} (snapshots up to this point are in {})",
                    out.display()
                ),
            ))
        }
    }
}

/// Wall time of `fluid-node couple` outside the solver's stages, summed over the run.
#[derive(Debug, Default)]
struct RestTimes {
    /// Making the velocity frames (with ∇p′), and encoding them in the serial scheme (the
    /// particle frames are decoded on arrival, `Link::decode_on_arrival`).
    frames: Duration,
    /// Loading a particle frame and the step set-up: ε checked, the pressure operator
    /// rebuilt, the stable step planned.
    setup: Duration,
    /// The per-step row of exchange.csv (continuity error, kinetic energy, top speed).
    diagnostics: Duration,
    /// Snapshots, layer profiles and checkpoints.
    outputs: Duration,
}

impl RestTimes {
    fn summary(&self) -> String {
        format!(
            "frames {:.2} s, set-up {:.2} s, diagnostics {:.2} s, outputs {:.2} s",
            self.frames.as_secs_f64(),
            self.setup.as_secs_f64(),
            self.diagnostics.as_secs_f64(),
            self.outputs.as_secs_f64()
        )
    }
}

/// Flush `f` and return its length.
fn file_len(f: &mut std::fs::File) -> std::io::Result<u64> {
    f.flush()?;
    f.stream_position()
}
