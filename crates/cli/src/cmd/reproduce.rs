//! `safeswim reproduce`.

pub use safeswim_lab::cmd::reproduce::*;
