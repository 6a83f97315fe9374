//! Geometry of one contact: normal, overlap and relative velocities (paper eqs. 1–5).
use crate::Vec3;

/// The kinematics of a contact between sphere i and sphere j (or a wall).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactGeometry {
    /// Unit normal from i to j (the paper's local X axis, eq. 3).
    pub normal: Vec3,
    /// Overlap `δ = rᵢ + rⱼ − Lᵢⱼ` (eq. 11), > 0 in contact.
    pub delta: f64,
    /// Velocity of i's contact point relative to j's:
    /// `vᵢ − vⱼ + (rᵢωᵢ + rⱼωⱼ) × n` (eq. 1 divided by Δt).
    pub v_rel: Vec3,
    /// Relative angular velocity `ωᵢ − ωⱼ` (twist and roll, eq. 23).
    pub w_rel: Vec3,
    /// Effective radius `r* = rᵢrⱼ/(rᵢ+rⱼ)` (`rᵢ` on a wall).
    pub r_eff: f64,
    /// Effective mass `m* = mᵢmⱼ/(mᵢ+mⱼ)` (`mᵢ` on a wall).
    pub m_eff: f64,
}

/// Kinematic state of one body at a contact.
#[derive(Debug, Clone, Copy)]
pub struct Body {
    /// Centre position (m).
    pub x: Vec3,
    /// Velocity (m/s).
    pub v: Vec3,
    /// Angular velocity (rad/s).
    pub omega: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// Mass (kg).
    pub mass: f64,
}

impl ContactGeometry {
    /// Geometry of two spheres, or `None` if they do not overlap.
    #[inline(always)]
    pub fn spheres(i: &Body, j: &Body) -> Option<Self> {
        let d = j.x - i.x;
        let dist2 = d.norm_squared();
        let rsum = i.radius + j.radius;
        if dist2 >= rsum * rsum {
            return None;
        }
        let dist = dist2.sqrt();
        if dist <= 0.0 {
            return None;
        }
        let n = d / dist;
        let v_rel = i.v - j.v + (i.radius * i.omega + j.radius * j.omega).cross(&n);
        Some(ContactGeometry {
            normal: n,
            delta: rsum - dist,
            v_rel,
            w_rel: i.omega - j.omega,
            r_eff: i.radius * j.radius / rsum,
            m_eff: i.mass * j.mass / (i.mass + j.mass),
        })
    }

    /// Geometry of a sphere and a static plane with inward unit normal `wall_normal`
    /// through `point`, or `None` if they do not overlap. The wall has infinite mass and
    /// radius (r* = rᵢ, m* = mᵢ).
    #[inline(always)]
    pub fn sphere_plane(i: &Body, point: Vec3, wall_normal: Vec3) -> Option<Self> {
        let gap = (i.x - point).dot(&wall_normal);
        let delta = i.radius - gap;
        if delta <= 0.0 {
            return None;
        }
        let n = -wall_normal;
        let v_rel = i.v + (i.radius * i.omega).cross(&n);
        Some(ContactGeometry {
            normal: n,
            delta,
            v_rel,
            w_rel: i.omega,
            r_eff: i.radius,
            m_eff: i.mass,
        })
    }
}
