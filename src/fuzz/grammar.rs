//! Hostile inputs made from real ones: scripts built from the commands and
//! arguments of the project's own scripts, with numbers, quotes,
//! substitutions, continuations and bytes a careless or malicious user
//! might write; binary files mutated inside their checksummed frame.

/// splitmix64: small, fast, and the same inputs for the same seed.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9e37_79b9_7f4a_7c15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
    pub fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
    pub fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Numbers where parsers and allocators break.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-0.0",
    "1",
    "-1",
    "2",
    "0.5",
    "1e308",
    "-1e308",
    "1e309",
    "1e-308",
    "4.9e-324",
    "1e-320",
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "INF",
    "Infinity",
    "1e9",
    "1e10",
    "-1e9",
    "100000000000",
    "2147483647",
    "2147483648",
    "-2147483648",
    "-2147483649",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775808",
    "18446744073709551616",
    "1e18",
    "1e19",
    "0x10",
    "1e",
    "e5",
    ".",
    "-",
    "+",
    "1.5.5",
    "1,5",
    "00000000000000000000000000001",
    "1e+400",
    "3.4028236e38",
    "1.7976931348623157e308",
    "2.2250738585072014e-308",
];

/// Formula atoms and operators of LAMMPS's equal-style language.
const FUNCS1: &[&str] = &[
    "sqrt", "exp", "ln", "log", "abs", "sin", "cos", "tan", "asin", "acos", "atan", "ceil",
    "floor", "round",
];
const FUNCS_N: &[(&str, usize)] = &[
    ("atan2", 2),
    ("random", 3),
    ("normal", 3),
    ("ternary", 3),
    ("ramp", 2),
    ("stagger", 2),
    ("logfreq", 3),
    ("logfreq2", 3),
    ("logfreq3", 3),
    ("stride", 3),
    ("stride2", 6),
    ("vdisplace", 2),
    ("swiggle", 3),
    ("cwiggle", 3),
    ("step", 1),
    ("slope", 1),
];
const GROUP_FUNCS: &[&str] = &[
    "count(all)",
    "mass(all)",
    "ke(all)",
    "gyration(all)",
    "xcm(all,x)",
    "xcm(all,z)",
    "vcm(all,y)",
    "fcm(all,z)",
    "bound(all,xmin)",
    "bound(all,zmax)",
    "angmom(all,x)",
    "torque(all,y)",
    "inertia(all,xx)",
    "omega(all,z)",
    "count(none)",
    "count(all,box)",
    "mass(nogroup)",
    "xcm(all,w)",
    "bound(all)",
];
const THERMO_WORDS: &[&str] = &[
    "step",
    "atoms",
    "ke",
    "pe",
    "etotal",
    "temp",
    "press",
    "time",
    "dt",
    "cpu",
    "vol",
    "lx",
    "ly",
    "lz",
    "xlo",
    "xhi",
    "zlo",
    "zhi",
    "elapsed",
    "elaplong",
    "PI",
    "version",
    "tpcpu",
    "spcpu",
    "cpuremain",
    "part",
    "timeremain",
];
const BINOPS: &[&str] = &[
    "+", "-", "*", "/", "^", "%", "==", "!=", "<", "<=", ">", ">=", "&&", "||", "|^",
];

/// Lines made from nothing but the grammar.
const TEMPLATES: &[&str] = &[
    "variable @V equal @E",
    "variable @V atom @E",
    "variable @V string @W",
    "variable @V index @W @W @W",
    "variable @V delete",
    "variable @V internal @N",
    "print \"$(@E)\"",
    "print \"${@V} $@C\"",
    "print @W screen no",
    "print \"\"\"@W\n@W\"\"\"",
    "thermo_style custom step atoms ke v_@V",
    "thermo @N",
    "thermo_modify lost @W norm @W",
    "fix h all halt @N v_@V > @N error soft",
    "fix v all viscous @N",
    "fix g all gravity @N vector @N @N @N",
    "fix 1 all nve/sphere",
    "unfix @W",
    "neighbor @N bin",
    "neigh_modify delay @N every @N check @W",
    "timestep @N",
    "run @N",
    "run @N upto",
    "region @V block @N @N @N @N @N @N units box",
    "region @V union 2 @W @W",
    "create_box @N @W",
    "create_atoms 1 random @N @N @W",
    "create_atoms 1 single @N @N @N",
    "set type 1 diameter @N density @N",
    "set atom @N diameter @N",
    "pair_style gran/hertz/history @N @N @N @N @N @N",
    "pair_coeff * *",
    "fix w all wall/gran/region hertz/history @N @N @N @N @N @N region @W",
    "dump d all custom @N d.dump id x y z v_@V",
    "dump_modify d format float @W",
    "write_restart r.restart",
    "read_restart r.restart",
    "restart @N a.restart b.restart",
    "include @W",
    "log l.log append",
    "echo @W",
    "boundary @W @W @W",
    "units @W",
    "clear",
    "label @W",
    "jump SELF @W",
];

/// What the generator knows: the corpus scripts and their words.
pub struct Grammar {
    pub scripts: Vec<String>,
    lines: Vec<String>,
    words: Vec<String>,
    vars: Vec<String>,
}

impl Grammar {
    pub fn new(scripts: Vec<String>) -> Self {
        let mut lines = Vec::new();
        let mut words = Vec::new();
        let mut vars = vec!["a".to_string(), "x".to_string()];
        for s in &scripts {
            let all = crate::input::lines::logical_lines(s);
            // A generated seed (8000 chained variables) would crowd out
            // the real scripts' words and names.
            if all.len() > 1000 {
                continue;
            }
            for l in all {
                let w: Vec<&str> = l.text.split_whitespace().collect();
                if w.is_empty() || w[0].starts_with('#') {
                    continue;
                }
                if w[0] == "variable" && w.len() > 1 {
                    vars.push(w[1].to_string());
                }
                // (A seed's 400 kB formula is kept as a line, not as a word
                // to repeat.)
                words.extend(w.iter().filter(|s| s.len() <= 200).map(|s| s.to_string()));
                lines.push(l.text);
            }
        }
        words.sort();
        words.dedup();
        vars.sort();
        vars.dedup();
        if lines.is_empty() {
            lines.push("units si".into());
            words.push("si".into());
        }
        Grammar {
            scripts,
            lines,
            words,
            vars,
        }
    }

    fn number(&self, r: &mut Rng) -> String {
        match r.below(4) {
            0 => format!("{}", r.below(100)),
            1 => format!("{:e}", f64::from_bits(r.next_u64())),
            _ => r.pick(NUMBERS).to_string(),
        }
    }

    /// A random equal-style formula.
    pub fn expr(&self, r: &mut Rng, depth: usize) -> String {
        if depth == 0 || r.chance(3) {
            return match r.below(6) {
                0 | 1 => self.number(r),
                2 => format!("v_{}", r.pick(&self.vars)),
                3 => r.pick(THERMO_WORDS).to_string(),
                4 => r.pick(GROUP_FUNCS).to_string(),
                _ => format!("${{{}}}", r.pick(&self.vars)),
            };
        }
        let d = depth - 1;
        match r.below(7) {
            0 => format!("({})", self.expr(r, d)),
            1 => format!("-{}", self.expr(r, d)),
            2 => format!("!{}", self.expr(r, d)),
            3 => format!("{}({})", r.pick(FUNCS1), self.expr(r, d)),
            4 => {
                let (f, n) = *r.pick(FUNCS_N);
                let n = if r.chance(8) { r.below(5) } else { n };
                let args: Vec<String> = (0..n).map(|_| self.expr(r, d)).collect();
                format!("{f}({})", args.join(","))
            }
            5 => format!("$({})", self.expr(r, d)),
            _ => format!("{}{}{}", self.expr(r, d), r.pick(BINOPS), self.expr(r, d)),
        }
    }

    fn fill(&self, r: &mut Rng, t: &str) -> String {
        let mut out = String::new();
        let mut rest = t;
        while let Some(k) = rest.find('@') {
            out.push_str(&rest[..k]);
            let tag = rest[k + 1..].chars().next().unwrap_or(' ');
            out.push_str(&match tag {
                'V' => r.pick(&self.vars).clone(),
                'E' => {
                    let d = 1 + r.below(5);
                    self.expr(r, d)
                }
                'N' => self.number(r),
                'W' => r.pick(&self.words).clone(),
                'C' => ((b'a' + r.below(26) as u8) as char).to_string(),
                _ => String::new(),
            });
            rest = &rest[k + 1 + tag.len_utf8().min(rest.len() - k - 1)..];
        }
        out.push_str(rest);
        out
    }

    fn line(&self, r: &mut Rng) -> String {
        if r.chance(2) {
            r.pick(&self.lines).clone()
        } else {
            let t = *r.pick(TEMPLATES);
            self.fill(r, t)
        }
    }

    /// One hostile script, as bytes (they need not be UTF-8).
    pub fn script(&self, r: &mut Rng) -> Vec<u8> {
        let mut lines: Vec<String> = if r.chance(5) || self.scripts.is_empty() {
            (0..1 + r.below(30)).map(|_| self.line(r)).collect()
        } else {
            let k = r.below(self.scripts.len());
            crate::input::lines::logical_lines(&self.scripts[k])
                .into_iter()
                .map(|l| l.text)
                .collect()
        };
        for _ in 0..1 + r.below(8) {
            self.mutate_lines(r, &mut lines);
            // Inputs stay within a few MB however the mutations compound.
            let mut total = 0;
            lines.retain(|l| {
                total += l.len() + 1;
                total <= 4 << 20
            });
        }
        let mut text = lines.join(if r.chance(10) { "\r\n" } else { "\n" });
        text.push('\n');
        let mut bytes = text.into_bytes();
        if r.chance(6) {
            for _ in 0..1 + r.below(4) {
                mutate_bytes(r, &mut bytes);
            }
        }
        bytes.truncate(1 << 20);
        bytes
    }

    fn mutate_lines(&self, r: &mut Rng, lines: &mut Vec<String>) {
        if lines.is_empty() {
            lines.push(self.line(r));
            return;
        }
        let i = r.below(lines.len());
        match r.below(16) {
            0 => lines.insert(i, self.line(r)),
            1 => {
                lines.remove(i);
            }
            2 => {
                let l = lines[i].clone();
                lines.insert(r.below(lines.len()), l);
            }
            3 => {
                let j = r.below(lines.len());
                lines.swap(i, j);
            }
            // A word of the line replaced: a number, a word, a substitution.
            4..=8 => {
                let mut w: Vec<String> = lines[i].split(' ').map(String::from).collect();
                let k = r.below(w.len());
                w[k] = match r.below(6) {
                    0 | 1 => self.number(r),
                    2 => r.pick(&self.words).clone(),
                    3 => format!("$({})", self.expr(r, 3)),
                    4 => format!("${{{}}}", r.pick(&self.vars)),
                    _ => format!("{}${}", w[k], (b'a' + r.below(26) as u8) as char),
                };
                lines[i] = w.join(" ");
            }
            9 => {
                // Quotes, balanced or not.
                let q = *r.pick(&["\"", "'", "\"\"\"", "\"'", "'\""]);
                let mut w: Vec<String> = lines[i].split(' ').map(String::from).collect();
                let k = r.below(w.len());
                let close = if r.chance(3) { "" } else { q };
                w[k] = format!("{q}{}{close}", w[k]);
                lines[i] = w.join(" ");
            }
            10 => {
                // A continuation in the middle of a line.
                let l = &lines[i];
                let mut k = r.below(l.len() + 1);
                while !l.is_char_boundary(k) {
                    k -= 1;
                }
                lines[i] = format!("{} &\n{}", &l[..k], &l[k..]);
            }
            11 => {
                // Deep nesting: parentheses or immediate variables.
                let d = match r.below(3) {
                    0 => r.below(50),
                    1 => 1990 + r.below(20),
                    _ => r.below(300_000),
                };
                let e = if r.chance(2) {
                    format!("{}1{}", "(".repeat(d), ")".repeat(d))
                } else {
                    format!("{}1{}", "$(".repeat(d.min(5000)), ")".repeat(d.min(5000)))
                };
                lines.insert(i, format!("variable {} equal {e}", r.pick(&self.vars)));
            }
            12 => {
                // A very long line.
                let w = r.pick(&self.words).clone();
                let n = (100 + r.below(200_000)).min((1 << 20) / (w.len() + 1));
                lines[i] = format!("{} {}", lines[i], vec![w; n / 4 + 1].join(" "));
            }
            13 => {
                // Variables that refer to each other or themselves.
                let a = r.pick(&self.vars).clone();
                let b = r.pick(&self.vars).clone();
                lines.insert(i, format!("variable {a} equal v_{b}+1"));
                if r.chance(2) {
                    lines.insert(i, format!("variable {b} equal v_{a}*2"));
                }
                lines.insert(i + 1, format!("print \"${{{a}}}\""));
            }
            14 => lines.insert(i, format!("print \"$({})\"", self.expr(r, 6))),
            _ => {
                let n = r.below(3);
                lines.insert(i, format!("run {}", ["0", "1", "10"][n]));
            }
        }
    }
}

/// Byte-level damage: flips, insertions (NUL, invalid UTF-8, CR),
/// deletions, truncation, duplication.
pub fn mutate_bytes(r: &mut Rng, b: &mut Vec<u8>) {
    if b.is_empty() {
        b.push(r.next_u64() as u8);
        return;
    }
    let i = r.below(b.len());
    match r.below(8) {
        0 => b[i] ^= 1 << r.below(8),
        1 => b[i] = r.next_u64() as u8,
        2 => b.insert(
            i,
            *r.pick(&[0u8, 0xff, 0xc3, 0x80, b'\r', b'\n', b'&', b'$']),
        ),
        3 => {
            let n = r.below(16).min(b.len() - i);
            b.drain(i..i + n);
        }
        4 => b.truncate(i),
        5 => {
            let n = r.below(64).min(b.len() - i);
            let piece: Vec<u8> = b[i..i + n].to_vec();
            let at = r.below(b.len());
            b.splice(at..at, piece);
        }
        6 => {
            // An interesting 8-byte word (lengths, counts, floats).
            let any = r.next_u64();
            let w: u64 = *r.pick(&[
                0,
                1,
                u64::MAX,
                u64::MAX / 2,
                1 << 31,
                1 << 32,
                1 << 40,
                f64::NAN.to_bits(),
                f64::INFINITY.to_bits(),
                (-0.0f64).to_bits(),
                1e308f64.to_bits(),
                any,
            ]);
            let n = 8.min(b.len() - i);
            b[i..i + n].copy_from_slice(&w.to_le_bytes()[..n]);
        }
        _ => {
            let w = (r.below(300) as u32).to_le_bytes();
            let n = 4.min(b.len() - i);
            b[i..i + n].copy_from_slice(&w[..n]);
        }
    }
}

/// A text file (a dump) damaged line by line and byte by byte.
pub fn mutate_text(r: &mut Rng, text: &[u8]) -> Vec<u8> {
    let mut lines: Vec<Vec<u8>> = text.split(|&c| c == b'\n').map(|l| l.to_vec()).collect();
    for _ in 0..1 + r.below(6) {
        let i = r.below(lines.len());
        match r.below(7) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(r.below(lines.len()), l);
            }
            2 | 3 => {
                // A field replaced by a hostile number.
                let s = String::from_utf8_lossy(&lines[i]).to_string();
                let mut w: Vec<String> = s.split(' ').map(String::from).collect();
                let k = r.below(w.len());
                w[k] = r.pick(NUMBERS).to_string();
                lines[i] = w.join(" ").into_bytes();
            }
            4 => {
                let mut l = lines[i].clone();
                mutate_bytes(r, &mut l);
                lines[i] = l;
            }
            5 => lines.truncate(i + 1),
            _ => {
                let s = String::from_utf8_lossy(&lines[i]).to_string();
                lines[i] = format!("{s} {}", r.pick(NUMBERS)).into_bytes();
            }
        }
        if lines.is_empty() {
            lines.push(Vec::new());
        }
    }
    let mut out = lines.join(&b'\n');
    if r.chance(8) {
        mutate_bytes(r, &mut out);
    }
    out
}

/// A framed binary file (restart, checkpoint): mostly its payload
/// mutated and framed again with a correct length and checksum, so that
/// the decoder and what reads the decoded state are reached; sometimes
/// the frame itself.
pub fn mutate_framed(r: &mut Rng, file: &[u8]) -> Vec<u8> {
    const HEADER: usize = 24;
    let mut out = file.to_vec();
    if file.len() < HEADER || r.chance(8) {
        for _ in 0..1 + r.below(4) {
            mutate_bytes(r, &mut out);
        }
        return out;
    }
    let mut payload = file[HEADER..].to_vec();
    for _ in 0..1 + r.below(4) {
        // Mostly in place, so that what follows still decodes.
        if r.chance(4) || payload.is_empty() {
            mutate_bytes(r, &mut payload);
        } else {
            let i = r.below(payload.len());
            match r.below(4) {
                0 => payload[i] ^= 1 << r.below(8),
                1 => payload[i] = r.next_u64() as u8,
                2 => {
                    let w = [
                        0u64,
                        1,
                        u64::MAX,
                        1 << 32,
                        f64::NAN.to_bits(),
                        1e300f64.to_bits(),
                    ];
                    let w = w[r.below(w.len())].to_le_bytes();
                    let n = 8.min(payload.len() - i);
                    payload[i..i + n].copy_from_slice(&w[..n]);
                }
                _ => {
                    let n = 4.min(payload.len() - i);
                    let w = (r.below(5000) as u32).to_le_bytes();
                    payload[i..i + n].copy_from_slice(&w[..n]);
                }
            }
        }
    }
    out.truncate(HEADER);
    out[12..20].copy_from_slice(&(payload.len() as u64).to_le_bytes());
    let mut c = flate2::Crc::new();
    c.update(&payload);
    out[20..24].copy_from_slice(&c.sum().to_le_bytes());
    out.extend_from_slice(&payload);
    out
}
