//! Exact checkpoints (`-checkpoint FILE`, `-resume FILE`): what a stopped
//! run needs to go on as if it had never stopped. A resumed lmpgran reads
//! the same script again, rebuilding the scene from it (commands, not
//! saved data, are the scene's source), skips the runs before the
//! checkpoint's, and at that run puts back the saved [`State`] (atoms,
//! forces, lists with their shear histories and rebuild counters, fixes'
//! state, the run's bookkeeping) and where each output stood (the log's
//! and dumps' lengths, their next steps). The run then goes on from the
//! saved step, writing the same bytes it would have written.
//!
//! A checkpoint also names every variable the script had read when it was
//! taken, with the value the command line gave it (if it did). The script
//! text must be the same to resume, but the command line may differ in a
//! variable not read yet: execution up to the checkpoint depended only on
//! the variables it read, so the same reads give the same state. This is
//! how runs that differ in a variable read only later (an outlet width
//! read after the settling run) branch from one checkpoint.
//!
//! A checkpoint is taken after a step that was not fused with the next
//! (the state is whole there), after that step's output.
//!
//! File layout: `LMPGCKPT`, format version (u32), payload length (u64),
//! CRC-32 of the payload (u32), all little-endian, then the payload in
//! bincode.

use crate::engine::system::State;
use serde::{Deserialize, Serialize};
use std::io::Write;

const MAGIC: &[u8; 8] = b"LMPGCKPT";
/// Bumped whenever the saved layout changes (4: the warnings held back
/// during the run's thermo table).
pub const FORMAT_VERSION: u32 = 4;
const HEADER: usize = 8 + 4 + 8 + 4;

/// Where one dump stood.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DumpMark {
    pub id: String,
    pub file: String,
    /// The file's length after its last frame (0 for one file per frame).
    pub len: u64,
    pub next: i64,
    pub last_written: Option<i64>,
}

/// A checkpoint; written from a borrowed state (`Checkpoint<&State>`),
/// read into an owned one: the two encode alike.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint<S = State> {
    /// Hash of the script text.
    pub script_hash: u64,
    pub script: String,
    /// The variables read before the checkpoint, in first-read order, each
    /// with its `-var` values (None: the command line did not set it).
    pub reads: Vec<(String, Option<Vec<String>>)>,
    /// Which `run` command (1 for the script's first) was under way.
    pub run_index: usize,
    /// The scene as that run saw it (`--plan`'s lines that describe the
    /// scene), to check that the script rebuilt the same one.
    pub scene: String,
    /// The run's length as its command gave it.
    pub run_steps: i64,
    pub state: S,
    pub neighbor_builds: i64,
    pub dangerous_builds: i64,
    pub thermo_next: i64,
    pub dumps: Vec<DumpMark>,
    /// The log's length, when there is a log file.
    pub log_len: Option<u64>,
    /// lmpgran's warnings given during the run, to be written after its
    /// thermo table ([`crate::output::log::Log::hold_warning`]).
    pub held_warnings: Vec<String>,
}

/// FNV-1a over the script text: which script a checkpoint belongs to.
pub fn script_hash(text: &str) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |b: &[u8]| {
        for &c in b {
            h ^= c as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x100000001b3);
    };
    eat(text.as_bytes());
    h
}

/// The values `-var` gives `name` (the first `-var name`, as the
/// variable store finds it).
fn given<'a>(command_line: &'a [(String, Vec<String>)], name: &str) -> Option<&'a Vec<String>> {
    command_line.iter().find(|(n, _)| n == name).map(|(_, v)| v)
}

/// Whether a script run with `command_line` reads, up to the checkpoint,
/// the values the checkpointed run read: every variable read so far must
/// come from the same `-var` values (or from none on both).
pub fn check_variables(
    ck: &Checkpoint,
    path: &str,
    command_line: &[(String, Vec<String>)],
) -> Result<(), String> {
    let says = |name: &str, v: Option<&Vec<String>>| match v {
        Some(v) => format!("-var {name} {}", v.join(" ")),
        None => format!("no -var {name}"),
    };
    for (name, was) in &ck.reads {
        let now = given(command_line, name);
        if now != was.as_ref() {
            return Err(format!(
                "Checkpoint {path} was written with {}, this command line has {}: the script had read {name} before the checkpoint",
                says(name, was.as_ref()),
                says(name, now)
            ));
        }
    }
    Ok(())
}

fn crc(payload: &[u8]) -> u32 {
    let mut c = flate2::Crc::new();
    c.update(payload);
    c.sum()
}

/// Write `ck` to `path` atomically: a temporary file beside it, synced,
/// renamed over it, the directory synced. Returns the bytes written.
pub fn write<S: Serialize>(path: &str, ck: &Checkpoint<S>) -> Result<u64, String> {
    write_framed(path, MAGIC, FORMAT_VERSION, ck, "checkpoint")
}

/// `value` in bincode behind a header (`magic`, format `version`, payload
/// length, CRC-32), written atomically to `path`.
pub fn write_framed<T: Serialize>(
    path: &str,
    magic: &[u8; 8],
    version: u32,
    value: &T,
    kind: &str,
) -> Result<u64, String> {
    let payload =
        bincode::serialize(value).map_err(|e| format!("Cannot encode {kind} {path}: {e}"))?;
    let mut bytes = Vec::with_capacity(HEADER + payload.len());
    bytes.extend_from_slice(magic);
    bytes.extend_from_slice(&version.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    let tmp = format!("{path}.tmp");
    let fail = |e: std::io::Error| {
        format!(
            "Cannot write {kind} {path}: {}",
            crate::error::sys_error(&e)
        )
    };
    {
        let mut f = std::fs::File::create(&tmp).map_err(fail)?;
        f.write_all(&bytes).map_err(fail)?;
        f.sync_all().map_err(fail)?;
    }
    std::fs::rename(&tmp, path).map_err(fail)?;
    let dir = std::path::Path::new(path)
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(bytes.len() as u64)
}

/// Read and check a checkpoint: its kind, format version and checksum.
pub fn read(path: &str) -> Result<Checkpoint, String> {
    read_framed(path, MAGIC, FORMAT_VERSION, "checkpoint")
}

/// Read what [`write_framed`] wrote, checking its kind, version and checksum.
pub fn read_framed<T: serde::de::DeserializeOwned>(
    path: &str,
    magic: &[u8; 8],
    expected: u32,
    kind: &str,
) -> Result<T, String> {
    let bytes = std::fs::read(path)
        .map_err(|e| format!("Cannot open {kind} {path}: {}", crate::error::sys_error(&e)))?;
    if bytes.len() < 8 || &bytes[..8] != magic {
        // LAMMPS's restart files open with this magic string.
        let lammps = bytes.starts_with(b"LammpS RestartT");
        return Err(if lammps {
            format!("{path} is a LAMMPS restart file, not an lmpgran {kind}: lmpgran cannot read LAMMPS's binary restart files")
        } else {
            format!("{path} is not an lmpgran {kind}")
        });
    }
    if bytes.len() < HEADER {
        return Err(format!("{} {path} is truncated", capital(kind)));
    }
    let word = |a: usize, n: usize| -> u64 {
        let mut v = [0u8; 8];
        v[..n].copy_from_slice(&bytes[a..a + n]);
        u64::from_le_bytes(v)
    };
    let version = word(8, 4) as u32;
    if version != expected {
        return Err(format!(
            "{} {path} has format version {version}; this lmpgran reads version {expected}",
            capital(kind)
        ));
    }
    let len = word(12, 8);
    let sum = word(20, 4) as u32;
    let payload = &bytes[HEADER..];
    if payload.len() as u64 != len {
        return Err(format!(
            "{} {path} is truncated or corrupted: {} bytes of payload, {len} expected",
            capital(kind),
            payload.len()
        ));
    }
    if crc(payload) != sum {
        return Err(format!(
            "{} {path} is corrupted: its checksum does not match",
            capital(kind)
        ));
    }
    bincode::deserialize(payload).map_err(|e| format!("{} {path} is corrupted: {e}", capital(kind)))
}

fn capital(kind: &str) -> String {
    let mut c = kind.chars();
    c.next()
        .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
        .unwrap_or_default()
}

/// How often to checkpoint: every N steps, or once this much wall time
/// has passed since the last one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Every {
    Steps(i64),
    Seconds(f64),
}

impl Every {
    /// `N` (steps), `30s`, `10m`, `2h`.
    pub fn parse(s: &str) -> Result<Every, String> {
        let bad =
            || format!("Invalid -checkpoint-every {s}: give steps (1000) or a time (30s, 10m, 2h)");
        let (num, unit) = match s.char_indices().last() {
            Some((k, 's')) => (&s[..k], 1.0),
            Some((k, 'm')) => (&s[..k], 60.0),
            Some((k, 'h')) => (&s[..k], 3600.0),
            _ => {
                let n: i64 = s.parse().map_err(|_| bad())?;
                return if n > 0 {
                    Ok(Every::Steps(n))
                } else {
                    Err(bad())
                };
            }
        };
        let v: f64 = num.parse().map_err(|_| bad())?;
        if v > 0.0 && v.is_finite() {
            Ok(Every::Seconds(v * unit))
        } else {
            Err(bad())
        }
    }
}

/// `-checkpoint FILE [-checkpoint-every N|30s]`: where and when, and what
/// identifies the run a checkpoint belongs to.
#[derive(Debug)]
pub struct Checkpointer {
    pub path: String,
    pub every: Option<Every>,
    pub script_hash: u64,
    pub script: String,
    /// The command line's variables, to record with the reads.
    pub command_line: Vec<(String, Vec<String>)>,
    /// The run under way: its index among the script's runs, its scene
    /// (see [`Checkpoint::scene`]) and length.
    pub run_index: usize,
    pub scene: String,
    pub run_steps: i64,
    /// Step of the next checkpoint (i64::MAX: none due).
    due: i64,
    last: std::time::Instant,
    /// Each checkpoint written: step, bytes, seconds taken.
    pub written: Vec<(i64, u64, f64)>,
}

impl Checkpointer {
    pub fn new(
        path: String,
        every: Option<Every>,
        script_hash: u64,
        script: String,
        command_line: Vec<(String, Vec<String>)>,
    ) -> Self {
        Checkpointer {
            path,
            every,
            script_hash,
            script,
            command_line,
            run_index: 0,
            scene: String::new(),
            run_steps: 0,
            due: i64::MAX,
            last: std::time::Instant::now(),
            written: Vec::new(),
        }
    }

    /// A run starts (or resumes) at `step`.
    pub fn start_run(&mut self, run_index: usize, scene: String, run_steps: i64, step: i64) {
        (self.run_index, self.scene, self.run_steps) = (run_index, scene, run_steps);
        self.last = std::time::Instant::now();
        self.schedule(step);
    }

    fn schedule(&mut self, step: i64) {
        self.due = match self.every {
            Some(Every::Steps(n)) => (step / n) * n + n,
            _ => i64::MAX,
        };
    }

    /// The step the next checkpoint is due on, asked at `step`: a time
    /// interval that has passed makes the next step due.
    pub fn next_step(&mut self, step: i64) -> i64 {
        if let Some(Every::Seconds(s)) = self.every {
            if self.due == i64::MAX && self.last.elapsed().as_secs_f64() >= s {
                self.due = step + 1;
            }
        }
        self.due
    }

    /// What this run's checkpoints were (count, size, time each), once:
    /// the list starts afresh.
    pub fn report(&mut self) -> Option<String> {
        if self.written.is_empty() {
            return None;
        }
        let n = self.written.len();
        let bytes = self.written.iter().map(|x| x.1).max().unwrap_or(0);
        let secs: f64 = self.written.iter().map(|x| x.2).sum();
        self.written.clear();
        Some(format!(
            "lmpgran: {n} checkpoints written to {} in this run ({:.1} MB, {:.1} ms each)\n",
            self.path,
            bytes as f64 / 1e6,
            1e3 * secs / n as f64
        ))
    }

    /// Write a checkpoint of `sys` after this step's output, if one is due
    /// now (or `now`); `reads` are the variables read so far.
    pub fn save_if_due(
        &mut self,
        sys: &crate::engine::System,
        reads: &dyn Fn() -> Vec<String>,
        log: &mut crate::output::log::Log,
        thermo_next: i64,
        dumps: &mut [crate::output::dump_custom::DumpCustom],
        now: bool,
    ) -> Result<bool, String> {
        let step = sys.state.step;
        if !now && step != self.due {
            return Ok(false);
        }
        let t = std::time::Instant::now();
        let mut marks = Vec::with_capacity(dumps.len());
        for d in dumps.iter_mut() {
            marks.push(DumpMark {
                id: d.id.clone(),
                file: d.file.clone(),
                len: d.mark()?,
                next: d.next,
                last_written: d.last_written,
            });
        }
        let reads = reads()
            .into_iter()
            .map(|n| {
                let v = given(&self.command_line, &n).cloned();
                (n, v)
            })
            .collect();
        let ck = Checkpoint {
            script_hash: self.script_hash,
            script: self.script.clone(),
            reads,
            run_index: self.run_index,
            scene: self.scene.clone(),
            run_steps: self.run_steps,
            state: &sys.state,
            neighbor_builds: sys.work.stats.neighbor_builds,
            dangerous_builds: sys.work.stats.dangerous_builds,
            thermo_next,
            dumps: marks,
            log_len: log.mark(),
            held_warnings: log.held().to_vec(),
        };
        let bytes = write(&self.path, &ck)?;
        self.written.push((step, bytes, t.elapsed().as_secs_f64()));
        self.last = std::time::Instant::now();
        self.schedule(step);
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let mut state = crate::engine::System::new().state;
        state.step = 1234;
        state.atoms.push_default(7, 1, [0.5, -1.0, 2.25]);
        Checkpoint {
            script_hash: script_hash("run 10\n"),
            script: "in.lmp".into(),
            reads: vec![("E".into(), Some(vec!["1e5".into()])), ("x".into(), None)],
            run_index: 2,
            scene: "box".into(),
            run_steps: 10,
            state,
            neighbor_builds: 3,
            dangerous_builds: 0,
            thermo_next: 1300,
            dumps: vec![],
            log_len: Some(99),
            held_warnings: vec![],
        }
    }

    #[test]
    fn round_trip_and_every_damage_is_refused() {
        let dir = std::env::temp_dir().join(format!("lmpgran-ck-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ck").to_str().unwrap().to_string();
        let n = write(&path, &sample()).unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back.state.step, 1234);
        assert_eq!(back.state.atoms.x, vec![[0.5, -1.0, 2.25]]);
        assert_eq!((back.run_index, back.log_len), (2, Some(99)));
        let good = std::fs::read(&path).unwrap();
        assert_eq!(good.len() as u64, n);
        let damaged = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            read(&path).unwrap_err()
        };
        let mut flipped = good.clone();
        *flipped.last_mut().unwrap() ^= 1;
        assert!(damaged(&flipped).contains("checksum does not match"));
        assert!(damaged(&good[..good.len() - 5]).contains("truncated"));
        let mut other = good.clone();
        other[8] = 9;
        assert!(damaged(&other).contains("format version 9"));
        assert!(damaged(b"LammpS RestartT\x00\x01").contains("LAMMPS restart file"));
        assert!(damaged(b"hello").contains("not an lmpgran checkpoint"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn intervals_in_steps_or_time() {
        assert_eq!(Every::parse("1000"), Ok(Every::Steps(1000)));
        assert_eq!(Every::parse("30s"), Ok(Every::Seconds(30.0)));
        assert_eq!(Every::parse("10m"), Ok(Every::Seconds(600.0)));
        assert_eq!(Every::parse("1.5h"), Ok(Every::Seconds(5400.0)));
        for bad in ["0", "-5", "s", "10x", "", "0m"] {
            assert!(Every::parse(bad).is_err(), "{bad}");
        }
        assert_ne!(script_hash("a"), script_hash("b"));
    }

    #[test]
    fn only_the_variables_read_must_agree() {
        let ck = sample();
        let var = |n: &str, v: &str| (n.to_string(), vec![v.to_string()]);
        // Not read before the checkpoint: D0 may differ or be new.
        assert_eq!(check_variables(&ck, "ck", &[var("E", "1e5")]), Ok(()));
        assert_eq!(
            check_variables(&ck, "ck", &[var("D0", "9"), var("E", "1e5")]),
            Ok(())
        );
        let e = check_variables(&ck, "ck", &[var("E", "1e6")]).unwrap_err();
        assert_eq!(e, "Checkpoint ck was written with -var E 1e5, this command line has -var E 1e6: the script had read E before the checkpoint");
        let e = check_variables(&ck, "ck", &[]).unwrap_err();
        assert!(e.contains("this command line has no -var E"), "{e}");
        // Read from the script's own definition: no -var may replace it.
        let e = check_variables(&ck, "ck", &[var("E", "1e5"), var("x", "2")]).unwrap_err();
        assert!(e.contains("written with no -var x"), "{e}");
    }
}
