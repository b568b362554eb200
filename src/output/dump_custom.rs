//! `dump ID group custom N file col ...` and its `dump_modify` options,
//! writing the text layout of LAMMPS 29Sep2021 `DumpCustom` (optionally
//! gzip-compressed when the file name ends in `.gz`).

use crate::cformat::{self, Arg, Piece};
use crate::engine::System;
use rayon::prelude::*;
use std::io::{BufWriter, Write};

#[derive(Clone, Debug, PartialEq)]
pub enum Col {
    Id,
    Type,
    X(usize),
    Xu(usize),
    Xs(usize),
    Image(usize),
    V(usize),
    F(usize),
    Omega(usize),
    Torque(usize),
    Radius,
    Diameter,
    Mass,
    Var(String),
}

impl Col {
    pub fn parse(s: &str) -> Option<Col> {
        let axis = |c: char| "xyz".find(c);
        Some(match s {
            "id" => Col::Id,
            "type" => Col::Type,
            "x" | "y" | "z" => Col::X(axis(s.chars().next()?)?),
            "xu" | "yu" | "zu" => Col::Xu(axis(s.chars().next()?)?),
            "xs" | "ys" | "zs" => Col::Xs(axis(s.chars().next()?)?),
            "ix" | "iy" | "iz" => Col::Image(axis(s.chars().nth(1)?)?),
            "vx" | "vy" | "vz" => Col::V(axis(s.chars().nth(1)?)?),
            "fx" | "fy" | "fz" => Col::F(axis(s.chars().nth(1)?)?),
            "omegax" | "omegay" | "omegaz" => Col::Omega(axis(s.chars().nth(5)?)?),
            "tqx" | "tqy" | "tqz" => Col::Torque(axis(s.chars().nth(2)?)?),
            "radius" => Col::Radius,
            "diameter" => Col::Diameter,
            "mass" => Col::Mass,
            _ => {
                if let Some(v) = s.strip_prefix("v_") {
                    Col::Var(v.to_string())
                } else {
                    return None;
                }
            }
        })
    }

    pub fn is_int(&self) -> bool {
        matches!(self, Col::Id | Col::Type | Col::Image(_))
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Sort {
    Off,
    Id { descending: bool },
    Column { index: usize, descending: bool },
}

/// Per-atom values of atom-style variables, supplied by the input layer.
pub trait AtomVariables {
    fn atom_values(&self, name: &str, sys: &System) -> Result<Vec<f64>, String>;
}

pub struct DumpCustom {
    pub id: String,
    pub every: i64,
    pub file: String,
    pub columns: Vec<Col>,
    pub labels: Vec<String>,
    pub format_line: Option<String>,
    pub format_int: Option<String>,
    pub format_float: Option<String>,
    pub format_column: Vec<Option<String>>,
    pub sort: Sort,
    pub first: bool,
    pub flush: bool,
    pub append: bool,
    pub last_written: Option<i64>,
    pub next: i64,
    writer: Option<Box<dyn Write + Send>>,
    /// Go on after what the file holds at the next open (after a
    /// checkpoint's gzip member, or on resuming), whatever `append` says.
    continues: bool,
}

impl DumpCustom {
    pub fn new(id: String, every: i64, file: String, labels: Vec<String>) -> Result<Self, String> {
        let mut columns = Vec::new();
        for l in &labels {
            columns.push(
                Col::parse(l)
                    .ok_or_else(|| format!("Invalid attribute {l} in dump custom command"))?,
            );
        }
        let n = columns.len();
        Ok(Self {
            id,
            every,
            file,
            columns,
            labels,
            format_line: None,
            format_int: None,
            format_float: None,
            format_column: vec![None; n],
            sort: Sort::Off,
            first: false,
            flush: true,
            append: false,
            last_written: None,
            next: 0,
            writer: None,
            continues: false,
        })
    }

    /// The names of atom-style variables this dump reads.
    pub fn variables(&self) -> Vec<String> {
        self.columns
            .iter()
            .filter_map(|c| {
                if let Col::Var(v) = c {
                    Some(v.clone())
                } else {
                    None
                }
            })
            .collect()
    }

    /// Per-column printf formats, resolved as `DumpCustom::init_style`.
    fn formats(&self) -> Result<Vec<Vec<Piece>>, String> {
        let line: Vec<String> = self
            .format_line
            .as_deref()
            .map(|l| l.split_whitespace().map(String::from).collect())
            .unwrap_or_default();
        let mut out = Vec::new();
        for (k, c) in self.columns.iter().enumerate() {
            let f = if let Some(f) = &self.format_column[k] {
                f.clone()
            } else if c.is_int() && self.format_int.is_some() {
                self.format_int.clone().unwrap()
            } else if !c.is_int() && self.format_float.is_some() {
                self.format_float.clone().unwrap()
            } else if let Some(f) = line.get(k) {
                f.clone()
            } else if c.is_int() {
                "%d".into()
            } else {
                "%g".into()
            };
            out.push(cformat::parse(&f).map_err(|e| format!("Dump_modify format: {e}"))?);
        }
        Ok(out)
    }

    fn open(&mut self, step: i64) -> Result<(), String> {
        let multi = self.file.contains('*');
        if self.writer.is_some() && !multi {
            return Ok(());
        }
        let name = if multi {
            self.file.replace('*', &step.to_string())
        } else {
            self.file.clone()
        };
        let f = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .append(self.append || self.continues)
            .truncate(!(self.append || self.continues))
            .open(&name)
            .map_err(|e| {
                format!(
                    "Cannot open dump file {name}: {}",
                    crate::error::sys_error(&e)
                )
            })?;
        let w: Box<dyn Write + Send> = if name.ends_with(".gz") {
            Box::new(flate2::write::GzEncoder::new(
                BufWriter::new(f),
                flate2::Compression::new(6),
            ))
        } else {
            Box::new(BufWriter::with_capacity(1 << 20, f))
        };
        self.writer = Some(w);
        Ok(())
    }

    /// `Output::setup` for this dump: write at setup unless this step was
    /// already written, and schedule the next frame.
    pub fn setup(&mut self, sys: &System, vars: &dyn AtomVariables) -> Result<(), String> {
        let step = sys.state.step;
        if self.last_written != Some(step)
            && (step % self.every == 0 || (self.first && self.last_written.is_none()))
        {
            self.write(sys, vars)?;
        }
        self.next = (step / self.every) * self.every + self.every;
        Ok(())
    }

    pub fn write(&mut self, sys: &System, vars: &dyn AtomVariables) -> Result<(), String> {
        let step = sys.state.step;
        let a = &sys.state.atoms;
        let n = a.len();
        let d = sys
            .scene
            .domain
            .as_ref()
            .ok_or("Dump before simulation box is defined")?;
        let fmts = self.formats()?;
        let mut var_vals: Vec<Option<Vec<f64>>> = Vec::new();
        for c in &self.columns {
            var_vals.push(match c {
                Col::Var(v) => Some(vars.atom_values(v, sys)?),
                _ => None,
            });
        }
        let value = |c: &Col, k: usize, i: usize| -> Arg<'static> {
            match c {
                Col::Id => Arg::I(a.id[i]),
                Col::Type => Arg::I(a.typ[i] as i64),
                Col::X(ax) => Arg::F(a.x[i][*ax]),
                Col::Xu(ax) => Arg::F(a.x[i][*ax] + a.image[i][*ax] as f64 * d.prd(*ax)),
                Col::Xs(ax) => Arg::F((a.x[i][*ax] - d.lo[*ax]) / d.prd(*ax)),
                Col::Image(ax) => Arg::I(a.image[i][*ax] as i64),
                Col::V(ax) => Arg::F(a.v[i][*ax]),
                Col::F(ax) => Arg::F(a.f[i][*ax]),
                Col::Omega(ax) => Arg::F(a.omega[i][*ax]),
                Col::Torque(ax) => Arg::F(a.torque[i][*ax]),
                Col::Radius => Arg::F(a.radius[i]),
                Col::Diameter => Arg::F(2.0 * a.radius[i]),
                Col::Mass => Arg::F(a.rmass[i]),
                Col::Var(_) => Arg::F(var_vals[k].as_ref().map(|v| v[i]).unwrap_or(0.0)),
            }
        };
        let mut order: Vec<usize> = (0..n).collect();
        match &self.sort {
            Sort::Off => {}
            Sort::Id { descending } => {
                order.sort_by_key(|&i| a.id[i]);
                if *descending {
                    order.reverse();
                }
            }
            Sort::Column { index, descending } => {
                let key = |i: usize| match value(&self.columns[*index], *index, i) {
                    Arg::F(f) => f,
                    Arg::I(v) => v as f64,
                    Arg::S(_) => 0.0,
                };
                order.sort_by(|&p, &q| key(p).total_cmp(&key(q)));
                if *descending {
                    order.reverse();
                }
            }
        }
        let body: Vec<String> = order
            .par_chunks(2048)
            .map(|chunk| {
                let mut s = String::with_capacity(chunk.len() * 96);
                for &i in chunk {
                    for (k, c) in self.columns.iter().enumerate() {
                        if k > 0 {
                            s.push(' ');
                        }
                        cformat::sprintf_into(&mut s, &fmts[k], &[value(c, k, i)]);
                    }
                    s.push('\n');
                }
                s
            })
            .collect();
        let mut bstr = String::new();
        for ax in 0..3 {
            if ax > 0 {
                bstr.push(' ');
            }
            bstr.push(d.boundary[ax][0].letter());
            bstr.push(d.boundary[ax][1].letter());
        }
        let mut head = format!(
            "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS {bstr}\n"
        );
        for ax in 0..3 {
            head.push_str(&format!(
                "{} {}\n",
                cformat::fmt_f64("%-1.16e", d.lo[ax]),
                cformat::fmt_f64("%-1.16e", d.hi[ax])
            ));
        }
        head.push_str(&format!("ITEM: ATOMS {}\n", self.labels.join(" ")));
        self.open(step)?;
        let multi = self.file.contains('*');
        let w = self.writer.as_mut().expect("open dump");
        let name = &self.file;
        let io = |e: std::io::Error| {
            format!(
                "Error writing dump file {name}: {}",
                crate::error::sys_error(&e)
            )
        };
        w.write_all(head.as_bytes()).map_err(io)?;
        for b in &body {
            w.write_all(b.as_bytes()).map_err(io)?;
        }
        if self.flush || multi {
            w.flush().map_err(io)?;
        }
        if multi {
            self.close();
        }
        self.last_written = Some(step);
        Ok(())
    }

    /// The file's length with every frame so far in it, for a checkpoint.
    /// A gzip file's member is finished there (the next frame starts a new
    /// member: gzip readers take the members as one stream); one file per
    /// frame has nothing to cut back, 0.
    pub fn mark(&mut self) -> Result<u64, String> {
        if self.file.contains('*') {
            return Ok(0);
        }
        if self.file.ends_with(".gz") {
            self.close();
        } else if let Some(w) = &mut self.writer {
            w.flush().map_err(|e| {
                format!(
                    "Error writing dump file {}: {}",
                    self.file,
                    crate::error::sys_error(&e)
                )
            })?;
        }
        self.continues = true;
        Ok(std::fs::metadata(&self.file).map_or(0, |m| m.len()))
    }

    /// Resume after a checkpoint: the file cut back to `len` bytes, the
    /// next frames written after them.
    pub fn resume_at(
        &mut self,
        len: u64,
        next: i64,
        last_written: Option<i64>,
    ) -> Result<(), String> {
        self.close();
        if !self.file.contains('*') {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(&self.file)
                .map_err(|e| {
                    format!(
                        "Cannot open dump file {}: {}",
                        self.file,
                        crate::error::sys_error(&e)
                    )
                })?;
            f.set_len(len)
                .map_err(|e| format!("Cannot cut dump file {} back: {e}", self.file))?;
        }
        self.continues = true;
        (self.next, self.last_written) = (next, last_written);
        Ok(())
    }

    /// Finish the file (for gzip, write its trailer).
    pub fn close(&mut self) {
        if let Some(mut w) = self.writer.take() {
            let _ = w.flush();
        }
    }
}

impl Drop for DumpCustom {
    fn drop(&mut self) {
        self.close();
    }
}
