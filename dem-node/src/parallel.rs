//! One code path for serial and parallel loops (rapier's `par_iter!` idea).
//!
//! Every parallel loop in the solver writes to its own output slot (one per particle or per
//! pair) and every reduction runs over fixed-size chunks combined in order, so results are
//! bit-identical for any number of threads.

use rayon::prelude::*;

/// Chunk length of the deterministic reductions and of the neighbour build.
pub const CHUNK: usize = 1024;

/// Up to this many chunks are summed on the calling thread: waking the pool for a few
/// microseconds of adds costs more than the adds (the chunks and the bits are the same).
const SERIAL_CHUNKS: usize = 32;

/// Chunks summed side by side in one pass ([`chunk_sums`]).
const LANES: usize = 8;

/// Sum `f(k)` over `0..n` deterministically: fixed chunks of [`CHUNK`], each summed in
/// order from zero, then the chunks' sums added in order.
pub fn det_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let chunks = n.div_ceil(CHUNK);
    if chunks <= SERIAL_CHUNKS {
        let mut partial = [0.0; SERIAL_CHUNKS];
        chunk_sums(n, &f, 0, &mut partial[..chunks]);
        return partial[..chunks].iter().sum();
    }
    let groups = chunks.div_ceil(LANES);
    let partial: Vec<[f64; LANES]> = (0..groups)
        .into_par_iter()
        .map(|g| {
            let mut s = [0.0; LANES];
            let c0 = g * LANES;
            let m = LANES.min(chunks - c0);
            chunk_sums(n, &f, c0, &mut s[..m]);
            s
        })
        .collect();
    partial.iter().flatten().take(chunks).sum()
}

/// The sums of chunks `c0, c0 + 1, …` of `f` over `0..n` into `out` (one per chunk). The
/// full chunks are walked side by side, [`LANES`] at a time: each sum is still its chunk's
/// values added in order from zero (the same bits), but the adds of different chunks do not
/// wait for each other (one chain of dependent adds ran at a quarter of the adder's rate).
fn chunk_sums(n: usize, f: &impl Fn(usize) -> f64, c0: usize, out: &mut [f64]) {
    let full = out.len().min((n / CHUNK).saturating_sub(c0));
    let (lanes, rest) = out.split_at_mut(full);
    // The chunks starting at `base` side by side, one sum each in `s`.
    let side_by_side = |base: usize, s: &mut [f64]| {
        for k in base..base + CHUNK {
            for (l, s) in s.iter_mut().enumerate() {
                *s += f(k + l * CHUNK);
            }
        }
    };
    for (g, group) in lanes.chunks_mut(LANES).enumerate() {
        let base = (c0 + g * LANES) * CHUNK;
        let mut s = [0.0; LANES];
        // A full group with its length known, so that the lanes unroll.
        match group.len() {
            LANES => side_by_side(base, &mut s),
            m => side_by_side(base, &mut s[..m]),
        }
        group.copy_from_slice(&s[..group.len()]);
    }
    // The last chunk, when it is short.
    for (c, o) in rest.iter_mut().enumerate() {
        let lo = (c0 + full + c) * CHUNK;
        let mut s = 0.0;
        for k in lo..(lo + CHUNK).min(n) {
            s += f(k);
        }
        *o = s;
    }
}

/// Run `f` on a rayon pool with `threads` workers (0 = rayon's default: all cores). More
/// workers than the machine has cores are clipped to them (issue 14: 1000 workers on 8 beads
/// took 45× longer, 100 000 hung); the results do not depend on the count (fixed chunks).
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    if threads == 0 {
        return f();
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.min(cores);
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}

/// `s` cut at the ascending, disjoint `spans` (empty spans give empty parts; gaps are
/// skipped).
pub(crate) fn split_spans<'a, T>(mut s: &'a mut [T], spans: &[(usize, usize)]) -> Vec<&'a mut [T]> {
    let mut parts = Vec::with_capacity(spans.len());
    let mut at = 0;
    for &(a, b) in spans {
        if a >= b {
            parts.push(<&mut [T]>::default());
            continue;
        }
        let (_, rest) = std::mem::take(&mut s).split_at_mut(a - at);
        let (part, rest) = rest.split_at_mut(b - a);
        parts.push(part);
        s = rest;
        at = b;
    }
    parts
}

/// The regions of a step in the trace ([`trace`]).
#[derive(Debug, Clone, Copy)]
pub enum Region {
    /// The whole step, on the thread that runs it.
    Step = 0,
    /// A task of the first half kick and drift.
    KickDrift = 1,
    /// A share of the cross pairs (phase 0 of the force pass).
    Cross = 2,
    /// A domain's sweep (phase 1 of the force pass).
    Sweep = 3,
    /// The second half kick: a force domain's, after its sweep (decision 87), with the next
    /// step's first inside a batch (decision 90), or a task of `integrate::kick` on its own.
    Kick = 4,
    /// A neighbour list build, as a whole.
    Build = 5,
}

/// With the `region-trace` feature: the start and end of every parallel task of a step,
/// per rayon thread, for `scripts/trace-dem-regions.py` (decision 85). Without it, nothing:
/// [`trace::now`] is 0 and [`trace::span`] does nothing.
pub mod trace {
    use super::Region;

    /// One span: region, rayon thread, start, end (ns), force domain (or -1).
    #[cfg(feature = "region-trace")]
    type Span = (u8, i64, u64, u64, i64);
    #[cfg(feature = "region-trace")]
    static SPANS: std::sync::Mutex<Vec<Span>> = std::sync::Mutex::new(Vec::new());
    #[cfg(feature = "region-trace")]
    static ORIGIN: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    /// Spans kept at most (40 bytes each: about 160 MB).
    #[cfg(feature = "region-trace")]
    const MOST: usize = 4_000_000;

    /// Nanoseconds since the first call (0 without the feature).
    #[inline(always)]
    pub fn now() -> u64 {
        #[cfg(feature = "region-trace")]
        {
            let origin = ORIGIN.get_or_init(std::time::Instant::now);
            u64::try_from(origin.elapsed().as_nanos()).unwrap_or(u64::MAX)
        }
        #[cfg(not(feature = "region-trace"))]
        0
    }

    /// Record a task of `region` that started at `start` ([`now`]) and ends now.
    #[inline(always)]
    pub fn span(region: Region, start: u64) {
        record(region, -1, start);
    }

    /// [`span`] for a task of force domain `domain` (its sweep, its kicks), so that the
    /// domains' loads can be told apart from the threads' (decision 91).
    #[inline(always)]
    pub fn span_of_domain(region: Region, domain: usize, start: u64) {
        record(region, domain as i64, start);
    }

    #[inline(always)]
    fn record(region: Region, domain: i64, start: u64) {
        #[cfg(feature = "region-trace")]
        {
            let end = now();
            let thread = rayon::current_thread_index().map_or(-1, |t| t as i64);
            if let Ok(mut spans) = SPANS.lock() {
                if spans.len() < MOST {
                    spans.push((region as u8, thread, start, end, domain));
                }
            }
        }
        #[cfg(not(feature = "region-trace"))]
        let _ = (region, domain, start);
    }

    /// Forget the spans so far (the bench's timed steps start).
    pub fn clear() {
        #[cfg(feature = "region-trace")]
        if let Ok(mut spans) = SPANS.lock() {
            spans.clear();
        }
    }

    /// Write the spans to `path` (one line each: region, thread, start, end, and the force
    /// domain or -1), when built with the feature; else say that it was not.
    pub fn write(path: &std::path::Path) -> std::io::Result<()> {
        #[cfg(feature = "region-trace")]
        {
            use std::io::Write;
            let spans = SPANS
                .lock()
                .map_err(|_| std::io::Error::other("trace lock poisoned"))?;
            let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
            for (region, thread, start, end, domain) in spans.iter() {
                writeln!(f, "{region} {thread} {start} {end} {domain}")?;
            }
            f.flush()
        }
        #[cfg(not(feature = "region-trace"))]
        Err(std::io::Error::other(format!(
            "{}: no trace: dem-node was built without the region-trace feature",
            path.display()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition: each chunk summed in order from zero, the chunks' sums in order.
    fn reference(n: usize, f: impl Fn(usize) -> f64) -> f64 {
        let sums: Vec<f64> = (0..n.div_ceil(CHUNK))
            .map(|c| {
                let mut s = 0.0;
                for k in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    s += f(k);
                }
                s
            })
            .collect();
        sums.iter().sum()
    }

    /// Values whose sum depends on the order of the adds (magnitudes 1e-8 to 1e8, both
    /// signs), so that any other grouping changes the bits.
    fn value(k: usize) -> f64 {
        let h = (k as u64 ^ 0x9e37_79b9).wrapping_mul(0x2545_f491_4f6c_dd1d);
        let m = (h >> 11) as f64 / (1u64 << 53) as f64;
        let e = (h % 17) as i32 - 8;
        if h & 1 == 0 {
            m * 10f64.powi(e)
        } else {
            -m * 10f64.powi(e)
        }
    }

    #[test]
    fn det_sum_has_the_bits_of_its_definition_for_any_length_and_thread_count() {
        let lengths = [
            0,
            1,
            CHUNK - 1,
            CHUNK,
            CHUNK + 1,
            LANES * CHUNK,
            LANES * CHUNK + 5,
            10 * CHUNK - 7,
            SERIAL_CHUNKS * CHUNK,
            SERIAL_CHUNKS * CHUNK + 1,
            37 * CHUNK + 11,
        ];
        let mut order_matters = false;
        for n in lengths {
            let want = reference(n, value);
            let naive: f64 = (0..n).map(value).sum();
            order_matters |= naive.to_bits() != want.to_bits();
            for threads in [1, 2] {
                let got = with_threads(threads, || det_sum(n, value));
                assert_eq!(got.to_bits(), want.to_bits(), "n = {n}, {threads} threads");
            }
        }
        // The values do tell one order of the adds from another.
        assert!(order_matters);
    }
}
