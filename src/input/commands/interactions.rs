//! Interactions and neighbor lists: `pair_style`, `pair_coeff`,
//! `neighbor`, `neigh_modify`, and the commands that only steer MPI
//! (accepted, reported as having no effect).

use super::super::{CmdResult, Interpreter};
use crate::pair::gran_hertz_history::{ArgsOf, GranHertzHistory};

use super::{illegal, type_range, yes_no};
pub use crate::args::{inumeric, numeric};

impl Interpreter {
    pub(super) fn pair_style(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("pair_style"));
        }
        match a[0] {
            "gran/hertz/history" => {
                let p = GranHertzHistory::from_args(&a[1..], ArgsOf::PairStyle)?;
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

    pub(super) fn pair_coeff(&mut self, a: &[&str]) -> CmdResult {
        if !self.box_exists() {
            return Err("Pair_coeff command before simulation box is defined".into());
        }
        if self.sys.scene.pair.is_none() {
            return Err("Pair_coeff command before pair_style is defined".into());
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

    pub(super) fn neighbor_cmd(&mut self, a: &[&str]) -> CmdResult {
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

    pub(super) fn neigh_modify(&mut self, a: &[&str]) -> CmdResult {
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
                "one" => {
                    let one = inumeric(v)?;
                    if one < 1 {
                        return Err(illegal("neigh_modify"));
                    }
                    nb.one = one.min(i32::MAX as i64) as usize;
                }
                "page" | "binsize" | "cluster" => {
                    numeric(v)?;
                }
                k => return Err(format!("neigh_modify {k} is not supported by lmpgran")),
            }
            i += 2;
        }
        Ok(())
    }

    pub(super) fn note_no_effect(&mut self, what: &str, why: &str) {
        let s = format!("{what}: {why}");
        if !self.no_effect.contains(&s) {
            self.no_effect.push(s);
        }
    }

    /// Commands that steer MPI decomposition: checked, then noted.
    pub(super) fn no_effect_cmd(&mut self, cmd: &str, a: &[&str]) -> CmdResult {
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
}
