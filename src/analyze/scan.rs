//! The atom lines of a dump frame, read fast. A frame's text is mostly
//! atom lines of a few numbers each; reading them is the whole cost of an
//! analysis. Its kernels give the same answers on every input:
//!
//! - the scalar kernel (every machine): each line is split at spaces and
//!   tabs, and the wanted fields are parsed with `fast-float2`. It defines
//!   what a line means, errors included.
//! - the AVX2 kernel (x86-64 with AVX2, BMI1/2, SSE4.1): newlines are found
//!   64 bytes at a time into an index of line ends, the fields of a line
//!   from a bit mask of its separators, and each number by a branch-free
//!   parser that takes the forms `%g` writes ([-]digits[.digits][e±digits],
//!   at most 16 digits, exactly rounded like `fast-float2`). Any line it
//!   is not sure of (a header line, a long field, a number of another
//!   form, a short line) goes to the scalar kernel, so both agree exactly.
//! - the AVX-512 kernel (with VBMI2, BITALG and GFNI; `scan/avx512.rs`): the
//!   AVX2 kernel with lines of stored values read four values at a time;
//!   lines it does not take go to the AVX2 line kernel.
//!
//! A field may also be *counted* instead of stored: how many lines hold a
//! value at or above a threshold (`analyze flow`'s particles above the
//! outlet), which needs no value kept.

/// What to do with each dump column of a line, up to the last one needed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Field {
    Skip,
    /// Parse and push into `cols[k]`.
    Value(usize),
    /// Count the lines whose value is at or above the plan's threshold.
    CountAtOrAbove,
}

pub struct LinePlan<'a> {
    pub fields: &'a [Field],
    pub threshold: f64,
    /// Column names, for error messages.
    pub names: &'a [String],
}

/// Where the atom lines of a frame left the reader.
#[derive(Debug, PartialEq)]
pub enum Lines {
    /// All lines read; the frame's text goes on at this offset.
    Done(usize),
    /// The text ends at a line's start after this many lines: a reader
    /// of the file a piece at a time reads on from there.
    TextEnds { lines: usize },
    /// The text ends inside a line, or the next frame begins, before the
    /// last line.
    Truncated,
}

/// What the lines fill: the wanted columns and the count.
pub struct Out<'a> {
    pub cols: &'a mut [Vec<f64>],
    pub count: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kernel {
    Scalar,
    Avx2,
    /// The AVX2 kernel with lines of stored values read by AVX-512.
    Avx512,
}

impl Kernel {
    /// The fastest kernel this machine runs.
    pub fn best() -> Kernel {
        *Kernel::here().last().unwrap_or(&Kernel::Scalar)
    }

    /// Every kernel this machine runs, slowest first.
    pub fn here() -> Vec<Kernel> {
        let mut k = vec![Kernel::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if avx2::available() {
                k.push(Kernel::Avx2);
            }
            if avx512::available() {
                k.push(Kernel::Avx512);
            }
        }
        k
    }
}

const FRAME_HEADER: &[u8] = b"ITEM: TIMESTEP";

/// Reads `n` atom lines of `text` from offset `pos`.
pub fn atom_lines(
    kernel: Kernel,
    text: &[u8],
    pos: usize,
    n: usize,
    plan: &LinePlan,
    out: &mut Out,
) -> Result<Lines, String> {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 | Kernel::Avx512 if avx2::available() && avx2::plan_fits(plan) => {
            let wide = match kernel {
                Kernel::Avx512 if avx512::available() => avx512::Wide::new(plan),
                _ => None,
            };
            // SAFETY: the CPU has the features the kernels are compiled for.
            unsafe { avx2::atom_lines(text, pos, n, plan, wide.as_ref(), out) }
        }
        _ => {
            let mut pos = pos;
            for done in 0..n {
                if pos >= text.len() {
                    return Ok(Lines::TextEnds { lines: done });
                }
                match scalar_line(text, pos, plan, out)? {
                    Line::Next(p) => pos = p,
                    Line::Truncated => return Ok(Lines::Truncated),
                }
            }
            Ok(Lines::Done(pos))
        }
    }
}

enum Line {
    Next(usize),
    Truncated,
}

fn line_end(text: &[u8], from: usize) -> usize {
    memchr::memchr(b'\n', &text[from..]).map_or(text.len(), |p| from + p)
}

/// One atom line by the reference rules: fields are runs of bytes other
/// than space and tab; wanted fields must begin with a number
/// (`fast-float2`'s longest prefix).
fn scalar_line(text: &[u8], pos: usize, plan: &LinePlan, out: &mut Out) -> Result<Line, String> {
    if pos >= text.len() || text[pos..].starts_with(FRAME_HEADER) {
        return Ok(Line::Truncated);
    }
    let end = line_end(text, pos);
    let line = &text[..end];
    let mut p = pos;
    for (j, field) in plan.fields.iter().enumerate() {
        while p < end && (line[p] == b' ' || line[p] == b'\t') {
            p += 1;
        }
        if p >= end {
            return if end == text.len() {
                Ok(Line::Truncated)
            } else {
                Err("a short atom line".into())
            };
        }
        match field {
            Field::Skip => {
                while p < end && line[p] != b' ' && line[p] != b'\t' {
                    p += 1;
                }
            }
            Field::Value(_) | Field::CountAtOrAbove => {
                let (v, used) =
                    fast_float2::parse_partial::<f64, _>(&line[p..end]).map_err(|_| {
                        format!(
                            "column `{}` holds '{}', not a number",
                            plan.names.get(j).map_or("?", |s| s.as_str()),
                            String::from_utf8_lossy(&line[p..end])
                                .split_whitespace()
                                .next()
                                .unwrap_or("")
                        )
                    })?;
                match field {
                    Field::Value(k) => out.cols[*k].push(v),
                    _ => out.count += (v >= plan.threshold) as usize,
                }
                p += used;
            }
        }
    }
    // A last line without its newline: the file may be cut here.
    if end >= text.len() && !text.ends_with(b"\n") {
        return Ok(Line::Truncated);
    }
    Ok(Line::Next(end + 1))
}

#[cfg(target_arch = "x86_64")]
mod avx512;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{avx512, Field, Line, LinePlan, Lines, Out};
    use std::arch::x86_64::*;
    use std::sync::OnceLock;

    pub fn available() -> bool {
        static HAS: OnceLock<bool> = OnceLock::new();
        *HAS.get_or_init(|| {
            is_x86_feature_detected!("avx2")
                && is_x86_feature_detected!("bmi1")
                && is_x86_feature_detected!("bmi2")
                && is_x86_feature_detected!("popcnt")
                && is_x86_feature_detected!("sse4.1")
                && is_x86_feature_detected!("ssse3")
        })
    }

    /// Values of one line are held here until the whole line has parsed.
    const MAX_FIELDS: usize = 64;
    const MAX_VALUES: usize = 16;

    pub fn plan_fits(plan: &LinePlan) -> bool {
        plan.fields.len() <= MAX_FIELDS
            && plan
                .fields
                .iter()
                .filter(|f| matches!(f, Field::Value(_)))
                .count()
                <= MAX_VALUES
    }

    #[cfg(test)]
    thread_local! {
        /// Lines the AVX2 kernel handed to the scalar one (tests).
        pub static SLOW_LINES: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    }

    fn scalar_line(
        text: &[u8],
        pos: usize,
        plan: &LinePlan,
        out: &mut Out,
    ) -> Result<Line, String> {
        #[cfg(test)]
        SLOW_LINES.with(|c| c.set(c.get() + 1));
        super::scalar_line(text, pos, plan, out)
    }

    /// Bytes indexed at once: the line ends of a span stay in L1.
    const SPAN: usize = 16 << 10;

    /// A thread's line ends and batch, kept from call to call: a file read
    /// a piece at a time calls the kernel several times a frame, and these
    /// 75 KB zeroed at every call cost as much as 500 lines.
    struct Scratch {
        ends: [u32; SPAN + 8],
        batch: avx512::Batch,
    }

    thread_local! {
        static SCRATCH: std::cell::Cell<Option<Box<Scratch>>> = const { std::cell::Cell::new(None) };
    }

    /// Puts the scratch back however the kernel returns.
    struct Kept(Option<Box<Scratch>>);

    impl Drop for Kept {
        fn drop(&mut self) {
            SCRATCH.set(self.0.take());
        }
    }
    /// How far ahead of the newline index its bytes are prefetched.
    const PREFETCH: usize = 4 << 10;
    /// Readable bytes kept past a line start: its 64-byte window and a
    /// 16-byte number load at the window's last byte.
    const MARGIN: usize = 128;

    #[target_feature(enable = "avx2,bmi1,bmi2,popcnt,sse4.1,ssse3")]
    pub unsafe fn atom_lines(
        text: &[u8],
        mut pos: usize,
        n: usize,
        plan: &LinePlan,
        wide: Option<&avx512::Wide>,
        out: &mut Out,
    ) -> Result<Lines, String> {
        let len = text.len();
        let ptr = text.as_ptr();
        let nl = _mm256_set1_epi8(b'\n' as i8);
        let mut kept = Kept(SCRATCH.take());
        let scratch = kept.0.get_or_insert_with(|| {
            Box::new(Scratch {
                ends: [0; SPAN + 8],
                batch: avx512::Batch::new(),
            })
        });
        let ends = &mut scratch.ends;
        // A plan that only counts one column (analyze flow) has a shorter line.
        let count_only = match plan.fields.split_last() {
            Some((Field::CountAtOrAbove, rest)) if rest.iter().all(|f| *f == Field::Skip) => {
                Some(rest.len())
            }
            _ => None,
        };
        let sides = Sides::new(plan.threshold);
        let mut batch = wide.map(|_| &mut scratch.batch);
        let mut done = 0usize;
        while done < n {
            let room = len.saturating_sub(pos + MARGIN) & !63;
            let span = room.min(SPAN);
            if span == 0 {
                break;
            }
            // Offsets (from pos) of every newline in [pos, pos + span).
            let mut k = 0usize;
            let mut q = 0usize;
            while q < span {
                // 4 KB ahead, into L1 before the index reaches it: the
                // hardware's prefetching restarts at every 4 KB page. On a
                // dump mapped in place this made `waves` and `flow` 8-10 %
                // faster; on the text a plain dump's window has just read
                // into L2 it changes nothing measurable (no prefetch, 1 KB
                // and 4 KB alike), and text farther away (a gzip dump's
                // blocks) still gains. A prefetch never faults, past the
                // end too.
                _mm_prefetch::<_MM_HINT_T0>(ptr.wrapping_add(pos + q + PREFETCH) as *const i8);
                let a = _mm256_loadu_si256(ptr.add(pos + q) as *const __m256i);
                let b = _mm256_loadu_si256(ptr.add(pos + q + 32) as *const __m256i);
                let lo = _mm256_movemask_epi8(_mm256_cmpeq_epi8(a, nl)) as u32 as u64;
                let hi = _mm256_movemask_epi8(_mm256_cmpeq_epi8(b, nl)) as u32 as u64;
                let mut m = lo | (hi << 32);
                let c = m.count_ones() as usize;
                // Two writes whatever the count: no branch for lines
                // longer than 32 bytes (a dump's are 40 to 100).
                for j in 0..2 {
                    *ends.get_unchecked_mut(k + j) = q as u32 + m.trailing_zeros();
                    m &= m.wrapping_sub(1);
                }
                let mut j = 2;
                while m != 0 {
                    *ends.get_unchecked_mut(k + j) = q as u32 + m.trailing_zeros();
                    m &= m.wrapping_sub(1);
                    j += 1;
                }
                k += c;
                q += 64;
            }
            let mut start = pos;
            let mut l = 0;
            while l < k && done < n {
                // Lines of stored values go to the AVX-512 kernel a batch at a time.
                if let (Some(b), Some(w)) = (&mut batch, wide) {
                    let m = (k - l).min(avx512::BATCH).min(n - done);
                    let at = &ends[l..l + m];
                    l += m;
                    let lines = avx512::BatchLines {
                        ptr,
                        first: start,
                        pos,
                        ends: at,
                    };
                    avx512::read_batch(w, lines, b);
                    let mut j = 0;
                    while j < m {
                        let run = ((b.taken >> j).trailing_ones() as usize).min(m - j);
                        if run > 0 {
                            avx512::append(w, b, j..j + run, out);
                        } else if !other_line(
                            text,
                            start,
                            pos + at[j] as usize,
                            plan,
                            count_only,
                            &sides,
                            out,
                        )? {
                            return Ok(Lines::Truncated);
                        }
                        j += run.max(1);
                        done += run.max(1);
                        start = pos + at[j - 1] as usize + 1;
                    }
                    continue;
                }
                let e = pos + ends[l] as usize;
                l += 1;
                if !other_line(text, start, e, plan, count_only, &sides, out)? {
                    return Ok(Lines::Truncated);
                }
                done += 1;
                start = e + 1;
            }
            if start == pos {
                // A line longer than the span.
                match scalar_line(text, start, plan, out)? {
                    Line::Next(p) => start = p,
                    Line::Truncated => return Ok(Lines::Truncated),
                }
                done += 1;
            }
            pos = start;
        }
        // The last lines of the text, by the reference rules.
        while done < n {
            if pos >= len {
                return Ok(Lines::TextEnds { lines: done });
            }
            match scalar_line(text, pos, plan, out)? {
                Line::Next(p) => pos = p,
                Line::Truncated => return Ok(Lines::Truncated),
            }
            done += 1;
        }
        Ok(Lines::Done(pos))
    }

    /// The line [s, e) (e its newline) by the AVX2 line kernels, else by
    /// the scalar one; false when the text ends (or a frame begins) in it.
    #[inline(always)]
    unsafe fn other_line(
        text: &[u8],
        s: usize,
        e: usize,
        plan: &LinePlan,
        count_only: Option<usize>,
        sides: &Sides,
        out: &mut Out,
    ) -> Result<bool, String> {
        let ptr = text.as_ptr();
        // Other forms (an exponent, a long line) by the general line.
        let fast = match count_only {
            Some(f) => count_line(ptr, s, e, f, sides, out) || fast_line(ptr, s, e, plan, out),
            None => fast_line(ptr, s, e, plan, out),
        };
        if !fast {
            match scalar_line(text, s, plan, out)? {
                Line::Next(p) => debug_assert_eq!(p, e + 1),
                Line::Truncated => return Ok(false),
            }
        }
        Ok(true)
    }

    /// The line [s, e) (e its newline) when every needed field is in its
    /// first 64 bytes and is a number of the simple form; false leaves
    /// `out` untouched.
    #[inline(always)]
    unsafe fn fast_line(
        ptr: *const u8,
        s: usize,
        e: usize,
        plan: &LinePlan,
        out: &mut Out,
    ) -> bool {
        if *ptr.add(s) == b'I' {
            return false; // a header: the frame is cut short
        }
        let a = _mm256_loadu_si256(ptr.add(s) as *const __m256i);
        let b = _mm256_loadu_si256(ptr.add(s + 32) as *const __m256i);
        let sp = _mm256_set1_epi8(b' ' as i8);
        let tab = _mm256_set1_epi8(b'\t' as i8);
        let wa = _mm256_or_si256(_mm256_cmpeq_epi8(a, sp), _mm256_cmpeq_epi8(a, tab));
        let wb = _mm256_or_si256(_mm256_cmpeq_epi8(b, sp), _mm256_cmpeq_epi8(b, tab));
        let ws = (_mm256_movemask_epi8(wa) as u32 as u64)
            | ((_mm256_movemask_epi8(wb) as u32 as u64) << 32);
        let zero = _mm256_set1_epi8(b'0' as i8);
        let nine = _mm256_set1_epi8(9);
        let is_digit = |v: __m256i| {
            let d = _mm256_sub_epi8(v, zero);
            _mm256_movemask_epi8(_mm256_cmpeq_epi8(_mm256_min_epu8(d, nine), d)) as u32 as u64
        };
        let is = |v: __m256i, c: u8| {
            _mm256_movemask_epi8(_mm256_cmpeq_epi8(v, _mm256_set1_epi8(c as i8))) as u32 as u64
        };
        let lower = |v: __m256i| _mm256_or_si256(v, _mm256_set1_epi8(0x20));
        let digit = is_digit(a) | (is_digit(b) << 32);
        let dot = is(a, b'.') | (is(b, b'.') << 32);
        let exp = is(lower(a), b'e') | (is(lower(b), b'e') << 32);
        let len = e - s;
        let in_line = if len >= 64 {
            !0u64
        } else {
            _bzhi_u64(!0, len as u32)
        };
        // Field ends: separators, and everything from the line's end on.
        let ends = ws | !in_line;
        let mut starts = !ws & ((ws << 1) | 1) & in_line;
        let mut vals = [0f64; MAX_VALUES];
        let mut nv = 0usize;
        let mut count = 0usize;
        for f in plan.fields {
            if starts == 0 {
                return false;
            }
            let off = starts.trailing_zeros() as usize;
            starts &= starts.wrapping_sub(1);
            if *f == Field::Skip {
                continue;
            }
            let p = ptr.add(s + off);
            let used = if *f == Field::CountAtOrAbove {
                let Some((above, used)) = at_or_above(p, plan.threshold) else {
                    return false;
                };
                count += above as usize;
                used
            } else {
                let ze = off as u32 + (ends >> off).trailing_zeros();
                let quick = if ze < 64 {
                    window_token(*p, off as u32, ze, digit, dot, exp)
                } else {
                    None
                };
                let (v, used) = match quick {
                    Some(t) => match value_of(p, &t) {
                        Some(v) => (v, t.end),
                        None => return false,
                    },
                    None => match number(p) {
                        Some(r) => r,
                        None => return false,
                    },
                };
                *vals.get_unchecked_mut(nv) = v;
                nv += 1;
                used
            };
            // The number must be the whole field.
            let t = *p.add(used as usize);
            if t != b' ' && t != b'\t' && t != b'\n' {
                return false;
            }
        }
        let mut i = 0;
        for f in plan.fields {
            if let Field::Value(k) = f {
                out.cols.get_unchecked_mut(*k).push(*vals.get_unchecked(i));
                i += 1;
            }
        }
        out.count += count;
        true
    }

    /// For [`count_line`]: whether a number with `nint` integer digits
    /// (the first not 0 when there are more than one) and no exponent is
    /// at or above the threshold whatever its other digits: 1 yes, 0 no,
    /// 2 it depends. A positive one lies in [10^(nint-1), 10^nint) (from 0
    /// for one digit), a negative one in (-10^nint, -10^(nint-1)]. With at
    /// most 15 digits no value rounds onto 10^nint, so the bounds hold for
    /// the parsed value too.
    pub struct Sides {
        table: [[u8; 16]; 2],
        threshold: f64,
    }

    impl Sides {
        pub fn new(threshold: f64) -> Sides {
            let mut table = [[2u8; 16]; 2];
            for n in 1..16 {
                let hi = 10f64.powi(n as i32);
                let lo = if n == 1 { 0.0 } else { hi / 10.0 };
                table[0][n] = if threshold <= lo {
                    1
                } else if threshold >= hi {
                    0
                } else {
                    2
                };
                table[1][n] = if threshold <= -hi {
                    1
                } else if threshold > -lo {
                    0
                } else {
                    2
                };
            }
            Sides { table, threshold }
        }
    }

    /// [`fast_line`] for a plan that only counts column `j`, in the first 32
    /// bytes of the line: the line's own masks say where the field is and
    /// whether it is [-]D+[.D*]; most values are then on one side of the
    /// threshold by their sign and number of integer digits alone.
    #[inline(always)]
    unsafe fn count_line(
        ptr: *const u8,
        s: usize,
        e: usize,
        j: usize,
        sides: &Sides,
        out: &mut Out,
    ) -> bool {
        if *ptr.add(s) == b'I' {
            return false;
        }
        let a = _mm256_loadu_si256(ptr.add(s) as *const __m256i);
        let w = _mm256_or_si256(
            _mm256_cmpeq_epi8(a, _mm256_set1_epi8(b' ' as i8)),
            _mm256_cmpeq_epi8(a, _mm256_set1_epi8(b'\t' as i8)),
        );
        let ws = _mm256_movemask_epi8(w) as u32;
        let d = _mm256_sub_epi8(a, _mm256_set1_epi8(b'0' as i8));
        let digit = _mm256_movemask_epi8(_mm256_cmpeq_epi8(
            _mm256_min_epu8(d, _mm256_set1_epi8(9)),
            d,
        )) as u32;
        let dot = _mm256_movemask_epi8(_mm256_cmpeq_epi8(a, _mm256_set1_epi8(b'.' as i8))) as u32;
        let len = e - s;
        let in_line = if len >= 32 {
            !0u32
        } else {
            _bzhi_u32(!0, len as u32)
        };
        let mut starts = !ws & ((ws << 1) | 1) & in_line;
        for _ in 0..j {
            starts &= starts.wrapping_sub(1);
        }
        if starts == 0 {
            return false;
        }
        let zs = starts.trailing_zeros();
        // The field ends at the next separator or at the line's end.
        let ze = zs + ((ws | !in_line) >> zs).trailing_zeros();
        if ze >= 32 {
            return false;
        }
        let neg = (*ptr.add(s + zs as usize) == b'-') as u32;
        let ds = zs + neg;
        let range = _bzhi_u32(!0, ze) & !_bzhi_u32(!0, ds);
        let dots = dot & range;
        let ok = range != 0
            && ((digit | dots) & range) == range
            && (dots & dots.wrapping_sub(1)) == 0
            && range.count_ones() <= 15;
        if !ok {
            return false;
        }
        let nint = (dots | (1 << ze)).trailing_zeros() - ds;
        let lead_zero = nint > 1 && *ptr.add(s + ds as usize) == b'0';
        let side = if nint == 0 || lead_zero {
            return false;
        } else {
            *sides
                .table
                .get_unchecked(neg as usize)
                .get_unchecked(nint as usize)
        };
        if side < 2 {
            out.count += side as usize;
            return true;
        }
        match at_or_above(ptr.add(s + zs as usize), sides.threshold) {
            Some((above, used)) if zs + used == ze => {
                out.count += above as usize;
                true
            }
            _ => false,
        }
    }

    /// 10^k, exact (for the AVX-512 kernel too).
    pub(super) static P10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];

    /// A token of the simple form, as [`number`] takes it.
    struct Token {
        /// Its length.
        end: u32,
        neg: bool,
        /// Digits before the dot, and in all.
        nint: u32,
        nd: u32,
        has_dot: bool,
        /// Where the exponent's letter is (end when there is none).
        mend: u32,
    }

    /// The token at `p` (16 readable bytes) when it has the form
    /// [-]D+[.D*][(e|E)...] within 15 bytes with at most 16 digits D.
    #[inline(always)]
    unsafe fn token(p: *const u8) -> Option<Token> {
        let v = _mm_loadu_si128(p as *const __m128i);
        // Token end: the first byte at or below ' ' (or at or above 0x80).
        let term = _mm_movemask_epi8(_mm_cmplt_epi8(v, _mm_set1_epi8(0x21))) as u32;
        let end = (term | 0x10000).trailing_zeros();
        let digits = _mm_sub_epi8(v, _mm_set1_epi8(b'0' as i8));
        let is_digit = _mm_movemask_epi8(_mm_cmpeq_epi8(
            _mm_min_epu8(digits, _mm_set1_epi8(9)),
            digits,
        )) as u32;
        let dot = _mm_movemask_epi8(_mm_cmpeq_epi8(v, _mm_set1_epi8(b'.' as i8))) as u32;
        let exp = _mm_movemask_epi8(_mm_cmpeq_epi8(
            _mm_or_si128(v, _mm_set1_epi8(0x20)),
            _mm_set1_epi8(b'e' as i8),
        )) as u32;
        let neg = (_mm_cvtsi128_si32(v) as u8 == b'-') as u32;
        let token = (1u32 << end) - 1;
        let mend = ((exp & token) | (1 << end)).trailing_zeros();
        let below = (1u32 << mend) - 1;
        let dots = dot & below;
        let dpos = (dots | (1 << mend)).trailing_zeros();
        let has_dot = (dpos < mend) as u32;
        let mantissa = below & !((1u32 << neg) - 1);
        let first_dot = dots & dots.wrapping_neg();
        let nint = dpos - neg;
        let nd = mend - neg - has_dot;
        let ok = (((is_digit | first_dot) & mantissa) == mantissa)
            & (nint >= 1)
            & (nd <= 16)
            & (end < 16);
        ok.then_some(Token {
            end,
            neg: neg == 1,
            nint,
            nd,
            has_dot: has_dot == 1,
            mend,
        })
    }

    /// The number at `p` (16 readable bytes) and its length, when it has
    /// the form [-]D+[.D*][(e|E)[+-]D{1,4}] within 15 bytes, at most 16
    /// digits D, mantissa below 2^53 and a power of ten within ±22: then
    /// m × 10^e or m / 10^-e is one correctly rounded operation, the value
    /// `fast-float2` gives. Anything else is None (the caller falls back).
    #[inline(always)]
    pub unsafe fn number(p: *const u8) -> Option<(f64, u32)> {
        let t = token(p)?;
        Some((value_of(p, &t)?, t.end))
    }

    /// The value of the token `t` at `p` (16 readable bytes).
    #[inline(always)]
    unsafe fn value_of(p: *const u8, t: &Token) -> Option<f64> {
        let digits = _mm_sub_epi8(
            _mm_loadu_si128(p as *const __m128i),
            _mm_set1_epi8(b'0' as i8),
        );
        let (nd, nint, neg) = (t.nd, t.nint, t.neg as u32);
        // Gather the nd digits, dot removed, right-aligned in 16 lanes
        // (zeros before them), then sum them in pairs, fours and eights.
        let iota = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let j = _mm_sub_epi8(iota, _mm_set1_epi8((16 - nd) as i8));
        let gap = _mm_and_si128(
            _mm_cmpgt_epi8(j, _mm_set1_epi8(nint as i8 - 1)),
            _mm_set1_epi8(t.has_dot as i8),
        );
        let src = _mm_add_epi8(_mm_add_epi8(j, _mm_set1_epi8(neg as i8)), gap);
        let ctrl = _mm_or_si128(src, _mm_cmpgt_epi8(_mm_setzero_si128(), j));
        let d = _mm_shuffle_epi8(digits, ctrl);
        let d2 = _mm_maddubs_epi16(
            d,
            _mm_setr_epi8(10, 1, 10, 1, 10, 1, 10, 1, 10, 1, 10, 1, 10, 1, 10, 1),
        );
        let d4 = _mm_madd_epi16(d2, _mm_setr_epi16(100, 1, 100, 1, 100, 1, 100, 1));
        let d4 = _mm_packus_epi32(d4, d4);
        let d8 = _mm_madd_epi16(d4, _mm_setr_epi16(10000, 1, 10000, 1, 10000, 1, 10000, 1));
        let hi = _mm_cvtsi128_si32(d8) as u32 as u64;
        let lo = _mm_extract_epi32::<1>(d8) as u32 as u64;
        let m = hi * 100_000_000 + lo;
        let mut e10 = -((nd - nint) as i32);
        if t.mend < t.end {
            e10 += exponent(p, t.mend + 1, t.end)?;
        }
        if m > (1u64 << 53) || !(-22..=22).contains(&e10) {
            return None;
        }
        let m = m as i64 as f64;
        let x = if e10 < 0 {
            m / P10[(-e10) as usize]
        } else {
            m * P10[e10 as usize]
        };
        Some(if t.neg { -x } else { x })
    }

    /// The token of the field [zs, ze) of a line whose first 64 bytes have
    /// the digit, dot and exponent-letter masks given, when it is
    /// [-]D+[.D*] in at most 15 bytes with at most 16 digits; None sends
    /// the field to [`number`].
    #[inline(always)]
    unsafe fn window_token(
        first: u8,
        zs: u32,
        ze: u32,
        digit: u64,
        dot: u64,
        exp: u64,
    ) -> Option<Token> {
        let neg = (first == b'-') as u32;
        let ds = zs + neg;
        let range = _bzhi_u64(!0, ze) & !_bzhi_u64(!0, ds);
        let dots = dot & range;
        let ok = range != 0
            && exp & range == 0
            && ((digit | dots) & range) == range
            && (dots & dots.wrapping_sub(1)) == 0
            && ze - zs < 16;
        if !ok {
            return None;
        }
        let has_dot = dots != 0;
        let dpos = if has_dot { dots.trailing_zeros() } else { ze };
        let nint = dpos - ds;
        let nd = range.count_ones() - has_dot as u32;
        (nint >= 1 && nd <= 16).then_some(Token {
            end: ze - zs,
            neg: neg == 1,
            nint,
            nd,
            has_dot,
            mend: ze - zs,
        })
    }

    /// Whether the number at `p` is at or above `threshold`, and its length.
    #[inline(always)]
    pub unsafe fn at_or_above(p: *const u8, threshold: f64) -> Option<(bool, u32)> {
        number(p).map(|(v, n)| (v >= threshold, n))
    }

    /// [+-]D{1,4} in bytes [i, end) of p.
    #[inline(always)]
    pub(super) unsafe fn exponent(p: *const u8, mut i: u32, end: u32) -> Option<i32> {
        let c = *p.add(i as usize);
        let minus = c == b'-';
        if minus || c == b'+' {
            i += 1;
        }
        if i >= end || end - i > 4 {
            return None;
        }
        let mut x = 0i32;
        while i < end {
            let d = (*p.add(i as usize)).wrapping_sub(b'0');
            if d > 9 {
                return None;
            }
            x = x * 10 + d as i32;
            i += 1;
        }
        Some(if minus { -x } else { x })
    }

    /// [`number`] on a byte string (tests): None when it is not taken.
    #[cfg(test)]
    pub fn number_of(s: &[u8]) -> Option<(f64, u32)> {
        if !available() {
            return None;
        }
        let mut b = [b' '; 32];
        b[..s.len().min(31)].copy_from_slice(&s[..s.len().min(31)]);
        // SAFETY: 32 readable bytes; the CPU has the features.
        unsafe { number_t(b.as_ptr()) }
    }

    #[cfg(test)]
    #[target_feature(enable = "avx2,bmi1,bmi2,popcnt,sse4.1,ssse3")]
    unsafe fn number_t(p: *const u8) -> Option<(f64, u32)> {
        number(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan<'a>(names: &'a [String], fields: &'a [Field], threshold: f64) -> LinePlan<'a> {
        LinePlan {
            fields,
            threshold,
            names,
        }
    }

    fn strings(s: &[&str]) -> Vec<String> {
        s.iter().map(|s| s.to_string()).collect()
    }

    /// Both kernels on the same text: identical values, counts, ends and errors.
    fn both(
        text: &[u8],
        n: usize,
        p: &LinePlan,
        ncols: usize,
    ) -> (Result<Lines, String>, Vec<Vec<f64>>, usize) {
        let run = |k: Kernel| {
            let mut cols = vec![Vec::new(); ncols];
            let mut out = Out {
                cols: &mut cols,
                count: 0,
            };
            let r = atom_lines(k, text, 0, n, p, &mut out);
            let c = out.count;
            (r, cols, c)
        };
        let s = run(Kernel::Scalar);
        for k in [Kernel::Avx2, Kernel::Avx512] {
            let f = run(k);
            assert_eq!(s.0, f.0, "result, {k:?}");
            assert_eq!(s.2, f.2, "count, {k:?}");
            for (a, b) in s.1.iter().zip(&f.1) {
                assert_eq!(a.len(), b.len(), "{k:?}");
                for (x, y) in a.iter().zip(b) {
                    assert_eq!(x.to_bits(), y.to_bits(), "{x} vs {y}, {k:?}");
                }
            }
        }
        s
    }

    /// Lines of 2 to 5 bytes: up to 32 newlines in a 64-byte block, past
    /// the two the newline index writes without a branch.
    #[test]
    fn blocks_of_many_short_lines_read_alike() {
        let mut r = Lcg(7);
        let (mut text, mut want) = (String::new(), Vec::new());
        while text.len() < 20_000 {
            // Single digits first: 32 lines a block.
            let digits = if text.len() < 4000 {
                1
            } else {
                1 + r.below(4) as u32
            };
            let v = r.below(10_000) as usize % 10usize.pow(digits);
            text += &format!("{v}\n");
            want.push(v as f64);
        }
        // Room past the last line for the kernels' window.
        let n = want.len();
        text += &"9 9 9 9 9 9 9 9 9 9 9 9 9 9 9 9 9 9 9 9\n".repeat(8);
        let names = strings(&["v"]);
        for fields in [vec![Field::Value(0)], vec![Field::CountAtOrAbove]] {
            let (lines, cols, count) = both(text.as_bytes(), n, &plan(&names, &fields, 500.0), 1);
            assert_eq!(lines, Ok(Lines::Done(text.len() - 8 * 40)));
            if fields[0] == Field::Value(0) {
                assert_eq!(cols[0], want);
            } else {
                assert_eq!(count, want.iter().filter(|&&v| v >= 500.0).count());
            }
        }
    }

    #[test]
    fn the_avx512_kernel_runs_here_or_says_why_not() {
        if !Kernel::here().contains(&Kernel::Avx512) {
            let msg = "this CPU lacks AVX-512 F/BW/DQ/VL/VBMI/VBMI2/BITALG or GFNI: the AVX-512 dump kernel is not tested";
            if std::env::var_os("LMPGRAN_REQUIRE_AVX512_VBMI").is_some() {
                panic!("{msg}");
            }
            eprintln!("WARNING: {msg}");
        }
    }

    #[test]
    fn the_avx2_kernel_runs_here_or_says_why_not() {
        if !Kernel::here().contains(&Kernel::Avx2) {
            let msg = "this CPU lacks AVX2/BMI2/SSE4.1: only the scalar dump kernel is tested";
            if std::env::var_os("LMPGRAN_REQUIRE_AVX2").is_some() {
                panic!("{msg}");
            }
            eprintln!("WARNING: {msg}");
        }
    }

    /// A small deterministic generator (no dependency for tests).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            self.0 >> 11
        }
        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
        /// 0..n in a random order (Fisher-Yates).
        fn order(&mut self, n: usize) -> Vec<usize> {
            let mut v: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = self.below(i as u64 + 1) as usize;
                v.swap(i, j);
            }
            v
        }
    }

    fn token(r: &mut Lcg) -> String {
        let mag = 10f64.powi(r.below(30) as i32 - 15);
        let x = (r.next() as f64 / (1u64 << 53) as f64 - 0.5) * mag;
        match r.below(14) {
            0 => format!("{x}"),
            1 => format!("{x:e}"),
            2 => format!("{x:.17e}"),
            3 => format!("{:.*}", r.below(12) as usize, x),
            4 => format!("{}", (x * 1e6) as i64),
            5 => [
                "0",
                "-0",
                "5.",
                ".5",
                "-.5",
                "1e5",
                "1E+05",
                "1e",
                "1e+",
                "-",
                ".",
                "+1",
                "inf",
                "nan",
                "-inf",
                "1.5.2",
                "1e99999",
                "0x10",
                "1,5",
                "1.5e-300",
                "9007199254740993",
                "9007199254740992",
                "123456789012345678",
                "00012",
                "1.e3",
                "1e-0004",
                "1e00004",
            ][r.below(27) as usize]
                .to_string(),
            6 => format!("{}e{}", r.below(1000), r.below(60) as i32 - 30),
            7 => format!("{x:.5}x"),
            _ => {
                // %g-like: 6 significant digits
                let s = format!("{x:.5e}");
                let (m, e) = s.split_once('e').unwrap();
                let e: i32 = e.parse().unwrap();
                if (-5..6).contains(&e) {
                    format!("{:.*}", (5 - e).max(0) as usize, x)
                } else {
                    format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
                }
            }
        }
    }

    #[test]
    fn the_fast_number_parser_agrees_with_fast_float_on_a_million_tokens() {
        if !Kernel::here().contains(&Kernel::Avx2) {
            return; // reported by the test above
        }
        let mut r = Lcg(33);
        let mut taken = 0;
        for _ in 0..1_000_000 {
            let t = token(&mut r);
            let reference = fast_float2::parse_partial::<f64, _>(t.as_bytes());
            if let Some((v, used)) = avx2::number_of(t.as_bytes()) {
                taken += 1;
                let (w, wused) = reference.unwrap_or_else(|_| panic!("fast parser took '{t}'"));
                assert_eq!(v.to_bits(), w.to_bits(), "'{t}': {v} vs {w}");
                assert_eq!(used as usize, wused, "'{t}'");
            }
        }
        // Most tokens are of the simple form.
        assert!(taken > 600_000, "only {taken} taken");
    }

    fn random_dump_lines(r: &mut Lcg, lines: usize, odd: bool) -> String {
        let mut s = String::new();
        for _ in 0..lines {
            let ncol = if odd && r.below(50) == 0 {
                r.below(12) as usize
            } else {
                9
            };
            for c in 0..ncol {
                if c > 0 {
                    s.push_str(if odd && r.below(40) == 0 { " \t " } else { " " });
                }
                if odd && r.below(200) == 0 {
                    s.push_str(["abc", "1.5x", "\r", "ITEM:", "1e5\r", "é"][r.below(6) as usize]);
                } else {
                    let t = token(r).replace('x', "");
                    let whole = matches!(fast_float2::parse_partial::<f64, _>(t.as_bytes()), Ok((_, n)) if n == t.len());
                    s.push_str(if whole || odd { &t } else { "0" });
                }
            }
            if odd && r.below(100) == 0 {
                s.push_str(&"7".repeat(r.below(200) as usize));
            }
            s.push('\n');
        }
        s
    }

    #[test]
    fn both_kernels_read_the_same_lines() {
        let names = strings(&["x", "y", "z", "vy", "vz", "fy", "fz", "v_timecopy", "id"]);
        let mut r = Lcg(7);
        let plans = [
            vec![Field::Skip, Field::Skip, Field::CountAtOrAbove],
            vec![
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
            ],
            vec![
                Field::Value(1),
                Field::Skip,
                Field::Skip,
                Field::Skip,
                Field::Skip,
                Field::Skip,
                Field::Skip,
                Field::Skip,
                Field::Value(0),
            ],
            vec![
                Field::Value(2),
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
            ],
            // More than four stored: the AVX-512 kernel's per-field path.
            vec![
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
                Field::Skip,
                Field::Value(4),
                Field::Value(5),
            ],
        ];
        for round in 0..60 {
            let odd = round % 3 == 2;
            let text = random_dump_lines(&mut r, 3000, odd);
            for fields in &plans {
                let t = [-20.0, 0.0, -0.0, 1.0, 99.5, -1e-3, 1e5, -100.0][r.below(8) as usize];
                let p = plan(&names, fields, t);
                let (res, cols, _) = both(text.as_bytes(), 3000, &p, 6);
                if !odd {
                    assert_eq!(res, Ok(Lines::Done(text.len())));
                    assert!(cols.iter().take(1).all(|c| c.len() == 3000 || c.is_empty()));
                }
                // Cut anywhere: still the same answers.
                let cut = r.below(text.len() as u64) as usize;
                let _ = both(&text.as_bytes()[..cut], 3000, &p, 6);
            }
        }
    }

    #[test]
    fn lines_as_lammps_writes_them_take_the_fast_path() {
        if !Kernel::here().contains(&Kernel::Avx2) {
            return;
        }
        let names = strings(&["x", "y", "z", "vy", "vz", "fy", "fz", "v_timecopy", "id"]);
        let mut r = Lcg(11);
        let mut text = String::new();
        let g = |r: &mut Lcg| {
            // C's %g of a value of magnitude 1e-6 .. 1e4, and plain zeros.
            let x =
                (r.next() as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi(r.below(11) as i32 - 6);
            let s = format!("{x:.5e}");
            let (m, e) = s.split_once('e').unwrap();
            let e: i32 = e.parse().unwrap();
            // %g drops trailing zeros, in the exponent form too.
            let trim = |t: String| {
                if t.contains('.') {
                    t.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    t
                }
            };
            if (-4..6).contains(&e) {
                trim(format!("{:.*}", (5 - e).max(0) as usize, x))
            } else {
                let m = trim(m.to_string());
                format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
            }
        };
        for i in 0..5000 {
            let cols: Vec<String> = (0..8).map(|_| g(&mut r)).collect();
            text.push_str(&format!("{} {}\n", cols.join(" "), i + 1));
        }
        let plans: [&[Field]; 2] = [
            &[Field::Skip, Field::Skip, Field::CountAtOrAbove],
            &[
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
            ],
        ];
        for fields in plans {
            avx2::SLOW_LINES.with(|c| c.set(0));
            avx512::HANDED_ON.with(|c| c.set(0));
            avx512::TAKEN.with(|c| c.set(0));
            let p = plan(&names, fields, 0.0);
            let (res, _, _) = both(text.as_bytes(), 5000, &p, 4);
            assert_eq!(res, Ok(Lines::Done(text.len())));
            // The AVX-512 kernel takes the lines of four stored values, but
            // for the few whose fourth field ends past their 64th byte.
            if fields.len() == 5 && Kernel::here().contains(&Kernel::Avx512) {
                let taken = avx512::TAKEN.with(|c| c.get());
                let handed_on = avx512::HANDED_ON.with(|c| c.get());
                eprintln!("AVX-512 kernel: {taken} lines taken, {handed_on} handed on");
                assert!(taken >= 4950, "the AVX-512 kernel read only {taken} lines");
            }
            let slow = avx2::SLOW_LINES.with(|c| c.get());
            // Only the last lines (within 128 bytes of the end) are read by the scalar kernel.
            assert!(
                slow <= 4,
                "{slow} of 5000 lines were not read by the AVX2 kernel"
            );
        }
    }

    /// Lines of %g numbers without an exponent (as the A.1 dump's), with
    /// here and there one of 9 to 12 significant digits, leading zeros,
    /// zeros and minus zeros: read two lines at a time where both lines'
    /// numbers have at most 8 digits from their first nonzero one, and
    /// every value the one the text spells.
    #[test]
    fn lines_of_short_numbers_are_read_two_at_a_time() {
        if !Kernel::here().contains(&Kernel::Avx512) {
            eprintln!(
                "WARNING: no AVX-512 VBMI2/BITALG/GFNI here: two lines at a time are not tested"
            );
            return;
        }
        let names = strings(&["x", "y", "z", "vy", "vz", "fy", "fz", "v_timecopy", "id"]);
        let mut r = Lcg(23);
        let number = |r: &mut Lcg| -> String {
            let u = r.next() as f64 / (1u64 << 53) as f64;
            let sign = if r.below(2) == 0 { "-" } else { "" };
            match r.below(40) {
                0 => "0".into(),
                1 => "-0".into(),
                2 => format!("{sign}0.000{}", 100_000 + r.below(900_000)),
                // 9 to 12 significant digits: not of 8-digit lanes.
                3 => format!(
                    "{sign}{}.{}",
                    1 + r.below(9),
                    10_000_000 + r.below(90_000_000_000)
                ),
                4 => format!("{}", r.below(100_000_000)),
                _ => {
                    let e = r.below(9) as i32 - 3;
                    let x = u * 10f64.powi(e);
                    let t = format!("{sign}{:.*}", (5 - e).clamp(0, 9) as usize, x);
                    let t = t.trim_end_matches('0').trim_end_matches('.');
                    if t.is_empty() || t == "-" {
                        "0".into()
                    } else {
                        t.to_string()
                    }
                }
            }
        };
        let mut text = String::new();
        for i in 0..6001 {
            let cols: Vec<String> = (0..8).map(|_| number(&mut r)).collect();
            text.push_str(&format!("{} {}\n", cols.join(" "), i + 1));
        }
        let want: Vec<Vec<f64>> = (0..9)
            .map(|c| {
                text.lines()
                    .map(|l| l.split(' ').nth(c).unwrap().parse::<f64>().unwrap())
                    .collect()
            })
            .collect();
        let plans: [&[Field]; 3] = [
            &[
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
            ],
            &[Field::Skip, Field::Value(0), Field::Value(1)],
            &[
                Field::Value(2),
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
            ],
        ];
        for fields in plans {
            avx512::PAIRED.with(|c| c.set(0));
            let (res, cols, _) = both(text.as_bytes(), 6001, &plan(&names, fields, 0.0), 4);
            assert_eq!(res, Ok(Lines::Done(text.len())));
            for (j, f) in fields.iter().enumerate() {
                if let Field::Value(k) = f {
                    assert!(
                        cols[*k]
                            .iter()
                            .zip(&want[j])
                            .all(|(a, b)| a.to_bits() == b.to_bits()),
                        "column {j} of {fields:?}"
                    );
                    assert_eq!(cols[*k].len(), 6001);
                }
            }
            let paired = avx512::PAIRED.with(|c| c.get());
            eprintln!("{fields:?}: {paired} of 6001 lines read two at a time");
            // A line of four numbers has one too long in 1 - (39/40)^4 of
            // lines, and its neighbour is then read alone.
            assert!(
                paired >= 4800,
                "only {paired} of 6001 lines read two at a time"
            );
        }
    }

    #[test]
    fn plans_ending_in_skipped_fields_or_storing_a_column_twice_read_alike() {
        // A line short of a trailing skipped field is a short line; two
        // fields into one column interleave line by line.
        let names = strings(&["x", "y", "z"]);
        let mut text = "1.5 2\n".repeat(100);
        text.push_str(&"1 2 3\n".repeat(40));
        let p = plan(&names, &[Field::Value(0), Field::Skip, Field::Skip], 0.0);
        let (res, cols, _) = both(text.as_bytes(), 140, &p, 1);
        assert_eq!(res, Err("a short atom line".into()));
        assert_eq!(cols[0].len(), 1);
        let mut text = "1 2 3\n".repeat(50);
        text.push_str(&"1.5 2\n".repeat(50));
        let p = plan(&names, &[Field::Value(0), Field::Value(0)], 0.0);
        let (res, cols, _) = both(text.as_bytes(), 100, &p, 1);
        assert_eq!(res, Ok(Lines::Done(text.len())));
        assert_eq!(&cols[0][..4], &[1.0, 2.0, 1.0, 2.0]);
    }

    #[test]
    fn long_integers_in_a_counted_column_are_parsed_not_bounded() {
        // 16 digits: -9999999999999999 rounds onto -1e16, outside the
        // bounds of 16-digit integers; such fields are parsed.
        let names = strings(&["x", "y", "z"]);
        let p_fields = [Field::Skip, Field::Skip, Field::CountAtOrAbove];
        for z in [
            "-1234567890123456",
            "-9999999999999999",
            "-1000000000000000",
            "999999999999999",
            "-999999999999999",
        ] {
            let text = format!("1 2 {z}\n").repeat(100);
            for t in [-1e16, -1e15, 1e15, -1e15 + 1.0] {
                let (res, _, count) = both(text.as_bytes(), 100, &plan(&names, &p_fields, t), 0);
                assert_eq!(res, Ok(Lines::Done(text.len())));
                let v: f64 = z.parse().unwrap();
                assert_eq!(count, if v >= t { 100 } else { 0 }, "{z} vs {t}");
            }
        }
    }

    #[test]
    fn a_header_inside_the_atom_lines_cuts_the_frame_short() {
        let names = strings(&["x", "y", "z"]);
        let mut text = String::new();
        for i in 0..500 {
            text.push_str(&format!("{i}.5 2 {}\n", i as f64 - 250.0));
        }
        text.push_str("ITEM: TIMESTEP\n100\n");
        text.push_str(&" ".repeat(300));
        let p = plan(
            &names,
            &[Field::Skip, Field::Skip, Field::CountAtOrAbove],
            0.0,
        );
        let (res, _, count) = both(text.as_bytes(), 600, &p, 0);
        assert_eq!(res, Ok(Lines::Truncated));
        assert_eq!(count, 250);
        let (res, _, count) = both(text.as_bytes(), 500, &p, 0);
        assert_eq!(res, Ok(Lines::Done(text.find("ITEM").unwrap())));
        assert_eq!(count, 250);
    }

    #[test]
    fn errors_name_the_column_and_the_short_line() {
        let names = strings(&["x", "y", "z"]);
        let p = plan(
            &names,
            &[Field::Value(0), Field::Skip, Field::Value(1)],
            0.0,
        );
        let mut text = "1 2 3\n".repeat(400);
        text.push_str("1 2 zz\n");
        text.push_str(&"1 2 3\n".repeat(400));
        let (res, _, _) = both(text.as_bytes(), 801, &p, 2);
        assert_eq!(res, Err("column `z` holds 'zz', not a number".into()));
        let mut text = "1 2 3\n".repeat(400);
        text.push_str("1 2\n");
        text.push_str(&"1 2 3\n".repeat(400));
        let (res, _, _) = both(text.as_bytes(), 801, &p, 2);
        assert_eq!(res, Err("a short atom line".into()));
    }

    // Hostile lines: every kernel against the scalar one.

    fn hostile_field(r: &mut Lcg, h: u64) -> Vec<u8> {
        let hostile: &[u8] = &[
            0x00, 0x01, b'\r', 0x0b, 0x0c, 0x7f, 0x80, 0xa0, 0xae, 0xb0, 0xb5, 0xb9, 0xc5, 0xe5,
            0xad, 0x8a, 0x89, 0xff, b'.', b'-', b'+', b'e', b'E', b'x', b'I', b',', b'd', b'i',
            b'n',
        ];
        let mut f = Vec::new();
        match r.below(10 * h) {
            0 => {
                // pure garbage
                for _ in 0..r.below(20) + 1 {
                    f.push(if r.below(2) == 0 {
                        hostile[r.below(hostile.len() as u64) as usize]
                    } else {
                        b"0123456789.-eE+"[r.below(15) as usize]
                    });
                }
            }
            _ => {
                // near-valid numbers
                match r.below(6) {
                    0 => f.push(b'-'),
                    1 if r.below(4) == 0 => f.push(b'+'),
                    _ => {}
                }
                let nd = match r.below(4 + h) {
                    0 => r.below(18),
                    1 => 13 + r.below(5),
                    _ => 1 + r.below(8),
                };
                let dot = if r.below(3) == 0 {
                    None
                } else {
                    Some(r.below(nd + 1))
                };
                for i in 0..nd {
                    if dot == Some(i) {
                        f.push(b'.');
                    }
                    f.push(b'0' + r.below(10) as u8);
                }
                if dot == Some(nd) {
                    f.push(b'.');
                }
                if r.below(2 + h) == 0 {
                    f.push(if r.below(2) == 0 { b'e' } else { b'E' });
                    match r.below(3) {
                        0 => f.push(b'-'),
                        1 => f.push(b'+'),
                        _ => {}
                    }
                    let ne = match r.below(5) {
                        0 => r.below(7),
                        _ => 1 + r.below(2),
                    };
                    for _ in 0..ne {
                        let m = if r.below(2) == 0 { 3 } else { 10 };
                        f.push(b'0' + r.below(m) as u8);
                    }
                }
                // mutations
                if r.below(4 * h) == 0 {
                    for _ in 0..1 + r.below(2) {
                        let b = hostile[r.below(hostile.len() as u64) as usize];
                        let at = r.below(f.len() as u64 + 1) as usize;
                        match r.below(3) {
                            0 if at < f.len() => f[at] = b,
                            1 if at < f.len() => {
                                f.remove(at);
                            }
                            _ => f.insert(at, b),
                        }
                    }
                }
                if f.is_empty() {
                    f.push(b'0');
                }
            }
        }
        // a field must not contain spaces, tabs, newlines
        for b in f.iter_mut() {
            if *b == b' ' || *b == b'\t' || *b == b'\n' {
                *b = b'x';
            }
        }
        f
    }

    fn separators(r: &mut Lcg) -> Vec<u8> {
        let n = if r.below(4) == 0 { 1 + r.below(4) } else { 1 };
        (0..n)
            .map(|_| if r.below(5) == 0 { b'\t' } else { b' ' })
            .collect()
    }

    fn hostile_line(r: &mut Lcg, nfields: usize, h: u64) -> Vec<u8> {
        let mut l = Vec::new();
        if r.below(8) == 0 {
            l.extend(separators(r));
        }
        let nf = if r.below(10 * h) == 0 {
            r.below(nfields as u64 + 3) as usize
        } else {
            nfields + r.below(3) as usize
        };
        for i in 0..nf {
            if i > 0 {
                l.extend(separators(r));
            }
            if r.below(12) == 0 {
                // a long skipped-like field: pushes later fields to the window's end
                let k = r.below(50) as usize;
                l.extend(std::iter::repeat_n(b'7', k));
            } else {
                l.extend(hostile_field(r, h));
            }
        }
        match r.below(10 * h) {
            0 => l.extend(separators(r)),
            1 => l.push(b'\r'),
            _ => {}
        }
        l
    }

    fn random_plan(r: &mut Lcg) -> Vec<Field> {
        let nv = 1 + r.below(8) as usize;
        let len = nv
            + if r.below(3) == 0 {
                0
            } else {
                r.below(6) as usize
            };
        let mut fields = vec![Field::Skip; len];
        // the last field stored mostly (Wide needs it)
        let mut chosen: Vec<usize> = r.order(len)[..nv].to_vec();
        if r.below(6) != 0 && !chosen.contains(&(len - 1)) {
            chosen[0] = len - 1;
        }
        let colsv = r.order(8);
        for (i, &p) in chosen.iter().enumerate() {
            fields[p] = Field::Value(colsv[i]);
        }
        if r.below(40) == 0 {
            fields.push(Field::CountAtOrAbove);
        }
        if r.below(40) == 0 {
            fields.push(Field::Skip);
        }
        fields
    }

    /// [`both`] on a plan of `fields` (columns 0..8, threshold 0.5).
    fn all_kernels_agree(text: &[u8], n: usize, fields: &[Field]) {
        let names: Vec<String> = (0..fields.len()).map(|i| format!("c{i}")).collect();
        let _ = both(text, n, &plan(&names, fields, 0.5), 8);
    }

    #[cfg(unix)]
    extern "C" {
        // POSIX; 0 for PROT_NONE.
        fn mprotect(addr: *mut std::ffi::c_void, len: usize, prot: i32) -> i32;
    }

    /// Texts that end right before a page that cannot be read: a kernel
    /// reading past its text's end faults.
    #[cfg(unix)]
    #[test]
    fn no_kernel_reads_past_the_end_of_its_text() {
        let page = 4096;
        let mut map = memmap2::MmapMut::map_anon(5 * page).unwrap();
        let base = map.as_mut_ptr();
        // SAFETY: the last page of the map is made unreadable; nothing but
        // a kernel's overread touches it, and the map outlives the test.
        let protected = unsafe { mprotect(base.add(4 * page) as *mut _, page, 0) };
        assert_eq!(protected, 0);
        let mut r = Lcg(77);
        for _ in 0..20000 {
            let fields = random_plan(&mut r);
            let h = [1u64, 3, 10][r.below(3) as usize];
            let mut text = Vec::new();
            let nl = r.below(60) as usize;
            for _ in 0..nl {
                text.extend(hostile_line(&mut r, fields.len(), h));
                if r.below(30) != 0 || text.len() > 3 * page {
                    text.push(b'\n');
                }
            }
            if r.below(2) == 0 {
                text.extend(hostile_line(&mut r, fields.len(), h));
            }
            text.truncate(4 * page);
            let len = text.len();
            // SAFETY: the text's bytes end where the unreadable page begins,
            // inside the four readable pages.
            let dst = unsafe { std::slice::from_raw_parts_mut(base.add(4 * page - len), len) };
            dst.copy_from_slice(&text);
            // SAFETY: as above.
            let t: &[u8] = unsafe { std::slice::from_raw_parts(base.add(4 * page - len), len) };
            all_kernels_agree(t, nl + 1, &fields);
        }
    }

    #[test]
    fn numbers_at_every_place_of_the_window_read_alike() {
        let nums: Vec<String> = {
            let mut v: Vec<String> = [
                "1",
                "-1",
                "0",
                "-0",
                "5.",
                "-5.",
                "1.5",
                "-0.25",
                "1e-5",
                "1E-05",
                "-1.5e-3",
                "1e-22",
                "1e-23",
                "1.5e-21",
                "1.5e-22",
                "1e0",
                "1e-0",
                "1e+0",
                "1e5",
                "1e",
                "1e-",
                "1e+",
                "-",
                ".",
                "-.",
                "1..2",
                "1.2.3",
                "--1",
                "-+1",
                "+1",
                "1-",
                "1e-5e",
                "1e-5.",
                "1e--5",
                "1ee5",
                "1e-00005",
                "1e-0005",
                "0e-9999",
                "00000000000001",
                "-0000000000000.1",
                "123456789012345",
                "-12345678901234",
                "1234567890123456",
                "-123456789012345",
                "12345678901234.",
                "1.2345678901234",
                "1.23456789012345",
                "-1.2345678901234",
                "999999999999999",
                "9007199254740993",
                "1.234567890e-10",
                "-1.23456789e-10",
                "1.2345678901e-10",
                "12345678901e-22",
                "1234567890123e-9",
                "1.e-3",
                "-0.e-0",
                "0.000000000001",
                "-0.00000000000001",
                "1\r",
                "1\x00",
                "1\u{80}",
                "\u{b5}",
                "1x",
                "x1",
                "I1",
                "1,5",
                "inf",
                "-nan",
                "0x10",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            for d in 1..=17 {
                v.push("7".repeat(d));
                v.push(format!("-{}", "3".repeat(d)));
                v.push(format!("{}.{}", "1".repeat(d / 2), "2".repeat(d - d / 2)));
            }
            v
        };
        let tails = [
            "",
            " ",
            " 1",
            "\r",
            "\t",
            "  x",
            " 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17",
        ];
        let pad = b"1 2 3 4 5 6 7 8 9 10 11 12 13 14\n".repeat(8);
        let plans: Vec<Vec<Field>> = vec![
            vec![Field::Skip, Field::Value(0)],
            vec![Field::Skip, Field::Value(0), Field::Value(1)],
            vec![
                Field::Skip,
                Field::Value(3),
                Field::Skip,
                Field::Value(1),
                Field::Value(2),
            ],
            vec![
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
                Field::Value(4),
            ],
            vec![
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
                Field::Value(4),
                Field::Value(5),
                Field::Value(6),
                Field::Value(7),
            ],
            vec![
                Field::Value(7),
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
                Field::Value(4),
                Field::Value(5),
                Field::Skip,
                Field::Value(6),
            ],
        ];
        let mut n = 0;
        let mut r = Lcg(5);
        for fields in &plans {
            let nv = fields.len() - 1;
            for k in 0..72 {
                for num in &nums {
                    for tail in tails {
                        // The number under test in a random stored place, others plain.
                        let at = r.below(nv as u64) as usize;
                        let mut line = "7".repeat(k.max(1));
                        if k == 0 {
                            line = "-".into();
                        }
                        for i in 0..nv {
                            line.push(if r.below(8) == 0 { '\t' } else { ' ' });
                            if i == at {
                                line.push_str(num);
                            } else {
                                line.push_str(["1.5", "-2", "3e-2", "0"][r.below(4) as usize]);
                            }
                        }
                        line.push_str(tail);
                        let mut text = line.clone().into_bytes();
                        text.push(b'\n');
                        text.extend_from_slice(&pad);
                        n += 1;
                        all_kernels_agree(&text, 1, fields);
                        // the same line repeated (batches), and 33 lines
                        let mut t2 = Vec::new();
                        for _ in 0..33 {
                            t2.extend_from_slice(line.as_bytes());
                            t2.push(b'\n');
                        }
                        t2.extend_from_slice(&pad);
                        all_kernels_agree(&t2, 33, fields);
                    }
                }
            }
        }
        assert!(n > 300_000, "{n} lines");
    }
}
