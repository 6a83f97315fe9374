#![warn(missing_docs)]
//! Helpers for the cross-crate tests: locate the workspace binaries.
use std::path::PathBuf;

/// Path of a workspace binary built next to the test executable (`target/<profile>/NAME`).
pub fn workspace_binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> -> target/<profile>/<name>
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target directory")
        .to_path_buf();
    dir.join(name)
}

/// A fresh scratch directory under the target directory.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target directory")
        .join("test-scratch")
        .join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// Run `<binary> run SCENE --out OUT` and return its output.
pub fn run_scene(
    binary: &str,
    scene: &std::path::Path,
    out: &std::path::Path,
) -> std::process::Output {
    std::process::Command::new(workspace_binary(binary))
        .args([
            "run",
            scene.to_str().expect("utf-8 path"),
            "--out",
            out.to_str().expect("utf-8 path"),
        ])
        .output()
        .expect("binary runs")
}

/// A free loopback TCP port (bound and released), taken below Linux's ephemeral range
/// (32768–60999): a port the kernel hands out for `:0` can be given again, an instant
/// later, as the local port of some connecting socket (Zenoh's connect retries make many),
/// and a listener of a test in parallel then fails with "address in use".
pub fn free_port() -> u16 {
    use std::sync::atomic::{AtomicU16, Ordering};
    static NEXT: AtomicU16 = AtomicU16::new(0);
    let seed = (std::process::id() % 6000) as u16;
    for _ in 0..12000 {
        let k = NEXT.fetch_add(1, Ordering::Relaxed);
        let port = 20000 + (seed.wrapping_add(k.wrapping_mul(7)) % 12000);
        if std::net::TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
    panic!("no free loopback port in 20000-31999")
}

/// The numeric rows of a CSV file with a header line.
pub fn csv_rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().expect("a number"))
                .collect()
        })
        .collect()
}

/// The columns of a CSV file with a header line, by name: `table["t"]`, … (a missing file
/// or a non-number fails the test).
pub fn csv_table(path: &std::path::Path) -> std::collections::BTreeMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let mut lines = text.lines();
    let names: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for l in lines.filter(|l| !l.trim().is_empty()) {
        for (c, v) in cols.iter_mut().zip(l.split(',')) {
            c.push(
                v.trim()
                    .parse::<f64>()
                    .unwrap_or_else(|_| panic!("{}: {v:?} is not a number", path.display())),
            );
        }
    }
    names.into_iter().zip(cols).collect()
}

/// The data files of a ParaView collection (`.pvd`) with their times, in order.
pub fn pvd_series(pvd: &std::path::Path) -> Vec<(f64, PathBuf)> {
    let text = std::fs::read_to_string(pvd)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", pvd.display()));
    let dir = pvd.parent().expect("the pvd's folder");
    let attr = |line: &str, key: &str| -> Option<String> {
        let at = line.find(&format!("{key}=\""))? + key.len() + 2;
        let end = line[at..].find('"')?;
        Some(line[at..at + end].to_string())
    };
    text.lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| {
            let t = attr(l, "timestep")
                .and_then(|t| t.parse::<f64>().ok())
                .expect("a timestep");
            (t, dir.join(attr(l, "file").expect("a file")))
        })
        .collect()
}

/// The values of the ascii `<DataArray Name="name">` of a VTK XML file.
pub fn vtk_array(path: &std::path::Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let at = text
        .find(&format!("Name=\"{name}\""))
        .unwrap_or_else(|| panic!("{} has no array {name}", path.display()));
    let body = &text[at..];
    let open = body.find('>').expect("the tag's end") + 1;
    let close = body.find("</DataArray>").expect("the array's end");
    body[open..close]
        .split_whitespace()
        .map(|v| v.parse::<f64>().expect("a number"))
        .collect()
}

/// Write `text` as `name` into `dir` and return the path.
pub fn write_scene(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write scene");
    p
}

/// The shipped scene `name` (a path under `launch/scenes/`), with `edits` (from, to)
/// applied to its text; an edit whose text is missing fails the test.
pub fn shipped_scene(name: &str, edits: &[(&str, &str)]) -> String {
    let path = plunge_launch::scenes_dir().join(name);
    let mut text = std::fs::read_to_string(&path).expect("shipped scene");
    for (from, to) in edits {
        assert!(text.contains(from), "{name} has no {from:?}");
        text = text.replace(from, to);
    }
    text
}

/// The shipped coupled bead scene, with `edits` (from, to) applied to its text.
pub fn bead_scene(edits: &[(&str, &str)]) -> String {
    shipped_scene("bead_settling.toml", edits)
}

/// `plunge run SCENE --out OUT --quiet`, outside cargo (so the launcher uses the binaries the
/// test build made instead of rebuilding them).
pub fn plunge_run(scene: &std::path::Path, out: &std::path::Path) -> std::process::Output {
    std::process::Command::new(workspace_binary("plunge"))
        .arg("run")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .env_remove("CARGO")
        .output()
        .expect("plunge runs")
}

/// Panic with the process's stderr unless it succeeded.
pub fn assert_ok(o: &std::process::Output) {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every file under `a` has the same bytes under `b` and `b` has no other files, except the
/// files named in `skip` (logs and timings that differ from run to run).
pub fn assert_same_outputs(a: &std::path::Path, b: &std::path::Path, skip: &[&str]) {
    fn files(root: &std::path::Path, skip: &[&str]) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let mut dirs = vec![root.to_path_buf()];
        while let Some(d) = dirs.pop() {
            let entries = std::fs::read_dir(&d)
                .unwrap_or_else(|e| panic!("cannot list {}: {e}", d.display()));
            for e in entries {
                let p = e.expect("directory entry").path();
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if p.is_dir() {
                    dirs.push(p);
                } else if !skip.contains(&name) {
                    out.push(p.strip_prefix(root).expect("under root").to_path_buf());
                }
            }
        }
        out.sort();
        out
    }
    let (fa, fb) = (files(a, skip), files(b, skip));
    assert_eq!(
        fa,
        fb,
        "{} and {} hold different files",
        a.display(),
        b.display()
    );
    assert!(!fa.is_empty(), "{} holds no files", a.display());
    for f in &fa {
        let (x, y) = (
            std::fs::read(a.join(f)).expect("read"),
            std::fs::read(b.join(f)).expect("read"),
        );
        assert!(
            x == y,
            "{} differs between {} and {}",
            f.display(),
            a.display(),
            b.display()
        );
    }
}

/// A hand-written fluid participant on raw Zenoh, as an outsider would write it from
/// docs/protocol.md: subscribers on the DEM side's handshake, frame and control keys (the
/// DEM node waits until each of its publishers has one), a publisher of its own handshake,
/// and its liveliness token. Tests use it to answer with a handshake of their making.
pub struct RawFluid {
    /// The session (close it at the end).
    pub session: zenoh::Session,
    /// The DEM node's handshakes.
    pub handshakes:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    /// Where to put this participant's handshake.
    pub handshake_pub: zenoh::pubsub::Publisher<'static>,
    _kept: (zenoh::pubsub::Subscriber<()>, zenoh::pubsub::Subscriber<()>),
    token: Option<zenoh::liveliness::LivelinessToken>,
    run_id: String,
}

impl RawFluid {
    /// Open it listening on a free loopback port, with the session config `config` makes of
    /// that endpoint: the endpoint and the participant. A port taken by another process
    /// between [`free_port`]'s probe and the session's bind (seen once in a full test run:
    /// "Address already in use") is replaced by another, up to five times.
    pub fn listening(
        rt: &tokio::runtime::Runtime,
        run_id: &str,
        config: impl Fn(&str) -> zenoh::Config,
    ) -> (String, RawFluid) {
        let mut last = String::new();
        for _ in 0..5 {
            let ep = format!("tcp/127.0.0.1:{}", free_port());
            match Self::try_open(rt, config(&ep), run_id) {
                Ok(raw) => return (ep, raw),
                Err(e) => last = e.to_string(),
            }
        }
        panic!("no loopback port could be listened on in five tries: {last}")
    }

    /// Open it with session config `cfg` in run `run_id`.
    fn try_open(
        rt: &tokio::runtime::Runtime,
        cfg: zenoh::Config,
        run_id: &str,
    ) -> zenoh::Result<RawFluid> {
        use plunge_proto::keys::{key, Topic};
        rt.block_on(async {
            let s = zenoh::open(cfg).await?;
            let handshakes = s
                .declare_subscriber(key(run_id, "dem", Topic::Handshake))
                .await
                .expect("subscriber");
            let quiet = |t| {
                let s = s.clone();
                async move {
                    s.declare_subscriber(key(run_id, "dem", t))
                        .callback(|_| {})
                        .await
                        .expect("subscriber")
                }
            };
            let frames = quiet(Topic::Frame).await;
            let control = quiet(Topic::Control).await;
            let handshake_pub = s
                .declare_publisher(key(run_id, "fluid", Topic::Handshake))
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .await
                .expect("publisher");
            let token = s
                .liveliness()
                .declare_token(key(run_id, "fluid", Topic::Alive))
                .await
                .expect("token");
            Ok(RawFluid {
                session: s,
                handshakes,
                handshake_pub,
                _kept: (frames, control),
                token: Some(token),
                run_id: run_id.to_string(),
            })
        })
    }

    /// Withdraw the liveliness token, then `after` later send a CONTROL ERROR giving
    /// `reason`: a peer's last words arriving behind its withdrawal, as they may.
    pub fn leave_then_say(
        &mut self,
        rt: &tokio::runtime::Runtime,
        reason: &str,
        after: std::time::Duration,
    ) {
        use plunge_proto::keys::{key, Topic};
        use plunge_proto::msg::{Control, ControlKind};
        use prost::Message;
        rt.block_on(async {
            if let Some(t) = self.token.take() {
                t.undeclare().await.expect("undeclare the token");
            }
            tokio::time::sleep(after).await;
            let msg = Control {
                kind: ControlKind::ControlError as i32,
                run_id: self.run_id.clone(),
                reason: reason.to_string(),
                ..Default::default()
            };
            let mut bytes = msg.encode_to_vec();
            plunge_proto::session::append(&mut bytes, plunge_proto::session::NONE);
            self.session
                .put(key(&self.run_id, "fluid", Topic::Control), bytes)
                .await
                .expect("put the ERROR");
        })
    }
}

/// `BIN couple SCENE --out OUT ARGS…`, one node of a coupled run started by hand: stdout
/// dropped, stderr piped; the run key in PLUNGE_RUN_KEY when `key` is given, else that
/// variable removed (so a key in the test's own environment never leaks in).
pub fn couple_node(
    bin: &str,
    scene: &std::path::Path,
    out: &std::path::Path,
    args: &[&str],
    key: Option<&str>,
) -> std::process::Child {
    let mut c = std::process::Command::new(workspace_binary(bin));
    c.arg("couple")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    match key {
        Some(k) => c.env(plunge_proto::auth::KEY_ENV, k),
        None => c.env_remove(plunge_proto::auth::KEY_ENV),
    };
    c.spawn().expect("node starts")
}

/// Wait for `child` (at most `limit`, then kill it and fail): (succeeded, its stderr).
pub fn wait_with_deadline(
    child: &mut std::process::Child,
    limit: std::time::Duration,
) -> (bool, String) {
    let t = std::time::Instant::now();
    loop {
        if let Ok(Some(st)) = child.try_wait() {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            return (st.success(), err);
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("process still running after {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// The target directory holding the binaries and `libplunge_link.so`.
fn target_dir() -> PathBuf {
    workspace_binary("dem-node")
        .parent()
        .expect("target dir")
        .to_path_buf()
}

/// Compile `link-c/examples/NAME.c` into `dir` with the system C compiler (warnings are
/// errors), against the generated header and the built library (built first if missing).
pub fn compile_c_example(name: &str, dir: &std::path::Path) -> PathBuf {
    let lib = target_dir().join("libplunge_link.so");
    if !lib.exists() {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let st = std::process::Command::new(cargo)
            .args(["build", "--release", "-p", "plunge-link-c"])
            .status()
            .expect("cargo runs");
        assert!(st.success(), "building plunge-link-c failed");
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let exe = dir.join(name);
    let out = std::process::Command::new("cc")
        .arg(root.join("link-c/examples").join(format!("{name}.c")))
        .args(["-Wall", "-Wextra", "-Werror", "-std=c99", "-I"])
        .arg(root.join("link-c/include"))
        .arg("-L")
        .arg(target_dir())
        .arg(format!("-Wl,-rpath,{}", target_dir().display()))
        .args(["-lplunge_link", "-lm", "-o"])
        .arg(&exe)
        .output()
        .expect("cc runs");
    assert!(
        out.status.success(),
        "cc {name}.c failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}
