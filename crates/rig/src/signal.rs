//! Ctrl-C as a flag the control loop polls: the loop, not the signal handler, performs the
//! safe stop (holding the limb, torque off, logs flushed). `signal-hook` registers the handler,
//! which only stores to an atomic flag.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

static INTERRUPTED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

fn flag() -> &'static Arc<AtomicBool> {
    INTERRUPTED.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Installs the SIGINT (and SIGTERM) handler; afterwards [`interrupted`] turns true on Ctrl-C.
/// A second Ctrl-C while the flag is already set is ignored the same way: the loop stops at its
/// next step either way. Installing twice is harmless.
pub fn install() -> std::io::Result<()> {
    static INSTALLED: Mutex<bool> = Mutex::new(false);
    let mut installed = INSTALLED.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if !*installed {
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, Arc::clone(flag()))?;
        }
        *installed = true;
    }
    Ok(())
}

/// True once Ctrl-C (or SIGTERM) arrived.
pub fn interrupted() -> bool {
    flag().load(Ordering::SeqCst)
}

/// Raises the flag by hand (tests, or a GUI stop button).
pub fn request_stop() {
    flag().store(true, Ordering::SeqCst);
}

/// Lowers the flag.
pub fn clear() {
    flag().store(false, Ordering::SeqCst);
}
