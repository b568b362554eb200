//! The screen and `log.lammps`: where every message goes, as LAMMPS's
//! `utils::logmesg` and `-echo` route them.

use std::fs::File;
use std::io::{BufWriter, Write};

pub struct Log {
    pub screen: Option<Box<dyn Write + Send>>,
    pub logfile: Option<BufWriter<File>>,
    /// The log file's name, for its write errors.
    pub log_path: String,
    /// The first write error of the log file, once it happened: the file
    /// is no longer written, and the run (or the script) ends with this.
    pub failed: Option<String>,
    pub echo_screen: bool,
    pub echo_log: bool,
    pub flush: bool,
}

impl Log {
    pub fn new() -> Self {
        Self {
            screen: Some(Box::new(std::io::stdout())),
            logfile: None,
            log_path: String::new(),
            failed: None,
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
        self.log_path = path.to_string();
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
        self.to_screen(s.as_bytes());
        self.to_log(s.as_bytes());
        if self.flush {
            self.flush_all();
        }
    }

    /// Rust ignores SIGPIPE, so a closed pipe (`lmpgran -in x | head -1`)
    /// is an EPIPE here: the screen is then dropped and the run goes on,
    /// its files written. (LAMMPS dies of SIGPIPE, log and dumps cut
    /// short.) Another error (`-screen /dev/full`) is said once on stderr.
    fn screen_failed(&mut self, e: std::io::Error) {
        self.screen = None;
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            let _ = writeln!(
                std::io::stderr(),
                "WARNING: Cannot write to screen: {}; screen output stopped",
                crate::error::sys_error(&e)
            );
        }
    }

    fn to_screen(&mut self, b: &[u8]) {
        if let Some(Err(e)) = self.screen.as_mut().map(|w| w.write_all(b)) {
            self.screen_failed(e);
        }
    }

    /// A log write error stops the log and is kept in `failed` (LAMMPS
    /// ignores it: `-log /dev/full` runs to the end with no log).
    fn log_failed(&mut self, e: std::io::Error) {
        self.logfile = None;
        if self.failed.is_none() {
            self.failed = Some(format!(
                "Cannot write to logfile {}: {}",
                self.log_path,
                crate::error::sys_error(&e)
            ));
        }
    }

    fn to_log(&mut self, b: &[u8]) {
        if let Some(Err(e)) = self.logfile.as_mut().map(|w| w.write_all(b)) {
            self.log_failed(e);
        }
    }

    pub fn warning(&mut self, s: &str) {
        self.msg(&format!("WARNING: {s}\n"));
    }

    /// An input line echoed per `-echo` / `echo`.
    pub fn echo(&mut self, s: &str) {
        let line = format!("{s}\n");
        if self.echo_screen {
            self.to_screen(line.as_bytes());
        }
        if self.echo_log {
            self.to_log(line.as_bytes());
        }
    }

    pub fn flush_all(&mut self) {
        if let Some(Err(e)) = self.screen.as_mut().map(|w| w.flush()) {
            self.screen_failed(e);
        }
        if let Some(Err(e)) = self.logfile.as_mut().map(|w| w.flush()) {
            self.log_failed(e);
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
