//! Start the nodes of a run as child processes, forward their logs (prefixed, and into
//! `launch.log`), draw one progress bar from the DEM node's `progress` lines, and stop
//! everything cleanly: Ctrl-C is passed on as SIGINT (each node stops at its next step and
//! keeps its outputs); when one node fails, the other is given a few seconds to notice
//! (it does, through the peer's liveliness token) and is then killed.
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// One node to start.
pub struct NodeSpec {
    /// Name in messages (`dem`, `fluid`).
    pub label: &'static str,
    /// The command to start.
    pub command: Command,
    /// Parse `progress STEP STEPS TIME` lines from its stdout.
    pub progress: bool,
}

/// A run as its supervisor sees it while it goes: what `plunge watch` shows (the service
/// reads it; `plunge run` draws its bar from the same lines).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Live {
    /// The DEM node's last `progress` line: step, steps in all, simulated time (s).
    pub step: u64,
    /// Steps in the run (0 until the first progress line).
    pub steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Each node started: label, process id, and `running` or how it ended.
    pub nodes: Vec<NodeLive>,
    /// The last line a node wrote that says why it stopped or warns.
    pub last_reason: String,
}

/// One node of a [`Live`] run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NodeLive {
    /// `dem` or `fluid`.
    pub label: String,
    /// Its process id.
    pub pid: u32,
    /// `running`, `exit status: N`, `killed`.
    pub state: String,
}

/// How to supervise: a progress bar on stderr, a [`Live`] record to keep current, and
/// whether the nodes stop (SIGINT, keeping their outputs) when the supervising thread
/// ends without stopping them (a service killed outright leaves no orphans).
#[derive(Debug, Clone, Default)]
pub struct Supervision {
    /// Draw a progress bar (and forward every node line to stderr).
    pub show_bar: bool,
    /// Kept current from the nodes' progress lines and ends.
    pub live: Option<Arc<Mutex<Live>>>,
    /// Linux PR_SET_PDEATHSIG: each node gets SIGINT when this thread's process dies.
    pub stop_with_parent: bool,
}

fn update(live: &Option<Arc<Mutex<Live>>>, f: impl FnOnce(&mut Live)) {
    if let Some(l) = live {
        if let Ok(mut l) = l.lock() {
            f(&mut l);
        }
    }
}

/// How each node ended.
#[derive(Debug)]
pub struct Outcome {
    /// Name in messages.
    pub label: &'static str,
    /// Exit status, if it ended.
    pub status: Option<ExitStatus>,
    /// Whether the launcher killed it.
    pub killed: bool,
}

impl Outcome {
    /// Whether it ended with status 0 and was not killed.
    pub fn ok(&self) -> bool {
        self.status.is_some_and(|s| s.success())
    }
}

/// Send `sig` to our child process `child` (a no-op for one that has ended).
pub fn send_signal(child: &Child, sig: i32) {
    if let Ok(pid) = i32::try_from(child.id()) {
        // SAFETY: kill(2) on our own child's pid; no memory is touched.
        unsafe {
            libc::kill(pid, sig);
        }
    }
}

/// A node's line that says why it stopped or warns (shown on stderr even without a bar).
fn is_a_reason(line: &str) -> bool {
    ["error:", "warning:", "stopped:", "refused"]
        .iter()
        .any(|w| line.contains(w))
}

/// Run the nodes to the end; `log` collects every forwarded line.
pub fn supervise(
    nodes: Vec<NodeSpec>,
    log_path: &Path,
    stop: Arc<AtomicBool>,
    how: &Supervision,
) -> Result<Vec<Outcome>, String> {
    let show_bar = how.show_bar;
    let log = Arc::new(Mutex::new(
        // Appended: a restarted run keeps the log of the run it continues (a fresh run
        // removes the old one first).
        std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(log_path)
            .map_err(|e| format!("cannot create {}: {e}", log_path.display()))?,
    ));
    let bar = if show_bar {
        let b = ProgressBar::with_draw_target(Some(1), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% {msg} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let mut children: Vec<(&'static str, Child)> = Vec::new();
    let mut readers = Vec::new();
    for mut n in nodes {
        n.command.stdout(Stdio::piped()).stderr(Stdio::piped());
        if how.stop_with_parent {
            // SAFETY: prctl(2) is async-signal-safe and touches no memory of ours; it runs
            // in the child between fork and exec. The "parent" is this thread, which waits
            // for the node below, so the signal comes only when the process dies.
            unsafe {
                n.command.pre_exec(|| {
                    libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGINT);
                    Ok(())
                });
            }
        }
        let mut child = n.command.spawn().map_err(|e| {
            for (_, c) in children.iter_mut() {
                let _ = c.kill();
            }
            format!("cannot start the {} node: {e}", n.label)
        })?;
        let label = n.label;
        update(&how.live, |l| {
            l.nodes.push(NodeLive {
                label: label.into(),
                pid: child.id(),
                state: "running".into(),
            })
        });
        if let Some(err) = child.stderr.take() {
            let (bar, log, live) = (bar.clone(), log.clone(), how.live.clone());
            readers.push(std::thread::spawn(move || {
                for line in BufReader::new(err).lines().map_while(Result::ok) {
                    let line = format!("[{label}] {line}");
                    if is_a_reason(&line) {
                        update(&live, |l| l.last_reason = line.clone());
                    }
                    if show_bar {
                        bar.println(&line);
                    } else if is_a_reason(&line) {
                        // No terminal (scripts, CI): the reason a node stopped still reaches
                        // the user, not only launch.log (issue 14).
                        let _ = writeln!(std::io::stderr(), "{line}");
                    }
                    if let Ok(mut f) = log.lock() {
                        let _ = writeln!(f, "{line}");
                    }
                }
            }));
        }
        if let Some(out) = child.stdout.take() {
            let (bar, log, progress) = (bar.clone(), log.clone(), n.progress);
            let live = how.live.clone();
            readers.push(std::thread::spawn(move || {
                for line in BufReader::new(out).lines().map_while(Result::ok) {
                    let mut it = line.split_whitespace();
                    if progress && it.next() == Some("progress") {
                        let step = it.next().and_then(|s| s.parse::<u64>().ok());
                        let total = it.next().and_then(|s| s.parse::<u64>().ok());
                        let t = it.next().and_then(|s| s.parse::<f64>().ok());
                        if let (Some(step), Some(total), Some(t)) = (step, total, t) {
                            bar.set_length(total);
                            bar.set_position(step);
                            bar.set_message(format!("t = {t:.4} s"));
                            update(&live, |l| {
                                (l.step, l.steps, l.time) = (step, total, t);
                            });
                        }
                        continue;
                    }
                    let line = format!("[{label}] {line}");
                    bar.println(&line);
                    if let Ok(mut f) = log.lock() {
                        let _ = writeln!(f, "{line}");
                    }
                }
            }));
        }
        children.push((label, child));
    }

    let mut outcomes: Vec<Option<Outcome>> = children.iter().map(|_| None).collect();
    let mut first_failure: Option<Instant> = None;
    let mut interrupted_at: Option<Instant> = None;
    let grace = Duration::from_secs(5);
    loop {
        for (k, (label, child)) in children.iter_mut().enumerate() {
            if outcomes[k].is_none() {
                if let Ok(Some(st)) = child.try_wait() {
                    if !st.success() && first_failure.is_none() {
                        first_failure = Some(Instant::now());
                    }
                    outcomes[k] = Some(Outcome {
                        label,
                        status: Some(st),
                        killed: false,
                    });
                }
            }
        }
        if outcomes.iter().all(Option::is_some) {
            break;
        }
        if stop.load(Ordering::Relaxed) && interrupted_at.is_none() {
            interrupted_at = Some(Instant::now());
            for (k, (_, child)) in children.iter().enumerate() {
                if outcomes[k].is_none() {
                    send_signal(child, libc::SIGINT);
                }
            }
        }
        let overdue = [first_failure, interrupted_at]
            .iter()
            .flatten()
            .any(|t| t.elapsed() > grace);
        if overdue {
            for (k, (label, child)) in children.iter_mut().enumerate() {
                if outcomes[k].is_none() {
                    let _ = child.kill();
                    outcomes[k] = Some(Outcome {
                        label,
                        status: child.wait().ok(),
                        killed: true,
                    });
                }
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    for r in readers {
        let _ = r.join();
    }
    bar.finish_and_clear();
    let outcomes: Vec<Outcome> = outcomes.into_iter().flatten().collect();
    update(&how.live, |l| {
        for (n, o) in l.nodes.iter_mut().zip(&outcomes) {
            n.state = match (o.killed, o.status) {
                (true, _) => "killed".into(),
                (false, Some(s)) => s.to_string(),
                (false, None) => "unknown".into(),
            };
        }
    });
    Ok(outcomes)
}
