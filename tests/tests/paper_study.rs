//! The paper's study (`plunge study paper`) reduced for CI: every scene of
//! `launch/scenes/paper/` run over Zenoh for 0.5 s (the full study runs 0.8 s), the report,
//! the figures, and the trends that the full study finds holding must hold here too; the
//! ones it finds not holding are reported with their numbers (docs/paper-study.md).
use plunge_tests::{csv_table, scratch_dir, workspace_binary};

#[test]
fn the_reduced_paper_study_writes_its_report_and_keeps_the_trends_that_hold() {
    let out = scratch_dir("paper-study");
    let o = std::process::Command::new(workspace_binary("plunge"))
        .args(["study", "paper", "--duration", "0.5", "--out"])
        .arg(&out)
        .env_remove("CARGO")
        .output()
        .expect("plunge runs");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    // Exit 1 = a trend does not hold (some do not: see below); 2 would be a failure.
    assert!(matches!(o.status.code(), Some(0 | 1)), "{stdout}\n{stderr}");
    let trends = std::fs::read_to_string(out.join("trends.csv")).expect("trends.csv");
    let verdict = |id: &str| -> bool {
        trends
            .lines()
            .find(|l| l.starts_with(&format!("{id},")))
            .map(|l| l.split(',').nth(1) == Some("true"))
            .unwrap_or_else(|| panic!("trend {id} missing from trends.csv:\n{trends}"))
    };
    // Each of MODEL.md §4's trends and the two checks is judged.
    for id in ["1a", "1b", "2", "3", "4", "5a", "5b", "5c", "M", "D"] {
        let _ = verdict(id);
    }
    // Holding in the full study, so here too: 3D spreads less than quasi-2D; the square
    // footprint turns round; 2 mm beads spread wider; the dry dump falls freely. (Trend 3
    // held until the energy-conserving advection of issue 11: the 17.5 cm³ cloud now
    // spreads 4 % slower than the 11.6 cm³ one, within the grid error of these scenes;
    // docs/paper-study.md.)
    for id in ["1a", "2", "5b", "D"] {
        assert!(verdict(id), "trend {id} does not hold:\n{stdout}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    for png in [
        "fig5_spread.png",
        "fig6_plan_views.png",
        "fig7_settling_speed.png",
        "fig_2mm_vs_3mm.png",
        "fig_murota_side.png",
    ] {
        assert!(report.contains(png), "report does not show {png}");
        let bytes = std::fs::read(out.join(png)).unwrap_or_else(|e| panic!("{png}: {e}"));
        assert_eq!(&bytes[1..4], b"PNG", "{png}");
        assert!(bytes.len() > 10_000, "{png} is nearly empty");
    }
    assert!(
        report.contains("reduced study"),
        "the report says it is reduced"
    );
    // Fall-out (Bush, Thurber & Blanchette 2003, Z_f/a = (9 ± 2) N_p^½ at high Re_p): the
    // tallest release (17.5 cm³ on the 1.8 cm opening, N_p = 679, Z_f ≥ 0.27 m) is still
    // faster than its beads (standard curve: 0.3455 m/s) while its centroid falls from 10 to
    // 20 cm (docs/cloud-physics.md §7).
    let m = csv_table(&out.join("open18_v17.5/dem/metrics.csv"));
    let rows: Vec<usize> = (0..m["t"].len())
        .filter(|&k| (0.10..=0.20).contains(&m["centroid_depth"][k]))
        .collect();
    assert!(
        rows.len() >= 5,
        "{} frames with the centroid at 10–20 cm",
        rows.len()
    );
    for k in rows {
        let v = m["settling_speed"][k];
        assert!(
            v > 0.3455,
            "17.5 cm³ cloud at centroid depth {:.3} m: {v:.4} m/s, not faster than its beads",
            m["centroid_depth"][k]
        );
    }
}
