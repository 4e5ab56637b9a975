//! `safeswim swim`.

pub use safeswim_lab::cmd::swim::*;
