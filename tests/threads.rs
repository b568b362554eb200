//! Results do not depend on the number of threads or on the chunks: every
//! force sum is formed in LAMMPS's order whatever the chunking, and 1 and 2
//! threads chunk the 30000 atoms differently (15 x 2000 and 16 x 1888), so
//! identical bits check both.

mod common;
use common::*;
use std::process::Command;

#[test]
fn one_and_two_threads_write_identical_dumps() {
    let src = std::fs::read_to_string(shared_inputs().join("thesis_a1.in")).unwrap();
    let short = src
        .replace("run 600000", "run 300")
        .replace("run 5000000", "run 0")
        .replace(
            "dump 1 all custom ${dumpfreq} ${name}.dump &",
            "dump t all custom 100 t.dump id x y z vx vy vz fx fy fz omegax omegay omegaz\n\
         dump_modify t format float %.17g\ndump 1 all custom ${dumpfreq} ${name}.dump &",
        );
    let mut dumps = Vec::new();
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
    }
    assert!(dumps[0].matches("ITEM: TIMESTEP").count() == 4);
    assert!(dumps[0] == dumps[1], "1-thread and 2-thread dumps differ");
}
