//! The force passes of one step: contact forces of every pair, walls, gravity and the
//! coupling force.
//!
//! One code path whose arithmetic is in the same order on any number of threads, so that
//! 1 and N threads give bit-identical results: the serial sweep over the pairs in list
//! order, adding each contact's force to both particles at once (no per-pair buffer), and
//! each particle's walls after its pairs. The sweep goes by chunks of `SWEEP_CHUNK`
//! particles: the chunk's touching pairs are found without a branch on the outcome,
//! evaluated four at a time ([`contact::batch`], decision 79), then added in list order,
//! so the terms and their order are the sweep's. On N threads the particles are cut into
//! contiguous domains, one per thread. Phase 0 evaluates the cross pairs (second member in
//! a later domain); phase 1 runs the serial sweep in every domain at once, taking the cross
//! pairs' outputs from phase 0. A particle's force gets its body force, then what pairs of
//! earlier particles give it (all of an earlier domain's before any of its own: the list is
//! sorted by the first member), then its own pairs and its walls: exactly the sweep's terms
//! in the sweep's order.
//!
//! Energies dissipated are summed in fixed chunks of [`crate::parallel::CHUNK`].

use crate::contact::batch::{Law, Touching, Uniform};
use crate::contact::geometry::ContactGeometry;
use crate::contact::{self, ContactHistory, ContactModels};
use crate::integrate::{Ahead, FirstKick, Medium, Rates, SecondKick};
use crate::material::PairTable;
use crate::neighbor::NeighborList;
use crate::parallel::{det_sum, split_spans, trace, Region};
use crate::particles::{ParticleView as View, Particles};
use crate::walls::Wall;
use crate::world::DemWorld;
use crate::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// A cross pair's second member and its contact's output (`None` when apart).
pub(crate) type CrossOut = (u32, Option<contact::ContactOutput>);

/// One thread's buffers of the sweep: the touching pairs of a chunk and their outputs.
pub(crate) type SweepScratch = (Vec<Touching>, Vec<contact::ContactOutput>);

/// One force domain's share of the fused second kick: its new velocities and spins (in
/// the spare arrays) and its drag impulses.
type KickOut<'a> = (&'a mut [Vec3], &'a mut [Vec3], &'a mut [Vec3]);

/// Domain boundaries `0 = b₀ < b₁ < … < b_T = n` over the particles: up to `parts`
/// contiguous ranges of about equal cost, from the cumulative cost `cost_start` (n + 1
/// ascending values, particle i costing `cost_start[i + 1] − cost_start[i]`). A range is
/// never empty; there are fewer ranges when there are fewer particles.
pub(crate) fn domain_bounds(cost_start: &[u64], parts: usize) -> Vec<usize> {
    let n = cost_start.len() - 1;
    let total = cost_start[n];
    let mut bounds = vec![0usize];
    for d in 1..parts.max(1) {
        let target = total * d as u64 / parts as u64;
        let at = cost_start.partition_point(|&s| s < target);
        let last = bounds[bounds.len() - 1];
        if at > last && at < n {
            bounds.push(at);
        }
    }
    bounds.push(n);
    bounds
}

/// Relative costs in the force pass: a listed pair (the distance test), a pair in contact
/// on top (the contact law), a particle (body force, walls). Measured on the bench bed:
/// about 10 ns per listed pair and 100 ns per contact.
const PAIR_COST: u64 = 1;
const CONTACT_COST: u64 = 8;
const PARTICLE_COST: u64 = 2;

/// The domains for `parts` threads from the list and its contacts now (`active`), by their
/// static costs alone.
#[cfg(test)]
fn balanced_domains(first_start: &[u32], active: &[bool], parts: usize) -> Vec<usize> {
    domain_bounds(&particle_costs(first_start, active), parts)
}

/// The static cost of the particles in the force pass, as prefix sums (n + 1 values), from
/// the list and its contacts now (`active`).
fn particle_costs(first_start: &[u32], active: &[bool]) -> Vec<u64> {
    let n = first_start.len() - 1;
    let mut cost = Vec::with_capacity(n + 1);
    let mut c = 0u64;
    cost.push(c);
    for i in 0..n {
        let (a, b) = (first_start[i] as usize, first_start[i + 1] as usize);
        let touching = active[a..b].iter().filter(|&&x| x).count() as u64;
        c += PAIR_COST * (b - a) as u64 + CONTACT_COST * touching + PARTICLE_COST;
        cost.push(c);
    }
    cost
}

/// Whether pair (i, j) touches: the test of [`ContactGeometry::spheres`] on positions and
/// radii alone (`dist² < (rᵢ + rⱼ)²`, centres apart), before any kinematics are loaded.
#[inline(always)]
fn touching(p: View, i: usize, j: usize) -> bool {
    touching_within(p, i, j, reach2(p, i, j))
}

/// `(rᵢ + rⱼ)²`: within it two spheres touch.
#[inline(always)]
fn reach2(p: View, i: usize, j: usize) -> f64 {
    let rsum = p.radius[i] + p.radius[j];
    rsum * rsum
}

/// [`touching`] with `(rᵢ + rⱼ)²` given (`reach2`).
#[inline(always)]
fn touching_within(p: View, i: usize, j: usize, reach2: f64) -> bool {
    touching_from(p.x[i], p.x[j], reach2)
}

/// [`touching_within`] for centres `xi`, `xj`.
#[inline(always)]
fn touching_from(xi: Vec3, xj: Vec3, reach2: f64) -> bool {
    let dist2 = (xj - xi).norm_squared();
    // The negations of `spheres`' tests (`√(dist²) ≤ 0` is `dist² ≤ 0`: a sum of squares is
    // never −0), so that a NaN touches here as there.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let touches = !(dist2 >= reach2) && !(dist2 <= 0.0);
    touches
}

/// Mark a scanned pair as touching (`t`) or not, and clear the history of a contact that
/// opened. One branch, on that rare event: `act && !t` (or `&`) let LLVM branch on `t`
/// first, a coin toss in a packed bed (decision 81).
#[inline(always)]
fn mark(t: bool, act: &mut bool, hist: &mut ContactHistory) {
    if u8::from(*act) > u8::from(t) {
        *hist = ContactHistory::default();
    }
    *act = t;
}

/// Particles per sweep chunk: the touching pairs of a chunk are found first, evaluated
/// together (four at a time with [`contact::batch`]), then added in list order.
const SWEEP_CHUNK: usize = 32;

/// Scan the pairs `pairs` (`(k, i, j)`, history at `k − base`): clear the history of those
/// that opened, mark those that touch, and put these in `touch` (in list order). Without a
/// branch on the outcome, which is close to a coin toss in a packed bed: every pair is
/// written at the end of `touch`, which grows only by those that touch.
#[inline(always)]
fn scan_pairs(
    p: View,
    pairs: impl Iterator<Item = (usize, usize, usize)>,
    base: usize,
    hist: &mut [ContactHistory],
    act: &mut [bool],
    touch: &mut Vec<Touching>,
) {
    touch.clear();
    let mut len = 0;
    for (k, i, j) in pairs {
        let kk = k - base;
        let t = touching(p, i, j);
        mark(t, &mut act[kk], &mut hist[kk]);
        if len == touch.len() {
            touch.resize(len + 64, (0, 0, 0));
        }
        touch[len] = (kk as u32, i as u32, j as u32);
        len += usize::from(t);
    }
    touch.truncate(len);
}

/// [`scan_pairs`] for the pairs of particles `c0..c1` whose second member is below `b` (a
/// domain's own pairs, in list order): one loop over the chunk's stretch of the list, its
/// marks and its history walked as slices, and room for every pair made first. The same
/// tests in the same order as [`touching`]; when all particles share one radius
/// (`uniform`), `(rᵢ + rⱼ)²` is worked out once. Not inlined into the force pass, whose
/// many live values spilled this loop's registers (decision 83).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn scan_own_pairs(
    p: View,
    uniform: Option<Uniform>,
    chunk: (usize, usize, usize, bool),
    first_start: &[u32],
    pairs: (&[u32], &[u32]),
    base: usize,
    hist: &mut [ContactHistory],
    act: &mut [bool],
    touch: &mut Vec<Touching>,
) {
    match uniform {
        Some(u) => {
            let rsum = u.radius + u.radius;
            let reach2 = rsum * rsum;
            #[rustfmt::skip]
            scan_own_pairs_within(p, |_, _| reach2, chunk, first_start, pairs, base, hist, act, touch);
        }
        None => {
            let each = |i, j| reach2(p, i, j);
            #[rustfmt::skip]
            scan_own_pairs_within(p, each, chunk, first_start, pairs, base, hist, act, touch);
        }
    }
}

/// [`scan_own_pairs`] with `(rᵢ + rⱼ)²` from `reach2(i, j)`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn scan_own_pairs_within(
    p: View,
    reach2: impl Fn(usize, usize) -> f64,
    (c0, c1, b, all_own): (usize, usize, usize, bool),
    first_start: &[u32],
    (pair_i, pair_j): (&[u32], &[u32]),
    base: usize,
    hist: &mut [ContactHistory],
    act: &mut [bool],
    touch: &mut Vec<Touching>,
) {
    let (k0, k1) = (first_start[c0] as usize, first_start[c1] as usize);
    touch.clear();
    touch.resize(k1 - k0, (0, 0, 0));
    // Slices of one length walked by one index (a zip with the index's open range is not
    // a random-access zip: it stepped each of its four streams apart).
    let m = k1 - k0;
    let buf = &mut touch[..m];
    let (pi, pj) = (&pair_i[k0..k1], &pair_j[k0..k1]);
    let marks = &mut act[k0 - base..k1 - base];
    let hists = &mut hist[k0 - base..k1 - base];
    let mut len = 0;
    let xs = &p.x[..b];
    let kb = (k0 - base) as u32;
    // A chunk with no cross pair (every chunk of the last domain, so every chunk on one
    // thread, and most of the others) has no pair whose second member lies beyond its
    // domain: its loop has no test for one (a branch out of the loop, which made LLVM lay
    // it out as a loop of its own and spill the main one's registers).
    for (q, ((&i, &j), (act, h))) in pi
        .iter()
        .zip(pj)
        .zip(marks.iter_mut().zip(hists.iter_mut()))
        .enumerate()
    {
        let (i2, j2) = (i as usize, j as usize);
        if !all_own && j2 >= xs.len() {
            continue;
        }
        let t = touching_from(xs[i2], xs[j2], reach2(i2, j2));
        mark(t, act, h);
        if let Some(slot) = buf.get_mut(len) {
            *slot = (kb + q as u32, i, j);
        }
        len += usize::from(t);
    }
    touch.truncate(len);
}

/// The contacts of the touching pairs `touch`, in `outs` (same order): the batch law when
/// it covers the models (`batch`), else the scalar law one by one (the same bits either
/// way).
#[inline(always)]
fn evaluate_pairs(
    law: Law,
    batch: bool,
    touch: &[Touching],
    hist: &mut [ContactHistory],
    outs: &mut Vec<contact::ContactOutput>,
) {
    outs.clear();
    outs.resize(touch.len(), Default::default());
    if batch {
        contact::batch::evaluate_touching(law, touch, hist, outs);
        return;
    }
    let Law {
        models,
        p,
        table,
        dt,
        ..
    } = law;
    for (&(kk, i, j), o) in touch.iter().zip(outs.iter_mut()) {
        let (i, j) = (i as usize, j as usize);
        // `touching` said yes, so `spheres` gives the geometry.
        if let Some(geom) = ContactGeometry::spheres(&p.body(i), &p.body(j)) {
            let params = table.get(p.material[i], p.material[j]);
            *o = contact::evaluate(models, params, &geom, &mut hist[kk as usize], dt);
        }
    }
}

/// Wall forces on particle i, added to `f`, `t`; returns the energy dissipated.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_forces(
    p: View,
    table: &PairTable,
    models: &ContactModels,
    walls: &[Wall],
    i: usize,
    hist: &mut [ContactHistory],
    engaged: &mut [bool],
    load: &mut [Vec3],
    dt: f64,
    f: &mut Vec3,
    t: &mut Vec3,
) -> f64 {
    let mut diss = 0.0;
    // Most particles touch no wall and hold no wall contact: tested on the position alone,
    // with `sphere_plane`'s own overlap test (a NaN goes on to the full test, as before).
    let (x, r) = (p.x[i], p.radius[i]);
    if !engaged.iter().any(|&e| e)
        && walls
            .iter()
            .all(|w| r - (x - w.point).dot(&w.normal) <= 0.0)
    {
        return diss;
    }
    let body = p.body(i);
    let ri = p.radius[i];
    for (((w, h), e), l) in walls
        .iter()
        .zip(hist.iter_mut())
        .zip(engaged.iter_mut())
        .zip(load.iter_mut())
    {
        let touching = if w.covers(body.x) {
            ContactGeometry::sphere_plane(&body, w.point, w.normal)
        } else {
            None
        };
        match touching {
            Some(mut geom) => {
                if w.velocity != Vec3::zeros() {
                    // A sliding plate (the gate): the contact sees the relative velocity.
                    geom.v_rel -= w.velocity;
                }
                let params = table.get(p.material[i], w.material);
                let c = contact::evaluate(models, params, &geom, h, dt);
                *e = true;
                *l += c.force;
                *f += c.force;
                *t += ri * c.n_cross_ft + c.moment;
                diss += c.dissipated;
            }
            None => {
                if *e {
                    if *h != ContactHistory::default() {
                        *h = ContactHistory::default();
                    }
                    *e = false;
                }
            }
        }
    }
    diss
}

/// What the sweep reads besides the contacts.
#[derive(Clone, Copy)]
struct SweepInputs<'a> {
    p: View<'a>,
    table: &'a PairTable,
    models: &'a ContactModels,
    walls: &'a [Wall],
    /// Per particle: clear of the walls ([`crate::walls::Walls::find_clear`]).
    wall_clear: &'a [bool],
    first_start: &'a [u32],
    dt: f64,
}

/// What the sweep of one domain writes: its particles' forces, torques and dissipation,
/// and their wall histories, flags and loads (`[particle * walls + wall]`); `a` is its first
/// particle.
struct DomainOut<'a> {
    a: usize,
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
    diss: &'a mut [f64],
    wall_hist: &'a mut [ContactHistory],
    wall_engaged: &'a mut [bool],
    wall_load: &'a mut [Vec3],
}

/// Add the contacts of particles `c0..c1` in list order: the chunk's own touching pairs
/// (`touch` with `outs`, list index `touch.0 + base`) merged with the domain's touching
/// cross pairs (`own_cross`, list index and output, consumed as far as this chunk's
/// pairs go); then each particle's walls. A function of its own, not inlined into the
/// force pass, whose many live values spilled this loop's registers.
#[inline(never)]
fn add_chunk(
    s: SweepInputs,
    out: &mut DomainOut,
    (c0, c1): (usize, usize),
    base: usize,
    (touch, outs): (&[Touching], &[contact::ContactOutput]),
    own_cross: &mut std::iter::Peekable<impl Iterator<Item = (usize, contact::ContactOutput)>>,
) {
    let (a, radius, nw) = (out.a, s.p.radius, s.walls.len());
    let (force, torque) = (&mut *out.force, &mut *out.torque);
    let mut own_pairs = touch
        .iter()
        .zip(outs.iter())
        .map(|(t, c)| (t.0 as usize + base, t.2 as usize, c))
        .peekable();
    for i in c0..c1 {
        let end = s.first_start[i + 1] as usize;
        let (mut f_first, mut t_first, mut d_first) = (Vec3::zeros(), Vec3::zeros(), 0.0);
        loop {
            // The own pairs before the next cross pair (or i's end), then that cross pair:
            // list order.
            let stop = own_cross.peek().map_or(end, |o| o.0.min(end));
            while let Some((_, j, c)) = own_pairs.next_if(|o| o.0 < stop) {
                force[j - a] -= c.force;
                torque[j - a] += radius[j] * c.n_cross_ft - c.moment;
                f_first += c.force;
                t_first += radius[i] * c.n_cross_ft + c.moment;
                d_first += c.dissipated;
            }
            if stop == end {
                break;
            }
            let Some((_, c)) = own_cross.next() else {
                break;
            };
            f_first += c.force;
            t_first += radius[i] * c.n_cross_ft + c.moment;
            d_first += c.dissipated;
        }
        let li = i - a;
        force[li] += f_first;
        torque[li] += t_first;
        // A particle clear of the walls adds what their test would return for it: 0.
        let d_walls = match s.wall_clear[i] {
            true => 0.0,
            false => wall_forces(
                s.p,
                s.table,
                s.models,
                s.walls,
                i,
                &mut out.wall_hist[li * nw..(li + 1) * nw],
                &mut out.wall_engaged[li * nw..(li + 1) * nw],
                &mut out.wall_load[li * nw..(li + 1) * nw],
                s.dt,
                &mut force[li],
                &mut torque[li],
            ),
        };
        out.diss[li] = d_first + d_walls;
    }
}

impl DemWorld {
    /// Contact, wall, body and coupling forces for the current positions and velocities;
    /// adds this step's dissipation to the ledger.
    pub fn compute_forces(&mut self) {
        self.force_pass(None, None);
    }

    /// [`DemWorld::compute_forces`], then the second half kick: each force domain kicks its
    /// particles right after its sweep, when their forces are whole (decision 87). Returns
    /// what [`crate::integrate::kick`] returns; the same bits as the two passes one after
    /// the other. With `first`, each domain then also makes the next step's first half kick
    /// and drift into the look-ahead arrays (decision 90), when the state check passed.
    pub(crate) fn compute_forces_and_kick(
        &mut self,
        kick: SecondKick,
        first: Option<FirstKick>,
    ) -> bool {
        self.force_pass(Some(kick), first)
    }

    fn force_pass(&mut self, kick: Option<SecondKick>, first: Option<FirstKick>) -> bool {
        self.ahead.ready = None;
        self.walls.check_engaged_flags();
        if self.walls.clear_for != Some(self.neighbors.builds)
            || self.walls.clear.len() != self.particles.len()
        {
            let half_skin = 0.5 * self.neighbors.skin;
            let (x_build, builds) = (self.neighbors.build_positions(), self.neighbors.builds);
            self.walls
                .find_clear(x_build, &self.particles.radius, half_skin, builds);
        }
        let dt = self.dt;
        let models = self.models;
        let gravity = self.gravity;
        let table = &self.pairs;
        let walls = &self.walls.walls;
        let nw = walls.len();
        let Particles {
            x,
            v,
            omega,
            radius,
            mass,
            material,
            ext_force,
            force,
            torque,
            inertia,
            drag_coeff,
            fluid_velocity,
            added_mass,
            drag_impulse,
            ..
        } = &mut self.particles;
        let kick_rates =
            Rates::without_forces(mass, inertia, drag_coeff, fluid_velocity, added_mass);
        let p = View {
            x,
            v,
            omega,
            radius,
            mass,
            material,
        };
        let n = x.len();
        let builds = self.neighbors.builds;
        let NeighborList {
            pair_i,
            pair_j,
            history,
            active,
            first_start,
            x_build,
            ..
        } = &mut self.neighbors;
        let x_build = &*x_build;
        // No list positions to measure from: the list is rebuilt whatever the drift.
        let rebuild = x_build.len() != n;
        let wall_hist = &mut self.walls.history;
        let wall_engaged = &mut self.walls.maybe_engaged;
        let wall_load = &mut self.walls.load_sum;
        let wall_clear = &self.walls.clear;
        self.walls.load_evaluations += 1;
        let particle_diss = &mut self.particle_dissipated;
        let batch = contact::batch::covers(&models);
        let scratch = &mut self.sweep_scratch;
        let spare = &mut self.kick_spare;
        let look_ahead = &mut self.ahead;
        let (ok, moved);

        {
            // Domains: contiguous ranges of particles of about equal cost, one per thread
            // (one thread: one domain, the serial sweep). A pair whose second member lies in
            // a later domain is a cross pair: phase 0 evaluates those; phase 1 is the serial
            // sweep within each domain, with the cross pairs' outputs taken from phase 0
            // (docs/decisions.md 78). The bounds are chosen at each rebuild of the list (the
            // contacts move slowly; they change no result, only the balance).
            let key = (builds, rayon::current_num_threads(), n);
            if self.domains.0 != key {
                let bounds = match key.1 {
                    1 => {
                        self.load.clear();
                        vec![0, n]
                    }
                    threads => {
                        // The static costs, weighted by the times measured since the last
                        // choice (decision 91).
                        let prefix = particle_costs(first_start, active);
                        let weighted = self.load.weighted_prefix(&prefix);
                        let bounds = domain_bounds(weighted.as_deref().unwrap_or(&prefix), threads);
                        self.load.start(&bounds, &prefix);
                        bounds
                    }
                };
                // The cross pairs, found by each domain in its own pairs (in list order);
                // like the bounds, they change only with the list (or a restored state,
                // which clears the key).
                let ranges: Vec<(usize, usize)> = bounds.windows(2).map(|w| (w[0], w[1])).collect();
                let found = &mut self.cross_found;
                found.resize_with(ranges.len(), Vec::new);
                found
                    .par_iter_mut()
                    .zip(&ranges)
                    .for_each(|(list, &(a, b))| {
                        list.clear();
                        if b == n {
                            // No later domain: no cross pairs (one thread: none at all).
                            return;
                        }
                        let ks = first_start[a] as usize..first_start[b] as usize;
                        for (k, &j) in ks.clone().zip(&pair_j[ks]) {
                            if j as usize >= b {
                                list.push(k as u32);
                            }
                        }
                    });
                self.cross_k.clear();
                for list in found.iter() {
                    self.cross_k.extend_from_slice(list);
                }
                self.domains = (key, bounds);
                // Radii, masses and materials change only with the list too (a particle
                // added or restored rebuilds it; the list's cells are sized by the radii).
                self.uniform = Uniform::of(p).filter(|_| !self.gather_pair_constants);
            }
            let law = Law {
                models: &models,
                p,
                table,
                dt,
                uniform: self.uniform,
            };
            let bounds = &self.domains.1;
            let parts = bounds.len() - 1;
            let ranges: Vec<(usize, usize)> = bounds.windows(2).map(|w| (w[0], w[1])).collect();
            let pair_ranges: Vec<(usize, usize)> = ranges
                .iter()
                .map(|&(a, b)| (first_start[a] as usize, first_start[b] as usize))
                .collect();
            // Phase 0: the cross pairs, evaluated in equal shares by every thread (they
            // gather at the domains' ends, so a domain's own share would leave the last one
            // idle).
            let cross_k = &self.cross_k;
            scratch.resize_with(parts, Default::default);
            let cross = &mut self.cross_out;
            cross.clear();
            cross.resize(cross_k.len(), (0, None));
            {
                let shares = parts.min(cross_k.len()).max(1);
                let cuts: Vec<usize> = (0..=shares).map(|s| s * cross_k.len() / shares).collect();
                // Each share's pairs span a range of the list; the ranges are disjoint.
                let spans: Vec<(usize, usize)> = cuts
                    .windows(2)
                    .map(|w| match w[0] < w[1] {
                        true => (cross_k[w[0]] as usize, cross_k[w[1] - 1] as usize + 1),
                        false => (0, 0),
                    })
                    .collect();
                let hist = split_spans(history, &spans);
                let act = split_spans(active, &spans);
                let outs = split_spans(
                    cross,
                    &cuts.windows(2).map(|w| (w[0], w[1])).collect::<Vec<_>>(),
                );
                outs.into_par_iter()
                    .zip(hist)
                    .zip(act)
                    .zip(cuts.par_windows(2))
                    .zip(&spans)
                    .zip(scratch.par_iter_mut())
                    .for_each(|(((((out, hist), act), w), &(k0, _)), (touch, outs))| {
                        let start = trace::now();
                        let ks = &cross_k[w[0]..w[1]];
                        let pairs = ks.iter().map(|&k| {
                            let k = k as usize;
                            (k, pair_i[k] as usize, pair_j[k] as usize)
                        });
                        scan_pairs(p, pairs, k0, hist, act, touch);
                        evaluate_pairs(law, batch, touch, hist, outs);
                        let mut done = touch.iter().zip(outs.iter()).peekable();
                        for (o, &k) in out.iter_mut().zip(ks) {
                            let kk = k as usize - k0;
                            let c = done.next_if(|(t, _)| t.0 as usize == kk).map(|(_, &c)| c);
                            *o = (pair_j[k as usize], c);
                        }
                        trace::span(Region::Cross, start);
                    });
            }
            let cross = &*cross;
            let inputs = SweepInputs {
                p,
                table,
                models: &models,
                walls,
                wall_clear,
                first_start,
                dt,
            };
            let wall_ranges: Vec<(usize, usize)> =
                ranges.iter().map(|&(a, b)| (a * nw, b * nw)).collect();
            let f_parts = split_spans(force, &ranges);
            let t_parts = split_spans(torque, &ranges);
            let d_parts = split_spans(particle_diss, &ranges);
            let h_parts = split_spans(history, &pair_ranges);
            let a_parts = split_spans(active, &pair_ranges);
            let wh_parts = split_spans(wall_hist, &wall_ranges);
            let we_parts = split_spans(wall_engaged, &wall_ranges);
            let wl_parts = split_spans(wall_load, &wall_ranges);
            // The kicked velocities go to spare arrays, swapped in after the pass: the
            // sweeps read the old ones.
            let kick_parts: Vec<Option<KickOut>> = match kick {
                Some(_) => {
                    spare.0.resize(n, Vec3::zeros());
                    spare.1.resize(n, Vec3::zeros());
                    let v = split_spans(&mut spare.0, &ranges);
                    let w = split_spans(&mut spare.1, &ranges);
                    let imp = split_spans(drag_impulse, &ranges);
                    v.into_iter()
                        .zip(w)
                        .zip(imp)
                        .map(|((v, w), imp)| Some((v, w, imp)))
                        .collect()
                }
                None => ranges.iter().map(|_| None).collect(),
            };
            // The next step's first kick goes to the look-ahead arrays (decision 90).
            let ahead_parts: Vec<Option<Ahead>> = match (kick, first) {
                (Some(kick), Some(_)) => {
                    let fluid = kick.medium == Medium::Fluid;
                    for a in [&mut look_ahead.x, &mut look_ahead.v, &mut look_ahead.omega] {
                        a.resize(n, Vec3::zeros());
                    }
                    look_ahead
                        .drag_impulse
                        .resize(if fluid { n } else { 0 }, Vec3::zeros());
                    let xs = split_spans(&mut look_ahead.x, &ranges);
                    let vs = split_spans(&mut look_ahead.v, &ranges);
                    let ws = split_spans(&mut look_ahead.omega, &ranges);
                    let is = match fluid {
                        true => split_spans(&mut look_ahead.drag_impulse, &ranges),
                        false => ranges.iter().map(|_| Default::default()).collect(),
                    };
                    xs.into_iter()
                        .zip(vs)
                        .zip(ws)
                        .zip(is)
                        .map(|(((x, v), omega), drag_impulse)| {
                            Some(Ahead {
                                x,
                                v,
                                omega,
                                drag_impulse,
                            })
                        })
                        .collect()
                }
                _ => ranges.iter().map(|_| None).collect(),
            };
            f_parts
                .into_par_iter()
                .zip(t_parts)
                .zip(d_parts)
                .zip(h_parts)
                .zip(a_parts)
                .zip(wh_parts)
                .zip(we_parts)
                .zip(wl_parts)
                .zip(scratch.par_iter_mut())
                .zip(kick_parts)
                .zip(ahead_parts)
                .enumerate()
                .map(
                    |(
                        d,
                        (
                            (
                                ((((((((force, torque), diss), hist), act), wh), we), wl), scratch),
                                kp,
                            ),
                            ap,
                        ),
                    )| {
                        let start = trace::now();
                        let timed = (parts > 1).then(Instant::now);
                        let (a, b) = ranges[d];
                        let base = first_start[a] as usize;
                        for (((f, t), m), e) in force
                            .iter_mut()
                            .zip(torque.iter_mut())
                            .zip(&mass[a..b])
                            .zip(&ext_force[a..b])
                        {
                            *f = *m * gravity + e;
                            *t = Vec3::zeros();
                        }
                        // The cross pairs of earlier domains come first in the list.
                        let own = cross_k.partition_point(|&k| (k as usize) < base);
                        for &(j, c) in &cross[..own] {
                            let j = j as usize;
                            if let (true, Some(c)) = ((a..b).contains(&j), c) {
                                force[j - a] -= c.force;
                                torque[j - a] += radius[j] * c.n_cross_ft - c.moment;
                            }
                        }
                        // This domain's cross pairs that touch, with their list index:
                        // merged by index with the chunks' own contacts below.
                        let mut own_cross = cross_k[own..]
                            .iter()
                            .zip(&cross[own..])
                            .filter_map(|(&k, &(_, c))| c.map(|c| (k as usize, c)))
                            .peekable();
                        let (touch, outs) = scratch;
                        let mut out = DomainOut {
                            a,
                            force,
                            torque,
                            diss,
                            wall_hist: wh,
                            wall_engaged: we,
                            wall_load: wl,
                        };
                        // This domain's cross pairs not yet passed (list order), to tell
                        // the chunks that hold none.
                        let mut cross_ahead = &cross_k[own..];
                        for c0 in (a..b).step_by(SWEEP_CHUNK) {
                            let c1 = (c0 + SWEEP_CHUNK).min(b);
                            let k1 = first_start[c1];
                            let at = cross_ahead.partition_point(|&k| k < k1);
                            let all_own = at == 0;
                            cross_ahead = &cross_ahead[at..];
                            // The chunk's own touching pairs (second member in this domain),
                            // evaluated first; then every contact's terms added in the
                            // sweep's order (list order; pairs apart add nothing).
                            scan_own_pairs(
                                p,
                                law.uniform,
                                (c0, c1, b, all_own),
                                first_start,
                                (pair_i, pair_j),
                                base,
                                hist,
                                act,
                                touch,
                            );
                            evaluate_pairs(law, batch, touch, hist, outs);
                            add_chunk(
                                inputs,
                                &mut out,
                                (c0, c1),
                                base,
                                (touch, outs),
                                &mut own_cross,
                            );
                        }
                        trace::span_of_domain(Region::Sweep, d, start);
                        let secs =
                            |t: Option<Instant>| t.map_or(0.0, |t| t.elapsed().as_secs_f64());
                        let (Some(second), Some((v, w, imp))) = (kick, kp) else {
                            return (true, false, secs(timed));
                        };
                        // Every force on this domain's particles is in: those of earlier
                        // domains' cross pairs came first, its own pairs and walls since.
                        let start = trace::now();
                        let DomainOut { force, torque, .. } = out;
                        let rates = kick_rates.span(force, torque, (a, b));
                        let old = (&p.v[a..b], &p.omega[a..b]);
                        let x = &p.x[a..b];
                        let (ok, moved) = match (first, ap) {
                            (Some(first), Some(out)) => {
                                let x_ref = (!rebuild).then(|| &x_build[a..b]);
                                let new = (v, w);
                                second.span_then_first(first, rates, x, x_ref, old, new, imp, out)
                            }
                            _ => (second.span(rates, x, old, (v, w), imp), false),
                        };
                        trace::span_of_domain(Region::Kick, d, start);
                        (ok, moved, secs(timed))
                    },
                )
                .collect_into_vec(&mut self.domain_outcomes);
            for (d, &(_, _, secs)) in self.domain_outcomes.iter().enumerate() {
                self.load.add(d, secs);
            }
            ok = self.domain_outcomes.iter().all(|o| o.0);
            moved = self.domain_outcomes.iter().any(|o| o.1);
        }
        if kick.is_some() {
            std::mem::swap(&mut self.particles.v, &mut self.kick_spare.0);
            std::mem::swap(&mut self.particles.omega, &mut self.kick_spare.1);
        }
        if let (Some(kick), Some(_), true) = (kick, first, ok) {
            self.ahead.ready = Some(kick.medium);
            self.ahead.moved = moved | rebuild;
        }
        // Dissipation of this step, per particle (its pairs as first member, then its
        // walls), summed in fixed chunks.
        let wd = &self.particle_dissipated;
        self.dissipated += det_sum(wd.len(), |i| wd[i]);
        ok
    }

    /// Elastic energy stored in all springs now (J), recomputed from the geometry and the
    /// contact history.
    pub fn elastic_energy(&self) -> f64 {
        let p = &self.particles;
        let nl = &self.neighbors;
        let pairs = det_sum(nl.len(), |k| {
            let (i, j) = (nl.pair_i[k] as usize, nl.pair_j[k] as usize);
            ContactGeometry::spheres(&p.body(i), &p.body(j)).map_or(0.0, |g| {
                let params = self.pairs.get(p.material[i], p.material[j]);
                contact::stored_energy(&self.models, params, &g, &nl.history[k])
            })
        });
        let nw = self.walls.walls.len();
        let walls = det_sum(p.len(), |i| {
            let body = p.body(i);
            self.walls
                .walls
                .iter()
                .enumerate()
                .filter_map(|(w, wall)| {
                    if !wall.covers(body.x) {
                        return None;
                    }
                    ContactGeometry::sphere_plane(&body, wall.point, wall.normal).map(|g| {
                        let params = self.pairs.get(p.material[i], wall.material);
                        contact::stored_energy(
                            &self.models,
                            params,
                            &g,
                            &self.walls.history[i * nw + w],
                        )
                    })
                })
                .sum::<f64>()
        });
        pairs + walls
    }
}

#[cfg(test)]
mod tests {
    use crate::contact::ContactHistory;
    use crate::material::Material;
    use crate::particles::{NewParticle, Particles};
    use crate::walls::Face;
    use crate::world::{DemWorld, WorldConfig};
    use crate::Vec3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `n³` equal beads of diameter `d`, bead `(a, b, c)` of the lattice at `at([a, b, c])`
    /// (which may draw jitter from the generator), thrown with velocities drawn in `v`'s
    /// ranges and spins about x and z up to 50 rad/s.
    fn thrown_beads(
        seed: u64,
        (n, d): (usize, f64),
        at: impl Fn([usize; 3], &mut ChaCha8Rng) -> Vec3,
        v: [std::ops::Range<f64>; 3],
    ) -> Particles {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut p = Particles::default();
        for k in 0..n * n * n {
            let x = at([k % n, (k / n) % n, k / (n * n)], &mut rng);
            p.push(NewParticle {
                x,
                v: Vec3::new(
                    rng.gen_range(v[0].clone()),
                    rng.gen_range(v[1].clone()),
                    rng.gen_range(v[2].clone()),
                ),
                omega: Vec3::new(rng.gen_range(-50.0..50.0), 0.0, rng.gen_range(-50.0..50.0)),
                radius: d / 2.0,
                density: 2500.0,
                material: 0,
                set: 0,
            });
        }
        p
    }

    /// The bits of each vector's components.
    fn vec_bits(v: &[Vec3]) -> Vec<[u64; 3]> {
        v.iter()
            .map(|v| [v.x, v.y, v.z].map(f64::to_bits))
            .collect()
    }

    /// Glass beads `p` (E = 1e7 Pa) in the box `[0, hi]` with `walls` and `plates`, under
    /// gravity, skin 0.3 mm, steps of `dt`.
    fn glass_world(
        p: Particles,
        hi: Vec3,
        walls: Vec<(Face, u16)>,
        plates: Vec<crate::walls::Wall>,
        dt: f64,
    ) -> DemWorld {
        DemWorld::new(
            WorldConfig {
                materials: vec![Material::glass(1e7, 0.25, 2500.0)],
                models: Default::default(),
                domain_lo: Vec3::zeros(),
                domain_hi: hi,
                walls,
                gravity: Vec3::new(0.0, 0.0, -9.81),
                dt,
                skin: 3e-4,
                max_initial_overlap: 0.5,
                plates,
            },
            p,
        )
        .expect("world")
    }

    /// 512 beads of 3 mm on a jittered lattice, thrown (`thrown_beads`, seed `seed`), in a
    /// fluid when `wet` (β, added mass and fluid velocity per bead), in a 5 cm box with
    /// three walls, steps of 2 µs.
    fn thrown_into_a_box(seed: u64, wet: bool) -> DemWorld {
        let d = 3e-3;
        let at = |m: [usize; 3], rng: &mut ChaCha8Rng| {
            Vec3::from(m.map(|m| 0.01 + 0.99 * d * m as f64 + rng.gen_range(-0.05..0.05) * d))
        };
        let mut p = thrown_beads(seed, (8, d), at, [-0.3..0.3, -0.3..0.3, -0.3..0.3]);
        if wet {
            for i in 0..p.len() {
                p.drag_coeff[i] = 1e-4 * (1.0 + (i % 5) as f64);
                p.added_mass[i] = 1e-6 * (i % 3) as f64;
                p.fluid_velocity[i] = Vec3::new(0.0, 0.01, -0.02 * (i % 2) as f64);
            }
        }
        let walls = vec![(Face::ZMin, 0), (Face::XMin, 0), (Face::YMin, 0)];
        glass_world(p, Vec3::repeat(0.05), walls, Vec::new(), 2e-6)
    }

    /// Domains tile the particles, are never empty and balance the pairs; spans cut out
    /// their parts and skip the gaps.
    #[test]
    fn domains_tile_the_particles_and_spans_skip_gaps() {
        // 10 particles with 0, 5, 5, 0, 0, 10, 0, 0, 0, 0 pairs as first member.
        let first_start = [0u32, 0, 5, 10, 10, 10, 20, 20, 20, 20, 20];
        let first_start = first_start.map(u64::from);
        assert_eq!(super::domain_bounds(&first_start, 1), vec![0, 10]);
        assert_eq!(super::domain_bounds(&first_start, 2), vec![0, 3, 10]);
        let four = super::domain_bounds(&first_start, 4);
        assert!(four.windows(2).all(|w| w[0] < w[1]), "{four:?}");
        assert_eq!((four[0], four[four.len() - 1]), (0, 10));
        assert_eq!(super::domain_bounds(&[0u64, 3], 8), vec![0, 1]);
        // Contacts weigh more than listed pairs: two particles of 4 pairs each, the first
        // with all four touching, split after the first.
        let active = [true, true, true, true, false, false, false, false];
        assert_eq!(
            super::balanced_domains(&[0, 4, 8], &active, 2),
            vec![0, 1, 2]
        );
        let mut v: Vec<u32> = (0..10).collect();
        let parts = crate::parallel::split_spans(&mut v, &[(1, 3), (3, 3), (6, 9)]);
        let got: Vec<Vec<u32>> = parts.into_iter().map(|p| p.to_vec()).collect();
        assert_eq!(got, vec![vec![1, 2], vec![], vec![6, 7, 8]]);
    }

    /// Equal beads (one radius, mass and material) take their pair constants and the
    /// touching test's `(rᵢ + rⱼ)²` worked out once; the same beads with them gathered per
    /// pair give the same bits: positions, velocities, spins, springs and the energy
    /// dissipated, over steps of impacts and rebuilds of the list, on one and two threads.
    #[test]
    fn equal_beads_give_the_bits_of_pair_constants_gathered_per_pair() {
        let run = |gather: bool, threads: usize| {
            crate::parallel::with_threads(threads, || {
                let mut w = thrown_into_a_box(11, false);
                w.gather_pair_constants = gather;
                w.forget_domains();
                w.run_steps(400).expect("steps");
                assert_eq!(w.uniform.is_some(), !gather);
                let bits = vec_bits;
                let springs: Vec<_> = w.neighbors.history.iter().map(|h| h.spring_t).collect();
                let closed = w.contact_count();
                (
                    (
                        bits(&w.particles.x),
                        bits(&w.particles.v),
                        bits(&w.particles.omega),
                    ),
                    (bits(&springs), w.dissipated.to_bits()),
                    (closed, w.neighbors.builds),
                )
            })
        };
        let reference = run(true, 1);
        let (closed, builds) = reference.2;
        // Enough happens for the test to mean something: contacts and rebuilds of the list.
        assert!(
            closed > 300 && builds > 2,
            "{closed} contacts, {builds} builds"
        );
        assert!(f64::from_bits(reference.1 .1) > 0.0);
        for threads in [1, 2] {
            assert!(run(false, threads) == reference, "{threads} thread(s)");
        }
    }

    /// The force domains' bounds weighted by their measured times (decision 91) change no
    /// bits: two threads with domain 0's times skewed a thousandfold either way, which moves
    /// the bounds, and two threads unskewed give the bits of one thread: positions,
    /// velocities, spins, springs and the energy dissipated, over impacts and rebuilds.
    #[test]
    fn domains_weighted_by_their_times_give_the_bits_of_one_thread() {
        let run = |threads: usize, skew: f64| {
            crate::parallel::with_threads(threads, || {
                let mut w = thrown_into_a_box(13, false);
                w.load.skew = skew;
                w.run_steps(400).expect("steps");
                let springs: Vec<_> = w.neighbors.history.iter().map(|h| h.spring_t).collect();
                let p = &w.particles;
                let bits = (
                    [&p.x, &p.v, &p.omega, &springs].map(|a| vec_bits(a)),
                    w.dissipated.to_bits(),
                    w.neighbors.builds,
                );
                (bits, w.load.weighted, w.domains.1.clone())
            })
        };
        let (one, _, _) = run(1, 1.0);
        let (plain, plain_weighted, _) = run(2, 1.0);
        // Domain 0 a thousand times slower, or faster, than measured: the weights sit at
        // their bounds whatever the machine's noise, and domain 0 shrinks, or grows.
        let (slow, slow_weighted, slow_bounds) = run(2, 1e3);
        let (fast, _, fast_bounds) = run(2, 1e-3);
        assert!(one.2 > 2, "{} builds", one.2);
        assert!(
            plain_weighted > 1 && slow_weighted > 1,
            "{plain_weighted}, {slow_weighted}"
        );
        assert!(
            slow_bounds[1] < fast_bounds[1],
            "{slow_bounds:?}, {fast_bounds:?}"
        );
        assert!(plain == one, "two threads");
        assert!(slow == one && fast == one, "two threads, skewed");
    }

    /// `DemWorld::step`, with the second half kick fused into the force pass (each domain
    /// kicks its particles right after its sweep, into spare arrays swapped in after), gives
    /// the bits of the force pass and then the kick on its own: positions, velocities, spins, drag impulses
    /// and the energy dissipated, step by step, dry and in a fluid (β, added mass and fluid
    /// velocity per bead), on one and two threads; and its state check fails where the
    /// kick's does.
    #[test]
    fn the_kick_fused_into_the_force_pass_gives_the_bits_of_the_kick_after_it() {
        use crate::integrate::{self, Medium};
        // One step as `DemWorld::step` took it before, the kick after the force pass; true
        // when the state check passes.
        let step_apart = |w: &mut DemWorld| {
            let lim2 = 0.25 * w.neighbors.skin * w.neighbors.skin;
            let medium = Medium::of(&w.particles);
            let x_ref = w.neighbors.build_positions();
            if integrate::kick_drift(&mut w.particles, w.dt, x_ref, lim2, medium) {
                w.neighbors.build(&w.particles);
            }
            w.walls.place(w.time + w.dt);
            w.compute_forces();
            let (lo, hi) = (w.domain_lo, w.domain_hi);
            let ok = integrate::kick(&mut w.particles, w.dt, lo, hi, medium);
            w.time += w.dt;
            ok
        };
        let bits = |w: &DemWorld| {
            let p = &w.particles;
            (
                [&p.x, &p.v, &p.omega, &p.drag_impulse].map(|a| vec_bits(a)),
                w.dissipated.to_bits(),
            )
        };
        for wet in [false, true] {
            for threads in [1, 2] {
                crate::parallel::with_threads(threads, || {
                    let mut fused = thrown_into_a_box(5, wet);
                    let mut apart = fused.clone();
                    let what = format!("wet {wet}, {threads} thread(s)");
                    for s in 0..300 {
                        assert!(fused.step().is_ok() && step_apart(&mut apart), "{what}");
                        assert!(bits(&fused) == bits(&apart), "{what}, step {s}");
                    }
                    // Enough happens: contacts, rebuilds, cross pairs on two threads, drag.
                    assert!(fused.contact_count() > 300, "{what}");
                    assert!(fused.neighbors.builds > 2, "{what}");
                    assert_eq!(fused.cross_k.is_empty(), threads == 1, "{what}");
                    let drag = fused
                        .particles
                        .drag_impulse
                        .iter()
                        .map(|v| v.norm())
                        .sum::<f64>();
                    assert_eq!(drag > 0.0, wet, "{what}");
                    // A bead outside the box fails both checks, with the same bits.
                    for w in [&mut fused, &mut apart] {
                        w.particles.x[300].z = -0.01;
                    }
                    assert!(fused.step().is_err() && !step_apart(&mut apart), "{what}");
                    assert!(bits(&fused) == bits(&apart), "{what}, outside");
                });
            }
        }
    }

    /// `DemWorld::run_steps_with`, where each step's force domains make the next step's first
    /// half kick and drift right after their second kick (decision 90), gives the bits of
    /// `DemWorld::step` taken one at a time, seen after every step: positions, velocities,
    /// spins, drag impulses, springs, list builds and the energy dissipated, dry and in a
    /// fluid (β, added mass and fluid velocity per bead), on one and two threads, over
    /// batches of several lengths; every step of a batch but its first takes the look-ahead;
    /// and a run that leaves the box stops at the same step with the same state.
    #[test]
    fn the_first_kick_made_in_the_step_before_gives_the_bits_of_the_step_on_its_own() {
        type Bits = ([Vec<[u64; 3]>; 5], u64, u64);
        let bits = |w: &DemWorld| -> Bits {
            let p = &w.particles;
            let springs: Vec<Vec3> = w.neighbors.history.iter().map(|h| h.spring_t).collect();
            (
                [&p.x, &p.v, &p.omega, &p.drag_impulse, &springs].map(|a| vec_bits(a)),
                w.dissipated.to_bits(),
                w.neighbors.builds,
            )
        };
        for wet in [false, true] {
            for threads in [1, 2] {
                crate::parallel::with_threads(threads, || {
                    let mut one = thrown_into_a_box(9, wet);
                    let mut batched = one.clone();
                    let what = format!("wet {wet}, {threads} thread(s)");
                    for n in [1u64, 2, 7, 90, 200] {
                        let mut seen = Vec::new();
                        let taken = batched.ahead.taken;
                        batched
                            .run_steps_with(n, |w| {
                                seen.push(bits(w));
                                // A copy taken between two steps makes its next step itself.
                                assert!(w.clone().ahead.ready.is_none());
                                Ok::<(), crate::error::DemError>(())
                            })
                            .expect("steps");
                        assert_eq!(batched.ahead.taken - taken, n - 1, "{what}, batch {n}");
                        assert_eq!(seen.len() as u64, n, "{what}");
                        for (s, got) in seen.iter().enumerate() {
                            one.step().expect("step");
                            assert!(*got == bits(&one), "{what}, batch {n}, step {s}");
                        }
                    }
                    // Enough happens: contacts, rebuilds, cross pairs on two threads, drag.
                    assert!(one.contact_count() > 300, "{what}");
                    assert!(one.neighbors.builds > 2, "{what}");
                    assert_eq!(one.cross_k.is_empty(), threads == 1, "{what}");
                    let drag = one.particles.drag_impulse.iter().map(|v| v.norm());
                    assert_eq!(drag.sum::<f64>() > 0.0, wet, "{what}");
                    // A bead thrown out of the box stops both runs at the same step, with
                    // the same state.
                    for w in [&mut one, &mut batched] {
                        w.particles.v[300].z = -1e3;
                    }
                    let stop = batched.run_steps(100).expect_err("leaves the box");
                    let mut steps = 0;
                    let stop_one = loop {
                        steps += 1;
                        if let Err(e) = one.step() {
                            break e;
                        }
                    };
                    assert_eq!(stop.to_string(), stop_one.to_string(), "{what}");
                    assert!(steps > 1 && batched.step == one.step, "{what}");
                    assert!(bits(&batched) == bits(&one), "{what}, stopped");
                });
            }
        }
    }

    /// Particles clear of the walls (`Walls::find_clear`) skip their walls' tests; every
    /// wall tested for every particle gives the same bits: positions, velocities, spins,
    /// wall springs, wall loads and the energy dissipated, over beads thrown at a box's five
    /// walls and at a container's plates whose floor slides out (a gate), with rebuilds of
    /// the list, on one and two threads.
    #[test]
    fn particles_clear_of_the_walls_give_the_bits_of_every_wall_tested() {
        let run = |every_wall: bool, threads: usize| {
            let d = 3e-3;
            let at = |m: [usize; 3], rng: &mut ChaCha8Rng| {
                let x = m.map(|m| 0.004 + 1.2 * d * m as f64 + rng.gen_range(-0.05..0.05) * d);
                // The first layers in a container whose floor is drawn out, the rest above.
                Vec3::new(x[0], x[1], x[2] + if m[2] < 2 { 0.0 } else { 0.01 })
            };
            let p = thrown_beads(7, (8, d), at, [-1.0..1.0, -1.0..1.0, -1.0..0.5]);
            let box_ = crate::pour::Container {
                lo: Vec3::new(0.002, 0.002, 0.0015),
                hi: Vec3::new(0.0316, 0.0316, 0.013),
            };
            let gate = crate::container::Gate {
                speed: 2.0,
                direction: Face::XMax,
            };
            let plates = crate::container::plates(&box_, 0.013, &gate, 0).expect("plates");
            crate::parallel::with_threads(threads, || {
                let walls = [Face::ZMin, Face::XMin, Face::XMax, Face::YMin, Face::YMax];
                let walls = walls.map(|f| (f, 0)).to_vec();
                let mut w = glass_world(p, Vec3::new(0.04, 0.04, 0.08), walls, plates, 4e-6);
                w.walls.test_every_wall = every_wall;
                w.walls.clear_for = None;
                let (mut clear_seen, mut engaged) = ((usize::MAX, 0), 0);
                for _ in 0..40 {
                    w.run_steps(50).expect("steps");
                    let c = w.walls.clear.iter().filter(|&&c| c).count();
                    clear_seen = (clear_seen.0.min(c), clear_seen.1.max(c));
                    engaged = engaged.max(w.walls.maybe_engaged.iter().filter(|&&e| e).count());
                }
                let bits = vec_bits;
                let springs: Vec<_> = w.walls.history.iter().map(|h| h.spring_t).collect();
                let (loads, evaluations) = w.walls.summed_loads();
                let loads: Vec<_> = loads.iter().map(|l| l.force).collect();
                (
                    (
                        bits(&w.particles.x),
                        bits(&w.particles.v),
                        bits(&w.particles.omega),
                    ),
                    (
                        bits(&springs),
                        bits(&loads),
                        evaluations,
                        w.dissipated.to_bits(),
                    ),
                    (engaged, w.neighbors.builds, clear_seen),
                )
            })
        };
        let reference = run(true, 1);
        let (engaged, builds, clear_seen) = reference.2;
        // Enough happens for the test to mean something: wall contacts (the most held at
        // once), rebuilds of the list, and (below) particles both clear and not.
        assert!(
            engaged > 10 && builds > 10,
            "{engaged} wall contacts, {builds} builds"
        );
        assert_eq!(clear_seen.1, 0, "the knob tests every wall");
        for threads in [1, 2] {
            let got = run(false, threads);
            let (lo, hi) = got.2 .2;
            assert!(
                hi > 50 && lo < 512 - 20,
                "clear particles {lo}..{hi} of 512"
            );
            assert!(
                (got.0.clone(), got.1.clone()) == (reference.0.clone(), reference.1.clone()),
                "{threads} thread(s)"
            );
        }
    }

    /// A bead sliding on the floor, so that its wall contact holds a tangential spring.
    fn sliding_bead() -> DemWorld {
        let glass = Material::glass(1e7, 0.25, 2500.0);
        let mut p = Particles::default();
        p.push(NewParticle {
            x: Vec3::new(0.05, 0.05, 1.49e-3),
            v: Vec3::new(0.1, 0.0, 0.0),
            omega: Vec3::zeros(),
            radius: 1.5e-3,
            density: 2500.0,
            material: 0,
            set: 0,
        });
        let mut w = DemWorld::new(
            WorldConfig {
                materials: vec![glass],
                models: Default::default(),
                domain_lo: Vec3::zeros(),
                domain_hi: Vec3::repeat(0.1),
                walls: vec![(Face::ZMin, 0)],
                gravity: Vec3::new(0.0, 0.0, -9.81),
                dt: 1e-5,
                skin: 5e-4,
                max_initial_overlap: 0.05,
                plates: Vec::new(),
            },
            p,
        )
        .expect("world");
        w.run_steps(3).expect("steps");
        w
    }

    /// A wall contact that ends clears its history, also when the history was put back
    /// from a copy (a checkpoint) after the flags that skip empty histories were last
    /// set: `set_history` makes them be rebuilt from what it puts back.
    #[test]
    fn a_wall_contact_that_ends_clears_its_history_also_after_the_history_is_put_back() {
        let empty = ContactHistory::default();
        let mut w = sliding_bead();
        let held = w.walls.history.clone();
        assert_ne!(held[0], empty, "the sliding contact holds a spring");
        // Lift the bead off: the contact ends and its history is cleared.
        w.particles.x[0].z = 0.05;
        w.compute_forces();
        assert_eq!(w.walls.history[0], empty);
        // Put the held history back (as a restore does) with the bead still off the floor:
        // the next evaluation must clear it again.
        w.walls.set_history(held.clone());
        w.compute_forces();
        assert_eq!(
            w.walls.history[0], empty,
            "a restored history outlived its contact"
        );
        // Writing the field directly, past `set_history`, would leave the flag saying
        // "empty": that is why the field's doc names the setter.
        w.walls.history = held;
        w.compute_forces();
        assert_ne!(w.walls.history[0], empty);
    }
}
