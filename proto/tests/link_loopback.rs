//! Two `Link`s of one run over real Zenoh on loopback (two sessions in one process):
//! handshake, dummy participants exchanging analytic fields with a balanced ledger, a
//! vanished peer noticed within 3 s, and no peer at all ending in a timeout.
use plunge_proto::msg::{Handshake, Role};
use plunge_proto::transport::{Endpoints, Link, LinkConfig, LinkError};
use plunge_proto::{FluidFields, GridDims, LedgerValues, ParticleFields};
use std::time::{Duration, Instant};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

/// The DEM side's link of a run of `steps` coupling steps, its handshake done.
fn dem_link(cfg: LinkConfig, steps: u64) -> Link {
    let mut link = Link::open(cfg).expect("dem link");
    link.handshake(Handshake {
        steps,
        ..Default::default()
    })
    .expect("handshake");
    link
}

fn pair(run: &str) -> (LinkConfig, LinkConfig) {
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let fluid = LinkConfig::new(
        run,
        Role::Fluid,
        Role::Dem,
        Endpoints {
            listen: vec![ep.clone()],
            connect: vec![],
        },
    );
    let dem = LinkConfig::new(
        run,
        Role::Dem,
        Role::Fluid,
        Endpoints {
            listen: vec![],
            connect: vec![ep],
        },
    );
    (fluid, dem)
}

/// Analytic particle fields of step k on a grid of cell volume `vc`: a solid volume
/// V_k = 1e-9 (1 + k/10) m³ spread over the cells with weights 1 + sin(c), a total drag
/// F_k = (sin k, cos k, −1 − k/100) mN spread uniformly over each axis' faces, and the
/// ledger that says so.
fn analytic(k: u64, dims: GridDims, vc: f64) -> ParticleFields {
    let kf = k as f64;
    let w: Vec<f64> = (0..dims.cells()).map(|c| 1.0 + (c as f64).sin()).collect();
    let wsum: f64 = w.iter().sum();
    let v_solid = 1e-9 * (1.0 + kf / 10.0);
    let eps: Vec<f64> = w.iter().map(|w| 1.0 - v_solid * w / wsum / vc).collect();
    let drag = [1e-3 * kf.sin(), 1e-3 * kf.cos(), -1e-3 * (1.0 + kf / 100.0)];
    let source = [0, 1, 2].map(|a| vec![-drag[a] / vc / dims.faces(a) as f64; dims.faces(a)]);
    let given = [0, 1, 2].map(|a| source[a].iter().sum::<f64>() * vc);
    ParticleFields {
        step: k,
        time: kf * 1e-3,
        dt: 1e-3,
        void_fraction_rate: vec![0.0; dims.cells()],
        void_fraction: eps,
        momentum_source: source,
        drag_coefficient: None,
        ledger: LedgerValues {
            drag_on_particles: drag,
            source_to_fluid: given,
            particle_volume: v_solid,
            solid_volume_from_eps: 0.0, // filled in below from the field itself
            drag_magnitude: drag.map(f64::abs),
        },
    }
}

#[test]
fn dummy_participants_exchange_analytic_fields_and_the_ledger_balances() {
    // No physics: a "DEM" and a "fluid" participant over the real transport and the serial
    // scheme. The fluid side recomputes the ledger from the fields it received.
    let (fc, dc) = pair("link-test-a");
    let dims = GridDims([4, 3, 5]);
    let vc = 1e-6;
    let fluid = std::thread::spawn(move || -> Result<(f64, f64), LinkError> {
        let mut link = Link::open(fc)?;
        let hs = link.handshake(Handshake {
            software: "fluid test".into(),
            ..Default::default()
        })?;
        assert_eq!(hs.steps, 50);
        let (mut worst_momentum, mut worst_volume) = (0.0f64, 0.0f64);
        for k in 0..hs.steps {
            let p = ParticleFields::decode(link.recv_frame()?, "link-test-a", 1, dims)
                .expect("valid frame");
            assert_eq!(p.step, k);
            let expected = analytic(k, dims, vc);
            assert_eq!(
                p.momentum_source, expected.momentum_source,
                "bits in transit"
            );
            let (dm, dv) = p.ledger.imbalance();
            worst_momentum = worst_momentum.max(dm);
            worst_volume = worst_volume.max(dv);
            // Independently, from the fields: Σ (1 − ε) V and Σ source · V.
            let solid: f64 = p.void_fraction.iter().map(|e| (1.0 - e) * vc).sum();
            assert!((solid / p.ledger.particle_volume - 1.0).abs() < 1e-12);
            for a in 0..3 {
                let got: f64 = p.momentum_source[a].iter().sum::<f64>() * vc;
                assert!(
                    (got + p.ledger.drag_on_particles[a]).abs() < 1e-15,
                    "axis {a}"
                );
            }
            let reply = FluidFields {
                step: k,
                velocity: [0, 1, 2].map(|a| vec![k as f64; dims.faces(a)]),
                ..Default::default()
            };
            link.send_frame(reply.encode("link-test-a", 1))?;
        }
        link.finish(hs.steps, Duration::from_secs(2))?;
        Ok((worst_momentum, worst_volume))
    });
    let mut link = Link::open(dc).expect("dem link");
    let hs = link
        .handshake(Handshake {
            steps: 50,
            ..Default::default()
        })
        .expect("handshake");
    assert_eq!(hs.software, "fluid test");
    for k in 0..50u64 {
        let mut p = analytic(k, dims, vc);
        p.ledger.solid_volume_from_eps = p.void_fraction.iter().map(|e| (1.0 - e) * vc).sum();
        link.send_frame(p.encode("link-test-a", 1)).expect("send");
        let f = FluidFields::decode(link.recv_frame().expect("recv"), "link-test-a", 1, dims)
            .expect("valid reply");
        assert_eq!(f.step, k);
        assert!(f.velocity[2].iter().all(|&u| u == k as f64));
    }
    assert_eq!(link.stats.frames_sent, 50);
    link.finish(50, Duration::from_secs(2)).expect("finish");
    let (dm, dv) = fluid.join().expect("fluid thread").expect("fluid link");
    // Round-off: 60 faces per axis summed, 60 cells summed.
    assert!(dm < 1e-13, "momentum imbalance {dm}");
    assert!(dv < 1e-12, "volume imbalance {dv}");
}

#[test]
fn a_peer_that_goes_away_is_noticed_within_three_seconds() {
    let (fc, dc) = pair("link-test-b");
    let fluid = std::thread::spawn(move || {
        let mut link = Link::open(fc).expect("fluid link");
        link.handshake(Handshake::default()).expect("handshake");
        // Leave without a word: the session closes, the token is withdrawn.
        link.close().expect("close");
    });
    let mut link = Link::open(dc).expect("dem link");
    link.handshake(Handshake::default()).expect("handshake");
    fluid.join().expect("fluid thread");
    let t = Instant::now();
    let e = link.recv_frame().expect_err("no frame can come");
    assert!(matches!(e, LinkError::PeerGone { .. }), "{e}");
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    assert!(e.to_string().contains("fluid node is gone"), "{e}");
}

#[test]
fn nobody_there_is_an_error_after_the_peer_timeout() {
    let (_, mut dc) = pair("link-test-c");
    dc.peer_timeout = Duration::from_millis(500);
    let t = Instant::now();
    let e = Link::open(dc).err().expect("no peer");
    assert!(matches!(e, LinkError::NoPeer { .. }), "{e}");
    assert!(t.elapsed() < Duration::from_secs(3));
}

/// Protocol 0.4's WAITING heartbeat must not take a slow peer for a lost frame. Parallel
/// order (each side sends its frame k, then takes the other's), a DEM side that computes
/// 2.4 leases between frames and a fluid side that is quick: the fluid side waits and sends
/// WAITING while the DEM side computes, so those heartbeats queue up unread (the DEM side's
/// next frame is always there before it looks); the last step is slow on the fluid side, so
/// the DEM side finally waits with them queued. All of them are stale and the run
/// completes. (When a WAITING was judged by the age of the frame it names, not of our
/// last one, this run stopped at step 5: "this node's frame 2, sent 3.6 s ago, … lost".)
#[test]
fn slow_steps_past_the_lease_are_not_taken_for_lost_frames() {
    let (mut fc, mut dc) = pair("link-test-slow");
    fc.lease_ms = 500;
    dc.lease_ms = 500;
    let slow = Duration::from_millis(1200);
    const STEPS: u64 = 6;
    let fluid = std::thread::spawn(move || -> Result<u64, LinkError> {
        let mut link = Link::open(fc)?;
        link.handshake(Handshake::default())?;
        for k in 0..STEPS {
            if k == STEPS - 1 {
                std::thread::sleep(slow);
            }
            link.send_frame(format!("fluid {k}").into_bytes())?;
            assert_eq!(link.recv_frame()?, format!("dem {k}").into_bytes());
        }
        let n = link.stats.frames_received;
        link.finish(STEPS, Duration::from_secs(2))?;
        Ok(n)
    });
    let mut link = dem_link(dc, STEPS);
    for k in 0..STEPS {
        std::thread::sleep(slow);
        link.send_frame(format!("dem {k}").into_bytes())
            .expect("send");
        let got = link
            .recv_frame()
            .unwrap_or_else(|e| panic!("step {k}: {e}"));
        assert_eq!(got, format!("fluid {k}").into_bytes());
    }
    link.finish(STEPS, Duration::from_secs(2)).expect("finish");
    assert_eq!(
        fluid.join().expect("fluid thread").expect("fluid link"),
        STEPS
    );
}

/// The end of a run: a peer whose token goes while its STOP is still on its way still has
/// that STOP recorded (session 21: one full test run lost the fluid's STOP from a recording,
/// because `Link::linger` stopped as soon as the token went). Made deterministic here: the
/// fluid link closes (its token is withdrawn) without a word, and a third session, which the
/// DEM node also reaches, puts the fluid's STOP of the same session 30 ms later. The DEM
/// link, lingering after its own STOP, must record it, and return as soon as it has it
/// rather than at the end of its 5 s grace. With the grace after a withdrawal set to zero
/// the STOP is missing from the recording.
#[test]
fn a_stop_that_arrives_just_after_the_peers_token_went_is_recorded() {
    use plunge_proto::keys::{key, Topic};
    use plunge_proto::msg::{Control, ControlKind};
    use plunge_proto::transport::session_config;
    use prost::Message;
    let run = "link-test-linger";
    let (fc, mut dc) = pair(run);
    // The third session: listens on its own port, which the DEM link connects to as well.
    let late_ep = format!("tcp/127.0.0.1:{}", free_port());
    dc.endpoints.connect.push(late_ep.clone());
    let dir = std::env::temp_dir().join(format!("plunge-linger-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let recording = dir.join("dem.mcap");
    dc.record = Some(recording.clone());
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .expect("runtime");
    let late_cfg = session_config(
        &Endpoints {
            listen: vec![late_ep],
            connect: vec![],
        },
        2000,
    )
    .expect("config");
    let late = rt.block_on(async { zenoh::open(late_cfg).await.expect("third session") });

    let (nonce_tx, nonce_rx) = std::sync::mpsc::channel::<Vec<u8>>();
    let fluid = std::thread::spawn(move || {
        let mut link = Link::open(fc).expect("fluid link");
        let dem_hs = link.handshake(Handshake::default()).expect("handshake");
        nonce_tx
            .send(dem_hs.nonce.to_vec())
            .expect("send the DEM nonce");
        // Let the DEM link send its STOP and start lingering, then leave without a word.
        std::thread::sleep(Duration::from_millis(300));
        link.close().expect("close");
    });
    let mut link = Link::open(dc).expect("dem link");
    let fluid_hs = link.handshake(Handshake::default()).expect("handshake");
    let dem_nonce = nonce_rx
        .recv_timeout(Duration::from_secs(10))
        .expect("the DEM nonce");
    let session = plunge_proto::session::session_id(&dem_nonce, &fluid_hs.nonce);
    let sender = std::thread::spawn(move || {
        fluid.join().expect("fluid thread");
        std::thread::sleep(Duration::from_millis(30));
        let mut bytes = Control {
            kind: ControlKind::ControlStop as i32,
            run_id: run.into(),
            reason: "finished".into(),
            ..Default::default()
        }
        .encode_to_vec();
        plunge_proto::session::append(&mut bytes, session);
        rt.block_on(async {
            late.put(key(run, "fluid", Topic::Control), bytes)
                .await
                .expect("put the fluid's STOP");
            tokio::time::sleep(Duration::from_millis(500)).await;
            late.close().await.expect("close");
        });
    });
    let t = Instant::now();
    link.finish(0, Duration::from_secs(5)).expect("finish");
    let lingered = t.elapsed();
    sender.join().expect("sender thread");
    let (messages, complete) = plunge_proto::record::read(&recording).expect("recording");
    assert!(complete);
    let stops: Vec<Control> = messages
        .iter()
        .filter(|m| m.sender == "fluid" && m.topic == "control")
        .filter_map(|m| {
            let (body, id) = plunge_proto::session::split(&m.data)?;
            (id == session)
                .then(|| Control::decode(body).ok())
                .flatten()
        })
        .filter(|c| c.kind == ControlKind::ControlStop as i32)
        .collect();
    assert_eq!(stops.len(), 1, "the fluid's STOP in the recording");
    assert!(lingered < Duration::from_secs(3), "lingered {lingered:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Frames put in the background (`Link::send_behind`, the parallel scheme's sends) arrive
/// whole and in order, sealed with the session key, and the STOP that ends the run comes
/// after the last of them. Both sides send behind in parallel order, 40 steps of 1 MiB
/// frames, each step's bytes a pattern of its own; every byte is checked on arrival, and
/// the bytes counted as sent are those of the in-line path (frame, session trailer, MAC).
#[test]
fn frames_put_in_the_background_arrive_whole_in_order_and_before_the_stop() {
    use plunge_proto::auth::RunKey;
    const STEPS: u64 = 40;
    const LEN: usize = 1 << 20;
    let frame = |who: u8, k: u64| -> Vec<u8> {
        (0..LEN)
            .map(|i| {
                (i as u64)
                    .wrapping_mul(31)
                    .wrapping_add(k * 7 + u64::from(who)) as u8
            })
            .collect()
    };
    let (mut fc, mut dc) = pair("link-test-behind");
    let key = RunKey::generate().expect("key");
    fc.key = Some(key.clone());
    dc.key = Some(key);
    let fluid = std::thread::spawn(move || -> Result<(u64, u64), LinkError> {
        let mut link = Link::open(fc)?;
        link.handshake(Handshake::default())?;
        for k in 0..STEPS {
            link.send_behind(move || frame(1, k))?;
            assert!(link.recv_frame()? == frame(2, k), "fluid: DEM frame {k}");
        }
        link.flush()?;
        assert!(link.stats.behind > Duration::ZERO);
        let counted = (link.stats.frames_sent, link.stats.bytes_sent);
        link.finish(STEPS, Duration::from_secs(5))?;
        Ok(counted)
    });
    let mut link = dem_link(dc, STEPS);
    for k in 0..STEPS {
        link.send_behind(move || {
            if k + 1 == STEPS {
                // The last frame is slow to make: the STOP below is ready long before it.
                std::thread::sleep(Duration::from_millis(300));
            }
            frame(2, k)
        })
        .expect("send");
        let got = link
            .recv_frame()
            .unwrap_or_else(|e| panic!("step {k}: {e}"));
        assert!(got == frame(1, k), "DEM: fluid frame {k}");
    }
    // No flush here: the STOP itself must wait for the last frame's put (a STOP that
    // overtook it would end the fluid side's wait for that frame with an error).
    assert_eq!(link.stats.frames_sent, STEPS);
    link.finish(STEPS, Duration::from_secs(5)).expect("finish");
    let (sent, bytes) = fluid.join().expect("fluid thread").expect("fluid link");
    let per_frame = (LEN + plunge_proto::frame::TRAILERS_LEN) as u64;
    assert_eq!((sent, bytes), (STEPS, STEPS * per_frame));
}

/// A frame put in the background that is slow to make (its encoding runs on the link's own
/// thread) is not overtaken by this side's WAITING: a WAITING says "your frame j has not
/// come" and is sent only once this side's own last frame is out, so the peer, which still
/// waits for that frame, does not take it for lost; and the peer's WAITING for our next
/// frame is not judged while ours is still being put. Serial order, lease 300 ms, the DEM's
/// step-1 frame takes 1.2 s to make. (Session 24 saw one full test run stop with "a frame
/// was lost" while the DEM's frame 1 was still on its way; without the guard this stops so
/// at step 1.)
#[test]
fn a_frame_slow_to_put_in_the_background_is_not_taken_for_lost() {
    let (mut fc, mut dc) = pair("link-test-slow-behind");
    fc.lease_ms = 300;
    dc.lease_ms = 300;
    const STEPS: u64 = 3;
    let fluid = std::thread::spawn(move || -> Result<u64, LinkError> {
        let mut link = Link::open(fc)?;
        link.handshake(Handshake::default())?;
        for k in 0..STEPS {
            assert_eq!(link.recv_frame()?, format!("dem {k}").into_bytes());
            link.send_behind(move || {
                if k == 1 {
                    std::thread::sleep(Duration::from_millis(1200));
                }
                format!("fluid {k}").into_bytes()
            })?;
        }
        let n = link.stats.frames_received;
        link.finish(STEPS, Duration::from_secs(2))?;
        Ok(n)
    });
    let mut link = dem_link(dc, STEPS);
    for k in 0..STEPS {
        link.send_behind(move || {
            if k == 1 {
                std::thread::sleep(Duration::from_millis(1200));
            }
            format!("dem {k}").into_bytes()
        })
        .expect("send");
        let got = link
            .recv_frame()
            .unwrap_or_else(|e| panic!("DEM, step {k}: {e}"));
        assert_eq!(got, format!("fluid {k}").into_bytes());
    }
    link.finish(STEPS, Duration::from_secs(2)).expect("finish");
    assert_eq!(
        fluid.join().expect("fluid thread").expect("fluid link"),
        STEPS
    );
}

/// Frames decoded on arrival (`Link::decode_on_arrival`, decision 89) are the frames a node
/// decodes in line: the same values to the bit, and a bad frame (a NaN in a field, its
/// checksum and MAC right) refused with the same error. A frame that came before the
/// decoder was given is decoded in line; the frames after it, queued before they are asked
/// for, come decoded on arrival. A type the decoder does not make is an error, not a panic.
#[test]
fn frames_decoded_on_arrival_are_the_frames_decoded_in_line() {
    use plunge_proto::auth::RunKey;
    use plunge_proto::FrameError;
    const RUN: &str = "link-test-arrival";
    let dims = GridDims([4, 3, 5]);
    let vc = 1e-6;
    let frame = move |k: u64| {
        let mut p = analytic(k, dims, vc);
        if k == 2 {
            p.void_fraction[7] = f64::NAN;
        }
        p
    };
    let (mut fc, mut dc) = pair(RUN);
    let key = RunKey::generate().expect("key");
    fc.key = Some(key.clone());
    dc.key = Some(key);
    type Got = Vec<Result<ParticleFields, FrameError>>;
    let fluid = std::thread::spawn(move || -> Result<(Got, u64, LinkError), LinkError> {
        let mut link = Link::open(fc)?;
        link.handshake(Handshake::default())?;
        // Frame 0 is sent at once: it is queued, checked without a decoder, by now.
        std::thread::sleep(Duration::from_millis(300));
        link.decode_on_arrival(move |b| ParticleFields::decode(b, RUN, 1, dims))?;
        link.send_frame(FluidFields::default().encode(RUN, 1))?;
        // Frames 1 to 3 come after the go-ahead, and are queued before they are asked for.
        std::thread::sleep(Duration::from_millis(300));
        let mut got = Vec::new();
        for _ in 0..4 {
            got.push(link.recv_decoded::<Result<ParticleFields, FrameError>>()?);
        }
        let early = link.stats.decoded_on_arrival;
        let wrong = link
            .recv_decoded::<u32>()
            .expect_err("the decoder makes no u32");
        link.finish(5, Duration::from_secs(2))?;
        Ok((got, early, wrong))
    });
    let mut link = dem_link(dc, 5);
    link.send_frame(frame(0).encode(RUN, 1)).expect("send 0");
    link.recv_frame().expect("the go-ahead");
    for k in 1..5 {
        link.send_frame(frame(k).encode(RUN, 1)).expect("send");
    }
    let (got, early, wrong) = fluid.join().expect("fluid thread").expect("fluid link");
    link.linger(Duration::from_secs(2));
    for (k, g) in got.iter().enumerate() {
        let in_line = ParticleFields::decode(frame(k as u64).encode(RUN, 1), RUN, 1, dims);
        match (g, &in_line) {
            (Ok(a), Ok(b)) => assert_eq!(a, b, "frame {k}"),
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "frame {k}"),
            _ => panic!("frame {k}: {g:?} on arrival, {in_line:?} in line"),
        }
    }
    assert!(
        matches!(&got[2], Err(FrameError::NonFinite { index: 7, .. })),
        "{:?}",
        got[2]
    );
    assert_eq!(
        early, 3,
        "frames 1 to 3 decoded on arrival, frame 0 in line"
    );
    assert!(
        wrong.to_string().contains("does not name the type"),
        "{wrong}"
    );
}
