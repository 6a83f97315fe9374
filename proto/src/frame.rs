//! Field frames: packing of float64 arrays into `bytes`, the frame checksum (FNV-1a 64 over
//! the header, the ledger and every field's name, count and data, in order) and decoding with checks that name what
//! differs.
use crate::msg::{Field, FieldFrame};
use crate::PROTOCOL_VERSION;
use prost::Message;

/// Why a frame was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameError {
    #[error("frame is not a valid protobuf message: {0}")]
    /// Not a protobuf message.
    Decode(String),
    #[error("peer speaks protocol {peer}.x, this node {ours}.x")]
    /// Another major protocol version.
    Version {
        /// The peer's major version.
        peer: u32,
        /// Ours.
        ours: u32,
    },
    #[error("frame belongs to run {got:?}, this node is in run {expected:?}")]
    /// Another run.
    RunId {
        /// Our run id.
        expected: String,
        /// The frame's.
        got: String,
    },
    #[error("field {name:?} says {count} values but carries {bytes} bytes (8 per value)")]
    /// A field's count disagrees with its bytes.
    Count {
        /// Field name.
        name: String,
        /// Values it says it has.
        count: u64,
        /// Bytes it carries.
        bytes: usize,
    },
    #[error("frame checksum {got:#018x} does not match its content ({computed:#018x}): corrupted in transit")]
    /// The checksum does not match.
    Checksum {
        /// The checksum in the frame.
        got: u64,
        /// The checksum of its content.
        computed: u64,
    },
    #[error("frame has no field {0:?}")]
    /// A required field is missing.
    MissingField(String),
    #[error("field {name:?} has {got} values, the grid needs {expected}")]
    /// A field has the wrong length for the grid.
    Length {
        /// Field name.
        name: String,
        /// Values the grid needs.
        expected: usize,
        /// Values it has.
        got: usize,
    },
    #[error("frame is for grid {got}, this node's grid is {expected}")]
    /// Another grid.
    GridId {
        /// Our grid id.
        expected: u64,
        /// The frame's.
        got: u64,
    },
    #[error("frame is for step {got}, this node expects step {expected}")]
    /// Another step than expected.
    Step {
        /// The step we expect.
        expected: u64,
        /// The frame's.
        got: u64,
    },
    #[error("field {name:?} of step {step} holds {value} at index {index}: only finite values are taken")]
    /// A NaN or infinite value.
    NonFinite {
        /// Field name.
        name: String,
        /// Step of the frame.
        step: u64,
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    #[error("ledger of step {step}: {what} {problem} (docs/protocol.md, Ledger)")]
    /// A ledger entry with the wrong number of values, a NaN or infinite value, or one
    /// outside its range ([`crate::fields::names::ledger_bounds`]).
    Ledger {
        /// Step of the frame.
        step: u64,
        /// The ledger entry.
        what: String,
        /// What is wrong with it.
        problem: String,
    },
    #[error("field {name:?} of step {step} holds {value:e} at index {index}: outside its range [{lo:e}, {hi:e}] (docs/protocol.md, Fields)")]
    /// A value outside the field's stated range.
    OutOfRange {
        /// Field name.
        name: String,
        /// Step of the frame.
        step: u64,
        /// Index of the value (cell or face).
        index: usize,
        /// The value.
        value: f64,
        /// The range's lower end.
        lo: f64,
        /// The range's upper end.
        hi: f64,
    },
}

/// A field of `values` packed as little-endian float64 (one copy on little-endian hosts).
pub fn make_field(name: &str, values: &[f64]) -> Field {
    let data: Vec<u8> = if cfg!(target_endian = "little") {
        bytemuck::cast_slice::<f64, u8>(values).to_vec()
    } else {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    };
    let data = bytes::Bytes::from(data);
    Field {
        name: name.to_string(),
        count: values.len() as u64,
        data,
    }
}

/// The values of field `name` of a (checked) frame. A NaN or infinite value is refused
/// here, naming the field, the step and the index (issue 14: a checksum-valid frame with NaN
/// in it used to be taken, and a node died later without naming the frame).
pub fn field_values(frame: &FieldFrame, name: &str) -> Result<Vec<f64>, FrameError> {
    let f = frame
        .fields
        .iter()
        .find(|f| f.name == name)
        .ok_or_else(|| FrameError::MissingField(name.to_string()))?;
    check_count(f)?;
    let v: Vec<f64> = if cfg!(target_endian = "little") {
        // The bytes need not be 8-aligned: copy them into a fresh (aligned) Vec<f64>.
        let mut v = vec![0.0f64; f.data.len() / 8];
        bytemuck::cast_slice_mut::<f64, u8>(&mut v).copy_from_slice(&f.data);
        v
    } else {
        f.data
            .chunks_exact(8)
            .map(|c| {
                let mut b = [0u8; 8];
                b.copy_from_slice(c);
                f64::from_le_bytes(b)
            })
            .collect()
    };
    if let Some(index) = v.iter().position(|x| !x.is_finite()) {
        return Err(FrameError::NonFinite {
            name: name.to_string(),
            step: frame.step,
            index,
            value: v[index],
        });
    }
    Ok(v)
}

fn check_count(f: &Field) -> Result<(), FrameError> {
    // Checked: a count near 2^61 must not wrap into a match (issue 14).
    if f.count.checked_mul(8) != Some(f.data.len() as u64) {
        return Err(FrameError::Count {
            name: f.name.clone(),
            count: f.count,
            bytes: f.data.len(),
        });
    }
    Ok(())
}

/// FNV-1a 64 (Fowler–Noll–Vo) over the whole frame but its checksum and MAC (protocol
/// 0.4; docs/protocol.md "Checksum"): the header (protocol major as 4 little-endian bytes,
/// the run id's UTF-8 bytes, then step, time, dt and grid id as little-endian 64-bit
/// words, the floats by their bits), the ledger when present (each repeated value's count
/// as a word, then its values, then the two volumes, all as words), then every field: the
/// bytes of its name and of its count, then its data as little-endian 64-bit words (one
/// multiply per 8 bytes; a trailing partial word, which a valid field never has, is taken
/// byte by byte).
pub fn checksum(frame: &FieldFrame) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let bytes = |h: &mut u64, bytes: &[u8]| {
        for b in bytes {
            *h ^= u64::from(*b);
            *h = h.wrapping_mul(PRIME);
        }
    };
    let word = |h: &mut u64, w: u64| {
        *h ^= w;
        *h = h.wrapping_mul(PRIME);
    };
    bytes(&mut h, &frame.protocol_major.to_le_bytes());
    bytes(&mut h, frame.run_id.as_bytes());
    word(&mut h, frame.step);
    word(&mut h, frame.time.to_bits());
    word(&mut h, frame.dt.to_bits());
    word(&mut h, frame.grid_id);
    if let Some(l) = &frame.ledger {
        for v in [&l.drag_on_particles, &l.source_to_fluid] {
            word(&mut h, v.len() as u64);
            for x in v {
                word(&mut h, x.to_bits());
            }
        }
        word(&mut h, l.particle_volume.to_bits());
        word(&mut h, l.solid_volume_from_eps.to_bits());
        // Protocol 0.7: only when sent, so a ledger without it hashes as in 0.6.
        if !l.drag_magnitude.is_empty() {
            word(&mut h, l.drag_magnitude.len() as u64);
            for x in &l.drag_magnitude {
                word(&mut h, x.to_bits());
            }
        }
    }
    for f in &frame.fields {
        bytes(&mut h, f.name.as_bytes());
        bytes(&mut h, &f.count.to_le_bytes());
        let words = f.data.chunks_exact(8);
        let tail = words.remainder();
        for w in words {
            let mut b = [0u8; 8];
            b.copy_from_slice(w);
            word(&mut h, u64::from_le_bytes(b));
        }
        bytes(&mut h, tail);
    }
    h
}

/// Fill in the protocol version and checksum and encode.
pub fn encode_frame(mut frame: FieldFrame) -> Vec<u8> {
    frame.protocol_major = PROTOCOL_VERSION.0;
    frame.checksum = checksum(&frame);
    frame.encode_to_vec()
}

/// Decode a frame and check version, run id, counts and checksum.
pub fn decode_frame(bytes: &[u8], run_id: &str) -> Result<FieldFrame, FrameError> {
    decode_frame_owned(bytes::Bytes::copy_from_slice(bytes), run_id)
}

/// [`decode_frame`] of a buffer the caller gives away: the fields slice it, no copy.
pub fn decode_frame_owned(bytes: bytes::Bytes, run_id: &str) -> Result<FieldFrame, FrameError> {
    let frame = FieldFrame::decode(bytes).map_err(|e| FrameError::Decode(e.to_string()))?;
    if frame.protocol_major != PROTOCOL_VERSION.0 {
        return Err(FrameError::Version {
            peer: frame.protocol_major,
            ours: PROTOCOL_VERSION.0,
        });
    }
    if frame.run_id != run_id {
        return Err(FrameError::RunId {
            expected: run_id.to_string(),
            got: frame.run_id,
        });
    }
    for f in &frame.fields {
        check_count(f)?;
    }
    let computed = checksum(&frame);
    if computed != frame.checksum {
        return Err(FrameError::Checksum {
            got: frame.checksum,
            computed,
        });
    }
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Ledger;

    fn sample() -> FieldFrame {
        let eps: Vec<f64> = (0..1000).map(|i| 0.4 + 0.6 * (i as f64 / 999.0)).collect();
        let src: Vec<f64> = (0..3000).map(|i| (i as f64).sin() * 1e-3).collect();
        FieldFrame {
            run_id: "test-run".into(),
            step: 42,
            time: 0.125,
            dt: 1e-3,
            grid_id: 7,
            fields: vec![
                make_field("void_fraction", &eps),
                make_field("momentum_source", &src),
            ],
            ledger: Some(Ledger {
                drag_on_particles: vec![0.0, 0.0, 1.5],
                source_to_fluid: vec![0.0, 0.0, -1.5],
                particle_volume: 2e-6,
                solid_volume_from_eps: 2e-6,
                drag_magnitude: vec![0.25, 0.5, 1.75],
            }),
            ..Default::default()
        }
    }

    #[test]
    fn a_frame_round_trips_bit_for_bit() {
        let frame = sample();
        let bytes = encode_frame(frame.clone());
        let back = decode_frame(&bytes, "test-run").expect("valid");
        for name in ["void_fraction", "momentum_source"] {
            let a = field_values(&frame, name).expect("field");
            let b = field_values(&back, name).expect("field");
            assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
        assert_eq!(back.step, 42);
        assert_eq!(back.ledger, frame.ledger);
        // Packed bytes: 8 per value plus a small header.
        assert!(bytes.len() < 8 * 4000 + 200, "{} bytes", bytes.len());
    }

    #[test]
    fn a_flipped_data_byte_is_caught_by_the_checksum() {
        // A byte inside the packed values of the void fraction (found by the bytes of one of
        // its values): the frame still decodes, and only the checksum can tell.
        let good = encode_frame(sample());
        let value = (0.4f64 + 0.6 * (500.0 / 999.0)).to_le_bytes();
        let at = good
            .windows(8)
            .position(|w| w == value)
            .expect("the value's bytes are in the frame");
        for k in 0..8 {
            let mut bytes = good.clone();
            bytes[at + k] ^= 0x10;
            match decode_frame(&bytes, "test-run") {
                Err(FrameError::Checksum { .. }) => {}
                other => panic!("corruption at byte {k} not caught by the checksum: {other:?}"),
            }
        }
    }

    /// Protocol 0.4: the checksum covers the header and the ledger too, so the lowest bit
    /// of the time, the step, the grid id or a ledger value, flipped on the way, is caught
    /// (each still decodes and passes every range check).
    #[test]
    fn a_flipped_bit_in_the_header_or_the_ledger_is_caught_by_the_checksum() {
        let good = FieldFrame::decode(encode_frame(sample()).as_slice()).expect("decodes");
        type Edit = fn(&mut FieldFrame);
        let edits: [(&str, Edit); 7] = [
            ("time", |f| f.time = f64::from_bits(f.time.to_bits() ^ 1)),
            ("dt", |f| f.dt = f64::from_bits(f.dt.to_bits() ^ 1)),
            ("step", |f| f.step ^= 1),
            ("grid id", |f| f.grid_id ^= 1),
            ("ledger drag", |f| {
                if let Some(l) = f.ledger.as_mut() {
                    l.drag_on_particles[2] = f64::from_bits(l.drag_on_particles[2].to_bits() ^ 1)
                }
            }),
            ("ledger magnitude", |f| {
                if let Some(l) = f.ledger.as_mut() {
                    l.drag_magnitude[1] = f64::from_bits(l.drag_magnitude[1].to_bits() ^ 1)
                }
            }),
            ("ledger volume", |f| {
                if let Some(l) = f.ledger.as_mut() {
                    l.solid_volume_from_eps = f64::from_bits(l.solid_volume_from_eps.to_bits() ^ 1)
                }
            }),
        ];
        for (what, edit) in edits {
            let mut f = good.clone();
            edit(&mut f);
            match decode_frame(&f.encode_to_vec(), "test-run") {
                Err(FrameError::Checksum { .. }) => {}
                other => panic!("a flipped bit in the {what} not caught: {other:?}"),
            }
        }
        // Unchanged, the re-encoded frame still checks.
        assert!(decode_frame(&good.encode_to_vec(), "test-run").is_ok());
    }

    #[test]
    fn another_version_or_run_is_refused_saying_what_differs() {
        let mut f = sample();
        f.checksum = checksum(&f);
        f.protocol_major = 9;
        let e = decode_frame(&f.encode_to_vec(), "test-run").expect_err("version");
        assert_eq!(e.to_string(), "peer speaks protocol 9.x, this node 0.x");
        let e = decode_frame(&encode_frame(sample()), "other-run").expect_err("run");
        assert_eq!(
            e.to_string(),
            "frame belongs to run \"test-run\", this node is in run \"other-run\""
        );
    }

    /// Issue 14: a count of n + 2^61 wrapped to n·8 bytes and passed.
    #[test]
    fn a_count_that_overflows_is_refused() {
        let mut f = sample();
        f.fields[0].count += 1u64 << 61;
        let e = decode_frame(&encode_frame(f), "test-run").expect_err("overflowing count");
        assert!(matches!(e, FrameError::Count { .. }), "{e}");
    }

    /// Issue 14: NaN and infinities in a checksum-valid frame are refused when the field is
    /// read, naming the field, the step and the index.
    #[test]
    fn non_finite_values_are_refused_naming_field_step_and_index() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut f = sample();
            let mut src = field_values(&f, "momentum_source").expect("finite");
            src[1234] = bad;
            f.fields[1] = make_field("momentum_source", &src);
            let back = decode_frame(&encode_frame(f), "test-run").expect("checksum-valid");
            let e = field_values(&back, "momentum_source").expect_err("non-finite");
            assert!(
                matches!(
                    e,
                    FrameError::NonFinite {
                        index: 1234,
                        step: 42,
                        ..
                    }
                ),
                "{e}"
            );
            assert!(e.to_string().contains("momentum_source"), "{e}");
            assert!(field_values(&back, "void_fraction").is_ok());
        }
    }

    #[test]
    fn a_field_whose_count_does_not_match_its_bytes_is_refused() {
        let mut f = sample();
        f.fields[0].count += 1;
        let e = decode_frame(&encode_frame(f), "test-run").expect_err("count");
        assert!(matches!(e, FrameError::Count { .. }), "{e}");
        assert!(e.to_string().contains("void_fraction"), "{e}");
    }
}
