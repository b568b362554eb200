//! The input layer: reads a LAMMPS script, substitutes variables, and
//! turns each command into changes of the plain scene the engine runs.

pub mod commands;
pub mod expr;
mod group_functions;
mod info;
pub mod lines;
pub mod plan;
pub mod variable;

use crate::engine::System;
use crate::error::LmpError;
use crate::output::dump_custom::{AtomVariables, DumpCustom};
use crate::output::log::Log;
use crate::output::thermo::{EqualVariables, Thermo};
use variable::Variables;

/// Where the command being executed came from.
#[derive(Clone, Debug, Default)]
pub struct Origin {
    pub file: String,
    pub line: usize,
    pub text: String,
}

pub struct Interpreter {
    pub sys: System,
    pub vars: Variables,
    pub log: Log,
    pub thermo: Thermo,
    pub thermo_lost_reset_warned: bool,
    pub dumps: Vec<DumpCustom>,
    /// Commands accepted that change nothing in a single-process engine.
    pub no_effect: Vec<String>,
    /// `--plan`: resolve the scene and report it instead of running.
    pub plan_only: bool,
    pub origin: Origin,
    pub atom_style_set: bool,
    pub newton_set_off: bool,
    pub include_depth: usize,
    pub wall_start: std::time::Instant,
    pub runs: usize,
    /// `boundary` given before the box exists.
    pub pending_boundary: Option<[[crate::engine::domain::Boundary; 2]; 3]>,
    /// Atom ids to indices, for commands naming one atom at a time.
    pub id_map: crate::engine::atoms::IdMap,
    /// `-checkpoint`: where and when runs are checkpointed.
    pub checkpointer: Option<crate::checkpoint::Checkpointer>,
    /// `-resume`: the checkpoint this script goes on from, until its run.
    pub resume: Option<Resume>,
    /// A signal stopped a run: the script ends there.
    pub stopped: Option<i32>,
    /// `LMPGRAN_STOP_AT_STEP`: stop as if signalled after this step.
    pub stop_at: Option<i64>,
    /// `restart N file ...`: periodic restart files.
    pub restart_every: Option<commands::restart::RestartEvery>,
    /// A soft fix halt ended a run: later runs are skipped (LAMMPS's
    /// forced timer timeout, until `clear`).
    pub timed_out: bool,
    /// The fuzzing harness's caps on atoms and run steps (never set by
    /// the command line).
    pub fuzz_limits: Option<crate::fuzz::Limits>,
}

/// A script being resumed: until the checkpoint's run its commands rebuild
/// the scene silently (no screen, no log, runs skipped).
pub struct Resume {
    pub checkpoint: crate::checkpoint::Checkpoint,
    pub path: String,
    /// The log file to reopen at the checkpoint's length.
    pub log_path: Option<String>,
    /// The screen and the echo settings, held back while the script is
    /// replayed.
    pub screen: Option<Box<dyn std::io::Write + Send>>,
    pub echo: (bool, bool),
}

/// Error text that stops the script, before location is attached.
pub type CmdResult = Result<(), String>;

impl Interpreter {
    pub fn new(log: Log) -> Self {
        Self {
            sys: System::new(),
            vars: Variables::default(),
            log,
            thermo: Thermo::default(),
            thermo_lost_reset_warned: false,
            dumps: Vec::new(),
            no_effect: Vec::new(),
            plan_only: false,
            origin: Origin::default(),
            atom_style_set: false,
            newton_set_off: false,
            include_depth: 0,
            wall_start: std::time::Instant::now(),
            runs: 0,
            pending_boundary: None,
            id_map: Default::default(),
            checkpointer: None,
            resume: None,
            stopped: None,
            stop_at: None,
            restart_every: None,
            timed_out: false,
            fuzz_limits: None,
        }
    }

    fn error(&self, message: String) -> LmpError {
        LmpError::Command {
            message,
            file: self.origin.file.clone(),
            line: self.origin.line,
            command: self.origin.text.clone(),
        }
    }

    /// Run script text; `name` is how errors refer to it.
    pub fn source(&mut self, name: &str, src: &str) -> Result<(), LmpError> {
        for line in lines::logical_lines(src) {
            self.origin = Origin {
                file: name.to_string(),
                line: line.number,
                text: line.text.clone(),
            };
            self.log.echo(&line.text);
            let words = match self.parse(&line.text) {
                Ok(w) => w,
                Err(m) => return Err(self.error(m)),
            };
            if words.is_empty() {
                continue;
            }
            self.origin.text = words.join(" ");
            let saved = self.origin.clone();
            let done = self.execute(&words);
            if let Some(signal) = self.stopped {
                return Err(LmpError::Stopped {
                    signal,
                    message: done.err().unwrap_or_default(),
                });
            }
            if let Err(m) = done {
                self.origin = saved;
                return Err(self.error(m));
            }
            self.origin = saved;
        }
        Ok(())
    }

    /// Comment removal, `$` substitution, word splitting.
    pub fn parse(&mut self, text: &str) -> Result<Vec<String>, String> {
        let stripped = lines::strip_comment(text).to_string();
        let substituted = self.substitute(&stripped)?;
        lines::split_words(&substituted)
    }

    /// `Input::substitute`: replace `$x`, `${name}`, `$(expr)` and
    /// `$(expr:fmt)` outside quotes, once, left to right; each replacement
    /// is echoed like LAMMPS echoes it.
    pub fn substitute(&mut self, s: &str) -> Result<String, String> {
        const ECHO_LIMIT: usize = 16 << 20;
        let mut echoed = 0;
        let b = s.as_bytes();
        let mut out = String::new();
        let mut q = 0u8;
        let mut i = 0;
        while i < b.len() {
            if b[i] == b'$' && q == 0 {
                let (value, beyond) = if b.get(i + 1) == Some(&b'{') {
                    let end = s[i + 2..].find('}').ok_or("Invalid variable name")?;
                    let name = &s[i + 2..i + 2 + end];
                    let v = self.vars.retrieve(name, &self.sys)?;
                    (
                        v.ok_or_else(|| format!("Substitution for illegal variable {name}"))?,
                        i + 3 + end,
                    )
                } else if b.get(i + 1) == Some(&b'(') {
                    let mut depth = 0;
                    let mut k = i + 2;
                    while k < b.len() && !(b[k] == b')' && depth == 0) {
                        match b[k] {
                            b'(' => depth += 1,
                            b')' => depth -= 1,
                            _ => {}
                        }
                        k += 1;
                    }
                    if k >= b.len() {
                        return Err("Invalid immediate variable".into());
                    }
                    let mut body = &s[i + 2..k];
                    let mut fmt = "%.20g".to_string();
                    if let Some(c) = body.rfind(':') {
                        if body[c + 1..].starts_with('%') {
                            // LAMMPS copies it into a 64-byte buffer.
                            fmt = truncated(&body[c + 1..], 63).to_string();
                            body = &body[..c];
                        }
                    }
                    if !valid_immediate_format(&fmt) {
                        return Err("Incorrect conversion in format string".into());
                    }
                    let v = self.vars.eval_formula(body, &self.sys)?;
                    (immediate_text(&fmt, v), k + 1)
                } else if let Some(c) = s[i + 1..].chars().next() {
                    let name = &s[i + 1..i + 1 + c.len_utf8()];
                    let v = self.vars.retrieve(name, &self.sys)?;
                    (
                        v.ok_or_else(|| format!("Substitution for illegal variable {name}"))?,
                        i + 2,
                    )
                } else {
                    return Err("Substitution for illegal variable ".to_string());
                };
                out.push_str(&value);
                i = beyond;
                // LAMMPS echoes the line after each substitution: quadratic
                // in a long line with many (a 1 MB line of 40000 wrote 40 GB
                // of log). Here the echo of one line stops at 16 MB, and
                // nothing is built when nothing is echoed.
                if self.log.echoes() && echoed < ECHO_LIMIT {
                    let progress = format!("{}{}", out, &s[i..]);
                    echoed += progress.len() + 1;
                    if echoed < ECHO_LIMIT {
                        self.log.echo(&progress);
                    } else {
                        self.log
                            .echo("lmpgran: substitution echo of this line stopped at 16 MB");
                    }
                }
                continue;
            }
            if q == 0 {
                if s[i..].starts_with("\"\"\"") {
                    q = 3;
                    out.push_str("\"\"");
                    i += 2;
                } else if b[i] == b'"' {
                    q = 2;
                } else if b[i] == b'\'' {
                    q = 1;
                }
            } else if q == 3 && s[i..].starts_with("\"\"\"") {
                q = 0;
                out.push_str("\"\"");
                i += 2;
            } else if (q == 2 && b[i] == b'"') || (q == 1 && b[i] == b'\'') {
                q = 0;
            }
            let ch = s[i..].chars().next().unwrap();
            out.push(ch);
            i += ch.len_utf8();
        }
        Ok(out)
    }

    /// Substitute ignoring quotes, as `print` does on its own text.
    pub fn substitute_all(&mut self, s: &str) -> Result<String, String> {
        // Quote characters are literal here: protect them from the quote rule.
        let guarded = s.replace('"', "\u{1}").replace('\'', "\u{2}");
        Ok(self
            .substitute(&guarded)?
            .replace('\u{1}', "\"")
            .replace('\u{2}', "'"))
    }

    /// Close dumps and the log, print LAMMPS's final line.
    pub fn finish(&mut self) {
        for d in &mut self.dumps {
            d.close();
        }
        let t = self.wall_start.elapsed().as_secs();
        self.log.msg(&format!(
            "Total wall time: {}:{:02}:{:02}\n",
            t / 3600,
            (t / 60) % 60,
            t % 60
        ));
        self.log.flush_all();
    }
}

/// `$(...:fmt)`'s text: LAMMPS writes it into 256 bytes (`snprintf`),
/// so at most 255 are kept. Widths and precisions far beyond are first cut
/// to what leaves those 255 bytes the same (a right-justified number whose
/// width passes 255 + its longest digits starts with 255 spaces): a width
/// of 1e9 no longer builds a gigabyte of spaces.
fn immediate_text(fmt: &str, v: f64) -> String {
    const KEEP: usize = 255;
    let text = crate::cformat::fmt_f64(&clamped_format(fmt, KEEP + 1500, KEEP + 1100), v);
    truncated(&text, KEEP).to_string()
}

/// `fmt` with every run of digits after a `%` (width, precision) capped.
fn clamped_format(fmt: &str, max_width: usize, max_precision: usize) -> String {
    let mut out = String::with_capacity(fmt.len());
    let mut rest = fmt;
    while let Some(k) = rest.find('%') {
        out.push_str(&rest[..=k]);
        rest = &rest[k + 1..];
        let flags = rest.len() - rest.trim_start_matches([' ', '0', '-', '+', '#']).len();
        out.push_str(&rest[..flags]);
        rest = &rest[flags..];
        let mut precision = false;
        loop {
            let n = rest.len() - rest.trim_start_matches(|c: char| c.is_ascii_digit()).len();
            if n > 0 {
                let cap = if precision { max_precision } else { max_width };
                let value = rest[..n].parse::<usize>().map_or(cap, |x| x.min(cap));
                out.push_str(&value.to_string());
                rest = &rest[n..];
            }
            if !precision && rest.starts_with('.') {
                out.push('.');
                rest = &rest[1..];
                precision = true;
                continue;
            }
            break;
        }
    }
    out.push_str(rest);
    out
}

/// At most `n` bytes of `s` (on a character boundary).
fn truncated(s: &str, n: usize) -> &str {
    let mut k = n.min(s.len());
    while !s.is_char_boundary(k) {
        k -= 1;
    }
    &s[..k]
}

/// Does `%[0-9 ]*\.[0-9]+[efgEFG]` occur in the format `$(...:fmt)` gives
/// (LAMMPS's `utils::strmatch` searches, it does not anchor)?
pub(crate) fn valid_immediate_format(f: &str) -> bool {
    f.match_indices('%').any(|(k, _)| format_at(&f[k..]))
}

/// `%[0-9 ]*\.[0-9]+[efgEFG]` at the start of `f`.
fn format_at(f: &str) -> bool {
    let Some(r) = f.strip_prefix('%') else {
        return false;
    };
    let r = r.trim_start_matches(|c: char| c.is_ascii_digit() || c == ' ');
    let Some(r) = r.strip_prefix('.') else {
        return false;
    };
    let digits = r.len() - r.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    digits > 0 && r[digits..].starts_with(['e', 'f', 'g', 'E', 'F', 'G'])
}

/// The interpreter's variables, as the outputs evaluate them.
pub(crate) struct VarView<'a>(pub &'a Variables);

impl AtomVariables for VarView<'_> {
    fn atom_values(&self, name: &str, sys: &System) -> Result<Vec<f64>, String> {
        self.0.compute_atom(name, sys)
    }
}

impl EqualVariables for VarView<'_> {
    fn equal_value(&self, name: &str, sys: &System) -> Result<f64, String> {
        self.0.compute_equal(name, sys)
    }
}

impl crate::output::outputs::VariableValues for VarView<'_> {
    fn read_names(&self) -> Vec<String> {
        self.0.reads.names()
    }
}
