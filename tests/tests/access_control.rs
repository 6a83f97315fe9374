//! Runs that outsiders cannot join (issue 16 item 6, docs/protocol.md §7), on real nodes
//! over real Zenoh: with a run key, a process without it sees nothing of the run and
//! changes nothing in it (not even a DEM node of another run with the same run id that
//! connects to this run's fluid node); a process given the key observes the node it
//! connects to (its handshake's MAC checks, its frames decode); a participant that has the Zenoh password but not the run key is
//! refused at the handshake.
use plunge_proto::auth::RunKey;
use plunge_proto::keys::{key, Topic};
use plunge_proto::msg::{FieldFrame, Handshake, Role};
use plunge_proto::transport::{session_config, Endpoints};
use plunge_tests::{
    assert_same_outputs, bead_scene, couple_node, free_port, scratch_dir, wait_with_deadline,
    write_scene, RawFluid,
};
use prost::Message;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

const TIMINGS: &[&str] = &["counters.txt", "run.log"];

fn key_file(dir: &Path, name: &str, k: &RunKey) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, k.to_hex()).expect("key file");
    p
}

/// `<bin> couple SCENE --out OUT` with `args`.
fn node(bin: &str, scene: &Path, out: &Path, args: &[&str]) -> Child {
    couple_node(bin, scene, out, args, None)
}

/// Wait for `child` (at most `limit`): (succeeded, stderr).
fn finish(mut child: Child, limit: Duration) -> (bool, String) {
    wait_with_deadline(&mut child, limit)
}

/// A Zenoh session config that connects to `ep`, presenting the Zenoh password of `k`
/// when given one (and, to accept links, a dictionary at `dict`).
fn outsider_config(ep: &str, k: Option<&RunKey>, listen: bool, dict: &Path) -> zenoh::Config {
    let endpoints = if listen {
        Endpoints {
            listen: vec![ep.into()],
            connect: vec![],
        }
    } else {
        Endpoints {
            listen: vec![],
            connect: vec![ep.into()],
        }
    };
    let mut c = session_config(&endpoints, 2000).expect("config");
    if let Some(k) = k {
        let pwd = k.zenoh_password();
        std::fs::write(dict, format!("plunge:{pwd}\n")).expect("dictionary");
        for (path, v) in [
            ("transport/auth/usrpwd/user", "\"plunge\"".to_string()),
            ("transport/auth/usrpwd/password", format!("\"{pwd}\"")),
            (
                "transport/auth/usrpwd/dictionary_file",
                format!("{:?}", dict.to_str().expect("utf-8")),
            ),
        ] {
            c.insert_json5(path, &v).expect("auth setting");
        }
    }
    c
}

/// What one outsider saw.
#[derive(Default)]
struct Seen {
    samples: AtomicUsize,
    tokens: AtomicUsize,
    /// Handshakes whose MAC checked with the outsider's run key.
    verified_handshakes: AtomicUsize,
    /// Sealed frames whose body passed the frame codec's checks (run id, checksum).
    decoded_frames: AtomicUsize,
    /// Samples per key.
    keys: std::sync::Mutex<std::collections::BTreeMap<String, usize>>,
}

/// An outsider: a session connected to `ep` that subscribes to everything of run `id` and
/// its liveliness and, when `inject` is given, a second session connected to `ep` that keeps
/// publishing a forged fluid frame, handshake and STOP of the run (a second session, since
/// Zenoh delivers a session's own puts to its own subscribers). An outsider given the run
/// key derives the session key from the handshakes it sees and checks the frames' MACs.
fn outsider(
    rt: &tokio::runtime::Runtime,
    cfg: zenoh::Config,
    id: &str,
    run_key: Option<RunKey>,
    inject: Option<zenoh::Config>,
    seen: Arc<Seen>,
) -> Vec<zenoh::Session> {
    let id = id.to_string();
    rt.block_on(async move {
        let s = zenoh::open(cfg).await.expect("outsider session");
        let mut sessions = vec![s.clone()];
        let (seen2, k2, id2) = (seen.clone(), run_key.clone(), id.clone());
        s.declare_subscriber(format!("plunge/{id}/**"))
            .callback(move |sample| {
                seen2.samples.fetch_add(1, Ordering::Relaxed);
                let bytes = sample.payload().to_bytes();
                let k = sample.key_expr().as_str();
                *seen2
                    .keys
                    .lock()
                    .expect("lock")
                    .entry(k.to_string())
                    .or_default() += 1;
                let Some(run_key) = &k2 else { return };
                if k.ends_with("/handshake") {
                    if run_key
                        .open(&bytes)
                        .is_ok_and(|b| Handshake::decode(b).is_ok())
                    {
                        seen2.verified_handshakes.fetch_add(1, Ordering::Relaxed);
                    }
                } else if k.ends_with("/frame") {
                    let body = plunge_proto::auth::unsealed(&bytes);
                    if body.is_some_and(|b| plunge_proto::decode_frame(b, &id2).is_ok()) {
                        seen2.decoded_frames.fetch_add(1, Ordering::Relaxed);
                    }
                }
            })
            .background()
            .await
            .expect("subscriber");
        let seen3 = seen.clone();
        s.liveliness()
            .declare_subscriber(format!("plunge/{id}/**"))
            .history(true)
            .callback(move |_| {
                seen3.tokens.fetch_add(1, Ordering::Relaxed);
            })
            .background()
            .await
            .expect("liveliness subscriber");
        if let Some(cfg) = inject {
            let s2 = zenoh::open(cfg).await.expect("injector session");
            sessions.push(s2.clone());
            tokio::spawn(async move {
                let frame = FieldFrame {
                    run_id: id.clone(),
                    step: 0,
                    ..Default::default()
                }
                .encode_to_vec();
                let hs = Handshake {
                    run_id: id.clone(),
                    role: Role::Fluid as i32,
                    ..Default::default()
                }
                .encode_to_vec();
                let stop = plunge_proto::msg::Control {
                    kind: plunge_proto::msg::ControlKind::ControlStop as i32,
                    run_id: id.clone(),
                    reason: "forged".into(),
                    ..Default::default()
                }
                .encode_to_vec();
                loop {
                    let _ = s2.put(key(&id, "fluid", Topic::Frame), frame.clone()).await;
                    let _ = s2
                        .put(key(&id, "fluid", Topic::Handshake), hs.clone())
                        .await;
                    let _ = s2
                        .put(key(&id, "fluid", Topic::Control), stop.clone())
                        .await;
                    tokio::time::sleep(Duration::from_millis(5)).await;
                }
            });
        }
        sessions
    })
}

#[test]
fn without_the_key_a_process_sees_nothing_and_changes_nothing_with_it_it_observes_the_run() {
    let dir = scratch_dir("access");
    let scene = write_scene(&dir, "bead.toml", &bead_scene(&[]));
    let id = "locked";
    // The reference: the same run with nobody else about.
    let k_ref = key_file(&dir, "ref.key", &RunKey::generate().expect("key"));
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let kf = k_ref.to_str().expect("utf-8");
    let f = node(
        "fluid-node",
        &scene,
        &dir.join("ref/fluid"),
        &["--run-id", id, "--listen", &ep, "--key-file", kf],
    );
    let d = node(
        "dem-node",
        &scene,
        &dir.join("ref/dem"),
        &["--run-id", id, "--connect", &ep, "--key-file", kf],
    );
    let (ok_d, err_d) = finish(d, Duration::from_secs(60));
    let (ok_f, err_f) = finish(f, Duration::from_secs(60));
    assert!(ok_d && ok_f, "reference run: {err_d}\n{err_f}");

    // The run under watch, with its own key.
    let run_key = RunKey::generate().expect("key");
    let kf_path = key_file(&dir, "run.key", &run_key);
    let kf = kf_path.to_str().expect("utf-8");
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let fluid = node(
        "fluid-node",
        &scene,
        &dir.join("run/fluid"),
        &["--run-id", id, "--listen", &ep, "--key-file", kf],
    );
    std::thread::sleep(Duration::from_millis(300));
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let stranger = Arc::new(Seen::default());
    let wrong_key = Arc::new(Seen::default());
    let observer = Arc::new(Seen::default());
    let other = RunKey::generate().expect("key");
    let cfg = |k: Option<&RunKey>, d: &str| outsider_config(&ep, k, false, &dir.join(d));
    let _s1 = outsider(
        &rt,
        cfg(None, "d1"),
        id,
        None,
        Some(cfg(None, "e1")),
        stranger.clone(),
    );
    let _s2 = outsider(
        &rt,
        cfg(Some(&other), "d2"),
        id,
        Some(other.clone()),
        Some(cfg(Some(&other), "e2")),
        wrong_key.clone(),
    );
    let _s3 = outsider(
        &rt,
        cfg(Some(&run_key), "d3"),
        id,
        Some(run_key.clone()),
        None,
        observer.clone(),
    );
    // A DEM node of another run with the same run id, sent to this run's fluid node.
    let other_file = key_file(&dir, "other.key", &other);
    let crosser = node(
        "dem-node",
        &scene,
        &dir.join("crosser/dem"),
        &[
            "--run-id",
            id,
            "--connect",
            &ep,
            "--key-file",
            other_file.to_str().expect("utf-8"),
            "--peer-timeout",
            "3",
        ],
    );
    let dem = node(
        "dem-node",
        &scene,
        &dir.join("run/dem"),
        &["--run-id", id, "--connect", &ep, "--key-file", kf],
    );
    let (ok_d, err_d) = finish(dem, Duration::from_secs(60));
    let (ok_f, err_f) = finish(fluid, Duration::from_secs(60));
    assert!(ok_d && ok_f, "watched run: {err_d}\n{err_f}");
    let (ok_c, err_c) = finish(crosser, Duration::from_secs(30));
    assert!(!ok_c, "the crossing DEM node must not run");
    assert!(
        err_c.contains("no fluid node appeared within 3.0 s"),
        "{err_c}"
    );

    // Nothing injected: the watched run has the reference run's bits.
    assert_same_outputs(&dir.join("ref/dem"), &dir.join("run/dem"), TIMINGS);
    assert_same_outputs(&dir.join("ref/fluid"), &dir.join("run/fluid"), TIMINGS);
    // Nothing seen without the key.
    for (who, s) in [("no key", &stranger), ("another key", &wrong_key)] {
        assert_eq!(s.samples.load(Ordering::Relaxed), 0, "{who}: samples");
        assert_eq!(
            s.tokens.load(Ordering::Relaxed),
            0,
            "{who}: liveliness tokens"
        );
    }
    // With the key: the node it connected to (peer mode does not forward the other's
    // messages), its token, its handshake with a MAC that checks with the run key, and all
    // 300 of its frames, sealed and passing the frame codec's checks.
    let seen = observer.keys.lock().expect("lock").clone();
    assert!(
        observer.tokens.load(Ordering::Relaxed) >= 1,
        "no token: {seen:?}"
    );
    assert_eq!(
        observer.verified_handshakes.load(Ordering::Relaxed),
        1,
        "{seen:?}"
    );
    assert_eq!(
        observer.decoded_frames.load(Ordering::Relaxed),
        300,
        "{seen:?}"
    );
}

#[test]
fn a_participant_with_the_zenoh_password_but_not_the_run_key_is_refused_at_the_handshake() {
    let dir = scratch_dir("access-handshake");
    let scene = write_scene(&dir, "bead.toml", &bead_scene(&[]));
    let run_key = RunKey::generate().expect("key");
    let kf = key_file(&dir, "run.key", &run_key);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .expect("runtime");
    for (case, seal) in [
        ("another key", Some(RunKey::generate().expect("key"))),
        ("no MAC", None),
    ] {
        // A raw fluid participant that passes Zenoh's authentication (it has the password)
        // and answers with a handshake sealed with another key, or not sealed at all.
        let (ep, raw) = RawFluid::listening(&rt, "hs", |ep| {
            outsider_config(ep, Some(&run_key), true, &dir.join("dict"))
        });
        let dem = node(
            "dem-node",
            &scene,
            &dir.join(case.replace(' ', "-")),
            &[
                "--run-id",
                "hs",
                "--connect",
                &ep,
                "--key-file",
                kf.to_str().expect("utf-8"),
            ],
        );
        rt.block_on(async {
            tokio::time::timeout(Duration::from_secs(20), raw.handshakes.recv_async())
                .await
                .expect("the DEM node sends its handshake")
                .expect("sample");
            let mine = Handshake {
                protocol_major: plunge_proto::PROTOCOL_VERSION.0,
                run_id: "hs".into(),
                role: Role::Fluid as i32,
                nonce: vec![7u8; 16].into(),
                ..Default::default()
            }
            .encode_to_vec();
            let bytes = match &seal {
                Some(k) => k.seal(mine),
                None => mine,
            };
            raw.handshake_pub.put(bytes).await.expect("put");
        });
        let (ok, err) = finish(dem, Duration::from_secs(30));
        assert!(!ok, "{case}: the DEM node must refuse");
        let why = if seal.is_some() {
            "its MAC is wrong"
        } else {
            "it carries no MAC"
        };
        assert!(
            err.contains(&format!("the fluid node's handshake: {why}")),
            "{case}: {err}"
        );
        rt.block_on(async { raw.session.close().await.expect("close") });
    }
}
