//! The coupling service (`plunge serve`, issue 18): a long-running process on one host that
//! takes run submissions over Zenoh, queues them within a core budget, starts our nodes
//! for the roles a scene needs (or leaves a role to an outside participant that joins with
//! the run's key), tracks each run's state in a store on disk, and answers `plunge submit`,
//! `plunge runs`, `plunge watch` and `plunge cancel` (docs/service.md).
//!
//! - [`api`]: the key expressions and the JSON requests and replies;
//! - [`store`]: run records, one `manifest.json` per run folder, written atomically;
//! - [`queue`]: which queued runs start now (first in, first out, within the budget);
//! - [`server`]: the service itself;
//! - [`client`]: the client side the CLI (and any program) uses;
//! - [`agent`]: `plunge agent`, our nodes started for the service on another host.
pub mod agent;
pub mod api;
pub mod cli;
pub mod client;
pub mod queue;
pub mod server;
pub mod store;
