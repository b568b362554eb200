//! C `printf` formatting for the conversions LAMMPS uses in dumps, thermo
//! output and `$(expr:fmt)` substitution.
//!
//! Rust's `{:e}` / `{:.N}` formatting is correctly rounded, as glibc's is, so
//! `%e`, `%f` and `%g` are built on it and then laid out the C way
//! (two-digit exponents, trailing-zero removal for `%g`, flags and width).

use std::fmt::Write;

/// One parsed conversion specification, e.g. `%-12.8g`.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    pub left: bool,
    pub plus: bool,
    pub space: bool,
    pub zero: bool,
    pub alt: bool,
    pub width: usize,
    pub precision: Option<usize>,
    pub conv: char,
}

impl Spec {
    /// A conversion with no flags and no width, e.g. `%g` or `%.8g`.
    pub fn plain(conv: char, precision: Option<usize>) -> Spec {
        Spec {
            left: false,
            plus: false,
            space: false,
            zero: false,
            alt: false,
            width: 0,
            precision,
            conv,
        }
    }
}

/// A format string split into literal text and conversions.
#[derive(Clone, Debug, PartialEq)]
pub enum Piece {
    Text(String),
    Conv(Spec),
}

/// Parse a printf format string. Length modifiers (`l`, `ll`, `h`) are
/// accepted and ignored, as they only matter for C's argument passing.
pub fn parse(fmt: &str) -> Result<Vec<Piece>, String> {
    let b: Vec<char> = fmt.chars().collect();
    let mut out = Vec::new();
    let mut text = String::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] != '%' {
            text.push(b[i]);
            i += 1;
            continue;
        }
        if i + 1 < b.len() && b[i + 1] == '%' {
            text.push('%');
            i += 2;
            continue;
        }
        i += 1;
        let mut s = Spec::plain('g', None);
        while i < b.len() && "-+ 0#".contains(b[i]) {
            match b[i] {
                '-' => s.left = true,
                '+' => s.plus = true,
                ' ' => s.space = true,
                '0' => s.zero = true,
                _ => s.alt = true,
            }
            i += 1;
        }
        // (A width or precision past what a C int holds is C's overflow;
        // here it stops growing.)
        while i < b.len() && b[i].is_ascii_digit() {
            let d = b[i].to_digit(10).unwrap_or(0) as usize;
            s.width = s
                .width
                .saturating_mul(10)
                .saturating_add(d)
                .min(i32::MAX as usize);
            i += 1;
        }
        if i < b.len() && b[i] == '.' {
            i += 1;
            let mut p = 0usize;
            while i < b.len() && b[i].is_ascii_digit() {
                let d = b[i].to_digit(10).unwrap_or(0) as usize;
                p = p
                    .saturating_mul(10)
                    .saturating_add(d)
                    .min(i32::MAX as usize);
                i += 1;
            }
            s.precision = Some(p);
        }
        while i < b.len() && "lhLqjzt".contains(b[i]) {
            i += 1;
        }
        if i >= b.len() {
            return Err(format!("incomplete conversion in format string '{fmt}'"));
        }
        let c = b[i];
        if !"diufFeEgGsxX".contains(c) {
            return Err(format!(
                "unsupported conversion '%{c}' in format string '{fmt}'"
            ));
        }
        s.conv = c;
        i += 1;
        if !text.is_empty() {
            out.push(Piece::Text(std::mem::take(&mut text)));
        }
        out.push(Piece::Conv(s));
    }
    if !text.is_empty() {
        out.push(Piece::Text(text));
    }
    Ok(out)
}

/// Digits and exponent of `%.{prec}e` for a finite, non-negative value.
fn exp_parts(v: f64, prec: usize) -> (String, i32) {
    let s = format!("{:.*e}", prec, v);
    let (mant, exp) = s.split_once('e').expect("exponent");
    (mant.to_string(), exp.parse().expect("exponent digits"))
}

fn c_exp(mant: &str, exp: i32, upper: bool) -> String {
    let e = if upper { 'E' } else { 'e' };
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{mant}{e}{sign}{:02}", exp.abs())
}

fn strip_zeros(s: &mut String) {
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
}

/// Digits of a double's exact decimal expansion, at most: past them C
/// prints zeros (and Rust's formatter refuses precisions over 65535).
const EXACT_DIGITS: usize = 1100;

/// `r` with `n` more zeros.
fn zeros(mut r: String, n: usize) -> String {
    r.extend(std::iter::repeat_n('0', n));
    r
}

/// Format the magnitude of a finite float per conversion (no sign).
fn float_body(a: f64, s: &Spec) -> String {
    let upper = s.conv.is_ascii_uppercase();
    match s.conv.to_ascii_lowercase() {
        'f' => {
            let p = s.precision.unwrap_or(6);
            let q = p.min(EXACT_DIGITS);
            let mut r = zeros(format!("{:.*}", q, a), p - q);
            if s.alt && !r.contains('.') {
                r.push('.');
            }
            r
        }
        'e' => {
            let p = s.precision.unwrap_or(6);
            let q = p.min(EXACT_DIGITS);
            let (m, e) = exp_parts(a, q);
            let mut m = zeros(m, p - q);
            if s.alt && !m.contains('.') {
                m.push('.');
            }
            c_exp(&m, e, upper)
        }
        _ => {
            // %g: precision P (0 means 1); style e if X < -4 or X >= P.
            // (Past the exact digits only zeros follow, which %g removes;
            // with `#` they are not written here.)
            let p = match s.precision {
                Some(0) => 1,
                Some(p) => p.min(EXACT_DIGITS),
                None => 6,
            };
            let (m, x) = exp_parts(a, p - 1);
            if x < -4 || x >= p as i32 {
                let mut m = m;
                if !s.alt {
                    strip_zeros(&mut m);
                }
                c_exp(&m, x, upper)
            } else {
                let mut r = format!("{:.*}", (p as i32 - 1 - x) as usize, a);
                if !s.alt {
                    strip_zeros(&mut r);
                }
                r
            }
        }
    }
}

fn pad(body: String, sign: &str, s: &Spec, numeric: bool) -> String {
    let len = sign.len() + body.chars().count();
    if len >= s.width {
        return format!("{sign}{body}");
    }
    let fill = s.width - len;
    if s.left {
        format!("{sign}{body}{}", " ".repeat(fill))
    } else if s.zero && numeric {
        format!("{sign}{}{body}", "0".repeat(fill))
    } else {
        format!("{}{sign}{body}", " ".repeat(fill))
    }
}

fn sign_of(neg: bool, s: &Spec) -> &'static str {
    if neg {
        "-"
    } else if s.plus {
        "+"
    } else if s.space {
        " "
    } else {
        ""
    }
}

/// Format a float with a float conversion (`%f %e %g`, upper-case too).
pub fn float(v: f64, s: &Spec) -> String {
    let neg = v.is_sign_negative();
    // glibc prints a NaN's sign too (x86's default NaN has it set: `-nan`).
    let sign = sign_of(neg, s);
    if !v.is_finite() {
        let t = if v.is_nan() { "nan" } else { "inf" };
        let t = if s.conv.is_ascii_uppercase() {
            t.to_uppercase()
        } else {
            t.to_string()
        };
        return pad(t, sign, s, false);
    }
    let body = float_body(v.abs(), s);
    pad(body, sign, s, true)
}

/// Format an integer with an integer conversion (`%d %i %u %x`).
pub fn int(v: i64, s: &Spec) -> String {
    let mut body = match s.conv {
        'x' => format!("{:x}", v),
        'X' => format!("{:X}", v),
        _ => v.unsigned_abs().to_string(),
    };
    if let Some(p) = s.precision {
        while body.len() < p {
            body.insert(0, '0');
        }
    }
    let sign = sign_of(v < 0 && !matches!(s.conv, 'x' | 'X'), s);
    let zero_ok = s.precision.is_none();
    let spec = Spec {
        zero: s.zero && zero_ok,
        ..s.clone()
    };
    pad(body, sign, &spec, true)
}

/// A value to format: C would take it as a double, an integer or a string.
#[derive(Clone, Copy, Debug)]
pub enum Arg<'a> {
    F(f64),
    I(i64),
    S(&'a str),
}

/// Format one value with one conversion, converting like C would
/// (an integer given to `%g` is promoted; a float given to `%d` truncated).
pub fn one(arg: Arg, s: &Spec) -> String {
    match (s.conv, arg) {
        ('s', Arg::S(t)) => pad(t.to_string(), "", s, false),
        ('s', Arg::F(f)) => pad(
            float(
                f,
                &Spec {
                    conv: 'g',
                    ..s.clone()
                },
            ),
            "",
            s,
            false,
        ),
        ('s', Arg::I(i)) => pad(i.to_string(), "", s, false),
        ('d' | 'i' | 'u' | 'x' | 'X', Arg::I(i)) => int(i, s),
        ('d' | 'i' | 'u' | 'x' | 'X', Arg::F(f)) => int(f as i64, s),
        (_, Arg::I(i)) => float(i as f64, s),
        (_, Arg::F(f)) => float(f, s),
        (_, Arg::S(t)) => pad(t.to_string(), "", s, false),
    }
}

/// `sprintf(fmt, args...)`; a format with fewer conversions than args
/// ignores the rest, one with more prints nothing for the missing ones.
pub fn sprintf(fmt: &[Piece], args: &[Arg]) -> String {
    let mut out = String::new();
    sprintf_into(&mut out, fmt, args);
    out
}

/// [`sprintf`], appended to `out`.
pub fn sprintf_into(out: &mut String, fmt: &[Piece], args: &[Arg]) {
    let mut k = 0;
    for p in fmt {
        match p {
            Piece::Text(t) => out.push_str(t),
            Piece::Conv(s) => {
                if let Some(a) = args.get(k) {
                    one_into(out, *a, s);
                }
                k += 1;
            }
        }
    }
}

/// [`one`], appended to `out`; the plain `%g` and `%d` of dumps (no flags,
/// no width) without building intermediate strings.
fn one_into(out: &mut String, arg: Arg, s: &Spec) {
    let plain = !(s.left || s.plus || s.space || s.zero || s.alt) && s.width == 0;
    match (plain, s.conv, arg) {
        (true, 'g', Arg::F(v)) if v.is_finite() => {
            let p = match s.precision {
                Some(0) => 1,
                Some(p) => p,
                None => 6,
            };
            if !g_plain_into(out, v, p) {
                out.push_str(&one(arg, s));
            }
        }
        (true, 'd' | 'i', Arg::I(i)) if s.precision.is_none() => {
            let _ = write!(out, "{i}");
        }
        _ => out.push_str(&one(arg, s)),
    }
}

/// Room for the digits of one number in the fast `%g` path.
struct Digits {
    b: [u8; 40],
    n: usize,
}

impl Write for Digits {
    fn write_str(&mut self, t: &str) -> std::fmt::Result {
        let t = t.as_bytes();
        let end = self.n + t.len();
        if end > self.b.len() {
            return Err(std::fmt::Error);
        }
        self.b[self.n..end].copy_from_slice(t);
        self.n = end;
        Ok(())
    }
}

/// Exact powers of ten as doubles (all of 10^0 ..= 10^22 are).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The `p` significant digits of `a` > 0 correctly rounded (as one
/// integer of p digits) and its decimal exponent X, when one scaling of
/// `a` by an exact power of ten decides them: the scaled double is within
/// half an ulp of the exact product, so unless that lies within an ulp of
/// a half-integer the rounding is the exact one. Near such a tie (and for
/// p > 15 or far exponents) None: the caller takes the exact path, which
/// also rounds exact ties to even, as glibc does. About ten times faster
/// than Rust's exact formatting, which often falls back to bignums.
fn scaled_digits(a: f64, p: usize) -> Option<(u64, i32)> {
    if !((1..=15).contains(&p) && a > 0.0 && a.is_finite()) {
        return None;
    }
    let (lo, hi) = (POW10[p - 1], POW10[p]);
    let mut e = a.log10().floor() as i32;
    // log10 can be one off near a power of ten: scale, and step e once.
    for _ in 0..2 {
        let k = p as i32 - 1 - e;
        let scaled = match k.unsigned_abs() as usize {
            m if m >= POW10.len() => return None,
            m if k >= 0 => a * POW10[m],
            m => a / POW10[m],
        };
        if scaled < lo {
            e -= 1;
            continue;
        }
        if scaled >= hi {
            e += 1;
            continue;
        }
        // scaled >= 1, so its fraction is exact.
        let whole = scaled.floor();
        let frac = scaled - whole;
        if (frac - 0.5).abs() <= scaled * f64::EPSILON {
            return None;
        }
        let mut n = whole as u64 + u64::from(frac > 0.5);
        let mut x = e;
        // Rounded up to 10^p (9.999996 -> 10.0000): one digit more.
        if n == hi as u64 {
            n /= 10;
            x += 1;
        }
        return Some((n, x));
    }
    None
}

/// The digits and exponent of `%.{p-1}e` of |v| from Rust's correctly
/// rounded formatting: (digit count, X).
fn exact_digits(v: f64, p: usize, digits: &mut [u8; 24]) -> Option<(usize, i32)> {
    let mut d = Digits { b: [0; 40], n: 0 };
    if p > 24 || write!(d, "{:.*e}", p - 1, v.abs()).is_err() {
        return None;
    }
    let text = &d.b[..d.n];
    let e = text.iter().position(|&c| c == b'e')?;
    let x = std::str::from_utf8(&text[e + 1..])
        .ok()
        .and_then(|t| t.parse::<i32>().ok())?;
    let mut nd = 0;
    for &c in &text[..e] {
        if c.is_ascii_digit() && nd < digits.len() {
            digits[nd] = c;
            nd += 1;
        }
    }
    Some((nd, x))
}

/// `%.{p}g` of a finite `v` with no flags and no width, appended to `out`;
/// false (nothing appended) if it does not fit the fast path. One correctly
/// rounded `%.{p-1}e` gives the P significant digits and the exponent X;
/// C's fixed style (used when -4 <= X < P) rounds at the same decimal
/// place, so it has the same digits, only laid out differently.
fn g_plain_into(out: &mut String, v: f64, p: usize) -> bool {
    // The p digits, without the point, and the exponent X.
    let mut digits = [0u8; 24];
    let (nd, x) = match scaled_digits(v.abs(), p) {
        Some((mut n, x)) => {
            for k in (0..p).rev() {
                digits[k] = b'0' + (n % 10) as u8;
                n /= 10;
            }
            (p, x)
        }
        None => match exact_digits(v, p, &mut digits) {
            Some(found) => found,
            None => return false,
        },
    };
    if nd != p {
        return false;
    }
    let trimmed = |ds: &[u8]| -> usize {
        let mut k = ds.len();
        while k > 0 && ds[k - 1] == b'0' {
            k -= 1;
        }
        k
    };
    let push = |out: &mut String, ds: &[u8]| {
        // ASCII digits only.
        out.extend(ds.iter().map(|&c| c as char));
    };
    if v.is_sign_negative() {
        out.push('-');
    }
    if x < -4 || x >= p as i32 {
        push(out, &digits[..1]);
        let rest = &digits[1..nd];
        let k = trimmed(rest);
        if k > 0 {
            out.push('.');
            push(out, &rest[..k]);
        }
        out.push('e');
        out.push(if x < 0 { '-' } else { '+' });
        if x.abs() < 10 {
            out.push('0');
        }
        let _ = write!(out, "{}", x.abs());
    } else if x >= 0 {
        let int = x as usize + 1;
        push(out, &digits[..int]);
        let frac = &digits[int..nd];
        let k = trimmed(frac);
        if k > 0 {
            out.push('.');
            push(out, &frac[..k]);
        }
    } else {
        out.push_str("0.");
        for _ in 0..(-x - 1) {
            out.push('0');
        }
        let k = trimmed(&digits[..nd]);
        push(out, &digits[..k]);
    }
    true
}

/// Convenience: format one float with a format string holding one conversion.
pub fn fmt_f64(fmt: &str, v: f64) -> String {
    match parse(fmt) {
        Ok(p) => sprintf(&p, &[Arg::F(v)]),
        Err(_) => v.to_string(),
    }
}

/// `%g` as C prints it: the default float format of dumps.
pub fn g(v: f64) -> String {
    float(v, &Spec::plain('g', None))
}

/// `{}` of a double in the {fmt} 7.1 LAMMPS 29Sep2021 bundles (its
/// messages): the shortest digits that read back as `v`, in fixed notation
/// when the first digit's decimal exponent is in -4..16 (`19`, `0.0001`,
/// `1000000000000000`), else as `d.ddde+XX` (`1e+16`, `1.5e-05`).
pub fn fmt_shortest(v: f64) -> String {
    let sign = if v.is_sign_negative() { "-" } else { "" };
    if v.is_nan() {
        return format!("{sign}nan");
    }
    if v.is_infinite() {
        return format!("{sign}inf");
    }
    if v == 0.0 {
        return format!("{sign}0");
    }
    // Rust's `{:e}` gives the same shortest round-trip digits: d.ddde±x.
    let e = format!("{:e}", v.abs());
    let (mantissa, exp) = e.split_once('e').expect("{:e} has an exponent");
    let exp: i32 = exp.parse().expect("{:e} exponent");
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    let n = digits.len() as i32;
    let body = if !(-4..16).contains(&exp) {
        let (first, rest) = digits.split_at(1);
        let dot = if rest.is_empty() { "" } else { "." };
        let esign = if exp < 0 { '-' } else { '+' };
        format!("{first}{dot}{rest}e{esign}{:02}", exp.abs())
    } else if exp < 0 {
        format!("0.{}{digits}", "0".repeat((-exp - 1) as usize))
    } else if exp + 1 >= n {
        format!("{digits}{}", "0".repeat((exp + 1 - n) as usize))
    } else {
        let (int, frac) = digits.split_at(exp as usize + 1);
        format!("{int}.{frac}")
    };
    format!("{sign}{body}")
}

#[cfg(test)]
#[allow(clippy::excessive_precision, clippy::approx_constant)]
mod tests {
    use super::*;

    #[test]
    fn fmt_shortest_matches_lammps_messages() {
        // What Debian's LAMMPS printed in fix halt's message for each value.
        for (v, text) in [
            (19.0, "19"),
            (0.1, "0.1"),
            (1e15, "1000000000000000"),
            (1e16, "1e+16"),
            (1.5e-5, "1.5e-05"),
            (0.0001, "0.0001"),
            (1.0 / 3.0, "0.3333333333333333"),
            (-0.0, "-0"),
            (123456789012345678.0, "1.2345678901234568e+17"),
            (2f64.powi(70), "1.1805916207174113e+21"),
            (1.25e100, "1.25e+100"),
            (3.5e-300, "3.5e-300"),
            (-2.5, "-2.5"),
            (1234567.125, "1234567.125"),
            (76278.8125, "76278.8125"),
            (0.0, "0"),
        ] {
            assert_eq!(fmt_shortest(v), text, "{v:e}");
        }
        assert_eq!(fmt_shortest(f64::INFINITY), "inf");
        assert_eq!(fmt_shortest(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn g_matches_c() {
        // Expected strings are what glibc's printf("%g") prints.
        assert_eq!(g(0.0), "0");
        assert_eq!(g(-0.0), "-0");
        assert_eq!(g(1e-5), "1e-05");
        assert_eq!(g(0.0001), "0.0001");
        assert_eq!(g(123456.0), "123456");
        assert_eq!(g(1234567.0), "1.23457e+06");
        assert_eq!(g(10.496003962585704), "10.496");
        assert_eq!(g(-5.9477028697485581), "-5.9477");
        assert_eq!(g(9.999995), "10");
        assert_eq!(g(1e100), "1e+100");
        assert_eq!(g(f64::NAN), "nan");
        assert_eq!(g(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn fast_plain_g_is_the_general_one() {
        // The dump fast path against the general path (itself checked
        // against glibc above) over magnitudes 1e-12 .. 1e12, both signs,
        // round numbers, halfway-looking values and every precision 1..17.
        let general = |v: f64, p: Option<usize>| {
            let spec = Spec::plain('g', p);
            (one(Arg::F(v), &spec), spec)
        };
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            9.999995,
            99999.95,
            0.0001,
            0.00009999995,
            123456.0,
        ];
        for _ in 0..20000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mant = (state >> 11) as f64 / (1u64 << 53) as f64;
            let exp = (state % 25) as i32 - 12;
            let sign = if state & 1 == 0 { 1.0 } else { -1.0 };
            values.push(sign * mant * 10f64.powi(exp));
            values.push(sign * (mant * 1e6).round() / 10f64.powi((state % 9) as i32));
        }
        for &v in &values {
            for p in [
                None,
                Some(0),
                Some(1),
                Some(3),
                Some(8),
                Some(12),
                Some(15),
                Some(17),
            ] {
                let (want, spec) = general(v, p);
                let mut got = String::new();
                one_into(&mut got, Arg::F(v), &spec);
                assert_eq!(got, want, "value {v:e} precision {p:?}");
            }
        }
        assert_eq!(
            sprintf(&parse("%d %g").unwrap(), &[Arg::I(-30000), Arg::F(0.5)]),
            "-30000 0.5"
        );
    }

    #[test]
    fn scaled_digits_are_the_exactly_rounded_ones() {
        // Against Rust's exact formatting (glibc's digits, tested above):
        // random values over 1e-14 .. 1e14, exact binary ties (n + 1/2,
        // quarters) and decimal near-ties such as 2.675 (stored just
        // below) at every precision 1..15; None only near a tie.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut values = vec![2.675, 1.005, 0.125, 0.375, 2.5, 9.5, 99999.95, 9.999995];
        for _ in 0..30000 {
            let r = next();
            let mant = (r >> 11) as f64 / (1u64 << 53) as f64;
            let exp = (r % 29) as i32 - 14;
            values.push(mant * 10f64.powi(exp));
            let n = (next() % 2_000_000) as f64;
            values.push(n + 0.5);
            values.push((n + 0.25) / 1e3);
            values.push(n / 1e3 + 0.0005);
        }
        let (mut fast, mut total) = (0usize, 0usize);
        for &v in values.iter().filter(|v| **v > 0.0) {
            for p in 1..=15 {
                let mut want = [0u8; 24];
                let (nd, x) = exact_digits(v, p, &mut want).unwrap();
                total += 1;
                if let Some((n, xs)) = scaled_digits(v, p) {
                    fast += 1;
                    let got = format!("{n:0p$}");
                    assert_eq!(got.as_bytes(), &want[..nd], "digits of {v:e} at {p}");
                    assert_eq!(xs, x, "exponent of {v:e} at {p}");
                }
            }
        }
        // The exact ties (a third of the random values at low precision)
        // go the exact way; nearly everything else is decided fast.
        assert!(fast * 10 > total * 8, "{fast} of {total} fast");
        assert_eq!(scaled_digits(2.5, 1), None, "an exact tie");
        assert_eq!(scaled_digits(9.999996, 6), Some((100000, 1)), "carry");
        assert_eq!(scaled_digits(1e-30, 6), None, "out of the table");
    }

    #[test]
    fn widths_and_flags() {
        assert_eq!(fmt_f64("%12.8g", 912121.8), "    912121.8");
        assert_eq!(fmt_f64("%12.8g", 0.0), "           0");
        assert_eq!(fmt_f64("%-1.16e", 21.1), "2.1100000000000001e+01");
        assert_eq!(fmt_f64("%-1.16e", -50.0), "-5.0000000000000000e+01");
        assert_eq!(fmt_f64("%.15g", 3.141592653589), "3.141592653589");
        assert_eq!(fmt_f64("%.15g", 0.1 + 0.2), "0.3");
        assert_eq!(fmt_f64("%.17g", 0.1 + 0.2), "0.30000000000000004");
        assert_eq!(fmt_f64("%08.3f", -3.14159), "-003.142");
        assert_eq!(fmt_f64("%+.2e", 12345.0), "+1.23e+04");
        assert_eq!(fmt_f64("%#.3g", 1.0), "1.00");
        let p = parse("%8d").unwrap();
        assert_eq!(sprintf(&p, &[Arg::I(30000)]), "   30000");
        let p = parse("%-5d|%s|%5.1f%%").unwrap();
        assert_eq!(
            sprintf(&p, &[Arg::I(-7), Arg::S("ab"), Arg::F(2.25)]),
            "-7   |ab|  2.2%"
        );
    }
}
