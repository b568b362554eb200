//! Long discharges of a small silo on 3 seeds: flow rate (atoms/s leaving
//! in the steady window) and atoms lost while settling must lie within
//! LAMMPS's spread across seeds (mean +- 3 sigma).

mod common;
use common::*;

const SETTLE: f64 = 25000.0;
const DT: f64 = 1e-4;

/// (flow rate in atoms/s over the steady window, atoms lost while settling).
fn measure(log: &str) -> (f64, f64) {
    let rows: Vec<(f64, f64)> = thermo_rows(log)
        .iter()
        .filter(|r| r.len() >= 2)
        .filter_map(|r| Some((r[0].parse().ok()?, r[1].parse().ok()?)))
        .collect();
    let settled = rows
        .iter()
        .find(|r| r.0 == SETTLE)
        .expect("row at end of settling")
        .1;
    // Steady window: from 0.5 s after the outlet opens to the end.
    let w: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.0 >= SETTLE + 5000.0)
        .map(|r| (r.0 * DT, r.1))
        .collect();
    let n = w.len() as f64;
    let (mt, ma) = (
        w.iter().map(|r| r.0).sum::<f64>() / n,
        w.iter().map(|r| r.1).sum::<f64>() / n,
    );
    let slope = w.iter().map(|r| (r.0 - mt) * (r.1 - ma)).sum::<f64>()
        / w.iter().map(|r| (r.0 - mt).powi(2)).sum::<f64>();
    (-slope, 2000.0 - settled)
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
    (m, s)
}

#[test]
fn flow_rate_and_losses_within_lammps_spread() {
    let mut ours = Vec::new();
    let mut theirs = Vec::new();
    for seed in 1..=3 {
        let (case, dir) = run_golden(
            &format!("silo_small/seed{seed}"),
            &format!("silo_seed{seed}"),
        );
        ours.push(measure(
            &std::fs::read_to_string(dir.join("log.lammps")).unwrap(),
        ));
        theirs.push(measure(
            &std::fs::read_to_string(case.join("lmp1/log.lammps")).unwrap(),
        ));
    }
    let (fm, fs) = mean_sd(&theirs.iter().map(|t| t.0).collect::<Vec<_>>());
    let (lm, ls) = mean_sd(&theirs.iter().map(|t| t.1).collect::<Vec<_>>());
    for (k, (o, t)) in ours.iter().zip(&theirs).enumerate() {
        println!(
            "seed {}: flow {:.2} atoms/s (LAMMPS {:.2}), lost while settling {} (LAMMPS {})",
            k + 1,
            o.0,
            t.0,
            o.1,
            t.1
        );
        assert!(
            (o.0 - fm).abs() <= 3.0 * fs.max(1e-9),
            "flow {} outside {fm} +- 3 x {fs}",
            o.0
        );
        assert!(
            (o.1 - lm).abs() <= 3.0 * ls.max(1.0),
            "lost {} outside {lm} +- 3 x {ls}",
            o.1
        );
    }
    println!("LAMMPS across seeds: flow {fm:.2} +- {fs:.2} atoms/s, lost while settling {lm:.1} +- {ls:.1}");
}
