//! `fix ID group balance Nfreq thresh ...`: load balancing across MPI ranks.
//!
//! A single-process engine has nothing to balance, but LAMMPS's fix forces
//! a neighbor-list rebuild every Nfreq steps, and that changes trajectories;
//! so the forced rebuilds are kept.

use super::Fix;
use crate::args::{illegal, inumeric, numeric};

#[derive(Clone, Debug)]
pub struct Balance {
    pub id: String,
    pub nevery: i64,
    pub next_reneighbor: i64,
}

impl Balance {
    /// `fix ID group balance Nfreq thresh style args ...`: only Nfreq acts
    /// here; the threshold is checked as a number, the rest is LAMMPS's.
    pub fn from_args(id: &str, args: &[&str]) -> Result<Self, String> {
        if args.len() < 3 {
            return Err(illegal("fix balance"));
        }
        let nevery = inumeric(args[0])?;
        if nevery < 0 {
            return Err(illegal("fix balance"));
        }
        numeric(args[1])?;
        Ok(Balance {
            id: id.to_string(),
            nevery,
            next_reneighbor: -1,
        })
    }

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

impl Fix for Balance {
    fn id(&self) -> &str {
        &self.id
    }
    fn style(&self) -> &'static str {
        "balance"
    }
    fn describe(&self) -> String {
        format!("forced neighbor rebuild every {} steps", self.nevery)
    }
    fn setup(&mut self, step: i64, _natoms: usize) {
        Balance::setup(self, step);
    }
    fn pre_exchange(&mut self, step: i64) {
        Balance::pre_exchange(self, step);
    }
    fn forces_reneighbor(&self, step: i64) -> bool {
        self.nevery > 0 && step == self.next_reneighbor
    }
}
