//! LAMMPS's binning (`NBinStandard`, `NStencilFullBin3d`), which fixes the
//! order of each atom's neighbors.

use crate::engine::domain::Domain;

/// LAMMPS's neighbor bins (`NBinStandard`) and full stencil
/// (`NStencilFullBin3d`), used only to put each atom's neighbors in the
/// order LAMMPS visits them, so that forces are summed in LAMMPS's order.
pub(super) struct LammpsBins {
    lo: [f64; 3],
    hi: [f64; 3],
    nbin: [i64; 3],
    bininv: [f64; 3],
    /// Position of each stencil offset (dx, dy, dz) in LAMMPS's order,
    /// indexed by `slot`; u32::MAX where the stencil has no such bin.
    rank: Vec<u32>,
    reach: [i64; 3],
}

impl LammpsBins {
    /// `extent`: the bounding box of every point to be binned (owned atoms
    /// and images). The stencil is cut to the bin offsets two of those
    /// points can have: the offsets left keep LAMMPS's relative order, and
    /// a cutoff far beyond the box (`neighbor 1e9 bin` in a 10-wide box:
    /// LAMMPS's stencil reach 1e8 bins) no longer asks for a table of
    /// (2*reach+1)^3 entries.
    pub(super) fn new(domain: &Domain, cutneighmax: f64, extent: ([f64; 3], [f64; 3])) -> Self {
        let (lo, hi) = (domain.lo, domain.hi);
        let binsize_optimal = 0.5 * cutneighmax;
        let mut nbin = [1i64; 3];
        let mut binsize = [0.0; 3];
        let mut bininv = [0.0; 3];
        for d in 0..3 {
            let bbox = hi[d] - lo[d];
            nbin[d] = if binsize_optimal > 0.0 {
                ((bbox * (1.0 / binsize_optimal)) as i64).max(1)
            } else {
                1
            };
            binsize[d] = bbox / nbin[d] as f64;
            bininv[d] = 1.0 / binsize[d];
        }
        let mut s = [0i64; 3];
        for d in 0..3 {
            s[d] = (cutneighmax * bininv[d]) as i64;
            if (s[d] as f64) * binsize[d] < cutneighmax {
                s[d] = s[d].saturating_add(1);
            }
        }
        // At most the bin span of the points; an empty set needs none.
        let (pmin, pmax) = extent;
        let mut this = Self {
            lo,
            hi,
            nbin,
            bininv,
            rank: Vec::new(),
            reach: [0; 3],
        };
        if (0..3).all(|d| pmin[d] <= pmax[d]) {
            let (b0, b1) = (this.bin(&pmin), this.bin(&pmax));
            for d in 0..3 {
                s[d] = s[d].clamp(0, b1[d].saturating_sub(b0[d]).max(0));
            }
        } else {
            s = [0; 3];
        }
        // (Only a box far thinner than the cutoff with points spread over
        // many bins could still ask for more; a run LAMMPS refuses: there
        // its order is kept within 64 bins.)
        const MAX_SLOTS: i64 = 1 << 24;
        let slots = |s: &[i64; 3]| (0..3).fold(1i64, |a, d| a.saturating_mul(2 * s[d] + 1));
        if slots(&s) > MAX_SLOTS {
            for r in s.iter_mut() {
                *r = (*r).min(64);
            }
        }
        let dist = |i: i64, b: f64| -> f64 {
            if i > 0 {
                (i - 1) as f64 * b
            } else if i == 0 {
                0.0
            } else {
                (i + 1) as f64 * b
            }
        };
        let mut rank = vec![u32::MAX; ((2 * s[0] + 1) * (2 * s[1] + 1) * (2 * s[2] + 1)) as usize];
        let slot = |i: i64, j: i64, k: i64| {
            ((i + s[0]) + (2 * s[0] + 1) * ((j + s[1]) + (2 * s[1] + 1) * (k + s[2]))) as usize
        };
        let mut n = 0u32;
        for k in -s[2]..=s[2] {
            for j in -s[1]..=s[1] {
                for i in -s[0]..=s[0] {
                    let (dx, dy, dz) = (
                        dist(i, binsize[0]),
                        dist(j, binsize[1]),
                        dist(k, binsize[2]),
                    );
                    if dx * dx + dy * dy + dz * dz < cutneighmax * cutneighmax {
                        rank[slot(i, j, k)] = n;
                        n += 1;
                    }
                }
            }
        }
        this.rank = rank;
        this.reach = s;
        this
    }

    /// Stencil position of the bin offset between two atoms' bins.
    pub(super) fn rank_of(&self, bi: [i64; 3], bj: [i64; 3]) -> u32 {
        let s = self.reach;
        let d = [
            bj[0].saturating_sub(bi[0]),
            bj[1].saturating_sub(bi[1]),
            bj[2].saturating_sub(bi[2]),
        ];
        if (0..3).any(|k| d[k].abs() > s[k]) {
            return u32::MAX;
        }
        self.rank[((d[0] + s[0])
            + (2 * s[0] + 1) * ((d[1] + s[1]) + (2 * s[1] + 1) * (d[2] + s[2])))
            as usize]
    }

    /// `NBin::coord2bin`, as (ix, iy, iz).
    pub(super) fn bin(&self, x: &[f64; 3]) -> [i64; 3] {
        let mut c = [0i64; 3];
        for d in 0..3 {
            c[d] = if x[d] >= self.hi[d] {
                ((x[d] - self.hi[d]) * self.bininv[d]) as i64 + self.nbin[d]
            } else if x[d] >= self.lo[d] {
                (((x[d] - self.lo[d]) * self.bininv[d]) as i64).min(self.nbin[d] - 1)
            } else {
                ((x[d] - self.lo[d]) * self.bininv[d]) as i64 - 1
            };
        }
        c
    }
}

/// The bin counts LAMMPS 29Sep2021 refuses at a run's setup, with its
/// words, checked in its order: the atom sorting bins (`Atom::setup`,
/// when sorting is on), then the neighbor bins (`NBinStandard::
/// setup_bins`, when there is a pair style).
pub fn lammps_refuses(
    domain: &Domain,
    cutneighmax: f64,
    pair: bool,
    sort_binsize: f64,
) -> Option<&'static str> {
    const MAXSMALLINT: f64 = i32::MAX as f64;
    const CUT2BIN_RATIO: f64 = 100.0;
    const SMALL: f64 = 1.0e-6;
    let bbox: [f64; 3] = std::array::from_fn(|d| domain.hi[d] - domain.lo[d]);
    if sort_binsize > 0.0 {
        let inv = 1.0 / sort_binsize;
        let n: [f64; 3] = std::array::from_fn(|d| ((bbox[d] * inv) as i32).max(1) as f64);
        if n[0] * n[1] * n[2] > i32::MAX as f64 {
            return Some("Too many atom sorting bins");
        }
    }
    if pair {
        let mut optimal = 0.5 * cutneighmax;
        if optimal == 0.0 {
            optimal = bbox[0];
        }
        let inv = 1.0 / optimal;
        if bbox.iter().any(|b| b * inv > MAXSMALLINT) {
            return Some("Domain too large for neighbor bins");
        }
        let nbin: [i64; 3] = std::array::from_fn(|d| ((bbox[d] * inv) as i64).max(1));
        let bininv: [f64; 3] = std::array::from_fn(|d| 1.0 / (bbox[d] / nbin[d] as f64));
        if (0..3).any(|d| optimal * bininv[d] > CUT2BIN_RATIO) {
            return Some("Cannot use neighbor bins - box size << cutoff");
        }
        // The bins the ghost atoms of one process (here all) reach, one
        // more each side; the product in 64-bit integers, wrapping as
        // LAMMPS's would.
        let mut bbin: i64 = 1;
        for d in 0..3 {
            let lo = domain.lo[d] - cutneighmax - SMALL * bbox[d];
            let hi = domain.hi[d] + cutneighmax + SMALL * bbox[d];
            let mut mlo = ((lo - domain.lo[d]) * bininv[d]) as i32 as i64;
            if lo < domain.lo[d] {
                mlo -= 1;
            }
            let mhi = ((hi - domain.lo[d]) * bininv[d]) as i32 as i64;
            let m = (mhi + 1) - (mlo - 1) + 1;
            bbin = bbin.wrapping_mul(m);
        }
        if bbin.wrapping_add(1) > i32::MAX as i64 {
            return Some("Too many neighbor bins");
        }
    }
    None
}
