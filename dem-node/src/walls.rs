//! Plane walls bounding the box (floor and sides), and the plates of a container that
//! opens as a gate (issue 13, item 3: `release.gate`). A wall is a sphere of infinite mass
//! and radius for the contact law; each wall has its own material and each (particle, wall)
//! contact its own history. A domain wall is a whole plane. A container plate is bounded:
//! it acts on a particle whose centre lies on its inner side and, along the plate, within
//! its rectangle; it may slide in its own plane (the gate), which the contact sees as the
//! wall's velocity in the relative velocity (so friction drags the beads it carries).
use crate::contact::ContactHistory;
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// A face of the domain box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize)]
pub enum Face {
    #[serde(rename = "x-")]
    /// The x = lo face.
    XMin,
    #[serde(rename = "x+")]
    /// The x = hi face.
    XMax,
    #[serde(rename = "y-")]
    /// The y = lo face.
    YMin,
    #[serde(rename = "y+")]
    /// The y = hi face.
    YMax,
    #[serde(rename = "z-")]
    /// The z = lo face (the floor).
    ZMin,
    #[serde(rename = "z+")]
    /// The z = hi face.
    ZMax,
}

impl Face {
    /// All faces, in the order used in outputs.
    pub const ALL: [Face; 6] = [
        Face::XMin,
        Face::XMax,
        Face::YMin,
        Face::YMax,
        Face::ZMin,
        Face::ZMax,
    ];

    /// Scene spelling of the face.
    pub fn name(self) -> &'static str {
        match self {
            Face::XMin => "x-",
            Face::XMax => "x+",
            Face::YMin => "y-",
            Face::YMax => "y+",
            Face::ZMin => "z-",
            Face::ZMax => "z+",
        }
    }

    /// A point on the face and the inward unit normal, for the box `[lo, hi]`.
    pub fn plane(self, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
        match self {
            Face::XMin => (lo, Vec3::x()),
            Face::XMax => (hi, -Vec3::x()),
            Face::YMin => (lo, Vec3::y()),
            Face::YMax => (hi, -Vec3::y()),
            Face::ZMin => (lo, Vec3::z()),
            Face::ZMax => (hi, -Vec3::z()),
        }
    }
}

/// The rectangle of a bounded wall at t = 0: the box `lo..hi` a particle centre must lie
/// in along the wall's two tangential axes (the normal axis is not checked).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    /// Lower corner (m).
    pub lo: Vec3,
    /// Upper corner (m).
    pub hi: Vec3,
}

/// One plane wall.
#[derive(Debug, Clone, Copy)]
pub struct Wall {
    /// Which face of the box (for a container plate: the face of the container it is).
    pub face: Face,
    /// Its name in outputs: `x-` … `z+` for a domain wall, `box x-` … for a container's
    /// side, `gate` for a container's sliding floor.
    pub name: &'static str,
    /// A point on the wall plane (m).
    pub point: Vec3,
    /// Inward unit normal (towards the particles).
    pub normal: Vec3,
    /// Material index of the wall.
    pub material: u16,
    /// `None`: the whole plane. `Some`: a plate of this rectangle (at t = 0).
    pub extent: Option<Extent>,
    /// The wall's velocity (m/s), in its plane; zero but for a gate.
    pub velocity: Vec3,
    /// How far it has moved: `velocity × t` at the time of the positions (m).
    pub shift: Vec3,
}

impl Wall {
    /// A whole-plane wall on `face` of box `[lo, hi]`.
    pub fn domain(face: Face, material: u16, lo: Vec3, hi: Vec3) -> Wall {
        let (point, normal) = face.plane(lo, hi);
        Wall {
            face,
            name: face.name(),
            point,
            normal,
            material,
            extent: None,
            velocity: Vec3::zeros(),
            shift: Vec3::zeros(),
        }
    }

    /// Whether a particle centred at `x` is one this wall can touch: any for a whole
    /// plane; for a plate, one on its inner side within its (moved) rectangle.
    #[inline(always)]
    pub fn covers(&self, x: Vec3) -> bool {
        let Some(e) = &self.extent else {
            return true;
        };
        if (x - self.point).dot(&self.normal) <= 0.0 {
            return false;
        }
        (0..3).all(|a| {
            self.normal[a] != 0.0
                || (x[a] >= e.lo[a] + self.shift[a] && x[a] <= e.hi[a] + self.shift[a])
        })
    }
}

/// The walls and the contact history of every (particle, wall) pair,
/// stored particle-major: `history[i * walls.len() + w]`.
#[derive(Debug, Clone, Default)]
pub struct Walls {
    /// The walls.
    pub walls: Vec<Wall>,
    /// Contact history per particle and wall, `[particle * walls + wall]`. Replace it
    /// with [`Walls::set_history`], which keeps `maybe_engaged` true to it.
    pub history: Vec<ContactHistory>,
    /// Per (particle, wall): false only where `history` is known to be the default, so
    /// that a particle away from a wall does not read its 72-byte history every step to
    /// find it empty (a quarter of the paper box's contact stage). Rebuilt from `history`
    /// whenever its length differs, which [`Walls::set_history`] forces.
    pub(crate) maybe_engaged: Vec<bool>,
    /// Per particle: true when it can touch no wall until the neighbour list is next built
    /// and holds no wall contact, so the force pass skips its walls (a fifth of a falling
    /// block's instructions: five plane tests per particle per step). Found by
    /// [`Walls::find_clear`] for the build `clear_for`.
    pub(crate) clear: Vec<bool>,
    /// The neighbour-list build `clear` was found for; `None` after [`Walls::set_history`].
    pub(crate) clear_for: Option<u64>,
    /// A test knob: no particle is ever clear, every wall is tested for every particle
    /// (the force pass before `clear`, to compare bits with).
    pub(crate) test_every_wall: bool,
    /// The wall's contact force on each particle, summed over the evaluations since t = 0,
    /// `[particle * walls + wall]`. Written only while in
    /// contact, so it costs nothing for particles away from the walls; summed per slot in
    /// step order and over the slots in particle order, so it does not depend on threads.
    pub load_sum: Vec<Vec3>,
    /// Force evaluations summed into `load_sum`.
    pub load_evaluations: u64,
}

/// The force the particles exert on one wall (summed, or a mean over an interval).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallLoad {
    /// Which wall.
    pub face: Face,
    /// Its name in outputs ([`Wall::name`]).
    pub name: &'static str,
    /// Force on the wall (N); its component along the inward normal is negative when the
    /// particles push on the wall.
    pub force: Vec3,
}

impl Walls {
    /// Walls for the given faces of box `[lo, hi]`.
    pub fn for_box(faces: &[(Face, u16)], lo: Vec3, hi: Vec3) -> Self {
        let walls = faces
            .iter()
            .map(|&(face, material)| Wall::domain(face, material, lo, hi))
            .collect();
        Walls {
            walls,
            history: Vec::new(),
            maybe_engaged: Vec::new(),
            clear: Vec::new(),
            clear_for: None,
            test_every_wall: false,
            load_sum: Vec::new(),
            load_evaluations: 0,
        }
    }

    /// Replace the contact histories (a checkpoint's, or a saved copy put back).
    pub fn set_history(&mut self, history: Vec<ContactHistory>) {
        self.history = history;
        self.maybe_engaged.clear();
        self.clear_for = None;
    }

    /// Find which particles are clear of every wall until the next build of the neighbour
    /// list, from the positions `x_build` of its last build (empty: none is), for the build
    /// numbered `build`. Between builds no particle is more than `half_skin` from its
    /// position there (the list's own rebuild test, `|x − x_build|² > half_skin²`), so a
    /// particle whose every wall plane is more than `half_skin · |n|` beyond its radius
    /// there cannot reach one: `sphere_plane`'s overlap test `r − (x − p)·n ≤ 0` holds for
    /// it at every position it can take (with 0.1 % of the skin to spare for round-off,
    /// about 1e-16 m). A plate that slides moves in its own plane, which stays where it is.
    /// A particle that holds a wall contact (`maybe_engaged`) is not clear: the full test
    /// clears its history when the contact ends.
    pub(crate) fn find_clear(
        &mut self,
        x_build: &[Vec3],
        radius: &[f64],
        half_skin: f64,
        build: u64,
    ) {
        let n = radius.len();
        let nw = self.walls.len();
        self.clear.clear();
        if x_build.len() != n || self.maybe_engaged.len() != n * nw || self.test_every_wall {
            self.clear.resize(n, false);
        } else {
            let reach: Vec<f64> = self
                .walls
                .iter()
                .map(|w| 1.001 * half_skin * w.normal.norm())
                .collect();
            let walls = &self.walls;
            self.clear.extend((0..n).map(|i| {
                let (x, r) = (x_build[i], radius[i]);
                !self.maybe_engaged[i * nw..(i + 1) * nw].iter().any(|&e| e)
                    && walls
                        .iter()
                        .zip(&reach)
                        .all(|(w, &d)| (x - w.point).dot(&w.normal) - r > d)
            }));
        }
        self.clear_for = Some(build);
    }

    /// Rebuild `maybe_engaged` from the histories when it is not for them.
    pub(crate) fn check_engaged_flags(&mut self) {
        if self.maybe_engaged.len() != self.history.len() {
            let empty = ContactHistory::default();
            self.maybe_engaged = self.history.iter().map(|h| *h != empty).collect();
        }
    }

    /// Move the sliding walls to where they are at time `t` (the time of the positions the
    /// next force evaluation sees).
    pub fn place(&mut self, t: f64) {
        for w in &mut self.walls {
            if w.velocity != Vec3::zeros() {
                w.shift = w.velocity * t;
            }
        }
    }

    /// Size the history and load stores for `n` particles.
    pub fn resize(&mut self, n: usize) {
        self.history
            .resize(n * self.walls.len(), ContactHistory::default());
        self.load_sum.resize(n * self.walls.len(), Vec3::zeros());
    }

    /// The force of the particles on each wall (minus the wall's contact force on them),
    /// summed over every evaluation so far, and the number of evaluations: the difference
    /// of two such readings over the difference of their counts is the mean load between
    /// them.
    pub fn summed_loads(&self) -> (Vec<WallLoad>, u64) {
        let nw = self.walls.len();
        let mut sums = vec![Vec3::zeros(); nw];
        if nw > 0 {
            for slots in self.load_sum.chunks_exact(nw) {
                for (s, f) in sums.iter_mut().zip(slots) {
                    *s -= f;
                }
            }
        }
        let loads = self
            .walls
            .iter()
            .zip(sums)
            .map(|(w, force)| WallLoad {
                face: w.face,
                name: w.name,
                force,
            })
            .collect();
        (loads, self.load_evaluations)
    }

    /// Forget the summed loads (after the t = 0 evaluation, which is not a step).
    pub fn clear_loads(&mut self) {
        self.load_sum.fill(Vec3::zeros());
        self.load_evaluations = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A particle is clear of a wall only beyond its radius plus half the skin (and 0.1 % of
    /// it for round-off), only without a wall contact held, and only for the positions of a
    /// build; a history put back forgets which are.
    #[test]
    fn a_particle_is_clear_only_beyond_half_the_skin_and_without_a_contact() {
        let (r, half_skin) = (1e-3, 1e-4);
        let mut walls = Walls::for_box(
            &[(Face::ZMin, 0), (Face::XMin, 0)],
            Vec3::zeros(),
            Vec3::repeat(0.1),
        );
        walls.resize(4);
        walls.check_engaged_flags();
        let far = 0.05;
        let x = [
            Vec3::new(far, far, r + 1.0011 * half_skin),
            Vec3::new(far, far, r + half_skin),
            Vec3::new(r + 1.0011 * half_skin, far, far),
            Vec3::new(far, far, far),
        ];
        let radius = [r; 4];
        walls.find_clear(&x, &radius, half_skin, 7);
        assert_eq!(walls.clear, vec![true, false, true, true]);
        assert_eq!(walls.clear_for, Some(7));
        // A wall contact held (even far from it: its history is cleared by the full test).
        walls.maybe_engaged[3 * 2 + 1] = true;
        walls.find_clear(&x, &radius, half_skin, 8);
        assert_eq!(walls.clear, vec![true, false, true, false]);
        // No build positions (the list not built for these particles), or the knob: none.
        walls.find_clear(&[], &radius, half_skin, 9);
        assert_eq!(walls.clear, vec![false; 4]);
        walls.maybe_engaged[3 * 2 + 1] = false;
        walls.test_every_wall = true;
        walls.find_clear(&x, &radius, half_skin, 10);
        assert_eq!(walls.clear, vec![false; 4]);
        // A NaN position is never clear.
        walls.test_every_wall = false;
        let nan = [Vec3::new(f64::NAN, far, far), x[1], x[2], x[3]];
        walls.find_clear(&nan, &radius, half_skin, 11);
        assert_eq!(walls.clear, vec![false, false, true, true]);
        let h = walls.history.clone();
        walls.set_history(h);
        assert_eq!(walls.clear_for, None);
    }
}
