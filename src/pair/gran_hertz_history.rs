//! `pair_style gran/hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping]`.
//!
//! Hertzian normal force with velocity damping, tangential spring with
//! shear history and damping, capped by Coulomb friction — the formulas of
//! LAMMPS 29Sep2021 `PairGranHertzHistory::compute`, in its operation order
//! so that results agree to round-off.

#[derive(Clone, Debug, PartialEq)]
pub struct GranHertzHistory {
    pub kn: f64,
    pub kt: f64,
    pub gamman: f64,
    pub gammat: f64,
    pub xmu: f64,
    pub dampflag: bool,
    pub limit_damping: bool,
}

impl GranHertzHistory {
    /// Parameters as `PairGranHertzHistory::settings` resolves them: `NULL`
    /// kt is 2/7 kn, `NULL` gamma_t is gamma_n/2, dampflag 0 zeroes gamma_t.
    /// (In every unit system this engine supports, nktv2p is 1.)
    pub fn new(
        kn: f64,
        kt: Option<f64>,
        gamman: f64,
        gammat: Option<f64>,
        xmu: f64,
        dampflag: i64,
        limit_damping: bool,
    ) -> Result<Self, String> {
        let kt = kt.unwrap_or(kn * 2.0 / 7.0);
        let mut gammat = gammat.unwrap_or(0.5 * gamman);
        if dampflag == 0 {
            gammat = 0.0;
        }
        if kn < 0.0
            || kt < 0.0
            || gamman < 0.0
            || gammat < 0.0
            || !(0.0..=10000.0).contains(&xmu)
            || !(0..=1).contains(&dampflag)
        {
            return Err("Illegal pair_style command".into());
        }
        Ok(Self {
            kn,
            kt,
            gamman,
            gammat,
            xmu,
            dampflag: dampflag == 1,
            limit_damping,
        })
    }
}

/// Force on i and the torque terms of one contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    /// Force on atom i (atom j gets the opposite).
    pub f: [f64; 3],
    /// `rinv * (del x fs)`: atom k's torque changes by `-radius_k * tor`.
    pub tor: [f64; 3],
}

/// One i-j contact. `del = x_i - x_j` (j at its periodic image),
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

    let damp = meff * p.gamman * vnnr * rsqinv;
    let mut ccel = p.kn * (radsum - r) * rinv - damp;
    let polyhertz = ((radsum - r) * radi * radj / radsum).sqrt();
    ccel *= polyhertz;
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

    Some(PairForce {
        f: [delx * ccel + fs1, dely * ccel + fs2, delz * ccel + fs3],
        tor: [
            rinv * (dely * fs3 - delz * fs2),
            rinv * (delz * fs1 - delx * fs3),
            rinv * (delx * fs2 - dely * fs1),
        ],
    })
}

/// Pair forces for the whole neighbor list, added into `f` and `torque`.
///
/// Contacts are evaluated in parallel into a per-pair buffer, then each
/// atom sums its own pairs in list order, so the result does not depend
/// on the number of threads.
#[allow(clippy::too_many_arguments)]
pub fn compute(
    p: &GranHertzHistory,
    list: &mut crate::engine::neighbor::PairList,
    atoms: &crate::engine::atoms::Atoms,
    prd: [f64; 3],
    dt: f64,
    update: bool,
    buf: &mut Vec<PairForce>,
    f: &mut [[f64; 3]],
    torque: &mut [[f64; 3]],
) {
    use crate::engine::neighbor::shift_of;
    use rayon::prelude::*;
    let np = list.len();
    buf.resize(np, PairForce::default());
    let x = &atoms.x;
    let v = &atoms.v;
    let w = &atoms.omega;
    let rad = &atoms.radius;
    let m = &atoms.rmass;
    let shifts: Vec<[f64; 3]> = (0..27u8)
        .map(|c| {
            let s = shift_of(c);
            [
                s[0] as f64 * prd[0],
                s[1] as f64 * prd[1],
                s[2] as f64 * prd[2],
            ]
        })
        .collect();
    let (li, lj, ls) = (&list.i, &list.j, &list.shift);
    buf.par_iter_mut()
        .zip(list.shear.par_iter_mut())
        .zip(list.touch.par_iter_mut())
        .enumerate()
        .with_min_len(256)
        .for_each(|(k, ((out, shear), touch))| {
            let i = li[k] as usize;
            let j = lj[k] as usize;
            let s = shifts[ls[k] as usize];
            // j's image position computed as LAMMPS's ghost atoms are: x_j + shift.
            let xj = [x[j][0] + s[0], x[j][1] + s[1], x[j][2] + s[2]];
            let del = [x[i][0] - xj[0], x[i][1] - xj[1], x[i][2] - xj[2]];
            match contact(
                p, del, v[i], v[j], w[i], w[j], rad[i], rad[j], m[i], m[j], shear, dt, update,
            ) {
                Some(pf) => {
                    *touch = true;
                    *out = pf;
                }
                None => {
                    *touch = false;
                    *shear = [0.0; 3];
                    *out = PairForce::default();
                }
            }
        });
    let buf = &*buf;
    let (is, js, jp) = (&list.i_start, &list.j_start, &list.j_pairs);
    f.par_iter_mut()
        .zip(torque.par_iter_mut())
        .enumerate()
        .with_min_len(256)
        .for_each(|(a, (fa, ta))| {
            let mut sf = [0.0; 3];
            let mut st = [0.0; 3];
            for pf in &buf[is[a] as usize..is[a + 1] as usize] {
                for d in 0..3 {
                    sf[d] += pf.f[d];
                    st[d] += pf.tor[d];
                }
            }
            for &k in &jp[js[a] as usize..js[a + 1] as usize] {
                let pf = &buf[k as usize];
                for d in 0..3 {
                    sf[d] -= pf.f[d];
                    st[d] += pf.tor[d];
                }
            }
            let r = rad[a];
            for d in 0..3 {
                fa[d] += sf[d];
                ta[d] -= r * st[d];
            }
        });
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
