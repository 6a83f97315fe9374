//! Runs that outsiders cannot join (docs/protocol.md §7): a per-run secret key, the
//! password Zenoh's user-password authentication checks when a session opens, and a MAC at
//! the end of every handshake, frame and control message. Keys are derived with HMAC-SHA256
//! (RFC 2104 / FIPS 180-4); the MAC is BLAKE3 in keyed mode (the BLAKE3 specification,
//! O'Connor, Aumasson, Neves & Wilcox-O'Hearn 2020, §2.6: a PRF and MAC under a 256-bit
//! key), since protocol 0.6: 6.7 GB/s here against 1.6 GB/s for HMAC-SHA256 with SHA-NI,
//! on 2–4 MB per exchange of the paper box.
//!
//! - The run key: 32 random bytes, written as 64 hex digits. The launcher makes one per run
//!   and hands it to its nodes in the environment (`PLUNGE_RUN_KEY`), never on the command
//!   line where `ps` shows it; a node started by hand reads it from `--key-file`.
//! - The Zenoh password: `hex(HMAC(key, "plunge zenoh usrpwd v1"))`, user `plunge`. A
//!   session that does not present it is refused before it sees any key expression.
//! - The MAC trailer: the last 34 bytes of a message are protobuf field 15 (bytes, length
//!   32; bytes `0x7a 0x20`) holding `BLAKE3-keyed(k, everything before the trailer)`. Handshakes use
//!   the run key; frames and control messages the session key
//!   `HMAC(key, "plunge session v1" ‖ dem nonce ‖ fluid nonce)`, so a message recorded in one
//!   session is refused in any other.
use hmac::{Hmac, Mac};
use sha2::Sha256;
use std::path::Path;

/// Environment variable the launcher passes the run key in.
pub const KEY_ENV: &str = "PLUNGE_RUN_KEY";

/// The Zenoh user name of every participant.
pub const ZENOH_USER: &str = "plunge";

/// Bytes of the MAC trailer: tag of field 15 (length-delimited), length 32, the MAC.
pub const TRAILER_LEN: usize = 34;

const TRAILER_TAG: [u8; 2] = [0x7a, 0x20];

/// A run's secret key.
#[derive(Clone, PartialEq, Eq)]
pub struct RunKey([u8; 32]);

impl std::fmt::Debug for RunKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RunKey(***)")
    }
}

fn hmac(key: &[u8], parts: &[&[u8]]) -> [u8; 32] {
    // HMAC accepts a key of any length; `new_from_slice` cannot fail for it.
    let mut m = <Hmac<Sha256> as Mac>::new_from_slice(key).unwrap_or_else(|_| unreachable!());
    for p in parts {
        m.update(p);
    }
    m.finalize().into_bytes().into()
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Fresh random bytes from the operating system.
pub fn random_bytes<const N: usize>() -> Result<[u8; N], String> {
    let mut b = [0u8; N];
    getrandom::getrandom(&mut b).map_err(|e| format!("no random bytes from the system: {e}"))?;
    Ok(b)
}

impl RunKey {
    /// A new random key.
    pub fn generate() -> Result<RunKey, String> {
        random_bytes().map(RunKey)
    }

    /// From 64 hex digits (surrounding whitespace ignored).
    pub fn from_hex(text: &str) -> Result<RunKey, String> {
        let t = text.trim();
        if t.len() != 64 || !t.bytes().all(|c| c.is_ascii_hexdigit()) {
            return Err(format!(
                "a run key is 64 hex digits (32 bytes); got {} characters",
                t.len()
            ));
        }
        let mut k = [0u8; 32];
        for (i, b) in k.iter_mut().enumerate() {
            *b = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).map_err(|e| e.to_string())?;
        }
        Ok(RunKey(k))
    }

    /// From a key file (64 hex digits).
    pub fn from_file(path: &Path) -> Result<RunKey, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("key file {}: {e}", path.display()))?;
        RunKey::from_hex(&text).map_err(|e| format!("key file {}: {e}", path.display()))
    }

    /// From [`KEY_ENV`] when it is set.
    pub fn from_env() -> Result<Option<RunKey>, String> {
        match std::env::var(KEY_ENV) {
            Ok(v) => RunKey::from_hex(&v)
                .map(Some)
                .map_err(|e| format!("{KEY_ENV}: {e}")),
            Err(_) => Ok(None),
        }
    }

    /// The 64 hex digits.
    pub fn to_hex(&self) -> String {
        hex(&self.0)
    }

    /// The password every participant presents to Zenoh's user-password authentication.
    pub fn zenoh_password(&self) -> String {
        hex(&hmac(&self.0, &[b"plunge zenoh usrpwd v1"]))
    }

    /// The key of one session's frames and control messages.
    pub fn session(&self, dem_nonce: &[u8], fluid_nonce: &[u8]) -> RunKey {
        RunKey(hmac(
            &self.0,
            &[b"plunge session v1", dem_nonce, fluid_nonce],
        ))
    }

    /// `message` with its MAC trailer appended.
    pub fn seal(&self, mut message: Vec<u8>) -> Vec<u8> {
        let mac = blake3::keyed_hash(&self.0, &message);
        message.extend_from_slice(&TRAILER_TAG);
        message.extend_from_slice(mac.as_bytes());
        message
    }

    /// The message without its trailer, when the trailer is there and its MAC is right
    /// (compared in constant time: `blake3::Hash`'s equality).
    pub fn open<'a>(&self, sealed: &'a [u8]) -> Result<&'a [u8], MacError> {
        let body = unsealed(sealed).ok_or(MacError::Missing)?;
        let mut mac = [0u8; 32];
        mac.copy_from_slice(&sealed[body.len() + 2..]);
        if blake3::keyed_hash(&self.0, body) == blake3::Hash::from_bytes(mac) {
            Ok(body)
        } else {
            Err(MacError::Wrong)
        }
    }
}

/// The message before its MAC trailer, or `None` when it has none.
pub fn unsealed(sealed: &[u8]) -> Option<&[u8]> {
    let n = sealed.len().checked_sub(TRAILER_LEN)?;
    (sealed[n..n + 2] == TRAILER_TAG).then_some(&sealed[..n])
}

/// Why a message's MAC did not check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum MacError {
    /// No trailer: the sender does not hold the run's key.
    #[error("it carries no MAC (its sender does not hold the run's key)")]
    Missing,
    /// A trailer whose MAC is not the one the key gives.
    #[error("its MAC is wrong (another key or session, or altered on the way)")]
    Wrong,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hmac_sha256_matches_rfc_4231_case_2() {
        // RFC 4231 §4.3: key "Jefe", data "what do ya want for nothing?".
        let mac = hmac(b"Jefe", &[b"what do ya want ", b"for nothing?"]);
        assert_eq!(
            hex(&mac),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
    }

    #[test]
    fn the_mac_is_blake3_keyed_mode_of_the_official_test_vectors() {
        // BLAKE3's test_vectors.json: key "whats the Elvish word for friend", input of
        // length 0 and 1 (bytes i mod 251), keyed_hash's first 32 bytes.
        let k = RunKey(*b"whats the Elvish word for friend");
        for (input, want) in [
            (
                &[][..],
                "92b2b75604ed3c761f9d6f62392c8a9227ad0ea3f09573e783f1498a4ed60d26",
            ),
            (
                &[0u8][..],
                "6d7878dfff2f485635d39013278ae14f1454b8c0a3a2d34bc1ab38228a80c95b",
            ),
        ] {
            let sealed = k.seal(input.to_vec());
            assert_eq!(hex(&sealed[input.len() + 2..]), want);
        }
    }

    #[test]
    fn a_sealed_message_opens_only_with_its_key_and_unaltered() {
        let k = RunKey::generate().expect("key");
        let other = RunKey::generate().expect("key");
        let msg = vec![8u8, 1, 18, 3, b'a', b'b', b'c'];
        let sealed = k.seal(msg.clone());
        assert_eq!(sealed.len(), msg.len() + TRAILER_LEN);
        assert_eq!(k.open(&sealed), Ok(&msg[..]));
        assert_eq!(other.open(&sealed), Err(MacError::Wrong));
        assert_eq!(k.open(&msg), Err(MacError::Missing));
        for i in 0..sealed.len() {
            let mut bad = sealed.clone();
            bad[i] ^= 1;
            assert!(k.open(&bad).is_err(), "a flipped bit at {i} passed");
        }
        // Sessions: another nonce, another key.
        assert_ne!(k.session(b"a", b"b"), k.session(b"a", b"c"));
        assert_eq!(RunKey::from_hex(&k.to_hex()), Ok(k.clone()));
        assert!(RunKey::from_hex("abc").is_err());
        assert_eq!(format!("{k:?}"), "RunKey(***)");
    }
}
