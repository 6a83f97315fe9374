//! Zenoh key-expression layout. Every key starts with `plunge/<run_id>/`, so two runs on
//! one machine never see each other's traffic:
//!
//! ```text
//! plunge/<run_id>/<role>/handshake     Handshake
//! plunge/<run_id>/<role>/frame         FieldFrame (one per coupling step)
//! plunge/<run_id>/<role>/control       Control
//! plunge/<run_id>/<role>/alive         liveliness token
//! ```
//!
//! `<role>` is `dem`, `fluid` or `launcher`. A run id is 1–64 characters of `[A-Za-z0-9_-]`
//! (no `/`, `*`, `$`, `?` or `#`, which Zenoh key expressions reserve).

/// What a key carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    /// The handshake (hello and its answer).
    Handshake,
    /// Field frames.
    Frame,
    /// STOP and ERROR.
    Control,
    /// Liveliness tokens.
    Alive,
}

impl Topic {
    fn name(self) -> &'static str {
        match self {
            Topic::Handshake => "handshake",
            Topic::Frame => "frame",
            Topic::Control => "control",
            Topic::Alive => "alive",
        }
    }
}

/// Check a run id; the error says which character is not allowed.
pub fn validate_run_id(run_id: &str) -> Result<(), String> {
    if run_id.is_empty() || run_id.len() > 64 {
        return Err(format!(
            "run id must have 1 to 64 characters, has {}",
            run_id.len()
        ));
    }
    if let Some(c) = run_id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
    {
        return Err(format!(
            "run id {run_id:?} contains {c:?}; allowed: A-Z a-z 0-9 _ -"
        ));
    }
    Ok(())
}

/// The key of `topic` published by `role` in run `run_id`.
pub fn key(run_id: &str, role: &str, topic: Topic) -> String {
    format!("plunge/{run_id}/{role}/{}", topic.name())
}

/// The key expression matching every key of one run.
pub fn run_wildcard(run_id: &str) -> String {
    format!("plunge/{run_id}/**")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_namespaced_by_run_and_role() {
        assert_eq!(key("r1", "dem", Topic::Frame), "plunge/r1/dem/frame");
        assert_eq!(key("r1", "fluid", Topic::Alive), "plunge/r1/fluid/alive");
        assert_ne!(
            key("r1", "dem", Topic::Frame),
            key("r2", "dem", Topic::Frame)
        );
        assert_eq!(run_wildcard("r1"), "plunge/r1/**");
    }

    #[test]
    fn run_ids_with_reserved_characters_are_refused() {
        assert!(validate_run_id("dump-2026_12_13").is_ok());
        let e = validate_run_id("a/b").expect_err("slash");
        assert!(e.contains("'/'"), "{e}");
        assert!(validate_run_id("x*").is_err());
        assert!(validate_run_id("").is_err());
        assert!(validate_run_id(&"a".repeat(65)).is_err());
    }
}
