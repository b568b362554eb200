//! Fixes: operations applied to atoms during a run, in definition order.
//!
//! Each fix is one file and one type implementing [`Fix`], whose hooks
//! are the places of a step LAMMPS's `FixX::setmask()` names: setup,
//! initial/final integrate (nve/sphere), post force, pre exchange (on a
//! list rebuild), plus what the engine asks of a fix besides forces: its
//! energy, its stiffness and acceleration for the stability estimates, its
//! `--plan` line. A fix parses its own arguments (`from_args`). A fix is
//! part of the scene and does not change during a run: what it carries
//! from step to step is its [`FixState`], in the run's state.
//!
//! Forces are added chunk by chunk in the sweep that follows the pair pass
//! (see `engine::sweep`): a fix hands that sweep its work as a [`PostForce`].

pub mod balance;
pub mod gravity;
pub mod halt;
pub mod nve_sphere;
pub mod viscous;
pub mod wall_gran_region;

use crate::engine::atoms::Atoms;
pub use balance::Balance;
pub use gravity::Gravity;
pub use halt::Halt;
pub use nve_sphere::NveSphere;
pub use viscous::Viscous;
pub use wall_gran_region::WallGranRegion;

/// One chunk of atoms as the post-force work reads it.
pub use wall_gran_region::AtomsChunk;

/// What a fix adds in the post-force sweep, chunk by chunk.
pub enum PostForce<'a> {
    /// A force (and torque) on each atom from that atom alone (gravity,
    /// viscous damping): nothing kept between steps.
    Field(&'a dyn FieldForce),
    /// Contacts with a region's surface, with each atom's contact history,
    /// laid out by chunk.
    Wall(
        wall_gran_region::WallParams<'a>,
        &'a mut wall_gran_region::WallHistory,
    ),
}

/// What a fix carries from step to step: kept in the run's
/// [`State`](crate::engine::system::State) beside the atoms (a checkpoint
/// holds it), made by [`Fix::new_state`] when the fix is defined. Per-atom
/// state moves with the atoms, as LAMMPS's `grow_arrays`/`copy_arrays` do.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FixState {
    /// Nothing (gravity, nve/sphere, viscous, halt but for tlimit).
    #[default]
    None,
    /// The next step on which the fix forces a list rebuild (balance).
    NextReneighbor(i64),
    /// Each atom's contact history with a region's surface (wall/gran/region).
    Wall(wall_gran_region::WallHistory),
    /// The step on which halt's `tlimit` next reads the clock, and the
    /// share of the limit it projects to then (`nextstep`, `tratio`).
    HaltClock { next: i64, tratio: f64 },
}

impl FixState {
    /// Atom i leaves and the last atom takes its index.
    pub fn swap_remove(&mut self, i: usize) {
        if let FixState::Wall(h) = self {
            h.swap_remove(i);
        }
    }

    /// Reorder with the atoms (new k = old `order[k]`).
    pub fn gather(&mut self, order: &[usize]) {
        if let FixState::Wall(h) = self {
            h.gather(order);
        }
    }

    /// The sweep's chunk size changed (per-atom state laid out by chunk).
    pub fn set_chunk(&mut self, chunk: usize) {
        if let FixState::Wall(h) = self {
            h.set_chunk(chunk);
        }
    }

    /// `natoms` atoms exist now (created since the fix was defined).
    pub fn grow(&mut self, natoms: usize) {
        if let FixState::Wall(h) = self {
            h.grow(natoms);
        }
    }

    /// How atom i last left the fix's region, if the fix tracks it
    /// (`wall_gran_region::EXIT_*`).
    pub fn exit_kind(&self, i: usize) -> Option<u8> {
        match self {
            FixState::Wall(h) => h.exit.get(i).copied(),
            _ => None,
        }
    }
}

/// A per-atom force that needs no memory of earlier steps.
pub trait FieldForce: Sync {
    /// Add this fix's forces and torques to one chunk (`f`, `t`);
    /// `uniform_mass` is every atom's mass when they are all alike.
    fn add(
        &self,
        atoms: &AtomsChunk<'_>,
        f: &mut [[f64; 3]],
        t: &mut [[f64; 3]],
        uniform_mass: Option<f64>,
    );

    /// The force on an atom of mass `m0` if it is the same constant vector
    /// on every atom of that mass (gravity). When the next fix is a wall
    /// whose pass visits every atom anyway, the sweep lets that pass add it
    /// (one pass over the forces fewer; the same sums in the same order).
    fn constant_force(&self, _m0: f64) -> Option<[f64; 3]> {
        None
    }
}

pub trait Fix: Send + Sync + std::fmt::Debug {
    fn id(&self) -> &str;

    /// The style as scripts name it (`gravity`, `wall/gran/region`).
    fn style(&self) -> &'static str;

    /// What `--plan` prints of it, after its ID and style.
    fn describe(&self) -> String;

    /// `FixX::init`: refuse to run what the fix cannot handle.
    fn init(&self, _atoms: &Atoms) -> Result<(), String> {
        Ok(())
    }

    /// The state the fix carries between steps, for `natoms` atoms.
    fn new_state(&self, _natoms: usize) -> FixState {
        FixState::None
    }

    /// The fix's state as read back from a restart file (LAMMPS's
    /// `unpack_restart`), for `natoms` atoms.
    fn restore_state(&self, saved: FixState, _natoms: usize) -> FixState {
        saved
    }

    /// What a restart file keeps of the fix besides per-atom state
    /// (LAMMPS's `write_restart`), to compare when it is read back.
    fn restart_info(&self) -> Option<String> {
        None
    }

    /// The warning for a restart file's [`Fix::restart_info`] that is not
    /// this fix's own (LAMMPS's `restart()` finding it inconsistent).
    fn restart_info_mismatch(&self, _saved: Option<&str>) -> Option<String> {
        None
    }

    /// Before the run's first list build (`setup_pre_exchange`).
    fn setup(&self, _step: i64, _state: &mut FixState) {}

    /// Velocity-Verlet for solid spheres (`FixNVESphere`): the engine runs
    /// the half-steps of every fix that says so, fused into its sweeps.
    fn integrates_spheres(&self) -> bool {
        false
    }

    /// This step's post-force work, if the fix adds forces.
    fn post_force<'a>(&'a self, _state: &'a mut FixState) -> Option<PostForce<'a>> {
        None
    }

    /// `pre_exchange` on a step that rebuilds the lists.
    fn pre_exchange(&self, _step: i64, _state: &mut FixState) {}

    /// The fix forces a list rebuild on this step (`next_reneighbor`).
    fn forces_reneighbor(&self, _step: i64, _state: &FixState) -> bool {
        false
    }

    /// Potential energy the fix contributes (gravity's -m g . x).
    fn potential_energy(&self, _atoms: &Atoms) -> f64 {
        0.0
    }

    /// Atom i's share of [`Fix::potential_energy`].
    fn atom_potential_energy(&self, _atoms: &Atoms, _i: usize) -> f64 {
        0.0
    }

    /// Elastic energy terms of the fix's contacts, in blocks of atoms
    /// (summed in order with the pair terms by the energy audit).
    fn elastic_terms(&self, _atoms: &Atoms) -> Vec<Vec<f64>> {
        Vec::new()
    }

    /// Normal stiffness of the fix's contacts, for the collision estimates.
    fn contact_stiffness(&self) -> Option<f64> {
        None
    }

    /// Acceleration the fix imposes, for the collision estimates.
    fn acceleration(&self) -> Option<[f64; 3]> {
        None
    }

    /// `end_of_step` runs after steps that are multiples of this (LAMMPS's
    /// `nevery` with the END_OF_STEP mask). The engine calls
    /// `Observer::end_of_step` then, and does not fuse such a step with
    /// the next: what it checks reads the completed step.
    fn end_of_step_every(&self) -> Option<i64> {
        None
    }

    /// A halt condition, which the run's observer checks at `end_of_step`:
    /// it needs the script's variables, which the engine cannot evaluate.
    fn halt(&self) -> Option<&Halt> {
        None
    }
}
