//! The pair pass's inner loops alone, data in L1 (see
//! `lmpgran::pair::gran_hertz_history::microbench`): `cargo bench --bench kernels`.

use lmpgran::pair::gran_hertz_history::microbench::*;

fn main() {
    let ghz = clock_ghz();
    let row = |what: &str, ns: f64| println!("{what:<48} {ns:7.3} ns  {:6.1} cycles", ns * ghz);
    println!("core clock {ghz:.2} GHz (dependent additions); fastest of 20-30 repeats, data in L1");
    row("Hertz kernel, per touching pair", kernel_ns_per_pair());
    row(
        "separations, per candidate (one radius)",
        separations_ns_per_candidate(true),
    );
    row(
        "separations, per candidate (per-atom radii)",
        separations_ns_per_candidate(false),
    );
    for r in [1, 2, 3] {
        row(
            &format!("flush, per pair (runs of {r} per i)"),
            flush_ns_per_pair(FlushCase::Runs(r)),
        );
    }
    row(
        "flush, per pair (j in a later chunk)",
        flush_ns_per_pair(FlushCase::LaterChunk),
    );
}
