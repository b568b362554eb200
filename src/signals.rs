//! SIGINT and SIGTERM (what Slurm sends before it kills a job) end a run
//! at the end of a step instead of killing the process: the run stops
//! cleanly, its dumps and log keep every finished frame and row, and the
//! process exits with 128 + the signal (130, 143), as a shell reports a
//! process the signal ended. A second signal ends the process at once.

use std::sync::atomic::{AtomicI32, Ordering};

pub const SIGINT: i32 = 2;
pub const SIGTERM: i32 = 15;

/// The first signal received, 0 for none.
static RECEIVED: AtomicI32 = AtomicI32::new(0);

#[cfg(unix)]
mod os {
    use std::os::raw::c_int;
    extern "C" {
        pub fn signal(signum: c_int, handler: extern "C" fn(c_int)) -> usize;
        pub fn _exit(status: c_int) -> !;
    }
}

/// Only async-signal-safe work: an atomic swap, and `_exit` on the second.
#[cfg(unix)]
extern "C" fn on_signal(sig: std::os::raw::c_int) {
    if RECEIVED.swap(sig, Ordering::SeqCst) != 0 {
        // SAFETY: `_exit` is async-signal-safe; it ends the process
        // without running anything of this one's.
        unsafe { os::_exit(128 + sig) }
    }
}

/// Catch SIGINT and SIGTERM from now on.
pub fn install() {
    #[cfg(unix)]
    for sig in [SIGINT, SIGTERM] {
        // SAFETY: the handler only touches an atomic and calls `_exit`.
        unsafe {
            os::signal(sig, on_signal);
        }
    }
}

/// The signal that asked the run to stop, if one has.
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// The signal's name, as messages give it.
pub fn name(sig: i32) -> &'static str {
    match sig {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
