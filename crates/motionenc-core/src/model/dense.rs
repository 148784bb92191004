//! Dense layers and ELU, batched: the only arithmetic the pose VAE and the generators need.
//!
//! A layer computes `y = x W + b` for a batch of rows at once with `gemm` (the matrix kernel
//! burn's flex backend uses, with its AVX-512 path), so decoding thousands of frames is a few
//! large matrix products rather than many small ones. Weights are stored as burn stores them,
//! `[inputs, outputs]` row-major.
//!
//! Weights are half-precision (f16) values, what a model file stores: a layer keeps them as
//! f32 for `gemm` and as f16 for products of a few rows, which then read half the bytes: a
//! sampler decodes one pose at a time and reads every weight of the decoder's later layers for
//! each. Both copies hold the same values, so one row and a batch agree.
//!
//! ```
//! use motionenc_core::model::Dense;
//! let layer = Dense::new(2, 3, vec![1.0, 0.0, 2.0, 0.0, 1.0, -1.0], vec![0.5, 0.5, 0.5]).unwrap();
//! let mut y = Vec::new();
//! layer.forward(&[1.0, 2.0], 1, &mut y);
//! assert_eq!(y, vec![1.5, 2.5, 0.5]);
//! ```

use gemm::Parallelism;
use half::f16;

/// Rows below which one thread does the product (threads cost more than they save).
const PARALLEL_ROWS: usize = 256;

/// Rows below which each row is its own vector-matrix product: gemm's packing and dispatch
/// cost more than they save on a few rows.
const GEMM_ROWS: usize = 4;

/// Outputs per vector of the f16 kernel.
const LANES: usize = 8;

/// A fully connected layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    inputs: usize,
    outputs: usize,
    /// `[inputs, outputs]`, row-major, each value an f16 one.
    weight: Vec<f32>,
    /// The same values as f16 for products of a few rows, each row padded with zeros to
    /// whole vectors ([`padded`] values).
    half: Vec<f16>,
    bias: Vec<f32>,
}

/// Values per row of a layer's f16 copy: its outputs rounded up to whole vectors.
fn padded(outputs: usize) -> usize {
    outputs.next_multiple_of(LANES)
}

impl Dense {
    /// A layer from its weight (`inputs * outputs`, row-major `[inputs, outputs]`) and bias;
    /// `None` when the lengths disagree. Each weight is rounded to the nearest f16 value (one
    /// beyond f16's range, ±65504, becomes infinite); the bias is kept as given.
    #[must_use]
    pub fn new(inputs: usize, outputs: usize, weight: Vec<f32>, bias: Vec<f32>) -> Option<Dense> {
        if weight.len() != inputs * outputs || bias.len() != outputs {
            return None;
        }
        let stride = padded(outputs);
        let mut half = vec![f16::ZERO; inputs * stride];
        if outputs > 0 {
            for (to, from) in half
                .chunks_exact_mut(stride)
                .zip(weight.chunks_exact(outputs))
            {
                half::slice::HalfFloatSliceExt::convert_from_f32_slice(&mut to[..outputs], from);
            }
        }
        let mut rounded = vec![0.0; inputs * outputs];
        if outputs > 0 {
            for (to, from) in rounded
                .chunks_exact_mut(outputs)
                .zip(half.chunks_exact(stride))
            {
                half::slice::HalfFloatSliceExt::convert_to_f32_slice(&from[..outputs], to);
            }
        }
        Some(Dense {
            inputs,
            outputs,
            weight: rounded,
            half,
            bias,
        })
    }

    /// Number of values per input row.
    #[must_use]
    #[inline]
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Number of values per output row.
    #[must_use]
    #[inline]
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// The weight, `[inputs, outputs]` row-major.
    #[must_use]
    pub fn weight(&self) -> &[f32] {
        &self.weight
    }

    /// The bias, one value per output.
    #[must_use]
    pub fn bias(&self) -> &[f32] {
        &self.bias
    }

    /// `out = x W + b` for `rows` rows of `x` (row-major); `out` is resized to
    /// `rows * outputs`. A caller that keeps `out` between calls allocates nothing once it
    /// is large enough (one row at a time, as a sampler decodes, included).
    ///
    /// # Panics
    /// If `x` does not hold `rows * inputs` values.
    pub fn forward(&self, x: &[f32], rows: usize, out: &mut Vec<f32>) {
        assert_eq!(x.len(), rows * self.inputs, "input length");
        out.clear();
        out.reserve(rows * self.outputs);
        for _ in 0..rows {
            out.extend_from_slice(&self.bias);
        }
        self.accumulate(x, rows, out);
    }

    /// `out += x W + b` for `rows` rows of `x`: a layer whose output is added to another's
    /// (a linear path beside a network).
    ///
    /// # Panics
    /// If `x` does not hold `rows * inputs` values or `out` not `rows * outputs`.
    pub fn forward_add(&self, x: &[f32], rows: usize, out: &mut [f32]) {
        assert_eq!(x.len(), rows * self.inputs, "input length");
        assert_eq!(out.len(), rows * self.outputs, "output length");
        for row in out.chunks_exact_mut(self.outputs.max(1)) {
            for (o, b) in row.iter_mut().zip(&self.bias) {
                *o += b;
            }
        }
        self.accumulate(x, rows, out);
    }

    /// `out = x W`, without the bias: the layer's linear part, for rows whose weighted sum is
    /// taken later (a latent curve's rows through the decoder's first layer).
    ///
    /// # Panics
    /// If `x` does not hold `rows * inputs` values.
    pub fn multiply(&self, x: &[f32], rows: usize, out: &mut Vec<f32>) {
        assert_eq!(x.len(), rows * self.inputs, "input length");
        out.clear();
        out.resize(rows * self.outputs, 0.0);
        self.accumulate(x, rows, out);
    }

    /// `out += x W` (lengths checked by the callers).
    fn accumulate(&self, x: &[f32], rows: usize, out: &mut [f32]) {
        if rows < GEMM_ROWS {
            for (x, y) in x
                .chunks_exact(self.inputs)
                .zip(out.chunks_exact_mut(self.outputs))
            {
                simd::accumulate_row(x, &self.weight, &self.half, y);
            }
            return;
        }
        let parallelism = if rows >= PARALLEL_ROWS {
            Parallelism::Rayon(0)
        } else {
            Parallelism::None
        };
        // SAFETY: the three buffers hold rows*outputs, rows*inputs and inputs*outputs values
        // (checked by the callers and in `new`), all row-major with the strides given; `out`
        // does not alias `x` or the weight.
        unsafe {
            gemm::gemm(
                rows,
                self.outputs,
                self.inputs,
                out.as_mut_ptr(),
                1,
                self.outputs as isize,
                true,
                x.as_ptr(),
                1,
                self.inputs as isize,
                self.weight.as_ptr(),
                1,
                self.outputs as isize,
                1.0,
                1.0,
                false,
                false,
                false,
                parallelism,
            );
        }
    }

    /// [`Dense::forward`] followed by the ELU activation: a hidden layer.
    pub fn forward_elu(&self, x: &[f32], rows: usize, out: &mut Vec<f32>) {
        self.forward(x, rows, out);
        elu_in_place(out);
    }
}

/// ELU (alpha 1) in place: `x` for positive `x`, `exp(x) - 1` otherwise.
///
/// Vectorised (a polynomial `exp` rather than the C library's `expm1f`, which takes one value
/// at a time and was called for every negative value of a hidden layer).
#[inline]
pub(crate) fn elu_in_place(values: &mut [f32]) {
    simd::elu(values);
}

/// The kernels: portable ones (for the baseline x86-64 they vectorise to SSE2, 4 lanes), and
/// for CPUs that have them, chosen at run time, ELU with AVX2 and FMA and the one-row product
/// with AVX2, FMA and F16C (8 lanes).
mod simd {
    use half::f16;

    use super::{padded, LANES};

    /// `y += x W` for one row `x` (`W` is `[x.len(), y.len()]` row-major, given as f32 and as
    /// padded f16 with the same values): from the f16 copy where the CPU converts f16 itself.
    pub(super) fn accumulate_row(x: &[f32], weight: &[f32], half: &[f16], y: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("f16c")
        {
            // SAFETY: the CPU has AVX2, FMA and F16C (checked just above).
            return unsafe { accumulate_row_f16c(x, half, y) };
        }
        let _ = half;
        accumulate_row_kernel(x, weight, y);
    }

    /// [`accumulate_row`] from the f16 copy: eight outputs (one vector) at a time, four input
    /// rows per pass (as [`accumulate_row_kernel`], in the same order of operations), each
    /// weight converted to f32 by `vcvtph2ps`. The last, partial vector goes through a copy.
    /// Addresses are offsets from each pass's row pointers, so the inner loop is the loads,
    /// conversions and multiply-adds and little else.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,f16c")]
    unsafe fn accumulate_row_f16c(x: &[f32], half: &[f16], y: &mut [f32]) {
        use std::arch::x86_64::{
            __m128i, _mm256_cvtph_ps, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_set1_ps,
            _mm256_storeu_ps, _mm_loadu_si128,
        };
        let n = y.len();
        let stride = padded(n);
        assert_eq!(half.len(), x.len() * stride, "f16 weight length");
        let full = n / LANES * LANES;
        let mut tail = [0.0f32; LANES];
        tail[..n - full].copy_from_slice(&y[full..]);
        let (y_ptr, tail_ptr, rows) = (y.as_mut_ptr(), tail.as_mut_ptr(), half.as_ptr());
        // The eight outputs at `out` plus `x[row] W[row, at..at + 8]` for each pair
        // `(x[row] broadcast, pointer to W[row, at])`, used in `unsafe` blocks whose callers
        // vouch that `out` points at eight values of `y` or `tail` and each weight pointer at
        // eight values of its row of `half` (rows are padded to whole vectors; unaligned
        // loads are allowed). (A macro, not a closure: the intrinsics must be compiled with
        // this function's target features.)
        macro_rules! vector {
            ($out:expr, $(($x:expr, $w:expr)),+) => {{
                let out: *mut f32 = $out;
                let mut acc = _mm256_loadu_ps(out);
                $(
                    let w = _mm_loadu_si128($w.cast::<__m128i>());
                    acc = _mm256_fmadd_ps($x, _mm256_cvtph_ps(w), acc);
                )+
                _mm256_storeu_ps(out, acc);
            }};
        }
        // Four rows per pass: each output is loaded and stored once per four multiply-adds,
        // and the vectors are independent chains.
        let fours = x.len() / 4 * 4;
        for i in (0..fours).step_by(4) {
            let b = |k: usize| _mm256_set1_ps(x[i + k]);
            let (x0, x1, x2, x3) = (b(0), b(1), b(2), b(3));
            // SAFETY: rows `i..i + 4` are rows of `half` (`i + 3 < x.len()`).
            let row = |k: usize| unsafe { rows.add((i + k) * stride) };
            let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
            for v in 0..full / LANES {
                let at = v * LANES;
                // SAFETY: `at + 8 <= full <= n`, within `y` and within each row.
                unsafe {
                    vector!(
                        y_ptr.add(at),
                        (x0, r0.add(at)),
                        (x1, r1.add(at)),
                        (x2, r2.add(at)),
                        (x3, r3.add(at))
                    );
                }
            }
            if full < n {
                // SAFETY: the partial vector's row values lie in the padding.
                unsafe {
                    vector!(
                        tail_ptr,
                        (x0, r0.add(full)),
                        (x1, r1.add(full)),
                        (x2, r2.add(full)),
                        (x3, r3.add(full))
                    );
                }
            }
        }
        for (i, &x0) in x.iter().enumerate().skip(fours) {
            let x0 = _mm256_set1_ps(x0);
            // SAFETY: row `i` is a row of `half`.
            let r0 = unsafe { rows.add(i * stride) };
            for v in 0..full / LANES {
                let at = v * LANES;
                // SAFETY: as in the passes above.
                unsafe { vector!(y_ptr.add(at), (x0, r0.add(at))) };
            }
            if full < n {
                // SAFETY: as in the passes above.
                unsafe { vector!(tail_ptr, (x0, r0.add(full))) };
            }
        }
        y[full..].copy_from_slice(&tail[..n - full]);
    }

    /// ELU (alpha 1) in place.
    pub(super) fn elu(values: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { elu_avx2(values) };
        }
        elu_kernel(values);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn elu_avx2(values: &mut [f32]) {
        elu_kernel(values);
    }

    /// Four input rows at a time, so each output is loaded and stored once per four
    /// multiply-adds; the loop over outputs vectorises. Not fused: without FMA in the CPU,
    /// `f32::mul_add` is a slow library call.
    #[inline(always)]
    fn accumulate_row_kernel(x: &[f32], weight: &[f32], y: &mut [f32]) {
        let madd = |a: f32, b: f32, c: f32| a * b + c;
        let n = y.len();
        let mut rows = weight.chunks_exact(4 * n);
        let mut inputs = x.chunks_exact(4);
        for (w, x) in (&mut rows).zip(&mut inputs) {
            let (w0, rest) = w.split_at(n);
            let (w1, rest) = rest.split_at(n);
            let (w2, w3) = rest.split_at(n);
            for ((((y, a), b), c), d) in y.iter_mut().zip(w0).zip(w1).zip(w2).zip(w3) {
                *y = madd(x[3], *d, madd(x[2], *c, madd(x[1], *b, madd(x[0], *a, *y))));
            }
        }
        for (w, &x) in rows.remainder().chunks_exact(n).zip(inputs.remainder()) {
            for (y, a) in y.iter_mut().zip(w) {
                *y = madd(x, *a, *y);
            }
        }
    }

    #[inline(always)]
    fn elu_kernel(values: &mut [f32]) {
        for v in values {
            let e = expm1_negative(v.min(0.0));
            // NaN stays NaN (it fails the comparison).
            *v = if *v < 0.0 { e } else { *v };
        }
    }

    /// `exp(x) - 1` for `x <= 0`, without branches (so it vectorises), to about 1e-7
    /// absolute: `x = n ln 2 + r` with `|r| <= ln 2 / 2`, `exp(r) - 1 = r + r^2 p(r)` (the
    /// Cephes `expf` polynomial), then `exp(x) - 1 = (2^n - 1) + 2^n (exp(r) - 1)`, which
    /// keeps full precision near zero where `exp(x) - 1` would cancel.
    #[inline(always)]
    pub(super) fn expm1_negative(x: f32) -> f32 {
        // Below this `exp(x)` is under f32's smallest normal and `exp(x) - 1` rounds to -1.
        let x = x.max(-87.0);
        // Round to nearest by the 1.5 * 2^23 trick: the integer lands in the low mantissa
        // bits, read back without a float-to-int conversion.
        const SHIFT: f32 = 12_582_912.0;
        let t = x * std::f32::consts::LOG2_E + SHIFT;
        let n = t - SHIFT;
        let n_bits = t.to_bits().wrapping_sub(SHIFT.to_bits()) as i32;
        let r = x - n * 0.693_359_4 - n * -2.121_944_4e-4;
        let p = 1.987_569_1e-4_f32;
        let p = p * r + 1.398_2e-3;
        let p = p * r + 8.333_452e-3;
        let p = p * r + 4.166_579_6e-2;
        let p = p * r + 1.666_666_5e-1;
        let p = p * r + 0.5;
        let q = r + r * r * p;
        let scale = f32::from_bits(((n_bits + 127) << 23) as u32);
        (scale - 1.0) + scale * q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One row, a few rows (each its own vector-matrix product) and many rows (gemm, on
    /// threads) give the naive sums of the layer's (f16-rounded) weights; 7 inputs leave a
    /// remainder after the groups of four, and 5 and 21 outputs a partial vector.
    #[test]
    fn forward_matches_a_naive_product_at_every_row_count() {
        for (inputs, outputs) in [(7, 5), (9, 21), (16, 32)] {
            let weight: Vec<f32> = (0..inputs * outputs)
                .map(|i| (i as f32 * 0.37).sin())
                .collect();
            let bias: Vec<f32> = (0..outputs).map(|i| i as f32 * 0.1).collect();
            let layer = Dense::new(inputs, outputs, weight.clone(), bias.clone()).unwrap();
            for (w, r) in weight.iter().zip(layer.weight()) {
                assert_eq!(*r, f16::from_f32(*w).to_f32());
            }
            let weight = layer.weight();
            let mut y = Vec::new();
            for rows in [1, 2, GEMM_ROWS, PARALLEL_ROWS + 44] {
                let x: Vec<f32> = (0..rows * inputs)
                    .map(|i| (i as f32 * 0.11).cos())
                    .collect();
                layer.forward(&x, rows, &mut y);
                assert_eq!(y.len(), rows * outputs);
                for r in 0..rows {
                    for o in 0..outputs {
                        let naive: f32 = bias[o]
                            + (0..inputs)
                                .map(|i| x[r * inputs + i] * weight[i * outputs + o])
                                .sum::<f32>();
                        assert!((y[r * outputs + o] - naive).abs() < 1e-5, "{rows} rows");
                    }
                }
            }
        }
    }

    /// One row through the f16 copy and the same row in a batch through gemm's f32 copy
    /// agree: both hold the same values.
    #[test]
    fn one_row_and_a_batch_agree() {
        let (inputs, outputs) = (64, 126);
        let weight: Vec<f32> = (0..inputs * outputs)
            .map(|i| 0.1 * (i as f32 * 0.618).sin())
            .collect();
        let layer = Dense::new(inputs, outputs, weight, vec![0.5; outputs]).unwrap();
        let x: Vec<f32> = (0..GEMM_ROWS * inputs)
            .map(|i| (i as f32 * 0.3).cos())
            .collect();
        let (mut batch, mut one) = (Vec::new(), Vec::new());
        layer.forward(&x, GEMM_ROWS, &mut batch);
        layer.forward(&x[..inputs], 1, &mut one);
        for (a, b) in one.iter().zip(&batch[..outputs]) {
            assert!((a - b).abs() < 1e-5, "{a} {b}");
        }
    }

    #[test]
    fn forward_elu_is_forward_then_elu() {
        let layer = Dense::new(2, 3, vec![1.0, -1.0, 0.5, 2.0, -3.0, 0.0], vec![0.0; 3]).unwrap();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        layer.forward_elu(&[0.5, 0.25], 1, &mut a);
        layer.forward(&[0.5, 0.25], 1, &mut b);
        elu_in_place(&mut b);
        assert_eq!(a, b);
        assert_eq!(a[0], 1.0);
        assert!((a[1] - (-1.25f32).exp_m1()).abs() < 1e-7);
    }

    /// The polynomial against f64's `exp_m1` from -100 to 0, through the ranges of every
    /// power of two and the small values where `exp(x) - 1` would cancel.
    #[test]
    fn expm1_negative_is_within_a_few_ulp_of_f64() {
        let mut worst: f64 = 0.0;
        for i in 0..=200_000 {
            let x = -100.0 * (i as f64 / 200_000.0).powi(3);
            let got = f64::from(simd::expm1_negative(x as f32));
            let want = (x as f32 as f64).exp_m1();
            worst = worst.max((got - want).abs() / want.abs().max(1e-30));
        }
        assert!(worst < 5e-7, "worst relative error {worst}");
    }

    /// The vectorised ELU agrees with the scalar definition on a slice long enough for the
    /// SIMD path and its remainder, NaN included.
    #[test]
    fn elu_matches_exp_m1_element_by_element() {
        let mut v: Vec<f32> = (0..1003).map(|i| (i as f32 - 700.0) * 0.013).collect();
        v.push(f32::NAN);
        let want: Vec<f32> = v
            .iter()
            .map(|&x| if x < 0.0 { x.exp_m1() } else { x })
            .collect();
        elu_in_place(&mut v);
        for (got, want) in v.iter().zip(&want).take(1003) {
            assert!((got - want).abs() <= 1e-7, "{got} {want}");
        }
        assert!(v[1003].is_nan());
    }

    #[test]
    fn elu_is_identity_above_zero_and_saturates_below() {
        let mut v = [2.0, 0.0, -1.0, -30.0];
        elu_in_place(&mut v);
        assert_eq!(v[0], 2.0);
        assert_eq!(v[1], 0.0);
        assert!((v[2] - (-0.632_120_56)).abs() < 1e-6);
        assert!((v[3] + 1.0).abs() < 1e-6);
    }
}
