//! The velocity-Verlet run loop (`run N`), in LAMMPS's `Verlet` order:
//! initial integrate, neighbor decision (pbc, lost atoms, sorting, list
//! rebuild), force clear, pair, post-force fixes, final integrate, end of
//! step (fix halt, through the observer), output.

use super::error::RunError;
use super::system::{LostPolicy, Step, System};
use std::time::Instant;

/// Something that watches the run: thermo, dumps. The engine calls it at
/// setup and on the steps it asks for.
pub trait Observer: Send {
    /// Called once after setup forces, before the first step.
    fn setup(&mut self, sys: &mut System) -> Result<(), RunError>;
    /// Next step on which `write` must be called (or i64::MAX). Asked
    /// before each step (a step before an output is not fused with the
    /// next) and after it.
    fn next_step(&mut self, step: i64) -> i64;
    fn write(&mut self, sys: &mut System) -> Result<(), RunError>;
    /// A warning the engine wants the user to see.
    fn warning(&mut self, msg: &str);
    /// The run should stop (a signal) after the step that follows `step`,
    /// which is then not fused with the next: the state is whole when it
    /// stops; or, with `last` (no step follows in this run), at `step`.
    fn stop_requested(&mut self, _step: i64, _last: bool) -> Option<i32> {
        None
    }
    /// Before each step (`last`: none follows in this run): where the run
    /// stands, for a progress display.
    fn progress(&mut self, _step: i64, _last: bool) {}
    /// Whether step `step` must rebuild the neighbor lists (LAMMPS rebuilds
    /// them on every step that writes a periodic restart file).
    fn forces_reneighbor(&mut self, _step: i64) -> bool {
        false
    }
    /// The run stops here, after this step's output: keep what must be
    /// kept (a checkpoint); returns where it went.
    fn stopping(&mut self, _sys: &mut System) -> Result<Option<String>, RunError> {
        Ok(None)
    }
    /// The fixes' `end_of_step` (see `Fix::end_of_step_every`), after a
    /// step on which one is due and before its output, as in LAMMPS's
    /// Verlet loop. Returns whether the run must end after this step (a
    /// fix halt's condition met: LAMMPS's `timer->force_timeout`).
    fn end_of_step(&mut self, _sys: &mut System) -> Result<bool, RunError> {
        Ok(false)
    }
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
    fn get(&mut self, single: bool) -> Result<std::sync::Arc<rayon::ThreadPool>, RunError> {
        let slot = if single { &mut self.one } else { &mut self.all };
        if slot.is_none() {
            let threads = if single { 1 } else { default_threads() };
            let builder = rayon::ThreadPoolBuilder::new().num_threads(threads);
            *slot = Some(std::sync::Arc::new(
                builder
                    .build()
                    .map_err(|e| RunError::Threads(e.to_string()))?,
            ));
        }
        Ok(std::sync::Arc::clone(slot.as_ref().expect("built above")))
    }
}

impl Step<'_> {
    fn check_ready(&self) -> Result<(), RunError> {
        if self.scene.domain.is_none() {
            return Err(RunError::NotReady(
                "Run command before simulation box is defined".into(),
            ));
        }
        if self.scene.pair.is_some() && !self.scene.pair_coeff_set {
            return Err(RunError::NotReady("All pair coeffs are not set".into()));
        }
        if self.scene.pair.is_some() && !self.scene.ghost_velocity {
            return Err(RunError::NotReady(
                "Pair granular requires ghost atoms store velocity".into(),
            ));
        }
        for f in &self.scene.fixes {
            f.init(&self.state.atoms).map_err(RunError::NotReady)?;
        }
        Ok(())
    }

    /// `Verlet::setup`: prepare lists and forces without advancing history.
    pub fn setup(&mut self) -> Result<(), RunError> {
        self.check_ready()?;
        self.work.stats = Default::default();
        self.state.run.lost_atoms.clear();
        self.state.run.deep_warned = false;
        self.state.run.energy_ref = None;
        self.state.run.energy_lost = 0.0;
        self.state.run.halted = false;
        let maxrad = self.state.atoms.max_radius();
        self.state.neigh.cutneighmax = if self.scene.pair.is_some() {
            2.0 * maxrad + self.scene.neighbor.skin
        } else {
            0.0
        };
        self.state.neigh.sort_binsize = 0.5 * self.state.neigh.cutneighmax;
        self.state.run.dof = 3.0 * self.state.atoms.len() as f64 - 3.0;
        let natoms = self.state.atoms.len();
        for (f, s) in self.scene.fixes.iter().zip(&mut self.state.fixes) {
            s.grow(natoms);
            f.setup(self.state.step, s);
        }
        self.state.pending_initial = None;
        self.state.forces_zeroed = false;
        self.state.run.uniform_atoms = self.state.atoms.uniform_radius_mass();
        let d = self.scene.domain.as_ref().expect("box");
        let xmax = (0..3)
            .map(|k| d.lo[k].abs().max(d.hi[k].abs()) + d.prd(k))
            .fold(1.0, f64::max);
        self.state.neigh.move_slack = 8.0 * f64::EPSILON * xmax;
        // LAMMPS's cutoff adds the skin only to a positive pair cutoff
        // (none without atoms: then no sorting, one bin).
        let lammps_cut = if self.scene.pair.is_some() && maxrad > 0.0 {
            2.0 * maxrad + self.scene.neighbor.skin
        } else {
            0.0
        };
        let sort_binsize = if self.scene.sortfreq > 0 {
            0.5 * lammps_cut
        } else {
            0.0
        };
        let refused =
            super::neighbor::lammps_refuses(d, lammps_cut, self.scene.pair.is_some(), sort_binsize);
        if let Some(m) = refused {
            return Err(RunError::NotReady(m.into()));
        }
        self.reneighbor(true)?;
        self.work.stats.neighbor_builds = 0;
        self.compute_forces(false, false, false)?;
        self.state.run.emech_start = self.view().mechanical_energy();
        Ok(())
    }

    /// The step factors of nve/sphere, constant when all atoms are alike.
    pub(super) fn half_step(&self) -> crate::fix::nve_sphere::HalfStep {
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
    /// With `force_rebuild` the lists are rebuilt on this step whatever
    /// `decide` would say (a step that writes a restart file, as LAMMPS's
    /// `Neighbor::decide` has it).
    pub fn step_once(&mut self, fuse_next: bool, force_rebuild: bool) -> Result<(), RunError> {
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
            self.view().check_finite()?;
        }
        let td = Instant::now();
        let rebuild = self.decide(force_rebuild);
        self.work.stats.add("neighbor decide", td);
        if rebuild {
            let sort_due = self.state.step >= self.state.neigh.nextsort;
            self.reneighbor(sort_due)?;
        } else if self.scene.pair.is_some() {
            self.refresh_candidates();
        }
        self.compute_forces(true, true, fuse_next)
    }
}

impl System {
    /// Thermo's lost-atom check; returns a warning to print, if any.
    pub fn lost_check(&mut self) -> Result<Option<String>, RunError> {
        let n = self.state.atoms.len() as i64;
        if n == self.state.natoms {
            return Ok(None);
        }
        let warning = match self.scene.lost {
            LostPolicy::Ignore => None,
            LostPolicy::Warn if self.state.lost_warned => None,
            LostPolicy::Error => {
                return Err(RunError::LostAtoms {
                    original: self.state.natoms,
                    current: n,
                })
            }
            LostPolicy::Warn => {
                self.state.lost_warned = true;
                Some(format!(
                    "Lost atoms: original {} current {}",
                    self.state.natoms, n
                ))
            }
        };
        // Each thermo output counts the atoms afresh (`Thermo::compute`).
        self.state.natoms = n;
        Ok(warning)
    }

    /// `run N`: setup, then N steps, calling the observer where it asks.
    pub fn run(&mut self, nsteps: i64, obs: &mut dyn Observer) -> Result<(), RunError> {
        self.state.run.firststep = self.state.step;
        self.state.run.laststep = self.state.step + nsteps;
        self.run_loop(true, obs)
    }

    /// Go on with the run the state is in (a resumed checkpoint's), from
    /// its step to its last, without a new setup: the state holds the
    /// lists, forces and bookkeeping the setup would otherwise make.
    pub fn resume(&mut self, obs: &mut dyn Observer) -> Result<(), RunError> {
        self.run_loop(false, obs)
    }

    fn run_loop(&mut self, fresh: bool, obs: &mut dyn Observer) -> Result<(), RunError> {
        let (start, stop) = std::mem::take(&mut self.work.next_bounds);
        self.work.run_bounds = Some((
            start.unwrap_or(self.state.run.firststep),
            stop.unwrap_or(self.state.run.laststep),
        ));
        let r = self.run_loop_bounded(fresh, obs);
        self.work.run_bounds = None;
        r
    }

    fn run_loop_bounded(&mut self, fresh: bool, obs: &mut dyn Observer) -> Result<(), RunError> {
        self.work.run_start = None;
        // The loop runs on a worker of the thread pool, so each parallel
        // kernel starts at once instead of waking the pool from outside.
        // Only atoms too few for two chunks run on one thread. (Workers
        // that slept between passes made small scenes slower on two threads
        // than on one; polling workers with chunks kept on their cores make
        // them faster. The thread count never changes results.) The pools
        // are kept for the next runs: their threads keep their scratch
        // buffers, and none exits during a later run.
        let pool = self
            .work
            .pools
            .get(self.state.atoms.len() <= super::MIN_CHUNK)?;
        self.work.run_threads = pool.current_num_threads();
        // The other workers poll for the kernels' tasks (see engine::pool).
        super::pool::run_with_pollers(&pool, |pollers| {
            warm_threads();
            if fresh {
                let set = self.parts().setup();
                for w in std::mem::take(&mut self.work.warnings) {
                    obs.warning(&w);
                }
                set?;
                for w in self.view().setup_warnings() {
                    obs.warning(&w);
                }
                obs.setup(self)?;
            }
            // LAMMPS's timer starts here (`Run::command` after setup): the
            // setup's list build and forces and the step-0 output are in
            // neither the loop time nor its breakdown.
            self.work.stats.restart_timing();
            self.work.run_start = Some(Instant::now());
            loop {
                let last = self.state.step >= self.state.run.laststep || self.state.run.halted;
                obs.progress(self.state.step, last);
                let stop = obs.stop_requested(self.state.step, last);
                if last {
                    return match stop {
                        Some(signal) => self.stop(signal, obs),
                        None => Ok(()),
                    };
                }
                pollers.keep();
                // Fuse the next first half-step unless this step is output,
                // checked by a fix at end_of_step, the run's last or the last
                // before a stop: they must see the completed step.
                let end_of_step = self.end_of_step_due(self.state.step + 1);
                let fuse = stop.is_none()
                    && !end_of_step
                    && self.state.step + 1 != obs.next_step(self.state.step)
                    && self.state.step + 1 < self.state.run.laststep;
                let force = obs.forces_reneighbor(self.state.step + 1);
                let stepped = self.parts().step_once(fuse, force);
                if !self.work.warnings.is_empty() {
                    for w in std::mem::take(&mut self.work.warnings) {
                        obs.warning(&w);
                    }
                }
                stepped.map_err(|e| e.at_step(self.state.step))?;
                if end_of_step && obs.end_of_step(self)? {
                    self.state.run.halted = true;
                }
                if self.state.step == obs.next_step(self.state.step) {
                    let t = Instant::now();
                    obs.write(self)?;
                    self.work.stats.output_time += t.elapsed().as_secs_f64();
                }
                if let Some(signal) = stop {
                    return self.stop(signal, obs);
                }
            }
        })
    }

    /// Some fix's `end_of_step` runs after `step` (`Modify::end_of_step`:
    /// on multiples of the fix's N).
    fn end_of_step_due(&self, step: i64) -> bool {
        self.scene
            .fixes
            .iter()
            .any(|f| f.end_of_step_every().is_some_and(|n| step % n == 0))
    }

    /// End the run after a whole step: the observer keeps what it keeps.
    fn stop(&mut self, signal: i32, obs: &mut dyn Observer) -> Result<(), RunError> {
        let checkpoint = obs.stopping(self)?;
        Err(RunError::Stopped {
            signal,
            step: self.state.step,
            checkpoint,
        })
    }
}
