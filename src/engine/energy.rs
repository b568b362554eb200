//! Energy audit: the mechanical energy the contact model stores, so a user
//! can see the balance of kinetic, rotational, gravitational and elastic
//! energy (thermo keywords `erotate`, `egrav`, `eelastic`, `emech`).

use super::neighbor::shift_of;
use super::system::View;
use rayon::prelude::*;

/// Items per block of a parallel energy sum.
const ENERGY_BLOCK: usize = 4096;

/// The terms `term` pushes for items 0..n, per block of items, blocks
/// evaluated in parallel (each with its own scratch `S`) and returned in order.
pub(crate) fn in_blocks<S: Default>(
    n: usize,
    term: impl Fn(usize, &mut S, &mut Vec<f64>) + Sync,
) -> Vec<Vec<f64>> {
    (0..n.div_ceil(ENERGY_BLOCK))
        .into_par_iter()
        .map(|b| {
            let (mut scratch, mut terms) = (S::default(), Vec::new());
            for k in b * ENERGY_BLOCK..n.min((b + 1) * ENERGY_BLOCK) {
                term(k, &mut scratch, &mut terms);
            }
            terms
        })
        .collect()
}

/// The parts of the mechanical energy, each evaluated once.
pub struct EnergyParts {
    pub kinetic: f64,
    pub rotational: f64,
    pub gravitational: f64,
    pub elastic: f64,
}

impl EnergyParts {
    /// Their sum: translational and rotational kinetic, gravitational and elastic.
    pub fn mechanical(&self) -> f64 {
        self.kinetic + self.rotational + self.gravitational + self.elastic
    }
}

impl View<'_> {
    /// Gravitational potential energy of every gravity fix: -m g . x.
    pub fn gravitational_energy(&self) -> f64 {
        self.scene
            .fixes
            .iter()
            .map(|f| f.potential_energy(&self.state.atoms))
            .sum()
    }

    /// Elastic energy of all Hertzian contacts: 2/5 kn sqrt(Reff) delta^(5/2)
    /// normal, plus 1/2 kt sqrt(delta Reff) |shear|^2 tangential, for pairs
    /// and region walls. The terms (a power and roots each) are evaluated
    /// in parallel blocks and summed in list order afterwards, so the total
    /// is the serial sum's on any thread count.
    pub fn elastic_energy(&self) -> f64 {
        let a = &self.state.atoms;
        let mut blocks: Vec<Vec<f64>> = Vec::new();
        if let (Some(p), Some(d)) = (&self.scene.pair, &self.scene.domain) {
            // Only candidates can touch, and they hold the current history.
            let l = &self.state.neigh.pairlist;
            blocks.extend(in_blocks(l.cand_i.len(), |c, _: &mut (), terms| {
                let (i, j) = (l.cand_i[c] as usize, l.cand_j[c] as usize);
                let s = shift_of(l.cand_shift[c]);
                let mut rsq = 0.0;
                for k in 0..3 {
                    let del = a.x[i][k] - (a.x[j][k] + s[k] as f64 * d.prd(k));
                    rsq += del * del;
                }
                let radsum = a.radius[i] + a.radius[j];
                if rsq >= radsum * radsum {
                    return;
                }
                let delta = radsum - rsq.sqrt();
                let reff = a.radius[i] * a.radius[j] / radsum;
                let sh = l.cand_shear[c];
                let s2 = sh[0] * sh[0] + sh[1] * sh[1] + sh[2] * sh[2];
                let pair = 0.4 * p.kn * reff.sqrt() * delta.powf(2.5)
                    + 0.5 * p.kt * (delta * reff).sqrt() * s2;
                // A newton-off pair across a periodic boundary is listed from both sides.
                terms.push(if l.one_sided(l.sub[c] as usize) {
                    0.5 * pair
                } else {
                    pair
                });
            }));
        }
        for f in &self.scene.fixes {
            blocks.extend(f.elastic_terms(a));
        }
        blocks.iter().flatten().fold(0.0, |e, &t| e + t)
    }

    /// The parts of the mechanical energy.
    pub fn energy_parts(&self) -> EnergyParts {
        EnergyParts {
            kinetic: self.kinetic_energy_exact(),
            rotational: self.rotational_energy(),
            gravitational: self.gravitational_energy(),
            elastic: self.elastic_energy(),
        }
    }

    /// Total mechanical energy: translational and rotational kinetic,
    /// gravitational and elastic.
    pub fn mechanical_energy(&self) -> f64 {
        self.energy_parts().mechanical()
    }

    /// Kinetic (translational and rotational) and gravitational energy of
    /// one atom: what it takes with it when it is lost.
    pub fn atom_energy(&self, i: usize) -> f64 {
        let a = &self.state.atoms;
        let (v, w, m, r) = (a.v[i], a.omega[i], a.rmass[i], a.radius[i]);
        let mut e = 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            + 0.5 * 0.4 * m * r * r * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        for f in &self.scene.fixes {
            e += f.atom_potential_energy(a, i);
        }
        e
    }

    /// 1/2 sum m v^2, summed directly (not through the temperature).
    pub fn kinetic_energy_exact(&self) -> f64 {
        let a = &self.state.atoms;
        0.5 * a
            .v
            .iter()
            .zip(&a.rmass)
            .map(|(v, &m)| m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
            .sum::<f64>()
    }
}
