//! `write_restart`, `restart` and `read_restart` in lmpgran's own format
//! (documented here, versioned, checksummed: the checkpoint's framing with
//! magic `LMPGRSTR`). What LAMMPS 29Sep2021 keeps in a restart file, this
//! keeps: units, box and boundaries, the number of atom types, timestep,
//! `newton`, ghost velocities (`comm_modify vel`), the granular pair style
//! with its coefficients, the step and elapsed time, every atom in its
//! order, the pair shear histories and each fix's per-atom state by fix ID
//! and style. What LAMMPS makes a script give again (regions, fixes,
//! neighbor settings, outputs) the script gives again; a fix given again
//! with its ID and style gets its saved state back, as in LAMMPS.
//! LAMMPS's own binary restart files are not read.

use crate::engine::system::{State, System};
use serde::{Deserialize, Serialize};

const MAGIC: &[u8; 8] = b"LMPGRSTR";
/// Bumped whenever the restart layout changes.
const VERSION: u32 = 2;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Restart<S = State> {
    pub units: crate::engine::system::Units,
    pub domain: crate::engine::domain::Domain,
    pub ntypes: usize,
    pub dt: f64,
    pub newton_pair: bool,
    pub ghost_velocity: bool,
    pub sortfreq: i64,
    pub pair: Option<crate::pair::gran_hertz_history::GranHertzHistory>,
    pub pair_coeff_set: bool,
    /// ID, style and [`Fix::restart_info`](crate::fix::Fix::restart_info)
    /// of each fix whose state is `state.fixes`' entry.
    pub fixes: Vec<(String, String, Option<String>)>,
    pub state: S,
}

/// LAMMPS's restart file name: `*` becomes the step.
pub fn file_name(pattern: &str, step: i64) -> String {
    pattern.replace('*', &step.to_string())
}

/// Write the system as a restart file.
pub fn write(path: &str, sys: &System) -> Result<u64, String> {
    let scene = &sys.scene;
    let domain = scene
        .domain
        .clone()
        .ok_or("Write_restart command before simulation box is defined")?;
    let r = Restart {
        units: scene.units,
        domain,
        ntypes: scene.ntypes,
        dt: scene.dt,
        newton_pair: scene.newton_pair,
        ghost_velocity: scene.ghost_velocity,
        sortfreq: scene.sortfreq,
        pair: scene.pair.clone(),
        pair_coeff_set: scene.pair_coeff_set,
        fixes: scene
            .fixes
            .iter()
            .map(|f| (f.id().to_string(), f.style().to_string(), f.restart_info()))
            .collect(),
        state: &sys.state,
    };
    crate::checkpoint::write_framed(path, MAGIC, VERSION, &r, "restart file")
}

/// Read a restart file into a system whose box is not yet defined.
pub fn read(path: &str, sys: &mut System) -> Result<(), String> {
    if sys.scene.domain.is_some() {
        return Err("Cannot read_restart after simulation box is defined".into());
    }
    let r: Restart = crate::checkpoint::read_framed(path, MAGIC, VERSION, "restart file")?;
    let corrupted = |m: String| format!("Restart file {path} is corrupted: {m}");
    if r.ntypes < 1 || r.ntypes > i32::MAX as usize || !(r.dt.is_finite() && r.dt > 0.0) {
        return Err(corrupted(
            "its atom type count or timestep is invalid".into(),
        ));
    }
    crate::engine::integrity::check(&r.state, &r.domain, r.ntypes).map_err(corrupted)?;
    let scene = &mut sys.scene;
    scene.units = r.units;
    scene.neighbor.skin = r.units.default_skin();
    scene.domain = Some(r.domain);
    scene.ntypes = r.ntypes;
    scene.dt = r.dt;
    // As LAMMPS: newton pair is not read back, nor the elapsed time
    // (time = step * dt). Nor is limit_damping: LAMMPS 29Sep2021 sets it
    // only when the pair_style command is read, and a pair style restored
    // from a restart file runs as with limit_damping on (measured on
    // Debian's build: the restart golden case matches it bit for bit, and
    // differs from the same run in one process, only by damping limited).
    // A pair_style command after read_restart sets it as written.
    scene.ghost_velocity = r.ghost_velocity;
    scene.sortfreq = r.sortfreq;
    scene.pair = r
        .pair
        .map(|p| crate::pair::gran_hertz_history::GranHertzHistory {
            limit_damping: true,
            ..p
        });
    scene.pair_coeff_set = r.pair_coeff_set;
    let mut state = r.state;
    let saved = std::mem::take(&mut state.fixes);
    state.restored_fixes = r
        .fixes
        .into_iter()
        .zip(saved)
        .map(
            |((id, style, info), s)| crate::engine::system::RestoredFix {
                id,
                style,
                info,
                state: s,
            },
        )
        .collect();
    state.natoms = state.atoms.len() as i64;
    state.lost_warned = false;
    (state.atime, state.atimestep) = (0.0, 0);
    sys.state = state;
    Ok(())
}
