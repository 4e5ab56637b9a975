//! `safeswim train`.

pub use safeswim_lab::cmd::train::*;
