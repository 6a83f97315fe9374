//! The coupling port over Zenoh (the node binary's edge; the solver core never sees it):
//! opens the [`Link`], shakes hands with the fluid node, converts the handshake into a
//! [`FluidSetup`] and refuses a grid that differs from the one the scene describes.
use crate::coupling::port::{FluidPort, FluidSetup, PortError};
use crate::coupling::spec::CouplingSpec;
use crate::coupling::FluidGrid;
use crate::drag::FluidProps;
use crate::Vec3;
use plunge_proto::msg::{ControlKind, Handshake};
use plunge_proto::transport::{Link, LinkConfig};
use plunge_proto::{FluidFields, FrameError, GridDims, ParticleFields};
use std::time::Duration;

/// The particle side's Zenoh port.
pub struct ZenohFluidPort {
    link: Link,
    grid_id: u64,
    run_id: String,
    /// The coupling interval of the handshake (s).
    interval: f64,
    /// Coupling steps of the run.
    steps: u64,
    /// This node's own work on the frames: encoding ours (the fluid's are decoded on
    /// arrival, `Link::decode_on_arrival`).
    codec: Codec,
    /// Put our frames in the background (the parallel scheme: the fluid's frame of the
    /// step is ready, so this node unpacks it while its own is sealed and put).
    behind: bool,
}

/// Wall time of this node's own work on the frames, and when the first exchange began.
#[derive(Debug, Default)]
struct Codec {
    encode: Duration,
    first: Option<std::time::Instant>,
}

/// What this node announces in its handshake.
#[derive(Debug, Clone)]
pub struct DemAnnouncement {
    /// Coupling interval (s).
    pub interval: f64,
    /// Coupling steps in the run.
    pub steps: u64,
    /// The coupling step the run starts at (0, or the step of the checkpoint it resumes).
    pub first_step: u64,
    /// The scene's `[coupling]` table.
    pub spec: CouplingSpec,
    /// The grid the scene expects (refuse another), if it says.
    pub expected_grid: Option<FluidGrid>,
}

fn e<E: std::fmt::Display>(x: E) -> PortError {
    PortError(x.to_string())
}

/// Compare the announced grid with the expected one; the message says what differs.
pub fn grid_difference(expected: &FluidGrid, got: &FluidGrid) -> Option<String> {
    if expected.n != got.n {
        return Some(format!(
            "the fluid node's grid has {:?} cells, the scene expects {:?}",
            got.n, expected.n
        ));
    }
    let close = |a: Vec3, b: Vec3, scale: f64| (a - b).amax() <= 1e-9 * scale.max(1e-30);
    if !close(expected.h, got.h, expected.h.amax()) {
        return Some(format!(
            "the fluid node's cells are {:?} m, the scene expects {:?} m",
            got.h.as_slice(),
            expected.h.as_slice()
        ));
    }
    if !close(expected.origin, got.origin, expected.h.amax()) {
        return Some(format!(
            "the fluid node's grid starts at {:?} m, the scene expects {:?} m",
            got.origin.as_slice(),
            expected.origin.as_slice()
        ));
    }
    None
}

impl ZenohFluidPort {
    /// Open the link, exchange handshakes and return the port and what the fluid announced.
    pub fn connect(cfg: LinkConfig, me: &DemAnnouncement) -> Result<(Self, FluidSetup), PortError> {
        let run_id = cfg.run_id.clone();
        let mut link = Link::open(cfg).map_err(e)?;
        let theirs = link
            .handshake(Handshake {
                software: format!("plunge dem-node {}", env!("CARGO_PKG_VERSION")),
                capabilities: vec!["implicit_drag".into(), "drag_impulse_ledger".into()],
                dt: me.interval,
                steps: me.steps,
                scheme: me.spec.scheme.name().into(),
                substeps: me.spec.substeps,
                first_step: me.first_step,
                ..Default::default()
            })
            .map_err(e)?;
        let refuse = |link: &Link, why: String| {
            let _ = link.send_control(ControlKind::ControlError, 0, &why);
            PortError(format!("handshake refused: {why}"))
        };
        let Some(g) = theirs.grid.as_ref() else {
            return Err(refuse(&link, "the fluid node sent no grid".into()));
        };
        let dims = GridDims::checked(g).map_err(|w| refuse(&link, w))?;
        let grid = FluidGrid {
            origin: Vec3::new(g.origin[0], g.origin[1], g.origin[2]),
            h: Vec3::new(g.spacing[0], g.spacing[1], g.spacing[2]),
            n: dims.0,
        };
        if let Some(exp) = &me.expected_grid {
            if let Some(why) = grid_difference(exp, &grid) {
                return Err(refuse(&link, why));
            }
        }
        let Some(props) = theirs.fluid.as_ref() else {
            return Err(refuse(
                &link,
                "the fluid node sent no fluid properties".into(),
            ));
        };
        if !props.gravity.is_empty()
            && (props.gravity.len() != 3 || props.gravity.iter().any(|g| !g.is_finite()))
        {
            return Err(refuse(
                &link,
                format!(
                    "fluid gravity {:?}: informative, but when given 3 finite values (m/s²)",
                    props.gravity
                ),
            ));
        }
        if !(props.density.is_finite()
            && props.density > 0.0
            && props.kinematic_viscosity.is_finite()
            && props.kinematic_viscosity > 0.0)
        {
            return Err(refuse(
                &link,
                format!(
                    "fluid density {} and viscosity {} must be > 0",
                    props.density, props.kinematic_viscosity
                ),
            ));
        }
        let setup = FluidSetup {
            grid,
            grid_id: g.grid_id,
            fluid: FluidProps {
                density: props.density,
                viscosity: props.kinematic_viscosity * props.density,
            },
        };
        // The fluid's frames are checked and decoded as they arrive, on Zenoh's thread
        // (decision 89): in the parallel scheme they are there before this node asks.
        let (id, grid_id) = (run_id.clone(), g.grid_id);
        link.decode_on_arrival(move |b| FluidFields::decode(b, &id, grid_id, dims))
            .map_err(e)?;
        Ok((
            ZenohFluidPort {
                link,
                grid_id: g.grid_id,
                run_id,
                interval: me.interval,
                steps: me.steps,
                codec: Codec::default(),
                behind: me.spec.scheme == crate::coupling::spec::Scheme::Parallel,
            },
            setup,
        ))
    }
}

impl FluidPort for ZenohFluidPort {
    fn exchange(&mut self, out: ParticleFields) -> Result<FluidFields, PortError> {
        let t = std::time::Instant::now();
        self.codec.first.get_or_insert(t);
        let step = out.step;
        if self.behind {
            let (run_id, grid_id) = (self.run_id.clone(), self.grid_id);
            self.link
                .send_behind(move || out.encode(&run_id, grid_id))
                .map_err(e)?;
        } else {
            let frame = out.encode(&self.run_id, self.grid_id);
            self.codec.encode += t.elapsed();
            self.link.send_frame(frame).map_err(e)?;
        }
        let f = self
            .link
            .recv_decoded::<Result<FluidFields, FrameError>>()
            .map_err(e)?;
        let refuse = |why: String| {
            let why = format!("bad frame from the fluid node: {why}");
            let _ = self
                .link
                .send_control(ControlKind::ControlError, step, &why);
            PortError(why)
        };
        let f = f.map_err(|x| refuse(x.to_string()))?;
        // The fluid's frame k answers ours of step k, in either scheme.
        if f.step != step {
            return Err(refuse(format!("step {} where step {step} was due", f.step)));
        }
        // The fluid adopts the handshake's interval: its frames carry it exactly, and the
        // time of their state, which lies within the run (docs/protocol.md, "Fields").
        if f.dt != self.interval {
            return Err(refuse(format!(
                "step {} has dt {} s, the handshake's interval is {} s",
                f.step, f.dt, self.interval
            )));
        }
        let end = self.interval * (self.steps as f64 + 1.0) * (1.0 + 1e-9);
        if !(f.time >= 0.0 && f.time <= end) {
            return Err(refuse(format!(
                "step {} has time {} s, outside [0, {end} s] (the run and one interval)",
                f.step, f.time
            )));
        }
        Ok(f)
    }

    fn finish(&mut self, steps: u64) -> Result<(), PortError> {
        self.link
            .send_control(ControlKind::ControlStop, steps, "finished")
            .map_err(e)
    }

    fn abort(&mut self, reason: &str) {
        let _ = self.link.send_control(ControlKind::ControlError, 0, reason);
    }

    fn report(&self) -> String {
        let s = &self.link.stats;
        let c = &self.codec;
        // This node's own work on the frames; the rest of `wait` is idle (the fluid still
        // computing, or the frame on its way).
        let own = c.encode + s.send + s.unpack;
        let idle = s.wait.saturating_sub(s.unpack);
        let span = c.first.map_or(0.0, |t| t.elapsed().as_secs_f64());
        let pct = |d: Duration| 100.0 * d.as_secs_f64() / span.max(1e-9);
        format!(
            "exchange: {} frames out ({:.3} MB), {} in ({:.3} MB); time in put {:.3} s, waiting for the fluid {:.3} s\n\
             frames on this node: encoding {:.3} s, put {:.3} s, unpacking and decoding {:.3} s: \
             {:.3} s, {:.1} % of the {span:.2} s since the first exchange; idle for the fluid {:.3} s ({:.1} %); \
             encoding, sealing and putting in the background {:.3} s; checking and decoding on arrival {:.3} s",
            s.frames_sent,
            s.bytes_sent as f64 / 1e6,
            s.frames_received,
            s.bytes_received as f64 / 1e6,
            s.send.as_secs_f64(),
            s.wait.as_secs_f64(),
            c.encode.as_secs_f64(),
            s.send.as_secs_f64(),
            s.unpack.as_secs_f64(),
            own.as_secs_f64(),
            pct(own),
            idle.as_secs_f64(),
            pct(idle),
            s.behind.as_secs_f64(),
            s.on_arrival.as_secs_f64(),
        )
    }
}

/// Give the peer up to `grace` to answer our STOP (so our last frame is read), then close.
pub fn close_after(port: ZenohFluidPort, grace: Duration) {
    port.link.linger(grace);
    let _ = port.link.close();
}
