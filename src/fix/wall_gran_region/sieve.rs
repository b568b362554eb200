//! Splitting a chunk of atoms between the wall's fast and general paths.

use crate::engine::MAX_CHUNK;
use crate::region::blocks::FAR;

pub(super) struct WallSieve {
    /// [`Blocks::classify`](crate::region::Blocks::classify)'s answers
    /// for the chunk's atoms: the one near face, or `FAR`, or `OTHER`.
    pub(super) code: [u8; MAX_CHUNK],
    /// The distance to that face.
    pub(super) dist: [f64; MAX_CHUNK],
    /// Atoms on the fast path whose one contact continues last step's.
    pub(super) fast: [bool; MAX_CHUNK],
    /// Atoms for the general path: marked, then listed.
    other: [u8; MAX_CHUNK],
    pub(super) slow: [u32; MAX_CHUNK],
}

impl WallSieve {
    pub(super) fn new() -> Box<Self> {
        Box::new(WallSieve {
            code: [0; MAX_CHUNK],
            dist: [0.0; MAX_CHUNK],
            fast: [false; MAX_CHUNK],
            other: [0; MAX_CHUNK],
            slow: [0; MAX_CHUNK],
        })
    }

    /// Split a classified chunk (first member's walls numbered from
    /// `off`): an atom near no face has no contacts, and is settled here;
    /// one whose single face is last step's only contact is marked `fast`;
    /// any other is listed in `slow`. Returns how many are slow.
    /// Branch-free: which case an atom is in follows no pattern.
    #[inline(never)]
    pub(super) fn split(
        &mut self,
        off: usize,
        ncs: &mut [u8],
        walls: &[u8],
        inside: &mut [bool],
    ) -> usize {
        let n = ncs.len().min(walls.len()).min(inside.len()).min(MAX_CHUNK);
        for li in 0..n {
            let code = self.code[li];
            let far = code == FAR;
            let fast = (code < FAR) & (ncs[li] == 1) & (walls[li] as usize == off + code as usize);
            ncs[li] = if far { 0 } else { ncs[li] };
            inside[li] = inside[li] | far | fast;
            self.fast[li] = fast;
            self.other[li] = !(far | fast) as u8;
        }
        // The rest are few: eight at a time where there are none.
        let mut ns = 0;
        for (w, eight) in self.other[..n].chunks(8).enumerate() {
            if eight.iter().all(|&o| o == 0) {
                continue;
            }
            for (k, &o) in eight.iter().enumerate() {
                self.slow[ns & (MAX_CHUNK - 1)] = (w * 8 + k) as u32;
                ns += o as usize;
            }
        }
        ns
    }
}
