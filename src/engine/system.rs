//! The whole simulated system: box, atoms, models, fixes and run state.

use super::atoms::Atoms;
use super::domain::Domain;
use super::neighbor::{NeighborSettings, PairList};
use crate::fix::Fix;
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::Region;

/// Unit systems; only their constants that granular runs touch.
#[derive(Clone, Copy, Debug, PartialEq)]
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

#[derive(Clone, Debug)]
pub struct System {
    pub units: Units,
    pub domain: Option<Domain>,
    pub ntypes: usize,
    pub atoms: Atoms,
    pub dt: f64,
    pub step: i64,
    /// Simulated time at `atimestep` (LAMMPS `atime`), so `time` survives
    /// timestep changes.
    pub atime: f64,
    pub atimestep: i64,
    pub pair: Option<GranHertzHistory>,
    pub pair_coeff_set: bool,
    pub neighbor: NeighborSettings,
    pub regions: Vec<Region>,
    pub fixes: Vec<Fix>,
    pub pairlist: PairList,
    /// Pair virial of the last force evaluation (trace, sum of del . f).
    pub virial: f64,
    /// Atom count as LAMMPS tracks it (`atom->natoms`), for lost-atom checks.
    pub natoms: i64,
    pub lost: LostPolicy,
    pub lost_warned: bool,
    pub sortfreq: i64,
    pub nextsort: i64,
    pub sort_binsize: f64,
    pub xhold: Vec<[f64; 3]>,
    pub ago: i64,
    pub cutneighmax: f64,
    pub stats: RunStats,
    pub newton_pair: bool,
    /// When the current run's loop began (after its setup and step-0
    /// output, where LAMMPS starts its timer): the `cpu` keyword and the
    /// loop time count from here.
    pub run_start: Option<std::time::Instant>,
    /// Degrees of freedom for temperature, fixed at run setup as LAMMPS does.
    pub dof: f64,
    /// First and last step of the current run.
    pub firststep: i64,
    pub laststep: i64,
    /// `comm_modify vel yes`: LAMMPS's granular pair styles refuse to run without it.
    pub ghost_velocity: bool,
    /// Atoms removed during the current run, for the end-of-run report.
    pub lost_atoms: Vec<super::stability::LostAtom>,
    /// Warnings raised during a run, printed at the next output.
    pub pending_warnings: Vec<String>,
    pub deep_warned: bool,
    /// Lowest mechanical energy of this run: (energy, its scale, step, atoms).
    pub energy_ref: Option<(f64, f64, i64, usize)>,
    /// Mechanical energy at the start of the run, for `edissip`.
    pub emech_start: f64,
    /// Mechanical energy carried off by atoms lost in this run.
    pub energy_lost: f64,
    /// Upper bounds on how far any atom has moved since the last list
    /// build (`xhold`) and since the last contact-candidate filter, summed
    /// from each step's top speed; exact checks run only when a bound
    /// reaches its trigger.
    pub moved_since_build: f64,
    pub moved_since_filter: f64,
    /// Rounding slack per step of a position update (a few ulps of the
    /// largest coordinate), added to the bounds above.
    pub move_slack: f64,
    /// The current step's first half-step, when the previous step's
    /// sweep already did it.
    pub pending_initial: Option<crate::fix::nve_sphere::Moved>,
    /// Atoms per chunk of the force and integration sweeps, chosen at each
    /// list build for the atom and thread counts (`engine::chunk_size`).
    pub chunk: usize,
    /// Force and torque are all zero: the previous step's sweep cleared
    /// each chunk right after its last use (fused steps only, which
    /// nothing observes), while the chunk was still in cache, so the pair
    /// pass need not clear them again from memory.
    pub forces_zeroed: bool,
    /// `Atoms::uniform_radius_mass` at run setup: radii and masses do not
    /// change during a run.
    pub uniform_atoms: Option<(f64, f64)>,
    /// The passes' job lists' memory, kept from step to step.
    pub sweep_memory: super::run::SweepMemory,
    pub pair_memory: crate::pair::gran_hertz_history::PairPassMemory,
    pub pools: super::run::RunPools,
    /// Threads of the last run's pool, for its summary.
    pub run_threads: usize,
}

impl Default for System {
    fn default() -> Self {
        Self::new()
    }
}

impl System {
    pub fn new() -> Self {
        let units = Units::Lj;
        Self {
            units,
            domain: None,
            ntypes: 0,
            atoms: Atoms::default(),
            dt: units.default_dt(),
            step: 0,
            atime: 0.0,
            atimestep: 0,
            pair: None,
            pair_coeff_set: false,
            neighbor: NeighborSettings {
                skin: units.default_skin(),
                ..Default::default()
            },
            regions: Vec::new(),
            fixes: Vec::new(),
            pairlist: PairList::default(),
            virial: 0.0,
            natoms: 0,
            lost: LostPolicy::Error,
            lost_warned: false,
            sortfreq: 1000,
            nextsort: 0,
            sort_binsize: 0.0,
            xhold: Vec::new(),
            ago: 0,
            cutneighmax: 0.0,
            stats: RunStats::default(),
            newton_pair: true,
            run_start: None,
            dof: 0.0,
            firststep: 0,
            laststep: 0,
            ghost_velocity: false,
            lost_atoms: Vec::new(),
            pending_warnings: Vec::new(),
            deep_warned: false,
            energy_ref: None,
            emech_start: 0.0,
            energy_lost: 0.0,
            moved_since_build: 0.0,
            moved_since_filter: 0.0,
            move_slack: 0.0,
            pending_initial: None,
            chunk: super::MAX_CHUNK,
            forces_zeroed: false,
            uniform_atoms: None,
            sweep_memory: Default::default(),
            pair_memory: Default::default(),
            pools: Default::default(),
            run_threads: 1,
        }
    }

    pub fn set_units(&mut self, units: Units) {
        self.units = units;
        self.dt = units.default_dt();
        self.neighbor.skin = units.default_skin();
    }

    pub fn region(&self, id: &str) -> Option<&Region> {
        self.regions.iter().find(|r| r.id == id)
    }

    pub fn run_first_step(&self) -> i64 {
        self.firststep
    }

    /// Simulated time (`time` keyword).
    pub fn time(&self) -> f64 {
        self.atime + (self.step - self.atimestep) as f64 * self.dt
    }

    /// `timestep` command: keep elapsed time continuous.
    pub fn set_timestep(&mut self, dt: f64) {
        self.atime += (self.step - self.atimestep) as f64 * self.dt;
        self.atimestep = self.step;
        self.dt = dt;
    }

    /// Sum of m v^2 over atoms, as `ComputeTemp` accumulates it.
    fn mvv(&self) -> f64 {
        self.atoms
            .v
            .iter()
            .zip(&self.atoms.rmass)
            .map(|(v, &m)| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * m)
            .sum()
    }

    /// Temperature as `compute temp`, with the degrees of freedom fixed at
    /// run setup.
    pub fn temperature(&self) -> f64 {
        if self.dof <= 0.0 {
            return 0.0;
        }
        self.mvv() * (1.0 / (self.dof * self.units.boltz()))
    }

    /// Translational kinetic energy as thermo's `ke`: through the
    /// temperature compute with its degrees of freedom, like LAMMPS.
    pub fn kinetic_energy(&self) -> f64 {
        self.temperature() * (0.5 * self.dof * self.units.boltz())
    }

    /// Rotational kinetic energy of solid spheres.
    pub fn rotational_energy(&self) -> f64 {
        let a = &self.atoms;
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
        let Some(d) = &self.domain else { return 0.0 };
        let w = self.virial;
        let t = self.temperature();
        (self.dof * self.units.boltz() * t + w) / 3.0 / d.volume()
    }

    /// Potential energy from fixes that contribute one (gravity).
    pub fn potential_energy(&self) -> f64 {
        0.0
    }
}
