//! The wall fix's history layout, slot bookkeeping and kernels.

use super::history::*;
use super::kernel::*;
use super::pass::*;
use super::sieve::*;
use crate::contact::hertz::wall_contact;
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::Contact;

#[test]
fn an_atom_leaving_in_place_matches_the_history_relaid_without_it() {
    // 10 atoms in chunks of 4 (the last chunk partly padding), 3 slots
    // each, every slot distinct.
    let mut h = WallHistory::new(3, 10, 4);
    for i in 0..10 {
        h.ncontact[i] = (i % 3) as u8 + 1;
        h.exit[i] = (i % 2) as u8;
        h.inside[i] = i % 3 == 0;
        for k in 0..3 {
            let at = h.at(i, k);
            h.walls[at] = (10 * i + k) as u8;
            h.shear[at] = [i as f64, k as f64, 0.5];
        }
    }
    // Atom 2 leaves (atom 9's slots become padding), then atom 8, the
    // last (the layout loses its last chunk).
    let original = h.clone();
    let mut order: Vec<usize> = (0..10).collect();
    for leaving in [2, 8] {
        order.swap_remove(leaving);
        h.swap_remove(leaving);
        assert_eq!(h, original.relaid(&order, 4), "after atom {leaving} left");
    }
    assert_eq!(h.walls.len(), 8 * 3);
    assert_eq!(h.shear_of(2, 1), [9.0, 1.0, 0.5]);
}

#[test]
fn gravity_added_in_the_dense_pass_is_the_gravity_pass_then_the_wall() {
    // 37 atoms, every third off the fast path; forces with -0.0
    // components (adding gravity's +0.0 to one makes +0.0 both ways).
    let p = GranHertzHistory::new(1.0e5, None, 20.0, None, 0.5, 1, false).unwrap();
    let mut rnd = crate::test_support::centred_uniform(11);
    let n = 37;
    let mut sv = WallSieve::new();
    for li in 0..n {
        sv.fast[li] = li % 3 != 0;
        sv.code[li] = (li % 6) as u8;
        sv.dist[li] = 0.45 + 0.04 * rnd();
    }
    let vec3 = |rnd: &mut dyn FnMut() -> f64, s: f64| -> Vec<[f64; 3]> {
        (0..n).map(|_| [s * rnd(), s * rnd(), s * rnd()]).collect()
    };
    let (x, v, w) = (
        vec3(&mut rnd, 5.0),
        vec3(&mut rnd, 1.0),
        vec3(&mut rnd, 3.0),
    );
    let (radius, rmass) = (vec![0.5; n], vec![0.52; n]);
    let a = AtomsChunk {
        x: &x,
        v: &v,
        omega: &w,
        radius: &radius,
        rmass: &rmass,
    };
    let mut f0 = vec3(&mut rnd, 2.0);
    for (li, f) in f0.iter_mut().enumerate().step_by(4) {
        f[li % 3] = -0.0;
    }
    let (t0, h0) = (vec3(&mut rnd, 1.0), vec3(&mut rnd, 1e-3));
    let g = crate::fix::Gravity::vector("g".into(), 9.81, [0.0, 0.0, -1.0]).unwrap();
    // Apart: the gravity pass, then the dense wall pass.
    let (mut fa, mut ta, mut ha) = (f0.clone(), t0.clone(), h0.clone());
    g.post_force(&rmass, Some(0.52), &mut fa);
    single_faces_dense::<true, false, false>(
        &p,
        &sv,
        &a,
        (&mut fa, &mut ta, &mut ha),
        [0.0; 3],
        1e-4,
    );
    // Together.
    let (mut fb, mut tb, mut hb) = (f0.clone(), t0.clone(), h0.clone());
    let first = g.force_on(0.52);
    single_faces_dense::<true, false, true>(&p, &sv, &a, (&mut fb, &mut tb, &mut hb), first, 1e-4);
    let bits =
        |v: &[[f64; 3]]| -> Vec<u64> { v.as_flattened().iter().map(|x| x.to_bits()).collect() };
    assert_eq!(bits(&fa), bits(&fb));
    assert_eq!(bits(&ta), bits(&tb));
    assert_eq!(bits(&ha), bits(&hb));
    // The wall did act, and gravity reached the atoms off the fast path.
    assert_ne!(bits(&fa[1..2]), bits(&f0[1..2]));
    assert_eq!(fb[0][2], f0[0][2] + 0.52 * -9.81);
    assert_eq!(fb[0][0].to_bits(), 0.0f64.to_bits());
}

#[test]
fn resting_sphere_on_flat_wall() {
    let p = GranHertzHistory::new(1.0e4, None, 0.0, None, 0.5, 1, false).unwrap();
    let mut b = Batch::new();
    b.n = 1;
    b.del[2][0] = 0.45;
    b.r[0] = 0.45;
    b.radius[0] = 0.5;
    b.meff[0] = 1.0;
    batch_kernel::<true, false, false>(&p, &mut b, 1e-4);
    // F = kn * delta * sqrt(delta * R) for a flat wall.
    let delta: f64 = 0.05;
    let expect = 1.0e4 * delta * (delta * 0.5).sqrt();
    assert!((b.f[2][0] - expect).abs() < 1e-12 * expect);
    assert_eq!([b.f[0][0], b.f[1][0]], [0.0; 2]);
    assert_eq!([b.tor[0][0], b.tor[1][0], b.tor[2][0]], [0.0; 3]);
}

#[test]
fn spinning_sphere_on_wall_feels_friction_against_its_spin() {
    // A sphere on a floor (del = +z) spinning with omega_y = 2: its
    // bottom point moves at omega x r = (-1, 0, 0). Friction opposes
    // that slip (force along +x, capped at mu |Fn|) and its torque
    // opposes the spin.
    let p = GranHertzHistory::new(1.0e4, None, 10.0, None, 0.5, 1, false).unwrap();
    let mut b = Batch::new();
    b.n = 1;
    b.del[2][0] = 0.45;
    b.r[0] = 0.45;
    b.radius[0] = 0.5;
    b.meff[0] = 0.52;
    b.w[1][0] = 2.0;
    for _ in 0..100 {
        batch_kernel::<true, false, false>(&p, &mut b, 1e-4);
    }
    let fnormal = b.f[2][0];
    let ft = b.f[0][0].hypot(b.f[1][0]);
    assert!(
        ft > 0.0 && ft <= 0.5 * fnormal * (1.0 + 1e-12),
        "{ft} vs {fnormal}"
    );
    assert!(b.f[0][0] > 0.0);
    // The fix applies torque -= radius * tor, so tor_y > 0 slows omega_y.
    assert!(b.tor[1][0] > 0.0);
}

#[test]
fn history_moves_with_atoms_and_chunk_layout() {
    // Five atoms, three slots, chunks of 2: atom 4 is alone in chunk 2.
    let mut h = WallHistory::new(3, 5, 2);
    for i in 0..5 {
        h.ncontact[i] = i as u8;
        for k in 0..3 {
            let at = h.at(i, k);
            h.walls[at] = (10 * i + k) as u8;
            h.shear[at] = [i as f64, k as f64, 0.5];
        }
    }
    assert_eq!((h.at(3, 2), h.at(4, 1)), (6 + 4 + 1, 12 + 2));
    // New layout, atoms reversed: every slot goes with its atom.
    let order = [4, 3, 2, 1, 0];
    let n = h.relaid(&order, 4);
    assert_eq!(n.shear.len(), 2 * 4 * 3);
    for (k, &o) in order.iter().enumerate() {
        assert_eq!(n.ncontact[k], o as u8);
        for s in 0..3 {
            assert_eq!(n.walls[n.at(k, s)], (10 * o + s) as u8);
            assert_eq!(n.shear_of(k, s), [o as f64, s as f64, 0.5]);
        }
    }
    // Slot-major inside a chunk: slot 1 of atom 1 sits one chunk (4)
    // past its slot 0; atom 4 starts the second chunk's 4 x 3 slots.
    assert_eq!((n.at(1, 0), n.at(1, 1), n.at(4, 0)), (1, 5, 12));
}

#[test]
fn slot_bookkeeping_like_lammps() {
    // Atom 5 of a chunk, with three slots stored a chunk apart.
    let (li, chunk) = (5, 1000);
    let mut walls = vec![0u8; 3 * chunk];
    let mut shear = vec![[0.0; 3]; 3 * chunk];
    walls[li] = 4;
    shear[li] = [1.0, 2.0, 3.0];
    let mut nc = 1u8;
    let cs = [
        Contact {
            r: 0.4,
            del: [0.4, 0.0, 0.0],
            radius: 0.0,
            iwall: 0,
        },
        Contact {
            r: 0.4,
            del: [0.0, 0.0, 0.4],
            radius: 0.0,
            iwall: 4,
        },
    ];
    let mut c2r = [0; MAX_SLOTS];
    let mut slots = Slots {
        walls: &mut walls,
        shear: &mut shear,
        stride: chunk,
        li,
    };
    update_contacts(&mut nc, &mut slots, &cs, &mut c2r);
    assert_eq!(nc, 2);
    assert_eq!((walls[li], walls[chunk + li]), (4, 0));
    // Contact 0 (wall 0) uses slot c2r[0] = 1, contact 1 (wall 4) slot 0.
    assert_eq!(c2r[0], 1);
    assert_eq!(c2r[1], 0);
    assert_eq!(shear[li], [1.0, 2.0, 3.0]);
    assert_eq!(shear[chunk + li], [0.0; 3]);
    // Neighbouring atoms' slots are untouched.
    assert_eq!(walls[li + 1], 0);
}

#[test]
fn axis_kernel_is_bitwise_the_general_one() {
    let p = crate::test_support::thesis_model();
    let mut rnd = crate::test_support::centred_uniform(987654321);
    let (mut a, mut g) = (Batch::new(), Batch::new());
    for k in 0..BATCH {
        let axis = k % 3;
        let r = 0.5 - 0.2 * (rnd() + 0.5);
        for b in [&mut *a, &mut *g] {
            b.del[axis][k] = if k % 2 == 0 { r } else { -r };
            b.r[k] = r;
            b.radius[k] = 0.5;
            b.meff[k] = 0.52;
        }
        let (v, w, h) = (
            [rnd(), rnd(), if k % 5 == 0 { 0.0 } else { rnd() }],
            [rnd(), 3.0 * rnd(), rnd()],
            [0.01 * rnd(), 0.01 * rnd(), 0.0],
        );
        for b in [&mut *a, &mut *g] {
            for d in 0..3 {
                b.v[d][k] = v[d];
                b.w[d][k] = w[d];
                b.h[d][k] = if d == axis { 0.0 } else { h[d] };
            }
        }
    }
    a.n = BATCH;
    g.n = BATCH;
    for _ in 0..3 {
        batch_kernel::<true, false, true>(&p, &mut a, 1e-4);
        batch_kernel::<true, false, false>(&p, &mut g, 1e-4);
    }
    for k in 0..BATCH {
        for d in 0..3 {
            assert_eq!(a.f[d][k].to_bits(), g.f[d][k].to_bits(), "force {k} {d}");
            assert_eq!(
                a.tor[d][k].to_bits(),
                g.tor[d][k].to_bits(),
                "torque {k} {d}"
            );
            assert_eq!(a.h[d][k].to_bits(), g.h[d][k].to_bits(), "history {k} {d}");
        }
    }
}

/// `batch_kernel` for one combination of flags against
/// `contact::hertz::wall_contact`, lane by lane, over a few steps of each
/// lane's history: flat and curved (convex and concave) walls, or with
/// `AXIS` block faces; velocities from creeping to fast enough that
/// damping outweighs the spring and friction slides; some histories zero
/// (LAMMPS's `shrmag == 0` branch). Returns how many results of the last
/// step `limit_damping` changed.
fn wall_kernel_against_reference<const UPDATE: bool, const LIMIT: bool, const AXIS: bool>(
    seed: u64,
) -> usize {
    let p = GranHertzHistory::new(1.0e4, None, 20.0, None, 0.5, 1, LIMIT).unwrap();
    let free = GranHertzHistory::new(1.0e4, None, 20.0, None, 0.5, 1, false).unwrap();
    let mut rnd = crate::test_support::centred_uniform(seed);
    let mut b = Batch::new();
    let mut sh = [[0.0; 3]; BATCH];
    for k in 0..BATCH {
        let radius = if k % 2 == 0 { 0.5 } else { 0.3 };
        let r = radius * (0.8 + 0.35 * rnd());
        let del = if AXIS {
            let mut d = [0.0; 3];
            d[k % 3] = if k % 4 < 2 { r } else { -r };
            d
        } else {
            let u = [rnd(), rnd(), rnd()];
            let n = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            [r * u[0] / n, r * u[1] / n, r * u[2] / n]
        };
        let crad = match (AXIS, k % 3) {
            (true, _) | (false, 0) => 0.0,
            (false, 1) => 2.0 + rnd(),
            _ => -(3.0 + rnd()),
        };
        let speed = [0.01, 1.0, 20.0, 400.0][k % 4];
        let h = if k % 5 == 0 {
            [0.0; 3]
        } else {
            [1e-3 * rnd(), 1e-3 * rnd(), 1e-3 * rnd()]
        };
        let ct = Contact {
            r,
            del,
            radius: crad,
            iwall: 0,
        };
        let v = [speed * rnd(), speed * rnd(), speed * rnd()];
        let w = [speed * rnd(), speed * rnd(), speed * rnd()];
        b.push((k, k), &ct, (v, w, h), radius, 0.4 + rnd());
        sh[k] = h;
    }
    let bits = |x: f64| x.to_bits();
    let mut limited = 0;
    for step in 0..4 {
        batch_kernel::<UPDATE, LIMIT, AXIS>(&p, &mut b, 1e-4);
        limited = 0;
        for k in 0..BATCH {
            let at = |a: &[[f64; BATCH]; 3]| [a[0][k], a[1][k], a[2][k]];
            let reference = |p: &GranHertzHistory, h: &mut [f64; 3]| {
                let (rsq, crad) = (b.r[k] * b.r[k], b.crad[k]);
                let (v, w, radius, meff) = (at(&b.v), at(&b.w), b.radius[k], b.meff[k]);
                wall_contact(
                    p,
                    rsq,
                    at(&b.del),
                    crad,
                    v,
                    w,
                    radius,
                    meff,
                    h,
                    1e-4,
                    UPDATE,
                )
            };
            let mut unclamped = sh[k];
            let pf = reference(&p, &mut sh[k]);
            limited += usize::from(reference(&free, &mut unclamped) != pf);
            let lane = format!("step {step} lane {k}");
            assert_eq!(at(&b.f).map(bits), pf.f.map(bits), "force, {lane}");
            assert_eq!(at(&b.tor).map(bits), pf.tor.map(bits), "torque, {lane}");
            assert_eq!(at(&b.h).map(bits), sh[k].map(bits), "history, {lane}");
        }
    }
    limited
}

#[test]
fn kernels_are_bitwise_the_reference_wall_contact() {
    // The lanes clamped by limit_damping differ from the free ones.
    assert!(wall_kernel_against_reference::<true, true, false>(3) > 0);
    assert!(wall_kernel_against_reference::<true, true, true>(4) > 0);
    assert!(wall_kernel_against_reference::<false, true, false>(5) > 0);
    assert!(wall_kernel_against_reference::<false, true, true>(6) > 0);
    wall_kernel_against_reference::<true, false, false>(7);
    wall_kernel_against_reference::<true, false, true>(8);
    wall_kernel_against_reference::<false, false, false>(9);
    wall_kernel_against_reference::<false, false, true>(10);
}
