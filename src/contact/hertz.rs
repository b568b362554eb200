//! The contact law of LAMMPS 29Sep2021 `gran/hertz/history`, the pair
//! style's and `fix wall/gran ... hertz/history`'s, in one place.
//!
//! [`contact`] (pair) and [`wall_contact`] (wall) are the reference
//! formulas: one contact, scalar, in LAMMPS's operation order, so that
//! results agree with LAMMPS to the last bit. They are also the test
//! oracles of the vectorised kernels, which must give their results bit
//! for bit. `normal_ccel` and `tangential` are the parts those kernels
//! inline: the same IEEE operations in the same order.

use crate::pair::gran_hertz_history::GranHertzHistory;

/// Force on i and the torque terms of one contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    /// Force on atom i (atom j gets the opposite).
    pub f: [f64; 3],
    /// `rinv * (del x fs)`: atom k's torque changes by `-radius_k * tor`.
    pub tor: [f64; 3],
}

/// One i-j contact, the reference formula (LAMMPS's
/// `PairGranHertzHistory::compute` for one pair, its branches as written):
/// the vectorised kernels are tested bitwise against it.
/// `del = x_i - x_j` (j at its periodic image),
/// `shear` is the pair's history, advanced when `update` is set (not during
/// setup). Returns None when the spheres do not overlap (the caller then
/// clears the history, as LAMMPS does for non-touching neighbors).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn contact(
    p: &GranHertzHistory,
    del: [f64; 3],
    vi: [f64; 3],
    vj: [f64; 3],
    wi: [f64; 3],
    wj: [f64; 3],
    radi: f64,
    radj: f64,
    mi: f64,
    mj: f64,
    shear: &mut [f64; 3],
    dt: f64,
    update: bool,
) -> Option<PairForce> {
    let [delx, dely, delz] = del;
    let rsq = delx * delx + dely * dely + delz * delz;
    let radsum = radi + radj;
    if rsq >= radsum * radsum {
        return None;
    }
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;

    let vr1 = vi[0] - vj[0];
    let vr2 = vi[1] - vj[1];
    let vr3 = vi[2] - vj[2];
    let vnnr = vr1 * delx + vr2 * dely + vr3 * delz;
    let vn1 = delx * vnnr * rsqinv;
    let vn2 = dely * vnnr * rsqinv;
    let vn3 = delz * vnnr * rsqinv;
    let vt1 = vr1 - vn1;
    let vt2 = vr2 - vn2;
    let vt3 = vr3 - vn3;

    let wr1 = (radi * wi[0] + radj * wj[0]) * rinv;
    let wr2 = (radi * wi[1] + radj * wj[1]) * rinv;
    let wr3 = (radi * wi[2] + radj * wj[2]) * rinv;

    let meff = mi * mj / (mi + mj);

    let mut ccel = normal_ccel((p.kn, p.gamman), radsum, (r, rinv, rsqinv), meff, vnnr);
    let polyhertz = ((radsum - r) * radi * radj / radsum).sqrt();
    ccel *= polyhertz;
    Some(history_force(
        p,
        del,
        (r, rinv, rsqinv),
        [vt1, vt2, vt3],
        [wr1, wr2, wr3],
        meff,
        polyhertz,
        ccel,
        shear,
        dt,
        update,
    ))
}

/// One sphere-on-wall contact, the reference formula (LAMMPS's
/// `FixWallGran::hertz_history`, its branches as written, for a region
/// at rest): the wall kernels are tested bitwise against it. `del` is
/// from the wall's contact point to the sphere's centre, `rsq` its squared
/// length as LAMMPS's caller forms it (`r * r` of the region's contact),
/// `rwall` the surface's curvature radius (0: flat), `meff` the sphere's
/// mass. `shear` is the contact's history, advanced when `update` is set.
#[allow(clippy::too_many_arguments)]
pub fn wall_contact(
    p: &GranHertzHistory,
    rsq: f64,
    del: [f64; 3],
    rwall: f64,
    v: [f64; 3],
    w: [f64; 3],
    radius: f64,
    meff: f64,
    shear: &mut [f64; 3],
    dt: f64,
    update: bool,
) -> PairForce {
    let [dx, dy, dz] = del;
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;

    let [vr1, vr2, vr3] = v;
    let vnnr = vr1 * dx + vr2 * dy + vr3 * dz;
    let vn1 = dx * vnnr / rsq;
    let vn2 = dy * vnnr / rsq;
    let vn3 = dz * vnnr / rsq;
    let vt = [vr1 - vn1, vr2 - vn2, vr3 - vn3];

    let wr = [
        radius * w[0] * rinv,
        radius * w[1] * rinv,
        radius * w[2] * rinv,
    ];

    // The pair's spring and damping with radsum the sphere's radius.
    let mut ccel = normal_ccel((p.kn, p.gamman), radius, (r, rinv, rsqinv), meff, vnnr);
    let polyhertz = if rwall == 0.0 {
        ((radius - r) * radius).sqrt()
    } else {
        ((radius - r) * radius * rwall / (rwall + radius)).sqrt()
    };
    ccel *= polyhertz;
    history_force(
        p,
        del,
        (r, rinv, rsqinv),
        vt,
        wr,
        meff,
        polyhertz,
        ccel,
        shear,
        dt,
        update,
    )
}

/// The part of LAMMPS's pair and wall `hertz_history` that is the same
/// code once the normal force `ccel` (times `polyhertz`) is known, with
/// its branches: what [`tangential`] is branch-free.
#[allow(clippy::too_many_arguments)]
fn history_force(
    p: &GranHertzHistory,
    [delx, dely, delz]: [f64; 3],
    (r, rinv, rsqinv): (f64, f64, f64),
    [vt1, vt2, vt3]: [f64; 3],
    [wr1, wr2, wr3]: [f64; 3],
    meff: f64,
    polyhertz: f64,
    mut ccel: f64,
    shear: &mut [f64; 3],
    dt: f64,
    update: bool,
) -> PairForce {
    if p.limit_damping && ccel < 0.0 {
        ccel = 0.0;
    }

    let vtr1 = vt1 - (delz * wr2 - dely * wr3);
    let vtr2 = vt2 - (delx * wr3 - delz * wr1);
    let vtr3 = vt3 - (dely * wr1 - delx * wr2);

    if update {
        shear[0] += vtr1 * dt;
        shear[1] += vtr2 * dt;
        shear[2] += vtr3 * dt;
    }
    let shrmag = (shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2]).sqrt();
    let rsht = (shear[0] * delx + shear[1] * dely + shear[2] * delz) * rsqinv;
    if update {
        shear[0] -= rsht * delx;
        shear[1] -= rsht * dely;
        shear[2] -= rsht * delz;
    }

    let mgt = meff * p.gammat;
    let mut fs1 = -polyhertz * (p.kt * shear[0] + mgt * vtr1);
    let mut fs2 = -polyhertz * (p.kt * shear[1] + mgt * vtr2);
    let mut fs3 = -polyhertz * (p.kt * shear[2] + mgt * vtr3);

    let fs = (fs1 * fs1 + fs2 * fs2 + fs3 * fs3).sqrt();
    let fnn = p.xmu * (ccel * r).abs();
    if fs > fnn {
        if shrmag != 0.0 {
            let s = fnn / fs;
            shear[0] = s * (shear[0] + mgt * vtr1 / p.kt) - mgt * vtr1 / p.kt;
            shear[1] = s * (shear[1] + mgt * vtr2 / p.kt) - mgt * vtr2 / p.kt;
            shear[2] = s * (shear[2] + mgt * vtr3 / p.kt) - mgt * vtr3 / p.kt;
            fs1 *= s;
            fs2 *= s;
            fs3 *= s;
        } else {
            fs1 = 0.0;
            fs2 = 0.0;
            fs3 = 0.0;
        }
    }

    PairForce {
        f: [delx * ccel + fs1, dely * ccel + fs2, delz * ccel + fs3],
        tor: [
            rinv * (dely * fs3 - delz * fs2),
            rinv * (delz * fs1 - delx * fs3),
            rinv * (delx * fs2 - dely * fs1),
        ],
    }
}

/// LAMMPS's `ccel` before its Hertz factor `polyhertz`: the spring
/// `kn (radsum - r) / r` minus the normal damping `meff gamman vnnr / r^2`
/// (`vnnr` is the relative velocity along `del`, times r).
#[inline(always)]
pub(crate) fn normal_ccel(
    (kn, gamman): (f64, f64),
    radsum: f64,
    (r, rinv, rsqinv): (f64, f64, f64),
    meff: f64,
    vnnr: f64,
) -> f64 {
    let damp = meff * gamman * vnnr * rsqinv;
    kn * (radsum - r) * rinv - damp
}

/// What LAMMPS's pair and wall `hertz_history` share once the normal force
/// `ccel` (Hertz spring and damping, times `polyhertz`) is known: the
/// `limit_damping` clamp, the relative velocity at the contact
/// `vt - del x wr`, shear history advanced and rotated into the tangent
/// plane, spring plus damping force, Coulomb cap rescaling the history; then
/// the total force and the torque term `rinv * (del x fs)`. Branch-free
/// (selects), so batch loops that inline it vectorise; the same IEEE
/// operations as the references' `history_force`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn tangential<const UPDATE: bool, const LIMIT: bool>(
    p: &GranHertzHistory,
    del: [f64; 3],
    r: f64,
    rinv: f64,
    rsqinv: f64,
    vt: [f64; 3],
    wr: [f64; 3],
    shear: [f64; 3],
    meff: f64,
    polyhertz: f64,
    mut ccel: f64,
    dt: f64,
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let (kt, gammat, xmu) = (p.kt, p.gammat, p.xmu);
    let [delx, dely, delz] = del;
    if LIMIT {
        ccel = if ccel < 0.0 { 0.0 } else { ccel };
    }
    let [wr1, wr2, wr3] = wr;
    let vtr1 = vt[0] - (delz * wr2 - dely * wr3);
    let vtr2 = vt[1] - (delx * wr3 - delz * wr1);
    let vtr3 = vt[2] - (dely * wr1 - delx * wr2);
    let [mut s1, mut s2, mut s3] = shear;
    if UPDATE {
        s1 += vtr1 * dt;
        s2 += vtr2 * dt;
        s3 += vtr3 * dt;
    }
    // LAMMPS tests `shrmag != 0` with shrmag = sqrt(|s|^2); the square
    // root is non-zero exactly when its argument is, so it is not taken.
    let shr2 = s1 * s1 + s2 * s2 + s3 * s3;
    let rsht = (s1 * delx + s2 * dely + s3 * delz) * rsqinv;
    if UPDATE {
        s1 -= rsht * delx;
        s2 -= rsht * dely;
        s3 -= rsht * delz;
    }
    let mgt = meff * gammat;
    let fs1 = -polyhertz * (kt * s1 + mgt * vtr1);
    let fs2 = -polyhertz * (kt * s2 + mgt * vtr2);
    let fs3 = -polyhertz * (kt * s3 + mgt * vtr3);
    let fs = (fs1 * fs1 + fs2 * fs2 + fs3 * fs3).sqrt();
    let fnn = xmu * (ccel * r).abs();
    let slide = fs > fnn;
    let rescale = slide && shr2 != 0.0;
    let sc = fnn / fs;
    let d1 = mgt * vtr1 / kt;
    let d2 = mgt * vtr2 / kt;
    let d3 = mgt * vtr3 / kt;
    let sh = [
        if rescale { sc * (s1 + d1) - d1 } else { s1 },
        if rescale { sc * (s2 + d2) - d2 } else { s2 },
        if rescale { sc * (s3 + d3) - d3 } else { s3 },
    ];
    let cap = |fsk: f64| {
        if rescale {
            fsk * sc
        } else if slide {
            0.0
        } else {
            fsk
        }
    };
    let (g1, g2, g3) = (cap(fs1), cap(fs2), cap(fs3));
    let f = [delx * ccel + g1, dely * ccel + g2, delz * ccel + g3];
    let tor = [
        rinv * (dely * g3 - delz * g2),
        rinv * (delz * g1 - delx * g3),
        rinv * (delx * g2 - dely * g1),
    ];
    (sh, f, tor)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> GranHertzHistory {
        GranHertzHistory::new(1.0e4, None, 10.0, None, 0.5, 1, false).unwrap()
    }

    #[test]
    fn head_on_static_overlap_is_hertz() {
        // Two unit-diameter spheres 0.9 apart: overlap 0.1 along x.
        // F = kn * delta * sqrt(delta * R*R/(2R)) with R = 0.5.
        let p = model();
        let mut sh = [0.0; 3];
        let m = 4.0 * std::f64::consts::PI / 3.0 * 0.125;
        let f = contact(
            &p,
            [0.9, 0.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true,
        )
        .unwrap();
        let delta: f64 = 0.1;
        let expect = 1.0e4 * delta * (delta * 0.25).sqrt();
        assert!(
            (f.f[0] - expect).abs() < 1e-12 * expect,
            "{} vs {expect}",
            f.f[0]
        );
        assert_eq!(f.f[1], 0.0);
        assert_eq!(sh, [0.0; 3]);
        assert!(contact(
            &p,
            [1.0, 0.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true
        )
        .is_none());
    }

    #[test]
    fn normal_damping_opposes_approach() {
        let p = model();
        let m = 1.0;
        let mut sh = [0.0; 3];
        // i at +x moving towards j: vnnr < 0, damping adds repulsion.
        let f = contact(
            &p,
            [0.95, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true,
        )
        .unwrap();
        let r: f64 = 0.95;
        let ph = ((1.0 - r) * 0.25f64).sqrt();
        let meff = 0.5;
        let ccel = (1.0e4 * (1.0 - r) / r - meff * 10.0 * (-r) / (r * r)) * ph;
        assert!((f.f[0] - r * ccel).abs() < 1e-12 * f.f[0].abs());
    }

    #[test]
    fn sliding_contact_caps_at_coulomb() {
        // Tangential velocity large enough to slide: |Ft| = mu |Fn|.
        let p = model();
        let m = 1.0;
        let mut sh = [0.0; 3];
        for _ in 0..200 {
            let f = contact(
                &p,
                [0.9, 0.0, 0.0],
                [0.0, 50.0, 0.0],
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
                0.5,
                0.5,
                m,
                m,
                &mut sh,
                1e-4,
                true,
            )
            .unwrap();
            let ft = (f.f[1] * f.f[1] + f.f[2] * f.f[2]).sqrt();
            assert!(ft <= 0.5 * f.f[0].abs() * (1.0 + 1e-12));
        }
        let f = contact(
            &p,
            [0.9, 0.0, 0.0],
            [0.0, 50.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true,
        )
        .unwrap();
        assert!((f.f[1].abs() - 0.5 * f.f[0]).abs() < 1e-9 * f.f[0]);
        assert!(f.f[1] < 0.0, "friction opposes sliding");
        // Torque on i: -radi * tor, about z for a y-force at -x contact offset.
        assert!(f.tor[2] != 0.0);
    }
}
