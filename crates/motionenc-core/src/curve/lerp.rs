//! The straight line between a window's first and last samples: the paper's baseline, and
//! the curve every other family must beat.

use super::{check_params, Curve, Interval, ParamsError};

/// `F(t) = (1 - u) start + u end` with `u = (t - t0) / (t1 - t0)`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Lerp {
    domain: Interval,
    start: Vec<f64>,
    end: Vec<f64>,
}

impl Lerp {
    /// The line from `start` at `domain.start` to `end` at `domain.end`.
    pub(crate) fn new(
        domain: Interval,
        start: Vec<f64>,
        end: Vec<f64>,
    ) -> Result<Self, ParamsError> {
        let mut params = start;
        params.extend_from_slice(&end);
        Self::from_params(params.len() / 2, domain, &params)
    }

    /// Number of parameters for `dims` dims: the two endpoint samples.
    #[must_use]
    pub(crate) fn param_count(dims: usize) -> usize {
        2 * dims
    }

    /// Rebuilds a line from [`params`](Lerp::params): the start sample then the end sample.
    pub(crate) fn from_params(
        dims: usize,
        domain: Interval,
        params: &[f64],
    ) -> Result<Self, ParamsError> {
        check_params("lerp", dims, domain, Self::param_count(dims), params)?;
        Ok(Self {
            domain,
            start: params[..dims].to_vec(),
            end: params[dims..].to_vec(),
        })
    }

    /// The start sample then the end sample.
    #[must_use]
    pub(crate) fn params(&self) -> Vec<f64> {
        let mut params = self.start.clone();
        params.extend_from_slice(&self.end);
        params
    }
}

impl Curve for Lerp {
    fn dims(&self) -> usize {
        self.start.len()
    }

    fn domain(&self) -> Interval {
        self.domain
    }

    #[inline]
    fn sample_unchecked(&self, t: f64, out: &mut [f64]) {
        let u = (t - self.domain.start) / self.domain.length();
        for ((o, a), b) in out.iter_mut().zip(&self.start).zip(&self.end) {
            *o = a + u * (b - a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The module's example.
    #[test]
    fn a_line_between_two_samples() {
        let line = Lerp::new(Interval::new(1.0, 3.0), vec![0.0, 10.0], vec![2.0, 30.0]).unwrap();
        let mut out = [0.0; 2];
        line.sample_unchecked(2.0, &mut out);
        assert_eq!(out, [1.0, 20.0]);
    }

    #[test]
    fn passes_through_its_endpoints() {
        let line = Lerp::new(Interval::new(0.5, 1.5), vec![1.0, -2.0], vec![3.0, 4.0]).unwrap();
        let mut out = [0.0; 2];
        line.sample_unchecked(0.5, &mut out);
        assert_eq!(out, [1.0, -2.0]);
        line.sample_unchecked(1.5, &mut out);
        assert_eq!(out, [3.0, 4.0]);
        assert_eq!(
            Lerp::from_params(2, line.domain(), &line.params()).unwrap(),
            line
        );
    }

    #[test]
    fn rejects_bad_parameters() {
        let d = Interval::new(0.0, 1.0);
        assert!(matches!(
            Lerp::from_params(2, d, &[0.0; 3]),
            Err(ParamsError::WrongLength {
                expected: 4,
                got: 3,
                ..
            })
        ));
        assert!(matches!(
            Lerp::from_params(1, d, &[0.0, f64::NAN]),
            Err(ParamsError::NotFinite { index: 1, .. })
        ));
        assert!(matches!(
            Lerp::from_params(1, Interval::new(1.0, 1.0), &[0.0, 0.0]),
            Err(ParamsError::BadDomain { .. })
        ));
    }
}
