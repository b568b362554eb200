//! `fix ID group gravity magnitude vector x y z` (also chute/spherical).

#[derive(Clone, Debug)]
pub struct Gravity {
    pub id: String,
    /// Acceleration vector: magnitude times the unit direction.
    pub acc: [f64; 3],
}

impl Gravity {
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

    pub fn post_force(&self, rmass: &[f64], f: &mut [[f64; 3]]) {
        let a = self.acc;
        for (f, &m) in f.iter_mut().zip(rmass) {
            f[0] += m * a[0];
            f[1] += m * a[1];
            f[2] += m * a[2];
        }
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
