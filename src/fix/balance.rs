//! `fix ID group balance Nfreq thresh ...`: load balancing across MPI ranks.
//!
//! A single-process engine has nothing to balance, but LAMMPS's fix forces
//! a neighbor-list rebuild every Nfreq steps, and that changes trajectories;
//! so the forced rebuilds are kept.

use super::{Fix, FixState};
use crate::args::{illegal, inumeric, numeric};

#[derive(Clone, Debug)]
pub struct Balance {
    pub id: String,
    pub nevery: i64,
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
        })
    }

    /// `FixBalance::setup_pre_exchange` and `pre_exchange` on a rebuild
    /// step: the next multiple of Nfreq after `step`.
    fn next_after(&self, step: i64) -> i64 {
        (step / self.nevery) * self.nevery + self.nevery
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
    fn new_state(&self, _natoms: usize) -> FixState {
        FixState::NextReneighbor(-1)
    }
    fn setup(&self, step: i64, state: &mut FixState) {
        if let FixState::NextReneighbor(next) = state {
            *next = if self.nevery > 0 {
                self.next_after(step)
            } else {
                -1
            };
        }
    }
    fn pre_exchange(&self, step: i64, state: &mut FixState) {
        if let FixState::NextReneighbor(next) = state {
            if self.nevery > 0 && step >= *next {
                *next = self.next_after(step);
            }
        }
    }
    fn forces_reneighbor(&self, step: i64, state: &FixState) -> bool {
        matches!(state, FixState::NextReneighbor(next) if self.nevery > 0 && step == *next)
    }
}
