//! Regions and atoms: `region`, `create_box`, `create_atoms`, `set`.

use super::super::{CmdResult, Interpreter};
use crate::engine::create_atoms;
use crate::engine::domain::{Boundary, Domain};
use crate::region::{Block, Region, Shape, Union, BIG};

use super::{illegal, type_range};
pub use crate::args::{inumeric, numeric};

impl Interpreter {
    /// Bounds of `region block`: numbers, `INF`, or `EDGE` (box face).
    pub(super) fn bound(&self, s: &str, d: usize, hi: bool) -> Result<f64, String> {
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
    pub(super) fn region_options(&self, opts: &[&str]) -> Result<bool, String> {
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

    pub(super) fn region(&mut self, a: &[&str]) -> CmdResult {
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
        if self.sys.scene.region(id).is_some() {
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
                            .scene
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

    pub(super) fn create_box(&mut self, a: &[&str]) -> CmdResult {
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
            .scene
            .region(a[1])
            .ok_or("Create_box region ID does not exist")?;
        let (lo, hi) = match &r.shape {
            Shape::Block(b) if r.interior => (b.lo, b.hi),
            _ => return Err("Create_box region must be of type inside".into()),
        };
        let boundary = self
            .pending_boundary
            .unwrap_or([[Boundary::Periodic; 2]; 3]);
        let domain = Domain { lo, hi, boundary };
        self.log.msg(&format!("Created {}\n", domain.box_text()));
        // LAMMPS's checks after that line: `Domain::set_initial_box`, then
        // the processor grid, whose search for the least surface finds
        // none when the box's face areas sum to infinity.
        if (0..3).any(|d| lo[d] >= hi[d]) {
            return Err("Box bounds are invalid or missing".into());
        }
        let p = [domain.prd(0), domain.prd(1), domain.prd(2)];
        if !(p[0] * p[1] + p[0] * p[2] + p[1] * p[2]).is_finite() {
            return Err("Bad grid of processors".into());
        }
        self.log.msg("  1 by 1 by 1 MPI processor grid\n");
        self.sys.scene.domain = Some(domain);
        self.sys.scene.ntypes = n as usize;
        Ok(())
    }

    pub(super) fn create_atoms(&mut self, a: &[&str]) -> CmdResult {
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
                let n = match self.fuzz_limits {
                    Some(l) => l.atoms(n, self.sys.state.atoms.len()),
                    None => n,
                };
                let region = if a[4] == "NULL" {
                    None
                } else {
                    Some(
                        self.sys
                            .scene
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
                let room = self
                    .fuzz_limits
                    .is_none_or(|l| l.atoms(1, self.sys.state.atoms.len()) == 1);
                if room && (0..3).all(|d| p[d] >= domain.lo[d] && p[d] < domain.hi[d]) {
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
        self.log.msg(&format!(
            "Created {created} atoms\n  using lattice units in {}\n  create_atoms CPU = {:.3} seconds\n",
            domain.box_text(),
            t0.elapsed().as_secs_f64()
        ));
        Ok(())
    }

    pub(super) fn set(&mut self, a: &[&str]) -> CmdResult {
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
                    .scene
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
}
