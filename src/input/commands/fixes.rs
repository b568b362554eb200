//! `fix` and `unfix`: each fix style parses its own arguments.

use super::super::{CmdResult, Interpreter};
use crate::fix::{Balance, Fix, Gravity, Halt, NveSphere, Viscous, WallGranRegion};

use super::illegal;

impl Interpreter {
    pub(super) fn fix(&mut self, a: &[&str]) -> CmdResult {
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
            "halt" => Box::new(Halt::from_args(&id, args, |v| self.equal_style(v))?),
            "wall/gran/region" => {
                let scene = &self.sys.scene;
                Box::new(WallGranRegion::from_args(&id, args, |rid| scene.region(rid).cloned())?)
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
        if let Some(report) = self.sys.add_fix(fix)? {
            self.log.msg(&report);
        }
        Ok(())
    }

    /// Whether variable `name` exists (`Some`) and is equal-style, as
    /// `Variable::equalstyle` answers fix halt.
    fn equal_style(&self, name: &str) -> Option<bool> {
        self.vars
            .find(name)
            .map(|s| matches!(s, crate::input::variable::Style::Equal(_)))
    }

    /// `FixHalt::init` at a run: each fix halt's variable still exists and
    /// is equal-style.
    pub(super) fn check_halt_variables(&self) -> CmdResult {
        for f in &self.sys.scene.fixes {
            if let Some(h) = f.halt() {
                h.check_variable(|v| self.equal_style(v))?;
            }
        }
        Ok(())
    }

    pub(super) fn unfix(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("unfix"));
        }
        self.sys.remove_fix(a[0])
    }
}
