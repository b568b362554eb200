//! The AVX-512 line kernel (AVX-512 F, BW, DQ, VL, VBMI, VBMI2, BITALG and
//! GFNI): the stored values of a line, four at a time. A batch of lines
//! goes through three stages, each a loop of independent lines, so the core
//! overlaps many lines instead of waiting on one line's long chain:
//!
//! 1. fields: from the line's first 64 bytes, a mask of field starts,
//!    compressed into a list and permuted into the byte indices with which
//!    one more permutation gathers stored field i into 16-byte lane i; the
//!    lanes' bytes classed by a table (separator, digit, dot, letter, sign)
//!    and the class bits transposed into a mask per class (GFNI);
//! 2. forms: eight lines' masks at once, a field to each 16-bit element,
//!    give each field's end, sign, dot and exponent letter, check its form,
//!    count (vpopcntw) its digits and fraction digits, mark the bytes
//!    its digits take once right-aligned in their lane;
//! 3. values, line by line: the digits (dot and sign dropped) packed by
//!    one compress and spread to the right ends of their lanes by one
//!    expand, three multiply-adds make the integers, one division by an
//!    exact power of ten rounds each value as `fast-float2` does. (Placing
//!    the digits by one permutation, from byte indices worked out per line,
//!    took 5-8 % longer a line.) Leading zeros are left out, so that a `%g`
//!    number has at most 6 digits: two lines of at most four such values
//!    (at most 8 digits each) share one vector of 8-byte lanes, one chain
//!    of multiply-adds and one division. This made a `waves` line 8 %
//!    faster (benches/scan.rs, 10 alternating runs: median 12.24 ns
//!    against 13.30).
//!
//! A line is taken when every stored field ends in its first 64 bytes and
//! is [-]D+[.D*][(e|E)[+-]D{1,4}] in at most 15 bytes, scaled by 1e-22 to 1;
//! any other line goes to the AVX2 line kernel. Five to eight stored values
//! are two groups of four lanes.

use super::avx2::{exponent, P10};
use super::{Field, LinePlan, Out};
use std::arch::x86_64::*;
use std::sync::OnceLock;

pub fn available() -> bool {
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        super::avx2::available()
            && is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("avx512dq")
            && is_x86_feature_detected!("avx512vl")
            && is_x86_feature_detected!("avx512vbmi")
            && is_x86_feature_detected!("avx512vbmi2")
            && is_x86_feature_detected!("avx512bitalg")
            && is_x86_feature_detected!("gfni")
    })
}

/// Values a line may store: two groups of four lanes.
const MAX_VALUES: usize = 8;
const GROUPS: usize = 2;

#[cfg(test)]
thread_local! {
    /// Lines the AVX-512 kernel read, and handed to the AVX2 one (tests).
    pub static TAKEN: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    pub static HANDED_ON: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    /// Lines whose values were made two lines at a time (tests).
    pub static PAIRED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// The stored fields of a plan: which column each fills, and the byte
/// permutations that start 16-byte lane i of group g at the start of
/// stored field 4g + i, from the compressed list of a line's field starts.
pub struct Wide {
    col: [usize; MAX_VALUES],
    n: usize,
    /// The last stored field (every stored field must end in the window).
    last: u32,
    lane_field: [[u8; 64]; GROUPS],
}

impl Wide {
    /// For a plan of skipped and stored fields only, ending in a stored
    /// one, one to eight stored in distinct columns, all in the first 64
    /// fields (a line is taken when it has the plan's fields).
    pub fn new(plan: &LinePlan) -> Option<Wide> {
        if plan.fields.len() > 64 || plan.fields.last() == Some(&Field::Skip) {
            return None;
        }
        let mut field = Vec::new();
        let mut col = [0; MAX_VALUES];
        for (j, f) in plan.fields.iter().enumerate() {
            match f {
                Field::Skip => {}
                Field::Value(k) if field.len() < MAX_VALUES && !col[..field.len()].contains(k) => {
                    col[field.len()] = *k;
                    field.push(j as u8);
                }
                _ => return None,
            }
        }
        let (&last, n) = (field.last()?, field.len());
        let mut lane_field = [[0u8; 64]; GROUPS];
        for (g, lanes) in lane_field.iter_mut().enumerate() {
            for (j, b) in lanes.iter_mut().enumerate() {
                // Lanes past the last value read the group's first field (or
                // any): their bytes are not used.
                let i = 4 * g + j / 16;
                *b = field[if i < n { i } else { (4 * g).min(n - 1) }];
            }
        }
        Some(Wide {
            col,
            n,
            last: last as u32,
            lane_field,
        })
    }
}

/// Lines read at once: each stage's lines are independent, so the core
/// overlaps many of them instead of waiting on one line's long chain.
pub const BATCH: usize = 32;

/// Units of a batch: a line's group of four fields is unit G·l + g (G
/// groups a line).
const UNITS: usize = BATCH * GROUPS;

/// The values of a batch of lines, and which lines were taken.
pub struct Batch {
    /// Bit l: line l was taken.
    pub taken: u64,
    /// By value, then line: a column's values of a batch lie together.
    pub values: [[f64; BATCH]; MAX_VALUES],
    lanes: [[Lanes; GROUPS]; BATCH],
    /// By unit, the bytes of its gathered lanes that are field ends
    /// (space, tab, newline), digits, dots, exponent letters and minus
    /// signs, a 64-bit mask each (stage 1; three unused), for stage 2 to
    /// gather eight units' at once.
    masks: [[u64; 8]; UNITS],
    /// By unit (stage 2): bytes 0..3 its lanes' fraction digits, 4..7 their
    /// minus signs (0 or 1).
    counts: [[u8; 8]; UNITS],
    /// By unit, for lanes with an exponent: the letter and the field's end
    /// (a bit each per 16-bit lane).
    letters: [u64; UNITS],
    field_ends: [u64; UNITS],
    /// By unit (stage 2): the bytes of its lanes that are mantissa digits,
    /// and the bytes they take once right-aligned in their lanes.
    digit_bits: [u64; UNITS],
    placed_bits: [u64; UNITS],
    /// By unit (stage 2): the bytes its digits take once right-aligned in
    /// 8-byte lanes, lane i bits 8i..8i+7 (when each has at most 8).
    placed_narrow: [u32; UNITS],
    /// Bit u: unit u is not of the form taken; unit u has an exponent.
    bad: u64,
    with_exp: u64,
    /// Bit u: unit u is of the form taken, without an exponent, and each
    /// of its values has at most 8 digits from its first nonzero one.
    narrow: u64,
}

/// Four fields of a line, gathered: 16-byte lane i holds the bytes from
/// field i's start (stage 1).
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Lanes([u8; 64]);

/// How to read four values of a unit from its lanes: which bytes are its
/// digits (sign, dot, exponent and leading zeros left out) and where they
/// go, right-aligned in their lanes; their divisors and which are negative.
struct Digits {
    digits: u64,
    placed: u64,
    divisor: __m256d,
    neg: u8,
}

impl Batch {
    pub fn new() -> Batch {
        Batch {
            taken: 0,
            values: [[0.0; BATCH]; MAX_VALUES],
            lanes: [[Lanes([0; 64]); GROUPS]; BATCH],
            masks: [[0; 8]; UNITS],
            counts: [[0; 8]; UNITS],
            letters: [0; UNITS],
            field_ends: [0; UNITS],
            digit_bits: [0; UNITS],
            placed_bits: [0; UNITS],
            placed_narrow: [0; UNITS],
            bad: 0,
            with_exp: 0,
            narrow: 0,
        }
    }
}

/// Appends the values of the taken lines `lines` of `b` to their columns.
pub fn append(w: &Wide, b: &Batch, lines: std::ops::Range<usize>, out: &mut Out) {
    // A whole batch (most of them) copied by a copy of known length, in
    // line: no call to memcpy a column.
    let whole = lines == (0..BATCH);
    for i in 0..w.n {
        let col = &mut out.cols[w.col[i]];
        if whole {
            col.extend_from_slice(&b.values[i]);
        } else {
            col.extend_from_slice(&b.values[i][lines.clone()]);
        }
    }
}

/// A batch's lines in the text at `ptr`: the first starts at `first`, and
/// they end at the newlines `ends`, offsets from `pos`.
pub struct BatchLines<'a> {
    pub ptr: *const u8,
    pub first: usize,
    pub pos: usize,
    pub ends: &'a [u32],
}

/// Reads the lines `at` (at most [`BATCH`]; 64 bytes readable from each
/// start) into `b`: bit l of `b.taken` says whether line l was, and then
/// `b.values[..][l]` holds its values in field order.
#[target_feature(
    enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512vbmi,avx512vbmi2,avx512bitalg,gfni,bmi1,bmi2,popcnt"
)]
pub unsafe fn read_batch(w: &Wide, at: BatchLines, b: &mut Batch) {
    let ends = &at.ends[..at.ends.len().min(BATCH)];
    let at = BatchLines { ends, ..at };
    // A fixed group count keeps the stages' loops simple.
    if w.n <= 4 {
        stages::<1>(w, &at, b);
    } else {
        stages::<2>(w, &at, b);
    }
    #[cfg(test)]
    {
        let taken = b.taken.count_ones() as usize;
        TAKEN.with(|c| c.set(c.get() + taken));
        HANDED_ON.with(|c| c.set(c.get() + ends.len() - taken));
    }
}

#[inline(always)]
unsafe fn stages<const G: usize>(w: &Wide, at: &BatchLines, b: &mut Batch) {
    let BatchLines {
        ptr,
        first,
        pos,
        ends,
    } = *at;
    let lanes = |g: usize| (w.n - 4 * g).min(4) as u32;
    let mut s = first;
    b.taken = 0;
    for (l, &e) in ends.iter().enumerate() {
        let e = pos + e as usize;
        b.taken |= (starts::<G>(w, ptr.add(s), e - s, l, b) as u64) << l;
        s = e + 1;
    }
    forms::<G>(w, ends.len() * G, b);
    // The digits' places and the values, unit by unit (the values of a
    // line's first group are left unused when its second is not taken);
    // two lines of at most four values of at most 8 digits at once.
    let n = ends.len();
    let mut l = 0;
    while l < n {
        if G == 1 && l + 1 < n && ((b.narrow & b.taken) >> l) & 3 == 3 {
            two_lines(l, b);
            #[cfg(test)]
            PAIRED.with(|c| c.set(c.get() + 2));
            l += 2;
            continue;
        }
        if (b.taken >> l) & 1 == 1 {
            for g in 0..G {
                let u = G * l + g;
                let digits = if (b.bad >> u) & 1 == 0 {
                    shape(l, g, u, lanes(g), b)
                } else {
                    None
                };
                match digits {
                    Some(d) => values(l, g, &d, b),
                    None => {
                        b.taken &= !(1 << l);
                        break;
                    }
                }
            }
        }
        l += 1;
    }
}

/// The stored fields of the line at `p` (`len` bytes before its newline),
/// gathered into the 16-byte lanes of line `l` of `b`; false when one is
/// missing or may end past the line's first 64 bytes.
#[inline(always)]
unsafe fn starts<const G: usize>(
    w: &Wide,
    p: *const u8,
    len: usize,
    l: usize,
    b: &mut Batch,
) -> bool {
    if *p == b'I' {
        return false; // a header: the frame is cut short
    }
    let v = _mm512_loadu_si512(p as *const _);
    let byte = |c: u8| _mm512_set1_epi8(c as i8);
    let ws = _mm512_cmpeq_epi8_mask(v, byte(b' ')) | _mm512_cmpeq_epi8_mask(v, byte(b'\t'));
    let in_line = _bzhi_u64(!0, len.min(64) as u32);
    let starts = !ws & ((ws << 1) | 1) & in_line;
    // Every field present and ending in the window: another field starts
    // after the last one, or the line ends in it.
    let fields = starts.count_ones();
    if fields <= w.last || (len >= 64 && fields <= w.last + 1) {
        return false;
    }
    let at = _mm512_set_epi64(
        0x3f3e3d3c3b3a3938,
        0x3736353433323130,
        0x2f2e2d2c2b2a2928,
        0x2726252423222120,
        0x1f1e1d1c1b1a1918,
        0x1716151413121110,
        0x0f0e0d0c0b0a0908,
        0x0706050403020100,
    );
    let listed = _mm512_maskz_compress_epi8(starts, at);
    for g in 0..G {
        let from = _mm512_permutexvar_epi8(
            _mm512_loadu_si512(w.lane_field.get_unchecked(g).as_ptr() as *const _),
            listed,
        );
        // Lane i: the 16 bytes from field i's start.
        let lanes = _mm512_permutexvar_epi8(_mm512_add_epi8(from, iota()), v);
        let u = G * l + g;
        _mm512_storeu_si512(
            b.masks.get_unchecked_mut(u).as_mut_ptr() as *mut _,
            classes(lanes),
        );
        _mm512_storeu_si512(
            b.lanes
                .get_unchecked_mut(l)
                .get_unchecked_mut(g)
                .0
                .as_mut_ptr() as *mut _,
            lanes,
        );
    }
    true
}

/// The byte masks of `x` that [`forms`] reads: 64-bit word k of the result
/// has bit j set where byte j of `x` is of class k: 0 a field end (space,
/// tab, newline), 1 a digit, 2 a dot, 3 an exponent letter (e, E), 4 a
/// minus sign, 5 a zero digit. Six vector instructions and one store, in
/// place of seven compares into mask registers, their ORs and five mask
/// stores: classing took 1.5 ns a line instead of 2.2 (benches/scan.rs,
/// stage 1 alone).
#[inline(always)]
unsafe fn classes(x: __m512i) -> __m512i {
    // A class bit per byte from a table of the 128 ASCII bytes (others: 0).
    let c = _mm512_and_si512(
        _mm512_permutex2var_epi8(
            _mm512_loadu_si512(CLASS.as_ptr() as *const _),
            x,
            _mm512_loadu_si512(CLASS.as_ptr().add(64) as *const _),
        ),
        _mm512_shuffle_epi8(_mm512_set1_epi8(-1), x),
    );
    // Each 8x8 block of bits transposed: byte k of word w holds class k's
    // bits of bytes 8w..8w+7 (affine with the data as the matrix), then
    // each byte's bits reversed into byte order.
    let t =
        _mm512_gf2p8affine_epi64_epi8::<0>(_mm512_set1_epi64(0x8040_2010_0804_0201u64 as i64), c);
    let t =
        _mm512_gf2p8affine_epi64_epi8::<0>(t, _mm512_set1_epi64(0x8040_2010_0804_0201u64 as i64));
    // Word k: byte k of every word.
    _mm512_permutexvar_epi8(_mm512_loadu_si512(BY_CLASS.as_ptr() as *const _), t)
}

const CLASS: [u8; 128] = {
    let mut t = [0u8; 128];
    t[b' ' as usize] = 1;
    t[b'\t' as usize] = 1;
    t[b'\n' as usize] = 1;
    let mut d = b'0';
    while d <= b'9' {
        t[d as usize] = 2;
        d += 1;
    }
    t[b'0' as usize] = 2 | 32;
    t[b'.' as usize] = 4;
    t[b'e' as usize] = 8;
    t[b'E' as usize] = 8;
    t[b'-' as usize] = 16;
    t
};

/// Byte 8k + w of the result is byte 8w + k.
const BY_CLASS: [u8; 64] = {
    let mut t = [0u8; 64];
    let mut i = 0;
    while i < 64 {
        t[i] = ((i % 8) * 8 + i / 8) as u8;
        i += 1;
    }
    t
};

/// Bytes 0..15 in each 16-byte lane.
#[inline(always)]
unsafe fn iota() -> __m512i {
    _mm512_broadcast_i32x4(_mm_setr_epi8(
        0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
    ))
}

/// The forms of the fields of units 0..`units` (their masks stored), eight
/// units at a time, a field to each 16-bit element: where each field ends
/// (its first separator), its sign, dot, exponent letter, integer and
/// fraction digits, where they go right-aligned, and whether it is of the
/// form taken:
/// [-]D+[.D*][(e|E)...] in under 16 bytes (the exponent is read by
/// [`shape`]).
#[inline(always)]
unsafe fn forms<const G: usize>(w: &Wide, units: usize, b: &mut Batch) {
    // The lanes in use, four bits to a unit.
    let nib = |used: usize| (1u32 << used) - 1;
    let used: u32 = if G == 1 {
        nib(w.n) * 0x1111_1111
    } else {
        (nib(4) | nib(w.n - 4) << 4) * 0x0101_0101
    };
    let zero = _mm512_setzero_si512();
    let one = _mm512_set1_epi16(1);
    let lowest = |x: __m512i| _mm512_and_si512(x, _mm512_sub_epi16(zero, x));
    // Per unit: any of its four bits set.
    let any = |k: u32| {
        let x = k | k >> 1;
        _pext_u32(x | x >> 2, 0x1111_1111) as u64
    };
    let (mut bad, mut with_exp, mut wide) = (0u64, 0u64, 0u64);
    for u0 in (0..units).step_by(8) {
        let [term, digit, dot, exp, minus, zero_digit] = by_class(b.masks.as_ptr().add(u0));
        let t1 = lowest(term);
        let mut badk = used & _mm512_cmpeq_epi16_mask(t1, zero);
        // Bits before the field's end; a minus sign first; the mantissa
        // ends at an exponent letter.
        let tok = _mm512_maskz_sub_epi16(used, t1, one);
        let neg = _mm512_and_si512(_mm512_and_si512(minus, tok), one);
        let m = _mm512_andnot_si512(neg, tok);
        let letters = _mm512_and_si512(exp, m);
        let m = _mm512_and_si512(
            m,
            _mm512_sub_epi16(lowest(_mm512_or_si512(letters, t1)), one),
        );
        let dots = _mm512_and_si512(dot, m);
        let before = _mm512_sub_epi16(lowest(_mm512_or_si512(dots, t1)), one);
        let int = _mm512_and_si512(m, before);
        let frac = _mm512_andnot_si512(before, _mm512_andnot_si512(dots, m));
        let other = _mm512_andnot_si512(_mm512_or_si512(digit, dots), m);
        badk |= _mm512_cmpneq_epi16_mask(dots, lowest(dots))
            | _mm512_test_epi16_mask(other, other)
            | (used & _mm512_cmpeq_epi16_mask(int, zero));
        // The digits from the first nonzero one (none for a zero), and as
        // many bits at the top of each lane.
        let digits = _mm512_or_si512(int, frac);
        let leading = _mm512_sub_epi16(lowest(_mm512_andnot_si512(zero_digit, digits)), one);
        let digits = _mm512_andnot_si512(leading, digits);
        let nd = _mm512_popcnt_epi16(digits);
        // In 8-byte lanes: as many bits at the top of each lane's byte.
        let eight = _mm512_set1_epi16(8);
        let narrow_placed = _mm512_and_si512(
            _mm512_sllv_epi16(_mm512_set1_epi16(0xff), _mm512_sub_epi16(eight, nd)),
            _mm512_set1_epi16(0xff),
        );
        _mm256_storeu_si256(
            b.placed_narrow.as_mut_ptr().add(u0) as *mut _,
            _mm512_cvtepi16_epi8(narrow_placed),
        );
        wide |= any(used & _mm512_cmpgt_epu16_mask(nd, eight)) << u0;
        let placed = _mm512_sllv_epi16(
            _mm512_set1_epi16(-1),
            _mm512_sub_epi16(_mm512_set1_epi16(16), nd),
        );
        _mm512_storeu_si512(b.digit_bits.as_mut_ptr().add(u0) as *mut _, digits);
        _mm512_storeu_si512(b.placed_bits.as_mut_ptr().add(u0) as *mut _, placed);
        let nfrac_neg = _mm512_or_si512(_mm512_popcnt_epi16(frac), _mm512_slli_epi16::<8>(neg));
        _mm512_storeu_si512(
            b.counts.as_mut_ptr().add(u0) as *mut _,
            _mm512_permutexvar_epi8(
                _mm512_loadu_si512(COUNTS_FROM.as_ptr() as *const _),
                nfrac_neg,
            ),
        );
        _mm512_storeu_si512(b.letters.as_mut_ptr().add(u0) as *mut _, letters);
        _mm512_storeu_si512(b.field_ends.as_mut_ptr().add(u0) as *mut _, t1);
        bad |= any(badk) << u0;
        with_exp |= any(_mm512_test_epi16_mask(letters, letters)) << u0;
    }
    b.bad = bad;
    b.with_exp = with_exp;
    b.narrow = !(bad | with_exp | wide);
}

/// Masks 0..5 of the eight units at `m` (of `classes`), by class: word j
/// of result k is unit j's mask k (an 8x8 transposition of 64-bit words).
#[inline(always)]
unsafe fn by_class(m: *const [u64; 8]) -> [__m512i; 6] {
    let r = |j: usize| _mm512_loadu_si512(m.add(j) as *const _);
    // Words 2i (lo) and 2i + 1 (hi) of units j, j + 1 side by side.
    let lo = |j: usize| _mm512_unpacklo_epi64(r(j), r(j + 1));
    let hi = |j: usize| _mm512_unpackhi_epi64(r(j), r(j + 1));
    let (a0, a1, a2, a3) = (lo(0), hi(0), lo(2), hi(2));
    let (a4, a5, a6, a7) = (lo(4), hi(4), lo(6), hi(6));
    // 128-bit lanes: even ones (words 0, 4 / 1, 5) and odd ones (2, 6 / 3, 7).
    let even = |x, y| _mm512_shuffle_i64x2::<0b10_00_10_00>(x, y);
    let odd = |x, y| _mm512_shuffle_i64x2::<0b11_01_11_01>(x, y);
    let (b04, b26) = (even(a0, a2), odd(a0, a2));
    let (b15, b37) = (even(a1, a3), odd(a1, a3));
    let (c04, c26) = (even(a4, a6), odd(a4, a6));
    let (c15, c37) = (even(a5, a7), odd(a5, a7));
    [
        even(b04, c04),
        even(b15, c15),
        even(b26, c26),
        even(b37, c37),
        odd(b04, c04),
        odd(b15, c15),
    ]
}

/// Byte j of [`Batch::counts`] of eight units, from the 16-bit elements
/// (4 a unit) of the fraction digits with the sign in their high byte.
const COUNTS_FROM: [u8; 64] = {
    let mut t = [0u8; 64];
    let mut j = 0;
    while j < 64 {
        let (k, r) = (j / 8, j % 8);
        t[j] = (2 * (4 * k + r % 4) + r / 4) as u8;
        j += 1;
    }
    t
};

/// How to read the `used` values of group `group` of line `l` of `b`, unit
/// `u` (its form found), at once: where its digits are and go (stage 2),
/// its powers of ten and signs; None when an exponent is out of range.
#[inline(always)]
unsafe fn shape(l: usize, group: usize, u: usize, used: u32, b: &Batch) -> Option<Digits> {
    let counts = _mm_loadl_epi64(b.counts.get_unchecked(u).as_ptr() as *const _);
    let div = if (b.with_exp >> u) & 1 == 0 {
        let frac_digits = _mm512_cvtepu8_epi64(counts);
        _mm512_castpd512_pd256(_mm512_permutex2var_pd(
            _mm512_loadu_pd(P10.as_ptr()),
            frac_digits,
            _mm512_loadu_pd(P10.as_ptr().add(8)),
        ))
    } else {
        // Lanes with an exponent: 10^(its value - fraction digits) must be
        // 1e-22 .. 1 for one exact division.
        let lanes = b.lanes.get_unchecked(l).get_unchecked(group).0.as_ptr();
        let (letters, ends) = (*b.letters.get_unchecked(u), *b.field_ends.get_unchecked(u));
        let nfrac = b.counts.get_unchecked(u);
        let mut d = [1f64; 4];
        for i in 0..used as usize {
            let mut e10 = -(nfrac[i] as i32);
            let letter = (letters >> (16 * i)) as u16;
            if letter != 0 {
                let end = ((ends >> (16 * i)) as u16).trailing_zeros();
                match exponent(lanes.add(16 * i), letter.trailing_zeros() + 1, end) {
                    Some(x) => e10 += x,
                    None => return None,
                }
            }
            if !(-22..=0).contains(&e10) {
                return None;
            }
            d[i] = P10[(-e10) as usize];
        }
        _mm256_loadu_pd(d.as_ptr())
    };
    Some(Digits {
        digits: *b.digit_bits.get_unchecked(u),
        placed: *b.placed_bits.get_unchecked(u),
        divisor: div,
        neg: ((_mm_test_epi8_mask(counts, counts) >> 4) & 0xf) as u8,
    })
}

/// The values of group `g` of line `l` of `b`, its digits placed by `d`.
#[inline(always)]
unsafe fn values(l: usize, g: usize, d: &Digits, b: &mut Batch) {
    let v = _mm512_loadu_si512(b.lanes.get_unchecked(l).get_unchecked(g).0.as_ptr() as *const _);
    // The four fields' digits packed together, then spread to the right
    // ends of their lanes.
    let digits = _mm512_subs_epu8(
        _mm512_maskz_expand_epi8(d.placed, _mm512_maskz_compress_epi8(d.digits, v)),
        _mm512_set1_epi8(b'0' as i8),
    );
    let d2 = _mm512_maddubs_epi16(digits, _mm512_set1_epi16(0x010a));
    let d4 = _mm512_madd_epi16(d2, _mm512_set1_epi32(0x0001_0064));
    let d4 = _mm512_packus_epi32(d4, d4);
    let d8 = _mm512_madd_epi16(d4, _mm512_set1_epi32(0x0001_2710));
    let mm = _mm512_add_epi64(
        _mm512_mul_epu32(d8, _mm512_set1_epi64(100_000_000)),
        _mm512_srli_epi64::<32>(d8),
    );
    let mm = _mm512_castsi512_si256(_mm512_permutexvar_epi64(
        _mm512_setr_epi64(0, 2, 4, 6, 0, 0, 0, 0),
        mm,
    ));
    let x = _mm256_div_pd(_mm256_cvtepi64_pd(mm), d.divisor);
    let x = _mm256_mask_xor_pd(x, d.neg, x, _mm256_set1_pd(-0.0));
    store_column(b, 4 * g, l, x);
}

/// The values of lines `l` and `l + 1` of `b` (one unit each, of at most
/// 8 digits a value), their digits placed in 8-byte lanes: line l's in
/// lanes 0..3, the next line's in lanes 4..7, so that one chain of
/// multiply-adds and one division serve both.
#[inline(always)]
unsafe fn two_lines(l: usize, b: &mut Batch) {
    // (No closure around an intrinsic: it would not have the features.)
    let va = _mm512_loadu_si512(b.lanes.get_unchecked(l).get_unchecked(0).0.as_ptr() as *const _);
    let vb =
        _mm512_loadu_si512(b.lanes.get_unchecked(l + 1).get_unchecked(0).0.as_ptr() as *const _);
    let placed = |l: usize| *b.placed_narrow.get_unchecked(l) as u64;
    let digits = |l: usize| *b.digit_bits.get_unchecked(l);
    let x = _mm512_maskz_expand_epi8(placed(l), _mm512_maskz_compress_epi8(digits(l), va));
    let x = _mm512_mask_expand_epi8(
        x,
        placed(l + 1) << 32,
        _mm512_maskz_compress_epi8(digits(l + 1), vb),
    );
    let digits = _mm512_subs_epu8(x, _mm512_set1_epi8(b'0' as i8));
    let d2 = _mm512_maddubs_epi16(digits, _mm512_set1_epi16(0x010a));
    let d4 = _mm512_madd_epi16(d2, _mm512_set1_epi32(0x0001_0064));
    let d4 = _mm512_packus_epi32(d4, d4);
    // 32-bit element 4k + j: value j of 16-byte lane k (j < 2).
    let d8 = _mm512_madd_epi16(d4, _mm512_set1_epi32(0x0001_2710));
    // Value i of each line side by side: a column's two values together.
    let ints = _mm512_castsi512_si256(_mm512_permutexvar_epi32(
        _mm512_setr_epi32(0, 8, 1, 9, 4, 12, 5, 13, 0, 0, 0, 0, 0, 0, 0, 0),
        d8,
    ));
    // Both lines' fraction digits (bytes 0..3, 8..11) and minus signs
    // (4..7, 12..15), side by side as the values: the divisors and signs.
    let counts = _mm_shuffle_epi8(
        _mm_loadu_si128(b.counts.get_unchecked(l).as_ptr() as *const _),
        _mm_setr_epi8(0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15),
    );
    let div = _mm512_permutex2var_pd(
        _mm512_loadu_pd(P10.as_ptr()),
        _mm512_cvtepu8_epi64(counts),
        _mm512_loadu_pd(P10.as_ptr().add(8)),
    );
    let x = _mm512_div_pd(_mm512_cvtepi32_pd(ints), div);
    let neg = (_mm_test_epi8_mask(counts, counts) >> 8) as u8;
    let x = _mm512_mask_xor_pd(x, neg, x, _mm512_set1_pd(-0.0));
    let mut at = |i: usize| b.values.get_unchecked_mut(i).as_mut_ptr().add(l);
    _mm_storeu_pd(at(0), _mm512_castpd512_pd128(x));
    _mm_storeu_pd(at(1), _mm512_extractf64x2_pd::<1>(x));
    _mm_storeu_pd(at(2), _mm512_extractf64x2_pd::<2>(x));
    _mm_storeu_pd(at(3), _mm512_extractf64x2_pd::<3>(x));
}

/// Values i..i+4 of line l.
#[inline(always)]
unsafe fn store_column(b: &mut Batch, i: usize, l: usize, x: __m256d) {
    let lo = _mm256_castpd256_pd128(x);
    let hi = _mm256_extractf128_pd::<1>(x);
    *b.values.get_unchecked_mut(i).get_unchecked_mut(l) = _mm_cvtsd_f64(lo);
    *b.values.get_unchecked_mut(i + 1).get_unchecked_mut(l) =
        _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo));
    *b.values.get_unchecked_mut(i + 2).get_unchecked_mut(l) = _mm_cvtsd_f64(hi);
    *b.values.get_unchecked_mut(i + 3).get_unchecked_mut(l) =
        _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[target_feature(enable = "avx512f,avx512bw,avx512vbmi,gfni")]
    unsafe fn classes_of(bytes: &[u8; 64]) -> [u64; 8] {
        let mut out = [0u64; 8];
        let x = _mm512_loadu_si512(bytes.as_ptr() as *const _);
        _mm512_storeu_si512(out.as_mut_ptr() as *mut _, classes(x));
        out
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn transposed(units: &[[u64; 8]; 8]) -> [[u64; 8]; 6] {
        let mut out = [[0u64; 8]; 6];
        for (o, v) in out.iter_mut().zip(by_class(units.as_ptr())) {
            _mm512_storeu_si512(o.as_mut_ptr() as *mut _, v);
        }
        out
    }

    #[test]
    fn byte_classes_and_their_transposition_are_the_plain_ones() {
        if !available() {
            eprintln!("WARNING: no AVX-512 VBMI2/BITALG/GFNI here: the class masks are not tested");
            return;
        }
        let class = |b: u8| match b {
            b' ' | b'\t' | b'\n' => Some(0),
            b'0'..=b'9' => Some(1),
            b'.' => Some(2),
            b'e' | b'E' => Some(3),
            b'-' => Some(4),
            _ => None,
        };
        let mut r = 7u64;
        let mut next = || {
            r = r
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (r >> 33) as u8
        };
        // Every byte value at every position, then random blocks.
        let mut blocks: Vec<[u8; 64]> = (0..256)
            .step_by(64)
            .map(|s| std::array::from_fn(|j| (s + j) as u8))
            .collect();
        for k in 0..64 {
            blocks.push(std::array::from_fn(|j| ((j * 5 + k * 3) % 256) as u8));
        }
        let alphabet = b" \t\n0123456789.eE-+x\r\x00\x80\xae\xb0\xe5";
        for _ in 0..2000 {
            blocks.push(std::array::from_fn(|_| {
                alphabet[next() as usize % alphabet.len()]
            }));
        }
        for block in &blocks {
            // SAFETY: the features were checked by available().
            let got = unsafe { classes_of(block) };
            for k in 0..6 {
                // Class 5, the zero digit, is also class 1.
                let is = |b: u8| class(b) == Some(k) || (k == 5 && b == b'0');
                let want = (0..64).fold(0u64, |m, j| m | (is(block[j]) as u64) << j);
                assert_eq!(got[k], want, "class {k} of {block:?}");
            }
        }
        let units: [[u64; 8]; 8] = std::array::from_fn(|_| {
            std::array::from_fn(|_| (next() as u64) << 40 | (next() as u64) << 8 | next() as u64)
        });
        // SAFETY: as above.
        let got = unsafe { transposed(&units) };
        for k in 0..6 {
            for j in 0..8 {
                assert_eq!(got[k][j], units[j][k], "mask {k} of unit {j}");
            }
        }
    }
}
