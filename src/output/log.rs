//! The screen and `log.lammps`: where every message goes, as LAMMPS's
//! `utils::logmesg` and `-echo` route them.

use std::fs::File;
use std::io::{BufWriter, Write};

pub struct Log {
    pub screen: Option<Box<dyn Write + Send>>,
    pub logfile: Option<BufWriter<File>>,
    pub echo_screen: bool,
    pub echo_log: bool,
    pub flush: bool,
}

impl Log {
    pub fn new() -> Self {
        Self {
            screen: Some(Box::new(std::io::stdout())),
            logfile: None,
            echo_screen: false,
            echo_log: true,
            flush: false,
        }
    }

    pub fn open_log(&mut self, path: &str, append: bool) -> Result<(), String> {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .append(append)
            .truncate(!append)
            .open(path)
            .map_err(|e| {
                format!(
                    "Cannot open logfile {path}: {}",
                    crate::error::sys_error(&e)
                )
            })?;
        if let Some(old) = &mut self.logfile {
            let _ = old.flush();
        }
        self.logfile = Some(BufWriter::new(f));
        Ok(())
    }

    /// Open `path` cut back to `len` bytes and go on writing after them
    /// (a resumed run's log).
    pub fn reopen_at(&mut self, path: &str, len: u64) -> Result<(), String> {
        let fail = |e: std::io::Error| {
            format!(
                "Cannot open logfile {path}: {}",
                crate::error::sys_error(&e)
            )
        };
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(fail)?;
        f.set_len(len).map_err(fail)?;
        drop(f);
        self.open_log(path, true)
    }

    /// The log file's length with everything written so far, if there is one.
    pub fn mark(&mut self) -> Option<u64> {
        let w = self.logfile.as_mut()?;
        w.flush().ok()?;
        w.get_ref().metadata().ok().map(|m| m.len())
    }

    /// A message for both screen and log.
    pub fn msg(&mut self, s: &str) {
        if let Some(w) = &mut self.screen {
            let _ = w.write_all(s.as_bytes());
        }
        if let Some(w) = &mut self.logfile {
            let _ = w.write_all(s.as_bytes());
        }
        if self.flush {
            self.flush_all();
        }
    }

    pub fn warning(&mut self, s: &str) {
        self.msg(&format!("WARNING: {s}\n"));
    }

    /// An input line echoed per `-echo` / `echo`.
    pub fn echo(&mut self, s: &str) {
        if self.echo_screen {
            if let Some(w) = &mut self.screen {
                let _ = writeln!(w, "{s}");
            }
        }
        if self.echo_log {
            if let Some(w) = &mut self.logfile {
                let _ = writeln!(w, "{s}");
            }
        }
    }

    pub fn flush_all(&mut self) {
        if let Some(w) = &mut self.screen {
            let _ = w.flush();
        }
        if let Some(w) = &mut self.logfile {
            let _ = w.flush();
        }
    }
}

impl Default for Log {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for Log {
    fn drop(&mut self) {
        self.flush_all();
    }
}
