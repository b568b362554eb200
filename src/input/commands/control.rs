//! Control: `variable`, `run`, `include`, `clear`.

use super::super::variable::Style;
use super::super::{CmdResult, Interpreter, VarView};
use crate::cformat;
use crate::output::outputs::RunOutputs;
use crate::output::thermo::Thermo;

use super::illegal;
pub use crate::args::inumeric;

impl Interpreter {
    pub(super) fn variable(&mut self, a: &[&str]) -> CmdResult {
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
                if !super::super::valid_immediate_format(a[3]) {
                    return Err("Incorrect conversion in format string".into());
                }
                Style::Format {
                    var: a[2].into(),
                    fmt: a[3].into(),
                }
            }
            "internal" => {
                if a.len() != 3 {
                    return Err(illegal("variable"));
                }
                Style::Internal(crate::args::numeric(a[2])?)
            }
            "file" => {
                if a.len() != 3 {
                    return Err(illegal("variable"));
                }
                if self.vars.find(name).is_some() {
                    return Ok(());
                }
                let f = super::super::variable::FileVar::open(a[2])?;
                Style::File(std::sync::Arc::new(std::sync::Mutex::new(f)))
            }
            // One partition: a world variable holds its one value.
            "world" => {
                if a.len() < 3 {
                    return Err(illegal("variable"));
                }
                if a.len() != 3 {
                    return Err("World variable count doesn't match # of partitions".into());
                }
                Style::Index {
                    values: vec![a[2].to_string()],
                    which: 0,
                }
            }
            "universe" | "uloop" | "atomfile" | "python" | "vector" => {
                if a.len() < 3 {
                    return Err(illegal("variable"));
                }
                return Err(format!(
                    "Variable style {} is valid in LAMMPS but not supported by lmpgran",
                    a[1]
                ));
            }
            _ => return Err(illegal("variable")),
        };
        self.vars.set(name, style)
    }

    pub(super) fn run(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("run"));
        }
        // `Run::command`'s order: the box, then a soft fix halt's timeout
        // (the arguments then unread), then the arguments.
        if self.sys.scene.domain.is_none() {
            return Err("Run command before simulation box is defined".into());
        }
        if self.timed_out {
            return Ok(());
        }
        let n = inumeric(a[0])?;
        let mut upto = false;
        let mut bounds = (None, None);
        let mut i = 1;
        while i < a.len() {
            match a[i] {
                "upto" => {
                    upto = true;
                    i += 1;
                }
                "pre" | "post" => match a.get(i + 1) {
                    Some(&"yes") | Some(&"no") => i += 2,
                    _ => return Err(illegal("run")),
                },
                "start" | "stop" => {
                    let Some(v) = a.get(i + 1) else {
                        return Err(illegal("run"));
                    };
                    let v = inumeric(v)?;
                    if a[i] == "start" {
                        bounds.0 = Some(v);
                    } else {
                        bounds.1 = Some(v);
                    }
                    i += 2;
                }
                "every" if i + 3 <= a.len() => {
                    return Err("run keyword every is not supported by lmpgran".into())
                }
                _ => return Err(illegal("run")),
            }
        }
        let nsteps = if upto { n - self.sys.state.step } else { n };
        if nsteps < 0 || nsteps > i32::MAX as i64 {
            return Err(if upto {
                "Invalid run command upto value"
            } else {
                "Invalid run command N value"
            }
            .into());
        }
        let nsteps = match self.fuzz_limits.as_mut() {
            Some(l) => l.steps(nsteps),
            None => nsteps,
        };
        // `Run::command`'s checks of start and stop against the run.
        let (first, last) = (self.sys.state.step, self.sys.state.step + nsteps);
        if bounds.0.is_some_and(|s: i64| s < 0) || bounds.1.is_some_and(|s: i64| s < 0) {
            return Err("Invalid run command start/stop value".into());
        }
        if bounds.0.is_some_and(|s| s > first) {
            return Err("Run command start value is after start of run".into());
        }
        if bounds.1.is_some_and(|s| s < last) {
            return Err("Run command stop value is before end of run".into());
        }
        self.sys.work.next_bounds = bounds;
        self.runs += 1;
        if self.plan_only {
            let text = crate::input::plan::describe(self, nsteps);
            self.log.msg(&text);
            self.sys.state.step += nsteps;
            return Ok(());
        }
        let mut header = None;
        let resuming = match &self.resume {
            // A run before the checkpoint's: its outcome is in the checkpoint.
            Some(r) if self.runs < r.checkpoint.run_index => {
                self.sys.state.step += nsteps;
                return Ok(());
            }
            Some(_) => true,
            None => false,
        };
        if resuming {
            self.restore_checkpoint(nsteps)?;
        } else {
            self.check_halt_variables()?;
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
            // Printed once the run's setup is done, after lmpgran's setup
            // warnings (LAMMPS's own warnings of init come before it too),
            // so that nothing stands between it and the thermo header.
            header = Some(format!(
                "Setting up Verlet run ...\n  Unit style    : {}\n  Current step  : {}\n  Time step     : {}\nPer MPI rank memory allocation (min/avg/max) = {m:.4} | {m:.4} | {m:.4} Mbytes\n",
                sys.scene.units.name(),
                sys.state.step,
                cformat::g(sys.scene.dt),
                m = mem
            ));
            if self.checkpointer.is_some() {
                let scene = crate::input::plan::scene_fingerprint(self, nsteps);
                let (runs, step) = (self.runs, self.sys.state.step);
                if let Some(c) = self.checkpointer.as_mut() {
                    c.start_run(runs, scene, nsteps, step);
                }
            }
        }
        // The run's setup inits thermo's computes for its keywords.
        self.vars.thermo.init = super::super::variable::ThermoComputes::of(&self.thermo.keywords);
        self.vars.thermo.invoked = None;
        let Interpreter {
            sys,
            vars,
            log,
            thermo,
            dumps,
            checkpointer,
            stop_at,
            restart_every,
            ..
        } = self;
        let values = VarView(vars);
        let mut outs = RunOutputs {
            vars: &values,
            log,
            thermo,
            dumps,
            checkpoint: checkpointer.as_mut(),
            restart: restart_every.as_mut(),
            header,
            stop_at: *stop_at,
        };
        let result = if resuming {
            sys.resume(&mut outs)
        } else {
            sys.run(nsteps, &mut outs)
        };
        // From the loop's start (after setup), as LAMMPS's "Loop time".
        let elapsed = sys
            .work
            .run_start
            .map_or(0.0, |t| t.elapsed().as_secs_f64());
        self.log.flush_all();
        if let Err(crate::engine::error::RunError::Stopped { signal, .. }) = &result {
            self.stopped = Some(*signal);
        }
        if result.is_err() {
            self.log.release_warnings();
        }
        result.map_err(|e| e.to_string())?;
        // The final thermo output invoked them at the last step.
        self.vars.thermo.invoked = Some(self.sys.state.step);
        // On the screen only: the log stays the log a run never
        // checkpointed would write.
        if let Some(report) = self.checkpointer.as_mut().and_then(|c| c.report()) {
            self.log.screen_msg(&report);
        }
        let halted = self.sys.state.run.halted;
        // `FixHalt::post_run`: a fix halt with `error continue` restores
        // the timeout a met condition forced, so later runs go on.
        let restored = self.sys.scene.fixes.iter().any(|f| {
            f.halt()
                .is_some_and(|h| h.on_halt == crate::fix::halt::OnHalt::Continue)
        });
        self.timed_out = halted && !restored;
        // The steps done (`update->nsteps`): fewer than asked when halted.
        let nsteps = self.sys.state.step - self.sys.state.run.firststep;
        self.log.msg(&crate::output::finish::loop_summary(
            &self.sys, nsteps, elapsed,
        ));
        // After LAMMPS's own summary, so log parsers see the usual layout.
        self.log.release_warnings();
        if let Some(r) = self.sys.view().lost_report() {
            self.log.msg(&r);
        }
        Ok(())
    }

    pub(super) fn include(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("include"));
        }
        if self.include_depth > 32 {
            return Err("Too many nested levels of input scripts".into());
        }
        let src = std::fs::read_to_string(a[0]).map_err(|e| {
            format!(
                "Cannot open input script {}: {}",
                a[0],
                crate::error::sys_error(&e)
            )
        })?;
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
            crate::error::LmpError::Stopped { message, .. } => message,
        })
    }

    pub(super) fn clear(&mut self, a: &[&str]) -> CmdResult {
        if !a.is_empty() {
            return Err(illegal("clear"));
        }
        for d in &mut self.dumps {
            d.close();
        }
        self.dumps.clear();
        self.vars.dump_ids.clear();
        self.sys = crate::engine::System::new();
        // A new LAMMPS instance has a new timer (runs go on) and a new
        // Output (no periodic restart files).
        self.timed_out = false;
        self.restart_every = None;
        self.thermo = Thermo::default();
        self.vars.thermo = Default::default();
        self.atom_style_set = false;
        self.pending_boundary = None;
        self.id_map = Default::default();
        Ok(())
    }

    /// At the checkpoint's run of a resumed script: check that the script
    /// built the checkpoint's scene, then put back its state and where
    /// the outputs stood; the run then goes on from the checkpoint's step.
    fn restore_checkpoint(&mut self, nsteps: i64) -> CmdResult {
        let scene = crate::input::plan::scene_fingerprint(self, nsteps);
        let Some(r) = self.resume.take() else {
            return Ok(());
        };
        let ck = r.checkpoint;
        if scene != ck.scene {
            return Err(format!(
                "Checkpoint {} does not match the scene this script builds for its run {} (the script, a file it includes or a value it reads has changed)",
                r.path, ck.run_index
            ));
        }
        let corrupted = |m: String| format!("Checkpoint {} is corrupted: {m}", r.path);
        let domain = self
            .sys
            .scene
            .domain
            .as_ref()
            .ok_or("Run command before simulation box is defined")?;
        crate::engine::integrity::check(&ck.state, domain, self.sys.scene.ntypes)
            .map_err(corrupted)?;
        let run = &ck.state.run;
        if run.laststep - run.firststep != nsteps
            || !(run.firststep..=run.laststep).contains(&ck.state.step)
            || ck.state.fixes.len() != self.sys.scene.fixes.len()
        {
            return Err(corrupted(format!(
                "its run does not match the script's run {}",
                ck.run_index
            )));
        }
        let mut dumps = Vec::new();
        for d in &self.dumps {
            match ck.dumps.iter().find(|m| m.id == d.id && m.file == d.file) {
                Some(m) => dumps.push(m.clone()),
                None => return Err(format!("Checkpoint {} has no dump {}", r.path, d.id)),
            }
        }
        // Nothing was changed before this point: the outputs are cut back now.
        self.log.screen = r.screen;
        (self.log.echo_screen, self.log.echo_log) = r.echo;
        if let (Some(path), Some(len)) = (&r.log_path, ck.log_len) {
            self.log.reopen_at(path, len)?;
        }
        for (d, m) in self.dumps.iter_mut().zip(&dumps) {
            d.resume_at(m.len, m.next, m.last_written)?;
        }
        self.log.set_held(ck.held_warnings);
        // What the checkpointed run had read is read by this one too.
        for (name, _) in &ck.reads {
            self.vars.reads.note(name);
        }
        self.sys.state = ck.state;
        self.sys.work.stats = Default::default();
        self.sys.work.stats.neighbor_builds = ck.neighbor_builds;
        self.sys.work.stats.dangerous_builds = ck.dangerous_builds;
        self.thermo.next = ck.thermo_next;
        self.log.screen_msg(&format!(
            "lmpgran: resumed from checkpoint {} at step {}\n",
            r.path, self.sys.state.step
        ));
        let step = self.sys.state.step;
        if let Some(c) = self.checkpointer.as_mut() {
            c.start_run(ck.run_index, ck.scene, ck.run_steps, step);
        }
        if let Some(r) = self.restart_every.as_mut() {
            r.setup(step);
        }
        Ok(())
    }
}
