//! A list rebuild and what decides it, in LAMMPS's order: `Neighbor::decide`
//! (with the displacement check), then pbc wrap, `Comm::exchange` (atoms
//! leaving through fixed boundaries), `Atom::sort`, the pair list build and
//! its contact candidates; between rebuilds, the candidates' refilter.

use super::error::RunError;
use super::neighbor;
use super::system::Step;
use rayon::prelude::*;
use std::time::Instant;

/// Contact candidates are the listed pairs within `radsum + this * skin`:
/// a quarter of the skin keeps them few while refiltering stays rare.
const CANDIDATE_FRACTION: f64 = 0.25;

impl Step<'_> {
    /// Remove atoms outside the box in non-periodic dimensions, as
    /// `CommBrick::exchange` does on one process (the last atom moves into
    /// the freed slot), dimension by dimension.
    pub(super) fn exchange(&mut self) {
        let domain = self.scene.domain.clone().expect("box");
        let (lo, hi) = (domain.lo, domain.hi);
        let beyond = |x: &[f64; 3], d: usize| x[d] < lo[d] || x[d] >= hi[d];
        // Almost always nobody left: checked in parallel first.
        let any_beyond = |x: &[f64; 3]| (0..3).any(|d| beyond(x, d));
        if !self
            .state
            .atoms
            .x
            .par_iter()
            .with_min_len(4096)
            .any(any_beyond)
        {
            return;
        }
        for d in 0..3 {
            let mut i = 0;
            while i < self.state.atoms.len() {
                let x = self.state.atoms.x[i];
                if beyond(&x, d) {
                    self.state.run.energy_lost += self.view().atom_energy(i);
                    let exit = self
                        .state
                        .fixes
                        .iter()
                        .filter_map(|s| s.exit_kind(i))
                        .max()
                        .unwrap_or(0);
                    self.state.run.lost_atoms.push(super::stability::LostAtom {
                        step: self.state.step,
                        id: self.state.atoms.id[i],
                        dim: d,
                        upper: x[d] >= hi[d],
                        exit,
                    });
                    self.swap_remove_atom(i);
                } else {
                    i += 1;
                }
            }
        }
    }

    /// Atom i leaves; the last atom takes its index in every per-atom
    /// array (in place: a few atoms leave at a rebuild, of thousands).
    /// (`xhold` is not among them: the rebuild sets it afresh after.)
    pub(super) fn swap_remove_atom(&mut self, i: usize) {
        self.state.atoms.swap_remove(i);
        for s in &mut self.state.fixes {
            s.swap_remove(i);
        }
    }

    /// Apply an atom permutation (with deletions) to every per-atom array
    /// (but `xhold`, which the rebuild sets afresh after).
    pub(super) fn gather_atoms(&mut self, order: &[usize]) {
        self.state.atoms.gather(order);
        for s in &mut self.state.fixes {
            s.gather(order);
        }
    }

    /// `Atom::sort`: stable order by spatial bin of size half the neighbor
    /// cutoff over the box, x fastest.
    pub(super) fn sort_atoms(&mut self) {
        self.state.neigh.nextsort =
            (self.state.step / self.scene.sortfreq) * self.scene.sortfreq + self.scene.sortfreq;
        let binsize = self.state.neigh.sort_binsize;
        if binsize <= 0.0 {
            return;
        }
        let d = self.scene.domain.as_ref().expect("box");
        let bininv = 1.0 / binsize;
        let mut nb = [0i64; 3];
        let mut inv = [0.0; 3];
        for k in 0..3 {
            nb[k] = (((d.hi[k] - d.lo[k]) * bininv) as i64).max(1);
            inv[k] = nb[k] as f64 / (d.hi[k] - d.lo[k]);
        }
        if nb[0] * nb[1] * nb[2] == 1 {
            return;
        }
        let lo = d.lo;
        let bins: Vec<i64> = self
            .state
            .atoms
            .x
            .par_iter()
            .with_min_len(4096)
            .map(|x| {
                let mut c = [0i64; 3];
                for k in 0..3 {
                    c[k] = (((x[k] - lo[k]) * inv[k]) as i64).clamp(0, nb[k] - 1);
                }
                c[2] * nb[1] * nb[0] + c[1] * nb[0] + c[0]
            })
            .collect();
        let mut order: Vec<usize> = (0..self.state.atoms.len()).collect();
        // Stable, as LAMMPS's sort by bin keeps index order within a bin.
        order.par_sort_by_key(|&i| bins[i]);
        if order.iter().enumerate().any(|(k, &i)| k != i) {
            self.gather_atoms(&order);
        }
    }

    /// Wrap, drop lost atoms, sort when due, rebuild the pair list.
    pub(super) fn reneighbor(&mut self, sort_due: bool) -> Result<(), RunError> {
        let t0 = Instant::now();
        for (f, s) in self.scene.fixes.iter().zip(&mut self.state.fixes) {
            f.pre_exchange(self.state.step, s);
        }
        let th = Instant::now();
        let history = self
            .state
            .neigh
            .pairlist
            .prior_history(&self.state.atoms.id);
        self.work.stats.add("rebuild: history", th);
        let domain = self.scene.domain.clone().expect("box");
        if self
            .state
            .atoms
            .x
            .par_iter()
            .with_min_len(4096)
            .any(|x| !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()))
        {
            return Err(RunError::NonNumericCoords);
        }
        {
            let a = &mut self.state.atoms;
            a.x.par_iter_mut()
                .zip(a.image.par_iter_mut())
                .for_each(|(x, im)| domain.wrap(x, im));
        }
        let tx = Instant::now();
        self.exchange();
        if sort_due && self.scene.sortfreq > 0 {
            self.sort_atoms();
        }
        self.work.stats.add("rebuild: wrap, exchange, sort", tx);
        self.set_chunk(super::chunk_size(
            self.state.atoms.len(),
            rayon::current_num_threads(),
        ));
        if self.scene.pair.is_some() {
            let tb = Instant::now();
            let old = std::mem::take(&mut self.state.neigh.pairlist);
            self.state.neigh.pairlist = neighbor::build(
                &self.state.atoms,
                &domain,
                (self.scene.neighbor.skin, self.state.neigh.cutneighmax),
                &history,
                self.scene.newton_pair,
                self.scene.neighbor.one,
                old,
            )
            .map_err(|m| RunError::NotReady(m.into()))?;
            self.work.stats.add("rebuild: pair list", tb);
            self.state.neigh.pairlist.chunk = self.state.neigh.chunk;
            self.state.neigh.pairlist.filter_candidates(
                &self.state.atoms,
                self.prd(),
                CANDIDATE_FRACTION * self.scene.neighbor.skin,
            );
        }
        self.state.neigh.xhold.clone_from(&self.state.atoms.x);
        self.state.neigh.moved_since_build = 0.0;
        self.state.neigh.moved_since_filter = 0.0;
        self.state.neigh.ago = 0;
        self.work.stats.neighbor_builds += 1;
        self.work.stats.neigh_time += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Sweep in chunks of `chunk` atoms from now on: the wall histories
    /// are laid out by chunk (the pair list takes it at its next filter).
    pub(super) fn set_chunk(&mut self, chunk: usize) {
        self.state.neigh.chunk = chunk;
        for s in &mut self.state.fixes {
            s.set_chunk(chunk);
        }
    }

    /// `Neighbor::decide` with `check_distance`. The exact distance check
    /// (against `xhold`) runs only when the bound on the displacement
    /// reaches the trigger; below it the check cannot fire.
    pub(super) fn decide(&mut self, forced: bool) -> bool {
        if forced {
            return true;
        }
        let step = self.state.step;
        let fixes = self.scene.fixes.iter().zip(&self.state.fixes);
        if fixes.clone().any(|(f, s)| f.forces_reneighbor(step, s)) {
            return true;
        }
        self.state.neigh.ago += 1;
        let nb = &self.scene.neighbor;
        if self.state.neigh.ago >= nb.delay && self.state.neigh.ago % nb.every == 0 {
            if nb.once {
                return false;
            }
            if !nb.check {
                return true;
            }
            let half_skin = 0.5 * nb.skin;
            if self.state.neigh.moved_since_build * (1.0 + 1e-9) < half_skin {
                return false;
            }
            let d2 = neighbor::max_d2(&self.state.atoms.x, &self.state.neigh.xhold);
            let moved = d2 > half_skin * half_skin;
            if moved && self.state.neigh.ago == nb.every.max(nb.delay) {
                self.work.stats.dangerous_builds += 1;
            }
            if !moved {
                self.state.neigh.moved_since_build = d2.sqrt();
            }
            moved
        } else {
            false
        }
    }

    /// Refilter the contact candidates if some atom may have moved far
    /// enough for a left-out pair to touch (exact check past the bound).
    pub(super) fn refresh_candidates(&mut self) {
        let lim = self.state.neigh.pairlist.stale_distance();
        if self.state.neigh.moved_since_filter * (1.0 + 1e-9) < lim {
            return;
        }
        let tc = Instant::now();
        let d2 = neighbor::max_d2(&self.state.atoms.x, &self.state.neigh.pairlist.sub_x);
        self.work.stats.add("candidate displacement check", tc);
        if d2 > lim * lim {
            let t = Instant::now();
            self.state.neigh.pairlist.filter_candidates(
                &self.state.atoms,
                self.prd(),
                CANDIDATE_FRACTION * self.scene.neighbor.skin,
            );
            self.state.neigh.moved_since_filter = 0.0;
            // Part of neighboring, as LAMMPS's timing breakdown counts it.
            self.work.stats.neigh_time += t.elapsed().as_secs_f64();
            self.work.stats.add("contact candidates", t);
        } else {
            self.state.neigh.moved_since_filter = d2.sqrt();
        }
    }

    pub(super) fn prd(&self) -> [f64; 3] {
        let d = self.scene.domain.as_ref().expect("box");
        [d.prd(0), d.prd(1), d.prd(2)]
    }
}
