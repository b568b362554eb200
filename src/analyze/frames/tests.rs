//! A plain dump read a piece at a time, through windows and workers'
//! stretches of every size, or mapped in place, reads as the same bytes
//! gzipped, whose frames are cut whole from the stream: the same values bit
//! for bit, the same frames cut short, the same errors.

use super::{frames_as_bits, FrameBits, Reading, Wanted};
use std::path::{Path, PathBuf};

type Frames = Result<Vec<FrameBits>, String>;

fn read(path: &Path, reading: Option<Reading>, required: &[&str], count: bool) -> Frames {
    let wanted = Wanted {
        required,
        optional: &["vx"],
        count_at_or_above: count.then_some(("z", -20.0)),
        reading,
        ..Default::default()
    };
    frames_as_bits(path, &wanted).map_err(|e| e.replace(path.to_str().unwrap(), "FILE"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lmpgran-frames-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A frame of the thesis's columns: `n` atoms at step `step`, with
/// numbers of the forms LAMMPS writes (and an exponent now and then).
fn frame(step: i64, n: usize) -> String {
    let mut t = format!(
        "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 100\n-40 80\nITEM: ATOMS x y z vy vz fy fz v_timecopy id\n"
    );
    for i in 0..n {
        let k = (i as i64 * 7919 + step * 31) % 1000;
        let z = (k as f64 - 300.0) / 7.0;
        let vz = if i % 97 == 5 {
            "-1.25e-05".to_string()
        } else {
            format!("{:.6}", -(k as f64) / 331.0)
        };
        t.push_str(&format!(
            "0.5 {:.5} {z} {:.4} {vz} 0 -9.81 {step} {}\n",
            10.0 + (k as f64) / 17.0,
            (k as f64 - 500.0) / 1000.0,
            i + 1
        ));
    }
    t
}

/// Every reading of `text` agrees with the gzip stream's; that answer.
fn agree(name: &str, text: &[u8]) -> Vec<Frames> {
    let plain = scratch(&format!("{name}.dump"));
    let packed = scratch(&format!("{name}.dump.gz"));
    std::fs::write(&plain, text).unwrap();
    use std::io::Write;
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(text).unwrap();
    std::fs::write(&packed, e.finish().unwrap()).unwrap();
    let mut answers = Vec::new();
    for (required, count) in [
        (&[][..], true),
        (&["y", "z", "vy", "vz"][..], false),
        (&["y", "vz"][..], true),
    ] {
        let streamed = read(&packed, None, required, count);
        assert_eq!(
            read(&plain, None, required, count),
            streamed,
            "the usual reading"
        );
        for chunk in [1, 13, 200, 777, 1 << 20] {
            let r = Reading {
                chunk,
                map: Some(true),
                ..Reading::FAST
            };
            assert_eq!(read(&plain, Some(r), required, count), streamed, "{r:?}");
        }
        for piece in [1, 2, 3, 5, 64, 333, 4096] {
            for window in [1, 7, 100, 5000] {
                for chunk in [1, 13, 200, 777, 1 << 20] {
                    let r = Reading {
                        piece,
                        window,
                        chunk,
                        map: Some(false),
                    };
                    assert_eq!(
                        read(&plain, Some(r), required, count),
                        streamed,
                        "{r:?}, {required:?}, count {count}"
                    );
                }
            }
        }
        answers.push(streamed);
    }
    answers
}

#[test]
fn a_dump_read_in_pieces_of_any_size_reads_as_its_stream() {
    let text: String = [(0, 3), (1000, 0), (2000, 1), (3000, 40), (4000, 7)]
        .iter()
        .map(|&(s, n)| frame(s, n))
        .collect();
    let answers = agree("whole", text.as_bytes());
    // The answer itself: five frames, the steps, the atoms counted below
    // z = -20 and a value read back.
    let counted = answers[0].as_ref().unwrap();
    assert_eq!(
        counted.iter().map(|f| f.0).collect::<Vec<_>>(),
        [0, 1000, 2000, 3000, 4000]
    );
    let below = |step: i64, n: usize| {
        (0..n)
            .filter(|&i| {
                let k = (i as i64 * 7919 + step * 31) % 1000;
                (k as f64 - 300.0) / 7.0 >= -20.0
            })
            .count()
    };
    assert_eq!(counted[3].1, below(3000, 40));
    let stored = answers[1].as_ref().unwrap();
    assert_eq!(stored[3].2[0].len(), 40);
    assert_eq!(f64::from_bits(stored[3].2[3][5]), -1.25e-05);
}

#[test]
fn dumps_cut_short_or_malformed_read_alike_in_pieces() {
    let two = frame(0, 5) + &frame(100, 6);
    let cases: Vec<(&str, String)> = vec![
        ("cut inside a line", two[..two.len() - 9].to_string()),
        ("cut at a line's end", two[..two.rfind("\n3 ").unwrap_or(two.len() - 40) + 1].to_string()),
        ("no last newline", two[..two.len() - 1].to_string()),
        ("cut in the header", two.clone() + "ITEM: TIMESTEP\n200\nITEM: NUMBER OF ATOMS\n"),
        ("a header cut by the next", frame(0, 2) + "ITEM: TIMESTEP\n50\nITEM: NUMBER OF ATOMS\n3\n" + &frame(100, 2)),
        ("lines cut by the next header", frame(0, 2).replace("NUMBER OF ATOMS\n2", "NUMBER OF ATOMS\n9") + &frame(100, 2)),
        ("more lines than atoms", frame(0, 4).replace("NUMBER OF ATOMS\n4", "NUMBER OF ATOMS\n2") + &frame(100, 2)),
        ("blank lines first", "\n \n\t\n".to_string() + &two),
        ("not a dump", "hello\n".to_string() + &two),
        ("no header at all", "1 2 3\n4 5 6\n".to_string()),
        ("other columns", frame(0, 2) + &frame(100, 2).replace("v_timecopy id", "v_timecopy id2")),
        ("a bad number", frame(0, 3) + &frame(100, 3).replacen("0.5 ", "0.5x ", 2)),
        ("a short line", frame(0, 3) + "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 1\nITEM: ATOMS x y z vy vz fy fz v_timecopy id\n1 2 3\n1 2 3 4 5 6 7 8 9\n"),
        ("carriage returns", two.replace('\n', "\r\n")),
    ];
    let mut seen = std::collections::BTreeSet::new();
    for (what, text) in &cases {
        let answers = agree("cut", text.as_bytes());
        // The cases reach different outcomes: the readings do not agree by
        // all failing alike.
        seen.insert(format!("{:?}", answers[1].as_ref().map(|f| f.len())));
        eprintln!("{what}: {:?}", answers[1].as_ref().map(|f| f.len()));
    }
    assert!(seen.len() >= 4, "{seen:?}");
}

/// The steps of the frames of a `len`-byte dump read by one worker taking
/// each of its stretches of `chunk` bytes in turn (as when the other
/// worker is busy), storing y and z; `after` looks at the window after
/// each stretch.
fn steps_read_by_one_worker(
    win: &mut super::Window,
    len: usize,
    chunk: usize,
    mut after: impl FnMut(&super::Window),
) -> Vec<i64> {
    let wanted = Wanted {
        required: &["y", "z"],
        ..Default::default()
    };
    let names: Vec<&str> = "x y z vy vz fy fz v_timecopy id".split(' ').collect();
    let plan = super::Plan::new(&names, &wanted, "FILE", "test").unwrap();
    let mut frame = super::Frame::default();
    let mut steps = Vec::new();
    for c in 0..len.div_ceil(chunk) {
        let (a, b) = (c * chunk, ((c + 1) * chunk).min(len));
        win.begin(a);
        for r in super::walk(win, (a, b), c == 0, &plan, &mut frame, &|f| f.step) {
            steps.push(r.unwrap().unwrap());
        }
        after(win);
    }
    steps
}

#[test]
fn a_worker_s_window_stays_near_the_longest_frame_from_stretch_to_stretch() {
    // One worker taking every stretch in turn, as when the other is busy:
    // its window must keep moving to the frame it begins, not grow.
    let text: String = (0..40).map(|k| frame(k * 100, 50)).collect();
    let path = scratch("window.dump");
    std::fs::write(&path, &text).unwrap();
    let file = std::fs::File::open(&path).unwrap();
    let size = text.len();
    let reading = Reading {
        piece: 256,
        window: 64,
        chunk: 1000,
        map: Some(false),
    };
    let mut win = super::Window::new(&file, "FILE", size, &reading);
    let steps = steps_read_by_one_worker(&mut win, size, reading.chunk, |_| {});
    assert_eq!(steps, (0..40).map(|k| k * 100).collect::<Vec<i64>>());
    let longest = text.len() / 40 + 64;
    assert!(
        win.room() <= (longest + 2 * reading.piece).next_power_of_two(),
        "the window grew to {} bytes for frames of {}",
        win.room(),
        text.len() / 40
    );
}

/// `text` written to a scratch dump, mapped.
fn mapped_dump(name: &str, text: &str) -> memmap2::Mmap {
    let path = scratch(name);
    std::fs::write(&path, text).unwrap();
    let file = std::fs::File::open(&path).unwrap();
    // SAFETY: the file is this test's own and is not changed.
    unsafe { memmap2::Mmap::map(&file) }.unwrap()
}

/// A worker reading a mapped dump in stretches of one byte lets the pages
/// behind it go once per 2 MB, not once per stretch: an madvise call a
/// byte makes the fuzz harness's readings of a 58 KB dump take seconds on
/// a loaded machine (over its 10 s limit once).
#[test]
fn a_worker_lets_mapped_pages_go_once_whatever_its_stretches() {
    let text: String = (0..20).map(|k| frame(k * 100, 40)).collect();
    let map = mapped_dump("let_go.dump", &text);
    let mut win = super::Window::mapped(&map, "FILE");
    let steps = steps_read_by_one_worker(&mut win, text.len(), 1, |_| {});
    assert_eq!(steps, (0..20).map(|k| k * 100).collect::<Vec<i64>>());
    let super::Source::Mapped(pages) = &win.source else {
        unreachable!()
    };
    assert!(
        pages.let_go <= 2,
        "{} madvise calls for a {}-byte dump",
        pages.let_go,
        text.len()
    );
}

/// The Rss of the mapping that holds `addr`, in kB (/proc/self/smaps).
fn mapped_kb(addr: usize) -> u64 {
    let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
    let mut inside = false;
    for l in smaps.lines() {
        let range = l.split_whitespace().next().unwrap_or("");
        if let Some((lo, hi)) = range.split_once('-') {
            if let (Ok(lo), Ok(hi)) = (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16))
            {
                inside = (lo..hi).contains(&addr);
                continue;
            }
        }
        if inside && l.starts_with("Rss:") {
            return l.split_whitespace().nth(1).unwrap().parse().unwrap();
        }
    }
    panic!("no mapping holds {addr:#x}")
}

/// One worker reading a mapped dump stretch after stretch (as when it is
/// the only one) holds a few MB of the map at any time, and none after.
#[test]
fn a_worker_reading_stretch_after_stretch_holds_a_few_mb_of_the_map() {
    const MB: usize = 1 << 20;
    let text: String = (0..40).map(|k| frame(k * 100, 20000)).collect();
    let map = mapped_dump("stretches.dump", &text);
    let base = map.as_ptr() as usize;
    let mut most = 0;
    let mut win = super::Window::mapped(&map, "FILE");
    let steps = steps_read_by_one_worker(&mut win, text.len(), 3 * MB, |_| {
        most = most.max(mapped_kb(base));
    });
    drop(win);
    assert_eq!(steps, (0..40).map(|k| k * 100).collect::<Vec<i64>>());
    // 4 MB let go at a time, a frame (1 MB) and the 2 MB pages around.
    assert!(
        most <= 12 * 1024,
        "{most} kB of a {} MB map",
        text.len() / MB
    );
    assert_eq!(mapped_kb(base), 0, "pages left mapped after the reading");
}
