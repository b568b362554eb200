//! Numerical stability: warn before a run whose timestep is too large for
//! the stiffest Hertzian contact, stop a run that has gone non-finite
//! (naming the atom), and account for every atom lost.

use super::error::RunError;
use super::system::{System, View};

/// Fraction of the collision time a timestep may be and still resolve a
/// contact (LAMMPS's granular documentation recommends a few percent).
pub const SAFE_FRACTION: f64 = 0.05;

/// Largest overlap, in radii, that the Hertz model is trusted with.
pub const MAX_OVERLAP: f64 = 1.0;

/// One atom removed because it left the box through a fixed boundary.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LostAtom {
    pub step: i64,
    pub id: i64,
    pub dim: usize,
    pub upper: bool,
    /// How it had left a wall region before: through an opening or a wall.
    pub exit: u8,
}

/// What the collision estimates need: the stiffest contact (a sphere on a
/// flat wall, K = kn sqrt(r), meff = m of the lightest atom) and the speeds
/// of free fall over the atoms' height and of the fastest atom.
struct Impact {
    kn: f64,
    k: f64,
    rmin: f64,
    mmin: f64,
    v_fall: f64,
    v_now: f64,
}

/// Duration of an undamped Hertzian collision F = K delta^(3/2) between
/// effective mass `m` at impact speed `v`: 2.94 delta_max / v with
/// delta_max = (5 m v^2 / 4K)^(2/5).
pub fn hertz_collision_time(k: f64, m: f64, v: f64) -> f64 {
    let dmax = (5.0 * m * v * v / (4.0 * k)).powf(0.4);
    2.94 * dmax / v
}

impl View<'_> {
    fn impact(&self) -> Option<Impact> {
        let a = &self.state.atoms;
        if a.is_empty() {
            return None;
        }
        let wall_kn = self.scene.fixes.iter().find_map(|f| f.contact_stiffness());
        let kn = match (&self.scene.pair, wall_kn) {
            (Some(p), Some(w)) => p.kn.max(w),
            (Some(p), None) => p.kn,
            (None, Some(w)) => w,
            (None, None) => return None,
        };
        let rmin = a.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let mmin = a.rmass.iter().cloned().fold(f64::INFINITY, f64::min);
        let g: f64 = self
            .scene
            .fixes
            .iter()
            .filter_map(|f| f.acceleration())
            .map(|acc| (acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2]).sqrt())
            .sum();
        let (zlo, zhi) =
            a.x.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x[2]), h.max(x[2]))
                });
        let v_fall = (2.0 * g * (zhi - zlo).max(0.0)).sqrt();
        let v_now =
            a.v.iter()
                .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
                .fold(0.0, f64::max);
        Some(Impact {
            kn,
            k: kn * rmin.sqrt(),
            rmin,
            mmin,
            v_fall,
            v_now,
        })
    }

    /// The Hertz collision time of the scene and the impact speed it
    /// assumes: the largest of the speed gained falling over the atoms'
    /// height under gravity, the speed the largest initial overlap releases,
    /// and the fastest atom now.
    pub fn collision_time(&self) -> Option<(f64, f64, &'static str)> {
        self.collision().map(|c| (c.0, c.1, c.2))
    }

    /// Collision time, impact speed, its cause, and the largest overlap
    /// that speed produces, relative to the smallest radius.
    fn collision(&self) -> Option<(f64, f64, &'static str, f64)> {
        let Impact {
            kn,
            k,
            rmin,
            mmin,
            v_fall,
            v_now,
        } = self.impact()?;
        let a = &self.state.atoms;
        // Largest overlap in the current pair list, released into kinetic energy.
        let mut dmax: f64 = 0.0;
        let l = &self.state.neigh.pairlist;
        if let Some(d) = &self.scene.domain {
            for q in 0..l.len() {
                let (i, j) = (l.i[q] as usize, l.j[q] as usize);
                let s = super::neighbor::shift_of(l.shift[q]);
                let mut rsq = 0.0;
                for c in 0..3 {
                    let del = a.x[i][c] - (a.x[j][c] + s[c] as f64 * d.prd(c));
                    rsq += del * del;
                }
                dmax = dmax.max(a.radius[i] + a.radius[j] - rsq.sqrt());
            }
        }
        let kpair = kn * (0.5 * rmin).sqrt();
        let v_overlap = (2.0 * 0.4 * kpair * dmax.max(0.0).powf(2.5) / (0.5 * mmin)).sqrt();
        let (v, why) = [
            (v_fall, "falling over the fill height"),
            (v_overlap, "released by the largest initial overlap"),
            (v_now, "of the fastest atom"),
        ]
        .into_iter()
        .fold((0.0, "none"), |acc, c| if c.0 > acc.0 { c } else { acc });
        if v <= 0.0 {
            return None;
        }
        let dmax = (5.0 * mmin * v * v / (4.0 * k)).powf(0.4);
        Some((hertz_collision_time(k, mmin, v), v, why, dmax / rmin))
    }

    /// Setup warnings: dt more than `SAFE_FRACTION` of the collision time
    /// (impact speed from gravity, initial overlaps or the fastest atom),
    /// and impacts fast enough to push spheres through each other (from
    /// gravity or the fastest atom; initial overlaps push spheres apart).
    pub fn setup_warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let Some((tcol, v, why, _)) = self.collision() else {
            return w;
        };
        let ratio = self.scene.dt / tcol;
        if ratio > SAFE_FRACTION {
            w.push(format!(
                "Timestep {} is {:.3} of the Hertz collision time {:.4e} (impact speed {:.4e} {why}); contacts are not resolved: use a timestep below {:.3e}",
                crate::cformat::g(self.scene.dt),
                ratio,
                tcol,
                v,
                SAFE_FRACTION * tcol
            ));
        }
        if let Some((v, why, overlap)) = self.impact_overlap() {
            if overlap > MAX_OVERLAP {
                w.push(format!(
                    "Impact speed {v:.4e} ({why}) compresses a contact by {overlap:.3} radii: spheres this soft may pass through each other"
                ));
            }
        }
        w
    }

    /// Largest overlap (in radii) an impact at the fall or current speed makes.
    fn impact_overlap(&self) -> Option<(f64, &'static str, f64)> {
        let Impact {
            k,
            rmin,
            mmin,
            v_fall,
            v_now,
            ..
        } = self.impact()?;
        let (v, why) = if v_now > v_fall {
            (v_now, "of the fastest atom")
        } else {
            (v_fall, "falling over the fill height")
        };
        if v <= 0.0 {
            return None;
        }
        Some((v, why, (5.0 * mmin * v * v / (4.0 * k)).powf(0.4) / rmin))
    }

    /// Stop on the first atom with a non-finite position, velocity or force.
    pub fn check_finite(&self) -> Result<(), RunError> {
        use rayon::prelude::*;
        let a = &self.state.atoms;
        let bad = (0..a.len())
            .into_par_iter()
            .with_min_len(4096)
            .find_first(|&i| {
                !(a.x[i]
                    .iter()
                    .chain(&a.v[i])
                    .chain(&a.f[i])
                    .all(|c| c.is_finite()))
            });
        if let Some(i) = bad {
            let what = if !a.f[i].iter().all(|c| c.is_finite()) {
                "force"
            } else if !a.v[i].iter().all(|c| c.is_finite()) {
                "velocity"
            } else {
                "position"
            };
            let hint = match self.collision_time() {
                Some((tcol, _, _)) if self.scene.dt > SAFE_FRACTION * tcol => format!(
                    "likely cause: timestep {} is {:.2} of the collision time {:.3e}",
                    crate::cformat::g(self.scene.dt),
                    self.scene.dt / tcol,
                    tcol
                ),
                _ => "likely cause: coincident atoms or a timestep too large for the contact stiffness".to_string(),
            };
            return Err(RunError::NonNumeric {
                what,
                id: a.id[i],
                step: self.state.step,
                hint,
            });
        }
        Ok(())
    }

    /// "N atoms lost: ..." summary of this run's losses, if any.
    pub fn lost_report(&self) -> Option<String> {
        if self.state.run.lost_atoms.is_empty() {
            return None;
        }
        let l = &self.state.run.lost_atoms;
        let mut by_face: Vec<(usize, bool, usize, i64, i64, usize, usize)> = Vec::new();
        for x in l {
            let (o, w) = (
                (x.exit == crate::fix::wall_gran_region::EXIT_OPENING) as usize,
                (x.exit == crate::fix::wall_gran_region::EXIT_WALL) as usize,
            );
            match by_face.iter_mut().find(|b| b.0 == x.dim && b.1 == x.upper) {
                Some(b) => {
                    b.2 += 1;
                    b.3 = b.3.min(x.step);
                    b.4 = b.4.max(x.step);
                    b.5 += o;
                    b.6 += w;
                }
                None => by_face.push((x.dim, x.upper, 1, x.step, x.step, o, w)),
            }
        }
        let mut s = format!("lmpgran: {} atoms lost in this run:\n", l.len());
        for (dim, upper, n, first, last, opening, wall) in by_face {
            let face = format!(
                "{}{}",
                ["x", "y", "z"][dim],
                if upper { "hi" } else { "lo" }
            );
            let mut why = String::new();
            if opening + wall > 0 {
                why = format!(" ({opening} had left the wall region through an opening, {wall} through a wall)");
            }
            s.push_str(&format!(
                "  {n} left through the fixed {face} boundary, steps {first} to {last}{why}\n"
            ));
        }
        Some(s)
    }
}

impl System {
    /// Energy audit at an output step: stop when the mechanical energy (plus
    /// what lost atoms carried off) has grown by more than half its
    /// magnitude since its lowest value in this run, with nothing to supply
    /// it (walls are static, gravity is part of the energy).
    pub fn check_energy_growth(&mut self) -> Result<(), RunError> {
        // Each part once (the elastic one is the costly one).
        let p = self.view().energy_parts();
        let e = p.mechanical() + self.state.run.energy_lost;
        let scale = p.kinetic + p.rotational + p.elastic + p.gravitational.abs();
        let n = self.state.atoms.len();
        let step = self.state.step;
        if n == 0 {
            // Every atom is gone: nothing can gain energy, and there is no
            // fastest atom to name.
            return Ok(());
        }
        match self.state.run.energy_ref {
            Some((emin, escale, s0, _)) => {
                if e < emin {
                    self.state.run.energy_ref = Some((e, scale, step, n));
                } else if e - emin > 0.5 * escale.max(f64::MIN_POSITIVE) {
                    let a = &self.state.atoms;
                    let (mut fast, mut vmax) = (0usize, -1.0f64);
                    for i in 0..n {
                        let v = a.v[i];
                        let s = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                        if s > vmax {
                            vmax = s;
                            fast = i;
                        }
                    }
                    let hint = match self.view().collision_time() {
                        Some((tcol, _, _)) => format!(
                            "timestep {} is {:.3} of the collision time {:.3e}",
                            crate::cformat::g(self.scene.dt),
                            self.scene.dt / tcol,
                            tcol
                        ),
                        None => "timestep too large".into(),
                    };
                    return Err(RunError::EnergyGrowth {
                        from: emin,
                        from_step: s0,
                        to: e,
                        step,
                        fastest: a.id[fast],
                        speed: vmax.sqrt(),
                        hint,
                    });
                }
            }
            None => self.state.run.energy_ref = Some((e, scale, step, n)),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collision_time_scales_like_hertz() {
        // t_c ~ (m/K)^(2/5) v^(-1/5)
        let t1 = hertz_collision_time(1e4, 0.5, 1.0);
        let t2 = hertz_collision_time(1e4, 0.5, 32.0);
        assert!((t1 / t2 - 2.0).abs() < 1e-12);
        let t3 = hertz_collision_time(1e4 * 32.0, 0.5, 1.0);
        assert!((t1 / t3 - 4.0).abs() < 1e-9);
    }
}
