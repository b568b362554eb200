//! `fix ID group gravity magnitude vector x y z` (also chute/spherical).

use super::{AtomsChunk, FieldForce, Fix, PostForce};
use crate::args::{illegal, numeric};
use crate::engine::atoms::Atoms;

#[derive(Clone, Debug)]
pub struct Gravity {
    pub id: String,
    /// Acceleration vector: magnitude times the unit direction.
    pub acc: [f64; 3],
}

impl Gravity {
    /// `FixGravity`'s arguments after `fix ID group gravity`.
    pub fn from_args(id: &str, args: &[&str]) -> Result<Self, String> {
        if args.len() < 2 {
            return Err(illegal("fix gravity"));
        }
        if args[0].starts_with("v_") {
            return Err("fix gravity with a variable magnitude is not supported by lmpgran".into());
        }
        let mag = numeric(args[0])?;
        let id = id.to_string();
        let want = |n: usize| {
            if args.len() == n {
                Ok(())
            } else {
                Err(illegal("fix gravity"))
            }
        };
        match args[1] {
            "vector" => {
                want(5)?;
                let dir = [numeric(args[2])?, numeric(args[3])?, numeric(args[4])?];
                Gravity::vector(id, mag, dir)
            }
            "chute" => {
                want(3)?;
                Ok(Gravity::chute(id, mag, numeric(args[2])?))
            }
            "spherical" => {
                want(4)?;
                Ok(Gravity::spherical(
                    id,
                    mag,
                    numeric(args[2])?,
                    numeric(args[3])?,
                ))
            }
            _ => Err(illegal("fix gravity")),
        }
    }

    /// `FixGravity::set_acceleration` for the vector style in 3d.
    pub fn vector(id: String, magnitude: f64, dir: [f64; 3]) -> Result<Self, String> {
        let length = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        if length == 0.0 {
            return Err("Illegal fix gravity command: zero direction vector".into());
        }
        let unit = [dir[0] / length, dir[1] / length, dir[2] / length];
        Ok(Self {
            id,
            acc: [
                magnitude * unit[0],
                magnitude * unit[1],
                magnitude * unit[2],
            ],
        })
    }

    /// Chute: `vert` degrees from vertical in the x-z plane.
    pub fn chute(id: String, magnitude: f64, vert: f64) -> Self {
        Self::spherical(id, magnitude, 0.0, 180.0 - vert)
    }

    pub fn spherical(id: String, magnitude: f64, phi: f64, theta: f64) -> Self {
        let d = std::f64::consts::PI / 180.0;
        let g = [
            (d * theta).sin() * (d * phi).cos(),
            (d * theta).sin() * (d * phi).sin(),
            (d * theta).cos(),
        ];
        Self {
            id,
            acc: [magnitude * g[0], magnitude * g[1], magnitude * g[2]],
        }
    }

    /// `FixGravity::post_force`; with `uniform_mass` (every atom's) the
    /// force is one constant vector, added to the forces as a run of
    /// doubles, eight atoms at a time (the same products, so the same bits).
    pub fn post_force(&self, rmass: &[f64], uniform_mass: Option<f64>, f: &mut [[f64; 3]]) {
        let a = self.acc;
        let n = f.len().min(rmass.len());
        let mut done = 0;
        if let Some(m) = uniform_mass {
            let add = self.force_on(m);
            let pattern: [f64; 24] = std::array::from_fn(|k| add[k % 3]);
            done = n / 8 * 8;
            for b in f[..done].as_flattened_mut().chunks_exact_mut(24) {
                for (fk, pk) in b.iter_mut().zip(&pattern) {
                    *fk += pk;
                }
            }
        }
        for (f, &m) in f[done..n].iter_mut().zip(&rmass[done..n]) {
            f[0] += m * a[0];
            f[1] += m * a[1];
            f[2] += m * a[2];
        }
    }

    /// The force on an atom of mass `m`, as `post_force` adds it.
    pub fn force_on(&self, m: f64) -> [f64; 3] {
        let a = self.acc;
        [m * a[0], m * a[1], m * a[2]]
    }

    /// Gravitational potential energy, as `FixGravity::compute_scalar`.
    pub fn energy(&self, rmass: &[f64], x: &[[f64; 3]]) -> f64 {
        let a = self.acc;
        -rmass
            .iter()
            .zip(x)
            .map(|(&m, x)| m * (a[0] * x[0] + a[1] * x[1] + a[2] * x[2]))
            .sum::<f64>()
    }
}

impl Fix for Gravity {
    fn id(&self) -> &str {
        &self.id
    }
    fn style(&self) -> &'static str {
        "gravity"
    }
    fn describe(&self) -> String {
        let f17 = |v: f64| crate::cformat::fmt_f64("%.17g", v);
        let a = self.acc;
        format!("acceleration ({}, {}, {})", f17(a[0]), f17(a[1]), f17(a[2]))
    }
    fn post_force<'a>(&'a self, _state: &'a mut super::FixState) -> Option<PostForce<'a>> {
        Some(PostForce::Field(self))
    }
    fn potential_energy(&self, atoms: &Atoms) -> f64 {
        self.energy(&atoms.rmass, &atoms.x)
    }
    fn atom_potential_energy(&self, atoms: &Atoms, i: usize) -> f64 {
        let (a, x, m) = (self.acc, atoms.x[i], atoms.rmass[i]);
        -(m * (a[0] * x[0] + a[1] * x[1] + a[2] * x[2]))
    }
    fn acceleration(&self) -> Option<[f64; 3]> {
        Some(self.acc)
    }
}

impl FieldForce for Gravity {
    fn add(
        &self,
        atoms: &AtomsChunk<'_>,
        f: &mut [[f64; 3]],
        _t: &mut [[f64; 3]],
        uniform_mass: Option<f64>,
    ) {
        self.post_force(atoms.rmass, uniform_mass, f);
    }
    fn constant_force(&self, m0: f64) -> Option<[f64; 3]> {
        Some(self.force_on(m0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_mass_adds_the_same_bits_as_atom_by_atom() {
        let g = Gravity::vector("g".into(), 0.980665, [0.0, 0.0, -1.0]).unwrap();
        let mut rnd = crate::test_support::centred_uniform(5);
        // 8 atoms per block: four blocks and a tail of five; a -0.0
        // component becomes +0.0 as in LAMMPS (0 * m is added to it).
        let n = 37;
        let f0: Vec<[f64; 3]> = (0..n).map(|_| [-0.0, 3.0 * rnd(), 7.0 * rnd()]).collect();
        let m = 0.5235987755982988;
        let rmass = vec![m; n];
        let (mut a, mut b) = (f0.clone(), f0.clone());
        g.post_force(&rmass, None, &mut a);
        g.post_force(&rmass, Some(m), &mut b);
        for k in 0..n {
            for d in 0..3 {
                assert_eq!(
                    a[k][d].to_bits(),
                    b[k][d].to_bits(),
                    "atom {k} component {d}"
                );
            }
            assert_eq!(a[k][2], f0[k][2] + m * -0.980665);
        }
        assert_eq!(a[3][0].to_bits(), 0.0f64.to_bits());
    }

    #[test]
    fn arguments_as_lammps_reads_them() {
        let g = Gravity::from_args("g", &["9.81", "vector", "0", "0", "-2"]).unwrap();
        assert_eq!(g.acc, [0.0, 0.0, -9.81]);
        let c = Gravity::from_args("g", &["1.0", "chute", "90"]).unwrap();
        assert!((c.acc[0] - 1.0).abs() < 1e-15 && c.acc[2].abs() < 1e-15);
        for (args, msg) in [
            (&["1.0"][..], "Illegal fix gravity command"),
            (
                &["1.0", "vector", "0", "0"][..],
                "Illegal fix gravity command",
            ),
            (&["1.0", "sideways"][..], "Illegal fix gravity command"),
            (
                &["1.0", "vector", "0", "0", "0"][..],
                "Illegal fix gravity command: zero direction vector",
            ),
            (
                &["v_g", "vector", "0", "0", "1"][..],
                "fix gravity with a variable magnitude is not supported by lmpgran",
            ),
            (
                &["x", "vector", "0", "0", "1"][..],
                "Expected floating point parameter instead of 'x' in input script or data file",
            ),
        ] {
            assert_eq!(Gravity::from_args("g", args).unwrap_err(), msg, "{args:?}");
        }
    }
}
