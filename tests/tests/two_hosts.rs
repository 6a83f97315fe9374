//! Participants on two hosts (issue 18 item 2): two network namespaces made by the test,
//! joined by a veth pair with addresses of their own (10.231.N.1 and .2/24), each with
//! its own loopback. `plunge serve` runs in the first with our DEM node; the user in the
//! second submits over the veth, takes the fluid role with our fluid node (an outside
//! participant with the run key, `--allow-remote`), and watches the run to its end. The
//! run ends in the same bits as the same scene run by `plunge run` on one host. And the
//! namespaces are really apart: the service cannot be reached from the second host at
//! 127.0.0.1. Then the same through the router the service runs for the run (`--router`),
//! and with the fluid role placed on an agent on the second host (`plunge agent`). Needs root (CAP_NET_ADMIN, CAP_SYS_ADMIN) and iproute2, so it is not part
//! of a plain `cargo test`: `scripts/check-two-hosts.sh` runs it (in CI, as root).
use plunge_tests::{
    assert_same_outputs, bead_scene, plunge_run, scratch_dir, workspace_binary, write_scene,
};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

const TIMINGS: &[&str] = &["counters.txt", "run.log"];

fn ip(args: &[&str]) {
    let o = Command::new("ip")
        .args(args)
        .output()
        .expect("ip (iproute2) runs");
    assert!(
        o.status.success(),
        "ip {}: {} (this test needs root and iproute2)",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Two namespaces joined by a veth pair; deleted when dropped.
struct Hosts {
    names: [String; 2],
    addrs: [String; 2],
}

impl Hosts {
    fn make() -> Hosts {
        // Names and a /24 of their own per pair (two tests of one process run at once).
        static MADE: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let k = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 3;
        let n = (std::process::id() % 80) * 3 + 1 + k;
        let names = [format!("plunge-a{n}"), format!("plunge-b{n}")];
        let addrs = [format!("10.231.{n}.1"), format!("10.231.{n}.2")];
        for name in &names {
            let _ = Command::new("ip").args(["netns", "del", name]).output();
        }
        let (va, vb) = (format!("pva{n}"), format!("pvb{n}"));
        ip(&["netns", "add", &names[0]]);
        ip(&["netns", "add", &names[1]]);
        let hosts = Hosts { names, addrs };
        ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb]);
        for (k, dev) in [&va, &vb].into_iter().enumerate() {
            let ns = &hosts.names[k];
            ip(&["link", "set", dev, "netns", ns]);
            ip(&[
                "-n",
                ns,
                "addr",
                "add",
                &format!("{}/24", hosts.addrs[k]),
                "dev",
                dev,
            ]);
            ip(&["-n", ns, "link", "set", dev, "up"]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        hosts
    }

    /// `BIN ARGS…` on host `k`.
    fn command(&self, k: usize, bin: &str, args: &[&str]) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.names[k]])
            .arg(workspace_binary(bin))
            .args(args)
            .env_remove(plunge_proto::auth::KEY_ENV);
        c
    }

    fn output(&self, k: usize, bin: &str, args: &[&str]) -> Output {
        self.command(k, bin, args).output().expect("runs")
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for name in &self.names {
            let _ = Command::new("ip").args(["netns", "del", name]).output();
        }
    }
}

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
#[ignore = "needs root and iproute2: scripts/check-two-hosts.sh runs it (CI does)"]
fn a_run_across_two_hosts_has_the_bits_of_one_host() {
    across_two_hosts(Mode::Direct);
}

/// The same through the Zenoh router the service runs for the run (`plunge serve
/// --router`): our DEM node on host A and the fluid node on host B both dial out to it as
/// its clients; neither listens.
#[test]
#[ignore = "needs root and iproute2: scripts/check-two-hosts.sh runs it (CI does)"]
fn a_run_across_two_hosts_through_the_services_router_has_the_bits_of_one_host() {
    across_two_hosts(Mode::Router);
}

/// The fluid role placed on an agent on host B (`plunge agent`): the agent dials the
/// service, takes the role when the run starts and runs our fluid node for it; the user
/// only submits with `--agent` and watches.
#[test]
#[ignore = "needs root and iproute2: scripts/check-two-hosts.sh runs it (CI does)"]
fn a_role_placed_on_an_agent_on_the_other_host_has_the_bits_of_one_host() {
    across_two_hosts(Mode::Agent);
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    /// The user starts the fluid node on host B, which connects to our DEM node.
    Direct,
    /// The same through the service's router.
    Router,
    /// An agent on host B starts the fluid node.
    Agent,
}

fn across_two_hosts(mode: Mode) {
    let router = mode == Mode::Router;
    let dir = scratch_dir(match mode {
        Mode::Direct => "two-hosts",
        Mode::Router => "two-hosts-router",
        Mode::Agent => "two-hosts-agent",
    });
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 0.3")]),
    );
    let s = |p: &std::path::Path| p.to_str().expect("utf-8").to_string();
    let hosts = Hosts::make();
    let service_ep = format!("tcp/{}:7450", hosts.addrs[0]);
    let service_key = s(&dir.join("service.key"));

    // The service on host A, reachable over the veth, runs bound to host A's address.
    let data = s(&dir.join("data"));
    let mut args = vec![
        "serve",
        "--data",
        &data,
        "--listen",
        &service_ep,
        "--run-host",
        &hosts.addrs[0],
        "--allow-remote",
        "--new-key",
        &service_key,
    ];
    if router {
        args.push("--router");
    }
    let mut serve = hosts.command(0, "plunge", &args);
    let mut serve = serve
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("serve");
    let err = serve.stderr.take().expect("stderr");
    let serve = Killed(serve);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(err).lines().map_while(Result::ok) {
            eprintln!("[service] {line}");
            if line.starts_with("serve: service ") {
                let _ = tx.send(());
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(30))
        .expect("the service says it is up");

    // Host B cannot reach host A's loopback: the hosts are apart.
    let o = hosts.output(
        1,
        "plunge",
        &[
            "runs",
            "--service",
            "tcp/127.0.0.1:7450",
            "--key-file",
            &service_key,
        ],
    );
    assert!(
        !o.status.success() && text(&o).contains("no link"),
        "{}",
        text(&o)
    );

    if mode == Mode::Agent {
        let agent_data = s(&dir.join("agent"));
        let mut agent = hosts.command(
            1,
            "plunge",
            &[
                "agent",
                "b",
                "--service",
                &service_ep,
                "--key-file",
                &service_key,
                "--data",
                &agent_data,
                "--allow-remote",
            ],
        );
        let agent = Killed(
            agent
                .stdout(Stdio::null())
                .stderr(Stdio::inherit())
                .spawn()
                .expect("agent"),
        );
        // From host B: submit with the fluid role placed on the agent, and watch.
        let o = hosts.output(
            1,
            "plunge",
            &[
                "submit",
                &s(&scene),
                "--service",
                &service_ep,
                "--key-file",
                &service_key,
                "--external",
                "fluid",
                "--agent",
                "b",
                "--wait",
                "60",
                "--watch",
            ],
        );
        assert!(o.status.success(), "submit --watch: {}", text(&o));
        assert!(text(&o).contains(" done "), "{}", text(&o));
        let id = String::from_utf8_lossy(&o.stdout)
            .lines()
            .next()
            .expect("the run id first")
            .trim()
            .to_string();
        drop(agent);
        drop(serve);
        assert_bits_of_one_host(
            &scene,
            &dir,
            &id,
            &dir.join("agent").join(&id).join("fluid"),
        );
        return;
    }

    // From host B: submit with the fluid role left to us, take it with our fluid node.
    let run_key = s(&dir.join("run.key"));
    let o = hosts.output(
        1,
        "plunge",
        &[
            "submit",
            &s(&scene),
            "--service",
            &service_ep,
            "--key-file",
            &service_key,
            "--external",
            "fluid",
            "--wait",
            "60",
            "--key-out",
            &run_key,
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let id = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    let how = if router { "--router" } else { "--connect" };
    let endpoint = stderr
        .split_whitespace()
        .skip_while(|w| *w != how)
        .nth(1)
        .unwrap_or_else(|| panic!("the endpoint to join with {how}: {stderr}"))
        .to_string();
    assert!(endpoint.contains(&hosts.addrs[0]), "{endpoint}");
    let fluid_out = dir.join("fluid-on-b");
    let o = hosts.output(
        1,
        "fluid-node",
        &[
            "couple",
            &s(&scene),
            "--out",
            &s(&fluid_out),
            "--run-id",
            &id,
            how,
            &endpoint,
            "--key-file",
            &run_key,
            "--allow-remote",
        ],
    );
    assert!(o.status.success(), "the fluid node on host B: {}", text(&o));
    let o = hosts.output(
        1,
        "plunge",
        &[
            "watch",
            &id,
            "--service",
            &service_ep,
            "--key-file",
            &service_key,
        ],
    );
    assert!(o.status.success(), "watch: {}", text(&o));
    assert!(text(&o).contains(" done "), "{}", text(&o));
    drop(serve);

    // The same scene on one host.
    assert_bits_of_one_host(&scene, &dir, &id, &fluid_out);
}

/// `plunge run` of `scene` on one host into `dir/solo`: the service's DEM outputs of run `id`
/// (under `dir/data`) and the fluid outputs in `fluid` hold the same bits.
fn assert_bits_of_one_host(
    scene: &std::path::Path,
    dir: &std::path::Path,
    id: &str,
    fluid: &std::path::Path,
) {
    let solo = dir.join("solo");
    let o = plunge_run(scene, &solo);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_outputs(
        &solo.join("dem"),
        &dir.join("data/runs").join(id).join("dem"),
        TIMINGS,
    );
    assert_same_outputs(&solo.join("fluid"), fluid, TIMINGS);
}
