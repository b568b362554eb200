//! The `variable` command's store and the evaluation of its styles.

use super::expr::{self, Context, Evaluator, RunClock, VarKind};
use crate::cformat;
use crate::engine::System;
use crate::output::thermo::keyword_value;
use std::cell::RefCell;

#[derive(Clone, Debug)]
pub enum Style {
    Index {
        values: Vec<String>,
        which: usize,
    },
    Loop {
        first: i64,
        last: i64,
        pad: usize,
        which: i64,
    },
    String(String),
    Equal(String),
    Atom(String),
    Format {
        var: String,
        fmt: String,
    },
    Getenv(String),
    /// `internal`: a number set by the command (and, in LAMMPS, by fixes).
    Internal(f64),
    /// `file`: the current value and the file's reader.
    File(std::sync::Arc<std::sync::Mutex<FileVar>>),
}

/// A file-style variable's reader (`VarReader::read_scalar`).
#[derive(Debug)]
pub struct FileVar {
    pub value: String,
    lines: std::vec::IntoIter<String>,
    /// The file ended at a `next`: LAMMPS deletes the variable.
    pub done: bool,
}

impl FileVar {
    /// Open `path` and read its first value.
    pub fn open(path: &str) -> Result<Self, String> {
        let text = std::fs::read(path).map_err(|e| {
            format!(
                "Cannot open file variable file {path}: {}",
                crate::error::sys_error(&e)
            )
        })?;
        let text = String::from_utf8_lossy(&text);
        let lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut f = FileVar {
            value: String::new(),
            lines: lines.into_iter(),
            done: false,
        };
        if !f.read() {
            return Err("File variable could not read value".into());
        }
        Ok(f)
    }

    /// The next non-blank line, without its `#` comment, cut at its first
    /// white space; false at the end of the file.
    pub fn read(&mut self) -> bool {
        for line in self.lines.by_ref() {
            let line = line.split('#').next().unwrap_or("");
            let ws = |c: char| matches!(c, ' ' | '\t' | '\n' | '\r' | '\x0c');
            let t = line.trim_start_matches(ws);
            let t = t.split(ws).next().unwrap_or("");
            if !t.is_empty() {
                self.value = t.to_string();
                return true;
            }
        }
        false
    }
}

impl Style {
    pub fn name(&self) -> &'static str {
        match self {
            Style::Index { .. } => "index",
            Style::Loop { .. } => "loop",
            Style::String(_) => "string",
            Style::Equal(_) => "equal",
            Style::Atom(_) => "atom",
            Style::Format { .. } => "format",
            Style::Getenv(_) => "getenv",
            Style::Internal(_) => "internal",
            Style::File(_) => "file",
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Variables {
    pub vars: Vec<(String, Style)>,
    /// `randomequal`: made by the first `random()`/`normal()` of an
    /// equal-style formula with that call's seed, then shared by all.
    pub random_equal: RandomSlot,
    /// `randomatom`: the same for atom-style formulas (seed + rank 0).
    pub random_atom: RandomSlot,
    /// Which of thermo's computes formulas may read, and when.
    pub thermo: ThermoComputes,
    /// The dumps' IDs, for `is_defined(dump,ID)`.
    pub dump_ids: Vec<String>,
    /// Every variable looked up so far, by name in first-read order: what
    /// a checkpoint's state can depend on (see `checkpoint::Checkpoint::reads`).
    pub reads: ReadLog,
}

/// The names of the variables read, kept from pool threads too (outputs
/// evaluate variables there).
#[derive(Debug, Default)]
pub struct ReadLog(std::sync::Mutex<Vec<String>>);

impl Clone for ReadLog {
    fn clone(&self) -> Self {
        ReadLog(std::sync::Mutex::new(self.names()))
    }
}

impl ReadLog {
    pub fn note(&self, name: &str) {
        let mut v = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if !v.iter().any(|n| n == name) {
            v.push(name.to_string());
        }
    }

    pub fn names(&self) -> Vec<String> {
        self.0.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
}

/// Thermo's `temp`, `press` and `pe` computes as formulas see them: made
/// (`init`) by a run for the keywords of the thermo style then in force,
/// forgotten by a new `thermo_style`, current between runs only at the
/// step where the last run's final thermo output invoked them.
#[derive(Clone, Debug, Default)]
pub struct ThermoComputes {
    /// temp, press, pe.
    pub init: [bool; 3],
    pub invoked: Option<i64>,
}

impl ThermoComputes {
    /// The computes thermo keywords `keys` make (`Thermo::parse_fields`).
    pub fn of(keys: &[String]) -> [bool; 3] {
        let mut c = [false; 3];
        for k in keys {
            match k.as_str() {
                "temp" | "ke" => c[0] = true,
                "press" | "pxx" | "pyy" | "pzz" | "pxy" | "pxz" | "pyz" => {
                    c[0] = true;
                    c[1] = true
                }
                "pe" | "evdwl" | "ecoul" | "epair" | "ebond" | "eangle" | "edihed" | "eimp"
                | "emol" | "elong" | "etail" | "ecouple" => c[2] = true,
                "etotal" | "econserve" => {
                    c[0] = true;
                    c[2] = true
                }
                "enthalpy" => c = [true; 3],
                _ => {}
            }
        }
        c
    }
}

/// A Mutex (outputs read variables from pool threads) that clones.
#[derive(Debug, Default)]
pub struct RandomSlot(std::sync::Mutex<Option<RanMars>>);

impl Clone for RandomSlot {
    fn clone(&self) -> Self {
        RandomSlot(std::sync::Mutex::new(self.0.lock().unwrap().clone()))
    }
}

/// LAMMPS's `RanMars` (Marsaglia's generator) and its polar Box-Muller.
#[derive(Clone, Debug)]
pub struct RanMars {
    u: [f64; 98],
    i97: usize,
    j97: usize,
    c: f64,
    cd: f64,
    cm: f64,
    second: Option<f64>,
}

impl RanMars {
    pub fn new(seed: i32) -> Result<Self, String> {
        if seed <= 0 || seed > 900000000 {
            return Err("Invalid seed for Marsaglia random # generator".into());
        }
        let ij = (seed - 1) / 30082;
        let kl = (seed - 1) - 30082 * ij;
        let (mut i, mut j) = ((ij / 177) % 177 + 2, ij % 177 + 2);
        let (mut k, mut l) = ((kl / 169) % 178 + 1, kl % 169);
        let mut u = [0.0; 98];
        for slot in u.iter_mut().skip(1) {
            let (mut s, mut t) = (0.0, 0.5);
            for _ in 0..24 {
                let m = ((i * j) % 179) * k % 179;
                i = j;
                j = k;
                k = m;
                l = (53 * l + 1) % 169;
                if (l * m) % 64 >= 32 {
                    s += t;
                }
                t *= 0.5;
            }
            *slot = s;
        }
        let mut r = RanMars {
            u,
            i97: 97,
            j97: 33,
            c: 362436.0 / 16777216.0,
            cd: 7654321.0 / 16777216.0,
            cm: 16777213.0 / 16777216.0,
            second: None,
        };
        r.uniform();
        Ok(r)
    }

    pub fn uniform(&mut self) -> f64 {
        let mut uni = self.u[self.i97] - self.u[self.j97];
        if uni < 0.0 {
            uni += 1.0;
        }
        self.u[self.i97] = uni;
        self.i97 = if self.i97 == 1 { 97 } else { self.i97 - 1 };
        self.j97 = if self.j97 == 1 { 97 } else { self.j97 - 1 };
        self.c -= self.cd;
        if self.c < 0.0 {
            self.c += self.cm;
        }
        uni -= self.c;
        if uni < 0.0 {
            uni += 1.0;
        }
        uni
    }

    pub fn gaussian(&mut self) -> f64 {
        if let Some(v) = self.second.take() {
            return v;
        }
        loop {
            let v1 = 2.0 * self.uniform() - 1.0;
            let v2 = 2.0 * self.uniform() - 1.0;
            let rsq = v1 * v1 + v2 * v2;
            if rsq < 1.0 && rsq != 0.0 {
                let fac = (-2.0 * rsq.ln() / rsq).sqrt();
                self.second = Some(v1 * fac);
                return v2 * fac;
            }
        }
    }
}

impl Variables {
    /// A variable by name (a file-style one that ended is gone); every
    /// lookup is a read (see [`ReadLog`]).
    pub fn find(&self, name: &str) -> Option<&Style> {
        self.reads.note(name);
        self.vars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, s)| s)
            .filter(|s| match s {
                Style::File(f) => !f.lock().map(|f| f.done).unwrap_or(true),
                _ => true,
            })
    }

    pub fn remove(&mut self, name: &str) {
        self.vars.retain(|(n, _)| n != name);
    }

    /// Define or redefine, with LAMMPS's rules: index, loop and file
    /// variables that exist are left alone (so `-var` on the command line
    /// wins); string, equal, atom and format replace a variable of the same
    /// style; an internal one keeps its value (LAMMPS stores the new one
    /// in the wrong slot).
    pub fn set(&mut self, name: &str, style: Style) -> Result<(), String> {
        self.vars.retain(|(n, s)| {
            n != name || !matches!(s, Style::File(f) if f.lock().map(|f| f.done).unwrap_or(true))
        });
        if let Some(pos) = self.vars.iter().position(|(n, _)| n == name) {
            let old = &self.vars[pos].1;
            match (&style, old) {
                (Style::Index { .. } | Style::Loop { .. } | Style::File(_), _) => return Ok(()),
                (Style::Internal(_), Style::Internal(_)) => return Ok(()),
                _ if std::mem::discriminant(&style) == std::mem::discriminant(old) => {
                    self.vars[pos].1 = style;
                }
                // A string variable may replace an index one given by -var.
                (Style::String(_), Style::Index { .. }) => return Ok(()),
                _ => return Err("Cannot redefine variable as a different style".into()),
            }
        } else {
            self.vars.push((name.to_string(), style));
        }
        Ok(())
    }

    fn ctx<'a>(&'a self, sys: &'a System) -> EvalCtx<'a> {
        EvalCtx {
            sys,
            vars: self,
            active: RefCell::new(Vec::new()),
        }
    }

    /// Text for `$name` / `${name}`, or None where LAMMPS's `retrieve` gives
    /// none (undefined, atom style). Equal style is formatted `%.15g`.
    pub fn retrieve(&self, name: &str, sys: &System) -> Result<Option<String>, String> {
        self.ctx(sys).retrieve(name)
    }

    /// Evaluate an equal-style (or internal) variable.
    pub fn compute_equal(&self, name: &str, sys: &System) -> Result<f64, String> {
        self.ctx(sys).compute_equal(name)
    }

    /// Evaluate a formula given inline, as `$(...)` does.
    pub fn eval_formula(&self, formula: &str, sys: &System) -> Result<f64, String> {
        let ctx = self.ctx(sys);
        Evaluator::new(&ctx).equal(formula, None)
    }

    /// Per-atom values of an atom-style (or equal-style, broadcast) variable.
    pub fn compute_atom(&self, name: &str, sys: &System) -> Result<Vec<f64>, String> {
        let ctx = self.ctx(sys);
        match self.find(name) {
            Some(Style::Atom(_)) => ctx.compute_atom(name),
            Some(_) => {
                let v = self.compute_equal(name, sys)?;
                Ok(vec![v; sys.state.atoms.len()])
            }
            None => Err(format!(
                "Variable name {name} for dump custom does not exist"
            )),
        }
    }
}

/// C's `atof`: the longest leading decimal number, 0 if there is none.
pub fn c_atof(s: &str) -> f64 {
    let t = s.trim_start_matches([' ', '\t', '\n', '\r', '\x0b', '\x0c']);
    let b = t.as_bytes();
    let mut k = 0;
    if k < b.len() && (b[k] == b'+' || b[k] == b'-') {
        k += 1;
    }
    let lower = t[k..].to_ascii_lowercase();
    for word in ["infinity", "inf", "nan"] {
        if lower.starts_with(word) {
            let v = if word == "nan" {
                f64::NAN
            } else {
                f64::INFINITY
            };
            return if b.first() == Some(&b'-') { -v } else { v };
        }
    }
    let digits = |k: &mut usize| {
        let s0 = *k;
        while *k < b.len() && b[*k].is_ascii_digit() {
            *k += 1;
        }
        *k - s0
    };
    let mut n = digits(&mut k);
    if k < b.len() && b[k] == b'.' {
        k += 1;
        n += digits(&mut k);
    }
    if n == 0 {
        return 0.0;
    }
    let mantissa_end = k;
    if k < b.len() && (b[k] == b'e' || b[k] == b'E') {
        let mut e = k + 1;
        if e < b.len() && (b[e] == b'+' || b[e] == b'-') {
            e += 1;
        }
        if digits(&mut e) > 0 {
            k = e;
        }
    }
    t[..k]
        .parse()
        .unwrap_or_else(|_| t[..mantissa_end].parse().unwrap_or(0.0))
}

/// C's `static_cast<int>` of a double on x86-64: out of range (or NaN)
/// gives INT_MIN.
fn c_int(x: f64) -> i32 {
    if x.is_nan() || x >= 2147483648.0 || x <= -2147483649.0 {
        i32::MIN
    } else {
        x as i32
    }
}

/// Per-atom quantities a formula can name (LAMMPS's atom vectors).
fn atom_value(sys: &System, w: &str, i: usize) -> f64 {
    let a = &sys.state.atoms;
    match w {
        "id" => a.id[i] as f64,
        "type" => a.typ[i] as f64,
        "mass" => a.rmass[i],
        "x" => a.x[i][0],
        "y" => a.x[i][1],
        "z" => a.x[i][2],
        "vx" => a.v[i][0],
        "vy" => a.v[i][1],
        "vz" => a.v[i][2],
        "fx" => a.f[i][0],
        "fy" => a.f[i][1],
        "fz" => a.f[i][2],
        _ => 0.0,
    }
}

struct EvalCtx<'a> {
    sys: &'a System,
    vars: &'a Variables,
    /// LAMMPS's `eval_in_progress`: the variables being evaluated.
    active: RefCell<Vec<String>>,
}

/// Stack one variable reference costs, in formula levels.
const VARIABLE_LEVELS: usize = 4;

impl EvalCtx<'_> {
    fn guarded<T>(&self, name: &str, f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
        if self.in_progress(name) {
            return Err(format!("Variable {name}: has a circular dependency"));
        }
        // Each reference costs the stack about VARIABLE_LEVELS formula
        // levels: a chain of `v_name` references shares the nesting limit
        // (8000 of them overflowed the stack; LAMMPS crashes past 12000).
        if (self.active.borrow().len() + 1) * VARIABLE_LEVELS > expr::MAX_DEPTH {
            return Err(format!(
                "Variable {name}: Variable formula nested more than {} levels deep",
                expr::MAX_DEPTH
            ));
        }
        self.active.borrow_mut().push(name.to_string());
        let r = f();
        self.active.borrow_mut().pop();
        r
    }

    /// `Variable::compute_equal(ivar)`.
    fn compute_equal(&self, name: &str) -> Result<f64, String> {
        match self.vars.find(name) {
            Some(Style::Equal(f)) => {
                self.guarded(name, || Evaluator::new(self).equal(f, Some(name)))
            }
            Some(Style::Internal(v)) => Ok(*v),
            Some(Style::Atom(_)) => Err(format!(
                "Variable {name}: Atom-style variable in equal-style variable formula"
            )),
            Some(_) => match self.retrieve(name)? {
                Some(t) => Ok(c_atof(&t)),
                None => Err(format!(
                    "Variable {name}: Invalid variable evaluation in variable formula"
                )),
            },
            None => Err(format!(
                "Invalid variable reference v_{name} in variable formula"
            )),
        }
    }

    /// `Variable::compute_atom(ivar)`: scan, fold, evaluate per atom.
    fn compute_atom(&self, name: &str) -> Result<Vec<f64>, String> {
        let Some(Style::Atom(f)) = self.vars.find(name) else {
            return Err(format!(
                "Variable {name}: Invalid variable evaluation in variable formula"
            ));
        };
        self.guarded(name, || {
            let mut tree = Evaluator::new(self).evaluate(f, true, Some(name))?;
            expr::collapse(&mut tree, self)?;
            (0..self.sys.state.atoms.len())
                .map(|i| expr::eval_tree(&tree, self, i))
                .collect()
        })
    }

    /// `Variable::retrieve`.
    fn retrieve(&self, name: &str) -> Result<Option<String>, String> {
        let Some(style) = self.vars.find(name) else {
            return Ok(None);
        };
        if let Style::Index { values, which } = style {
            if *which >= values.len() {
                return Ok(None);
            }
        }
        self.guarded(name, || {
            Ok(match style {
                Style::Index { values, which } => values.get(*which).cloned(),
                Style::Loop { pad, which, .. } => Some(if *pad > 0 {
                    format!("{:0width$}", which, width = *pad)
                } else {
                    which.to_string()
                }),
                Style::String(s) => Some(s.clone()),
                Style::Equal(f) => {
                    let v = Evaluator::new(self).equal(f, Some(name))?;
                    Some(cformat::fmt_f64("%.15g", v))
                }
                Style::Format { var, fmt } => {
                    if !matches!(
                        self.vars.find(var),
                        Some(Style::Equal(_) | Style::Internal(_))
                    ) {
                        return Ok(None);
                    }
                    Some(cformat::fmt_f64(fmt, self.compute_equal(var)?))
                }
                Style::Getenv(v) => Some(std::env::var(v).unwrap_or_default()),
                Style::Internal(v) => Some(cformat::fmt_f64("%.15g", *v)),
                Style::File(f) => Some(f.lock().map(|f| f.value.clone()).unwrap_or_default()),
                Style::Atom(_) => None,
            })
        })
    }

    /// The shared generator `slot`, made with `seed` on first use.
    fn random(slot: &RandomSlot, seed: i32, gaussian: bool) -> Result<f64, String> {
        let mut g = slot.0.lock().unwrap_or_else(|e| e.into_inner());
        if g.is_none() {
            if seed <= 0 {
                return Err("Invalid math function in variable formula".into());
            }
            *g = Some(RanMars::new(seed)?);
        }
        let r = g.as_mut().expect("made above");
        Ok(if gaussian { r.gaussian() } else { r.uniform() })
    }
}

/// Thermo keywords that need a run going on.
const RUN_ONLY: [&str; 6] = ["elapsed", "elaplong", "cpu", "tpcpu", "spcpu", "cpuremain"];

impl Context for EvalCtx<'_> {
    fn box_exists(&self) -> bool {
        self.sys.scene.domain.is_some()
    }

    fn thermo(&self, word: &str) -> Result<Option<f64>, String> {
        let running = self.sys.work.run_bounds.is_some();
        if RUN_ONLY.contains(&word) && !running {
            return Err("This variable thermo keyword cannot be used between runs".into());
        }
        let t = &self.vars.thermo;
        let current = running || t.invoked == Some(self.sys.state.step);
        // `Thermo::evaluate_keyword`'s checks, in its order.
        let need = |k: usize, name: &str| -> Result<(), String> {
            if !t.init[k] {
                return Err(format!(
                    "Thermo keyword in variable requires thermo to use/init {name}"
                ));
            }
            if !current {
                return Err(
                    "Compute used in variable thermo keyword between runs is not current".into(),
                );
            }
            Ok(())
        };
        match word {
            "temp" | "ke" => need(0, "temp")?,
            "press" => need(1, "press")?,
            "pe" => need(2, "pe")?,
            "etotal" => {
                need(2, "pe")?;
                need(0, "temp")?
            }
            "evdwl" | "ecoul" | "epair" | "emol" if !current => {
                return Err("Energy was not tallied on needed timestep".into())
            }
            "evdwl" | "ecoul" | "epair" | "emol" => need(2, "pe")?,
            _ => {}
        }
        Ok(keyword_value(self.sys, word))
    }

    fn natoms(&self) -> usize {
        self.sys.state.atoms.len()
    }

    fn atom_value(&self, word: &str, i: usize) -> f64 {
        atom_value(self.sys, word, i)
    }

    fn atom_index(&self, id: i64) -> Option<usize> {
        self.sys.state.atoms.id.iter().position(|&t| t == id)
    }

    fn max_tag(&self) -> i64 {
        self.sys.state.atoms.id.iter().copied().max().unwrap_or(0)
    }

    fn in_region(&self, name: &str, i: usize) -> bool {
        self.sys
            .scene
            .region(name)
            .is_some_and(|r| r.matches(&self.sys.state.atoms.x[i], false))
    }

    fn region_exists(&self, name: &str) -> bool {
        self.sys.scene.region(name).is_some()
    }

    fn var_kind(&self, name: &str) -> VarKind {
        match self.vars.find(name) {
            None => VarKind::Missing,
            Some(Style::Internal(v)) => VarKind::Internal(*v),
            Some(Style::Atom(f)) => VarKind::Atom(f.clone()),
            Some(_) => VarKind::Text,
        }
    }

    fn retrieve(&self, name: &str) -> Result<Option<String>, String> {
        EvalCtx::retrieve(self, name)
    }

    fn in_progress(&self, name: &str) -> bool {
        self.active.borrow().iter().any(|n| n == name)
    }

    fn atom_values(&self, name: &str) -> Result<Vec<f64>, String> {
        self.compute_atom(name)
    }

    fn group(&self, name: &str, args: &[String]) -> Option<Result<f64, String>> {
        Some(super::group_functions::group_function(self.sys, name, args))
    }

    fn info(&self, func: &str, category: &str, what: &str) -> Result<bool, String> {
        super::info::query(self.sys, self.vars, func, category, what)
    }

    fn fix_style(&self, id: &str) -> Option<&'static str> {
        self.sys
            .scene
            .fixes
            .iter()
            .find(|f| f.id() == id)
            .map(|f| f.style())
    }

    fn next(&self, name: &str) -> Result<f64, String> {
        match self.vars.find(name) {
            Some(Style::File(f)) => {
                let mut f = f.lock().unwrap_or_else(|e| e.into_inner());
                let v = c_atof(&f.value);
                if !f.read() {
                    f.done = true;
                }
                Ok(v)
            }
            _ => Err("Invalid variable style in special function next".into()),
        }
    }

    fn step(&self) -> i64 {
        self.sys.state.step
    }

    fn run(&self) -> Option<RunClock> {
        self.sys.work.run_bounds.map(|(begin, end)| RunClock {
            step: self.sys.state.step,
            begin,
            end,
            dt: self.sys.scene.dt,
        })
    }

    fn random_equal(&self, seed: f64, gaussian: bool) -> Result<f64, String> {
        EvalCtx::random(&self.vars.random_equal, c_int(seed), gaussian)
    }

    fn random_atom(&self, seed: f64, gaussian: bool) -> Result<f64, String> {
        EvalCtx::random(&self.vars.random_atom, c_int(seed), gaussian)
    }

    fn seed_atom(&self, seed: f64) -> Result<(), String> {
        let mut g = self
            .vars
            .random_atom
            .0
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if g.is_none() {
            let seed = c_int(seed);
            if seed <= 0 {
                return Err("Invalid math function in variable formula".into());
            }
            *g = Some(RanMars::new(seed)?);
        }
        Ok(())
    }
}
