//! LAMMPS's variable formula language, evaluated as `Variable::evaluate()`
//! of LAMMPS 29Sep2021 scans it: left to right over the text, one operand
//! and operator stack per parenthesis level, each reduction done as soon as
//! precedence allows. Errors therefore come in LAMMPS's order (a `1/0`
//! before a later syntax error is a division by zero) and with its words.
//!
//! Precedence, lowest first: `|| |^`, `&&`, `== !=`, `< <= > >=`, `+ -`,
//! `* / %`, `^`, unary `-` and `!`. Every binary operator is
//! left-associative (`2^3^2` is 64) and unary minus binds tighter than `^`
//! (`-2^2` is 4). Equal-style formulas are evaluated as they are scanned;
//! atom-style formulas are scanned into a tree ([`Node`]), folded where no
//! per-atom value is involved (LAMMPS's `collapse_tree`), then evaluated per
//! atom, with that path's own quirks (`x^0` is an error there).

/// How deep parentheses, function arguments and unary operators may nest.
/// Each level costs about 1 kB of stack; thermo evaluates formulas on a
/// thread-pool worker's 2 MB stack. LAMMPS itself crashes far earlier, at
/// more than four pending operands on one level.
pub const MAX_DEPTH: usize = 2000;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    Done,
    Or,
    Xor,
    And,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Add,
    Sub,
    Mul,
    Div,
    Mod,
    Pow,
    Unary,
    Not,
}

fn prec(op: Op) -> u8 {
    match op {
        Op::Done => 0,
        Op::Or | Op::Xor => 1,
        Op::And => 2,
        Op::Eq | Op::Ne => 3,
        Op::Lt | Op::Le | Op::Gt | Op::Ge => 4,
        Op::Add | Op::Sub => 5,
        Op::Mul | Op::Div | Op::Mod => 6,
        Op::Pow => 7,
        Op::Unary | Op::Not => 8,
    }
}

/// Math functions of `math_function()`, with their argument counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fun {
    Sqrt,
    Exp,
    Ln,
    Log,
    Abs,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Random,
    Normal,
    Ceil,
    Floor,
    Round,
    Ramp,
    Stagger,
    Logfreq,
    Logfreq2,
    Logfreq3,
    Stride,
    Stride2,
    Vdisplace,
    Swiggle,
    Cwiggle,
}

impl Fun {
    fn of(name: &str) -> Option<(Fun, usize)> {
        use Fun::*;
        Some(match name {
            "sqrt" => (Sqrt, 1),
            "exp" => (Exp, 1),
            "ln" => (Ln, 1),
            "log" => (Log, 1),
            "abs" => (Abs, 1),
            "sin" => (Sin, 1),
            "cos" => (Cos, 1),
            "tan" => (Tan, 1),
            "asin" => (Asin, 1),
            "acos" => (Acos, 1),
            "atan" => (Atan, 1),
            "atan2" => (Atan2, 2),
            "random" => (Random, 3),
            "normal" => (Normal, 3),
            "ceil" => (Ceil, 1),
            "floor" => (Floor, 1),
            "round" => (Round, 1),
            "ramp" => (Ramp, 2),
            "stagger" => (Stagger, 2),
            "logfreq" => (Logfreq, 3),
            "logfreq2" => (Logfreq2, 3),
            "logfreq3" => (Logfreq3, 3),
            "stride" => (Stride, 3),
            "stride2" => (Stride2, 6),
            "vdisplace" => (Vdisplace, 2),
            "swiggle" => (Swiggle, 3),
            "cwiggle" => (Cwiggle, 3),
            _ => return None,
        })
    }
}

/// Per-atom quantities LAMMPS's formulas know (`is_atom_vector`).
pub const ATOM_VECTORS: [&str; 14] = [
    "id", "mass", "type", "mol", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "q",
];

/// An atom-style formula scanned into a tree.
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    Num(f64),
    /// An atom vector (one of [`ATOM_VECTORS`] the atoms have).
    Atom(String),
    Un(Op, Box<Node>),
    Bin(Op, Box<Node>, Box<Node>),
    Math(Fun, Vec<Node>),
    /// `gmask`/`rmask`/`grmask`: 1 for atoms in the group (always `all`)
    /// and, when named, inside the region.
    Mask(Option<String>),
}

/// The current run, as a formula sees `update` during one.
#[derive(Clone, Copy, Debug)]
pub struct RunClock {
    pub step: i64,
    pub begin: i64,
    pub end: i64,
    pub dt: f64,
}

/// What a `v_name` reference finds.
pub enum VarKind {
    Missing,
    Internal(f64),
    Atom(String),
    /// Any style read through `retrieve()`.
    Text,
}

/// What a formula can ask of the world outside it.
pub trait Context {
    fn box_exists(&self) -> bool;
    /// A thermo keyword's value; `Ok(None)` if there is no such keyword.
    /// Its errors are LAMMPS's `error->all` texts (no variable prefix).
    fn thermo(&self, word: &str) -> Result<Option<f64>, String>;
    fn natoms(&self) -> usize;
    /// Atom vector `word` (one of [`ATOM_VECTORS`] but `mol`/`q`) of atom `i`.
    fn atom_value(&self, word: &str, i: usize) -> f64;
    /// The index of the atom with ID `id`, and the largest ID.
    fn atom_index(&self, id: i64) -> Option<usize>;
    fn max_tag(&self) -> i64;
    /// Is atom `i` inside region `name`?
    fn in_region(&self, name: &str, i: usize) -> bool;
    fn region_exists(&self, name: &str) -> bool;
    fn var_kind(&self, name: &str) -> VarKind;
    /// `Variable::retrieve(name)` (an equal-style one is evaluated).
    fn retrieve(&self, name: &str) -> Result<Option<String>, String>;
    /// Is this variable being evaluated (LAMMPS's `eval_in_progress`)?
    fn in_progress(&self, name: &str) -> bool;
    /// The per-atom values of atom-style variable `name` (for `v_name[i]`).
    fn atom_values(&self, name: &str) -> Result<Vec<f64>, String>;
    /// Group functions (`count` ... `omega`) on their argument texts;
    /// None if `name` is none. Errors are unprefixed.
    fn group(&self, name: &str, args: &[String]) -> Option<Result<f64, String>>;
    /// `is_active`, `is_defined`, `is_available` (`func` without `is_`);
    /// errors are unprefixed.
    fn info(&self, func: &str, category: &str, what: &str) -> Result<bool, String>;
    /// The style of the fix with this ID.
    fn fix_style(&self, id: &str) -> Option<&'static str>;
    /// `next(name)` of a file-style variable: its current value, then the
    /// next line is read. Err with an unprefixed text.
    fn next(&self, name: &str) -> Result<f64, String>;
    fn step(&self) -> i64;
    /// Some while a run is going on (LAMMPS's `update->whichflag` != 0).
    fn run(&self) -> Option<RunClock>;
    /// The next number of `randomequal` (made with `seed` on first use);
    /// uniform in [0,1) or, for `gaussian`, a normal deviate.
    fn random_equal(&self, seed: f64, gaussian: bool) -> Result<f64, String>;
    /// The same for the per-atom generator `randomatom`.
    fn random_atom(&self, seed: f64, gaussian: bool) -> Result<f64, String>;
    /// Make `randomatom` with `seed` if it is not made yet.
    fn seed_atom(&self, seed: f64) -> Result<(), String>;
}

/// `print_var_error`: the variable being evaluated names the error.
fn named(ivar: Option<&str>, msg: &str) -> String {
    match ivar {
        Some(n) => format!("Variable {n}: {msg}"),
        None => msg.to_string(),
    }
}

const SYNTAX: &str = "Invalid syntax in variable formula";
const BAD_MATH: &str = "Invalid math function in variable formula";

/// C's `isspace` in the C locale.
fn is_space(c: u8) -> bool {
    matches!(c, b' ' | b'\t' | b'\n' | b'\x0b' | b'\x0c' | b'\r')
}

/// `utils::trim`: leading and trailing white space off.
fn trim(s: &str) -> &str {
    s.trim_matches(|c: char| c.is_ascii() && is_space(c as u8))
}

/// `parse_args`: the text between a function's parentheses cut at commas
/// outside parentheses, each piece trimmed; `f()` has one empty argument.
fn parse_args(contents: &str) -> Result<Vec<String>, String> {
    let mut args = Vec::new();
    let mut level = 0i32;
    let mut start = 0;
    for (k, c) in contents.bytes().enumerate() {
        match c {
            b'(' => level += 1,
            b')' => level -= 1,
            b',' if level == 0 => {
                args.push(trim(&contents[start..k]).to_string());
                start = k + 1;
                if args.len() == 6 {
                    return Err("Too many args in variable function".into());
                }
            }
            _ => {}
        }
    }
    args.push(trim(&contents[start..]).to_string());
    Ok(args)
}

/// LAMMPS's MYROUND: halves up (-2.5 gives -2), not C's round().
fn myround(a: f64) -> f64 {
    if a - a.floor() >= 0.5 {
        a.ceil()
    } else {
        a.floor()
    }
}

/// LAMMPS's range check of asin/acos: false for NaN (which goes through).
#[allow(clippy::manual_range_contains)]
fn outside_unit(a: f64) -> bool {
    a < -1.0 || a > 1.0
}

fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// LAMMPS 29Sep2021's `constants` table.
pub fn constant(w: &str) -> Option<f64> {
    Some(match w {
        "PI" => std::f64::consts::PI,
        // `lmp->num_ver` of 29 Sep 2021.
        "version" => 20210929.0,
        "yes" | "on" | "true" => 1.0,
        "no" | "off" | "false" => 0.0,
        _ => return None,
    })
}

/// LAMMPS's MAXBIGINT: "never" for `stride` and `stride2`.
const MAXBIGINT: i64 = i64::MAX;

/// The scanner and evaluator. `depth` bounds the nesting.
pub struct Evaluator<'a> {
    pub ctx: &'a dyn Context,
    depth: usize,
}

/// An operand on the stack: a value (equal style, or a folded tree) or a tree.
type Operand = Node;

impl<'a> Evaluator<'a> {
    pub fn new(ctx: &'a dyn Context) -> Self {
        Self { ctx, depth: 0 }
    }

    fn deeper(&mut self, ivar: Option<&str>) -> Result<(), String> {
        self.depth += 1;
        // The formula itself is the first level.
        if self.depth > MAX_DEPTH + 1 {
            return Err(named(
                ivar,
                &format!("Variable formula nested more than {MAX_DEPTH} levels deep"),
            ));
        }
        Ok(())
    }

    /// Evaluate an equal-style formula (`tree` false) or scan an atom-style
    /// one into a tree (`tree` true). `ivar` names the variable evaluated.
    pub fn evaluate(&mut self, s: &str, tree: bool, ivar: Option<&str>) -> Result<Node, String> {
        self.deeper(ivar)?;
        let r = self.scan(s, tree, ivar);
        self.depth -= 1;
        r
    }

    pub fn equal(&mut self, s: &str, ivar: Option<&str>) -> Result<f64, String> {
        match self.evaluate(s, false, ivar)? {
            Node::Num(v) => Ok(v),
            _ => Err(named(ivar, SYNTAX)),
        }
    }

    #[inline(never)]
    fn scan(&mut self, s: &str, tree: bool, ivar: Option<&str>) -> Result<Node, String> {
        let b = s.as_bytes();
        let at = |i: usize| b.get(i).copied().unwrap_or(0);
        let syntax = || Err(named(ivar, SYNTAX));
        let mut args: Vec<Operand> = Vec::new();
        let mut ops: Vec<Op> = Vec::new();
        let mut expect_arg = true;
        let mut i = 0;
        loop {
            let c = at(i);
            if is_space(c) {
                i += 1;
            } else if c == b'(' {
                if !expect_arg {
                    return syntax();
                }
                expect_arg = false;
                let (contents, stop) = matching_paren(s, i).ok_or_else(|| named(ivar, SYNTAX))?;
                i = stop + 1;
                let v = self.evaluate(contents, tree, ivar)?;
                args.push(v);
            } else if c.is_ascii_digit() || c == b'.' {
                if !expect_arg {
                    return syntax();
                }
                expect_arg = false;
                let start = i;
                while at(i).is_ascii_digit() || at(i) == b'.' {
                    i += 1;
                }
                if matches!(at(i), b'e' | b'E') {
                    i += 1;
                    if matches!(at(i), b'+' | b'-') {
                        i += 1;
                    }
                    while at(i).is_ascii_digit() {
                        i += 1;
                    }
                }
                args.push(Node::Num(super::variable::c_atof(&s[start..i])));
            } else if c.is_ascii_alphabetic() {
                if !expect_arg {
                    return syntax();
                }
                expect_arg = false;
                let start = i;
                while at(i).is_ascii_alphanumeric() || at(i) == b'_' {
                    i += 1;
                }
                let word = &s[start..i];
                let v = self.word(s, word, &mut i, tree, ivar)?;
                args.push(v);
            } else if c == 0 || b"+-*/^<>=!&|%".contains(&c) {
                let op = match c {
                    b'+' => Op::Add,
                    b'-' => Op::Sub,
                    b'*' => Op::Mul,
                    b'/' => Op::Div,
                    b'%' => Op::Mod,
                    b'^' => Op::Pow,
                    b'=' => {
                        if at(i + 1) != b'=' {
                            return syntax();
                        }
                        i += 1;
                        Op::Eq
                    }
                    b'!' => {
                        if at(i + 1) == b'=' {
                            i += 1;
                            Op::Ne
                        } else {
                            Op::Not
                        }
                    }
                    b'<' => {
                        if at(i + 1) == b'=' {
                            i += 1;
                            Op::Le
                        } else {
                            Op::Lt
                        }
                    }
                    b'>' => {
                        if at(i + 1) == b'=' {
                            i += 1;
                            Op::Ge
                        } else {
                            Op::Gt
                        }
                    }
                    b'&' => {
                        if at(i + 1) != b'&' {
                            return syntax();
                        }
                        i += 1;
                        Op::And
                    }
                    b'|' => {
                        let op = match at(i + 1) {
                            b'|' => Op::Or,
                            b'^' => Op::Xor,
                            _ => return syntax(),
                        };
                        i += 1;
                        op
                    }
                    _ => Op::Done,
                };
                i += 1;
                if expect_arg && (op == Op::Sub || op == Op::Not) {
                    // Unary operators nest like parentheses.
                    self.deeper(ivar)?;
                    ops.push(if op == Op::Sub { Op::Unary } else { Op::Not });
                    continue;
                }
                if expect_arg {
                    return syntax();
                }
                expect_arg = true;
                while let Some(&top) = ops.last() {
                    if prec(top) < prec(op) {
                        break;
                    }
                    ops.pop();
                    let v2 = args.pop().ok_or_else(|| named(ivar, SYNTAX))?;
                    let r = if matches!(top, Op::Unary | Op::Not) {
                        self.depth -= 1;
                        self.reduce_un(top, v2, tree)
                    } else {
                        let v1 = args.pop().ok_or_else(|| named(ivar, SYNTAX))?;
                        self.reduce_bin(top, v1, v2, tree, ivar)?
                    };
                    args.push(r);
                }
                if op == Op::Done {
                    break;
                }
                ops.push(op);
            } else {
                return syntax();
            }
        }
        if !ops.is_empty() || args.len() != 1 {
            return syntax();
        }
        Ok(args.pop().expect("one operand"))
    }

    fn reduce_un(&mut self, op: Op, v: Node, tree: bool) -> Node {
        let _ = tree;
        match v {
            Node::Num(x) => Node::Num(if op == Op::Unary { -x } else { truth(x == 0.0) }),
            other => Node::Un(op, Box::new(other)),
        }
    }

    /// One binary reduction. In equal style both sides are numbers and the
    /// operation is done now with `evaluate()`'s checks; in a tree it is
    /// kept for `collapse_tree`.
    fn reduce_bin(
        &mut self,
        op: Op,
        a: Node,
        b: Node,
        tree: bool,
        ivar: Option<&str>,
    ) -> Result<Node, String> {
        if tree {
            return Ok(Node::Bin(op, Box::new(a), Box::new(b)));
        }
        let (Node::Num(x), Node::Num(y)) = (&a, &b) else {
            return Err(named(ivar, SYNTAX));
        };
        let (x, y) = (*x, *y);
        Ok(Node::Num(match op {
            Op::Add => x + y,
            Op::Sub => x - y,
            Op::Mul => x * y,
            Op::Div => {
                if y == 0.0 {
                    return Err(named(ivar, "Divide by 0 in variable formula"));
                }
                x / y
            }
            Op::Mod => {
                if y == 0.0 {
                    return Err(named(ivar, "Modulo 0 in variable formula"));
                }
                x % y
            }
            Op::Pow => {
                if y == 0.0 {
                    1.0
                } else if x == 0.0 && y < 0.0 {
                    return Err(named(ivar, "Invalid power expression in variable formula"));
                } else {
                    x.powf(y)
                }
            }
            _ => compare(op, x, y),
        }))
    }

    /// A word and what follows it: compute, fix, variable, function, atom
    /// value, atom vector, constant or thermo keyword, in LAMMPS's order.
    #[inline(never)]
    fn word(
        &mut self,
        s: &str,
        word: &str,
        i: &mut usize,
        tree: bool,
        ivar: Option<&str>,
    ) -> Result<Node, String> {
        let ctx = self.ctx;
        let before_box = || named(ivar, "Variable evaluation before simulation box is defined");
        let next = s.as_bytes().get(*i).copied().unwrap_or(0);
        if word.starts_with("c_") || word.starts_with("C_") {
            if !ctx.box_exists() {
                return Err(before_box());
            }
            let id = &word[2..];
            // LAMMPS makes these three with every thermo output.
            if matches!(id, "thermo_temp" | "thermo_press" | "thermo_pe") {
                return Err(format!(
                    "Compute {id} in a variable formula is not supported by lmpgran"
                ));
            }
            return Err(named(
                ivar,
                &format!("Invalid compute ID '{id}' in variable formula"),
            ));
        }
        if let Some(id) = word.strip_prefix("f_") {
            if !ctx.box_exists() {
                return Err(before_box());
            }
            match ctx.fix_style(id) {
                // Fixes with no global or per-atom output.
                Some("nve/sphere" | "viscous" | "halt") => {
                    return Err(named(ivar, "Mismatched fix in variable formula"))
                }
                Some(_) => {
                    return Err(format!(
                        "Fix {id} in a variable formula is not supported by lmpgran"
                    ))
                }
                None => {}
            }
            return Err(named(
                ivar,
                &format!("Invalid fix ID '{id}' in variable formula"),
            ));
        }
        if let Some(name) = word.strip_prefix("v_") {
            return self.variable(s, name, word, i, tree);
        }
        if next == b'(' {
            let (contents, stop) = matching_paren(s, *i).ok_or_else(|| named(ivar, SYNTAX))?;
            *i = stop + 1;
            if let Some((fun, n)) = Fun::of(word) {
                return self.math(fun, n, contents, tree, ivar);
            }
            const GROUP: [&str; 13] = [
                "count", "mass", "charge", "xcm", "vcm", "fcm", "bound", "gyration", "ke",
                "angmom", "torque", "inertia", "omega",
            ];
            if GROUP.contains(&word) {
                let args = parse_args(contents)?;
                if word == "charge" {
                    if args[0] != "all" {
                        return Err(named(
                            ivar,
                            &format!("Group ID '{}' in variable formula does not exist", args[0]),
                        ));
                    }
                    return Err(
                        "Group function charge() needs charges, which atom style sphere has not"
                            .into(),
                    );
                }
                let r = ctx.group(word, &args).expect("a group function");
                return r.map(Node::Num).map_err(|m| named(ivar, &m));
            }
            if let Some(r) = self.special(word, contents, tree, ivar) {
                return r;
            }
            return Err(named(
                ivar,
                &format!("Invalid math/group/special function '{word}()'in variable formula"),
            ));
        }
        if next == b'[' {
            if !ctx.box_exists() {
                return Err(before_box());
            }
            let id = self.int_between_brackets(s, i, ivar)?;
            return self.peratom(word, id, None);
        }
        if ATOM_VECTORS.contains(&word) {
            if !ctx.box_exists() {
                return Err(before_box());
            }
            if !tree {
                return Err("Atom vector in equal-style variable formula".into());
            }
            if matches!(word, "mol" | "q") {
                return Err("Variable uses atom property that isn't allocated".into());
            }
            return Ok(Node::Atom(word.to_string()));
        }
        if let Some(c) = constant(word) {
            return Ok(Node::Num(c));
        }
        if !ctx.box_exists() {
            return Err(before_box());
        }
        match ctx.thermo(word)? {
            Some(v) => Ok(Node::Num(v)),
            None => Err(named(
                ivar,
                &format!("Invalid thermo keyword '{word}' in variable formula"),
            )),
        }
    }

    /// `v_name` and `v_name[i]`. Errors are named after the variable
    /// referred to, as LAMMPS's shadowed `ivar` has it.
    fn variable(
        &mut self,
        s: &str,
        name: &str,
        word: &str,
        i: &mut usize,
        tree: bool,
    ) -> Result<Node, String> {
        let ctx = self.ctx;
        let kind = ctx.var_kind(name);
        if let VarKind::Missing = kind {
            return Err(format!(
                "Invalid variable reference {word} in variable formula"
            ));
        }
        let me = Some(name);
        if ctx.in_progress(name) {
            return Err(named(me, "has a circular dependency"));
        }
        let index = if s.as_bytes().get(*i) == Some(&b'[') {
            Some(self.int_between_brackets(s, i, me)?)
        } else {
            None
        };
        match (kind, index) {
            (VarKind::Internal(v), None) => Ok(Node::Num(v)),
            (VarKind::Text, None) => match ctx.retrieve(name)? {
                Some(t) => Ok(Node::Num(super::variable::c_atof(&t))),
                None => Err(named(me, "Invalid variable evaluation in variable formula")),
            },
            (VarKind::Atom(f), None) => {
                if !tree {
                    return Err(named(
                        me,
                        "Atom-style variable in equal-style variable formula",
                    ));
                }
                self.evaluate(&f, true, me)
            }
            (VarKind::Atom(_), Some(id)) => {
                let values = ctx.atom_values(name)?;
                self.peratom("", id, Some(&values))
            }
            _ => Err(named(me, "Mismatched variable in variable formula")),
        }
    }

    /// `int_between_brackets` (with `v_name` allowed): `[` at `*i`; on
    /// return `*i` is past the `]`.
    fn int_between_brackets(
        &mut self,
        s: &str,
        i: &mut usize,
        _ivar: Option<&str>,
    ) -> Result<i64, String> {
        let b = s.as_bytes();
        let start = *i + 1;
        let mut p = start;
        let var = s[start..].starts_with("v_");
        while p < b.len() && b[p] != b']' {
            let ok = if var {
                b[p].is_ascii_alphanumeric() || b[p] == b'_'
            } else {
                b[p].is_ascii_digit()
            };
            if !ok {
                return Err(if var {
                    "Variable name between brackets must be alphanumeric or underscore characters"
                } else {
                    "Non digit character between brackets in variable"
                }
                .into());
            }
            p += 1;
        }
        if p >= b.len() {
            return Err("Mismatched brackets in variable".into());
        }
        if p == start {
            return Err("Empty brackets in variable".into());
        }
        let text = &s[start..p];
        let index = if var {
            let id = &text[2..];
            if let VarKind::Missing = self.ctx.var_kind(id) {
                return Err("Invalid variable name in variable formula".into());
            }
            match self.ctx.retrieve(id)? {
                Some(t) => super::variable::c_atof(&t) as i64,
                None => return Err("Invalid variable evaluation in variable formula".into()),
            }
        } else {
            // ATOTAGINT: strtoll, saturating.
            text.parse::<i64>().unwrap_or(i64::MAX)
        };
        if index == 0 {
            return Err("Index between variable brackets must be positive".into());
        }
        *i = p + 1;
        Ok(index)
    }

    /// `peratom2global`: one atom's value by its ID (0 if it does not exist).
    fn peratom(&self, word: &str, id: i64, values: Option<&[f64]>) -> Result<Node, String> {
        let ctx = self.ctx;
        if id > ctx.max_tag() {
            return Err("Variable atom ID is too large".into());
        }
        let Some(k) = ctx.atom_index(id) else {
            return Ok(Node::Num(0.0));
        };
        if let Some(v) = values {
            return Ok(Node::Num(v.get(k).copied().unwrap_or(0.0)));
        }
        match word {
            "mol" | "q" => Err("Variable uses atom property that isn't allocated".into()),
            w if ATOM_VECTORS.contains(&w) => Ok(Node::Num(ctx.atom_value(w, k))),
            _ => Err("Invalid atom vector in variable formula".into()),
        }
    }

    /// `math_function()`: arguments evaluated first, then counted.
    #[inline(never)]
    fn math(
        &mut self,
        fun: Fun,
        n: usize,
        contents: &str,
        tree: bool,
        ivar: Option<&str>,
    ) -> Result<Node, String> {
        let args = parse_args(contents)?;
        let mut v = Vec::with_capacity(args.len());
        for a in &args {
            v.push(self.evaluate(a, tree, ivar)?);
        }
        let bad = || Err(named(ivar, BAD_MATH));
        if args.len() != n {
            return bad();
        }
        let run = self.ctx.run();
        if matches!(
            fun,
            Fun::Ramp | Fun::Vdisplace | Fun::Swiggle | Fun::Cwiggle
        ) && run.is_none()
        {
            let name = format!("{fun:?}").to_ascii_lowercase();
            return Err(named(
                ivar,
                &format!("Cannot use {name} in variable formula between runs"),
            ));
        }
        if tree {
            // LAMMPS's tree stores swiggle as cwiggle.
            let fun = if fun == Fun::Swiggle {
                Fun::Cwiggle
            } else {
                fun
            };
            return Ok(Node::Math(fun, v));
        }
        let x: Vec<f64> = v
            .iter()
            .map(|e| match e {
                Node::Num(x) => *x,
                _ => f64::NAN,
            })
            .collect();
        let one = |m: &str| Err(m.to_string());
        let (a, b) = (x[0], x.get(1).copied().unwrap_or(0.0));
        let step = self.ctx.step();
        Ok(Node::Num(match fun {
            Fun::Sqrt => {
                if a < 0.0 {
                    return Err(named(ivar, "Sqrt of negative value in variable formula"));
                }
                a.sqrt()
            }
            Fun::Ln | Fun::Log => {
                if a <= 0.0 {
                    return Err(named(
                        ivar,
                        "Log of zero/negative value in variable formula",
                    ));
                }
                if fun == Fun::Ln {
                    a.ln()
                } else {
                    a.log10()
                }
            }
            Fun::Asin | Fun::Acos => {
                if outside_unit(a) {
                    let w = if fun == Fun::Asin { "Arcsin" } else { "Arccos" };
                    return Err(named(
                        ivar,
                        &format!("{w} of invalid value in variable formula"),
                    ));
                }
                if fun == Fun::Asin {
                    a.asin()
                } else {
                    a.acos()
                }
            }
            Fun::Random | Fun::Normal => {
                let gaussian = fun == Fun::Normal;
                if gaussian && b < 0.0 {
                    return bad();
                }
                let r = self.ctx.random_equal(x[2], gaussian).map_err(|m| {
                    if m == BAD_MATH {
                        named(ivar, &m)
                    } else {
                        m
                    }
                })?;
                if gaussian {
                    a + b * r
                } else {
                    r * (b - a) + a
                }
            }
            Fun::Ramp | Fun::Vdisplace | Fun::Swiggle | Fun::Cwiggle => {
                let r = run.expect("checked above");
                if matches!(fun, Fun::Swiggle | Fun::Cwiggle) && x[2] == 0.0 {
                    return bad();
                }
                timed(fun, &x, r)
            }
            Fun::Stride | Fun::Stride2 => match step_function(fun, &x, step, false) {
                Some(v) => v,
                None => return one(BAD_MATH),
            },
            Fun::Logfreq3 => {
                let r = step_function(fun, &x, step, false);
                let Some(v) = r else { return bad() };
                if step > x[2] as i64 {
                    return one("Calls to variable exceeded limit");
                }
                v
            }
            Fun::Stagger | Fun::Logfreq | Fun::Logfreq2 => {
                match step_function(fun, &x, step, false) {
                    Some(v) => v,
                    None => return bad(),
                }
            }
            _ => simple(fun, a, b),
        }))
    }

    /// `special_function()`: the vector reductions (none apply without
    /// global vectors), the masks, `next`, and the `Info` queries.
    #[inline(never)]
    fn special(
        &mut self,
        word: &str,
        contents: &str,
        tree: bool,
        ivar: Option<&str>,
    ) -> Option<Result<Node, String>> {
        const NAMES: [&str; 14] = [
            "sum",
            "min",
            "max",
            "ave",
            "trap",
            "slope",
            "gmask",
            "rmask",
            "grmask",
            "next",
            "is_active",
            "is_defined",
            "is_available",
            "is_file",
        ];
        if !NAMES.contains(&word) {
            return None;
        }
        Some(self.special_on(word, contents, tree, ivar))
    }

    fn special_on(
        &mut self,
        word: &str,
        contents: &str,
        tree: bool,
        ivar: Option<&str>,
    ) -> Result<Node, String> {
        let args = parse_args(contents)?;
        let n = args.len();
        let bad = || Err(named(ivar, "Invalid special function in variable formula"));
        let ctx = self.ctx;
        match word {
            "sum" | "min" | "max" | "ave" | "trap" | "slope" => {
                if n != 1 {
                    return bad();
                }
                // From here LAMMPS's `ivar` is shadowed: no variable names
                // these errors (but the vector variable looked up).
                let a = &args[0];
                let plain = "Invalid special function in variable formula";
                let bracket = |s: &str, i: &mut usize| -> Result<(), String> {
                    let b = s.as_bytes();
                    let start = *i + 1;
                    let mut p = start;
                    while p < b.len() && b[p] != b']' {
                        if !b[p].is_ascii_digit() {
                            return Err("Non digit character between brackets in variable".into());
                        }
                        p += 1;
                    }
                    if p >= b.len() {
                        return Err("Mismatched brackets in variable".into());
                    }
                    if p == start {
                        return Err("Empty brackets in variable".into());
                    }
                    if s[start..p].parse::<i64>().unwrap_or(i64::MAX) == 0 {
                        return Err("Index between variable brackets must be positive".into());
                    }
                    *i = p + 1;
                    Ok(())
                };
                let cut = if a.is_char_boundary(2) { 2 } else { 0 };
                let (prefix, rest) = a.split_at(cut.min(a.len()));
                let (id, index) = match rest.find('[') {
                    Some(k) => {
                        let mut i = k;
                        bracket(rest, &mut i)?;
                        (&rest[..k], true)
                    }
                    None => (rest, false),
                };
                match prefix {
                    "c_" if matches!(id, "thermo_temp" | "thermo_press" | "thermo_pe") => Err(
                        format!("Compute {id} in a variable formula is not supported by lmpgran"),
                    ),
                    "c_" => Err(format!("Invalid compute ID '{id}' in variable formula")),
                    "f_" => match ctx.fix_style(id) {
                        Some("nve/sphere" | "viscous" | "halt") => {
                            Err("Mismatched fix in variable formula".into())
                        }
                        Some(_) => Err(format!(
                            "Fix {id} in a variable formula is not supported by lmpgran"
                        )),
                        None => Err(format!("Invalid fix ID '{id}' in variable formula")),
                    },
                    "v_" => {
                        if index {
                            return Err(plain.into());
                        }
                        if let VarKind::Missing = ctx.var_kind(id) {
                            return Err(plain.into());
                        }
                        Err(named(
                            Some(id),
                            "Mis-matched special function variable in variable formula",
                        ))
                    }
                    _ => Err(plain.into()),
                }
            }
            "gmask" | "rmask" | "grmask" => {
                if !tree {
                    let w = format!("{}{}", word[..1].to_ascii_uppercase(), &word[1..]);
                    return Err(named(
                        ivar,
                        &format!("{w} function in equal-style variable formula"),
                    ));
                }
                let want = if word == "grmask" { 2 } else { 1 };
                if n != want {
                    return bad();
                }
                if word != "rmask" && args[0] != "all" {
                    return Err(named(ivar, "Group ID in variable formula does not exist"));
                }
                let region = match word {
                    "gmask" => return Ok(Node::Mask(None)),
                    "rmask" => &args[0],
                    _ => &args[1],
                };
                if !ctx.region_exists(region) {
                    return Err(named(
                        ivar,
                        &format!("Region ID '{region}' in variable formula does not exist"),
                    ));
                }
                Ok(Node::Mask(Some(region.clone())))
            }
            "next" => {
                if n != 1 {
                    return bad();
                }
                if let VarKind::Missing = ctx.var_kind(&args[0]) {
                    return Err(format!(
                        "Variable ID '{}' in variable formula does not exist",
                        args[0]
                    ));
                }
                ctx.next(&args[0])
                    .map(Node::Num)
                    .map_err(|m| named(Some(&args[0]), &m))
            }
            "is_file" => {
                if n != 1 {
                    return Err(named(
                        ivar,
                        "Invalid is_file() function in variable formula",
                    ));
                }
                Ok(Node::Num(truth(std::fs::File::open(&args[0]).is_ok())))
            }
            _ => {
                if n != 2 {
                    return Err(named(
                        ivar,
                        &format!("Invalid {word}() function in variable formula"),
                    ));
                }
                let cat = word.trim_start_matches("is_");
                Ok(Node::Num(truth(ctx.info(cat, &args[0], &args[1])?)))
            }
        }
    }
}

/// The text between the `(` at `open` and its matching `)`, and where that
/// `)` is (`find_matching_paren`).
fn matching_paren(s: &str, open: usize) -> Option<(&str, usize)> {
    let b = s.as_bytes();
    let mut level = 0;
    let mut i = open;
    loop {
        i += 1;
        match b.get(i)? {
            b'(' => level += 1,
            b')' if level > 0 => level -= 1,
            b')' => return Some((&s[open + 1..i], i)),
            0 => return None,
            _ => {}
        }
    }
}

fn compare(op: Op, x: f64, y: f64) -> f64 {
    match op {
        Op::Eq => truth(x == y),
        Op::Ne => truth(x != y),
        Op::Lt => truth(x < y),
        Op::Le => truth(x <= y),
        Op::Gt => truth(x > y),
        Op::Ge => truth(x >= y),
        Op::And => truth(x != 0.0 && y != 0.0),
        Op::Or => truth(x != 0.0 || y != 0.0),
        Op::Xor => truth((x == 0.0) != (y == 0.0)),
        _ => f64::NAN,
    }
}

/// The one-argument functions without checks (and atan2).
fn simple(fun: Fun, a: f64, b: f64) -> f64 {
    match fun {
        Fun::Exp => a.exp(),
        Fun::Abs => a.abs(),
        Fun::Sin => a.sin(),
        Fun::Cos => a.cos(),
        Fun::Tan => a.tan(),
        Fun::Atan => a.atan(),
        Fun::Atan2 => a.atan2(b),
        Fun::Ceil => a.ceil(),
        Fun::Floor => a.floor(),
        Fun::Round => myround(a),
        Fun::Sqrt => a.sqrt(),
        Fun::Ln => a.ln(),
        Fun::Log => a.log10(),
        Fun::Asin => a.asin(),
        Fun::Acos => a.acos(),
        _ => f64::NAN,
    }
}

/// `ramp`, `vdisplace`, `swiggle`, `cwiggle` at the run's current step.
fn timed(fun: Fun, x: &[f64], r: RunClock) -> f64 {
    let delta = (r.step - r.begin) as f64;
    match fun {
        Fun::Ramp => {
            let mut d = delta;
            if d != 0.0 {
                d /= (r.end - r.begin) as f64;
            }
            x[0] + d * (x[1] - x[0])
        }
        Fun::Vdisplace => x[0] + x[1] * delta * r.dt,
        Fun::Swiggle => {
            let omega = 2.0 * std::f64::consts::PI / x[2];
            x[0] + x[1] * (omega * delta * r.dt).sin()
        }
        _ => {
            let omega = 2.0 * std::f64::consts::PI / x[2];
            x[0] + x[1] * (1.0 - (omega * delta * r.dt).cos())
        }
    }
}

/// `stagger logfreq logfreq2 logfreq3 stride stride2` on the integer
/// (truncated) arguments at timestep `t` (`tree`: as an atom-style tree
/// computes it); None where LAMMPS finds the
/// arguments invalid.
#[inline(never)]
fn step_function(fun: Fun, v: &[f64], t: i64, tree: bool) -> Option<f64> {
    let i: Vec<i64> = v.iter().map(|&x| x as i64).collect();
    Some(match fun {
        Fun::Stagger => {
            let (a, b) = (i[0], i[1]);
            if a <= 0 || b <= 0 || a <= b {
                return None;
            }
            let lower = t / a * a;
            (if t - lower < b { lower + b } else { lower + a }) as f64
        }
        Fun::Logfreq => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a <= 0 || b <= 0 || c <= 0 || b >= c {
                return None;
            }
            if t < a {
                a as f64
            } else {
                let mut lower = a;
                while t >= c.saturating_mul(lower) {
                    lower = lower.saturating_mul(c);
                }
                let multiple = t / lower;
                (if multiple < b {
                    (multiple + 1) * lower
                } else {
                    lower.saturating_mul(c)
                }) as f64
            }
        }
        Fun::Logfreq2 => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a <= 0 || b <= 0 || c <= 0 {
                return None;
            }
            let mut value = a as f64;
            if t >= a {
                let mut delta = a as f64 * (c as f64 - 1.0) / b as f64;
                // With a ratio of 1 LAMMPS loops forever here.
                if delta <= 0.0 {
                    return None;
                }
                let mut count = 0i64;
                while t as f64 >= value {
                    value += delta;
                    count += 1;
                    if count % b == 0 {
                        delta *= c as f64;
                    }
                }
            }
            value.ceil()
        }
        Fun::Logfreq3 => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a <= 0 || b <= 1 || c <= 0 || c - a + 1 < b {
                return None;
            }
            let mut value = a as f64;
            if t >= a {
                let mut logsp = a as f64;
                let factor = (c as f64 / a as f64).powf(1.0 / (b - 1) as f64);
                let mut linsp = a;
                while t as f64 >= value {
                    logsp *= factor;
                    linsp += 1;
                    value = if linsp as f64 > logsp {
                        linsp as f64
                    } else {
                        logsp.ceil() - ((logsp.ceil() as i64 - 1) / c) as f64
                    };
                }
            }
            value
        }
        Fun::Stride => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a < 0 || b < 0 || c <= 0 || a > b {
                return None;
            }
            if t < a {
                a as f64
            } else if t < b {
                let value = (a + (t - a) / c * c + c) as f64;
                if value > b as f64 {
                    MAXBIGINT as f64
                } else {
                    value
                }
            } else {
                MAXBIGINT as f64
            }
        }
        _ => {
            let (a, b, c, d, e, f) = (i[0], i[1], i[2], i[3], i[4], i[5]);
            if a < 0 || b < 0 || c <= 0 || a > b {
                return None;
            }
            if d < 0 || e < 0 || f <= 0 || d > e || d < a || e > b {
                return None;
            }
            let istep = if t < a {
                a
            } else if t < b {
                if t < d || t > e {
                    let s = a + (t - a) / c * c + c;
                    // The tree's version stores the clamp where it is lost.
                    if t < d && s > d && !tree {
                        d
                    } else {
                        s
                    }
                } else {
                    let s = d + (t - d) / f * f + f;
                    if s > e {
                        let s = a + (e - a) / c * c + c;
                        if s > b {
                            MAXBIGINT
                        } else {
                            s
                        }
                    } else {
                        s
                    }
                }
            } else {
                MAXBIGINT
            };
            istep as f64
        }
    })
}

/// `collapse_tree`: fold every part that holds no per-atom value, with
/// that path's checks (which differ from equal style's: `x^0` is an error).
pub fn collapse(n: &mut Node, ctx: &dyn Context) -> Result<(), String> {
    match n {
        Node::Num(_) | Node::Atom(_) | Node::Mask(_) => Ok(()),
        Node::Un(op, a) => {
            collapse(a, ctx)?;
            if let Node::Num(x) = **a {
                *n = Node::Num(if *op == Op::Unary {
                    -x
                } else {
                    truth(x == 0.0)
                });
            }
            Ok(())
        }
        Node::Bin(op, a, b) => {
            collapse(a, ctx)?;
            collapse(b, ctx)?;
            if let (Node::Num(x), Node::Num(y)) = (&**a, &**b) {
                *n = Node::Num(tree_bin(*op, *x, *y)?);
            }
            Ok(())
        }
        Node::Math(fun, args) => {
            for a in args.iter_mut() {
                collapse(a, ctx)?;
            }
            let fun = *fun;
            if matches!(fun, Fun::Random | Fun::Normal) {
                // Never folded; the generator is made here if it is not yet
                // (with the seed of the first such call folded).
                if fun == Fun::Normal {
                    if let Node::Num(s) = args[1] {
                        if s < 0.0 {
                            return Err(BAD_MATH.into());
                        }
                    }
                }
                let seed = match args[2] {
                    Node::Num(s) => s,
                    _ => 0.0,
                };
                return ctx.seed_atom(seed);
            }
            if args.iter().all(|a| matches!(a, Node::Num(_))) {
                let v = tree_math(fun, args, ctx, None)?;
                *n = Node::Num(v);
            }
            Ok(())
        }
    }
}

/// A binary operation as `collapse_tree` and `eval_tree` do it.
fn tree_bin(op: Op, x: f64, y: f64) -> Result<f64, String> {
    Ok(match op {
        Op::Add => x + y,
        Op::Sub => x - y,
        Op::Mul => x * y,
        Op::Div => {
            if y == 0.0 {
                return Err("Divide by 0 in variable formula".into());
            }
            x / y
        }
        Op::Mod => {
            if y == 0.0 {
                return Err("Modulo 0 in variable formula".into());
            }
            x % y
        }
        Op::Pow => {
            if y == 0.0 {
                return Err("Power by 0 in variable formula".into());
            }
            x.powf(y)
        }
        _ => compare(op, x, y),
    })
}

/// A math function of a tree, its arguments evaluated for atom `atom`
/// (None when folding).
fn tree_math(
    fun: Fun,
    args: &[Node],
    ctx: &dyn Context,
    atom: Option<usize>,
) -> Result<f64, String> {
    let mut x = Vec::with_capacity(args.len());
    for a in args {
        x.push(match atom {
            Some(i) => eval_tree(a, ctx, i)?,
            None => match a {
                Node::Num(v) => *v,
                _ => 0.0,
            },
        });
    }
    let (a, b) = (x[0], x.get(1).copied().unwrap_or(0.0));
    let step = ctx.step();
    Ok(match fun {
        Fun::Sqrt if a < 0.0 => return Err("Sqrt of negative value in variable formula".into()),
        Fun::Ln | Fun::Log if a <= 0.0 => {
            return Err("Log of zero/negative value in variable formula".into())
        }
        Fun::Asin if outside_unit(a) => {
            return Err("Arcsin of invalid value in variable formula".into())
        }
        Fun::Acos if outside_unit(a) => {
            return Err("Arccos of invalid value in variable formula".into())
        }
        Fun::Random | Fun::Normal => {
            let gaussian = fun == Fun::Normal;
            if gaussian && b < 0.0 {
                return Err(BAD_MATH.into());
            }
            let r = ctx.random_atom(x[2], gaussian)?;
            if gaussian {
                a + b * r
            } else {
                r * (b - a) + a
            }
        }
        Fun::Ramp | Fun::Vdisplace | Fun::Swiggle | Fun::Cwiggle => {
            let Some(r) = ctx.run() else {
                return Err(BAD_MATH.into());
            };
            if matches!(fun, Fun::Swiggle | Fun::Cwiggle) && x[2] == 0.0 {
                return Err(BAD_MATH.into());
            }
            timed(fun, &x, r)
        }
        Fun::Stagger
        | Fun::Logfreq
        | Fun::Logfreq2
        | Fun::Logfreq3
        | Fun::Stride
        | Fun::Stride2 => {
            let v = step_function(fun, &x, step, true).ok_or(BAD_MATH)?;
            if fun == Fun::Logfreq3 && step > x[2] as i64 {
                return Err("Calls to variable exceeded limit".into());
            }
            v
        }
        _ => simple(fun, a, b),
    })
}

/// `eval_tree`: the value of a (collapsed) tree for atom `i`.
pub fn eval_tree(n: &Node, ctx: &dyn Context, i: usize) -> Result<f64, String> {
    Ok(match n {
        Node::Num(v) => *v,
        Node::Atom(w) => ctx.atom_value(w, i),
        Node::Mask(r) => truth(r.as_ref().is_none_or(|r| ctx.in_region(r, i))),
        Node::Un(op, a) => {
            let x = eval_tree(a, ctx, i)?;
            if *op == Op::Unary {
                -x
            } else {
                truth(x == 0.0)
            }
        }
        // C's `&&` and `||` in `eval_tree`: the right side only when
        // needed, and `|^` reads its sides again (random draws follow).
        Node::Bin(Op::And, a, b) => {
            truth(eval_tree(a, ctx, i)? != 0.0 && eval_tree(b, ctx, i)? != 0.0)
        }
        Node::Bin(Op::Or, a, b) => {
            truth(eval_tree(a, ctx, i)? != 0.0 || eval_tree(b, ctx, i)? != 0.0)
        }
        Node::Bin(Op::Xor, a, b) => {
            let first = eval_tree(a, ctx, i)? == 0.0 && eval_tree(b, ctx, i)? != 0.0;
            truth(first || eval_tree(a, ctx, i)? != 0.0 && eval_tree(b, ctx, i)? == 0.0)
        }
        Node::Bin(op, a, b) => {
            // `eval_tree` evaluates the right side of `/ % ^` first.
            if matches!(op, Op::Div | Op::Mod | Op::Pow) {
                let y = eval_tree(b, ctx, i)?;
                if y == 0.0 {
                    return tree_bin(*op, 0.0, y);
                }
                let x = eval_tree(a, ctx, i)?;
                tree_bin(*op, x, y)?
            } else {
                let x = eval_tree(a, ctx, i)?;
                let y = eval_tree(b, ctx, i)?;
                tree_bin(*op, x, y)?
            }
        }
        // LAMMPS's MYROUND is a macro: its argument, evaluated three times
        // (three random draws where it holds `random()`).
        Node::Math(Fun::Round, args) => {
            let a = eval_tree(&args[0], ctx, i)?;
            let f = eval_tree(&args[0], ctx, i)?.floor();
            let x = eval_tree(&args[0], ctx, i)?;
            if a - f >= 0.5 {
                x.ceil()
            } else {
                x.floor()
            }
        }
        // `atan2(eval_tree(first), eval_tree(second))`: GCC evaluates the
        // call's arguments right to left (it matters for random draws).
        Node::Math(Fun::Atan2, args) => {
            let x = eval_tree(&args[1], ctx, i)?;
            let y = eval_tree(&args[0], ctx, i)?;
            y.atan2(x)
        }
        Node::Math(fun, args) => tree_math(*fun, args, ctx, Some(i))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A world with no box, no atoms and no variables; it counts the
    /// per-atom random draws (each 0.5).
    #[derive(Default)]
    struct Bare(std::cell::Cell<usize>);
    impl Context for Bare {
        fn box_exists(&self) -> bool {
            false
        }
        fn thermo(&self, _: &str) -> Result<Option<f64>, String> {
            Ok(None)
        }
        fn natoms(&self) -> usize {
            0
        }
        fn atom_value(&self, _: &str, _: usize) -> f64 {
            0.0
        }
        fn atom_index(&self, _: i64) -> Option<usize> {
            None
        }
        fn max_tag(&self) -> i64 {
            0
        }
        fn in_region(&self, _: &str, _: usize) -> bool {
            false
        }
        fn region_exists(&self, _: &str) -> bool {
            false
        }
        fn var_kind(&self, _: &str) -> VarKind {
            VarKind::Missing
        }
        fn retrieve(&self, _: &str) -> Result<Option<String>, String> {
            Ok(None)
        }
        fn in_progress(&self, _: &str) -> bool {
            false
        }
        fn atom_values(&self, _: &str) -> Result<Vec<f64>, String> {
            Ok(Vec::new())
        }
        fn group(&self, _: &str, _: &[String]) -> Option<Result<f64, String>> {
            None
        }
        fn info(&self, _: &str, _: &str, _: &str) -> Result<bool, String> {
            Ok(false)
        }
        fn fix_style(&self, _: &str) -> Option<&'static str> {
            None
        }
        fn next(&self, _: &str) -> Result<f64, String> {
            Err("no".into())
        }
        fn step(&self) -> i64 {
            7
        }
        fn run(&self) -> Option<RunClock> {
            None
        }
        fn random_equal(&self, _: f64, _: bool) -> Result<f64, String> {
            Ok(0.5)
        }
        fn random_atom(&self, _: f64, _: bool) -> Result<f64, String> {
            self.0.set(self.0.get() + 1);
            Ok(0.5)
        }
        fn seed_atom(&self, _: f64) -> Result<(), String> {
            Ok(())
        }
    }

    fn ev(s: &str) -> Result<f64, String> {
        Evaluator::new(&Bare::default()).equal(s, None)
    }

    #[test]
    fn precedence_and_associativity_as_lammps() {
        let cases: &[(&str, f64)] = &[
            ("-2^2", 4.0),
            ("2^3^2", 64.0),
            ("2^-2", 0.25),
            ("2^-3^2", 0.015625),
            ("2*-3^2", 18.0),
            ("1+2*3", 7.0),
            ("7%4", 3.0),
            ("-7%4", -3.0),
            ("1 < 2 && 3 >= 3", 1.0),
            ("1 == 2 || !0", 1.0),
            ("!0+1", 2.0),
            ("!2*3", 0.0),
            ("1 |^ 1", 0.0),
            ("3>2>1", 0.0),
            ("1-1-1", -1.0),
            ("10/2/5", 1.0),
            ("- - - -1", 1.0),
            ("1 - 2 - 3 - -4", 0.0),
            ("0^0", 1.0),
            ("PI", std::f64::consts::PI),
            ("version", 20210929.0),
            ("yes+on+true-no-off-false", 3.0),
            // Numbers are digits and dots, then an exponent; atof reads them.
            ("1.2.3", 1.2),
            ("1e", 1.0),
            ("1e+", 1.0),
            (".", 0.0),
            ("sqrt( 4 )", 2.0),
            ("round(-2.5)", -2.0),
            ("round(2.5)", 3.0),
            ("stagger(5,2)", 10.0),
        ];
        for (f, want) in cases {
            assert_eq!(ev(f), Ok(*want), "{f}");
        }
        assert!(ev("1e308*10").unwrap().is_infinite());
        assert!(ev("-0").unwrap().is_sign_negative());
    }

    #[test]
    fn errors_in_lammps_order_and_words() {
        let syntax = "Invalid syntax in variable formula";
        let cases: &[(&str, &str)] = &[
            ("1 2", syntax),
            ("+1", syntax),
            ("1-+2", syntax),
            ("_a", syntax),
            ("sqrt()", syntax),
            ("sqrt(4,)", syntax),
            ("(1", syntax),
            ("1 = 2", syntax),
            ("1 & 2", syntax),
            // Evaluated as scanned: the division comes before the bad end.
            ("1/0 + (", "Divide by 0 in variable formula"),
            ("sqrt(-1) 2", "Sqrt of negative value in variable formula"),
            ("0^-1", "Invalid power expression in variable formula"),
            ("1%0", "Modulo 0 in variable formula"),
            ("ln(0)", "Log of zero/negative value in variable formula"),
            ("asin(2)", "Arcsin of invalid value in variable formula"),
            // Arguments are evaluated before they are counted.
            ("sqrt(1/0,2)", "Divide by 0 in variable formula"),
            ("sqrt(1,2)", "Invalid math function in variable formula"),
            ("min(1,2)", "Invalid special function in variable formula"),
            (
                "ternary(1,2,3)",
                "Invalid math/group/special function 'ternary()'in variable formula",
            ),
            (
                "PI(1)",
                "Invalid math/group/special function 'PI()'in variable formula",
            ),
            (
                "ramp(1,2)",
                "Cannot use ramp in variable formula between runs",
            ),
            (
                "swiggle(1,2,3)",
                "Cannot use swiggle in variable formula between runs",
            ),
            // Without parentheses right after it, a word is a keyword.
            (
                "atan2 (1,1)",
                "Variable evaluation before simulation box is defined",
            ),
            (
                "x[1]",
                "Variable evaluation before simulation box is defined",
            ),
            ("v_q", "Invalid variable reference v_q in variable formula"),
            ("sqrt(1,2,3,4,5,6,7)", "Too many args in variable function"),
        ];
        for (f, want) in cases {
            assert_eq!(ev(f), Err(want.to_string()), "{f}");
        }
        assert_eq!(
            Evaluator::new(&Bare::default()).equal("1/0", Some("k")),
            Err("Variable k: Divide by 0 in variable formula".into())
        );
    }

    #[test]
    fn atom_style_trees_fold_with_their_own_checks() {
        let mut t = Evaluator::new(&Bare::default())
            .evaluate("2^0+1", true, None)
            .unwrap();
        assert_eq!(
            collapse(&mut t, &Bare::default()),
            Err("Power by 0 in variable formula".into())
        );
        let mut t = Evaluator::new(&Bare::default())
            .evaluate("2*3+1", true, None)
            .unwrap();
        collapse(&mut t, &Bare::default()).unwrap();
        assert_eq!(t, Node::Num(7.0));
    }

    #[test]
    fn atom_style_draws_as_lammps_c_evaluates() {
        let draws = |f: &str| {
            let ctx = Bare::default();
            let mut t = Evaluator::new(&ctx).evaluate(f, true, None).unwrap();
            collapse(&mut t, &ctx).unwrap();
            let v = eval_tree(&t, &ctx, 0).unwrap();
            (v, ctx.0.get())
        };
        // && and || stop early; |^ reads its sides again; round() thrice.
        assert_eq!(draws("random(0,1,5) > 2 && random(0,1,5)"), (0.0, 1));
        assert_eq!(draws("random(0,1,5) || random(0,1,5)"), (1.0, 1));
        assert_eq!(draws("0 |^ random(0,1,5)"), (1.0, 1));
        assert_eq!(draws("random(0,1,5) |^ 0"), (1.0, 2));
        assert_eq!(draws("random(0,1,5) |^ random(0,1,5)"), (0.0, 3));
        assert_eq!(draws("round(random(0,4,5))"), (2.0, 3));
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let deep = std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(|| {
                ev(&format!(
                    "{}1{}",
                    "(".repeat(MAX_DEPTH + 1),
                    ")".repeat(MAX_DEPTH + 1)
                ))
            })
            .unwrap()
            .join()
            .unwrap();
        assert!(deep.unwrap_err().contains("nested more than"));
    }
}
