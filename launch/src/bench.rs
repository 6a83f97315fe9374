//! `plunge bench coupling SCENE`: what the transport costs in a real coupled step. The
//! same scene runs twice with the serial scheme (a parallel scene is run as a serial copy)
//! and one thread per node: once with both
//! sides in one process (`in_process`), once as two processes over Zenoh on loopback. The
//! solvers do the same work (the results are the same bits, tested), so the difference of
//! the DEM loop's wall times is the exchange: encode, send, receive, decode, and the
//! process hand-over. The Zenoh run is made with a run key, as `plunge run` makes it, and
//! once more without, so the report also says what the MACs of docs/protocol.md §7 cost.
//! A parallel scene also runs as it ships, over Zenoh with a key: there the solvers overlap
//! and no in-process run compares, so the report gives the DEM node's own work on the
//! frames (its encoding, put, unpacking and decoding; the frames it puts in the background
//! and the checks and decoding done on arrival, on Zenoh's thread, do not count) as a
//! share of its run.
use crate::in_process::run_in_process;
use crate::nodes::NodeBinaries;
use std::path::Path;
use std::process::{Command, Stdio};

/// The two wall times and what follows from them.
#[derive(Debug, Clone)]
pub struct CouplingCost {
    /// Exchanges timed.
    pub exchanges: u64,
    /// Seconds per exchange in-process.
    pub in_process: f64,
    /// Wall seconds over Zenoh, with a run key (the MACs).
    pub over_zenoh: f64,
    /// Wall seconds over Zenoh without a run key.
    pub over_zenoh_unkeyed: f64,
    /// Bytes per exchange (both directions).
    pub bytes_per_exchange: f64,
    /// The scene as it ships (its own scheme, keyed, over Zenoh): the DEM node's own work on
    /// the frames (encoding, put, unpacking, decoding on its thread) as a share of its run,
    /// and the scheme. In the parallel scheme, when the fluid waits for the DEM, this is the
    /// exchange's cost on the run's critical path.
    pub shipped: Option<(String, f64)>,
}

impl CouplingCost {
    /// Share of the coupled step spent in the exchange.
    pub fn share(&self) -> f64 {
        (self.over_zenoh - self.in_process) / self.over_zenoh
    }

    /// The report printed by the command.
    pub fn report(&self) -> String {
        format!(
            "exchanges: {}\nbytes per exchange (both ways): {:.0}\nin-process wall: {:.3} s\nover Zenoh wall: {:.3} s\n\
             over Zenoh without a run key: {:.3} s (the MACs: {:.3} ms per step)\n\
             exchange per step: {:.3} ms\nexchange share of the coupled step: {:.1} %",
            self.exchanges,
            self.bytes_per_exchange,
            self.in_process,
            self.over_zenoh,
            self.over_zenoh_unkeyed,
            1e3 * (self.over_zenoh - self.over_zenoh_unkeyed) / self.exchanges.max(1) as f64,
            1e3 * (self.over_zenoh - self.in_process) / self.exchanges.max(1) as f64,
            100.0 * self.share()
        ) + &match &self.shipped {
            Some((scheme, share)) => format!(
                "\nthe scene as it ships ({scheme} scheme): the DEM node's own work on the frames {:.1} % of its run",
                100.0 * share
            ),
            None => String::new(),
        }
    }
}

fn number_after(text: &str, label: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(label))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

/// Measure `scene` (a coupled scene) `repeat` times each way, outputs under `out`; the
/// fastest run of each kind counts (the machine is shared: the minimum is the least noisy
/// estimate of the work itself).
pub fn coupling_cost(
    scene: &Path,
    out: &Path,
    bins: &NodeBinaries,
    repeat: usize,
) -> Result<CouplingCost, String> {
    let mut best: Option<CouplingCost> = None;
    for _ in 0..repeat.max(1) {
        let c = coupling_cost_once(scene, out, bins)?;
        best = Some(match best {
            None => c,
            Some(b) => CouplingCost {
                in_process: b.in_process.min(c.in_process),
                over_zenoh: b.over_zenoh.min(c.over_zenoh),
                over_zenoh_unkeyed: b.over_zenoh_unkeyed.min(c.over_zenoh_unkeyed),
                shipped: match (b.shipped, c.shipped.clone()) {
                    (Some((s, x)), Some((_, y))) => Some((s, x.min(y))),
                    (b, c) => c.or(b),
                },
                ..c
            },
        });
    }
    best.ok_or_else(|| "no run".to_string())
}

fn coupling_cost_once(
    scene: &Path,
    out: &Path,
    bins: &NodeBinaries,
) -> Result<CouplingCost, String> {
    let serial = serial_scene(scene, out)?;
    let shipped = serial.as_path() != scene;
    let key = plunge_proto::auth::RunKey::generate()?.to_hex();
    let as_shipped = match shipped {
        true => Some(over_zenoh(
            scene,
            &out.join("zenoh-shipped"),
            bins,
            Some(&key),
        )?),
        false => None,
    };
    let scene = serial.as_path();
    let inproc = run_in_process(scene, &out.join("in-process"))?;
    let unkeyed = over_zenoh(scene, &out.join("zenoh-unkeyed"), bins, None)?;
    let mut keyed = over_zenoh(scene, &out.join("zenoh"), bins, Some(&key))?;
    keyed.in_process = inproc.wall_seconds;
    keyed.over_zenoh_unkeyed = unkeyed.over_zenoh;
    keyed.shipped = match as_shipped {
        Some(c) => c.shipped.map(|(_, x)| ("parallel".to_string(), x)),
        None => keyed.shipped.map(|(_, x)| ("serial".to_string(), x)),
    };
    Ok(keyed)
}

/// The DEM node's own work on the frames as a share of its run, from its run log's line
/// "frames on this node: … : T s, P % of the …" (`dem-node`'s `zenoh_port`).
fn own_share(log: &str) -> Option<f64> {
    let line = log
        .lines()
        .find_map(|l| l.strip_prefix("frames on this node: "))?;
    let before = line.split(" % of the ").next()?;
    let pct: f64 = before.rsplit(' ').next()?.parse().ok()?;
    Some(pct / 100.0)
}

/// `scene` itself when it runs the serial scheme, else a copy of it with
/// `coupling.scheme = "serial"` written to `out/serial_scene.toml`: the in-process run
/// can only take turns, so the run over Zenoh must too for the difference to be the
/// exchange (a parallel scene's Zenoh run overlaps the two solvers and would come out
/// faster than the in-process one).
fn serial_scene(scene: &Path, out: &Path) -> Result<std::path::PathBuf, String> {
    let text = std::fs::read_to_string(scene)
        .map_err(|e| format!("{}: cannot read: {e}", scene.display()))?;
    let mut table: toml::Table = text
        .parse()
        .map_err(|e| format!("{}: not TOML: {e}", scene.display()))?;
    let Some(coupling) = table.get_mut("coupling").and_then(|c| c.as_table_mut()) else {
        return Ok(scene.to_path_buf());
    };
    if coupling
        .get("scheme")
        .and_then(|v| v.as_str())
        .unwrap_or("serial")
        == "serial"
    {
        return Ok(scene.to_path_buf());
    }
    coupling.insert("scheme".into(), toml::Value::String("serial".into()));
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = out.join("serial_scene.toml");
    let body = toml::to_string(&table).map_err(|e| format!("{}: {e}", scene.display()))?;
    std::fs::write(&path, body).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// One run of `scene` over Zenoh with outputs in `out`, with the run key `key` or none.
fn over_zenoh(
    scene: &Path,
    out: &Path,
    bins: &NodeBinaries,
    key: Option<&str>,
) -> Result<CouplingCost, String> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| format!("no free port: {e}"))?;
    let ep = format!("tcp/127.0.0.1:{port}");
    let id = format!("bench-{}", std::process::id());
    let mut fluid = Command::new(&bins.fluid);
    let mut dem = Command::new(&bins.dem);
    for c in [&mut fluid, &mut dem] {
        match key {
            Some(k) => c.env(plunge_proto::auth::KEY_ENV, k),
            None => c.env_remove(plunge_proto::auth::KEY_ENV),
        };
    }
    let mut fluid = fluid
        .arg("couple")
        .arg(scene)
        .arg("--out")
        .arg(out.join("fluid"))
        .args(["--run-id", &id, "--listen", &ep, "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", bins.fluid.display()))?;
    let dem = dem
        .arg("couple")
        .arg(scene)
        .arg("--out")
        .arg(out.join("dem"))
        .args(["--run-id", &id, "--connect", &ep, "--threads", "1"])
        .output()
        .map_err(|e| format!("cannot start {}: {e}", bins.dem.display()))?;
    let fluid_ok = fluid.wait().map(|s| s.success()).unwrap_or(false);
    if !dem.status.success() || !fluid_ok {
        return Err(format!(
            "the coupled run failed: {}",
            String::from_utf8_lossy(&dem.stderr)
        ));
    }
    let counters = std::fs::read_to_string(out.join("dem/counters.txt"))
        .map_err(|e| format!("no counters from the DEM node: {e}"))?;
    let log = std::fs::read_to_string(out.join("dem/run.log")).unwrap_or_default();
    let over_zenoh = number_after(&counters, "wall time: ")
        .ok_or("the DEM node's counters.txt has no wall time")?;
    let exchanges = number_after(&log, "exchange: ").unwrap_or(0.0) as u64;
    let mb = |key: &str| -> f64 {
        log.lines()
            .find(|l| l.starts_with("exchange: "))
            .and_then(|l| l.split(key).next())
            .and_then(|l| l.rsplit('(').next())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    let bytes = (mb(" MB), ") + mb(" MB); ")) * 1e6 / exchanges.max(1) as f64;
    Ok(CouplingCost {
        exchanges,
        in_process: 0.0,
        over_zenoh,
        over_zenoh_unkeyed: over_zenoh,
        bytes_per_exchange: bytes,
        shipped: own_share(&log).map(|x| (String::new(), x)),
    })
}

#[cfg(test)]
mod tests {
    /// The share is read from the DEM node's line as it writes it.
    #[test]
    fn the_own_share_is_read_from_the_dem_nodes_line() {
        let log = "exchange: 993 frames out (141.6 MB), 993 in (174.7 MB); time in put 0.01 s\n\
                   frames on this node: encoding 0.000 s, put 0.032 s, unpacking and decoding 0.003 s: \
                   0.079 s, 2.5 % of the 3.17 s since the first exchange; idle for the fluid 0.078 s (2.5 %); \
                   encoding, sealing and putting in the background 0.1 s; checking and decoding on arrival 0.12 s\n";
        assert_eq!(super::own_share(log), Some(0.025));
        assert_eq!(super::own_share("exchange: 3 frames out"), None);
    }

    /// A parallel scene is benchmarked as a serial copy, the same in every other key; a
    /// serial one as itself.
    #[test]
    fn a_parallel_scene_is_measured_as_its_serial_copy() {
        let dir = std::env::temp_dir().join(format!("plunge-bench-serial-{}", std::process::id()));
        let wet = crate::scenes_dir().join("wet_dump.toml");
        let text = std::fs::read_to_string(&wet).expect("scene");
        let original: toml::Table = text.parse().expect("toml");
        assert_eq!(original["coupling"]["scheme"].as_str(), Some("parallel"));
        let copy = super::serial_scene(&wet, &dir).expect("copy");
        assert_ne!(copy, wet);
        let mut got: toml::Table = std::fs::read_to_string(&copy)
            .expect("copy")
            .parse()
            .expect("toml");
        assert_eq!(got["coupling"]["scheme"].as_str(), Some("serial"));
        got["coupling"]
            .as_table_mut()
            .expect("table")
            .insert("scheme".into(), toml::Value::String("parallel".into()));
        assert_eq!(got, original, "only the scheme differs");
        let conform = crate::scenes_dir().join("conform.toml");
        assert_eq!(super::serial_scene(&conform, &dir).expect("as is"), conform);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
