//! Errors a user can cause: each stops with a LAMMPS-style message naming
//! the script line, a non-zero exit, and never a panic.

mod common;
use common::*;

#[test]
fn verbatim_appendix_stops_on_rho_line() {
    let dir = scratch("verbatim");
    let src = shared_inputs().join("thesis_a1.verbatim.in");
    let out = lmpgran(&dir, &["-in", src.to_str().unwrap(), "-echo", "none"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text.contains("ERROR: Substitution for illegal variable rho"),
        "{text}"
    );
    assert!(text.contains("thesis_a1.verbatim.in:76)"), "{text}");
    assert!(
        text.contains(
            "Last command: variable max_mass equal ${density}*4.0/3.0*${PI}*${rho}*${rho}*${rho}"
        ),
        "{text}"
    );
}

const PRELUDE: &str = "units si\natom_style sphere\nboundary p p f\nregion box block 0 10 0 10 0 10\ncreate_box 1 box\n";

#[test]
fn malformed_scripts_give_lammps_errors() {
    let cases: &[(&str, &str, usize)] = &[
        ("frobnicate 1 2\n", "Unknown command: frobnicate 1 2", 1),
        ("units si extra\n", "Illegal units command", 1),
        ("variable a equal 1 2\n", "Illegal variable command", 1),
        (
            "print ${nope}\n",
            "Substitution for illegal variable nope",
            1,
        ),
        ("print $(1+)\n", "Invalid syntax in variable formula", 1),
        (
            "timestep abc\n",
            "Expected floating point parameter instead of 'abc'",
            1,
        ),
        (
            "thermo 1.5\n",
            "Expected integer parameter instead of '1.5'",
            1,
        ),
        (
            "variable s string \"unbalanced\n",
            "Unbalanced quotes in input line",
            1,
        ),
        (
            "variable x equal 1/0\nprint ${x}\n",
            "Divide by 0 in variable formula",
            2,
        ),
        (
            "thermo_style custom step bogus\n",
            "Unknown keyword 'bogus' in thermo_style custom command",
            1,
        ),
        (
            "atom_style atomic\n",
            "Atom style atomic is valid in LAMMPS but not supported by lmpgran",
            1,
        ),
        ("units real\n", "not supported by lmpgran", 1),
        (
            "region r sphere 0 0 0 1\n",
            "Region style sphere is valid in LAMMPS but not supported",
            1,
        ),
        ("region r block 0 1 0 1\n", "Illegal region command", 1),
        (
            "region r block 1 0 0 1 0 1\n",
            "Illegal region block command",
            1,
        ),
        (
            "run 10\n",
            "Run command before simulation box is defined",
            1,
        ),
        (
            "create_atoms 1 random 10 1 nope\n",
            "Create_atoms command before simulation box is defined",
            1,
        ),
    ];
    for (k, (script, msg, line)) in cases.iter().enumerate() {
        let (code, text, _) = run_script(&format!("err{k}"), script);
        assert_eq!(code, 1, "script {script:?} gave exit {code}: {text}");
        assert!(
            text.contains(msg),
            "script {script:?}: expected '{msg}' in:\n{text}"
        );
        assert!(
            text.contains(&format!("in.test:{line})")),
            "script {script:?}: no line {line} in:\n{text}"
        );
        assert!(!text.contains("panicked"), "{text}");
    }
    // Errors that need a box first.
    let after_box: &[(&str, &str)] = &[
        (
            "fix 1 all nvt temp 1 1 1\n",
            "Fix style nvt is valid in LAMMPS but not supported by lmpgran",
        ),
        (
            "fix 1 all bogus/style\n",
            "Unrecognized fix style 'bogus/style'",
        ),
        (
            "pair_style lj/cut 2.5\n",
            "Unrecognized pair style 'lj/cut'",
        ),
        (
            "pair_style gran/hertz/history 1 NULL 1 NULL 0.5\n",
            "Illegal pair_style command",
        ),
        (
            "fix w all wall/gran/region hertz/history 1 NULL 1 NULL 0.5 1 region nope\n",
            "Region ID for fix wall/gran/region does not exist",
        ),
        ("unfix 7\n", "Could not find fix ID to delete"),
        (
            "dump d all custom 10 x.dump id bogus\n",
            "Invalid attribute bogus in dump custom command",
        ),
        (
            "dump d all atom 10 x.dump\n",
            "Dump style atom is valid in LAMMPS but not supported",
        ),
        (
            "create_atoms 1 random 10 1 nope\n",
            "Create_atoms region ID does not exist",
        ),
        (
            "create_box 1 box\n",
            "Cannot create_box after simulation box is defined",
        ),
        (
            "fix g all gravity 1 vector 0 0 0\n",
            "zero direction vector",
        ),
        (
            "pair_style gran/hertz/history 1 NULL 1 NULL 0.5 1\nrun 1\n",
            "All pair coeffs are not set",
        ),
    ];
    for (k, (script, msg)) in after_box.iter().enumerate() {
        let (code, text, _) = run_script(&format!("errbox{k}"), &format!("{PRELUDE}{script}"));
        assert_eq!(code, 1, "script {script:?} gave exit {code}: {text}");
        assert!(
            text.contains(msg),
            "script {script:?}: expected '{msg}' in:\n{text}"
        );
        assert!(!text.contains("panicked"), "{text}");
    }
}

#[test]
fn lost_atoms_are_an_error_by_default_and_a_warning_with_lost_warn() {
    let body = "pair_style gran/hertz/history 1000 NULL 0 NULL 0.5 1\npair_coeff * *\nneighbor 0.2 bin\ncomm_modify vel yes\n\
                create_atoms 1 single 5 5 0.3\nset type 1 diameter 0.5 density 1\nfix 1 all nve/sphere\n\
                fix g all gravity 9.8 vector 0 0 -1\ntimestep 0.001\nthermo 100\n";
    let (code, text, _) = run_script("lost_error", &format!("{PRELUDE}{body}run 1000\n"));
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("ERROR: Lost atoms: original 1 current 0"),
        "{text}"
    );
    let (code, text, _) = run_script(
        "lost_warn",
        &format!("{PRELUDE}{body}thermo_modify lost warn\nrun 1000\n"),
    );
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("WARNING: Lost atoms: original 1 current 0"),
        "{text}"
    );
}

#[test]
fn garbage_input_never_panics() {
    let inputs = [
        "$",
        "${",
        "$(",
        "$((1)",
        "\"\"\"",
        "'",
        "variable",
        "variable a",
        "variable a loop",
        "region",
        "region a block",
        "region a union 1 b",
        "dump",
        "fix",
        "fix a",
        "set",
        "set type",
        "run",
        "run -5",
        "print",
        "thermo_modify format",
        "dump_modify",
        "neigh_modify every",
        "boundary p",
        "boundary x y z",
        "create_atoms",
        "pair_coeff",
        "variable a equal ((((",
        "variable a equal 1\nprint $(v_a:%d)",
        "variable a atom x\nprint ${a}",
        "&",
        "print \"a\"b",
        "include /nonexistent",
        "log /nonexistent/dir/x",
        "\u{00e9}\u{00e9}",
        "print $(count(all))",
    ];
    for (k, s) in inputs.iter().enumerate() {
        let (code, text, _) = run_script(&format!("garbage{k}"), s);
        assert!(code == 0 || code == 1, "input {s:?} exit {code}: {text}");
        assert!(!text.contains("panicked"), "input {s:?}: {text}");
    }
}

/// fix halt `error hard` stops with LAMMPS's message as the error (no loop
/// summary, exit 1); at a run, a deleted or redefined variable and a path
/// with no file system are LAMMPS's init errors. Each checked against
/// Debian LAMMPS's log of the same script.
#[test]
fn fix_halt_hard_and_init_errors() {
    let body =
        "create_atoms 1 single 5 5 5\nset type 1 diameter 1 density 1\nfix 1 all nve/sphere\n\
                variable s equal step\nthermo 10\n";
    let cases = [
        (
            "fix h all halt 3 v_s >= 5 error hard\nrun 20\n",
            "Fix halt condition for fix-id h met on step 6 with value 6",
            7,
            "run 20",
        ),
        (
            "fix h all halt 3 v_s >= 5 error hard message no\nrun 20\n",
            "Fix halt condition for fix-id h met on step 6 with value 6",
            7,
            "run 20",
        ),
        (
            "fix h all halt 3 v_s >= 5\nvariable s delete\nrun 20\n",
            "Could not find fix halt variable name",
            8,
            "run 20",
        ),
        (
            "fix h all halt 3 v_s >= 5\nvariable s delete\nvariable s atom x\nrun 20\n",
            "Fix halt variable is not equal-style variable",
            9,
            "run 20",
        ),
        (
            "fix h all halt 3 diskfree < 5 path /nonexistent\nrun 3\n",
            "Disk limit not supported by OS or illegal path",
            7,
            "run 3",
        ),
        (
            "fix h all halt 3 v_s >= 5 error medium\n",
            "Illegal fix halt command",
            6,
            "fix h all halt 3 v_s >= 5 error medium",
        ),
    ];
    for (k, (script, msg, line, command)) in cases.iter().enumerate() {
        let (code, text, _) = run_script(&format!("halt{k}"), &format!("{PRELUDE}{body}{script}"));
        assert_eq!(code, 1, "{script}: {text}");
        let want = format!(
            "ERROR: {msg} (in.test:{})\nLast command: {command}",
            line + 5
        );
        assert!(
            text.contains(&want),
            "{script}: expected {want:?} in:\n{text}"
        );
        assert!(!text.contains("Loop time"), "{script}: {text}");
    }
    // Soft: the run ends after the step, later runs are skipped (their
    // arguments unread) until `clear`; the script goes on.
    let script = "fix h all halt 3 v_s >= 5 message no\nrun 20\nrun abc\nprint \"at $(step)\"\n";
    let (code, text, _) = run_script("halt_soft", &format!("{PRELUDE}{body}{script}"));
    assert_eq!(code, 0, "{text}");
    assert!(!text.contains("Fix halt condition"), "{text}");
    assert!(
        text.contains("for 6 steps with 1 atoms") && text.contains("at 6"),
        "{text}"
    );
    assert_eq!(text.matches("Loop time").count(), 1, "{text}");
}

/// A count no memory can hold stops with an error naming the line, not an
/// allocation abort. (LAMMPS reads the count with atoi: 1215752192 atoms,
/// its arrays grown until an allocation fails.)
#[test]
fn create_atoms_beyond_memory_is_an_error() {
    let script =
        "units si\natom_style sphere\nboundary p p f\nregion box block 0 1e9 0 1e9 0 1e9\n\
                  create_box 1 box\ncreate_atoms 1 random 100000000000 123 NULL\n";
    let (code, text, _) = run_script("create_atoms_huge", script);
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("ERROR: create_atoms would need 1.6e+04 GB for 1e+11 atoms ("),
        "{text}"
    );
    assert!(text.contains("in.test:6)"), "{text}");
    assert!(
        !text.contains("panicked") && !text.contains("memory allocation"),
        "{text}"
    );
}

/// Bin counts LAMMPS 29Sep2021 refuses are refused with its words and the
/// `run` line (measured on Debian's build): a cutoff far beyond a box with
/// fixed walls ("Cannot use neighbor bins - box size << cutoff"; periodic,
/// LAMMPS fails allocating its 1e8 ghost swaps: refused here alike), and
/// a few atoms in a 1e9 box ("Too many atom sorting bins", checked first).
/// A huge box with a cutoff LAMMPS accepts (1e5 in a 1e6 box) runs, with
/// bounded bins.
#[test]
fn huge_cutoffs_and_sparse_boxes_as_lammps() {
    let body = "create_atoms 1 single 5 5 5\nset type 1 diameter 1 density 1\n\
                pair_style gran/hertz/history 1000 NULL 0 NULL 0.5 1\npair_coeff * *\n\
                comm_modify vel yes\nfix 1 all nve/sphere\n";
    let far = format!("{PRELUDE}{body}neighbor 1e9 bin\nrun 1\n");
    let walls = far.replace("boundary p p f", "boundary f f f");
    let sparse = |side: &str, skin: &str| {
        format!(
            "units si\natom_style sphere\nboundary f f f\nregion box block 0 {side} 0 {side} 0 {side}\n\
             create_box 1 box\ncreate_atoms 1 single 1 1 1\n\
             create_atoms 1 single 999999 999999 999999\n\
             create_atoms 1 single 1 999999 1\nset type 1 diameter 1 density 1\n\
             pair_style gran/hertz/history 1000 NULL 0 NULL 0.5 1\npair_coeff * *\n\
             comm_modify vel yes\nfix 1 all nve/sphere\nneighbor {skin} bin\nrun 1\n"
        )
    };
    let cases = [
        (
            "far_cutoff",
            far.clone(),
            "ERROR: Cannot use neighbor bins - box size << cutoff (in.test:13)",
        ),
        (
            "far_cutoff_walls",
            walls,
            "ERROR: Cannot use neighbor bins - box size << cutoff (in.test:13)",
        ),
        (
            "sparse_box",
            sparse("1e9", "0.3"),
            "ERROR: Too many atom sorting bins (in.test:15)",
        ),
    ];
    for (name, script, want) in &cases {
        let (code, text, _) = run_script(name, script);
        assert_eq!(code, 1, "{name}: {text}");
        assert!(text.contains(want), "{name}: {text}");
        assert!(!text.contains("panicked"), "{name}: {text}");
    }
    let (code, text, _) = run_script("sparse_accepted", &sparse("1e6", "1e5"));
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("Loop time of"), "{text}");
    assert!(text.contains("for 1 steps with 3 atoms"), "{text}");
}

/// Values as Debian's LAMMPS 29Sep2021 prints them for this script: its
/// constants, and `v_name` read back from the `%.15g` text (`atof`).
#[test]
fn formula_constants_and_variable_references_as_lammps() {
    let script = "print \"$(PI:%.18g) $(version) $(on) $(off) $(true) $(false) $(yes) $(no)\"
variable kn equal 7259.25925925926
print \"$(v_kn/2:%.18g)\"
variable k2 equal 1/3
print \"$(v_k2*3:%.18g)\"
variable s string 2+3
print \"$(v_s:%.18g)\"
variable i index 1e-3x
print \"$(v_i:%.18g)\"
variable p equal PI
print \"${p}\"
";
    let (code, text, _) = run_script("formula_values", script);
    assert_eq!(code, 0, "{text}");
    let want = "3.14159265358979312 20210929 1 0 1 0 1 0\n3629.62962962963002\n0.99999999999999889\n2\n0.00100000000000000002\n3.14159265358979\n";
    assert!(text.contains(want), "{text}");
}

/// Deep nesting is a LAMMPS-style error naming the line, never a stack
/// overflow; moderate nesting and long flat sums still evaluate (LAMMPS
/// prints 1 and 200000 for these, and crashes on 200000 parentheses).
#[test]
fn deep_formulas_are_errors_not_crashes() {
    let nest =
        |open: &str, n: usize, close: &str| format!("{}1{}", open.repeat(n), close.repeat(n));
    let deep: &[(String, &str)] = &[
        (
            format!(
                "variable a equal {}\nprint ${{a}}\n",
                nest("(", 200000, ")")
            ),
            "ERROR: Variable a: Variable formula nested more than 2000 levels deep (in.test:2)",
        ),
        (
            format!("variable a equal {}\nprint ${{a}}\n", nest("-", 200000, "")),
            "ERROR: Variable a: Variable formula nested more than 2000 levels deep (in.test:2)",
        ),
        (
            format!("print \"$({})\"\n", nest("1+(", 200000, ")")),
            "ERROR: Variable formula nested more than 2000 levels deep (in.test:1)",
        ),
        (
            format!("print \"{}\"\n", nest("$(", 200000, ")")),
            "ERROR: Invalid syntax in variable formula (in.test:1)",
        ),
    ];
    for (k, (script, msg)) in deep.iter().enumerate() {
        let (code, text, _) = run_script(&format!("deep{k}"), script);
        assert_eq!(code, 1, "case {k}: {}", &text[..text.len().min(300)]);
        assert!(
            text.contains(msg),
            "case {k}: {}",
            &text[..text.len().min(300)]
        );
    }
    let ok = format!(
        "variable a equal {}\nprint ${{a}}\nvariable b equal {}\nprint ${{b}}\nprint \"$({})\"\n",
        nest("(", 2000, ")"),
        vec!["1"; 200000].join("+"),
        nest("sqrt(", 2000, ")")
    );
    let (code, text, _) = run_script("deep_ok", &ok);
    assert_eq!(code, 0, "{}", &text[..text.len().min(300)]);
    assert!(
        text.contains("\n1\n200000\n1\n"),
        "{}",
        &text[..text.len().min(300)]
    );
    // Thermo evaluates on a worker thread, with a smaller stack.
    let run = format!(
        "{PRELUDE}comm_modify vel yes\npair_style gran/hertz/history 1000 NULL 0 NULL 0.5 0\npair_coeff * *\nvariable a equal {}\nthermo_style custom step v_a\nthermo 1\nrun 2\n",
        nest("1+(", 2000, ")")
    );
    let (code, text, _) = run_script("deep_thermo", &run);
    assert_eq!(code, 0, "{}", &text[..text.len().min(300)]);
    assert!(text.contains("2001"), "{}", &text[..text.len().min(300)]);
}

/// golden/formulas: every printed `STEP `/`F ` line as LAMMPS printed it.
#[test]
fn formulas_match_lammps_answers() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden/formulas");
    let mut cases = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("in") {
            continue;
        }
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        let script = std::fs::read_to_string(&path).unwrap();
        let want = std::fs::read_to_string(path.with_extension("lammps")).unwrap();
        let (code, text, _) = run_script(&format!("formulas_{name}"), &script);
        assert_eq!(code, 0, "{name}: {text}");
        let got: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("STEP ") || l.starts_with("F "))
            .collect();
        let want: Vec<&str> = want.lines().collect();
        assert_eq!(got.len(), want.len(), "{name}: line count");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g, w, "{name}");
        }
        cases += 1;
    }
    assert!(cases > 0);
}

#[test]
fn group_function_errors_as_lammps() {
    // Texts and precedence from lmp: group, then region, then argument
    // count, then the component.
    let cases: &[(&str, &str)] = &[
        (
            "mass(foo)",
            "Group ID 'foo' in variable formula does not exist",
        ),
        ("count()", "Group ID '' in variable formula does not exist"),
        ("ke(2)", "Group ID '2' in variable formula does not exist"),
        (
            "xcm(foo,w)",
            "Group ID 'foo' in variable formula does not exist",
        ),
        (
            "mass(all,nope)",
            "Region ID 'nope' in variable formula does not exist",
        ),
        (
            "mass(all,2)",
            "Region ID '2' in variable formula does not exist",
        ),
        (
            "xcm(all,w,nope)",
            "Region ID 'nope' in variable formula does not exist",
        ),
        ("xcm(all)", "Invalid group function in variable formula"),
        ("xcm(all,w)", "Invalid group function in variable formula"),
        (
            "xcm(all,x,low,3)",
            "Invalid group function in variable formula",
        ),
        (
            "mass(all,low,x)",
            "Invalid group function in variable formula",
        ),
        (
            "count(all,low,2)",
            "Invalid group function in variable formula",
        ),
        ("bound(all,x)", "Invalid group function in variable formula"),
        (
            "inertia(all,yx)",
            "Invalid group function in variable formula",
        ),
        (
            "gyration(all,low,x)",
            "Invalid group function in variable formula",
        ),
        ("omega(all)", "Invalid group function in variable formula"),
    ];
    for (k, (f, msg)) in cases.iter().enumerate() {
        let script = format!(
            "{PRELUDE}region low block 0 10 0 10 0 5\nvariable a equal {f}\nprint \"$a\"\n"
        );
        let (code, text, _) = run_script(&format!("groupfn{k}"), &script);
        assert_eq!(code, 1, "{f}: {text}");
        assert!(
            text.contains(&format!("ERROR: Variable a: {msg} (in.test:8)")),
            "{f}: expected '{msg}' in:\n{text}"
        );
        let (_, text, _) = run_script(
            &format!("groupfn_inline{k}"),
            &format!("{PRELUDE}print \"$({f})\"\n"),
        );
        assert!(
            text.contains(&format!("ERROR: {msg} (in.test:6)")),
            "{f}: {text}"
        );
    }
}

/// More neighbors for one atom than `neigh_modify one` allows (default
/// 2000) is LAMMPS's error at the run (its thresholds, measured on
/// Debian's build: this scene's busiest atom has 9 with newton on), found
/// before the list takes memory: a cutoff of 95 over 2000 atoms once
/// built a list of several GB.
#[test]
fn neighbor_list_overflow_as_lammps() {
    let script = |one: &str| {
        format!(
            "units si\natom_style sphere\nboundary f f f\nregion box block 0 4 0 4 0 4\n\
             create_box 1 box\ncreate_atoms 1 random 10 123 NULL\n\
             pair_style gran/hertz/history 1000 NULL 0 NULL 0.5 1\npair_coeff * *\n\
             comm_modify vel yes\nneighbor 5 bin\nneigh_modify one {one}\nfix 1 all nve/sphere\nrun 1\n"
        )
    };
    let (code, text, _) = run_script("overflow", &script("8"));
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("ERROR: Neighbor list overflow, boost neigh_modify one (in.test:13)"),
        "{text}"
    );
    let (code, text, _) = run_script("no_overflow", &script("9"));
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("for 1 steps with 10 atoms"), "{text}");
}

/// Boxes LAMMPS 29Sep2021 refuses at create_box (measured on Debian's
/// build), with its words, after its "Created orthogonal box" line: a
/// face of zero thickness (`Domain::set_initial_box`), and face areas
/// summing to infinity, where its processor grid search finds no grid.
/// A box 1e-300 thick, or 1e150 by 1e150, is accepted by both.
#[test]
fn degenerate_boxes_as_lammps() {
    let script =
        |r: &str| format!("units si\natom_style sphere\nregion box block {r}\ncreate_box 1 box\n");
    for (r, want) in [
        ("0 0 0 10 0 10", Some("Box bounds are invalid or missing")),
        ("0 10 0 10 5 5", Some("Box bounds are invalid or missing")),
        ("-1e308 1e308 0 1 0 1", Some("Bad grid of processors")),
        ("0 1e200 0 1e200 0 1", Some("Bad grid of processors")),
        ("0 1e-300 0 10 0 10", None),
        ("0 1e150 0 1e150 0 1", None),
    ] {
        let (code, text, _) = run_script("box", &script(r));
        match want {
            Some(w) => {
                assert_eq!(code, 1, "{r}: {text}");
                assert!(text.contains("Created orthogonal box = "), "{r}: {text}");
                assert!(
                    text.contains(&format!("ERROR: {w} (in.test:4)")),
                    "{r}: {text}"
                );
            }
            None => assert_eq!(code, 0, "{r}: {text}"),
        }
    }
}

/// `$(x:fmt)` as LAMMPS 29Sep2021 prints it (measured on Debian's build):
/// at most 255 bytes (its 256-byte buffer), whatever the width or
/// precision, C's digits past a double's exact expansion; a width or
/// precision of 1e9 neither panics nor builds a gigabyte.
#[test]
fn immediate_formats_as_lammps() {
    let script = "print \"[$(1:%300.5f)]\"\nprint \"[$(1:%.400f)]\"\nprint \"[$(-2.5:%010.3f)]\"\n\
                  print \"[$(1e300:%.1000000000f)]\"\nprint \"[$(3:%1000000000.2e)]\"\n\
                  print \"[$(PI:%.2000e)]\"\nprint \"[$(PI:% 8.3g)]\"\n";
    let (code, text, _) = run_script("immediate_formats", script);
    assert_eq!(code, 0, "{}", &text[..text.len().min(400)]);
    let rows: Vec<&str> = text.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(rows.len(), 7, "{text}");
    assert_eq!(rows[0], format!("[{}]", " ".repeat(255)));
    assert_eq!(rows[1], format!("[1.{}]", "0".repeat(253)));
    assert_eq!(rows[2], "[-00002.500]");
    assert_eq!(rows[3].len(), 257);
    assert!(rows[3].starts_with(
        "[100000000000000005250476025520442024870446858110815915491585411551180245798890819578637"
    ));
    assert_eq!(rows[4], format!("[{}]", " ".repeat(255)));
    assert_eq!(rows[5].len(), 257);
    assert!(rows[5].starts_with("[3.14159265358979311599796346854418516159057617187500000"));
    assert!(rows[5].ends_with("000]"));
    assert_eq!(rows[6], "[    3.14]");
}
