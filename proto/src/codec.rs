//! The field sets of `fields.rs` to and from [`FieldFrame`]s (the `wire` feature): the
//! frame codec's checks plus the grid id and the lengths the grid implies.
use crate::fields::{
    grid_hash, names, FluidFields, GridDims, GridSpec, LedgerValues, ParticleFields, BOUNDARY_KINDS,
};
use crate::frame::{checked_values, decode_frame_owned, encode_frame_of, FrameError};
use crate::msg::{FieldFrame, GridDescription, Ledger};

impl GridDims {
    /// From a handshake's grid description.
    pub fn of(grid: &GridDescription) -> Result<Self, String> {
        if grid.cells.len() != 3 || grid.cells.contains(&0) {
            return Err(format!(
                "grid description has cells {:?}; need 3 counts ≥ 1",
                grid.cells
            ));
        }
        Ok(GridDims([0, 1, 2].map(|a| grid.cells[a] as usize)))
    }
}

impl GridDims {
    /// A handshake's grid description checked whole: 3 cell counts ≥ 1, 3 finite origin
    /// values, 3 finite spacings > 0, 6 boundary kinds from [`BOUNDARY_KINDS`] with
    /// `periodic` on both faces of an axis or neither, and a `grid_id` that is the hash of
    /// the counts, origin and spacing ([`grid_hash`]).
    pub fn checked(g: &GridDescription) -> Result<Self, String> {
        let dims = GridDims::of(g)?;
        if g.origin.len() != 3 || g.origin.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "grid origin {:?}: need 3 finite values (m)",
                g.origin
            ));
        }
        if g.spacing.len() != 3 || g.spacing.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(format!(
                "grid spacing {:?}: need 3 finite values > 0 (m)",
                g.spacing
            ));
        }
        if g.boundaries.len() != 6 {
            return Err(format!(
                "grid has {} boundary kinds; need 6 (x-, x+, y-, y+, z-, z+)",
                g.boundaries.len()
            ));
        }
        if let Some(b) = g
            .boundaries
            .iter()
            .find(|b| !BOUNDARY_KINDS.contains(&b.as_str()))
        {
            return Err(format!(
                "grid boundary kind {b:?} is not one of {BOUNDARY_KINDS:?}"
            ));
        }
        for a in 0..3 {
            let p = [0, 1].map(|s| g.boundaries[2 * a + s] == "periodic");
            if p[0] != p[1] {
                return Err(format!(
                    "grid axis {a}: periodic on one face only; a periodic axis is periodic on both"
                ));
            }
        }
        let three = |v: &[f64]| [v[0], v[1], v[2]];
        let id = grid_hash(
            dims.0.map(|n| n as u64),
            three(&g.origin),
            three(&g.spacing),
        );
        if id != g.grid_id {
            return Err(format!(
                "grid id {:#018x} is not the hash of the grid it describes ({id:#018x})",
                g.grid_id
            ));
        }
        Ok(dims)
    }
}

impl From<&GridSpec> for GridDescription {
    fn from(g: &GridSpec) -> Self {
        GridDescription {
            grid_id: g.grid_id(),
            origin: g.origin.to_vec(),
            spacing: g.spacing.to_vec(),
            cells: g.cells.iter().map(|&n| n as u32).collect(),
            boundaries: g.boundaries.iter().map(|b| b.to_string()).collect(),
        }
    }
}

impl LedgerValues {
    fn to_msg(self) -> Ledger {
        Ledger {
            drag_on_particles: self.drag_on_particles.to_vec(),
            source_to_fluid: self.source_to_fluid.to_vec(),
            particle_volume: self.particle_volume,
            solid_volume_from_eps: self.solid_volume_from_eps,
            drag_magnitude: if self.drag_magnitude == [0.0; 3] {
                Vec::new()
            } else {
                self.drag_magnitude.to_vec()
            },
        }
    }

    /// A received ledger, checked value by value as a field is: 3 forces per force entry (0
    /// or 3 for the optional `drag_magnitude`), every value finite and inside
    /// [`names::ledger_bounds`]. A NaN drag would make the balance comparison false and so
    /// pass any check silently; an infinite magnitude would hide any imbalance.
    fn from_msg(l: &Ledger, step: u64) -> Result<Self, FrameError> {
        let refuse = |what: &str, problem: String| FrameError::Ledger {
            step,
            what: what.to_string(),
            problem,
        };
        let check = |what: &str, v: f64| {
            let (lo, hi) = names::ledger_bounds(what)
                .ok_or_else(|| refuse(what, "is no ledger entry".to_string()))?;
            if !v.is_finite() {
                Err(refuse(
                    what,
                    format!("holds {v}: only finite values are taken"),
                ))
            } else if !(lo..=hi).contains(&v) {
                Err(refuse(
                    what,
                    format!("holds {v:e}: outside its range [{lo:e}, {hi:e}]"),
                ))
            } else {
                Ok(v)
            }
        };
        let three = |what: &str, v: &[f64], optional: bool| -> Result<[f64; 3], FrameError> {
            if optional && v.is_empty() {
                return Ok([0.0; 3]);
            }
            if v.len() != 3 {
                return Err(refuse(
                    what,
                    format!(
                        "has {} values: need 3 (x, y, z){}",
                        v.len(),
                        if optional { " or none" } else { "" }
                    ),
                ));
            }
            Ok([check(what, v[0])?, check(what, v[1])?, check(what, v[2])?])
        };
        Ok(LedgerValues {
            drag_on_particles: three("drag_on_particles", &l.drag_on_particles, false)?,
            source_to_fluid: three("source_to_fluid", &l.source_to_fluid, false)?,
            particle_volume: check("particle_volume", l.particle_volume)?,
            solid_volume_from_eps: check("solid_volume_from_eps", l.solid_volume_from_eps)?,
            drag_magnitude: three("drag_magnitude", &l.drag_magnitude, true)?,
        })
    }
}

/// Extra checks on top of [`decode_frame`]: the field has the length the grid implies and
/// every value lies in the field's range ([`names::bounds`]).
fn sized(frame: &FieldFrame, name: &str, expected: usize) -> Result<Vec<f64>, FrameError> {
    let v = checked_values(frame, name, names::bounds(name))?;
    if v.len() != expected {
        return Err(FrameError::Length {
            name: name.to_string(),
            expected,
            got: v.len(),
        });
    }
    Ok(v)
}

fn check_grid(frame: &FieldFrame, grid_id: u64) -> Result<(), FrameError> {
    if frame.grid_id != grid_id {
        return Err(FrameError::GridId {
            expected: grid_id,
            got: frame.grid_id,
        });
    }
    Ok(())
}

/// The three per-axis face fields `names` (each the length of that axis' faces).
fn axes(f: &FieldFrame, names: [&str; 3], dims: GridDims) -> Result<[Vec<f64>; 3], FrameError> {
    Ok([
        sized(f, names[0], dims.faces(0))?,
        sized(f, names[1], dims.faces(1))?,
        sized(f, names[2], dims.faces(2))?,
    ])
}

/// [`axes`] when the frame carries them (decided by the first name), else `None`.
fn optional_axes(
    f: &FieldFrame,
    names: [&str; 3],
    dims: GridDims,
) -> Result<Option<[Vec<f64>; 3]>, FrameError> {
    if f.fields.iter().any(|x| x.name == names[0]) {
        axes(f, names, dims).map(Some)
    } else {
        Ok(None)
    }
}

/// A frame of run `run_id` on grid `grid_id` at (step, time, dt), without fields.
fn frame_head(run_id: &str, grid_id: u64, (step, time, dt): (u64, f64, f64)) -> FieldFrame {
    FieldFrame {
        run_id: run_id.to_string(),
        step,
        time,
        dt,
        grid_id,
        ..Default::default()
    }
}

/// Append three per-axis fields (name, values) for [`encode_frame_of`].
fn push_axes<'a>(
    fields: &mut Vec<(&'a str, &'a [f64])>,
    names: [&'a str; 3],
    values: &'a [Vec<f64>; 3],
) {
    for (name, v) in names.iter().zip(values) {
        fields.push((name, v));
    }
}

impl ParticleFields {
    /// Encode as a frame of run `run_id` on grid `grid_id`.
    pub fn encode(&self, run_id: &str, grid_id: u64) -> Vec<u8> {
        let mut fields: Vec<(&str, &[f64])> = vec![
            (names::VOID_FRACTION, &self.void_fraction),
            (names::VOID_FRACTION_RATE, &self.void_fraction_rate),
        ];
        push_axes(&mut fields, names::MOMENTUM_SOURCE, &self.momentum_source);
        if let Some(k) = &self.drag_coefficient {
            push_axes(&mut fields, names::DRAG_COEFFICIENT, k);
        }
        let head = frame_head(run_id, grid_id, (self.step, self.time, self.dt));
        encode_frame_of(
            FieldFrame {
                ledger: Some(self.ledger.to_msg()),
                ..head
            },
            &fields,
        )
    }

    /// Decode and check a frame against the run, the grid id and the grid's sizes.
    pub fn decode(
        bytes: impl Into<bytes::Bytes>,
        run_id: &str,
        grid_id: u64,
        dims: GridDims,
    ) -> Result<Self, FrameError> {
        let f = decode_frame_owned(bytes.into(), run_id)?;
        check_grid(&f, grid_id)?;
        Ok(ParticleFields {
            step: f.step,
            time: f.time,
            dt: f.dt,
            void_fraction: sized(&f, names::VOID_FRACTION, dims.cells())?,
            void_fraction_rate: sized(&f, names::VOID_FRACTION_RATE, dims.cells())?,
            momentum_source: axes(&f, names::MOMENTUM_SOURCE, dims)?,
            drag_coefficient: optional_axes(&f, names::DRAG_COEFFICIENT, dims)?,
            ledger: match &f.ledger {
                Some(l) => LedgerValues::from_msg(l, f.step)?,
                None => LedgerValues::default(),
            },
        })
    }
}

impl FluidFields {
    /// Encode as a frame of run `run_id` on grid `grid_id`.
    pub fn encode(&self, run_id: &str, grid_id: u64) -> Vec<u8> {
        let mut fields = Vec::with_capacity(6);
        push_axes(&mut fields, names::VELOCITY, &self.velocity);
        if let Some(g) = &self.pressure_gradient {
            push_axes(&mut fields, names::PRESSURE_GRADIENT, g);
        }
        let head = frame_head(run_id, grid_id, (self.step, self.time, self.dt));
        encode_frame_of(head, &fields)
    }

    /// Decode and check a frame against the run, the grid id and the grid's sizes.
    pub fn decode(
        bytes: impl Into<bytes::Bytes>,
        run_id: &str,
        grid_id: u64,
        dims: GridDims,
    ) -> Result<Self, FrameError> {
        let f = decode_frame_owned(bytes.into(), run_id)?;
        check_grid(&f, grid_id)?;
        Ok(FluidFields {
            step: f.step,
            time: f.time,
            dt: f.dt,
            velocity: axes(&f, names::VELOCITY, dims)?,
            pressure_gradient: optional_axes(&f, names::PRESSURE_GRADIENT, dims)?,
        })
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    fn dims() -> GridDims {
        GridDims([3, 2, 4])
    }

    fn particle_fields() -> ParticleFields {
        let d = dims();
        ParticleFields {
            step: 5,
            time: 0.01,
            dt: 2e-3,
            void_fraction: (0..d.cells()).map(|i| 1.0 - 0.01 * i as f64).collect(),
            void_fraction_rate: vec![0.0; d.cells()],
            momentum_source: [0, 1, 2].map(|a| (0..d.faces(a)).map(|i| i as f64).collect()),
            drag_coefficient: Some([0, 1, 2].map(|a| vec![3.5; d.faces(a)])),
            ledger: LedgerValues {
                drag_on_particles: [0.0, 0.0, 2.0],
                source_to_fluid: [0.0, 0.0, -2.0],
                particle_volume: 1e-6,
                solid_volume_from_eps: 1e-6,
                drag_magnitude: [0.0, 0.0, 2.5],
            },
        }
    }

    #[test]
    fn particle_fields_round_trip_and_faces_are_counted_per_axis() {
        let d = dims();
        assert_eq!([d.faces(0), d.faces(1), d.faces(2)], [32, 36, 30]);
        let p = particle_fields();
        let back = ParticleFields::decode(p.encode("r", 9), "r", 9, d).expect("valid");
        assert_eq!(back, p);
        assert_eq!(back.ledger.imbalance(), (0.0, 0.0));
    }

    /// A resting bed: forces of ±1 N cancel to 1e-6 N, and the sums differ by 1e-17 N of
    /// round-off. Against Σ|fᵢ| that is 5e-18; against the cancelled net drag it would be
    /// 1e-11. A sender without `drag_magnitude` (protocol 0.6, the C link) is measured
    /// against the net drag, as before.
    #[test]
    fn the_momentum_imbalance_is_measured_against_the_sum_of_the_force_magnitudes() {
        let mut p = particle_fields();
        p.ledger.drag_on_particles = [0.0, 0.0, 1e-6];
        p.ledger.source_to_fluid = [0.0, 0.0, -1e-6 + 1e-17];
        p.ledger.drag_magnitude = [0.0, 0.0, 2.0];
        let d = dims();
        let back = ParticleFields::decode(p.encode("r", 9), "r", 9, d).expect("valid");
        assert_eq!(back.ledger.momentum_scale(), 2.0);
        let (m, _) = back.ledger.imbalance();
        assert!((m - 5e-18).abs() < 1e-20, "{m}");
        p.ledger.drag_magnitude = [0.0; 3];
        let old = ParticleFields::decode(p.encode("r", 9), "r", 9, d).expect("valid");
        assert_eq!(old.ledger.drag_magnitude, [0.0; 3]);
        assert_eq!(old.ledger.momentum_scale(), 1e-6);
        assert!((old.ledger.imbalance().0 - 1e-11).abs() < 1e-13);
        // An infinite magnitude would make every imbalance zero: a frame with one is
        // refused at decode, and a local one counts as not sent.
        p.ledger.drag_magnitude = [0.0, f64::INFINITY, 2.0];
        let e = ParticleFields::decode(p.encode("r", 9), "r", 9, d).expect_err("infinite");
        assert_eq!(
            e.to_string(),
            "ledger of step 5: drag_magnitude holds inf: only finite values are taken \
             (docs/protocol.md, Ledger)"
        );
        assert_eq!(p.ledger.momentum_scale(), 1e-6);
    }

    /// Issue 17's review: a ledger value that is NaN, infinite or out of range, or a force
    /// with other than 3 values, refuses the frame at decode, naming the entry and the step.
    /// Before, a NaN drag made `imbalance()` NaN, every `>` comparison false, and the frame
    /// passed the ledger check silently; a short force was padded with zeros.
    #[test]
    fn a_ledger_value_that_is_not_finite_or_in_range_refuses_the_frame() {
        let d = dims();
        type Spoil = fn(&mut crate::msg::Ledger);
        let cases: [(&str, Spoil); 7] = [
            (
                "drag_on_particles holds NaN: only finite values are taken",
                |l| l.drag_on_particles[2] = f64::NAN,
            ),
            (
                "source_to_fluid holds -inf: only finite values are taken",
                |l| l.source_to_fluid[0] = f64::NEG_INFINITY,
            ),
            (
                "particle_volume holds -1e-6: outside its range [0e0, 1e15]",
                |l| l.particle_volume = -1e-6,
            ),
            (
                "solid_volume_from_eps holds NaN: only finite values are taken",
                |l| l.solid_volume_from_eps = f64::NAN,
            ),
            (
                "drag_on_particles holds 1e300: outside its range [-1e15, 1e15]",
                |l| l.drag_on_particles[0] = 1e300,
            ),
            (
                "drag_magnitude has 2 values: need 3 (x, y, z) or none",
                |l| l.drag_magnitude.truncate(2),
            ),
            ("source_to_fluid has 4 values: need 3 (x, y, z)", |l| {
                l.source_to_fluid.push(0.0)
            }),
        ];
        for (problem, spoil) in cases {
            let mut f =
                crate::frame::decode_frame(&particle_fields().encode("r", 9), "r").expect("valid");
            spoil(f.ledger.as_mut().expect("a ledger"));
            f.checksum = crate::frame::checksum(&f);
            let bytes = prost::Message::encode_to_vec(&f);
            let e = ParticleFields::decode(bytes, "r", 9, d).expect_err(problem);
            assert_eq!(
                e.to_string(),
                format!("ledger of step 5: {problem} (docs/protocol.md, Ledger)")
            );
        }
    }

    #[test]
    fn a_frame_for_another_grid_is_refused_saying_what_differs() {
        let p = particle_fields();
        let e = ParticleFields::decode(p.encode("r", 9), "r", 10, dims()).expect_err("id");
        assert_eq!(e.to_string(), "frame is for grid 9, this node's grid is 10");
        let e = ParticleFields::decode(p.encode("r", 9), "r", 9, GridDims([3, 2, 5]))
            .expect_err("size");
        assert!(
            e.to_string()
                .contains("field \"void_fraction\" has 24 values, the grid needs 30"),
            "{e}"
        );
    }

    #[test]
    fn fluid_fields_round_trip() {
        let d = dims();
        let f = FluidFields {
            step: 3,
            time: 0.5,
            dt: 1e-3,
            velocity: [0, 1, 2].map(|a| (0..d.faces(a)).map(|i| 0.1 * i as f64).collect()),
            pressure_gradient: Some([0, 1, 2].map(|a| vec![-2.5; d.faces(a)])),
        };
        assert_eq!(
            FluidFields::decode(f.encode("r", 1), "r", 1, d).expect("ok"),
            f
        );
    }

    #[test]
    fn values_outside_a_fields_range_are_refused_naming_field_step_and_index() {
        let d = dims();
        type Spoil = Box<dyn Fn(&mut ParticleFields)>;
        let cases: [(&str, Spoil); 3] = [
            ("void_fraction", Box::new(|p| p.void_fraction[7] = 1.5)),
            (
                "momentum_source_z",
                Box::new(|p| p.momentum_source[2][4] = 1e300),
            ),
            (
                "drag_coefficient_y",
                Box::new(|p| {
                    if let Some(k) = &mut p.drag_coefficient {
                        k[1][2] = -1.0;
                    }
                }),
            ),
        ];
        for (name, spoil) in cases {
            let mut p = particle_fields();
            spoil(&mut p);
            let e = ParticleFields::decode(p.encode("r", 9), "r", 9, d).expect_err(name);
            let text = e.to_string();
            assert!(
                text.starts_with(&format!("field {name:?} of step 5 holds")),
                "{text}"
            );
            assert!(text.contains("outside its range"), "{text}");
        }
        // Each range's ends are taken.
        let mut p = particle_fields();
        p.void_fraction[0] = 0.0;
        p.void_fraction[1] = 1.0;
        p.momentum_source[0][0] = -1e12;
        assert!(ParticleFields::decode(p.encode("r", 9), "r", 9, d).is_ok());
        let mut f = FluidFields {
            step: 8,
            time: 0.5,
            dt: 1e-3,
            velocity: [0, 1, 2].map(|a| vec![0.0; d.faces(a)]),
            pressure_gradient: None,
        };
        f.velocity[0][3] = 2e4;
        let e = FluidFields::decode(f.encode("r", 1), "r", 1, d).expect_err("fast");
        assert!(
            e.to_string()
                .starts_with("field \"velocity_x\" of step 8 holds 2e4 at index 3"),
            "{e}"
        );
    }

    #[test]
    fn a_grid_description_is_checked_whole_and_its_id_must_be_its_hash() {
        let spec = GridSpec {
            cells: [3, 2, 4],
            origin: [0.0, -0.5, 0.0],
            spacing: [0.01, 0.01, 0.02],
            boundaries: ["periodic", "periodic", "slip", "slip", "no_slip", "outflow"],
        };
        let good = GridDescription::from(&spec);
        assert_eq!(GridDims::checked(&good), Ok(GridDims([3, 2, 4])));
        let spoilt = |f: &dyn Fn(&mut GridDescription)| {
            let mut g = good.clone();
            f(&mut g);
            GridDims::checked(&g).expect_err("refused")
        };
        assert!(spoilt(&|g| g.grid_id = 0x1234).contains("is not the hash of the grid"));
        // The id is the hash of what it describes: another spacing, another id.
        assert!(spoilt(&|g| g.spacing[2] = 0.03).contains("is not the hash"));
        assert!(spoilt(&|g| g.boundaries[3] = "junk".into()).contains("\"junk\" is not one of"));
        assert!(spoilt(&|g| g.boundaries[1] = "slip".into()).contains("periodic on one face only"));
        assert!(spoilt(&|g| g.boundaries.truncate(5)).contains("need 6"));
        assert!(spoilt(&|g| g.spacing[0] = 0.0).contains("spacing"));
        assert!(spoilt(&|g| g.origin[1] = f64::NAN).contains("origin"));
    }
}
