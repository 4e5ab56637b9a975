//! `safeswim animate`.

pub use safeswim_lab::cmd::animate::*;
