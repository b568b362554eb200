//! Geometric regions (`region` command): volume tests for `create_atoms`
//! and `count()`, and the surface contacts `fix wall/gran/region` uses.

pub mod block;
pub mod blocks;
pub mod union;

pub use block::Block;
pub use blocks::Blocks;
pub use union::Union;

/// LAMMPS's stand-in for infinity in region bounds (`INF`).
pub const BIG: f64 = 1.0e20;

/// One contact between a sphere centre and a region surface: `del` points
/// from the surface point to the sphere centre, `r` is its length.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    pub r: f64,
    pub del: [f64; 3],
    /// Curvature radius of the surface; 0 for flat faces.
    pub radius: f64,
    /// Which surface of the region, stable across steps (history key).
    pub iwall: usize,
}

/// Enough room for any region this engine knows: a union's contact count
/// is the sum of its members' (6 per block).
pub type Contacts = Vec<Contact>;

#[derive(Clone, Debug)]
pub enum Shape {
    Block(Block),
    Union(Union),
}

/// A region with the options every style shares (`side`, `units`).
#[derive(Clone, Debug)]
pub struct Region {
    pub id: String,
    pub shape: Shape,
    /// `side in` (true) or `side out`.
    pub interior: bool,
}

impl Region {
    pub fn style(&self) -> &'static str {
        match self.shape {
            Shape::Block(_) => "block",
            Shape::Union(_) => "union",
        }
    }

    /// Geometric inside test (surface points count as inside).
    pub fn inside(&self, x: &[f64; 3]) -> bool {
        match &self.shape {
            Shape::Block(b) => b.inside(x),
            Shape::Union(u) => u.inside(x),
        }
    }

    /// `Region::match`: inside for `side in`, outside for `side out`.
    /// `flip` inverts `side`, as a union does to its members temporarily.
    pub fn matches(&self, x: &[f64; 3], flip: bool) -> bool {
        self.inside(x) == (self.interior != flip)
    }

    /// Contacts of a sphere at `x` within `cutoff` of the region surface,
    /// appended to `out`; returns how many were added.
    pub fn surface(&self, x: &[f64; 3], cutoff: f64, flip: bool, out: &mut Contacts) -> usize {
        let interior = self.interior != flip;
        match &self.shape {
            Shape::Block(b) => {
                if interior {
                    b.surface_interior(x, cutoff, out)
                } else {
                    b.surface_exterior(x, cutoff, out)
                }
            }
            Shape::Union(u) => {
                if interior {
                    u.surface_interior(x, cutoff, out)
                } else {
                    u.surface_exterior(x, cutoff, out)
                }
            }
        }
    }

    /// Bounding box, when the region has one (`side in` only).
    pub fn extent(&self) -> Option<([f64; 3], [f64; 3])> {
        if !self.interior {
            return None;
        }
        match &self.shape {
            Shape::Block(b) => Some((b.lo, b.hi)),
            Shape::Union(u) => u.extent(),
        }
    }

    /// Most contacts one sphere can have at once (LAMMPS `cmax`).
    pub fn cmax(&self) -> usize {
        match &self.shape {
            Shape::Block(_) => 6,
            Shape::Union(u) => u.members.iter().map(|m| m.cmax()).sum(),
        }
    }

    /// Contacts with history a sphere may keep (LAMMPS `tmax`).
    pub fn tmax(&self) -> usize {
        match &self.shape {
            Shape::Block(_) => {
                if self.interior {
                    3
                } else {
                    1
                }
            }
            Shape::Union(u) => {
                if self.interior {
                    u.members.iter().map(|m| m.tmax()).sum()
                } else {
                    u.members.len()
                }
            }
        }
    }
}

impl Region {
    /// How `--plan` names the region.
    pub fn describe(&self) -> String {
        let r = self;
        let side = if r.interior { "in" } else { "out" };
        match &r.shape {
            Shape::Block(b) => format!(
                "{} block x [{}, {}] y [{}, {}] z [{}, {}] side {side}",
                r.id,
                crate::cformat::g(b.lo[0]),
                crate::cformat::g(b.hi[0]),
                crate::cformat::g(b.lo[1]),
                crate::cformat::g(b.hi[1]),
                crate::cformat::g(b.lo[2]),
                crate::cformat::g(b.hi[2])
            ),
            Shape::Union(u) => format!(
                "{} union of {} side {side}",
                r.id,
                u.members
                    .iter()
                    .map(|m| m.id.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}
