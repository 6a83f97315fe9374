//! Initial particle positions: a box container filled with a bulk volume V₀ (cubic or FCC
//! lattice, or loose random by random sequential addition), a plain lattice block, or an
//! explicit list. All seeded and deterministic. A container is "opened" at t = 0: its
//! contents start at rest and the container itself is not simulated.

use crate::Vec3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How a particle set is placed at t = 0.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Release {
    /// A box container of plan size `size` centred at `center` (x, y), bottom at `bottom`,
    /// filled with bulk volume `bulk_volume` (m³) of particles, opened at t = 0.
    Box {
        /// Centre of the box in x and y (m).
        center: [f64; 2],
        /// Box size in x and y (m).
        size: [f64; 2],
        /// Height of the box bottom (m).
        bottom: f64,
        /// Bulk volume V₀ (m³): the box height follows from it.
        bulk_volume: f64,
        #[serde(default)]
        /// How the box is filled.
        packing: Packing,
        /// Target solid fraction for `packing = "random"` (default 0.35; RSA jams near 0.38).
        #[serde(default)]
        packing_fraction: Option<f64>,
        /// Gap between lattice neighbours as a fraction of the diameter (default 0.01).
        #[serde(default = "default_gap")]
        gap: f64,
        /// Open as a gate, the floor sliding out at a set speed (`container.rs`), rather
        /// than at once (the default: the box is not simulated).
        #[serde(default)]
        gate: Option<crate::container::Gate>,
    },
    /// Simple-cubic block: first centre at `origin`, `counts` sites per axis, `spacing`,
    /// ± `jitter` per coordinate; `count` < all sites leaves the top layer partly filled
    /// (sites chosen at random), as `bench/peers/gen_block.py` does.
    Lattice {
        /// Centre of the first particle (m).
        origin: [f64; 3],
        /// Particles per axis.
        counts: [usize; 3],
        /// Centre-to-centre spacing (m).
        spacing: f64,
        #[serde(default)]
        /// Random offset as a fraction of the spacing.
        jitter: f64,
        #[serde(default)]
        /// Keep only the first `count` positions.
        count: Option<usize>,
    },
    /// Explicit centres (and optional per-particle velocities / angular velocities).
    List {
        /// Centre positions (m).
        positions: Vec<[f64; 3]>,
        #[serde(default)]
        /// Initial velocities (m/s); zero when not given.
        velocities: Vec<[f64; 3]>,
        #[serde(default)]
        /// Initial angular velocities (rad/s); zero when not given.
        angular_velocities: Vec<[f64; 3]>,
    },
}

fn default_gap() -> f64 {
    0.01
}

/// Packing inside a box container.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Packing {
    /// Simple cubic lattice, solid fraction π/6 / (1+gap)³.
    #[default]
    Cubic,
    /// Face-centred cubic lattice, solid fraction 0.7405 / (1+gap)³.
    Fcc,
    /// Random sequential addition to `packing_fraction`.
    Random,
    /// Poured (`pour.rs`): the beads rain into the closed container from a loose column
    /// above it, settle under gravity (DEM only, before t = 0) and are struck off at the
    /// bulk-volume line; the packing is what the pour reaches (about 0.6 for glass beads).
    Poured,
}

/// Random close packing (Scott & Kilgour 1969, J. Phys. D 2:863): no pour packs denser,
/// so pouring this fraction of the bulk volume always fills to the line.
pub const RANDOM_CLOSE_PACKING: f64 = 0.64;

/// Solid fraction of the loose column the poured beads start from.
pub const POUR_COLUMN_FRACTION: f64 = 0.25;

impl Release {
    /// The container of a box that opens as a gate, and its gate.
    pub fn gate(&self) -> Option<(crate::pour::Container, crate::container::Gate)> {
        match self {
            Release::Box { gate: Some(g), .. } => self.container().map(|c| (c, *g)),
            _ => None,
        }
    }

    /// The container of a `packing = "poured"` box: plan and floor, with the fill line at
    /// the bulk-volume height.
    pub fn poured_container(&self) -> Option<crate::pour::Container> {
        match self {
            Release::Box {
                packing: Packing::Poured,
                ..
            } => self.container(),
            _ => None,
        }
    }

    /// The container of a box release (none for the other kinds).
    fn container(&self) -> Option<crate::pour::Container> {
        match self {
            Release::Box {
                center,
                size,
                bottom,
                bulk_volume,
                ..
            } => Some(box_container(*center, *size, *bottom, *bulk_volume)),
            _ => None,
        }
    }
}

/// A box of plan `size` centred at `center`, floor at `bottom`, filled to the height of
/// `bulk_volume`.
fn box_container(
    center: [f64; 2],
    size: [f64; 2],
    bottom: f64,
    bulk_volume: f64,
) -> crate::pour::Container {
    crate::pour::Container {
        lo: Vec3::new(center[0] - size[0] / 2.0, center[1] - size[1] / 2.0, bottom),
        hi: Vec3::new(
            center[0] + size[0] / 2.0,
            center[1] + size[1] / 2.0,
            bottom + bulk_volume / (size[0] * size[1]),
        ),
    }
}

/// Placed particles of one set.
#[derive(Debug, Clone, Default)]
pub struct Placed {
    /// Centre positions (m).
    pub x: Vec<Vec3>,
    /// Velocities (m/s).
    pub v: Vec<Vec3>,
    /// Angular velocities (rad/s).
    pub omega: Vec<Vec3>,
    /// Radii (m).
    pub radius: Vec<f64>,
}

/// Place a set. `radius` draws a radius (polydisperse sets draw from the seeded rng);
/// `r_max` is the largest radius it can return.
pub fn place(
    release: &Release,
    r_max: f64,
    mut radius: impl FnMut(&mut ChaCha8Rng) -> f64,
    rng: &mut ChaCha8Rng,
) -> Result<Placed, String> {
    let mut out = Placed::default();
    match release {
        Release::Box {
            center,
            size,
            bottom,
            bulk_volume,
            packing,
            packing_fraction,
            gap,
            ..
        } => {
            let height = bulk_volume / (size[0] * size[1]);
            let lo = Vec3::new(
                center[0] - size[0] / 2.0,
                center[1] - size[1] / 2.0,
                *bottom,
            );
            let hi = Vec3::new(
                center[0] + size[0] / 2.0,
                center[1] + size[1] / 2.0,
                bottom + height,
            );
            match packing {
                Packing::Cubic | Packing::Fcc => {
                    let sites = lattice_in_box(lo, hi, r_max, *gap, *packing == Packing::Fcc);
                    if sites.is_empty() {
                        return Err(format!(
                            "the container ({:.4} x {:.4} x {:.4} m for the bulk volume) is too \
                             small for one particle of diameter {:.4} m",
                            size[0],
                            size[1],
                            height,
                            2.0 * r_max
                        ));
                    }
                    for x in sites {
                        out.x.push(x);
                        out.radius.push(radius(rng));
                    }
                }
                Packing::Random => {
                    let phi = packing_fraction.unwrap_or(0.35);
                    random_in_box(lo, hi, phi, r_max, &mut radius, rng, &mut out)?;
                }
                Packing::Poured => {
                    // A loose column over the container holding RANDOM_CLOSE_PACKING × V₀ of
                    // solid; `pour::settle` rains it in and strikes it off at `hi.z`.
                    let column = RANDOM_CLOSE_PACKING / POUR_COLUMN_FRACTION * height;
                    let top = Vec3::new(hi.x, hi.y, lo.z + column);
                    random_in_box(
                        lo,
                        top,
                        POUR_COLUMN_FRACTION,
                        r_max,
                        &mut radius,
                        rng,
                        &mut out,
                    )?;
                }
            }
        }
        Release::Lattice {
            origin,
            counts,
            spacing,
            jitter,
            count,
        } => {
            let per_layer = counts[0] * counts[1];
            let all = per_layer * counts[2];
            let total = count.unwrap_or(all).min(all);
            let o = Vec3::from(*origin);
            for k in 0..counts[2] {
                let mut sites: Vec<(usize, usize)> = (0..counts[1])
                    .flat_map(|j| (0..counts[0]).map(move |i| (i, j)))
                    .collect();
                let left = total - out.x.len();
                if left == 0 {
                    break;
                }
                if left < per_layer {
                    // Partial top layer: a seeded random subset, kept in lattice order.
                    let mut idx: Vec<usize> = (0..per_layer).collect();
                    for s in 0..left {
                        let t = rng.gen_range(s..per_layer);
                        idx.swap(s, t);
                    }
                    let mut keep = idx[..left].to_vec();
                    keep.sort_unstable();
                    sites = keep.into_iter().map(|s| sites[s]).collect();
                }
                for (i, j) in sites {
                    let mut jit = || {
                        if *jitter > 0.0 {
                            rng.gen_range(-jitter..*jitter)
                        } else {
                            0.0
                        }
                    };
                    let d = Vec3::new(jit(), jit(), jit());
                    out.x
                        .push(o + Vec3::new(i as f64, j as f64, k as f64) * *spacing + d);
                }
            }
            for _ in 0..out.x.len() {
                out.radius.push(radius(rng));
            }
        }
        Release::List {
            positions,
            velocities,
            angular_velocities,
        } => {
            if !velocities.is_empty() && velocities.len() != positions.len() {
                return Err(format!(
                    "`velocities` has {} entries but `positions` has {}",
                    velocities.len(),
                    positions.len()
                ));
            }
            if !angular_velocities.is_empty() && angular_velocities.len() != positions.len() {
                return Err(format!(
                    "`angular_velocities` has {} entries but `positions` has {}",
                    angular_velocities.len(),
                    positions.len()
                ));
            }
            for (k, p) in positions.iter().enumerate() {
                out.x.push(Vec3::from(*p));
                out.radius.push(radius(rng));
                if let Some(v) = velocities.get(k) {
                    out.v.push(Vec3::from(*v));
                }
                if let Some(w) = angular_velocities.get(k) {
                    out.omega.push(Vec3::from(*w));
                }
            }
        }
    }
    Ok(out)
}

/// Lattice sites whose spheres of radius `r` fit in `[lo, hi]` (cubic or FCC).
fn lattice_in_box(lo: Vec3, hi: Vec3, r: f64, gap: f64, fcc: bool) -> Vec<Vec3> {
    let d = 2.0 * r * (1.0 + gap);
    let a = if fcc { d * 2f64.sqrt() } else { d };
    let basis: &[[f64; 3]] = if fcc {
        &[
            [0.0, 0.0, 0.0],
            [0.5, 0.5, 0.0],
            [0.5, 0.0, 0.5],
            [0.0, 0.5, 0.5],
        ]
    } else {
        &[[0.0, 0.0, 0.0]]
    };
    let lo_c = lo.add_scalar(r);
    let hi_c = hi.add_scalar(-r);
    let mut sites = Vec::new();
    if (0..3).any(|k| hi_c[k] < lo_c[k]) {
        return sites;
    }
    let n = [0, 1, 2].map(|k| ((hi_c[k] - lo_c[k]) / a).floor() as usize + 1);
    // Centre the lattice in the box plan; stack from the bottom.
    let ext = [0, 1].map(|k| {
        let mut m: f64 = 0.0;
        for i in 0..n[k] {
            for b in basis {
                let c = (i as f64 + b[k]) * a;
                if c <= hi_c[k] - lo_c[k] + 1e-12 {
                    m = m.max(c);
                }
            }
        }
        m
    });
    let off = Vec3::new(
        (hi_c.x - lo_c.x - ext[0]) / 2.0,
        (hi_c.y - lo_c.y - ext[1]) / 2.0,
        0.0,
    );
    for kz in 0..n[2] {
        for ky in 0..n[1] {
            for kx in 0..n[0] {
                for b in basis {
                    let c = Vec3::new(
                        (kx as f64 + b[0]) * a,
                        (ky as f64 + b[1]) * a,
                        (kz as f64 + b[2]) * a,
                    );
                    let x = lo_c + off + c;
                    if (0..3).all(|k| x[k] <= hi_c[k] + 1e-12) {
                        sites.push(x);
                    }
                }
            }
        }
    }
    sites
}

/// Random sequential addition of non-overlapping spheres in `[lo, hi]` to solid fraction `phi`.
fn random_in_box(
    lo: Vec3,
    hi: Vec3,
    phi: f64,
    r_max: f64,
    radius: &mut impl FnMut(&mut ChaCha8Rng) -> f64,
    rng: &mut ChaCha8Rng,
    out: &mut Placed,
) -> Result<(), String> {
    let volume = (hi - lo).product();
    let target = phi * volume;
    let cell = 2.0 * r_max;
    let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).ceil() as usize).max(1));
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let cell_of = |x: &Vec3| [0, 1, 2].map(|k| (((x[k] - lo[k]) / cell) as usize).min(dims[k] - 1));
    let mut solid = 0.0;
    let mut failures = 0usize;
    let mut r = radius(rng);
    while solid < target {
        let x = Vec3::new(
            rng.gen_range(lo.x + r..=(hi.x - r).max(lo.x + r)),
            rng.gen_range(lo.y + r..=(hi.y - r).max(lo.y + r)),
            rng.gen_range(lo.z + r..=(hi.z - r).max(lo.z + r)),
        );
        let c = cell_of(&x);
        let mut free = true;
        'search: for cz in c[2].saturating_sub(1)..(c[2] + 2).min(dims[2]) {
            for cy in c[1].saturating_sub(1)..(c[1] + 2).min(dims[1]) {
                for cx in c[0].saturating_sub(1)..(c[0] + 2).min(dims[0]) {
                    for &j in &grid[(cz * dims[1] + cy) * dims[0] + cx] {
                        let j = j as usize;
                        let rr = r + out.radius[j];
                        if (out.x[j] - x).norm_squared() < rr * rr {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if free {
            grid[(c[2] * dims[1] + c[1]) * dims[0] + c[0]].push(out.x.len() as u32);
            out.x.push(x);
            out.radius.push(r);
            solid += 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            failures = 0;
            r = radius(rng);
        } else {
            failures += 1;
            if failures > 100_000 {
                return Err(format!(
                    "random sequential addition jammed at solid fraction {:.3} before the \
                     requested `packing_fraction` = {phi}: lower it (RSA jams near 0.38) or use \
                     packing = \"fcc\" or \"cubic\"",
                    solid / volume
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_cubic_box_holds_the_lattice_count_and_stays_inside() {
        let release = Release::Box {
            center: [0.0, 0.0],
            size: [0.03, 0.03],
            bottom: 0.1,
            bulk_volume: 0.03 * 0.03 * 0.015,
            packing: Packing::Cubic,
            packing_fraction: None,
            gap: 0.01,
            gate: None,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let placed = place(&release, 1.5e-3, |_| 1.5e-3, &mut rng).expect("fits");
        // Spacing 3.03 mm: 9 sites across 3 cm (centres in [1.5, 28.5] mm), 4 layers in 1.5 cm.
        assert_eq!(placed.x.len(), 9 * 9 * 4);
        for x in &placed.x {
            assert!(x.x.abs() <= 0.015 - 1.5e-3 + 1e-12 && x.y.abs() <= 0.015 - 1.5e-3 + 1e-12);
            assert!(x.z >= 0.1 + 1.5e-3 - 1e-12 && x.z <= 0.115 - 1.5e-3 + 1e-12);
        }
    }

    #[test]
    fn random_packing_reaches_its_fraction_without_overlap_and_repeats_by_seed() {
        let release = Release::Box {
            center: [0.0, 0.0],
            size: [0.02, 0.02],
            bottom: 0.0,
            bulk_volume: 0.02 * 0.02 * 0.02,
            packing: Packing::Random,
            packing_fraction: Some(0.3),
            gap: 0.0,
            gate: None,
        };
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            place(&release, 1e-3, |_| 1e-3, &mut rng).expect("places")
        };
        let a = run(3);
        let solid: f64 = a
            .radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        assert!(solid / 8e-6 >= 0.3);
        for i in 0..a.x.len() {
            for j in i + 1..a.x.len() {
                assert!((a.x[i] - a.x[j]).norm() >= 2e-3 - 1e-12);
            }
        }
        let b = run(3);
        assert_eq!(a.x, b.x);
        assert_ne!(a.x, run(4).x);
    }
}
