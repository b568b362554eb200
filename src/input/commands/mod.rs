//! One handler per LAMMPS command, with LAMMPS's argument checking. Each
//! turns words into plain engine settings; nothing here does physics.
//! The handlers live by family: [`setup`] (units, box frame), [`atoms`]
//! (regions, atoms), [`interactions`] (pair style, neighbor lists),
//! [`fixes`], [`output`] (thermo, dumps, print, log), [`control`]
//! (variables, run, include, clear). Styles parse their own arguments.

mod atoms;
mod control;
mod fixes;
mod interactions;
mod output;
pub mod restart;
mod setup;
#[cfg(test)]
mod tests;

use super::{CmdResult, Interpreter};

pub use crate::args::{inumeric, numeric};

pub(super) fn yes_no(s: &str, cmd: &str) -> Result<bool, String> {
    match s {
        "yes" => Ok(true),
        "no" => Ok(false),
        _ => Err(format!("Illegal {cmd} command")),
    }
}

pub(super) fn illegal(cmd: &str) -> String {
    format!("Illegal {cmd} command")
}

/// A type range `*`, `n`, `n*`, `*n`, `m*n` within 1..=ntypes.
pub(super) fn type_range(s: &str, ntypes: usize) -> Result<(usize, usize), String> {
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
            "write_restart" => self.write_restart(&a),
            "read_restart" => self.read_restart(&a),
            "restart" => self.restart_cmd(&a),
            "read_data" | "write_data" | "write_dump" | "velocity" | "group" | "compute"
            | "minimize" | "lattice" | "mass" | "displace_atoms" | "delete_atoms" | "jump"
            | "label" | "next" | "shell" | "rerun" | "reset_timestep" | "min_style"
            | "run_style" | "bond_style" | "kspace_style" | "special_bonds" | "fix_modify"
            | "compute_modify" | "create_bonds" | "replicate" | "change_box" | "info"
            | "python" | "plugin" | "partition" | "quit" | "uncompute" | "velocity_modify"
            | "improper_style" | "angle_style" | "dihedral_style" | "pair_modify"
            | "write_coeff" => Err(format!(
                "Command {cmd} is a LAMMPS command that lmpgran does not support"
            )),
            _ => Err(format!("Unknown command: {}", w.join(" "))),
        }
    }

    pub(super) fn box_exists(&self) -> bool {
        self.sys.scene.domain.is_some()
    }
}
