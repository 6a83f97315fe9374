//! Session binding (protocol 0.6, docs/protocol.md "Sessions"). A pairing of one DEM and
//! one fluid participant is a *session*; its id is made from the two handshakes' nonces,
//! so both sides know it once they hold each other's handshake and no other pairing has
//! it. Every frame and control message ends with it: field 14 of `FieldFrame` and
//! `Control`, `fixed64 session`, written as the message's last 9 bytes (tag `0x71`, then
//! the id little-endian), before the MAC trailer when the run has a key. Appending a field
//! to an encoded message is valid protobuf, so the encoders stay as they are and any
//! protobuf reader sees `session` as a field.
//!
//! Two pairs that share a run id and an endpoint (possible without run keys; with keys each
//! run's key keeps them apart) are told apart by it: a fluid participant ignores frames
//! and controls of another session, and a DEM participant that receives a frame of another
//! session leaves with "run id … in use twice".
use crate::hash::Fnv1a;

/// Bytes the trailer adds to a message.
pub const TRAILER_LEN: usize = 9;

/// Protobuf tag of field 14, wire type 1 (64-bit).
const TAG: u8 = (14 << 3) | 1;

/// "No session yet": controls sent before the handshake completed (a refusal) carry it.
pub const NONE: u64 = 0;

/// The session id of the DEM nonce `dem` and the fluid nonce `fluid`: FNV-1a 64 of
/// `"plunge session id v1" ‖ dem ‖ fluid`, never [`NONE`]. An identifier, not a secret: the
/// MAC of a keyed run authenticates.
pub fn session_id(dem: &[u8], fluid: &[u8]) -> u64 {
    let mut h = Fnv1a::default();
    h.eat(b"plunge session id v1");
    h.eat(dem);
    h.eat(fluid);
    match h.value() {
        NONE => 1,
        id => id,
    }
}

/// Append the trailer of session `id` to an encoded message.
pub fn append(bytes: &mut Vec<u8>, id: u64) {
    bytes.reserve(TRAILER_LEN);
    bytes.push(TAG);
    bytes.extend_from_slice(&id.to_le_bytes());
}

/// An encoded message split into its body and its session id, or `None` when it does not
/// end with a session trailer.
pub fn split(bytes: &[u8]) -> Option<(&[u8], u64)> {
    let n = bytes.len().checked_sub(TRAILER_LEN)?;
    if bytes[n] != TAG {
        return None;
    }
    let mut id = [0u8; 8];
    id.copy_from_slice(&bytes[n + 1..]);
    Some((&bytes[..n], u64::from_le_bytes(id)))
}

#[cfg(all(test, feature = "wire"))]
mod tests {
    use super::*;
    use crate::msg::Control;
    use prost::Message;

    #[test]
    fn the_trailer_is_field_14_of_the_message_and_splits_off_exactly() {
        let c = Control {
            kind: 3,
            run_id: "r1".into(),
            step: 7,
            reason: "finished".into(),
            ..Default::default()
        };
        let body = c.encode_to_vec();
        let mut bytes = body.clone();
        append(&mut bytes, 0x0123_4567_89ab_cdef);
        assert_eq!(bytes.len(), body.len() + TRAILER_LEN);
        // A protobuf reader sees the same message with `session` set.
        let back = Control::decode(&*bytes).expect("valid protobuf");
        assert_eq!(back.session, 0x0123_4567_89ab_cdef);
        assert_eq!(back.reason, "finished");
        let (b, id) = split(&bytes).expect("trailer");
        assert_eq!((b, id), (&body[..], 0x0123_4567_89ab_cdef));
        // No trailer: not taken for one.
        assert_eq!(split(&body[..3]), None);
        assert_eq!(split(&[]), None);
    }

    #[test]
    fn ids_differ_by_either_nonce_and_order_and_are_never_none() {
        let (a, b, f) = ([1u8; 16], [2u8; 16], [3u8; 16]);
        let ids = [
            session_id(&a, &f),
            session_id(&b, &f),
            session_id(&a, &b),
            session_id(&f, &a),
        ];
        for i in 0..ids.len() {
            assert_ne!(ids[i], NONE);
            for j in 0..i {
                assert_ne!(ids[i], ids[j], "{i} {j}");
            }
        }
        assert_eq!(session_id(&a, &f), session_id(&a, &f));
    }
}
