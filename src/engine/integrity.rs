//! What a run state read from a file (restart file, checkpoint) must
//! satisfy before a run uses it: a file that passed its checksum may still
//! have been written by something other than lmpgran, and a run indexes
//! atoms, pairs and histories through what it holds.

use super::domain::Domain;
use super::system::State;
use crate::fix::FixState;

/// Every per-atom array as long as the atoms, types and ids valid,
/// numbers finite, lists and histories within the atoms.
pub fn check(state: &State, domain: &Domain, ntypes: usize) -> Result<(), String> {
    let a = &state.atoms;
    let n = a.len();
    let lens = [
        a.typ.len(),
        a.x.len(),
        a.v.len(),
        a.f.len(),
        a.omega.len(),
        a.torque.len(),
        a.radius.len(),
        a.rmass.len(),
        a.image.len(),
    ];
    if lens.iter().any(|&l| l != n) {
        return Err("its per-atom arrays differ in length".into());
    }
    if n > i32::MAX as usize {
        return Err(format!("it holds {n} atoms"));
    }
    if a.typ.iter().any(|&t| t < 1 || t as usize > ntypes) {
        return Err(format!("an atom has a type outside 1-{ntypes}"));
    }
    let mut ids = a.id.clone();
    ids.sort_unstable();
    if ids.first().is_some_and(|&i| i < 1) || ids.windows(2).any(|w| w[0] == w[1]) {
        return Err("its atom IDs are not positive and distinct".into());
    }
    let finite3 = |v: &[[f64; 3]]| v.iter().flatten().all(|c| c.is_finite());
    if !(finite3(&a.x) && finite3(&a.v) && finite3(&a.omega))
        || a.radius.iter().any(|r| !(r.is_finite() && *r >= 0.0))
        || a.rmass.iter().any(|m| !(m.is_finite() && *m > 0.0))
    {
        return Err(
            "an atom has a position, velocity, radius or mass that is not a finite number".into(),
        );
    }
    let box_ok = (0..3).all(|d| {
        domain.lo[d].is_finite() && domain.hi[d].is_finite() && domain.lo[d] < domain.hi[d]
    });
    if !box_ok {
        return Err("its box is not a finite box of positive size".into());
    }
    let nh = &state.neigh;
    if !(nh.xhold.is_empty() || nh.xhold.len() == n)
        || !(nh.chunk >= 1 && nh.chunk <= super::MAX_CHUNK)
    {
        return Err("its neighbor state is inconsistent".into());
    }
    nh.pairlist.check(n)?;
    let fixes = state
        .fixes
        .iter()
        .chain(state.restored_fixes.iter().map(|r| &r.state));
    for f in fixes {
        match f {
            FixState::Wall(h) => h.check(n)?,
            FixState::HaltClock { tratio, .. } if !tratio.is_finite() => {
                return Err("a fix halt's clock is not a finite number".into())
            }
            _ => {}
        }
    }
    Ok(())
}
