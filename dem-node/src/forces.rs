//! The force passes of one step: contact forces of every pair, walls, gravity and the
//! coupling force.
//!
//! Two code paths with the same arithmetic in the same order, so that 1 and N threads give
//! bit-identical results:
//! - one thread: a single sweep over the pairs in list order that adds each contact's force
//!   to both particles at once (no per-pair buffer), then a sweep over particles for walls;
//! - N threads: a parallel map of the pairs into a per-pair buffer, then a parallel gather
//!   per particle. A particle's pairs as second member all precede its pairs as first
//!   member in list order (the list is sorted by the first member), so gathering the
//!   second-member pairs, then the first-member ones, then the walls adds exactly the
//!   same terms in exactly the same order as the sweep.
//!
//! Energies dissipated are summed in fixed chunks of [`CHUNK`] in both paths.

use crate::contact::geometry::ContactGeometry;
use crate::contact::{self, ContactHistory, ContactModels};
use crate::material::PairTable;
use crate::neighbor::NeighborList;
use crate::parallel::{det_sum, CHUNK};
use crate::particles::{ParticleView as View, Particles};
use crate::walls::Wall;
use crate::world::DemWorld;
use crate::Vec3;
use rayon::prelude::*;

/// Per-pair result kept for the second member between the two passes (parallel path).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PairOut {
    force: Vec3,
    n_cross_ft: Vec3,
    moment: Vec3,
}

/// Sum of a particle's first-member contributions: force, torque, dissipation.
pub(crate) type FirstSum = (Vec3, Vec3, f64);

/// Particles per block of the parallel pair pass.
const BLOCK: usize = 256;

/// One block of the parallel pair pass: its first particle and its slices.
type Block<'a> = (
    usize,
    &'a mut [PairOut],
    &'a mut [ContactHistory],
    &'a mut [bool],
    &'a mut [FirstSum],
);

/// Split the pair arrays into the contiguous ranges owned by blocks of `block` particles.
fn split_by_first<'a>(
    first_start: &[u32],
    block: usize,
    mut out: &'a mut [PairOut],
    mut hist: &'a mut [ContactHistory],
    mut act: &'a mut [bool],
    mut sums: &'a mut [FirstSum],
) -> Vec<Block<'a>> {
    let n = first_start.len() - 1;
    let mut blocks = Vec::with_capacity(n.div_ceil(block));
    let mut i0 = 0;
    while i0 < n {
        let i1 = (i0 + block).min(n);
        let len = (first_start[i1] - first_start[i0]) as usize;
        let (o, o_rest) = std::mem::take(&mut out).split_at_mut(len);
        let (h, h_rest) = std::mem::take(&mut hist).split_at_mut(len);
        let (a, a_rest) = std::mem::take(&mut act).split_at_mut(len);
        let (s, s_rest) = std::mem::take(&mut sums).split_at_mut(i1 - i0);
        blocks.push((i0, o, h, a, s));
        out = o_rest;
        hist = h_rest;
        act = a_rest;
        sums = s_rest;
        i0 = i1;
    }
    blocks
}

/// The contact of pair (i, j): its output, or `None` when apart (history cleared once,
/// when the pair opens: `active` says whether it held history).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_contact(
    p: View,
    table: &PairTable,
    models: &ContactModels,
    i: usize,
    j: usize,
    hist: &mut ContactHistory,
    active: &mut bool,
    dt: f64,
) -> Option<contact::ContactOutput> {
    // Cheap rejection on positions and radii before the full kinematics are loaded.
    let rsum = p.radius[i] + p.radius[j];
    if (p.x[j] - p.x[i]).norm_squared() >= rsum * rsum {
        if *active {
            *hist = ContactHistory::default();
            *active = false;
        }
        return None;
    }
    match ContactGeometry::spheres(&p.body(i), &p.body(j)) {
        Some(geom) => {
            *active = true;
            let params = table.get(p.material[i], p.material[j]);
            Some(contact::evaluate(models, params, &geom, hist, dt))
        }
        None => {
            *hist = ContactHistory::default();
            *active = false;
            None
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
    if walls.is_empty() {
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

impl DemWorld {
    /// Contact, wall, body and coupling forces for the current positions and velocities;
    /// adds this step's dissipation to the ledger.
    pub fn compute_forces(&mut self) {
        self.walls.check_engaged_flags();
        let serial = rayon::current_num_threads() == 1;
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
            ..
        } = &mut self.particles;
        let p = View {
            x,
            v,
            omega,
            radius,
            mass,
            material,
        };
        let n = x.len();
        let NeighborList {
            pair_j,
            history,
            active,
            first_start,
            second_start,
            second_pairs,
            ..
        } = &mut self.neighbors;
        let wall_hist = &mut self.walls.history;
        let wall_engaged = &mut self.walls.maybe_engaged;
        let wall_load = &mut self.walls.load_sum;
        self.walls.load_evaluations += 1;
        let particle_diss = &mut self.particle_dissipated;

        if serial {
            for i in 0..n {
                force[i] = mass[i] * gravity + ext_force[i];
                torque[i] = Vec3::zeros();
            }
            for i in 0..n {
                let range = first_start[i] as usize..first_start[i + 1] as usize;
                let (mut f_first, mut t_first, mut d_first) = (Vec3::zeros(), Vec3::zeros(), 0.0);
                for k in range {
                    let j = pair_j[k] as usize;
                    let (hist, act) = (&mut history[k], &mut active[k]);
                    if let Some(c) = pair_contact(p, table, &models, i, j, hist, act, dt) {
                        force[j] -= c.force;
                        torque[j] += radius[j] * c.n_cross_ft - c.moment;
                        f_first += c.force;
                        t_first += radius[i] * c.n_cross_ft + c.moment;
                        d_first += c.dissipated;
                    }
                }
                force[i] += f_first;
                torque[i] += t_first;
                let h = &mut wall_hist[i * nw..(i + 1) * nw];
                let e = &mut wall_engaged[i * nw..(i + 1) * nw];
                let l = &mut wall_load[i * nw..(i + 1) * nw];
                particle_diss[i] = d_first
                    + wall_forces(
                        p,
                        table,
                        &models,
                        walls,
                        i,
                        h,
                        e,
                        l,
                        dt,
                        &mut force[i],
                        &mut torque[i],
                    );
            }
        } else {
            // Pass 1, parallel over blocks of particles: each block owns the contiguous
            // range of pairs whose first member it holds. It sums its particles'
            // first-member contributions and leaves the second-member ones in the buffer.
            // Only pairs in contact write their slot; pass 2 reads a slot only when its pair
            // is active, so stale slots are never read.
            let out = &mut self.pair_out;
            out.resize(history.len(), PairOut::default());
            let first_sums = &mut self.first_sums;
            first_sums.resize(n, (Vec3::zeros(), Vec3::zeros(), 0.0));
            let blocks = split_by_first(first_start, BLOCK, out, history, active, first_sums);
            blocks
                .into_par_iter()
                .for_each(|(i0, out, hist, act, sums)| {
                    let base = first_start[i0] as usize;
                    for (di, sum) in sums.iter_mut().enumerate() {
                        let i = i0 + di;
                        let (mut f_first, mut t_first, mut d_first) =
                            (Vec3::zeros(), Vec3::zeros(), 0.0);
                        let range = first_start[i] as usize..first_start[i + 1] as usize;
                        for (k, &j) in range.clone().zip(&pair_j[range]) {
                            let j = j as usize;
                            let kk = k - base;
                            if let Some(c) = pair_contact(
                                p,
                                table,
                                &models,
                                i,
                                j,
                                &mut hist[kk],
                                &mut act[kk],
                                dt,
                            ) {
                                out[kk] = PairOut {
                                    force: c.force,
                                    n_cross_ft: c.n_cross_ft,
                                    moment: c.moment,
                                };
                                f_first += c.force;
                                t_first += radius[i] * c.n_cross_ft + c.moment;
                                d_first += c.dissipated;
                            }
                        }
                        *sum = (f_first, t_first, d_first);
                    }
                });
            // Pass 2, parallel over particles: body force, then the second-member pairs in
            // list order, then the first-member sum, then the walls (the sweep's order).
            let out = &*out;
            let active = &*active;
            let sums = &*first_sums;
            let (second_start, second_pairs) = (&*second_start, &*second_pairs);
            let gather = |i: usize,
                          f: &mut Vec3,
                          t: &mut Vec3,
                          h: &mut [ContactHistory],
                          e: &mut [bool],
                          l: &mut [Vec3]| {
                *f = mass[i] * gravity + ext_force[i];
                *t = Vec3::zeros();
                let ri = radius[i];
                for &k in &second_pairs[second_start[i] as usize..second_start[i + 1] as usize] {
                    if active[k as usize] {
                        let o = &out[k as usize];
                        *f -= o.force;
                        *t += ri * o.n_cross_ft - o.moment;
                    }
                }
                let (f_first, t_first, d_first) = sums[i];
                *f += f_first;
                *t += t_first;
                d_first + wall_forces(p, table, &models, walls, i, h, e, l, dt, f, t)
            };
            let per_particle = force
                .par_iter_mut()
                .zip(torque.par_iter_mut())
                .zip(particle_diss.par_iter_mut())
                .enumerate()
                .with_min_len(CHUNK / 4);
            if nw > 0 {
                per_particle
                    .zip(wall_hist.par_chunks_mut(nw))
                    .zip(wall_engaged.par_chunks_mut(nw))
                    .zip(wall_load.par_chunks_mut(nw))
                    .for_each(|((((i, ((f, t), d)), h), e), l)| *d = gather(i, f, t, h, e, l));
            } else {
                per_particle
                    .for_each(|(i, ((f, t), d))| *d = gather(i, f, t, &mut [], &mut [], &mut []));
            }
        }
        // Dissipation of this step, per particle (its pairs as first member, then its
        // walls), summed in fixed chunks.
        let wd = &self.particle_dissipated;
        self.dissipated += det_sum(wd.len(), |i| wd[i]);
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
