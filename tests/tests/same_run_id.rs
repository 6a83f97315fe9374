//! Two pairs in one run id (issue 14, docs/protocol.md "Sessions"), on real nodes over real
//! Zenoh and without run keys, the one setting in which two pairs can reach each other: one
//! fluid node listening, two DEM nodes of the same run id connecting to it at the same
//! time. Before protocol 0.6 both runs stopped on "bad frame from the fluid node: step 3
//! where step 0 was due". Now the fluid node pairs with one of them and ignores the other's
//! frames, and that run ends in the bits of the same run alone; the other DEM node leaves
//! saying that the run id is in use twice.
use plunge_tests::{
    assert_same_outputs, bead_scene, couple_node, free_port, scratch_dir, wait_with_deadline,
    write_scene,
};
use std::time::Duration;

const TIMINGS: &[&str] = &["counters.txt", "run.log"];

#[test]
fn two_dem_nodes_in_one_run_id_one_runs_in_solo_bits_the_other_is_told_it_is_twice() {
    let dir = scratch_dir("same-run-id");
    let scene = write_scene(
        &dir,
        "bead.toml",
        // Long enough (about 2 s of wall time) that the second DEM node, started at the
        // same moment, is surely up while the first pair runs: at 0.3 s (0.4 s of wall
        // time) it once came up after the run had ended and found no fluid node at all.
        &bead_scene(&[("duration = 0.6", "duration = 1.5")]),
    );
    let id = "twice";
    let limit = Duration::from_secs(90);

    // The reference: the same pair alone.
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let f = couple_node(
        "fluid-node",
        &scene,
        &dir.join("ref/fluid"),
        &["--run-id", id, "--listen", &ep],
        None,
    );
    let d = couple_node(
        "dem-node",
        &scene,
        &dir.join("ref/dem"),
        &["--run-id", id, "--connect", &ep],
        None,
    );
    let (ok_d, err_d) = wait_with_deadline(&mut { d }, limit);
    let (ok_f, err_f) = wait_with_deadline(&mut { f }, limit);
    assert!(ok_d && ok_f, "reference run: {err_d}\n{err_f}");

    // One fluid node, two DEM nodes of its run id connecting at once.
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let f = couple_node(
        "fluid-node",
        &scene,
        &dir.join("mixed/fluid"),
        &["--run-id", id, "--listen", &ep],
        None,
    );
    let dems: Vec<_> = ["a", "b"]
        .iter()
        .map(|n| {
            couple_node(
                "dem-node",
                &scene,
                &dir.join(format!("mixed/dem-{n}")),
                &["--run-id", id, "--connect", &ep, "--peer-timeout", "20"],
                None,
            )
        })
        .collect();
    let ends: Vec<(bool, String)> = dems
        .into_iter()
        .map(|mut d| wait_with_deadline(&mut d, limit))
        .collect();
    let (ok_f, err_f) = wait_with_deadline(&mut { f }, limit);
    let all = format!("dem a: {}\ndem b: {}\nfluid: {err_f}", ends[0].1, ends[1].1);
    assert!(ok_f, "the fluid node must finish its run: {all}");
    let winners: Vec<usize> = (0..2).filter(|&k| ends[k].0).collect();
    assert_eq!(winners.len(), 1, "exactly one DEM node runs: {all}");
    let (won, lost) = (winners[0], 1 - winners[0]);
    assert!(
        ends[lost].1.contains("is in use twice")
            && ends[lost].1.contains("paired with another DEM node"),
        "the other DEM node is told why: {all}"
    );
    assert!(
        err_f.contains("a second DEM node uses run id"),
        "the fluid node warns of the second DEM node: {all}"
    );
    // The pair that formed has the bits of the same run alone.
    let name = ["dem-a", "dem-b"][won];
    assert_same_outputs(
        &dir.join("ref/dem"),
        &dir.join(format!("mixed/{name}")),
        TIMINGS,
    );
    assert_same_outputs(&dir.join("ref/fluid"), &dir.join("mixed/fluid"), TIMINGS);
}
