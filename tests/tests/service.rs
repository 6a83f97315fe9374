//! The coupling service (issue 18 item 1, docs/service.md) on real processes over real
//! Zenoh: `plunge serve` with its clients. Two runs submitted at once both complete with
//! the bits of solo `plunge run`s; a killed participant marks its run failed and its
//! outputs stay; a stopped and restarted service lists the same runs; a service killed
//! outright leaves no node running; an outside participant without the run key cannot
//! join the run it was left, and one with the key completes it; a client without the
//! service key is not answered; a run through the service's router; an agent that takes
//! the role placed on it.
use plunge_launch::service::client::Client;
use plunge_launch::service::store::{RunRecord, State};
use plunge_proto::auth::RunKey;
use plunge_tests::{
    assert_same_outputs, bead_scene, couple_node, free_port, plunge_run, scratch_dir,
    wait_with_deadline, workspace_binary, write_scene,
};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const TIMINGS: &[&str] = &["counters.txt", "run.log"];

/// A running `plunge serve` (killed when dropped).
struct Service {
    child: Child,
    endpoint: String,
    data: PathBuf,
}

impl Service {
    /// Start it and wait for its "serve: service … on …" line (it then answers); its
    /// stderr goes on into `serve.log` next to `data`.
    fn start(data: &Path, args: &[&str]) -> Service {
        use std::io::{BufRead, Write};
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let mut child = Command::new(workspace_binary("plunge"))
            .args(["serve", "--data"])
            .arg(data)
            .args(["--listen", &endpoint])
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("plunge serve starts");
        let err = child.stderr.take().expect("stderr");
        let mut log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(data.with_file_name("serve.log"))
            .expect("serve.log");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(err).lines().map_while(Result::ok) {
                let _ = writeln!(log, "{line}");
                if line.starts_with("serve: service ") {
                    let _ = tx.send(());
                }
            }
        });
        rx.recv_timeout(Duration::from_secs(30))
            .expect("the service says it is up");
        Service {
            child,
            endpoint,
            data: data.to_path_buf(),
        }
    }

    fn client(&self, key: Option<&RunKey>) -> Client {
        Client::connect(&self.endpoint, "plunge", key).expect("client session")
    }

    /// Send `sig` (a `kill -s` name) and wait for the service to end.
    fn signal_and_wait(&mut self, sig: &str) -> std::process::ExitStatus {
        let ok = Command::new("kill")
            .args(["-s", sig, &self.child.id().to_string()])
            .status()
            .expect("kill");
        assert!(ok.success());
        let t = Instant::now();
        loop {
            if let Ok(Some(st)) = self.child.try_wait() {
                return st;
            }
            assert!(t.elapsed() < Duration::from_secs(30), "service still up");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Poll run `id` until `until` holds (at most `limit`).
fn wait_for(
    c: &Client,
    id: &str,
    limit: Duration,
    until: impl Fn(&RunRecord) -> bool,
) -> RunRecord {
    let t = Instant::now();
    loop {
        let (r, _) = c.run(id).expect("run record");
        if until(&r) {
            return r;
        }
        assert!(
            t.elapsed() < limit,
            "run {id} still {:?} after {limit:?}: {r:?}",
            r.state
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn submitted_id(
    reply: plunge_launch::service::api::Reply,
) -> (String, Option<String>, Option<String>) {
    let (id, endpoint, key, _) = submitted(reply);
    (id, endpoint, key)
}

/// The id, endpoint, key and whether the run is routed, of a submit reply.
fn submitted(
    reply: plunge_launch::service::api::Reply,
) -> (String, Option<String>, Option<String>, bool) {
    match reply {
        plunge_launch::service::api::Reply::Submitted {
            id,
            endpoint,
            key,
            routed,
            ..
        } => (id, endpoint, key, routed),
        r => panic!("not submitted: {r:?}"),
    }
}

/// `plunge run` of `scene` alone into `dir/solo`; then each (solo side, other folder) pair
/// holds the same bits.
fn assert_solo_bits(scene: &Path, dir: &Path, pairs: &[(&str, PathBuf)]) {
    let solo = dir.join("solo");
    let o = plunge_run(scene, &solo);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (side, other) in pairs {
        assert_same_outputs(&solo.join(side), other, TIMINGS);
    }
}

/// Kill the service outright and wait (15 s at most) until none of `pids` runs.
fn kill_service_and_wait_for_nodes(svc: &mut Service, pids: &[u32]) {
    svc.signal_and_wait("KILL");
    let t = Instant::now();
    while pids.iter().any(|&p| alive(p)) {
        assert!(
            t.elapsed() < Duration::from_secs(15),
            "nodes left running after the service died"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn alive(pid: u32) -> bool {
    // A zombie counts as ended.
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| !s.contains(") Z "))
        .unwrap_or(false)
}

/// Two coupled runs submitted at once (a budget of four cores, so both run together)
/// complete, each with the same bits in `dem/` and `fluid/` as a solo `plunge run` of the
/// scene; `plunge submit --watch` exits 0 for a run that is done; `plunge runs` lists both.
#[test]
fn two_runs_submitted_at_once_match_solo_runs() {
    let dir = scratch_dir("service-two");
    // Long enough (about 2 s here) that the two runs overlap even when the second `plunge
    // submit` connects late: with 0.3 s simulated a run took 0.45 s, and under the full
    // suite's load the second submission came 0.45 s after the first, so the first had
    // ended before the second started (this test failed once so, its check being right).
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 1.5")]),
    );
    let svc = Service::start(&dir.join("data"), &["--cores", "4"]);
    let submit = || {
        Command::new(workspace_binary("plunge"))
            .arg("submit")
            .arg(&scene)
            .args(["--service", &svc.endpoint, "--watch"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("plunge submit")
    };
    let (a, b) = (submit(), submit());
    let mut ids = Vec::new();
    for p in [a, b] {
        let o = p.wait_with_output().expect("submit ends");
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(
            o.status.success(),
            "submit --watch: {out}\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let id = out
            .lines()
            .next()
            .expect("the run id first")
            .trim()
            .to_string();
        let last = out.lines().last().expect("watch lines");
        assert!(last.contains(" done ") && last.contains("100%"), "{last}");
        ids.push(id);
    }
    ids.sort();
    assert_eq!(ids, vec!["plunge-0001", "plunge-0002"]);
    let c = svc.client(None);
    let runs = c.runs().expect("runs");
    assert_eq!(runs.len(), 2);
    // Both held their cores at once: each started before the other ended.
    let (r1, r2) = (&runs[0], &runs[1]);
    assert!(runs
        .iter()
        .all(|r| r.state == State::Done && r.reason.is_empty()));
    let overlap = r1.started.expect("started") < r2.ended.expect("ended")
        && r2.started.expect("started") < r1.ended.expect("ended");
    assert!(overlap, "the two runs did not run together: {r1:?} {r2:?}");
    c.close();
    // The service's log has each run's queueing, start and end, with times.
    let log = std::fs::read_to_string(svc.data.join("service.log")).expect("service.log");
    for id in &ids {
        for event in ["queued", "starting", "done"] {
            assert!(
                log.lines()
                    .any(|l| l.contains(&format!("serve: {id} {event}"))),
                "no `{id} {event}` in service.log:\n{log}"
            );
        }
    }
    let runs = svc.data.join("runs");
    let pairs: Vec<(&str, PathBuf)> = ids
        .iter()
        .flat_map(|id| ["dem", "fluid"].map(|side| (side, runs.join(id).join(side))))
        .collect();
    assert_solo_bits(&scene, &dir, &pairs);
}

/// A run whose fluid node is killed (SIGKILL) is marked failed, the reason names the fluid
/// node, and its DEM outputs so far are kept; a second run queued behind it (a budget of
/// two cores) then starts and completes. After SIGINT the service ends with status 0, and
/// a restarted service lists the same runs in the same states. A service killed outright
/// (SIGKILL) while a run goes leaves none of its nodes running (they get SIGINT and stop),
/// and the next service lists that run as failed with the reason.
#[test]
fn killed_participant_fails_its_run_and_a_restarted_service_keeps_its_runs() {
    let dir = scratch_dir("service-kill");
    let long = write_scene(
        &dir,
        "long.toml",
        &bead_scene(&[("duration = 0.6", "duration = 20.0")]),
    );
    let short = write_scene(
        &dir,
        "short.toml",
        &bead_scene(&[("duration = 0.6", "duration = 0.2")]),
    );
    let data = dir.join("data");
    let mut svc = Service::start(&data, &["--cores", "2"]);
    let c = svc.client(None);
    let (victim, _, _) = submitted_id(c.submit(&long, None, None, None, None).expect("submit"));
    let (behind, _, _) = submitted_id(c.submit(&short, None, None, None, None).expect("submit"));
    let r = wait_for(&c, &victim, Duration::from_secs(60), |r| {
        r.state == State::Running
    });
    assert_eq!(
        c.run(&behind).expect("run").0.state,
        State::Queued,
        "over the budget"
    );
    let fluid = r
        .live
        .nodes
        .iter()
        .find(|n| n.label == "fluid")
        .expect("a fluid node");
    assert!(Command::new("kill")
        .args(["-9", &fluid.pid.to_string()])
        .status()
        .expect("kill")
        .success());
    let failed = wait_for(&c, &victim, Duration::from_secs(60), |r| r.state.is_final());
    assert_eq!(failed.state, State::Failed, "{failed:?}");
    assert!(failed.reason.contains("fluid node"), "{}", failed.reason);
    let ledger = std::fs::read_to_string(data.join("runs").join(&victim).join("dem/ledger.csv"))
        .expect("the DEM ledger is kept");
    assert!(
        ledger.lines().count() > 2,
        "ledger rows kept: {}",
        ledger.lines().count()
    );
    let done = wait_for(&c, &behind, Duration::from_secs(60), |r| r.state.is_final());
    assert_eq!(done.state, State::Done, "{done:?}");
    let before = c.runs().expect("runs");
    c.close();
    assert!(svc.signal_and_wait("INT").success(), "SIGINT: a clean stop");

    // A restarted service: the same runs, states and reasons.
    let mut svc = Service::start(&data, &["--cores", "2"]);
    let c = svc.client(None);
    let after = c.runs().expect("runs");
    let brief = |v: &[RunRecord]| -> Vec<(String, State, String)> {
        v.iter()
            .map(|r| (r.id.clone(), r.state, r.reason.clone()))
            .collect()
    };
    assert_eq!(brief(&after), brief(&before));
    // Run ids go on from the last one.
    let (third, _, _) = submitted_id(c.submit(&long, None, None, None, None).expect("submit"));
    assert_eq!(third, "plunge-0003");
    let r = wait_for(&c, &third, Duration::from_secs(60), |r| {
        r.state == State::Running
    });
    let pids: Vec<u32> = r.live.nodes.iter().map(|n| n.pid).collect();
    assert_eq!(pids.len(), 2);
    c.close();
    kill_service_and_wait_for_nodes(&mut svc, &pids);
    let svc = Service::start(&data, &["--cores", "2"]);
    let c = svc.client(None);
    let (r, _) = c.run(&third).expect("run");
    assert_eq!(r.state, State::Failed);
    assert!(r.reason.contains("service ended"), "{}", r.reason);
    assert!(data
        .join("runs")
        .join(&third)
        .join("dem/ledger.csv")
        .exists());
    c.close();
}

/// A run with its fluid role left to an outside participant: a fluid node without the run
/// key is refused (it ends in failure and the run has taken no step), then one given the
/// key (the file `plunge submit --key-out` writes) completes it with the bits of a solo
/// run. A service started with a key answers no client without it, and one with it.
#[test]
fn outside_participant_needs_the_run_key_and_clients_the_service_key() {
    let dir = scratch_dir("service-external");
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 0.3")]),
    );
    let service_key = dir.join("service.key");
    let svc = Service::start(
        &dir.join("data"),
        &["--new-key", service_key.to_str().expect("utf-8")],
    );
    // The key file is written before the service listens.
    let t = Instant::now();
    while RunKey::from_file(&service_key).is_err() {
        assert!(t.elapsed() < Duration::from_secs(10), "no service key file");
        std::thread::sleep(Duration::from_millis(20));
    }
    let key = RunKey::from_file(&service_key).expect("service key");
    let stranger = Client::connect(&svc.endpoint, "plunge", None).expect("session");
    let e = stranger
        .runs()
        .expect_err("no answer without the service key");
    assert!(e.contains("no link"), "{e}");
    stranger.close();

    let c = svc.client(Some(&key));
    let reply = c
        .submit(&scene, Some("fluid"), Some(60.0), None, None)
        .expect("submit");
    let (id, endpoint, run_key) = submitted_id(reply);
    let (endpoint, run_key) = (
        endpoint.expect("an endpoint"),
        run_key.expect("the run key"),
    );
    wait_for(&c, &id, Duration::from_secs(30), |r| {
        r.state == State::Starting
    });
    let err = unkeyed_then_keyed_fluid(
        &svc,
        &c,
        &dir,
        &scene,
        &id,
        "--connect",
        &endpoint,
        &run_key,
    );
    assert!(!err.is_empty(), "the unkeyed node said nothing");
    c.close();
}

/// The outside fluid role of run `id`, joined with `how` (`--connect` or `--router`) at
/// `endpoint`: a fluid node without the run key fails and the run stays at step 0; one with
/// it completes the run, done, with both sides in the bits of a solo `plunge run`. The
/// unkeyed node's error output.
#[allow(clippy::too_many_arguments)]
fn unkeyed_then_keyed_fluid(
    svc: &Service,
    c: &Client,
    dir: &Path,
    scene: &Path,
    id: &str,
    how: &str,
    endpoint: &str,
    run_key: &str,
) -> String {
    let args = ["--run-id", id, how, endpoint, "--peer-timeout", "4"];
    let mut unkeyed = couple_node("fluid-node", scene, &dir.join("unkeyed"), &args, None);
    let (ok, err) = wait_with_deadline(&mut unkeyed, Duration::from_secs(30));
    assert!(
        !ok,
        "a fluid node without the run key joined ({how}): {err}"
    );
    let (r, _) = c.run(id).expect("run");
    assert_eq!((r.state, r.live.step), (State::Starting, 0), "{r:?}");
    let mut keyed = couple_node(
        "fluid-node",
        scene,
        &dir.join("keyed"),
        &args[..4],
        Some(run_key),
    );
    let (ok, keyed_err) = wait_with_deadline(&mut keyed, Duration::from_secs(60));
    assert!(ok, "the keyed fluid node failed: {keyed_err}");
    let r = wait_for(c, id, Duration::from_secs(30), |r| r.state.is_final());
    assert_eq!(r.state, State::Done, "{r:?}");
    let dem = svc.data.join("runs").join(id).join("dem");
    assert_solo_bits(scene, dir, &[("dem", dem), ("fluid", dir.join("keyed"))]);
    err
}

/// `plunge serve --router`: the run's exchange goes through a Zenoh router the service runs
/// on the run's endpoint, and every participant joins it as a client. An outside fluid
/// participant without the run key gets no link through the router; with it, it completes
/// the run with our DEM node (also the router's client), in the bits of a solo `plunge run`.
#[test]
fn a_routed_run_pairs_through_the_services_router_and_only_with_the_key() {
    let dir = scratch_dir("service-router");
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 0.3")]),
    );
    let svc = Service::start(&dir.join("data"), &["--router"]);
    let c = svc.client(None);
    let reply = c
        .submit(&scene, Some("fluid"), Some(60.0), None, None)
        .expect("submit");
    let (id, endpoint, run_key, routed) = submitted(reply);
    assert!(routed, "the reply says the run is routed");
    let (endpoint, run_key) = (
        endpoint.expect("an endpoint"),
        run_key.expect("the run key"),
    );
    let r = wait_for(&c, &id, Duration::from_secs(30), |r| {
        r.state == State::Starting
    });
    assert!(r.routed, "{r:?}");
    let err =
        unkeyed_then_keyed_fluid(&svc, &c, &dir, &scene, &id, "--router", &endpoint, &run_key);
    // Refused by the router's authentication itself: a client session needs a link.
    assert!(err.contains("Unable to connect"), "{err}");
    c.close();
}

/// `plunge agent`: our fluid node started for the service by an agent (as on another host).
/// A run submitted with its fluid role placed on the agent is handed to it once our DEM
/// node has started, the agent's node joins with the run key, the run ends done, and both
/// sides hold the bits of a solo `plunge run`; the agent stops on SIGINT. A placement with
/// no role, or an agent name that is not a name, is refused at submission.
#[test]
fn an_agent_takes_the_role_placed_on_it_and_the_run_has_solo_bits() {
    let dir = scratch_dir("service-agent");
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 0.3")]),
    );
    let svc = Service::start(&dir.join("data"), &[]);
    let agent_data = dir.join("agent");
    let mut agent = Command::new(workspace_binary("plunge"))
        .args(["agent", "hostb", "--service", &svc.endpoint, "--data"])
        .arg(&agent_data)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("plunge agent starts");
    let c = svc.client(None);
    let text = std::fs::read_to_string(&scene).expect("scene");
    let submission = |external: Option<&str>, agent: &str| plunge_launch::service::api::Submit {
        scene_name: "bead.toml".into(),
        scene_toml: text.clone(),
        external: external.map(str::to_string),
        wait: Some(60.0),
        agent: Some(agent.into()),
        ..Default::default()
    };
    let e = c
        .submit_request(&submission(None, "hostb"))
        .expect_err("no role to place");
    assert!(e.contains("external"), "{e}");
    let e = c
        .submit_request(&submission(Some("fluid"), "host b"))
        .expect_err("not a name");
    assert!(e.contains("agent name"), "{e}");
    let (id, _, _) = submitted_id(
        c.submit_request(&submission(Some("fluid"), "hostb"))
            .expect("submit"),
    );
    let r = wait_for(&c, &id, Duration::from_secs(90), |r| r.state.is_final());
    assert_eq!(r.state, State::Done, "{r:?}");
    assert_eq!(r.agent.as_deref(), Some("hostb"));
    c.close();
    let ok = Command::new("kill")
        .args(["-s", "INT", &agent.id().to_string()])
        .status()
        .expect("kill");
    assert!(ok.success());
    let (stopped, err) = wait_with_deadline(&mut agent, Duration::from_secs(15));
    assert!(stopped, "the agent did not stop cleanly: {err}");
    assert!(
        err.contains(&format!("{id}: our fluid node joins")),
        "{err}"
    );
    let dem = svc.data.join("runs").join(&id).join("dem");
    let fluid = agent_data.join(&id).join("fluid");
    assert_solo_bits(&scene, &dir, &[("dem", dem), ("fluid", fluid)]);
}

/// A service killed outright (SIGKILL) while a run with checkpoints goes loses nothing:
/// the next service lists the run failed, `resume` queues it from its last complete
/// checkpoint, and it ends done with `dem/` and `fluid/` in the same bits as the same scene
/// run uninterrupted by `plunge run`. A run without checkpoints is refused a resume, and
/// a done one too.
#[test]
fn a_run_killed_with_its_service_resumes_in_the_bits_of_an_uninterrupted_run() {
    let dir = scratch_dir("service-resume");
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 2.0")]),
    );
    let data = dir.join("data");
    let mut svc = Service::start(&data, &["--cores", "2"]);
    let c = svc.client(None);
    let (id, _, _) = submitted_id(
        c.submit(&scene, None, None, Some(0.2), None)
            .expect("submit"),
    );
    let r = wait_for(&c, &id, Duration::from_secs(60), |r| r.live.time > 0.7);
    let pids: Vec<u32> = r.live.nodes.iter().map(|n| n.pid).collect();
    c.close();
    kill_service_and_wait_for_nodes(&mut svc, &pids);
    let svc = Service::start(&data, &["--cores", "2"]);
    let c = svc.client(None);
    assert_eq!(c.run(&id).expect("run").0.state, State::Failed);
    let step = c.resume(&id).expect("resume");
    assert!(
        step > 0,
        "resumes from a checkpoint past the start: step {step}"
    );
    let r = wait_for(&c, &id, Duration::from_secs(120), |r| r.state.is_final());
    assert_eq!((r.state, r.resumes), (State::Done, 1), "{r:?}");
    let e = c.resume(&id).expect_err("a done run does not resume");
    assert!(e.contains("only a failed or cancelled run"), "{e}");
    // A run without checkpoints: cancelled, then refused a resume, naming the flag.
    let (plain, _, _) = submitted_id(c.submit(&scene, None, None, None, None).expect("submit"));
    c.cancel(&plain).expect("cancel");
    wait_for(&c, &plain, Duration::from_secs(60), |r| r.state.is_final());
    let e = c.resume(&plain).expect_err("no checkpoints");
    assert!(e.contains("--checkpoint-every"), "{e}");
    c.close();
    let run = data.join("runs").join(&id);
    assert_solo_bits(
        &scene,
        &dir,
        &[("dem", run.join("dem")), ("fluid", run.join("fluid"))],
    );
}
