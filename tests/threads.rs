//! Results do not depend on the number of threads or on the chunks: every
//! force sum is formed in LAMMPS's order whatever the chunking, and 1 and 2
//! threads chunk the 30000 atoms differently (15 x 2000 and 16 x 1888), so
//! identical bits check both. The energy audit's parallel sums (thermo
//! `eelastic`, `emech`) are compared too, at 17 digits.

mod common;
use common::*;
use std::process::Command;

#[test]
fn one_and_two_threads_write_identical_dumps() {
    let src = std::fs::read_to_string(shared_inputs().join("thesis_a1.in")).unwrap();
    let short = edited(
        &src,
        &[
            ("run 600000", "run 300"),
            ("run 5000000", "run 0"),
            (
                "thermo_style custom step cpu atoms ke",
                "thermo 100\nthermo_style custom step atoms ke eelastic emech\n\
                 thermo_modify format float %.17g",
            ),
            (
                "dump 1 all custom ${dumpfreq} ${name}.dump &",
                "dump t all custom 100 t.dump id x y z vx vy vz fx fy fz omegax omegay omegaz\n\
                 dump_modify t format float %.17g\ndump 1 all custom ${dumpfreq} ${name}.dump &",
            ),
        ],
    );
    let (mut dumps, mut energies) = (Vec::new(), Vec::new());
    for threads in ["1", "2"] {
        let dir = scratch(&format!("threads{threads}"));
        std::fs::write(dir.join("in.lmp"), &short).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_lmpgran"))
            .args(["-in", "in.lmp", "-screen", "none"])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dumps.push(std::fs::read_to_string(dir.join("t.dump")).unwrap());
        energies.push(thermo_rows(
            &std::fs::read_to_string(dir.join("log.lammps")).unwrap(),
        ));
    }
    // Steps 0-300 every 100, then the run 0: the elastic energy is there
    // (the random start overlaps) and sums over many blocks of candidates.
    assert_eq!(energies[0].len(), 5, "{:?}", energies[0]);
    let elastic: f64 = energies[0][1][3].parse().unwrap();
    assert!(elastic > 0.0, "{:?}", energies[0][1]);
    assert!(
        energies[0] == energies[1],
        "1-thread and 2-thread energies differ"
    );
    assert!(dumps[0].matches("ITEM: TIMESTEP").count() == 4);
    assert!(dumps[0] == dumps[1], "1-thread and 2-thread dumps differ");
}
