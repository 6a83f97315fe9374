//! `plunge-fuzz TARGET`: a mutation fuzzer (issue 16 item 5) for what a node reads from
//! outside: frames (`frame`), handshakes (`handshake`) and scene files (`scene`).
//!
//! No nightly toolchain installs here (cargo-fuzz needs one), so this is a stable-Rust
//! driver: it starts from a corpus of valid inputs (`tests/fuzz/corpus/<target>/`, plus
//! the shipped scenes for `scene`), mutates them at random (bit flips, interesting bytes,
//! varints blown up to 2^63, insertions, deletions, duplications, splices, truncation; for
//! scenes also numbers swapped for 1e300, nan, inf, -0, 2^64 and lines duplicated or
//! dropped) and runs every input through the same decoders and checks the nodes use. It
//! fails on a panic, and on an input whose decoding allocates more than its stated limit
//! (a counting global allocator measures the peak). Failing inputs are written to
//! `--crashes`. Results of the long runs: docs/fuzzing.md.
use dem_node::scene::LoadedScene;
use fluid_node::scene::{CoupledFluidScene, FluidScene};
use plunge_proto::auth::RunKey;
use plunge_proto::msg::{Control, Handshake};
use plunge_proto::{FluidFields, GridDims, GridSpec, LedgerValues, ParticleFields};
use prost::Message;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The system allocator, counting the bytes in use and their peak.
struct Counting;
static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        // SAFETY: forwarded to the system allocator with the caller's layout.
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = IN_USE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: `p` came from `alloc` above with this layout.
        unsafe { System.dealloc(p, l) };
        IN_USE.fetch_sub(l.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// xorshift64*: a small deterministic generator (the seed makes a run repeatable).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const RUN: &str = "fz";
const DIMS: GridDims = GridDims([3, 2, 4]);

fn grid() -> GridSpec {
    GridSpec {
        cells: DIMS.0,
        origin: [0.0, 0.0, 0.0],
        spacing: [0.01, 0.01, 0.01],
        boundaries: ["no_slip", "no_slip", "slip", "slip", "no_slip", "outflow"],
    }
}

fn key() -> RunKey {
    RunKey::from_hex(&"5a".repeat(32)).unwrap_or_else(|_| unreachable!("a valid key"))
}

/// Valid inputs to start from, when the corpus folder is empty or missing.
fn seeds(target: &str) -> Vec<Vec<u8>> {
    let id = grid().grid_id();
    match target {
        "frame" => {
            let p = ParticleFields {
                step: 3,
                time: 0.03,
                dt: 0.01,
                void_fraction: (0..DIMS.cells()).map(|i| 1.0 - 0.02 * i as f64).collect(),
                void_fraction_rate: vec![0.5; DIMS.cells()],
                momentum_source: [0, 1, 2].map(|a| vec![-2.0; DIMS.faces(a)]),
                drag_coefficient: Some([0, 1, 2].map(|a| vec![3.0; DIMS.faces(a)])),
                ledger: LedgerValues {
                    drag_on_particles: [0.0, 0.0, 1.0],
                    source_to_fluid: [0.0, 0.0, -1.0],
                    particle_volume: 1e-6,
                    solid_volume_from_eps: 1e-6,
                    // Not sent, so the seed frames hash as in protocol 0.6's corpus.
                    drag_magnitude: [0.0; 3],
                },
            };
            let f = FluidFields {
                step: 3,
                time: 0.04,
                dt: 0.01,
                velocity: [0, 1, 2].map(|a| vec![0.1; DIMS.faces(a)]),
                pressure_gradient: Some([0, 1, 2].map(|a| vec![-1.0; DIMS.faces(a)])),
            };
            // As on the wire since protocol 0.6: the session trailer, then (keyed) the MAC.
            let (mut pe, mut fe) = (p.encode(RUN, id), f.encode(RUN, id));
            let session = plunge_proto::session::session_id(&[1; 16], &[2; 16]);
            plunge_proto::session::append(&mut pe, session);
            plunge_proto::session::append(&mut fe, session);
            vec![pe.clone(), fe.clone(), key().seal(pe), key().seal(fe)]
        }
        "handshake" => {
            let h = Handshake {
                protocol_major: plunge_proto::PROTOCOL_VERSION.0,
                run_id: RUN.into(),
                role: 2,
                capabilities: vec!["void_fraction_rate".into()],
                grid: Some((&grid()).into()),
                nonce: vec![1u8; 16].into(),
                ..Default::default()
            }
            .encode_to_vec();
            let c = Control {
                kind: 3,
                run_id: RUN.into(),
                step: 9,
                reason: "finished".into(),
                ..Default::default()
            }
            .encode_to_vec();
            let mut c = c;
            plunge_proto::session::append(
                &mut c,
                plunge_proto::session::session_id(&[1; 16], &[2; 16]),
            );
            vec![h.clone(), key().seal(h), c]
        }
        _ => Vec::new(),
    }
}

/// Decode `input` as the target's nodes do. The returned bytes limit is the most the
/// decoding may allocate (docs/fuzzing.md).
fn run_one(target: &str, input: &[u8]) -> usize {
    let id = grid().grid_id();
    match target {
        "frame" => {
            let body = key().open(input).unwrap_or(input);
            // The link strips the session trailer (protocol 0.6) before the codec sees it.
            let body = plunge_proto::session::split(body).map_or(body, |(b, _)| b);
            let _ = ParticleFields::decode(body.to_vec(), RUN, id, DIMS);
            let _ = FluidFields::decode(body.to_vec(), RUN, id, DIMS);
            let _ = plunge_proto::decode_frame(body, RUN);
            // Two copies of the input, the decoded values (8 bytes per 8 bytes of data) and
            // the message's small parts.
            8 * input.len() + (1 << 20)
        }
        "handshake" => {
            let body = key().open(input).unwrap_or(input);
            if let Ok(h) = Handshake::decode(body) {
                if let Some(g) = &h.grid {
                    let _ = GridDims::checked(g);
                }
            }
            let _ = Control::decode(plunge_proto::session::split(body).map_or(body, |(b, _)| b));
            4 * input.len() + (1 << 20)
        }
        _ => {
            if let Ok(text) = std::str::from_utf8(input) {
                let _ = LoadedScene::from_str(text, "fuzz.toml");
                let _ = FluidScene::parse(text, "fuzz.toml");
                let _ = CoupledFluidScene::parse(text, "fuzz.toml");
            }
            // Parsing and validating never allocates the particles or the grid.
            64 << 20
        }
    }
}

const INTERESTING_NUMBERS: [&str; 9] = [
    "1e300",
    "-1e300",
    "nan",
    "inf",
    "-0.0",
    "18446744073709551616",
    "0",
    "1e-300",
    "4294967296",
];

fn mutate(rng: &mut Rng, input: &[u8], corpus: &[Vec<u8>], text: bool) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = v.len();
        match rng.below(if text { 10 } else { 8 }) {
            0 if n > 0 => {
                let i = rng.below(n);
                v[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                v[i] = [0u8, 0xff, 0x7f, 0x80, 0x01, 0x20][rng.below(6)];
            }
            2 => {
                // A varint blown up to 2^63 (10 bytes), where a length or count may be.
                let i = rng.below(n + 1);
                let big = [0xffu8, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01];
                v.splice(i..i, big);
            }
            3 if n > 0 => {
                let i = rng.below(n);
                let len = 1 + rng.below((n - i).min(64));
                v.drain(i..i + len);
            }
            4 if n > 0 => {
                let i = rng.below(n);
                let len = 1 + rng.below((n - i).min(256));
                let piece = v[i..i + len].to_vec();
                let at = rng.below(v.len() + 1);
                v.splice(at..at, piece);
            }
            5 if n > 0 => v.truncate(rng.below(n)),
            6 if !corpus.is_empty() => {
                let other = &corpus[rng.below(corpus.len())];
                if !other.is_empty() {
                    let cut = rng.below(v.len() + 1);
                    let from = rng.below(other.len());
                    v.truncate(cut);
                    v.extend_from_slice(&other[from..]);
                }
            }
            7 => {
                let i = rng.below(n + 1);
                let len = 1 + rng.below(16);
                let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
                v.splice(i..i, bytes);
            }
            8 => {
                // A number in the text swapped for an interesting one.
                let s = String::from_utf8_lossy(&v).into_owned();
                let starts: Vec<usize> = s
                    .char_indices()
                    .filter(|(i, c)| {
                        c.is_ascii_digit()
                            && (*i == 0 || !s.as_bytes()[i - 1].is_ascii_alphanumeric())
                    })
                    .map(|(i, _)| i)
                    .collect();
                if !starts.is_empty() {
                    let a = starts[rng.below(starts.len())];
                    let b = s[a..]
                        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-'))
                        .map_or(s.len(), |e| a + e);
                    let pick = INTERESTING_NUMBERS[rng.below(INTERESTING_NUMBERS.len())];
                    v = format!("{}{pick}{}", &s[..a], &s[b..]).into_bytes();
                }
            }
            _ => {
                // A line duplicated or dropped.
                let s = String::from_utf8_lossy(&v).into_owned();
                let mut lines: Vec<&str> = s.lines().collect();
                if !lines.is_empty() {
                    let i = rng.below(lines.len());
                    if rng.below(2) == 0 {
                        lines.insert(i, lines[i]);
                    } else {
                        lines.remove(i);
                    }
                    v = lines.join("\n").into_bytes();
                }
            }
        }
    }
    v.truncate(4 << 20);
    v
}

/// A frame mutated behind a valid checksum, so the checks after it (counts, lengths,
/// grid id, ranges) are reached: a field's count, name, data or presence changed, or the
/// step, grid id, time, dt altered, then the checksum recomputed.
fn mutate_frame(rng: &mut Rng, input: &[u8]) -> Option<Vec<u8>> {
    let mut f = plunge_proto::msg::FieldFrame::decode(input).ok()?;
    let n = f.fields.len();
    match rng.below(7) {
        0 if n > 0 => {
            let i = rng.below(n);
            f.fields[i].count = [0, 1, u64::MAX, 1 << 61, f.fields[i].count + 1][rng.below(5)];
        }
        1 if n > 0 => {
            let i = rng.below(n);
            let d = &mut f.fields[i].data;
            if !d.is_empty() {
                let mut v = d.to_vec();
                let at = 8 * rng.below(v.len() / 8);
                let x = [f64::NAN, f64::INFINITY, 1e300, -1e300, 1.5, -0.0, 2e4][rng.below(7)];
                v[at..at + 8].copy_from_slice(&x.to_le_bytes());
                *d = v.into();
            }
        }
        2 if n > 0 => {
            let i = rng.below(n);
            f.fields[i].name = ["", "void_fraction", "velocity_x", "x"][rng.below(4)].into();
        }
        3 if n > 0 => {
            f.fields.remove(rng.below(n));
        }
        4 if n > 0 => {
            let i = rng.below(n);
            let copy = f.fields[i].clone();
            f.fields.push(copy);
        }
        5 => f.grid_id ^= 1 << rng.below(64),
        _ => {
            f.time = [f64::NAN, -1.0, 1e300][rng.below(3)];
            f.dt = [0.0, f64::INFINITY, 1e-300][rng.below(3)];
        }
    }
    Some(plunge_proto::encode_frame(f))
}

fn read_corpus(dir: &Path) -> Vec<Vec<u8>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files
        .iter()
        .filter(|p| p.is_file())
        .filter_map(|p| std::fs::read(p).ok())
        .collect()
}

fn shipped_scenes() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut dirs = vec![plunge_launch::scenes_dir()];
    while let Some(d) = dirs.pop() {
        for p in read_dir_sorted(&d) {
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                if let Ok(b) = std::fs::read(&p) {
                    out.push(b);
                }
            }
        }
    }
    out
}

fn read_dir_sorted(d: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(d)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.sort();
    v
}

struct Args {
    target: String,
    seconds: f64,
    seed: u64,
    corpus: PathBuf,
    crashes: PathBuf,
    write_seeds: bool,
}

fn args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let usage = "usage: plunge-fuzz frame|handshake|scene [--seconds N] [--seed S] \
                 [--corpus DIR] [--crashes DIR] [--write-seeds]";
    let target = it.next().ok_or(usage)?;
    if !["frame", "handshake", "scene"].contains(&target.as_str()) {
        return Err(format!("target {target:?}; {usage}"));
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut a = Args {
        corpus: root.join("corpus").join(&target),
        crashes: root.join("crashes").join(&target),
        target,
        seconds: 60.0,
        seed: 0x9e37_79b9_7f4a_7c15,
        write_seeds: false,
    };
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value; {usage}"));
        match flag.as_str() {
            "--seconds" => a.seconds = value()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            "--seed" => a.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--corpus" => a.corpus = value()?.into(),
            "--crashes" => a.crashes = value()?.into(),
            "--write-seeds" => a.write_seeds = true,
            _ => return Err(format!("unknown option {flag}; {usage}")),
        }
    }
    Ok(a)
}

fn main() -> std::process::ExitCode {
    let a = match args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    if a.write_seeds {
        let _ = std::fs::create_dir_all(&a.corpus);
        for (i, s) in seeds(&a.target).iter().enumerate() {
            let p = a.corpus.join(format!("seed-{i}.bin"));
            if let Err(e) = std::fs::write(&p, s) {
                eprintln!("error: {}: {e}", p.display());
                return std::process::ExitCode::from(2);
            }
        }
    }
    let mut corpus = read_corpus(&a.corpus);
    if corpus.is_empty() {
        corpus = seeds(&a.target);
    }
    if a.target == "scene" {
        corpus.extend(shipped_scenes());
    }
    if corpus.is_empty() {
        eprintln!("error: no corpus for {}", a.target);
        return std::process::ExitCode::from(2);
    }
    std::panic::set_hook(Box::new(|_| {}));
    let text = a.target == "scene";
    let mut rng = Rng(a.seed | 1);
    let start = Instant::now();
    let limit = Duration::from_secs_f64(a.seconds.max(0.0));
    let (mut runs, mut failures, mut worst) = (0u64, 0u64, 0f64);
    while start.elapsed() < limit {
        let base = &corpus[rng.below(corpus.len())];
        let input = match (a.target == "frame" && rng.below(2) == 0)
            .then(|| mutate_frame(&mut rng, key().open(base).unwrap_or(base)))
            .flatten()
        {
            Some(framed) => framed,
            None => mutate(&mut rng, base, &corpus, text),
        };
        let before = IN_USE.load(Ordering::Relaxed);
        PEAK.store(before, Ordering::Relaxed);
        let outcome =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_one(&a.target, &input)));
        let used = PEAK.load(Ordering::Relaxed).saturating_sub(before);
        runs += 1;
        let why = match outcome {
            Err(_) => Some("panic".to_string()),
            Ok(max) => {
                worst = worst.max(used as f64 / max as f64);
                (used > max).then(|| format!("allocated {used} bytes, limit {max}"))
            }
        };
        if let Some(why) = why {
            failures += 1;
            let _ = std::fs::create_dir_all(&a.crashes);
            let p = a.crashes.join(format!("crash-{runs}.bin"));
            let _ = std::fs::write(&p, &input);
            eprintln!("FAIL ({why}): input written to {}", p.display());
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{}: {runs} inputs in {secs:.0} s ({:.0}/s) from {} corpus entries; {failures} failures; \
         largest allocation {:.0} % of its limit",
        a.target,
        runs as f64 / secs.max(1e-9),
        corpus.len(),
        100.0 * worst
    );
    if failures == 0 {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    }
}
