//! The run's thread pool, kept awake between parallel kernels.
//!
//! A rayon worker with nothing to do sleeps after a few microseconds, and
//! waking it takes this VM 20-40 us (measured: after 200 us idle, the
//! other thread's first task of a two-thread `par_iter` started 35 us
//! late; after 20 us, 18 us late). A step has two parallel passes with
//! serial work between them, each lasting a fraction of a millisecond, so
//! the wake-ups added up to a tenth to two-thread steps. LAMMPS on MPI
//! ranks never sleeps either: its ranks poll.
//!
//! So while a run lasts, the workers other than the run's own poll the
//! pool for work (`rayon::yield_now`), stealing each pass's tasks as soon
//! as they are posted. Which thread runs which task never changes results.
//!
//! Polling only pays on cores nothing else wants. An idle poller offers
//! its core to any waiting thread (`sched_yield`, which returns at once
//! when none is); when that takes long and more threads are runnable
//! than the pool has, something else needs the core (another run, a
//! background job), and the poller steps aside, leaving the worker to
//! rayon's sleep. The run re-arms pollers at most once a second, so they
//! come back when the core is free again.

use rayon::{ThreadPool, Yield};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A `sched_yield` this long means another thread had the core.
const CONTENDED: Duration = Duration::from_micros(500);

/// Contended yields within [`STRIKE_WINDOW`] that make a poller step
/// aside. One is not enough: this VM's own threads (page writeback,
/// memory monitoring) take a core for a millisecond or so a few times a
/// second, and stepping aside at the first one often left the run
/// without pollers; three strikes keep them, and still step aside beside
/// a busy loop or a second run.
const STRIKES: usize = 3;
const STRIKE_WINDOW: Duration = Duration::from_millis(50);

/// How often a run puts back pollers that stepped aside.
const REARM_EVERY: Duration = Duration::from_secs(1);

/// The pollers of one run: handed to the run, which calls
/// [`Pollers::keep`] between steps.
pub struct Pollers {
    shared: Arc<Shared>,
    /// The worker that runs the run (it never polls).
    home: usize,
    armed_at: Option<Instant>,
}

struct Shared {
    done: AtomicBool,
    polling: AtomicUsize,
    threads: usize,
}

impl Pollers {
    /// Start pollers on every other worker once all have stepped aside,
    /// at most once per [`REARM_EVERY`].
    pub fn keep(&mut self) {
        let want = self.shared.threads - 1;
        if want == 0 || self.shared.polling.load(Ordering::Acquire) != 0 {
            return;
        }
        if self.armed_at.is_some_and(|t| t.elapsed() < REARM_EVERY) {
            return;
        }
        self.armed_at = Some(Instant::now());
        let (shared, home) = (Arc::clone(&self.shared), self.home);
        shared.polling.store(want, Ordering::Release);
        rayon::spawn_broadcast(move |ctx| {
            if ctx.index() != home {
                poll(&shared);
            }
        });
    }
}

impl Drop for Pollers {
    fn drop(&mut self) {
        self.shared.done.store(true, Ordering::Release);
    }
}

/// Poll for tasks until the run is done or another thread wants the core.
fn poll(shared: &Shared) {
    // Contended yields: how many in a row, and since when.
    let (mut strikes, mut since) = (0, Instant::now());
    while !shared.done.load(Ordering::Acquire) {
        if rayon::yield_now() == Some(Yield::Executed) {
            continue;
        }
        let t = Instant::now();
        std::thread::yield_now();
        // (A long yield alone may be this VM's host pausing the core.)
        if t.elapsed() >= CONTENDED && others_want_cores(shared.threads) {
            if strikes == 0 || since.elapsed() > STRIKE_WINDOW {
                (strikes, since) = (0, Instant::now());
            }
            strikes += 1;
            if strikes >= STRIKES {
                break;
            }
        }
    }
    shared.polling.fetch_sub(1, Ordering::AcqRel);
}

/// Whether more threads are runnable than the pool has: the kernel's
/// count of runnable threads (the fourth field of /proc/loadavg, "2/150").
/// Where it cannot be read, assume so. (Read into a buffer on the stack:
/// a run's steps allocate nothing.)
fn others_want_cores(threads: usize) -> bool {
    use std::io::Read;
    let mut buf = [0u8; 128];
    let len = std::fs::File::open("/proc/loadavg")
        .and_then(|mut f| f.read(&mut buf))
        .unwrap_or(0);
    let runnable = std::str::from_utf8(&buf[..len]).ok().and_then(|s| {
        let field = s.split_whitespace().nth(3)?;
        field.split('/').next()?.parse::<usize>().ok()
    });
    runnable.is_none_or(|r| r > threads)
}

/// Run `op` on a worker of `pool`, with pollers on the others (`op`
/// keeps them with [`Pollers::keep`]); returns what `op` returns. The
/// pollers stop when `op` ends, however it ends (a panic included).
pub fn run_with_pollers<R: Send>(
    pool: &ThreadPool,
    op: impl FnOnce(&mut Pollers) -> R + Send,
) -> R {
    let threads = pool.current_num_threads();
    pool.install(move || {
        let mut pollers = Pollers {
            shared: Arc::new(Shared {
                done: AtomicBool::new(false),
                polling: AtomicUsize::new(0),
                threads,
            }),
            home: rayon::current_thread_index().unwrap_or(0),
            armed_at: None,
        };
        pollers.keep();
        op(&mut pollers)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    fn two_threads() -> ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
    }

    #[test]
    fn op_result_and_parallel_work_come_back() {
        let pool = two_threads();
        let (sum, threads) = run_with_pollers(&pool, |p| {
            p.keep();
            let sum: u64 = (0..100_000u64).into_par_iter().map(|x| x * x).sum();
            (sum, rayon::current_num_threads())
        });
        assert_eq!(sum, (0..100_000u64).map(|x| x * x).sum::<u64>());
        assert_eq!(threads, 2);
    }

    #[test]
    fn pollers_stop_with_the_run() {
        let pool = two_threads();
        let shared = run_with_pollers(&pool, |p| {
            assert_eq!(p.shared.polling.load(Ordering::Acquire), 1);
            let n: u64 = (0..1000u64).into_par_iter().sum();
            assert_eq!(n, 499_500);
            Arc::clone(&p.shared)
        });
        let t = Instant::now();
        while shared.polling.load(Ordering::Acquire) != 0 && t.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(shared.done.load(Ordering::Acquire));
        assert_eq!(shared.polling.load(Ordering::Acquire), 0);
    }

    #[test]
    fn pollers_stop_when_the_op_panics() {
        let pool = two_threads();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_with_pollers(&pool, |_| panic!("inside the run"))
        }));
        assert!(r.is_err());
        // The pool is still usable: its poller stopped.
        assert_eq!(run_with_pollers(&pool, |_| 7), 7);
    }
}
