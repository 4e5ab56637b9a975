//! `safeswim robustness`.

pub use safeswim_lab::cmd::robustness::*;
