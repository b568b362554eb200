//! The simulation box and its boundaries (`boundary`, `create_box`).

/// One boundary style per face pair, as LAMMPS's `boundary` command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Boundary {
    Periodic,
    Fixed,
    Shrink,
    ShrinkMin,
}

impl Boundary {
    pub fn letter(self) -> char {
        match self {
            Boundary::Periodic => 'p',
            Boundary::Fixed => 'f',
            Boundary::Shrink => 's',
            Boundary::ShrinkMin => 'm',
        }
    }
}

/// An orthogonal box: `[lo, hi)` in each dimension.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Domain {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// Lower and upper face boundary style per dimension.
    pub boundary: [[Boundary; 2]; 3],
}

impl Domain {
    pub fn periodic(&self, d: usize) -> bool {
        self.boundary[d][0] == Boundary::Periodic
    }

    pub fn prd(&self, d: usize) -> f64 {
        self.hi[d] - self.lo[d]
    }

    /// Wrap an atom back into a periodic box exactly as `Domain::pbc()`.
    pub fn wrap(&self, x: &mut [f64; 3], image: &mut [i32; 3]) {
        for d in 0..3 {
            if !self.periodic(d) {
                continue;
            }
            if x[d] < self.lo[d] {
                x[d] += self.prd(d);
                image[d] -= 1;
            }
            if x[d] >= self.hi[d] {
                x[d] -= self.prd(d);
                x[d] = x[d].max(self.lo[d]);
                image[d] += 1;
            }
        }
    }

    /// Is the point inside the box in every non-periodic dimension
    /// (where `comm->exchange` would keep it on a single process)?
    pub fn keeps(&self, x: &[f64; 3]) -> bool {
        (0..3).all(|d| self.periodic(d) || (x[d] >= self.lo[d] && x[d] < self.hi[d]))
    }

    /// `Domain::print_box`'s words: `orthogonal box = (lo) to (hi)`, each
    /// bound as `%#.8g`.
    pub fn box_text(&self) -> String {
        let f = |v: f64| crate::cformat::fmt_f64("%#.8g", v);
        let (lo, hi) = (self.lo, self.hi);
        format!(
            "orthogonal box = ({} {} {}) to ({} {} {})",
            f(lo[0]),
            f(lo[1]),
            f(lo[2]),
            f(hi[0]),
            f(hi[1]),
            f(hi[2])
        )
    }

    pub fn volume(&self) -> f64 {
        self.prd(0) * self.prd(1) * self.prd(2)
    }
}
