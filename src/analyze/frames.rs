//! Streaming dump reader: frames of a LAMMPS text dump (plain or gzip) are
//! cut from the byte stream by one reading thread and parsed in parallel,
//! a block of frames at a time, so memory holds only a few blocks however
//! long the dump is. Each frame is reduced by the caller to a small result
//! (a count, a histogram) as soon as it is parsed; results come back in
//! file order, so they do not depend on the number of threads.

use rayon::prelude::*;
use std::io::Read;
use std::path::Path;
use std::sync::mpsc;

/// One parsed frame: the requested columns only, in the order asked.
pub struct Frame {
    pub step: i64,
    /// Index of the frame in the dump, from 0.
    pub index: usize,
    pub bounds: [[f64; 2]; 3],
    /// `cols[k][i]`: requested column `k` of atom `i`.
    pub cols: Vec<Vec<f64>>,
}

impl Frame {
    pub fn natoms(&self) -> usize {
        self.cols.first().map_or(0, |c| c.len())
    }
}

/// Columns a subcommand needs; `optional` ones come back empty when absent.
pub struct Wanted<'a> {
    pub required: &'a [&'a str],
    pub optional: &'a [&'a str],
}

/// Bytes handed to the parsers at once: enough frames to keep every thread
/// busy, few enough that the pipeline stays at a few tens of MB.
const BLOCK_BYTES: usize = 8 << 20;
const HEADER: &[u8] = b"ITEM: TIMESTEP";

struct Block {
    text: Vec<u8>,
    /// Start offsets of the frames in `text` (each frame runs to the next).
    starts: Vec<usize>,
    first_index: usize,
}

fn open(path: &Path) -> Result<Box<dyn Read + Send>, String> {
    let mut f = std::fs::File::open(path)
        .map_err(|e| format!("cannot open dump {}: {e}", path.display()))?;
    let mut magic = [0u8; 2];
    let n = f
        .read(&mut magic)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    use std::io::Seek;
    f.seek(std::io::SeekFrom::Start(0))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if n == 2 && magic == [0x1f, 0x8b] {
        Ok(Box::new(flate2::read::MultiGzDecoder::new(
            std::io::BufReader::with_capacity(1 << 20, f),
        )))
    } else {
        Ok(Box::new(f))
    }
}

/// Reads `src` and sends blocks of whole frames.
fn cut_blocks(
    mut src: Box<dyn Read + Send>,
    tx: mpsc::SyncSender<Result<Block, String>>,
    name: String,
) {
    let finder = memchr::memmem::Finder::new(HEADER);
    let mut buf: Vec<u8> = Vec::with_capacity(BLOCK_BYTES + (4 << 20));
    let mut index = 0usize;
    let mut eof = false;
    while !eof || !buf.is_empty() {
        // Fill to the block size (or the end of the stream).
        while !eof && buf.len() < BLOCK_BYTES {
            let old = buf.len();
            buf.resize(old + (4 << 20), 0);
            match src.read(&mut buf[old..]) {
                Ok(0) => {
                    buf.truncate(old);
                    eof = true;
                }
                Ok(n) => buf.truncate(old + n),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => buf.truncate(old),
                Err(e) => {
                    let _ = tx.send(Err(format!("{name}: {e}")));
                    return;
                }
            }
        }
        let starts: Vec<usize> = finder.find_iter(&buf).collect();
        if starts.is_empty() {
            if !buf.iter().all(|b| b.is_ascii_whitespace()) {
                let _ = tx.send(Err(format!(
                    "{name}: not a LAMMPS text dump (no ITEM: TIMESTEP)"
                )));
            }
            return;
        }
        if index == 0 && !buf[..starts[0]].iter().all(|b| b.is_ascii_whitespace()) {
            let _ = tx.send(Err(format!(
                "{name}: not a LAMMPS text dump (it does not begin with ITEM: TIMESTEP)"
            )));
            return;
        }
        // Keep the last (possibly partial) frame unless the stream ended;
        // a single frame larger than the block grows the buffer.
        let (cut, starts) = if eof {
            (buf.len(), starts)
        } else if starts.len() == 1 {
            // One frame bigger than the block: read on.
            let more = buf.len() + BLOCK_BYTES;
            let old = buf.len();
            buf.resize(more, 0);
            match src.read(&mut buf[old..]) {
                Ok(0) => {
                    buf.truncate(old);
                    eof = true;
                }
                Ok(n) => buf.truncate(old + n),
                Err(e) => {
                    buf.truncate(old);
                    let _ = tx.send(Err(format!("{name}: {e}")));
                    return;
                }
            }
            continue;
        } else {
            let last = starts[starts.len() - 1];
            (last, starts[..starts.len() - 1].to_vec())
        };
        let rest = buf.split_off(cut);
        let n = starts.len();
        let block = Block {
            text: std::mem::replace(&mut buf, rest),
            starts,
            first_index: index,
        };
        index += n;
        if tx.send(Ok(block)).is_err() {
            return;
        }
        if buf.capacity() < BLOCK_BYTES {
            buf.reserve(BLOCK_BYTES + (4 << 20) - buf.len());
        }
    }
}

/// Column layout of a dump, from its first `ITEM: ATOMS` line.
struct Layout {
    /// Per dump column: the slot in `Frame::cols`, if wanted.
    slot: Vec<Option<usize>>,
    /// Parse no further than this column on a line.
    last: usize,
    present: Vec<bool>,
}

fn layout(names: &[&str], wanted: &Wanted, file: &str, what: &str) -> Result<Layout, String> {
    let all: Vec<&str> = wanted
        .required
        .iter()
        .chain(wanted.optional)
        .copied()
        .collect();
    let mut slot = vec![None; names.len()];
    let mut present = vec![false; all.len()];
    for (k, w) in all.iter().enumerate() {
        if let Some(j) = names.iter().position(|n| n == w) {
            slot[j] = Some(k);
            present[k] = true;
        } else if k < wanted.required.len() {
            return Err(format!(
                "{file}: analyze {what} needs the dump column `{w}`, which this dump does not have (its columns: {})",
                names.join(" ")
            ));
        }
    }
    let last = slot.iter().rposition(|s| s.is_some()).unwrap_or(0);
    Ok(Layout {
        slot,
        last,
        present,
    })
}

fn line_end(text: &[u8], from: usize) -> usize {
    memchr::memchr(b'\n', &text[from..]).map_or(text.len(), |p| from + p)
}

fn next_line<'t>(text: &'t [u8], pos: &mut usize) -> Option<&'t [u8]> {
    if *pos >= text.len() {
        return None;
    }
    let e = line_end(text, *pos);
    let l = &text[*pos..e];
    *pos = (e + 1).min(text.len() + 1);
    Some(l)
}

enum Parsed {
    Frame(Frame),
    /// The dump ends inside this frame (it is still being written).
    Truncated,
}

fn parse_frame(
    text: &[u8],
    index: usize,
    wanted: &Wanted,
    file: &str,
    what: &str,
    header: &std::sync::OnceLock<Vec<String>>,
) -> Result<Parsed, String> {
    let bad = |m: &str| format!("{file}: frame {index}: {m}");
    let mut pos = 0usize;
    next_line(text, &mut pos); // ITEM: TIMESTEP
    let step_line = next_line(text, &mut pos).ok_or_else(|| bad("truncated"))?;
    let step: i64 = match std::str::from_utf8(step_line)
        .ok()
        .and_then(|s| s.trim().parse().ok())
    {
        Some(s) => s,
        None if pos >= text.len() => return Ok(Parsed::Truncated),
        None => return Err(bad("bad step")),
    };
    let mut natoms: Option<usize> = None;
    let mut bounds = [[0.0; 2]; 3];
    let names: Vec<&str>;
    loop {
        let Some(l) = next_line(text, &mut pos) else {
            return Ok(Parsed::Truncated);
        };
        let l = std::str::from_utf8(l)
            .map_err(|_| bad("not text"))?
            .trim_end();
        if l.starts_with("ITEM: NUMBER OF ATOMS") {
            let Some(v) = next_line(text, &mut pos) else {
                return Ok(Parsed::Truncated);
            };
            natoms = std::str::from_utf8(v)
                .ok()
                .and_then(|s| s.trim().parse().ok());
            if natoms.is_none() {
                return Err(bad("bad NUMBER OF ATOMS"));
            }
        } else if l.starts_with("ITEM: BOX BOUNDS") {
            for b in bounds.iter_mut() {
                let Some(v) = next_line(text, &mut pos) else {
                    return Ok(Parsed::Truncated);
                };
                let s = std::str::from_utf8(v).map_err(|_| bad("not text"))?;
                let mut w = s.split_whitespace().map(|x| x.parse::<f64>());
                match (w.next(), w.next()) {
                    (Some(Ok(lo)), Some(Ok(hi))) => *b = [lo, hi],
                    _ => return Err(bad("bad BOX BOUNDS")),
                }
            }
        } else if let Some(rest) = l.strip_prefix("ITEM: ATOMS") {
            names = rest.split_whitespace().collect();
            break;
        } else if l.starts_with("ITEM:") {
            // ITEM: TIME, ITEM: UNITS and the like: one value line.
            next_line(text, &mut pos);
        } else if !l.trim().is_empty() {
            return Err(bad(&format!("unexpected line '{l}'")));
        }
    }
    let n = natoms.ok_or_else(|| bad("no NUMBER OF ATOMS"))?;
    let owned: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    let first = header.get_or_init(|| owned.clone());
    if *first != owned {
        return Err(bad(&format!(
            "its columns ({}) differ from the first frame's ({})",
            owned.join(" "),
            first.join(" ")
        )));
    }
    let lay = layout(&names, wanted, file, what)?;
    let mut cols: Vec<Vec<f64>> = lay
        .present
        .iter()
        .map(|&p| if p { Vec::with_capacity(n) } else { Vec::new() })
        .collect();
    for _ in 0..n {
        if pos >= text.len() {
            return Ok(Parsed::Truncated);
        }
        let mut p = pos;
        let end = line_end(text, p);
        let line = &text[..end];
        for j in 0..=lay.last {
            while p < end && (line[p] == b' ' || line[p] == b'\t') {
                p += 1;
            }
            if p >= end {
                return if end == text.len() {
                    Ok(Parsed::Truncated)
                } else {
                    Err(bad("a short atom line"))
                };
            }
            match lay.slot[j] {
                Some(k) => {
                    let (v, used) =
                        fast_float2::parse_partial::<f64, _>(&line[p..end]).map_err(|_| {
                            bad(&format!(
                                "column `{}` holds '{}', not a number",
                                names[j],
                                String::from_utf8_lossy(&line[p..end])
                                    .split_whitespace()
                                    .next()
                                    .unwrap_or("")
                            ))
                        })?;
                    cols[k].push(v);
                    p += used;
                }
                None => {
                    while p < end && line[p] != b' ' && line[p] != b'\t' {
                        p += 1;
                    }
                }
            }
        }
        if end >= text.len() && n > 0 {
            // The last atom line has no newline: the file may be cut here.
            if !text.ends_with(b"\n") {
                return Ok(Parsed::Truncated);
            }
        }
        pos = end + 1;
    }
    Ok(Parsed::Frame(Frame {
        step,
        index,
        bounds,
        cols,
    }))
}

/// Every frame of `path`, reduced by `f` (in parallel) and handed to `sink`
/// in file order. Columns are checked on the first frame. A last frame cut
/// short (a dump still being written) is left out with a warning.
pub fn for_each_frame<R, F, S>(
    path: &Path,
    what: &str,
    wanted: &Wanted,
    f: F,
    mut sink: S,
) -> Result<usize, String>
where
    R: Send,
    F: Fn(&Frame) -> R + Sync,
    S: FnMut(R),
{
    for_each_frame_while(path, what, wanted, f, |r| {
        sink(r);
        true
    })
}

/// [`for_each_frame`] that stops reading once `sink` returns false.
pub fn for_each_frame_while<R, F, S>(
    path: &Path,
    what: &str,
    wanted: &Wanted,
    f: F,
    mut sink: S,
) -> Result<usize, String>
where
    R: Send,
    F: Fn(&Frame) -> R + Sync,
    S: FnMut(R) -> bool,
{
    let file = path.display().to_string();
    let src = open(path)?;
    let (tx, rx) = mpsc::sync_channel::<Result<Block, String>>(1);
    let name = file.clone();
    let reader = std::thread::spawn(move || cut_blocks(src, tx, name));
    let header = std::sync::OnceLock::new();
    let mut count = 0usize;
    let mut result = Ok(());
    let mut truncated = false;
    let mut stopped = false;
    for block in rx.iter() {
        let block = match block {
            Ok(b) => b,
            Err(e) => {
                result = Err(e);
                break;
            }
        };
        let ends: Vec<usize> = block
            .starts
            .iter()
            .skip(1)
            .copied()
            .chain([block.text.len()])
            .collect();
        let parsed: Vec<Result<Option<R>, String>> = block
            .starts
            .par_iter()
            .zip(ends.par_iter())
            .enumerate()
            .map(|(i, (&s, &e))| {
                match parse_frame(
                    &block.text[s..e],
                    block.first_index + i,
                    wanted,
                    &file,
                    what,
                    &header,
                )? {
                    Parsed::Frame(fr) => Ok(Some(f(&fr))),
                    Parsed::Truncated => Ok(None),
                }
            })
            .collect();
        let nframes = parsed.len();
        for (i, p) in parsed.into_iter().enumerate() {
            match p {
                Ok(Some(r)) => {
                    count += 1;
                    if !sink(r) {
                        stopped = true;
                        break;
                    }
                }
                Ok(None) => {
                    truncated = true;
                    if i + 1 != nframes {
                        result = Err(format!(
                            "{file}: frame {} is cut short",
                            block.first_index + i
                        ));
                    }
                }
                Err(e) => {
                    result = Err(e);
                }
            }
            if result.is_err() {
                break;
            }
        }
        if result.is_err() || stopped {
            break;
        }
    }
    // The reader stops at its next send.
    drop(rx);
    let _ = reader.join();
    result?;
    if truncated {
        eprintln!("WARNING: {file}: the last frame is cut short (is the dump still being written?); it is left out");
    }
    if count == 0 {
        return Err(format!("{file}: no complete frame"));
    }
    Ok(count)
}
