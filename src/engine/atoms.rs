//! Per-atom state of `atom_style sphere`, stored as structure of arrays.

/// Owned atoms of the simulation. Every vector has `len()` entries; index
/// order is storage order (LAMMPS's local order), not id order.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Atoms {
    pub id: Vec<i64>,
    pub typ: Vec<i32>,
    pub x: Vec<[f64; 3]>,
    pub v: Vec<[f64; 3]>,
    pub f: Vec<[f64; 3]>,
    pub omega: Vec<[f64; 3]>,
    pub torque: Vec<[f64; 3]>,
    pub radius: Vec<f64>,
    pub rmass: Vec<f64>,
    /// Image flags: how many box lengths each atom has been wrapped by.
    pub image: Vec<[i32; 3]>,
}

impl Atoms {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Add one atom the way `create_atoms` does for atom style sphere:
    /// diameter 1, density 1, at rest.
    pub fn push_default(&mut self, id: i64, typ: i32, x: [f64; 3]) {
        self.id.push(id);
        self.typ.push(typ);
        self.x.push(x);
        self.v.push([0.0; 3]);
        self.f.push([0.0; 3]);
        self.omega.push([0.0; 3]);
        self.torque.push([0.0; 3]);
        self.radius.push(0.5);
        self.rmass
            .push(4.0 * std::f64::consts::PI / 3.0 * 0.5 * 0.5 * 0.5);
        self.image.push([0; 3]);
    }

    /// Atom i leaves and the last atom takes its slot, as LAMMPS's
    /// `AtomVec::copy(nlocal-1, i)` does when an atom leaves the box.
    pub fn swap_remove(&mut self, i: usize) {
        self.id.swap_remove(i);
        self.typ.swap_remove(i);
        self.x.swap_remove(i);
        self.v.swap_remove(i);
        self.f.swap_remove(i);
        self.omega.swap_remove(i);
        self.torque.swap_remove(i);
        self.radius.swap_remove(i);
        self.rmass.swap_remove(i);
        self.image.swap_remove(i);
    }

    /// Reorder (and possibly shrink) to `order`: new atom k is old atom order[k].
    pub fn gather(&mut self, order: &[usize]) {
        fn g<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[usize]) {
            use rayon::prelude::*;
            let n: Vec<T> = order.par_iter().with_min_len(4096).map(|&k| v[k]).collect();
            *v = n;
        }
        g(&mut self.id, order);
        g(&mut self.typ, order);
        g(&mut self.x, order);
        g(&mut self.v, order);
        g(&mut self.f, order);
        g(&mut self.omega, order);
        g(&mut self.torque, order);
        g(&mut self.radius, order);
        g(&mut self.rmass, order);
        g(&mut self.image, order);
    }

    /// (radius, mass) when every atom has the same ones (force and
    /// integration kernels then use constants).
    pub fn uniform_radius_mass(&self) -> Option<(f64, f64)> {
        let (&r0, &m0) = (self.radius.first()?, self.rmass.first()?);
        let same = self.radius.iter().all(|&r| r == r0) && self.rmass.iter().all(|&m| m == m0);
        same.then_some((r0, m0))
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }
}

/// Atom ids to storage indices (LAMMPS's `atom->map`), for commands that
/// name atoms one at a time: a restart written as thousands of
/// `create_atoms single` and `set atom ID` lines would otherwise scan
/// every atom per line. Runs reorder and drop atoms behind its back, so
/// every hit is checked against `Atoms::id` and a miss rebuilds it once.
#[derive(Clone, Debug, Default)]
pub struct IdMap {
    index: Vec<u32>,
    /// Atom count, last atom's id and largest id when last in step.
    len: usize,
    last: Option<i64>,
    max_id: i64,
}

impl IdMap {
    const NONE: u32 = u32::MAX;

    fn in_step(&self, atoms: &Atoms) -> bool {
        self.len == atoms.len() && self.last == atoms.id.last().copied()
    }

    fn rebuild(&mut self, atoms: &Atoms) {
        self.len = atoms.len();
        self.last = atoms.id.last().copied();
        self.max_id = atoms.id.iter().copied().max().unwrap_or(0);
        self.index.clear();
        for (k, &id) in atoms.id.iter().enumerate() {
            self.put(id, k);
        }
    }

    /// Ids kept in the map for `len` atoms: the dense ones (sparse ids are
    /// left to a scan).
    fn reach(len: usize) -> i64 {
        4 * len as i64 + 1024
    }

    fn put(&mut self, id: i64, k: usize) {
        if (0..Self::reach(self.len)).contains(&id) {
            let id = id as usize;
            if id >= self.index.len() {
                self.index.resize(id + 1, Self::NONE);
            }
            self.index[id] = k as u32;
        }
    }

    /// The largest atom id (0 with no atoms).
    pub fn max_id(&mut self, atoms: &Atoms) -> i64 {
        if !self.in_step(atoms) {
            self.rebuild(atoms);
        }
        self.max_id
    }

    /// Record that `atoms` just gained its last atom (`create_atoms single`).
    pub fn appended(&mut self, atoms: &Atoms) {
        if self.len + 1 == atoms.len() {
            let k = self.len;
            let id = atoms.id[k];
            self.len += 1;
            self.put(id, k);
            self.last = Some(id);
            self.max_id = self.max_id.max(id);
        }
    }

    /// Storage indices of the atoms with ids in `lo..=hi`, in storage order.
    pub fn select(&mut self, atoms: &Atoms, lo: i64, hi: i64) -> Vec<usize> {
        let wide = hi < lo || lo < 0 || (hi - lo) as usize >= atoms.len();
        if wide || hi >= Self::reach(atoms.len()) {
            return (0..atoms.len())
                .filter(|&k| (lo..=hi).contains(&atoms.id[k]))
                .collect();
        }
        let fresh = !self.in_step(atoms);
        if fresh {
            self.rebuild(atoms);
        }
        let look = |m: &IdMap| -> Option<Vec<usize>> {
            let mut found = Vec::new();
            for id in lo..=hi {
                let k = *m.index.get(id as usize)? as usize;
                if k >= atoms.len() || atoms.id[k] != id {
                    return None;
                }
                found.push(k);
            }
            Some(found)
        };
        let mut found = match look(self) {
            Some(found) => found,
            None => {
                // Out of date, or some id is absent: rebuilt (unless it
                // just was), the map is complete (every id below its
                // reach is in it).
                if !fresh {
                    self.rebuild(atoms);
                }
                (lo..=hi)
                    .filter_map(|id| {
                        let k = *self.index.get(id as usize)?;
                        (k != Self::NONE).then_some(k as usize)
                    })
                    .collect()
            }
        };
        found.sort_unstable();
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn atoms(ids: &[i64]) -> Atoms {
        let mut a = Atoms::default();
        for &id in ids {
            a.push_default(id, 1, [0.0; 3]);
        }
        a
    }

    #[test]
    fn id_map_follows_appends_reorders_and_losses() {
        let mut a = Atoms::default();
        let mut m = IdMap::default();
        for _ in 0..5 {
            let id = m.max_id(&a) + 1;
            a.push_default(id, 1, [0.0; 3]);
            m.appended(&a);
        }
        assert_eq!(a.id, vec![1, 2, 3, 4, 5]);
        assert_eq!(m.select(&a, 4, 4), vec![3]);
        assert_eq!(m.select(&a, 2, 3), vec![1, 2]);
        // A run sorts the atoms (same count, same last id: only the
        // checked hits show the map is out of date) ...
        a.gather(&[3, 0, 2, 1, 4]);
        assert_eq!(a.id, vec![4, 1, 3, 2, 5]);
        assert_eq!(m.select(&a, 4, 4), vec![0]);
        assert_eq!(m.select(&a, 2, 3), vec![2, 3]);
        // ... and loses some: the largest id goes with them.
        a.gather(&[0, 1, 2, 3]);
        assert_eq!(a.id, vec![4, 1, 3, 2]);
        assert_eq!(m.max_id(&a), 4);
        assert_eq!(m.select(&a, 5, 5), Vec::<usize>::new());
        assert_eq!(m.select(&a, 1, 1), vec![1]);
    }

    #[test]
    fn id_map_selects_like_a_scan_for_sparse_and_missing_ids() {
        let a = atoms(&[7, 1_000_000, 3, 9]);
        let mut m = IdMap::default();
        assert_eq!(m.max_id(&a), 1_000_000);
        let scan = |lo: i64, hi: i64| -> Vec<usize> {
            (0..a.len())
                .filter(|&k| (lo..=hi).contains(&a.id[k]))
                .collect()
        };
        for (lo, hi) in [
            (3, 3),
            (7, 9),
            (4, 6),
            (1_000_000, 1_000_000),
            (1, 2_000_000),
            (8, 8),
        ] {
            assert_eq!(m.select(&a, lo, hi), scan(lo, hi), "ids {lo}..={hi}");
        }
    }
}
