//! Thermodynamic output (`thermo`, `thermo_style`, `thermo_modify`) in the
//! one-line layout of LAMMPS 29Sep2021: a header of keyword names, then
//! one row per output step, ints `%8d` and floats `%12.8g` by default.

use crate::cformat::{self, Arg};
use crate::engine::System;

/// Value type of a thermo keyword: decides its default format.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Int,
    Float,
}

/// Header label and kind of a keyword, or None if unknown.
pub fn keyword_info(k: &str) -> Option<(String, Kind)> {
    let (label, kind) = match k {
        "step" => ("Step", Kind::Int),
        "elapsed" => ("Elapsed", Kind::Int),
        "elaplong" => ("Elaplong", Kind::Int),
        "dt" => ("Dt", Kind::Float),
        "time" => ("Time", Kind::Float),
        "cpu" => ("CPU", Kind::Float),
        "tpcpu" => ("T/CPU", Kind::Float),
        "spcpu" => ("S/CPU", Kind::Float),
        "atoms" => ("Atoms", Kind::Int),
        "temp" => ("Temp", Kind::Float),
        "ke" => ("KinEng", Kind::Float),
        "pe" => ("PotEng", Kind::Float),
        "etotal" => ("TotEng", Kind::Float),
        "evdwl" => ("E_vdwl", Kind::Float),
        "epair" => ("E_pair", Kind::Float),
        "emol" => ("E_mol", Kind::Float),
        "press" => ("Press", Kind::Float),
        "vol" => ("Volume", Kind::Float),
        "lx" => ("Lx", Kind::Float),
        "ly" => ("Ly", Kind::Float),
        "lz" => ("Lz", Kind::Float),
        "xlo" => ("Xlo", Kind::Float),
        "xhi" => ("Xhi", Kind::Float),
        "ylo" => ("Ylo", Kind::Float),
        "yhi" => ("Yhi", Kind::Float),
        "zlo" => ("Zlo", Kind::Float),
        "zhi" => ("Zhi", Kind::Float),
        "erotate" => ("E_rot", Kind::Float),
        "egrav" => ("E_grav", Kind::Float),
        "eelastic" => ("E_elastic", Kind::Float),
        "emech" => ("E_mech", Kind::Float),
        "edissip" => ("E_dissip", Kind::Float),
        "elost" => ("E_lost", Kind::Float),
        _ => {
            if k.starts_with("v_") {
                return Some((k.to_string(), Kind::Float));
            }
            return None;
        }
    };
    Some((label.to_string(), kind))
}

/// Current value of a thermo keyword (not `v_`), shared with variables.
pub fn keyword_value(sys: &System, k: &str) -> Option<f64> {
    let d = sys.scene.domain.as_ref();
    let box_val = |f: &dyn Fn(&crate::engine::domain::Domain) -> f64| d.map(f).unwrap_or(0.0);
    Some(match k {
        "step" => sys.state.step as f64,
        "elapsed" => (sys.state.step - sys.view().run_first_step()) as f64,
        // From the run's `start` step (LAMMPS's beginstep).
        "elaplong" => {
            let begin = sys
                .work
                .run_bounds
                .map_or(sys.view().run_first_step(), |b| b.0);
            (sys.state.step - begin) as f64
        }
        "dt" => sys.scene.dt,
        "time" => sys.view().time(),
        // 0 until the run's loop starts (its setup row), as LAMMPS's.
        "cpu" => sys
            .work
            .run_start
            .map_or(0.0, |t| t.elapsed().as_secs_f64()),
        "atoms" => sys.state.atoms.len() as f64,
        "temp" => sys.view().temperature(),
        "ke" => sys.view().kinetic_energy(),
        "pe" | "evdwl" | "epair" => sys.view().potential_energy(),
        "emol" => 0.0,
        "press" => sys.view().pressure(),
        "etotal" => sys.view().potential_energy() + sys.view().kinetic_energy(),
        "erotate" => sys.view().rotational_energy(),
        "egrav" => sys.view().gravitational_energy(),
        "eelastic" => sys.view().elastic_energy(),
        "emech" => sys.view().mechanical_energy(),
        "edissip" => {
            sys.state.run.emech_start - sys.view().mechanical_energy() - sys.state.run.energy_lost
        }
        "elost" => sys.state.run.energy_lost,
        "vol" => box_val(&|d| d.volume()),
        "lx" => box_val(&|d| d.prd(0)),
        "ly" => box_val(&|d| d.prd(1)),
        "lz" => box_val(&|d| d.prd(2)),
        "xlo" => box_val(&|d| d.lo[0]),
        "xhi" => box_val(&|d| d.hi[0]),
        "ylo" => box_val(&|d| d.lo[1]),
        "yhi" => box_val(&|d| d.hi[1]),
        "zlo" => box_val(&|d| d.lo[2]),
        "zhi" => box_val(&|d| d.hi[2]),
        _ => return None,
    })
}

/// Values of equal-style variables for `v_` keywords.
pub trait EqualVariables {
    fn equal_value(&self, name: &str, sys: &System) -> Result<f64, String>;
}

#[derive(Clone, Debug)]
pub struct Thermo {
    pub every: i64,
    pub keywords: Vec<String>,
    pub format_line: Option<String>,
    pub format_int: Option<String>,
    pub format_float: Option<String>,
    pub format_column: Vec<Option<String>>,
    pub norm: bool,
    pub flush: bool,
    pub next: i64,
}

impl Default for Thermo {
    /// `thermo_style one` at every 0 (first and last step only).
    fn default() -> Self {
        Self::custom(
            ["step", "temp", "epair", "emol", "etotal", "press"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
        )
    }
}

impl Thermo {
    pub fn custom(keywords: Vec<String>) -> Self {
        let n = keywords.len();
        Self {
            every: 0,
            keywords,
            format_line: None,
            format_int: None,
            format_float: None,
            format_column: vec![None; n],
            norm: false,
            flush: false,
            next: 0,
        }
    }

    pub fn header(&self) -> String {
        let mut s = String::new();
        for k in &self.keywords {
            s.push_str(&keyword_info(k).map(|i| i.0).unwrap_or_else(|| k.clone()));
            s.push(' ');
        }
        s.push('\n');
        s
    }

    pub fn row(&self, sys: &System, vars: &dyn EqualVariables) -> Result<String, String> {
        let line: Vec<String> = self
            .format_line
            .as_deref()
            .map(|l| l.split_whitespace().map(String::from).collect())
            .unwrap_or_default();
        let mut s = String::new();
        for (i, k) in self.keywords.iter().enumerate() {
            let kind = keyword_info(k).map(|x| x.1).unwrap_or(Kind::Float);
            let mut v = if let Some(name) = k.strip_prefix("v_") {
                vars.equal_value(name, sys)?
            } else {
                keyword_value(sys, k).ok_or_else(|| format!("Unknown thermo keyword {k}"))?
            };
            if self.norm
                && matches!(k.as_str(), "ke" | "pe" | "etotal" | "evdwl" | "epair")
                && !sys.state.atoms.is_empty()
            {
                v /= sys.state.atoms.len() as f64;
            }
            let fmt = self
                .format_column
                .get(i)
                .cloned()
                .flatten()
                .or_else(|| match kind {
                    Kind::Int => self.format_int.clone(),
                    Kind::Float => self.format_float.clone(),
                });
            let fmt = fmt
                .or_else(|| line.get(i).cloned())
                .unwrap_or_else(|| match kind {
                    Kind::Int => "%8d".into(),
                    Kind::Float => "%12.8g".into(),
                });
            let p = cformat::parse(&fmt)?;
            let arg = match kind {
                Kind::Int => Arg::I(v as i64),
                Kind::Float => Arg::F(v),
            };
            s.push_str(&cformat::sprintf(&p, &[arg]));
            s.push(' ');
        }
        s.push('\n');
        Ok(s)
    }
}
