//! Commands that set up the simulation's frame: `units`, `timestep`,
//! `newton`, `atom_style`, `atom_modify`, `dimension`, `boundary`.

use super::super::{CmdResult, Interpreter};
use crate::engine::domain::Boundary;
use crate::engine::system::Units;

use super::illegal;
pub use crate::args::{inumeric, numeric};

impl Interpreter {
    pub(super) fn units(&mut self, a: &[&str]) -> CmdResult {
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

    pub(super) fn timestep(&mut self, a: &[&str]) -> CmdResult {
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

    pub(super) fn newton(&mut self, a: &[&str]) -> CmdResult {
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

    pub(super) fn atom_style(&mut self, a: &[&str]) -> CmdResult {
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

    pub(super) fn atom_modify(&mut self, a: &[&str]) -> CmdResult {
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

    pub(super) fn dimension(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("dimension"));
        }
        match a[0] {
            "3" => Ok(()),
            "2" => Err("dimension 2 is valid in LAMMPS but not supported by lmpgran".into()),
            _ => Err(illegal("dimension")),
        }
    }

    pub(super) fn boundary(&mut self, a: &[&str]) -> CmdResult {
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
}
