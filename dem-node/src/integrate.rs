//! Velocity Verlet for translation and rotation (second order; LAMMPS `nve/sphere` order:
//! half kick, drift, forces, half kick), with the coupling drag `β (u_f − v)` treated
//! implicitly in each half kick so that small, strongly dragged particles stay stable for
//! any step: `v ← (v + h/m (F + β u_f)) / (1 + h β/m)`, `h = Δt/2`, where m includes the
//! added mass `C_m ρ_f V` when the scene turns it on (still fluid: `(m + m_a) dv/dt = F`).
use crate::parallel::{trace, Region};
use crate::particles::Particles;
use rayon::prelude::*;

/// Particles per task of a kick. A kick is a few arithmetic operations per particle, so it
/// runs as plain loops over contiguous slices of each chunk: rayon's zipped, indexed
/// per-item iterators took 30.3 ns per particle-step for the two half kicks on one thread
/// (638 beads), these loops 21.7 ns, the same bits. Chunks of this size still share the
/// work out when there are threads to share it.
const CHUNK: usize = 256;

/// What a kick reads besides the velocities, cut to a span of particles.
#[derive(Clone, Copy)]
pub(crate) struct Rates<'a> {
    force: &'a [crate::Vec3],
    torque: &'a [crate::Vec3],
    mass: &'a [f64],
    inertia: &'a [f64],
    drag_coeff: &'a [f64],
    fluid_velocity: &'a [crate::Vec3],
    added_mass: &'a [f64],
}

impl<'a> Rates<'a> {
    /// The particles' masses, inertias and fluid arrays, whole, with no forces yet.
    pub(crate) fn without_forces(
        mass: &'a [f64],
        inertia: &'a [f64],
        drag_coeff: &'a [f64],
        fluid_velocity: &'a [crate::Vec3],
        added_mass: &'a [f64],
    ) -> Self {
        Rates {
            force: &[],
            torque: &[],
            mass,
            inertia,
            drag_coeff,
            fluid_velocity,
            added_mass,
        }
    }

    /// Particles `a..b` of these arrays, with their forces and torques (`b − a` each).
    pub(crate) fn span(
        self,
        force: &'a [crate::Vec3],
        torque: &'a [crate::Vec3],
        (a, b): (usize, usize),
    ) -> Self {
        Rates {
            force: &force[..b - a],
            torque: &torque[..b - a],
            mass: &self.mass[a..b],
            inertia: &self.inertia[a..b],
            drag_coeff: &self.drag_coeff[a..b],
            fluid_velocity: &self.fluid_velocity[a..b],
            added_mass: &self.added_mass[a..b],
        }
    }
}

/// The particle arrays one kick reads and writes, cut to one chunk that starts at
/// particle `start`.
struct Chunk<'a> {
    start: usize,
    x: &'a mut [crate::Vec3],
    v: &'a mut [crate::Vec3],
    omega: &'a mut [crate::Vec3],
    drag_impulse: &'a mut [crate::Vec3],
    rates: Rates<'a>,
}

/// `p`'s arrays as [`CHUNK`]-particle chunks, in order, in parallel (nothing allocated).
fn chunks(p: &mut Particles) -> impl ParallelIterator<Item = Chunk<'_>> {
    let Particles {
        x,
        v,
        omega,
        force,
        torque,
        mass,
        inertia,
        drag_coeff,
        fluid_velocity,
        added_mass,
        drag_impulse,
        ..
    } = p;
    let (force, torque) = (&*force, &*torque);
    let whole = Rates::without_forces(mass, inertia, drag_coeff, fluid_velocity, added_mass);
    x.par_chunks_mut(CHUNK)
        .zip(v.par_chunks_mut(CHUNK))
        .zip(omega.par_chunks_mut(CHUNK))
        .zip(drag_impulse.par_chunks_mut(CHUNK))
        .enumerate()
        .map(move |(c, (((x, v), omega), drag_impulse))| {
            let start = c * CHUNK;
            let r = (start, start + x.len());
            Chunk {
                start,
                x,
                v,
                omega,
                drag_impulse,
                rates: whole.span(&force[r.0..], &torque[r.0..], r),
            }
        })
}

/// The velocities (or spins) a kick reads and where it writes their new values: in place
/// (`&mut [Vec3]`), or from the values the contacts saw into a second array (`(old, new)`,
/// the force pass's fused kick, decision 87). Indexed, not zipped: cut to the span's length
/// first, the loops below have no bounds checks (iterators zipped this deep did not
/// optimise: 77 instructions per particle against 21).
trait Slots: Sized {
    /// The first `n` slots.
    fn cut(self, n: usize) -> Self;
    fn old(&self, i: usize) -> crate::Vec3;
    fn put(&mut self, i: usize, v: crate::Vec3);
}

impl Slots for &mut [crate::Vec3] {
    #[inline(always)]
    fn cut(self, n: usize) -> Self {
        &mut self[..n]
    }
    #[inline(always)]
    fn old(&self, i: usize) -> crate::Vec3 {
        self[i]
    }
    #[inline(always)]
    fn put(&mut self, i: usize, v: crate::Vec3) {
        self[i] = v;
    }
}

impl Slots for (&[crate::Vec3], &mut [crate::Vec3]) {
    #[inline(always)]
    fn cut(self, n: usize) -> Self {
        (&self.0[..n], &mut self.1[..n])
    }
    #[inline(always)]
    fn old(&self, i: usize) -> crate::Vec3 {
        self.0[i]
    }
    #[inline(always)]
    fn put(&mut self, i: usize, v: crate::Vec3) {
        self.1[i] = v;
    }
}

impl Rates<'_> {
    /// Both half kicks' shared part for every particle of the span: `v` with the implicit
    /// drag and `ω`, from each old value into its slot; `then(i, v, ω)` runs after particle
    /// `i`'s kick (the drift, a check).
    #[inline(always)]
    fn half_kicks(
        self,
        h: f64,
        medium: Medium,
        slots: (impl Slots, impl Slots),
        drag_impulse: &mut [crate::Vec3],
        then: impl FnMut(usize, crate::Vec3, crate::Vec3),
    ) {
        match medium {
            Medium::Fluid => self.half_kicks_in_fluid(h, slots, drag_impulse, then),
            Medium::Dry => self.half_kicks_dry(h, slots, then),
        }
    }

    /// [`Rates::half_kicks`] with no fluid: β = 0 and no added mass, so `half_kick` is
    /// `v + (h / m) F` (`m + 0.0` is `m`) and no drag impulse is recorded; the same bits,
    /// without reading the four fluid arrays (a third of the kicks' memory traffic).
    #[inline(always)]
    fn half_kicks_dry(
        self,
        h: f64,
        (v, omega): (impl Slots, impl Slots),
        mut then: impl FnMut(usize, crate::Vec3, crate::Vec3),
    ) {
        let n = self.force.len();
        let (mut v, mut omega) = (v.cut(n), omega.cut(n));
        let (force, torque, mass, inertia) = (
            &self.force[..n],
            &self.torque[..n],
            &self.mass[..n],
            &self.inertia[..n],
        );
        for i in 0..n {
            let vi = v.old(i) + (h / mass[i]) * force[i];
            v.put(i, vi);
            let wi = omega.old(i) + h / inertia[i] * torque[i];
            omega.put(i, wi);
            then(i, vi, wi);
        }
    }

    #[inline(always)]
    fn half_kicks_in_fluid(
        self,
        h: f64,
        (v, omega): (impl Slots, impl Slots),
        drag_impulse: &mut [crate::Vec3],
        mut then: impl FnMut(usize, crate::Vec3, crate::Vec3),
    ) {
        let n = self.force.len();
        let (mut v, mut omega, imp) = (v.cut(n), omega.cut(n), &mut drag_impulse[..n]);
        let (force, torque, mass, inertia, beta, u, ma) = (
            &self.force[..n],
            &self.torque[..n],
            &self.mass[..n],
            &self.inertia[..n],
            &self.drag_coeff[..n],
            &self.fluid_velocity[..n],
            &self.added_mass[..n],
        );
        for i in 0..n {
            let vi = half_kick(v.old(i), force[i], mass[i] + ma[i], beta[i], u[i], h);
            v.put(i, vi);
            record_drag(&mut imp[i], beta[i], u[i], vi, h);
            let wi = omega.old(i) + h / inertia[i] * torque[i];
            omega.put(i, wi);
            then(i, vi, wi);
        }
    }
}

/// What the particles move in: a fluid (some drag β or added mass per particle, as the
/// coupling or a caller set them) or nothing (every β and added mass zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Medium {
    /// Drag, fluid velocity and added mass are read per particle.
    Fluid,
    /// No fluid: the kicks read neither (the same result as `Fluid` with them all zero).
    Dry,
}

impl Medium {
    /// `Dry` when every β and every added mass of `p` is zero (with β = 0 the fluid velocity
    /// is not read either), else `Fluid`. Decided on the values themselves, since anyone may
    /// set them; a coupled scene answers at its first particle.
    pub fn of(p: &Particles) -> Medium {
        // ±0 have no bits but the sign's; a NaN or any other value has some. An OR over the
        // arrays, which vectorises (an `all` that stops early does not).
        let zero = |a: &[f64]| a.iter().fold(0u64, |acc, b| acc | (b.to_bits() << 1)) == 0;
        match zero(&p.drag_coeff) && zero(&p.added_mass) {
            true => Medium::Dry,
            false => Medium::Fluid,
        }
    }
}

/// First half kick and drift: `v += h a`, `ω += h α`, `x += Δt v`. Returns true when a
/// particle has moved more than `√lim2` from `x_ref` (the neighbour-list positions; an
/// empty `x_ref` means "rebuild"), fused into the same pass.
pub fn kick_drift(
    p: &mut Particles,
    dt: f64,
    x_ref: &[crate::Vec3],
    lim2: f64,
    medium: Medium,
) -> bool {
    let h = 0.5 * dt;
    let rebuild = x_ref.len() != p.x.len();
    chunks(p)
        .map(|ch| {
            let start = trace::now();
            let mut moved = rebuild;
            let x = ch.x;
            let x_ref = if rebuild {
                &[][..]
            } else {
                &x_ref[ch.start..ch.start + x.len()]
            };
            ch.rates
                .half_kicks(h, medium, (ch.v, ch.omega), ch.drag_impulse, |i, v, _| {
                    x[i] += dt * v;
                    moved |= !rebuild && (x[i] - x_ref[i]).norm_squared() > lim2;
                });
            trace::span(Region::KickDrift, start);
            moved
        })
        .reduce(|| rebuild, |a, b| a | b)
}

/// The next step's first half kick and drift, made in the same pass over a force domain's
/// particles as its second kick (decision 90, [`SecondKick::span_then_first`]), with its
/// time step and medium (nothing that sets β or added mass runs between the two kicks):
/// the same arithmetic as [`kick_drift`], so the same bits, written to the look-ahead
/// arrays instead of in place, so that the state between the two steps stays what it is
/// without it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FirstKick {
    /// The squared displacement that calls for a rebuild ([`kick_drift`]'s `lim2`).
    pub lim2: f64,
}

/// Where the fused first kick of one span writes: the drifted positions, the half-kicked
/// velocities and spins, and (in a fluid) the drag impulses.
pub(crate) struct Ahead<'a> {
    pub x: &'a mut [crate::Vec3],
    pub v: &'a mut [crate::Vec3],
    pub omega: &'a mut [crate::Vec3],
    /// Empty when dry: the dry kicks record no drag impulse.
    pub drag_impulse: &'a mut [crate::Vec3],
}

/// The second half kick's time step, box and medium.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SecondKick {
    /// The time step (s); the kick is half of it.
    pub dt: f64,
    /// The box the state check holds the particles to.
    pub lo: crate::Vec3,
    pub hi: crate::Vec3,
    /// Whether the kick reads the fluid's arrays.
    pub medium: Medium,
}

impl SecondKick {
    /// The second half kick of the particles at `x`, from each old velocity into its slot,
    /// with the state check of [`kick`] over the whole span.
    #[inline(always)]
    fn checked(
        self,
        rates: Rates<'_>,
        x: &[crate::Vec3],
        slots: (impl Slots, impl Slots),
        drag_impulse: &mut [crate::Vec3],
    ) -> bool {
        let mut check = StateCheck::new();
        rates.half_kicks(
            0.5 * self.dt,
            self.medium,
            slots,
            drag_impulse,
            |i, v, w| check.add(x[i], v, w),
        );
        check.ok(x.is_empty(), self.lo, self.hi)
    }

    /// The second half kick of one span of particles (a force domain, right after its
    /// sweep, decision 87): reads the velocities `old` the contacts saw and writes the new
    /// ones to `new`, which the caller then swaps in. The same arithmetic as [`kick`], so the
    /// same bits; returns what [`kick`] returns for the span.
    pub(crate) fn span(
        self,
        rates: Rates<'_>,
        x: &[crate::Vec3],
        old: (&[crate::Vec3], &[crate::Vec3]),
        new: (&mut [crate::Vec3], &mut [crate::Vec3]),
        drag_impulse: &mut [crate::Vec3],
    ) -> bool {
        let slots = ((old.0, new.0), (old.1, new.1));
        self.checked(rates, x, slots, drag_impulse)
    }

    /// [`SecondKick::span`], and in the same pass over the particles the next step's first
    /// half kick and drift ([`FirstKick`]) from the new velocities and spins, into `ahead`:
    /// one read of the span's arrays for both kicks. `x_ref` is the span's share of the
    /// neighbour list's positions, or `None` when the list is to be rebuilt anyway. Returns
    /// what [`SecondKick::span`] and [`kick_drift`] return for the span.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn span_then_first(
        self,
        first: FirstKick,
        rates: Rates<'_>,
        x: &[crate::Vec3],
        x_ref: Option<&[crate::Vec3]>,
        old: (&[crate::Vec3], &[crate::Vec3]),
        new: (&mut [crate::Vec3], &mut [crate::Vec3]),
        drag_impulse: &mut [crate::Vec3],
        ahead: Ahead<'_>,
    ) -> (bool, bool) {
        match self.medium {
            Medium::Fluid => {
                self.both_kicks::<true>(first, rates, (x, x_ref), old, new, drag_impulse, ahead)
            }
            Medium::Dry => {
                self.both_kicks::<false>(first, rates, (x, x_ref), old, new, drag_impulse, ahead)
            }
        }
    }

    /// [`SecondKick::span_then_first`] in a fluid (`FLUID`) or dry: each particle's terms
    /// are those of [`Rates::half_kicks`] (dry: β = 0 and no added mass, so `half_kick` is
    /// `v + (h / m) F`, and no drag impulse).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn both_kicks<const FLUID: bool>(
        self,
        first: FirstKick,
        rates: Rates<'_>,
        (x, x_ref): (&[crate::Vec3], Option<&[crate::Vec3]>),
        old: (&[crate::Vec3], &[crate::Vec3]),
        new: (&mut [crate::Vec3], &mut [crate::Vec3]),
        drag_impulse: &mut [crate::Vec3],
        ahead: Ahead<'_>,
    ) -> (bool, bool) {
        let n = rates.force.len();
        let (dt, lim2) = (self.dt, first.lim2);
        let h = 0.5 * dt;
        let (force, torque, mass, inertia) = (
            &rates.force[..n],
            &rates.torque[..n],
            &rates.mass[..n],
            &rates.inertia[..n],
        );
        let (x, v_old, w_old) = (&x[..n], &old.0[..n], &old.1[..n]);
        let (v_new, w_new) = (&mut new.0[..n], &mut new.1[..n]);
        let (xa, va, wa) = (&mut ahead.x[..n], &mut ahead.v[..n], &mut ahead.omega[..n]);
        let (beta, u, ma, imp, imp_a) = match FLUID {
            true => (
                &rates.drag_coeff[..n],
                &rates.fluid_velocity[..n],
                &rates.added_mass[..n],
                &mut drag_impulse[..n],
                &mut ahead.drag_impulse[..n],
            ),
            false => (&[][..], &[][..], &[][..], &mut [][..], &mut [][..]),
        };
        let mut check = StateCheck::new();
        let mut moved = x_ref.is_none();
        for i in 0..n {
            // The second kick, as `half_kicks` makes it.
            let (v1, v2);
            if FLUID {
                let m = mass[i] + ma[i];
                v1 = half_kick(v_old[i], force[i], m, beta[i], u[i], h);
                record_drag(&mut imp[i], beta[i], u[i], v1, h);
                // The next step's, from the new velocity.
                v2 = half_kick(v1, force[i], m, beta[i], u[i], h);
                imp_a[i] = imp[i];
                record_drag(&mut imp_a[i], beta[i], u[i], v2, h);
            } else {
                v1 = v_old[i] + (h / mass[i]) * force[i];
                v2 = v1 + (h / mass[i]) * force[i];
            }
            v_new[i] = v1;
            let w1 = w_old[i] + h / inertia[i] * torque[i];
            w_new[i] = w1;
            // The second kick's state check ([`SecondKick::checked`]).
            let xi = x[i];
            check.add(xi, v1, w1);
            // The next step's first kick and drift ([`kick_drift`]).
            va[i] = v2;
            wa[i] = w1 + h / inertia[i] * torque[i];
            xa[i] = xi + dt * v2;
            if let Some(x_ref) = x_ref {
                moved |= (xa[i] - x_ref[i]).norm_squared() > lim2;
            }
        }
        (check.ok(n == 0, self.lo, self.hi), moved)
    }
}

/// The second kick's state check of a span, gathered particle by particle: its lowest and
/// highest coordinates and the sum of every position, velocity and spin component ([`kick`]).
struct StateCheck {
    low: crate::Vec3,
    high: crate::Vec3,
    sum: crate::Vec3,
}

impl StateCheck {
    fn new() -> Self {
        StateCheck {
            low: crate::Vec3::repeat(f64::INFINITY),
            high: -crate::Vec3::repeat(f64::INFINITY),
            sum: crate::Vec3::zeros(),
        }
    }

    /// One particle at `x`, with velocity `v` and spin `w` after the kick.
    #[inline(always)]
    fn add(&mut self, x: crate::Vec3, v: crate::Vec3, w: crate::Vec3) {
        for a in 0..3 {
            self.low[a] = if x[a] < self.low[a] {
                x[a]
            } else {
                self.low[a]
            };
            self.high[a] = if x[a] > self.high[a] {
                x[a]
            } else {
                self.high[a]
            };
        }
        self.sum += x + v + w;
    }

    /// Every particle finite and inside `[lo, hi]` (an empty span passes).
    fn ok(&self, empty: bool, lo: crate::Vec3, hi: crate::Vec3) -> bool {
        empty
            || (self.sum.sum().is_finite() && inside(self.low, lo, hi) && inside(self.high, lo, hi))
    }
}

/// Second half kick with the forces of the new positions. Returns true when every particle
/// is finite and inside `[lo, hi]`, checked in the same pass per chunk: the chunk's lowest
/// and highest coordinates against the box, and the sum of every position, velocity and
/// spin component for finiteness (a NaN or an infinity anywhere makes it non-finite). It
/// can say false where [`state_ok`] would pass every particle (a sum that overflows, at
/// 1e308); the caller then tests them one by one, as on a true failure.
pub fn kick(p: &mut Particles, dt: f64, lo: crate::Vec3, hi: crate::Vec3, medium: Medium) -> bool {
    let second = SecondKick { dt, lo, hi, medium };
    chunks(p)
        .map(|ch| {
            let start = trace::now();
            let ok = second.checked(ch.rates, ch.x, (ch.v, ch.omega), ch.drag_impulse);
            trace::span(Region::Kick, start);
            ok
        })
        .reduce(|| true, |a, b| a & b)
}

/// Finite and inside the box.
#[inline(always)]
pub fn state_ok(
    x: crate::Vec3,
    v: crate::Vec3,
    w: crate::Vec3,
    lo: crate::Vec3,
    hi: crate::Vec3,
) -> bool {
    inside(x, lo, hi) && (v.sum() + w.sum()).is_finite()
}

/// `x` inside the box `[lo, hi]` (a NaN coordinate is not).
#[inline(always)]
fn inside(x: crate::Vec3, lo: crate::Vec3, hi: crate::Vec3) -> bool {
    x.x >= lo.x && x.y >= lo.y && x.z >= lo.z && x.x <= hi.x && x.y <= hi.y && x.z <= hi.z
}

/// Add the drag impulse `h β (u_f − v_new)` of one implicit half kick to the ledger, so the
/// momentum handed to the fluid is exactly what the particle received.
#[inline(always)]
fn record_drag(imp: &mut crate::Vec3, beta: f64, u: crate::Vec3, v_new: crate::Vec3, h: f64) {
    if beta != 0.0 {
        *imp += (h * beta) * (u - v_new);
    }
}

#[inline(always)]
fn half_kick(
    v: crate::Vec3,
    f: crate::Vec3,
    m: f64,
    beta: f64,
    u: crate::Vec3,
    h: f64,
) -> crate::Vec3 {
    if beta == 0.0 {
        v + (h / m) * f
    } else {
        (v + (h / m) * (f + beta * u)) / (1.0 + h * beta / m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NewParticle;
    use crate::Vec3;

    /// 600 beads (three chunks, the last one short), each with its own β, added mass and
    /// force.
    fn beads() -> Particles {
        let mut p = Particles::default();
        for i in 0..600 {
            let f = i as f64;
            p.push(NewParticle {
                x: Vec3::new(1e-3 * f, 0.5, 0.5),
                v: Vec3::new(0.01 * f.sin(), 0.0, -0.3),
                omega: Vec3::new(0.0, 1.0, 0.0),
                radius: 1.5e-3,
                density: 2500.0,
                material: 0,
                set: 0,
            });
            p.drag_coeff[i] = if i % 7 == 0 {
                0.0
            } else {
                1e-3 * (1.0 + 0.01 * f)
            };
            p.added_mass[i] = 1e-5 * (i % 3) as f64;
            p.fluid_velocity[i] = Vec3::new(0.0, 0.0, 0.01 * f.cos());
            p.force[i] = Vec3::new(1e-6 * f, 2e-6, -3e-4);
            p.torque[i] = Vec3::new(0.0, 0.0, 1e-9 * f);
        }
        p
    }

    /// The half kick of one particle alone, as the module doc writes it, for comparison.
    fn by_hand(p: &Particles, i: usize, h: f64) -> (Vec3, Vec3) {
        let v = half_kick(
            p.v[i],
            p.force[i],
            p.mass[i] + p.added_mass[i],
            p.drag_coeff[i],
            p.fluid_velocity[i],
            h,
        );
        (v, p.omega[i] + h / p.inertia[i] * p.torque[i])
    }

    #[test]
    fn the_chunked_kicks_compute_each_particle_as_its_formulas_do_and_see_the_last_chunk_move() {
        let dt = 2.5e-5;
        let mut p = beads();
        let before = p.clone();
        // Nothing has moved more than √lim2 from the reference…
        let x_ref = p.x.clone();
        assert!(!kick_drift(&mut p, dt, &x_ref, 1e-6, Medium::Fluid));
        for i in 0..p.len() {
            let (v, w) = by_hand(&before, i, 0.5 * dt);
            assert_eq!((p.v[i], p.omega[i]), (v, w), "particle {i}");
            assert_eq!(p.x[i], before.x[i] + dt * v, "particle {i}");
        }
        // …and the last particle, whose reference is 2 mm away, has.
        let mut x_ref = p.x.clone();
        x_ref[599].y += 2e-3;
        assert!(kick_drift(&mut p.clone(), dt, &x_ref, 1e-6, Medium::Fluid));
        assert!(
            kick_drift(&mut p.clone(), dt, &[], 1e-6, Medium::Fluid),
            "no reference: rebuild"
        );
        let mid = p.clone();
        assert!(kick(
            &mut p,
            dt,
            Vec3::repeat(-1.0),
            Vec3::repeat(2.0),
            Medium::Fluid
        ));
        for i in 0..p.len() {
            assert_eq!(
                (p.v[i], p.omega[i]),
                by_hand(&mid, i, 0.5 * dt),
                "particle {i}"
            );
        }
        // A particle of the last chunk outside the box fails the state check.
        assert!(!kick(
            &mut p,
            dt,
            Vec3::repeat(-1.0),
            Vec3::new(0.598, 2.0, 2.0),
            Medium::Fluid
        ));
    }

    /// The second kick's state check, made per chunk (lowest and highest coordinates, the sum
    /// of every component), fails exactly where one particle's [`state_ok`] fails: a
    /// position beyond each face of the box, a NaN or infinite position, velocity or spin,
    /// in any of the three chunks; and passes a state that is fine.
    #[test]
    fn the_chunked_state_check_fails_where_a_particle_does() {
        let (dt, lo, hi) = (2.5e-5, Vec3::repeat(-1.0), Vec3::repeat(2.0));
        assert!(kick(&mut beads(), dt, lo, hi, Medium::Fluid));
        assert!(kick(&mut beads(), dt, lo, hi, Medium::Dry));
        type Spoil = fn(&mut Particles, usize);
        let spoils: [(&str, Spoil); 9] = [
            ("below x", |p, i| p.x[i].x = -1.5),
            ("above y", |p, i| p.x[i].y = 2.5),
            ("below z", |p, i| p.x[i].z = -1.0 - 1e-9),
            ("above z", |p, i| p.x[i].z = 3.0),
            ("NaN position", |p, i| p.x[i].y = f64::NAN),
            ("NaN velocity", |p, i| p.v[i].z = f64::NAN),
            ("infinite velocity", |p, i| p.v[i].x = f64::NEG_INFINITY),
            ("NaN spin", |p, i| p.omega[i].x = f64::NAN),
            ("infinite spin", |p, i| p.omega[i].z = f64::INFINITY),
        ];
        for (what, spoil) in spoils {
            for i in [0, 300, 599] {
                for medium in [Medium::Fluid, Medium::Dry] {
                    let mut p = beads();
                    spoil(&mut p, i);
                    let mut one = p.clone();
                    assert!(!kick(&mut p, dt, lo, hi, medium), "{what}, particle {i}");
                    // The same state after the kick, one particle at a time, fails too.
                    kick(&mut one, dt, lo, hi, medium);
                    let bad = (0..one.len())
                        .filter(|&k| !state_ok(one.x[k], one.v[k], one.omega[k], lo, hi))
                        .collect::<Vec<_>>();
                    assert_eq!(bad, vec![i], "{what}, particle {i}");
                }
            }
        }
    }

    /// With every β, fluid velocity and added mass zero, the dry kicks give the bits of the
    /// general ones, drift, rebuild flag and state check included; and with a fluid the
    /// dry kicks would differ (so the comparison can fail).
    #[test]
    fn the_dry_kicks_give_the_bits_of_the_general_ones_without_a_fluid() {
        let dt = 2.5e-5;
        let mut dry = beads();
        for i in 0..dry.len() {
            (dry.drag_coeff[i], dry.added_mass[i]) = (0.0, 0.0);
            dry.fluid_velocity[i] = Vec3::zeros();
        }
        assert_eq!(Medium::of(&dry), Medium::Dry);
        assert_eq!(Medium::of(&beads()), Medium::Fluid);
        for (b, m, medium) in [
            (-0.0, 0.0, Medium::Dry),
            (0.0, -0.0, Medium::Dry),
            (f64::NAN, 0.0, Medium::Fluid),
            (0.0, 1e-300, Medium::Fluid),
            (-5e-324, 0.0, Medium::Fluid),
        ] {
            let mut p = dry.clone();
            (p.drag_coeff[599], p.added_mass[599]) = (b, m);
            assert_eq!(Medium::of(&p), medium, "beta {b}, added mass {m}");
        }
        let x_ref = dry.x.clone();
        let (lo, hi) = (Vec3::repeat(-1.0), Vec3::repeat(2.0));
        let mut general = dry.clone();
        for _ in 0..3 {
            let moved_d = kick_drift(&mut dry, dt, &x_ref, 1e-12, Medium::Dry);
            let moved_g = kick_drift(&mut general, dt, &x_ref, 1e-12, Medium::Fluid);
            assert_eq!(moved_d, moved_g);
            assert!(kick(&mut dry, dt, lo, hi, Medium::Dry));
            assert!(kick(&mut general, dt, lo, hi, Medium::Fluid));
        }
        assert!(dry.x == general.x && dry.v == general.v && dry.omega == general.omega);
        assert!(dry.drag_impulse == general.drag_impulse);
        let (mut wet_d, mut wet_g) = (beads(), beads());
        kick(&mut wet_d, dt, lo, hi, Medium::Dry);
        kick(&mut wet_g, dt, lo, hi, Medium::Fluid);
        assert!(
            wet_d.v != wet_g.v,
            "β and added mass must matter in a fluid"
        );
    }
}
