//! Issue 16 item 3: `plunge protocol conform` over real Zenoh on loopback. Both of our
//! nodes pass every rule of their role; a fluid participant with two planted defects
//! (`plunge-broken-fluid`: it re-stamps checksums and never checks the step) fails exactly
//! the five rules those defects break (a flipped bit in the data, the header or the
//! ledger; a skipped or a repeated step) and passes the other 32, so the suite is shown to
//! tell a defect from a conforming peer, one rule at a time.
use plunge_launch::conform::cases::RULES;
use plunge_proto::msg::Role;
use plunge_tests::{scratch_dir, workspace_binary};
use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// Run the suite with `args`; (exit code, rule → PASS/FAIL from the table, the Markdown).
fn conform(tag: &str, args: &[&str]) -> (Option<i32>, Vec<(String, bool)>, String) {
    let dir = scratch_dir(tag);
    let md = dir.join("table.md");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch/scenes/conform.toml");
    let o = Command::new(workspace_binary("plunge"))
        .args(["protocol", "conform", "--scene"])
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("cases"))
        .arg("--markdown")
        .arg(&md)
        .args(args)
        .env_remove("PLUNGE_RUN_KEY")
        .output()
        .expect("plunge runs");
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let rows: Vec<(String, bool)> = out
        .lines()
        .filter_map(|l| {
            let id = l.split_whitespace().next()?;
            if l.contains(" PASS: ") {
                Some((id.to_string(), true))
            } else if l.contains(" FAIL: ") {
                Some((id.to_string(), false))
            } else {
                None
            }
        })
        .collect();
    let md = std::fs::read_to_string(&md).unwrap_or_default();
    (
        o.status.code(),
        rows,
        format!(
            "{md}\n--- stdout\n{out}\n--- stderr\n{}",
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

/// How many rules apply to a participant of `role` in a keyed run: every one of them must
/// have a row.
fn rules_of(role: Role) -> usize {
    RULES.iter().filter(|r| r.roles.contains(&role)).count()
}

fn failed(rows: &[(String, bool)]) -> BTreeSet<&str> {
    rows.iter()
        .filter(|(_, ok)| !ok)
        .map(|(id, _)| id.as_str())
        .collect()
}

#[test]
fn our_dem_node_passes_every_rule_of_its_role() {
    let (code, rows, all) = conform("conform-dem", &["--ours", "dem"]);
    assert_eq!(failed(&rows), BTreeSet::new(), "{all}");
    // Every rule that applies to a DEM participant in a keyed run was judged.
    assert_eq!(rows.len(), rules_of(Role::Dem), "{all}");
    assert_eq!(code, Some(0), "{all}");
    assert!(
        all.contains("| `frame.checksum` | Checksum |"),
        "the Markdown table: {all}"
    );
}

#[test]
fn our_fluid_node_passes_every_rule_of_its_role() {
    let (code, rows, all) = conform("conform-fluid", &["--ours", "fluid"]);
    assert_eq!(failed(&rows), BTreeSet::new(), "{all}");
    assert_eq!(rows.len(), rules_of(Role::Fluid), "{all}");
    assert_eq!(code, Some(0), "{all}");
}

#[test]
fn a_participant_with_planted_defects_fails_exactly_the_rules_it_breaks() {
    let bin = workspace_binary("plunge-broken-fluid");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch/scenes/conform.toml");
    let cmd = format!(
        "{} {} --run-id {{run_id}} --connect {{endpoint}} --peer-timeout 20",
        bin.display(),
        scene.display()
    );
    let (code, rows, all) = conform("conform-broken", &["--role", "fluid", "--command", &cmd]);
    assert_eq!(
        failed(&rows),
        BTreeSet::from([
            "frame.checksum",
            "frame.header",
            "frame.ledger",
            "frame.step-skip",
            "frame.duplicate"
        ]),
        "{all}"
    );
    assert_eq!(rows.len(), rules_of(Role::Fluid), "{all}");
    assert_eq!(code, Some(1), "a failed rule fails the command: {all}");
}
