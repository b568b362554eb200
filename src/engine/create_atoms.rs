//! `create_atoms TYPE random N SEED REGION`.

use super::atoms::Atoms;
use super::domain::Domain;
use super::random_park::RanPark;
use crate::region::Region;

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
