//! placeholder
pub mod body;
pub mod error;
pub mod filter;
pub mod recording;
pub mod rng;
pub mod synth;
pub mod table;
pub mod analysis;
pub mod fit;
