#![warn(missing_docs)]
//! The wire contract between the Plunge nodes: protobuf messages (`proto/plunge.proto`,
//! compiled by protox at build time, no system `protoc`), the Zenoh key-expression layout,
//! and the frame codec with its checks (protocol version, run id, element counts, checksum).
//!
//! The field sets, the ledger and the grid (`fields`) are plain Rust and build alone. The
//! `wire` feature adds the protobuf messages, the frame codec and `codec` (field sets to and
//! from frames); prost comes in only with it. With the `transport` feature (on by default,
//! implies `wire`) it also holds the one Zenoh session builder
//! and the lock-step [`transport::Link`] every participant uses. This crate holds no
//! physics; `docs/protocol.md` describes the sequence.

#[cfg(feature = "wire")]
pub mod auth;
pub mod checkpoint;
#[cfg(feature = "transport")]
pub mod cli;
#[cfg(feature = "wire")]
pub mod codec;
pub mod fields;
#[cfg(feature = "wire")]
pub mod frame;
pub mod hash;
pub mod keys;
#[cfg(feature = "transport")]
pub mod observe;
#[cfg(feature = "transport")]
pub mod peer;
#[cfg(feature = "transport")]
pub mod record;
#[cfg(feature = "transport")]
pub mod router;
pub mod series;
pub mod session;
#[cfg(feature = "transport")]
pub mod transport;

/// Generated message types (package `plunge.v0`; the `wire` feature).
#[cfg(feature = "wire")]
pub mod msg {
    include!(concat!(env!("OUT_DIR"), "/plunge.v0.rs"));
}

/// Version of the exchange protocol: a peer with another major version is refused.
pub const PROTOCOL_VERSION: (u32, u32) = (0, 7);

pub use fields::{
    grid_hash, FluidFields, GridDims, GridSpec, LedgerValues, ParticleFields, BOUNDARY_KINDS,
    CAPABILITIES,
};
#[cfg(feature = "wire")]
pub use frame::{
    checked_values, decode_frame, encode_frame, encode_frame_of, field_values, make_field,
    FrameError,
};
