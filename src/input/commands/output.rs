//! Output: `thermo`, `thermo_style`, `thermo_modify`, `dump`,
//! `dump_modify`, `undump`, `print`, `log`, `echo`.

use super::super::variable::Style;
use super::super::{CmdResult, Interpreter};
use crate::cformat;
use crate::engine::system::LostPolicy;
use crate::output::dump_custom::{DumpCustom, Sort};
use crate::output::thermo::{keyword_info, Thermo};

use super::{illegal, yes_no};
pub use crate::args::inumeric;

impl Interpreter {
    pub(super) fn thermo_cmd(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("thermo"));
        }
        let n = inumeric(a[0])?;
        if n < 0 {
            return Err(illegal("thermo"));
        }
        self.thermo.every = n;
        Ok(())
    }

    pub(super) fn thermo_style(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("thermo_style"));
        }
        let keys: Vec<String> = match a[0] {
            "one" => ["step", "temp", "epair", "emol", "etotal", "press"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            "custom" => {
                if a.len() < 2 {
                    return Err(illegal("thermo_style"));
                }
                a[1..].iter().map(|s| s.to_string()).collect()
            }
            "multi" | "yaml" => {
                return Err(format!("Thermo_style {} is not supported by lmpgran", a[0]))
            }
            _ => return Err(illegal("thermo_style")),
        };
        for k in &keys {
            if keyword_info(k).is_none() {
                return Err(format!(
                    "Unknown keyword '{k}' in thermo_style custom command"
                ));
            }
        }
        if self.thermo_lost_reset_warned {
            self.log
                .warning("New thermo_style command, previous thermo_modify settings will be lost");
        }
        self.thermo_lost_reset_warned = false;
        let every = self.thermo.every;
        self.vars.thermo = Default::default();
        self.thermo = Thermo::custom(keys);
        self.thermo.every = every;
        self.sys.scene.lost = LostPolicy::Error;
        // A new thermo style is a new LAMMPS Thermo: it warns of lost atoms
        // again (its `lostbefore` starts unset).
        self.sys.state.lost_warned = false;
        Ok(())
    }

    pub(super) fn thermo_modify(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("thermo_modify"));
        }
        self.thermo_lost_reset_warned = true;
        let mut i = 0;
        while i < a.len() {
            let need = |n: usize| {
                if i + n < a.len() {
                    Ok(())
                } else {
                    Err(illegal("thermo_modify"))
                }
            };
            match a[i] {
                "lost" => {
                    need(1)?;
                    self.sys.scene.lost = match a[i + 1] {
                        "ignore" => LostPolicy::Ignore,
                        "warn" => LostPolicy::Warn,
                        "error" => LostPolicy::Error,
                        _ => return Err(illegal("thermo_modify")),
                    };
                    i += 2;
                }
                "lost/bond" | "warn" | "line" => {
                    need(1)?;
                    i += 2;
                }
                "norm" => {
                    need(1)?;
                    self.thermo.norm = yes_no(a[i + 1], "thermo_modify")?;
                    i += 2;
                }
                "flush" => {
                    need(1)?;
                    self.thermo.flush = yes_no(a[i + 1], "thermo_modify")?;
                    self.log.flush = self.thermo.flush;
                    i += 2;
                }
                "format" => {
                    need(1)?;
                    match a[i + 1] {
                        "none" => {
                            let n = self.thermo.keywords.len();
                            self.thermo.format_line = None;
                            self.thermo.format_int = None;
                            self.thermo.format_float = None;
                            self.thermo.format_column = vec![None; n];
                            i += 2;
                        }
                        k => {
                            need(2)?;
                            let f = a[i + 2].to_string();
                            match k {
                                "line" => self.thermo.format_line = Some(f),
                                "int" => self.thermo.format_int = Some(f),
                                "float" => self.thermo.format_float = Some(f),
                                n => {
                                    let col = inumeric(n)?;
                                    if col < 1 || col as usize > self.thermo.keywords.len() {
                                        return Err(illegal("thermo_modify"));
                                    }
                                    self.thermo.format_column[col as usize - 1] = Some(f);
                                }
                            }
                            i += 3;
                        }
                    }
                }
                "temp" | "press" => {
                    return Err(format!(
                        "thermo_modify {} is not supported by lmpgran",
                        a[i]
                    ))
                }
                _ => return Err(illegal("thermo_modify")),
            }
        }
        Ok(())
    }

    pub(super) fn dump(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 5 {
            return Err(illegal("dump"));
        }
        if !self.box_exists() {
            return Err("Dump command before simulation box is defined".into());
        }
        let (id, group, style) = (a[0], a[1], a[2]);
        if self.dumps.iter().any(|d| d.id == id) {
            return Err(format!("Reuse of dump ID {id}"));
        }
        if group != "all" {
            return Err("Could not find dump group ID".into());
        }
        match style {
            "custom" | "custom/gz" => {}
            "atom" | "xyz" | "local" | "image" | "movie" | "cfg" | "atom/gz" | "xyz/gz"
            | "netcdf" | "h5md" | "yaml" => {
                return Err(format!(
                    "Dump style {style} is valid in LAMMPS but not supported by lmpgran"
                ))
            }
            _ => return Err(format!("Unrecognized dump style '{style}'")),
        }
        let every = inumeric(a[3])?;
        if every <= 0 {
            return Err(illegal("dump"));
        }
        if a.len() < 6 {
            return Err(illegal("dump custom"));
        }
        let labels: Vec<String> = a[5..].iter().map(|s| s.to_string()).collect();
        let d = DumpCustom::new(id.into(), every, a[4].into(), labels)?;
        for v in d.variables() {
            match self.vars.find(&v) {
                Some(Style::Atom(_)) | Some(Style::Equal(_)) => {}
                Some(_) => {
                    return Err(format!(
                        "Dump custom variable {v} is not atom-style variable"
                    ))
                }
                None => return Err(format!("Could not find dump custom variable name {v}")),
            }
        }
        self.dumps.push(d);
        self.vars.dump_ids = self.dumps.iter().map(|d| d.id.clone()).collect();
        Ok(())
    }

    pub(super) fn dump_modify(&mut self, a: &[&str]) -> CmdResult {
        if a.len() < 2 {
            return Err(illegal("dump_modify"));
        }
        let d = self
            .dumps
            .iter_mut()
            .find(|d| d.id == a[0])
            .ok_or("Could not find dump_modify ID")?;
        let mut i = 1;
        while i < a.len() {
            let v = *a.get(i + 1).ok_or_else(|| illegal("dump_modify"))?;
            match a[i] {
                "format" => match v {
                    "none" => {
                        d.format_line = None;
                        d.format_int = None;
                        d.format_float = None;
                        d.format_column.iter_mut().for_each(|c| *c = None);
                        i += 2;
                    }
                    k => {
                        let f = a
                            .get(i + 2)
                            .ok_or_else(|| illegal("dump_modify"))?
                            .to_string();
                        cformat::parse(&f).map_err(|e| format!("Dump_modify format: {e}"))?;
                        match k {
                            "line" => d.format_line = Some(f),
                            "int" => d.format_int = Some(f),
                            "float" => d.format_float = Some(f),
                            n => {
                                let col = inumeric(n)?;
                                if col < 1 || col as usize > d.columns.len() {
                                    return Err(illegal("dump_modify"));
                                }
                                d.format_column[col as usize - 1] = Some(f);
                            }
                        }
                        i += 3;
                    }
                },
                "sort" => {
                    d.sort = match v {
                        "off" => Sort::Off,
                        "id" => Sort::Id { descending: false },
                        n => {
                            let c = inumeric(n)?;
                            if c == 0 || c.unsigned_abs() as usize > d.columns.len() {
                                return Err(illegal("dump_modify"));
                            }
                            Sort::Column {
                                index: c.unsigned_abs() as usize - 1,
                                descending: c < 0,
                            }
                        }
                    };
                    i += 2;
                }
                "every" => {
                    let n = inumeric(v)?;
                    if n <= 0 {
                        return Err(illegal("dump_modify"));
                    }
                    d.every = n;
                    i += 2;
                }
                "first" => {
                    d.first = yes_no(v, "dump_modify")?;
                    i += 2;
                }
                "flush" => {
                    d.flush = yes_no(v, "dump_modify")?;
                    i += 2;
                }
                "append" => {
                    d.append = yes_no(v, "dump_modify")?;
                    i += 2;
                }
                k => {
                    return Err(format!(
                        "dump_modify keyword {k} is not supported by lmpgran"
                    ))
                }
            }
        }
        Ok(())
    }

    pub(super) fn undump(&mut self, a: &[&str]) -> CmdResult {
        if a.len() != 1 {
            return Err(illegal("undump"));
        }
        let pos = self
            .dumps
            .iter()
            .position(|d| d.id == a[0])
            .ok_or("Could not find undump ID")?;
        let mut d = self.dumps.remove(pos);
        self.vars.dump_ids = self.dumps.iter().map(|d| d.id.clone()).collect();
        d.close();
        Ok(())
    }

    pub(super) fn print(&mut self, a: &[&str]) -> CmdResult {
        if a.is_empty() {
            return Err(illegal("print"));
        }
        let mut i = 1;
        let mut file: Option<(String, bool)> = None;
        let mut screen = true;
        while i < a.len() {
            let v = a.get(i + 1).ok_or_else(|| illegal("print"))?;
            match a[i] {
                "file" | "append" => file = Some((v.to_string(), a[i] == "append")),
                "screen" => screen = yes_no(v, "print")?,
                "universe" => {
                    yes_no(v, "print")?;
                }
                _ => return Err(illegal("print")),
            }
            i += 2;
        }
        // print substitutes variables in its text, quoted or not.
        let echo = (self.log.echo_screen, self.log.echo_log);
        (self.log.echo_screen, self.log.echo_log) = (false, false);
        let body = self.substitute_all(a[0]);
        (self.log.echo_screen, self.log.echo_log) = echo;
        let text = format!("{}\n", body?);
        if screen {
            self.log.msg(&text);
        } else if let Some(l) = &mut self.log.logfile {
            use std::io::Write;
            let _ = l.write_all(text.as_bytes());
        }
        if let Some((path, append)) = file {
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create(true)
                .append(append)
                .truncate(!append)
                .open(&path)
                .map_err(|e| {
                    format!(
                        "Cannot open print file {path}: {}",
                        crate::error::sys_error(&e)
                    )
                })?;
            f.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    pub(super) fn log_cmd(&mut self, a: &[&str]) -> CmdResult {
        match a {
            ["none"] => {
                self.log.logfile = None;
                Ok(())
            }
            [f] => self.log.open_log(f, false),
            [f, "append"] => self.log.open_log(f, true),
            _ => Err(illegal("log")),
        }
    }

    pub(super) fn echo(&mut self, a: &[&str]) -> CmdResult {
        let (s, l) = match a {
            ["none"] => (false, false),
            ["screen"] => (true, false),
            ["log"] => (false, true),
            ["both"] => (true, true),
            _ => return Err(illegal("echo")),
        };
        self.log.echo_screen = s;
        self.log.echo_log = l;
        Ok(())
    }
}
