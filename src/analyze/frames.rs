//! Streaming dump reader. A plain dump is walked by worker threads, each
//! taking stretches of the file in turn and reading them a piece at a time
//! into a window of its own; a gzip dump or a pipe is cut into blocks of
//! whole frames by one reading thread, whose frames are parsed in parallel.
//! Either way memory holds a few frames however long the dump is. Each frame
//! is reduced by the caller to a small result (a count, a histogram) as soon
//! as it is parsed; results come back in file order, so they do not depend
//! on the number of threads.

use super::scan;
use rayon::prelude::*;
use std::io::Read;
use std::path::Path;
use std::sync::mpsc;

/// One parsed frame: the requested columns only, in the order asked.
#[derive(Default)]
pub struct Frame {
    pub step: i64,
    pub bounds: [[f64; 2]; 3],
    /// `cols[k][i]`: requested column `k` of atom `i`.
    pub cols: Vec<Vec<f64>>,
    /// Atoms whose `Wanted::count_at_or_above` column is at or above its
    /// threshold.
    pub count: usize,
}

impl Frame {
    pub fn natoms(&self) -> usize {
        self.cols.first().map_or(0, |c| c.len())
    }
}

/// Columns a subcommand needs; `optional` ones come back empty when absent.
#[derive(Default)]
pub struct Wanted<'a> {
    pub required: &'a [&'a str],
    pub optional: &'a [&'a str],
    /// A (required) column that is only counted, not kept: `Frame::count`.
    pub count_at_or_above: Option<(&'a str, f64)>,
    /// The line kernel (default: the fastest this machine runs; the fuzz
    /// harness reads each dump with both and compares).
    pub kernel: Option<scan::Kernel>,
    /// How a plain dump is read (default: [`Reading::FAST`]; tests and the
    /// fuzz harness read with tiny pieces, so that the pieces' and the
    /// workers' boundaries fall everywhere in a frame).
    pub reading: Option<Reading>,
}

/// How a plain dump is read, in bytes: each read, a worker's window at
/// first, the stretch of the file each worker takes at a time.
#[derive(Clone, Copy, Debug)]
pub struct Reading {
    pub piece: usize,
    pub window: usize,
    pub chunk: usize,
    /// Map the dump in place rather than read it (None: when its page
    /// cache is in 2 MB pages).
    pub map: Option<bool>,
}

impl Reading {
    /// Pieces of 512 KB are read while still in the core's 1 MB L2 cache
    /// (64 KB to 1 MB were timed alike on `waves`, 4 % apart); the window
    /// starts at one and a half of the A.1 dump's 1.35 MB frames and grows
    /// to hold the longest frame with room to spare.
    pub const FAST: Reading = Reading {
        piece: 512 << 10,
        window: 2 << 20,
        chunk: 32 << 20,
        map: None,
    };
}

/// Bytes handed to the parsers at once: enough frames to keep every thread
/// busy, few enough that the pipeline stays at a few tens of MB.
const BLOCK_BYTES: usize = 8 << 20;
const HEADER: &[u8] = b"ITEM: TIMESTEP";

struct Block {
    text: Vec<u8>,
    /// Start offsets of the frames in `text` (each frame runs to the next).
    starts: Vec<usize>,
}

/// The dump's bytes, gunzipped when it is gzip; a pipe (`/dev/stdin`,
/// `<(zcat ...)`) is read once from its start, so its first bytes are
/// looked at without a seek.
fn open(path: &Path) -> Result<Box<dyn Read + Send>, String> {
    let mut f = std::fs::File::open(path)
        .map_err(|e| format!("cannot open dump {}: {e}", path.display()))?;
    let mut magic = Vec::with_capacity(2);
    (&mut f)
        .take(2)
        .read_to_end(&mut magic)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let gzip = magic == [0x1f, 0x8b];
    let src = std::io::Cursor::new(magic).chain(f);
    if gzip {
        Ok(Box::new(flate2::read::MultiGzDecoder::new(
            std::io::BufReader::with_capacity(1 << 20, src),
        )))
    } else {
        Ok(Box::new(src))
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
        // Frames begin at line starts (the first may follow whitespace).
        let starts: Vec<usize> = finder
            .find_iter(&buf)
            .filter(|&p| {
                p == 0
                    || buf[p - 1] == b'\n'
                    || (index == 0 && buf[..p].iter().all(|b| b.is_ascii_whitespace()))
            })
            .collect();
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

/// What the frames of one dump are read for: the first frame's columns
/// (every frame must have them) and what to do with each.
struct Plan {
    names: Vec<String>,
    fields: Vec<scan::Field>,
    /// Per requested column (required, then optional): is it in the dump?
    present: Vec<bool>,
    threshold: f64,
    kernel: scan::Kernel,
}

impl Plan {
    fn new(names: &[&str], wanted: &Wanted, file: &str, what: &str) -> Result<Plan, String> {
        let all: Vec<&str> = wanted
            .required
            .iter()
            .chain(wanted.optional)
            .copied()
            .collect();
        let missing = |w: &str| {
            format!(
                "{file}: analyze {what} needs the dump column `{w}`, which this dump does not have (its columns: {})",
                names.join(" ")
            )
        };
        let mut fields = vec![scan::Field::Skip; names.len()];
        let mut present = vec![false; all.len()];
        for (k, w) in all.iter().enumerate() {
            if let Some(j) = names.iter().position(|n| n == w) {
                fields[j] = scan::Field::Value(k);
                present[k] = true;
            } else if k < wanted.required.len() {
                return Err(missing(w));
            }
        }
        let mut threshold = 0.0;
        if let Some((w, t)) = wanted.count_at_or_above {
            let j = names
                .iter()
                .position(|n| *n == w)
                .ok_or_else(|| missing(w))?;
            if fields[j] != scan::Field::Skip {
                return Err(format!("analyze {what}: `{w}` is both read and counted"));
            }
            fields[j] = scan::Field::CountAtOrAbove;
            threshold = t;
        }
        let last = fields
            .iter()
            .rposition(|f| *f != scan::Field::Skip)
            .map_or(0, |j| j + 1);
        fields.truncate(last);
        Ok(Plan {
            names: names.iter().map(|s| s.to_string()).collect(),
            fields,
            present,
            threshold,
            kernel: wanted.kernel.unwrap_or_else(scan::Kernel::best),
        })
    }
}

fn next_line<'t>(text: &'t [u8], pos: &mut usize) -> Option<&'t [u8]> {
    if *pos >= text.len() {
        return None;
    }
    let e = memchr::memchr(b'\n', &text[*pos..]).map_or(text.len(), |p| *pos + p);
    let l = &text[*pos..e];
    *pos = (e + 1).min(text.len() + 1);
    Some(l)
}

/// A frame's header, up to its first atom line.
struct Head<'t> {
    step: i64,
    natoms: usize,
    bounds: [[f64; 2]; 3],
    names: Vec<&'t str>,
    atoms_at: usize,
}

/// Whether a frame's text ends at `pos`: the end of the text, or the next
/// frame's header (at a line start: `pos` is one).
fn frame_ends(text: &[u8], pos: usize) -> bool {
    pos >= text.len() || text[pos..].starts_with(HEADER)
}

/// The next line of a frame's header, None where the frame's text ends.
fn head_line<'t>(text: &'t [u8], pos: &mut usize) -> Option<&'t [u8]> {
    if frame_ends(text, *pos) {
        return None;
    }
    next_line(text, pos)
}

/// The header of the frame at `pos`; None when the frame's text ends
/// inside it (the text's end or the next frame's header: a mapped dump
/// and a stream cut at headers read alike). Errors are the message alone
/// (the caller names the file and frame).
fn read_head(text: &[u8], mut pos: usize) -> Result<Option<Head<'_>>, String> {
    next_line(text, &mut pos); // ITEM: TIMESTEP
    let Some(step_line) = head_line(text, &mut pos) else {
        return Ok(None);
    };
    let step: i64 = match std::str::from_utf8(step_line)
        .ok()
        .and_then(|s| s.trim().parse().ok())
    {
        Some(s) => s,
        None if frame_ends(text, pos) => return Ok(None),
        None => return Err("bad step".into()),
    };
    let mut natoms: Option<usize> = None;
    let mut bounds = [[0.0; 2]; 3];
    loop {
        let Some(l) = head_line(text, &mut pos) else {
            return Ok(None);
        };
        let l = std::str::from_utf8(l)
            .map_err(|_| "not text".to_string())?
            .trim_end();
        if l.starts_with("ITEM: NUMBER OF ATOMS") {
            let Some(v) = head_line(text, &mut pos) else {
                return Ok(None);
            };
            natoms = std::str::from_utf8(v)
                .ok()
                .and_then(|s| s.trim().parse().ok());
            if natoms.is_none() {
                return Err("bad NUMBER OF ATOMS".into());
            }
        } else if l.starts_with("ITEM: BOX BOUNDS") {
            for b in bounds.iter_mut() {
                let Some(v) = head_line(text, &mut pos) else {
                    return Ok(None);
                };
                let s = std::str::from_utf8(v).map_err(|_| "not text".to_string())?;
                let mut w = s.split_whitespace().map(|x| x.parse::<f64>());
                match (w.next(), w.next()) {
                    (Some(Ok(lo)), Some(Ok(hi))) => *b = [lo, hi],
                    _ => return Err("bad BOX BOUNDS".into()),
                }
            }
        } else if let Some(rest) = l.strip_prefix("ITEM: ATOMS") {
            let natoms = natoms.ok_or_else(|| "no NUMBER OF ATOMS".to_string())?;
            return Ok(Some(Head {
                step,
                natoms,
                bounds,
                names: rest.split_whitespace().collect(),
                atoms_at: pos,
            }));
        } else if l.starts_with("ITEM:") {
            // ITEM: TIME, ITEM: UNITS and the like: one value line.
            head_line(text, &mut pos);
        } else if !l.trim().is_empty() {
            return Err(format!("unexpected line '{l}'"));
        }
    }
}

/// Readies `frame` for the atoms of the frame whose header is `head`
/// (its buffers reused): no more than `room` atom lines can follow.
fn begin_frame(head: &Head, plan: &Plan, frame: &mut Frame, room: usize) -> Result<(), String> {
    if head.names.len() != plan.names.len()
        || head.names.iter().zip(&plan.names).any(|(a, b)| a != b)
    {
        return Err(format!(
            "its columns ({}) differ from the first frame's ({})",
            head.names.join(" "),
            plan.names.join(" ")
        ));
    }
    frame.step = head.step;
    frame.bounds = head.bounds;
    frame.count = 0;
    frame.cols.resize_with(plan.present.len(), Vec::new);
    for (c, &p) in frame.cols.iter_mut().zip(&plan.present) {
        c.clear();
        if p {
            // (Beyond 4M atoms the columns grow as they fill: a header
            // claiming more atoms than it has reserves no more than that.)
            c.reserve(head.natoms.min(room).min(1 << 22));
        }
    }
    Ok(())
}

impl Plan {
    fn lines(&self) -> scan::LinePlan<'_> {
        scan::LinePlan {
            fields: &self.fields,
            threshold: self.threshold,
            names: &self.names,
        }
    }
}

/// Atom lines after `at`: an atom line takes at least 2 bytes.
fn room(bytes: usize, at: usize) -> usize {
    bytes.saturating_sub(at) / 2 + 1
}

/// Reads the frame at `pos` into `frame` (its buffers reused); the offset
/// where its text ends, or None when the text ends inside it.
fn read_frame(
    text: &[u8],
    pos: usize,
    plan: &Plan,
    frame: &mut Frame,
) -> Result<Option<usize>, String> {
    let Some(head) = read_head(text, pos)? else {
        return Ok(None);
    };
    begin_frame(&head, plan, frame, room(text.len(), head.atoms_at))?;
    let mut out = scan::Out {
        cols: &mut frame.cols,
        count: 0,
    };
    let r = scan::atom_lines(
        plan.kernel,
        text,
        head.atoms_at,
        head.natoms,
        &plan.lines(),
        &mut out,
    )?;
    frame.count = out.count;
    Ok(match r {
        scan::Lines::Done(end) => Some(end),
        scan::Lines::TextEnds { .. } | scan::Lines::Truncated => None,
    })
}

/// The first frame header at a line start at or after `from`, else the
/// text's length.
fn next_header(text: &[u8], from: usize) -> usize {
    if from >= text.len() {
        return text.len();
    }
    if text[from..].starts_with(HEADER) && (from == 0 || text[from - 1] == b'\n') {
        return from;
    }
    let at = from.saturating_sub(1);
    memchr::memmem::find(&text[at..], b"\nITEM: TIMESTEP").map_or(text.len(), |p| at + p + 1)
}

/// A worker's window on a plain dump: the file's bytes [off, off + len).
/// Read (`Source::Read`), they come into a buffer the worker keeps a piece
/// at a time, just before the line reader needs them, so that they are
/// read while still in the core's cache: for a page cache in 4 KB pages
/// this costs less than mapping it (whose page faults and unmapping took a
/// quarter of `waves`' time), and a window filled 16 MB at a time was
/// slower still, out of cache. The text the frames are read from ends at
/// the window's last newline, so every line in it is whole. Mapped
/// (`Source::Mapped`), the window is the whole file.
struct Window<'f> {
    source: Source<'f>,
    /// Bytes read at once.
    piece: usize,
    name: &'f str,
    /// The file's length when it was opened: bytes are read up to it, as
    /// a dump still being written is read up to its length then.
    size: usize,
    off: usize,
    /// Bytes read into `buf`.
    len: usize,
    /// Bytes of `buf` up to its last newline (all, at the file's end).
    text_len: usize,
    /// The longest frame read so far (from stretch to stretch): a frame is
    /// begun near the window's start when one so long would not fit after
    /// it.
    longest: usize,
    /// Where the frame being read should end, going by the last one: the
    /// piece that reaches it stops a little past it, so that little of the
    /// next frame is read into the window before it moves.
    expect_end: usize,
}

/// Where a window's bytes come from.
enum Source<'f> {
    /// Read a piece at a time into a buffer of the worker's own.
    Read {
        file: &'f std::fs::File,
        buf: Vec<u8>,
    },
    /// The page cache mapped in place, when it holds the dump in 2 MB
    /// pages: then a page fault maps 2 MB and there is nothing to copy
    /// (`waves` 0.77-0.79 s against 0.84-0.91 read, `flow` 0.45-0.47
    /// against 0.54-0.56). The window is the whole file.
    Mapped(Pages<'f>),
}

impl<'f> Window<'f> {
    fn new(file: &'f std::fs::File, name: &'f str, size: usize, reading: &Reading) -> Self {
        Window {
            source: Source::Read {
                file,
                buf: vec![0; reading.window.max(1)],
            },
            piece: reading.piece.max(1),
            name,
            size,
            off: 0,
            len: 0,
            text_len: 0,
            longest: 0,
            expect_end: 0,
        }
    }

    fn mapped(map: &'f memmap2::Mmap, name: &'f str) -> Self {
        Window {
            source: Source::Mapped(Pages {
                map,
                kept: 0,
                touched: 0,
                let_go: 0,
            }),
            piece: 1,
            name,
            size: map.len(),
            off: 0,
            len: map.len(),
            text_len: map.len(),
            longest: 0,
            expect_end: 0,
        }
    }

    /// The bytes the window holds.
    fn bytes(&self) -> &[u8] {
        match &self.source {
            Source::Read { buf, .. } => &buf[..self.len],
            Source::Mapped(p) => p.map,
        }
    }

    fn text(&self) -> &[u8] {
        &self.bytes()[..self.text_len]
    }

    /// Bytes the window can hold from `off` before it must grow.
    fn room(&self) -> usize {
        match &self.source {
            Source::Read { buf, .. } => buf.len(),
            Source::Mapped(_) => self.size,
        }
    }

    /// A worker's stretch is read from `from` on.
    fn begin(&mut self, from: usize) {
        if let Source::Mapped(p) = &mut self.source {
            p.begin(from);
        }
    }

    /// A frame is read from `pos` on: a mapped window lets go of the
    /// pages behind it.
    fn reading(&mut self, pos: usize) {
        if let Source::Mapped(p) = &mut self.source {
            p.reading(pos);
        }
    }

    /// The stretch is read up to `end`.
    fn done(&mut self, end: usize) {
        if let Source::Mapped(p) = &mut self.source {
            p.done(end.min(self.size));
        }
    }

    /// Whether the window holds `at` and the byte before it (which tells
    /// whether `at` begins a line), or `at` is where its bytes end.
    fn holds(&self, at: usize) -> bool {
        at >= self.off + usize::from(at > 0) && at <= self.off + self.len
    }

    /// Whether the window holds the file up to its end.
    fn at_end(&self) -> bool {
        self.off + self.len >= self.size
    }

    /// Moves the window to start at `from` (at the byte before it, which
    /// tells whether `from` begins a line), keeping what it holds from
    /// there.
    fn start_at(&mut self, from: usize) {
        let Source::Read { buf, .. } = &mut self.source else {
            return; // the map holds it all
        };
        let keep = from.saturating_sub(1);
        if keep >= self.off && keep <= self.off + self.len {
            let k = keep - self.off;
            buf.copy_within(k..self.len, 0);
            self.len -= k;
        } else {
            self.len = 0;
        }
        self.off = keep;
        self.text_len = self.ends_at();
    }

    fn ends_at(&self) -> usize {
        if self.at_end() {
            self.len
        } else {
            memchr::memrchr(b'\n', self.bytes()).map_or(0, |p| p + 1)
        }
    }

    /// Makes the window at least `bytes` long.
    fn hold(&mut self, bytes: usize) {
        if let Source::Read { buf, .. } = &mut self.source {
            if buf.len() < bytes {
                buf.resize(bytes.next_power_of_two(), 0);
            }
        }
    }

    /// Reads the next piece of the file into the window (made longer when
    /// it is full); false at the file's end.
    fn more(&mut self) -> Result<bool, String> {
        if self.at_end() {
            return Ok(false);
        }
        let at = self.off + self.len;
        let mut want = self.piece.min(self.size - at);
        if self.expect_end > at {
            // (16 KB past it, for 512 KB pieces.)
            want = want.min(self.expect_end - at + self.piece / 32);
        }
        self.hold(self.len + want);
        let to = self.len + want;
        let Source::Read { file, buf } = &mut self.source else {
            return Ok(false);
        };
        use std::os::unix::fs::FileExt;
        while self.len < to {
            match file.read_at(&mut buf[self.len..to], (self.off + self.len) as u64) {
                // The file is shorter than it was: its end is here.
                Ok(0) => self.size = self.off + self.len,
                Ok(n) => self.len += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(format!("{}: {e}", self.name)),
            }
        }
        self.text_len = self.ends_at();
        Ok(true)
    }

    /// The file offset of the first frame header at a line start at or
    /// after `from`: the file's length when there is none, and some offset
    /// at or past `limit` when there is none before it.
    fn next_header(&mut self, mut from: usize, limit: usize) -> Result<usize, String> {
        loop {
            if !self.holds(from) {
                self.start_at(from);
            }
            let at = next_header(self.text(), from - self.off);
            if at < self.text_len || self.at_end() {
                return Ok(self.off + at);
            }
            // A header is a line: none begins before the text's end.
            from = from.max(self.off + self.text_len);
            if from >= limit {
                return Ok(from);
            }
            self.start_at(from);
            self.more()?;
        }
    }

    /// Reads the frame at `pos` into `frame`, the window reading on as the
    /// lines need; the offset where the frame ends, or None when the file
    /// or the next frame's header cuts it short.
    fn read_frame(
        &mut self,
        pos: usize,
        plan: &Plan,
        frame: &mut Frame,
    ) -> Result<Option<usize>, String> {
        let (mut at, mut left) = loop {
            if let Some(head) = read_head(self.text(), pos - self.off)? {
                begin_frame(
                    &head,
                    plan,
                    frame,
                    room(self.size - self.off, head.atoms_at),
                )?;
                break (self.off + head.atoms_at, head.natoms);
            }
            // Cut short by the text's end, or by the next header?
            if next_header(self.text(), pos - self.off + 1) < self.text_len || !self.more()? {
                return Ok(None);
            }
        };
        let mut out = scan::Out {
            cols: &mut frame.cols,
            count: 0,
        };
        let lines = plan.lines();
        loop {
            let r = scan::atom_lines(
                plan.kernel,
                self.text(),
                at - self.off,
                left,
                &lines,
                &mut out,
            )?;
            match r {
                scan::Lines::Done(end) => {
                    frame.count = out.count;
                    return Ok(Some(self.off + end));
                }
                scan::Lines::TextEnds { lines } => {
                    at = self.off + self.text_len;
                    left -= lines;
                    if !self.more()? {
                        return Ok(None);
                    }
                }
                scan::Lines::Truncated => return Ok(None),
            }
        }
    }
}

/// The pages of a worker's stretch of a mapped dump, let go behind the
/// frame being read, so that a worker holds a few frames' worth of the map
/// whatever the dump's length. (Mapping pages ahead in one call,
/// MADV_POPULATE_READ, was measured slower than faulting them in: much
/// slower on a dump just written, whose page cache is in small folios.)
struct Pages<'m> {
    map: &'m memmap2::Mmap,
    /// The worker's pages from here on may be mapped.
    kept: usize,
    /// Where the pages its stretches may have mapped end. They are let go
    /// when a stretch begins at or past it, or with the pages behind the
    /// reading, or at the end: not at every stretch's end, or stretches of
    /// a few bytes (as the tests and the fuzz harness read) would make an
    /// madvise call a byte.
    touched: usize,
    /// Calls that let pages go.
    let_go: usize,
}

impl<'m> Pages<'m> {
    /// Pages are let go 4 MB at a time. Each call makes the kernel stop
    /// the other threads to flush their TLBs (an interrupt each); 16 MB at
    /// a time made `waves` 1-2 % faster (within the noise) but doubled
    /// `flow`'s peak RSS (18 to 40 MB).
    const STEP: usize = 4 << 20;
    /// Pages are let go on 2 MB boundaries: a page cache in huge pages is
    /// mapped 2 MB to an entry, and letting part of one go splits it first
    /// (at a cost measured in a profile of `waves`).
    const PAGE: usize = 2 << 20;

    /// The offset of the 2 MB boundary of addresses at or below `at` (up:
    /// `round` = PAGE - 1), or the map's start.
    fn boundary(&self, at: usize, round: usize) -> usize {
        let base = self.map.as_ptr() as usize;
        ((base + at + round) / Self::PAGE * Self::PAGE).saturating_sub(base)
    }

    /// A stretch is read from `from` on. One that begins inside what the
    /// last ones touched (the one after them, say) goes on from there.
    fn begin(&mut self, from: usize) {
        let at = self.boundary(from, 0);
        if at >= self.touched {
            self.release(self.touched);
            self.kept = at;
            self.touched = at;
        }
    }

    /// A frame is read from `pos` on.
    fn reading(&mut self, pos: usize) {
        let behind = self.boundary(pos, 0);
        if behind >= self.kept + Self::STEP {
            self.release(behind);
        }
    }

    fn release(&mut self, to: usize) {
        let map = self.map;
        let to = to.min(map.len());
        if to > self.kept {
            // SAFETY: the map is read-only and file-backed: a page let go
            // reads back the same bytes from the page cache if touched
            // again (by the worker of the next stretch, say).
            let _ = unsafe {
                map.unchecked_advise_range(
                    memmap2::UncheckedAdvice::DontNeed,
                    self.kept,
                    to - self.kept,
                )
            };
            self.kept = to;
            self.touched = self.touched.max(to);
            self.let_go += 1;
        }
    }

    /// The stretch is read up to `end`.
    fn done(&mut self, end: usize) {
        let end = self.boundary(end, Self::PAGE - 1).min(self.map.len());
        self.touched = self.touched.max(end);
    }
}

impl Drop for Pages<'_> {
    fn drop(&mut self) {
        self.release(self.touched);
    }
}

/// The frames whose headers start in [a, b) of a plain dump, each reduced
/// by `f`: Ok(None) for a frame cut short. Stops at the first error.
fn walk<R, F>(
    win: &mut Window,
    (a, b): (usize, usize),
    a_is_header: bool,
    plan: &Plan,
    frame: &mut Frame,
    f: &F,
) -> Vec<Result<Option<R>, String>>
where
    F: Fn(&Frame) -> R,
{
    let mut out = Vec::new();
    let mut frames = || -> Result<(), String> {
        let mut pos = if a_is_header {
            a
        } else {
            win.next_header(a, b)?
        };
        while pos < b {
            // A frame begins near the window's start when the longest frame so
            // far (and a piece) would not fit after it: the bytes moved are
            // seldom more than a piece.
            if !win.holds(pos) || pos + win.longest + win.piece > win.off + win.room() {
                win.start_at(pos);
            }
            win.reading(pos);
            match win.read_frame(pos, plan, frame) {
                Ok(Some(end)) => {
                    out.push(Ok(Some(f(frame))));
                    let last = end - pos;
                    win.longest = win.longest.max(last);
                    win.hold(win.longest + 2 * win.piece);
                    pos = win.next_header(end, b)?;
                    win.expect_end = pos + last;
                }
                Ok(None) => {
                    out.push(Ok(None));
                    pos = win.next_header(pos + 1, b)?;
                }
                Err(e) => {
                    out.push(Err(e));
                    break;
                }
            }
        }
        win.done(pos);
        Ok(())
    };
    if let Err(e) = frames() {
        out.push(Err(e));
    }
    out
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

/// A frame as its step, its count and its columns' bits.
pub type FrameBits = (i64, usize, Vec<Vec<u64>>);

/// Every frame of `path` as [`FrameBits`]: what the tests and the fuzz
/// harness compare two readings by.
pub fn frames_as_bits(path: &Path, wanted: &Wanted) -> Result<Vec<FrameBits>, String> {
    let mut frames = Vec::new();
    for_each_frame(
        path,
        "test",
        wanted,
        |f| {
            let bits = f
                .cols
                .iter()
                .map(|c| c.iter().map(|v| v.to_bits()).collect())
                .collect();
            (f.step, f.count, bits)
        },
        |r| frames.push(r),
    )?;
    Ok(frames)
}

/// [`for_each_frame`] that stops reading once `sink` returns false.
pub fn for_each_frame_while<R, F, S>(
    path: &Path,
    what: &str,
    wanted: &Wanted,
    f: F,
    sink: S,
) -> Result<usize, String>
where
    R: Send,
    F: Fn(&Frame) -> R + Sync,
    S: FnMut(R) -> bool,
{
    let file = path.display().to_string();
    let mut order = InOrder {
        file: &file,
        sink,
        index: 0,
        count: 0,
        truncated: false,
        stopped: false,
    };
    match plain(path)? {
        Some((file, size)) => read_plain((&file, size), what, wanted, &f, &mut order)?,
        None => read_stream(path, what, wanted, &f, &mut order)?,
    }
    if order.truncated {
        eprintln!("WARNING: {file}: the last frame is cut short (is the dump still being written?); it is left out");
    }
    if order.count == 0 && !order.stopped {
        return Err(format!("{file}: no complete frame"));
    }
    Ok(order.count)
}

/// Frame results handed to the sink in file order, with their index.
struct InOrder<'a, S> {
    file: &'a str,
    sink: S,
    index: usize,
    count: usize,
    truncated: bool,
    stopped: bool,
}

impl<S> InOrder<'_, S> {
    /// Ok(false): stop reading (the sink is done).
    fn take<R>(&mut self, results: Vec<Result<Option<R>, String>>) -> Result<bool, String>
    where
        S: FnMut(R) -> bool,
    {
        for r in results {
            let i = self.index;
            self.index += 1;
            match r {
                Ok(Some(r)) => {
                    if self.truncated {
                        return Err(format!("{}: frame {} is cut short", self.file, i - 1));
                    }
                    self.count += 1;
                    if !(self.sink)(r) {
                        self.stopped = true;
                        return Ok(false);
                    }
                }
                Ok(None) => {
                    if self.truncated {
                        return Err(format!("{}: frame {} is cut short", self.file, i - 1));
                    }
                    self.truncated = true;
                }
                Err(e) => return Err(format!("{}: frame {i}: {e}", self.file)),
            }
        }
        Ok(true)
    }
}

/// A plain dump: a regular file that is not gzip, with its length; None
/// for gzip, pipes and anything else that must be streamed.
fn plain(path: &Path) -> Result<Option<(std::fs::File, usize)>, String> {
    let f = std::fs::File::open(path)
        .map_err(|e| format!("cannot open dump {}: {e}", path.display()))?;
    let meta = f
        .metadata()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if !meta.is_file() || meta.len() < 2 {
        return Ok(None);
    }
    let mut magic = [0u8; 2];
    use std::os::unix::fs::FileExt;
    if f.read_exact_at(&mut magic, 0).is_err() || magic == [0x1f, 0x8b] {
        return Ok(None);
    }
    let Ok(size) = usize::try_from(meta.len()) else {
        return Ok(None);
    };
    Ok(Some((f, size)))
}

/// The dump mapped in place when the page cache holds it in 2 MB pages (as
/// it does a file read back from disk), else None: then reading it into
/// windows costs less than mapping it 4 KB at a time (as the page cache of
/// a dump just written holds it). Sixteen pages spread over the map are
/// touched to tell: the process's FilePmdMapped grows by 2 MB for each
/// that maps in 2 MB. (A file read back from disk begins in small pages,
/// as the read-ahead that cached it ramps up.)
fn in_huge_pages(file: &std::fs::File, size: usize) -> Option<memmap2::Mmap> {
    const HUGE: usize = 2 << 20;
    const PROBES: usize = 16;
    if size < 4 * HUGE {
        return None;
    }
    let pmd_mapped = || -> Option<u64> {
        let t = std::fs::read_to_string("/proc/self/smaps_rollup").ok()?;
        let l = t.lines().find(|l| l.starts_with("FilePmdMapped:"))?;
        l.split_whitespace().nth(1)?.parse().ok()
    };
    // SAFETY: as for any reader of a mapped file: the map is only read,
    // and a dump truncated by another process while it is read would
    // fault.
    let map = unsafe { memmap2::Mmap::map(file) }.ok()?;
    let base = map.as_ptr() as usize;
    let mut huge = 0;
    for k in 0..PROBES {
        let at = (base + HUGE + k * (size - 3 * HUGE) / PROBES).next_multiple_of(HUGE) - base;
        let before = pmd_mapped()?;
        // SAFETY: `at` < size - HUGE: inside the map.
        unsafe { std::ptr::read_volatile(map.as_ptr().add(at)) };
        huge += usize::from(pmd_mapped()? > before);
        // Let go at once: the probes add nothing to the peak memory.
        // SAFETY: as in Pages::release.
        let _ = unsafe { map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, at, HUGE) };
    }
    // Most of them in 2 MB pages.
    if huge < PROBES / 2 {
        return None;
    }
    let _ = map.advise(memmap2::Advice::Sequential);
    Some(map)
}

/// A plain dump: workers take chunks of bytes in turn and walk the frames
/// whose headers start in them, each through a window of its own; results
/// are put back in file order.
fn read_plain<R, F, S>(
    (file, size): (&std::fs::File, usize),
    what: &str,
    wanted: &Wanted,
    f: &F,
    order: &mut InOrder<S>,
) -> Result<(), String>
where
    R: Send,
    F: Fn(&Frame) -> R + Sync,
    S: FnMut(R) -> bool,
{
    let name = order.file;
    let reading = wanted.reading.unwrap_or(Reading::FAST);
    let map = match reading.map {
        None => in_huge_pages(file, size),
        // SAFETY: as in in_huge_pages.
        Some(true) => unsafe { memmap2::Mmap::map(file) }.ok(),
        Some(false) => None,
    };
    let chunk = reading.chunk.max(1);
    let mut win = Window::new(file, name, size, &reading);
    let first = loop {
        if let Some(p) = win.bytes().iter().position(|b| !b.is_ascii_whitespace()) {
            break win.off + p;
        }
        let next = win.off + win.len;
        win.start_at(next);
        if !win.more()? {
            return Ok(());
        }
    };
    let plan = loop {
        let text = win.text();
        let at = first - win.off;
        if at < text.len() && !text[at..].starts_with(HEADER) {
            let why = if win.next_header(first, usize::MAX)? < win.size {
                "it does not begin with ITEM: TIMESTEP"
            } else {
                "no ITEM: TIMESTEP"
            };
            return Err(format!("{name}: not a LAMMPS text dump ({why})"));
        }
        match read_head(text, at) {
            Ok(Some(h)) => break Plan::new(&h.names, wanted, name, what)?,
            Ok(None) if at >= text.len() || next_header(text, at + 1) >= text.len() => {
                if !win.more()? {
                    order.truncated = true;
                    return Ok(());
                }
            }
            Ok(None) => {
                order.truncated = true;
                return Ok(());
            }
            Err(e) => return Err(format!("{name}: frame 0: {e}")),
        }
    };
    drop(win);
    let nchunks = size.div_ceil(chunk);
    let workers = rayon::current_num_threads().clamp(1, nchunks);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let stop = std::sync::atomic::AtomicBool::new(false);
    use std::sync::atomic::Ordering::Relaxed;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::sync_channel::<(usize, Vec<Result<Option<R>, String>>)>(2 * workers);
        for _ in 0..workers {
            let tx = tx.clone();
            let (next, stop, plan, reading, map) = (&next, &stop, &plan, &reading, &map);
            scope.spawn(move || {
                // A read window reads the same file opened anew (not a file
                // at the path, which may have been replaced since): the
                // kernel's read-ahead then follows each worker's reads apart.
                let own;
                let mut win = match map {
                    Some(m) => Window::mapped(m, name),
                    None => {
                        use std::os::fd::AsRawFd;
                        own = std::fs::File::open(format!("/proc/self/fd/{}", file.as_raw_fd()));
                        Window::new(own.as_ref().unwrap_or(file), name, size, reading)
                    }
                };
                let mut frame = Frame::default();
                loop {
                    if stop.load(Relaxed) {
                        return;
                    }
                    let c = next.fetch_add(1, Relaxed);
                    if c >= nchunks {
                        return;
                    }
                    let a = c * chunk;
                    let b = (a + chunk).min(size);
                    let from = if c == 0 { first } else { a };
                    win.begin(from);
                    let r = walk(&mut win, (from, b), c == 0, plan, &mut frame, f);
                    if tx.send((c, r)).is_err() {
                        return;
                    }
                }
            });
        }
        drop(tx);
        // Chunks finish out of order; hold the early ones.
        let mut held = std::collections::BTreeMap::new();
        let mut want = 0usize;
        let mut result = Ok(());
        for (c, r) in rx.iter() {
            held.insert(c, r);
            while let Some(r) = held.remove(&want) {
                want += 1;
                match order.take(r) {
                    Ok(true) => {}
                    Ok(false) => {
                        stop.store(true, Relaxed);
                        break;
                    }
                    Err(e) => {
                        result = Err(e);
                        stop.store(true, Relaxed);
                        break;
                    }
                }
            }
            if stop.load(Relaxed) {
                break;
            }
        }
        // Dropping the receiver ends the workers at their next send.
        drop(rx);
        result
    })
}

/// A gzip dump or a pipe: one thread cuts the stream into blocks of whole
/// frames, whose frames are parsed in parallel.
fn read_stream<R, F, S>(
    path: &Path,
    what: &str,
    wanted: &Wanted,
    f: &F,
    order: &mut InOrder<S>,
) -> Result<(), String>
where
    R: Send,
    F: Fn(&Frame) -> R + Sync,
    S: FnMut(R) -> bool,
{
    let file = order.file.to_string();
    let src = open(path)?;
    let (tx, rx) = mpsc::sync_channel::<Result<Block, String>>(1);
    let name = file.clone();
    let reader = std::thread::spawn(move || cut_blocks(src, tx, name));
    let mut plan: Option<Plan> = None;
    let mut result = Ok(());
    for block in rx.iter() {
        let block = match block {
            Ok(b) => b,
            Err(e) => {
                result = Err(e);
                break;
            }
        };
        if plan.is_none() {
            match read_head(&block.text, block.starts[0]) {
                Ok(Some(h)) => match Plan::new(&h.names, wanted, &file, what) {
                    Ok(p) => plan = Some(p),
                    Err(e) => {
                        result = Err(e);
                        break;
                    }
                },
                Ok(None) => {}
                Err(e) => {
                    result = Err(format!("{file}: frame 0: {e}"));
                    break;
                }
            }
        }
        let Some(plan) = plan.as_ref() else {
            order.truncated = true;
            break;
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
            .map_init(Frame::default, |frame, (&s, &e)| {
                read_frame(&block.text[s..e], 0, plan, frame).map(|end| end.map(|_| f(frame)))
            })
            .collect();
        match order.take(parsed) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    // The reader stops at its next send.
    drop(rx);
    let _ = reader.join();
    result
}

#[cfg(test)]
mod tests;
