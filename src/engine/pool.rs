//! The run's thread pool, kept awake between parallel kernels.
//!
//! A rayon worker with nothing to do sleeps after a few microseconds, and
//! waking it takes this VM 20-40 us (measured: after 200 us idle, the
//! other thread's first task of a two-thread `par_iter` started 35 us
//! late; after 20 us, 18 us late). A step has several parallel kernels
//! with serial work between them, each lasting a fraction of a
//! millisecond, so the wake-ups added a tenth to two-thread steps. LAMMPS
//! on MPI ranks never sleeps either: its ranks poll.
//!
//! So while a run lasts, one worker runs the run and every other worker
//! polls the pool for work (`rayon::yield_now`), stealing each kernel's
//! tasks as soon as they are posted. Which thread runs which task is still
//! rayon's affair, so results do not change.

use rayon::{ThreadPool, Yield};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// Run `op` on one worker of `pool` while the others poll for its tasks;
/// returns what `op` returns. The pollers stop when `op` ends, however it
/// ends (an unwinding panic included).
pub fn run_with_pollers<R: Send>(pool: &ThreadPool, op: impl FnOnce() -> R + Send) -> R {
    if pool.current_num_threads() <= 1 {
        return pool.install(op);
    }
    let op = Mutex::new(Some(op));
    let done = AtomicBool::new(false);
    let mut results = pool.broadcast(|ctx| {
        if ctx.index() != 0 {
            poll_until(&done);
            return None;
        }
        let _stop = StopOnDrop(&done);
        let op = op.lock().ok()?.take()?;
        Some(op())
    });
    // Worker 0 returned Some; the pollers None.
    results.swap_remove(0).expect("worker 0 runs the op")
}

/// Sets the flag when dropped, so pollers stop even if the op panics.
struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Poll for tasks until `done`. Idle, the poller offers its core to any
/// other thread that is waiting for one (`sched_yield`, which returns at
/// once when none is): with more threads than free cores (two runs at
/// once on two cores), pure spinning took time from the threads doing the
/// work (two 2-thread runs at once: 1.24 s when sleeping, 2.33 s spinning).
fn poll_until(done: &AtomicBool) {
    while !done.load(Ordering::Acquire) {
        if rayon::yield_now() != Some(Yield::Executed) {
            std::thread::yield_now();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn op_result_and_parallel_work_come_back() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let (sum, threads) = run_with_pollers(&pool, || {
            let sum: u64 = (0..100_000u64).into_par_iter().map(|x| x * x).sum();
            (sum, rayon::current_num_threads())
        });
        assert_eq!(sum, (0..100_000u64).map(|x| x * x).sum::<u64>());
        assert_eq!(threads, 2);
    }

    #[test]
    fn pollers_stop_when_the_op_panics() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_with_pollers(&pool, || panic!("inside the run"))
        }));
        assert!(r.is_err());
        // The pool is still usable: its poller stopped.
        assert_eq!(run_with_pollers(&pool, || 7), 7);
    }
}
