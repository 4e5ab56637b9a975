//! Helpers of the lab's integration tests.
#![allow(dead_code)]

pub mod events;
