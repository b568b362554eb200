//! LAMMPS's group functions in formulas (`count`, `mass`, `xcm`, `vcm`,
//! `fcm`, `bound`, `gyration`, `ke`, `angmom`, `torque`, `inertia`,
//! `omega`), as `Variable::group_function()` and the `Group` class compute
//! them, over the one group lmpgran has.

use crate::engine::System;

/// `Variable::group_function()` over the one group lmpgran has, `all`:
/// each sum runs over the atoms in index order as `Group`'s loops do, so
/// the rounding is LAMMPS's (mvv2e is 1 in the units lmpgran offers).
pub(super) fn group_function(sys: &System, name: &str, text: &[String]) -> Result<f64, String> {
    let bad = || "Invalid group function in variable formula".to_string();
    if text[0] != "all" {
        return Err(format!(
            "Group ID '{}' in variable formula does not exist",
            text[0]
        ));
    }
    let base = match name {
        "count" | "mass" | "gyration" | "ke" => 1,
        _ => 2,
    };
    // The region is looked up before the component is checked, as LAMMPS.
    let region = match text.len().checked_sub(base) {
        Some(0) => None,
        Some(1) => Some(sys.scene.region(&text[base]).ok_or_else(|| {
            format!(
                "Region ID '{}' in variable formula does not exist",
                text[base]
            )
        })?),
        _ => return Err(bad()),
    };
    let a = &sys.state.atoms;
    let sel: Vec<usize> = (0..a.len())
        .filter(|&i| region.is_none_or(|r| r.matches(&a.x[i], false)))
        .collect();
    let prd = sys
        .scene
        .domain
        .as_ref()
        .map_or([0.0; 3], |d| [d.prd(0), d.prd(1), d.prd(2)]);
    // Domain::unmap for an orthogonal box.
    let unmap = |i: usize| {
        let (x, m) = (a.x[i], a.image[i]);
        [
            x[0] + m[0] as f64 * prd[0],
            x[1] + m[1] as f64 * prd[1],
            x[2] + m[2] as f64 * prd[2],
        ]
    };
    let mass = || sel.iter().fold(0.0, |s, &i| s + a.rmass[i]);
    let xcm = || {
        let total = mass();
        let mut c = [0.0; 3];
        for &i in &sel {
            let u = unmap(i);
            for d in 0..3 {
                c[d] += u[d] * a.rmass[i];
            }
        }
        if total > 0.0 {
            c.iter_mut().for_each(|v| *v /= total);
        }
        c
    };
    let rel = |i: usize, c: &[f64; 3]| {
        let u = unmap(i);
        [u[0] - c[0], u[1] - c[1], u[2] - c[2]]
    };
    let angmom = |c: &[f64; 3]| {
        let mut p = [0.0; 3];
        for &i in &sel {
            let ([dx, dy, dz], v, m) = (rel(i, c), a.v[i], a.rmass[i]);
            p[0] += m * (dy * v[2] - dz * v[1]);
            p[1] += m * (dz * v[0] - dx * v[2]);
            p[2] += m * (dx * v[1] - dy * v[0]);
        }
        p
    };
    let inertia = |c: &[f64; 3]| {
        let mut t = [[0.0; 3]; 3];
        for &i in &sel {
            let ([dx, dy, dz], m) = (rel(i, c), a.rmass[i]);
            t[0][0] += m * (dy * dy + dz * dz);
            t[1][1] += m * (dx * dx + dz * dz);
            t[2][2] += m * (dx * dx + dy * dy);
            t[0][1] -= m * dx * dy;
            t[1][2] -= m * dy * dz;
            t[0][2] -= m * dx * dz;
        }
        t[1][0] = t[0][1];
        t[2][1] = t[1][2];
        t[2][0] = t[0][2];
        t
    };
    let dim = || match text[1].as_str() {
        "x" => Ok(0),
        "y" => Ok(1),
        "z" => Ok(2),
        _ => Err(bad()),
    };
    Ok(match name {
        "count" => sel.len() as f64,
        "mass" => mass(),
        "xcm" => xcm()[dim()?],
        "vcm" => {
            let total = mass();
            let mut p = [0.0; 3];
            for &i in &sel {
                for d in 0..3 {
                    p[d] += a.v[i][d] * a.rmass[i];
                }
            }
            if total > 0.0 {
                p.iter_mut().for_each(|v| *v /= total);
            }
            p[dim()?]
        }
        "fcm" => {
            let mut f = [0.0; 3];
            for &i in &sel {
                for d in 0..3 {
                    f[d] += a.f[i][d];
                }
            }
            f[dim()?]
        }
        "bound" => {
            let k = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
                .iter()
                .position(|&k| k == text[1])
                .ok_or_else(bad)?;
            let (d, max) = (k / 2, k % 2 == 1);
            // BIG, LAMMPS's value for a group with no atoms.
            let mut e = if max { -1.0e20 } else { 1.0e20 };
            for &i in &sel {
                let x = a.x[i][d];
                // LAMMPS's MIN and MAX macros, as written.
                let keep = if max { e > x } else { e < x };
                e = if keep { e } else { x };
            }
            e
        }
        "gyration" => {
            let (total, c) = (mass(), xcm());
            let mut rg = 0.0;
            for &i in &sel {
                let [dx, dy, dz] = rel(i, &c);
                rg += (dx * dx + dy * dy + dz * dz) * a.rmass[i];
            }
            if total > 0.0 {
                (rg / total).sqrt()
            } else {
                0.0
            }
        }
        "ke" => {
            let mut one = 0.0;
            for &i in &sel {
                let v = a.v[i];
                one += (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * a.rmass[i];
            }
            one * 0.5
        }
        "angmom" => angmom(&xcm())[dim()?],
        "torque" => {
            let c = xcm();
            let mut t = [0.0; 3];
            for &i in &sel {
                let ([dx, dy, dz], f) = (rel(i, &c), a.f[i]);
                t[0] += dy * f[2] - dz * f[1];
                t[1] += dz * f[0] - dx * f[2];
                t[2] += dx * f[1] - dy * f[0];
            }
            t[dim()?]
        }
        "inertia" => {
            let t = inertia(&xcm());
            let (r, c) = match text[1].as_str() {
                "xx" => (0, 0),
                "yy" => (1, 1),
                "zz" => (2, 2),
                "xy" => (0, 1),
                "yz" => (1, 2),
                "xz" => (0, 2),
                _ => return Err(bad()),
            };
            t[r][c]
        }
        "omega" => {
            let c = xcm();
            omega(&angmom(&c), &inertia(&c))?[dim()?]
        }
        _ => unreachable!("group function names are checked by the caller"),
    })
}

/// `Group::omega`: L = I w solved by the adjugate while det(I) > 1e-6.
fn omega(l: &[f64; 3], i: &[[f64; 3]; 3]) -> Result<[f64; 3], String> {
    let det =
        i[0][0] * i[1][1] * i[2][2] + i[0][1] * i[1][2] * i[2][0] + i[0][2] * i[1][0] * i[2][1]
            - i[0][0] * i[1][2] * i[2][1]
            - i[0][1] * i[1][0] * i[2][2]
            - i[2][0] * i[1][1] * i[0][2];
    let invertible = det > 1.0e-6; // false for NaN too, as LAMMPS's test
    if !invertible {
        // A (nearly) singular I (two atoms, a line): principal axes instead.
        let (mut idiag, ev) = jacobi3(i).ok_or("Insufficient Jacobi rotations for group::omega")?;
        let ex = [ev[0][0], ev[1][0], ev[2][0]];
        let ey = [ev[0][1], ev[1][1], ev[2][1]];
        let mut ez = [ev[0][2], ev[1][2], ev[2][2]];
        let cross = [
            ex[1] * ey[2] - ex[2] * ey[1],
            ex[2] * ey[0] - ex[0] * ey[2],
            ex[0] * ey[1] - ex[1] * ey[0],
        ];
        if cross[0] * ez[0] + cross[1] * ez[1] + cross[2] * ez[2] < 0.0 {
            ez = ez.map(|v| -v);
        }
        let mut max = if idiag[0] > idiag[1] {
            idiag[0]
        } else {
            idiag[1]
        };
        max = if max > idiag[2] { max } else { idiag[2] };
        idiag.iter_mut().for_each(|d| {
            if *d < 1.0e-6 * max {
                *d = 0.0
            }
        });
        // MathExtra::angmom_to_omega.
        let body = |e: &[f64; 3], d: f64| {
            if d == 0.0 {
                0.0
            } else {
                (l[0] * e[0] + l[1] * e[1] + l[2] * e[2]) / d
            }
        };
        let wb = [
            body(&ex, idiag[0]),
            body(&ey, idiag[1]),
            body(&ez, idiag[2]),
        ];
        return Ok([0, 1, 2].map(|k| wb[0] * ex[k] + wb[1] * ey[k] + wb[2] * ez[k]));
    }
    let mut inv = [
        [
            i[1][1] * i[2][2] - i[1][2] * i[2][1],
            -(i[0][1] * i[2][2] - i[0][2] * i[2][1]),
            i[0][1] * i[1][2] - i[0][2] * i[1][1],
        ],
        [
            -(i[1][0] * i[2][2] - i[1][2] * i[2][0]),
            i[0][0] * i[2][2] - i[0][2] * i[2][0],
            -(i[0][0] * i[1][2] - i[0][2] * i[1][0]),
        ],
        [
            i[1][0] * i[2][1] - i[1][1] * i[2][0],
            -(i[0][0] * i[2][1] - i[0][1] * i[2][0]),
            i[0][0] * i[1][1] - i[0][1] * i[1][0],
        ],
    ];
    inv.iter_mut().flatten().for_each(|v| *v /= det);
    Ok([0, 1, 2].map(|r| inv[r][0] * l[0] + inv[r][1] * l[1] + inv[r][2] * l[2]))
}

/// `MathEigen::jacobi3`: LAMMPS's Jacobi eigensolver (math_eigen_impl.h)
/// step for step, eigenvalues decreasing, eigenvectors as columns; None
/// when 50 sweeps do not converge.
fn jacobi3(mat: &[[f64; 3]; 3]) -> Option<([f64; 3], [[f64; 3]; 3])> {
    const N: usize = 3;
    let mut m = *mat;
    let mut evec = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let max_entry_row = |m: &[[f64; 3]; 3], i: usize| {
        let mut j_max = i + 1;
        for j in i + 2..N {
            if m[i][j].abs() > m[i][j_max].abs() {
                j_max = j;
            }
        }
        j_max
    };
    // Row 2's entry (3) is never read, as in LAMMPS.
    let mut row = [max_entry_row(&m, 0), max_entry_row(&m, 1), N];
    let max_iters = 50 * N * (N - 1) / 2;
    let mut iters = 0;
    while iters < max_iters {
        let (mut i, mut j) = (0, row[0]);
        let mut max_entry = m[i][j].abs();
        for ii in 1..N - 1 {
            let jj = row[ii];
            if m[ii][jj].abs() > max_entry {
                max_entry = m[ii][jj].abs();
                i = ii;
                j = jj;
            }
        }
        if m[i][i] + m[i][j] == m[i][i] && m[j][j] + m[i][j] == m[j][j] {
            m[i][j] = 0.0;
            row[i] = max_entry_row(&m, i);
        }
        if m[i][j] == 0.0 {
            break;
        }
        // CalcRot
        let mut t = 1.0;
        let mjj_ii = m[j][j] - m[i][i];
        if mjj_ii != 0.0 {
            let mut kappa = mjj_ii;
            t = 0.0;
            let mij = m[i][j];
            if mij != 0.0 {
                kappa /= 2.0 * mij;
                t = 1.0 / ((1.0 + kappa * kappa).sqrt() + kappa.abs());
                if kappa < 0.0 {
                    t = -t;
                }
            }
        }
        let c = 1.0 / (1.0 + t * t).sqrt();
        let s = c * t;
        // ApplyRot
        m[i][i] -= t * m[i][j];
        m[j][j] += t * m[i][j];
        m[i][j] = 0.0;
        for w in 0..i {
            m[i][w] = m[w][i];
            m[w][i] = c * m[w][i] - s * m[w][j];
            if i == row[w] {
                row[w] = max_entry_row(&m, w);
            } else if m[w][i].abs() > m[w][row[w]].abs() {
                row[w] = i;
            }
        }
        for w in i + 1..j {
            m[w][i] = m[i][w];
            m[i][w] = c * m[i][w] - s * m[w][j];
        }
        for w in j + 1..N {
            m[w][i] = m[i][w];
            m[i][w] = c * m[i][w] - s * m[j][w];
        }
        row[i] = max_entry_row(&m, i);
        for w in 0..i {
            m[w][j] = s * m[i][w] + c * m[w][j];
            if j == row[w] {
                row[w] = max_entry_row(&m, w);
            } else if m[w][j].abs() > m[w][row[w]].abs() {
                row[w] = j;
            }
        }
        for w in i + 1..j {
            m[w][j] = s * m[w][i] + c * m[w][j];
            if j == row[w] {
                row[w] = max_entry_row(&m, w);
            } else if m[w][j].abs() > m[w][row[w]].abs() {
                row[w] = j;
            }
        }
        for w in j + 1..N {
            m[j][w] = s * m[w][i] + c * m[j][w];
        }
        row[j] = max_entry_row(&m, j);
        // ApplyRotLeft
        for v in 0..N {
            let eiv = evec[i][v];
            evec[i][v] = c * evec[i][v] - s * evec[j][v];
            evec[j][v] = s * eiv + c * evec[j][v];
        }
        iters += 1;
    }
    let mut eval = [m[0][0], m[1][1], m[2][2]];
    // SortRows, decreasing.
    for i in 0..N - 1 {
        let mut i_max = i;
        for j in i + 1..N {
            if eval[j] > eval[i_max] {
                i_max = j;
            }
        }
        eval.swap(i, i_max);
        evec.swap(i, i_max);
    }
    if iters == max_iters {
        return None;
    }
    // Rows to columns.
    let mut cols = evec;
    for (a, row) in evec.iter().enumerate() {
        for (b, &v) in row.iter().enumerate() {
            cols[b][a] = v;
        }
    }
    Some((eval, cols))
}
