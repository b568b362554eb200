//! `fix ID group nve/sphere`: velocity-Verlet for translation and rotation
//! of solid spheres (moment of inertia 0.4 m r^2), as `FixNVESphere`.

use rayon::prelude::*;

#[derive(Clone, Debug)]
pub struct NveSphere {
    pub id: String,
}

const INERTIA: f64 = 0.4;

impl NveSphere {
    #[allow(clippy::too_many_arguments)]
    pub fn initial_integrate(
        &self,
        dt: f64,
        x: &mut [[f64; 3]],
        v: &mut [[f64; 3]],
        omega: &mut [[f64; 3]],
        f: &[[f64; 3]],
        torque: &[[f64; 3]],
        radius: &[f64],
        rmass: &[f64],
    ) {
        let dtv = dt;
        let dtf = 0.5 * dt;
        let dtfrotate = dtf / INERTIA;
        x.par_iter_mut()
            .zip(v.par_iter_mut())
            .zip(omega.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((x, v), w))| {
                let dtfm = dtf / rmass[i];
                v[0] += dtfm * f[i][0];
                v[1] += dtfm * f[i][1];
                v[2] += dtfm * f[i][2];
                x[0] += dtv * v[0];
                x[1] += dtv * v[1];
                x[2] += dtv * v[2];
                let dtirotate = dtfrotate / (radius[i] * radius[i] * rmass[i]);
                w[0] += dtirotate * torque[i][0];
                w[1] += dtirotate * torque[i][1];
                w[2] += dtirotate * torque[i][2];
            });
    }

    #[allow(clippy::too_many_arguments)]
    pub fn final_integrate(
        &self,
        dt: f64,
        v: &mut [[f64; 3]],
        omega: &mut [[f64; 3]],
        f: &[[f64; 3]],
        torque: &[[f64; 3]],
        radius: &[f64],
        rmass: &[f64],
    ) {
        let dtf = 0.5 * dt;
        let dtfrotate = dtf / INERTIA;
        v.par_iter_mut()
            .zip(omega.par_iter_mut())
            .enumerate()
            .for_each(|(i, (v, w))| {
                let dtfm = dtf / rmass[i];
                v[0] += dtfm * f[i][0];
                v[1] += dtfm * f[i][1];
                v[2] += dtfm * f[i][2];
                let dtirotate = dtfrotate / (radius[i] * radius[i] * rmass[i]);
                w[0] += dtirotate * torque[i][0];
                w[1] += dtirotate * torque[i][1];
                w[2] += dtirotate * torque[i][2];
            });
    }
}
