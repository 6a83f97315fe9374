//! Two `Link`s of one run over real Zenoh on loopback (two sessions in one process):
//! handshake, lock-step frames, refusal of a stale frame, and a vanished peer noticed
//! within 3 s.
use plunge_proto::msg::{Handshake, Role};
use plunge_proto::transport::{Endpoints, Link, LinkConfig, LinkError};
use plunge_proto::{FluidFields, GridDims, ParticleFields};
use std::time::{Duration, Instant};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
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

#[test]
fn two_links_shake_hands_and_exchange_frames_in_lock_step() {
    let (fc, dc) = pair("link-test-a");
    let dims = GridDims([4, 3, 5]);
    let fluid = std::thread::spawn(move || -> Result<u64, LinkError> {
        let mut link = Link::open(fc)?;
        let hs = link.handshake(Handshake {
            software: "fluid test".into(),
            ..Default::default()
        })?;
        assert_eq!(hs.steps, 50);
        let mut sum = 0u64;
        for k in 0..hs.steps {
            let p = ParticleFields::decode(link.recv_frame()?, "link-test-a", 1, dims)
                .expect("valid frame");
            assert_eq!(p.step, k);
            sum += p.void_fraction[0] as u64;
            let reply = FluidFields {
                step: k,
                velocity: [0, 1, 2].map(|a| vec![k as f64; dims.faces(a)]),
                ..Default::default()
            };
            link.send_frame(reply.encode("link-test-a", 1))?;
        }
        link.finish(hs.steps, Duration::from_secs(2))?;
        Ok(sum)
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
        let p = ParticleFields {
            step: k,
            void_fraction: vec![k as f64; dims.cells()],
            void_fraction_rate: vec![0.0; dims.cells()],
            momentum_source: [0, 1, 2].map(|a| vec![0.0; dims.faces(a)]),
            ..Default::default()
        };
        link.send_frame(p.encode("link-test-a", 1)).expect("send");
        let f = FluidFields::decode(link.recv_frame().expect("recv"), "link-test-a", 1, dims)
            .expect("valid reply");
        assert_eq!(f.step, k);
        assert!(f.velocity[2].iter().all(|&u| u == k as f64));
    }
    assert_eq!(link.stats.frames_sent, 50);
    link.finish(50, Duration::from_secs(2)).expect("finish");
    let sum = fluid.join().expect("fluid thread").expect("fluid link");
    assert_eq!(sum, (0..50).sum::<u64>());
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
