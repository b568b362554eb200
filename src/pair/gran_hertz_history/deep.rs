//! Contacts overlapping so deeply that the Hertz model no longer holds:
//! [`flush`](super::flush::flush) lists their lanes ([`deep_lanes`]), and
//! after its loop [`check_deep`] reports those approaching, the first
//! passing through first.

use super::kernel::{Batch, Uniform, BATCH};
use super::pass::ChunkOut;
use super::GranHertzHistory;

/// Overlap (in units of the smaller radius) beyond which an approaching
/// pair is reported: the Hertz model no longer holds.
pub const MAX_APPROACH_OVERLAP: f64 = 1.0;

/// A pair found approaching with an overlap beyond the limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeepContact {
    pub i: usize,
    pub j: usize,
    pub overlap: f64,
    /// Closing speed along the line of centres.
    pub speed: f64,
    /// Its closing kinetic energy exceeds what the Hertz spring can still
    /// absorb before the centres meet, 2/5 kn sqrt(reff) (R^5/2 - delta^5/2)
    /// with R = ri + rj: the spheres will pass through each other. A deep
    /// contact closing slower is being squeezed (a dense random start
    /// relaxing), not hit.
    pub passing: bool,
}

impl DeepContact {
    /// The pair if it approaches with an overlap beyond the limit.
    pub(super) fn check(
        kn: f64,
        (i, j): (usize, usize),
        (ri, rj, meff): (f64, f64, f64),
        rsq: f64,
        vnnr: f64,
    ) -> Option<DeepContact> {
        let radsum = ri + rj;
        let r = rsq.sqrt();
        let delta = radsum - r;
        let overlap = delta / ri.min(rj);
        if vnnr >= 0.0 || overlap <= MAX_APPROACH_OVERLAP {
            return None;
        }
        let speed = -vnnr / r;
        let reff = ri * rj / radsum;
        let spring_left = 0.4 * kn * reff.sqrt() * (radsum.powf(2.5) - delta.powf(2.5));
        Some(DeepContact {
            i,
            j,
            overlap,
            speed,
            passing: 0.5 * meff * speed * speed > spring_left,
        })
    }

    /// Keep the first pair passing through, else the first deep one.
    pub(super) fn keep_first(slot: &mut Option<DeepContact>, found: DeepContact) {
        match slot {
            None => *slot = Some(found),
            Some(d) if found.passing && !d.passing => *slot = Some(found),
            _ => {}
        }
    }
}

/// The lanes of a batch that overlap deeply, listed by [`flush`](super::flush::flush).
pub(super) struct DeepLanes {
    pub(super) lanes: [u8; BATCH],
    pub(super) n: usize,
}

/// The batch's lanes overlapping beyond [`MAX_APPROACH_OVERLAP`], listed
/// for [`check_deep`]: rare, so a vector test of all lanes comes first.
#[inline(always)]
pub(super) fn deep_lanes<const UNIFORM: bool>(b: &Batch, n: usize, u: Uniform) -> DeepLanes {
    let mut deep = DeepLanes {
        lanes: [0; BATCH],
        n: 0,
    };
    let threshold = |k: usize| {
        let thr = if UNIFORM {
            u.rad + u.rad - MAX_APPROACH_OVERLAP * u.rad
        } else {
            let (ri, rj) = (b.radi[k], b.radj[k]);
            ri + rj - MAX_APPROACH_OVERLAP * ri.min(rj)
        };
        thr * thr
    };
    let any = (0..n).fold(false, |any, k| any | (b.rsq[k] < threshold(k)));
    if any {
        for k in 0..n {
            deep.lanes[deep.n] = k as u8;
            deep.n += (b.rsq[k] < threshold(k)) as usize;
        }
    }
    deep
}

/// The batch's lanes [`flush`](super::flush::flush) listed as overlapping deeply: each one that
/// approaches is recorded, the first passing through kept.
#[cold]
#[inline(never)]
pub(super) fn check_deep(
    p: &GranHertzHistory,
    b: &Batch,
    (owner, jof, _): (&[u32; BATCH], &[u32; BATCH], &[bool; BATCH]),
    v: &[[f64; 3]],
    uniform: Option<Uniform>,
    deep: &DeepLanes,
    res: &mut ChunkOut,
) {
    for &k in &deep.lanes[..deep.n] {
        if res.deep.is_some_and(|d| d.passing) {
            break;
        }
        let k = k as usize;
        let del = [b.del[0][k], b.del[1][k], b.del[2][k]];
        let (vi, vj) = (v[owner[k] as usize], v[jof[k] as usize]);
        let vr = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        let vnnr = vr[0] * del[0] + vr[1] * del[1] + vr[2] * del[2];
        let (ri, rj, meff) = match uniform {
            Some(u) => (u.rad, u.rad, u.meff),
            None => {
                let (mi, mj) = (b.mi[k], b.mj[k]);
                (b.radi[k], b.radj[k], mi * mj / (mi + mj))
            }
        };
        let ij = (owner[k] as usize, jof[k] as usize);
        if let Some(d) = DeepContact::check(p.kn, ij, (ri, rj, meff), b.rsq[k], vnnr) {
            DeepContact::keep_first(&mut res.deep, d);
        }
    }
}
