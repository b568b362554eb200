//! `region ID block xlo xhi ylo yhi zlo zhi`.

use super::{Contact, Contacts};

#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl Block {
    /// Surface points count as inside.
    #[inline]
    pub fn inside(&self, x: &[f64; 3]) -> bool {
        let (lo, hi) = (&self.lo, &self.hi);
        x[0] >= lo[0]
            && x[0] <= hi[0]
            && x[1] >= lo[1]
            && x[1] <= hi[1]
            && x[2] >= lo[2]
            && x[2] <= hi[2]
    }

    /// Signed distance to each face (positive inside), in LAMMPS's face
    /// order: xlo xhi ylo yhi zlo zhi.
    #[inline(always)]
    pub fn face_distances(&self, x: &[f64; 3]) -> [f64; 6] {
        let (lo, hi) = (&self.lo, &self.hi);
        [
            x[0] - lo[0],
            hi[0] - x[0],
            x[1] - lo[1],
            hi[1] - x[1],
            x[2] - lo[2],
            hi[2] - x[2],
        ]
    }

    /// [`Block::face_distances`], whether the point is inside, and a bit
    /// mask of the faces within `cutoff` (bit k for face k), all
    /// branch-free: the usual one contact then costs one predictable branch.
    #[inline]
    pub fn faces(&self, x: &[f64; 3], cutoff: f64) -> ([f64; 6], bool, u32) {
        let d = self.face_distances(x);
        let mut inside = true;
        let mut near = 0u32;
        for (k, &dk) in d.iter().enumerate() {
            inside &= dk >= 0.0;
            near |= ((dk < cutoff) as u32) << k;
        }
        (d, inside, near)
    }

    /// The interior contact with face k (LAMMPS's order) at distance
    /// `delta`, walls numbered from `off`: what
    /// [`Block::surface_interior`] records for that face.
    #[inline]
    pub fn face_contact(k: usize, delta: f64, off: usize) -> Contact {
        let (dim, side) = (k / 2, k % 2);
        let signed = if side == 0 { delta } else { -delta };
        Contact {
            r: delta,
            // Built by selects, not an indexed store: a partial store
            // read back whole stalls store forwarding.
            del: [
                if dim == 0 { signed } else { 0.0 },
                if dim == 1 { signed } else { 0.0 },
                if dim == 2 { signed } else { 0.0 },
            ],
            radius: 0.0,
            iwall: off + k,
        }
    }

    /// One contact per inner face closer than `cutoff`, faces in LAMMPS's
    /// order (xlo, xhi, ylo, yhi, zlo, zhi = walls 0..5); none if outside.
    pub fn surface_interior(&self, x: &[f64; 3], cutoff: f64, out: &mut Contacts) -> usize {
        if !self.inside(x) {
            return 0;
        }
        let before = out.len();
        for d in 0..3 {
            let delta = x[d] - self.lo[d];
            if delta < cutoff {
                let mut del = [0.0; 3];
                del[d] = delta;
                out.push(Contact {
                    r: delta,
                    del,
                    radius: 0.0,
                    iwall: 2 * d,
                });
            }
            let delta = self.hi[d] - x[d];
            if delta < cutoff {
                let mut del = [0.0; 3];
                del[d] = -delta;
                out.push(Contact {
                    r: delta,
                    del,
                    radius: 0.0,
                    iwall: 2 * d + 1,
                });
            }
        }
        out.len() - before
    }

    /// One contact with the nearest point of the outer surface.
    pub fn surface_exterior(&self, x: &[f64; 3], cutoff: f64, out: &mut Contacts) -> usize {
        if (0..3).any(|d| x[d] <= self.lo[d] - cutoff || x[d] >= self.hi[d] + cutoff) {
            return 0;
        }
        if (0..3).all(|d| x[d] > self.lo[d] && x[d] < self.hi[d]) {
            return 0;
        }
        let mut p = [0.0; 3];
        for d in 0..3 {
            p[d] = x[d].clamp(self.lo[d], self.hi[d]);
        }
        let del = [x[0] - p[0], x[1] - p[1], x[2] - p[2]];
        let r = (del[0] * del[0] + del[1] * del[1] + del[2] * del[2]).sqrt();
        if r < cutoff {
            out.push(Contact {
                r,
                del,
                radius: 0.0,
                iwall: 0,
            });
            1
        } else {
            0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interior_faces_in_lammps_order() {
        let b = Block {
            lo: [10.0, 10.0, -20.0],
            hi: [11.1, 73.3, 600.0],
        };
        let mut c = Vec::new();
        // Sphere of radius 0.6 touching both x faces and the floor.
        let n = b.surface_interior(&[10.55, 40.0, -19.7], 0.6, &mut c);
        assert_eq!(n, 3);
        assert_eq!(c[0].iwall, 0);
        assert!((c[0].r - 0.55).abs() < 1e-14 && c[0].del[0] == c[0].r);
        assert_eq!(c[1].iwall, 1);
        assert!((c[1].del[0] + (11.1 - 10.55)).abs() < 1e-14);
        assert_eq!(c[2].iwall, 4);
        // Radius 0.5 in the 1.1-wide slab: one x face at a time.
        c.clear();
        assert_eq!(b.surface_interior(&[10.4, 40.0, 0.0], 0.5, &mut c), 1);
        // Outside: no contacts.
        assert_eq!(b.surface_interior(&[9.9, 40.0, 0.0], 0.5, &mut c), 0);
    }

    #[test]
    fn exterior_nearest_point() {
        let b = Block {
            lo: [0.0; 3],
            hi: [1.0; 3],
        };
        let mut c = Vec::new();
        assert_eq!(b.surface_exterior(&[1.3, 0.5, 0.5], 0.5, &mut c), 1);
        assert!((c[0].r - 0.3).abs() < 1e-15);
        assert_eq!(b.surface_exterior(&[0.5, 0.5, 0.5], 0.5, &mut c), 0);
    }
}
