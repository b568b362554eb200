//! `fix ID group viscous gamma`: a drag force -gamma v on every atom, as
//! `FixViscous::post_force` (f -= gamma v, component by component).

use super::{AtomsChunk, FieldForce, Fix, PostForce};
use crate::args::{illegal, numeric};

#[derive(Clone, Debug)]
pub struct Viscous {
    pub id: String,
    pub gamma: f64,
}

impl Viscous {
    /// `gamma [scale type ratio ...]`; per-type scaling is refused (this
    /// engine's atoms all take the same drag).
    pub fn from_args(id: &str, args: &[&str]) -> Result<Self, String> {
        if args.is_empty() {
            return Err(illegal("fix viscous"));
        }
        let gamma = numeric(args[0])?;
        match &args[1..] {
            [] => Ok(Viscous {
                id: id.to_string(),
                gamma,
            }),
            ["scale", _, _, ..] => {
                Err("fix viscous keyword scale is not supported by lmpgran".into())
            }
            _ => Err(illegal("fix viscous")),
        }
    }
}

impl Fix for Viscous {
    fn id(&self) -> &str {
        &self.id
    }
    fn style(&self) -> &'static str {
        "viscous"
    }
    fn describe(&self) -> String {
        format!("drag -{} v", crate::cformat::fmt_f64("%.17g", self.gamma))
    }
    fn post_force<'a>(&'a self, _state: &'a mut super::FixState) -> Option<PostForce<'a>> {
        Some(PostForce::Field(self))
    }
}

impl FieldForce for Viscous {
    fn add(
        &self,
        atoms: &AtomsChunk<'_>,
        f: &mut [[f64; 3]],
        _t: &mut [[f64; 3]],
        _m: Option<f64>,
    ) {
        let drag = self.gamma;
        for (f, v) in f.iter_mut().zip(atoms.v) {
            f[0] -= drag * v[0];
            f[1] -= drag * v[1];
            f[2] -= drag * v[2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drag_opposes_velocity() {
        let fix = Viscous::from_args("drag", &["0.5"]).unwrap();
        let v = [[2.0, -4.0, 0.0], [0.0, 0.0, 1.0]];
        let zeros = [[0.0; 3]; 2];
        let r = [0.5; 2];
        let atoms = AtomsChunk {
            x: &zeros,
            v: &v,
            omega: &zeros,
            radius: &r,
            rmass: &r,
        };
        let mut f = [[1.0, 1.0, 1.0]; 2];
        let mut t = [[0.0; 3]; 2];
        fix.add(&atoms, &mut f, &mut t, None);
        assert_eq!(f, [[0.0, 3.0, 1.0], [1.0, 1.0, 0.5]]);
        assert_eq!(t, [[0.0; 3]; 2]);
    }

    #[test]
    fn arguments_as_lammps_reads_them() {
        assert_eq!(Viscous::from_args("d", &["1e-3"]).unwrap().gamma, 1e-3);
        assert_eq!(
            Viscous::from_args("d", &[]).unwrap_err(),
            "Illegal fix viscous command"
        );
        assert_eq!(
            Viscous::from_args("d", &["1", "scale"]).unwrap_err(),
            "Illegal fix viscous command"
        );
        assert_eq!(
            Viscous::from_args("d", &["1", "damp", "1", "2"]).unwrap_err(),
            "Illegal fix viscous command"
        );
        assert_eq!(
            Viscous::from_args("d", &["1", "scale", "1", "2"]).unwrap_err(),
            "fix viscous keyword scale is not supported by lmpgran"
        );
        assert!(Viscous::from_args("d", &["fast"]).is_err());
    }
}
