//! `safeswim sim`.

pub use safeswim_lab::cmd::sim::*;
