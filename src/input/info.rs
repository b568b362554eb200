//! The `is_active()`, `is_defined()` and `is_available()` functions of
//! formulas (LAMMPS's `Info` queries) over what lmpgran has.

use super::variable::Variables;
use crate::engine::System;

/// The styles lmpgran runs, by `is_available` category.
const STYLES: [(&str, &[&str]); 6] = [
    ("atom", &["sphere"]),
    ("integrate", &["verlet"]),
    ("pair", &["gran/hertz/history"]),
    (
        "fix",
        &[
            "gravity",
            "nve/sphere",
            "viscous",
            "balance",
            "halt",
            "wall/gran/region",
        ],
    ),
    ("region", &["block", "union"]),
    ("dump", &["custom"]),
];

/// `func` is `active`, `defined` or `available`.
pub(super) fn query(
    sys: &System,
    vars: &Variables,
    func: &str,
    category: &str,
    name: &str,
) -> Result<bool, String> {
    match func {
        "defined" => Ok(match category {
            // LAMMPS's thermo output makes these three computes at start.
            "compute" => matches!(name, "thermo_temp" | "thermo_press" | "thermo_pe"),
            "dump" => vars.dump_ids.iter().any(|d| d == name),
            "fix" => sys.scene.fixes.iter().any(|f| f.id() == name),
            "group" => name == "all",
            "region" => sys.scene.regions.iter().any(|r| r.id == name),
            "variable" => vars.find(name).is_some(),
            _ => {
                return Err(format!(
                    "Unknown category for info is_defined(): {category}"
                ))
            }
        }),
        "available" => {
            if let Some((_, styles)) = STYLES.iter().find(|(c, _)| *c == category) {
                return Ok(styles.contains(&name));
            }
            match category {
                "minimize" | "bond" | "angle" | "dihedral" | "improper" | "kspace" | "compute"
                | "command" | "feature" => Ok(false),
                _ => Err(format!(
                    "Unknown category for info is_available(): {category}"
                )),
            }
        }
        _ => {
            let style = match category {
                "package" => {
                    return match name {
                        "gpu" | "intel" | "kokkos" | "omp" => Ok(false),
                        _ => Err(format!("Unknown name for info package category: {name}")),
                    }
                }
                "newton" => {
                    return match name {
                        "pair" | "any" => Ok(sys.scene.newton_pair),
                        "bond" => Ok(true),
                        _ => Err(format!("Unknown name for info newton category: {name}")),
                    }
                }
                "pair" => {
                    let Some(_) = sys.scene.pair.as_ref() else {
                        return Ok(false);
                    };
                    return match name {
                        "single" => Ok(true),
                        "respa" | "manybody" | "tail" | "shift" => Ok(false),
                        _ => Err(format!("Unknown name for info pair category: {name}")),
                    };
                }
                "comm_style" => "brick",
                "min_style" => "cg",
                "run_style" => "verlet",
                "atom_style" => "sphere",
                "pair_style" => {
                    if sys.scene.pair.is_some() {
                        "gran/hertz/history"
                    } else {
                        "none"
                    }
                }
                "bond_style" | "angle_style" | "dihedral_style" | "improper_style"
                | "kspace_style" => "none",
                _ => return Err(format!("Unknown category for info is_active(): {category}")),
            };
            Ok(style == name)
        }
    }
}
