//! The wire contract between the Plunge nodes: protobuf messages (`proto/plunge.proto`,
//! compiled by protox at build time, no system `protoc`), the Zenoh key-expression layout,
//! and the frame codec with its checks (protocol version, run id, element counts, checksum).
//!
//! This crate holds no physics. The Zenoh session and the coupling loop come with the
//! coupling work (issue 4); `docs/protocol.md` will describe the sequence.

pub mod frame;
pub mod keys;

/// Generated message types (package `plunge.v0`).
pub mod msg {
    include!(concat!(env!("OUT_DIR"), "/plunge.v0.rs"));
}

/// Version of the exchange protocol: a peer with another major version is refused.
pub const PROTOCOL_VERSION: (u32, u32) = (0, 1);

pub use frame::{decode_frame, encode_frame, field_values, make_field, FrameError};
