//! `write_restart`, `restart` and `read_restart` (see [`crate::restart`]).

use super::super::{CmdResult, Interpreter};
use super::illegal;

/// `restart N file` (a file per write: `*` becomes the step, `.*` added
/// when the name has none) and `restart N file1 file2` (the two in turn),
/// as LAMMPS's `Output` keeps them: both can be on at once.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RestartEvery {
    pub single: Option<(i64, String)>,
    pub double: Option<(i64, [String; 2])>,
    toggle: usize,
    next_single: i64,
    next_double: i64,
    last: i64,
}

impl RestartEvery {
    /// A run starts at `step`: restart files are not written at a run's
    /// start, only on later multiples (the last step included).
    pub fn setup(&mut self, step: i64) {
        let next = |n: i64| (step / n) * n + n;
        self.next_single = self.single.as_ref().map_or(i64::MAX, |s| next(s.0));
        self.next_double = self.double.as_ref().map_or(i64::MAX, |d| next(d.0));
    }

    pub fn next_step(&self) -> i64 {
        self.next_single.min(self.next_double)
    }

    /// The files to write at `step` (none if none is due), the schedule
    /// moved on.
    pub fn due(&mut self, step: i64) -> Vec<String> {
        let mut files = Vec::new();
        if let Some((every, pattern)) = &self.single {
            if self.next_single == step {
                if self.last != step {
                    files.push(single_file(&crate::restart::file_name(pattern, step)));
                }
                self.next_single += every;
            }
        }
        if let Some((every, pair)) = &self.double {
            if self.next_double == step {
                if self.last != step {
                    files.push(single_file(&pair[self.toggle]));
                    self.toggle = 1 - self.toggle;
                }
                self.next_double += every;
            }
        }
        if !files.is_empty() {
            self.last = step;
        }
        files
    }
}

/// A `%` asks LAMMPS for one file per process plus a base file: one
/// process here, so the base file holds everything.
fn single_file(name: &str) -> String {
    name.replace('%', "base")
}

impl Interpreter {
    pub(super) fn write_restart(&mut self, a: &[&str]) -> CmdResult {
        if !self.box_exists() {
            return Err("Write_restart command before simulation box is defined".into());
        }
        if a.is_empty() {
            return Err(illegal("write_restart"));
        }
        match &a[1..] {
            [] | ["noinit"] => {}
            [k, ..] if *k == "fileper" || *k == "nfile" => {
                return Err(format!(
                    "write_restart keyword {k} is for multiple processes; lmpgran writes one file"
                ))
            }
            _ => return Err(illegal("write_restart")),
        }
        if a.get(1) != Some(&"noinit") {
            self.log.msg("System init for write_restart ...\n");
        }
        let name = crate::restart::file_name(a[0], self.sys.state.step);
        crate::restart::write(&single_file(&name), &self.sys)?;
        Ok(())
    }

    /// `Output::create_restart`.
    pub(super) fn restart_cmd(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("restart"));
        }
        if a[0].starts_with("v_") {
            return Err("restart with a variable interval is not supported by lmpgran".into());
        }
        let every = super::inumeric(a[0])?;
        if every == 0 {
            if a.len() != 1 {
                return Err(illegal("restart"));
            }
            self.restart_every = None;
            return Ok(());
        }
        if a.len() < 2 || every < 0 {
            return Err(illegal("restart"));
        }
        // An even count of words is one file, an odd count two (keywords
        // come in pairs after them).
        let two = a.len() % 2 == 1;
        let nfiles = if two { 2 } else { 1 };
        if let Some(k) = a.get(1 + nfiles) {
            return Err(match *k {
                "fileper" | "nfile" => format!(
                    "restart keyword {k} is for multiple processes; lmpgran writes one file"
                ),
                _ => illegal("restart"),
            });
        }
        let r = self.restart_every.get_or_insert_with(Default::default);
        if two {
            r.double = Some((every, [a[1].to_string(), a[2].to_string()]));
        } else {
            let mut f = a[1].to_string();
            if !f.contains('*') {
                f.push_str(".*");
            }
            r.single = Some((every, f));
        }
        Ok(())
    }

    pub(super) fn read_restart(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() || a.len() > 2 {
            return Err(illegal("read_restart"));
        }
        if self.box_exists() {
            return Err("Cannot read_restart after simulation box is defined".into());
        }
        if a.len() == 2 && a[1] != "remap" {
            return Err(illegal("read_restart"));
        }
        let name = single_file(a[0]);
        if name.contains('*') {
            return Err(
                "read_restart with * in the file name is not supported by lmpgran: name the file"
                    .into(),
            );
        }
        let t = std::time::Instant::now();
        self.log.msg("Reading restart file ...\n");
        crate::restart::read(&name, &mut self.sys)?;
        if let Some(l) = self.fuzz_limits {
            let n = self.sys.state.atoms.len();
            if l.atoms(n as i64, 0) < n as i64 {
                return Err(format!("fuzz harness: restart file has {n} atoms"));
            }
        }
        self.atom_style_set = true;
        let box_text = self.sys.scene.domain.as_ref().map(|d| d.box_text());
        let mut s = format!(
            "  restoring atom style sphere from restart\n  {}\n  1 by 1 by 1 MPI processor grid\n",
            box_text.unwrap_or_default()
        );
        if self.sys.scene.pair.is_some() {
            s.push_str("  restoring pair style gran/hertz/history from restart\n");
        }
        s.push_str(&format!(
            "  {} atoms\n  read_restart CPU = {:.3} seconds\n",
            self.sys.state.atoms.len(),
            t.elapsed().as_secs_f64()
        ));
        self.log.msg(&s);
        self.id_map = Default::default();
        Ok(())
    }
}
