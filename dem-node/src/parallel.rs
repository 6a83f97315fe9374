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

/// Sum `f(k)` over `0..n` deterministically: fixed chunks of [`CHUNK`], summed in order.
pub fn det_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let chunks = n.div_ceil(CHUNK);
    let chunk_sum = |c: usize| {
        let lo = c * CHUNK;
        let hi = (lo + CHUNK).min(n);
        let mut s = 0.0;
        for k in lo..hi {
            s += f(k);
        }
        s
    };
    let partial: Vec<f64> = if chunks <= SERIAL_CHUNKS {
        (0..chunks).map(chunk_sum).collect()
    } else {
        (0..chunks).into_par_iter().map(chunk_sum).collect()
    };
    partial.iter().sum()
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
