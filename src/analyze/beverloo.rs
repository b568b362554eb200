//! Beverloo's law fitted to a series of outlet widths (thesis 4.3.2, Table
//! A.3): W = C ρ_b √g (D0 − k d)^{3/2}.
//!
//! With k fixed the model is linear in C (one weighted normal equation);
//! with k free it is solved by Gauss-Newton from the exact solution of the
//! linearised form W^{2/3} = (C ρ_b √g)^{2/3} (D0 − k d). Two parameters
//! need no matrix library.

// `!(x > 0.0)` is meant: NaN must fail these checks too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct BeverlooFit {
    pub c: f64,
    pub c_stderr: f64,
    pub k: f64,
    pub k_stderr: Option<f64>,
    /// W0 = ρ_b √g (D0 − k d)^{3/2} at every point (Table A.3's
    /// "Beverloo (minus C)").
    pub w0: Vec<f64>,
}

/// Table A.3's gravity unit: 9.81 m/s² per g.
pub const G_TABLE: f64 = 9.81;

/// Γ = ρ g / (d E) (eq. 3.12): density, gravity (m/s²), diameter, Young's
/// modulus.
pub fn gamma(rho: f64, g: f64, d: f64, e: f64) -> f64 {
    rho * g / (d * e)
}

/// W0 of one outlet width.
pub fn w0(d0: f64, g: f64, rho_b: f64, d: f64, k: f64) -> f64 {
    let a = (d0 - k * d).max(0.0);
    rho_b * g.sqrt() * a.powf(1.5)
}

/// Fit C (and k when `fit_k`, else k = 1) to `(D0, W, σ)` points; σ = 0
/// weighs a point 1 (all σ must then be 0, or all positive).
pub fn fit(
    points: &[(f64, f64, f64)],
    g: f64,
    rho_b: f64,
    d: f64,
    fit_k: bool,
) -> Result<BeverlooFit, String> {
    if points.is_empty() {
        return Err("Beverloo fit: no points".into());
    }
    if !(g > 0.0 && rho_b > 0.0 && d > 0.0) {
        return Err("Beverloo fit: g, rho_b and d must be positive".into());
    }
    let any_sigma = points.iter().any(|p| p.2 > 0.0);
    if any_sigma && points.iter().any(|p| !(p.2 > 0.0)) {
        return Err("Beverloo fit: give a positive sigma for every point or for none".into());
    }
    for p in points {
        if !(p.0.is_finite() && p.1.is_finite()) {
            return Err(format!("Beverloo fit: point {:?} is not finite", p));
        }
    }
    let wt: Vec<f64> = points
        .iter()
        .map(|p| if any_sigma { 1.0 / (p.2 * p.2) } else { 1.0 })
        .collect();
    let n = points.len();
    let (c, k, c_err, k_err) = if !fit_k {
        let k = 1.0;
        let x: Vec<f64> = points.iter().map(|p| w0(p.0, g, rho_b, d, k)).collect();
        let sxx: f64 = x.iter().zip(&wt).map(|(x, w)| w * x * x).sum();
        if !(sxx > 0.0) {
            return Err("Beverloo fit: every outlet is narrower than k d".into());
        }
        let sxy: f64 = x
            .iter()
            .zip(points)
            .zip(&wt)
            .map(|((x, p), w)| w * x * p.1)
            .sum();
        let c = sxy / sxx;
        let chi2: f64 = x
            .iter()
            .zip(points)
            .zip(&wt)
            .map(|((x, p), w)| w * (p.1 - c * x).powi(2))
            .sum();
        // With σ given the errors are σ's; without, the residuals' scatter.
        let s2 = if any_sigma {
            1.0
        } else if n > 1 {
            chi2 / (n - 1) as f64
        } else {
            0.0
        };
        (c, k, (s2 / sxx).sqrt(), None)
    } else {
        if n < 2 {
            return Err("Beverloo fit: fitting k needs at least two outlet widths".into());
        }
        let (c, k) = linearised(points, &wt, g, rho_b, d)?;
        let (c, k, cov) = gauss_newton(points, &wt, g, rho_b, d, c, k)?;
        let chi2: f64 = points
            .iter()
            .zip(&wt)
            .map(|(p, w)| w * (p.1 - c * w0(p.0, g, rho_b, d, k)).powi(2))
            .sum();
        let s2 = if any_sigma {
            1.0
        } else if n > 2 {
            chi2 / (n - 2) as f64
        } else {
            0.0
        };
        (c, k, (s2 * cov[0]).sqrt(), Some((s2 * cov[2]).sqrt()))
    };
    Ok(BeverlooFit {
        c,
        c_stderr: c_err,
        k,
        k_stderr: k_err,
        w0: points.iter().map(|p| w0(p.0, g, rho_b, d, k)).collect(),
    })
}

/// Straight line through (D0, W^{2/3}): slope b = (C ρ_b √g)^{2/3},
/// intercept −b k d.
fn linearised(
    points: &[(f64, f64, f64)],
    wt: &[f64],
    g: f64,
    rho_b: f64,
    d: f64,
) -> Result<(f64, f64), String> {
    let (mut s, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (p, w) in points.iter().zip(wt) {
        let y = p.1.max(0.0).powf(2.0 / 3.0);
        s += w;
        sx += w * p.0;
        sy += w * y;
        sxx += w * p.0 * p.0;
        sxy += w * p.0 * y;
    }
    let det = s * sxx - sx * sx;
    if !(det.abs() > 0.0) {
        return Err("Beverloo fit: fitting k needs two different outlet widths".into());
    }
    let b = (s * sxy - sx * sy) / det;
    let a = (sy - b * sx) / s;
    if !(b > 0.0) {
        return Err("Beverloo fit: the flow does not grow with the outlet".into());
    }
    Ok((b.powf(1.5) / (rho_b * g.sqrt()), -a / (b * d)))
}

/// Gauss-Newton on (C, k); returns the fit and (JᵀWJ)⁻¹ as [cc, ck, kk].
fn gauss_newton(
    points: &[(f64, f64, f64)],
    wt: &[f64],
    g: f64,
    rho_b: f64,
    d: f64,
    mut c: f64,
    mut k: f64,
) -> Result<(f64, f64, [f64; 3]), String> {
    let mut cov = [0.0; 3];
    for _ in 0..100 {
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (p, w) in points.iter().zip(wt) {
            let a = (p.0 - k * d).max(0.0);
            let base = rho_b * g.sqrt();
            let f = base * a.powf(1.5);
            let dc = f;
            let dk = -c * base * 1.5 * a.sqrt() * d;
            let r = p.1 - c * f;
            a11 += w * dc * dc;
            a12 += w * dc * dk;
            a22 += w * dk * dk;
            b1 += w * dc * r;
            b2 += w * dk * r;
        }
        let det = a11 * a22 - a12 * a12;
        if !(det.abs() > 0.0) {
            return Err("Beverloo fit: C and k cannot both be determined".into());
        }
        cov = [a22 / det, -a12 / det, a11 / det];
        let dc = (a22 * b1 - a12 * b2) / det;
        let dk = (a11 * b2 - a12 * b1) / det;
        c += dc;
        k += dk;
        if dc.abs() <= 1e-13 * c.abs().max(1e-300) && dk.abs() <= 1e-12 * k.abs().max(1e-6) {
            break;
        }
    }
    if !(c.is_finite() && k.is_finite()) {
        return Err("Beverloo fit: did not converge".into());
    }
    Ok((c, k, cov))
}
