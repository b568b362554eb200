//! The AVX-512 line kernel (AVX-512 F, BW, DQ, VL, VBMI, VBMI2 and
//! BITALG): the stored values of a line, four at a time. A batch of lines
//! goes through three stages, each a loop of independent lines, so the core
//! overlaps many lines instead of waiting on one line's long chain:
//!
//! 1. fields: from the line's first 64 bytes, a mask of field starts,
//!    compressed into a list and permuted into the byte indices with which
//!    one more permutation gathers stored field i into 16-byte lane i;
//! 2. shape: mask arithmetic on 16-bit lanes finds each field's end, sign,
//!    dot and exponent letter and checks its form; vpopcntw counts its
//!    integer and fraction digits, from which the byte indices that
//!    right-align its digits (dot and sign dropped) and its power of ten
//!    follow;
//! 3. values: one permutation right-aligns the digits, three multiply-adds
//!    make the integers, one division by an exact power of ten rounds each
//!    value as `fast-float2` does.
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

/// The values of a batch of lines, and which lines were taken.
pub struct Batch {
    pub taken: [bool; BATCH],
    /// By value, then line: a column's values of a batch lie together.
    pub values: [[f64; BATCH]; MAX_VALUES],
    shapes: [[Shape; GROUPS]; BATCH],
}

/// Four fields of a line, gathered: 16-byte lane i holds the bytes from
/// field i's start (stage 1). How to read their values with one
/// permutation of `lanes`: the byte indices of their digits, right-aligned
/// in the lanes (where `take` is set), their divisors and which are
/// negative (stage 2).
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Shape {
    lanes: [u8; 64],
    index: [u8; 64],
    take: u64,
    divisor: [f64; 4],
    neg: u8,
}

impl Batch {
    pub fn new() -> Box<Batch> {
        let shape = Shape {
            lanes: [0; 64],
            index: [0; 64],
            take: 0,
            divisor: [1.0; 4],
            neg: 0,
        };
        Box::new(Batch {
            taken: [false; BATCH],
            values: [[0.0; BATCH]; MAX_VALUES],
            shapes: [[shape; GROUPS]; BATCH],
        })
    }
}

/// Appends the values of the taken lines `lines` of `b` to their columns.
pub fn append(w: &Wide, b: &Batch, lines: std::ops::Range<usize>, out: &mut Out) {
    for i in 0..w.n {
        let col = &mut out.cols[w.col[i]];
        col.extend_from_slice(&b.values[i][lines.clone()]);
    }
}

/// Reads the lines starting at `first` and ending at the newlines `ends`
/// (at most [`BATCH`]; 64 bytes readable from each start) into `b`:
/// `b.taken[l]` says whether line l was, and then `b.values[..][l]` holds
/// its values in field order.
#[target_feature(
    enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512vbmi,avx512vbmi2,avx512bitalg,bmi1,bmi2,popcnt"
)]
pub unsafe fn read_batch(w: &Wide, ptr: *const u8, first: usize, ends: &[usize], b: &mut Batch) {
    let ends = &ends[..ends.len().min(BATCH)];
    // A fixed group count keeps the stages' loops simple.
    if w.n <= 4 {
        stages::<1>(w, ptr, first, ends, b);
    } else {
        stages::<2>(w, ptr, first, ends, b);
    }
    #[cfg(test)]
    {
        let taken = b.taken[..ends.len()].iter().filter(|t| **t).count();
        TAKEN.with(|c| c.set(c.get() + taken));
        HANDED_ON.with(|c| c.set(c.get() + ends.len() - taken));
    }
}

#[inline(always)]
unsafe fn stages<const G: usize>(
    w: &Wide,
    ptr: *const u8,
    first: usize,
    ends: &[usize],
    b: &mut Batch,
) {
    let lanes = |g: usize| (w.n - 4 * g).min(4) as u32;
    let mut s = first;
    for (l, &e) in ends.iter().enumerate() {
        b.taken[l] = starts::<G>(w, ptr.add(s), e - s, l, b);
        s = e + 1;
    }
    for l in 0..ends.len() {
        if b.taken[l] {
            for g in 0..G {
                b.taken[l] &= shape(l, g, lanes(g), b);
            }
        }
    }
    for l in 0..ends.len() {
        if b.taken[l] {
            for g in 0..G {
                values(l, g, b);
            }
        }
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
        _mm512_storeu_si512(
            b.shapes
                .get_unchecked_mut(l)
                .get_unchecked_mut(g)
                .lanes
                .as_mut_ptr() as *mut _,
            lanes,
        );
    }
    true
}

/// Bytes 0..15 in each 16-byte lane.
#[inline(always)]
unsafe fn iota() -> __m512i {
    _mm512_broadcast_i32x4(_mm_setr_epi8(
        0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
    ))
}

/// How to read the `used` values of group `group` of line `l` of `b` (its
/// fields gathered) at once; false when a field is not of the form taken.
#[inline(always)]
unsafe fn shape(l: usize, group: usize, used: u32, b: &mut Batch) -> bool {
    const L: u64 = 0x0001_0001_0001_0001;
    const H: u64 = 0x8000_8000_8000_8000;
    // The lanes past the group's values.
    let unused: u64 = !_bzhi_u64(!0, 16 * used);
    let lowest = |x: u64| {
        let n = !x;
        x & (((n & !H).wrapping_add(L)) ^ (n & H))
    };
    let has_zero = |x: u64| (x.wrapping_sub(L) & !x & H) != 0;
    let byte = |c: u8| _mm512_set1_epi8(c as i8);
    let iota = iota();
    let g = _mm512_loadu_si512(
        b.shapes
            .get_unchecked(l)
            .get_unchecked(group)
            .lanes
            .as_ptr() as *const _,
    );
    // A field ends at a separator or at the newline (the first one is the
    // line's own: the fields end in the window).
    let term = _mm512_cmpeq_epi8_mask(g, byte(b' '))
        | _mm512_cmpeq_epi8_mask(g, byte(b'\t'))
        | _mm512_cmpeq_epi8_mask(g, byte(b'\n'));
    let digit = _mm512_cmplt_epu8_mask(_mm512_sub_epi8(g, byte(b'0')), byte(10));
    let dot = _mm512_cmpeq_epi8_mask(g, byte(b'.'));
    let exp = _mm512_cmpeq_epi8_mask(_mm512_or_si512(g, byte(0x20)), byte(b'e'));
    let minus = _mm512_cmpeq_epi8_mask(g, byte(b'-'));
    // Per 16-bit lane: bits before the field's end.
    let t1 = lowest(term) | (unused & L);
    if has_zero(t1) {
        return false; // a field of 16 bytes or more
    }
    let tok = t1.wrapping_sub(L) & !unused;
    let neg = minus & L & tok;
    let mut m = tok & !neg;
    // An exponent's letter ends the mantissa; its digits are read below.
    let letters = exp & m;
    if letters != 0 {
        m &= lowest(letters | t1).wrapping_sub(L);
    }
    let dots = dot & m;
    let before = (lowest(dots | t1)).wrapping_sub(L);
    let int = m & before;
    let frac = m & !before & !dots;
    if dots != lowest(dots) || m & !(digit | dots) != 0 || has_zero(int | (unused & L)) {
        return false;
    }
    // Per lane counts: integer digits (u16 0..3), fraction digits (4..7).
    let counts = _mm_popcnt_epi16(_mm_set_epi64x(frac as i64, int as i64));
    let negs = _mm_set_epi64x(0, neg as i64);
    // Bytes 0..3 nint, 4..7 nfrac, 8..11 neg (0 or 1), broadcast per lane.
    let small = _mm512_broadcast_i32x4(_mm_packus_epi16(counts, negs));
    let pick = |k: i64| {
        _mm512_add_epi8(
            _mm512_set1_epi8(k as i8),
            _mm512_set_epi64(
                0x0303030303030303,
                0x0303030303030303,
                0x0202020202020202,
                0x0202020202020202,
                0x0101010101010101,
                0x0101010101010101,
                0,
                0,
            ),
        )
    };
    let nint = _mm512_shuffle_epi8(small, pick(0));
    let nfrac = _mm512_shuffle_epi8(small, pick(4));
    let negb = _mm512_shuffle_epi8(small, pick(8));
    // Digit number t of lane byte j once right-aligned: j - (16 - nd).
    let t = _mm512_sub_epi8(
        _mm512_add_epi8(iota, _mm512_add_epi8(nint, nfrac)),
        byte(16),
    );
    let take = _mm512_cmpge_epi8_mask(t, _mm512_setzero_si512());
    let past_dot = _mm512_cmpge_epi8_mask(t, nint);
    let src = _mm512_mask_add_epi8(
        _mm512_add_epi8(t, negb),
        past_dot,
        _mm512_add_epi8(t, negb),
        byte(1),
    );
    let div = if letters == 0 {
        let frac_digits = _mm512_cvtepu16_epi64(_mm_srli_si128::<8>(counts));
        _mm512_castpd512_pd256(_mm512_permutex2var_pd(
            _mm512_loadu_pd(P10.as_ptr()),
            frac_digits,
            _mm512_loadu_pd(P10.as_ptr().add(8)),
        ))
    } else {
        // Lanes with an exponent: 10^(its value - fraction digits) must be
        // 1e-22 .. 1 for one exact division.
        let mut lanes = [0u8; 64];
        _mm512_storeu_si512(lanes.as_mut_ptr() as *mut _, g);
        let mut nfrac = [0u16; 8];
        _mm_storeu_si128(nfrac.as_mut_ptr() as *mut __m128i, counts);
        let first = lowest(letters);
        let mut d = [1f64; 4];
        for i in 0..used as usize {
            let mut e10 = -(nfrac[4 + i] as i32);
            let letter = (first >> (16 * i)) as u16;
            if letter != 0 {
                let end = ((t1 >> (16 * i)) as u16).trailing_zeros();
                match exponent(lanes.as_ptr().add(16 * i), letter.trailing_zeros() + 1, end) {
                    Some(x) => e10 += x,
                    None => return false,
                }
            }
            if !(-22..=0).contains(&e10) {
                return false;
            }
            d[i] = P10[(-e10) as usize];
        }
        _mm256_loadu_pd(d.as_ptr())
    };
    let shape = b.shapes.get_unchecked_mut(l).get_unchecked_mut(group);
    // Byte indices into the gathered lanes: lane i's bytes are 16i.. 16i+15.
    let lane_base = _mm512_set_epi64(
        0x3030303030303030,
        0x3030303030303030,
        0x2020202020202020,
        0x2020202020202020,
        0x1010101010101010,
        0x1010101010101010,
        0,
        0,
    );
    _mm512_storeu_si512(
        shape.index.as_mut_ptr() as *mut _,
        _mm512_add_epi8(src, lane_base),
    );
    shape.take = take;
    _mm256_storeu_pd(shape.divisor.as_mut_ptr(), div);
    shape.neg = _pext_u64(neg, L) as u8;
    true
}

/// The values of group `g` of line `l` of `b`, shaped by [`shape`].
#[inline(always)]
unsafe fn values(l: usize, g: usize, b: &mut Batch) {
    let shape = b.shapes.get_unchecked(l).get_unchecked(g);
    let v = _mm512_loadu_si512(shape.lanes.as_ptr() as *const _);
    let index = _mm512_loadu_si512(shape.index.as_ptr() as *const _);
    let digits = _mm512_subs_epu8(
        _mm512_maskz_permutexvar_epi8(shape.take, index, v),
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
    let x = _mm256_div_pd(
        _mm256_cvtepi64_pd(mm),
        _mm256_loadu_pd(shape.divisor.as_ptr()),
    );
    let x = _mm256_mask_xor_pd(x, shape.neg, x, _mm256_set1_pd(-0.0));
    store_column(b, 4 * g, l, x);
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
