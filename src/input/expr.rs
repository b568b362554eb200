//! LAMMPS's variable formula language: parsing (nom) and evaluation.
//!
//! Precedence follows `Variable::evaluate()` of LAMMPS 29Sep2021, lowest
//! first: `|| |^`, `&&`, `== !=`, `< <= > >=`, `+ -`, `* / %`, `^`, and the
//! unary `-` and `!`. Every binary operator is left-associative (so
//! `2^3^2` is 64) and unary minus binds tighter than `^` (so `-2^2` is 4),
//! exactly as LAMMPS's operator-stack evaluator behaves.

use nom::{
    branch::alt,
    bytes::complete::tag,
    character::complete::{char, digit0, digit1, multispace0, one_of, satisfy},
    combinator::{map, opt, recognize},
    multi::{many0, separated_list0},
    sequence::{delimited, pair, preceded, tuple},
    IResult,
};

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
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// `name(args)`: math, group and special functions.
    Call(String, Vec<Expr>),
    /// A bare word: thermo keyword, atom value (in atom-style context),
    /// `v_name`, or a group/region id used as a function argument.
    Word(String),
    /// `word[index]`: an atom value of the atom with that ID, or `v_name[i]`.
    Index(String, Box<Expr>),
}

fn ws<'a, O>(
    inner: impl FnMut(&'a str) -> IResult<&'a str, O>,
) -> impl FnMut(&'a str) -> IResult<&'a str, O> {
    delimited(multispace0, inner, multispace0)
}

fn number(i: &str) -> IResult<&str, Expr> {
    let mantissa = alt((
        recognize(tuple((digit1, opt(pair(char('.'), digit0))))),
        recognize(pair(char('.'), digit1)),
    ));
    let exponent = recognize(tuple((one_of("eE"), opt(one_of("+-")), digit1)));
    map(recognize(pair(mantissa, opt(exponent))), |s: &str| {
        Expr::Num(s.parse().unwrap_or(f64::NAN))
    })(i)
}

fn ident(i: &str) -> IResult<&str, &str> {
    recognize(pair(
        satisfy(|c| c.is_ascii_alphabetic() || c == '_'),
        many0(satisfy(|c| c.is_ascii_alphanumeric() || c == '_')),
    ))(i)
}

fn word_like(i: &str) -> IResult<&str, Expr> {
    let (i, name) = ident(i)?;
    let (i2, _) = multispace0(i)?;
    if let Ok((rest, args)) = delimited(
        char::<&str, nom::error::Error<&str>>('('),
        separated_list0(char(','), ws(expr)),
        char(')'),
    )(i2)
    {
        return Ok((rest, Expr::Call(name.to_string(), args)));
    }
    if let Ok((rest, idx)) = delimited(
        char::<&str, nom::error::Error<&str>>('['),
        ws(expr),
        char(']'),
    )(i)
    {
        return Ok((rest, Expr::Index(name.to_string(), Box::new(idx))));
    }
    Ok((i, Expr::Word(name.to_string())))
}

fn primary(i: &str) -> IResult<&str, Expr> {
    ws(alt((
        number,
        word_like,
        delimited(char('('), ws(expr), char(')')),
    )))(i)
}

fn unary(i: &str) -> IResult<&str, Expr> {
    let (i, _) = multispace0(i)?;
    alt((
        map(preceded(char('-'), unary), |e| Expr::Neg(Box::new(e))),
        map(
            preceded(pair(char('!'), nom::combinator::not(char('='))), unary),
            |e| Expr::Not(Box::new(e)),
        ),
        primary,
    ))(i)
}

/// One left-associative precedence level.
fn level<'a>(
    i: &'a str,
    next: fn(&'a str) -> IResult<&'a str, Expr>,
    ops: fn(&'a str) -> IResult<&'a str, BinOp>,
) -> IResult<&'a str, Expr> {
    let (mut i, mut lhs) = next(i)?;
    loop {
        match pair(ws(ops), next)(i) {
            Ok((rest, (op, rhs))) => {
                lhs = Expr::Bin(op, Box::new(lhs), Box::new(rhs));
                i = rest;
            }
            Err(nom::Err::Error(_)) => return Ok((i, lhs)),
            Err(e) => return Err(e),
        }
    }
}

fn pow_ops(i: &str) -> IResult<&str, BinOp> {
    map(char('^'), |_| BinOp::Pow)(i)
}
fn mul_ops(i: &str) -> IResult<&str, BinOp> {
    alt((
        map(char('*'), |_| BinOp::Mul),
        map(char('/'), |_| BinOp::Div),
        map(char('%'), |_| BinOp::Mod),
    ))(i)
}
fn add_ops(i: &str) -> IResult<&str, BinOp> {
    alt((
        map(char('+'), |_| BinOp::Add),
        map(char('-'), |_| BinOp::Sub),
    ))(i)
}
fn cmp_ops(i: &str) -> IResult<&str, BinOp> {
    alt((
        map(tag("<="), |_| BinOp::Le),
        map(tag(">="), |_| BinOp::Ge),
        map(char('<'), |_| BinOp::Lt),
        map(char('>'), |_| BinOp::Gt),
    ))(i)
}
fn eq_ops(i: &str) -> IResult<&str, BinOp> {
    alt((map(tag("=="), |_| BinOp::Eq), map(tag("!="), |_| BinOp::Ne)))(i)
}
fn and_ops(i: &str) -> IResult<&str, BinOp> {
    map(tag("&&"), |_| BinOp::And)(i)
}
fn or_ops(i: &str) -> IResult<&str, BinOp> {
    alt((
        map(tag("||"), |_| BinOp::Or),
        map(tag("|^"), |_| BinOp::Xor),
    ))(i)
}

fn pow_level(i: &str) -> IResult<&str, Expr> {
    level(i, unary, pow_ops)
}
fn mul_level(i: &str) -> IResult<&str, Expr> {
    level(i, pow_level, mul_ops)
}
fn add_level(i: &str) -> IResult<&str, Expr> {
    level(i, mul_level, add_ops)
}
fn cmp_level(i: &str) -> IResult<&str, Expr> {
    level(i, add_level, cmp_ops)
}
fn eq_level(i: &str) -> IResult<&str, Expr> {
    level(i, cmp_level, eq_ops)
}
fn and_level(i: &str) -> IResult<&str, Expr> {
    level(i, eq_level, and_ops)
}

fn expr(i: &str) -> IResult<&str, Expr> {
    level(i, and_level, or_ops)
}

/// Parse a whole formula; trailing text is an error, as in LAMMPS.
pub fn parse(src: &str) -> Result<Expr, String> {
    match ws(expr)(src) {
        Ok(("", e)) => Ok(e),
        Ok((rest, _)) => Err(format!("Invalid syntax in variable formula near '{rest}'")),
        Err(_) => Err(format!("Invalid syntax in variable formula '{src}'")),
    }
}

/// What a formula can ask of the world outside it.
pub trait Context {
    /// A bare word: thermo keyword, atom value (atom-style), or `v_name`.
    fn word(&self, name: &str, atom: Option<usize>) -> Result<f64, String>;
    /// `name[index]`.
    fn index(&self, name: &str, index: f64, atom: Option<usize>) -> Result<f64, String>;
    /// Group/region functions such as `count(all)`; args are unevaluated.
    fn group_func(&self, name: &str, args: &[Expr]) -> Option<Result<f64, String>>;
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
        Expr::Bin(op, a, b) => {
            let x = eval(a, ctx, atom)?;
            let y = eval(b, ctx, atom)?;
            match op {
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
            }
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
            math(name, &v)?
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

fn math(name: &str, v: &[f64]) -> Result<f64, String> {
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
        // C's round(): halves away from zero, like Rust's.
        "round" => {
            want(1)?;
            a.round()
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
            ))
        }
    })
}

/// Does the formula use anything per-atom (so it is atom-style only)?
pub fn words(e: &Expr, out: &mut Vec<String>) {
    match e {
        Expr::Num(_) => {}
        Expr::Neg(a) | Expr::Not(a) => words(a, out),
        Expr::Bin(_, a, b) => {
            words(a, out);
            words(b, out);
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
    }

    #[test]
    fn errors() {
        assert!(parse("1 +").is_err());
        assert!(parse("(1").is_err());
        assert!(eval(&parse("1/0").unwrap(), &NoCtx, None).is_err());
        assert!(eval(&parse("sqrt(-1)").unwrap(), &NoCtx, None).is_err());
        assert!(eval(&parse("foo(1)").unwrap(), &NoCtx, None).is_err());
    }
}
