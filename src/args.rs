//! LAMMPS's checks of numeric words (`utils::numeric`, `utils::inumeric`),
//! shared by the commands and by the styles that parse their own arguments.

/// `utils::numeric`: a floating-point word, whole.
pub fn numeric(s: &str) -> Result<f64, String> {
    let ok = !s.is_empty()
        && s.chars().all(|c| c.is_ascii_digit() || "+-.eE".contains(c))
        && s.chars().any(|c| c.is_ascii_digit());
    match (ok, s.parse::<f64>()) {
        (true, Ok(v)) => Ok(v),
        _ => Err(format!(
            "Expected floating point parameter instead of '{s}' in input script or data file"
        )),
    }
}

/// `utils::inumeric`: an integer word, whole.
pub fn inumeric(s: &str) -> Result<i64, String> {
    let ok = !s.is_empty()
        && s.trim_start_matches(['+', '-'])
            .chars()
            .all(|c| c.is_ascii_digit());
    match (ok, s.parse::<i64>()) {
        (true, Ok(v)) => Ok(v),
        _ => Err(format!(
            "Expected integer parameter instead of '{s}' in input script or data file"
        )),
    }
}

/// `Illegal CMD command`, LAMMPS's word for a malformed argument list.
pub fn illegal(cmd: &str) -> String {
    format!("Illegal {cmd} command")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_whole_words_as_lammps_reads_them() {
        assert_eq!(numeric("1e-3"), Ok(1e-3));
        assert_eq!(numeric("-.5"), Ok(-0.5));
        assert!(numeric("1.0x").is_err());
        assert!(numeric("e").is_err());
        assert!(numeric("inf").is_err());
        assert_eq!(
            numeric("abc").unwrap_err(),
            "Expected floating point parameter instead of 'abc' in input script or data file"
        );
        assert_eq!(inumeric("+12"), Ok(12));
        assert!(inumeric("1.0").is_err());
        assert!(inumeric("").is_err());
    }
}
