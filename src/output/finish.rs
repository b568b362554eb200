//! What LAMMPS's `Finish` prints after each run: loop time, the timing
//! breakdown, neighbor-list statistics.

use crate::cformat;
use crate::engine::System;

/// "Loop time of ..." and the statistics LAMMPS prints after a run.
pub fn loop_summary(sys: &System, nsteps: i64, elapsed: f64) -> String {
    let st = &sys.work.stats;
    let n = sys.state.atoms.len();
    let mut o = format!(
        "Loop time of {} on 1 procs for {nsteps} steps with {n} atoms\n\n",
        cformat::fmt_f64("%.6g", elapsed)
    );
    let threads = sys.work.run_threads;
    o.push_str(&format!(
        "100.0% CPU use with 1 MPI tasks x {threads} OpenMP threads\n\n"
    ));
    o.push_str("MPI task timing breakdown:\nSection |  min time  |  avg time  |  max time  |%varavg| %total\n");
    o.push_str("---------------------------------------------------------------\n");
    let total = elapsed.max(1e-300);
    let other = (elapsed - st.pair_time - st.neigh_time - st.modify_time - st.output_time).max(0.0);
    for (name, t) in [
        ("Pair", st.pair_time),
        ("Neigh", st.neigh_time),
        ("Comm", 0.0),
        ("Output", st.output_time),
        ("Modify", st.modify_time),
    ] {
        let v = cformat::fmt_f64("%-10.5g", t);
        o.push_str(&format!(
            "{name:<8}| {v} | {v} | {v} |   0.0 | {}\n",
            cformat::fmt_f64("%5.2f", 100.0 * t / total)
        ));
    }
    o.push_str(&format!(
        "Other   |            | {}|            |       | {}\n\n",
        cformat::fmt_f64("%-11.4g", other),
        cformat::fmt_f64("%5.2f", 100.0 * other / total)
    ));
    let neighs = sys.state.neigh.pairlist.len();
    o.push_str(&format!(
        "Nlocal:    {} ave {n} max {n} min\n",
        cformat::fmt_f64("%#.6g", n as f64)
    ));
    o.push_str("Histogram: 1 0 0 0 0 0 0 0 0 0\n");
    o.push_str(&format!(
        "Neighs:    {} ave {neighs} max {neighs} min\n",
        cformat::fmt_f64("%#.6g", neighs as f64)
    ));
    o.push_str("Histogram: 1 0 0 0 0 0 0 0 0 0\n\n");
    o.push_str(&format!("Total # of neighbors = {neighs}\n"));
    let ave = if n > 0 { neighs as f64 / n as f64 } else { 0.0 };
    o.push_str(&format!(
        "Ave neighs/atom = {}\n",
        cformat::fmt_f64("%#.8g", ave)
    ));
    o.push_str(&format!("Neighbor list builds = {}\n", st.neighbor_builds));
    o.push_str(&format!("Dangerous builds = {}\n", st.dangerous_builds));
    if std::env::var_os("LMPGRAN_PROFILE").is_some() {
        o.push_str("lmpgran profile (seconds per stage, times entered):\n");
        for (name, t, calls) in &st.stages {
            o.push_str(&format!("  {name:<24} {t:.4} {calls:>8}\n"));
        }
    }
    o
}
