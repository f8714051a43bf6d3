//! The server's tests over real HTTP on loopback, one binary with a module per area: the API
//! (`http_api`, `selection`, `limits`), its reference page and Quill Studio in headless
//! Chromium (`api_reference`, `studio`), the Zenoh side (`zenoh_bus`), the offline commands,
//! scale, PostgreSQL and crash recovery. `common` starts a server in process (its `Harness`).
#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

mod common;

mod api_reference;
mod crash;
mod http_api;
mod limits;
mod offline_commands;
mod postgres;
mod scale;
mod selection;
mod studio;
mod zenoh_bus;
