//! `--plan`: the resolved scene, printed instead of running it; and the
//! end-of-run summary LAMMPS prints after each `run`.

use super::variable::Style;
use super::Interpreter;
use crate::cformat;
use crate::engine::System;
use crate::region::{Region, Shape};

impl Region {
    /// How `--plan` names the region.
    pub fn describe(&self) -> String {
        let r = self;
        let side = if r.interior { "in" } else { "out" };
        match &r.shape {
            Shape::Block(b) => format!(
                "{} block x [{}, {}] y [{}, {}] z [{}, {}] side {side}",
                r.id,
                cformat::g(b.lo[0]),
                cformat::g(b.hi[0]),
                cformat::g(b.lo[1]),
                cformat::g(b.hi[1]),
                cformat::g(b.lo[2]),
                cformat::g(b.hi[2])
            ),
            Shape::Union(u) => format!(
                "{} union of {} side {side}",
                r.id,
                u.members
                    .iter()
                    .map(|m| m.id.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}

/// The scene as the next `run` would execute it.
pub fn describe(it: &Interpreter, nsteps: i64) -> String {
    let s = &it.sys;
    let mut o = format!(
        "=== plan: run {nsteps} from step {} (dt {}) ===\n",
        s.state.step,
        cformat::fmt_f64("%.17g", s.scene.dt)
    );
    if let Some(d) = &s.scene.domain {
        let b: Vec<String> = d
            .boundary
            .iter()
            .map(|x| format!("{}{}", x[0].letter(), x[1].letter()))
            .collect();
        o.push_str(&format!(
            "box: ({}, {}, {}) to ({}, {}, {}), boundary {}\n",
            cformat::g(d.lo[0]),
            cformat::g(d.lo[1]),
            cformat::g(d.lo[2]),
            cformat::g(d.hi[0]),
            cformat::g(d.hi[1]),
            cformat::g(d.hi[2]),
            b.join(" ")
        ));
    }
    o.push_str(&format!(
        "atoms: {} (units {})\n",
        s.state.atoms.len(),
        s.scene.units.name()
    ));
    o.push_str("regions:\n");
    for r in &s.scene.regions {
        o.push_str(&format!("  {}\n", r.describe()));
    }
    let f17 = |v: f64| cformat::fmt_f64("%.17g", v);
    match &s.scene.pair {
        Some(p) => o.push_str(&format!(
            "pair gran/hertz/history: kn {} kt {} gamma_n {} gamma_t {} xmu {} dampflag {} limit_damping {}\n",
            f17(p.kn),
            f17(p.kt),
            f17(p.gamman),
            f17(p.gammat),
            f17(p.xmu),
            p.dampflag as i32,
            p.limit_damping
        )),
        None => o.push_str("pair: none\n"),
    }
    let nb = &s.scene.neighbor;
    o.push_str(&format!(
        "neighbor: skin {} every {} delay {} check {}\n",
        f17(nb.skin),
        nb.every,
        nb.delay,
        if nb.check { "yes" } else { "no" }
    ));
    o.push_str("fixes, in order:\n");
    for f in &s.scene.fixes {
        let detail = f.describe();
        o.push_str(&format!("  {} {}: {}\n", f.id(), f.style(), detail));
    }
    o.push_str("outputs:\n");
    o.push_str(&format!(
        "  thermo every {} ({}): {}\n",
        it.thermo.every,
        "and on the run's first and last step",
        it.thermo.keywords.join(" ")
    ));
    let mut used: Vec<String> = Vec::new();
    for d in &it.dumps {
        o.push_str(&format!(
            "  dump {} custom every {} to {}{}: {}\n",
            d.id,
            d.every,
            d.file,
            if d.file.ends_with(".gz") {
                " (gzip)"
            } else {
                ""
            },
            d.labels.join(" ")
        ));
        used.extend(d.variables());
    }
    for k in &it.thermo.keywords {
        if let Some(v) = k.strip_prefix("v_") {
            used.push(v.to_string());
        }
    }
    o.push_str("left out:\n");
    for (name, st) in &it.vars.vars {
        if matches!(st, Style::Atom(_)) && !used.contains(name) {
            o.push_str(&format!(
                "  atom-style variable {name}: no output uses it, never evaluated\n"
            ));
        }
    }
    o.push_str("  thermo and dump quantities: computed only on the steps they are written\n");
    o.push_str("  walls: tested only for atoms inside the wall region\n");
    for n in &it.no_effect {
        o.push_str(&format!("  {n}\n"));
    }
    o
}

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
