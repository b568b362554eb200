//! What LAMMPS's `Output` does during a run: thermo rows, dump frames and
//! checkpoints on the steps they are due, as the engine's [`Observer`];
//! fix halt's check, which reads the script's variables; and the stop a
//! signal asks for.

use super::dump_custom::{AtomVariables, DumpCustom};
use super::log::Log;
use super::thermo::{EqualVariables, Thermo};
use crate::engine::error::RunError;
use crate::engine::run::Observer;
use crate::engine::System;
use crate::fix::halt::OnHalt;

/// Values of the script's variables, for dumps (atom-style) and thermo
/// (equal-style).
pub trait VariableValues: AtomVariables + EqualVariables {
    /// The variables read so far, for a checkpoint.
    fn read_names(&self) -> Vec<String> {
        Vec::new()
    }
}

/// The outputs a run writes, borrowed from the interpreter for its length.
pub struct RunOutputs<'a> {
    pub vars: &'a (dyn VariableValues + Sync),
    pub log: &'a mut Log,
    pub thermo: &'a mut Thermo,
    pub dumps: &'a mut Vec<DumpCustom>,
    pub checkpoint: Option<&'a mut crate::checkpoint::Checkpointer>,
    /// LAMMPS's "Setting up Verlet run ..." lines, printed at setup.
    pub header: Option<String>,
    /// `restart N ...`: periodic restart files.
    pub restart: Option<&'a mut crate::input::commands::restart::RestartEvery>,
    /// Stop after this step as if SIGTERM had come (`LMPGRAN_STOP_AT_STEP`,
    /// for tests that need the stop on a chosen step).
    pub stop_at: Option<i64>,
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

    /// A log file that could not be written ends the run (its error kept
    /// by `Log`, which stopped writing it).
    fn log_written(&mut self) -> Result<(), RunError> {
        match self.log.failed.take() {
            Some(m) => Err(RunError::Output(m)),
            None => Ok(()),
        }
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
        if let Some(h) = self.header.take() {
            self.log.msg(&h);
        }
        self.log
            .progress_start(sys.state.step, sys.state.run.laststep);
        if let Some(r) = self.restart.as_mut() {
            r.setup(sys.state.step);
        }
        for d in self.dumps.iter_mut() {
            d.setup(sys, self.vars)?;
        }
        self.log.msg(&self.thermo.header());
        self.thermo_row(sys)?;
        self.schedule_thermo(sys);
        self.log_written()
    }

    fn next_step(&mut self, step: i64) -> i64 {
        let checkpoint = self
            .checkpoint
            .as_mut()
            .map_or(i64::MAX, |c| c.next_step(step));
        let restart = self.restart.as_ref().map_or(i64::MAX, |r| r.next_step());
        self.dumps
            .iter()
            .map(|d| d.next)
            .chain([self.thermo.next, checkpoint, restart])
            .min()
            .unwrap_or(i64::MAX)
    }

    fn forces_reneighbor(&mut self, step: i64) -> bool {
        self.restart.as_ref().is_some_and(|r| r.next_step() == step)
    }

    /// The live progress line (stderr, a terminal).
    fn progress(&mut self, step: i64, last: bool) {
        if last {
            self.log.progress_end();
        } else {
            self.log.progress_tick(step);
        }
    }

    fn stop_requested(&mut self, step: i64, last: bool) -> Option<i32> {
        match self.stop_at {
            Some(s) if step + i64::from(!last) >= s => Some(crate::signals::SIGTERM),
            _ => crate::signals::received(),
        }
    }

    fn stopping(&mut self, sys: &mut System) -> Result<Option<String>, RunError> {
        self.log.progress_end();
        self.log.flush_all();
        let Some(c) = self.checkpoint.as_mut() else {
            return Ok(None);
        };
        let vars = self.vars;
        c.save_if_due(
            sys,
            &|| vars.read_names(),
            self.log,
            self.thermo.next,
            self.dumps,
            true,
        )?;
        Ok(Some(c.path.clone()))
    }

    /// `FixHalt::end_of_step` of each fix halt due on this step, in fix
    /// order: a hard one stops with its message as the error, a soft or
    /// continue one prints it (unless `message no`) and ends the run.
    fn end_of_step(&mut self, sys: &mut System) -> Result<bool, RunError> {
        let step = sys.state.step;
        let seconds = sys
            .work
            .run_start
            .map_or(0.0, |t| t.elapsed().as_secs_f64());
        let mut halt = false;
        for i in 0..sys.scene.fixes.len() {
            let Some(h) = sys.scene.fixes[i].halt() else {
                continue;
            };
            if step % h.every != 0 {
                continue;
            }
            let value = match h.variable() {
                Some(name) => self.vars.equal_value(name, sys)?,
                None => {
                    let firststep = sys.state.run.firststep;
                    match h.builtin_value(step, firststep, seconds, &mut sys.state.fixes[i]) {
                        Some(v) => v,
                        None => continue,
                    }
                }
            };
            if !h.met(value) {
                continue;
            }
            let text = h.message(step, value);
            if h.on_halt == OnHalt::Hard {
                return Err(RunError::Halted(text));
            }
            if h.message {
                self.log.msg(&format!("{text}\n"));
            }
            halt = true;
        }
        Ok(halt)
    }

    fn warning(&mut self, msg: &str) {
        // Before the header (setup warnings) at once, as LAMMPS's setup
        // warnings; once the table has begun, after it.
        if self.header.is_some() {
            self.log.warning(msg);
        } else {
            self.log.hold_warning(msg);
        }
    }

    fn write(&mut self, sys: &mut System) -> Result<(), RunError> {
        let step = sys.state.step;
        // Restart files before dumps and thermo, as LAMMPS's Output::write.
        if let Some(r) = self.restart.as_mut() {
            for f in r.due(step) {
                crate::restart::write(&f, sys)?;
            }
        }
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
        if let Some(c) = self.checkpoint.as_mut() {
            let vars = self.vars;
            c.save_if_due(
                sys,
                &|| vars.read_names(),
                self.log,
                self.thermo.next,
                self.dumps,
                false,
            )?;
        }
        self.log_written()
    }
}
