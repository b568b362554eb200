//! A block, or a union of blocks, all `side in` (the thesis's silo), as
//! flat faces: its `Region::match` and `Region::surface` computed without
//! the general region machinery, for the wall's every-step contact search.

use super::{Block, Contact, Region, Shape};

/// One member block and the number of its first wall (LAMMPS's
/// `walloffset`: the members before it have that many walls).
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    pub block: Block,
    pub off: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Blocks {
    pub members: Vec<Member>,
}

/// [`Blocks::classify`]: inside the first member, near none of its faces
/// and clear of the other members (no contact).
pub const FAR: u8 = 6;
/// [`Blocks::classify`]: any case but one face or none (the full search
/// decides).
pub const OTHER: u8 = 7;

impl Blocks {
    /// The region as blocks, when it is a `side in` block or a `side in`
    /// union of `side in` blocks.
    pub fn of(region: &Region) -> Option<Blocks> {
        if !region.interior {
            return None;
        }
        match &region.shape {
            Shape::Block(b) => Some(Blocks {
                members: vec![Member {
                    block: b.clone(),
                    off: 0,
                }],
            }),
            Shape::Union(u) => {
                let mut members = Vec::new();
                let mut off = 0;
                for m in &u.members {
                    match &m.shape {
                        Shape::Block(b) if m.interior => members.push(Member {
                            block: b.clone(),
                            off,
                        }),
                        _ => return None,
                    }
                    off += m.cmax();
                }
                Some(Blocks { members })
            }
        }
    }

    /// Whether a point just outside the region left it through an opening:
    /// the member surface point nearest to it is inside another member
    /// (else it left through a wall).
    pub fn exits_through_opening(&self, x: &[f64; 3]) -> bool {
        let mut best = (f64::INFINITY, [0.0; 3], 0usize);
        for (m, Member { block, .. }) in self.members.iter().enumerate() {
            let (lo, hi) = (&block.lo, &block.hi);
            let p = [
                x[0].clamp(lo[0], hi[0]),
                x[1].clamp(lo[1], hi[1]),
                x[2].clamp(lo[2], hi[2]),
            ];
            let d = (0..3).map(|k| (x[k] - p[k]).powi(2)).sum::<f64>();
            if d < best.0 {
                best = (d, p, m);
            }
        }
        let (_, p, m) = best;
        self.members
            .iter()
            .enumerate()
            .any(|(o, other)| o != m && other.block.inside(&p))
    }

    /// Sort points (centres `x`, cutoffs `radius`) for a one-contact fast
    /// path: `code[i]` is the face (0..6, LAMMPS's order) when the point is
    /// inside the first member, within its cutoff of exactly that one of
    /// its faces and farther than the cutoff from every other member (so
    /// that no other member adds or covers a contact: [`Blocks::contacts`]
    /// would find this one contact, `dist[i]` from the face); [`FAR`] when
    /// it is inside the first member, near none of its faces and likewise
    /// clear of the others (no contact); [`OTHER`] otherwise. Branch-free,
    /// so it vectorises; at most `N` points.
    #[inline(never)]
    pub fn classify<const N: usize>(
        &self,
        x: &[[f64; 3]],
        radius: &[f64],
        code: &mut [u8; N],
        dist: &mut [f64; N],
    ) {
        let n = x.len().min(radius.len()).min(N);
        // A copy, as the loop reads it for every point.
        let Block { lo, hi } = self.members[0].block;
        let first = Block { lo, hi };
        for li in 0..n {
            let (xi, cut) = (&x[li], radius[li]);
            let d = first.face_distances(xi);
            // Selects only (the lowest near face wins), so lanes vectorise.
            let (mut inside, mut count, mut c, mut dk) = (true, 0u8, FAR, 0.0);
            for k in (0..6).rev() {
                let near = d[k] < cut;
                inside &= d[k] >= 0.0;
                count += near as u8;
                c = if near { k as u8 } else { c };
                dk = if near { d[k] } else { dk };
            }
            code[li] = if !inside || count > 1 { OTHER } else { c };
            dist[li] = dk;
        }
        for Member { block, .. } in &self.members[1..] {
            let (l, h) = (&block.lo, &block.hi);
            for li in 0..n {
                let (xi, cut) = (&x[li], radius[li]);
                // Non-short-circuit ORs and a select: the loop vectorises.
                let away = |d: usize| (xi[d] <= l[d] - cut) | (xi[d] >= h[d] + cut);
                let clear = away(0) | away(1) | away(2);
                code[li] = if clear { code[li] } else { OTHER };
            }
        }
    }

    /// `Region::match` then `Region::surface`, as the block and union
    /// styles compute them: the contacts within `cutoff` of a sphere at
    /// `x`, in their order, stored while `out` has room; how many there
    /// are, or None when the point is outside the region.
    #[inline]
    pub fn contacts<const N: usize>(
        &self,
        x: &[f64; 3],
        cutoff: f64,
        out: &mut [Contact; N],
    ) -> Option<usize> {
        let single = self.members.len() == 1;
        let mut n = 0;
        let mut any = false;
        for (mi, Member { block, off }) in self.members.iter().enumerate() {
            let (d, inside, mut near) = block.faces(x, cutoff);
            if !inside {
                continue;
            }
            any = true;
            while near != 0 {
                let k = near.trailing_zeros() as usize;
                near &= near - 1;
                let ct = Block::face_contact(k, d[k], *off);
                if !single {
                    // The union keeps a contact whose surface point is
                    // inside no other member.
                    let del = ct.del;
                    let s = [x[0] - del[0], x[1] - del[1], x[2] - del[2]];
                    let covered = self
                        .members
                        .iter()
                        .enumerate()
                        .any(|(mj, other)| mj != mi && other.block.inside(&s));
                    if covered {
                        continue;
                    }
                }
                if n < out.len() {
                    out[n] = ct;
                }
                n += 1;
            }
        }
        any.then_some(n)
    }
}

#[cfg(test)]
mod tests {
    use super::super::Union;
    use super::*;

    fn block(lo: [f64; 3], hi: [f64; 3]) -> Region {
        Region {
            id: "b".into(),
            shape: Shape::Block(Block { lo, hi }),
            interior: true,
        }
    }

    /// The thesis's silo: a slab whose floor has a zero-thickness outlet.
    fn silo() -> Region {
        Region {
            id: "hopreg".into(),
            shape: Shape::Union(Union {
                members: vec![
                    block([10.0, 10.0, -20.0], [11.1, 73.3, 600.0]),
                    block([10.0, 31.65, -20.0], [11.1, 51.65, -20.0]),
                ],
            }),
            interior: true,
        }
    }

    /// Points over the silo's bottom, the outlet's edges and outside it.
    fn points() -> Vec<([f64; 3], f64)> {
        let mut rnd = crate::test_support::centred_uniform(5);
        (0..20_000)
            .map(|_| {
                let x = [
                    10.55 + 1.4 * rnd(),
                    41.65 + 30.0 * rnd(),
                    -19.0 + 3.0 * rnd(),
                ];
                (x, 0.45 + 0.1 * rnd())
            })
            .collect()
    }

    #[test]
    fn contacts_are_the_region_surface() {
        for region in [silo(), block([10.0, 10.0, -20.0], [11.1, 73.3, 600.0])] {
            let bl = Blocks::of(&region).expect("blocks");
            let (mut seen, mut general) = ([0usize; 3], Vec::new());
            for (x, cut) in points() {
                let mut out = [Contact::default(); 12];
                let got = bl.contacts(&x, cut, &mut out);
                if !region.matches(&x, false) {
                    assert_eq!(got, None, "{x:?}");
                    seen[0] += 1;
                    continue;
                }
                general.clear();
                let n = region.surface(&x, cut, false, &mut general);
                assert_eq!(got, Some(n), "{x:?}");
                assert_eq!(&out[..n], &general[..], "{x:?}");
                seen[1 + (n > 1) as usize] += 1;
            }
            assert!(seen.iter().all(|&s| s > 100), "{seen:?}");
        }
    }

    #[test]
    fn classify_agrees_with_contacts() {
        let bl = Blocks::of(&silo()).unwrap();
        let (x, cut): (Vec<_>, Vec<_>) = points().into_iter().unzip();
        let mut seen = [0usize; 3];
        for (xs, cs) in x.chunks(512).zip(cut.chunks(512)) {
            let (mut code, mut dist) = ([0u8; 512], [0.0; 512]);
            bl.classify(xs, cs, &mut code, &mut dist);
            for li in 0..xs.len() {
                let mut out = [Contact::default(); 12];
                let got = bl.contacts(&xs[li], cs[li], &mut out);
                match code[li] {
                    FAR => assert_eq!(got, Some(0)),
                    OTHER => {
                        seen[2] += 1;
                        continue;
                    }
                    k => {
                        assert_eq!(got, Some(1));
                        assert_eq!((out[0].iwall, out[0].r), (k as usize, dist[li]));
                    }
                }
                seen[(code[li] != FAR) as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&s| s > 100), "{seen:?}");
    }

    #[test]
    fn exits_through_the_outlet_or_a_wall() {
        let bl = Blocks::of(&silo()).unwrap();
        // Just below the outlet, and just below the floor beside it.
        assert!(bl.exits_through_opening(&[10.5, 40.0, -20.1]));
        assert!(!bl.exits_through_opening(&[10.5, 20.0, -20.1]));
        // Through a side wall.
        assert!(!bl.exits_through_opening(&[11.2, 40.0, -19.5]));
    }
}
