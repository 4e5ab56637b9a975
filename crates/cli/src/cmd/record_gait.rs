//! `safeswim record-gait`.

pub use safeswim_lab::cmd::record_gait::*;
