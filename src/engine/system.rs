//! The simulated system in three parts, so that each has one job:
//!
//! - [`Scene`]: what the script describes (units, box, regions, styles and
//!   fixes, settings). The input layer builds it; a run only reads it.
//! - [`State`]: what a run advances (step, atoms, neighbor lists and shear
//!   histories, each fix's per-atom state, the run's bookkeeping): exactly
//!   what a checkpoint must hold.
//! - [`Workspace`]: what makes the run fast (thread pools, reused memory,
//!   timers); never saved, rebuilt at will.
//!
//! [`System`] owns the three. A step borrows them apart as a [`Step`]
//! (`&Scene`, `&mut State`, `&mut Workspace`): it cannot change the scene.
//! What outputs and checks compute (temperature, energies, collision
//! estimates) is read through a [`View`] (`&Scene`, `&State`).

use super::atoms::Atoms;
use super::domain::Domain;
use super::neighbor::{NeighborSettings, PairList};
use crate::fix::{Fix, FixState};
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::Region;

/// Unit systems; only their constants that granular runs touch.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Units {
    Lj,
    Si,
    Cgs,
}

impl Units {
    pub fn name(self) -> &'static str {
        match self {
            Units::Lj => "lj",
            Units::Si => "si",
            Units::Cgs => "cgs",
        }
    }
    pub fn boltz(self) -> f64 {
        match self {
            Units::Lj => 1.0,
            Units::Si => 1.3806504e-23,
            Units::Cgs => 1.3806504e-16,
        }
    }
    pub fn default_dt(self) -> f64 {
        match self {
            Units::Lj => 0.005,
            Units::Si | Units::Cgs => 1.0e-8,
        }
    }
    pub fn default_skin(self) -> f64 {
        match self {
            Units::Lj => 0.3,
            Units::Si => 0.001,
            Units::Cgs => 0.1,
        }
    }
}

/// What happens when atoms leave through a fixed boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LostPolicy {
    Error,
    Warn,
    Ignore,
}

/// Statistics a run reports at its end.
#[derive(Clone, Debug, Default)]
pub struct RunStats {
    pub neighbor_builds: i64,
    pub dangerous_builds: i64,
    pub pair_time: f64,
    pub neigh_time: f64,
    pub modify_time: f64,
    pub output_time: f64,
    /// Finer timers by stage name (seconds, times entered), reported
    /// with `LMPGRAN_PROFILE=1`.
    pub stages: Vec<(&'static str, f64, u64)>,
}

impl RunStats {
    /// Start the loop's timing afresh: the section times and stages count
    /// the loop only, as LAMMPS's breakdown does (its setup is untimed).
    pub fn restart_timing(&mut self) {
        (
            self.pair_time,
            self.neigh_time,
            self.modify_time,
            self.output_time,
        ) = (0.0, 0.0, 0.0, 0.0);
        self.stages.clear();
    }

    pub fn add(&mut self, stage: &'static str, t: std::time::Instant) {
        let dt = t.elapsed().as_secs_f64();
        match self.stages.iter_mut().find(|s| s.0 == stage) {
            Some(s) => {
                s.1 += dt;
                s.2 += 1;
            }
            None => self.stages.push((stage, dt, 1)),
        }
    }
}

/// What the script describes: the input layer builds it, a run reads it.
#[derive(Debug)]
pub struct Scene {
    pub units: Units,
    pub domain: Option<Domain>,
    pub ntypes: usize,
    pub dt: f64,
    pub pair: Option<GranHertzHistory>,
    /// `pair_coeff` has covered every type pair since the last `pair_style`.
    pub pair_coeff_set: bool,
    pub neighbor: NeighborSettings,
    pub regions: Vec<Region>,
    pub fixes: Vec<Box<dyn Fix>>,
    pub lost: LostPolicy,
    pub sortfreq: i64,
    pub newton_pair: bool,
    /// `comm_modify vel yes`: LAMMPS's granular pair styles refuse to run without it.
    pub ghost_velocity: bool,
}

impl Scene {
    fn new() -> Self {
        let units = Units::Lj;
        Scene {
            units,
            domain: None,
            ntypes: 0,
            dt: units.default_dt(),
            pair: None,
            pair_coeff_set: false,
            neighbor: NeighborSettings {
                skin: units.default_skin(),
                ..Default::default()
            },
            regions: Vec::new(),
            fixes: Vec::new(),
            lost: LostPolicy::Error,
            sortfreq: 1000,
            newton_pair: true,
            ghost_velocity: false,
        }
    }

    pub fn region(&self, id: &str) -> Option<&Region> {
        self.regions.iter().find(|r| r.id == id)
    }

    /// `pair_style`: the same style given again keeps its coefficients
    /// (as LAMMPS re-reads only the settings); a style after none needs
    /// `pair_coeff` again.
    pub fn set_pair(&mut self, pair: Option<GranHertzHistory>) {
        if self.pair.is_none() {
            self.pair_coeff_set = false;
        }
        self.pair = pair;
    }
}

/// The neighbor lists and what decides their rebuilds.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct NeighState {
    pub pairlist: PairList,
    /// Positions at the last list build (LAMMPS `xhold`).
    pub xhold: Vec<[f64; 3]>,
    /// Steps since the last build.
    pub ago: i64,
    /// Step of the next spatial sort.
    pub nextsort: i64,
    pub sort_binsize: f64,
    pub cutneighmax: f64,
    /// Upper bounds on how far any atom has moved since the last list
    /// build (`xhold`) and since the last contact-candidate filter, summed
    /// from each step's top speed; exact checks run only when a bound
    /// reaches its trigger.
    pub moved_since_build: f64,
    pub moved_since_filter: f64,
    /// Rounding slack per step of a position update (a few ulps of the
    /// largest coordinate), added to the bounds above.
    pub move_slack: f64,
    /// Atoms per chunk of the force and integration sweeps, chosen at each
    /// list build for the atom and thread counts (`engine::chunk_size`).
    pub chunk: usize,
}

/// What one `run` fixes at its setup and accumulates until its end.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct RunState {
    /// First and last step of the current run.
    pub firststep: i64,
    pub laststep: i64,
    /// Degrees of freedom for temperature, fixed at run setup as LAMMPS does.
    pub dof: f64,
    /// `Atoms::uniform_radius_mass` at run setup: radii and masses do not
    /// change during a run.
    pub uniform_atoms: Option<(f64, f64)>,
    /// Atoms removed during the current run, for the end-of-run report.
    pub lost_atoms: Vec<super::stability::LostAtom>,
    /// The deep-overlap warning has been given in this run.
    pub deep_warned: bool,
    /// Lowest mechanical energy of this run: (energy, its scale, step, atoms).
    pub energy_ref: Option<(f64, f64, i64, usize)>,
    /// Mechanical energy at the start of the run, for `edissip`.
    pub emech_start: f64,
    /// Mechanical energy carried off by atoms lost in this run.
    pub energy_lost: f64,
    /// A fix halt's condition was met: the run ended after this step.
    pub halted: bool,
}

/// A fix's state as a restart file keeps it.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RestoredFix {
    pub id: String,
    pub style: String,
    pub info: Option<String>,
    pub state: FixState,
}

/// What a run advances: exactly what a checkpoint must hold.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct State {
    pub step: i64,
    /// Simulated time at `atimestep` (LAMMPS `atime`), so `time` survives
    /// timestep changes.
    pub atime: f64,
    pub atimestep: i64,
    pub atoms: Atoms,
    /// Atom count as LAMMPS tracks it (`atom->natoms`), for lost-atom checks.
    pub natoms: i64,
    pub lost_warned: bool,
    pub neigh: NeighState,
    pub run: RunState,
    /// Each fix's state, in the scene's fix order.
    pub fixes: Vec<FixState>,
    /// Fixes' state read from a restart file, for the fixes the script
    /// defines again with the same ID and style.
    pub restored_fixes: Vec<RestoredFix>,
    /// Pair virial of the last force evaluation (trace, sum of del . f).
    pub virial: f64,
    /// The current step's first half-step, when the previous step's
    /// sweep already did it.
    pub pending_initial: Option<crate::fix::nve_sphere::Moved>,
    /// Force and torque are all zero: the previous step's sweep cleared
    /// each chunk right after its last use (fused steps only, which
    /// nothing observes), while the chunk was still in cache, so the pair
    /// pass need not clear them again from memory.
    pub forces_zeroed: bool,
}

impl State {
    fn new() -> Self {
        State {
            step: 0,
            atime: 0.0,
            atimestep: 0,
            atoms: Atoms::default(),
            natoms: 0,
            lost_warned: false,
            neigh: NeighState {
                pairlist: PairList::default(),
                xhold: Vec::new(),
                ago: 0,
                nextsort: 0,
                sort_binsize: 0.0,
                cutneighmax: 0.0,
                moved_since_build: 0.0,
                moved_since_filter: 0.0,
                move_slack: 0.0,
                chunk: super::MAX_CHUNK,
            },
            run: RunState::default(),
            fixes: Vec::new(),
            restored_fixes: Vec::new(),
            virial: 0.0,
            pending_initial: None,
            forces_zeroed: false,
        }
    }
}

/// What makes a run fast and what it measures of itself; never saved.
#[derive(Debug, Default)]
pub struct Workspace {
    pub stats: RunStats,
    /// When the current run's loop began (after its setup and step-0
    /// output, where LAMMPS starts its timer): the `cpu` keyword and the
    /// loop time count from here.
    pub run_start: Option<std::time::Instant>,
    /// The passes' job lists' memory, kept from step to step.
    pub sweep_memory: super::sweep::SweepMemory,
    pub pair_memory: crate::pair::gran_hertz_history::PairPassMemory,
    pub pools: super::run::RunPools,
    /// Threads of the last run's pool, for its summary.
    pub run_threads: usize,
    /// While a run goes on: its `start`/`stop` bounds (LAMMPS's
    /// `update->beginstep`/`endstep`), for the formulas' `ramp` and kin.
    pub run_bounds: Option<(i64, i64)>,
    /// `run ... start S stop T` given to the next run.
    pub next_bounds: (Option<i64>, Option<i64>),
    /// Warnings raised inside a step, handed to the observer after it.
    pub warnings: Vec<String>,
}

/// The scene, its state and the workspace that runs it.
#[derive(Debug)]
pub struct System {
    pub scene: Scene,
    pub state: State,
    pub work: Workspace,
}

impl Default for System {
    fn default() -> Self {
        Self::new()
    }
}

impl System {
    pub fn new() -> Self {
        System {
            scene: Scene::new(),
            state: State::new(),
            work: Workspace {
                run_threads: 1,
                ..Default::default()
            },
        }
    }

    /// `fix`: a new fix, or one replacing the fix of the same ID (and
    /// style, keeping its place); either starts with a fresh state, or the
    /// state a restart file kept for its ID and style (then the returned
    /// text is LAMMPS's report of it).
    pub fn add_fix(&mut self, fix: Box<dyn Fix>) -> Result<Option<String>, String> {
        let natoms = self.state.atoms.len();
        let restored = self
            .state
            .restored_fixes
            .iter()
            .position(|r| r.id == fix.id() && r.style == fix.style());
        let (state, report) = match restored {
            Some(k) => {
                let r = self.state.restored_fixes.remove(k);
                let named = format!("  fix style: {}, fix ID: {}\n", r.style, r.id);
                let mut report = String::new();
                if r.info.is_some() {
                    report += &format!("Resetting global fix info from restart file:\n{named}");
                    if let Some(w) = fix.restart_info_mismatch(r.info.as_deref()) {
                        self.work.warnings.push(w);
                    }
                }
                if r.state != crate::fix::FixState::None {
                    report += &format!("Resetting peratom fix info from restart file:\n{named}");
                }
                (fix.restore_state(r.state, natoms), Some(report))
            }
            None => (fix.new_state(natoms), None),
        };
        let fixes = &mut self.scene.fixes;
        match fixes.iter().position(|f| f.id() == fix.id()) {
            Some(pos) if fixes[pos].style() != fix.style() => {
                Err("Replacing a fix, but new style != old style".into())
            }
            Some(pos) => {
                fixes[pos] = fix;
                self.state.fixes[pos] = state;
                Ok(report)
            }
            None => {
                fixes.push(fix);
                self.state.fixes.push(state);
                Ok(report)
            }
        }
    }

    /// `unfix`.
    pub fn remove_fix(&mut self, id: &str) -> Result<(), String> {
        let pos = self
            .scene
            .fixes
            .iter()
            .position(|f| f.id() == id)
            .ok_or("Could not find fix ID to delete")?;
        self.scene.fixes.remove(pos);
        self.state.fixes.remove(pos);
        Ok(())
    }

    pub fn set_units(&mut self, units: Units) {
        self.scene.units = units;
        self.scene.dt = units.default_dt();
        self.scene.neighbor.skin = units.default_skin();
    }

    /// `timestep` command: keep elapsed time continuous.
    pub fn set_timestep(&mut self, dt: f64) {
        self.state.atime += (self.state.step - self.state.atimestep) as f64 * self.scene.dt;
        self.state.atimestep = self.state.step;
        self.scene.dt = dt;
    }

    /// A read-only look at the scene and its state.
    pub fn view(&self) -> View<'_> {
        View {
            scene: &self.scene,
            state: &self.state,
        }
    }

    /// The parts one step works on, borrowed apart.
    pub fn parts(&mut self) -> Step<'_> {
        Step {
            scene: &self.scene,
            state: &mut self.state,
            work: &mut self.work,
        }
    }
}

/// A read-only look at a scene and its state: what outputs and checks
/// compute from them (temperature, energies, collision estimates).
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub scene: &'a Scene,
    pub state: &'a State,
}

/// What a step works on: the scene it reads, the state it advances, the
/// workspace it runs in (`Step::step_once`).
#[derive(Debug)]
pub struct Step<'a> {
    pub scene: &'a Scene,
    pub state: &'a mut State,
    pub work: &'a mut Workspace,
}

impl Step<'_> {
    /// A read-only look at the scene and the state as they are now.
    pub fn view(&self) -> View<'_> {
        View {
            scene: self.scene,
            state: self.state,
        }
    }
}

impl View<'_> {
    pub fn run_first_step(&self) -> i64 {
        self.state.run.firststep
    }

    /// Simulated time (`time` keyword).
    pub fn time(&self) -> f64 {
        self.state.atime + (self.state.step - self.state.atimestep) as f64 * self.scene.dt
    }

    /// Sum of m v^2 over atoms, as `ComputeTemp` accumulates it.
    fn mvv(&self) -> f64 {
        self.state
            .atoms
            .v
            .iter()
            .zip(&self.state.atoms.rmass)
            .map(|(v, &m)| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * m)
            .sum()
    }

    /// Temperature as `compute temp`, with the degrees of freedom fixed at
    /// run setup.
    pub fn temperature(&self) -> f64 {
        if self.state.run.dof <= 0.0 {
            return 0.0;
        }
        self.mvv() * (1.0 / (self.state.run.dof * self.scene.units.boltz()))
    }

    /// Translational kinetic energy as thermo's `ke`: through the
    /// temperature compute with its degrees of freedom, like LAMMPS.
    pub fn kinetic_energy(&self) -> f64 {
        self.temperature() * (0.5 * self.state.run.dof * self.scene.units.boltz())
    }

    /// Rotational kinetic energy of solid spheres.
    pub fn rotational_energy(&self) -> f64 {
        let a = &self.state.atoms;
        (0..a.len())
            .map(|i| {
                let w = a.omega[i];
                0.5 * 0.4
                    * a.rmass[i]
                    * a.radius[i]
                    * a.radius[i]
                    * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            })
            .sum()
    }

    /// Scalar pressure as `compute pressure` with the pair virial (the
    /// contact forces of the last force evaluation).
    pub fn pressure(&self) -> f64 {
        let Some(d) = &self.scene.domain else {
            return 0.0;
        };
        let w = self.state.virial;
        let t = self.temperature();
        (self.state.run.dof * self.scene.units.boltz() * t + w) / 3.0 / d.volume()
    }

    /// Potential energy from fixes that contribute one (gravity).
    pub fn potential_energy(&self) -> f64 {
        0.0
    }
}
