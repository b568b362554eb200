//! The separation sieve: a block of candidates' separations computed all
//! at once (vectorised), then the touching ones picked out in order, with
//! AVX-512 compresses where the CPU has them.

use super::kernel::LANES;
use crate::engine::all_below;

/// Candidates per block of the separation sieve.
pub(super) const SIEVE: usize = 256;

/// One block of candidates: separations `x_i - (x_j + shift)`, their
/// squares, whether the spheres touch, and the touching ones' places, i
/// and j, compacted in order (the kernel and the batch's bookkeeping read
/// i and j contiguously, not through the places).
pub(super) struct Sieve {
    pub(super) del: [[f64; SIEVE]; 3],
    pub(super) rsq: [f64; SIEVE],
    pub(super) touching: [bool; SIEVE],
    /// The touching candidates' places in the block, and their i and j;
    /// each with room for one vector store past the last.
    pub(super) picked: [u32; PICKED_ROOM],
    pub(super) pi: [u32; PICKED_ROOM],
    pub(super) pj: [u32; PICKED_ROOM],
}

/// Candidates one vector compaction handles (16 indices of 32 bits).
const PICK_LANES: usize = 16;

/// Room of the compacted arrays: a block and one compaction's stores.
pub(super) const PICKED_ROOM: usize = SIEVE + PICK_LANES;

impl Sieve {
    pub(super) fn new() -> Box<Self> {
        Box::new(Sieve {
            del: [[0.0; SIEVE]; 3],
            rsq: [0.0; SIEVE],
            touching: [false; SIEVE],
            picked: [0; PICKED_ROOM],
            pi: [0; PICKED_ROOM],
            pj: [0; PICKED_ROOM],
        })
    }

    /// Separations of the block's candidates (i, j, image shift), with
    /// every radius `uniform_rad` when given. Indices are checked once up
    /// front, so the loop has no exits and vectorises (gathers). A block
    /// with no pair across a periodic boundary (most) adds the zero shift
    /// as a constant instead of gathering it: the same IEEE operations.
    /// Returns whether any pair of the block is across a boundary.
    pub(super) fn separations(
        &mut self,
        x: &[[f64; 3]],
        rad: &[f64],
        (bi, bj, bs): (&[u32], &[u32], &[u8]),
        shifts: &[[f64; 3]; 27],
        uniform_rad: Option<f64>,
    ) -> bool {
        // (Folded without an early exit, so that it vectorises.)
        let shifted = bs.iter().fold(0, |acc, &c| acc | (c ^ 13)) != 0;
        if shifted {
            self.separations_of::<true>(x, rad, (bi, bj, bs), shifts, uniform_rad);
        } else {
            self.separations_of::<false>(x, rad, (bi, bj, bs), shifts, uniform_rad);
        }
        shifted
    }

    #[inline(never)]
    fn separations_of<const SHIFTED: bool>(
        &mut self,
        x: &[[f64; 3]],
        rad: &[f64],
        (bi, bj, bs): (&[u32], &[u32], &[u8]),
        shifts: &[[f64; 3]; 27],
        uniform_rad: Option<f64>,
    ) {
        let m = bi.len();
        assert!(m <= SIEVE && bj.len() == m && bs.len() == m && rad.len() == x.len());
        let n = x.len();
        assert!(all_below(bi, n) && all_below(bj, n) && all_below(bs, 27));
        for t in 0..m {
            // SAFETY: t < m, the length of bi, bj and bs; every shift code
            // is below 27, the length of shifts (asserted above).
            let (i, j, s) = unsafe {
                (
                    *bi.get_unchecked(t) as usize,
                    *bj.get_unchecked(t) as usize,
                    if SHIFTED {
                        *shifts.get_unchecked(*bs.get_unchecked(t) as usize)
                    } else {
                        [0.0; 3]
                    },
                )
            };
            // SAFETY: i and j are below x.len() (asserted above).
            let (xi, xj) = unsafe { (x.get_unchecked(i), x.get_unchecked(j)) };
            // j's image position computed as LAMMPS's ghost atoms are: x_j + shift.
            let delx = xi[0] - (xj[0] + s[0]);
            let dely = xi[1] - (xj[1] + s[1]);
            let delz = xi[2] - (xj[2] + s[2]);
            let rsq = delx * delx + dely * dely + delz * delz;
            let radsum = match uniform_rad {
                Some(r0) => r0 + r0,
                // SAFETY: i and j are below x.len(), which is rad.len().
                None => unsafe { rad.get_unchecked(i) + rad.get_unchecked(j) },
            };
            self.del[0][t] = delx;
            self.del[1][t] = dely;
            self.del[2][t] = delz;
            self.rsq[t] = rsq;
            self.touching[t] = rsq < radsum * radsum;
        }
    }
}

impl Sieve {
    /// Record which of the block's candidates touch (`touch`), clear the
    /// history of those that stopped touching, and compact the touching
    /// ones' places, i and j (from `bi`, `bj`) in order; returns how many.
    /// With AVX-512 sixteen at a time (compresses), else one at a time:
    /// the same result.
    pub(super) fn pick(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
    ) -> usize {
        let nt = self.pick_touching(touch, shear, (bi, bj));
        // One vector of stand-ins past the last, copies of the first: the
        // kernel's spare lanes compute on them (there is one whenever a
        // kernel call is made).
        for s in nt..nt + LANES {
            self.picked[s] = self.picked[0];
            self.pi[s] = self.pi[0];
            self.pj[s] = self.pj[0];
        }
        nt
    }

    /// The picking itself, by the widest path the CPU has.
    fn pick_touching(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if crate::engine::avx512() {
            // SAFETY: the CPU has the features the function is built for.
            return unsafe { self.pick_avx512(touch, shear, (bi, bj)) };
        }
        self.pick_scalar(touch, shear, (bi, bj), 0, 0)
    }

    /// [`Sieve::pick`] from candidate `t0` on, `nt` picked so far. (Its
    /// own function, so that the count stays in a register.)
    #[inline(never)]
    pub(super) fn pick_scalar(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
        t0: usize,
        mut nt: usize,
    ) -> usize {
        let m = block_len(touch, shear, (bi, bj));
        for t in t0..m {
            let touching = self.touching[t];
            // A pair that stopped touching loses its history, as in LAMMPS
            // (rare, so this branch predicts well).
            if touch[t] & !touching {
                shear[t] = [0.0; 3];
            }
            touch[t] = touching;
            // Every candidate written at the next place, the touching ones
            // advancing it (nt <= t < SIEVE).
            let s = nt % SIEVE;
            self.picked[s] = t as u32;
            self.pi[s] = bi[t];
            self.pj[s] = bj[t];
            nt += touching as usize;
        }
        nt
    }

    /// [`Sieve::pick`] sixteen candidates at a time: their flags as a bit
    /// mask, the touching ones' places, i and j compressed by one vector
    /// each, stored whole (the room past the end takes the spare lanes).
    ///
    /// # Safety
    /// The CPU must have AVX-512 F, BW and VL ([`crate::engine::avx512`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512bw,avx512vl")]
    #[inline(never)]
    pub(super) unsafe fn pick_avx512(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
    ) -> usize {
        use std::arch::x86_64::*;
        let m = block_len(touch, shear, (bi, bj));
        let mut nt = 0;
        let mut t = 0;
        let mut places = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let step = _mm512_set1_epi32(PICK_LANES as i32);
        while t + PICK_LANES <= m {
            // SAFETY: t + 16 <= m, within every input slice; nt <= t, so
            // the 16 lanes stored at nt stay within PICKED_ROOM.
            unsafe {
                let now = _mm_loadu_si128(self.touching.as_ptr().add(t) as *const __m128i);
                let was = _mm_loadu_si128(touch.as_ptr().add(t) as *const __m128i);
                let now_mask = _mm_test_epi8_mask(now, now);
                let stopped = _mm_test_epi8_mask(was, was) & !now_mask;
                // Rare: pairs that stopped touching lose their history.
                if stopped != 0 {
                    for l in 0..PICK_LANES {
                        if stopped >> l & 1 == 1 {
                            shear[t + l] = [0.0; 3];
                        }
                    }
                }
                _mm_storeu_si128(touch.as_mut_ptr().add(t) as *mut __m128i, now);
                // The touching lanes of `v`, compressed, stored at nt.
                macro_rules! store16 {
                    ($dst:expr, $v:expr) => {
                        _mm512_storeu_si512(
                            $dst.as_mut_ptr().add(nt) as *mut __m512i,
                            _mm512_maskz_compress_epi32(now_mask, $v),
                        )
                    };
                }
                store16!(self.picked, places);
                store16!(
                    self.pi,
                    _mm512_loadu_si512(bi.as_ptr().add(t) as *const __m512i)
                );
                store16!(
                    self.pj,
                    _mm512_loadu_si512(bj.as_ptr().add(t) as *const __m512i)
                );
                nt += now_mask.count_ones() as usize;
                places = _mm512_add_epi32(places, step);
            }
            t += PICK_LANES;
        }
        self.pick_scalar(touch, shear, (bi, bj), t, nt)
    }
}

/// Candidates a pick covers: what all its slices hold, at most a block.
fn block_len(touch: &[bool], shear: &[[f64; 3]], (bi, bj): (&[u32], &[u32])) -> usize {
    [shear.len(), bi.len(), bj.len(), SIEVE]
        .into_iter()
        .fold(touch.len(), usize::min)
}
