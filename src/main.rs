fn main() {
    keep_freed_memory();
    std::process::exit(lmpgran::cli::main());
}

/// Every neighbor-list rebuild (every few dozen steps) frees the old list
/// and allocates one of about the same size. glibc's malloc would hand
/// such blocks (over its mmap threshold) back to the kernel and take fresh
/// zeroed pages for the next list: thousands of page faults per rebuild,
/// taken by both threads at once. Keeping freed memory in the heap for
/// reuse removes them (the faults left are the setup's; docs/PERFORMANCE.md
/// has the counts). One arena for all threads, so that what one thread
/// frees is what the other reuses, not a second heap kept at its own peak.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    use std::os::raw::c_int;
    extern "C" {
        fn mallopt(param: c_int, value: c_int) -> c_int;
    }
    // From glibc's malloc.h.
    const M_TRIM_THRESHOLD: c_int = -1;
    const M_MMAP_THRESHOLD: c_int = -3;
    const M_ARENA_MAX: c_int = -8;
    // SAFETY: mallopt only sets allocator parameters; it is called before
    // any other thread exists.
    unsafe {
        // (Older glibc caps the threshold at 32 MiB: then that.)
        if mallopt(M_MMAP_THRESHOLD, 1 << 30) == 0 {
            mallopt(M_MMAP_THRESHOLD, 32 << 20);
        }
        mallopt(M_TRIM_THRESHOLD, c_int::MAX);
        mallopt(M_ARENA_MAX, 1);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}
