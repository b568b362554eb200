//! LAMMPS's variable formula language: parsing (nom) and evaluation.
//!
//! Precedence follows `Variable::evaluate()` of LAMMPS 29Sep2021, lowest
//! first: `|| |^`, `&&`, `== !=`, `< <= > >=`, `+ -`, `* / %`, `^`, and the
//! unary `-` and `!`. Every binary operator is left-associative (so
//! `2^3^2` is 64) and unary minus binds tighter than `^` (so `-2^2` is 4),
//! exactly as LAMMPS's operator-stack evaluator behaves.

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BinOp {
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
}

#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Num(f64),
    Neg(Box<Expr>),
    Not(Box<Expr>),
    /// Operands joined left to right by operators of one precedence level,
    /// kept flat so a long sum is neither a deep tree nor a deep recursion.
    Chain(Box<Expr>, Vec<(BinOp, Expr)>),
    /// `name(args)`: math, group and special functions.
    Call(String, Vec<Expr>),
    /// A bare word: thermo keyword, atom value (in atom-style context),
    /// `v_name`, or a group/region id used as a function argument.
    Word(String),
    /// `word[index]`: an atom value of the atom with that ID, or `v_name[i]`.
    Index(String, Box<Expr>),
}

/// How deep parentheses, function arguments, brackets and unary operators
/// may nest. Each level costs about 0.7 kB of stack in parsing and
/// evaluating (measured, worst pattern `1+(`); thermo evaluates formulas
/// on a thread-pool worker's 2 MB stack, which overflows near 3000 levels.
/// LAMMPS itself crashes at 200000.
pub const MAX_DEPTH: usize = 2000;

fn syntax() -> String {
    "Invalid syntax in variable formula".into()
}

/// Recursive descent with precedence climbing over LAMMPS's levels.
struct Parser<'a> {
    b: &'a [u8],
    s: &'a str,
    i: usize,
    depth: usize,
    /// The deepest level reached.
    deepest: usize,
}

fn prec(op: BinOp) -> u8 {
    match op {
        BinOp::Or | BinOp::Xor => 1,
        BinOp::And => 2,
        BinOp::Eq | BinOp::Ne => 3,
        BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => 4,
        BinOp::Add | BinOp::Sub => 5,
        BinOp::Mul | BinOp::Div | BinOp::Mod => 6,
        BinOp::Pow => 7,
    }
}

impl Parser<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.b.len() && self.b[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    #[inline(never)]
    fn enter(&mut self) -> Result<(), String> {
        self.depth += 1;
        self.deepest = self.deepest.max(self.depth);
        if self.depth > MAX_DEPTH {
            return Err(format!(
                "Variable formula nested more than {MAX_DEPTH} levels deep"
            ));
        }
        Ok(())
    }

    /// The binary operator at the cursor (not consumed) and its length.
    fn op(&self) -> Option<(BinOp, usize)> {
        let two = self.b.get(self.i..self.i + 2);
        Some(match two {
            Some(b"||") => (BinOp::Or, 2),
            Some(b"|^") => (BinOp::Xor, 2),
            Some(b"&&") => (BinOp::And, 2),
            Some(b"==") => (BinOp::Eq, 2),
            Some(b"!=") => (BinOp::Ne, 2),
            Some(b"<=") => (BinOp::Le, 2),
            Some(b">=") => (BinOp::Ge, 2),
            _ => match self.peek()? {
                b'<' => (BinOp::Lt, 1),
                b'>' => (BinOp::Gt, 1),
                b'+' => (BinOp::Add, 1),
                b'-' => (BinOp::Sub, 1),
                b'*' => (BinOp::Mul, 1),
                b'/' => (BinOp::Div, 1),
                b'%' => (BinOp::Mod, 1),
                b'^' => (BinOp::Pow, 1),
                _ => return None,
            },
        })
    }

    fn binary(&mut self, min: u8) -> Result<Expr, String> {
        let mut first = self.unary()?;
        let mut rest: Vec<(BinOp, Expr)> = Vec::new();
        let mut level = 0;
        loop {
            self.skip_ws();
            let Some((op, len)) = self.op() else { break };
            let p = prec(op);
            if p < min {
                break;
            }
            self.i += len;
            let rhs = self.binary(p + 1)?;
            if p != level && !rest.is_empty() {
                first = Expr::Chain(Box::new(first), std::mem::take(&mut rest));
            }
            level = p;
            rest.push((op, rhs));
        }
        Ok(if rest.is_empty() {
            first
        } else {
            Expr::Chain(Box::new(first), rest)
        })
    }

    fn unary(&mut self) -> Result<Expr, String> {
        self.skip_ws();
        let not = self.peek() == Some(b'!') && self.b.get(self.i + 1) != Some(&b'=');
        if self.peek() == Some(b'-') || not {
            self.i += 1;
            self.enter()?;
            let e = self.unary()?;
            self.depth -= 1;
            return Ok(if not {
                Expr::Not(Box::new(e))
            } else {
                Expr::Neg(Box::new(e))
            });
        }
        self.primary()
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        self.skip_ws();
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(syntax())
        }
    }

    fn primary(&mut self) -> Result<Expr, String> {
        self.skip_ws();
        let start = self.i;
        match self.peek() {
            Some(b'(') => {
                self.i += 1;
                self.enter()?;
                let e = self.binary(0)?;
                self.expect(b')')?;
                self.depth -= 1;
                Ok(e)
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => self.number(start),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => self.word(start),
            _ => Err(syntax()),
        }
    }

    /// A name: a function call, `name[index]` or a bare word.
    #[inline(never)]
    fn word(&mut self, start: usize) -> Result<Expr, String> {
        while self
            .peek()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
        {
            self.i += 1;
        }
        let name = self.s[start..self.i].to_string();
        let after = self.i;
        self.skip_ws();
        if self.peek() == Some(b'(') {
            self.i += 1;
            self.enter()?;
            let mut args = Vec::new();
            self.skip_ws();
            if self.peek() == Some(b')') {
                self.i += 1;
            } else {
                loop {
                    args.push(self.binary(0)?);
                    self.skip_ws();
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(b')') => {
                            self.i += 1;
                            break;
                        }
                        _ => return Err(syntax()),
                    }
                }
            }
            self.depth -= 1;
            return Ok(Expr::Call(name, args));
        }
        self.i = after;
        if self.peek() == Some(b'[') {
            self.i += 1;
            self.enter()?;
            let idx = self.binary(0)?;
            self.expect(b']')?;
            self.depth -= 1;
            return Ok(Expr::Index(name, Box::new(idx)));
        }
        Ok(Expr::Word(name))
    }

    /// `digits[.digits][e[+-]digits]` or `.digits[...]`.
    #[inline(never)]
    fn number(&mut self, start: usize) -> Result<Expr, String> {
        let digits = |p: &mut Self| {
            let s0 = p.i;
            while p.peek().is_some_and(|c| c.is_ascii_digit()) {
                p.i += 1;
            }
            p.i - s0
        };
        let mut n = digits(self);
        if self.peek() == Some(b'.') {
            self.i += 1;
            n += digits(self);
        }
        if n == 0 {
            return Err(syntax());
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            let save = self.i;
            self.i += 1;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            if digits(self) == 0 {
                self.i = save;
            }
        }
        Ok(Expr::Num(self.s[start..self.i].parse().unwrap_or(f64::NAN)))
    }
}

/// Parse a whole formula; trailing text is an error, as in LAMMPS.
pub fn parse(src: &str) -> Result<Expr, String> {
    parse_within(src, 0).map(|(e, _)| e)
}

/// Parse a formula evaluated `outer` levels deep inside other formulas (a
/// variable's, read by another's `v_name`): its levels and theirs count
/// together toward [`MAX_DEPTH`], as they share one stack. Also returns
/// the deepest level it reaches.
pub fn parse_within(src: &str, outer: usize) -> Result<(Expr, usize), String> {
    let mut p = Parser {
        b: src.as_bytes(),
        s: src,
        i: 0,
        depth: outer,
        deepest: outer,
    };
    if outer > MAX_DEPTH {
        return Err(format!(
            "Variable formula nested more than {MAX_DEPTH} levels deep"
        ));
    }
    let e = p.binary(0)?;
    p.skip_ws();
    if p.i != p.b.len() {
        return Err(syntax());
    }
    Ok((e, p.deepest))
}

/// What a formula can ask of the world outside it.
pub trait Context {
    /// A bare word: thermo keyword, atom value (atom-style), or `v_name`.
    fn word(&self, name: &str, atom: Option<usize>) -> Result<f64, String>;
    /// `name[index]`.
    fn index(&self, name: &str, index: f64, atom: Option<usize>) -> Result<f64, String>;
    /// Group/region functions such as `count(all)`; args are unevaluated.
    fn group_func(&self, name: &str, args: &[Expr]) -> Option<Result<f64, String>>;
    /// The current timestep, for the step functions (`stagger`, ...).
    fn step(&self) -> i64 {
        0
    }
    /// `random(lo,hi,seed)` or `normal(mu,sigma,seed)`, arguments evaluated.
    fn random(&self, _v: &[f64], _gaussian: bool, _atom: Option<usize>) -> Result<f64, String> {
        Err("Invalid math function in variable formula".into())
    }
}

fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Evaluate for one value (equal-style) or for atom `atom` (atom-style).
pub fn eval(e: &Expr, ctx: &dyn Context, atom: Option<usize>) -> Result<f64, String> {
    Ok(match e {
        Expr::Num(v) => *v,
        Expr::Neg(a) => -eval(a, ctx, atom)?,
        Expr::Not(a) => truth(eval(a, ctx, atom)? == 0.0),
        Expr::Chain(first, rest) => {
            let mut x = eval(first, ctx, atom)?;
            for (op, e) in rest {
                let y = eval(e, ctx, atom)?;
                x = binop(*op, x, y)?;
            }
            x
        }
        Expr::Word(w) => match constant(w) {
            Some(c) => c,
            None => ctx.word(w, atom)?,
        },
        Expr::Index(w, i) => {
            let idx = eval(i, ctx, atom)?;
            ctx.index(w, idx, atom)?
        }
        Expr::Call(name, args) => {
            if let Some(r) = ctx.group_func(name, args) {
                return r;
            }
            let v: Vec<f64> = args
                .iter()
                .map(|a| eval(a, ctx, atom))
                .collect::<Result<_, _>>()?;
            match name.as_str() {
                "random" | "normal" => ctx.random(&v, name == "normal", atom)?,
                _ => math(name, &v, ctx.step())?,
            }
        }
    })
}

/// LAMMPS 29Sep2021's `constants` table; atom vectors and `v_` names are
/// looked up before it, thermo keywords after (no name is in two of them).
fn constant(w: &str) -> Option<f64> {
    Some(match w {
        "PI" => std::f64::consts::PI,
        // `lmp->num_ver` of 29 Sep 2021.
        "version" => 20210929.0,
        "yes" | "on" | "true" => 1.0,
        "no" | "off" | "false" => 0.0,
        _ => return None,
    })
}

#[inline(never)]
fn binop(op: BinOp, x: f64, y: f64) -> Result<f64, String> {
    Ok(match op {
        BinOp::Add => x + y,
        BinOp::Sub => x - y,
        BinOp::Mul => x * y,
        BinOp::Div => {
            if y == 0.0 {
                return Err("Divide by 0 in variable formula".into());
            }
            x / y
        }
        BinOp::Mod => {
            if y == 0.0 {
                return Err("Modulo 0 in variable formula".into());
            }
            x % y
        }
        BinOp::Pow => {
            if y == 0.0 {
                1.0
            } else {
                if x == 0.0 && y < 0.0 {
                    return Err("Invalid power expression in variable formula".into());
                }
                x.powf(y)
            }
        }
        BinOp::Eq => truth(x == y),
        BinOp::Ne => truth(x != y),
        BinOp::Lt => truth(x < y),
        BinOp::Le => truth(x <= y),
        BinOp::Gt => truth(x > y),
        BinOp::Ge => truth(x >= y),
        BinOp::And => truth(x != 0.0 && y != 0.0),
        BinOp::Or => truth(x != 0.0 || y != 0.0),
        BinOp::Xor => truth((x == 0.0) != (y == 0.0)),
    })
}

/// LAMMPS's MAXBIGINT as a double: "never" for `stride` and `stride2`.
const NEVER: f64 = i64::MAX as f64;

/// `stagger logfreq logfreq2 logfreq3 stride stride2` of `math_function()`,
/// on the integer (truncated) arguments at timestep `t`.
#[inline(never)]
fn step_function(name: &str, v: &[f64], t: i64) -> Result<Option<f64>, String> {
    let n = match name {
        "stagger" => 2,
        "logfreq" | "logfreq2" | "logfreq3" | "stride" => 3,
        "stride2" => 6,
        _ => return Ok(None),
    };
    let bad = || Err("Invalid math function in variable formula".to_string());
    if v.len() != n {
        return bad();
    }
    let i: Vec<i64> = v.iter().map(|&x| x as i64).collect();
    Ok(Some(match name {
        "stagger" => {
            let (a, b) = (i[0], i[1]);
            if a <= 0 || b <= 0 || a <= b {
                return bad();
            }
            let lower = t / a * a;
            (if t - lower < b { lower + b } else { lower + a }) as f64
        }
        "logfreq" => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a <= 0 || b <= 0 || c <= 0 || b >= c {
                return bad();
            }
            if t < a {
                a as f64
            } else {
                let mut lower = a;
                while t >= c * lower {
                    lower *= c;
                }
                let multiple = t / lower;
                (if multiple < b {
                    (multiple + 1) * lower
                } else {
                    lower * c
                }) as f64
            }
        }
        "logfreq2" => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a <= 0 || b <= 0 || c <= 0 {
                return bad();
            }
            let mut value = a as f64;
            if t >= a {
                let mut delta = a as f64 * (c as f64 - 1.0) / b as f64;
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
        "logfreq3" => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a <= 0 || b <= 1 || c <= 0 || c - a + 1 < b {
                return bad();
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
            if t > c {
                return Err("Calls to variable exceeded limit".into());
            }
            value
        }
        "stride" => {
            let (a, b, c) = (i[0], i[1], i[2]);
            if a < 0 || b < 0 || c <= 0 || a > b {
                return bad();
            }
            if t < a {
                a as f64
            } else if t < b {
                let value = (a + (t - a) / c * c + c) as f64;
                if value > b as f64 {
                    NEVER
                } else {
                    value
                }
            } else {
                NEVER
            }
        }
        _ => {
            let (a, b, c, d, e, f) = (i[0], i[1], i[2], i[3], i[4], i[5]);
            if a < 0 || b < 0 || c <= 0 || a > b {
                return bad();
            }
            if d < 0 || e < 0 || f <= 0 || d > e || d < a || e > b {
                return bad();
            }
            let istep = if t < a {
                a
            } else if t < b {
                if t < d || t > e {
                    let s = a + (t - a) / c * c + c;
                    if t < d && s > d {
                        d
                    } else {
                        s
                    }
                } else {
                    let s = d + (t - d) / f * f + f;
                    if s > e {
                        let s = a + (e - a) / c * c + c;
                        if s > b {
                            i64::MAX
                        } else {
                            s
                        }
                    } else {
                        s
                    }
                }
            } else {
                i64::MAX
            };
            istep as f64
        }
    }))
}

#[inline(never)]
fn math(name: &str, v: &[f64], step: i64) -> Result<f64, String> {
    if let Some(x) = step_function(name, v, step)? {
        return Ok(x);
    }
    let want = |n: usize| -> Result<(), String> {
        if v.len() == n {
            Ok(())
        } else {
            Err("Invalid math function in variable formula".into())
        }
    };
    let a = v.first().copied().unwrap_or(0.0);
    Ok(match name {
        "sqrt" => {
            want(1)?;
            if a < 0.0 {
                return Err("Sqrt of negative value in variable formula".into());
            }
            a.sqrt()
        }
        "exp" => {
            want(1)?;
            a.exp()
        }
        "ln" => {
            want(1)?;
            if a <= 0.0 {
                return Err("Log of zero/negative value in variable formula".into());
            }
            a.ln()
        }
        // LAMMPS's log() is base 10.
        "log" => {
            want(1)?;
            if a <= 0.0 {
                return Err("Log of zero/negative value in variable formula".into());
            }
            a.log10()
        }
        "abs" => {
            want(1)?;
            a.abs()
        }
        "sin" => {
            want(1)?;
            a.sin()
        }
        "cos" => {
            want(1)?;
            a.cos()
        }
        "tan" => {
            want(1)?;
            a.tan()
        }
        "asin" => {
            want(1)?;
            if !(-1.0..=1.0).contains(&a) {
                return Err("Arcsin of invalid value in variable formula".into());
            }
            a.asin()
        }
        "acos" => {
            want(1)?;
            if !(-1.0..=1.0).contains(&a) {
                return Err("Arccos of invalid value in variable formula".into());
            }
            a.acos()
        }
        "atan" => {
            want(1)?;
            a.atan()
        }
        "atan2" => {
            want(2)?;
            a.atan2(v[1])
        }
        "ceil" => {
            want(1)?;
            a.ceil()
        }
        "floor" => {
            want(1)?;
            a.floor()
        }
        // LAMMPS's MYROUND: halves up (-2.5 gives -2), not C's round().
        "round" => {
            want(1)?;
            if a - a.floor() >= 0.5 {
                a.ceil()
            } else {
                a.floor()
            }
        }
        // Special functions of global vectors (compute/fix/vector-style
        // variable), none of which lmpgran has: whatever their arguments,
        // LAMMPS rejects plain numbers with this message.
        "sum" | "min" | "max" | "ave" | "trap" | "slope" => {
            return Err("Invalid special function in variable formula".into())
        }
        _ => {
            // Sic: no space before "in", as LAMMPS prints it.
            return Err(format!(
                "Invalid math/group/special function '{name}()'in variable formula"
            ));
        }
    })
}

/// Does the formula use anything per-atom (so it is atom-style only)?
pub fn words(e: &Expr, out: &mut Vec<String>) {
    match e {
        Expr::Num(_) => {}
        Expr::Neg(a) | Expr::Not(a) => words(a, out),
        Expr::Chain(a, rest) => {
            words(a, out);
            rest.iter().for_each(|(_, b)| words(b, out));
        }
        Expr::Call(_, args) => args.iter().for_each(|a| words(a, out)),
        Expr::Word(w) => out.push(w.clone()),
        Expr::Index(w, i) => {
            out.push(w.clone());
            words(i, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct NoCtx;
    impl Context for NoCtx {
        fn word(&self, name: &str, _: Option<usize>) -> Result<f64, String> {
            match name {
                "step" => Ok(7.0),
                _ => Err(format!("unknown {name}")),
            }
        }
        fn index(&self, _: &str, _: f64, _: Option<usize>) -> Result<f64, String> {
            Err("no".into())
        }
        fn group_func(&self, _: &str, _: &[Expr]) -> Option<Result<f64, String>> {
            None
        }
    }

    fn ev(s: &str) -> f64 {
        eval(&parse(s).unwrap(), &NoCtx, None).unwrap()
    }

    #[test]
    fn precedence_like_lammps() {
        assert_eq!(ev("-2^2"), 4.0);
        assert_eq!(ev("2^3^2"), 64.0);
        assert_eq!(ev("2^-2"), 0.25);
        assert_eq!(ev("1+2*3"), 7.0);
        assert_eq!(ev("(1+2)*3"), 9.0);
        assert_eq!(ev("7%4"), 3.0);
        assert_eq!(ev("1 < 2 && 3 >= 3"), 1.0);
        assert_eq!(ev("1 == 2 || !0"), 1.0);
        assert_eq!(ev("1 |^ 1"), 0.0);
        assert_eq!(ev("10^4"), 10000.0);
        assert_eq!(ev("step*2"), 14.0);
        assert_eq!(ev("1000*(1/1)"), 1000.0);
        assert_eq!(ev("log(100)"), 2.0);
        assert_eq!(ev("ln(exp(2))"), 2.0);
        assert_eq!(ev("2.5e1"), 25.0);
        assert_eq!(ev(".5"), 0.5);
        assert_eq!(ev("1-1-1"), -1.0);
        assert_eq!(ev("10/2/5"), 1.0);
        assert_eq!(ev("2*3+4*5-1"), 25.0);
        assert_eq!(ev("1+2 < 4 == 1"), 1.0);
        assert_eq!(ev("2^2*3"), 12.0);
        assert_eq!(ev("-(1+2)*2"), -6.0);
        assert_eq!(ev("1 != 2"), 1.0);
        assert_eq!(ev("!1 + 1"), 1.0);
        assert_eq!(ev("1e+2 + 1E-1"), 100.1);
        assert_eq!(ev("PI"), std::f64::consts::PI);
        assert_eq!(ev("version"), 20210929.0);
        assert_eq!(ev("atan2 (1, 1)*4"), std::f64::consts::PI);
        assert_eq!(
            parse("x[1+2]"),
            Ok(Expr::Index(
                "x".into(),
                Box::new(Expr::Chain(
                    Box::new(Expr::Num(1.0)),
                    vec![(BinOp::Add, Expr::Num(2.0))]
                ))
            ))
        );
        assert_eq!(parse("f()"), Ok(Expr::Call("f".into(), vec![])));
    }

    #[test]
    fn errors() {
        assert!(parse("1 +").is_err());
        assert!(parse("(1").is_err());
        assert!(parse("1 2").is_err());
        assert!(parse("f(1,").is_err());
        assert!(parse("x [1]").is_err());
        // A test thread's 2 MB stack is smaller than the main thread's.
        let deep = std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(|| parse(&"(".repeat(MAX_DEPTH + 1)).unwrap_err())
            .unwrap()
            .join()
            .unwrap();
        assert!(deep.contains("nested more than"), "{deep}");
        assert!(eval(&parse("1/0").unwrap(), &NoCtx, None).is_err());
        assert!(eval(&parse("sqrt(-1)").unwrap(), &NoCtx, None).is_err());
        assert!(eval(&parse("foo(1)").unwrap(), &NoCtx, None).is_err());
    }
}
