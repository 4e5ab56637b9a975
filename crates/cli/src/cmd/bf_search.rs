//! `safeswim bf-search`.

pub use safeswim_lab::cmd::bf_search::*;
