//! What stops a run, as values: the input layer prefixes `ERROR:` and the
//! script line, so each message here is LAMMPS's text (or lmpgran's own,
//! worded alike) and nothing else.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum RunError {
    /// The scene cannot run as it stands (LAMMPS's `init()` checks).
    #[error("{0}")]
    NotReady(String),
    #[error("Non-numeric atom coords - simulation unstable")]
    NonNumericCoords,
    /// A non-finite position, velocity or force.
    #[error("Non-numeric {what} on atom {id} at step {step} - simulation unstable ({hint})")]
    NonNumeric {
        what: &'static str,
        id: i64,
        step: i64,
        hint: String,
    },
    /// Two spheres approaching too fast for their contact to stop them.
    #[error("Atoms {i} and {j} overlap by {overlap:.3} radii while approaching at {speed:.4e} at step {step}, faster than their contact can stop them: spheres are passing through each other - simulation unstable (likely cause: an impact too fast for this stiffness, or a timestep too large)")]
    PassingThrough {
        i: i64,
        j: i64,
        overlap: f64,
        speed: f64,
        step: i64,
    },
    #[error("Too many wall/gran/region contacts for one particle")]
    TooManyWallContacts,
    #[error("Lost atoms: original {original} current {current}")]
    LostAtoms { original: i64, current: i64 },
    /// The energy audit: mechanical energy grew with nothing to supply it.
    #[error("Mechanical energy grew from {from:.6e} at step {from_step} to {to:.6e} at step {step} with no energy source - simulation unstable (fastest atom {fastest} at speed {speed:.4e}; likely cause: {hint})")]
    EnergyGrowth {
        from: f64,
        from_step: i64,
        to: f64,
        step: i64,
        fastest: i64,
        speed: f64,
        hint: String,
    },
    /// The thread pool could not be built.
    #[error("{0}")]
    Threads(String),
    /// An output (dump, thermo, variable) failed.
    #[error("{0}")]
    Output(String),
    /// A signal stopped the run after a whole step (not an error of the
    /// run's: the input layer words it as a warning).
    #[error("Stopped by {} at step {step}{}", crate::signals::name(*signal), match checkpoint { Some(f) => format!("; checkpoint written to {f}"), None => "; no checkpoint (-checkpoint FILE writes one)".into() })]
    Stopped {
        signal: i32,
        step: i64,
        checkpoint: Option<String>,
    },
    /// A fix halt with `error hard` found its condition met (LAMMPS's
    /// text names the fix, the step and the value).
    #[error("{0}")]
    Halted(String),
    /// An error raised inside a step whose message does not name it.
    #[error("{error} (step {step})")]
    AtStep { step: i64, error: Box<RunError> },
}

impl RunError {
    /// Whether the message already names the step it happened on.
    fn names_step(&self) -> bool {
        matches!(
            self,
            RunError::NonNumeric { .. }
                | RunError::PassingThrough { .. }
                | RunError::EnergyGrowth { .. }
                | RunError::AtStep { .. }
                | RunError::Stopped { .. }
                | RunError::Halted(_)
        )
    }

    /// This error as raised on `step`: with the step added unless named.
    pub fn at_step(self, step: i64) -> RunError {
        if self.names_step() {
            self
        } else {
            RunError::AtStep {
                step,
                error: Box::new(self),
            }
        }
    }
}

impl From<String> for RunError {
    fn from(message: String) -> Self {
        RunError::Output(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_lammps_text_and_name_their_step_once() {
        let e = RunError::TooManyWallContacts.at_step(42);
        assert_eq!(
            e.to_string(),
            "Too many wall/gran/region contacts for one particle (step 42)"
        );
        let n = RunError::NonNumeric {
            what: "force",
            id: 7,
            step: 9,
            hint: "likely cause: x".into(),
        };
        assert_eq!(
            n.clone().at_step(9).to_string(),
            "Non-numeric force on atom 7 at step 9 - simulation unstable (likely cause: x)"
        );
        assert_eq!(
            RunError::LostAtoms {
                original: 30000,
                current: 29990
            }
            .to_string(),
            "Lost atoms: original 30000 current 29990"
        );
        let p = RunError::PassingThrough {
            i: 1,
            j: 2,
            overlap: 1.23456,
            speed: 12345.678,
            step: 5,
        };
        assert!(p.to_string().starts_with(
            "Atoms 1 and 2 overlap by 1.235 radii while approaching at 1.2346e4 at step 5, faster"
        ));
    }
}
