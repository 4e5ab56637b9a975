//! `safeswim rig`.

pub use safeswim_lab::cmd::rig::*;
