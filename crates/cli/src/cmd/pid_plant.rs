//! `safeswim pid-plant`.

pub use safeswim_lab::cmd::pid_plant::*;
