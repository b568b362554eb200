//! How the kernel caches a dump's pages, which decides how fast it is read
//! back (docs/ANALYSIS.md, "How a plain dump is read"). A file whose page
//! cache is in 2 MB pages is read in place, a fault mapping 2 MB at once;
//! one in 4 KB pages costs a quarter more to read, in copies and lookups.
//!
//! The kernel (ext4 and xfs, with large folios) caches a write in 2 MB
//! pages where the write covers a whole 2 MB of the file, aligned; it
//! keeps whatever pages a stretch already has. A dump flushed after every
//! frame (LAMMPS's default, `dump_modify flush yes`) writes each 2 MB in
//! several writes, so it would be cached in small pages. [`HugePageFile`]
//! writes a dump so that its cache ends in 2 MB pages all the same.

use std::fs::File;
use std::io::{self, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::FileExt;

pub const HUGE: usize = 2 << 20;

/// The kB of files mapped in 2 MB pages into this process.
fn pmd_mapped_kb() -> Option<u64> {
    let t = std::fs::read_to_string("/proc/self/smaps_rollup").ok()?;
    let l = t.lines().find(|l| l.starts_with("FilePmdMapped:"))?;
    l.split_whitespace().nth(1)?.parse().ok()
}

/// Whether the 2 MB page of `map` at `at` (where the map's address is a
/// multiple of 2 MB) is cached in one 2 MB page: it is touched, and maps 2 MB
/// at once if so. It is let go at once, so probes add nothing to the peak
/// memory. None when the kernel does not say.
pub fn in_huge_page(map: &memmap2::Mmap, at: usize) -> Option<bool> {
    if at + HUGE > map.len() {
        return Some(false);
    }
    let before = pmd_mapped_kb()?;
    // SAFETY: `at` < map.len(): inside the map.
    unsafe { std::ptr::read_volatile(map.as_ptr().add(at)) };
    let huge = pmd_mapped_kb()? > before;
    // SAFETY: the map is only read, and the page is read back from the
    // file if touched again.
    let _ = unsafe { map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, at, HUGE) };
    Some(huge)
}

mod sys {
    use std::os::raw::{c_int, c_uint};
    pub const SYNC_FILE_RANGE_WAIT_BEFORE: c_uint = 1;
    pub const SYNC_FILE_RANGE_WRITE: c_uint = 2;
    pub const SYNC_FILE_RANGE_WAIT_AFTER: c_uint = 4;
    pub const POSIX_FADV_DONTNEED: c_int = 4;
    extern "C" {
        pub fn sync_file_range(fd: c_int, offset: i64, nbytes: i64, flags: c_uint) -> c_int;
        pub fn posix_fadvise(fd: c_int, offset: i64, len: i64, advice: c_int) -> c_int;
    }
}

/// A file written from `start` on (the end of what it held), in stretches
/// that end at multiples of 2 MB, or earlier on `flush`: a flushed frame is
/// in the file, as LAMMPS's is. A stretch that was written in several
/// writes is, once whole and written back to disk, dropped from the cache
/// and written again at once from the copy kept here, so that it is cached
/// in one 2 MB page. Writing back and dropping lose nothing (the bytes are
/// on disk and the same), so a reader at any moment reads the dump's bytes;
/// the cost is writing each 2 MB to disk twice. The first stretch written
/// again is probed, and if the kernel did not cache it in a 2 MB page
/// (another file system, or an older kernel), no more are.
pub struct HugePageFile {
    file: File,
    /// Where the stretch being filled starts in the file, and its bytes.
    at: u64,
    bytes: Vec<u8>,
    /// How many of its bytes are in the file.
    written: usize,
    /// A whole stretch written in several writes, being written back
    /// before it is written again.
    settling: Option<(u64, Vec<u8>)>,
    /// The settled stretch's buffer, for the next one to fill.
    spare: Vec<u8>,
    /// Whether stretches are written again (until a probe says no use).
    rewrite: bool,
    probed: bool,
}

impl HugePageFile {
    /// `file` is written from `start` on; it must not be opened to append
    /// (a positioned write would then append).
    pub fn new(file: File, start: u64) -> HugePageFile {
        HugePageFile {
            file,
            at: start,
            bytes: Vec::with_capacity(HUGE),
            written: 0,
            settling: None,
            spare: Vec::new(),
            rewrite: true,
            probed: false,
        }
    }

    /// The end of the stretch being filled: the next multiple of 2 MB.
    fn end(&self) -> u64 {
        (self.at / HUGE as u64 + 1) * HUGE as u64
    }

    fn write_out(&mut self) -> io::Result<()> {
        if self.written < self.bytes.len() {
            let at = self.at + self.written as u64;
            self.file.write_all_at(&self.bytes[self.written..], at)?;
            self.written = self.bytes.len();
        }
        Ok(())
    }

    /// The stretch is whole: written out, and if it took several writes of
    /// a whole aligned 2 MB, put to settle (its write-back begun).
    fn next_stretch(&mut self) -> io::Result<()> {
        let several = self.written > 0;
        self.write_out()?;
        let whole = self.at % HUGE as u64 == 0 && self.bytes.len() == HUGE;
        if several && whole && self.rewrite {
            // The stretch before has had a stretch's time to reach the disk.
            self.settle();
            // SAFETY: a plain system call on an open descriptor.
            unsafe {
                sys::sync_file_range(
                    self.file.as_raw_fd(),
                    self.at as i64,
                    HUGE as i64,
                    sys::SYNC_FILE_RANGE_WRITE,
                )
            };
            let spare = std::mem::take(&mut self.spare);
            self.settling = Some((self.at, std::mem::replace(&mut self.bytes, spare)));
        }
        self.bytes.clear();
        self.bytes.reserve(HUGE);
        (self.at, self.written) = (self.end(), 0);
        Ok(())
    }

    /// The settling stretch, once on disk, dropped from the cache and
    /// written again in one write. Failures lose nothing (the file holds
    /// the bytes): they only end the rewriting.
    fn settle(&mut self) {
        let Some((at, mut bytes)) = self.settling.take() else {
            return;
        };
        let fd = self.file.as_raw_fd();
        let flags = sys::SYNC_FILE_RANGE_WAIT_BEFORE
            | sys::SYNC_FILE_RANGE_WRITE
            | sys::SYNC_FILE_RANGE_WAIT_AFTER;
        // SAFETY: plain system calls on an open descriptor.
        let ok = unsafe {
            sys::sync_file_range(fd, at as i64, HUGE as i64, flags) == 0
                && sys::posix_fadvise(fd, at as i64, HUGE as i64, sys::POSIX_FADV_DONTNEED) == 0
        };
        if !ok || self.file.write_all_at(&bytes, at).is_err() {
            self.rewrite = false;
        } else if !self.probed {
            self.probed = true;
            self.rewrite = self.cached_huge(at) == Some(true);
        }
        bytes.clear();
        self.spare = bytes;
    }

    /// Whether the stretch at `at` is cached in a 2 MB page, read through
    /// a map of the file opened again for reading.
    fn cached_huge(&self, at: u64) -> Option<bool> {
        let fd = format!("/proc/self/fd/{}", self.file.as_raw_fd());
        let file = File::open(fd).ok()?;
        // SAFETY: the map is only read, by the probe, while this writer
        // alone writes the file, and not past what it has written.
        let map = unsafe { memmap2::Mmap::map(&file) }.ok()?;
        // A 2 MB page can map only at a 2 MB address.
        if (map.as_ptr() as usize + at as usize) % HUGE != 0 {
            return Some(false);
        }
        in_huge_page(&map, at as usize)
    }
}

impl Write for HugePageFile {
    fn write(&mut self, mut data: &[u8]) -> io::Result<usize> {
        let n = data.len();
        while !data.is_empty() {
            let room = (self.end() - self.at) as usize - self.bytes.len();
            let (now, rest) = data.split_at(room.min(data.len()));
            self.bytes.extend_from_slice(now);
            if now.len() == room {
                self.next_stretch()?;
            }
            data = rest;
        }
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.write_out()
    }
}

impl Drop for HugePageFile {
    fn drop(&mut self) {
        let _ = self.write_out();
        self.settle();
    }
}
