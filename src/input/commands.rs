//! One handler per LAMMPS command, with LAMMPS's argument checking. Each
//! turns words into plain engine settings; nothing here does physics.

use super::variable::Style;
use super::{CmdResult, Interpreter, RunOutputs};
use crate::cformat;
use crate::engine::create_atoms;
use crate::engine::domain::{Boundary, Domain};
use crate::engine::system::{LostPolicy, Units};
use crate::fix::{Balance, Fix, Gravity, NveSphere, Viscous, WallGranRegion};
use crate::output::dump_custom::{DumpCustom, Sort};
use crate::output::thermo::{keyword_info, Thermo};
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::{Block, Region, Shape, Union, BIG};

pub use crate::args::{inumeric, numeric};

fn yes_no(s: &str, cmd: &str) -> Result<bool, String> {
    match s {
        "yes" => Ok(true),
        "no" => Ok(false),
        _ => Err(format!("Illegal {cmd} command")),
    }
}

fn illegal(cmd: &str) -> String {
    format!("Illegal {cmd} command")
}

/// A type range `*`, `n`, `n*`, `*n`, `m*n` within 1..=ntypes.
fn type_range(s: &str, ntypes: usize) -> Result<(usize, usize), String> {
    let bad = || format!("Numeric index {s} is out of bounds (1-{ntypes})");
    let parse = |t: &str, dflt: usize| -> Result<usize, String> {
        if t.is_empty() {
            Ok(dflt)
        } else {
            t.parse::<usize>().map_err(|_| bad())
        }
    };
    let (lo, hi) = match s.split_once('*') {
        Some((a, b)) => (parse(a, 1)?, parse(b, ntypes)?),
        None => {
            let v = parse(s, 0)?;
            (v, v)
        }
    };
    if lo < 1 || hi > ntypes || lo > hi {
        return Err(bad());
    }
    Ok((lo, hi))
}

impl Interpreter {
    /// Execute one command given as words.
    pub fn execute(&mut self, w: &[String]) -> CmdResult {
        let cmd = w[0].as_str();
        let a: Vec<&str> = w[1..].iter().map(|s| s.as_str()).collect();
        match cmd {
            "units" => self.units(&a),
            "variable" => self.variable(&a),
            "thermo" => self.thermo_cmd(&a),
            "thermo_style" => self.thermo_style(&a),
            "thermo_modify" => self.thermo_modify(&a),
            "timestep" => self.timestep(&a),
            "newton" => self.newton(&a),
            "atom_style" => self.atom_style(&a),
            "atom_modify" => self.atom_modify(&a),
            "dimension" => self.dimension(&a),
            "boundary" => self.boundary(&a),
            "region" => self.region(&a),
            "create_box" => self.create_box(&a),
            "create_atoms" => self.create_atoms(&a),
            "set" => self.set(&a),
            "pair_style" => self.pair_style(&a),
            "pair_coeff" => self.pair_coeff(&a),
            "neighbor" => self.neighbor_cmd(&a),
            "neigh_modify" => self.neigh_modify(&a),
            "comm_style" | "comm_modify" | "balance" | "processors" | "package" | "suffix"
            | "timer" => self.no_effect_cmd(cmd, &a),
            "fix" => self.fix(&a),
            "unfix" => self.unfix(&a),
            "dump" => self.dump(&a),
            "dump_modify" => self.dump_modify(&a),
            "undump" => self.undump(&a),
            "run" => self.run(&a),
            "print" => self.print(&a),
            "log" => self.log_cmd(&a),
            "echo" => self.echo(&a),
            "include" => self.include(&a),
            "clear" => self.clear(&a),
            "read_data" | "read_restart" | "write_restart" | "write_data" | "write_dump"
            | "velocity" | "group" | "compute" | "minimize" | "lattice" | "mass"
            | "displace_atoms" | "delete_atoms" | "jump" | "label" | "next" | "shell" | "rerun"
            | "reset_timestep" | "min_style" | "run_style" | "bond_style" | "kspace_style"
            | "special_bonds" | "fix_modify" | "compute_modify" | "create_bonds" | "replicate"
            | "change_box" | "info" | "python" | "plugin" | "partition" | "quit" | "uncompute"
            | "velocity_modify" | "improper_style" | "angle_style" | "dihedral_style"
            | "pair_modify" | "write_coeff" => Err(format!(
                "Command {cmd} is a LAMMPS command that lmpgran does not support"
            )),
            _ => Err(format!("Unknown command: {}", w.join(" "))),
        }
    }

    fn box_exists(&self) -> bool {
        self.sys.scene.domain.is_some()
    }

    fn units(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("units"));
        }
        if self.box_exists() {
            return Err("Units command after simulation box is defined".into());
        }
        let u = match a[0] {
            "lj" => Units::Lj,
            "si" => Units::Si,
            "cgs" => Units::Cgs,
            "real" | "metal" | "electron" | "micro" | "nano" => {
                return Err(format!(
                    "Units style {} is valid in LAMMPS but not supported by lmpgran",
                    a[0]
                ))
            }
            _ => return Err(illegal("units")),
        };
        self.sys.set_units(u);
        Ok(())
    }

    fn variable(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 2 {
            return Err(illegal("variable"));
        }
        let name = a[0];
        if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!(
                "Variable name '{name}' must have only letters, numbers, or underscores"
            ));
        }
        let style = match a[1] {
            "delete" => {
                if a.len() != 2 {
                    return Err(illegal("variable"));
                }
                self.vars.remove(name);
                return Ok(());
            }
            "index" => {
                if a.len() < 3 {
                    return Err(illegal("variable"));
                }
                Style::Index {
                    values: a[2..].iter().map(|s| s.to_string()).collect(),
                    which: 0,
                }
            }
            "loop" => {
                let mut args = &a[2..];
                let mut pad = 0;
                if args.last() == Some(&"pad") {
                    args = &args[..args.len() - 1];
                    pad = 1;
                }
                let (first, last) = match args {
                    [n] => (1, inumeric(n)?),
                    [n1, n2] => (inumeric(n1)?, inumeric(n2)?),
                    _ => return Err(illegal("variable")),
                };
                if first < 0 || last < first {
                    return Err(illegal("variable"));
                }
                if pad == 1 {
                    pad = last.to_string().len();
                }
                Style::Loop {
                    first,
                    last,
                    pad,
                    which: first,
                }
            }
            "string" | "equal" | "atom" | "getenv" => {
                if a.len() != 3 {
                    return Err(illegal("variable"));
                }
                let t = a[2].to_string();
                match a[1] {
                    "string" => Style::String(t),
                    "equal" => Style::Equal(t),
                    "atom" => Style::Atom(t),
                    _ => Style::Getenv(t),
                }
            }
            "format" => {
                if a.len() != 4 {
                    return Err(illegal("variable"));
                }
                Style::Format {
                    var: a[2].into(),
                    fmt: a[3].into(),
                }
            }
            "world" | "universe" | "uloop" | "file" | "atomfile" | "python" | "internal"
            | "vector" | "timer" => {
                return Err(format!(
                    "Variable style {} is valid in LAMMPS but not supported by lmpgran",
                    a[1]
                ))
            }
            _ => return Err(illegal("variable")),
        };
        self.vars.set(name, style)
    }

    fn thermo_cmd(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("thermo"));
        }
        let n = inumeric(a[0])?;
        if n < 0 {
            return Err(illegal("thermo"));
        }
        self.thermo.every = n;
        Ok(())
    }

    fn thermo_style(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("thermo_style"));
        }
        let keys: Vec<String> = match a[0] {
            "one" => ["step", "temp", "epair", "emol", "etotal", "press"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            "custom" => {
                if a.len() < 2 {
                    return Err(illegal("thermo_style"));
                }
                a[1..].iter().map(|s| s.to_string()).collect()
            }
            "multi" | "yaml" => {
                return Err(format!("Thermo_style {} is not supported by lmpgran", a[0]))
            }
            _ => return Err(illegal("thermo_style")),
        };
        for k in &keys {
            if keyword_info(k).is_none() {
                return Err(format!(
                    "Unknown keyword '{k}' in thermo_style custom command"
                ));
            }
        }
        if self.thermo_lost_reset_warned {
            self.log
                .warning("New thermo_style command, previous thermo_modify settings will be lost");
        }
        self.thermo_lost_reset_warned = false;
        let every = self.thermo.every;
        self.thermo = Thermo::custom(keys);
        self.thermo.every = every;
        self.sys.scene.lost = LostPolicy::Error;
        Ok(())
    }

    fn thermo_modify(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("thermo_modify"));
        }
        self.thermo_lost_reset_warned = true;
        let mut i = 0;
        while i < a.len() {
            let need = |n: usize| {
                if i + n < a.len() {
                    Ok(())
                } else {
                    Err(illegal("thermo_modify"))
                }
            };
            match a[i] {
                "lost" => {
                    need(1)?;
                    self.sys.scene.lost = match a[i + 1] {
                        "ignore" => LostPolicy::Ignore,
                        "warn" => LostPolicy::Warn,
                        "error" => LostPolicy::Error,
                        _ => return Err(illegal("thermo_modify")),
                    };
                    i += 2;
                }
                "lost/bond" | "warn" | "line" => {
                    need(1)?;
                    i += 2;
                }
                "norm" => {
                    need(1)?;
                    self.thermo.norm = yes_no(a[i + 1], "thermo_modify")?;
                    i += 2;
                }
                "flush" => {
                    need(1)?;
                    self.thermo.flush = yes_no(a[i + 1], "thermo_modify")?;
                    self.log.flush = self.thermo.flush;
                    i += 2;
                }
                "format" => {
                    need(1)?;
                    match a[i + 1] {
                        "none" => {
                            let n = self.thermo.keywords.len();
                            self.thermo.format_line = None;
                            self.thermo.format_int = None;
                            self.thermo.format_float = None;
                            self.thermo.format_column = vec![None; n];
                            i += 2;
                        }
                        k => {
                            need(2)?;
                            let f = a[i + 2].to_string();
                            match k {
                                "line" => self.thermo.format_line = Some(f),
                                "int" => self.thermo.format_int = Some(f),
                                "float" => self.thermo.format_float = Some(f),
                                n => {
                                    let col = inumeric(n)?;
                                    if col < 1 || col as usize > self.thermo.keywords.len() {
                                        return Err(illegal("thermo_modify"));
                                    }
                                    self.thermo.format_column[col as usize - 1] = Some(f);
                                }
                            }
                            i += 3;
                        }
                    }
                }
                "temp" | "press" => {
                    return Err(format!(
                        "thermo_modify {} is not supported by lmpgran",
                        a[i]
                    ))
                }
                _ => return Err(illegal("thermo_modify")),
            }
        }
        Ok(())
    }

    fn timestep(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("timestep"));
        }
        let dt = numeric(a[0])?;
        if dt <= 0.0 {
            return Err(illegal("timestep"));
        }
        self.sys.set_timestep(dt);
        Ok(())
    }

    fn newton(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() || a.len() > 2 {
            return Err(illegal("newton"));
        }
        for s in a {
            if *s != "on" && *s != "off" {
                return Err(illegal("newton"));
            }
        }
        // The first flag is the pair setting. It decides, as in LAMMPS, how a
        // pair across a periodic boundary is listed: once (on) or from both
        // sides (off).
        self.sys.scene.newton_pair = a[0] == "on";
        Ok(())
    }

    fn atom_style(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("atom_style"));
        }
        if self.box_exists() {
            return Err("Atom_style command after simulation box is defined".into());
        }
        if a[0] != "sphere" {
            return Err(format!(
                "Atom style {} is valid in LAMMPS but not supported by lmpgran (only sphere)",
                a[0]
            ));
        }
        if a.len() > 2 || (a.len() == 2 && a[1] != "0" && a[1] != "1") {
            return Err(illegal("atom_style"));
        }
        self.atom_style_set = true;
        Ok(())
    }

    fn atom_modify(&mut self, a: &[&str]) -> CmdResult {
        let mut i = 0;
        if a.is_empty() {
            return Err(illegal("atom_modify"));
        }
        while i < a.len() {
            match a[i] {
                "sort" => {
                    if i + 2 >= a.len() {
                        return Err(illegal("atom_modify"));
                    }
                    let n = inumeric(a[i + 1])?;
                    let b = numeric(a[i + 2])?;
                    if n < 0 || b < 0.0 {
                        return Err(illegal("atom_modify"));
                    }
                    if b > 0.0 {
                        return Err(
                            "atom_modify sort with a user bin size is not supported by lmpgran"
                                .into(),
                        );
                    }
                    self.sys.scene.sortfreq = n;
                    i += 3;
                }
                "map" | "first" | "id" => {
                    if self.box_exists() {
                        return Err(
                            "Atom_modify id/map/first command after simulation box is defined"
                                .into(),
                        );
                    }
                    if i + 1 >= a.len() {
                        return Err(illegal("atom_modify"));
                    }
                    self.note_no_effect("atom_modify map/id/first", "atom lookup is internal");
                    i += 2;
                }
                _ => return Err(illegal("atom_modify")),
            }
        }
        Ok(())
    }

    fn dimension(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("dimension"));
        }
        match a[0] {
            "3" => Ok(()),
            "2" => Err("dimension 2 is valid in LAMMPS but not supported by lmpgran".into()),
            _ => Err(illegal("dimension")),
        }
    }

    fn boundary(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 3 {
            return Err(illegal("boundary"));
        }
        if self.box_exists() {
            return Err("Boundary command after simulation box is defined".into());
        }
        let mut b = [[Boundary::Periodic; 2]; 3];
        for d in 0..3 {
            let chars: Vec<char> = a[d].chars().collect();
            let pair = match chars.len() {
                1 => [chars[0], chars[0]],
                2 => [chars[0], chars[1]],
                _ => return Err(illegal("boundary")),
            };
            for s in 0..2 {
                b[d][s] = match pair[s] {
                    'p' => Boundary::Periodic,
                    'f' => Boundary::Fixed,
                    's' => Boundary::Shrink,
                    'm' => Boundary::ShrinkMin,
                    _ => return Err(illegal("boundary")),
                };
            }
            if (b[d][0] == Boundary::Periodic) != (b[d][1] == Boundary::Periodic) {
                return Err("Both sides of boundary must be periodic".into());
            }
            if b[d]
                .iter()
                .any(|x| matches!(x, Boundary::Shrink | Boundary::ShrinkMin))
            {
                return Err("Shrink-wrapped boundaries (s, m) are valid in LAMMPS but not supported by lmpgran".into());
            }
        }
        self.pending_boundary = Some(b);
        Ok(())
    }

    /// Bounds of `region block`: numbers, `INF`, or `EDGE` (box face).
    fn bound(&self, s: &str, d: usize, hi: bool) -> Result<f64, String> {
        match s {
            "INF" | "EDGE" => {
                let dom = self
                    .sys
                    .scene
                    .domain
                    .as_ref()
                    .ok_or("Cannot use region INF or EDGE when box does not exist")?;
                Ok(match (s, hi) {
                    ("INF", false) => -BIG,
                    ("INF", true) => BIG,
                    (_, false) => dom.lo[d],
                    (_, true) => dom.hi[d],
                })
            }
            _ => numeric(s),
        }
    }

    /// `side` and `units` options shared by region styles.
    fn region_options(&self, opts: &[&str]) -> Result<bool, String> {
        let mut interior = true;
        let mut i = 0;
        while i < opts.len() {
            match opts[i] {
                "side" => {
                    interior = match opts.get(i + 1) {
                        Some(&"in") => true,
                        Some(&"out") => false,
                        _ => return Err(illegal("region")),
                    };
                    i += 2;
                }
                "units" => {
                    match opts.get(i + 1) {
                        // With no lattice defined, LAMMPS's default "none 1.0" scales by 1.
                        Some(&"box") | Some(&"lattice") => {}
                        _ => return Err(illegal("region")),
                    }
                    i += 2;
                }
                "move" | "rotate" | "open" => {
                    return Err(format!(
                        "Region option {} is valid in LAMMPS but not supported by lmpgran",
                        opts[i]
                    ))
                }
                _ => return Err(illegal("region")),
            }
        }
        Ok(interior)
    }

    fn region(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 2 {
            return Err(illegal("region"));
        }
        let id = a[0];
        if a[1] == "delete" {
            let n = self.sys.scene.regions.len();
            self.sys.scene.regions.retain(|r| r.id != id);
            if n == self.sys.scene.regions.len() {
                return Err("Delete region does not exist".into());
            }
            return Ok(());
        }
        if self.sys.region(id).is_some() {
            return Err(format!("Reuse of region ID {id}"));
        }
        let region = match a[1] {
            "block" => {
                if a.len() < 8 {
                    return Err(illegal("region"));
                }
                let interior = self.region_options(&a[8..])?;
                let mut lo = [0.0; 3];
                let mut hi = [0.0; 3];
                for d in 0..3 {
                    lo[d] = self.bound(a[2 + 2 * d], d, false)?;
                    hi[d] = self.bound(a[3 + 2 * d], d, true)?;
                }
                if (0..3).any(|d| lo[d] > hi[d]) {
                    return Err("Illegal region block command".into());
                }
                Region {
                    id: id.into(),
                    shape: Shape::Block(Block { lo, hi }),
                    interior,
                }
            }
            "union" => {
                if a.len() < 5 {
                    return Err(illegal("region"));
                }
                let n = inumeric(a[2])?;
                if n < 2 || a.len() < 3 + n as usize {
                    return Err(illegal("region"));
                }
                let n = n as usize;
                let mut members = Vec::new();
                for m in &a[3..3 + n] {
                    members.push(
                        self.sys
                            .region(m)
                            .cloned()
                            .ok_or("Region union region ID does not exist")?,
                    );
                }
                let interior = self.region_options(&a[3 + n..])?;
                Region {
                    id: id.into(),
                    shape: Shape::Union(Union { members }),
                    interior,
                }
            }
            "sphere" | "cylinder" | "cone" | "plane" | "prism" | "intersect" | "ellipsoid" => {
                return Err(format!(
                    "Region style {} is valid in LAMMPS but not supported by lmpgran",
                    a[1]
                ))
            }
            _ => return Err(format!("Unrecognized region style '{}'", a[1])),
        };
        self.sys.scene.regions.push(region);
        Ok(())
    }

    fn create_box(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 2 {
            return Err(illegal("create_box"));
        }
        if self.box_exists() {
            return Err("Cannot create_box after simulation box is defined".into());
        }
        if !self.atom_style_set {
            return Err("create_box needs atom_style sphere first in lmpgran (LAMMPS's default atomic style has no radii)".into());
        }
        if a.len() > 2 {
            return Err(format!(
                "create_box option {} is not supported by lmpgran",
                a[2]
            ));
        }
        let n = inumeric(a[0])?;
        if n < 1 {
            return Err(illegal("create_box"));
        }
        let r = self
            .sys
            .region(a[1])
            .ok_or("Create_box region ID does not exist")?;
        let (lo, hi) = match &r.shape {
            Shape::Block(b) if r.interior => (b.lo, b.hi),
            _ => return Err("Create_box region must be of type inside".into()),
        };
        let boundary = self
            .pending_boundary
            .unwrap_or([[Boundary::Periodic; 2]; 3]);
        self.sys.scene.domain = Some(Domain { lo, hi, boundary });
        self.sys.scene.ntypes = n as usize;
        let f = |v: f64| cformat::fmt_f64("%#.8g", v);
        self.log.msg(&format!(
            "Created orthogonal box = ({} {} {}) to ({} {} {})\n  1 by 1 by 1 MPI processor grid\n",
            f(lo[0]),
            f(lo[1]),
            f(lo[2]),
            f(hi[0]),
            f(hi[1]),
            f(hi[2])
        ));
        Ok(())
    }

    fn create_atoms(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 2 {
            return Err(illegal("create_atoms"));
        }
        let domain = self
            .sys
            .scene
            .domain
            .clone()
            .ok_or("Create_atoms command before simulation box is defined")?;
        let typ = inumeric(a[0])?;
        if typ < 1 || typ as usize > self.sys.scene.ntypes {
            return Err("Invalid atom type in create_atoms command".into());
        }
        let t0 = std::time::Instant::now();
        let (created, rest) = match a[1] {
            "random" => {
                if a.len() < 5 {
                    return Err(illegal("create_atoms"));
                }
                let n = inumeric(a[2])?;
                let seed = inumeric(a[3])?;
                if n < 0 || seed <= 0 || seed > i32::MAX as i64 {
                    return Err(illegal("create_atoms"));
                }
                let region = if a[4] == "NULL" {
                    None
                } else {
                    Some(
                        self.sys
                            .region(a[4])
                            .cloned()
                            .ok_or("Create_atoms region ID does not exist")?,
                    )
                };
                let c = create_atoms::random(
                    &mut self.sys.state.atoms,
                    &domain,
                    typ as i32,
                    n,
                    seed as i32,
                    region.as_ref(),
                )?;
                (c, &a[5..])
            }
            "single" => {
                if a.len() < 5 {
                    return Err(illegal("create_atoms"));
                }
                let p = [numeric(a[2])?, numeric(a[3])?, numeric(a[4])?];
                let mut c = 0;
                if (0..3).all(|d| p[d] >= domain.lo[d] && p[d] < domain.hi[d]) {
                    let id = self.id_map.max_id(&self.sys.state.atoms) + 1;
                    self.sys.state.atoms.push_default(id, typ as i32, p);
                    self.id_map.appended(&self.sys.state.atoms);
                    c = 1;
                }
                (c, &a[5..])
            }
            "box" | "region" => return Err("Cannot create atoms with undefined lattice".into()),
            _ => return Err(illegal("create_atoms")),
        };
        let mut i = 0;
        while i < rest.len() {
            match rest[i] {
                "units" if matches!(rest.get(i + 1), Some(&"box") | Some(&"lattice")) => i += 2,
                k => {
                    return Err(format!(
                        "create_atoms keyword {k} is not supported by lmpgran"
                    ))
                }
            }
        }
        self.sys.state.natoms = self.sys.state.atoms.len() as i64;
        let f = |v: f64| cformat::fmt_f64("%#.8g", v);
        self.log.msg(&format!(
            "Created {created} atoms\n  using lattice units in orthogonal box = ({} {} {}) to ({} {} {})\n  create_atoms CPU = {:.3} seconds\n",
            f(domain.lo[0]),
            f(domain.lo[1]),
            f(domain.lo[2]),
            f(domain.hi[0]),
            f(domain.hi[1]),
            f(domain.hi[2]),
            t0.elapsed().as_secs_f64()
        ));
        Ok(())
    }

    fn set(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 4 {
            return Err(illegal("set"));
        }
        if !self.box_exists() {
            return Err("Set command before simulation box is defined".into());
        }
        let atoms = &self.sys.state.atoms;
        let selected: Vec<usize> = match a[0] {
            "type" => {
                let (lo, hi) = type_range(a[1], self.sys.scene.ntypes)?;
                (0..atoms.len())
                    .filter(|&i| (lo..=hi).contains(&(atoms.typ[i] as usize)))
                    .collect()
            }
            "atom" => {
                let (lo, hi) = type_range(a[1], self.id_map.max_id(atoms) as usize)?;
                self.id_map.select(atoms, lo as i64, hi as i64)
            }
            "group" => {
                if a[1] != "all" {
                    return Err("Could not find set group ID".into());
                }
                (0..atoms.len()).collect()
            }
            "region" => {
                let r = self
                    .sys
                    .region(a[1])
                    .ok_or("Set region ID does not exist")?;
                (0..atoms.len())
                    .filter(|&i| r.matches(&atoms.x[i], false))
                    .collect()
            }
            "mol" => return Err("set mol is not supported by lmpgran".into()),
            _ => return Err(illegal("set")),
        };
        let mut report = String::from("Setting atom values ...\n");
        let mut i = 2;
        while i < a.len() {
            let key = a[i];
            if key == "omega" {
                if i + 3 >= a.len() {
                    return Err(illegal("set"));
                }
                let w = [numeric(a[i + 1])?, numeric(a[i + 2])?, numeric(a[i + 3])?];
                for &k in &selected {
                    self.sys.state.atoms.omega[k] = w;
                }
                report.push_str(&format!("  {} settings made for omega\n", selected.len()));
                i += 4;
                continue;
            }
            let val = a.get(i + 1).ok_or_else(|| illegal("set"))?;
            let v = numeric(val)?;
            let atoms = &mut self.sys.state.atoms;
            for &k in &selected {
                match key {
                    "diameter" => {
                        if v < 0.0 {
                            return Err("Invalid diameter in set command".into());
                        }
                        atoms.radius[k] = 0.5 * v;
                    }
                    "density" => {
                        if v <= 0.0 {
                            return Err("Invalid density in set command".into());
                        }
                        let r = atoms.radius[k];
                        if r > 0.0 {
                            atoms.rmass[k] = 4.0 * std::f64::consts::PI / 3.0 * r * r * r * v;
                        }
                    }
                    "mass" => {
                        if v <= 0.0 {
                            return Err("Invalid mass in set command".into());
                        }
                        atoms.rmass[k] = v;
                    }
                    "x" => atoms.x[k][0] = v,
                    "y" => atoms.x[k][1] = v,
                    "z" => atoms.x[k][2] = v,
                    "vx" => atoms.v[k][0] = v,
                    "vy" => atoms.v[k][1] = v,
                    "vz" => atoms.v[k][2] = v,
                    "type" => {
                        if v < 1.0 || v as usize > self.sys.scene.ntypes {
                            return Err("Invalid value in set command".into());
                        }
                        atoms.typ[k] = v as i32
                    }
                    _ => return Err(format!("set keyword {key} is not supported by lmpgran")),
                }
            }
            report.push_str(&format!("  {} settings made for {key}\n", selected.len()));
            i += 2;
        }
        self.log.msg(&report);
        Ok(())
    }

    fn pair_style(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("pair_style"));
        }
        match a[0] {
            "gran/hertz/history" => {
                let s = &a[1..];
                if s.len() != 6 && s.len() != 7 {
                    return Err(illegal("pair_style"));
                }
                let opt = |t: &str| -> Result<Option<f64>, String> {
                    if t == "NULL" {
                        Ok(None)
                    } else {
                        numeric(t).map(Some)
                    }
                };
                let limit = match s.get(6) {
                    None => false,
                    Some(&"limit_damping") => true,
                    _ => return Err(illegal("pair_style")),
                };
                let p = GranHertzHistory::new(
                    numeric(s[0])?,
                    opt(s[1])?,
                    numeric(s[2])?,
                    opt(s[3])?,
                    numeric(s[4])?,
                    inumeric(s[5])?,
                    limit,
                )?;
                self.sys.scene.set_pair(Some(p));
                Ok(())
            }
            "none" => {
                self.sys.scene.set_pair(None);
                Ok(())
            }
            "gran/hooke" | "gran/hooke/history" | "granular" => Err(format!(
                "Pair style {} is valid in LAMMPS but not supported by lmpgran",
                a[0]
            )),
            other => Err(format!("Unrecognized pair style '{other}'")),
        }
    }

    fn pair_coeff(&mut self, a: &[&str]) -> CmdResult {
        if !self.box_exists() {
            return Err("Pair_coeff command before simulation box is defined".into());
        }
        if self.sys.scene.pair.is_none() {
            return Err("Pair_coeff command without a pair style".into());
        }
        if a.len() != 2 {
            return Err("Incorrect args for pair coefficients".into());
        }
        let n = self.sys.scene.ntypes;
        type_range(a[0], n).map_err(|_| "Incorrect args for pair coefficients".to_string())?;
        type_range(a[1], n).map_err(|_| "Incorrect args for pair coefficients".to_string())?;
        if n > 1 && (a[0] != "*" || a[1] != "*") {
            return Err(
                "pair_coeff for a subset of types is not supported by lmpgran: use * *".into(),
            );
        }
        self.sys.scene.pair_coeff_set = true;
        Ok(())
    }

    fn neighbor_cmd(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 2 {
            return Err(illegal("neighbor"));
        }
        let skin = numeric(a[0])?;
        if skin < 0.0 {
            return Err(illegal("neighbor"));
        }
        match a[1] {
            "bin" | "nsq" | "multi" | "multi/old" => {}
            _ => return Err(illegal("neighbor")),
        }
        self.sys.scene.neighbor.skin = skin;
        Ok(())
    }

    fn neigh_modify(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("neigh_modify"));
        }
        let mut i = 0;
        while i < a.len() {
            let v = a.get(i + 1).ok_or_else(|| illegal("neigh_modify"))?;
            let nb = &mut self.sys.scene.neighbor;
            match a[i] {
                "every" => {
                    nb.every = inumeric(v)?;
                    if nb.every <= 0 {
                        return Err(illegal("neigh_modify"));
                    }
                }
                "delay" => {
                    nb.delay = inumeric(v)?;
                    if nb.delay < 0 {
                        return Err(illegal("neigh_modify"));
                    }
                }
                "check" => nb.check = yes_no(v, "neigh_modify")?,
                "once" => nb.once = yes_no(v, "neigh_modify")?,
                "one" | "page" | "binsize" | "cluster" => {
                    numeric(v)?;
                }
                k => return Err(format!("neigh_modify {k} is not supported by lmpgran")),
            }
            i += 2;
        }
        Ok(())
    }

    fn note_no_effect(&mut self, what: &str, why: &str) {
        let s = format!("{what}: {why}");
        if !self.no_effect.contains(&s) {
            self.no_effect.push(s);
        }
    }

    /// Commands that steer MPI decomposition: checked, then noted.
    fn no_effect_cmd(&mut self, cmd: &str, a: &[&str]) -> CmdResult {
        match cmd {
            "comm_style" if a.len() != 1 || !matches!(a[0], "brick" | "tiled") => {
                return Err(illegal("comm_style"));
            }
            "comm_modify" => {
                let mut i = 0;
                if a.is_empty() {
                    return Err(illegal("comm_modify"));
                }
                while i < a.len() {
                    let v = a.get(i + 1).ok_or_else(|| illegal("comm_modify"))?;
                    match a[i] {
                        "mode" => {
                            if !matches!(*v, "single" | "multi") {
                                return Err(illegal("comm_modify"));
                            }
                        }
                        "cutoff" => {
                            numeric(v)?;
                        }
                        "vel" => {
                            self.sys.scene.ghost_velocity = yes_no(v, "comm_modify")?;
                        }
                        "group" => {
                            if *v != "all" {
                                return Err("Comm_modify group must be all in lmpgran".into());
                            }
                        }
                        "cutoff/multi" | "reduce/multi" => {
                            i += 1;
                        }
                        _ => return Err(illegal("comm_modify")),
                    }
                    i += 2;
                }
            }
            "balance" => {
                if a.len() < 2 {
                    return Err(illegal("balance"));
                }
                numeric(a[0])?;
                self.log.msg("Balancing ...\n");
            }
            _ => {}
        }
        self.note_no_effect(
            cmd,
            "steers MPI decomposition; a single-process engine has none",
        );
        Ok(())
    }

    fn fix(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 3 {
            return Err(illegal("fix"));
        }
        let (id, group, style) = (a[0].to_string(), a[1], a[2]);
        if group != "all" {
            return Err("Could not find fix group ID".into());
        }
        let args = &a[3..];
        let fix: Box<dyn Fix> = match style {
            "gravity" => Box::new(Gravity::from_args(&id, args)?),
            "nve/sphere" => Box::new(NveSphere::from_args(&id, args)?),
            "viscous" => Box::new(Viscous::from_args(&id, args)?),
            "wall/gran/region" => {
                let scene = &self.sys.scene;
                let natoms = self.sys.state.atoms.len();
                Box::new(WallGranRegion::from_args(&id, args, |rid| scene.region(rid).cloned(), natoms)?)
            }
            "balance" => {
                let fix = Balance::from_args(&id, args)?;
                self.note_no_effect(
                    "fix balance",
                    "no ranks to balance; its forced neighbor-list rebuilds every Nfreq steps are kept",
                );
                Box::new(fix)
            }
            "wall/gran" => {
                return Err("Fix style wall/gran is valid in LAMMPS but not supported by lmpgran (use wall/gran/region)".into())
            }
            "pour" | "deposit" | "freeze" | "nve" | "nvt" | "langevin" | "move" | "setforce"
            | "addforce" | "aveforce" | "ave/time" | "ave/atom" | "ave/chunk" | "print" | "rigid" | "enforce2d"
            | "spring" | "wall/reflect" | "wall/region" | "heat" | "momentum" | "recenter" | "deform" => {
                return Err(format!("Fix style {style} is valid in LAMMPS but not supported by lmpgran"))
            }
            _ => return Err(format!("Unrecognized fix style '{style}'")),
        };
        self.sys.scene.add_fix(fix)
    }

    fn unfix(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("unfix"));
        }
        self.sys.scene.remove_fix(a[0])
    }

    fn dump(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 5 {
            return Err(illegal("dump"));
        }
        if !self.box_exists() {
            return Err("Dump command before simulation box is defined".into());
        }
        let (id, group, style) = (a[0], a[1], a[2]);
        if self.dumps.iter().any(|d| d.id == id) {
            return Err(format!("Reuse of dump ID {id}"));
        }
        if group != "all" {
            return Err("Could not find dump group ID".into());
        }
        match style {
            "custom" | "custom/gz" => {}
            "atom" | "xyz" | "local" | "image" | "movie" | "cfg" | "atom/gz" | "xyz/gz"
            | "netcdf" | "h5md" | "yaml" => {
                return Err(format!(
                    "Dump style {style} is valid in LAMMPS but not supported by lmpgran"
                ))
            }
            _ => return Err(format!("Unrecognized dump style '{style}'")),
        }
        let every = inumeric(a[3])?;
        if every <= 0 {
            return Err(illegal("dump"));
        }
        if a.len() < 6 {
            return Err(illegal("dump custom"));
        }
        let labels: Vec<String> = a[5..].iter().map(|s| s.to_string()).collect();
        let d = DumpCustom::new(id.into(), every, a[4].into(), labels)?;
        for v in d.variables() {
            match self.vars.find(&v) {
                Some(Style::Atom(_)) | Some(Style::Equal(_)) => {}
                Some(_) => {
                    return Err(format!(
                        "Dump custom variable {v} is not atom-style variable"
                    ))
                }
                None => return Err(format!("Could not find dump custom variable name {v}")),
            }
        }
        self.dumps.push(d);
        Ok(())
    }

    fn dump_modify(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 2 {
            return Err(illegal("dump_modify"));
        }
        let d = self
            .dumps
            .iter_mut()
            .find(|d| d.id == a[0])
            .ok_or("Could not find dump_modify ID")?;
        let mut i = 1;
        while i < a.len() {
            let v = *a.get(i + 1).ok_or_else(|| illegal("dump_modify"))?;
            match a[i] {
                "format" => match v {
                    "none" => {
                        d.format_line = None;
                        d.format_int = None;
                        d.format_float = None;
                        d.format_column.iter_mut().for_each(|c| *c = None);
                        i += 2;
                    }
                    k => {
                        let f = a
                            .get(i + 2)
                            .ok_or_else(|| illegal("dump_modify"))?
                            .to_string();
                        cformat::parse(&f).map_err(|e| format!("Dump_modify format: {e}"))?;
                        match k {
                            "line" => d.format_line = Some(f),
                            "int" => d.format_int = Some(f),
                            "float" => d.format_float = Some(f),
                            n => {
                                let col = inumeric(n)?;
                                if col < 1 || col as usize > d.columns.len() {
                                    return Err(illegal("dump_modify"));
                                }
                                d.format_column[col as usize - 1] = Some(f);
                            }
                        }
                        i += 3;
                    }
                },
                "sort" => {
                    d.sort = match v {
                        "off" => Sort::Off,
                        "id" => Sort::Id { descending: false },
                        n => {
                            let c = inumeric(n)?;
                            if c == 0 || c.unsigned_abs() as usize > d.columns.len() {
                                return Err(illegal("dump_modify"));
                            }
                            Sort::Column {
                                index: c.unsigned_abs() as usize - 1,
                                descending: c < 0,
                            }
                        }
                    };
                    i += 2;
                }
                "every" => {
                    let n = inumeric(v)?;
                    if n <= 0 {
                        return Err(illegal("dump_modify"));
                    }
                    d.every = n;
                    i += 2;
                }
                "first" => {
                    d.first = yes_no(v, "dump_modify")?;
                    i += 2;
                }
                "flush" => {
                    d.flush = yes_no(v, "dump_modify")?;
                    i += 2;
                }
                "append" => {
                    d.append = yes_no(v, "dump_modify")?;
                    i += 2;
                }
                k => {
                    return Err(format!(
                        "dump_modify keyword {k} is not supported by lmpgran"
                    ))
                }
            }
        }
        Ok(())
    }

    fn undump(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("undump"));
        }
        let pos = self
            .dumps
            .iter()
            .position(|d| d.id == a[0])
            .ok_or("Could not find undump ID")?;
        let mut d = self.dumps.remove(pos);
        d.close();
        Ok(())
    }

    fn print(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("print"));
        }
        let mut i = 1;
        let mut file: Option<(String, bool)> = None;
        let mut screen = true;
        while i < a.len() {
            let v = a.get(i + 1).ok_or_else(|| illegal("print"))?;
            match a[i] {
                "file" | "append" => file = Some((v.to_string(), a[i] == "append")),
                "screen" => screen = yes_no(v, "print")?,
                "universe" => {
                    yes_no(v, "print")?;
                }
                _ => return Err(illegal("print")),
            }
            i += 2;
        }
        // print substitutes variables in its text, quoted or not.
        let echo = (self.log.echo_screen, self.log.echo_log);
        (self.log.echo_screen, self.log.echo_log) = (false, false);
        let body = self.substitute_all(a[0]);
        (self.log.echo_screen, self.log.echo_log) = echo;
        let text = format!("{}\n", body?);
        if screen {
            self.log.msg(&text);
        } else if let Some(l) = &mut self.log.logfile {
            use std::io::Write;
            let _ = l.write_all(text.as_bytes());
        }
        if let Some((path, append)) = file {
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create(true)
                .append(append)
                .truncate(!append)
                .open(&path)
                .map_err(|e| format!("Cannot open print file {path}: {e}"))?;
            f.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    fn log_cmd(&mut self, a: &[&str]) -> CmdResult {
        match a {
            ["none"] => {
                self.log.logfile = None;
                Ok(())
            }
            [f] => self.log.open_log(f, false),
            [f, "append"] => self.log.open_log(f, true),
            _ => Err(illegal("log")),
        }
    }

    fn echo(&mut self, a: &[&str]) -> CmdResult {
        let (s, l) = match a {
            ["none"] => (false, false),
            ["screen"] => (true, false),
            ["log"] => (false, true),
            ["both"] => (true, true),
            _ => return Err(illegal("echo")),
        };
        self.log.echo_screen = s;
        self.log.echo_log = l;
        Ok(())
    }

    fn include(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("include"));
        }
        if self.include_depth > 32 {
            return Err("Too many nested levels of input scripts".into());
        }
        let src = std::fs::read_to_string(a[0])
            .map_err(|e| format!("Cannot open input script {}: {e}", a[0]))?;
        self.include_depth += 1;
        let r = self.source(a[0], &src);
        self.include_depth -= 1;
        r.map_err(|e| match e {
            crate::error::LmpError::Command {
                message,
                file,
                line,
                command,
            } => {
                format!("{message} (in {file}:{line}: {command})")
            }
            crate::error::LmpError::Plain(m) => m,
        })
    }

    fn clear(&mut self, a: &[&str]) -> CmdResult {
        if !a.is_empty() {
            return Err(illegal("clear"));
        }
        for d in &mut self.dumps {
            d.close();
        }
        self.dumps.clear();
        self.sys = crate::engine::System::new();
        self.thermo = Thermo::default();
        self.atom_style_set = false;
        self.pending_boundary = None;
        self.id_map = Default::default();
        Ok(())
    }

    fn run(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("run"));
        }
        let n = inumeric(a[0])?;
        let mut nsteps = n;
        let mut i = 1;
        while i < a.len() {
            match a[i] {
                "upto" => {
                    nsteps = n - self.sys.state.step;
                    i += 1;
                }
                "pre" | "post" => {
                    yes_no(a.get(i + 1).ok_or_else(|| illegal("run"))?, "run")?;
                    i += 2;
                }
                k => return Err(format!("run keyword {k} is not supported by lmpgran")),
            }
        }
        if nsteps < 0 {
            return Err("Invalid run command N value".into());
        }
        if self.sys.scene.domain.is_none() {
            return Err("Run command before simulation box is defined".into());
        }
        self.runs += 1;
        if self.plan_only {
            let text = super::plan::describe(self, nsteps);
            self.log.msg(&text);
            self.sys.state.step += nsteps;
            return Ok(());
        }
        if !self.no_effect.is_empty() && self.runs == 1 {
            let mut s = String::from("lmpgran: accepted with no effect here:\n");
            for n in &self.no_effect {
                s.push_str(&format!("  {n}\n"));
            }
            self.log.msg(&s);
        }
        let sys = &self.sys;
        let mem = (sys.state.atoms.len() * 300 + sys.state.neigh.pairlist.len() * 100) as f64
            / 1048576.0
            + 1.0;
        self.log.msg(&format!(
            "Setting up Verlet run ...\n  Unit style    : {}\n  Current step  : {}\n  Time step     : {}\nPer MPI rank memory allocation (min/avg/max) = {m:.4} | {m:.4} | {m:.4} Mbytes\n",
            sys.scene.units.name(),
            sys.state.step,
            cformat::g(sys.scene.dt),
            m = mem
        ));
        let Interpreter {
            sys,
            vars,
            log,
            thermo,
            dumps,
            ..
        } = self;
        let mut outs = RunOutputs {
            vars,
            log,
            thermo,
            dumps,
        };
        let result = sys.run(nsteps, &mut outs);
        // From the loop's start (after setup), as LAMMPS's "Loop time".
        let elapsed = sys
            .work
            .run_start
            .map_or(0.0, |t| t.elapsed().as_secs_f64());
        self.log.flush_all();
        result?;
        self.log
            .msg(&super::plan::loop_summary(&self.sys, nsteps, elapsed));
        // After LAMMPS's own summary, so log parsers see the usual layout.
        if let Some(r) = self.sys.lost_report() {
            self.log.msg(&r);
        }
        Ok(())
    }
}
