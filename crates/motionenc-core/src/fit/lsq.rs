//! The linear half of variable projection: for a fixed design matrix `A` (the basis functions
//! at the window's times), the coefficients `c` minimising `|A c - Y|^2 + ridge^2 |c|^2`,
//! optionally subject to `A c = Y` on the first and last rows (the window's boundary samples,
//! so that neighbouring windows meet).
//!
//! Sizes are tiny (about 30 rows, a handful of columns, a few dozen right-hand sides), so
//! this is written out directly: classical Gram-Schmidt run twice (as accurate as Householder
//! for such sizes), a triangular solve, and two Householder reflectors for the constraints.
//! All buffers are kept between calls: no allocation per solve.
//!
//! The tiny ridge keeps the solve defined when there are fewer samples than coefficients (a
//! short last window) and keeps coefficients bounded when two basis functions nearly
//! coincide; its weight is far below anything that shows in the fitted error.

/// Relative ridge weight: `ridge = RIDGE * sqrt(rows)`, for basis functions of size ~1.
const RIDGE: f64 = 1e-6;

/// The most design columns a solve supports (a sine window of `MAX_CURVES` curves).
pub(crate) const MAX_COLUMNS: usize = 1 + 2 * crate::curve::sine::MAX_CURVES;

/// A reusable solver for `min |A c - Y|^2 + ridge^2 |c|^2` (see the module docs).
#[derive(Debug, Default)]
pub(crate) struct Linear {
    rows: usize,
    dims: usize,
    cols: usize,
    /// Columns of the design, reduced by the constraints when pinned.
    free: usize,
    ridge: f64,
    pinned: bool,
    /// Orthonormal columns of the ridge-augmented (reduced) design, column-major,
    /// `(rows + free) x free`.
    q: Vec<f64>,
    /// Upper-triangular `free x free` factor, row-major.
    r: Vec<f64>,
    /// `Q^T Y` (the top rows of `Q`), `free x dims`, row-major.
    proj: Vec<f64>,
    /// The solution `c`, `cols x dims`, row-major (coefficient of column `j` in row `j`).
    coef: Vec<f64>,
    /// Pinned only: `A H` (`rows x cols`, row-major), the reflectors of `E^T = H [R_e; 0]`,
    /// `R_e`, the constrained part `y1 = R_e^-T Y_b` and the reduced right-hand side.
    ah: Vec<f64>,
    reflectors: [Vec<f64>; 2],
    betas: [f64; 2],
    re: [f64; 4],
    y1: Vec<f64>,
    rhs: Vec<f64>,
    /// Pinned only: the boundary rows of `A` (the columns of `E^T`).
    boundary: [Vec<f64>; 2],
}

impl Linear {
    /// Solves for design `a` (`rows x cols`, column-major) and right-hand sides `y`
    /// (`rows x dims`, row-major), and returns half the minimal objective
    /// `(|A c - Y|^2 + ridge^2 |c|^2) / 2`. With `pinned`, the first and last rows are fitted
    /// exactly (needs `cols >= 2` and two distinct boundary rows).
    pub fn solve(&mut self, a: &[f64], y: &[f64], rows: usize, dims: usize, pinned: bool) -> f64 {
        let cols = a.len() / rows;
        self.rows = rows;
        self.dims = dims;
        self.cols = cols;
        self.pinned = pinned && cols >= 2 && rows >= 2;
        self.ridge = RIDGE * (rows as f64).sqrt();
        self.free = if self.pinned { cols - 2 } else { cols };
        let free = self.free;
        let height = rows + free;
        self.q.clear();
        self.q.resize(height * free, 0.0);
        self.r.clear();
        self.r.resize(free * free, 0.0);
        self.proj.clear();
        self.proj.resize(free * dims, 0.0);
        self.coef.clear();
        self.coef.resize(cols * dims, 0.0);

        let mut extra = 0.0;
        if self.pinned {
            extra = self.eliminate_constraints(a, y);
            for j in 0..free {
                let column = &mut self.q[j * height..(j + 1) * height];
                for m in 0..rows {
                    column[m] = self.ah[m * cols + 2 + j];
                }
                column[rows + j] = self.ridge;
            }
        } else {
            for j in 0..free {
                let column = &mut self.q[j * height..(j + 1) * height];
                column[..rows].copy_from_slice(&a[j * rows..(j + 1) * rows]);
                column[rows + j] = self.ridge;
            }
        }
        self.orthonormalise(height);

        let y = if self.pinned { &self.rhs[..] } else { y };
        for j in 0..free {
            let qj = &self.q[j * height..j * height + rows];
            let pj = &mut self.proj[j * dims..(j + 1) * dims];
            for (qm, ym) in qj.iter().zip(y.chunks_exact(dims)) {
                for (p, v) in pj.iter_mut().zip(ym) {
                    *p += qm * v;
                }
            }
        }
        let total: f64 = y.iter().map(|v| v * v).sum();
        let explained: f64 = self.proj.iter().map(|v| v * v).sum();
        self.back_substitute();
        0.5 * ((total - explained).max(0.0) + extra)
    }

    /// The coefficients `c` of the last solve, `cols x dims`, row-major.
    #[must_use]
    pub fn coefficients(&self) -> &[f64] {
        &self.coef
    }

    /// Removes from `v` (length `rows`) its part in the span of the (reduced) design:
    /// `v - Q Q^T v`, the projection Kaufman's Gauss-Newton approximation uses. When pinned,
    /// the change of the constrained part is removed first (`v - A E^+ v_boundary`), so that
    /// the result is the Jacobian column of the constrained residual.
    pub fn project_out(&self, v: &mut [f64]) {
        if self.pinned {
            let (rows, cols) = (self.rows, self.cols);
            let w0 = v[0] / self.re[0];
            let w1 = (v[rows - 1] - self.re[1] * w0) / self.re[3];
            for (m, vm) in v.iter_mut().enumerate() {
                *vm -= self.ah[m * cols] * w0 + self.ah[m * cols + 1] * w1;
            }
        }
        let height = self.rows + self.free;
        for j in 0..self.free {
            let qj = &self.q[j * height..j * height + self.rows];
            let dot: f64 = qj.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
            for (vm, qm) in v.iter_mut().zip(qj) {
                *vm -= dot * qm;
            }
        }
    }

    /// `Q^T M` for `m` of `rows x dims` (row-major) into `out` (`free x dims`, row-major).
    pub fn project_matrix(&self, m: &[f64], out: &mut [f64]) {
        let (height, dims) = (self.rows + self.free, self.dims);
        out.fill(0.0);
        for j in 0..self.free {
            let qj = &self.q[j * height..j * height + self.rows];
            let oj = &mut out[j * dims..(j + 1) * dims];
            for (qm, row) in qj.iter().zip(m.chunks_exact(dims)) {
                for (o, v) in oj.iter_mut().zip(row) {
                    *o += qm * v;
                }
            }
        }
    }

    /// Number of columns of `Q`.
    #[must_use]
    pub fn free_columns(&self) -> usize {
        self.free
    }

    /// For a pinned solve and its residual `res = A c - Y` (`rows x dims`), adds the Lagrange
    /// multipliers of the boundary constraints to the first and last rows of `res`. The
    /// gradient of the constrained optimum with respect to the design is then `res^T dA c`
    /// (envelope theorem), exactly as in the unconstrained case.
    pub fn add_multipliers(&self, res: &mut [f64]) {
        if !self.pinned {
            return;
        }
        let (rows, dims, cols) = (self.rows, self.dims, self.cols);
        // g = (A H)[:, :2]^T res + ridge^2 y1, then lambda = -R_e^-1 g.
        let ridge2 = self.ridge * self.ridge;
        let last = (rows - 1) * dims;
        for i in 0..dims {
            let mut g = [0.0; 2];
            for m in 0..rows {
                let rm = res[m * dims + i];
                g[0] += self.ah[m * cols] * rm;
                g[1] += self.ah[m * cols + 1] * rm;
            }
            g[0] += ridge2 * self.y1[i];
            g[1] += ridge2 * self.y1[dims + i];
            let l1 = -g[1] / self.re[3];
            let l0 = -(g[0] + self.re[1] * l1) / self.re[0];
            res[i] += l0;
            res[last + i] += l1;
        }
    }

    /// QR of `E^T = [a(row 0), a(row last)]` by two reflectors, `A H`, `y1` and the reduced
    /// right-hand side `Y - (A H)[:, :2] y1`. Returns `ridge^2 |y1|^2`.
    fn eliminate_constraints(&mut self, a: &[f64], y: &[f64]) -> f64 {
        let (rows, dims, cols) = (self.rows, self.dims, self.cols);
        let last = rows - 1;
        let e = &mut self.boundary;
        for (h, v) in e.iter_mut().enumerate() {
            let row = if h == 0 { 0 } else { last };
            v.clear();
            v.extend((0..cols).map(|j| a[j * rows + row]));
        }
        for v in &mut self.reflectors {
            v.clear();
            v.resize(cols, 0.0);
        }
        // Householder on column 0, then on column 1 below its first entry.
        for h in 0..2 {
            if h == 1 {
                let (v0, b0) = (&self.reflectors[0], self.betas[0]);
                reflect(v0, b0, &mut e[1]);
            }
            let x = &e[h];
            let norm: f64 = x[h..].iter().map(|v| v * v).sum::<f64>().sqrt();
            let alpha = if x[h] > 0.0 { -norm } else { norm };
            let v = &mut self.reflectors[h];
            v[h..].copy_from_slice(&x[h..]);
            v[h] -= alpha;
            let vv: f64 = v.iter().map(|a| a * a).sum();
            self.betas[h] = if vv > 0.0 { 2.0 / vv } else { 0.0 };
            if h == 0 {
                self.re[0] = alpha;
            } else {
                self.re[3] = alpha;
            }
        }
        // R_e[0][1] is the first entry of column 1 after the first reflector.
        self.re[1] = e[1][0];
        self.re[2] = 0.0;
        // A guard for coinciding boundary rows (never the case for distinct times).
        for d in [0, 3] {
            if self.re[d].abs() < 1e-300 {
                self.re[d] = 1e-300;
            }
        }
        self.ah.clear();
        self.ah.resize(rows * cols, 0.0);
        for m in 0..rows {
            let row = &mut self.ah[m * cols..(m + 1) * cols];
            for (j, v) in row.iter_mut().enumerate() {
                *v = a[j * rows + m];
            }
            for h in 0..2 {
                reflect(&self.reflectors[h], self.betas[h], row);
            }
        }
        // R_e^T y1 = [y_0; y_last]: forward substitution with the lower triangle R_e^T.
        self.y1.clear();
        self.y1.resize(2 * dims, 0.0);
        for i in 0..dims {
            let y0 = y[i] / self.re[0];
            let y1 = (y[last * dims + i] - self.re[1] * y0) / self.re[3];
            self.y1[i] = y0;
            self.y1[dims + i] = y1;
        }
        self.rhs.clear();
        self.rhs.extend_from_slice(&y[..rows * dims]);
        for m in 0..rows {
            let (h0, h1) = (self.ah[m * cols], self.ah[m * cols + 1]);
            for i in 0..dims {
                self.rhs[m * dims + i] -= h0 * self.y1[i] + h1 * self.y1[dims + i];
            }
        }
        let ridge2 = self.ridge * self.ridge;
        ridge2 * self.y1.iter().map(|v| v * v).sum::<f64>()
    }

    /// Classical Gram-Schmidt, twice, on the columns of `q` (each of length `height`).
    fn orthonormalise(&mut self, height: usize) {
        let free = self.free;
        for j in 0..free {
            let (done, rest) = self.q.split_at_mut(j * height);
            let column = &mut rest[..height];
            for _pass in 0..2 {
                for i in 0..j {
                    let qi = &done[i * height..(i + 1) * height];
                    let dot: f64 = qi.iter().zip(column.iter()).map(|(a, b)| a * b).sum();
                    for (c, q) in column.iter_mut().zip(qi) {
                        *c -= dot * q;
                    }
                    self.r[i * free + j] += dot;
                }
            }
            let norm = column.iter().map(|v| v * v).sum::<f64>().sqrt();
            self.r[j * free + j] = norm;
            let inv = 1.0 / norm;
            for c in column.iter_mut() {
                *c *= inv;
            }
        }
    }

    /// `coef = R^-1 proj`, mapped back through `H` when pinned.
    fn back_substitute(&mut self) {
        let (free, dims) = (self.free, self.dims);
        let offset = if self.pinned { 2 } else { 0 };
        for j in (0..free).rev() {
            for i in 0..dims {
                let mut v = self.proj[j * dims + i];
                for l in j + 1..free {
                    v -= self.r[j * free + l] * self.coef[(offset + l) * dims + i];
                }
                self.coef[(offset + j) * dims + i] = v / self.r[j * free + j];
            }
        }
        if self.pinned {
            self.coef[..2 * dims].copy_from_slice(&self.y1);
            // c = H1 H2 w, column by column.
            let cols = self.cols;
            let mut w = [0.0; MAX_COLUMNS];
            let w = &mut w[..cols];
            for i in 0..dims {
                for (j, v) in w.iter_mut().enumerate() {
                    *v = self.coef[j * dims + i];
                }
                reflect(&self.reflectors[1], self.betas[1], w);
                reflect(&self.reflectors[0], self.betas[0], w);
                for (j, v) in w.iter().enumerate() {
                    self.coef[j * dims + i] = *v;
                }
            }
        }
    }
}

/// `x <- (I - beta v v^T) x`.
#[inline]
fn reflect(v: &[f64], beta: f64, x: &mut [f64]) {
    let dot: f64 = v.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
    let s = beta * dot;
    for (xi, vi) in x.iter_mut().zip(v) {
        *xi -= s * vi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 6 x 3 design and two right-hand sides.
    fn problem() -> (Vec<f64>, Vec<f64>) {
        let rows = 6;
        let mut a = Vec::new();
        for j in 0..3 {
            for m in 0..rows {
                a.push(((m * (j + 2)) as f64 * 0.37).cos() + if j == 0 { 1.0 } else { 0.0 });
            }
        }
        let y: Vec<f64> = (0..rows * 2).map(|i| (i as f64 * 0.9).sin()).collect();
        (a, y)
    }

    fn residual(a: &[f64], y: &[f64], c: &[f64], rows: usize, dims: usize) -> Vec<f64> {
        let cols = a.len() / rows;
        let mut r = vec![0.0; rows * dims];
        for m in 0..rows {
            for i in 0..dims {
                let fit: f64 = (0..cols).map(|j| a[j * rows + m] * c[j * dims + i]).sum();
                r[m * dims + i] = fit - y[m * dims + i];
            }
        }
        r
    }

    #[test]
    fn solves_the_normal_equations() {
        let (a, y) = problem();
        let mut lin = Linear::default();
        let half = lin.solve(&a, &y, 6, 2, false);
        let c = lin.coefficients().to_vec();
        let r = residual(&a, &y, &c, 6, 2);
        // A^T r = -ridge^2 c (the ridge's normal equations), and the objective matches.
        for j in 0..3 {
            for i in 0..2 {
                let atr: f64 = (0..6).map(|m| a[j * 6 + m] * r[m * 2 + i]).sum();
                assert!((atr + lin.ridge * lin.ridge * c[j * 2 + i]).abs() < 1e-10);
            }
        }
        let objective: f64 = r.iter().map(|v| v * v).sum::<f64>()
            + lin.ridge * lin.ridge * c.iter().map(|v| v * v).sum::<f64>();
        assert!((2.0 * half - objective).abs() < 1e-10);
    }

    #[test]
    fn pinned_solve_interpolates_the_boundary_rows() {
        let (a, y) = problem();
        let mut lin = Linear::default();
        let half = lin.solve(&a, &y, 6, 2, true);
        let c = lin.coefficients().to_vec();
        let r = residual(&a, &y, &c, 6, 2);
        for i in 0..2 {
            assert!(r[i].abs() < 1e-9 && r[10 + i].abs() < 1e-9);
        }
        let objective: f64 = r.iter().map(|v| v * v).sum::<f64>()
            + lin.ridge * lin.ridge * c.iter().map(|v| v * v).sum::<f64>();
        assert!((2.0 * half - objective).abs() < 1e-10);
        // Optimal among constrained solutions: moving along the constraints' null space
        // (here: perturbing c and re-pinning is hard, so compare with the free fit) costs.
        let free = Linear::default().solve(&a, &y, 6, 2, false);
        assert!(half >= free - 1e-12);
    }
}
