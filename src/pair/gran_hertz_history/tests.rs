use super::deep::DeepContact;
use super::flush::flush;
use super::kernel::{
    batch_kernel, kernel_for, sieve_kernel_for, whole_vectors, Batch, Uniform, BATCH, LANES,
    PER_PAIR, UNIFORM, UNIFORM_POW2,
};
use super::pass::ChunkOut;
use super::sieve::{Sieve, SIEVE};
use super::GranHertzHistory;
use crate::contact::hertz::{contact, PairForce};

use crate::test_support::centred_uniform;

/// Lane `k` of a computed batch is bitwise the scalar contact: force,
/// torque term and new shear history.
fn assert_lane_is(b: &Batch, k: usize, pf: &PairForce, sh: &[f64; 3], what: &str) {
    for d in 0..3 {
        assert_eq!(pf.f[d].to_bits(), b.f[d][k].to_bits(), "{what} force {d}");
        assert_eq!(
            pf.tor[d].to_bits(),
            b.tor[d][k].to_bits(),
            "{what} torque {d}"
        );
        assert_eq!(sh[d].to_bits(), b.shear[d][k].to_bits(), "{what} shear {d}");
    }
}

#[test]
fn deep_contact_passes_through_when_faster_than_its_spring_can_stop() {
    // Unit spheres of mass 0.5236 (meff 0.2618) overlapping by 0.6 = 1.2
    // radii: the spring can still absorb 0.4 kn sqrt(0.25) (1 - 0.6^2.5)
    // = 1047.2 J (kn = 7259.26), i.e. stop a closing speed of
    // sqrt(2 * 1047.2 / 0.2618) = 89.44 m/s.
    let (kn, r, meff) = (7259.26, 0.4f64, 0.2618);
    let at = |speed: f64| DeepContact::check(kn, (3, 7), (0.5, 0.5, meff), r * r, -speed * r);
    let slow = at(89.0).unwrap();
    assert!(!slow.passing);
    assert!((slow.overlap - 1.2).abs() < 1e-12 && (slow.speed - 89.0).abs() < 1e-12);
    assert!(at(90.0).unwrap().passing);
    // Separating, or not deeper than the limit: nothing to report.
    assert_eq!(
        DeepContact::check(kn, (3, 7), (0.5, 0.5, meff), r * r, 1.0),
        None
    );
    let shallow = 0.55f64; // overlap 0.9 radii
    assert_eq!(
        DeepContact::check(kn, (3, 7), (0.5, 0.5, meff), shallow * shallow, -1e3),
        None
    );
    // The first pair passing through wins over an earlier deep one.
    let mut slot = None;
    DeepContact::keep_first(&mut slot, slow);
    DeepContact::keep_first(&mut slot, at(100.0).unwrap());
    DeepContact::keep_first(&mut slot, at(200.0).unwrap());
    assert_eq!(slot.map(|d| d.speed), Some(100.0));
}

#[test]
fn batched_kernel_is_bitwise_the_scalar_formulas() {
    // Pseudo-random overlapping pairs, some sliding, some not.
    let p = crate::test_support::thesis_model();
    let mut b = Batch::new();
    let mut rnd = centred_uniform(12345);
    let mut cases = Vec::new();
    for k in 0..BATCH {
        let del = [0.8 + 0.3 * rnd(), 0.3 * rnd(), 0.3 * rnd()];
        let vi = [rnd(), 3.0 * rnd(), rnd()];
        let vj = [rnd(), rnd(), 2.0 * rnd()];
        let wi = [rnd(), 5.0 * rnd(), rnd()];
        let wj = [rnd(), rnd(), rnd()];
        let sh = if k % 3 == 0 {
            [0.0; 3]
        } else {
            [0.05 * rnd(), 0.05 * rnd(), 0.05 * rnd()]
        };
        let (ri, rj, mi, mj) = (0.5, 0.5 + 0.01 * rnd(), 0.52 + 0.1 * rnd(), 0.52);
        cases.push((del, vi, vj, wi, wj, sh, ri, rj, mi, mj));
        b.idx[k] = k as u32;
        let rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
        b.set_lane(
            k,
            (del, rsq),
            (vi, vj),
            (wi, wj, ri, rj),
            sh,
            Some((mi, mj)),
        );
    }
    b.n = BATCH;
    batch_kernel::<true, false, PER_PAIR>(&p, &Uniform::new(0.5, 1.0), &mut b, 1e-4);
    let mut slid = 0;
    for (k, c) in cases.iter().enumerate() {
        let (del, vi, vj, wi, wj, mut sh, ri, rj, mi, mj) = *c;
        let before = sh;
        let pf = contact(&p, del, vi, vj, wi, wj, ri, rj, mi, mj, &mut sh, 1e-4, true).unwrap();
        assert_lane_is(&b, k, &pf, &sh, &format!("pair {k}"));
        let fs = (pf.f[1].powi(2) + pf.f[2].powi(2)).sqrt();
        if before != [0.0; 3] && fs > 0.0 && (sh[0] - before[0]).abs() > 1e-3 {
            slid += 1;
        }
    }
    assert!(
        slid > 0,
        "some cases slide (the Coulomb rescale is exercised)"
    );
}

#[test]
fn uniform_kernels_are_bitwise_the_scalar_formulas() {
    // Same radius and mass everywhere: radsum 1.0 (a power of two, the
    // division becomes a product) and 1.2 (it stays a division).
    let p = crate::test_support::thesis_model();
    for (r0, m0, radii) in [(0.5, 0.52, UNIFORM_POW2), (0.6, 0.9, UNIFORM)] {
        let u = Uniform::new(r0, m0);
        assert_eq!(u.radsum_is_power_of_two(), radii == UNIFORM_POW2);
        let mut b = Batch::new();
        let mut rnd = centred_uniform(777);
        let mut cases = Vec::new();
        for k in 0..BATCH {
            let del = [2.0 * r0 * (0.85 + 0.2 * rnd()), 0.3 * rnd(), 0.3 * rnd()];
            let (vi, vj) = ([rnd(), 3.0 * rnd(), rnd()], [rnd(), rnd(), 2.0 * rnd()]);
            let (wi, wj) = ([rnd(), 5.0 * rnd(), rnd()], [rnd(), rnd(), rnd()]);
            let sh = [0.05 * rnd(), 0.05 * rnd(), 0.05 * rnd()];
            cases.push((del, vi, vj, wi, wj, sh));
            let rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
            b.set_lane(k, (del, rsq), (vi, vj), (wi, wj, r0, r0), sh, None);
        }
        b.n = BATCH;
        kernel_for(true, false, radii)(&p, &u, &mut b, 1e-4);
        for (k, &(del, vi, vj, wi, wj, mut sh)) in cases.iter().enumerate() {
            let pf = contact(&p, del, vi, vj, wi, wj, r0, r0, m0, m0, &mut sh, 1e-4, true)
                .expect("overlapping");
            assert_lane_is(&b, k, &pf, &sh, &format!("r0 {r0} pair {k}"));
        }
    }
}

#[test]
fn sieve_fed_kernel_is_bitwise_the_scalar_formulas() {
    // A row of touching spheres (and one far pair): separations by the
    // sieve, the touching ones picked, the kernel gathering their
    // inputs itself; per pair radii and masses, and uniform ones.
    let p = GranHertzHistory::new(7259.26, None, 15.3, None, 0.5, 1, false).unwrap();
    for per_pair in [true, false] {
        let mut a = crate::engine::atoms::Atoms::default();
        let mut rnd = centred_uniform(4242);
        for k in 0..12 {
            let x = [0.3 * rnd(), 0.9 * k as f64, 0.2 * rnd()];
            a.push_default(k + 1, 1, x);
            let k = k as usize;
            a.v[k] = [rnd(), 2.0 * rnd(), rnd()];
            a.omega[k] = [3.0 * rnd(), rnd(), rnd()];
            a.radius[k] = if per_pair { 0.5 + 0.02 * rnd() } else { 0.5 };
            a.rmass[k] = if per_pair { 0.52 + 0.1 * rnd() } else { 0.52 };
        }
        let pairs: Vec<(u32, u32)> = (0..11).map(|i| (i, i + 1)).chain([(0, 11)]).collect();
        let bi: Vec<u32> = pairs.iter().map(|q| q.0).collect();
        let bj: Vec<u32> = pairs.iter().map(|q| q.1).collect();
        let bs = vec![13u8; pairs.len()];
        let shear: Vec<[f64; 3]> = (0..pairs.len())
            .map(|_| [0.02 * rnd(), 0.02 * rnd(), 0.02 * rnd()])
            .collect();
        let uniform = (!per_pair).then(|| Uniform::new(0.5, 0.52));
        let mut sv = Sieve::new();
        let shifts = [[0.0; 3]; 27];
        sv.separations(
            &a.x,
            &a.radius,
            (&bi, &bj, &bs),
            &shifts,
            uniform.map(|u| u.rad),
        );
        let mut touch = vec![false; pairs.len()];
        let mut hist = shear.clone();
        let nt = sv.pick(&mut touch, &mut hist, (&bi, &bj));
        assert_eq!(nt, 11, "the far pair is not touching");
        let radii = match uniform {
            Some(u) if u.radsum_is_power_of_two() => UNIFORM_POW2,
            Some(_) => UNIFORM,
            None => PER_PAIR,
        };
        let u = uniform.unwrap_or(Uniform::new(0.0, 0.0));
        // As chunk_forces calls it: the picks rounded up to whole
        // vectors (the spare lanes on copies of the first pick, which
        // the pick leaves after the last), from a lane offset into the
        // batch.
        let at = 5;
        let mut b = Batch::new();
        let len = whole_vectors(nt);
        assert_eq!(len, 16);
        assert!(sv.picked[nt..len].iter().all(|&t| t == sv.picked[0]));
        assert!(sv.pi[nt..len].iter().all(|&i| i == sv.pi[0]));
        assert!(sv.pj[nt..len].iter().all(|&j| j == sv.pj[0]));
        sieve_kernel_for(true, false, radii)(&p, &u, &mut b, (at, &sv, 0, len), &a, &hist, 1e-4);
        let picked = &sv.picked[..nt];
        for (k, &t) in picked.iter().enumerate() {
            assert_eq!((sv.pi[k], sv.pj[k]), (bi[t as usize], bj[t as usize]));
        }
        for (k, &t) in picked.iter().enumerate() {
            let (i, j) = (bi[t as usize] as usize, bj[t as usize] as usize);
            let del = [
                a.x[i][0] - a.x[j][0],
                a.x[i][1] - a.x[j][1],
                a.x[i][2] - a.x[j][2],
            ];
            let mut sh = shear[t as usize];
            let (ri, rj, mi, mj) = (a.radius[i], a.radius[j], a.rmass[i], a.rmass[j]);
            let pf = contact(
                &p, del, a.v[i], a.v[j], a.omega[i], a.omega[j], ri, rj, mi, mj, &mut sh, 1e-4,
                true,
            )
            .expect("overlapping");
            assert_lane_is(&b, at + k, &pf, &sh, &format!("pair {k}"));
        }
    }
}

#[test]
fn flush_adds_in_lammps_order_and_stores_the_history() {
    // Three pairs of atom 10 (with j = 11, 12, 11): i's sum is order
    // sensitive ((1e16 + 1) - 1e16 is 0, not 1), j takes the negated
    // forces, torque terms are scaled by the radius, and each pair's
    // new history lands in its place.
    let mut b = Batch::new();
    b.n = 3;
    for d in 0..3 {
        b.f[d][..3].copy_from_slice(&[1e16, 1.0, -1e16]);
        b.tor[d][..3].copy_from_slice(&[4.0, 8.0, 16.0]);
        b.shear[d][..3].copy_from_slice(&[0.1, 0.2, 0.3]);
    }
    b.rsq[..3].copy_from_slice(&[0.99; 3]);
    b.idx[..3].copy_from_slice(&[2, 0, 1]);
    let (mut owner, mut jof) = ([0u32; BATCH], [0u32; BATCH]);
    owner[..3].copy_from_slice(&[10; 3]);
    jof[..3].copy_from_slice(&[11, 12, 11]);
    let mut shear = vec![[0.0; 3]; 4];
    let (mut f, mut t) = (vec![[0.0; 3]; 16], vec![[0.0; 3]; 16]);
    let u = Uniform::new(0.5, 0.52);
    let mut res = ChunkOut::default();
    let lanes = (&owner, &jof, &[false; BATCH]);
    let deep = flush::<false, true>(
        &b,
        lanes,
        (&mut shear, &mut f, &mut t),
        (0, 16),
        u,
        &mut res,
    );
    assert_eq!(deep.n, 0);
    assert_eq!((f[10], f[11], f[12]), ([0.0; 3], [0.0; 3], [-1.0; 3]));
    assert_eq!((t[10], t[11], t[12]), ([-14.0; 3], [-10.0; 3], [-4.0; 3]));
    assert_eq!(shear[..3], [[0.2; 3], [0.3; 3], [0.1; 3]]);
    assert_eq!(shear[3], [0.0; 3]);
}

/// A sieve block ready to pick: which candidates touch now, their i and
/// j, and their touch flags and histories as the last pass left them.
struct PickCase {
    m: usize,
    touching: [bool; SIEVE],
    bi: Vec<u32>,
    bj: Vec<u32>,
    touch: Vec<bool>,
    shear: Vec<[f64; 3]>,
}

impl PickCase {
    /// A sieve with the case's flags, and the flags and histories to pick
    /// into.
    fn inputs(&self) -> (Box<Sieve>, Vec<bool>, Vec<[f64; 3]>) {
        let mut sv = Sieve::new();
        sv.touching = self.touching;
        (sv, self.touch.clone(), self.shear.clone())
    }
}

/// Block lengths around the vector width, touching fractions from none to
/// all, and pairs that stop touching.
fn pick_cases(mut each: impl FnMut(&PickCase)) {
    let mut rnd = centred_uniform(7);
    for m in [0, 1, 15, 16, 17, 31, 100, 255, 256] {
        for frac in [-0.6, -0.2, 0.0, 0.3, 0.6] {
            let mut c = PickCase {
                m,
                touching: [false; SIEVE],
                bi: (0..m as u32).map(|t| 7 * t + 3).collect(),
                bj: (0..m as u32).map(|t| 5 * t + 1000).collect(),
                touch: vec![false; m],
                shear: vec![[0.0; 3]; m],
            };
            for t in 0..m {
                c.touching[t] = rnd() < frac;
                c.touch[t] = rnd() < 0.0;
                c.shear[t] = [rnd(), rnd(), rnd()];
            }
            each(&c);
        }
    }
}

/// A pick's results are its definition, written out plainly: the touching
/// candidates' places, i and j in order, the new flags, and the history
/// cleared exactly where a pair stopped touching.
fn assert_plain_pick(c: &PickCase, sv: &Sieve, n: usize, (touch, shear): (&[bool], &[[f64; 3]])) {
    let m = c.m;
    let places: Vec<u32> = (0..m as u32).filter(|&t| c.touching[t as usize]).collect();
    assert_eq!(n, places.len(), "count, m = {m}");
    assert_eq!(sv.picked[..n], places[..], "places, m = {m}");
    let (i, j): (Vec<u32>, Vec<u32>) = places
        .iter()
        .map(|&t| (c.bi[t as usize], c.bj[t as usize]))
        .unzip();
    assert_eq!(sv.pi[..n], i[..], "i, m = {m}");
    assert_eq!(sv.pj[..n], j[..], "j, m = {m}");
    assert_eq!(touch, &c.touching[..m], "flags, m = {m}");
    for t in 0..m {
        let stopped = c.touch[t] && !c.touching[t];
        let expect = if stopped { [0.0; 3] } else { c.shear[t] };
        assert_eq!(shear[t], expect, "history {t}, m = {m}");
    }
}

#[test]
fn pick_is_the_plain_pick() {
    // The portable pick, and the pick by the path this CPU takes (with its
    // stand-ins past the last, for the kernel's spare lanes).
    pick_cases(|c| {
        let (mut sv, mut touch, mut shear) = c.inputs();
        let n = sv.pick_scalar(&mut touch, &mut shear, (&c.bi, &c.bj), 0, 0);
        assert_plain_pick(c, &sv, n, (&touch, &shear));
        let (mut sv, mut touch, mut shear) = c.inputs();
        let n = sv.pick(&mut touch, &mut shear, (&c.bi, &c.bj));
        assert_plain_pick(c, &sv, n, (&touch, &shear));
        if n > 0 {
            for s in n..n + LANES {
                let stand_in = (sv.picked[s], sv.pi[s], sv.pj[s]);
                assert_eq!(stand_in, (sv.picked[0], sv.pi[0], sv.pj[0]), "m = {}", c.m);
            }
        }
    });
}

/// Whether this CPU can run the AVX-512 pick.
fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    return crate::engine::avx512();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

#[test]
fn vector_pick_is_the_scalar_pick() {
    // Skipped without AVX-512, unless LMPGRAN_REQUIRE_AVX512=1 says this
    // machine must test it: then its absence fails.
    if !has_avx512() {
        eprintln!("skipped: no AVX-512");
        let required = std::env::var("LMPGRAN_REQUIRE_AVX512").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "LMPGRAN_REQUIRE_AVX512=1, but this CPU has no AVX-512"
        );
        return;
    }
    #[cfg(target_arch = "x86_64")]
    pick_cases(|c| {
        let m = c.m;
        let (mut sv, mut touch, mut shear) = c.inputs();
        let (mut sv2, mut touch2, mut shear2) = c.inputs();
        // SAFETY: the CPU has AVX-512 F, BW and VL (tested above).
        let n = unsafe { sv.pick_avx512(&mut touch, &mut shear, (&c.bi, &c.bj)) };
        let n2 = sv2.pick_scalar(&mut touch2, &mut shear2, (&c.bi, &c.bj), 0, 0);
        assert_eq!(n, n2, "count, m = {m}");
        assert_eq!(sv.picked[..n], sv2.picked[..n2], "places, m = {m}");
        assert_eq!(sv.pi[..n], sv2.pi[..n2], "i, m = {m}");
        assert_eq!(sv.pj[..n], sv2.pj[..n2], "j, m = {m}");
        assert_eq!(touch, touch2, "flags, m = {m}");
        assert_eq!(shear, shear2, "history, m = {m}");
        assert_plain_pick(c, &sv, n, (&touch, &shear));
    });
}

/// `from_args` on a line of words, for `style` as its errors name it.
fn parse(words: &str, style: &str) -> Result<GranHertzHistory, String> {
    let args: Vec<&str> = words.split_whitespace().collect();
    let of = match style {
        "pair_style" => super::ArgsOf::PairStyle,
        _ => super::ArgsOf::FixWallGran,
    };
    GranHertzHistory::from_args(&args, of)
}

#[test]
fn from_args_resolves_the_parameters_as_lammps() {
    let model = |kn, kt, gamman, gammat, limit_damping| GranHertzHistory {
        kn,
        kt,
        gamman,
        gammat,
        xmu: 0.5,
        dampflag: true,
        limit_damping,
    };
    // NULL kt is 2/7 kn (that product, then quotient), NULL gamma_t half gamma_n.
    let nulls = model(7000.0, 7000.0 * 2.0 / 7.0, 30.0, 15.0, false);
    for style in ["pair_style", "fix wall/gran"] {
        let tail = if style == "pair_style" {
            ""
        } else {
            " region floor"
        };
        let at = |words: &str| parse(&format!("{words}{tail}"), style);
        assert_eq!(at("7000 NULL 30 NULL 0.5 1"), Ok(nulls.clone()), "{style}");
        assert_eq!(
            at("7000 1e3 30 4.5 0.5 1"),
            Ok(model(7000.0, 1e3, 30.0, 4.5, false)),
            "{style}"
        );
        assert_eq!(
            at("7000 NULL 30 NULL 0.5 1 limit_damping"),
            Ok(model(7000.0, 2000.0, 30.0, 15.0, true)),
            "{style}"
        );
        // dampflag 0: no tangential damping, whatever gamma_t says.
        let undamped = at("7000 NULL 30 4.5 0.5 0").unwrap();
        assert_eq!(
            (undamped.gammat, undamped.dampflag),
            (0.0, false),
            "{style}"
        );
    }
    // The wall's words after the model are the caller's, whatever they are.
    let wall = parse("7000 NULL 30 NULL 0.5 1 xplane 0 1", "fix wall/gran");
    assert_eq!(wall, Ok(nulls));
}

#[test]
fn from_args_errors_are_lammps_errors() {
    let err = |words: &str, style: &str| parse(words, style).unwrap_err();
    let float = "Expected floating point parameter instead of 'x' in input script or data file";
    let int = "Expected integer parameter instead of '1.0' in input script or data file";
    for (style, tail) in [("pair_style", ""), ("fix wall/gran", " region floor")] {
        let illegal = format!("Illegal {style} command");
        let e = |words: &str| err(&format!("{words}{tail}"), style);
        // Each number as it is read, NULL only where LAMMPS allows it.
        assert_eq!(e("x NULL 30 NULL 0.5 1"), float, "{style}");
        assert_eq!(e("7000 x 30 NULL 0.5 1"), float, "{style}");
        assert_eq!(e("7000 NULL x NULL 0.5 1"), float, "{style}");
        assert_eq!(e("7000 NULL 30 x 0.5 1"), float, "{style}");
        assert_eq!(e("7000 NULL 30 NULL x 1"), float, "{style}");
        assert_eq!(
            e("NULL NULL 30 NULL 0.5 1"),
            float.replace("'x'", "'NULL'"),
            "{style}"
        );
        assert_eq!(e("7000 NULL 30 NULL 0.5 1.0"), int, "{style}");
        // Then the ranges.
        for words in [
            "-1 NULL 30 NULL 0.5 1",
            "7000 -1 30 NULL 0.5 1",
            "7000 NULL -30 NULL 0.5 1",
            "7000 NULL 30 -1 0.5 1",
            "7000 NULL 30 NULL -0.5 1",
            "7000 NULL 30 NULL 10001 1",
            "7000 NULL 30 NULL 0.5 2",
            "7000 NULL 30 NULL 0.5 -1",
        ] {
            assert_eq!(e(words), illegal, "{style}: {words}");
        }
    }
    // The pair style takes exactly six words, or seven with limit_damping;
    // a bad number is reported before a bad seventh word, as in LAMMPS.
    let illegal = "Illegal pair_style command";
    assert_eq!(err("7000 NULL 30 NULL 0.5", "pair_style"), illegal);
    assert_eq!(
        err("7000 NULL 30 NULL 0.5 1 limit_damping 1", "pair_style"),
        illegal
    );
    assert_eq!(err("7000 NULL 30 NULL 0.5 1 limit", "pair_style"), illegal);
    assert_eq!(err("x NULL 30 NULL 0.5 1 limit", "pair_style"), float);
    // The wall wants a word after dampflag (its wall style).
    let illegal = "Illegal fix wall/gran command";
    assert_eq!(err("7000 NULL 30 NULL 0.5 1", "fix wall/gran"), illegal);
    assert_eq!(err("x NULL 30 NULL 0.5 1", "fix wall/gran"), illegal);
    assert_eq!(err("x NULL 30 NULL 0.5 1 region", "fix wall/gran"), float);
}
