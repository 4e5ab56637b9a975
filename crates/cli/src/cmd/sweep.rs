//! `safeswim sweep`.

pub use safeswim_lab::cmd::sweep::*;
