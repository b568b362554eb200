//! Per-atom state of `atom_style sphere`, stored as structure of arrays.

/// Owned atoms of the simulation. Every vector has `len()` entries; index
/// order is storage order (LAMMPS's local order), not id order.
#[derive(Clone, Debug, Default)]
pub struct Atoms {
    pub id: Vec<i64>,
    pub typ: Vec<i32>,
    pub x: Vec<[f64; 3]>,
    pub v: Vec<[f64; 3]>,
    pub f: Vec<[f64; 3]>,
    pub omega: Vec<[f64; 3]>,
    pub torque: Vec<[f64; 3]>,
    pub radius: Vec<f64>,
    pub rmass: Vec<f64>,
    /// Image flags: how many box lengths each atom has been wrapped by.
    pub image: Vec<[i32; 3]>,
}

impl Atoms {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Add one atom the way `create_atoms` does for atom style sphere:
    /// diameter 1, density 1, at rest.
    pub fn push_default(&mut self, id: i64, typ: i32, x: [f64; 3]) {
        self.id.push(id);
        self.typ.push(typ);
        self.x.push(x);
        self.v.push([0.0; 3]);
        self.f.push([0.0; 3]);
        self.omega.push([0.0; 3]);
        self.torque.push([0.0; 3]);
        self.radius.push(0.5);
        self.rmass
            .push(4.0 * std::f64::consts::PI / 3.0 * 0.5 * 0.5 * 0.5);
        self.image.push([0; 3]);
    }

    /// Reorder (and possibly shrink) to `order`: new atom k is old atom order[k].
    pub fn gather(&mut self, order: &[usize]) {
        fn g<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            let n: Vec<T> = order.iter().map(|&k| v[k]).collect();
            *v = n;
        }
        g(&mut self.id, order);
        g(&mut self.typ, order);
        g(&mut self.x, order);
        g(&mut self.v, order);
        g(&mut self.f, order);
        g(&mut self.omega, order);
        g(&mut self.torque, order);
        g(&mut self.radius, order);
        g(&mut self.rmass, order);
        g(&mut self.image, order);
    }

    /// (radius, mass) when every atom has the same ones (force and
    /// integration kernels then use constants).
    pub fn uniform_radius_mass(&self) -> Option<(f64, f64)> {
        let (&r0, &m0) = (self.radius.first()?, self.rmass.first()?);
        let same = self.radius.iter().all(|&r| r == r0) && self.rmass.iter().all(|&m| m == m0);
        same.then_some((r0, m0))
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }
}
