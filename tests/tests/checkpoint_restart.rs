//! Issue 14: checkpoint and restart. A run resumed from a checkpoint ends in the same bits
//! as the run that never stopped (outputs cut back to the checkpoint and continued), for a
//! coupled run over real Zenoh (both schemes), a coupled run killed with SIGKILL at a
//! random moment, and a dry run. A torn checkpoint is passed over for the one before; a
//! changed scene and a pair that would resume from different steps are refused, naming
//! what differs.
use plunge_tests::{
    assert_ok, assert_same_outputs, couple_node, free_port, plunge_run, scratch_dir, shipped_scene,
    wait_with_deadline, workspace_binary, write_scene,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Files that differ from run to run whatever the physics (logs, wall times, the scene
/// copy's folder of checkpoints are compared separately).
const VOLATILE: &[&str] = &[
    "run.log",
    "counters.txt",
    "launch.log",
    "manifest.toml",
    "dem.ckpt",
    "fluid.ckpt",
];

fn plunge(args: &[&str], extra: &[&Path]) -> std::process::Output {
    Command::new(workspace_binary("plunge"))
        .args(args)
        .args(extra)
        .arg("--quiet")
        .env_remove("CARGO")
        .output()
        .expect("plunge runs")
}

fn step_folders(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("checkpoints"))
        .expect("checkpoint folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    v.sort();
    v
}

/// Run `scene` into `dir/a` plainly and into `dir/b` with a checkpoint every `every` s;
/// returns both folders and b's step folders.
fn reference_and_checkpointed(
    dir: &Path,
    scene: &Path,
    every: &str,
) -> (PathBuf, PathBuf, Vec<PathBuf>) {
    let (a, b) = (dir.join("a"), dir.join("b"));
    assert_ok(&plunge_run(scene, &a));
    assert_ok(&plunge(
        &["run", "--checkpoint-every", every, "--out"],
        &[&b, scene],
    ));
    let steps = step_folders(&b);
    (a, b, steps)
}

/// The wet dump (the README's main job) cut to `duration` s, with `edits`.
fn wet_dump(dir: &Path, duration: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut all = vec![("duration = 1.0", duration)];
    all.extend_from_slice(edits);
    write_scene(dir, "wet.toml", &shipped_scene("wet_dump.toml", &all))
}

#[test]
fn a_coupled_run_restarted_from_an_early_checkpoint_ends_in_the_same_bits() {
    for scheme in ["serial", "parallel"] {
        let dir = scratch_dir(&format!("restart-{scheme}"));
        let to = format!("scheme = \"{scheme}\"");
        let scene = wet_dump(
            &dir,
            "duration = 0.3",
            &[("scheme = \"parallel\"", to.as_str())],
        );
        let (a, b, steps) = reference_and_checkpointed(&dir, &scene, "0.1");
        assert_eq!(
            steps.len(),
            3,
            "checkpoints at 0.1, 0.2 and 0.3 − 1 step: {steps:?}"
        );
        // The last checkpoint is torn (its fluid file cut short, as by a crash while it was
        // being written without the rename), the middle one gone: the restart must pass
        // over the torn one and resume from the first, 2/3 of the run before the end.
        let torn = steps[2].join("fluid.ckpt");
        let bytes = std::fs::read(&torn).expect("read");
        std::fs::write(&torn, &bytes[..bytes.len() / 2]).expect("tear");
        std::fs::remove_dir_all(&steps[1]).expect("remove");
        let o = plunge(&["run", "--restart"], &[&b]);
        assert_ok(&o);
        let said = String::from_utf8_lossy(&o.stderr);
        assert!(
            said.contains(&format!("resuming {} at step 99", b.display())),
            "{said}"
        );
        std::fs::remove_dir_all(b.join("checkpoints")).expect("remove");
        assert_same_outputs(&a, &b, VOLATILE);
        let log = std::fs::read_to_string(b.join("dem").join("run.log")).expect("run.log");
        assert!(
            log.contains("restarted from") && log.contains("at step 99"),
            "{log}"
        );
    }
}

/// The DEM node of a checkpointing run is killed with SIGKILL at a moment drawn from the
/// clock (between 0 and 1.5 s after its first checkpoint is whole), mid-step and
/// mid-write as it may be; the fluid node finds its peer gone. The restart from what was
/// left ends in the bits of the run that was never killed.
#[test]
fn a_run_killed_with_sigkill_and_restarted_ends_in_the_same_bits() {
    let dir = scratch_dir("restart-killed");
    let scene = wet_dump(&dir, "duration = 0.5", &[]);
    let (a, b) = (dir.join("a"), dir.join("b"));
    assert_ok(&plunge_run(&scene, &a));
    let mut launcher = Command::new(workspace_binary("plunge"))
        .args(["run", "--checkpoint-every", "0.05", "--quiet", "--out"])
        .arg(&b)
        .arg(&scene)
        .env_remove("CARGO")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("plunge starts");
    let t = Instant::now();
    while first_whole_checkpoint(&b).is_none() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "no checkpoint in 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let delay = Duration::from_millis(u64::from(nanos % 1500));
    std::thread::sleep(delay);
    let dem = dem_node_of(&b).expect("the DEM node of the run is running");
    let killed = Command::new("kill")
        .args(["-KILL", &dem.to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success(), "SIGKILL the DEM node");
    let status = launcher.wait().expect("the launcher ends");
    assert!(!status.success(), "a killed run must not report success");
    let o = plunge(&["run", "--restart"], &[&b]);
    assert_ok(&o);
    eprintln!(
        "killed {delay:?} after the first checkpoint; {}",
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .find(|l| l.contains("resuming"))
            .unwrap_or("")
    );
    std::fs::remove_dir_all(b.join("checkpoints")).expect("remove");
    assert_same_outputs(&a, &b, VOLATILE);
}

/// The first step folder of `out` whose two files are both in place (each appears whole
/// or not at all: written aside and renamed).
fn first_whole_checkpoint(out: &Path) -> Option<(u64, PathBuf)> {
    let dir = out.join("checkpoints");
    if !dir.is_dir() {
        return None;
    }
    step_folders(out).into_iter().find_map(|p| {
        let step = p
            .file_name()?
            .to_str()?
            .strip_prefix("step-")?
            .parse()
            .ok()?;
        (p.join("dem.ckpt").exists() && p.join("fluid.ckpt").exists()).then_some((step, p))
    })
}

/// The pid of the `dem-node couple … --out OUT/dem …` process.
fn dem_node_of(out: &Path) -> Option<i32> {
    let want = out.join("dem");
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<i32>().ok()) else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
        let is_dem = args.first().is_some_and(|a| a.ends_with(b"dem-node"));
        if is_dem
            && args
                .iter()
                .any(|a| *a == want.as_os_str().as_encoded_bytes())
        {
            return Some(pid);
        }
    }
    None
}

#[test]
fn a_dry_run_restarted_ends_in_the_same_bits() {
    let dir = scratch_dir("restart-dry");
    let scene = write_scene(&dir, "dry.toml", &shipped_scene("dry_dump.toml", &[]));
    let (a, b, steps) = reference_and_checkpointed(&dir, &scene, "0.1");
    assert!(steps.len() >= 5, "{steps:?}");
    for s in &steps[1..] {
        std::fs::remove_dir_all(s).expect("remove");
    }
    assert_ok(&plunge(&["run", "--restart"], &[&b]));
    std::fs::remove_dir_all(b.join("checkpoints")).expect("remove");
    assert_same_outputs(&a, &b, VOLATILE);
}

#[test]
fn a_restart_refuses_a_changed_scene_and_names_the_key() {
    let dir = scratch_dir("restart-changed");
    let scene = write_scene(&dir, "dry.toml", &shipped_scene("dry_dump.toml", &[]));
    let b = dir.join("b");
    assert_ok(&plunge(
        &["run", "--checkpoint-every", "0.2", "--out"],
        &[&b, &scene],
    ));
    let text = std::fs::read_to_string(&scene).expect("scene");
    std::fs::write(&scene, text.replace("duration = 0.6", "duration = 0.7")).expect("edit");
    let o = plunge(&["run", "--restart"], &[&b]);
    assert_eq!(o.status.code(), Some(2), "a refused restart is bad input");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("has changed since the checkpoints were written")
            && err.contains("`run.duration`"),
        "{err}"
    );
    // The node itself refuses a checkpoint of another scene too (a restart by hand).
    let ckpt = step_folders(&b)[0].join("dem.ckpt");
    let o = Command::new(workspace_binary("dem-node"))
        .args(["run", "--quiet", "--out"])
        .arg(dir.join("c"))
        .arg("--restart")
        .arg(&ckpt)
        .arg(&scene)
        .output()
        .expect("dem-node runs");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("was written for another scene"), "{err}");
}

/// A DEM node resumed from a checkpoint and a fluid node started afresh would pair
/// frames of different steps: the handshake refuses it on both sides, naming the steps.
#[test]
fn nodes_that_would_resume_from_different_steps_are_refused_at_the_handshake() {
    let dir = scratch_dir("restart-mismatch");
    let scene = wet_dump(&dir, "duration = 0.1", &[]);
    let b = dir.join("b");
    assert_ok(&plunge(
        &["run", "--checkpoint-every", "0.05", "--out"],
        &[&b, &scene],
    ));
    let (step, first) = first_whole_checkpoint(&b).expect("a checkpoint");
    let ckpt = first.join("dem.ckpt");
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let run = ["--run-id", "mismatch"];
    let mut fluid = couple_node(
        "fluid-node",
        &scene,
        &dir.join("f"),
        &[&run[..], &["--listen", &ep]].concat(),
        None,
    );
    let ck = ckpt.to_string_lossy().into_owned();
    let mut dem = couple_node(
        "dem-node",
        &scene,
        &b.join("dem"),
        &[&run[..], &["--connect", &ep, "--restart", &ck]].concat(),
        None,
    );
    let (ok_d, err_d) = wait_with_deadline(&mut dem, Duration::from_secs(30));
    let (ok_f, err_f) = wait_with_deadline(&mut fluid, Duration::from_secs(30));
    assert!(!ok_d && !ok_f);
    for err in [&err_d, &err_f] {
        assert!(
            err.contains(&format!("resumes at step {step} from a checkpoint"))
                && err.contains("starts at step 0"),
            "{err}"
        );
    }
}
