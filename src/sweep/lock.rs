//! One runner per run directory: a `lock` file made with O_EXCL holding
//! the runner's pid and host, its time refreshed while the run goes. A lock
//! is stale (and taken over) when its pid is dead on this host, or when it
//! has not been refreshed for [`STALE_S`] (a runner on another node that
//! was killed).

use std::path::{Path, PathBuf};

pub const STALE_S: u64 = 600;

#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
}

/// Who holds a lock.
#[derive(Debug)]
pub struct Holder {
    pub pid: u32,
    pub host: String,
}

pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "localhost".into())
}

fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

fn holder(path: &Path) -> Option<(Holder, u64)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut w = text.split_whitespace();
    let pid = w.next()?.parse().ok()?;
    let host = w.next().unwrap_or("").to_string();
    let age = std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .map_or(0, |d| d.as_secs());
    Some((Holder { pid, host }, age))
}

impl Lock {
    /// Take the lock of `dir`, or say who holds it.
    pub fn take(dir: &Path) -> Result<Result<Lock, Holder>, String> {
        let path = dir.join("lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    writeln!(f, "{} {}", std::process::id(), host())
                        .map_err(|e| format!("Cannot write {}: {e}", path.display()))?;
                    return Ok(Ok(Lock { path }));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let stale = match holder(&path) {
                        Some((h, age)) => (h.host == host() && !alive(h.pid)) || age > STALE_S,
                        // Empty or unreadable: a runner died while writing it.
                        None => true,
                    };
                    if !stale {
                        let (h, _) = holder(&path).ok_or("lock vanished")?;
                        return Ok(Err(h));
                    }
                    let _ = std::fs::remove_file(&path);
                }
                Err(e) => return Err(format!("Cannot create {}: {e}", path.display())),
            }
        }
        Err(format!(
            "Cannot take {}: another runner keeps taking it",
            path.display()
        ))
    }

    /// Refresh the lock's time: the run is alive.
    pub fn touch(&self) {
        if let Ok(f) = std::fs::OpenOptions::new().append(true).open(&self.path) {
            let _ = f.set_modified(std::time::SystemTime::now());
        }
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_holder_and_stale_locks_taken_over() {
        let dir = std::env::temp_dir().join(format!("lmpgran-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = Lock::take(&dir).unwrap().unwrap();
        let held = Lock::take(&dir).unwrap().unwrap_err();
        assert_eq!(held.pid, std::process::id());
        drop(a);
        assert!(!dir.join("lock").exists());
        // A dead pid on this host: stale.
        std::fs::write(dir.join("lock"), format!("{} {}\n", u32::MAX - 1, host())).unwrap();
        let b = Lock::take(&dir).unwrap().unwrap();
        drop(b);
        // A live pid elsewhere, refreshed recently: held.
        std::fs::write(dir.join("lock"), "1 some-other-node\n").unwrap();
        assert_eq!(
            Lock::take(&dir).unwrap().unwrap_err().host,
            "some-other-node"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
