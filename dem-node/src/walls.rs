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
            load_sum: Vec::new(),
            load_evaluations: 0,
        }
    }

    /// Replace the contact histories (a checkpoint's, or a saved copy put back).
    pub fn set_history(&mut self, history: Vec<ContactHistory>) {
        self.history = history;
        self.maybe_engaged.clear();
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
