//! `safeswim eval`.

pub use safeswim_lab::cmd::eval::*;
