//! `--plan`: the resolved scene, printed instead of running it.

use super::variable::Style;
use super::Interpreter;
use crate::cformat;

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

/// The scene of [`describe`] without what a run changes (the step, the
/// atom count): what a checkpoint checks a resumed script rebuilt.
pub fn scene_fingerprint(it: &Interpreter, nsteps: i64) -> String {
    describe(it, nsteps)
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with("atoms: "))
        .map(|l| format!("{l}\n"))
        .collect()
}
