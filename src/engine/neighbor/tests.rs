//! Unit tests of the list: pairs and images found, history carried, the
//! buffers' reuse, and the search's scans.

use super::build::{CellPoints, Probe};
use super::*;
use crate::engine::atoms::Atoms;
use crate::engine::domain::{Boundary, Domain};

/// A list built from scratch (no list to recycle), skin 0.5, cutoff 1.5.
fn fresh(a: &Atoms, history: &PriorHistory, newton: bool) -> PairList {
    build(
        a,
        &domain(),
        (0.5, 1.5),
        history,
        newton,
        2000,
        PairList::default(),
    )
    .expect("within neigh_modify one")
}

fn domain() -> Domain {
    Domain {
        lo: [0.0, 0.0, 0.0],
        hi: [10.0, 10.0, 10.0],
        boundary: [
            [Boundary::Periodic; 2],
            [Boundary::Periodic; 2],
            [Boundary::Fixed; 2],
        ],
    }
}

#[test]
fn finds_pairs_and_periodic_images_from_both_sides_with_newton_off() {
    let mut a = Atoms::default();
    a.push_default(1, 1, [0.2, 5.0, 5.0]);
    a.push_default(2, 1, [9.7, 5.0, 5.0]); // image of 1 at distance 0.5
    a.push_default(3, 1, [1.1, 5.0, 5.0]); // 0.9 from atom 1
    a.push_default(4, 1, [5.0, 5.0, 5.0]); // alone
    let l = fresh(&a, &PriorHistory::default(), false);
    let mut got: Vec<(u32, u32, [i32; 3])> = (0..l.len())
        .map(|p| (l.i[p], l.j[p], shift_of(l.shift[p])))
        .collect();
    got.sort();
    // 1-2 across x from both sides (each with the other's image), 1-3
    // direct, 2-3 across x (9.7 -> 1.1 is 1.4 apart: within 1.5) from
    // both sides.
    assert_eq!(
        got,
        vec![
            (0, 1, [-1, 0, 0]),
            (0, 2, [0, 0, 0]),
            (1, 0, [1, 0, 0]),
            (1, 2, [1, 0, 0]),
            (2, 1, [-1, 0, 0]),
        ]
    );
    assert_eq!(l.i_start, vec![0, 2, 4, 5, 5]);
}

#[test]
fn history_follows_ids_with_sign() {
    let mut a = Atoms::default();
    a.push_default(5, 1, [1.0, 5.0, 5.0]);
    a.push_default(2, 1, [1.8, 5.0, 5.0]);
    // Recorded by id 2 as i (when id 2 was atom 0 and id 5 atom 1): the
    // pair is now (i = id 5, j = id 2), so its history is id 2's, negated.
    let hist = PriorHistory::from_records(vec![2, 5], &[(0, 1, [0.0, 1e-3, 0.0])]);
    let mut l = fresh(&a, &hist, false);
    assert_eq!(l.shear[0], [0.0, -1e-3, 0.0]);
    assert!(l.touch[0]);
    // Carried on as the new list's own record, by index and id.
    l.filter_candidates(&a, [10.0; 3], 0.1);
    let again = l.prior_history(&a.id);
    assert_eq!(again.record(0, 1), Some([0.0, -1e-3, 0.0]));
    assert_eq!(again.record(1, 0), None);
    // Atoms reordered since (ids 2 and 5 swapped places): found by id.
    let mut b = Atoms::default();
    b.push_default(2, 1, [1.8, 5.0, 5.0]);
    b.push_default(5, 1, [1.0, 5.0, 5.0]);
    let l2 = fresh(&b, &again, false);
    assert_eq!((l2.i[0], l2.j[0]), (0, 1));
    assert_eq!(l2.shear[0], [0.0, 1e-3, 0.0], "id 2's own side again");
}

#[test]
fn pairs_across_a_periodic_boundary_keep_a_history_per_side() {
    let mut a = Atoms::default();
    a.push_default(1, 1, [0.2, 5.0, 5.0]);
    a.push_default(2, 1, [9.7, 5.0, 5.0]);
    let hist = PriorHistory::from_records(
        vec![1, 2],
        &[(0, 1, [0.0, 1e-3, 0.0]), (1, 0, [0.0, 2e-3, 0.0])],
    );
    let l = fresh(&a, &hist, false);
    assert_eq!(l.len(), 2);
    assert_eq!((l.i[0], l.j[0], l.shear[0]), (0, 1, [0.0, 1e-3, 0.0]));
    assert_eq!((l.i[1], l.j[1], l.shear[1]), (1, 0, [0.0, 2e-3, 0.0]));
    // Carried through the list's own records to the next build: the
    // higher index's record names the lower one (only an image pair
    // can), and is found, not replaced by the other side's negated.
    let mut l = l;
    l.filter_candidates(&a, [10.0; 3], 0.1);
    assert_eq!(l.cand_shear, vec![[0.0, 1e-3, 0.0], [0.0, 2e-3, 0.0]]);
    let again = fresh(&a, &l.prior_history(&a.id), false);
    assert_eq!(again.shear, vec![[0.0, 1e-3, 0.0], [0.0, 2e-3, 0.0]]);
    // A pair inside the box is recorded from its lower index: its
    // higher index takes the record negated.
    let mut b = Atoms::default();
    b.push_default(1, 1, [5.0, 5.0, 5.0]);
    b.push_default(2, 1, [5.9, 5.0, 5.0]);
    let hist = PriorHistory::from_records(vec![1, 2], &[(0, 1, [0.0, 1e-3, 0.0])]);
    let mut l = fresh(&b, &hist, false);
    l.filter_candidates(&b, [10.0; 3], 0.1);
    let mut swapped = Atoms::default();
    swapped.push_default(2, 1, [5.9, 5.0, 5.0]);
    swapped.push_default(1, 1, [5.0, 5.0, 5.0]);
    let again = fresh(&swapped, &l.prior_history(&b.id), false);
    assert_eq!((again.i[0], again.j[0]), (0, 1));
    assert_eq!(again.shear, vec![[0.0, -1e-3, 0.0]]);
}

#[test]
fn with_newton_on_a_periodic_pair_is_listed_once() {
    let mut a = Atoms::default();
    a.push_default(1, 1, [0.2, 5.0, 5.0]);
    a.push_default(2, 1, [9.7, 5.0, 5.0]);
    let l = fresh(&a, &PriorHistory::default(), true);
    let got: Vec<(u32, u32, [i32; 3])> = (0..l.len())
        .map(|p| (l.i[p], l.j[p], shift_of(l.shift[p])))
        .collect();
    assert_eq!(got, vec![(0, 1, [-1, 0, 0])]);
    assert!(!l.one_sided(0), "acts on both atoms");
    let off = fresh(&a, &PriorHistory::default(), false);
    assert_eq!(off.len(), 2);
    assert!(
        off.one_sided(0) && off.one_sided(1),
        "each side acts on its own atom"
    );
}

#[test]
fn sized_reuses_its_room_and_replaces_with_headroom() {
    let v = sized(Vec::<u32>::with_capacity(100), 60);
    let p = v.as_ptr();
    let v = sized(v, 90);
    assert_eq!(
        (v.len(), v.as_ptr()),
        (90, p),
        "grown in place within its capacity"
    );
    let v = sized(v, 400);
    assert_eq!(v.len(), 400);
    assert!(v.capacity() >= 500, "a quarter more room: {}", v.capacity());
    let p = v.as_ptr();
    let v = sized(v, 480);
    assert_eq!((v.len(), v.as_ptr()), (480, p), "the next growth fits");
}

/// Points for the scan tests, from `rnd`: in a 3x3x3 box, radii 0.4..0.6,
/// owned (code 13) and images (other codes), atom indices around the
/// probes'.
fn scan_points(rnd: &mut impl FnMut() -> f64) -> CellPoints {
    let n = 300;
    let mut pts = CellPoints {
        x: vec![],
        y: vec![],
        z: vec![],
        r: vec![],
        q: vec![],
        k: vec![],
        code: vec![],
        bin: vec![],
    };
    for q in 0..n {
        pts.x.push(3.0 * rnd());
        pts.y.push(3.0 * rnd());
        pts.z.push(3.0 * rnd());
        pts.r.push(0.5 + 0.2 * rnd());
        pts.q.push(q as u32);
        pts.k.push((20.0 + 40.0 * rnd()) as u32);
        pts.code.push(if rnd() < 0.2 {
            13
        } else {
            (13.5 + 26.0 * rnd()) as u8 % 27
        });
        pts.bin.push([0; 3]);
    }
    // One point exactly at the cutoff from the first probe (kept: <=).
    pts.x[5] = 0.0;
    pts.y[5] = 0.0;
    pts.z[5] = 2.0;
    pts.r[5] = 0.5;
    pts.k[5] = 60;
    pts.code[5] = 13;
    // Near the probes: each probe atom itself (code 13, never its own
    // neighbor) and images of it with lower and higher codes (newton on
    // lists only the higher).
    for (q, k) in (6..27).zip((40..47).cycle()) {
        (pts.x[q], pts.y[q], pts.z[q]) = (0.1 * rnd(), 0.1 * rnd(), 0.1 * rnd());
        pts.k[q] = k;
        pts.code[q] = [13, 4, 22][(q - 6) / 7];
    }
    pts
}

/// [`CellPoints::scan`] by its definition, one point and one condition at
/// a time, to test the scans against.
fn scan_reference(pts: &CellPoints, runs: &[(usize, usize)], p: &Probe, out: &mut Vec<u64>) {
    for &(a, b) in runs {
        for s in a..b {
            let (k, code) = (pts.k[s] as usize, pts.code[s]);
            let listed = if code == 13 {
                // An owned atom: from the lower index (never i itself).
                k > p.i
            } else if p.newton {
                // An image, once: from the lower index, or from i itself
                // for the image of i with the higher code.
                k > p.i || (k == p.i && code > 13)
            } else {
                // Every image: the pair is listed from both sides.
                true
            };
            let d = [p.x[0] - pts.x[s], p.x[1] - pts.y[s], p.x[2] - pts.z[s]];
            let cut = p.r + pts.r[s] + p.skin;
            if listed && d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= cut * cut {
                out.push(s as u64);
            }
        }
    }
}

/// Check `scan` against [`scan_reference`] on 200 random probes (newton
/// off and on in turn, the first with its cutoff through a point), each
/// with runs of every length from empty to longer than a vector, one run a
/// call after a place already in `out`, and several runs in one call.
fn check_scan(scan: impl Fn(&CellPoints, &[(usize, usize)], &Probe, &mut Vec<u64>)) {
    let mut rnd = crate::test_support::centred_uniform(99);
    let pts = scan_points(&mut rnd);
    let n = pts.x.len();
    let mut kept = 0;
    for trial in 0..200 {
        let probe = Probe {
            x: if trial == 0 {
                [0.0; 3]
            } else {
                [rnd(), rnd(), rnd()]
            },
            r: 0.5 + if trial == 0 { 0.0 } else { 0.2 * rnd() },
            i: 40 + (trial % 7),
            skin: if trial == 0 { 1.0 } else { 0.3 + rnd() },
            newton: trial % 2 == 1,
        };
        for (a, b) in [(0, 0), (3, 4), (0, 7), (5, 13), (6, 27), (10, 26), (0, n)] {
            let (mut got, mut want) = (vec![7u64], vec![7u64]);
            scan(&pts, &[(a, b)], &probe, &mut got);
            scan_reference(&pts, &[(a, b)], &probe, &mut want);
            assert_eq!(got, want, "trial {trial}, run {a}..{b}");
            kept += got.len() - 1;
            if trial == 0 && a == 0 && b == 7 {
                assert!(got.contains(&5), "a point at the cutoff is a neighbor");
            }
        }
        // The runs' hits in run order.
        let runs = [(3, 4), (5, 13), (13, 13), (20, 45), (250, 300)];
        let (mut got, mut want) = (vec![], vec![]);
        scan(&pts, &runs, &probe, &mut got);
        scan_reference(&pts, &runs, &probe, &mut want);
        assert_eq!(got, want, "trial {trial}, several runs");
    }
    assert!(kept > 1000, "the scans found neighbors ({kept})");
}

#[test]
fn scalar_scan_is_the_reference() {
    check_scan(|pts, runs, p, out| {
        for &run in runs {
            pts.scan_scalar(run, p, out);
        }
    });
}

/// Whichever path this CPU takes.
#[test]
fn scan_is_the_reference() {
    check_scan(|pts, runs, p, out| pts.scan(runs, p, out));
}

/// Bit for bit the scalar scan. Without AVX-512 the test cannot run; it
/// says so, and fails if `LMPGRAN_REQUIRE_AVX512=1` (for machines that
/// must exercise it).
#[test]
fn vector_scan_is_the_scalar_scan() {
    #[cfg(target_arch = "x86_64")]
    let present = crate::engine::avx512();
    #[cfg(not(target_arch = "x86_64"))]
    let present = false;
    if !present {
        eprintln!("skipped: no AVX-512");
        assert!(
            std::env::var("LMPGRAN_REQUIRE_AVX512").as_deref() != Ok("1"),
            "LMPGRAN_REQUIRE_AVX512=1, but this CPU has no AVX-512"
        );
        return;
    }
    #[cfg(target_arch = "x86_64")]
    check_scan(|pts, runs, p, out| {
        let mut scalar = out.clone();
        for &run in runs {
            pts.scan_scalar(run, p, &mut scalar);
        }
        // SAFETY: this CPU has AVX-512 F, BW and VL (checked above).
        unsafe { pts.scan_avx512(runs, p, out) };
        assert_eq!(*out, scalar);
    });
}
