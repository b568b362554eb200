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
    pub fn find(&self, name: &str) -> Option<&Style> {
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
        };
        expr::eval(&e, &ctx, None)
    }

    /// Per-atom values of an atom-style (or equal-style, broadcast) variable.
    pub fn compute_atom(&self, name: &str, sys: &System) -> Result<Vec<f64>, String> {
        let ctx = EvalCtx {
            sys,
            vars: self,
            active: RefCell::new(Vec::new()),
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
}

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
        let r = expr::parse(f)
            .and_then(|e| expr::eval(&e, self, None))
            .map_err(|m| prefixed(name, m));
        self.active.borrow_mut().pop();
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
                let r = expr::parse(f)
                    .and_then(|e| expr::eval(&e, self, atom))
                    .map_err(|m| prefixed(name, m));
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
        Some(group_function(self.sys, name, args))
    }
}

/// An argument as LAMMPS's `parse_args` would hand it over: the word itself.
fn arg_text(e: &Expr) -> String {
    match e {
        Expr::Word(w) => w.clone(),
        Expr::Num(v) => format!("{v}"),
        _ => format!("{e:?}"),
    }
}

/// `Variable::group_function()` over the one group lmpgran has, `all`:
/// each sum runs over the atoms in index order as `Group`'s loops do, so
/// the rounding is LAMMPS's (mvv2e is 1 in the units lmpgran offers).
fn group_function(sys: &System, name: &str, args: &[Expr]) -> Result<f64, String> {
    let bad = || "Invalid group function in variable formula".to_string();
    // LAMMPS's parse_args gives `f()` one empty argument.
    let text: Vec<String> = if args.is_empty() {
        vec![String::new()]
    } else {
        args.iter().map(arg_text).collect()
    };
    if text[0] != "all" {
        return Err(format!(
            "Group ID '{}' in variable formula does not exist",
            text[0]
        ));
    }
    let base = match name {
        "count" | "mass" | "gyration" | "ke" => 1,
        _ => 2,
    };
    // The region is looked up before the component is checked, as LAMMPS.
    let region = match text.len().checked_sub(base) {
        Some(0) => None,
        Some(1) => Some(sys.scene.region(&text[base]).ok_or_else(|| {
            format!(
                "Region ID '{}' in variable formula does not exist",
                text[base]
            )
        })?),
        _ => return Err(bad()),
    };
    let a = &sys.state.atoms;
    let sel: Vec<usize> = (0..a.len())
        .filter(|&i| region.is_none_or(|r| r.matches(&a.x[i], false)))
        .collect();
    let prd = sys
        .scene
        .domain
        .as_ref()
        .map_or([0.0; 3], |d| [d.prd(0), d.prd(1), d.prd(2)]);
    // Domain::unmap for an orthogonal box.
    let unmap = |i: usize| {
        let (x, m) = (a.x[i], a.image[i]);
        [
            x[0] + m[0] as f64 * prd[0],
            x[1] + m[1] as f64 * prd[1],
            x[2] + m[2] as f64 * prd[2],
        ]
    };
    let mass = || sel.iter().fold(0.0, |s, &i| s + a.rmass[i]);
    let xcm = || {
        let total = mass();
        let mut c = [0.0; 3];
        for &i in &sel {
            let u = unmap(i);
            for d in 0..3 {
                c[d] += u[d] * a.rmass[i];
            }
        }
        if total > 0.0 {
            c.iter_mut().for_each(|v| *v /= total);
        }
        c
    };
    let rel = |i: usize, c: &[f64; 3]| {
        let u = unmap(i);
        [u[0] - c[0], u[1] - c[1], u[2] - c[2]]
    };
    let angmom = |c: &[f64; 3]| {
        let mut p = [0.0; 3];
        for &i in &sel {
            let ([dx, dy, dz], v, m) = (rel(i, c), a.v[i], a.rmass[i]);
            p[0] += m * (dy * v[2] - dz * v[1]);
            p[1] += m * (dz * v[0] - dx * v[2]);
            p[2] += m * (dx * v[1] - dy * v[0]);
        }
        p
    };
    let inertia = |c: &[f64; 3]| {
        let mut t = [[0.0; 3]; 3];
        for &i in &sel {
            let ([dx, dy, dz], m) = (rel(i, c), a.rmass[i]);
            t[0][0] += m * (dy * dy + dz * dz);
            t[1][1] += m * (dx * dx + dz * dz);
            t[2][2] += m * (dx * dx + dy * dy);
            t[0][1] -= m * dx * dy;
            t[1][2] -= m * dy * dz;
            t[0][2] -= m * dx * dz;
        }
        t[1][0] = t[0][1];
        t[2][1] = t[1][2];
        t[2][0] = t[0][2];
        t
    };
    let dim = || match text[1].as_str() {
        "x" => Ok(0),
        "y" => Ok(1),
        "z" => Ok(2),
        _ => Err(bad()),
    };
    Ok(match name {
        "count" => sel.len() as f64,
        "mass" => mass(),
        "xcm" => xcm()[dim()?],
        "vcm" => {
            let total = mass();
            let mut p = [0.0; 3];
            for &i in &sel {
                for d in 0..3 {
                    p[d] += a.v[i][d] * a.rmass[i];
                }
            }
            if total > 0.0 {
                p.iter_mut().for_each(|v| *v /= total);
            }
            p[dim()?]
        }
        "fcm" => {
            let mut f = [0.0; 3];
            for &i in &sel {
                for d in 0..3 {
                    f[d] += a.f[i][d];
                }
            }
            f[dim()?]
        }
        "bound" => {
            let k = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
                .iter()
                .position(|&k| k == text[1])
                .ok_or_else(bad)?;
            let (d, max) = (k / 2, k % 2 == 1);
            // BIG, LAMMPS's value for a group with no atoms.
            let mut e = if max { -1.0e20 } else { 1.0e20 };
            for &i in &sel {
                let x = a.x[i][d];
                // LAMMPS's MIN and MAX macros, as written.
                let keep = if max { e > x } else { e < x };
                e = if keep { e } else { x };
            }
            e
        }
        "gyration" => {
            let (total, c) = (mass(), xcm());
            let mut rg = 0.0;
            for &i in &sel {
                let [dx, dy, dz] = rel(i, &c);
                rg += (dx * dx + dy * dy + dz * dz) * a.rmass[i];
            }
            if total > 0.0 {
                (rg / total).sqrt()
            } else {
                0.0
            }
        }
        "ke" => {
            let mut one = 0.0;
            for &i in &sel {
                let v = a.v[i];
                one += (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * a.rmass[i];
            }
            one * 0.5
        }
        "angmom" => angmom(&xcm())[dim()?],
        "torque" => {
            let c = xcm();
            let mut t = [0.0; 3];
            for &i in &sel {
                let ([dx, dy, dz], f) = (rel(i, &c), a.f[i]);
                t[0] += dy * f[2] - dz * f[1];
                t[1] += dz * f[0] - dx * f[2];
                t[2] += dx * f[1] - dy * f[0];
            }
            t[dim()?]
        }
        "inertia" => {
            let t = inertia(&xcm());
            let (r, c) = match text[1].as_str() {
                "xx" => (0, 0),
                "yy" => (1, 1),
                "zz" => (2, 2),
                "xy" => (0, 1),
                "yz" => (1, 2),
                "xz" => (0, 2),
                _ => return Err(bad()),
            };
            t[r][c]
        }
        "omega" => {
            let c = xcm();
            omega(&angmom(&c), &inertia(&c))?[dim()?]
        }
        _ => unreachable!("group function names are checked by the caller"),
    })
}

/// `Group::omega`: L = I w solved by the adjugate while det(I) > 1e-6.
fn omega(l: &[f64; 3], i: &[[f64; 3]; 3]) -> Result<[f64; 3], String> {
    let det =
        i[0][0] * i[1][1] * i[2][2] + i[0][1] * i[1][2] * i[2][0] + i[0][2] * i[1][0] * i[2][1]
            - i[0][0] * i[1][2] * i[2][1]
            - i[0][1] * i[1][0] * i[2][2]
            - i[2][0] * i[1][1] * i[0][2];
    let invertible = det > 1.0e-6; // false for NaN too, as LAMMPS's test
    if !invertible {
        // A (nearly) singular I (two atoms, a line): principal axes instead.
        let (mut idiag, ev) = jacobi3(i).ok_or("Insufficient Jacobi rotations for group::omega")?;
        let ex = [ev[0][0], ev[1][0], ev[2][0]];
        let ey = [ev[0][1], ev[1][1], ev[2][1]];
        let mut ez = [ev[0][2], ev[1][2], ev[2][2]];
        let cross = [
            ex[1] * ey[2] - ex[2] * ey[1],
            ex[2] * ey[0] - ex[0] * ey[2],
            ex[0] * ey[1] - ex[1] * ey[0],
        ];
        if cross[0] * ez[0] + cross[1] * ez[1] + cross[2] * ez[2] < 0.0 {
            ez = ez.map(|v| -v);
        }
        let mut max = if idiag[0] > idiag[1] {
            idiag[0]
        } else {
            idiag[1]
        };
        max = if max > idiag[2] { max } else { idiag[2] };
        idiag.iter_mut().for_each(|d| {
            if *d < 1.0e-6 * max {
                *d = 0.0
            }
        });
        // MathExtra::angmom_to_omega.
        let body = |e: &[f64; 3], d: f64| {
            if d == 0.0 {
                0.0
            } else {
                (l[0] * e[0] + l[1] * e[1] + l[2] * e[2]) / d
            }
        };
        let wb = [
            body(&ex, idiag[0]),
            body(&ey, idiag[1]),
            body(&ez, idiag[2]),
        ];
        return Ok([0, 1, 2].map(|k| wb[0] * ex[k] + wb[1] * ey[k] + wb[2] * ez[k]));
    }
    let mut inv = [
        [
            i[1][1] * i[2][2] - i[1][2] * i[2][1],
            -(i[0][1] * i[2][2] - i[0][2] * i[2][1]),
            i[0][1] * i[1][2] - i[0][2] * i[1][1],
        ],
        [
            -(i[1][0] * i[2][2] - i[1][2] * i[2][0]),
            i[0][0] * i[2][2] - i[0][2] * i[2][0],
            -(i[0][0] * i[1][2] - i[0][2] * i[1][0]),
        ],
        [
            i[1][0] * i[2][1] - i[1][1] * i[2][0],
            -(i[0][0] * i[2][1] - i[0][1] * i[2][0]),
            i[0][0] * i[1][1] - i[0][1] * i[1][0],
        ],
    ];
    inv.iter_mut().flatten().for_each(|v| *v /= det);
    Ok([0, 1, 2].map(|r| inv[r][0] * l[0] + inv[r][1] * l[1] + inv[r][2] * l[2]))
}

/// `MathEigen::jacobi3`: LAMMPS's Jacobi eigensolver (math_eigen_impl.h)
/// step for step, eigenvalues decreasing, eigenvectors as columns; None
/// when 50 sweeps do not converge.
fn jacobi3(mat: &[[f64; 3]; 3]) -> Option<([f64; 3], [[f64; 3]; 3])> {
    const N: usize = 3;
    let mut m = *mat;
    let mut evec = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let max_entry_row = |m: &[[f64; 3]; 3], i: usize| {
        let mut j_max = i + 1;
        for j in i + 2..N {
            if m[i][j].abs() > m[i][j_max].abs() {
                j_max = j;
            }
        }
        j_max
    };
    // Row 2's entry (3) is never read, as in LAMMPS.
    let mut row = [max_entry_row(&m, 0), max_entry_row(&m, 1), N];
    let max_iters = 50 * N * (N - 1) / 2;
    let mut iters = 0;
    while iters < max_iters {
        let (mut i, mut j) = (0, row[0]);
        let mut max_entry = m[i][j].abs();
        for ii in 1..N - 1 {
            let jj = row[ii];
            if m[ii][jj].abs() > max_entry {
                max_entry = m[ii][jj].abs();
                i = ii;
                j = jj;
            }
        }
        if m[i][i] + m[i][j] == m[i][i] && m[j][j] + m[i][j] == m[j][j] {
            m[i][j] = 0.0;
            row[i] = max_entry_row(&m, i);
        }
        if m[i][j] == 0.0 {
            break;
        }
        // CalcRot
        let mut t = 1.0;
        let mjj_ii = m[j][j] - m[i][i];
        if mjj_ii != 0.0 {
            let mut kappa = mjj_ii;
            t = 0.0;
            let mij = m[i][j];
            if mij != 0.0 {
                kappa /= 2.0 * mij;
                t = 1.0 / ((1.0 + kappa * kappa).sqrt() + kappa.abs());
                if kappa < 0.0 {
                    t = -t;
                }
            }
        }
        let c = 1.0 / (1.0 + t * t).sqrt();
        let s = c * t;
        // ApplyRot
        m[i][i] -= t * m[i][j];
        m[j][j] += t * m[i][j];
        m[i][j] = 0.0;
        for w in 0..i {
            m[i][w] = m[w][i];
            m[w][i] = c * m[w][i] - s * m[w][j];
            if i == row[w] {
                row[w] = max_entry_row(&m, w);
            } else if m[w][i].abs() > m[w][row[w]].abs() {
                row[w] = i;
            }
        }
        for w in i + 1..j {
            m[w][i] = m[i][w];
            m[i][w] = c * m[i][w] - s * m[w][j];
        }
        for w in j + 1..N {
            m[w][i] = m[i][w];
            m[i][w] = c * m[i][w] - s * m[j][w];
        }
        row[i] = max_entry_row(&m, i);
        for w in 0..i {
            m[w][j] = s * m[i][w] + c * m[w][j];
            if j == row[w] {
                row[w] = max_entry_row(&m, w);
            } else if m[w][j].abs() > m[w][row[w]].abs() {
                row[w] = j;
            }
        }
        for w in i + 1..j {
            m[w][j] = s * m[w][i] + c * m[w][j];
            if j == row[w] {
                row[w] = max_entry_row(&m, w);
            } else if m[w][j].abs() > m[w][row[w]].abs() {
                row[w] = j;
            }
        }
        for w in j + 1..N {
            m[j][w] = s * m[w][i] + c * m[j][w];
        }
        row[j] = max_entry_row(&m, j);
        // ApplyRotLeft
        for v in 0..N {
            let eiv = evec[i][v];
            evec[i][v] = c * evec[i][v] - s * evec[j][v];
            evec[j][v] = s * eiv + c * evec[j][v];
        }
        iters += 1;
    }
    let mut eval = [m[0][0], m[1][1], m[2][2]];
    // SortRows, decreasing.
    for i in 0..N - 1 {
        let mut i_max = i;
        for j in i + 1..N {
            if eval[j] > eval[i_max] {
                i_max = j;
            }
        }
        eval.swap(i, i_max);
        evec.swap(i, i_max);
    }
    if iters == max_iters {
        return None;
    }
    // Rows to columns.
    let mut cols = evec;
    for (a, row) in evec.iter().enumerate() {
        for (b, &v) in row.iter().enumerate() {
            cols[b][a] = v;
        }
    }
    Some((eval, cols))
}
