//! Generated formulas against Debian LAMMPS's answers: every segment of
//! golden/formulas/generated.txt.gz (written by `scripts/diff-formulas
//! --write`) is run by lmpgran, and its printed `F` lines, its thermo rows
//! and the error it ends with (if any) must be LAMMPS's, byte for byte.

use lmpgran::error::LmpError;
use lmpgran::input::Interpreter;
use lmpgran::output::log::Log;
use std::io::{Read, Write};
use std::sync::{Arc, Mutex};

#[derive(Clone, Default)]
struct Screen(Arc<Mutex<Vec<u8>>>);

impl Write for Screen {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

struct Segment {
    prelude: String,
    lines: Vec<String>,
    out: Vec<String>,
    error: Option<String>,
}

fn read_golden() -> (Vec<(String, String)>, Vec<Segment>) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden/formulas/generated.txt.gz");
    let file = std::fs::File::open(&path).expect("golden/formulas/generated.txt.gz");
    let mut text = String::new();
    flate2::read::GzDecoder::new(file)
        .read_to_string(&mut text)
        .expect("gzip text");
    let mut preludes: Vec<(String, String)> = Vec::new();
    let mut segs = Vec::new();
    let mut lines = text.lines();
    let mut cur: Option<Segment> = None;
    let mut in_out = false;
    while let Some(l) = lines.next() {
        if let Some(name) = l.strip_prefix("#PRELUDE ") {
            let mut body = String::new();
            for p in lines.by_ref() {
                if p == "#END" {
                    break;
                }
                body.push_str(p);
                body.push('\n');
            }
            preludes.push((name.to_string(), body));
        } else if let Some(rest) = l.strip_prefix("#SEG ") {
            let name = rest.split(' ').nth(1).unwrap_or("").to_string();
            cur = Some(Segment {
                prelude: name,
                lines: Vec::new(),
                out: Vec::new(),
                error: None,
            });
            in_out = false;
        } else if l == "#OUT" {
            in_out = true;
        } else if let Some(e) = l.strip_prefix("#ERR ") {
            let mut s = cur.take().expect("#ERR ends a segment");
            s.error = (e != "-").then(|| e.to_string());
            segs.push(s);
        } else if let Some(s) = cur.as_mut() {
            if in_out {
                s.out.push(l.to_string());
            } else {
                s.lines.push(l.to_string());
            }
        }
    }
    (preludes, segs)
}

/// The lines compared: `F` prints and thermo tables (header and rows).
fn answers(text: &str) -> Vec<String> {
    let mut keep = Vec::new();
    let mut inside = false;
    for l in text.lines() {
        if l.starts_with("F ") {
            keep.push(l.to_string());
        } else if l.split_whitespace().next() == Some("Step") {
            inside = true;
            keep.push(l.to_string());
        } else if l.starts_with("Loop time") {
            inside = false;
        } else if inside {
            let t = l.trim_start();
            let t = t.strip_prefix('-').unwrap_or(t);
            if t.starts_with(|c: char| c.is_ascii_digit()) {
                keep.push(l.to_string());
            }
        }
    }
    keep
}

fn run(script: &str) -> (Vec<String>, Option<String>) {
    let screen = Screen::default();
    let mut log = Log::new();
    log.screen = Some(Box::new(screen.clone()));
    log.echo_screen = false;
    log.echo_log = false;
    let mut it = Interpreter::new(log);
    let r = it.source("in.formulas", script);
    it.log.flush_all();
    let text = String::from_utf8_lossy(&screen.0.lock().unwrap()).to_string();
    let err = match r {
        Ok(()) => None,
        Err(LmpError::Command { message, .. }) => Some(message),
        Err(e) => Some(format!("{e}")),
    };
    (answers(&text), err)
}

#[test]
fn generated_formulas_match_lammps() {
    let (preludes, segs) = read_golden();
    assert!(segs.len() > 100, "too few segments: {}", segs.len());
    let mut formulas = 0;
    let mut erring = 0;
    let mut bad = Vec::new();
    for (k, s) in segs.iter().enumerate() {
        let pre = &preludes
            .iter()
            .find(|(n, _)| *n == s.prelude)
            .expect("segment's prelude")
            .1;
        let script: String = s.lines.iter().map(|l| format!("{l}\n")).collect();
        formulas += s
            .lines
            .iter()
            .filter(|l| l.starts_with("print \"F "))
            .count();
        erring += s.error.is_some() as usize;
        let (got, err) = run(&format!("{pre}{script}"));
        if got != s.out || err != s.error {
            let first = got
                .iter()
                .zip(&s.out)
                .find(|(g, w)| g != w)
                .map(|(g, w)| format!("lmpgran {g}\n   lmp {w}"));
            bad.push(format!(
                "segment {k}: {}\n  error lmp {:?}\n  lmpgran {:?}\n  last {:?}",
                first.unwrap_or_else(|| format!("{} lines vs {}", got.len(), s.out.len())),
                s.error,
                err,
                s.lines.last()
            ));
        }
    }
    assert!(formulas >= 20000, "only {formulas} formulas");
    assert!(erring > 500, "only {erring} errors");
    assert!(
        bad.is_empty(),
        "{} of {} segments differ from LAMMPS:\n{}",
        bad.len(),
        segs.len(),
        bad[..bad.len().min(30)].join("\n")
    );
}
