//! What a step allocates: steps that neither rebuild the neighbor list nor
//! refilter its contact candidates (nearly all of a run) allocate only the
//! passes' job lists, a few small vectors per chunk of atoms, never per
//! atom or per contact; on one thread and on two, with gravity, pair
//! contacts and a wall on a union region. Counted by a global allocator
//! over windows of steps between outputs.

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

/// Every `every` steps: allocations so far, list builds and candidate
/// refilters so far. (Its own records go into room reserved up front.)
struct Windows {
    every: i64,
    next: i64,
    marks: Vec<(u64, i64, u64)>,
}

fn refilters(sys: &System) -> u64 {
    let stages = &sys.stats.stages;
    stages
        .iter()
        .find(|s| s.0 == "contact candidates")
        .map_or(0, |s| s.2)
}

impl Windows {
    fn mark(&mut self, sys: &System) {
        let allocations = ALLOCATIONS.load(Relaxed);
        assert!(self.marks.len() < self.marks.capacity());
        self.marks
            .push((allocations, sys.stats.neighbor_builds, refilters(sys)));
        self.next = sys.step + self.every;
    }
}

impl Observer for Windows {
    fn setup(&mut self, sys: &mut System) -> Result<(), String> {
        self.mark(sys);
        Ok(())
    }
    fn next_step(&self) -> i64 {
        self.next
    }
    fn write(&mut self, sys: &mut System) -> Result<(), String> {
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
/// chunks).
fn quiet_window_allocations(threads: usize, steps: i64) -> (usize, u64, usize, usize) {
    let src = std::fs::read_to_string(common::golden("silo_small/seed1").join("in.lmp")).unwrap();
    let mut grid = String::new();
    for row in 0..21 {
        for col in 0..29 {
            let (y, z) = (10.5 + col as f64, -19.5 + 0.999 * row as f64);
            grid.push_str(&format!("create_atoms 1 single 10.55 {y} {z} units box\n"));
        }
    }
    let scene = src
        .replace("create_atoms 1 random 2000 ${seed} ins\n", &grid)
        .replace("run 25000", "run 1500")
        .replace("-20 -20 side in", "200 200 side in")
        .replace("run 40000", "");
    assert!(scene.contains("units box\nset type 1") && scene.contains("union"));
    let mut log = Log::new();
    log.screen = None;
    let mut it = Interpreter::new(log);
    // Each run builds its own pool, of RAYON_NUM_THREADS threads (the
    // other test in this binary reads no environment).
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
        let ((a0, b0, r0), (a1, b1, r1)) = (w[0], w[1]);
        if b1 == b0 && r1 == r0 {
            quiet += 1;
            allocated += a1 - a0;
        }
    }
    let chunks = it.sys.atoms.len().div_ceil(it.sys.chunk);
    (quiet, allocated, obs.marks.len() - 1, chunks)
}

#[test]
fn steps_allocate_per_chunk_not_per_atom() {
    for threads in [1, 2] {
        let (quiet, allocated, windows, chunks) = quiet_window_allocations(threads, 1000);
        assert_eq!(windows, 100);
        assert_eq!(chunks, threads, "609 atoms: one chunk per thread");
        // Most windows have no list build or refilter (the check must test something).
        assert!(
            quiet >= 50,
            "{threads} threads: only {quiet} quiet windows of {windows}"
        );
        // The passes' job lists (5 per step on one thread, 13 on two, as
        // measured), nothing per atom (609) or per contact.
        let per_step = allocated as f64 / (10 * quiet) as f64;
        assert!(
            per_step <= (8 * chunks) as f64,
            "{threads} threads, {chunks} chunks: {per_step} allocations per step"
        );
    }
}

#[test]
fn the_counter_counts() {
    let before = ALLOCATIONS.load(Relaxed);
    let v = std::hint::black_box(vec![0u8; 100]);
    assert!(ALLOCATIONS.load(Relaxed) > before && v.len() == 100);
}
