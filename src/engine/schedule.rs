//! Running one pass's chunks on the thread pool so the threads finish
//! together. A pass ends when its last chunk does: with a dozen chunks of
//! uneven cost on two threads, rayon's halving split leaves one thread
//! idle for most of a chunk at the end of every pass. Taking the chunks
//! greedily in decreasing order of cost (longest processing time first)
//! ends each thread on a small one. The cost of a chunk is its time in the
//! previous pass (chunks cover the same atoms from step to step, and their
//! contacts change slowly).
//!
//! A step's two passes (pair forces, then fixes and integration) cover the
//! same chunks, so each pass instead follows the other one's placement
//! ([`after`]): a chunk runs on the core whose cache holds its atoms from
//! the pass before, and the threads even out by taking each other's
//! leftovers, which then stay with them.
//!
//! Only the order in which chunks start depends on timing; each chunk's
//! result is its own work alone, returned in chunk order, so results do
//! not depend on the schedule or the thread count.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// What one pass measured of its chunks: each one's time, and which
/// thread ran it as its how-manyth claim of the pass.
#[derive(Clone, Debug, Default)]
pub struct Costs {
    secs: Vec<f64>,
    placed: Vec<Placed>,
}

#[derive(Clone, Copy, Debug)]
struct Placed {
    thread: usize,
    claim: usize,
}

impl Costs {
    /// Record a pass's per-job (result, seconds, placement), returning the
    /// results in job order.
    fn record<R>(&mut self, done: Vec<Mutex<Option<(R, f64, Placed)>>>) -> Vec<R> {
        self.secs.clear();
        self.placed.clear();
        let mut out = Vec::with_capacity(done.len());
        for m in done {
            let (r, secs, placed) = m
                .into_inner()
                .ok()
                .flatten()
                .expect("every job ran to the end");
            self.secs.push(secs);
            self.placed.push(placed);
            out.push(r);
        }
        out
    }
}

/// Runs `work` on every job on the current rayon pool, largest first by
/// `costs` (in job order when their number differs from the jobs'), and
/// returns the results in job order; `costs` becomes this run's times.
pub fn largest_first<J: Send, R: Send>(
    jobs: Vec<J>,
    costs: &mut Costs,
    work: impl Fn(J) -> R + Sync,
) -> Vec<R> {
    let n = jobs.len();
    let mut order: Vec<usize> = (0..n).collect();
    if costs.secs.len() == n {
        let c = &costs.secs;
        // Stable: equal costs keep job order.
        order.sort_by(|&a, &b| c[b].total_cmp(&c[a]));
    }
    let pass = Pass::new(jobs);
    let next = AtomicUsize::new(0);
    claiming_loops(n, || loop {
        let k = next.fetch_add(1, Ordering::Relaxed);
        if k >= n {
            break;
        }
        pass.run(order[k], &work);
    });
    costs.record(pass.done)
}

/// Chunks that are still in a core's cache from the pass before, latest
/// first: a core's L2 of 2 MB holds about three chunks' atoms (2048 atoms
/// of some 250 bytes each) besides the pass's other data.
const WARM_CHUNKS: usize = 3;

/// Runs `work` on every job, each on the thread that ran the same job in
/// the pass `leader` measured, that thread's latest first: a chunk swept
/// right after its forces were summed on the same core finds its atoms
/// still in that core's cache (on two threads, sweeping chunks wherever
/// they fell made their summed time 30-40 % longer than on one). A
/// thread out of its own jobs takes another's from the far end (cold,
/// and the smallest: see [`WARM_CHUNKS`]). Without a placement to follow (another
/// number of jobs, one thread), largest first. Results come in job order.
pub fn after<J: Send, R: Send>(
    jobs: Vec<J>,
    leader: &Costs,
    costs: &mut Costs,
    work: impl Fn(J) -> R + Sync,
) -> Vec<R> {
    let n = jobs.len();
    let threads = rayon::current_num_threads();
    if threads < 2 || leader.placed.len() != n {
        return largest_first(jobs, costs, work);
    }
    let mut lists: Vec<Vec<usize>> = vec![Vec::new(); threads];
    let mut latest_first: Vec<usize> = (0..n).collect();
    latest_first.sort_by_key(|&c| std::cmp::Reverse(leader.placed[c].claim));
    for c in latest_first {
        lists[leader.placed[c].thread.min(threads - 1)].push(c);
    }
    // Past the few chunks a core's cache can still hold, largest first by
    // this pass's own last times: the threads end on small chunks, and
    // the ones taken from another thread's far end are its smallest.
    if costs.secs.len() == n {
        let c = &costs.secs;
        for l in &mut lists {
            let warm = WARM_CHUNKS.min(l.len());
            l[warm..].sort_by(|&a, &b| c[b].total_cmp(&c[a]));
        }
    }
    // Each list's unclaimed range: its owner takes the front, others the back.
    let ends: Vec<Mutex<(usize, usize)>> = lists.iter().map(|l| Mutex::new((0, l.len()))).collect();
    let claim_front = |t: usize| {
        let mut e = ends[t].lock().ok()?;
        (e.0 < e.1).then(|| {
            e.0 += 1;
            lists[t][e.0 - 1]
        })
    };
    let claim_back = |t: usize| {
        let mut e = ends[t].lock().ok()?;
        (e.0 < e.1).then(|| {
            e.1 -= 1;
            lists[t][e.1]
        })
    };
    let pass = Pass::new(jobs);
    // Each loop serves whichever thread runs it.
    claiming_loops(n, || {
        let me = rayon::current_thread_index().unwrap_or(0) % threads;
        while let Some(c) = claim_front(me).or_else(|| {
            (1..threads)
                .map(|d| (me + d) % threads)
                .find_map(claim_back)
        }) {
            pass.run(c, &work);
        }
    });
    costs.record(pass.done)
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
    done: Vec<Mutex<Option<(R, f64, Placed)>>>,
    claims: AtomicUsize,
}

impl<J, R> Pass<J, R> {
    fn new(jobs: Vec<J>) -> Self {
        let n = jobs.len();
        Pass {
            slots: jobs.into_iter().map(|j| Mutex::new(Some(j))).collect(),
            done: (0..n).map(|_| Mutex::new(None)).collect(),
            claims: AtomicUsize::new(0),
        }
    }

    /// Run job `c` on this thread, timing it and noting where it ran.
    fn run(&self, c: usize, work: &impl Fn(J) -> R) {
        let job = self.slots[c].lock().ok().and_then(|mut s| s.take());
        let job = job.expect("each job is taken once");
        let placed = Placed {
            thread: rayon::current_thread_index().unwrap_or(0),
            claim: self.claims.fetch_add(1, Ordering::Relaxed),
        };
        let t = Instant::now();
        let r = work(job);
        let secs = t.elapsed().as_secs_f64();
        if let Ok(mut slot) = self.done[c].lock() {
            *slot = Some((r, secs, placed));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_threads() -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
    }

    #[test]
    fn every_job_runs_once_and_results_come_in_job_order() {
        let pool = two_threads();
        pool.install(|| {
            let mut costs = Costs::default();
            let runs = AtomicUsize::new(0);
            for round in 0..3 {
                let jobs: Vec<u64> = (0..13).map(|k| k * 10 + round).collect();
                let out = largest_first(jobs, &mut costs, |j| {
                    runs.fetch_add(1, Ordering::Relaxed);
                    // Uneven work, so the second round's order differs.
                    let spin: u64 = (0..(j % 7) * 20_000).fold(0, |a, b| a ^ b);
                    (j, spin)
                });
                let ids: Vec<u64> = out.iter().map(|r| r.0).collect();
                assert_eq!(ids, (0..13).map(|k| k * 10 + round).collect::<Vec<_>>());
                assert_eq!(costs.secs.len(), 13);
                assert!(costs.secs.iter().all(|&c| c >= 0.0));
            }
            assert_eq!(runs.load(Ordering::Relaxed), 39);
            // A pass with a different number of jobs starts in job order.
            let out = largest_first(vec![1, 2], &mut costs, |j| j * 2);
            assert_eq!(out, vec![2, 4]);
        });
    }

    #[test]
    fn a_job_that_panics_ends_its_pass_with_the_panic() {
        let pool = two_threads();
        pool.install(|| {
            let mut costs = Costs::default();
            let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                largest_first((0..8u64).collect(), &mut costs, |j| {
                    // Long enough that the other thread is waiting for it.
                    let t = Instant::now();
                    while t.elapsed().as_millis() < 20 {
                        std::hint::spin_loop();
                    }
                    assert!(j != 5, "job 5 fails");
                    j
                })
            }));
            assert!(out.is_err(), "the panic reaches the caller");
            // The pool still runs passes afterwards.
            let out = largest_first(vec![1u64, 2], &mut costs, |j| j * 3);
            assert_eq!(out, vec![3, 6]);
        });
    }

    #[test]
    fn following_a_pass_runs_each_job_once_on_its_leaders_threads() {
        let pool = two_threads();
        pool.install(|| {
            let (mut lead, mut follow) = (Costs::default(), Costs::default());
            // Jobs of 2-6 ms: far longer than a worker takes to wake.
            let spin = |j: u64| {
                let t = Instant::now();
                while t.elapsed().as_micros() < 2000 * (j as u128 % 3 + 1) {
                    std::hint::spin_loop();
                }
                j
            };
            let out = largest_first((0..12u64).collect(), &mut lead, |j| (j, spin(j)));
            assert_eq!(
                out.iter().map(|r| r.0).collect::<Vec<_>>(),
                (0..12).collect::<Vec<_>>()
            );
            for _ in 0..3 {
                let runs = AtomicUsize::new(0);
                let out = after((0..12u64).collect(), &lead, &mut follow, |j| {
                    runs.fetch_add(1, Ordering::Relaxed);
                    (j, rayon::current_thread_index().unwrap(), spin(j))
                });
                assert_eq!(runs.load(Ordering::Relaxed), 12);
                assert_eq!(
                    out.iter().map(|r| r.0).collect::<Vec<_>>(),
                    (0..12).collect::<Vec<_>>()
                );
                // Both threads took part, and where each job ran is recorded.
                assert!(out.iter().any(|r| r.1 == 0) && out.iter().any(|r| r.1 == 1));
                for (r, p) in out.iter().zip(&follow.placed) {
                    assert_eq!(r.1, p.thread);
                }
                // Each thread started on the latest job its leader ran.
                for t in 0..2 {
                    let latest = (0..12)
                        .filter(|&c| lead.placed[c].thread == t)
                        .max_by_key(|&c| lead.placed[c].claim);
                    let first = (0..12)
                        .filter(|&c| follow.placed[c].thread == t)
                        .min_by_key(|&c| follow.placed[c].claim);
                    if let (Some(l), Some(f)) = (latest, first) {
                        assert_eq!(l, f, "thread {t}");
                    }
                }
                std::mem::swap(&mut lead, &mut follow);
            }
            // Another number of jobs: largest first, in job order.
            let out = after(vec![5, 6], &lead, &mut follow, |j| j + 1);
            assert_eq!(out, vec![6, 7]);
        });
    }
}
