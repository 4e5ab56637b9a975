//! `safeswim imitate`.

pub use safeswim_lab::cmd::imitate::*;
