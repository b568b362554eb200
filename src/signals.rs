//! SIGINT and SIGTERM (what Slurm sends before it kills a job) end a run
//! at the end of a step instead of killing the process: the run stops
//! cleanly, its dumps and log keep every finished frame and row, and the
//! process exits with 128 + the signal (130, 143), as a shell reports a
//! process the signal ended. A second signal ends the process at once,
//! unless it comes within a second of the first: that is the same request
//! delivered twice (a terminal signals its whole foreground group, a
//! scheduler every process of a job, and a parent forwards it too).

use std::sync::atomic::{AtomicI32, AtomicI64, Ordering};

pub const SIGINT: i32 = 2;
pub const SIGTERM: i32 = 15;

/// The first signal received, 0 for none.
static RECEIVED: AtomicI32 = AtomicI32::new(0);
/// When it came (monotonic clock, ms; 0 until recorded).
static FIRST_AT: AtomicI64 = AtomicI64::new(0);
/// A repeat this soon after the first signal is a duplicate.
const REPEAT_MS: i64 = 1000;
#[cfg(unix)]
mod os {
    use std::os::raw::{c_int, c_long};
    #[repr(C)]
    pub struct Timespec {
        pub tv_sec: c_long,
        pub tv_nsec: c_long,
    }
    pub const CLOCK_MONOTONIC: c_int = 1;
    extern "C" {
        pub fn signal(signum: c_int, handler: extern "C" fn(c_int)) -> usize;
        pub fn _exit(status: c_int) -> !;
        pub fn kill(pid: c_int, sig: c_int) -> c_int;
        pub fn clock_gettime(clock: c_int, tp: *mut Timespec) -> c_int;
    }
}

/// The monotonic clock in ms (async-signal-safe).
#[cfg(unix)]
// c_long is 32 bits on some targets.
#[allow(clippy::unnecessary_cast)]
fn now_ms() -> i64 {
    let mut t = os::Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the struct it is given; it is
    // async-signal-safe.
    unsafe { os::clock_gettime(os::CLOCK_MONOTONIC, &mut t) };
    t.tv_sec as i64 * 1000 + t.tv_nsec as i64 / 1_000_000 + 1
}

/// Only async-signal-safe work: atomics, the clock, and `_exit` on a
/// second signal that is not a duplicate of the first.
#[cfg(unix)]
extern "C" fn on_signal(sig: std::os::raw::c_int) {
    let now = now_ms();
    if RECEIVED.swap(sig, Ordering::SeqCst) == 0 {
        FIRST_AT.store(now, Ordering::SeqCst);
        return;
    }
    let first = FIRST_AT.load(Ordering::SeqCst);
    // 0: the first signal's handler is still running (a nested delivery).
    if first == 0 || now - first < REPEAT_MS {
        return;
    }
    // SAFETY: `_exit` is async-signal-safe; it ends the process
    // without running anything of this one's.
    unsafe { os::_exit(128 + sig) }
}

/// Send `sig` to process `pid` (a child asked to stop as this process was).
pub fn send(pid: u32, sig: i32) {
    #[cfg(unix)]
    // SAFETY: kill only sends a signal.
    unsafe {
        os::kill(pid as i32, sig);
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
