//! `plunge agent`: our nodes on another host, started for a service. The agent dials the
//! service (so it works from behind a firewall that only lets connections out), asks for a
//! role every half second (`agent/<name>/take`), and for each one it gets writes the scene
//! into its data folder and starts our node for the role with the run's id, endpoint (or
//! router) and key, as an outside participant started by hand would be (docs/service.md,
//! "Agents"). The run's state is tracked by the service through our node on its host; the
//! agent's node keeps its outputs under `DATA/<run>/<role>/`.
use crate::nodes::NodeBinaries;
use crate::service::api::Job;
use crate::service::client::Client;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// How an agent works.
pub struct AgentOptions {
    /// Its name (runs are placed on it with `plunge submit --agent NAME`).
    pub name: String,
    /// Where the runs' outputs go: `DATA/<run>/<role>/`.
    pub data: PathBuf,
    /// Our node programs.
    pub bins: NodeBinaries,
    /// Pass `--allow-remote` to the nodes (a service on another host).
    pub allow_remote: bool,
}

/// The node command for `job`, its outputs under `dir`.
pub fn node_command(job: &Job, scene: &Path, dir: &Path, o: &AgentOptions) -> Command {
    let (bin, extra): (&Path, &[&str]) = match job.role.as_str() {
        "dem" => (&o.bins.dem, &["--progress-lines"]),
        _ => (&o.bins.fluid, &[]),
    };
    let mut c = Command::new(bin);
    c.arg("couple")
        .arg(scene)
        .arg("--out")
        .arg(dir.join(&job.role))
        .args(["--run-id", &job.id])
        .arg(if job.routed { "--router" } else { "--connect" })
        .arg(&job.endpoint)
        .args(extra)
        .env(plunge_proto::auth::KEY_ENV, &job.key);
    if let Some(t) = job.wait {
        c.arg("--peer-timeout").arg(format!("{t}"));
    }
    if let Some(ms) = job.lease_ms {
        c.arg("--lease-ms").arg(ms.to_string());
    }
    if o.allow_remote {
        c.arg("--allow-remote");
    }
    c
}

/// Serve as agent until `stop`: take roles and run our nodes for them; a node still running
/// at the stop is interrupted (it stops cleanly at its next step and keeps its outputs).
pub fn run_agent(client: &Client, o: &AgentOptions, stop: &Arc<AtomicBool>) -> Result<(), String> {
    if let Err(e) = plunge_proto::keys::validate_run_id(&o.name) {
        return Err(format!("agent name `{}`: {e}", o.name));
    }
    std::fs::create_dir_all(&o.data).map_err(|e| format!("{}: {e}", o.data.display()))?;
    eprintln!(
        "agent: `{}` takes roles, outputs in {}",
        o.name,
        o.data.display()
    );
    let mut running: Vec<(String, Child)> = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        running.retain_mut(|(id, child)| match child.try_wait() {
            Ok(Some(status)) => {
                eprintln!("agent: {id}: our node ended ({status})");
                false
            }
            Ok(None) => true,
            Err(e) => {
                eprintln!("agent: {id}: {e}");
                false
            }
        });
        match client.take(&o.name) {
            Ok(Some(job)) => {
                let dir = o.data.join(&job.id);
                std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
                let scene = dir.join("scene.toml");
                std::fs::write(&scene, &job.scene_toml)
                    .map_err(|e| format!("{}: {e}", scene.display()))?;
                match node_command(&job, &scene, &dir, o).spawn() {
                    Ok(child) => {
                        eprintln!(
                            "agent: {}: our {} node joins {} ({})",
                            job.id, job.role, job.endpoint, job.scene_name
                        );
                        running.push((job.id, child));
                    }
                    Err(e) => {
                        eprintln!("agent: {}: cannot start the {} node: {e}", job.id, job.role)
                    }
                }
            }
            Ok(None) => {}
            // A service away for a moment: keep asking.
            Err(e) => eprintln!("agent: {e}"),
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    for (id, child) in &mut running {
        crate::supervise::send_signal(child, libc::SIGINT);
        let _ = child.wait();
        eprintln!("agent: {id}: our node stopped with the agent");
    }
    Ok(())
}
