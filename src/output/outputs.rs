//! What LAMMPS's `Output` does during a run: thermo rows and dump frames
//! on the steps they are due, as the engine's [`Observer`].

use super::dump_custom::{AtomVariables, DumpCustom};
use super::log::Log;
use super::thermo::{EqualVariables, Thermo};
use crate::engine::error::RunError;
use crate::engine::run::Observer;
use crate::engine::System;

/// Values of the script's variables, for dumps (atom-style) and thermo
/// (equal-style).
pub trait VariableValues: AtomVariables + EqualVariables {}

/// The outputs a run writes, borrowed from the interpreter for its length.
pub struct RunOutputs<'a> {
    pub vars: &'a (dyn VariableValues + Sync),
    pub log: &'a mut Log,
    pub thermo: &'a mut Thermo,
    pub dumps: &'a mut Vec<DumpCustom>,
}

impl RunOutputs<'_> {
    fn thermo_row(&mut self, sys: &mut System) -> Result<(), RunError> {
        if let Some(w) = sys.lost_check()? {
            self.log.warning(&w);
        }
        let t = std::time::Instant::now();
        sys.check_energy_growth()?;
        sys.work.stats.add("energy audit", t);
        let row = self.thermo.row(sys, self.vars)?;
        self.log.msg(&row);
        if self.thermo.flush {
            self.log.flush_all();
        }
        Ok(())
    }

    fn schedule_thermo(&mut self, sys: &System) {
        let every = self.thermo.every;
        self.thermo.next = if every > 0 {
            ((sys.state.step / every) * every + every).min(sys.state.run.laststep)
        } else {
            sys.state.run.laststep
        };
    }
}

impl Observer for RunOutputs<'_> {
    fn setup(&mut self, sys: &mut System) -> Result<(), RunError> {
        for d in self.dumps.iter_mut() {
            d.setup(sys, self.vars)?;
        }
        self.log.msg(&self.thermo.header());
        self.thermo_row(sys)?;
        self.schedule_thermo(sys);
        Ok(())
    }

    fn next_step(&self) -> i64 {
        self.dumps
            .iter()
            .map(|d| d.next)
            .chain(std::iter::once(self.thermo.next))
            .min()
            .unwrap_or(i64::MAX)
    }

    fn warning(&mut self, msg: &str) {
        self.log.warning(msg);
    }

    fn write(&mut self, sys: &mut System) -> Result<(), RunError> {
        let step = sys.state.step;
        for d in self.dumps.iter_mut() {
            if d.next == step {
                d.write(sys, self.vars)?;
                d.next = (step / d.every) * d.every + d.every;
            }
        }
        if self.thermo.next == step {
            self.thermo_row(sys)?;
            self.schedule_thermo(sys);
        }
        Ok(())
    }
}
