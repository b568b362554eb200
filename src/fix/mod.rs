//! Fixes: operations applied to atoms during a run, in definition order.
//!
//! Each fix is one file and one type implementing [`Fix`], whose hooks
//! are the places of a step LAMMPS's `FixX::setmask()` names: setup,
//! initial/final integrate (nve/sphere), post force, pre exchange (on a
//! list rebuild), plus what the engine asks of a fix besides forces: its
//! energy, its stiffness and acceleration for the stability estimates, its
//! per-atom arrays (LAMMPS's `grow_arrays`/`copy_arrays`), its `--plan`
//! line. A fix parses its own arguments (`from_args`).
//!
//! Forces are added chunk by chunk in the sweep that follows the pair pass
//! (see `engine::sweep`): a fix hands that sweep its work as a [`PostForce`].

pub mod balance;
pub mod gravity;
pub mod nve_sphere;
pub mod viscous;
pub mod wall_gran_region;

use crate::engine::atoms::Atoms;
pub use balance::Balance;
pub use gravity::Gravity;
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

    /// Before the run's first list build: `natoms` atoms exist now.
    fn setup(&mut self, _step: i64, _natoms: usize) {}

    /// Velocity-Verlet for solid spheres (`FixNVESphere`): the engine runs
    /// the half-steps of every fix that says so, fused into its sweeps.
    fn integrates_spheres(&self) -> bool {
        false
    }

    /// This step's post-force work, if the fix adds forces.
    fn post_force(&mut self) -> Option<PostForce<'_>> {
        None
    }

    /// `pre_exchange` on a step that rebuilds the lists.
    fn pre_exchange(&mut self, _step: i64) {}

    /// The fix forces a list rebuild on this step (`next_reneighbor`).
    fn forces_reneighbor(&self, _step: i64) -> bool {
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

    /// How atom i left the fix's region before, if the fix tracks it
    /// (`wall_gran_region::EXIT_*`).
    fn exit_kind(&self, _i: usize) -> Option<u8> {
        None
    }

    /// Per-atom arrays: atom i leaves and the last atom takes its index.
    fn swap_remove(&mut self, _i: usize) {}

    /// Per-atom arrays: reorder with the atoms (new k = old `order[k]`).
    fn gather(&mut self, _order: &[usize]) {}

    /// Per-atom arrays laid out by chunk: the sweep's chunk size changed.
    fn set_chunk(&mut self, _chunk: usize) {}
}
