//! A step allocates nothing: steps that neither rebuild the neighbor list
//! nor refilter its contact candidates (nearly all of a run) make no heap
//! allocation, on one thread or two, with gravity, pair contacts and a
//! wall on a union region. Counted by a global allocator over windows of
//! steps between outputs.

use lmpgran::engine::error::RunError;
use lmpgran::engine::run::Observer;
use lmpgran::engine::system::System;
use lmpgran::input::Interpreter;
use lmpgran::output::log::Log;
use std::alloc::{GlobalAlloc, Layout};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

mod common;

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is passed on unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Relaxed);
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Relaxed);
        unsafe { std::alloc::System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Relaxed);
        unsafe { std::alloc::System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Every `every` steps: the step, allocations so far, list builds and
/// candidate refilters so far. (Its records go into room reserved up front.)
struct Windows {
    every: i64,
    next: i64,
    marks: Vec<(i64, u64, i64, u64)>,
}

fn refilters(sys: &System) -> u64 {
    let stages = &sys.work.stats.stages;
    stages
        .iter()
        .find(|s| s.0 == "contact candidates")
        .map_or(0, |s| s.2)
}

impl Windows {
    fn mark(&mut self, sys: &System) {
        let allocations = ALLOCATIONS.load(Relaxed);
        assert!(self.marks.len() < self.marks.capacity());
        let (builds, refilters) = (sys.work.stats.neighbor_builds, refilters(sys));
        self.marks
            .push((sys.state.step, allocations, builds, refilters));
        self.next = sys.state.step + self.every;
    }
}

impl Observer for Windows {
    fn setup(&mut self, sys: &mut System) -> Result<(), RunError> {
        self.mark(sys);
        Ok(())
    }
    fn next_step(&mut self, _step: i64) -> i64 {
        self.next
    }
    fn write(&mut self, sys: &mut System) -> Result<(), RunError> {
        self.mark(sys);
        Ok(())
    }
    fn warning(&mut self, _msg: &str) {}
}

/// The small golden silo's slab, walls and contacts, its atoms created
/// as a column-and-row grid resting on the floor (a few hundred steps
/// settle it), the wall on a union region as after the silo's outlet
/// opens (here far above the atoms); then `steps` steps observed in
/// windows of 10. Returns (quiet windows, their allocations, all windows,
/// chunks) and the interpreter, which the caller keeps until the end: its
/// pool's threads, exiting, would allocate in another case's windows.
fn quiet_window_allocations(
    threads: usize,
    steps: i64,
) -> ((usize, u64, usize, usize), Interpreter) {
    let src = std::fs::read_to_string(common::golden("silo_small/seed1").join("in.lmp")).unwrap();
    let mut grid = String::new();
    for row in 0..21 {
        for col in 0..29 {
            let (y, z) = (10.5 + col as f64, -19.5 + 0.999 * row as f64);
            grid.push_str(&format!("create_atoms 1 single 10.55 {y} {z} units box\n"));
        }
    }
    let scene = common::edited(
        &src,
        &[
            ("create_atoms 1 random 2000 ${seed} ins\n", &grid),
            ("run 25000", "run 1500"),
            ("-20 -20 side in", "200 200 side in"),
            ("run 40000", ""),
        ],
    );
    assert!(scene.contains("units box\nset type 1") && scene.contains("union"));
    let mut log = Log::new();
    log.screen = None;
    let mut it = Interpreter::new(log);
    // Each system builds its pool at its first run, of RAYON_NUM_THREADS
    // threads (the only test in this binary: nothing else reads the
    // environment), and keeps it for its later runs.
    std::env::set_var("RAYON_NUM_THREADS", threads.to_string());
    it.source("grid", &scene).expect("the scene runs");
    let mut obs = Windows {
        every: 10,
        next: i64::MAX,
        marks: Vec::with_capacity(steps as usize / 10 + 2),
    };
    it.sys.run(steps, &mut obs).expect("the run runs");
    let (mut quiet, mut allocated) = (0, 0);
    for w in obs.marks.windows(2) {
        let ((_, a0, b0, r0), (_, a1, b1, r1)) = (w[0], w[1]);
        if b1 == b0 && r1 == r0 {
            quiet += 1;
            allocated += a1 - a0;
        }
    }
    let chunks = it.sys.state.atoms.len().div_ceil(it.sys.state.neigh.chunk);
    ((quiet, allocated, obs.marks.len() - 1, chunks), it)
}

#[test]
fn steps_without_list_work_allocate_nothing() {
    // The counter counts. (One test in this binary: no other test's
    // bookkeeping allocates while the steps are counted.)
    let before = ALLOCATIONS.load(Relaxed);
    let v = std::hint::black_box(vec![0u8; 100]);
    assert!(ALLOCATIONS.load(Relaxed) > before && v.len() == 100);
    let mut kept = Vec::new();
    for threads in [1, 2] {
        let ((quiet, allocated, windows, chunks), it) = quiet_window_allocations(threads, 1000);
        kept.push(it);
        assert_eq!(windows, 100);
        assert_eq!(chunks, threads, "609 atoms: one chunk per thread");
        // Most windows have no list build or refilter (the check must test something).
        assert!(
            quiet >= 50,
            "{threads} threads: only {quiet} quiet windows of {windows}"
        );
        assert_eq!(
            allocated, 0,
            "{threads} threads: {allocated} allocations in {quiet} windows of 10 steps"
        );
    }
}
