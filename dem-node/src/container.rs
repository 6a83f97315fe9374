//! A box container that opens as a gate (issue 13, item 3: "the container opens, either at
//! once or as a gate at a set speed"). With `release.gate = { speed, direction }` the box
//! stays in the run: its four sides are fixed plates, and its floor is a plate that slides
//! out of the box towards `direction` at `speed` from t = 0, as a slide gate is drawn. The
//! opening grows from the opposite side, at `speed`: a box of width `W` along the direction
//! is fully open after `W / speed`. Friction of the sliding plate drags the beads it still
//! carries. Without a gate the container is not simulated and its contents start at rest
//! at t = 0 (the release "at once").
//!
//! The container is the DEM's alone: the fluid node does not see its plates (the water
//! flows through them), so the water above the gate starts moving only with the beads.
//! The plates' work on the beads is not in the energy ledger's budget (`energy.csv`).
use crate::pour::Container;
use crate::walls::{Extent, Face, Wall};
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// How a box container opens when it is a gate.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Gate {
    /// Speed at which the floor slides out (m/s).
    pub speed: f64,
    /// The side the floor slides out through: `x+`, `x-`, `y+` or `y-` (default `x+`).
    #[serde(default = "default_direction")]
    pub direction: Face,
}

fn default_direction() -> Face {
    Face::XMax
}

impl Gate {
    /// The gate's unit direction, or why it is not one of the four sides.
    pub fn unit(&self) -> Result<Vec3, String> {
        match self.direction {
            Face::XMax => Ok(Vec3::x()),
            Face::XMin => Ok(-Vec3::x()),
            Face::YMax => Ok(Vec3::y()),
            Face::YMin => Ok(-Vec3::y()),
            f => Err(format!(
                "gate.direction is \"{}\"; a floor slides out sideways: one of \"x+\", \"x-\", \"y+\", \"y-\"",
                f.name()
            )),
        }
    }

    /// Check the speed (finite, > 0) and the direction.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(format!(
                "gate.speed is {}; it must be a finite speed > 0 (m/s)",
                self.speed
            ));
        }
        self.unit().map(|_| ())
    }

    /// Time for the opening to span the box (s).
    pub fn opening_time(&self, box_: &Container) -> f64 {
        let span = match self.direction {
            Face::YMin | Face::YMax => box_.hi.y - box_.lo.y,
            _ => box_.hi.x - box_.lo.x,
        };
        span / self.speed
    }
}

/// The plates of `box_` opening as `gate`, in wall material `material`: four sides up to
/// `top` (m) and the sliding floor.
pub fn plates(box_: &Container, top: f64, gate: &Gate, material: u16) -> Result<Vec<Wall>, String> {
    gate.validate()?;
    let (lo, hi) = (box_.lo, Vec3::new(box_.hi.x, box_.hi.y, top));
    let side = |face: Face, name: &'static str| {
        let (point, normal) = face.plane(lo, hi);
        Wall {
            face,
            name,
            point,
            normal,
            material,
            extent: Some(Extent { lo, hi }),
            velocity: Vec3::zeros(),
            shift: Vec3::zeros(),
        }
    };
    let mut walls = vec![
        side(Face::XMin, "box x-"),
        side(Face::XMax, "box x+"),
        side(Face::YMin, "box y-"),
        side(Face::YMax, "box y+"),
    ];
    let mut floor = side(Face::ZMin, "gate");
    floor.velocity = gate.speed * gate.unit()?;
    walls.push(floor);
    Ok(walls)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn box3() -> Container {
        Container {
            lo: Vec3::new(-0.015, -0.015, 0.1),
            hi: Vec3::new(0.015, 0.015, 0.118),
        }
    }

    #[test]
    fn the_floor_slides_out_and_the_opening_grows_from_the_far_side() {
        let g = Gate {
            speed: 0.1,
            direction: Face::XMax,
        };
        let mut w = plates(&box3(), 0.12, &g, 0).expect("plates");
        let floor = w.iter_mut().find(|w| w.name == "gate").expect("gate");
        let above = |x: f64| Vec3::new(x, 0.0, 0.1015);
        assert!(floor.covers(above(-0.0149)) && floor.covers(above(0.0149)));
        // After 0.1 s the plate has moved 1 cm: the first centimetre of the box is open.
        floor.shift = floor.velocity * 0.1;
        assert!(!floor.covers(above(-0.0149)));
        assert!(!floor.covers(above(-0.0051)));
        assert!(floor.covers(above(-0.0049)));
        // Not from below, nor beside the box in y.
        assert!(!floor.covers(Vec3::new(0.0, 0.0, 0.099)));
        assert!(!floor.covers(Vec3::new(0.0, 0.016, 0.1015)));
        assert!((g.opening_time(&box3()) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn sides_act_inside_the_box_only_and_bad_gates_are_refused_by_name() {
        let g = Gate {
            speed: 0.1,
            direction: Face::YMin,
        };
        let w = plates(&box3(), 0.12, &g, 0).expect("plates");
        let xm = &w[0];
        assert!(xm.covers(Vec3::new(-0.0145, 0.0, 0.11)));
        // Below the box (a bead that fell out) or outside it: no contact.
        assert!(!xm.covers(Vec3::new(-0.0145, 0.0, 0.099)));
        assert!(!xm.covers(Vec3::new(-0.016, 0.0, 0.11)));
        assert_eq!(w[4].velocity, Vec3::new(0.0, -0.1, 0.0));
        for (bad, says) in [
            (
                Gate {
                    speed: 0.0,
                    direction: Face::XMax,
                },
                "gate.speed is 0",
            ),
            (
                Gate {
                    speed: f64::NAN,
                    direction: Face::XMax,
                },
                "gate.speed is NaN",
            ),
            (
                Gate {
                    speed: 0.1,
                    direction: Face::ZMin,
                },
                "gate.direction is \"z-\"",
            ),
        ] {
            let e = bad.validate().expect_err("refused");
            assert!(e.contains(says), "{e}");
        }
    }
}
