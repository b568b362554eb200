//! A dump written by lmpgran is cached in 2 MB pages, even flushed after
//! every frame (src/page_cache.rs). Alone in its test binary: the probe
//! reads the process's count of files mapped in 2 MB pages.

use lmpgran::page_cache::{in_huge_page, HugePageFile, HUGE};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Dump-like text: numbered lines, so that a misplaced byte shows.
fn text(len: usize) -> Vec<u8> {
    let mut t = Vec::with_capacity(len + 64);
    let mut k = 0u64;
    while t.len() < len {
        t.extend_from_slice(format!("{k} {} {}\n", k * 7 % 1000, k % 13).as_bytes());
        k += 1;
    }
    t.truncate(len);
    t
}

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(name)
}

/// How many of the file's whole 2 MB stretches are cached in 2 MB pages.
fn huge_stretches(p: &Path) -> usize {
    let f = std::fs::File::open(p).unwrap();
    // SAFETY: only read, and nothing else writes the file now.
    let map = unsafe { memmap2::Mmap::map(&f) }.unwrap();
    assert_eq!(map.as_ptr() as usize % HUGE, 0, "map not at a 2 MB address");
    (0..map.len() / HUGE)
        .filter(|k| in_huge_page(&map, k * HUGE).expect("smaps_rollup reports FilePmdMapped"))
        .count()
}

/// Writes `t` in frames of `frame` bytes, each flushed, from `start` on
/// (after `start` bytes already in the file, written plainly).
fn write_flushed(p: &Path, t: &[u8], frame: usize, start: usize, huge_pages: bool) {
    std::fs::write(p, &t[..start]).unwrap();
    let open = std::fs::OpenOptions::new()
        .write(true)
        .append(!huge_pages)
        .open(p);
    let f = open.unwrap();
    let mut w: Box<dyn Write> = if huge_pages {
        Box::new(HugePageFile::new(f, start as u64))
    } else {
        Box::new(std::io::BufWriter::new(f))
    };
    let mut body = &t[start..];
    while !body.is_empty() {
        let (now, rest) = body.split_at(frame.min(body.len()));
        // In two writes, as a frame's header and lines are.
        let (head, lines) = now.split_at(now.len().min(75));
        w.write_all(head).unwrap();
        w.write_all(lines).unwrap();
        w.flush().unwrap();
        body = rest;
    }
    drop(w);
    assert_eq!(
        std::fs::read(p).unwrap(),
        t,
        "{} differs from what was written",
        p.display()
    );
}

#[test]
fn a_dump_flushed_every_frame_is_cached_in_2_mb_pages() {
    let t = text(5 * HUGE + 300_001);
    // Control: each 2 MB written at once. If the kernel does not cache
    // even that in 2 MB pages, nothing here can be checked.
    let control = path("page-cache-control.txt");
    let f = std::fs::File::create(&control).unwrap();
    for (k, piece) in t.chunks(HUGE).enumerate() {
        std::os::unix::fs::FileExt::write_all_at(&f, piece, (k * HUGE) as u64).unwrap();
    }
    drop(f);
    if huge_stretches(&control) < 4 {
        eprintln!(
            "\n!!! NOT CHECKED: this file system or kernel does not cache a file written 2 MB at \
             a time in 2 MB pages (FilePmdMapped stays 0): a dump's page cache cannot be \
             put in 2 MB pages here. Only the bytes written are checked. !!!\n"
        );
    }
    let control_huge = huge_stretches(&control) >= 4;

    // Frames of 1.35 MB (A.1's), each flushed: plainly, small pages.
    let plain = path("page-cache-plain.txt");
    write_flushed(&plain, &t, 1_350_000, 0, false);
    let plain_huge = huge_stretches(&plain);
    // The same through HugePageFile: every whole stretch in 2 MB pages.
    let dump = path("page-cache-dump.txt");
    write_flushed(&dump, &t, 1_350_000, 0, true);
    let dump_huge = huge_stretches(&dump);
    // Frames smaller than a page and larger than a stretch, and a file
    // gone on from 1 MB and a bit (a resumed dump): the bytes are right,
    // and every whole stretch after the first in 2 MB pages.
    let small = path("page-cache-small.txt");
    write_flushed(&small, &t, 3001, 0, true);
    let large = path("page-cache-large.txt");
    write_flushed(&large, &t, 5 * HUGE / 2 + 17, 0, true);
    let resumed = path("page-cache-resumed.txt");
    write_flushed(&resumed, &t, 1_350_000, HUGE / 2 + 12_345, true);
    if control_huge {
        assert!(
            plain_huge <= 1,
            "flushed frames cached in 2 MB pages: {plain_huge} of 5"
        );
        assert_eq!(dump_huge, 5, "stretches in 2 MB pages, of 5");
        assert_eq!(
            huge_stretches(&small),
            5,
            "small frames: stretches in 2 MB pages, of 5"
        );
        assert!(
            huge_stretches(&large) >= 4,
            "large frames: stretches in 2 MB pages, of 5"
        );
        assert_eq!(
            huge_stretches(&resumed),
            4,
            "resumed: stretches in 2 MB pages, of 4 after the first"
        );
    }
    for p in [control, plain, dump, small, large, resumed] {
        std::fs::remove_file(p).unwrap();
    }
}
