//! Broad phase: a cell list over the particles' bounding box and a half neighbour list
//! (pairs i < j within `rᵢ + rⱼ + skin`), rebuilt when some particle has moved more than
//! half the skin since the last build (Verlet list with displacement check). O(N) per build.
//!
//! Pair history (tangential, twisting and rolling springs) lives with the pair and is
//! carried over to the new list on rebuild by matching (i, j).

use crate::contact::ContactHistory;
use crate::parallel::{split_spans, CHUNK};
use crate::particles::Particles;
use crate::Vec3;
use rayon::prelude::*;

/// Half neighbour list with per-pair contact history and per-particle incidence.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct NeighborList {
    /// Extra distance beyond contact kept in the list (m).
    pub skin: f64,
    /// First particle of each pair (pairs are grouped by `pair_i`, `pair_j` ascending within).
    pub pair_i: Vec<u32>,
    /// Second particle of each pair (`pair_j > pair_i`).
    pub pair_j: Vec<u32>,
    /// Contact history of each pair (zero while the pair is apart).
    pub history: Vec<ContactHistory>,
    /// Whether the pair was in contact at the last evaluation (its history may be non-zero).
    pub active: Vec<bool>,
    /// Pairs with particle i first: `first_start[i]..first_start[i+1]`.
    pub first_start: Vec<u32>,
    /// Empty: the incidence of each particle as a pair's second member, which nothing read
    /// and the list no longer fills; kept for the checkpoint format (decision 86).
    pub second_start: Vec<u32>,
    /// Empty, as `second_start`.
    pub second_pairs: Vec<u32>,
    /// Positions at the last build (for the displacement check).
    pub(crate) x_build: Vec<Vec3>,
    /// Number of builds so far.
    pub builds: u64,
}

impl NeighborList {
    /// An empty list with the given skin.
    pub fn new(skin: f64) -> Self {
        NeighborList {
            skin,
            ..Default::default()
        }
    }

    /// Number of candidate pairs.
    pub fn len(&self) -> usize {
        self.pair_i.len()
    }

    /// True when the list has no pairs.
    pub fn is_empty(&self) -> bool {
        self.pair_i.is_empty()
    }

    /// Positions at the last build (empty before the first).
    pub fn build_positions(&self) -> &[Vec3] {
        &self.x_build
    }

    /// True when some particle moved more than skin/2 since the last build (or never built).
    pub fn needs_rebuild(&self, p: &Particles) -> bool {
        if self.x_build.len() != p.len() {
            return true;
        }
        let lim2 = 0.25 * self.skin * self.skin;
        p.x.par_iter()
            .zip(self.x_build.par_iter())
            .any(|(x, x0)| (x - x0).norm_squared() > lim2)
    }

    /// Rebuild the list from the particles' current positions, keeping the history of pairs
    /// that are in both lists.
    pub fn build(&mut self, p: &Particles) {
        let n = p.len();
        self.builds += 1;
        self.x_build.clone_from(&p.x);
        if n == 0 {
            self.pair_i.clear();
            self.pair_j.clear();
            self.history.clear();
            self.active.clear();
            self.first_start = vec![0];
            self.second_start.clear();
            self.second_pairs.clear();
            return;
        }
        let grid = CellGrid::new(p, 2.0 * p.max_radius() + self.skin);

        // Neighbours j > i of each particle, in fixed chunks (deterministic for any thread count).
        let skin = self.skin;
        // One radius for all (by its bits): the cut-off `(rᵢ + rⱼ + skin)²` worked out once,
        // by the same operations.
        let r0 = p.radius[0];
        let one_cut2 = p
            .radius
            .iter()
            .all(|r| r.to_bits() == r0.to_bits())
            .then(|| {
                let cut = r0 + r0 + skin;
                cut * cut
            });
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let lo = c * CHUNK;
                let hi = (lo + CHUNK).min(n);
                let mut js = Vec::with_capacity((hi - lo) * 8);
                let mut counts = Vec::with_capacity(hi - lo);
                for i in lo..hi {
                    let start = js.len();
                    let xi = p.x[i];
                    let ri = p.radius[i];
                    grid.for_each_near(xi, |j| {
                        if j > i {
                            let cut2 = one_cut2.unwrap_or_else(|| {
                                let cut = ri + p.radius[j] + skin;
                                cut * cut
                            });
                            if (p.x[j] - xi).norm_squared() < cut2 {
                                js.push(j as u32);
                            }
                        }
                    });
                    js[start..].sort_unstable();
                    counts.push((js.len() - start) as u32);
                }
                (js, counts)
            })
            .collect();

        let total: usize = chunks.iter().map(|(js, _)| js.len()).sum();
        let mut pair_j = Vec::with_capacity(total);
        let mut pair_i = Vec::with_capacity(total);
        let mut first_start = Vec::with_capacity(n + 1);
        first_start.push(0u32);
        let mut i = 0u32;
        for (js, counts) in &chunks {
            pair_j.extend_from_slice(js);
            for &c in counts {
                pair_i.extend(std::iter::repeat_n(i, c as usize));
                first_start.push(first_start[i as usize] + c);
                i += 1;
            }
        }

        // Carry the history over: old and new lists are both sorted by (i, j).
        let old_first = std::mem::take(&mut self.first_start);
        let old_j = std::mem::take(&mut self.pair_j);
        let old_h = std::mem::take(&mut self.history);
        let old_a = std::mem::take(&mut self.active);
        // Empty histories and flags first, written by both threads (2 MB for the bench's
        // list).
        let mut history = Vec::with_capacity(total);
        history.par_extend(rayon::iter::repeat_n(ContactHistory::default(), total));
        let mut active = Vec::with_capacity(total);
        active.par_extend(rayon::iter::repeat_n(false, total));
        let chunk_spans: Vec<(usize, usize)> = (0..n.div_ceil(CHUNK))
            .map(|c| {
                let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                (first_start[lo] as usize, first_start[hi] as usize)
            })
            .collect();
        // A particle's old and new pairs are both sorted by j: one walk through each, per
        // fixed chunk of particles, straight into the new arrays.
        let h_parts = split_spans(&mut history, &chunk_spans);
        let a_parts = split_spans(&mut active, &chunk_spans);
        h_parts
            .into_par_iter()
            .zip(a_parts)
            .enumerate()
            .for_each(|(c, (h, a))| {
                let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                let base = first_start[lo] as usize;
                // Particles added since the old list have no history.
                for i in lo..hi.min(old_first.len().saturating_sub(1)) {
                    let (mut q, q_end) = (old_first[i] as usize, old_first[i + 1] as usize);
                    for k in first_start[i] as usize..first_start[i + 1] as usize {
                        let j = pair_j[k];
                        while q < q_end && old_j[q] < j {
                            q += 1;
                        }
                        if q < q_end && old_j[q] == j {
                            (h[k - base], a[k - base]) = (old_h[q], old_a[q]);
                        }
                    }
                }
            });

        self.pair_i = pair_i;
        self.pair_j = pair_j;
        self.history = history;
        self.active = active;
        self.first_start = first_start;
        // Not filled (nothing read them): kept, empty, for the checkpoint format
        // (decision 86).
        self.second_start.clear();
        self.second_pairs.clear();
    }
}

/// Uniform cell grid over the particles' bounding box, particles sorted by cell.
struct CellGrid {
    lo: Vec3,
    inv_cell: f64,
    dims: [usize; 3],
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
}

impl CellGrid {
    fn new(p: &Particles, cell: f64) -> Self {
        let mut lo = p.x[0];
        let mut hi = p.x[0];
        for x in &p.x {
            lo = lo.inf(x);
            hi = hi.sup(x);
        }
        let cell = cell.max(1e-12);
        // Cap the number of cells at ~8 per particle: a sparse cloud in a big box then
        // gets larger cells instead of a huge, mostly empty grid.
        let mut size = cell;
        let dims = loop {
            let d = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / size).floor() as usize + 1).max(1));
            if d[0].saturating_mul(d[1]).saturating_mul(d[2]) <= 8 * p.len() + 64 {
                break d;
            }
            size *= 1.25;
        };
        let inv_cell = 1.0 / size;
        let ncell = dims[0] * dims[1] * dims[2];
        let mut cell_start = vec![0u32; ncell + 1];
        let cells: Vec<u32> =
            p.x.par_iter()
                .map(|x| {
                    let c = Self::coords(lo, inv_cell, dims, x);
                    ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as u32
                })
                .collect();
        for &c in &cells {
            cell_start[c as usize + 1] += 1;
        }
        for k in 0..ncell {
            cell_start[k + 1] += cell_start[k];
        }
        let mut fill = cell_start.clone();
        let mut sorted = vec![0u32; p.len()];
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut fill[c as usize];
            sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        CellGrid {
            lo,
            inv_cell,
            dims,
            cell_start,
            sorted,
        }
    }

    #[inline(always)]
    fn coords(lo: Vec3, inv_cell: f64, dims: [usize; 3], x: &Vec3) -> [usize; 3] {
        // `as` truncates towards zero and saturates (a negative or NaN value gives 0): for
        // c ≥ 0 that is the floor, below it 0 as `floor().max(0.0)` gave, without a call of
        // `floor` (which SSE2 has no instruction for).
        [0, 1, 2].map(|a| (((x[a] - lo[a]) * inv_cell) as usize).min(dims[a] - 1))
    }

    /// Call `f(j)` for every particle in the 27 cells around `x`.
    #[inline(always)]
    fn for_each_near(&self, x: Vec3, mut f: impl FnMut(usize)) {
        let c = Self::coords(self.lo, self.inv_cell, self.dims, &x);
        let [nx, ny, nz] = self.dims;
        for cz in c[2].saturating_sub(1)..(c[2] + 2).min(nz) {
            for cy in c[1].saturating_sub(1)..(c[1] + 2).min(ny) {
                let row = (cz * ny + cy) * nx;
                let a = row + c[0].saturating_sub(1);
                let b = row + (c[0] + 2).min(nx);
                let (s, e) = (self.cell_start[a] as usize, self.cell_start[b] as usize);
                for &j in &self.sorted[s..e] {
                    f(j as usize);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NewParticle;
    use rand::{Rng, SeedableRng};

    fn random_cloud(n: usize, seed: u64) -> Particles {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = Particles::default();
        for _ in 0..n {
            p.push(NewParticle {
                x: Vec3::new(
                    rng.gen_range(0.0..0.05),
                    rng.gen_range(0.0..0.03),
                    rng.gen_range(0.0..0.2),
                ),
                v: Vec3::zeros(),
                omega: Vec3::zeros(),
                radius: rng.gen_range(0.5e-3..2.5e-3),
                density: 2500.0,
                material: 0,
                set: 0,
            });
        }
        p
    }

    /// The list's pairs as brute force finds them, sorted by (i, j).
    fn brute_pairs(p: &Particles, skin: f64) -> Vec<(u32, u32)> {
        let mut brute = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let cut = p.radius[i] + p.radius[j] + skin;
                if (p.x[j] - p.x[i]).norm_squared() < cut * cut {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        brute
    }

    /// Exactly the pairs within the cut-off, sorted by (i, j), grouped by first member: for
    /// radii that differ and for one radius (whose cut-off is worked out once).
    #[test]
    fn list_holds_exactly_the_pairs_within_cutoff_as_brute_force_finds_them() {
        let mut one_radius = random_cloud(800, 5);
        one_radius.radius.fill(1.5e-3);
        for p in [random_cloud(800, 4), one_radius] {
            let mut nl = NeighborList::new(1e-3);
            nl.build(&p);
            let brute = brute_pairs(&p, 1e-3);
            assert!(brute.len() > 200, "{} pairs", brute.len());
            let listed: Vec<(u32, u32)> = nl
                .pair_i
                .iter()
                .copied()
                .zip(nl.pair_j.iter().copied())
                .collect();
            assert_eq!(listed, brute, "sorted by (i, j) and complete");
            // Every pair lies in its first member's range.
            for (k, &(i, _)) in listed.iter().enumerate() {
                let (a, b) = (
                    nl.first_start[i as usize] as usize,
                    nl.first_start[i as usize + 1] as usize,
                );
                assert!((a..b).contains(&k));
            }
        }
    }

    /// A rebuild carries the history and contact flag of exactly the pairs in both lists,
    /// each to its own pair; new pairs, and the pairs of particles added since, start empty.
    #[test]
    fn history_survives_a_rebuild_and_follows_its_pair() {
        use std::collections::HashMap;
        let mut p = random_cloud(300, 9);
        let mut nl = NeighborList::new(1e-3);
        nl.build(&p);
        let tag = |i: u32, j: u32| (i * 100_000 + j) as f64;
        let mut old = HashMap::new();
        for k in 0..nl.len() {
            let (i, j) = (nl.pair_i[k], nl.pair_j[k]);
            nl.history[k].spring_twist = tag(i, j);
            nl.active[k] = k % 3 == 0;
            old.insert((i, j), nl.active[k]);
        }
        // Move everything (some pairs part, some meet) and add particles, then rebuild.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10);
        for x in p.x.iter_mut() {
            *x += Vec3::new(rng.gen_range(-2e-3..2e-3), 0.0, rng.gen_range(-2e-3..2e-3));
        }
        let more = random_cloud(40, 11);
        for i in 0..more.len() {
            p.push(NewParticle {
                x: more.x[i],
                v: Vec3::zeros(),
                omega: Vec3::zeros(),
                radius: more.radius[i],
                density: 2500.0,
                material: 0,
                set: 0,
            });
        }
        nl.build(&p);
        let (mut kept, mut new) = (0, 0);
        for k in 0..nl.len() {
            let (i, j) = (nl.pair_i[k], nl.pair_j[k]);
            match old.get(&(i, j)) {
                Some(&act) => {
                    assert_eq!((nl.history[k].spring_twist, nl.active[k]), (tag(i, j), act));
                    kept += 1;
                }
                None => {
                    assert_eq!(
                        (nl.history[k], nl.active[k]),
                        (ContactHistory::default(), false)
                    );
                    new += 1;
                }
            }
        }
        assert!(kept > 20 && new > 10, "{kept} pairs kept, {new} new");
        assert!(old.len() > kept, "some pairs parted");
    }
}
