//! `lmpgran analyze` on small generated dumps with known answers, and the
//! Table A.3 refit.

use lmpgran::analyze::{beverloo, beverloo_cli, flow, waves};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A scratch directory, removed when the test passes (kept to look at when it fails).
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn tmp(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("lmpgran-analyze-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("run")).unwrap();
    Scratch(d)
}

/// A dump in the thesis's columns; `atoms(t)` gives (y, z, vy, vz) per atom.
fn write_dump(path: &Path, steps: &[i64], dt: f64, atoms: impl Fn(f64) -> Vec<[f64; 4]>, gz: bool) {
    let mut text = String::new();
    for &s in steps {
        let a = atoms(s as f64 * dt);
        text += &format!(
            "ITEM: TIMESTEP\n{s}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS pp pp ff\n0 21.1\n0 80\n-50 650\nITEM: ATOMS x y z vy vz fy fz v_timecopy id\n",
            a.len()
        );
        for (i, p) in a.iter().enumerate() {
            text += &format!(
                "10.55 {} {} {} {} 0 -1.5 {} {}\n",
                p[0],
                p[1],
                p[2],
                p[3],
                s as f64 * dt,
                i + 1
            );
        }
    }
    if gz {
        write_gz(path, &text);
    } else {
        std::fs::write(path, text).unwrap();
    }
}

fn write_gz(path: &Path, text: &str) {
    let f = std::fs::File::create(path).unwrap();
    let mut e = flate2::write::GzEncoder::new(f, flate2::Compression::fast());
    e.write_all(text.as_bytes()).unwrap();
    e.finish().unwrap();
}

/// 4 columns × 100 rows falling at 5 d/s through the outlet: 20 particles
/// cross the plane z = -20 per second; atoms below z = -50 leave the box.
fn falling_lattice(t: f64) -> Vec<[f64; 4]> {
    let mut a = Vec::new();
    for j in 0..100 {
        for i in 0..4 {
            let z = -20.0 + 0.05 + j as f64 - 5.0 * t;
            if z > -50.0 {
                // Centres of the profile bins 30..33 (63 bins across 63.3).
                a.push([10.0 + (30.5 + i as f64) * 63.3 / 63.0, z, 0.0, -5.0]);
            }
        }
    }
    a
}

fn lmpgran(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("not JSON ({e}): {s}"))
}

/// Width, height and number of distinct pixels of an 8-bit RGB(A) PNG.
fn png_facts(path: &Path) -> (u32, u32, usize) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let (mut pos, mut w, mut h, mut ct, mut idat) = (8, 0u32, 0u32, 0u8, Vec::new());
    while pos + 8 <= b.len() {
        let len = u32::from_be_bytes(b[pos..pos + 4].try_into().unwrap()) as usize;
        let kind = &b[pos + 4..pos + 8];
        let data = &b[pos + 8..pos + 8 + len];
        if kind == b"IHDR" {
            w = u32::from_be_bytes(data[0..4].try_into().unwrap());
            h = u32::from_be_bytes(data[4..8].try_into().unwrap());
            assert_eq!(data[8], 8, "bit depth");
            ct = data[9];
            assert_eq!(data[12], 0, "interlaced");
        } else if kind == b"IDAT" {
            idat.extend_from_slice(data);
        }
        pos += 12 + len;
    }
    let bpp = match ct {
        2 => 3,
        6 => 4,
        0 => 1,
        4 => 2,
        other => panic!("colour type {other}"),
    };
    let mut raw = Vec::new();
    std::io::Read::read_to_end(&mut flate2::read::ZlibDecoder::new(&idat[..]), &mut raw).unwrap();
    let stride = w as usize * bpp;
    let mut img = vec![0u8; stride * h as usize];
    for y in 0..h as usize {
        let f = raw[y * (stride + 1)];
        for x in 0..stride {
            let v = raw[y * (stride + 1) + 1 + x];
            let a = if x >= bpp {
                img[y * stride + x - bpp]
            } else {
                0
            } as i32;
            let up = if y > 0 { img[(y - 1) * stride + x] } else { 0 } as i32;
            let c = if x >= bpp && y > 0 {
                img[(y - 1) * stride + x - bpp]
            } else {
                0
            } as i32;
            let pred = match f {
                0 => 0,
                1 => a,
                2 => up,
                3 => (a + up) / 2,
                4 => {
                    let p = a + up - c;
                    let (pa, pb, pc) = ((p - a).abs(), (p - up).abs(), (p - c).abs());
                    if pa <= pb && pa <= pc {
                        a
                    } else if pb <= pc {
                        up
                    } else {
                        c
                    }
                }
                _ => panic!("filter {f}"),
            };
            img[y * stride + x] = (v as i32 + pred) as u8;
        }
    }
    let mut colours: Vec<&[u8]> = img.chunks(bpp).collect();
    colours.sort();
    colours.dedup();
    (w, h, colours.len())
}

fn assert_figure(path: &Path, min_w: u32, min_h: u32) {
    let (w, h, n) = png_facts(path);
    assert!(w >= min_w && h >= min_h, "{}: {w}x{h}", path.display());
    assert!(n >= 3, "{}: {n} colours: blank", path.display());
}

#[test]
fn flow_of_a_falling_lattice_is_its_crossing_rate() {
    let d = tmp("flow");
    let dump = d.join("run/silo.dump");
    let steps: Vec<i64> = (0..=200).map(|i| i * 1000).collect();
    write_dump(&dump, &steps, 1e-4, falling_lattice, false);
    let (code, out, err) = lmpgran(&[
        "analyze",
        "flow",
        dump.to_str().unwrap(),
        "--json",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert!(
        (v["atoms_per_s"].as_f64().unwrap() - 20.0).abs() < 1e-9,
        "{v}"
    );
    let kg = 20.0 * 4.0 / 3.0 * std::f64::consts::PI;
    assert!((v["kg_per_s"].as_f64().unwrap() - kg).abs() < 1e-9, "{v}");
    assert!(
        (v["kg_per_s_true_mass"].as_f64().unwrap() - 20.0 * std::f64::consts::PI / 6.0).abs()
            < 1e-9
    );
    assert!(v["sigma_kg_per_s"].as_f64().unwrap().abs() < 1e-9, "{v}");
    // 400 particles; 23 % (92) are left once rows j = 0..76 have crossed,
    // row j at t = (0.05 + j) / 5: the frame at t = 15.3 s.
    let w = v["window_s"].as_array().unwrap();
    assert!(w[0].as_f64().unwrap().abs() < 1e-9, "{v}");
    assert!((w[1].as_f64().unwrap() - 15.3).abs() < 1e-9, "{v}");
    assert_eq!(v["bins"].as_u64().unwrap(), 15);
    // The same from a gzipped copy.
    let gz = d.join("run/silo.dump.gz");
    write_dump(&gz, &steps, 1e-4, falling_lattice, true);
    let (code, out2, err) = lmpgran(&[
        "analyze",
        "flow",
        gz.to_str().unwrap(),
        "--json",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&out2)["kg_per_s"], v["kg_per_s"]);
    // Profile of the same lattice: every occupied bin falls at 5 m/s.
    let (code, out, err) = lmpgran(&[
        "analyze",
        "profile",
        dump.to_str().unwrap(),
        "--json",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let p = json(&out);
    let vz: Vec<f64> = p["vz"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|x| x.as_f64())
        .collect();
    assert_eq!(vz.len(), 4, "{p}");
    assert!(vz.iter().all(|v| (v + 5.0).abs() < 1e-12), "{p}");
    assert_figure(&d.join("flow_run.png"), 400, 200);
    assert_figure(&d.join("profile_run.png"), 400, 200);
}

#[test]
fn flow_from_a_log_matches_its_atoms_column() {
    let d = tmp("log");
    let log = d.join("log.lammps");
    let mut t = String::from("LAMMPS (29 Sep 2021)\nStep CPU Atoms KinEng \n");
    for s in 0..=300 {
        // 30000 atoms, 50 leave per second from t = 2 s until 6000 are left.
        let tt = s as f64 * 0.1;
        let n = if tt <= 2.0 {
            30000.0
        } else {
            (30000.0 - 50.0 * (tt - 2.0)).max(6000.0)
        };
        t += &format!("{:8} {:12.4} {:8} 1.0\n", s * 1000, s as f64, n.round());
        if s == 5 {
            t += "WARNING: a warning inside the thermo block\n";
        }
    }
    t += "Loop time of 1 on 1 procs for 300000 steps with 6000 atoms\n";
    std::fs::write(&log, t).unwrap();
    let s = flow::count_series_from_log(&log, 1e-4).unwrap();
    assert_eq!(s.t.len(), 301);
    // The pile never gets down to 23 %: an explicit window.
    let opts = flow::FlowOptions {
        window: Some((3.0, 20.0)),
        ..Default::default()
    };
    let r = flow::steady_flow(&s, &opts).unwrap();
    assert!((r.atoms_per_s - 50.0).abs() < 1e-9, "{r:?}");
    assert_eq!(r.bins, 17);
    // Without a window the error says what to do.
    let e = flow::steady_flow(&s, &flow::FlowOptions::default()).unwrap_err();
    assert!(e.contains("--window"), "{e}");
}

#[test]
fn temperature_is_the_variance_of_vy_in_the_box_over_g() {
    let d = tmp("temp");
    let dump = d.join("run/silo.dump");
    let atoms = |_t: f64| {
        let mut a = Vec::new();
        // In the box (y 26.65..56.65, z -20..30): vy = 1 ± 0.5.
        for i in 0..30 {
            for j in 0..50 {
                let s = if (i + j) % 2 == 0 { 0.5 } else { -0.5 };
                a.push([27.0 + i as f64, -19.5 + j as f64, 1.0 + s, -1.0]);
            }
        }
        // Above the box and beside it: other speeds that must not count.
        for j in 0..40 {
            a.push([40.0, 30.5 + j as f64, 7.0, -1.0]);
            a.push([12.0, -10.0 + j as f64, -3.0, 0.0]);
        }
        a
    };
    write_dump(&dump, &[0, 1000, 2000], 1e-4, atoms, false);
    let (code, out, err) = lmpgran(&[
        "analyze",
        "temperature",
        dump.to_str().unwrap(),
        "--window",
        "0",
        "1",
        "--json",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert!((v["t_gx"].as_f64().unwrap() - 0.25).abs() < 1e-12, "{v}");
    assert!(
        (v["t_gx_over_g"].as_f64().unwrap() - 0.25 / (0.1 * 9.80665)).abs() < 1e-12,
        "{v}"
    );
    assert_eq!(v["frames"].as_u64().unwrap(), 3);
    assert_figure(&d.join("temperature.png"), 300, 200);
}

#[test]
fn waves_recover_frequency_speed_and_wavelength() {
    let d = tmp("waves");
    let dump = d.join("run/silo.dump");
    let (f, c) = (0.5, 100.0);
    let atoms = move |t: f64| {
        let mut a = Vec::new();
        for k in 0..140 {
            let h = k as f64 + 0.5;
            let speed = 1.0 + 0.5 * (2.0 * std::f64::consts::PI * f * (t - h / c)).cos();
            for i in 0..5 {
                a.push([10.5 + i as f64, -20.0 + h, 0.0, -speed]);
            }
        }
        a
    };
    let steps: Vec<i64> = (0..=400).map(|i| i * 1000).collect();
    write_dump(&dump, &steps, 1e-4, atoms, false);
    let (code, out, err) = lmpgran(&[
        "analyze",
        "waves",
        dump.to_str().unwrap(),
        "--silo-y",
        "10",
        "15",
        "--height",
        "140",
        "--gap",
        "20",
        "--window",
        "0",
        "40",
        "--json",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert!(
        (v["frequency_hz"].as_f64().unwrap() - f).abs() < 1e-6,
        "{v}"
    );
    assert!(
        (v["speed_m_per_s"].as_f64().unwrap() - c).abs() < 0.01 * c,
        "{v}"
    );
    assert!(
        (v["wavelength_m"].as_f64().unwrap() - c / f).abs() < 0.01 * c / f,
        "{v}"
    );
    assert!(
        (v["slice_peak_hz"].as_f64().unwrap() - f).abs() < 0.03,
        "{v}"
    );
    assert_eq!(v["peaks"].as_u64().unwrap(), 20, "{v}");
    for name in ["spacetime", "slice", "periodogram"] {
        assert_figure(&d.join(format!("waves_{name}_run.png")), 300, 200);
    }
    // A frame as discs coloured by vz.
    let (code, _, err) = lmpgran(&[
        "analyze",
        "render",
        dump.to_str().unwrap(),
        "--silo-y",
        "10",
        "15",
        "--frame",
        "3",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_figure(&d.join("render_run.png"), 100, 100);
}

#[test]
fn frames_larger_than_a_block_and_a_cut_last_frame() {
    let d = tmp("big");
    let dump = d.join("run/silo.dump");
    // 250000 atoms a frame (about 12 MB, more than one read block); 1000
    // more fall below the outlet in each frame.
    let atoms = |t: f64| {
        let below = (t * 10.0).round() as usize * 1000;
        (0..250_000)
            .map(|i| {
                [
                    20.0 + (i % 50) as f64,
                    if i < below {
                        -30.0
                    } else {
                        5.0 + (i / 50) as f64 * 0.01
                    },
                    0.0,
                    -1.0,
                ]
            })
            .collect::<Vec<_>>()
    };
    write_dump(&dump, &[0, 1000, 2000], 1e-4, atoms, false);
    // A fourth frame cut in the middle of its atoms, as in a dump still being written.
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&dump)
        .unwrap();
    f.write_all(b"ITEM: TIMESTEP\n3000\nITEM: NUMBER OF ATOMS\n250000\nITEM: BOX BOUNDS pp pp ff\n0 21.1\n0 80\n-50 650\nITEM: ATOMS x y z vy vz fy fz v_timecopy id\n10.5 20 5.0 0 -1 0 0 0.3 1\n10.5 21 5.").unwrap();
    drop(f);
    let run = |threads: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_lmpgran"))
            .args([
                "analyze",
                "flow",
                dump.to_str().unwrap(),
                "--window",
                "0",
                "0.2",
                "--bin",
                "0.1",
                "--json",
                "-o",
                d.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{err}");
        assert!(err.contains("cut short"), "{err}");
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let one = run("1");
    let v = json(&one);
    // 1000 particles per 0.1 s frame.
    assert!(
        (v["atoms_per_s"].as_f64().unwrap() - 10000.0).abs() < 1e-9,
        "{v}"
    );
    assert_eq!(v["bins"].as_u64().unwrap(), 2, "{v}");
    assert_eq!(one, run("2"));
}

#[test]
fn a_missing_column_is_named() {
    let d = tmp("missing");
    let dump = d.join("other.dump");
    std::fs::write(&dump, "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y vz\n1 1 0.5 0.5 -1\n").unwrap();
    let (code, _, err) = lmpgran(&[
        "analyze",
        "flow",
        dump.to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(
        err.starts_with("ERROR:")
            && err.contains("needs the dump column `z`")
            && err.contains("id type x y vz"),
        "{err}"
    );
    let (code, _, err) = lmpgran(&[
        "analyze",
        "waves",
        dump.to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("`z`"), "{err}");
    // Other columns in another order are fine (type, no vy for flow).
    let (code, _, err) = lmpgran(&[
        "analyze",
        "render",
        dump.to_str().unwrap(),
        "--column",
        "vy",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("`z`") || err.contains("`vy`"), "{err}");
    let (code, _, err) = lmpgran(&["analyze", "flow", "/nonexistent/silo.dump"]);
    assert_ne!(code, 0);
    assert!(err.contains("cannot open"), "{err}");
}

#[test]
fn bins_too_many_or_too_wide_are_refused_not_allocated() {
    let d = tmp("bins");
    let dump = d.join("silo.dump");
    write_dump(&dump, &[0, 100], 1e-4, falling_lattice, false);
    for (sub, opt, value, what) in [
        (
            "waves",
            "--bin-height",
            "1e-300",
            "--height / --bin-height: 450.0 / 1e-300",
        ),
        (
            "waves",
            "--bin-height",
            "inf",
            "--height / --bin-height: 450.0 / inf",
        ),
        ("profile", "--bin-y", "1e-300", "--silo-y / --bin-y: 63.3"),
    ] {
        let (code, _, err) = lmpgran(&[
            "analyze",
            sub,
            dump.to_str().unwrap(),
            opt,
            value,
            "-o",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{sub} {opt} {value}: {err}");
        assert!(
            err.starts_with("ERROR: analyze: ")
                && err.contains(what)
                && err.contains("is not a number of bins from 1 to 1000000"),
            "{err}"
        );
    }
    // A bin count that is fine, a bin that is no length in metres: 1e-200 d
    // of 1e-200 m underflows to 0 (a height over it would be NaN).
    let (code, _, err) = lmpgran(&[
        "analyze",
        "waves",
        dump.to_str().unwrap(),
        "--bin-height",
        "1e-200",
        "--height",
        "1e-197",
        "--slice",
        "1e-198",
        "--gap",
        "1e-198",
        "--d",
        "1e-200",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.starts_with("ERROR: analyze: ")
            && err
                .contains("--bin-height 1e-200 times --d 1e-200 is not a length the bins can have"),
        "{err}"
    );
}

#[test]
fn table_a3_refit_reproduces_its_w0_and_c() {
    let table = Path::new(env!("CARGO_MANIFEST_DIR")).join("golden/thesis/table_a3.csv");
    let rows = beverloo_cli::read_table(&table, None, 1.0).unwrap();
    assert_eq!(rows.len(), 110);
    // Table A.3's own W0 and C columns, read beside.
    let text = std::fs::read_to_string(&table).unwrap();
    let golden: Vec<(f64, Option<f64>)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[6].parse().unwrap(), f[7].parse().ok())
        })
        .collect();
    for (r, (w0, _)) in rows.iter().zip(&golden) {
        let mine = beverloo::w0(r.d0, r.g * beverloo::G_TABLE, r.rho_b, 1.0, 1.0);
        assert!(
            (mine - w0).abs() < 1e-6 * w0,
            "E={:?} g={} D0={}: {mine} vs {w0}",
            r.e,
            r.g,
            r.d0
        );
    }
    // One point at a time, the fit's C is the table's W / W0.
    for (r, (w0, c)) in rows.iter().zip(&golden) {
        let (Some(w), Some(c)) = (r.flow, c) else {
            continue;
        };
        let fit = beverloo::fit(
            &[(r.d0, w, 0.0)],
            r.g * beverloo::G_TABLE,
            r.rho_b,
            1.0,
            false,
        )
        .unwrap();
        assert!((fit.w0[0] - w0).abs() < 1e-6 * w0);
        // The table rounds some C to two digits and some flows to three.
        assert!(
            (fit.c - c).abs() <= 0.0051 + 0.003 * c,
            "E={:?} g={} D0={}: C {} vs {c}",
            r.e,
            r.g,
            r.d0,
            fit.c
        );
    }
    let groups = beverloo_cli::fit_groups(&rows, 1.0, false, false).unwrap();
    assert_eq!(groups.len(), 15);
    // A.1's run, E = 1e4, 0.1 g: the row C values lie around the group's C.
    let a1 = groups
        .iter()
        .find(|g| g.e == Some(1e4) && g.g == 0.1)
        .unwrap();
    assert!((a1.c_rows[6] - 0.588619727).abs() < 1e-6, "{:?}", a1.c_rows);
    assert!(a1.fit.c > 0.58 && a1.fit.c < 0.74, "{}", a1.fit.c);
    // The mean of the table's seven C values of that run.
    let mean = (0.739953727
        + 0.730131518
        + 0.704998511
        + 0.656673169
        + 0.621986724
        + 0.611206348
        + 0.588619727)
        / 7.0;
    assert!((a1.c_rows_mean - mean).abs() < 1e-6, "{}", a1.c_rows_mean);
    // Γ of A.1: 0.1 × 9.81 / 1e4.
    assert!((a1.gamma.unwrap() - 0.981e-4).abs() < 1e-12);
    // The empty D0 = 15 row of E = 1e5, 1 g is left out of its fit.
    let e5 = groups
        .iter()
        .find(|g| g.e == Some(1e5) && g.g == 1.0)
        .unwrap();
    assert_eq!(e5.d0.len(), 6);
}

#[test]
fn rho_b_is_measured_from_the_settled_packing() {
    let d = tmp("rhob");
    let dump = d.join("run/silo.dump");
    // A square lattice of spacing 1 filling the silo's width: in the box
    // 5..55 d above the outlet, 63 columns × 50 rows over 63.3 × 50.
    let atoms = |_t: f64| {
        let mut a = Vec::new();
        for i in 0..63 {
            for j in 0..80 {
                a.push([10.5 + i as f64, -19.5 + j as f64, 0.0, 0.0]);
            }
        }
        a
    };
    write_dump(&dump, &[0, 1000], 1e-4, atoms, false);
    let table = d.join("flows.csv");
    std::fs::write(&table, "D0,flow\n10,100\n20,300\n").unwrap();
    let (code, out, err) = lmpgran(&[
        "analyze",
        "beverloo",
        table.to_str().unwrap(),
        "--rho-b-from",
        dump.to_str().unwrap(),
        "--json",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    let want = 4.0 / 3.0 * std::f64::consts::PI * 3150.0 / (63.3 * 50.0);
    assert!((v["rho_b"].as_f64().unwrap() - want).abs() < 1e-9, "{v}");
    assert_figure(&d.join("beverloo.png"), 300, 200);
}

#[test]
fn beverloo_fit_recovers_c_and_k() {
    let (c, k, g, rho) = (0.62, 1.4, 9.81, 4.5);
    let pts: Vec<(f64, f64, f64)> = [5.0, 7.0, 9.0, 11.0, 15.0, 20.0]
        .iter()
        .map(|&d0| (d0, c * beverloo::w0(d0, g, rho, 1.0, k), 0.0))
        .collect();
    let f = beverloo::fit(&pts, g, rho, 1.0, true).unwrap();
    assert!((f.c - c).abs() < 1e-9 && (f.k - k).abs() < 1e-9, "{f:?}");
    assert!(f.k_stderr.unwrap() < 1e-6);
    let f1 = beverloo::fit(&pts, g, rho, 1.0, false).unwrap();
    assert_eq!(f1.k, 1.0);
    assert!(f1.c_stderr > 0.0);
}

#[test]
fn peaks_lags_and_periodograms() {
    let x = [0.0, 1.0, 0.0, 0.2, 0.1, 3.0, 3.0, 0.0, 0.5, 0.4];
    assert_eq!(waves::find_peaks(&x, 0.5), vec![1, 5]);
    assert_eq!(waves::find_peaks(&x, 0.05), vec![1, 3, 5, 8]);
    let a: Vec<f64> = (0..200).map(|i| (i as f64 * 0.3).sin()).collect();
    let b: Vec<f64> = (0..200).map(|i| ((i as f64 - 3.0) * 0.3).sin()).collect();
    let lag = waves::xcorr_lag(&a, &b, 8).unwrap();
    assert!((lag - 3.0).abs() < 0.05, "{lag}");
    let (f, p) = waves::periodogram(&a, 0.1);
    let k = p
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.total_cmp(y.1))
        .unwrap()
        .0;
    assert!(
        (f[k] - 0.3 / (2.0 * std::f64::consts::PI) / 0.1).abs() < 1.0 / 20.0,
        "{}",
        f[k]
    );
}

#[test]
fn the_steady_window_skips_settling_losses_and_the_opening_ramp() {
    // 0.1 s samples of 3000 particles: 300 lost in the first second of
    // settling (a burst at 6 times the running rate), then a trickle of
    // 5/s from 10 to 59 s (more bins than the discharge will have); the
    // outlet opens at 60 s and the rate ramps linearly to 50/s over 2 s.
    let mut s = flow::CountSeries::default();
    let mut n = 3000.0;
    for i in 0..=1200 {
        let t = i as f64 * 0.1;
        if i > 0 {
            let rate = if t <= 1.0 + 1e-9 {
                300.0
            } else if t <= 10.0 + 1e-9 {
                0.0
            } else if t <= 59.0 + 1e-9 {
                5.0
            } else if t <= 60.0 + 1e-9 {
                0.0
            } else {
                50.0 * ((t - 60.0) / 2.0).min(1.0)
            };
            n -= rate * 0.1;
        }
        s.t.push(t);
        s.remaining.push(n.max(0.0));
    }
    let r = flow::steady_flow(&s, &flow::FlowOptions::default()).unwrap();
    assert!((r.window_s[0] - 62.0).abs() < 1e-9, "{:?}", r.window_s);
    // 23 % of 3000 = 690 left: 3000 - 300 - 245 - 52.5 (the ramp's
    // samples) = 2402.5 at 62 s, then 5 a sample: 343 samples later.
    assert!((r.window_s[1] - 96.3).abs() < 1e-6, "{:?}", r.window_s);
    assert!((r.atoms_per_s - 50.0).abs() < 1e-6, "{r:?}");
}

/// `analyze SUB DUMP --json` with the run-independent fields only (the
/// dump's path and figure names differ between the copies compared).
fn answers(sub: &str, dump: &Path, out: &Path, threads: &str, extra: &[&str]) -> String {
    answers_of(sub, dump, false, out, threads, extra)
}

/// `answers`, with the dump read from `dump` itself or (`piped`) from a pipe
/// on standard input, as /dev/stdin.
fn answers_of(
    sub: &str,
    dump: &Path,
    piped: bool,
    out: &Path,
    threads: &str,
    extra: &[&str],
) -> String {
    let mut args = vec![
        "analyze",
        sub,
        if piped {
            "/dev/stdin"
        } else {
            dump.to_str().unwrap()
        },
        "--json",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let mut child = Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .args(&args)
        .env("RAYON_NUM_THREADS", threads)
        .stdin(if piped {
            std::process::Stdio::piped()
        } else {
            std::process::Stdio::null()
        })
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let feeder = child.stdin.take().map(|mut pipe| {
        let bytes = std::fs::read(dump).unwrap();
        std::thread::spawn(move || {
            let _ = pipe.write_all(&bytes);
        })
    });
    let o = child.wait_with_output().unwrap();
    if let Some(f) = feeder {
        f.join().unwrap();
    }
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{sub} {}: {err}", dump.display());
    let mut v = json(&String::from_utf8_lossy(&o.stdout));
    if let Some(m) = v.as_object_mut() {
        m.retain(|k, _| {
            ![
                "source",
                "figure",
                "figures",
                "run",
                "spacetime",
                "periodogram",
            ]
            .contains(&k.as_str())
        });
    }
    v.to_string()
}

#[test]
fn a_mapped_dump_reads_as_its_gzip_copy_on_any_thread_count() {
    let d = tmp("chunks");
    let plain = d.join("run/silo.dump");
    let gz = d.join("run/silo.dump.gz");
    // 90 frames of 12000 shrinking to 3000 atoms (about 55 MB, several of
    // the reader's 32 MB chunks, frames crossing their edges), with %g-like
    // numbers of every length.
    let atoms = |t: f64| {
        let n = 12_000 - (t * 1000.0) as usize;
        (0..n)
            .map(|i| {
                let k = i as f64;
                [
                    10.0 + (k * 0.37) % 63.3,
                    -19.5 + (k * 0.011) % 120.0 - t * 0.5,
                    ((k * 1.7).sin() * 10f64.powi((i % 9) as i32 - 5) * 1e5).round() / 1e5,
                    -(k * 0.3).cos() * 3.0,
                ]
            })
            .collect::<Vec<_>>()
    };
    let steps: Vec<i64> = (0..90).map(|i| i * 1000).collect();
    write_dump(&plain, &steps, 1e-4, atoms, false);
    write_dump(&gz, &steps, 1e-4, atoms, true);
    assert!(std::fs::metadata(&plain).unwrap().len() > 40 << 20);
    for (sub, extra) in [
        ("flow", vec!["--window", "0", "0.9", "--bin", "0.1"]),
        (
            "waves",
            vec!["--window", "0", "0.9", "--slice", "20", "--gap", "10"],
        ),
        ("profile", vec!["--window", "0", "0.9"]),
    ] {
        let reference = answers(sub, &gz, &d, "1", &extra);
        for threads in ["1", "2", "3"] {
            assert_eq!(
                answers(sub, &plain, &d, threads, &extra),
                reference,
                "{sub} on {threads} threads"
            );
        }
    }
    // A bad number in frame 61 (in a later chunk) is reported with its
    // frame's index by both readers.
    let text = std::fs::read_to_string(&plain).unwrap();
    let at = text
        .match_indices("ITEM: TIMESTEP\n61000\n")
        .next()
        .unwrap()
        .0;
    let line = at + text[at..].find("ITEM: ATOMS").unwrap();
    let line = line + text[line..].find('\n').unwrap() + 1 + 500;
    let line = line + text[line..].find('\n').unwrap() + 1;
    let bad = format!(
        "{}10.55 20 zz 0 0 0 0 0 7\n{}",
        &text[..line],
        &text[line + text[line..].find('\n').unwrap() + 1..]
    );
    std::fs::write(&plain, &bad).unwrap();
    write_gz(&gz, &bad);
    for dump in [&plain, &gz] {
        let (code, _, err) = lmpgran(&[
            "analyze",
            "flow",
            dump.to_str().unwrap(),
            "-o",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(": frame 61: column `z` holds 'zz', not a number"),
            "{err}"
        );
    }
}

#[test]
fn a_dump_piped_on_standard_input_reads_as_the_file() {
    let d = tmp("piped");
    let plain = d.join("run/silo.dump");
    let gz = d.join("run/silo.dump.gz");
    let steps: Vec<i64> = (0..40).map(|i| i * 1000).collect();
    write_dump(&plain, &steps, 1e-4, falling_lattice, false);
    write_dump(&gz, &steps, 1e-4, falling_lattice, true);
    for (sub, extra) in [
        ("flow", vec!["--window", "0", "3.9", "--bin", "0.1"]),
        (
            "waves",
            vec!["--window", "0", "3.9", "--slice", "20", "--gap", "10"],
        ),
    ] {
        let reference = answers(sub, &plain, &d, "2", &extra);
        for dump in [&plain, &gz] {
            assert_eq!(
                answers_of(sub, dump, true, &d, "2", &extra),
                reference,
                "{sub} of {} through a pipe",
                dump.display()
            );
        }
    }
}

#[test]
fn argument_errors_are_written_like_every_other_error() {
    let (code, out, err) = lmpgran(&["analyze", "flow", "--bogus", "x.dump"]);
    assert_eq!(code, 1);
    assert!(out.is_empty());
    assert!(
        err.starts_with("ERROR: analyze: unexpected argument '--bogus' found"),
        "{err}"
    );
    assert!(err.contains("Usage: lmpgran analyze flow"), "{err}");
    let (code, _, err) = lmpgran(&["sweep", "run"]);
    assert_eq!(code, 2);
    assert!(
        err.starts_with("ERROR: sweep: the following required arguments were not provided"),
        "{err}"
    );
    let (code, out, _) = lmpgran(&["analyze", "--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("flow"), "{out}");
}

/// One frame of `n` atoms in the thesis's columns, z = 5 (above the outlet).
fn frame(step: i64, n: usize) -> String {
    let mut t = format!("ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp ff\n0 21.1\n0 80\n-50 650\nITEM: ATOMS x y z vy vz fy fz v_timecopy id\n");
    for i in 0..n {
        t += &format!("10.5 {} 5 0 -1 0 0 0 {}\n", 10 + i % 60, i + 1);
    }
    t
}

/// `analyze flow` of `text` as a plain and as a gzip dump: (exit code,
/// stdout, stderr with the file's name taken out), which must be equal.
fn flow_both_ways(d: &Path, text: &str) -> (i32, String, String) {
    let plain = d.join("run/silo.dump");
    let gz = d.join("run/silo.dump.gz");
    std::fs::write(&plain, text).unwrap();
    write_gz(&gz, text);
    let run = |p: &Path| {
        let (code, out, err) = lmpgran(&[
            "analyze",
            "flow",
            p.to_str().unwrap(),
            "--window",
            "0",
            "0.1",
            "--bin",
            "0.1",
            "--json",
            "-o",
            d.to_str().unwrap(),
        ]);
        let clean = |s: String| s.replace(p.to_str().unwrap(), "DUMP").replace(".png", "");
        (code, clean(out), clean(err))
    };
    let a = run(&plain);
    assert_eq!(a, run(&gz), "a plain and a gzip dump read differently");
    a
}

#[test]
fn a_frame_cut_inside_its_header_is_cut_short_in_both_readers() {
    let d = tmp("cut-header");
    // A frame cut after its step (as a restarted run can leave one), then two whole frames.
    let text = frame(0, 50) + "ITEM: TIMESTEP\n100\n" + &frame(1000, 50) + &frame(2000, 50);
    let (code, _, err) = flow_both_ways(&d, &text);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("frame 1 is cut short"), "{err}");
    // The same with the cut frame just before the reader's 32 MB stretch
    // boundary, so that the next frame begins past it: read once, the
    // same error.
    let line = "10.5 10 5 0 -1 0 0 0 1\n";
    let n = ((32usize << 20) - frame(0, 0).len() - 20) / line.len();
    let mut text = frame(0, 0).replace("ATOMS\n0\n", &format!("ATOMS\n{n}\n"));
    text += &line.repeat(n);
    let pad = (32usize << 20) - 10 - text.len();
    text += &"\n".repeat(pad);
    let cut_at = text.len();
    text += "ITEM: TIMESTEP\n100\n";
    assert!(cut_at < 32 << 20 && text.len() > 32 << 20);
    text += &frame(1000, 50);
    text += &frame(2000, 50);
    let (code, _, err) = flow_both_ways(&d, &text);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("frame 1 is cut short"), "{err}");
}

#[test]
fn whitespace_before_the_first_frame_is_read_alike() {
    let d = tmp("lead");
    for lead in ["", "\n\n", " ", "  \t"] {
        let text = format!("{lead}{}{}", frame(0, 20), frame(1000, 20));
        let (code, out, err) = flow_both_ways(&d, &text);
        assert_eq!(code, 0, "{lead:?}: {err}");
        // Both frames read: one whole bin between them.
        assert_eq!(json(&out)["bins"].as_u64(), Some(1), "{lead:?}: {out}");
    }
}
