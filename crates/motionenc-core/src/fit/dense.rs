//! Reductions for the fitters' small dense kernels.
//!
//! A plain `iter().sum()` adds one term after the other, so every addition waits for the
//! previous one (about 4 cycles) and nothing vectorises; these keep eight independent partial
//! sums, which the compiler turns into SIMD lanes. Results differ from the sequential sum in
//! the last bits only, and do not depend on the thread count.

/// `sum_i a_i b_i` over the shorter of the two.
#[inline]
#[must_use]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 8];
    let (a8, b8) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (a8.remainder(), b8.remainder());
    for (x, y) in a8.zip(b8) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    let [a0, a1, a2, a3, a4, a5, a6, a7] = acc;
    ((a0 + a4) + (a1 + a5)) + ((a2 + a6) + (a3 + a7)) + tail
}

/// `sum_i a_i^2`.
#[inline]
#[must_use]
pub(crate) fn sum_squares(a: &[f64]) -> f64 {
    dot(a, a)
}

/// `y += alpha x` over the shorter of the two.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// The Gram matrix `A A^T` (`m x m`) of the rows of row-major `A` (`m x k`), reading `A^T`
/// in place through its strides.
#[must_use]
pub(crate) fn row_gram(m: usize, k: usize, a: &[f64]) -> Vec<f64> {
    assert!(a.len() >= m * k);
    let mut out = vec![0.0; m * m];
    // `A^T` is `A` read with its strides swapped.
    product(m, m, k, &mut out, (a, 1, k), (a, k, 1));
    out
}

/// `out = A B` for row-major `A` (`m x k`), `B` (`k x n`) and `out` (`m x n`).
pub(crate) fn matmul(m: usize, k: usize, n: usize, a: &[f64], b: &[f64], out: &mut [f64]) {
    assert!(a.len() >= m * k && b.len() >= k * n && out.len() >= m * n);
    product(m, n, k, out, (a, 1, k), (b, 1, n));
}

/// `out = L R` for an `m x k` operand `L` and a `k x n` operand `R`, each given as
/// `(values, column stride, row stride)`, into row-major `out` (`m x n`).
///
/// By the `nano-gemm` crate: SIMD kernels chosen at run time that work on the operands in
/// place. The fitters' products are a few thousand multiply-adds (`7 x 30` by `30 x 30`),
/// where the `gemm` crate spent more time allocating and packing its buffers than
/// multiplying (the sine fit's gain is in `docs/results.md`).
fn product(
    m: usize,
    n: usize,
    k: usize,
    out: &mut [f64],
    (lhs, lhs_cs, lhs_rs): (&[f64], usize, usize),
    (rhs, rhs_cs, rhs_rs): (&[f64], usize, usize),
) {
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        out[..m * n].fill(0.0);
        return;
    }
    let last = |rows: usize, cols: usize, cs: usize, rs: usize| (rows - 1) * rs + (cols - 1) * cs;
    assert!(out.len() >= m * n);
    assert!(lhs.len() > last(m, k, lhs_cs, lhs_rs) && rhs.len() > last(k, n, rhs_cs, rhs_rs));
    // nano-gemm vectorises down the columns of its destination, so it computes
    // `out^T = R^T L^T` (`n x m`, unit row stride): `R^T` is `R` with its strides swapped.
    let plan = if rhs_cs == 1 {
        nano_gemm::Plan::new_colmajor_lhs_and_dst_f64(n, m, k)
    } else {
        nano_gemm::Plan::new_f64(n, m, k)
    };
    // SAFETY: the asserts bound the furthest element read of either operand and written of
    // `out`; `out` is a unique borrow, so it aliases neither operand. With a first factor of
    // zero nano-gemm overwrites `out` without reading it (`out = 0 out + 1 R^T L^T`).
    unsafe {
        plan.execute_unchecked(
            n,
            m,
            k,
            out.as_mut_ptr(),
            1,
            n as isize,
            rhs.as_ptr(),
            rhs_cs as isize,
            rhs_rs as isize,
            lhs.as_ptr(),
            lhs_cs as isize,
            lhs_rs as isize,
            0.0,
            1.0,
            false,
            false,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_sequential_sums() {
        for n in [0, 1, 7, 8, 9, 30, 37] {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos()).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - plain).abs() < 1e-13, "n = {n}");
            let squares: f64 = a.iter().map(|x| x * x).sum();
            assert!((sum_squares(&a) - squares).abs() < 1e-13);
        }
    }

    #[test]
    fn row_gram_is_a_a_transposed() {
        let (m, k) = (30, 32);
        let a: Vec<f64> = (0..m * k).map(|i| (i as f64 * 0.37).sin()).collect();
        let gram = row_gram(m, k, &a);
        for i in 0..m {
            for j in 0..m {
                let want = dot(&a[i * k..(i + 1) * k], &a[j * k..(j + 1) * k]);
                assert!((gram[i * m + j] - want).abs() < 1e-12 * (1.0 + want.abs()));
            }
        }
    }

    #[test]
    fn matmul_multiplies() {
        for (m, k, n) in [(3, 4, 2), (7, 30, 30), (4, 30, 20), (30, 32, 30), (2, 0, 3)] {
            check_products(m, k, n);
        }
    }

    fn check_products(m: usize, k: usize, n: usize) {
        let a: Vec<f64> = (0..m * k).map(|i| i as f64 - 3.0).collect();
        let b: Vec<f64> = (0..k * n).map(|i| (i as f64).sqrt()).collect();
        let mut out = vec![f64::NAN; m * n];
        matmul(m, k, n, &a, &b, &mut out);
        for i in 0..m {
            for j in 0..n {
                let want: f64 = (0..k).map(|l| a[i * k + l] * b[l * n + j]).sum();
                assert!((out[i * n + j] - want).abs() < 1e-12 * (1.0 + want.abs()));
            }
        }
    }
}
