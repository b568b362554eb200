//! `lmpgran fuzz`: hostile input thrown at the script interpreter and the
//! file readers, on stable Rust, with no extra dependency.
//!
//! A supervisor makes inputs ([`grammar`]) and hands them one by one to a
//! worker process (this executable, `lmpgran fuzz --worker T`), which runs
//! each through a target ([`targets`]) with panics caught. A worker that
//! dies (abort, stack overflow, allocation failure under its address-space
//! limit), takes over 10 s on one input or grows past the RSS bound leaves
//! its input saved under `OUT/crashes/`; the supervisor starts a new
//! worker and goes on. Workers are confined to a scratch directory
//! (chroot) so that scripts writing files cannot write outside it.
//!
//! It is a hidden subcommand of the main executable, not a separate
//! binary, so that the regression test replays saved inputs through the
//! very executable users run (`CARGO_BIN_EXE_lmpgran`), its allocator
//! settings included.

pub mod grammar;
pub mod targets;

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use targets::Target;

/// Caps the harness puts on a script (an [`Interpreter`] field no command
/// line sets): atoms created, and run steps over the whole script.
///
/// [`Interpreter`]: crate::input::Interpreter
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub max_atoms: usize,
    pub steps_left: i64,
}

impl Limits {
    /// Steps a run may take; the rest of the budget is kept.
    pub fn steps(&mut self, n: i64) -> i64 {
        let n = n.min(self.steps_left);
        self.steps_left -= n;
        n
    }
    /// Atoms `create_atoms` may add to `have`.
    pub fn atoms(&self, n: i64, have: usize) -> i64 {
        n.min(self.max_atoms.saturating_sub(have) as i64)
    }
}

/// One input may take this long before it counts as a hang.
const HANG: Duration = Duration::from_secs(10);
/// A worker's resident memory may not exceed this.
const RSS_LIMIT_KB: u64 = 1 << 20;
/// Its address space, so that an unbounded allocation fails (and aborts,
/// which is found) instead of taking the machine's memory.
const ADDRESS_SPACE: u64 = 4 << 30;

const USAGE: &str = "\
Usage: lmpgran fuzz [--minutes M | --seconds S] [--target plan|run|dump|restart|checkpoint|all]
                    [--seed N] [--out DIR] [--root DIR]
       lmpgran fuzz --replay TARGET FILE...
Inputs that crash are saved under DIR/crashes/TARGET/ (DIR: fuzz-out).";

pub fn cli(args: &[String]) -> i32 {
    let mut seconds = 60.0;
    let mut targets: Vec<Target> = targets::ALL.to_vec();
    let mut seed: u64 = 0;
    let mut out = PathBuf::from("fuzz-out");
    let mut root = PathBuf::from(".");
    let mut i = 0;
    let value = |i: usize| args.get(i + 1).cloned().unwrap_or_default();
    while i < args.len() {
        match args[i].as_str() {
            "--worker" => {
                let Some(t) = Target::parse(&value(i)) else {
                    eprintln!("ERROR: unknown fuzz target");
                    return 2;
                };
                let trusted = args.get(i + 3).is_some_and(|a| a == "--trusted");
                return worker(t, args.get(i + 2).map(String::as_str), trusted);
            }
            "--replay" => {
                let Some(t) = Target::parse(&value(i)) else {
                    eprintln!("ERROR: unknown fuzz target {}\n{USAGE}", value(i));
                    return 2;
                };
                return replay(t, &args[i + 2..]);
            }
            "--minutes" => seconds = value(i).parse::<f64>().unwrap_or(-1.0) * 60.0,
            "--seconds" => seconds = value(i).parse::<f64>().unwrap_or(-1.0),
            "--seed" => seed = value(i).parse().unwrap_or(0),
            "--out" => out = PathBuf::from(value(i)),
            "--root" => root = PathBuf::from(value(i)),
            "--target" => {
                let v = value(i);
                targets = if v == "all" {
                    targets::ALL.to_vec()
                } else {
                    match Target::parse(&v) {
                        Some(t) => vec![t],
                        None => {
                            eprintln!("ERROR: unknown fuzz target {v}\n{USAGE}");
                            return 2;
                        }
                    }
                }
            }
            _ => {
                eprintln!("ERROR: unknown fuzz option {}\n{USAGE}", args[i]);
                return 2;
            }
        }
        i += 2;
    }
    if seconds.is_nan() || seconds <= 0.0 {
        eprintln!("ERROR: the duration must be a positive number\n{USAGE}");
        return 2;
    }
    match supervise(
        &targets,
        Duration::from_secs_f64(seconds),
        seed,
        &out,
        &root,
    ) {
        Ok(0) => 0,
        Ok(_) => 1,
        Err(e) => {
            eprintln!("ERROR: {e}");
            2
        }
    }
}

// ---------------------------------------------------------------- worker

#[cfg(target_os = "linux")]
mod sys {
    use std::os::raw::{c_char, c_int};
    #[repr(C)]
    struct RLimit {
        cur: u64,
        max: u64,
    }
    extern "C" {
        fn chroot(path: *const c_char) -> c_int;
        fn setrlimit(resource: c_int, rlim: *const RLimit) -> c_int;
        fn dup(fd: c_int) -> c_int;
        fn dup2(old: c_int, new: c_int) -> c_int;
    }
    const RLIMIT_AS: c_int = 9;

    /// Confine the process to `dir` (needs root); false if refused.
    pub fn confine(dir: &std::path::Path) -> bool {
        use std::os::unix::ffi::OsStrExt;
        let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
            return false;
        };
        // SAFETY: c is a valid NUL-terminated path for the call's duration.
        let ok = unsafe { chroot(c.as_ptr()) } == 0;
        ok && std::env::set_current_dir("/").is_ok()
    }

    pub fn limit_address_space(bytes: u64) {
        let r = RLimit {
            cur: bytes,
            max: bytes,
        };
        // SAFETY: r is a valid rlimit for the call's duration.
        unsafe {
            setrlimit(RLIMIT_AS, &r);
        }
    }

    /// Move standard output to a new descriptor, returned, and point fd 1
    /// at `sink`: nothing a target prints can corrupt the protocol.
    pub fn private_stdout(sink: &std::fs::File) -> Option<std::fs::File> {
        use std::os::unix::io::{AsRawFd, FromRawFd};
        // SAFETY: dup and dup2 on open descriptors; the new descriptor is
        // owned by the returned File alone.
        unsafe {
            let fd = dup(1);
            if fd < 0 || dup2(sink.as_raw_fd(), 1) < 0 {
                return None;
            }
            Some(std::fs::File::from_raw_fd(fd))
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod sys {
    pub fn confine(_: &std::path::Path) -> bool {
        false
    }
    pub fn limit_address_space(_: u64) {}
    pub fn private_stdout(_: &std::fs::File) -> Option<std::fs::File> {
        None
    }
}

static PANIC: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

/// Read inputs (u32 length, bytes) from stdin; answer each with a status
/// byte (0 clean, 1 panic, 2 skipped) and a message (u32 length, bytes).
///
/// `trusted` (replayed files, which were read before they were kept):
/// scripts run even where the worker cannot confine itself.
fn worker(t: Target, scratch: Option<&str>, trusted: bool) -> i32 {
    let Some(scratch) = scratch else {
        eprintln!("ERROR: fuzz worker needs its scratch directory");
        return 2;
    };
    let sink = match std::fs::OpenOptions::new().write(true).open("/dev/null") {
        Ok(f) => f,
        Err(e) => {
            eprintln!("ERROR: /dev/null: {e}");
            return 2;
        }
    };
    let Some(mut out) = sys::private_stdout(&sink) else {
        eprintln!("ERROR: fuzz worker cannot set up its output");
        return 2;
    };
    // Threads are started before confinement (nothing to read after it).
    rayon::ThreadPoolBuilder::new().build_global().ok();
    rayon::broadcast(|_| ());
    let confined = sys::confine(Path::new(scratch));
    if !confined {
        // Without confinement a script could write anywhere it names:
        // only inputs without '/' are run.
        if std::env::set_current_dir(scratch).is_err() {
            eprintln!("ERROR: cannot enter {scratch}");
            return 2;
        }
    }
    sys::limit_address_space(ADDRESS_SPACE);
    std::panic::set_hook(Box::new(|info| {
        let loc = info
            .location()
            .map(|l| format!("{}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        if let Ok(mut p) = PANIC.lock() {
            *p = format!("panic at {loc}: {msg}");
        }
    }));
    let mut stdin = std::io::stdin().lock();
    loop {
        let mut len = [0u8; 4];
        if stdin.read_exact(&mut len).is_err() {
            return 0;
        }
        let mut input = vec![0u8; u32::from_le_bytes(len) as usize];
        if stdin.read_exact(&mut input).is_err() {
            return 0;
        }
        let (status, msg) = if !confined
            && !trusted
            && matches!(t, Target::Plan | Target::Run)
            && input.contains(&b'/')
        {
            (2u8, "skipped: not confined and the input has '/'".into())
        } else {
            match std::panic::catch_unwind(|| targets::run(t, &input)) {
                Ok(m) => (0, m),
                Err(_) => (1, PANIC.lock().map(|p| p.clone()).unwrap_or_default()),
            }
        };
        clean_scratch();
        let mut reply = vec![status];
        reply.extend_from_slice(&(msg.len() as u32).to_le_bytes());
        reply.extend_from_slice(msg.as_bytes());
        if out.write_all(&reply).and_then(|_| out.flush()).is_err() {
            return 0;
        }
    }
}

/// Files a script wrote are removed after each input (the seeds stay).
fn clean_scratch() {
    if let Ok(rd) = std::fs::read_dir(".") {
        for e in rd.flatten() {
            let keep = e
                .file_name()
                .to_str()
                .is_some_and(|n| n.starts_with("seed."));
            if !keep {
                let p = e.path();
                let _ = std::fs::remove_file(&p).or_else(|_| std::fs::remove_dir_all(&p));
            }
        }
    }
}

// ------------------------------------------------------------ supervisor

/// How one input ended.
#[derive(Debug)]
enum Outcome {
    Clean(String),
    Skipped,
    /// A finding: its kind and a signature for deduplication.
    Crash(String),
}

/// A worker process and the thread that reads its replies.
struct Worker {
    child: Child,
    replies: mpsc::Receiver<Option<(u8, String)>>,
    stderr_path: PathBuf,
    peak_kb: u64,
}

impl Worker {
    fn start(
        t: Target,
        scratch: &Path,
        stderr_path: &Path,
        trusted: bool,
    ) -> Result<Worker, String> {
        std::fs::create_dir_all(scratch).map_err(|e| e.to_string())?;
        let err = std::fs::File::create(stderr_path).map_err(|e| e.to_string())?;
        let exe = std::env::current_exe().map_err(|e| e.to_string())?;
        let mut cmd = Command::new(exe);
        cmd.args(["fuzz", "--worker", t.name()])
            .arg(scratch)
            .args(trusted.then_some("--trusted"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(err))
            .env("RUST_BACKTRACE", "0");
        let mut child = cmd.spawn().map_err(|e| e.to_string())?;
        let mut stdout = child.stdout.take().ok_or("no worker stdout")?;
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || loop {
            let mut head = [0u8; 5];
            if stdout.read_exact(&mut head).is_err() {
                let _ = tx.send(None);
                return;
            }
            let n = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
            let mut msg = vec![0u8; n];
            if stdout.read_exact(&mut msg).is_err() {
                let _ = tx.send(None);
                return;
            }
            let s = String::from_utf8_lossy(&msg).into_owned();
            if tx.send(Some((head[0], s))).is_err() {
                return;
            }
        });
        Ok(Worker {
            child,
            replies: rx,
            stderr_path: stderr_path.to_path_buf(),
            peak_kb: 0,
        })
    }

    fn rss_kb(&self) -> (u64, u64) {
        let s = std::fs::read_to_string(format!("/proc/{}/status", self.child.id()))
            .unwrap_or_default();
        let field = |k: &str| {
            s.lines()
                .find(|l| l.starts_with(k))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
                .unwrap_or(0)
        };
        (field("VmRSS:"), field("VmHWM:"))
    }

    fn stderr_tail(&self) -> String {
        let s = std::fs::read(&self.stderr_path).unwrap_or_default();
        let s = String::from_utf8_lossy(&s[s.len().saturating_sub(2000)..]).into_owned();
        // The line that says why, before any backtrace.
        const WHY: [&str; 4] = [
            "memory allocation of",
            "has overflowed its stack",
            "panicked at",
            "fatal runtime error",
        ];
        s.lines()
            .find(|l| WHY.iter().any(|w| l.contains(w)))
            .or_else(|| s.lines().rfind(|l| !l.trim().is_empty()))
            .unwrap_or("")
            .to_string()
    }

    /// Send one input and wait for its outcome; a worker that did not end
    /// the input cleanly is finished (the caller starts another).
    fn run(&mut self, input: &[u8]) -> (Outcome, bool) {
        let sent = self.child.stdin.as_mut().is_some_and(|w| {
            w.write_all(&(input.len() as u32).to_le_bytes())
                .and_then(|_| w.write_all(input))
                .and_then(|_| w.flush())
                .is_ok()
        });
        let t0 = Instant::now();
        loop {
            if sent {
                match self.replies.recv_timeout(Duration::from_millis(100)) {
                    Ok(Some((0, m))) => return (Outcome::Clean(m), true),
                    Ok(Some((2, _))) => return (Outcome::Skipped, true),
                    Ok(Some((_, m))) => {
                        self.stop();
                        return (Outcome::Crash(normalise(&m)), false);
                    }
                    Ok(None) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                }
            } else {
                break;
            }
            let (rss, hwm) = self.rss_kb();
            self.peak_kb = self.peak_kb.max(hwm);
            if rss > RSS_LIMIT_KB {
                self.stop();
                return (
                    Outcome::Crash(format!("rss over {} MB", RSS_LIMIT_KB >> 10)),
                    false,
                );
            }
            if t0.elapsed() > HANG {
                self.stop();
                return (
                    Outcome::Crash(format!("hang over {} s", HANG.as_secs())),
                    false,
                );
            }
        }
        // The worker died on this input.
        let status = self.child.wait().ok();
        let tail = self.stderr_tail();
        let how = match status {
            Some(s) => {
                use std::os::unix::process::ExitStatusExt;
                match s.signal() {
                    Some(sig) => format!("killed by signal {sig}"),
                    None => format!("exit {}", s.code().unwrap_or(-1)),
                }
            }
            None => "died".into(),
        };
        (Outcome::Crash(normalise(&format!("{how}: {tail}"))), false)
    }

    fn stop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    fn finish(mut self) -> u64 {
        drop(self.child.stdin.take());
        let (_, hwm) = self.rss_kb();
        self.peak_kb = self.peak_kb.max(hwm);
        let _ = self.child.wait();
        self.peak_kb
    }
}

/// A signature without the numbers that vary between inputs (sizes,
/// addresses), so that one cause counts once.
fn normalise(m: &str) -> String {
    let m: String = m.chars().take(300).collect();
    if let Some(k) = m.find("memory allocation of") {
        return format!("{}memory allocation failed", &m[..k]);
    }
    // A panic is known by where it happened.
    match (m.strip_prefix("panic at "), m.find(": ")) {
        (Some(_), Some(k)) => m[..k].to_string(),
        _ => m,
    }
}

/// Where the saved inputs and the seeds of each target are.
struct Store {
    out: PathBuf,
}

impl Store {
    fn save(&self, t: Target, sig: &str, input: &[u8]) -> PathBuf {
        let dir = self.out.join("crashes").join(t.name());
        let _ = std::fs::create_dir_all(&dir);
        let h = crate::checkpoint::script_hash(sig);
        let p = dir.join(format!("{h:016x}"));
        if !p.exists() {
            let _ = std::fs::write(&p, input);
            let _ = std::fs::write(p.with_extension("txt"), format!("{sig}\n"));
        }
        p
    }
}

fn read_gz_head(path: &Path) -> Option<Vec<u8>> {
    let f = std::fs::File::open(path).ok()?;
    let mut d = flate2::read::MultiGzDecoder::new(f);
    let mut buf = vec![0u8; 400_000];
    let mut n = 0;
    while n < buf.len() {
        match d.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(_) => break,
        }
    }
    buf.truncate(n);
    // The first frame only: later frames start with a second TIMESTEP.
    let s = &buf[..];
    let second = s
        .windows(15)
        .enumerate()
        .filter(|(_, w)| w == b"ITEM: TIMESTEP\n")
        .nth(1)
        .map(|(k, _)| k);
    if let Some(k) = second {
        buf.truncate(k);
    }
    Some(buf)
}

fn files_under(dir: &Path, pred: &dyn Fn(&str) -> bool, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut v: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
    v.sort();
    for p in v {
        if p.is_dir() {
            files_under(&p, pred, out);
        } else if p.file_name().and_then(|n| n.to_str()).is_some_and(pred) {
            out.push(p);
        }
    }
}

/// The seeds: corpus scripts, dumps, and a restart file and checkpoint
/// made by a worker.
struct Seeds {
    grammar: grammar::Grammar,
    dumps: Vec<Vec<u8>>,
    restart: Vec<Vec<u8>>,
    checkpoint: Vec<Vec<u8>>,
}

fn seeds(root: &Path, out: &Path) -> Result<Seeds, String> {
    let mut scripts = Vec::new();
    let mut paths = vec![
        root.join("scripts/silo.in"),
        root.join("../shared/inputs/thesis_a1.in"),
    ];
    files_under(
        &root.join("golden"),
        &|n| n.starts_with("in.") || n.ends_with(".in"),
        &mut paths,
    );
    files_under(
        &root.join("tests/fuzz_regressions/plan"),
        &|_| true,
        &mut paths,
    );
    files_under(
        &root.join("tests/fuzz_regressions/run"),
        &|_| true,
        &mut paths,
    );
    for p in &paths {
        if let Ok(b) = std::fs::read(p) {
            scripts.push(String::from_utf8_lossy(&b).into_owned());
        }
    }
    if scripts.len() < 3 {
        return Err(format!(
            "too few seed scripts under {} (run from the repository root or give --root)",
            root.display()
        ));
    }
    let scratch = out.join("seed-scratch");
    let _ = std::fs::remove_dir_all(&scratch);
    let mut w = Worker::start(Target::Seed, &scratch, &out.join("seed.stderr"), false)?;
    match w.run(b"") {
        (Outcome::Clean(m), _) if m == "seeds written" => {}
        (o, _) => return Err(format!("making the seeds failed: {o:?}")),
    }
    w.finish();
    let read = |n: &str| std::fs::read(scratch.join(n)).map_err(|e| format!("seed {n}: {e}"));
    let mut dumps = vec![read("seed.dump")?];
    let mut gz = Vec::new();
    files_under(
        &root.join("golden/cases"),
        &|n| n.ends_with(".dump.gz"),
        &mut gz,
    );
    for p in gz.iter().take(4) {
        dumps.extend(read_gz_head(p));
    }
    let mut dump_seeds = Vec::new();
    files_under(
        &root.join("tests/fuzz_regressions/dump"),
        &|_| true,
        &mut dump_seeds,
    );
    dumps.extend(dump_seeds.iter().filter_map(|p| std::fs::read(p).ok()));
    Ok(Seeds {
        grammar: grammar::Grammar::new(scripts),
        dumps,
        restart: vec![read("seed.restart")?],
        checkpoint: vec![read("seed.ckpt")?],
    })
}

fn generate(t: Target, s: &Seeds, r: &mut grammar::Rng) -> Vec<u8> {
    match t {
        Target::Plan | Target::Run | Target::Seed => s.grammar.script(r),
        Target::Dump => {
            let k = r.below(s.dumps.len());
            let d = grammar::mutate_text(r, &s.dumps[k]);
            if r.chance(6) {
                use flate2::write::GzEncoder;
                let mut e = GzEncoder::new(Vec::new(), flate2::Compression::fast());
                let _ = e.write_all(&d);
                let mut z = e.finish().unwrap_or_default();
                if r.chance(2) {
                    grammar::mutate_bytes(r, &mut z);
                }
                z
            } else {
                d
            }
        }
        Target::Restart => grammar::mutate_framed(r, &s.restart[0]),
        Target::Checkpoint => grammar::mutate_framed(r, &s.checkpoint[0]),
    }
}

#[derive(Default)]
struct Tally {
    execs: u64,
    secs: f64,
    skipped: u64,
    findings: u64,
    distinct: Vec<String>,
    peak_kb: u64,
    /// How clean inputs ended (the error's words without its numbers).
    ends: std::collections::HashMap<String, u64>,
}

fn supervise(
    targets: &[Target],
    total: Duration,
    seed: u64,
    out: &Path,
    root: &Path,
) -> Result<usize, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let out = out.canonicalize().map_err(|e| e.to_string())?;
    let seeds = seeds(root, &out)?;
    let store = Store { out: out.clone() };
    let mut rng = grammar::Rng::new(seed);
    let start = Instant::now();
    let slice = Duration::from_secs(15).min(total / targets.len() as u32);
    let mut tallies: Vec<Tally> = targets.iter().map(|_| Tally::default()).collect();
    eprintln!(
        "fuzzing {} for {:.0} s (seed {seed}, out {})",
        targets
            .iter()
            .map(|t| t.name())
            .collect::<Vec<_>>()
            .join(","),
        total.as_secs_f64(),
        out.display()
    );
    'outer: loop {
        for (k, &t) in targets.iter().enumerate() {
            if start.elapsed() >= total {
                break 'outer;
            }
            let scratch = out.join(format!("scratch-{}", t.name()));
            let stderr = out.join(format!("worker-{}.stderr", t.name()));
            let copy = |from: &str, to: &str| {
                let _ = std::fs::copy(out.join("seed-scratch").join(from), scratch.join(to));
            };
            let t_slice = Instant::now();
            let mut w = Worker::start(t, &scratch, &stderr, false)?;
            copy("seed.restart", "seed.restart");
            let tally = &mut tallies[k];
            while t_slice.elapsed() < slice && start.elapsed() < total {
                let input = generate(t, &seeds, &mut rng);
                let (o, alive) = w.run(&input);
                tally.execs += 1;
                match o {
                    Outcome::Clean(m) => {
                        let words: String = m
                            .split(" (")
                            .next()
                            .unwrap_or("")
                            .chars()
                            .filter(|c| !c.is_ascii_digit())
                            .take(70)
                            .collect();
                        *tally.ends.entry(words).or_default() += 1;
                    }
                    Outcome::Skipped => tally.skipped += 1,
                    Outcome::Crash(sig) => {
                        tally.findings += 1;
                        let p = store.save(t, &sig, &input);
                        if !tally.distinct.contains(&sig) {
                            eprintln!("[{}] FOUND {sig}\n    saved {}", t.name(), p.display());
                            tally.distinct.push(sig);
                        }
                    }
                }
                if !alive {
                    tally.peak_kb = tally.peak_kb.max(w.peak_kb);
                    w = Worker::start(t, &scratch, &stderr, false)?;
                }
            }
            tally.peak_kb = tally.peak_kb.max(w.finish());
            tally.secs += t_slice.elapsed().as_secs_f64();
        }
    }
    let mut distinct = 0;
    eprintln!("target      execs   exec/s  skipped  findings  distinct  peak RSS");
    for (t, y) in targets.iter().zip(&tallies) {
        eprintln!(
            "{:<10} {:>6} {:>8.1} {:>8} {:>9} {:>9} {:>6} MB",
            t.name(),
            y.execs,
            y.execs as f64 / y.secs.max(1e-9),
            y.skipped,
            y.findings,
            y.distinct.len(),
            y.peak_kb >> 10
        );
        distinct += y.distinct.len();
    }
    for (t, y) in targets.iter().zip(&tallies) {
        let mut ends: Vec<(&String, &u64)> = y.ends.iter().collect();
        ends.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        eprintln!("{}: most frequent ends", t.name());
        for (m, c) in ends.iter().take(6) {
            eprintln!(
                "  {:>5.1}%  {m}",
                100.0 * **c as f64 / y.execs.max(1) as f64
            );
        }
    }
    Ok(distinct)
}

/// Run saved inputs, each in a fresh worker: exit 0 when every one ends
/// in a clean error or a clean exit, printed one per line.
fn replay(t: Target, files: &[String]) -> i32 {
    let base = std::env::temp_dir().join(format!("lmpgran-replay-{}", std::process::id()));
    let mut bad = 0;
    for f in files {
        let input = match std::fs::read(f) {
            Ok(b) => b,
            Err(e) => {
                println!("{f}: cannot read: {e}");
                bad += 1;
                continue;
            }
        };
        let scratch = base.join("scratch");
        let _ = std::fs::remove_dir_all(&scratch);
        let mut w = match Worker::start(t, &scratch, &base.join("stderr"), true) {
            Ok(w) => w,
            Err(e) => {
                println!("{f}: cannot start a worker: {e}");
                bad += 1;
                continue;
            }
        };
        let t0 = Instant::now();
        match w.run(&input) {
            (Outcome::Clean(m), _) => println!("{f}: {m} ({:.2} s)", t0.elapsed().as_secs_f64()),
            (Outcome::Skipped, _) => println!("{f}: skipped (worker not confined)"),
            (Outcome::Crash(m), _) => {
                println!("{f}: CRASH {m}");
                bad += 1;
            }
        }
        w.finish();
    }
    let _ = std::fs::remove_dir_all(&base);
    i32::from(bad > 0)
}
