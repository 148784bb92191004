//! Dense layers and ELU, batched: the only arithmetic the pose VAE and the generators need.
//!
//! A layer computes `y = x W + b` for a batch of rows at once with `gemm` (the matrix kernel
//! burn's flex backend uses, with its AVX-512 path), so decoding thousands of frames is a few
//! large matrix products rather than many small ones. Weights are stored as burn stores them,
//! `[inputs, outputs]` row-major.
//!
//! ```
//! use motionenc_core::model::Dense;
//! let layer = Dense::new(2, 3, vec![1.0, 0.0, 2.0, 0.0, 1.0, -1.0], vec![0.5, 0.5, 0.5]).unwrap();
//! let mut y = Vec::new();
//! layer.forward(&[1.0, 2.0], 1, &mut y);
//! assert_eq!(y, vec![1.5, 2.5, 0.5]);
//! ```

use gemm::Parallelism;

/// Rows below which one thread does the product (threads cost more than they save).
const PARALLEL_ROWS: usize = 256;

/// A fully connected layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    inputs: usize,
    outputs: usize,
    /// `[inputs, outputs]`, row-major.
    weight: Vec<f32>,
    bias: Vec<f32>,
}

impl Dense {
    /// A layer from its weight (`inputs * outputs`, row-major `[inputs, outputs]`) and bias;
    /// `None` when the lengths disagree.
    #[must_use]
    pub fn new(inputs: usize, outputs: usize, weight: Vec<f32>, bias: Vec<f32>) -> Option<Dense> {
        (weight.len() == inputs * outputs && bias.len() == outputs).then_some(Dense {
            inputs,
            outputs,
            weight,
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
    /// `rows * outputs`.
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
        if rows == 0 {
            return;
        }
        let parallelism = if rows >= PARALLEL_ROWS {
            Parallelism::Rayon(0)
        } else {
            Parallelism::None
        };
        // SAFETY: the three buffers hold rows*outputs, rows*inputs and inputs*outputs values
        // (checked above and in `new`), all row-major with the strides given; `out` does not
        // alias `x` or the weight.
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
}

/// ELU (alpha 1) in place: `x` for positive `x`, `exp(x) - 1` otherwise.
#[inline]
pub fn elu_in_place(values: &mut [f32]) {
    for v in values {
        if *v < 0.0 {
            *v = v.exp_m1();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_matches_a_naive_product_on_many_rows() {
        let (rows, inputs, outputs) = (300, 7, 5);
        let weight: Vec<f32> = (0..inputs * outputs)
            .map(|i| (i as f32 * 0.37).sin())
            .collect();
        let bias: Vec<f32> = (0..outputs).map(|i| i as f32 * 0.1).collect();
        let x: Vec<f32> = (0..rows * inputs)
            .map(|i| (i as f32 * 0.11).cos())
            .collect();
        let layer = Dense::new(inputs, outputs, weight.clone(), bias.clone()).unwrap();
        let mut y = Vec::new();
        layer.forward(&x, rows, &mut y);
        for r in 0..rows {
            for o in 0..outputs {
                let naive: f32 = bias[o]
                    + (0..inputs)
                        .map(|i| x[r * inputs + i] * weight[i * outputs + o])
                        .sum::<f32>();
                assert!((y[r * outputs + o] - naive).abs() < 1e-5);
            }
        }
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
