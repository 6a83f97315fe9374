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
    checked_values(frame, name, None)
}

/// [`field_values`], also refusing a value outside `[lo, hi]` when `bounds` are given (after
/// any non-finite value: a field holding both is refused for the NaN, at its first index).
///
/// One copy out of the frame and two reads of the copy: the values are not zeroed first,
/// finiteness is tested on the bits (no floating-point compare sees a NaN), then the range;
/// only a field that fails is searched for the index the error names.
pub fn checked_values(
    frame: &FieldFrame,
    name: &str,
    bounds: Option<(f64, f64)>,
) -> Result<Vec<f64>, FrameError> {
    let f = frame
        .fields
        .iter()
        .find(|f| f.name == name)
        .ok_or_else(|| FrameError::MissingField(name.to_string()))?;
    check_count(f)?;
    let mut v: Vec<f64> = Vec::with_capacity(f.data.len() / 8);
    v.extend(f.data.chunks_exact(8).map(|c| {
        let mut b = [0u8; 8];
        b.copy_from_slice(c);
        f64::from_le_bytes(b)
    }));
    // Finite first, by the bits: a compare with a NaN would raise the invalid-operation
    // flag, which a host with floating-point traps on (OpenFOAM, `-ffpe-trap`) takes as
    // SIGFPE. Folded without early exit, so that it vectorises.
    let finite = |x: &f64| (x.to_bits() & !(1u64 << 63)) < f64::INFINITY.to_bits();
    if !v.iter().fold(true, |ok, x| ok & finite(x)) {
        let index = v.iter().position(|x| !finite(x)).unwrap_or_default();
        return Err(FrameError::NonFinite {
            name: name.to_string(),
            step: frame.step,
            index,
            value: v[index],
        });
    }
    // Then the range, on finite values only (no compare can raise a flag).
    if let Some((lo, hi)) = bounds {
        if v.iter().fold(false, |bad, &x| bad | !(lo <= x && x <= hi)) {
            let index = v
                .iter()
                .position(|x| !(lo..=hi).contains(x))
                .unwrap_or_default();
            return Err(FrameError::OutOfRange {
                name: name.to_string(),
                step: frame.step,
                index,
                value: v[index],
                lo,
                hi,
            });
        }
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
    let mut h = FrameHash::head(frame);
    for f in &frame.fields {
        h.field_head(&f.name, f.count);
        let words = f.data.chunks_exact(8);
        let tail = words.remainder();
        for w in words {
            let mut b = [0u8; 8];
            b.copy_from_slice(w);
            h.word(u64::from_le_bytes(b));
        }
        h.bytes(tail);
    }
    h.0
}

/// The running FNV-1a 64 of a frame ([`checksum`]'s order), so that a frame can be hashed
/// from its values before it is packed ([`encode_frame_of`]).
struct FrameHash(u64);

impl FrameHash {
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    /// The hash of the header and the ledger (the fields are hashed after them).
    fn head(frame: &FieldFrame) -> Self {
        let mut h = FrameHash(0xcbf2_9ce4_8422_2325);
        h.bytes(&frame.protocol_major.to_le_bytes());
        h.bytes(frame.run_id.as_bytes());
        h.word(frame.step);
        h.word(frame.time.to_bits());
        h.word(frame.dt.to_bits());
        h.word(frame.grid_id);
        if let Some(l) = &frame.ledger {
            for v in [&l.drag_on_particles, &l.source_to_fluid] {
                h.word(v.len() as u64);
                for x in v {
                    h.word(x.to_bits());
                }
            }
            h.word(l.particle_volume.to_bits());
            h.word(l.solid_volume_from_eps.to_bits());
            // Protocol 0.7: only when sent, so a ledger without it hashes as in 0.6.
            if !l.drag_magnitude.is_empty() {
                h.word(l.drag_magnitude.len() as u64);
                for x in &l.drag_magnitude {
                    h.word(x.to_bits());
                }
            }
        }
        h
    }

    #[inline(always)]
    fn bytes(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }

    #[inline(always)]
    fn word(&mut self, w: u64) {
        self.0 ^= w;
        self.0 = self.0.wrapping_mul(Self::PRIME);
    }

    /// A field's name and count, before its data.
    fn field_head(&mut self, name: &str, count: u64) {
        self.bytes(name.as_bytes());
        self.bytes(&count.to_le_bytes());
    }

    /// A field's values as little-endian words (a float's word is its bits).
    fn values(&mut self, values: &[f64]) {
        for x in values {
            self.word(x.to_bits());
        }
    }
}

/// Bytes a sender appends to an encoded frame: the session trailer and the MAC trailer.
pub const TRAILERS_LEN: usize = crate::session::TRAILER_LEN + crate::auth::TRAILER_LEN;

/// Fill in the protocol version and checksum and encode, into a buffer with room for the
/// trailers ([`TRAILERS_LEN`]), so that appending them does not copy the frame again.
pub fn encode_frame(mut frame: FieldFrame) -> Vec<u8> {
    frame.protocol_major = PROTOCOL_VERSION.0;
    frame.checksum = checksum(&frame);
    let mut buf = Vec::with_capacity(frame.encoded_len() + TRAILERS_LEN);
    frame.encode_raw(&mut buf);
    buf
}

/// [`encode_frame`] of `head` (a frame without fields) with the fields `fields`, packed
/// straight from the values: the same bytes, without first copying every field into a
/// [`Field`] (one read of each field for the checksum, one copy into the message).
///
/// Protobuf writes a message's fields in tag order, so the message is `head`'s fields 1–6,
/// then each field as field 7 (a length-delimited `Field`: its name, count and data, each
/// left out when empty or zero as prost does), then the ledger (8) and the checksum (9).
pub fn encode_frame_of(mut head: FieldFrame, fields: &[(&str, &[f64])]) -> Vec<u8> {
    use prost::encoding::{encode_key, encode_varint, encoded_len_varint, key_len, WireType};
    debug_assert!(head.fields.is_empty(), "the fields come as values");
    head.protocol_major = PROTOCOL_VERSION.0;
    let mut h = FrameHash::head(&head);
    for (name, values) in fields {
        h.field_head(name, values.len() as u64);
        h.values(values);
    }
    let ledger = head.ledger.take();
    head.checksum = 0;
    let field_len = |name: &str, n: usize| {
        let mut len = 0;
        if !name.is_empty() {
            len += key_len(1) + encoded_len_varint(name.len() as u64) + name.len();
        }
        if n > 0 {
            len += key_len(2) + encoded_len_varint(n as u64);
            len += key_len(3) + encoded_len_varint(8 * n as u64) + 8 * n;
        }
        len
    };
    let body: usize = fields
        .iter()
        .map(|(name, v)| {
            let len = field_len(name, v.len());
            key_len(7) + encoded_len_varint(len as u64) + len
        })
        .sum();
    let rest = ledger
        .as_ref()
        .map_or(0, |l| prost::encoding::message::encoded_len(8, l))
        + prost::encoding::fixed64::encoded_len(9, &h.0);
    let mut buf = Vec::with_capacity(head.encoded_len() + body + rest + TRAILERS_LEN);
    head.encode_raw(&mut buf);
    for (name, values) in fields {
        let n = values.len();
        encode_key(7, WireType::LengthDelimited, &mut buf);
        encode_varint(field_len(name, n) as u64, &mut buf);
        if !name.is_empty() {
            encode_key(1, WireType::LengthDelimited, &mut buf);
            encode_varint(name.len() as u64, &mut buf);
            buf.extend_from_slice(name.as_bytes());
        }
        if n > 0 {
            encode_key(2, WireType::Varint, &mut buf);
            encode_varint(n as u64, &mut buf);
            encode_key(3, WireType::LengthDelimited, &mut buf);
            encode_varint(8 * n as u64, &mut buf);
            if cfg!(target_endian = "little") {
                buf.extend_from_slice(bytemuck::cast_slice::<f64, u8>(values));
            } else {
                for x in *values {
                    buf.extend_from_slice(&x.to_le_bytes());
                }
            }
        }
    }
    if let Some(l) = &ledger {
        prost::encoding::message::encode(8, l, &mut buf);
    }
    if h.0 != 0 {
        prost::encoding::fixed64::encode(9, &h.0, &mut buf);
    }
    buf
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

    /// The direct packer writes the very bytes prost writes for the same frame built from
    /// `Field`s: with and without a ledger, with an empty field and a field without a name,
    /// and with no field at all.
    #[test]
    fn packing_from_the_values_gives_the_bytes_of_the_prost_message() {
        let eps: Vec<f64> = (0..1000).map(|i| 0.4 + 0.6 * (i as f64 / 999.0)).collect();
        let src: Vec<f64> = (0..300).map(|i| (i as f64).sin() * -1e-3).collect();
        let none: Vec<f64> = Vec::new();
        let sets: [&[(&str, &[f64])]; 4] = [
            &[("void_fraction", &eps), ("momentum_source", &src)],
            &[("void_fraction", &eps), ("empty", &none), ("", &src)],
            &[("velocity_x", &src)],
            &[],
        ];
        for fields in sets {
            for ledger in [sample().ledger, None] {
                let head = FieldFrame {
                    run_id: "test-run".into(),
                    step: 42,
                    time: 0.125,
                    dt: 1e-3,
                    grid_id: 7,
                    ledger: ledger.clone(),
                    ..Default::default()
                };
                let built = FieldFrame {
                    fields: fields.iter().map(|(n, v)| make_field(n, v)).collect(),
                    ..head.clone()
                };
                let packed = encode_frame_of(head, fields);
                assert_eq!(packed, encode_frame(built), "{} fields", fields.len());
                assert!(packed.capacity() >= packed.len() + TRAILERS_LEN);
                let back = decode_frame(&packed, "test-run").expect("valid");
                assert_eq!(back.fields.len(), fields.len());
            }
        }
    }

    /// The one-pass check names the first NaN even when an out-of-range value precedes it,
    /// then the first value out of range, as the field-by-field checks did.
    #[test]
    fn checked_values_refuse_a_nan_before_a_value_out_of_range() {
        let frame = |v: &[f64]| FieldFrame {
            step: 3,
            fields: vec![make_field("f", v)],
            ..Default::default()
        };
        let good = [0.1, 0.5, 1.0];
        let values = checked_values(&frame(&good), "f", Some((0.0, 1.0))).expect("in range");
        assert_eq!(values, good);
        match checked_values(&frame(&[0.5, 2.0, f64::NAN]), "f", Some((0.0, 1.0))) {
            Err(FrameError::NonFinite { index: 2, .. }) => {}
            other => panic!("{other:?}"),
        }
        match checked_values(&frame(&[0.5, 0.7, -0.1, 2.0]), "f", Some((0.0, 1.0))) {
            Err(FrameError::OutOfRange { index: 2, .. }) => {}
            other => panic!("{other:?}"),
        }
        match checked_values(&frame(&[1e300, f64::INFINITY]), "f", None) {
            Err(FrameError::NonFinite { index: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
        assert!(checked_values(&frame(&[f64::MAX, f64::MIN]), "f", None).is_ok());
    }

    /// A host with floating-point traps on (OpenFOAM's FOAM_SIGFPE, gfortran's
    /// `-ffpe-trap=invalid`) takes a NaN in a field as a refused frame, not as SIGFPE: the
    /// checks never compare a NaN. (The fused finite-and-range compare of session 23 trapped
    /// here: plungeFoam died in the conformance case `frame.non-finite`.)
    #[cfg(all(target_os = "linux", target_env = "gnu", target_arch = "x86_64"))]
    #[test]
    fn a_nan_is_refused_with_floating_point_traps_on() {
        extern "C" {
            fn feenableexcept(excepts: i32) -> i32;
            fn fedisableexcept(excepts: i32) -> i32;
        }
        const FE_INVALID: i32 = 1;
        let mut values = vec![0.5f64; 4096];
        values[3000] = f64::NAN;
        let frame = FieldFrame {
            step: 9,
            fields: vec![make_field("void_fraction", &values)],
            ..Default::default()
        };
        // SAFETY: glibc's fenv calls change this thread's MXCSR trap mask only; it is
        // restored before the assertions.
        unsafe { feenableexcept(FE_INVALID) };
        let got = checked_values(&frame, "void_fraction", Some((0.0, 1.0)));
        unsafe { fedisableexcept(FE_INVALID) };
        match got {
            Err(FrameError::NonFinite {
                index: 3000,
                step: 9,
                ..
            }) => {}
            other => panic!("{other:?}"),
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
