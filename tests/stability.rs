//! Stiff and extreme cases: flagged before the run, stopped cleanly when
//! they go non-finite, and energy conserved where nothing dissipates.

mod common;
use common::*;

const BOX: &str = "units si\natom_style sphere\nboundary p p p\nregion box block 0 10 0 10 0 10\ncreate_box 1 box\n\
                   neighbor 0.5 bin\ncomm_modify vel yes\n";

/// The thesis's contact model (E = 1e4 Pa, restitution as it computes it).
const SOFT: &str =
    "pair_style gran/hertz/history 7259.25925925926 NULL 19.0984514538869 NULL 0.5 1\npair_coeff * *\n";

#[test]
fn e1e9_with_dt_1e4_is_flagged_at_setup() {
    // E = 1e9 Pa: kn = 4G/(3(1-nu)) with nu = 2/7.
    let s = format!(
        "{BOX}pair_style gran/hertz/history 725925925.925926 NULL 6039.5 NULL 0.5 1\npair_coeff * *\n\
         create_atoms 1 random 100 5 NULL\nset type 1 diameter 1 density 1\nfix 1 all nve/sphere\n\
         timestep 0.0001\nthermo 10\nrun 10\n"
    );
    let (code, text, _) = run_script("stiff_flag", &s);
    assert!(text.contains("WARNING: Timestep 0.0001 is"), "{text}");
    assert!(text.contains("of the Hertz collision time"), "{text}");
    assert!(text.contains("use a timestep below"), "{text}");
    // The random overlaps blow up at this stiffness: stopped, never garbage.
    if code != 0 {
        assert!(
            text.contains("Non-numeric") || text.contains("Lost atoms"),
            "{text}"
        );
    }
}

#[test]
fn thesis_like_timestep_is_not_flagged() {
    let s = format!(
        "{BOX}{SOFT}\
         create_atoms 1 single 5 5 5\ncreate_atoms 1 single 6.1 5 5\nset type 1 diameter 1 density 1\n\
         set atom 1 vx 1\nfix 1 all nve/sphere\ntimestep 0.0001\nrun 10\n"
    );
    let (code, text, _) = run_script("soft_ok", &s);
    assert_eq!(code, 0, "{text}");
    assert!(!text.contains("WARNING: Timestep"), "{text}");
}

#[test]
fn coincident_atoms_stop_naming_the_atom() {
    let s = format!(
        "{BOX}{SOFT}\
         create_atoms 1 single 5 5 5\ncreate_atoms 1 single 5 5 5\ncreate_atoms 1 single 8 8 8\n\
         set type 1 diameter 1 density 1\nfix 1 all nve/sphere\ntimestep 0.0001\n\
         dump d all custom 1 out.dump id x y z\nrun 10\n"
    );
    let (code, text, dir) = run_script("nan", &s);
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("ERROR: Non-numeric force on atom 1 at step 1"),
        "{text}"
    );
    // The dump is complete up to the failure: the setup frame is there.
    let dump = std::fs::read_to_string(dir.join("out.dump")).unwrap();
    assert!(dump.starts_with("ITEM: TIMESTEP\n0\n"), "{dump}");
    assert_eq!(dump.matches("ITEM: TIMESTEP").count(), 1);
}

#[test]
fn very_fast_head_on_collision_is_flagged_then_stopped() {
    let s = format!(
        "{BOX}{SOFT}\
         create_atoms 1 single 4 5 5\ncreate_atoms 1 single 6 5 5\nset type 1 diameter 1 density 1\n\
         set atom 1 vx 500\nset atom 2 vx -500\nfix 1 all nve/sphere\ntimestep 0.0001\n\
         dump d all custom 1 out.dump id x\nrun 100\n"
    );
    let (code, text, dir) = run_script("fast", &s);
    assert!(
        text.contains("WARNING: Impact speed 5.0000e2 (of the fastest atom)"),
        "{text}"
    );
    assert!(text.contains("may pass through each other"), "{text}");
    // While running: the pair is named and the run stops the step it
    // passes the limit. Closing at 1000 m/s (0.1 per step) from centres 2
    // apart, they touch at step 10 and the overlap reaches 1 radius (0.5)
    // at step 15, just short of it as the spring has slowed them a little:
    // step 16 (overlap 0.6 = 1.2 radii) stops the run.
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("ERROR: Atoms 1 and 2 overlap by "), "{text}");
    assert!(
        text.contains("at step 16, faster than their contact can stop them: spheres are passing through each other"),
        "{text}"
    );
    let dump = std::fs::read_to_string(dir.join("out.dump")).unwrap();
    // Frames 0 to 15, written before the failing step.
    assert_eq!(dump.matches("ITEM: TIMESTEP").count(), 16, "{dump}");
    assert!(text.contains("overlap by 1.198 radii"), "{text}");
}

#[test]
fn overlapped_start_relaxes_with_a_warning() {
    // Two spheres created 0.3 apart (overlap 1.4 radii) and closing at
    // 5 m/s: a dense random start, squeezed rather than hit. The closing
    // energy (0.5 * 0.262 * 25 = 3.3) is far below what the spring can
    // still absorb (0.4 * kn * 0.5 * (1 - 0.7^2.5) = 857): LAMMPS relaxes
    // it, and so does lmpgran, with a warning.
    let s = format!(
        "{BOX}{SOFT}\
         create_atoms 1 single 5 5 5\ncreate_atoms 1 single 5.3 5 5\nset type 1 diameter 1 density 1\n\
         set atom 1 vx 5\nfix 1 all nve/sphere\ntimestep 0.0001\nrun 50\n"
    );
    let (code, text, _) = run_script("overlapped_start", &s);
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("WARNING: Atoms 1 and 2 overlap by 1.4"),
        "{text}"
    );
    assert!(
        text.contains("too slow to pass through, but deeper than the Hertz model describes"),
        "{text}"
    );
}

/// Largest relative deviation of emech from its first value over the thermo
/// rows (40 per run) of an undamped, frictionless run.
fn energy_drift(name: &str, setup: &str, dt: f64, steps: i64) -> f64 {
    let every = steps / 40;
    let s = format!(
        "{BOX}pair_style gran/hertz/history 7259.25925925926 NULL 0 NULL 0 0\npair_coeff * *\n{setup}\
         fix 1 all nve/sphere\ntimestep {dt}\nthermo {every}\nthermo_style custom step emech\n\
         thermo_modify format float %.16e\nrun {steps}\n"
    );
    let (code, text, _) = run_script(name, &s);
    assert_eq!(code, 0, "{text}");
    let rows: Vec<f64> = text
        .lines()
        .skip_while(|l| !l.starts_with("Step "))
        .skip(1)
        .take_while(|l| !l.starts_with("Loop"))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    assert!(rows.len() > 40);
    rows.iter()
        .map(|e| ((e - rows[0]) / rows[0]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn undamped_frictionless_two_spheres_conserve_energy_to_dt_squared() {
    let two = "create_atoms 1 single 4 5 5\ncreate_atoms 1 single 5.2 5.1 5\nset type 1 diameter 1 density 1\n\
               set atom 1 vx 1\nset atom 2 vx -1\n";
    let e1 = energy_drift("energy_dt1", two, 2e-4, 2000);
    let e2 = energy_drift("energy_dt2", two, 1e-4, 4000);
    println!("two spheres: relative energy error {e1:e} at dt, {e2:e} at dt/2");
    assert!(e1 < 1e-4, "{e1}");
    assert!(e2 < e1 / 3.0, "error must shrink ~dt^2: {e1:e} -> {e2:e}");
}

#[test]
fn undamped_frictionless_small_pack_conserves_energy_to_dt_squared() {
    let pack = "create_atoms 1 random 150 99 NULL\nset type 1 diameter 1 density 1\n";
    let e1 = energy_drift("pack_dt1", pack, 2e-4, 1000);
    let e2 = energy_drift("pack_dt2", pack, 1e-4, 2000);
    println!("small pack: relative energy error {e1:e} at dt, {e2:e} at dt/2");
    assert!(e1 < 1e-2, "{e1}");
    assert!(e2 < e1 / 3.0, "error must shrink ~dt^2: {e1:e} -> {e2:e}");
}

#[test]
fn energy_growth_with_no_source_stops_the_run() {
    // E = 1e9, undamped, dt = 1e-3: the contact is not resolved and the
    // collision creates energy; the first thermo row after it stops the run.
    let s = format!(
        "{BOX}pair_style gran/hertz/history 725925925.925926 NULL 0 NULL 0 0\npair_coeff * *\n\
         create_atoms 1 single 4 5 5\ncreate_atoms 1 single 5.05 5 5\nset type 1 diameter 1 density 1\n\
         set atom 1 vx 1\nset atom 2 vx -1\nfix 1 all nve/sphere\ntimestep 0.001\nthermo 1\nrun 100\n"
    );
    let (code, text, _) = run_script("energy_growth", &s);
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("ERROR: Mechanical energy grew from 5.235988e-1"),
        "{text}"
    );
    assert!(
        text.contains("with no energy source - simulation unstable (fastest atom"),
        "{text}"
    );
}

#[test]
fn damped_collision_reports_dissipated_energy() {
    let s = format!(
        "{BOX}{SOFT}\
         create_atoms 1 single 4 5 5\ncreate_atoms 1 single 5.2 5 5\nset type 1 diameter 1 density 1\n\
         set atom 1 vx 1\nset atom 2 vx -1\nfix 1 all nve/sphere\ntimestep 0.0001\nthermo 4000\n\
         thermo_style custom step ke emech edissip\nthermo_modify format float %.10e\nrun 4000\n"
    );
    let (code, text, _) = run_script("dissip", &s);
    assert_eq!(code, 0, "{text}");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.starts_with("Step "))
        .skip(1)
        .take_while(|l| !l.starts_with("Loop"))
        .map(|l| {
            l.split_whitespace()
                .skip(1)
                .map(|w| w.parse().unwrap())
                .collect()
        })
        .collect();
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    assert_eq!(first[2], 0.0);
    // The thesis's gamma_n uses LAMMPS's log(), which is base 10, so the
    // restitution is weaker than the 0.66 it names: about 0.92 of the
    // kinetic energy survives the collision (0.96 in velocity).
    let kept = last[0] / first[0];
    assert!((0.90..0.94).contains(&kept), "kept {kept}");
    assert!(last[2] > 0.05 * first[1]);
    assert!((last[2] - (first[1] - last[1])).abs() < 1e-9 * first[1]);
}

#[test]
fn elastic_energy_of_a_pair_and_a_wall_contact_is_hertz_by_hand() {
    // Two spheres (radius 0.5) overlapping by 0.1 and a third pressed 0.1
    // into a flat region wall: 2/5 kn sqrt(Reff) delta^(5/2) each, with
    // Reff = 0.25 for the pair and the radius for the wall. No shear yet.
    let kn = 7259.25925925926;
    let s = format!(
        "{BOX}{SOFT}region floor block 0 10 0 10 1 10 side in units box\n\
         fix w all wall/gran/region hertz/history {kn} 2000 19.1 9.5 0.5 1 region floor\n\
         create_atoms 1 single 4 5 5\ncreate_atoms 1 single 4.9 5 5\ncreate_atoms 1 single 8 5 1.4\n\
         set type 1 diameter 1 density 1\nthermo_style custom step eelastic\n\
         thermo_modify format float %.17g\nrun 0\n"
    );
    let (code, text, _) = run_script("elastic_by_hand", &s);
    assert_eq!(code, 0, "{text}");
    let row = text
        .lines()
        .skip_while(|l| !l.starts_with("Step "))
        .nth(1)
        .expect("a thermo row");
    let got: f64 = row.split_whitespace().nth(1).unwrap().parse().unwrap();
    let delta: f64 = 0.1;
    let want = 0.4 * kn * (0.25f64.sqrt() + 0.5f64.sqrt()) * delta.powf(2.5);
    assert!(((got - want) / want).abs() < 1e-12, "{got} against {want}");
}
