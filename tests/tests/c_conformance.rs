//! Issue 15 item 1: `plunge protocol conform` against participants built on the C library
//! (`link-c/examples`), one per role: a participant built on the library keeps every rule
//! of docs/protocol.md. (The suite found two slips of the examples, the time stamp of a
//! serial fluid frame and the exit status of a refused handshake, and two checks the
//! library lacked, the expected grid and a frame's time; all fixed.) Its own test binary,
//! so the suite's loopback ports do not race the other pairing tests.
use plunge_proto::msg::Role;
use plunge_tests::{compile_c_example, scratch_dir, workspace_binary};
use std::process::Command;

#[test]
fn participants_built_on_the_c_library_keep_every_protocol_rule() {
    let dir = scratch_dir("c-conform");
    let fluid = compile_c_example("prescribed_flow", &dir);
    let dem = compile_c_example("empty_dem", &dir);
    for (role, who, command) in [
        (
            "fluid",
            Role::Fluid,
            format!(
                "{} connect {{endpoint}} {{run_id}} 4 4 10 0.01 0 0 0 998.2 1.0034e-6",
                fluid.display()
            ),
        ),
        (
            "dem",
            Role::Dem,
            format!(
                "{} {{endpoint}} {{run_id}} 12 0.002 serial 4 4 10 0.01",
                dem.display()
            ),
        ),
    ] {
        let o = Command::new(workspace_binary("plunge"))
            .args([
                "protocol",
                "conform",
                "--role",
                role,
                "--command",
                &command,
                "--out",
            ])
            .arg(dir.join(format!("conform-{role}")))
            .env_remove("CARGO")
            .output()
            .expect("plunge runs");
        let table = String::from_utf8_lossy(&o.stdout);
        let rules = plunge_launch::conform::cases::RULES
            .iter()
            .filter(|r| r.roles.contains(&who))
            .count();
        assert!(
            o.status.success()
                && table.contains(&format!("{rules} passed, 0 failed, 0 not judged")),
            "{role}: {table}\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
