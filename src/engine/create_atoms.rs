//! `create_atoms TYPE random N SEED REGION`.

use super::atoms::Atoms;
use super::domain::Domain;
use super::random_park::RanPark;
use crate::region::Region;

/// Bytes one atom takes in `Atoms` (id, type, x, v, f, omega, torque,
/// radius, rmass, image): 160.
pub const BYTES_PER_ATOM: u64 = (8 + 4 + 5 * 24 + 8 + 8 + 12) as u64;

/// `MemAvailable` from /proc/meminfo, in bytes (None where there is none).
fn mem_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb.saturating_mul(1024))
}

/// Room for `n` more atoms, or an error saying how much memory they need:
/// a count from the script must not end in an allocation abort. (LAMMPS
/// 29Sep2021 reads `create_atoms 1 random 100000000000 ...` with atoi, so
/// it tries 1215752192 atoms, growing its arrays until one fails: under a
/// 1 GB address limit "ERROR on proc 0: Failed to reallocate 15925248 bytes
/// for array atom:image (src/memory.cpp:105)", measured.)
fn reserve(atoms: &mut Atoms, n: i64) -> Result<(), String> {
    let need = n as f64 * BYTES_PER_ATOM as f64;
    let gb = |b: f64| crate::cformat::fmt_f64("%.2g", b / 1e9);
    let too_big = |avail: Option<u64>| {
        let have = match avail {
            Some(a) => format!("{} GB available", gb(a as f64)),
            None => "allocation failed".into(),
        };
        format!(
            "create_atoms would need {} GB for {} atoms ({have})",
            gb(need),
            crate::cformat::fmt_f64("%.2g", n as f64)
        )
    };
    // (Below a gigabyte try_reserve alone: no file read in the timed command.)
    let avail = if need > 1e9 { mem_available() } else { None };
    if avail.is_some_and(|a| need > a as f64) || need > isize::MAX as f64 {
        return Err(too_big(avail));
    }
    let n = n as usize;
    let fail = |_| too_big(None);
    atoms.id.try_reserve(n).map_err(fail)?;
    atoms.typ.try_reserve(n).map_err(fail)?;
    atoms.x.try_reserve(n).map_err(fail)?;
    atoms.v.try_reserve(n).map_err(fail)?;
    atoms.f.try_reserve(n).map_err(fail)?;
    atoms.omega.try_reserve(n).map_err(fail)?;
    atoms.torque.try_reserve(n).map_err(fail)?;
    atoms.radius.try_reserve(n).map_err(fail)?;
    atoms.rmass.try_reserve(n).map_err(fail)?;
    atoms.image.try_reserve(n).map_err(fail)?;
    Ok(())
}

/// Insert `n` atoms at random points, as `CreateAtoms::add_random` on one
/// process: 30 warm-up draws, then x, y, z drawn in the box clipped to the
/// region's bounding box until the region contains the point. Ids follow
/// the largest existing id. Returns how many were created.
pub fn random(
    atoms: &mut Atoms,
    domain: &Domain,
    typ: i32,
    n: i64,
    seed: i32,
    region: Option<&Region>,
) -> Result<i64, String> {
    let mut rng = RanPark::new(seed)?;
    for _ in 0..30 {
        rng.uniform();
    }
    let mut lo = domain.lo;
    let mut hi = domain.hi;
    if let Some((elo, ehi)) = region.and_then(|r| r.extent()) {
        for d in 0..3 {
            lo[d] = lo[d].max(elo[d]);
            hi[d] = hi[d].min(ehi[d]);
        }
    }
    if (0..3).any(|d| lo[d] > hi[d]) {
        return Err("No overlap of box and region for create_atoms".into());
    }
    reserve(atoms, n)?;
    let mut next_id = atoms.id.iter().copied().max().unwrap_or(0) + 1;
    let mut created = 0;
    for _ in 0..n {
        let mut tries: u64 = 0;
        let p = loop {
            let p = [
                lo[0] + rng.uniform() * (hi[0] - lo[0]),
                lo[1] + rng.uniform() * (hi[1] - lo[1]),
                lo[2] + rng.uniform() * (hi[2] - lo[2]),
            ];
            if region.is_none_or(|r| r.matches(&p, false)) {
                break p;
            }
            tries += 1;
            if tries > 100_000_000 {
                return Err("create_atoms random: region never matched a trial point".into());
            }
        };
        // The owning process keeps points in [sublo, subhi).
        if (0..3).all(|d| p[d] >= domain.lo[d] && p[d] < domain.hi[d]) {
            atoms.push_default(next_id, typ, p);
            next_id += 1;
            created += 1;
        }
    }
    Ok(created)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::size_of;

    #[test]
    fn bytes_per_atom_is_the_atoms_fields() {
        let sum = size_of::<i64>()
            + size_of::<i32>()
            + 5 * size_of::<[f64; 3]>()
            + 2 * size_of::<f64>()
            + size_of::<[i32; 3]>();
        assert_eq!(BYTES_PER_ATOM as usize, sum);
    }
}
