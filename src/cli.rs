//! Command line: LAMMPS's own flags (`-in`, `-var`, `-log`, `-screen`,
//! `-echo`, ...), `--plan`, and the `diff` subcommand.

use crate::input::variable::Style;
use crate::input::Interpreter;
use crate::output::log::Log;
use std::io::{Read, Write};

/// `eprintln!` that never panics: stderr may be a closed pipe too.
macro_rules! say {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

const USAGE: &str = "\
Usage: lmpgran [-in FILE] [-var NAME VALUE ...] [-log FILE|none] [-screen FILE|none]
               [-echo none|screen|log|both] [-sf S] [-pk ...] [-nocite] [--plan]
               [-checkpoint FILE [-checkpoint-every N|30s|10m]] [-resume FILE]
       lmpgran diff A.dump B.dump [--match-positions] [--json]
       lmpgran sweep plan|run|collect GRID.csv --script FILE --out DIR ... (--help)
       lmpgran analyze flow|beverloo|profile|temperature|waves|render ... (--help)
Without -in the script is read from standard input.";

pub fn main() -> i32 {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(|s| s.as_str()) == Some("diff") {
        return crate::diff::cli(&args[1..]);
    }
    if args.get(1).map(|s| s.as_str()) == Some("fuzz") {
        return crate::fuzz::cli(&args[2..]);
    }
    if args.get(1).map(|s| s.as_str()) == Some("sweep") {
        return crate::sweep::cli(&args[1..]);
    }
    if args.get(1).map(|s| s.as_str()) == Some("analyze") {
        return crate::analyze::cli(&args[1..]);
    }
    match run_script(&args[1..]) {
        Ok(()) => 0,
        Err(code) => code,
    }
}

/// A clap parse failure of a subcommand, written like every other error
/// (`ERROR: analyze: unexpected argument ...`, usage and hint kept);
/// `--help` and `--version` go to standard output as clap writes them.
/// The exit status: `code` for an error, 0 for help.
pub fn clap_failure(e: &clap::Error, what: &str, code: i32) -> i32 {
    if !e.use_stderr() {
        let _ = e.print();
        return 0;
    }
    let text = e.render().to_string();
    let text = text.strip_prefix("error: ").unwrap_or(&text);
    let _ = write!(std::io::stderr(), "ERROR: {what}: {text}");
    code
}

fn run_script(args: &[String]) -> Result<(), i32> {
    let mut input: Option<String> = None;
    let mut vars: Vec<(String, Vec<String>)> = Vec::new();
    let mut logfile = Some("log.lammps".to_string());
    let mut screen: Option<Option<String>> = None;
    let mut echo: Option<String> = None;
    let mut plan = false;
    let mut checkpoint: Option<String> = None;
    let mut checkpoint_every: Option<crate::checkpoint::Every> = None;
    let mut resume: Option<String> = None;
    let mut ignored: Vec<String> = Vec::new();
    let mut i = 0;
    let need = |i: usize, flag: &str| -> Result<String, i32> {
        args.get(i + 1).cloned().ok_or_else(|| {
            say!("ERROR: Invalid command-line argument: {flag} needs a value\n{USAGE}");
            1
        })
    };
    while i < args.len() {
        let a = args[i].as_str();
        match a {
            "-in" | "-i" => {
                input = Some(need(i, a)?);
                i += 2;
            }
            "-var" | "-v" => {
                let name = need(i, a)?;
                let mut vals = Vec::new();
                let mut k = i + 2;
                while k < args.len() && !args[k].starts_with('-') {
                    vals.push(args[k].clone());
                    k += 1;
                }
                if vals.is_empty() {
                    say!("ERROR: Invalid command-line argument: -var {name} needs a value");
                    return Err(1);
                }
                vars.push((name, vals));
                i = k;
            }
            "-log" | "-l" => {
                let f = need(i, a)?;
                logfile = if f == "none" { None } else { Some(f) };
                i += 2;
            }
            "-screen" | "-sc" => {
                let f = need(i, a)?;
                screen = Some(if f == "none" { None } else { Some(f) });
                i += 2;
            }
            "-echo" | "-e" => {
                echo = Some(need(i, a)?);
                i += 2;
            }
            "-sf" | "-suffix" => {
                ignored.push(format!("{a} {}", need(i, a)?));
                i += 2;
            }
            "-pk" | "-package" => {
                let mut k = i + 1;
                let mut words = vec![a.to_string()];
                while k < args.len() && !args[k].starts_with('-') {
                    words.push(args[k].clone());
                    k += 1;
                }
                ignored.push(words.join(" "));
                i = k;
            }
            "-nocite" | "-nc" | "-nonbuf" | "-nb" => {
                ignored.push(a.to_string());
                i += 1;
            }
            "-checkpoint" => {
                checkpoint = Some(need(i, a)?);
                i += 2;
            }
            "-checkpoint-every" => {
                match crate::checkpoint::Every::parse(&need(i, a)?) {
                    Ok(e) => checkpoint_every = Some(e),
                    Err(m) => {
                        say!("ERROR: {m}");
                        return Err(1);
                    }
                }
                i += 2;
            }
            "-resume" => {
                resume = Some(need(i, a)?);
                i += 2;
            }
            "--plan" | "-plan" => {
                plan = true;
                i += 1;
            }
            "-h" | "-help" | "--help" => {
                let _ = writeln!(std::io::stdout(), "{USAGE}");
                return Ok(());
            }
            _ => {
                say!("ERROR: Invalid command-line argument: {a}\n{USAGE}");
                return Err(1);
            }
        }
    }

    if checkpoint_every.is_some() && checkpoint.is_none() {
        say!("ERROR: -checkpoint-every needs -checkpoint FILE");
        return Err(1);
    }
    // The script is read first: its text identifies a checkpoint's script.
    let (script_name, text) = match &input {
        Some(f) => match std::fs::read_to_string(f) {
            Ok(s) => (f.clone(), s),
            Err(e) => {
                say!(
                    "ERROR: Cannot open input script {f}: {}",
                    crate::error::sys_error(&e)
                );
                return Err(1);
            }
        },
        None => {
            let mut s = String::new();
            if let Err(e) = std::io::stdin().read_to_string(&mut s) {
                say!("ERROR: Cannot read standard input: {e}");
                return Err(1);
            }
            ("stdin".to_string(), s)
        }
    };
    let script_hash = crate::checkpoint::script_hash(&text);
    // A resumed script is checked against its checkpoint before anything
    // is written.
    let resumed = match &resume {
        Some(path) => {
            let ck = crate::checkpoint::read(path).map_err(|m| {
                say!("ERROR: {m}");
                1
            })?;
            if ck.script_hash != script_hash {
                say!(
                    "ERROR: Checkpoint {path} was written for another script (it was {}'s)",
                    ck.script
                );
                return Err(1);
            }
            crate::checkpoint::check_variables(&ck, path, &vars).map_err(|m| {
                say!("ERROR: {m}");
                1
            })?;
            Some((path.clone(), ck))
        }
        None => None,
    };
    crate::signals::install();

    let mut log = Log::new();
    match screen {
        Some(None) => log.screen = None,
        Some(Some(f)) => match std::fs::File::create(&f) {
            Ok(file) => log.screen = Some(Box::new(std::io::BufWriter::new(file))),
            Err(e) => {
                say!(
                    "ERROR: Cannot open screen file {f}: {}",
                    crate::error::sys_error(&e)
                );
                return Err(1);
            }
        },
        None => {}
    }
    if let Some(f) = logfile.as_ref().filter(|_| resumed.is_none()) {
        if let Err(e) = log.open_log(f, false) {
            say!("ERROR: {e}");
            return Err(1);
        }
    }
    match echo.as_deref() {
        None => {}
        Some("none") => (log.echo_screen, log.echo_log) = (false, false),
        Some("screen") => (log.echo_screen, log.echo_log) = (true, false),
        Some("log") => (log.echo_screen, log.echo_log) = (false, true),
        Some("both") => (log.echo_screen, log.echo_log) = (true, true),
        Some(o) => {
            say!("ERROR: Invalid command-line argument: -echo {o}");
            return Err(1);
        }
    }
    // Says what runs, not LAMMPS's own banner; the version it follows.
    log.msg(&format!(
        "lmpgran {} (LAMMPS 29 Sep 2021 - Update 2 compatible)\n",
        env!("CARGO_PKG_VERSION")
    ));
    log.msg(&format!(
        "  granular engine, up to {} threads\n",
        crate::engine::run::default_threads()
    ));
    for g in &ignored {
        log.msg(&format!(
            "lmpgran: command-line flag {g} has no effect here\n"
        ));
    }
    // A live progress line while runs go, for a person at a terminal.
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        log.progress_out = Some(Box::new(std::io::stderr()));
    }
    let screen_is_none = log.screen.is_none();
    let mut it = Interpreter::new(log);
    it.plan_only = plan;
    if let Some(path) = checkpoint {
        it.checkpointer = Some(crate::checkpoint::Checkpointer::new(
            path,
            checkpoint_every,
            script_hash,
            script_name.clone(),
            vars.clone(),
        ));
    }
    it.stop_at = std::env::var("LMPGRAN_STOP_AT_STEP")
        .ok()
        .and_then(|s| s.parse().ok());
    if let Some((path, ck)) = resumed {
        let screen = it.log.screen.take();
        it.resume = Some(crate::input::Resume {
            checkpoint: ck,
            path,
            log_path: logfile.clone(),
            screen,
            echo: (it.log.echo_screen, it.log.echo_log),
        });
        (it.log.echo_screen, it.log.echo_log) = (false, false);
    }
    for (name, vals) in vars {
        it.vars.vars.push((
            name,
            Style::Index {
                values: vals,
                which: 0,
            },
        ));
    }
    let result = it.source(&script_name, &text);
    if let Some(r) = it.resume.take() {
        // Stopped before the checkpoint's run: nothing was written.
        it.log.screen = r.screen;
        (it.log.echo_screen, it.log.echo_log) = r.echo;
        if result.is_ok() {
            say!(
                "ERROR: Checkpoint {} is of run {}, which this script does not reach",
                r.path,
                r.checkpoint.run_index
            );
            return Err(1);
        }
    }
    // A log write error outside a run (a run ends with it).
    let result = match (result, it.log.failed.take()) {
        (Ok(()), Some(m)) => Err(crate::error::LmpError::Plain(m)),
        (r, _) => r,
    };
    let screen_is_none = screen_is_none || it.log.screen.is_none();
    match result {
        Ok(()) => {
            it.finish();
            // The log's last buffered bytes are written here.
            match it.log.failed.take() {
                Some(m) => {
                    say!("ERROR: {m}");
                    Err(1)
                }
                None => Ok(()),
            }
        }
        Err(crate::error::LmpError::Stopped { signal, message }) => {
            it.log.warning(&message);
            if screen_is_none {
                say!("WARNING: {message}");
            }
            it.finish();
            Err(128 + signal)
        }
        Err(e) => {
            let text = format!("{e}\n");
            it.log.msg(&text);
            it.log.flush_all();
            if screen_is_none {
                let _ = write!(std::io::stderr(), "{text}");
            }
            for d in &mut it.dumps {
                d.close();
            }
            Err(1)
        }
    }
}
