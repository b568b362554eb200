//! `fix ID group halt N attribute operator avalue [error hard|soft|continue]
//! [message yes|no] [path P]`: end the run when a condition holds, as
//! LAMMPS 29Sep2021's `FixHalt`.
//!
//! The condition is checked at `end_of_step` on steps that are multiples
//! of N. Its attribute may be an equal-style variable, which only the input
//! side can evaluate, so the engine leaves the check to its observer
//! (`Observer::end_of_step`), which reads the attribute and asks
//! [`Halt::met`]. `hard` stops with an error; `soft` and `continue` end the
//! run after this step (LAMMPS's `timer->force_timeout()`): after `soft`
//! every later `run` is skipped, after `continue` (`post_run` restores the
//! timeout) they go on. The default is `soft` (the source's; the manual
//! says `hard`).

use super::{Fix, FixState};
use crate::args::{illegal, inumeric, numeric};
use crate::engine::atoms::Atoms;

#[derive(Clone, Debug, PartialEq)]
pub enum Attribute {
    /// `v_name`: an equal-style variable, by name.
    Variable(String),
    /// `tlimit`: wall-clock seconds since the run's loop started.
    Tlimit,
    /// `diskfree`: free megabytes on the file system holding the path.
    Diskfree(String),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    /// `|^`: one of the two is zero and the other is not.
    Xor,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OnHalt {
    Hard,
    Soft,
    Continue,
}

#[derive(Clone, Debug)]
pub struct Halt {
    pub id: String,
    pub every: i64,
    pub attribute: Attribute,
    pub op: Op,
    pub value: f64,
    pub on_halt: OnHalt,
    pub message: bool,
}

const ILLEGAL: &str = "fix halt";

impl Halt {
    /// LAMMPS's argument checks in its order, with its messages.
    /// `variable(name)` tells whether a variable exists (`Some`) and is
    /// equal-style (`Some(true)`).
    pub fn from_args(
        id: &str,
        args: &[&str],
        variable: impl Fn(&str) -> Option<bool>,
    ) -> Result<Self, String> {
        if args.len() < 4 {
            return Err(illegal(ILLEGAL));
        }
        let every = inumeric(args[0])?;
        if every <= 0 {
            return Err(illegal(ILLEGAL));
        }
        let attribute = match args[1] {
            "tlimit" => Attribute::Tlimit,
            "diskfree" => Attribute::Diskfree(".".into()),
            // No atom style here has bonds (LAMMPS would report 0).
            "bondmax" => {
                return Err(
                    "Fix halt attribute bondmax is not supported by lmpgran (atom style sphere has no bonds)"
                        .into(),
                )
            }
            w => {
                let name = variable_name(w).ok_or("Invalid fix halt attribute")?;
                check_variable(name, &variable)?;
                Attribute::Variable(name.to_string())
            }
        };
        let op = match args[2] {
            "<" => Op::Lt,
            "<=" => Op::Le,
            ">" => Op::Gt,
            ">=" => Op::Ge,
            "==" => Op::Eq,
            "!=" => Op::Ne,
            "|^" => Op::Xor,
            _ => return Err("Invalid fix halt operator".into()),
        };
        let value = numeric(args[3])?;
        let mut halt = Halt {
            id: id.to_string(),
            every,
            attribute,
            op,
            value,
            on_halt: OnHalt::Soft,
            message: true,
        };
        let mut rest = &args[4..];
        while let Some(&key) = rest.first() {
            let Some(&v) = rest.get(1) else {
                return Err(illegal(ILLEGAL));
            };
            match (key, v) {
                ("error", "hard") => halt.on_halt = OnHalt::Hard,
                ("error", "soft") => halt.on_halt = OnHalt::Soft,
                ("error", "continue") => halt.on_halt = OnHalt::Continue,
                ("message", "yes") => halt.message = true,
                ("message", "no") => halt.message = false,
                ("path", p) => {
                    // Quotes the input line left on are stripped too.
                    let quoted = p.len() >= 2
                        && (p.starts_with('"') || p.starts_with('\''))
                        && p.ends_with(&p[..1]);
                    let p = if quoted { &p[1..p.len() - 1] } else { p };
                    // LAMMPS keeps a path for any attribute; only diskfree reads it.
                    if let Attribute::Diskfree(path) = &mut halt.attribute {
                        *path = p.to_string();
                    }
                }
                _ => return Err(illegal(ILLEGAL)),
            }
            rest = &rest[2..];
        }
        Ok(halt)
    }

    /// The variable the condition reads, if it reads one.
    pub fn variable(&self) -> Option<&str> {
        match &self.attribute {
            Attribute::Variable(name) => Some(name),
            _ => None,
        }
    }

    /// `FixHalt::init`'s variable check, at every run (the variable may
    /// have been deleted or redefined since the fix was made).
    pub fn check_variable(&self, variable: impl Fn(&str) -> Option<bool>) -> Result<(), String> {
        match self.variable() {
            Some(name) => check_variable(name, &variable),
            None => Ok(()),
        }
    }

    /// The condition holds for `v`: the negations of `FixHalt::end_of_step`'s
    /// early returns, so a NaN compares as LAMMPS's does.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn met(&self, v: f64) -> bool {
        let c = self.value;
        match self.op {
            Op::Lt => !(v >= c),
            Op::Le => !(v > c),
            Op::Gt => !(v <= c),
            Op::Ge => !(v < c),
            Op::Eq => v == c,
            Op::Ne => v != c,
            Op::Xor => !((v == 0.0 && c == 0.0) || (v != 0.0 && c != 0.0)),
        }
    }

    /// LAMMPS's text, the value as its `{fmt}` writes a double.
    pub fn message(&self, step: i64, v: f64) -> String {
        format!(
            "Fix halt condition for fix-id {} met on step {step} with value {}",
            self.id,
            crate::cformat::fmt_shortest(v)
        )
    }

    /// The attribute on `step` when it is not a variable: `None` when
    /// the fix does not look this step (tlimit looks only on its projected
    /// steps). `seconds` is the time since the run's loop started.
    pub fn builtin_value(
        &self,
        step: i64,
        firststep: i64,
        seconds: f64,
        state: &mut FixState,
    ) -> Option<f64> {
        match &self.attribute {
            Attribute::Variable(_) => None,
            Attribute::Diskfree(path) => Some(diskfree(path)),
            Attribute::Tlimit => {
                let FixState::HaltClock { next, tratio } = state else {
                    return None;
                };
                if step != *next {
                    return None;
                }
                // `FixHalt::tlimit`: project when the limit will be reached,
                // first to half of it, then to all of it, and look again then.
                if seconds < self.value {
                    let elapsed = (step - firststep) as f64;
                    let last =
                        firststep.saturating_add((*tratio * self.value / seconds * elapsed) as i64);
                    *next = (last / self.every)
                        .saturating_mul(self.every)
                        .saturating_add(self.every);
                    if *next == step {
                        *next += self.every;
                    }
                    *tratio = 1.0;
                }
                Some(seconds)
            }
        }
    }
}

/// `ArgInfo(word, ArgInfo::VARIABLE)` as fix halt accepts it: `v_name`
/// (or `v2_name`), a name without an index.
fn variable_name(w: &str) -> Option<&str> {
    let b = w.as_bytes();
    let offset = if b.len() > 3 && b[1] == b'2' && b[2] == b'_' {
        3
    } else if b.len() > 2 && b[1] == b'_' {
        2
    } else {
        return None;
    };
    if b[0] != b'v' || w[offset..].contains('[') {
        return None;
    }
    Some(&w[offset..])
}

fn check_variable(name: &str, variable: &impl Fn(&str) -> Option<bool>) -> Result<(), String> {
    match variable(name) {
        None => Err("Could not find fix halt variable name".into()),
        Some(false) => Err("Fix halt variable is not equal-style variable".into()),
        Some(true) => Ok(()),
    }
}

/// `FixHalt::diskfree`: megabytes available to unprivileged users on the
/// file system holding `path` (`f_bavail * f_bsize`, as Linux's LAMMPS
/// takes it), -1 if it cannot be had.
#[cfg(all(target_os = "linux", target_pointer_width = "64"))]
pub fn diskfree(path: &str) -> f64 {
    use std::os::raw::{c_char, c_int};
    extern "C" {
        // `struct statvfs` on 64-bit Linux (glibc and musl) begins with
        // f_bsize, f_frsize, f_blocks, f_bfree, f_bavail, each 8 bytes, and
        // is 112 bytes long: the buffer below holds it.
        fn statvfs(path: *const c_char, buf: *mut u64) -> c_int;
    }
    let Ok(c) = std::ffi::CString::new(path) else {
        return -1.0;
    };
    let mut buf = [0u64; 32];
    // SAFETY: a NUL-terminated path and a buffer larger than the struct.
    if unsafe { statvfs(c.as_ptr(), buf.as_mut_ptr()) } != 0 {
        return -1.0;
    }
    buf[4].wrapping_mul(buf[0]) as f64 / 1048576.0
}

/// Elsewhere LAMMPS's own answer: not supported.
#[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
pub fn diskfree(_path: &str) -> f64 {
    -1.0
}

impl Fix for Halt {
    fn id(&self) -> &str {
        &self.id
    }
    fn style(&self) -> &'static str {
        "halt"
    }
    fn describe(&self) -> String {
        let attribute = match &self.attribute {
            Attribute::Variable(v) => format!("v_{v}"),
            Attribute::Tlimit => "tlimit".into(),
            Attribute::Diskfree(p) => format!("diskfree (path {p})"),
        };
        let op = match self.op {
            Op::Lt => "<",
            Op::Le => "<=",
            Op::Gt => ">",
            Op::Ge => ">=",
            Op::Eq => "==",
            Op::Ne => "!=",
            Op::Xor => "|^",
        };
        let then = match self.on_halt {
            OnHalt::Hard => "error",
            OnHalt::Soft => "end the run and skip later runs",
            OnHalt::Continue => "end the run",
        };
        format!(
            "every {} steps, if {attribute} {op} {}: {then}{}",
            self.every,
            crate::cformat::fmt_f64("%.17g", self.value),
            if self.message { "" } else { " (no message)" }
        )
    }
    fn init(&self, _atoms: &Atoms) -> Result<(), String> {
        match &self.attribute {
            Attribute::Diskfree(p) if diskfree(p) < 0.0 => {
                Err("Disk limit not supported by OS or illegal path".into())
            }
            _ => Ok(()),
        }
    }
    fn new_state(&self, _natoms: usize) -> FixState {
        match self.attribute {
            Attribute::Tlimit => FixState::HaltClock {
                next: 0,
                tratio: 0.5,
            },
            _ => FixState::None,
        }
    }
    /// `FixHalt::init` at each run: tlimit first looks at the first
    /// multiple of N after the run's first step.
    fn setup(&self, step: i64, state: &mut FixState) {
        if let FixState::HaltClock { next, tratio } = state {
            *next = (step / self.every) * self.every + self.every;
            *tratio = 0.5;
        }
    }
    fn end_of_step_every(&self) -> Option<i64> {
        Some(self.every)
    }
    fn halt(&self) -> Option<&Halt> {
        Some(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Variables `n` (equal) and `a` (atom).
    fn vars(name: &str) -> Option<bool> {
        match name {
            "n" => Some(true),
            "a" => Some(false),
            _ => None,
        }
    }

    fn parse(args: &str) -> Result<Halt, String> {
        let words: Vec<&str> = args.split_whitespace().collect();
        Halt::from_args("h", &words, vars)
    }

    #[test]
    fn values_and_defaults_as_lammps_reads_them() {
        let h = parse("100 v_n < 20").unwrap();
        assert_eq!(h.every, 100);
        assert_eq!(h.attribute, Attribute::Variable("n".into()));
        assert_eq!(h.op, Op::Lt);
        assert_eq!(h.value, 20.0);
        // The source's default, not the manual's (`hard`).
        assert_eq!(h.on_halt, OnHalt::Soft);
        assert!(h.message);
        let h = parse("5 tlimit >= 1e3 error hard message no").unwrap();
        assert_eq!(
            (h.attribute, h.op, h.value),
            (Attribute::Tlimit, Op::Ge, 1e3)
        );
        assert_eq!((h.on_halt, h.message), (OnHalt::Hard, false));
        let h = parse("1 diskfree <= 10 error continue path /tmp message yes").unwrap();
        assert_eq!(h.attribute, Attribute::Diskfree("/tmp".into()));
        assert_eq!((h.on_halt, h.message), (OnHalt::Continue, true));
        assert_eq!(
            parse("1 diskfree < 1").unwrap().attribute,
            Attribute::Diskfree(".".into())
        );
        let h =
            Halt::from_args("h", &["1", "diskfree", "<", "1", "path", "\"a b\""], vars).unwrap();
        assert_eq!(h.attribute, Attribute::Diskfree("a b".into()));
        // A path given before the attribute's own is only kept by diskfree.
        assert_eq!(
            parse("1 v_n != 0 path x").unwrap().attribute,
            Attribute::Variable("n".into())
        );
        assert_eq!(parse("1 v2_n == 0").unwrap().op, Op::Eq);
        for (w, op) in [
            ("<=", Op::Le),
            (">", Op::Gt),
            ("!=", Op::Ne),
            ("|^", Op::Xor),
        ] {
            assert_eq!(parse(&format!("1 v_n {w} 0")).unwrap().op, op);
        }
        // The later keyword wins.
        assert_eq!(
            parse("1 v_n < 0 error hard error soft").unwrap().on_halt,
            OnHalt::Soft
        );
    }

    #[test]
    fn lammps_errors() {
        let cases = [
            ("100 v_n <", "Illegal fix halt command"),
            ("0 v_n < 1", "Illegal fix halt command"),
            ("-1 v_n < 1", "Illegal fix halt command"),
            ("x v_n < 1", "Expected integer parameter instead of 'x' in input script or data file"),
            ("2.5 v_n < 1", "Expected integer parameter instead of '2.5' in input script or data file"),
            ("1 v_q < 1", "Could not find fix halt variable name"),
            ("1 v_a < 1", "Fix halt variable is not equal-style variable"),
            ("1 c_n < 1", "Invalid fix halt attribute"),
            ("1 v_n[1] < 1", "Invalid fix halt attribute"),
            ("1 v_ < 1", "Invalid fix halt attribute"),
            ("1 n < 1", "Invalid fix halt attribute"),
            ("1 v_n => 1", "Invalid fix halt operator"),
            ("1 v_n < abc", "Expected floating point parameter instead of 'abc' in input script or data file"),
            ("1 v_n < 1 error", "Illegal fix halt command"),
            ("1 v_n < 1 error medium", "Illegal fix halt command"),
            ("1 v_n < 1 message maybe", "Illegal fix halt command"),
            ("1 v_n < 1 message", "Illegal fix halt command"),
            ("1 v_n < 1 path", "Illegal fix halt command"),
            ("1 v_n < 1 foo bar", "Illegal fix halt command"),
            ("3 tlimit", "Illegal fix halt command"),
            (
                "1 bondmax > 1.5",
                "Fix halt attribute bondmax is not supported by lmpgran (atom style sphere has no bonds)",
            ),
        ];
        for (args, msg) in cases {
            assert_eq!(parse(args).unwrap_err(), msg, "{args}");
        }
    }

    #[test]
    fn operators_compare_as_lammps_does() {
        let h = |op: &str, c: f64| parse(&format!("1 v_n {op} {c}")).unwrap();
        assert!(h("<", 20.0).met(19.0) && !h("<", 20.0).met(20.0));
        assert!(h("<=", 20.0).met(20.0) && !h("<=", 20.0).met(20.5));
        assert!(h(">", 1.0).met(1.5) && !h(">", 1.0).met(1.0));
        assert!(h(">=", 1.0).met(1.0) && !h(">=", 1.0).met(0.5));
        assert!(h("==", 2.0).met(2.0) && !h("==", 2.0).met(2.5));
        assert!(h("!=", 2.0).met(2.5) && !h("!=", 2.0).met(2.0));
        assert!(h("|^", 0.0).met(3.0) && !h("|^", 0.0).met(0.0));
        assert!(h("|^", 1.0).met(0.0) && !h("|^", 1.0).met(-2.0));
        // A NaN fails every early return of the orderings; for |^ it is
        // not zero.
        for op in ["<", "<=", ">", ">=", "!="] {
            assert!(h(op, 1.0).met(f64::NAN), "{op}");
        }
        assert!(!h("==", 1.0).met(f64::NAN));
        assert!(h("|^", 0.0).met(f64::NAN) && !h("|^", 1.0).met(f64::NAN));
    }

    #[test]
    fn message_is_lammps_text() {
        let h = parse("100 v_n < 20").unwrap();
        assert_eq!(
            h.message(6, 6.0),
            "Fix halt condition for fix-id h met on step 6 with value 6"
        );
        assert_eq!(
            h.message(14, 1.0 / 3.0),
            "Fix halt condition for fix-id h met on step 14 with value 0.3333333333333333"
        );
    }

    #[test]
    fn tlimit_looks_at_projected_steps() {
        let h = parse("10 tlimit > 100").unwrap();
        let mut s = h.new_state(0);
        h.setup(25, &mut s);
        assert_eq!(
            s,
            FixState::HaltClock {
                next: 30,
                tratio: 0.5
            }
        );
        assert_eq!(h.builtin_value(20, 25, 1.0, &mut s), None);
        // 5 steps in 1 s: half of 100 s is 250 steps on, so step 275, then
        // the next multiple of 10 after it.
        assert_eq!(h.builtin_value(30, 25, 1.0, &mut s), Some(1.0));
        assert_eq!(
            s,
            FixState::HaltClock {
                next: 280,
                tratio: 1.0
            }
        );
        // Past the limit, the projection stays and the value is returned.
        assert_eq!(h.builtin_value(280, 25, 150.0, &mut s), Some(150.0));
        assert!(h.met(150.0));
        assert_eq!(
            s,
            FixState::HaltClock {
                next: 280,
                tratio: 1.0
            }
        );
        // A projection onto this very step looks one period later.
        let mut s = FixState::HaltClock {
            next: 10,
            tratio: 1.0,
        };
        assert_eq!(h.builtin_value(10, 0, 99.0, &mut s), Some(99.0));
        assert_eq!(
            s,
            FixState::HaltClock {
                next: 20,
                tratio: 1.0
            }
        );
    }

    #[test]
    fn diskfree_reads_the_file_system() {
        let h = parse("1 diskfree < 1").unwrap();
        let free = diskfree(".");
        assert!(free > 0.0, "{free}");
        assert_eq!(diskfree("/no/such/path/here"), -1.0);
        assert_eq!(
            Halt::from_args("h", &["1", "diskfree", "<", "1", "path", "/no/such"], vars)
                .unwrap()
                .init(&Atoms::default()),
            Err("Disk limit not supported by OS or illegal path".into())
        );
        assert_eq!(h.init(&Atoms::default()), Ok(()));
        // As coreutils' stat reads it (the free space may move a little between the two).
        if let Ok(out) = std::process::Command::new("stat")
            .args(["-f", "-c", "%a %s", "."])
            .output()
        {
            let text = String::from_utf8_lossy(&out.stdout);
            let w: Vec<f64> = text
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
            if let [avail, bsize] = w[..] {
                let theirs = avail * bsize / 1048576.0;
                assert!(
                    (free - theirs).abs() <= 0.01 * theirs + 64.0,
                    "{free} vs {theirs}"
                );
            }
        }
    }
}
