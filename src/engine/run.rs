//! The velocity-Verlet run loop (`run N`), in LAMMPS's `Verlet` order:
//! initial integrate, neighbor decision (pbc, lost atoms, sorting, list
//! rebuild), force clear, pair, post-force fixes, final integrate, output.

use super::neighbor;
use super::system::{LostPolicy, System};
use crate::fix::Fix;
use crate::pair::gran_hertz_history;
use rayon::prelude::*;
use std::time::Instant;

/// Something that watches the run: thermo, dumps. The engine calls it at
/// setup and on the steps it asks for.
pub trait Observer: Send {
    /// Called once after setup forces, before the first step.
    fn setup(&mut self, sys: &mut System) -> Result<(), String>;
    /// Next step on which `write` must be called (or i64::MAX).
    fn next_step(&self) -> i64;
    fn write(&mut self, sys: &mut System) -> Result<(), String>;
    /// A warning the engine wants the user to see.
    fn warning(&mut self, msg: &str);
}

/// Contact candidates are the listed pairs within `radsum + this * skin`:
/// a quarter of the skin keeps them few while refiltering stays rare.
const CANDIDATE_FRACTION: f64 = 0.25;

/// Fixes that add forces after the pair style, in LAMMPS's post_force stage.
fn is_post_force(f: &Fix) -> bool {
    matches!(f, Fix::Gravity(_) | Fix::WallGranRegion(_))
}

/// Errors that a run reports with the step they happened on.
pub fn run_error(sys: &System, msg: impl Into<String>) -> String {
    format!("{} (step {})", msg.into(), sys.step)
}

impl System {
    fn check_ready(&self) -> Result<(), String> {
        if self.domain.is_none() {
            return Err("Run command before simulation box is defined".into());
        }
        if self.pair.is_some() && !self.pair_coeff_set {
            return Err("All pair coeffs are not set".into());
        }
        if self.pair.is_some() && !self.ghost_velocity {
            return Err("Pair granular requires ghost atoms store velocity".into());
        }
        for f in &self.fixes {
            if let Fix::NveSphere(_) = f {
                if self.atoms.radius.contains(&0.0) {
                    return Err("Fix nve/sphere requires extended particles".into());
                }
            }
        }
        Ok(())
    }

    /// Remove atoms outside the box in non-periodic dimensions, as
    /// `CommBrick::exchange` does on one process (the last atom moves into
    /// the freed slot), dimension by dimension.
    fn exchange(&mut self) {
        let domain = self.domain.clone().expect("box");
        let n = self.atoms.len();
        let mut order: Vec<usize> = (0..n).collect();
        let mut changed = false;
        for d in 0..3 {
            let (lo, hi) = (domain.lo[d], domain.hi[d]);
            let mut i = 0;
            while i < order.len() {
                let xd = self.atoms.x[order[i]][d];
                if xd < lo || xd >= hi {
                    self.energy_lost += self.atom_energy(order[i]);
                    let exit = self
                        .fixes
                        .iter()
                        .filter_map(|f| {
                            if let Fix::WallGranRegion(w) = f {
                                w.history.exit.get(order[i]).copied()
                            } else {
                                None
                            }
                        })
                        .max()
                        .unwrap_or(0);
                    self.lost_atoms.push(super::stability::LostAtom {
                        step: self.step,
                        id: self.atoms.id[order[i]],
                        dim: d,
                        upper: xd >= hi,
                        exit,
                    });
                    let last = order.len() - 1;
                    order[i] = order[last];
                    order.pop();
                    changed = true;
                } else {
                    i += 1;
                }
            }
        }
        if changed {
            self.gather_atoms(&order);
        }
    }

    /// Apply an atom permutation (with deletions) to every per-atom array.
    pub fn gather_atoms(&mut self, order: &[usize]) {
        self.atoms.gather(order);
        if self.xhold.len() == order.len() || !self.xhold.is_empty() {
            self.xhold = order
                .iter()
                .map(|&k| self.xhold.get(k).copied().unwrap_or([0.0; 3]))
                .collect();
        }
        for f in &mut self.fixes {
            if let Fix::WallGranRegion(w) = f {
                w.gather(order);
            }
        }
    }

    /// `Atom::sort`: stable order by spatial bin of size half the neighbor
    /// cutoff over the box, x fastest.
    fn sort_atoms(&mut self) {
        self.nextsort = (self.step / self.sortfreq) * self.sortfreq + self.sortfreq;
        let binsize = self.sort_binsize;
        if binsize <= 0.0 {
            return;
        }
        let d = self.domain.as_ref().expect("box");
        let bininv = 1.0 / binsize;
        let mut nb = [0i64; 3];
        let mut inv = [0.0; 3];
        for k in 0..3 {
            nb[k] = (((d.hi[k] - d.lo[k]) * bininv) as i64).max(1);
            inv[k] = nb[k] as f64 / (d.hi[k] - d.lo[k]);
        }
        if nb[0] * nb[1] * nb[2] == 1 {
            return;
        }
        let lo = d.lo;
        let bins: Vec<i64> = self
            .atoms
            .x
            .iter()
            .map(|x| {
                let mut c = [0i64; 3];
                for k in 0..3 {
                    c[k] = (((x[k] - lo[k]) * inv[k]) as i64).clamp(0, nb[k] - 1);
                }
                c[2] * nb[1] * nb[0] + c[1] * nb[0] + c[0]
            })
            .collect();
        let mut order: Vec<usize> = (0..self.atoms.len()).collect();
        order.sort_by_key(|&i| bins[i]);
        if order.iter().enumerate().any(|(k, &i)| k != i) {
            self.gather_atoms(&order);
        }
    }

    /// Wrap, drop lost atoms, sort when due, rebuild the pair list.
    fn reneighbor(&mut self, sort_due: bool) -> Result<(), String> {
        let t0 = Instant::now();
        for f in &mut self.fixes {
            if let Fix::Balance(b) = f {
                b.pre_exchange(self.step);
            }
        }
        let th = Instant::now();
        let history = self.pairlist.history_by_ids(&self.atoms.id);
        self.stats.add("rebuild: history", th);
        let domain = self.domain.clone().expect("box");
        if self
            .atoms
            .x
            .iter()
            .any(|x| !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()))
        {
            return Err("Non-numeric atom coords - simulation unstable".into());
        }
        {
            let a = &mut self.atoms;
            a.x.par_iter_mut()
                .zip(a.image.par_iter_mut())
                .for_each(|(x, im)| domain.wrap(x, im));
        }
        let tx = Instant::now();
        self.exchange();
        if sort_due && self.sortfreq > 0 {
            self.sort_atoms();
        }
        self.stats.add("rebuild: wrap, exchange, sort", tx);
        if self.pair.is_some() {
            let tb = Instant::now();
            self.pairlist = neighbor::build(
                &self.atoms,
                &domain,
                self.neighbor.skin,
                self.cutneighmax,
                &history,
            );
            self.stats.add("rebuild: pair list", tb);
            self.pairlist.filter_candidates(
                &self.atoms,
                self.prd(),
                CANDIDATE_FRACTION * self.neighbor.skin,
            );
        }
        self.xhold = self.atoms.x.clone();
        self.ago = 0;
        self.stats.neighbor_builds += 1;
        self.stats.neigh_time += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// `Neighbor::decide` with `check_distance`.
    fn decide(&mut self) -> bool {
        for f in &self.fixes {
            if let Fix::Balance(b) = f {
                if b.nevery > 0 && self.step == b.next_reneighbor {
                    return true;
                }
            }
        }
        self.ago += 1;
        let nb = &self.neighbor;
        if self.ago >= nb.delay && self.ago % nb.every == 0 {
            if nb.once {
                return false;
            }
            if !nb.check {
                return true;
            }
            let trigger = 0.25 * nb.skin * nb.skin;
            let moved = self
                .atoms
                .x
                .par_iter()
                .zip(self.xhold.par_iter())
                .any(|(x, h)| {
                    let dx = x[0] - h[0];
                    let dy = x[1] - h[1];
                    let dz = x[2] - h[2];
                    dx * dx + dy * dy + dz * dz > trigger
                });
            if moved && self.ago == nb.every.max(nb.delay) {
                self.stats.dangerous_builds += 1;
            }
            moved
        } else {
            false
        }
    }

    /// Pair forces, then post-force fixes in definition order.
    fn compute_forces(&mut self, update: bool) -> Result<(), String> {
        let t0 = Instant::now();
        let a = &mut self.atoms;
        let d = self.domain.as_ref().expect("box");
        let prd = [d.prd(0), d.prd(1), d.prd(2)];
        // Gravity as the first post-force fix is folded into the pair pass:
        // the same additions in the same order, one sweep fewer.
        let fused_gravity = match (
            self.pair.is_some(),
            self.fixes.iter().find(|f| is_post_force(f)),
        ) {
            (true, Some(Fix::Gravity(g))) => Some(g.acc),
            _ => None,
        };
        if let Some(p) = &self.pair {
            let (mut f, mut t) = (std::mem::take(&mut a.f), std::mem::take(&mut a.torque));
            let (virial, deep) = gran_hertz_history::compute(
                p,
                &mut self.pairlist,
                a,
                prd,
                self.dt,
                update,
                &mut f,
                &mut t,
                fused_gravity,
            );
            self.virial = virial;
            if let (Some(d), true, false) = (deep, update, self.deep_warned) {
                // LAMMPS carries on (dense random starts recover), so warn once.
                self.deep_warned = true;
                self.pending_warnings.push(format!(
                    "Atoms {} and {} overlap by {:.3} radii while approaching at step {}: spheres may pass through each other (an impact too fast for this stiffness, or a timestep too large)",
                    a.id[d.i], a.id[d.j], d.overlap, self.step
                ));
            }
            a.f = f;
            a.torque = t;
        } else {
            a.f.par_iter_mut().for_each(|f| *f = [0.0; 3]);
            a.torque.par_iter_mut().for_each(|t| *t = [0.0; 3]);
        }
        self.stats.add("pair", t0);
        let t1 = Instant::now();
        self.stats.pair_time += (t1 - t0).as_secs_f64();
        let mut first = true;
        for fix in &mut self.fixes {
            let tf = Instant::now();
            match fix {
                Fix::Gravity(g) => {
                    if !(first && fused_gravity.is_some()) {
                        g.post_force(&a.rmass, &mut a.f);
                    }
                    self.stats.add("fix gravity", tf);
                }
                Fix::WallGranRegion(w) => w
                    .post_force(
                        &a.x,
                        &a.v,
                        &a.omega,
                        &a.radius,
                        &a.rmass,
                        &mut a.f,
                        &mut a.torque,
                        self.dt,
                        update,
                    )
                    .map(|_| self.stats.add("fix wall/gran/region", tf))?,
                Fix::NveSphere(_) | Fix::Balance(_) => {}
            }
            if is_post_force(fix) {
                first = false;
            }
        }
        self.stats.modify_time += t1.elapsed().as_secs_f64();
        Ok(())
    }

    fn prd(&self) -> [f64; 3] {
        let d = self.domain.as_ref().expect("box");
        [d.prd(0), d.prd(1), d.prd(2)]
    }

    /// Thermo's lost-atom check; returns a warning to print, if any.
    pub fn lost_check(&mut self) -> Result<Option<String>, String> {
        let n = self.atoms.len() as i64;
        if n == self.natoms {
            return Ok(None);
        }
        match self.lost {
            LostPolicy::Ignore => Ok(None),
            LostPolicy::Warn if self.lost_warned => Ok(None),
            LostPolicy::Error => Err(format!(
                "Lost atoms: original {} current {}",
                self.natoms, n
            )),
            LostPolicy::Warn => {
                let w = format!("Lost atoms: original {} current {}", self.natoms, n);
                self.natoms = n;
                self.lost_warned = true;
                Ok(Some(w))
            }
        }
    }

    /// `Verlet::setup`: prepare lists and forces without advancing history.
    pub fn setup(&mut self) -> Result<(), String> {
        self.check_ready()?;
        self.stats = Default::default();
        self.lost_atoms.clear();
        self.deep_warned = false;
        self.energy_ref = None;
        self.energy_lost = 0.0;
        let maxrad = self.atoms.max_radius();
        self.cutneighmax = if self.pair.is_some() {
            2.0 * maxrad + self.neighbor.skin
        } else {
            0.0
        };
        self.sort_binsize = 0.5 * self.cutneighmax;
        self.dof = 3.0 * self.atoms.len() as f64 - 3.0;
        for f in &mut self.fixes {
            if let Fix::Balance(b) = f {
                b.setup(self.step);
            }
            if let Fix::WallGranRegion(w) = f {
                w.grow(self.atoms.len());
            }
        }
        self.reneighbor(true)?;
        self.stats.neighbor_builds = 0;
        self.compute_forces(false)?;
        self.emech_start = self.mechanical_energy();
        Ok(())
    }

    /// One velocity-Verlet step.
    pub fn step_once(&mut self) -> Result<(), String> {
        self.step += 1;
        let dt = self.dt;
        let t0 = Instant::now();
        for fix in &self.fixes {
            if let Fix::NveSphere(n) = fix {
                let a = &mut self.atoms;
                n.initial_integrate(
                    dt,
                    &mut a.x,
                    &mut a.v,
                    &mut a.omega,
                    &a.f,
                    &a.torque,
                    &a.radius,
                    &a.rmass,
                );
            }
        }
        self.stats.modify_time += t0.elapsed().as_secs_f64();
        self.stats.add("nve/sphere initial", t0);
        let td = Instant::now();
        let rebuild = self.decide();
        self.stats.add("neighbor decide", td);
        if rebuild {
            let sort_due = self.step >= self.nextsort;
            self.reneighbor(sort_due)?;
        } else if self.pair.is_some() && self.pairlist.candidates_stale(&self.atoms.x) {
            let t = Instant::now();
            self.pairlist.filter_candidates(
                &self.atoms,
                self.prd(),
                CANDIDATE_FRACTION * self.neighbor.skin,
            );
            self.stats.add("contact candidates", t);
        }
        self.compute_forces(true)?;
        self.check_finite()?;
        let t1 = Instant::now();
        for fix in &self.fixes {
            if let Fix::NveSphere(n) = fix {
                let a = &mut self.atoms;
                n.final_integrate(
                    dt,
                    &mut a.v,
                    &mut a.omega,
                    &a.f,
                    &a.torque,
                    &a.radius,
                    &a.rmass,
                );
            }
        }
        self.stats.modify_time += t1.elapsed().as_secs_f64();
        self.stats.add("nve/sphere final", t1);
        Ok(())
    }

    /// `run N`: setup, then N steps, calling the observer where it asks.
    pub fn run(&mut self, nsteps: i64, obs: &mut dyn Observer) -> Result<(), String> {
        self.run_start = Some(Instant::now());
        self.firststep = self.step;
        self.laststep = self.step + nsteps;
        self.first_thermo = false;
        // The loop runs on a worker of the thread pool, so each parallel
        // kernel starts at once instead of waking the pool from outside.
        let pool = rayon::ThreadPoolBuilder::new()
            .build()
            .map_err(|e| e.to_string())?;
        pool.install(|| {
            self.setup()?;
            for w in self.setup_warnings() {
                obs.warning(&w);
            }
            obs.setup(self)?;
            for _ in 0..nsteps {
                self.step_once().map_err(|e| run_error(self, e))?;
                if self.step == obs.next_step() {
                    let t = Instant::now();
                    obs.write(self)?;
                    self.stats.output_time += t.elapsed().as_secs_f64();
                }
            }
            Ok(())
        })
    }
}
