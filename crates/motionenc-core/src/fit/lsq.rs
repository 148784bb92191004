//! The linear half of variable projection: for a fixed design matrix `A` (the basis functions
//! at the window's times), the coefficients `c` minimising `|A c - Y|^2 + ridge^2 |c|^2`,
//! optionally subject to `A c = Y` on the first and last rows (the window's boundary samples,
//! so that neighbouring windows meet).
//!
//! Sizes are tiny (about 30 rows, a handful of columns, a few dozen right-hand sides), so
//! this is written out directly: Gram-Schmidt with reorthogonalisation (as accurate as
//! Householder for such sizes), a triangular solve, and two Householder reflectors for the
//! constraints.
//! All buffers are kept between calls: no allocation per solve.
//!
//! The tiny ridge keeps the solve defined when there are fewer samples than coefficients (a
//! short last window) and keeps coefficients bounded when two basis functions nearly
//! coincide; its weight is far below anything that shows in the fitted error.

use super::dense::{axpy, dot, sum_squares};

/// Relative ridge weight: `ridge = RIDGE * sqrt(rows)`, for basis functions of size ~1.
const RIDGE: f64 = 1e-6;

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
    /// Pinned only: `A H` (`rows x cols`, column-major), the reflectors of `E^T = H [R_e; 0]`,
    /// `R_e`, the constrained part `y1 = R_e^-T Y_b` and the reduced right-hand side.
    ah: Vec<f64>,
    reflectors: [Vec<f64>; 2],
    betas: [f64; 2],
    re: [f64; 4],
    y1: Vec<f64>,
    rhs: Vec<f64>,
    /// Pinned only: the boundary rows of `A` (the columns of `E^T`).
    boundary: [Vec<f64>; 2],
    /// The data-to-coefficients operator of [`operator`](Linear::operator), and scratch.
    op: Vec<f64>,
    scratch: Vec<f64>,
}

impl Linear {
    /// Solves for design `a` (`rows x cols`, column-major) and right-hand sides `y`
    /// (`rows x dims`, row-major), and returns half the minimal objective
    /// `(|A c - Y|^2 + ridge^2 |c|^2) / 2`. With `pinned`, the first and last rows are fitted
    /// exactly (needs `cols >= 2` and two distinct boundary rows).
    pub(super) fn solve(
        &mut self,
        a: &[f64],
        y: &[f64],
        rows: usize,
        dims: usize,
        pinned: bool,
    ) -> f64 {
        self.factor(a, rows, dims, pinned);
        let (free, cols, height) = (self.free, self.cols, rows + self.free);
        self.proj.clear();
        self.proj.resize(free * dims, 0.0);
        self.coef.clear();
        self.coef.resize(cols * dims, 0.0);
        let mut extra = 0.0;
        if self.pinned {
            extra = self.reduce_data(y);
        }
        let y = if self.pinned { &self.rhs[..] } else { y };
        for j in 0..free {
            let qj = &self.q[j * height..j * height + rows];
            let pj = &mut self.proj[j * dims..(j + 1) * dims];
            for (&qm, ym) in qj.iter().zip(y.chunks_exact(dims)) {
                axpy(qm, ym, pj);
            }
        }
        let total = sum_squares(&y[..rows * dims]);
        let explained = sum_squares(&self.proj);
        self.back_substitute();
        0.5 * ((total - explained).max(0.0) + extra)
    }

    /// Factors the design alone: the constraint reflectors when pinned, and the QR of the
    /// ridge-augmented (reduced) design. [`solve`](Linear::solve) and
    /// [`operator`](Linear::operator) start from it.
    pub(super) fn factor(&mut self, a: &[f64], rows: usize, dims: usize, pinned: bool) {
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
        if self.pinned {
            self.eliminate_constraints(a);
            for j in 0..free {
                let column = &mut self.q[j * height..(j + 1) * height];
                column[..rows].copy_from_slice(&self.ah[(2 + j) * rows..(3 + j) * rows]);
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
    }

    /// After [`factor`](Linear::factor): the linear map from data to coefficients, `c = C Y`
    /// for any right-hand sides `Y` (`C` is `cols x rows`, row-major). It lets an objective
    /// work from the data's Gram matrix `Y Y^T` alone, whatever the number of dims.
    pub(super) fn operator(&mut self) -> &[f64] {
        let (rows, cols, free) = (self.rows, self.cols, self.free);
        let height = rows + free;
        let offset = if self.pinned { 2 } else { 0 };
        self.op.clear();
        self.op.resize(cols * rows, 0.0);
        // The reduced right-hand side's operator L = I - (A H)[:, :2] R_e^-T S differs from the
        // identity in its first and last columns only; Q^T L then differs from Q^T there.
        let weights = self.boundary_weights();
        let last = rows - 1;
        for j in 0..free {
            let qj = &self.q[j * height..j * height + rows];
            let row = &mut self.op[(offset + j) * rows..(offset + j + 1) * rows];
            row.copy_from_slice(qj);
            if self.pinned {
                let (ah0, ah1) = (&self.ah[..rows], &self.ah[rows..2 * rows]);
                let (q_ah0, q_ah1) = (dot(qj, ah0), dot(qj, ah1));
                let [y1_0_first, y1_1_first, y1_1_last] = weights;
                row[0] -= q_ah0 * y1_0_first + q_ah1 * y1_1_first;
                row[last] -= q_ah1 * y1_1_last;
            }
        }
        // W = R^-1 (Q^T L), row by row from the bottom.
        for j in (0..free).rev() {
            let (head, solved) = self.op.split_at_mut((offset + j + 1) * rows);
            let row = &mut head[(offset + j) * rows..];
            for l in j + 1..free {
                axpy(
                    -self.r[j * free + l],
                    &solved[(l - j - 1) * rows..(l - j) * rows],
                    row,
                );
            }
            let inv = 1.0 / self.r[j * free + j];
            for v in row.iter_mut() {
                *v *= inv;
            }
        }
        if self.pinned {
            let [y1_0_first, y1_1_first, y1_1_last] = weights;
            self.op[..2 * rows].fill(0.0);
            self.op[0] = y1_0_first;
            self.op[rows] = y1_1_first;
            self.op[rows + last] = y1_1_last;
            // C = H1 H2 [Y1; W].
            reflect_rows(
                &self.reflectors,
                self.betas,
                &mut self.op,
                rows,
                &mut self.scratch,
            );
        }
        &self.op
    }

    /// Pinned only: `y1 = R_e^-T [y_0; y_last]` as weights of the boundary samples:
    /// `y1_0 = w0 y_0` and `y1_1 = w1 y_0 + w2 y_last`, returned as `[w0, w1, w2]`.
    #[must_use]
    pub(super) fn boundary_weights(&self) -> [f64; 3] {
        let re = self.re;
        [1.0 / re[0], -re[1] / (re[0] * re[3]), 1.0 / re[3]]
    }

    /// The operator of the last [`operator`](Linear::operator) call.
    #[must_use]
    pub(super) fn operator_values(&self) -> &[f64] {
        &self.op
    }

    /// The upper-triangular factor `R` of the last factorisation (`free x free`, row-major).
    #[must_use]
    pub(super) fn triangle(&self) -> &[f64] {
        &self.r
    }

    /// The ridge weight of the last factorisation.
    #[must_use]
    pub(super) fn ridge(&self) -> f64 {
        self.ridge
    }

    /// Pinned only: `R_e`, the triangle of the constraint rows (`[r00, r01, 0, r11]`).
    #[must_use]
    pub(super) fn constraint_triangle(&self) -> [f64; 4] {
        self.re
    }

    /// Whether the last factorisation pins the boundary rows.
    #[must_use]
    pub(super) fn is_pinned(&self) -> bool {
        self.pinned
    }

    /// The coefficients `c` of the last solve, `cols x dims`, row-major.
    #[must_use]
    pub(super) fn coefficients(&self) -> &[f64] {
        &self.coef
    }

    /// Removes from `v` (length `rows`) its part in the span of the (reduced) design:
    /// `v - Q Q^T v`, the projection Kaufman's Gauss-Newton approximation uses. When pinned,
    /// the change of the constrained part is removed first (`v - A E^+ v_boundary`), so that
    /// the result is the Jacobian column of the constrained residual.
    pub(super) fn project_out(&self, v: &mut [f64]) {
        if self.pinned {
            let rows = self.rows;
            let w0 = v[0] / self.re[0];
            let w1 = (v[rows - 1] - self.re[1] * w0) / self.re[3];
            axpy(-w0, &self.ah[..rows], v);
            axpy(-w1, &self.ah[rows..2 * rows], v);
        }
        let height = self.rows + self.free;
        for j in 0..self.free {
            let qj = &self.q[j * height..j * height + self.rows];
            axpy(-dot(qj, v), qj, v);
        }
    }

    /// Column `j` of `Q` at the samples (its first `rows` entries, without the ridge rows).
    #[must_use]
    pub(super) fn q_column(&self, j: usize) -> &[f64] {
        let height = self.rows + self.free;
        &self.q[j * height..j * height + self.rows]
    }

    /// Number of columns of `Q`.
    #[must_use]
    pub(super) fn free_columns(&self) -> usize {
        self.free
    }

    /// Pinned only: column `h` (0 or 1) of `A H`, the sample-space directions of the two
    /// constraints.
    #[must_use]
    pub(super) fn constraint_column(&self, h: usize) -> &[f64] {
        &self.ah[h * self.rows..(h + 1) * self.rows]
    }

    /// QR of `E^T = [a(row 0), a(row last)]` by two reflectors, and `A H`.
    fn eliminate_constraints(&mut self, a: &[f64]) {
        let (rows, cols) = (self.rows, self.cols);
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
            let norm = sum_squares(&x[h..]).sqrt();
            let alpha = if x[h] > 0.0 { -norm } else { norm };
            let v = &mut self.reflectors[h];
            v[h..].copy_from_slice(&x[h..]);
            v[h] -= alpha;
            let vv = sum_squares(v);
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
        // A H = A H1 H2, column-major: A (I - beta v v^T) = A - beta (A v) v^T.
        self.ah.clear();
        self.ah.extend_from_slice(&a[..rows * cols]);
        let mut av = std::mem::take(&mut self.scratch);
        for h in 0..2 {
            let (v, beta) = (&self.reflectors[h], self.betas[h]);
            av.clear();
            av.resize(rows, 0.0);
            for (j, &vj) in v.iter().enumerate() {
                axpy(vj, &self.ah[j * rows..(j + 1) * rows], &mut av);
            }
            for (j, &vj) in v.iter().enumerate() {
                axpy(-beta * vj, &av, &mut self.ah[j * rows..(j + 1) * rows]);
            }
        }
        self.scratch = av;
    }

    /// Pinned only: `y1 = R_e^-T [y_0; y_last]` and the reduced right-hand side
    /// `Y - (A H)[:, :2] y1`. Returns `ridge^2 |y1|^2`.
    fn reduce_data(&mut self, y: &[f64]) -> f64 {
        let (rows, dims) = (self.rows, self.dims);
        let last = rows - 1;
        // R_e^T y1 = [y_0; y_last], solved by the lower triangle R_e^T.
        let [w0, w1, w2] = self.boundary_weights();
        self.y1.clear();
        self.y1.resize(2 * dims, 0.0);
        for i in 0..dims {
            let (at_first, at_last) = (y[i], y[last * dims + i]);
            self.y1[i] = w0 * at_first;
            self.y1[dims + i] = w1 * at_first + w2 * at_last;
        }
        self.rhs.clear();
        self.rhs.extend_from_slice(&y[..rows * dims]);
        let (y0, y1) = self.y1.split_at(dims);
        for (m, rhs) in self.rhs.chunks_exact_mut(dims).enumerate() {
            axpy(-self.ah[m], y0, rhs);
            axpy(-self.ah[rows + m], y1, rhs);
        }
        let ridge2 = self.ridge * self.ridge;
        ridge2 * sum_squares(&self.y1)
    }

    /// Gram-Schmidt on the columns of `q` (each of length `height`), with a second pass for
    /// a column that lost more than a factor `sqrt(2)` of its norm to the first (the
    /// Daniel-Gragg-Kaufman-Stewart test: the second pass restores orthogonality to working
    /// precision, and a column that kept its norm has nothing to restore).
    fn orthonormalise(&mut self, height: usize) {
        let free = self.free;
        for j in 0..free {
            let (done, rest) = self.q.split_at_mut(j * height);
            let column = &mut rest[..height];
            // The column's squared norm, before a pass and then after the last one.
            let mut norm2 = sum_squares(column);
            for _pass in 0..2 {
                for i in 0..j {
                    let qi = &done[i * height..(i + 1) * height];
                    let d = dot(qi, column);
                    axpy(-d, qi, column);
                    self.r[i * free + j] += d;
                }
                let after = sum_squares(column);
                let kept_its_norm = after > 0.5 * norm2;
                norm2 = after;
                if j == 0 || kept_its_norm {
                    break;
                }
            }
            let norm = norm2.sqrt();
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
            let (head, solved) = self.coef.split_at_mut((offset + j + 1) * dims);
            let row = &mut head[(offset + j) * dims..];
            row.copy_from_slice(&self.proj[j * dims..(j + 1) * dims]);
            for l in j + 1..free {
                let done = &solved[(l - j - 1) * dims..(l - j) * dims];
                axpy(-self.r[j * free + l], done, row);
            }
            let inv = 1.0 / self.r[j * free + j];
            for v in row.iter_mut() {
                *v *= inv;
            }
        }
        if self.pinned {
            self.coef[..2 * dims].copy_from_slice(&self.y1);
            // c = H1 H2 w.
            reflect_rows(
                &self.reflectors,
                self.betas,
                &mut self.coef,
                dims,
                &mut self.proj,
            );
        }
    }
}

/// `M <- H1 H2 M` for `M` of `cols x width` (row-major, `cols` the reflectors' length), a
/// reflector at a time on whole rows: `M -= beta v (v^T M)`. `scratch` holds `v^T M`.
fn reflect_rows(
    reflectors: &[Vec<f64>; 2],
    betas: [f64; 2],
    m: &mut [f64],
    width: usize,
    scratch: &mut Vec<f64>,
) {
    for h in [1, 0] {
        let (v, beta) = (&reflectors[h], betas[h]);
        scratch.clear();
        scratch.resize(width, 0.0);
        for (j, &vj) in v.iter().enumerate() {
            axpy(vj, &m[j * width..(j + 1) * width], scratch);
        }
        for (j, &vj) in v.iter().enumerate() {
            axpy(-beta * vj, scratch, &mut m[j * width..(j + 1) * width]);
        }
    }
}

/// `x <- (I - beta v v^T) x`.
#[inline]
fn reflect(v: &[f64], beta: f64, x: &mut [f64]) {
    let s = beta * dot(v, x);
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

    #[test]
    fn the_operator_maps_data_to_the_coefficients() {
        let (a, y) = problem();
        for pinned in [false, true] {
            let mut lin = Linear::default();
            lin.solve(&a, &y, 6, 2, pinned);
            let c = lin.coefficients().to_vec();
            let op = lin.operator().to_vec();
            for j in 0..3 {
                for i in 0..2 {
                    let mapped: f64 = (0..6).map(|m| op[j * 6 + m] * y[m * 2 + i]).sum();
                    assert!(
                        (mapped - c[j * 2 + i]).abs() < 1e-9,
                        "pinned {pinned}: c[{j}][{i}] = {} but C Y gives {mapped}",
                        c[j * 2 + i]
                    );
                }
            }
        }
    }
}
