//! The velocity-Verlet run loop (`run N`), in LAMMPS's `Verlet` order:
//! initial integrate, neighbor decision (pbc, lost atoms, sorting, list
//! rebuild), force clear, pair, post-force fixes, final integrate, output.

use super::neighbor;
use super::system::{LostPolicy, System};
use crate::fix::PostForce;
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

/// Threads a run uses when it has atoms enough for two chunks:
/// `RAYON_NUM_THREADS`, else one per core (as rayon counts them, without
/// starting rayon's global pool, which nothing here uses).
pub fn default_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|s| s.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Give every thread of the current pool what the step's kernels take,
/// before the steps: a thread that first joins the passes late would
/// otherwise allocate its scratch mid-run. (It also looks for work in its
/// own queue once: the first look registers the thread with the
/// work-stealing queues' memory reclamation, which allocates.)
fn warm_threads() {
    rayon::broadcast(|_| {
        super::scratch::reserve(4);
        crate::pair::gran_hertz_history::warm_scratch();
        crate::fix::wall_gran_region::warm_scratch();
        rayon::yield_local();
    });
}

/// The runs' thread pools: one thread (for atoms too few for two chunks)
/// and [`default_threads`], each built at its first run and kept.
#[derive(Clone, Debug, Default)]
pub struct RunPools {
    one: Option<std::sync::Arc<rayon::ThreadPool>>,
    all: Option<std::sync::Arc<rayon::ThreadPool>>,
}

impl RunPools {
    fn get(&mut self, single: bool) -> Result<std::sync::Arc<rayon::ThreadPool>, String> {
        let slot = if single { &mut self.one } else { &mut self.all };
        if slot.is_none() {
            let threads = if single { 1 } else { default_threads() };
            let builder = rayon::ThreadPoolBuilder::new().num_threads(threads);
            *slot = Some(std::sync::Arc::new(
                builder.build().map_err(|e| e.to_string())?,
            ));
        }
        Ok(std::sync::Arc::clone(slot.as_ref().expect("built above")))
    }
}

/// What the sweep after the pair pass keeps from step to step, so that it
/// allocates nothing (see [`super::reuse`]).
#[derive(Clone, Debug, Default)]
pub struct SweepMemory {
    posts: super::reuse::Reused,
    views_by_wall: super::reuse::Reused,
    views: super::reuse::Reused,
    jobs: super::reuse::Reused,
    results: super::reuse::Reused,
    pass: super::schedule::PassMemory,
}

/// Contact candidates are the listed pairs within `radsum + this * skin`:
/// a quarter of the skin keeps them few while refiltering stays rare.
const CANDIDATE_FRACTION: f64 = 0.25;

/// Errors that a run reports with the step they happened on (unless the
/// message already names it).
pub fn run_error(sys: &System, msg: impl Into<String>) -> String {
    let msg = msg.into();
    if msg.contains(&format!("at step {}", sys.state.step)) {
        msg
    } else {
        format!("{msg} (step {})", sys.state.step)
    }
}

impl System {
    fn check_ready(&self) -> Result<(), String> {
        if self.scene.domain.is_none() {
            return Err("Run command before simulation box is defined".into());
        }
        if self.scene.pair.is_some() && !self.scene.pair_coeff_set {
            return Err("All pair coeffs are not set".into());
        }
        if self.scene.pair.is_some() && !self.scene.ghost_velocity {
            return Err("Pair granular requires ghost atoms store velocity".into());
        }
        for f in &self.scene.fixes {
            f.init(&self.state.atoms)?;
        }
        Ok(())
    }

    /// Remove atoms outside the box in non-periodic dimensions, as
    /// `CommBrick::exchange` does on one process (the last atom moves into
    /// the freed slot), dimension by dimension.
    fn exchange(&mut self) {
        let domain = self.scene.domain.clone().expect("box");
        let (lo, hi) = (domain.lo, domain.hi);
        let beyond = |x: &[f64; 3], d: usize| x[d] < lo[d] || x[d] >= hi[d];
        // Almost always nobody left: checked in parallel first.
        let any_beyond = |x: &[f64; 3]| (0..3).any(|d| beyond(x, d));
        if !self
            .state
            .atoms
            .x
            .par_iter()
            .with_min_len(4096)
            .any(any_beyond)
        {
            return;
        }
        for d in 0..3 {
            let mut i = 0;
            while i < self.state.atoms.len() {
                let x = self.state.atoms.x[i];
                if beyond(&x, d) {
                    self.state.run.energy_lost += self.atom_energy(i);
                    let exit = self
                        .scene
                        .fixes
                        .iter()
                        .filter_map(|f| f.exit_kind(i))
                        .max()
                        .unwrap_or(0);
                    self.state.run.lost_atoms.push(super::stability::LostAtom {
                        step: self.state.step,
                        id: self.state.atoms.id[i],
                        dim: d,
                        upper: x[d] >= hi[d],
                        exit,
                    });
                    self.swap_remove_atom(i);
                } else {
                    i += 1;
                }
            }
        }
    }

    /// Atom i leaves; the last atom takes its index in every per-atom
    /// array (in place: a few atoms leave at a rebuild, of thousands).
    /// (`xhold` is not among them: the rebuild sets it afresh after.)
    fn swap_remove_atom(&mut self, i: usize) {
        self.state.atoms.swap_remove(i);
        for f in &mut self.scene.fixes {
            f.swap_remove(i);
        }
    }

    /// Apply an atom permutation (with deletions) to every per-atom array
    /// (but `xhold`, which the rebuild sets afresh after).
    fn gather_atoms(&mut self, order: &[usize]) {
        self.state.atoms.gather(order);
        for f in &mut self.scene.fixes {
            f.gather(order);
        }
    }

    /// `Atom::sort`: stable order by spatial bin of size half the neighbor
    /// cutoff over the box, x fastest.
    fn sort_atoms(&mut self) {
        self.state.neigh.nextsort =
            (self.state.step / self.scene.sortfreq) * self.scene.sortfreq + self.scene.sortfreq;
        let binsize = self.state.neigh.sort_binsize;
        if binsize <= 0.0 {
            return;
        }
        let d = self.scene.domain.as_ref().expect("box");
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
            .state
            .atoms
            .x
            .par_iter()
            .with_min_len(4096)
            .map(|x| {
                let mut c = [0i64; 3];
                for k in 0..3 {
                    c[k] = (((x[k] - lo[k]) * inv[k]) as i64).clamp(0, nb[k] - 1);
                }
                c[2] * nb[1] * nb[0] + c[1] * nb[0] + c[0]
            })
            .collect();
        let mut order: Vec<usize> = (0..self.state.atoms.len()).collect();
        // Stable, as LAMMPS's sort by bin keeps index order within a bin.
        order.par_sort_by_key(|&i| bins[i]);
        if order.iter().enumerate().any(|(k, &i)| k != i) {
            self.gather_atoms(&order);
        }
    }

    /// Wrap, drop lost atoms, sort when due, rebuild the pair list.
    fn reneighbor(&mut self, sort_due: bool) -> Result<(), String> {
        let t0 = Instant::now();
        for f in &mut self.scene.fixes {
            f.pre_exchange(self.state.step);
        }
        let th = Instant::now();
        let history = self
            .state
            .neigh
            .pairlist
            .prior_history(&self.state.atoms.id);
        self.work.stats.add("rebuild: history", th);
        let domain = self.scene.domain.clone().expect("box");
        if self
            .state
            .atoms
            .x
            .par_iter()
            .with_min_len(4096)
            .any(|x| !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()))
        {
            return Err("Non-numeric atom coords - simulation unstable".into());
        }
        {
            let a = &mut self.state.atoms;
            a.x.par_iter_mut()
                .zip(a.image.par_iter_mut())
                .for_each(|(x, im)| domain.wrap(x, im));
        }
        let tx = Instant::now();
        self.exchange();
        if sort_due && self.scene.sortfreq > 0 {
            self.sort_atoms();
        }
        self.work.stats.add("rebuild: wrap, exchange, sort", tx);
        self.set_chunk(super::chunk_size(
            self.state.atoms.len(),
            rayon::current_num_threads(),
        ));
        if self.scene.pair.is_some() {
            let tb = Instant::now();
            let old = std::mem::take(&mut self.state.neigh.pairlist);
            self.state.neigh.pairlist = neighbor::build(
                &self.state.atoms,
                &domain,
                (self.scene.neighbor.skin, self.state.neigh.cutneighmax),
                &history,
                self.scene.newton_pair,
                old,
            );
            self.work.stats.add("rebuild: pair list", tb);
            self.state.neigh.pairlist.chunk = self.state.neigh.chunk;
            self.state.neigh.pairlist.filter_candidates(
                &self.state.atoms,
                self.prd(),
                CANDIDATE_FRACTION * self.scene.neighbor.skin,
            );
        }
        self.state.neigh.xhold.clone_from(&self.state.atoms.x);
        self.state.neigh.moved_since_build = 0.0;
        self.state.neigh.moved_since_filter = 0.0;
        self.state.neigh.ago = 0;
        self.work.stats.neighbor_builds += 1;
        self.work.stats.neigh_time += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Sweep in chunks of `chunk` atoms from now on: the wall histories
    /// are laid out by chunk (the pair list takes it at its next filter).
    fn set_chunk(&mut self, chunk: usize) {
        self.state.neigh.chunk = chunk;
        for f in &mut self.scene.fixes {
            f.set_chunk(chunk);
        }
    }

    /// `Neighbor::decide` with `check_distance`. The exact distance check
    /// (against `xhold`) runs only when the bound on the displacement
    /// reaches the trigger; below it the check cannot fire.
    fn decide(&mut self) -> bool {
        let step = self.state.step;
        if self.scene.fixes.iter().any(|f| f.forces_reneighbor(step)) {
            return true;
        }
        self.state.neigh.ago += 1;
        let nb = &self.scene.neighbor;
        if self.state.neigh.ago >= nb.delay && self.state.neigh.ago % nb.every == 0 {
            if nb.once {
                return false;
            }
            if !nb.check {
                return true;
            }
            let half_skin = 0.5 * nb.skin;
            if self.state.neigh.moved_since_build * (1.0 + 1e-9) < half_skin {
                return false;
            }
            let d2 = neighbor::max_d2(&self.state.atoms.x, &self.state.neigh.xhold);
            let moved = d2 > half_skin * half_skin;
            if moved && self.state.neigh.ago == nb.every.max(nb.delay) {
                self.work.stats.dangerous_builds += 1;
            }
            if !moved {
                self.state.neigh.moved_since_build = d2.sqrt();
            }
            moved
        } else {
            false
        }
    }

    /// Refilter the contact candidates if some atom may have moved far
    /// enough for a left-out pair to touch (exact check past the bound).
    fn refresh_candidates(&mut self) {
        let lim = self.state.neigh.pairlist.stale_distance();
        if self.state.neigh.moved_since_filter * (1.0 + 1e-9) < lim {
            return;
        }
        let tc = Instant::now();
        let d2 = neighbor::max_d2(&self.state.atoms.x, &self.state.neigh.pairlist.sub_x);
        self.work.stats.add("candidate displacement check", tc);
        if d2 > lim * lim {
            let t = Instant::now();
            self.state.neigh.pairlist.filter_candidates(
                &self.state.atoms,
                self.prd(),
                CANDIDATE_FRACTION * self.scene.neighbor.skin,
            );
            self.state.neigh.moved_since_filter = 0.0;
            // Part of neighboring, as LAMMPS's timing breakdown counts it.
            self.work.stats.neigh_time += t.elapsed().as_secs_f64();
            self.work.stats.add("contact candidates", t);
        } else {
            self.state.neigh.moved_since_filter = d2.sqrt();
        }
    }

    /// Pair forces, then, chunk by chunk of atoms, the post-force fixes in
    /// definition order and (when `integrate`) the second half-step, and
    /// (when `next_initial`) the next step's first half-step: one sweep
    /// over the atoms after the pair pass, with the same operations per
    /// atom, in the same order, as separate passes would do.
    fn compute_forces(
        &mut self,
        update: bool,
        integrate: bool,
        next_initial: bool,
    ) -> Result<(), String> {
        let chunk = self.state.neigh.chunk;
        use crate::fix::nve_sphere::{final_chunk, final_then_initial_chunk, initial_chunk, Moved};
        use crate::fix::wall_gran_region::{AtomsChunk, WallChunk, WallParams};
        let t0 = Instant::now();
        let d = self.scene.domain.as_ref().expect("box");
        let prd = [d.prd(0), d.prd(1), d.prd(2)];
        let dt = self.scene.dt;
        let h = self.half_step();
        let a = &mut self.state.atoms;
        let paired = match &self.scene.pair {
            Some(p) => {
                let (mut f, mut t) = (std::mem::take(&mut a.f), std::mem::take(&mut a.torque));
                // Only a step that nothing observes before the next one
                // (fused with it) can skip the virial that pressure needs.
                let virial = !(integrate && next_initial);
                let pass = gran_hertz_history::compute(
                    p,
                    &mut self.state.neigh.pairlist,
                    a,
                    prd,
                    (dt, virial),
                    update,
                    self.state.run.uniform_atoms,
                    (&mut f, &mut t, self.state.forces_zeroed),
                    &mut self.work.pair_memory,
                );
                (a.f, a.torque) = (f, t);
                self.state.virial = pass.virial;
                if let (Some(d), true) = (pass.deep, update) {
                    let what = format!(
                        "Atoms {} and {} overlap by {:.3} radii while approaching at {:.4e} at step {}",
                        a.id[d.i], a.id[d.j], d.overlap, d.speed, self.state.step
                    );
                    if d.passing {
                        return Err(format!(
                            "{what}, faster than their contact can stop them: spheres are passing through each other - simulation unstable (likely cause: an impact too fast for this stiffness, or a timestep too large)"
                        ));
                    }
                    // Squeezed slowly, as a dense random start relaxes
                    // (LAMMPS carries on, and so does this): warn once.
                    if !self.state.run.deep_warned {
                        self.state.run.deep_warned = true;
                        self.work.warnings.push(format!(
                            "{what}: too slow to pass through, but deeper than the Hertz model describes"
                        ));
                    }
                }
                true
            }
            None => false,
        };
        self.state.forces_zeroed = false;
        self.work.stats.add("pair", t0);
        let t1 = Instant::now();
        self.work.stats.pair_time += (t1 - t0).as_secs_f64();

        /// A fix's work in the sweep; a wall's history views go apart.
        enum Post<'a> {
            Field(&'a dyn crate::fix::FieldForce),
            Wall(WallParams<'a>),
        }
        struct Job<'a, 'w> {
            c: usize,
            x: &'a mut [[f64; 3]],
            v: &'a mut [[f64; 3]],
            w: &'a mut [[f64; 3]],
            f: &'a mut [[f64; 3]],
            t: &'a mut [[f64; 3]],
            walls: &'w mut [WallChunk<'a>],
        }
        let nve = self
            .scene
            .fixes
            .iter()
            .filter(|f| f.integrates_spheres())
            .count();
        let (radius, rmass) = (&a.radius, &a.rmass);
        let uniform_mass = self.state.run.uniform_atoms.map(|(_, m0)| m0);
        // The job lists live on memory kept from the last step (a step
        // allocates nothing): the post-force fixes in order, each wall's
        // history views (by wall, then regrouped by chunk), the jobs.
        let memory = &mut self.work.sweep_memory;
        let nchunks = a.x.len().div_ceil(chunk.max(1));
        let mut post: Vec<Post> = memory.posts.take();
        let mut by_wall: Vec<Option<WallChunk>> = memory.views_by_wall.take();
        for fix in &mut self.scene.fixes {
            match fix.post_force() {
                Some(PostForce::Field(field)) => post.push(Post::Field(field)),
                Some(PostForce::Wall(params, history)) => {
                    by_wall.extend(history.chunks_mut().take(nchunks).map(Some));
                    post.push(Post::Wall(params));
                }
                None => {}
            }
        }
        let nwalls = post.iter().filter(|p| matches!(p, Post::Wall(_))).count();
        assert_eq!(
            by_wall.len(),
            nwalls * nchunks,
            "one history view per wall and chunk"
        );
        let mut views: Vec<WallChunk> = memory.views.take();
        for c in 0..nchunks {
            for w in 0..nwalls {
                views.extend(by_wall[w * nchunks + c].take());
            }
        }
        memory.views_by_wall.put(by_wall);
        let mut chunk_views = views.chunks_mut(nwalls.max(1));
        let mut jobs: Vec<Job> = memory.jobs.take();
        jobs.extend(
            a.x.chunks_mut(chunk)
                .zip(a.v.chunks_mut(chunk))
                .zip(a.omega.chunks_mut(chunk))
                .zip(a.f.chunks_mut(chunk))
                .zip(a.torque.chunks_mut(chunk))
                .enumerate()
                .map(|(c, ((((x, v), w), f), t))| Job {
                    c,
                    x,
                    v,
                    w,
                    f,
                    t,
                    walls: if nwalls > 0 {
                        chunk_views.next().expect("views for every chunk")
                    } else {
                        &mut []
                    },
                }),
        );
        /// What the sweep found in one chunk.
        struct Swept {
            /// Wall contacts within the region's limit.
            walls_ok: bool,
            /// A non-finite force or velocity.
            bad: bool,
            /// The next first half-step's top speed (summed over nve fixes).
            speed: f64,
            /// That half-step's position check.
            nonfinite: bool,
            /// The chunk's forces were cleared for the next pair pass.
            cleared: bool,
        }
        let mut results: Vec<Swept> = memory.results.take();
        // Mostly on the core that has just summed the chunk's forces (the
        // same run of chunks as the pair pass's).
        super::schedule::from_both_ends(&mut jobs, &mut results, &mut memory.pass, |job| {
            let Job {
                c,
                x,
                v,
                w,
                f,
                t,
                walls,
            } = job;
            let r = c * chunk..c * chunk + x.len();
            let (rad, m) = (&radius[r.clone()], &rmass[r]);
            if !paired {
                f.as_flattened_mut().fill(0.0);
                t.as_flattened_mut().fill(0.0);
            }
            let mut ok = true;
            let mut walls = walls.iter_mut();
            // A constant force on equal masses (gravity) right before a
            // wall that passes over every atom anyway is added in that
            // pass (one pass over the forces fewer; the same sums in the
            // same order).
            let mut first = None;
            for (k, p) in post.iter().enumerate() {
                let ac = AtomsChunk {
                    x,
                    v,
                    omega: w,
                    radius: rad,
                    rmass: m,
                };
                match p {
                    Post::Field(field) => {
                        let folded = match (uniform_mass, post.get(k + 1)) {
                            (Some(m0), Some(Post::Wall(wp))) if wp.adds_first() => {
                                field.constant_force(m0)
                            }
                            _ => None,
                        };
                        match folded {
                            Some(c) => first = Some(c),
                            None => field.add(&ac, f, t, uniform_mass),
                        }
                    }
                    Post::Wall(wp) => {
                        let hc = walls.next().expect("one history view per wall").reborrow();
                        ok &= wp.post_force_chunk(ac, hc, f, t, first.take(), dt, update);
                    }
                }
            }
            let (mut bad, mut speed, mut nonfinite) = (false, 0.0, false);
            let mut cleared = false;
            if integrate && next_initial && nve == 1 {
                // A few hundred atoms at a time, so that each piece's
                // forces are cleared while still in the L1 cache:
                // nothing reads them again (an error report would, so
                // a bad piece keeps them).
                const PIECE: usize = 256;
                let mut vmax2 = 0.0f64;
                cleared = paired;
                let pieces = x
                    .chunks_mut(PIECE)
                    .zip(v.chunks_mut(PIECE))
                    .zip(w.chunks_mut(PIECE))
                    .zip(f.chunks_mut(PIECE).zip(t.chunks_mut(PIECE)))
                    .zip(rad.chunks(PIECE).zip(m.chunks(PIECE)));
                for ((((xp, vp), wp), (fp, tp)), (rp, mp)) in pieces {
                    let (b, mc) = final_then_initial_chunk(&h, (xp, vp, wp), (fp, tp, rp, mp));
                    bad |= b;
                    vmax2 = vmax2.max(mc.vmax2);
                    nonfinite |= mc.nonfinite;
                    if paired && !b && !mc.nonfinite {
                        fp.as_flattened_mut().fill(0.0);
                        tp.as_flattened_mut().fill(0.0);
                    } else {
                        cleared = false;
                    }
                }
                speed = vmax2.sqrt();
            } else if integrate {
                for _ in 0..nve {
                    bad |= final_chunk(&h, (v, w), (f, t, rad, m));
                }
                if next_initial && !bad {
                    for _ in 0..nve {
                        let mc = initial_chunk(&h, (x, v, w), (f, t, rad, m));
                        speed += mc.vmax2.sqrt();
                        nonfinite |= mc.nonfinite;
                    }
                }
            }
            Swept {
                walls_ok: ok,
                bad,
                speed,
                nonfinite,
                cleared,
            }
        });
        memory.jobs.put(jobs);
        memory.views.put(views);
        memory.posts.put(post);
        let walls_ok = results.iter().all(|r| r.walls_ok);
        let bad = results.iter().any(|r| r.bad);
        let cleared = results.iter().all(|r| r.cleared);
        let speed = results.iter().map(|r| r.speed).fold(0.0, f64::max);
        let nonfinite = results.iter().any(|r| r.nonfinite);
        memory.results.put(results);
        if !walls_ok {
            return Err("Too many wall/gran/region contacts for one particle".into());
        }
        self.state.forces_zeroed = cleared;
        if integrate && next_initial && !bad {
            self.state.pending_initial = Some(Moved {
                vmax2: speed * speed,
                nonfinite,
            });
        }
        self.work.stats.add("fixes and integration", t1);
        self.work.stats.modify_time += t1.elapsed().as_secs_f64();
        if bad || (integrate && nve == 0) {
            self.check_finite()?;
        }
        Ok(())
    }

    fn prd(&self) -> [f64; 3] {
        let d = self.scene.domain.as_ref().expect("box");
        [d.prd(0), d.prd(1), d.prd(2)]
    }

    /// Thermo's lost-atom check; returns a warning to print, if any.
    pub fn lost_check(&mut self) -> Result<Option<String>, String> {
        let n = self.state.atoms.len() as i64;
        if n == self.state.natoms {
            return Ok(None);
        }
        match self.scene.lost {
            LostPolicy::Ignore => Ok(None),
            LostPolicy::Warn if self.state.lost_warned => Ok(None),
            LostPolicy::Error => Err(format!(
                "Lost atoms: original {} current {}",
                self.state.natoms, n
            )),
            LostPolicy::Warn => {
                let w = format!("Lost atoms: original {} current {}", self.state.natoms, n);
                self.state.natoms = n;
                self.state.lost_warned = true;
                Ok(Some(w))
            }
        }
    }

    /// `Verlet::setup`: prepare lists and forces without advancing history.
    pub fn setup(&mut self) -> Result<(), String> {
        self.check_ready()?;
        self.work.stats = Default::default();
        self.state.run.lost_atoms.clear();
        self.state.run.deep_warned = false;
        self.state.run.energy_ref = None;
        self.state.run.energy_lost = 0.0;
        let maxrad = self.state.atoms.max_radius();
        self.state.neigh.cutneighmax = if self.scene.pair.is_some() {
            2.0 * maxrad + self.scene.neighbor.skin
        } else {
            0.0
        };
        self.state.neigh.sort_binsize = 0.5 * self.state.neigh.cutneighmax;
        self.state.run.dof = 3.0 * self.state.atoms.len() as f64 - 3.0;
        for f in &mut self.scene.fixes {
            f.setup(self.state.step, self.state.atoms.len());
        }
        self.state.pending_initial = None;
        self.state.forces_zeroed = false;
        self.state.run.uniform_atoms = self.state.atoms.uniform_radius_mass();
        let d = self.scene.domain.as_ref().expect("box");
        let xmax = (0..3)
            .map(|k| d.lo[k].abs().max(d.hi[k].abs()) + d.prd(k))
            .fold(1.0, f64::max);
        self.state.neigh.move_slack = 8.0 * f64::EPSILON * xmax;
        self.reneighbor(true)?;
        self.work.stats.neighbor_builds = 0;
        self.compute_forces(false, false, false)?;
        self.state.run.emech_start = self.mechanical_energy();
        Ok(())
    }

    /// The step factors of nve/sphere, constant when all atoms are alike.
    fn half_step(&self) -> crate::fix::nve_sphere::HalfStep {
        use crate::fix::nve_sphere::HalfStep;
        match self.state.run.uniform_atoms {
            Some(rm) => HalfStep::uniform(self.scene.dt, rm),
            None => HalfStep::new(self.scene.dt),
        }
    }

    /// The first half-step of every nve/sphere fix, as its own sweep;
    /// returns the speed bound (summed over fixes) and the finiteness flag.
    fn initial_integrate(&mut self) -> crate::fix::nve_sphere::Moved {
        let h = self.half_step();
        let mut moved = crate::fix::nve_sphere::Moved::default();
        let mut speed = 0.0;
        for fix in &self.scene.fixes {
            if fix.integrates_spheres() {
                let a = &mut self.state.atoms;
                let m = crate::fix::nve_sphere::initial_integrate(
                    &h,
                    &mut a.x,
                    &mut a.v,
                    &mut a.omega,
                    &a.f,
                    &a.torque,
                    &a.radius,
                    &a.rmass,
                );
                speed += m.vmax2.sqrt();
                moved.nonfinite |= m.nonfinite;
            }
        }
        moved.vmax2 = speed * speed;
        moved
    }

    /// One velocity-Verlet step. With `fuse_next`, the next step's first
    /// half-step is done in this step's final sweep (allowed when nothing
    /// looks at the atoms in between: no output on this step, not the last).
    pub fn step_once(&mut self, fuse_next: bool) -> Result<(), String> {
        self.state.step += 1;
        let t0 = Instant::now();
        let moved = match self.state.pending_initial.take() {
            Some(m) => m,
            None => self.initial_integrate(),
        };
        // Each atom moved at most dt * (its speed) this step, plus rounding.
        let travel =
            self.scene.dt.abs() * moved.vmax2.sqrt() * (1.0 + 1e-12) + self.state.neigh.move_slack;
        self.state.neigh.moved_since_build += travel;
        self.state.neigh.moved_since_filter += travel;
        self.work.stats.modify_time += t0.elapsed().as_secs_f64();
        self.work.stats.add("nve/sphere initial", t0);
        if moved.nonfinite {
            self.check_finite()?;
        }
        let td = Instant::now();
        let rebuild = self.decide();
        self.work.stats.add("neighbor decide", td);
        if rebuild {
            let sort_due = self.state.step >= self.state.neigh.nextsort;
            self.reneighbor(sort_due)?;
        } else if self.scene.pair.is_some() {
            self.refresh_candidates();
        }
        self.compute_forces(true, true, fuse_next)
    }

    /// `run N`: setup, then N steps, calling the observer where it asks.
    pub fn run(&mut self, nsteps: i64, obs: &mut dyn Observer) -> Result<(), String> {
        self.work.run_start = None;
        self.state.run.firststep = self.state.step;
        self.state.run.laststep = self.state.step + nsteps;
        // The loop runs on a worker of the thread pool, so each parallel
        // kernel starts at once instead of waking the pool from outside.
        // Only atoms too few for two chunks run on one thread. (With workers
        // that sleep between passes, the 2000-atom small silo ran 30 %
        // slower split in two on two threads than whole on one; with the
        // pollers and chunks kept on their cores it runs 27 % faster:
        // 5.5-5.9 s against 7.5-7.6 s. The thread count never changes
        // results.) The pools are kept for the next runs: their threads
        // keep their scratch buffers, and none exits during a later run.
        let pool = self
            .work
            .pools
            .get(self.state.atoms.len() <= super::MIN_CHUNK)?;
        self.work.run_threads = pool.current_num_threads();
        // The other workers poll for the kernels' tasks (see engine::pool).
        super::pool::run_with_pollers(&pool, |pollers| {
            warm_threads();
            let set = self.setup();
            for w in std::mem::take(&mut self.work.warnings) {
                obs.warning(&w);
            }
            set?;
            for w in self.setup_warnings() {
                obs.warning(&w);
            }
            obs.setup(self)?;
            // LAMMPS's timer starts here (`Run::command` after setup): the
            // setup's list build and forces and the step-0 output are in
            // neither the loop time nor its breakdown.
            self.work.stats.restart_timing();
            self.work.run_start = Some(Instant::now());
            for _ in 0..nsteps {
                pollers.keep();
                // Fuse the next first half-step unless this step is output
                // (or the run's last): output must see the completed step.
                let fuse = self.state.step + 1 != obs.next_step()
                    && self.state.step + 1 < self.state.run.laststep;
                let stepped = self.step_once(fuse);
                if !self.work.warnings.is_empty() {
                    for w in std::mem::take(&mut self.work.warnings) {
                        obs.warning(&w);
                    }
                }
                stepped.map_err(|e| run_error(self, e))?;
                if self.state.step == obs.next_step() {
                    let t = Instant::now();
                    obs.write(self)?;
                    self.work.stats.output_time += t.elapsed().as_secs_f64();
                }
            }
            Ok(())
        })
    }
}
