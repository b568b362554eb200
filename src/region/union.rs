//! `region ID union N reg1 reg2 ...`.
//!
//! A contact with a member's surface counts only if its surface point is
//! not inside another member: this is how the thesis opens its outlet, by
//! uniting the silo block with a zero-thickness block in its floor.

use super::{Contact, Contacts, Region, BIG};

#[derive(Clone, Debug)]
pub struct Union {
    /// The member regions, as they were when the union was defined
    /// (LAMMPS region ids cannot be redefined, so a copy is exact).
    pub members: Vec<Region>,
}

impl Union {
    pub fn inside(&self, x: &[f64; 3]) -> bool {
        self.members.iter().any(|m| m.matches(x, false))
    }

    pub fn extent(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut lo = [BIG; 3];
        let mut hi = [-BIG; 3];
        for m in &self.members {
            let (l, h) = m.extent()?;
            for d in 0..3 {
                lo[d] = lo[d].min(l[d]);
                hi[d] = hi[d].max(h[d]);
            }
        }
        Some((lo, hi))
    }

    /// Each member's contacts are appended to `out` and the ones this
    /// union does not keep dropped in place (no scratch list: the wall's
    /// general path calls this for every atom it takes, every step).
    pub fn surface_interior(&self, x: &[f64; 3], cutoff: f64, out: &mut Contacts) -> usize {
        let before = out.len();
        let mut walloffset = 0;
        for (i, m) in self.members.iter().enumerate() {
            let start = out.len();
            m.surface(x, cutoff, false, out);
            // A contact counts if its surface point is inside no other member.
            Self::keep_where(out, start, x, |c, s| {
                c.iwall += walloffset;
                !self
                    .members
                    .iter()
                    .enumerate()
                    .any(|(j, o)| j != i && o.matches(s, false))
            });
            walloffset += m.cmax();
        }
        out.len() - before
    }

    pub fn surface_exterior(&self, x: &[f64; 3], cutoff: f64, out: &mut Contacts) -> usize {
        let before = out.len();
        for (i, m) in self.members.iter().enumerate() {
            let start = out.len();
            m.surface(x, cutoff, true, out);
            // A contact counts if its surface point is outside every other member.
            Self::keep_where(out, start, x, |c, s| {
                c.iwall = i;
                self.members
                    .iter()
                    .enumerate()
                    .all(|(j, o)| j == i || o.matches(s, true))
            });
        }
        out.len() - before
    }

    /// Keep, in order, the contacts `out[start..]` of a sphere at `x` for
    /// which `keep` holds, given the contact (to relabel) and its surface point.
    fn keep_where(
        out: &mut Contacts,
        start: usize,
        x: &[f64; 3],
        keep: impl Fn(&mut Contact, &[f64; 3]) -> bool,
    ) {
        let mut kept = start;
        for k in start..out.len() {
            let mut c = out[k];
            let s = [x[0] - c.del[0], x[1] - c.del[1], x[2] - c.del[2]];
            if keep(&mut c, &s) {
                out[kept] = c;
                kept += 1;
            }
        }
        out.truncate(kept);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Block, Region, Shape};
    use super::*;

    fn block(id: &str, lo: [f64; 3], hi: [f64; 3]) -> Region {
        Region {
            id: id.into(),
            shape: Shape::Block(Block { lo, hi }),
            interior: true,
        }
    }

    #[test]
    fn outlet_drops_floor_contact() {
        let silo = block("boxxreg", [10.0, 10.0, -20.0], [11.1, 73.3, 600.0]);
        let hole = block("wallreg", [10.0, 31.65, -20.0], [11.1, 51.65, -20.0]);
        let u = Region {
            id: "hopreg".into(),
            shape: Shape::Union(Union {
                members: vec![silo, hole],
            }),
            interior: true,
        };
        let mut c = Vec::new();
        // Above the outlet: floor contact removed, x-wall contacts kept.
        let n = u.surface(&[10.3, 40.0, -19.8], 0.5, false, &mut c);
        assert_eq!(n, 1);
        assert_eq!(c[0].iwall, 0);
        // Beside the outlet: the floor still holds.
        c.clear();
        let n = u.surface(&[10.3, 20.0, -19.8], 0.5, false, &mut c);
        assert_eq!(n, 2);
        assert_eq!(c[1].iwall, 4);
        // A sphere that fell through the outlet is outside the union.
        assert!(!u.matches(&[10.5, 40.0, -20.5], false));
        assert_eq!(u.tmax(), 6);
        assert_eq!(u.cmax(), 12);
    }
}
