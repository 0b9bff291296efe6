//! `pushoff-tests`: multi-process integration tests (pub/sub, queries, faults) once the server
//! and agents exist. Today it holds the cross-crate check that a library written by the human
//! side is read back by the wire contract (see `tests/pipeline.rs`).
#![deny(missing_docs)]
