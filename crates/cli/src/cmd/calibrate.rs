//! `safeswim calibrate`.

pub use safeswim_lab::cmd::calibrate::*;
