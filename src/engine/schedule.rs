//! Running one pass's chunks on the thread pool so the threads finish
//! together. A pass ends when its last chunk does: with a dozen chunks of
//! uneven cost on two threads, rayon's halving split leaves one thread
//! idle for most of a chunk at the end of every pass. Taking the chunks
//! greedily in decreasing order of cost (longest processing time first)
//! ends each thread on a small one. The cost of a chunk is its time in the
//! previous pass (chunks cover the same atoms from step to step, and their
//! contacts change slowly).
//!
//! Only the order in which chunks start depends on timing; each chunk's
//! result is its own work alone, returned in chunk order, so results do
//! not depend on the schedule or the thread count.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Measured cost per chunk of one pass, from its previous run.
#[derive(Clone, Debug, Default)]
pub struct Costs(Vec<f64>);

/// Runs `work` on every job on the current rayon pool, largest first by
/// `costs` (in job order when their number differs from the jobs'), and
/// returns the results in job order; `costs` becomes this run's times.
pub fn largest_first<J: Send, R: Send>(
    jobs: Vec<J>,
    costs: &mut Costs,
    work: impl Fn(J) -> R + Sync,
) -> Vec<R> {
    use rayon::prelude::*;
    let n = jobs.len();
    let mut order: Vec<usize> = (0..n).collect();
    if costs.0.len() == n {
        let c = &costs.0;
        // Stable: equal costs keep job order.
        order.sort_by(|&a, &b| c[b].total_cmp(&c[a]));
    }
    let slots: Vec<Mutex<Option<J>>> = jobs.into_iter().map(|j| Mutex::new(Some(j))).collect();
    let done: Vec<Mutex<Option<(R, f64)>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let take = |k: usize| {
        let job = slots[k].lock().ok().and_then(|mut s| s.take());
        job.expect("each job is taken once")
    };
    // One claiming loop per thread; a thread that starts late finds the
    // remaining jobs, or none.
    let threads = rayon::current_num_threads().min(n);
    (0..threads)
        .into_par_iter()
        .with_max_len(1)
        .for_each(|_| loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= n {
                break;
            }
            let c = order[k];
            let job = take(c);
            let t = Instant::now();
            let r = work(job);
            let secs = t.elapsed().as_secs_f64();
            if let Ok(mut slot) = done[c].lock() {
                *slot = Some((r, secs));
            }
        });
    costs.0.clear();
    let mut out = Vec::with_capacity(n);
    for m in done {
        let (r, secs) = m
            .into_inner()
            .ok()
            .flatten()
            .expect("every job ran to the end");
        costs.0.push(secs);
        out.push(r);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_job_runs_once_and_results_come_in_job_order() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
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
                assert_eq!(costs.0.len(), 13);
                assert!(costs.0.iter().all(|&c| c >= 0.0));
            }
            assert_eq!(runs.load(Ordering::Relaxed), 39);
            // A pass with a different number of jobs starts in job order.
            let out = largest_first(vec![1, 2], &mut costs, |j| j * 2);
            assert_eq!(out, vec![2, 4]);
        });
    }
}
