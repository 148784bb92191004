//! The Rice codes of a track file's bits: zig-zagged prediction residuals, one Rice parameter
//! per channel, long quotients escaped (the layout is in `docs/mcurve.md`, section "Tracks").

use bitstream_io::{BitRead, BitWrite};

use super::{bits, ReadFail, Reader, Writer};

/// Rice quotients from this value on are escaped and stored in binary.
const RICE_ESCAPE: u32 = 24;

/// The zig-zagged prediction residuals of channel `c` of control-major `values`.
pub(crate) fn residuals(values: &[i32], channels: usize, c: usize, order: u8) -> Vec<u64> {
    let mut out = Vec::with_capacity(values.len() / channels);
    let (mut a, mut b) = (0i64, 0i64);
    for (i, v) in values.iter().skip(c).step_by(channels).enumerate() {
        let v = i64::from(*v);
        let prediction = if order == 2 && i >= 2 { 2 * a - b } else { a };
        out.push(zigzag(v - prediction));
        b = a;
        a = v;
    }
    out
}

#[inline]
fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

#[inline]
pub(super) fn unzigzag(u: u64) -> i64 {
    ((u >> 1) as i64) ^ -((u & 1) as i64)
}

/// Bits of `u` as a Rice code with parameter `k` (escape included).
#[inline]
pub(crate) fn rice_bits(u: u64, k: u32) -> u64 {
    let q = u >> k;
    if q < u64::from(RICE_ESCAPE) {
        q + 1 + u64::from(k)
    } else {
        u64::from(RICE_ESCAPE) + 1 + 6 + u64::from(64 - u.leading_zeros())
    }
}

/// The Rice parameter that codes `residuals` in the fewest bits: the best of the three
/// around `log2` of their mean (the optimum for geometric residuals), checked exactly.
pub(crate) fn best_rice_parameter(residuals: &[u64]) -> u32 {
    let mean = residuals.iter().map(|&u| u as f64).sum::<f64>() / residuals.len().max(1) as f64;
    let guess = if mean < 1.0 {
        0
    } else {
        mean.log2().floor() as u32
    };
    (guess.saturating_sub(1)..=(guess + 1).min(30))
        .min_by_key(|&k| residuals.iter().map(|&u| rice_bits(u, k)).sum::<u64>())
        .unwrap_or(0)
}

/// The bits `write_body` spends on channel `c` of control-major `values` with the first-
/// and the second-order predictor (the same parameter choice as [`best_rice_parameter`]).
#[cfg(feature = "encode")]
pub(crate) fn coded_bits(values: &[i32], channels: usize, c: usize) -> (u64, u64) {
    // The zig-zagged residuals of both predictors, side by side: one pass to find them and
    // their sums, then branch-free passes over a contiguous array for the three parameters.
    let mut residuals: Vec<[u64; 2]> = Vec::with_capacity(values.len() / channels.max(1) + 1);
    let (mut a, mut b) = (0i64, 0i64);
    let mut sums = [0u64; 2];
    for (i, v) in values.iter().skip(c).step_by(channels).enumerate() {
        let v = i64::from(*v);
        let second = if i >= 2 { 2 * a - b } else { a };
        let u = [zigzag(v - a), zigzag(v - second)];
        sums[0] = sums[0].saturating_add(u[0]);
        sums[1] = sums[1].saturating_add(u[1]);
        residuals.push(u);
        b = a;
        a = v;
    }
    let n = residuals.len();
    let k0 = sums.map(|sum| {
        let mean = sum as f64 / n.max(1) as f64;
        let guess = if mean < 1.0 {
            0
        } else {
            mean.log2().floor() as u32
        };
        guess.saturating_sub(1).min(28)
    });
    let cost = |o: usize, k: u32| -> u64 { residuals.iter().map(|u| rice_bits(u[o], k)).sum() };
    let best = |o: usize| 5 + (0..3).map(|i| cost(o, k0[o] + i)).min().unwrap_or(0);
    (best(0), best(1))
}

pub(super) fn write_rice(w: &mut Writer, u: u64, k: u32) {
    let q = u >> k;
    if q < u64::from(RICE_ESCAPE) {
        w.write_unary::<0>(q as u32).expect("writing to memory");
        if k > 0 {
            bits(w, k, u & ((1u64 << k) - 1));
        }
    } else {
        w.write_unary::<0>(RICE_ESCAPE).expect("writing to memory");
        let len = 64 - u.leading_zeros();
        bits(w, 6, u64::from(len - 1));
        bits(w, len, u);
    }
}

pub(super) fn read_rice(r: &mut Reader, k: u32) -> Result<u64, ReadFail> {
    let mut q = 0u32;
    while q < RICE_ESCAPE && r.read_bit()? {
        q += 1;
    }
    if q < RICE_ESCAPE {
        let low: u64 = if k > 0 { r.read_var(k)? } else { 0 };
        Ok((u64::from(q) << k) | low)
    } else {
        if r.read_bit()? {
            return Err(ReadFail::Invalid("a Rice code runs past its escape".into()));
        }
        let len = r.read_var::<u32>(6)? + 1;
        Ok(r.read_var(len)?)
    }
}
