//! The wire contract between the Plunge nodes.
//!
//! Today this crate holds only the protocol version; the protobuf messages, the Zenoh
//! key-expression layout and the frame codec arrive with the coupling work (issue 4, see
//! `docs/protocol.md` once it exists). Nothing here is used on a network path yet.

/// Version of the exchange protocol. Nodes refuse a peer with a different major version.
pub const PROTOCOL_VERSION: (u32, u32) = (0, 1);

#[cfg(test)]
mod tests {
    #[test]
    fn version_is_pre_release() {
        assert_eq!(
            super::PROTOCOL_VERSION.0,
            0,
            "the contract is not frozen yet"
        );
    }
}
