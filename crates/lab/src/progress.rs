//! How a long stage tells its caller how far it is: the CLI draws a bar, Python calls back, a
//! test or a batch job stays silent.

/// Receives a stage's progress. Every method has a silent default, so a receiver implements
/// only what it shows. Stages call it from worker threads too, hence `Sync`.
pub trait Progress: Sync {
    /// A phase of `len` units begins (`len` may be 0 when unknown yet).
    fn start(&self, _len: u64) {}
    /// The phase's length is now `len`.
    fn set_length(&self, _len: u64) {}
    /// `n` more units are done.
    fn advance(&self, _n: u64) {}
    /// `pos` units are done in all.
    fn set_position(&self, _pos: u64) {}
    /// A short status line (the latest reward, the gait being run, …).
    fn message(&self, _msg: &str) {}
    /// The phase is over.
    fn finish(&self) {}
}

/// Shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}
