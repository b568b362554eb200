//! Running one pass's chunks on the thread pool so that each thread works
//! on one contiguous run of them, and the threads finish together.
//!
//! A chunk's pair forces read the positions and velocities of the atoms
//! next to it, in the chunks on either side; the sweep writes them. When
//! neighbouring chunks run on different cores, those cache lines travel
//! between the cores every step: a two-thread pass that placed chunks by
//! their cost ran each chunk slower than one thread ran it. So the chunks are claimed from the two ends of
//! the list, one thread at each end, until the two meet: each thread runs
//! one contiguous run of chunks (one border between cores, wherever the
//! work balances), the same run in both passes of a step but for the
//! chunks at the meeting point, and neither waits for the other longer
//! than a chunk at the end. With more threads the chunks are cut into
//! segments, two threads to each, and a thread whose segment is done helps
//! the others.
//!
//! Only which thread runs a chunk depends on timing; each chunk's result is
//! its own work alone, returned in chunk order, so results do not depend on
//! the schedule or the thread count.

use super::reuse::Reused;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// What one call site's passes keep from step to step (the jobs' and the
/// results' slots, the segments' ends), so that a pass allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct PassMemory {
    slots: Reused,
    done: Reused,
    ends: Reused,
}

/// Runs `work` on every job of `jobs` (which it empties) on the current
/// rayon pool, each thread taking jobs from its end of its segment (see the
/// module's notes), and puts the results in `results` in job order.
pub fn from_both_ends<J: Send, R: Send>(
    jobs: &mut Vec<J>,
    results: &mut Vec<R>,
    memory: &mut PassMemory,
    work: impl Fn(J) -> R + Sync,
) {
    results.clear();
    let n = jobs.len();
    let threads = rayon::current_num_threads().max(1);
    if threads == 1 || n < 2 {
        results.extend(jobs.drain(..).map(work));
        return;
    }
    let segments = threads.div_ceil(2);
    // Each segment's unclaimed range [front, back).
    let mut ends: Vec<Mutex<(usize, usize)>> = memory.ends.take();
    ends.extend((0..segments).map(|s| Mutex::new((s * n / segments, (s + 1) * n / segments))));
    let claim = |s: usize, front: bool| {
        let mut e = ends[s].lock().ok()?;
        (e.0 < e.1).then(|| {
            if front {
                e.0 += 1;
                e.0 - 1
            } else {
                e.1 -= 1;
                e.1
            }
        })
    };
    let pass = Pass::new(jobs, memory);
    // Each loop serves whichever thread runs it: thread t works segment
    // t / 2 from its front (even t) or back (odd t), then the others'.
    claiming_loops(n, || {
        let me = rayon::current_thread_index().unwrap_or(0) % threads;
        let (mine, front) = (me / 2, me.is_multiple_of(2));
        while let Some(c) = claim(mine, front).or_else(|| {
            (1..segments)
                .map(|d| (mine + d) % segments)
                .find_map(|s| claim(s, front))
        }) {
            pass.run(c, &work);
        }
    });
    pass.results(results, memory);
    memory.ends.put(ends);
}

/// Run `claim_jobs` once per thread of the pool (at most once per job), as
/// rayon tasks: a thread that starts late finds the remaining jobs, or
/// none. Not a broadcast, which would wait for every thread: with more
/// threads than free cores (two runs at once) a pass would wait for a
/// thread the system has not scheduled.
fn claiming_loops(jobs: usize, claim_jobs: impl Fn() + Sync) {
    use rayon::prelude::*;
    let running = AtomicUsize::new(0);
    (0..rayon::current_num_threads().min(jobs))
        .into_par_iter()
        .with_max_len(1)
        .for_each(|_| {
            {
                let _loop = Running::start(&running);
                claim_jobs();
            }
            wait_for_running(&running);
        });
}

/// One claiming loop counted as running until it ends, however it ends (a
/// job that panics included, so that no other loop waits for it forever).
struct Running<'a>(&'a AtomicUsize);

impl<'a> Running<'a> {
    fn start(count: &'a AtomicUsize) -> Self {
        count.fetch_add(1, Ordering::AcqRel);
        Running(count)
    }
}

impl Drop for Running<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::AcqRel);
    }
}

/// Wait for the loops still running their last job here, not in rayon's
/// join: a thread waiting there sleeps after a few dozen microseconds,
/// and in a fifth of the passes (A.1's discharge at 2.4 million steps, two
/// threads) waking it at the pass's end took some 70 us. Spins, offering
/// the core now and then to any other thread that wants it.
fn wait_for_running(running: &AtomicUsize) {
    let mut spins = 0u32;
    while running.load(Ordering::Acquire) != 0 {
        spins = spins.wrapping_add(1);
        if spins.is_multiple_of(64) {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// One pass's jobs, each taken once, and their results as they come.
struct Pass<J, R> {
    slots: Vec<Mutex<Option<J>>>,
    done: Vec<Mutex<Option<R>>>,
}

impl<J, R> Pass<J, R> {
    fn new(jobs: &mut Vec<J>, memory: &mut PassMemory) -> Self {
        let n = jobs.len();
        let (mut slots, mut done): (Vec<_>, Vec<_>) = (memory.slots.take(), memory.done.take());
        slots.extend(jobs.drain(..).map(|j| Mutex::new(Some(j))));
        done.extend((0..n).map(|_| Mutex::new(None)));
        Pass { slots, done }
    }

    /// Run job `c` on this thread.
    fn run(&self, c: usize, work: &impl Fn(J) -> R) {
        let job = self.slots[c].lock().ok().and_then(|mut s| s.take());
        let r = work(job.expect("each job is taken once"));
        if let Ok(mut slot) = self.done[c].lock() {
            *slot = Some(r);
        }
    }

    /// The results in job order, into `out`.
    fn results(self, out: &mut Vec<R>, memory: &mut PassMemory) {
        let Pass { slots, mut done } = self;
        out.extend(done.drain(..).map(|m| {
            m.into_inner()
                .ok()
                .flatten()
                .expect("every job ran to the end")
        }));
        memory.slots.put(slots);
        memory.done.put(done);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// One pass on fresh memory.
    fn from_both_ends<J: Send, R: Send>(mut jobs: Vec<J>, work: impl Fn(J) -> R + Sync) -> Vec<R> {
        let mut out = Vec::new();
        super::from_both_ends(&mut jobs, &mut out, &mut PassMemory::default(), work);
        out
    }

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    /// Spin for `us` microseconds: far longer than a worker takes to wake.
    fn spin(us: u128) {
        let t = Instant::now();
        while t.elapsed().as_micros() < us {
            std::hint::spin_loop();
        }
    }

    #[test]
    fn every_job_runs_once_and_results_come_in_job_order() {
        for threads in [1, 2, 3, 4] {
            pool(threads).install(|| {
                for n in [0, 1, 2, 7, 13] {
                    let runs = AtomicUsize::new(0);
                    let out = from_both_ends((0..n as u64).collect(), |j| {
                        runs.fetch_add(1, Ordering::Relaxed);
                        // Uneven work.
                        spin(50 * (j as u128 % 7));
                        j * 10
                    });
                    assert_eq!(out, (0..n as u64).map(|j| j * 10).collect::<Vec<_>>());
                    assert_eq!(
                        runs.load(Ordering::Relaxed),
                        n,
                        "{threads} threads, {n} jobs"
                    );
                }
            });
        }
    }

    #[test]
    fn two_threads_each_run_one_contiguous_run_of_jobs() {
        pool(2).install(|| {
            let mut shared = 0;
            for _ in 0..5 {
                let out = from_both_ends((0..16u64).collect(), |j| {
                    spin(1000 + 300 * (j as u128 % 3));
                    rayon::current_thread_index().unwrap()
                });
                // The thread at the front took a prefix, the other the rest.
                let border = out.iter().position(|&t| t != out[0]).unwrap_or(16);
                assert!(out[border..].iter().all(|&t| t != out[0]), "{out:?}");
                shared += (border < 16) as usize;
            }
            // Jobs of a millisecond or more: the second thread joins in
            // (unless the machine kept it from running in every round).
            assert!(shared > 0, "the second thread never took a job");
        });
    }

    #[test]
    fn a_job_that_panics_ends_its_pass_with_the_panic() {
        pool(2).install(|| {
            let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                from_both_ends((0..8u64).collect(), |j| {
                    // Long enough that the other thread is waiting for it.
                    spin(20_000);
                    assert!(j != 5, "job 5 fails");
                    j
                })
            }));
            assert!(out.is_err(), "the panic reaches the caller");
            // The pool still runs passes afterwards.
            let out = from_both_ends(vec![1u64, 2], |j| j * 3);
            assert_eq!(out, vec![3, 6]);
        });
    }
}
