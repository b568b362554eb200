//! Appendix A.1 exactly as the thesis gives it (glitches repaired), only
//! its run lengths cut: it runs, with `comm_modify mode multi` accepted,
//! and writes the thesis's dump and log.

mod common;
use common::*;

#[test]
fn thesis_script_runs_with_short_runs() {
    let src = std::fs::read_to_string(shared_inputs().join("thesis_a1.in")).unwrap();
    let short = edited(
        &src,
        &[("run 600000", "run 1000"), ("run 5000000", "run 500")],
    );
    let (code, text, dir) = run_script("thesis_unchanged", &short);
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("comm_modify: steers MPI decomposition"),
        "no-effect report missing:\n{text}"
    );
    let dump = std::fs::read_to_string(dir.join("CAbox_pour20d.dump")).unwrap();
    let steps: Vec<&str> = dump
        .lines()
        .collect::<Vec<_>>()
        .windows(2)
        .filter(|w| w[0] == "ITEM: TIMESTEP")
        .map(|w| w[1])
        .collect();
    // dumpfreq 1000: frames at 0 and 1000; the second run starts at 1000
    // and must not write that step again.
    assert_eq!(steps, vec!["0", "1000"]);
    assert!(dump.contains("ITEM: ATOMS x y z vy vz fy fz v_timecopy id\n"));
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    let rows = thermo_rows(&log);
    assert_eq!(
        rows.iter().map(|r| r[0].as_str()).collect::<Vec<_>>(),
        vec!["0", "1000", "1000", "1500"]
    );
    assert!(rows.iter().all(|r| r[2] == "30000"));
    assert!(log.contains("Loop time of"));
    // Log readers find each thermo table right after LAMMPS's setup lines:
    // lmpgran's own warnings (this scene's random start has some) come
    // before "Setting up Verlet run", never between it and the table.
    let lines: Vec<&str> = log.lines().collect();
    let setups: Vec<usize> = (0..lines.len())
        .filter(|&k| lines[k].starts_with("Per MPI rank memory allocation"))
        .collect();
    assert_eq!(setups.len(), 2);
    for k in setups {
        assert!(
            lines[k + 1].starts_with("Step "),
            "after the setup lines: {}",
            lines[k + 1]
        );
        assert_eq!(lines[k - 4], "Setting up Verlet run ...");
    }
    assert!(
        log.contains("WARNING: Impact speed") || log.contains("WARNING: Timestep"),
        "the scene's setup warning"
    );
}

#[test]
fn plan_reports_resolved_scene_without_running() {
    let dir = scratch("plan");
    let src = shared_inputs().join("thesis_a1.in");
    let out = lmpgran(
        &dir,
        &[
            "-in",
            src.to_str().unwrap(),
            "--plan",
            "-echo",
            "none",
            "-log",
            "none",
        ],
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    // The pair parameters LAMMPS ends up with after %.15g substitution.
    assert!(
        text.contains("kn 7259.25925925926 kt 9074.0740740740803 gamma_n 19.098451453886899"),
        "{text}"
    );
    assert!(
        text.contains("atom-style variable fdir: no output uses it, never evaluated"),
        "{text}"
    );
    assert!(text.contains("hopper3 wall/gran/region"), "{text}");
    assert!(text.contains("hopreg union of boxxreg, wallreg"), "{text}");
    assert!(!text.contains("Loop time"), "--plan must not run");
    assert!(
        !dir.join("CAbox_pour20d.dump").exists()
            || std::fs::read_to_string(dir.join("CAbox_pour20d.dump"))
                .unwrap()
                .is_empty()
    );
}

/// LAMMPS times a run's loop, not its setup (`Run::command` starts the
/// timer after the setup's list build, forces and step-0 output): a
/// `run 0` after the settling shows every section at 0.
#[test]
fn run_zero_times_no_setup() {
    let src = std::fs::read_to_string(shared_inputs().join("thesis_a1.in")).unwrap();
    let cut = src.find("run 600000").expect("the settling run");
    let script = format!("{}run 20\nrun 0\n", &src[..cut]);
    let (code, text, dir) = run_script("run_zero_times_no_setup", &script);
    assert_eq!(code, 0, "{text}");
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    let zero_run = log
        .split("Loop time of ")
        .find(|b| b.contains(" for 0 steps "))
        .expect("the run 0's summary");
    for section in ["Pair", "Neigh", "Modify"] {
        let line = zero_run
            .lines()
            .find(|l| l.starts_with(section))
            .unwrap_or_else(|| panic!("no {section} line:\n{zero_run}"));
        let min_time = line.split('|').nth(1).map(str::trim);
        assert_eq!(min_time, Some("0"), "{line}");
    }
    // And the 20-step run's own breakdown is not empty.
    assert!(log.contains(" for 20 steps "));
}
