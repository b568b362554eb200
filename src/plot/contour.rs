//! A filled contour map under scattered points that lie on a rectilinear
//! grid (every run of a sweep is a (D0, Γ) pair of the grid, some pairs
//! missing): values are interpolated bilinearly inside each cell whose four
//! corners have data (in the plot's own coordinates, so along a log axis
//! in log y), cut into equal bands with a dark line between bands, as
//! MATLAB's contourf draws Fig. 4.8. Cells missing a corner stay blank.

/// Values on the rectilinear grid `xs` × `ys` (axis coordinates: log y
/// already taken), `v[j * nx + i]` at (xs[i], ys[j]), NaN where no run is.
pub(crate) struct Rectilinear {
    xs: Vec<f64>,
    ys: Vec<f64>,
    v: Vec<f64>,
}

/// The distinct values of `a`, sorted; values within 1e-9 (relative) of
/// each other are one.
fn distinct(a: &[f64]) -> Vec<f64> {
    let mut s: Vec<f64> = a.to_vec();
    s.sort_by(|p, q| p.total_cmp(q));
    let mut out: Vec<f64> = Vec::new();
    for x in s {
        match out.last() {
            Some(&l) if (x - l).abs() <= 1e-9 * x.abs().max(l.abs()) => {}
            _ => out.push(x),
        }
    }
    out
}

fn index_of(sorted: &[f64], x: f64) -> usize {
    let i = sorted.partition_point(|&s| s < x - 1e-9 * x.abs());
    i.min(sorted.len() - 1)
}

impl Rectilinear {
    /// The grid of scattered points (repeated points averaged); None when
    /// no cell has all four corners.
    pub fn from_points(x: &[f64], y: &[f64], v: &[f64]) -> Option<Rectilinear> {
        let xs = distinct(x);
        let ys = distinct(y);
        if xs.len() < 2 || ys.len() < 2 {
            return None;
        }
        let (nx, ny) = (xs.len(), ys.len());
        let mut sum = vec![0.0; nx * ny];
        let mut n = vec![0u32; nx * ny];
        for k in 0..x.len() {
            let c = index_of(&ys, y[k]) * nx + index_of(&xs, x[k]);
            sum[c] += v[k];
            n[c] += 1;
        }
        let v: Vec<f64> = sum
            .iter()
            .zip(&n)
            .map(|(&s, &n)| if n > 0 { s / n as f64 } else { f64::NAN })
            .collect();
        let g = Rectilinear { xs, ys, v };
        let complete = (0..ny - 1).any(|j| (0..nx - 1).any(|i| g.corners(i, j).is_some()));
        complete.then_some(g)
    }

    fn corners(&self, i: usize, j: usize) -> Option<[f64; 4]> {
        let nx = self.xs.len();
        let c = [
            self.v[j * nx + i],
            self.v[j * nx + i + 1],
            self.v[(j + 1) * nx + i],
            self.v[(j + 1) * nx + i + 1],
        ];
        c.iter().all(|v| !v.is_nan()).then_some(c)
    }

    /// The interpolated value at (x, y), None outside the grid or in a
    /// cell missing a corner.
    pub fn at(&self, x: f64, y: f64) -> Option<f64> {
        let cell = |s: &[f64], x: f64| -> Option<(usize, f64)> {
            if x < s[0] || x > s[s.len() - 1] {
                return None;
            }
            let i = s.partition_point(|&p| p < x).clamp(1, s.len() - 1) - 1;
            Some((i, (x - s[i]) / (s[i + 1] - s[i])))
        };
        let (i, tx) = cell(&self.xs, x)?;
        let (j, ty) = cell(&self.ys, y)?;
        let [a, b, c, d] = self.corners(i, j)?;
        Some((a * (1.0 - tx) + b * tx) * (1.0 - ty) + (c * (1.0 - tx) + d * tx) * ty)
    }
}

/// The band of `v` among `levels` equal bands of `range`.
pub(crate) fn band(v: f64, range: (f64, f64), levels: usize) -> usize {
    let t = super::axes::unit(v, range);
    ((t * levels as f64) as usize).min(levels - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_inside_complete_cells_and_nothing_elsewhere() {
        // A 3 x 2 grid missing its (2, 1) corner: only the left cell is complete.
        let x = [0.0, 1.0, 2.0, 0.0, 1.0, 1.0];
        let y = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let v = [0.0, 2.0, 5.0, 4.0, 5.0, 7.0];
        let g = Rectilinear::from_points(&x, &y, &v).unwrap();
        // (1, 1) averaged from 5 and 7.
        assert_eq!(g.at(1.0, 1.0), Some(6.0));
        assert_eq!(g.at(0.5, 0.5), Some((0.0 + 2.0 + 4.0 + 6.0) / 4.0));
        assert_eq!(g.at(0.25, 0.0), Some(0.5));
        assert_eq!(g.at(1.5, 0.5), None);
        assert_eq!(g.at(-0.1, 0.5), None);
        assert!(Rectilinear::from_points(&[0.0, 1.0], &[0.0, 0.0], &[1.0, 2.0]).is_none());
        assert_eq!(band(0.0, (0.0, 1.0), 8), 0);
        assert_eq!(band(1.0, (0.0, 1.0), 8), 7);
        assert_eq!(band(0.5, (0.0, 1.0), 8), 4);
    }
}
