//! What one input is run through, inside a worker process: a script
//! planned or run (steps and atoms capped), a dump read and compared, a
//! restart file read and run from, a checkpoint read and resumed.

use super::Limits;
use crate::input::Interpreter;
use crate::output::log::Log;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    Plan,
    Run,
    Dump,
    Restart,
    Checkpoint,
    /// Writes the binary seeds (not fuzzed).
    Seed,
}

pub const ALL: [Target; 5] = [
    Target::Plan,
    Target::Run,
    Target::Dump,
    Target::Restart,
    Target::Checkpoint,
];

impl Target {
    pub fn name(self) -> &'static str {
        match self {
            Target::Plan => "plan",
            Target::Run => "run",
            Target::Dump => "dump",
            Target::Restart => "restart",
            Target::Checkpoint => "checkpoint",
            Target::Seed => "seed",
        }
    }
    pub fn parse(s: &str) -> Option<Target> {
        ALL.into_iter()
            .chain([Target::Seed])
            .find(|t| t.name() == s)
    }
}

/// The harness's caps: a short run of a small system per input.
pub const LIMITS: Limits = Limits {
    max_atoms: 2000,
    steps_left: 50,
};

/// The script the restart and checkpoint seeds come from: a small silo
/// with gravity, a wall with contact histories and two atom types.
pub const SEED_SCRIPT: &str = "\
units si
atom_style sphere
boundary p p f
newton off
comm_modify vel yes
region box block 0 6 0 6 0 12
create_box 2 box
pair_style gran/hertz/history 2000 NULL 50 NULL 0.5 1
pair_coeff * *
neighbor 0.3 bin
timestep 0.001
region ins block 1 5 1 5 1 11 units box
region silo block 0.5 5.5 0.5 5.5 0 12 side in units box
fix g all gravity 9.8 vector 0 0 -1
fix 1 all nve/sphere
fix w all wall/gran/region hertz/history 2000 NULL 50 NULL 0.5 1 region silo
create_atoms 1 random 150 4321 ins
create_atoms 2 random 50 4322 ins
set type 1 diameter 0.9 density 1
thermo 10
thermo_style custom step atoms ke
thermo_modify lost warn
run 40
write_restart seed.restart
";

/// What a restart file is read by: the scene given again, a short run.
pub const RESTART_SCRIPT: &str = "\
read_restart in.restart
neighbor 0.3 bin
region silo block 0.5 5.5 0.5 5.5 0 12 side in units box
fix g all gravity 9.8 vector 0 0 -1
fix 1 all nve/sphere
fix w all wall/gran/region hertz/history 2000 NULL 50 NULL 0.5 1 region silo
thermo 5
thermo_style custom step atoms ke
thermo_modify lost warn
dump d all custom 5 d.dump id type x y z vx vy vz fx fy fz omegax omegay omegaz radius
run 10
";

fn interpreter(plan: bool) -> Interpreter {
    let mut log = Log::new();
    log.screen = None;
    let mut it = Interpreter::new(log);
    it.plan_only = plan;
    it.fuzz_limits = Some(LIMITS);
    it
}

/// Run a script as the command line does after reading it; the error's
/// first line, or "clean exit".
fn script(it: &mut Interpreter, name: &str, text: &str) -> String {
    let r = it.source(name, text);
    for d in &mut it.dumps {
        d.close();
    }
    match r {
        Ok(()) => "clean exit".into(),
        Err(e) => e.to_string().lines().next().unwrap_or("").to_string(),
    }
}

/// The command line refuses a script that is not UTF-8; the harness runs
/// its lossy reading, to reach everything after a bad byte.
fn text(input: &[u8]) -> String {
    String::from_utf8_lossy(input).into_owned()
}

/// The dump read by `lmpgran analyze`'s reader with each line kernel and
/// four plans (a counted column alone, stored columns alone, both), in
/// tiny pieces as well as in the usual ones, and both as a plain file and
/// gzipped (streamed): all must give the same values, counts and errors bit
/// for bit, or the harness reports the input (by the panic).
fn analyze_readers_agree(path: &str) -> String {
    use crate::analyze::frames::{frames_as_bits, FrameBits, Reading, Wanted};
    use crate::analyze::scan::Kernel;
    type Read = Result<Vec<FrameBits>, String>;
    let read_in = |reading: Option<Reading>,
                   kernel: Kernel,
                   path: &str,
                   required: &[&str],
                   count: bool|
     -> Read {
        let wanted = Wanted {
            required,
            optional: &["vx"],
            count_at_or_above: count.then_some(("z", -20.0)),
            kernel: Some(kernel),
            reading,
        };
        frames_as_bits(std::path::Path::new(path), &wanted)
    };
    let read = |kernel: Kernel, path: &str, required: &[&str], count: bool| {
        read_in(None, kernel, path, required, count)
    };
    // Pieces, windows and workers' stretches of a few bytes, drawn from the
    // input's length so that runs try them all.
    let n = std::fs::metadata(path).map_or(0, |m| m.len() as usize);
    let tiny = Reading {
        piece: 1 + n % 61,
        window: 1 + n % 37,
        chunk: 1 + n % 499,
        map: Some(false),
    };
    let mapped = Reading {
        chunk: 1 + n % 211,
        map: Some(true),
        ..Reading::FAST
    };
    let mut said = Vec::new();
    for (required, count) in [
        (&[][..], true),
        (&["y", "z", "vy", "vz"][..], false),
        (&["y", "vz"][..], true),
        (&["x", "y", "z", "vy", "vz", "fy"][..], false),
    ] {
        let scalar = read(Kernel::Scalar, path, required, count);
        for k in Kernel::here().into_iter().skip(1) {
            assert_eq!(
                scalar,
                read(k, path, required, count),
                "the line kernels disagree on {path} ({required:?}, count {count}, {k:?})"
            );
        }
        assert_eq!(
            scalar,
            read_in(Some(tiny), Kernel::best(), path, required, count),
            "{path} read in pieces differs ({required:?}, count {count}, {tiny:?})"
        );
        assert_eq!(
            scalar,
            read_in(Some(mapped), Kernel::best(), path, required, count),
            "{path} mapped reads differently ({required:?}, count {count}, {mapped:?})"
        );
        said.push(match scalar {
            Ok(f) => format!("{} frames", f.len()),
            Err(e) => e,
        });
    }
    // The same bytes the other way: a plain input gzipped, a gzip one
    // unpacked (up to 64 MB).
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return format!("harness: {e}"),
    };
    let (plain, packed) = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        use std::io::Read;
        let ok = flate2::read::MultiGzDecoder::new(&bytes[..])
            .take(64 << 20)
            .read_to_end(&mut out)
            .is_ok();
        // (A gzip inside a gzip is no plain dump to compare with.)
        if !ok || out.starts_with(&[0x1f, 0x8b]) {
            return said.join("; ");
        }
        (out, bytes)
    } else {
        use std::io::Write;
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        let _ = e.write_all(&bytes);
        (bytes, e.finish().unwrap_or_default())
    };
    if std::fs::write("b.dump", &plain).is_err() || std::fs::write("b.dump.gz", &packed).is_err() {
        return "harness: cannot write b.dump".into();
    }
    for (required, count) in [(&[][..], true), (&["y", "z", "vy", "vz"][..], false)] {
        let name = |r: Read, file: &str| r.map_err(|e| e.replace(file, "FILE"));
        let mapped = name(read(Kernel::best(), "b.dump", required, count), "b.dump");
        let streamed = name(
            read(Kernel::best(), "b.dump.gz", required, count),
            "b.dump.gz",
        );
        assert_eq!(
            mapped, streamed,
            "a plain and a gzip dump read differently ({required:?}, count {count})"
        );
    }
    said.join("; ")
}

/// Run one input; the outcome in words (a clean error or exit).
pub fn run(target: Target, input: &[u8]) -> String {
    match target {
        Target::Plan => script(&mut interpreter(true), "fuzz.in", &text(input)),
        Target::Run => script(&mut interpreter(false), "fuzz.in", &text(input)),
        Target::Dump => {
            let gz = input.starts_with(&[0x1f, 0x8b]);
            let path = if gz { "a.dump.gz" } else { "a.dump" };
            if let Err(e) = std::fs::write(path, input) {
                return format!("harness: cannot write {path}: {e}");
            }
            let analyzed = analyze_readers_agree(path);
            let frames = match crate::diff::read_dump(path) {
                Ok(f) => f,
                Err(e) => return format!("ERROR: {e}; analyze: {analyzed}"),
            };
            let by_id = crate::diff::compare(&frames, &frames, false, 1.0);
            let by_pos = crate::diff::compare(&frames, &frames, true, 1.0);
            match (by_id, by_pos) {
                (Ok(a), Ok(_)) => format!("{} frames compared", a.len()),
                (Err(e), _) | (_, Err(e)) => format!("ERROR: {e}"),
            }
        }
        Target::Restart => {
            if let Err(e) = std::fs::write("in.restart", input) {
                return format!("harness: cannot write in.restart: {e}");
            }
            script(&mut interpreter(false), "restart.in", RESTART_SCRIPT)
        }
        Target::Checkpoint => {
            let path = "in.ckpt";
            if let Err(e) = std::fs::write(path, input) {
                return format!("harness: cannot write {path}: {e}");
            }
            let ck = match crate::checkpoint::read(path) {
                Ok(c) => c,
                Err(e) => return format!("ERROR: {e}"),
            };
            let mut it = interpreter(false);
            it.resume = Some(crate::input::Resume {
                checkpoint: ck,
                path: path.to_string(),
                log_path: None,
                screen: None,
                echo: (false, false),
            });
            script(&mut it, "seed.in", SEED_SCRIPT)
        }
        Target::Seed => match make_seeds() {
            Ok(()) => "seeds written".into(),
            Err(e) => format!("harness: seeds not made: {e}"),
        },
    }
}

/// Write the binary seeds into the current directory: `seed.restart`,
/// `seed.ckpt` (checkpointed every 20 steps) and `seed.dump`.
pub fn make_seeds() -> Result<(), String> {
    let mut it = interpreter(false);
    it.fuzz_limits = None;
    it.checkpointer = Some(crate::checkpoint::Checkpointer::new(
        "seed.ckpt".into(),
        Some(crate::checkpoint::Every::parse("20")?),
        0,
        "seed.in".into(),
        Vec::new(),
    ));
    it.source("seed.in", SEED_SCRIPT)
        .map_err(|e| e.to_string())?;
    std::fs::copy("seed.restart", "in.restart").map_err(|e| e.to_string())?;
    let mut it = interpreter(false);
    it.source("restart.in", RESTART_SCRIPT)
        .map_err(|e| e.to_string())?;
    for d in &mut it.dumps {
        d.close();
    }
    std::fs::rename("d.dump", "seed.dump").map_err(|e| e.to_string())
}
