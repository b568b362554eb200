//! The screen and `log.lammps`: where every message goes, as LAMMPS's
//! `utils::logmesg` and `-echo` route them.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::time::{Duration, Instant};

/// A run's live progress line (step, steps/s, ETA), on stderr only.
pub struct Progress {
    start: Instant,
    start_step: i64,
    laststep: Option<i64>,
    drawn: Option<Instant>,
    /// The clock is read every `stride` steps (about 16 times a line).
    stride: i64,
    count: i64,
}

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
    /// Where the progress line goes: stderr when it is a terminal (set by
    /// the command line), None for no progress line.
    pub progress_out: Option<Box<dyn Write + Send>>,
    /// How often the progress line is redrawn.
    pub progress_every: Duration,
    progress: Option<Progress>,
    /// The progress line is on the terminal (to be cleared before screen text).
    progress_shown: bool,
    /// lmpgran's own warnings given while a thermo table is being written,
    /// held until the run's summary: LAMMPS's log readers read the table's
    /// lines as numbers, and LAMMPS prints nothing of this kind there.
    held: Vec<String>,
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
            progress_out: None,
            progress_every: Duration::from_millis(500),
            progress: None,
            progress_shown: false,
            held: Vec::new(),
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
        self.write_screen(s.as_bytes());
        self.write_log(s.as_bytes());
        if self.flush {
            self.flush_all();
        }
    }

    /// A message for the screen alone (lmpgran's own, which a log written
    /// as LAMMPS writes it does not have).
    pub fn screen_msg(&mut self, s: &str) {
        self.write_screen(s.as_bytes());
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

    /// A run starts at `step` and ends at `laststep`.
    pub fn progress_start(&mut self, step: i64, laststep: i64) {
        if self.progress_out.is_some() {
            self.progress = Some(Progress {
                start: Instant::now(),
                start_step: step,
                laststep: Some(laststep),
                drawn: None,
                stride: 1,
                count: 0,
            });
        }
    }

    /// The run is at `step` (every step: cheap unless a line is due). The
    /// line shows only while the screen is on; never in the log file.
    pub fn progress_tick(&mut self, step: i64) {
        if self.progress_out.is_none() || self.screen.is_none() {
            return;
        }
        let every = self.progress_every;
        // A resumed run has no setup: its range is unknown.
        let p = self.progress.get_or_insert_with(|| Progress {
            start: Instant::now(),
            start_step: step,
            laststep: None,
            drawn: None,
            stride: 1,
            count: 0,
        });
        p.count += 1;
        if p.count < p.stride {
            return;
        }
        p.count = 0;
        let now = Instant::now();
        let due = match p.drawn {
            Some(t) => now.duration_since(t) >= every,
            None => now.duration_since(p.start) >= every,
        };
        if !due {
            return;
        }
        p.drawn = Some(now);
        let secs = now.duration_since(p.start).as_secs_f64();
        let rate = (step - p.start_step) as f64 / secs.max(1e-9);
        p.stride = ((rate * every.as_secs_f64() / 16.0) as i64).max(1);
        let mut line = match p.laststep {
            Some(last) => format!("\r\x1b[Kstep {step}/{last}, {rate:.0} steps/s"),
            None => format!("\r\x1b[Kstep {step}, {rate:.0} steps/s"),
        };
        if let Some(last) = p.laststep.filter(|_| rate > 0.0) {
            let eta = ((last - step).max(0) as f64 / rate).round() as u64;
            line.push_str(&format!(
                ", ETA {}:{:02}:{:02}",
                eta / 3600,
                eta / 60 % 60,
                eta % 60
            ));
        }
        if let Some(w) = self.progress_out.as_mut() {
            let ok = w.write_all(line.as_bytes()).and_then(|_| w.flush());
            if ok.is_err() {
                self.progress_out = None;
            }
        }
        self.progress_shown = true;
    }

    /// The run is over: the line is cleared.
    pub fn progress_end(&mut self) {
        self.progress = None;
        self.clear_progress();
    }

    fn clear_progress(&mut self) {
        if std::mem::take(&mut self.progress_shown) {
            if let Some(w) = self.progress_out.as_mut() {
                let _ = w.write_all(b"\r\x1b[K").and_then(|_| w.flush());
            }
        }
    }

    fn write_screen(&mut self, b: &[u8]) {
        self.clear_progress();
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

    fn write_log(&mut self, b: &[u8]) {
        if let Some(Err(e)) = self.logfile.as_mut().map(|w| w.write_all(b)) {
            self.log_failed(e);
        }
    }

    pub fn warning(&mut self, s: &str) {
        self.msg(&format!("WARNING: {s}\n"));
    }

    /// A warning of lmpgran's own during a thermo table: written with the
    /// run's summary ([`Log::release_warnings`]); at a terminal (where the
    /// progress line goes) also shown at once on stderr.
    pub fn hold_warning(&mut self, s: &str) {
        self.clear_progress();
        if let Some(w) = self.progress_out.as_mut() {
            let _ = writeln!(w, "WARNING: {s}").and_then(|_| w.flush());
        }
        self.held.push(s.to_string());
    }

    /// The warnings held now (a checkpoint keeps them).
    pub fn held(&self) -> &[String] {
        &self.held
    }

    /// Warnings held by the run a checkpoint was taken in.
    pub fn set_held(&mut self, held: Vec<String>) {
        self.held = held;
    }

    /// The held warnings, once the table is over.
    pub fn release_warnings(&mut self) {
        for w in std::mem::take(&mut self.held) {
            self.warning(&w);
        }
    }

    /// Whether [`Log::echo`] writes anywhere (a caller can skip building
    /// what it would echo).
    pub fn echoes(&self) -> bool {
        (self.echo_screen && self.screen.is_some()) || (self.echo_log && self.logfile.is_some())
    }

    /// An input line echoed per `-echo` / `echo`.
    pub fn echo(&mut self, s: &str) {
        let line = format!("{s}\n");
        if self.echo_screen {
            self.write_screen(line.as_bytes());
        }
        if self.echo_log {
            self.write_log(line.as_bytes());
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl Shared {
        fn text(&self) -> String {
            String::from_utf8_lossy(&self.0.lock().unwrap()).into_owned()
        }
    }

    /// The progress line goes to its own stream, is cleared before screen
    /// text and at the run's end, and never reaches the log file.
    #[test]
    fn progress_line_on_its_stream_only() {
        let dir = std::env::temp_dir().join(format!("lmpgran-progress-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.test");
        let (screen, progress) = (Shared::default(), Shared::default());
        let mut log = Log::new();
        log.screen = Some(Box::new(screen.clone()));
        log.open_log(path.to_str().unwrap(), false).unwrap();
        log.progress_out = Some(Box::new(progress.clone()));
        log.progress_every = Duration::ZERO;
        log.progress_start(0, 100);
        log.progress_tick(50);
        assert!(
            progress.text().contains("step 50/100, "),
            "{}",
            progress.text()
        );
        assert!(
            progress.text().contains("steps/s, ETA 0:00:"),
            "{}",
            progress.text()
        );
        log.msg("row\n");
        assert!(progress.text().ends_with("\r\x1b[K"));
        log.progress_tick(60);
        log.progress_end();
        assert!(progress.text().ends_with("\r\x1b[K"));
        log.flush_all();
        let logged = std::fs::read_to_string(&path).unwrap();
        assert_eq!(logged, "row\n");
        assert_eq!(screen.text(), "row\n");
        // No screen: no line.
        let before = progress.text().len();
        log.screen = None;
        log.progress_start(0, 100);
        log.progress_tick(10);
        assert_eq!(progress.text().len(), before);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
