//! Four sphere contacts at once: the geometry of [`super::ContactGeometry::spheres`] and the law of
//! [`super::evaluate`], lane by lane, so that the compiler can use the vector unit (two lanes
//! per instruction with SSE2, four with AVX, chosen at run time).
//!
//! **Same bits as the scalar law.** Each lane runs the scalar law's operations in the scalar
//! law's order (nalgebra's: a dot product is `(x₁y₁ + x₂y₂) + x₃y₃`, a cross product
//! `a_y b_z − a_z b_y, …`, a sum starts from 0), and IEEE 754 rounds a vector lane exactly as
//! the scalar operation; Rust never fuses a multiply and an add. A branch of the scalar law
//! becomes both sides computed and one chosen per lane; the side not taken is computed on
//! safe operands (no division by zero, no root of a negative), so that a host running with
//! floating-point traps sees no invalid operation. `tests` checks the bits against
//! [`super::evaluate`] on random contacts, every branch visited.
//!
//! The models it covers ([`covers`]): the shipped ones, Hertz with the sampled Tsuji dashpot
//! (either tension rule) or none, Mindlin with either Coulomb basis, Marshall twisting or none,
//! no rolling. Other models take the scalar law.

use super::damping::DashpotIntegration;
use super::{ContactHistory, ContactModels, ContactOutput, DampingModel, TangentialModel};
use super::{CoulombBasis, RollingModel, TensionRule, TwistingModel};
use crate::material::{PairParams, PairTable};
use crate::particles::ParticleView;
use crate::Vec3;

/// Contacts per batch.
pub const LANES: usize = 4;

/// Whether the batch law covers these models (else the scalar law runs).
pub fn covers(models: &ContactModels) -> bool {
    let damping = match models.damping {
        DampingModel::None => true,
        DampingModel::Tsuji { integration, .. } => integration == DashpotIntegration::Sampled,
    };
    let twisting = matches!(
        models.twisting,
        TwistingModel::None | TwistingModel::Marshall
    );
    damping
        && matches!(models.tangential, TangentialModel::Mindlin { .. })
        && twisting
        && models.rolling == RollingModel::None
}

/// One value per lane.
#[derive(Clone, Copy)]
struct X([f64; LANES]);

/// One flag per lane, as a mask (all bits set, or none), the form a vector compare gives.
#[derive(Clone, Copy)]
struct M([u64; LANES]);

#[inline(always)]
fn m(f: impl Fn(usize) -> bool) -> M {
    M(std::array::from_fn(|l| u64::from(f(l)).wrapping_neg()))
}

#[inline(always)]
fn x(f: impl Fn(usize) -> f64) -> X {
    X(std::array::from_fn(f))
}

impl X {
    #[inline(always)]
    fn splat(v: f64) -> X {
        X([v; LANES])
    }
    #[inline(always)]
    fn sqrt(self) -> X {
        x(|l| self.0[l].sqrt())
    }
    #[inline(always)]
    fn max(self, o: X) -> X {
        x(|l| self.0[l].max(o.0[l]))
    }
    #[inline(always)]
    fn abs(self) -> X {
        x(|l| self.0[l].abs())
    }
    #[inline(always)]
    fn signum(self) -> X {
        x(|l| self.0[l].signum())
    }
    #[inline(always)]
    fn gt(self, o: X) -> M {
        m(|l| self.0[l] > o.0[l])
    }
    #[inline(always)]
    fn lt(self, o: X) -> M {
        m(|l| self.0[l] < o.0[l])
    }
}

impl M {
    /// `a` where the flag is set, else `b`.
    #[inline(always)]
    fn pick(self, a: X, b: X) -> X {
        x(|l| if self.0[l] != 0 { a.0[l] } else { b.0[l] })
    }
    #[inline(always)]
    fn pick3(self, a: V, b: V) -> V {
        V {
            x: self.pick(a.x, b.x),
            y: self.pick(a.y, b.y),
            z: self.pick(a.z, b.z),
        }
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl std::ops::$tr for X {
            type Output = X;
            #[inline(always)]
            fn $f(self, o: X) -> X {
                x(|l| self.0[l] $op o.0[l])
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl std::ops::Neg for X {
    type Output = X;
    #[inline(always)]
    fn neg(self) -> X {
        x(|l| -self.0[l])
    }
}

/// A vector per lane.
#[derive(Clone, Copy)]
struct V {
    x: X,
    y: X,
    z: X,
}

impl V {
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> Vec3) -> V {
        let v: [Vec3; LANES] = std::array::from_fn(f);
        V {
            x: x(|l| v[l].x),
            y: x(|l| v[l].y),
            z: x(|l| v[l].z),
        }
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
    #[inline(always)]
    fn add(self, o: V) -> V {
        V {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    fn sub(self, o: V) -> V {
        V {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    /// `s * v` (nalgebra's scalar product, component by component).
    #[inline(always)]
    fn scaled(self, s: X) -> V {
        V {
            x: s * self.x,
            y: s * self.y,
            z: s * self.z,
        }
    }
    #[inline(always)]
    fn div(self, s: X) -> V {
        V {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
    /// nalgebra's dot product of 3-vectors: `(a₁b₁ + a₂b₂) + a₃b₃`.
    #[inline(always)]
    fn dot(self, o: V) -> X {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// nalgebra's `norm_squared`: a sum from 0 of the dot product.
    #[inline(always)]
    fn norm_squared(self) -> X {
        X::splat(0.0) + self.dot(self)
    }
    #[inline(always)]
    fn cross(self, b: V) -> V {
        V {
            x: self.y * b.z - self.z * b.y,
            y: self.z * b.x - self.x * b.z,
            z: self.x * b.y - self.y * b.x,
        }
    }
    #[inline(always)]
    fn zeros() -> V {
        V {
            x: X::splat(0.0),
            y: X::splat(0.0),
            z: X::splat(0.0),
        }
    }
}

/// A touching pair to evaluate: its index in the history slice and its two particles
/// (`dist² < (rᵢ + rⱼ)²` and `dist² > 0`, as [`super::ContactGeometry::spheres`] requires).
pub type Touching = (u32, u32, u32);

/// What the law reads besides the pairs: the models, the particles, the pair constants
/// and the step.
#[derive(Clone, Copy)]
pub struct Law<'a> {
    /// The models (they must be [`covers`]ed).
    pub models: &'a ContactModels,
    /// The particles.
    pub p: ParticleView<'a>,
    /// The pair constants.
    pub table: &'a PairTable,
    /// The DEM step (s).
    pub dt: f64,
    /// The one radius, mass and material of every particle of `p`, if they share them
    /// ([`Uniform::of`]): the pair constants are then worked out once, not per batch.
    pub uniform: Option<Uniform>,
}

/// The radius, mass and material that every particle shares (a scene of equal beads of one
/// material, as the paper's clouds and the benches are).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uniform {
    /// The radius (m).
    pub radius: f64,
    /// The mass (kg).
    pub mass: f64,
    /// The material index.
    pub material: u16,
}

impl Uniform {
    /// The shared radius, mass and material of `p`'s particles, or `None` when two
    /// particles differ in one of them (or there are none). Compared by their bits, so that
    /// a pair's constants worked out from them are those of any pair's own values.
    pub fn of(p: ParticleView) -> Option<Uniform> {
        let (&radius, &mass, &material) = (p.radius.first()?, p.mass.first()?, p.material.first()?);
        // ORs of the differences' bits, which vectorise (an `all` that stops early does
        // not).
        let differ = |a: &[f64], v: f64| {
            a.iter()
                .fold(0u64, |acc, b| acc | (b.to_bits() ^ v.to_bits()))
        };
        let mixed = p.material.iter().fold(0u16, |acc, &m| acc | (m ^ material));
        match differ(p.radius, radius) | differ(p.mass, mass) | u64::from(mixed) {
            0 => Some(Uniform {
                radius,
                mass,
                material,
            }),
            _ => None,
        }
    }
}

/// A batch's pair constants: what the law needs of the two particles and their pair
/// before the geometry (radii, the effective mass, `√R*` of the effective radius of
/// eq. 11, the pair table's factors).
#[derive(Clone, Copy)]
struct PairConstants {
    ri: X,
    rj: X,
    rsum: X,
    m_eff: X,
    sqrt_r: X,
    /// `k_n / √δ` (eq. 11): the table's factor times `√R*`.
    k_n: X,
    /// Lanes whose pair has a dashpot, and its `α` (0 when not).
    damped: M,
    alpha: X,
    kt_factor: X,
    beta_t: X,
    friction: X,
}

impl PairConstants {
    /// From the particles' radii and masses and the pair table's entries, lane by lane.
    #[inline(always)]
    fn new(ri: X, rj: X, mi: X, mj: X, params: [&PairParams; LANES]) -> PairConstants {
        let rsum = ri + rj;
        let r_eff = ri * rj / rsum;
        let sqrt_r = r_eff.sqrt();
        PairConstants {
            ri,
            rj,
            rsum,
            m_eff: mi * mj / (mi + mj),
            sqrt_r,
            k_n: x(|l| params[l].kn_factor) * sqrt_r,
            damped: m(|l| params[l].alpha_n.is_some()),
            alpha: x(|l| params[l].alpha_n.map_or(0.0, |t| t.continuous)),
            kt_factor: x(|l| params[l].kt_factor),
            beta_t: x(|l| params[l].beta_t),
            friction: x(|l| params[l].friction),
        }
    }

    /// The constants of pairs `is[l]`–`js[l]`.
    #[inline(always)]
    fn gathered(law: &Law, is: [usize; LANES], js: [usize; LANES]) -> PairConstants {
        let (p, table) = (law.p, law.table);
        PairConstants::new(
            x(|l| p.radius[is[l]]),
            x(|l| p.radius[js[l]]),
            x(|l| p.mass[is[l]]),
            x(|l| p.mass[js[l]]),
            std::array::from_fn(|l| table.get(p.material[is[l]], p.material[js[l]])),
        )
    }

    /// The constants of any pair of particles that all share `u`: the same operations on
    /// the same values, so the same bits as [`PairConstants::gathered`].
    #[inline(always)]
    fn uniform(law: &Law, u: Uniform) -> PairConstants {
        let (r, m) = (X::splat(u.radius), X::splat(u.mass));
        PairConstants::new(r, r, m, m, [law.table.get(u.material, u.material); LANES])
    }
}

/// Evaluate the touching pairs `pairs` (history in `hist`, at each pair's first index),
/// writing each one's output at the same position of `out`; the law of
/// [`super::evaluate`] with the geometry of [`super::ContactGeometry::spheres`], bit for bit.
pub fn evaluate_touching(
    law: Law,
    pairs: &[Touching],
    hist: &mut [ContactHistory],
    out: &mut [ContactOutput],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        unsafe { evaluate_touching_avx(law, pairs, hist, out) };
        return;
    }
    evaluate_touching_any(law, pairs, hist, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn evaluate_touching_avx(
    law: Law,
    pairs: &[Touching],
    hist: &mut [ContactHistory],
    out: &mut [ContactOutput],
) {
    evaluate_touching_any(law, pairs, hist, out);
}

#[inline(always)]
fn evaluate_touching_any(
    law: Law,
    pairs: &[Touching],
    hist: &mut [ContactHistory],
    out: &mut [ContactOutput],
) {
    let uniform = law.uniform.map(|u| PairConstants::uniform(&law, u));
    // Every particle array cut to one length, so that one test per lane below bounds all
    // of a particle's reads (the compiler drops the per-array checks).
    let n = law.p.x.len();
    let q = law.p;
    let law = Law {
        p: ParticleView {
            x: &q.x[..n],
            v: &q.v[..n],
            omega: &q.omega[..n],
            radius: &q.radius[..n],
            mass: &q.mass[..n],
            material: &q.material[..n],
        },
        ..law
    };
    let nh = hist.len();
    for (batch, outs) in pairs.chunks(LANES).zip(out.chunks_mut(LANES)) {
        // A short last batch repeats its first pair in the idle lanes (not written back).
        let lane = |l: usize| batch[if l < batch.len() { l } else { 0 }];
        let ks: [usize; LANES] = std::array::from_fn(|l| lane(l).0 as usize);
        let is: [usize; LANES] = std::array::from_fn(|l| lane(l).1 as usize);
        let js: [usize; LANES] = std::array::from_fn(|l| lane(l).2 as usize);
        let inside = (0..LANES).fold(true, |a, l| a & (is[l] < n) & (js[l] < n) & (ks[l] < nh));
        assert!(
            inside,
            "a touching pair names a particle or history out of range"
        );
        let mut h: [ContactHistory; LANES] = std::array::from_fn(|l| hist[ks[l]]);
        let c = match &uniform {
            Some(c) => *c,
            None => PairConstants::gathered(&law, is, js),
        };
        let o = four(law, &c, is, js, &mut h);
        for (l, slot) in outs.iter_mut().enumerate() {
            hist[ks[l]] = h[l];
            *slot = o[l];
        }
    }
}

/// The law on four contacts (lanes), histories updated in place.
#[inline(always)]
fn four(
    law: Law,
    c: &PairConstants,
    is: [usize; LANES],
    js: [usize; LANES],
    h: &mut [ContactHistory; LANES],
) -> [ContactOutput; LANES] {
    let Law { models, p, dt, .. } = law;
    let PairConstants {
        ri,
        rj,
        rsum,
        m_eff,
        sqrt_r,
        k_n,
        damped,
        alpha,
        kt_factor,
        beta_t,
        friction,
    } = *c;
    let zero = X::splat(0.0);
    let dtx = X::splat(dt);
    // Geometry (ContactGeometry::spheres).
    let xi = V::gather(|l| p.x[is[l]]);
    let xj = V::gather(|l| p.x[js[l]]);
    let d = xj.sub(xi);
    let dist2 = d.norm_squared();
    let dist = dist2.sqrt();
    let n = d.div(dist);
    let wi = V::gather(|l| p.omega[is[l]]);
    let wj = V::gather(|l| p.omega[js[l]]);
    let v_rel = V::gather(|l| p.v[is[l]])
        .sub(V::gather(|l| p.v[js[l]]))
        .add(wi.scaled(ri).add(wj.scaled(rj)).cross(n));
    let delta = rsum - dist;
    let w_rel = wi.sub(wj);

    // Normal spring and dashpot (eqs. 10–13, 25).
    let sqrt_d = delta.sqrt();
    let sqrt_rd = sqrt_r * sqrt_d;
    let e_n = k_n * delta * sqrt_d;
    let v_n = v_rel.dot(n);
    let mut dissipated = zero;
    let (f_n, damping_loss) = match models.damping {
        DampingModel::Tsuji { tension, .. } => {
            let d_n = alpha * (m_eff * k_n * sqrt_d).sqrt() * v_n;
            let mut f = e_n + d_n;
            if tension == TensionRule::Clamp {
                f = f.lt(zero).pick(zero, f);
            }
            let loss = (f - e_n) * v_n * dtx;
            (damped.pick(f, e_n), damped.pick(loss, zero))
        }
        DampingModel::None => (e_n, zero),
    };
    dissipated = dissipated + damping_loss;
    let mut force = n.scaled(-f_n);

    // Tangential spring, dashpot and Coulomb slider (eqs. 14–19, 26).
    let v_t = v_rel.sub(n.scaled(v_n));
    let normal = match models.tangential {
        TangentialModel::Mindlin {
            coulomb: CoulombBasis::Elastic,
        } => e_n,
        _ => f_n.max(zero),
    };
    let k_t = kt_factor * sqrt_rd;
    let eta_t = beta_t * (m_eff * k_t).sqrt();
    let limit = friction * normal;
    let mut spring = V::gather(|l| h[l].spring_t);
    let (ft, tangential_loss) = mindlin(&mut spring, n, v_t, k_t, eta_t, limit, dtx);
    dissipated = dissipated + tangential_loss;
    force = force.add(ft);
    let n_cross_ft = n.cross(ft);

    // Twisting moment about n (eqs. 20–24), Marshall's constants.
    let mut moment = V::zeros();
    let mut twist = x(|l| h[l].spring_twist);
    if models.twisting == TwistingModel::Marshall {
        let twist_rate = w_rel.dot(n);
        let a2 = sqrt_rd * sqrt_rd;
        let k = X::splat(0.5) * k_t * a2;
        let eta = X::splat(0.5) * eta_t * a2;
        let lim = X::splat(2.0 / 3.0) * friction * sqrt_rd * e_n;
        let (m, loss) = twisting(&mut twist, twist_rate, k, eta, lim, dtx);
        moment = V::zeros().add(n.scaled(m));
        dissipated = dissipated + loss;
    }

    for (l, h) in h.iter_mut().enumerate() {
        h.spring_t = spring.lane(l);
        h.spring_twist = twist.0[l];
    }
    std::array::from_fn(|l| ContactOutput {
        force: force.lane(l),
        n_cross_ft: n_cross_ft.lane(l),
        moment: moment.lane(l),
        dissipated: dissipated.0[l],
        normal_elastic: e_n.0[l],
    })
}

/// `|s|² / (2k)`, or 0 when `k ≤ 0` (the stored energy of a spring of stiffness `k`).
#[inline(always)]
fn stored(s2: X, k: X) -> X {
    let pos = k.gt(X::splat(0.0));
    pos.pick(
        s2 / (X::splat(2.0) * pos.pick(k, X::splat(1.0))),
        X::splat(0.0),
    )
}

/// [`super::tangential::mindlin`] per lane: returns the force and the energy dissipated.
#[inline(always)]
fn mindlin(spring: &mut V, n: V, v_t: V, k_t: X, eta_t: X, limit: X, dt: X) -> (V, X) {
    let zero = X::splat(0.0);
    let one = X::splat(1.0);
    let old2 = spring.norm_squared();
    let proj = spring.sub(n.scaled(spring.dot(n)));
    let p2 = proj.norm_squared();
    let p2_pos = p2.gt(zero);
    let turned = p2_pos.pick3(
        proj.scaled((old2 / p2_pos.pick(p2, one)).sqrt()),
        V::zeros(),
    );
    *spring = old2.gt(zero).pick3(turned, *spring);
    let old = *spring;
    let ds = v_t.scaled(dt);
    *spring = spring.sub(ds.scaled(k_t));
    let s2 = spring.norm_squared();
    let slides = s2.gt(limit * limit);
    let s = slides.pick(s2, one).sqrt();
    let lim_pos = limit.gt(zero);
    let cut = lim_pos.pick(limit / lim_pos.pick(s, one), zero);
    let cut_back = spring.scaled(cut);
    *spring = slides.pick3(cut_back, *spring);
    let force = slides.pick3(*spring, spring.sub(v_t.scaled(eta_t)));
    let damping_loss = slides.pick(zero, eta_t * v_t.norm_squared() * dt);
    let elastic = stored(spring.norm_squared(), k_t);
    let slider_loss = (X::splat(-0.5) * old.add(*spring).dot(ds)
        - (elastic - stored(old.norm_squared(), k_t)))
    .max(zero);
    (force, damping_loss + slider_loss)
}

/// [`super::twisting::moment`] per lane: returns the moment and the energy dissipated.
#[inline(always)]
fn twisting(spring: &mut X, rate: X, k: X, eta: X, limit: X, dt: X) -> (X, X) {
    let old = *spring;
    let dphi = rate * dt;
    *spring = *spring - k * dphi;
    let slides = spring.abs().gt(limit);
    *spring = slides.pick(limit * spring.signum(), *spring);
    let moment = slides.pick(*spring, *spring - eta * rate);
    let damping_loss = slides.pick(X::splat(0.0), eta * rate * rate * dt);
    let sq = |m: X| m * m;
    let elastic = stored(sq(*spring), k);
    let slider_loss = X::splat(-0.5) * (old + *spring) * dphi - (elastic - stored(sq(old), k));
    (moment, damping_loss + slider_loss)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::geometry::ContactGeometry;
    use crate::contact::{evaluate, ContactHistory};
    use crate::material::Material;
    use crate::particles::{NewParticle, Particles};
    use rand::{Rng, SeedableRng};

    /// Pairs of beads of two materials that touch, with random overlaps, velocities, spins
    /// and histories: springs absent, in the plane, out of it, small (sticking) and large
    /// (sliding), and approach and separation speeds high enough for the clamp to act.
    /// `equal`: every bead of radius 1 mm and material 0 instead.
    fn touching_pairs(
        n: usize,
        seed: u64,
        equal: bool,
    ) -> (Particles, Vec<(usize, usize)>, Vec<ContactHistory>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = Particles::default();
        let mut pairs = Vec::new();
        let mut hist = Vec::new();
        let v3 = |rng: &mut rand_chacha::ChaCha8Rng, s: f64| {
            Vec3::new(
                rng.gen_range(-s..s),
                rng.gen_range(-s..s),
                rng.gen_range(-s..s),
            )
        };
        for k in 0..n {
            let (ri, rj) = match equal {
                true => (1e-3, 1e-3),
                false => (rng.gen_range(0.5e-3..2e-3), rng.gen_range(0.5e-3..2e-3)),
            };
            let xi = v3(&mut rng, 0.1);
            let dir = v3(&mut rng, 1.0).normalize();
            let xj = xi + (ri + rj) * (1.0 - rng.gen_range(1e-6..0.05)) * dir;
            let speed = [1e-4, 0.1, 3.0][k % 3];
            let mj = if equal { 0 } else { (k % 2) as u16 };
            for (x, r, m) in [(xi, ri, 0u16), (xj, rj, mj)] {
                p.push(NewParticle {
                    x,
                    v: v3(&mut rng, speed),
                    omega: v3(&mut rng, 100.0 * speed),
                    radius: r,
                    density: 2500.0,
                    material: m,
                    set: 0,
                });
            }
            pairs.push((2 * k, 2 * k + 1));
            let spring = match k % 4 {
                0 => Vec3::zeros(),
                1 => v3(&mut rng, 1e-6),
                2 => v3(&mut rng, 1e-2),
                _ => v3(&mut rng, 10.0),
            };
            hist.push(ContactHistory {
                spring_t: spring,
                spring_twist: rng.gen_range(-1e-6..1e-6) * (k % 3) as f64,
                ..Default::default()
            });
        }
        (p, pairs, hist)
    }

    fn models_covered() -> Vec<ContactModels> {
        let mut out = Vec::new();
        for tension in [TensionRule::Clamp, TensionRule::Allow] {
            for coulomb in [CoulombBasis::Total, CoulombBasis::Elastic] {
                for twisting in [TwistingModel::Marshall, TwistingModel::None] {
                    out.push(ContactModels {
                        damping: DampingModel::Tsuji {
                            tension,
                            integration: DashpotIntegration::Sampled,
                        },
                        tangential: TangentialModel::Mindlin { coulomb },
                        twisting,
                        ..Default::default()
                    });
                }
            }
        }
        out.push(ContactModels {
            damping: DampingModel::None,
            ..Default::default()
        });
        out
    }

    /// The batch law gives the scalar law's bits (outputs and histories) on every covered
    /// model, with and without AVX, for a count that leaves a short last batch, on beads of
    /// two materials and sizes and on equal beads (whose pair constants are worked out
    /// once, [`Uniform`]); the branches it turns into choices are all visited.
    #[test]
    fn four_lanes_give_the_bits_of_the_scalar_law() {
        let materials = [
            Material::glass(6.3e10, 0.25, 2500.0),
            Material {
                restitution: 0.2,
                friction: 0.1,
                ..Material::glass(1e7, 0.3, 2500.0)
            },
        ];
        let (mut slid, mut stuck, mut clamped) = (0, 0, 0);
        for equal in [false, true] {
            let (p, pairs, hist0) = touching_pairs(403, 7, equal);
            let uniform = Uniform::of(p.view());
            assert_eq!(uniform.is_some(), equal);
            let touch: Vec<Touching> = pairs
                .iter()
                .enumerate()
                .map(|(k, &(i, j))| (k as u32, i as u32, j as u32))
                .collect();
            let dt = 2e-6;
            for models in models_covered() {
                assert!(covers(&models), "{models:?}");
                let table = PairTable::new(&materials, &models);
                let mut want_hist = hist0.clone();
                let want: Vec<ContactOutput> = pairs
                    .iter()
                    .zip(&mut want_hist)
                    .map(|(&(i, j), h)| {
                        let g = ContactGeometry::spheres(&p.body(i), &p.body(j)).expect("touching");
                        let params = table.get(p.material[i], p.material[j]);
                        let out = evaluate(&models, params, &g, h, dt);
                        // The slider's bound: μ times the normal force it is on.
                        let f_n = -out.force.dot(&g.normal);
                        let normal = match models.tangential {
                            TangentialModel::Mindlin {
                                coulomb: CoulombBasis::Elastic,
                            } => out.normal_elastic,
                            _ => f_n.max(0.0),
                        };
                        let (s, limit) = (h.spring_t.norm(), params.friction * normal);
                        slid += usize::from(limit > 0.0 && (s - limit).abs() <= 1e-9 * limit);
                        stuck += usize::from(s < limit * (1.0 - 1e-9));
                        clamped += usize::from(f_n.abs() <= 1e-12 * out.normal_elastic);
                        out
                    })
                    .collect();
                let mut runs: Vec<(&str, Vec<ContactHistory>, Vec<ContactOutput>)> = Vec::new();
                let mut h = hist0.clone();
                let mut o = vec![ContactOutput::default(); pairs.len()];
                let law = Law {
                    models: &models,
                    p: p.view(),
                    table: &table,
                    dt,
                    uniform,
                };
                evaluate_touching(law, &touch, &mut h, &mut o);
                runs.push(("dispatched", h, o));
                let mut h = hist0.clone();
                let mut o = vec![ContactOutput::default(); pairs.len()];
                evaluate_touching_any(law, &touch, &mut h, &mut o);
                runs.push(("without AVX", h, o));
                for (name, h, o) in runs {
                    for k in 0..pairs.len() {
                        let bits = |c: &ContactOutput| {
                            let v = |v: Vec3| [v.x, v.y, v.z].map(f64::to_bits);
                            (
                                v(c.force),
                                v(c.n_cross_ft),
                                v(c.moment),
                                c.dissipated.to_bits(),
                            )
                        };
                        assert_eq!(bits(&o[k]), bits(&want[k]), "{name}, pair {k}, {models:?}");
                        let hb = |h: &ContactHistory| {
                            let v = h.spring_t;
                            ([v.x, v.y, v.z].map(f64::to_bits), h.spring_twist.to_bits())
                        };
                        assert_eq!(hb(&h[k]), hb(&want_hist[k]), "{name}, history {k}");
                    }
                }
            }
        }
        assert!(
            slid > 100 && stuck > 100 && clamped > 10,
            "slid {slid}, stuck {stuck}, clamped {clamped}"
        );
    }
}

#[cfg(test)]
mod uniform_tests {
    use super::Uniform;
    use crate::particles::{NewParticle, Particles};
    use crate::Vec3;

    /// Uniform only when every radius, mass and material is the same, bit for bit.
    #[test]
    fn beads_are_uniform_only_when_radius_mass_and_material_all_agree() {
        let bead = |radius: f64, density: f64, material: u16| NewParticle {
            x: Vec3::zeros(),
            v: Vec3::zeros(),
            omega: Vec3::zeros(),
            radius,
            density,
            material,
            set: 0,
        };
        let of = |odd: NewParticle| {
            let mut p = Particles::default();
            for k in 0..37 {
                p.push(if k == 29 { odd } else { bead(1e-3, 2500.0, 1) });
            }
            Uniform::of(p.view())
        };
        let u = of(bead(1e-3, 2500.0, 1)).expect("all alike");
        assert_eq!((u.radius, u.material), (1e-3, 1));
        assert_eq!(
            u.mass,
            2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-3f64.powi(3)
        );
        // One bead differs in one of them: its radius (by one ulp), its mass, its material.
        assert_eq!(
            of(bead(f64::from_bits(1e-3f64.to_bits() + 1), 2500.0, 1)),
            None
        );
        assert_eq!(of(bead(1e-3, 2600.0, 1)), None);
        assert_eq!(of(bead(1e-3, 2500.0, 0)), None);
        assert_eq!(Uniform::of(Particles::default().view()), None);
    }
}
