//! The `variable` command's store and the evaluation of its styles.

use super::expr::{self, Context, Expr};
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
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Variables {
    pub vars: Vec<(String, Style)>,
    /// `randomequal`: made by the first `random()`/`normal()` of an
    /// equal-style formula with that call's seed, then shared by all.
    pub random_equal: RandomSlot,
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
    /// A variable by name; every lookup is a read (see [`ReadLog`]).
    pub fn find(&self, name: &str) -> Option<&Style> {
        self.reads.note(name);
        self.vars.iter().find(|(n, _)| n == name).map(|(_, s)| s)
    }

    pub fn remove(&mut self, name: &str) {
        self.vars.retain(|(n, _)| n != name);
    }

    /// Define or redefine, with LAMMPS's rules: index and loop variables
    /// that exist are left alone (so `-var` on the command line wins);
    /// string, equal, atom and format replace a variable of the same style.
    pub fn set(&mut self, name: &str, style: Style) -> Result<(), String> {
        if let Some(pos) = self.vars.iter().position(|(n, _)| n == name) {
            let old = &self.vars[pos].1;
            match (&style, old) {
                (Style::Index { .. } | Style::Loop { .. }, _) => return Ok(()),
                _ if std::mem::discriminant(&style) == std::mem::discriminant(old) => {
                    self.vars[pos].1 = style;
                }
                // A string variable may replace an index one given by -var.
                (Style::String(_), Style::Index { .. }) => return Ok(()),
                _ => {
                    return Err(format!(
                        "Cannot redefine variable {name} as a different style"
                    ))
                }
            }
        } else {
            self.vars.push((name.to_string(), style));
        }
        Ok(())
    }

    /// Text for `$name` / `${name}`, or None where LAMMPS's `retrieve` gives
    /// none (undefined, atom style). Equal style is formatted `%.15g`.
    pub fn retrieve(&self, name: &str, sys: &System) -> Result<Option<String>, String> {
        Ok(match self.find(name) {
            None => None,
            Some(Style::Index { values, which }) => values.get(*which).cloned(),
            Some(Style::Loop { pad, which, .. }) => Some(if *pad > 0 {
                format!("{:0width$}", which, width = *pad)
            } else {
                which.to_string()
            }),
            Some(Style::String(s)) => Some(s.clone()),
            Some(Style::Equal(_)) => {
                Some(cformat::fmt_f64("%.15g", self.compute_equal(name, sys)?))
            }
            Some(Style::Format { var, fmt }) => {
                if !matches!(self.find(var), Some(Style::Equal(_))) {
                    return Ok(None);
                }
                Some(cformat::fmt_f64(fmt, self.compute_equal(var, sys)?))
            }
            Some(Style::Getenv(v)) => Some(std::env::var(v).unwrap_or_default()),
            Some(Style::Atom(_)) => None,
        })
    }

    /// Evaluate an equal-style (or numeric) variable.
    pub fn compute_equal(&self, name: &str, sys: &System) -> Result<f64, String> {
        let ctx = EvalCtx {
            sys,
            vars: self,
            active: RefCell::new(Vec::new()),
            depth: Default::default(),
        };
        ctx.top(name)
    }

    /// Evaluate a formula given inline, as `$(...)` does.
    pub fn eval_formula(&self, formula: &str, sys: &System) -> Result<f64, String> {
        let e = expr::parse(formula)?;
        let ctx = EvalCtx {
            sys,
            vars: self,
            active: RefCell::new(Vec::new()),
            depth: Default::default(),
        };
        expr::eval(&e, &ctx, None)
    }

    /// Per-atom values of an atom-style (or equal-style, broadcast) variable.
    pub fn compute_atom(&self, name: &str, sys: &System) -> Result<Vec<f64>, String> {
        let ctx = EvalCtx {
            sys,
            vars: self,
            active: RefCell::new(Vec::new()),
            depth: Default::default(),
        };
        match self.find(name) {
            Some(Style::Atom(f)) => {
                let e = expr::parse(f).map_err(|m| prefixed(name, m))?;
                (0..sys.state.atoms.len())
                    .map(|i| expr::eval(&e, &ctx, Some(i)).map_err(|m| prefixed(name, m)))
                    .collect()
            }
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

/// Per-atom quantities a formula can name in atom-style context.
fn atom_value(sys: &System, w: &str, i: usize) -> Option<f64> {
    let a = &sys.state.atoms;
    if i >= a.len() {
        // (No atoms: an equal-style formula naming one is refused by name.)
        return None;
    }
    Some(match w {
        "id" => a.id[i] as f64,
        "type" => a.typ[i] as f64,
        "mass" => a.rmass[i],
        "radius" => a.radius[i],
        "x" => a.x[i][0],
        "y" => a.x[i][1],
        "z" => a.x[i][2],
        "vx" => a.v[i][0],
        "vy" => a.v[i][1],
        "vz" => a.v[i][2],
        "fx" => a.f[i][0],
        "fy" => a.f[i][1],
        "fz" => a.f[i][2],
        _ => return None,
    })
}

struct EvalCtx<'a> {
    sys: &'a System,
    vars: &'a Variables,
    active: RefCell<Vec<String>>,
    /// Formula levels the variables being evaluated reach, counted toward
    /// `expr::MAX_DEPTH` by the formula of a variable they refer to.
    depth: std::cell::Cell<usize>,
}

/// Stack a variable reference costs, in formula levels (its frames
/// between one formula and the next are about four levels' worth): a chain
/// of `v_name` references 100000 long overflowed the stack.
const VARIABLE_LEVELS: usize = 4;

/// `print_var_error`: an error met while evaluating variable `name` is
/// prefixed with it, once (the innermost variable names it).
fn prefixed(name: &str, m: String) -> String {
    // `error->all` in LAMMPS, not `print_var_error`.
    if m == "Calls to variable exceeded limit" {
        return m;
    }
    let already = m
        .strip_prefix("Variable ")
        .and_then(|r| r.split(' ').next())
        .is_some_and(|w| w.ends_with(':'));
    if already {
        m
    } else {
        format!("Variable {name}: {m}")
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
    for (word, len) in [("infinity", 8), ("inf", 3), ("nan", 3)] {
        if lower.starts_with(word) {
            let v = if word == "nan" {
                f64::NAN
            } else {
                f64::INFINITY
            };
            let _ = len;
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

impl EvalCtx<'_> {
    /// Evaluate an equal-style variable's formula (with the circularity
    /// check LAMMPS's `eval_in_progress` makes).
    fn equal(&self, name: &str, f: &str) -> Result<f64, String> {
        if self.active.borrow().iter().any(|n| n == name) {
            return Err(format!("Variable {name}: has a circular dependency"));
        }
        self.active.borrow_mut().push(name.to_string());
        let r = self.nested(f, None).map_err(|m| prefixed(name, m));
        self.active.borrow_mut().pop();
        r
    }

    /// Parse and evaluate a variable's formula inside those being evaluated.
    fn nested(&self, f: &str, atom: Option<usize>) -> Result<f64, String> {
        let before = self.depth.get();
        let outer = match before {
            0 => 0,
            d => d + VARIABLE_LEVELS,
        };
        let (e, deepest) = expr::parse_within(f, outer)?;
        self.depth.set(deepest.max(1));
        let r = expr::eval(&e, self, atom);
        self.depth.set(before);
        r
    }

    /// `Variable::retrieve`, evaluating within this formula's context.
    fn retrieve(&self, name: &str) -> Result<Option<String>, String> {
        Ok(match self.vars.find(name) {
            Some(Style::Equal(f)) => Some(cformat::fmt_f64("%.15g", self.equal(name, f)?)),
            Some(Style::Format { var, fmt }) => match self.vars.find(var) {
                Some(Style::Equal(f)) => Some(cformat::fmt_f64(fmt, self.equal(var, f)?)),
                _ => None,
            },
            _ => self.vars.retrieve(name, self.sys)?,
        })
    }

    /// `v_name` in a formula. Any style but atom is read as LAMMPS reads
    /// it: its `retrieve()` text (equal style as `%.15g`) through `atof`,
    /// in equal- and atom-style formulas alike.
    fn variable(&self, name: &str, atom: Option<usize>) -> Result<f64, String> {
        let style = self
            .vars
            .find(name)
            .ok_or_else(|| format!("Invalid variable reference v_{name} in variable formula"))?;
        match style {
            Style::Atom(f) => {
                if atom.is_none() {
                    return Err("Atom-style variable in equal-style variable formula".into());
                }
                if self.active.borrow().iter().any(|n| n == name) {
                    return Err(format!("Variable {name}: has a circular dependency"));
                }
                self.active.borrow_mut().push(name.to_string());
                let r = self.nested(f, atom).map_err(|m| prefixed(name, m));
                self.active.borrow_mut().pop();
                r
            }
            _ => match self.retrieve(name)? {
                Some(text) => Ok(c_atof(&text)),
                None => Err("Invalid variable evaluation in variable formula".into()),
            },
        }
    }

    /// The value of variable `name` itself (`${name}`, thermo `v_name`).
    fn top(&self, name: &str) -> Result<f64, String> {
        match self.vars.find(name) {
            Some(Style::Equal(f)) => self.equal(name, f),
            _ => self.variable(name, None),
        }
    }
}

impl Context for EvalCtx<'_> {
    fn word(&self, w: &str, atom: Option<usize>) -> Result<f64, String> {
        if let Some(v) = w.strip_prefix("v_") {
            return self.variable(v, atom);
        }
        if let Some(i) = atom {
            if let Some(v) = atom_value(self.sys, w, i) {
                return Ok(v);
            }
        }
        if let Some(v) = keyword_value(self.sys, w) {
            return Ok(v);
        }
        if atom_value(self.sys, w, 0).is_some()
            || self.sys.state.atoms.is_empty()
                && matches!(
                    w,
                    "x" | "y"
                        | "z"
                        | "vx"
                        | "vy"
                        | "vz"
                        | "fx"
                        | "fy"
                        | "fz"
                        | "mass"
                        | "radius"
                        | "id"
                        | "type"
                )
        {
            return Err(format!("Atom vector {w} in equal-style variable formula"));
        }
        Err(format!("Invalid thermo keyword '{w}' in variable formula"))
    }

    fn index(&self, w: &str, index: f64, _atom: Option<usize>) -> Result<f64, String> {
        let id = index as i64;
        let a = &self.sys.state.atoms;
        let i =
            a.id.iter()
                .position(|&t| t == id)
                .ok_or_else(|| format!("Variable atom ID {id} is not current"))?;
        atom_value(self.sys, w, i).ok_or_else(|| format!("Invalid {w}[] in variable formula"))
    }

    fn step(&self) -> i64 {
        self.sys.state.step
    }

    fn random(&self, v: &[f64], gaussian: bool, atom: Option<usize>) -> Result<f64, String> {
        let bad = || Err("Invalid math function in variable formula".to_string());
        if v.len() != 3 {
            return bad();
        }
        if atom.is_some() {
            // Atom-style formulas use LAMMPS's per-atom RanPark instead.
            return Err(
                "random() and normal() in atom-style variables are not supported by lmpgran".into(),
            );
        }
        if gaussian && v[1] < 0.0 {
            return bad();
        }
        let mut slot = self.vars.random_equal.0.lock().unwrap();
        if slot.is_none() {
            let seed = v[2] as i32;
            if seed <= 0 {
                return bad();
            }
            *slot = Some(RanMars::new(seed)?);
        }
        let r = slot.as_mut().unwrap();
        Ok(if gaussian {
            v[0] + v[1] * r.gaussian()
        } else {
            r.uniform() * (v[1] - v[0]) + v[0]
        })
    }

    fn group_func(&self, name: &str, args: &[Expr]) -> Option<Result<f64, String>> {
        const NAMES: [&str; 12] = [
            "count", "mass", "xcm", "vcm", "fcm", "bound", "gyration", "ke", "angmom", "torque",
            "inertia", "omega",
        ];
        if !NAMES.contains(&name) {
            return None;
        }
        Some(super::group_functions::group_function(self.sys, name, args))
    }
}
