//! `lmpgran analyze`: the thesis's measurements (chapters 4-5) from LAMMPS
//! dumps, streamed.

pub mod beverloo;
pub mod flow;

/// Entry point of `lmpgran analyze ...` (`args[0]` is "analyze").
pub fn cli(_args: &[String]) -> i32 {
    eprintln!("ERROR: analyze: not built yet");
    1
}
