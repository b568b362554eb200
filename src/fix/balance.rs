//! `fix ID group balance Nfreq thresh ...`: load balancing across MPI ranks.
//!
//! A single-process engine has nothing to balance, but LAMMPS's fix forces
//! a neighbor-list rebuild every Nfreq steps, and that changes trajectories;
//! so the forced rebuilds are kept.

#[derive(Clone, Debug)]
pub struct Balance {
    pub id: String,
    pub nevery: i64,
    pub next_reneighbor: i64,
}

impl Balance {
    /// `FixBalance::setup_pre_exchange`.
    pub fn setup(&mut self, step: i64) {
        if self.nevery > 0 {
            self.next_reneighbor = (step / self.nevery) * self.nevery + self.nevery;
        } else {
            self.next_reneighbor = -1;
        }
    }

    /// `FixBalance::pre_exchange` on a rebuild step.
    pub fn pre_exchange(&mut self, step: i64) {
        if self.nevery > 0 && step >= self.next_reneighbor {
            self.next_reneighbor = (step / self.nevery) * self.nevery + self.nevery;
        }
    }
}
