//! The wall's per-atom contact history and its layout by chunk of atoms.

/// Per-atom contact history with `tmax` slots per atom, moved with the
/// atoms when they are sorted. Slots are stored by chunk of atoms (the
/// sweep's, `chunk` atoms) and, inside a chunk, slot-major: slot k of the
/// chunk's atom li is at `k * chunk + li`. Most atoms touch one wall, so a
/// sweep reads slot 0 of consecutive atoms from consecutive memory.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallHistory {
    pub tmax: usize,
    /// Atoms per chunk of the layout.
    pub(super) chunk: usize,
    pub ncontact: Vec<u8>,
    pub(super) walls: Vec<u8>,
    pub(super) shear: Vec<[f64; 3]>,
    /// How each atom last left the region: 0 never (or still inside),
    /// EXIT_OPENING through an opening of a union, EXIT_WALL through a wall.
    pub exit: Vec<u8>,
    /// Was the atom inside the region at the last evaluation?
    pub inside: Vec<bool>,
}

pub const EXIT_OPENING: u8 = 1;
pub const EXIT_WALL: u8 = 2;

/// Most history slots per atom this engine keeps (a union of eight blocks).
pub const MAX_SLOTS: usize = 24;

/// One chunk's share of a [`WallHistory`].
pub struct WallChunk<'a> {
    pub(super) ncontact: &'a mut [u8],
    /// Slot k of atom li at `k * stride + li`.
    pub(super) stride: usize,
    pub(super) walls: &'a mut [u8],
    pub(super) shear: &'a mut [[f64; 3]],
    pub(super) inside: &'a mut [bool],
    pub(super) exit: &'a mut [u8],
}

impl WallChunk<'_> {
    /// The same view, borrowed from this one.
    pub fn reborrow(&mut self) -> WallChunk<'_> {
        WallChunk {
            ncontact: &mut *self.ncontact,
            stride: self.stride,
            walls: &mut *self.walls,
            shear: &mut *self.shear,
            inside: &mut *self.inside,
            exit: &mut *self.exit,
        }
    }
}

/// Slots to store for `n` atoms in chunks of `chunk`, `tmax` slots each:
/// whole chunks, the last one padded.
pub(super) fn padded_slots(n: usize, chunk: usize, tmax: usize) -> usize {
    n.div_ceil(chunk) * chunk * tmax
}

impl WallHistory {
    pub(super) fn new(tmax: usize, n: usize, chunk: usize) -> Self {
        let padded = padded_slots(n, chunk, tmax);
        Self {
            tmax,
            chunk,
            ncontact: vec![0; n],
            walls: vec![0; padded],
            shear: vec![[0.0; 3]; padded],
            exit: vec![0; n],
            inside: vec![false; n],
        }
    }

    /// Storage index of slot k of atom i.
    pub(super) fn at(&self, i: usize, k: usize) -> usize {
        let c = self.chunk;
        (i / c) * c * self.tmax + k * c + i % c
    }

    /// The history with new atom k holding old atom order[k]'s, laid out
    /// in chunks of `chunk` atoms.
    pub(super) fn relaid(&self, order: &[usize], chunk: usize) -> WallHistory {
        use rayon::prelude::*;
        let t = self.tmax;
        let mut n = WallHistory::new(t, order.len(), chunk);
        fn fill<T: Copy + Send + Sync>(to: &mut [T], from: &[T], order: &[usize]) {
            to.par_iter_mut()
                .zip(order)
                .for_each(|(t, &o)| *t = from[o]);
        }
        fill(&mut n.ncontact, &self.ncontact, order);
        fill(&mut n.exit, &self.exit, order);
        fill(&mut n.inside, &self.inside, order);
        if t > 0 {
            // Chunk by chunk of the new layout: slot s of atom li of chunk
            // b at s * chunk + li of that chunk's block.
            n.walls
                .par_chunks_mut(chunk * t)
                .zip(n.shear.par_chunks_mut(chunk * t))
                .enumerate()
                .for_each(|(b, (walls, shear))| {
                    let atoms =
                        &order[(b * chunk).min(order.len())..((b + 1) * chunk).min(order.len())];
                    for (li, &o) in atoms.iter().enumerate() {
                        for s in 0..t {
                            let from = self.at(o, s);
                            walls[s * chunk + li] = self.walls[from];
                            shear[s * chunk + li] = self.shear[from];
                        }
                    }
                });
        }
        n
    }

    /// Atom i's history replaced by the last atom's, which leaves (as
    /// [`Atoms::swap_remove`](crate::engine::atoms::Atoms::swap_remove)):
    /// the vacated slots are cleared, as a fresh layout has them.
    pub fn swap_remove(&mut self, i: usize) {
        // (The history covers every atom from the run's setup on.)
        let Some(last) = self.ncontact.len().checked_sub(1).filter(|&l| i <= l) else {
            return;
        };
        for k in 0..self.tmax {
            let (to, from) = (self.at(i, k), self.at(last, k));
            self.walls[to] = self.walls[from];
            self.shear[to] = self.shear[from];
            self.walls[from] = 0;
            self.shear[from] = [0.0; 3];
        }
        self.ncontact.swap_remove(i);
        self.exit.swap_remove(i);
        self.inside.swap_remove(i);
        let padded = padded_slots(last, self.chunk, self.tmax);
        self.walls.truncate(padded);
        self.shear.truncate(padded);
    }

    /// The same contacts laid out for `tmax` slots per atom and `natoms`
    /// atoms (a restart file's history for a fix whose region differs).
    pub fn with_slots(&self, tmax: usize, natoms: usize) -> WallHistory {
        let mut h = WallHistory::new(tmax, natoms, self.chunk);
        for i in 0..natoms.min(self.ncontact.len()) {
            let n = (self.ncontact[i] as usize).min(tmax);
            h.ncontact[i] = n as u8;
            h.exit[i] = self.exit[i];
            h.inside[i] = self.inside[i];
            for k in 0..n {
                let (from, to) = (self.at(i, k), h.at(i, k));
                h.walls[to] = self.walls[from];
                h.shear[to] = self.shear[from];
            }
        }
        h
    }

    /// Reorder with the atoms (new k = old `order[k]`).
    pub fn gather(&mut self, order: &[usize]) {
        *self = self.relaid(order, self.chunk);
    }

    /// Lay the slots out for chunks of `chunk` atoms (the sweep's).
    pub fn set_chunk(&mut self, chunk: usize) {
        if chunk != self.chunk {
            let order: Vec<usize> = (0..self.ncontact.len()).collect();
            *self = self.relaid(&order, chunk);
        }
    }

    /// Atoms created since the fix was defined start with no wall contacts.
    /// (A slot's place depends only on the atom index, so this only extends.)
    /// Layout consistent for at most `n` atoms (a history read from a
    /// file, before a run indexes it).
    pub fn check(&self, n: usize) -> Result<(), String> {
        let m = self.ncontact.len();
        let ok = self.tmax <= MAX_SLOTS
            && self.chunk > 0
            && self.chunk <= crate::engine::MAX_CHUNK
            && m <= n
            && self.exit.len() == m
            && self.inside.len() == m
            && self.walls.len() == padded_slots(m, self.chunk, self.tmax)
            && self.shear.len() == self.walls.len()
            && self.ncontact.iter().all(|&c| c as usize <= self.tmax);
        if ok {
            Ok(())
        } else {
            Err("its wall contact history is inconsistent".into())
        }
    }

    pub fn grow(&mut self, n: usize) {
        self.ncontact.resize(n, 0);
        self.exit.resize(n, 0);
        self.inside.resize(n, false);
        let padded = padded_slots(n, self.chunk, self.tmax);
        self.walls.resize(padded, 0);
        self.shear.resize(padded, [0.0; 3]);
    }

    /// Shear history of atom i's slot k (tests and diagnostics).
    pub fn shear_of(&self, i: usize, k: usize) -> [f64; 3] {
        self.shear[self.at(i, k)]
    }

    /// The per-chunk views, in chunk order.
    pub fn chunks_mut(&mut self) -> impl Iterator<Item = WallChunk<'_>> {
        let (t, c) = (self.tmax.max(1), self.chunk);
        self.ncontact
            .chunks_mut(c)
            .zip(self.walls.chunks_mut(c * t))
            .zip(self.shear.chunks_mut(c * t))
            .zip(self.inside.chunks_mut(c))
            .zip(self.exit.chunks_mut(c))
            .map(
                move |((((ncontact, walls), shear), inside), exit)| WallChunk {
                    ncontact,
                    stride: c,
                    walls,
                    shear,
                    inside,
                    exit,
                },
            )
    }
}
