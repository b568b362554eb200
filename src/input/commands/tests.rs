//! Each command family's errors, with LAMMPS's words, and what the
//! accepted commands leave in the scene.

use crate::input::Interpreter;
use crate::output::log::Log;

const PRELUDE: &str = "units si\natom_style sphere\nboundary p p f\nregion box block 0 10 0 10 0 10\ncreate_box 1 box\n";

fn quiet() -> Interpreter {
    let mut log = Log::new();
    log.screen = None;
    log.echo_log = false;
    Interpreter::new(log)
}

/// The message `script` stops with (without its location).
fn error_of(script: &str) -> String {
    let mut it = quiet();
    match it.source("t.in", script) {
        Ok(()) => panic!("script ran without error:\n{script}"),
        Err(crate::error::LmpError::Command { message, .. }) => message,
        Err(e) => panic!("not a command error: {e}"),
    }
}

fn check(cases: &[(&str, &str)]) {
    for (script, want) in cases {
        assert_eq!(&error_of(script), want, "script:\n{script}");
    }
}

fn with_prelude(s: &str) -> String {
    format!("{PRELUDE}{s}")
}

#[test]
fn setup_commands() {
    check(&[
        ("units si extra\n", "Illegal units command"),
        ("dimension 3 3\n", "Illegal dimension command"),
        (
            "timestep abc\n",
            "Expected floating point parameter instead of 'abc' in input script or data file",
        ),
        (
            &with_prelude("units lj\n"),
            "Units command after simulation box is defined",
        ),
    ]);
}

#[test]
fn region_and_atom_commands() {
    check(&[
        ("region r block 0 1 0 1\n", "Illegal region command"),
        (
            "create_atoms 1 single 0 0 0\n",
            "Create_atoms command before simulation box is defined",
        ),
        (
            &with_prelude("region box block 0 1 0 1 0 1\n"),
            "Reuse of region ID box",
        ),
        (
            &with_prelude("set type 1 diameter\n"),
            "Illegal set command",
        ),
    ]);
}

#[test]
fn interaction_commands() {
    check(&[
        (
            &with_prelude("pair_style gran/hertz/history 1 2\n"),
            "Illegal pair_style command",
        ),
        (
            &with_prelude("pair_coeff * *\n"),
            "Pair_coeff command before pair_style is defined",
        ),
        (
            &with_prelude("pair_style gran/hooke 1 NULL 1 NULL 0.5 1\n"),
            "Pair style gran/hooke is valid in LAMMPS but not supported by lmpgran",
        ),
        (
            &with_prelude("pair_style lj/cut 2.5\n"),
            "Unrecognized pair style 'lj/cut'",
        ),
        (&with_prelude("neighbor 0.1\n"), "Illegal neighbor command"),
    ]);
}

#[test]
fn fix_commands() {
    check(&[
        (&with_prelude("fix 1 all\n"), "Illegal fix command"),
        (
            &with_prelude("fix 1 mobile nve/sphere\n"),
            "Could not find fix group ID",
        ),
        (
            &with_prelude("fix 1 all frobnicate\n"),
            "Unrecognized fix style 'frobnicate'",
        ),
        (
            &with_prelude("fix 1 all nve\n"),
            "Fix style nve is valid in LAMMPS but not supported by lmpgran",
        ),
        (
            &with_prelude("fix 1 all viscous\n"),
            "Illegal fix viscous command",
        ),
        (
            &with_prelude("fix 1 all gravity 1 vector 0 0\n"),
            "Illegal fix gravity command",
        ),
        (
            &with_prelude(
                "fix 1 all wall/gran/region hertz/history 1 NULL 1 NULL 0.5 1 region nowhere\n",
            ),
            "Region ID for fix wall/gran/region does not exist",
        ),
        (
            &with_prelude("fix 1 all nve/sphere\nfix 1 all viscous 1\n"),
            "Replacing a fix, but new style != old style",
        ),
        (
            &with_prelude("unfix 1\n"),
            "Could not find fix ID to delete",
        ),
    ]);
    // Replacing a fix keeps its place; unfix removes it.
    let mut it = quiet();
    it.source(
        "t.in",
        &with_prelude("fix a all viscous 1\nfix b all nve/sphere\nfix a all viscous 2\nunfix b\n"),
    )
    .unwrap();
    let ids: Vec<&str> = it.sys.scene.fixes.iter().map(|f| f.id()).collect();
    assert_eq!(ids, ["a"]);
    assert!(it.sys.scene.fixes[0].describe().contains("drag -2"));
}

#[test]
fn output_commands() {
    check(&[
        (
            "thermo 1.5\n",
            "Expected integer parameter instead of '1.5' in input script or data file",
        ),
        (
            "thermo_style custom step bogus\n",
            "Unknown keyword 'bogus' in thermo_style custom command",
        ),
        (
            &with_prelude("dump d all custom 10\n"),
            "Illegal dump command",
        ),
        (&with_prelude("undump d\n"), "Could not find undump ID"),
    ]);
}

#[test]
fn control_commands() {
    check(&[
        ("variable a equal 1 2\n", "Illegal variable command"),
        ("run\n", "Illegal run command"),
        ("run 10\n", "Run command before simulation box is defined"),
        (&with_prelude("run -1\n"), "Invalid run command N value"),
        (
            "include nowhere.in\n",
            "Cannot open input script nowhere.in: No such file or directory",
        ),
    ]);
}

#[test]
fn styles_parse_their_own_words() {
    let wall = "fix w all wall/gran/region hertz/history 7000 NULL 30 NULL 0.5 1";
    check(&[
        (&with_prelude(&format!("{wall} region\n")), "Illegal fix wall/gran command"),
        (&with_prelude(&format!("{wall}\n")), "Illegal fix wall/gran command"),
        (
            &with_prelude(&format!("{wall} xplane 0 1\n")),
            "fix wall/gran/region needs 'region ID' (wall styles xplane ... are not supported by lmpgran)",
        ),
        (&with_prelude("pair_style gran/hertz/history 7000 NULL 30 NULL 0.5 1 damp\n"), "Illegal pair_style command"),
    ]);
    // One parser for both: the wall's model is the pair style's.
    let mut it = quiet();
    it.source(
        "t.in",
        &with_prelude(&format!(
            "pair_style gran/hertz/history 7000 NULL 30 NULL 0.5 1 limit_damping\n{wall} limit_damping region box\n"
        )),
    )
    .unwrap();
    let pair = it.sys.scene.pair.clone().unwrap();
    assert!(pair.limit_damping && pair.kt == 7000.0 * 2.0 / 7.0);
    assert!(it.sys.scene.fixes[0]
        .describe()
        .starts_with("hertz/history kn 7000 kt 2000"));
}

#[test]
fn restart_commands() {
    check(&[
        (
            "write_restart r\n",
            "Write_restart command before simulation box is defined",
        ),
        (
            &with_prelude("write_restart\n"),
            "Illegal write_restart command",
        ),
        (
            &with_prelude("write_restart r.% fileper 2\n"),
            "write_restart keyword fileper is for multiple processes; lmpgran writes one file",
        ),
        (
            &with_prelude("read_restart r\n"),
            "Cannot read_restart after simulation box is defined",
        ),
        ("read_restart\n", "Illegal read_restart command"),
        (
            "read_restart nowhere.restart\n",
            "Cannot open restart file nowhere.restart: No such file or directory",
        ),
        ("restart\n", "Illegal restart command"),
        ("restart 100\n", "Illegal restart command"),
        ("restart 0 file\n", "Illegal restart command"),
        ("restart 100 a b c\n", "Illegal restart command"),
        (
            "restart v_n file\n",
            "restart with a variable interval is not supported by lmpgran",
        ),
    ]);
    let mut it = quiet();
    it.source("t.in", "restart 100 file\nrestart 50 a b\n")
        .unwrap();
    let r = it.restart_every.clone().unwrap();
    assert_eq!(r.single, Some((100, "file.*".to_string())));
    assert_eq!(r.double, Some((50, ["a".to_string(), "b".to_string()])));
    it.source("t.in", "restart 0\n").unwrap();
    assert!(it.restart_every.is_none());
}

/// Texts Debian's LAMMPS 29Sep2021 prints for the same scripts.
#[test]
fn formula_errors_as_lammps() {
    check(&[
        (
            "print \"$(ternary(1,2,3))\"\n",
            "Invalid math/group/special function 'ternary()'in variable formula",
        ),
        (
            "variable a equal foo(1)\nprint \"${a}\"\n",
            "Variable a: Invalid math/group/special function 'foo()'in variable formula",
        ),
        (
            "print \"$(min(1,2))\"\n",
            "Invalid special function in variable formula",
        ),
        (
            "print \"$(max(1,2))\"\n",
            "Invalid special function in variable formula",
        ),
        (
            "print \"$(min(1))\"\n",
            "Invalid special function in variable formula",
        ),
        (
            "variable a equal sqrt(1,2)\nprint \"${a}\"\n",
            "Variable a: Invalid math function in variable formula",
        ),
        (
            "variable a equal 1/0\nprint \"${a}\"\n",
            "Variable a: Divide by 0 in variable formula",
        ),
        (
            "variable a equal v_b\nvariable b equal v_a\nprint \"${a}\"\n",
            "Variable a: has a circular dependency",
        ),
        (
            "run 10 extra_word\n",
            "Run command before simulation box is defined",
        ),
        (&with_prelude("run 10 extra_word\n"), "Illegal run command"),
        (&with_prelude("run 10 pre maybe\n"), "Illegal run command"),
        (&with_prelude("run 10 start\n"), "Illegal run command"),
        (
            &with_prelude("pair_coeff * *\n"),
            "Pair_coeff command before pair_style is defined",
        ),
        (
            "print \"$(stagger(3,10))\"\n",
            "Invalid math function in variable formula",
        ),
        (
            "print \"$(stride(5,1,1))\"\n",
            "Invalid math function in variable formula",
        ),
        (
            "print \"$(logfreq(1,10,10))\"\n",
            "Invalid math function in variable formula",
        ),
        (
            "print \"$(random(0,1,0))\"\n",
            "Invalid math function in variable formula",
        ),
        (
            "print \"$(normal(0,-1,5))\"\n",
            "Invalid math function in variable formula",
        ),
        (
            "print \"$(random(0,1,900000001))\"\n",
            "Invalid seed for Marsaglia random # generator",
        ),
    ]);
}

#[test]
fn atof_reads_leading_numbers() {
    use crate::input::variable::c_atof;
    assert_eq!(c_atof("2+3"), 2.0);
    assert_eq!(c_atof("1e-3x"), 1e-3);
    assert_eq!(c_atof("  -4.5e"), -4.5);
    assert_eq!(c_atof("abc"), 0.0);
    assert_eq!(c_atof("0.123456789012345"), 0.123456789012345);
}

/// What `print` lines of `script` printed (the screen captured).
fn printed(script: &str) -> Vec<String> {
    #[derive(Clone, Default)]
    struct Screen(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);
    impl std::io::Write for Screen {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let screen = Screen::default();
    let mut log = Log::new();
    log.screen = Some(Box::new(screen.clone()));
    log.echo_screen = false;
    log.echo_log = false;
    let mut it = Interpreter::new(log);
    it.source("t.in", script).expect("script runs");
    it.log.flush_all();
    let text = String::from_utf8_lossy(&screen.0.lock().unwrap()).to_string();
    text.lines()
        .filter(|l| {
            l.starts_with("P ")
                || (!l.trim().is_empty() && l.split_whitespace().all(|w| w.parse::<f64>().is_ok()))
        })
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect()
}

#[test]
fn file_internal_and_world_variables() {
    let dir = std::env::temp_dir().join(format!("lmpgran-filevar-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("v.txt");
    std::fs::write(&path, "# head\n 1.5 words\n\n2e1 # c\n").unwrap();
    let p = path.display();
    // next() gives the current value and reads on; past the end the
    // variable is gone, as LAMMPS deletes it.
    let got = printed(&format!(
        "variable f file {p}\nprint \"P ${{f}}\"\nprint \"P $(next(f)) ${{f}}\"\nprint \"P $(next(f)) $(is_defined(variable,f))\"\nvariable n internal 3\nvariable n internal 4\nvariable w world 7\nprint \"P $(v_n*2) ${{w}}\"\n"
    ));
    assert_eq!(got, ["P 1.5", "P 1.5 2e1", "P 20 0", "P 6 7"]);
    check(&[
        (
            &format!("variable f file {p}\nprint \"$(next(f)+next(f)+next(f))\"\n"),
            "Variable ID 'f' in variable formula does not exist",
        ),
        (
            "variable f file /nonexistent/x\n",
            "Cannot open file variable file /nonexistent/x: No such file or directory",
        ),
        ("variable t timer\n", "Illegal variable command"),
        (
            "variable w world 1 2\n",
            "World variable count doesn't match # of partitions",
        ),
        (
            "variable p python f\n",
            "Variable style python is valid in LAMMPS but not supported by lmpgran",
        ),
        (
            "variable a equal 1\nvariable a string 2\n",
            "Cannot redefine variable as a different style",
        ),
        (
            "variable x format a %d\n",
            "Incorrect conversion in format string",
        ),
        (
            "variable a index 1\nprint \"$(next(a))\"\n",
            "Variable a: Invalid variable style in special function next",
        ),
    ]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ramp_and_friends_follow_the_run() {
    let base = format!(
        "{PRELUDE}create_atoms 1 single 5 5 5\nset atom 1 diameter 1 density 1\ncomm_modify vel yes\npair_style gran/hertz/history 1000 NULL 0 NULL 0.5 0\npair_coeff * *\ntimestep 0.5\n"
    );
    // ramp from step 0 (start) to 20 (stop) at step 5: a quarter of the way.
    let got = printed(&format!(
        "{base}variable r equal ramp(0,8)\nvariable d equal vdisplace(1,2)\nvariable e equal elaplong\nthermo_style custom step v_r v_d v_e\nrun 5 start 0 stop 20\nprint \"P $(step)\"\n"
    ));
    assert_eq!(got, ["0 0 1 0", "5 2 6 5", "P 5"]);
    check(&[
        (
            &format!("{base}print \"$(ramp(0,1))\"\n"),
            "Cannot use ramp in variable formula between runs",
        ),
        (
            &format!("{base}run 1 start 2\n"),
            "Run command start value is after start of run",
        ),
        (
            &format!("{base}run 5 stop 3\n"),
            "Run command stop value is before end of run",
        ),
        (
            &format!("{base}run 5 stop -3\n"),
            "Invalid run command start/stop value",
        ),
        (
            &format!("{base}print \"$(elapsed)\"\n"),
            "This variable thermo keyword cannot be used between runs",
        ),
        (
            &format!("{base}print \"$(temp)\"\n"),
            "Thermo keyword in variable requires thermo to use/init temp",
        ),
        (
            &format!("{base}run 0\nprint \"$(pe)\"\nthermo_style custom step\nprint \"$(pe)\"\n"),
            "Thermo keyword in variable requires thermo to use/init pe",
        ),
    ]);
}
