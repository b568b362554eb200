//! `pair_style gran/hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping]`.
//!
//! Hertzian normal force with velocity damping, tangential spring with
//! shear history and damping, capped by Coulomb friction — the formulas of
//! LAMMPS 29Sep2021 `PairGranHertzHistory::compute`, in its operation order
//! so that results agree to round-off.
//!
//! Here: the model's parameters. The formula itself is
//! [`contact::hertz`](crate::contact::hertz), shared with the wall. The
//! pair pass, by stage:
//! - `pass`: [`compute`], the neighbor list in chunks of atoms, in
//!   parallel, each summed in LAMMPS's order;
//! - `sieve`: a block of candidates' separations, the touching ones picked
//!   out;
//! - `kernel`: the vectorised contact formula over a batch of them;
//! - `flush`: the batch's forces added to its atoms, its histories stored;
//! - `deep`: contacts too deep for the model ([`DeepContact`]).

mod deep;
mod flush;
mod kernel;
mod pass;
mod sieve;

#[doc(hidden)]
pub mod microbench;

#[cfg(test)]
mod tests;

pub use crate::contact::hertz::{contact, PairForce};
pub use deep::{DeepContact, MAX_APPROACH_OVERLAP};
pub use pass::{compute, warm_scratch, PairPass, PairPassMemory};

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GranHertzHistory {
    pub kn: f64,
    pub kt: f64,
    pub gamman: f64,
    pub gammat: f64,
    pub xmu: f64,
    pub dampflag: bool,
    pub limit_damping: bool,
}

/// Whose words [`GranHertzHistory::from_args`] reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArgsOf {
    /// `pair_style gran/hertz/history ...`
    PairStyle,
    /// `fix ID group wall/gran/region hertz/history ...`
    FixWallGran,
}

impl ArgsOf {
    /// The command its errors name (`Illegal ... command`).
    fn command(self) -> &'static str {
        match self {
            ArgsOf::PairStyle => "pair_style",
            ArgsOf::FixWallGran => "fix wall/gran",
        }
    }
}

impl GranHertzHistory {
    /// Parameters as `PairGranHertzHistory::settings` resolves them: `NULL`
    /// kt is 2/7 kn, `NULL` gamma_t is gamma_n/2, dampflag 0 zeroes gamma_t.
    /// (In every unit system this engine supports, nktv2p is 1.)
    pub fn new(
        kn: f64,
        kt: Option<f64>,
        gamman: f64,
        gammat: Option<f64>,
        xmu: f64,
        dampflag: i64,
        limit_damping: bool,
    ) -> Result<Self, String> {
        let kt = kt.unwrap_or(kn * 2.0 / 7.0);
        let mut gammat = gammat.unwrap_or(0.5 * gamman);
        if dampflag == 0 {
            gammat = 0.0;
        }
        if kn < 0.0
            || kt < 0.0
            || gamman < 0.0
            || gammat < 0.0
            || !(0.0..=10000.0).contains(&xmu)
            || !(0..=1).contains(&dampflag)
        {
            return Err("Illegal pair_style command".into());
        }
        Ok(Self {
            kn,
            kt,
            gamman,
            gammat,
            xmu,
            dampflag: dampflag == 1,
            limit_damping,
        })
    }

    /// The style's own words, parsed as LAMMPS 29Sep2021 does, for `style`:
    /// - [`ArgsOf::PairStyle`]: the words after `pair_style gran/hertz/history`,
    ///   `kn kt gamman gammat xmu dampflag [limit_damping]`, exactly these
    ///   (`PairGranHertzHistory::settings`);
    /// - [`ArgsOf::FixWallGran`]: the words after `fix ID group wall/gran/region
    ///   hertz/history`: the same six, `limit_damping` or not, then the
    ///   wall's own words (`region ID`), left to the caller: they start at
    ///   7 when the model has `limit_damping`, else at 6. As in
    ///   `FixWallGran`'s constructor, at least one must follow dampflag.
    ///
    /// Numbers are read as LAMMPS's `utils::numeric` and `utils::inumeric`
    /// read them ([`crate::args`]). Errors come in LAMMPS's order: a wrong word
    /// count, then each number as it is read, then the parameter ranges and
    /// (pair style) a seventh word other than `limit_damping`, both as
    /// `Illegal {style} command`.
    pub fn from_args(args: &[&str], style: ArgsOf) -> Result<GranHertzHistory, String> {
        use crate::args::{inumeric, numeric};
        let pair = style == ArgsOf::PairStyle;
        let illegal = || format!("Illegal {} command", style.command());
        let counted = if pair {
            args.len() == 6 || args.len() == 7
        } else {
            args.len() >= 7
        };
        if !counted {
            return Err(illegal());
        }
        let or_null = |w: &str| {
            if w == "NULL" {
                Ok(None)
            } else {
                numeric(w).map(Some)
            }
        };
        let kn = numeric(args[0])?;
        let kt = or_null(args[1])?;
        let gamman = numeric(args[2])?;
        let gammat = or_null(args[3])?;
        let xmu = numeric(args[4])?;
        let dampflag = inumeric(args[5])?;
        let limit_damping = args.get(6) == Some(&"limit_damping");
        let model = Self::new(kn, kt, gamman, gammat, xmu, dampflag, limit_damping)
            .map_err(|_| illegal())?;
        if pair && args.len() == 7 && !limit_damping {
            return Err(illegal());
        }
        Ok(model)
    }
}
