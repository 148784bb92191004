//! One animation curve's keys, whoever read them: ufbx (its keyframes) or this reader's own
//! pass over a binary file (`binary`), behind one view, [`Curve`], that the skeleton's choice,
//! the timeline and the walk read.

use std::sync::Arc;

/// The keys of one curve as `binary` reads them.
pub(super) struct Keys {
    /// In seconds; shared by the curves that have the same.
    pub times: Arc<[f64]>,
    pub values: Values,
    pub interpolation: Interpolations,
}

/// A curve's values, one per key.
pub(super) enum Values {
    /// Every key holds this one.
    Same(f64),
    F32(Box<[f32]>),
    F64(Box<[f64]>),
}

impl Values {
    #[inline]
    fn get(&self, i: usize) -> f64 {
        match self {
            Values::Same(v) => *v,
            Values::F32(v) => f64::from(v[i]),
            Values::F64(v) => v[i],
        }
    }

    /// The least and greatest of the first `n` values (0 for none), as ufbx computes them: in
    /// its order of comparisons, which decides where a value is NaN.
    pub(super) fn range(&self, n: usize) -> (f64, f64) {
        if n == 0 {
            return (0.0, 0.0);
        }
        let first = self.get(0);
        (1..n).fold((first, first), |(lo, hi), i| {
            let v = self.get(i);
            (if lo < v { lo } else { v }, if hi < v { v } else { hi })
        })
    }
}

/// A curve's keys' interpolations (none of them cubic).
pub(super) enum Interpolations {
    Same(ufbx::Interpolation),
    Each(Box<[ufbx::Interpolation]>),
}

/// The keys of every curve of a file when `binary` read them (by the curve's index in the
/// scene), or none when ufbx did.
pub(super) struct Curves(pub Option<Vec<Keys>>);

impl Curves {
    /// Whether ufbx loaded the keys.
    pub(super) fn by_ufbx(&self) -> bool {
        self.0.is_none()
    }

    /// The view of `curve`.
    #[inline]
    pub(super) fn get<'a>(&'a self, curve: &'a ufbx::AnimCurve) -> Curve<'a> {
        let keys = self
            .0
            .as_ref()
            .and_then(|k| k.get(curve.element.typed_id as usize));
        Curve { curve, keys }
    }
}

/// One curve: its element in the scene and its keys, from ufbx's keyframes or from [`Keys`].
#[derive(Clone, Copy)]
pub(super) struct Curve<'a> {
    curve: &'a ufbx::AnimCurve,
    keys: Option<&'a Keys>,
}

impl<'a> Curve<'a> {
    pub(super) fn element(self) -> &'a ufbx::AnimCurve {
        self.curve
    }

    #[inline]
    pub(super) fn len(self) -> usize {
        match self.keys {
            Some(k) => k.times.len(),
            None => self.curve.keyframes.len(),
        }
    }

    #[inline]
    pub(super) fn time(self, i: usize) -> f64 {
        match self.keys {
            Some(k) => k.times[i],
            None => self.curve.keyframes[i].time,
        }
    }

    #[inline]
    pub(super) fn value(self, i: usize) -> f64 {
        match self.keys {
            Some(k) => k.values.get(i),
            None => self.curve.keyframes[i].value,
        }
    }

    #[inline]
    pub(super) fn interpolation(self, i: usize) -> ufbx::Interpolation {
        match self.keys {
            Some(k) => match &k.interpolation {
                Interpolations::Same(one) => *one,
                Interpolations::Each(each) => each[i],
            },
            None => self.curve.keyframes[i].interpolation,
        }
    }

    /// Its times when `binary` read them (shared with the curves that have the same).
    pub(super) fn shared_times(self) -> Option<&'a Arc<[f64]>> {
        self.keys.map(|k| &k.times)
    }

    /// Whether every key holds the first one's value (compared as numbers) and none is cubic.
    pub(super) fn one_value(self) -> bool {
        let n = self.len();
        match self.keys.map(|k| &k.values) {
            Some(Values::Same(_)) => true,
            Some(Values::F32(v)) => v.iter().all(|&x| x == v[0]),
            _ => {
                let first = if n > 0 { self.value(0) } else { 0.0 };
                (0..n).all(|i| {
                    self.value(i) == first && self.interpolation(i) != ufbx::Interpolation::Cubic
                })
            }
        }
    }

    /// The first key whose value is not finite.
    pub(super) fn not_finite(self) -> Option<usize> {
        match self.keys.map(|k| &k.values) {
            Some(Values::Same(v)) => (self.len() > 0 && !v.is_finite()).then_some(0),
            Some(Values::F32(v)) => v.iter().position(|x| !x.is_finite()),
            _ => (0..self.len()).find(|&i| !self.value(i).is_finite()),
        }
    }

    /// The least and greatest of its values.
    pub(super) fn range(self) -> (f64, f64) {
        match self.keys {
            Some(k) => k.values.range(k.times.len()),
            None => (self.curve.min_value, self.curve.max_value),
        }
    }

    /// Whether it has a cubic segment whose tangents leave the keys' values.
    pub(super) fn bends(self) -> bool {
        // Keys of `binary` are never cubic.
        self.keys.is_none()
            && self.curve.keyframes.iter().any(|k| {
                k.interpolation == ufbx::Interpolation::Cubic
                    && (k.left.dy != 0.0 || k.right.dy != 0.0)
            })
    }

    /// Its value at `t`, as ufbx's `evaluate_curve` computes it, with `cursor` the index of the
    /// key at or before the previous time asked (faster when times grow between calls), and
    /// `shared` the spot of `t` in the times of the curve asked before at `t`: a curve with the
    /// same times takes it without looking, another puts its own there.
    #[inline]
    pub(super) fn at(
        self,
        cursor: &mut usize,
        t: f64,
        default: f64,
        shared: &mut Option<(&'a Arc<[f64]>, Spot)>,
    ) -> f64 {
        let n = self.len();
        match n {
            0 => return default,
            1 => return self.value(0),
            _ => {}
        }
        if let Some(keys) = self.keys {
            // Extrapolated by their ends' values (the file is ufbx's otherwise), never cubic.
            let spot = match *shared {
                Some((times, spot)) if Arc::ptr_eq(times, &keys.times) => {
                    *cursor = spot.key();
                    spot
                }
                _ => {
                    let spot = locate(n, |k| keys.times[k], cursor, t);
                    *shared = Some((&keys.times, spot));
                    spot
                }
            };
            let value = match (&keys.values, &keys.interpolation) {
                (Values::F32(v), Interpolations::Same(i)) => {
                    interpolate(spot, |k| f64::from(v[k]), |_| *i)
                }
                (Values::F64(v), Interpolations::Same(i)) => interpolate(spot, |k| v[k], |_| *i),
                _ => interpolate(spot, |k| self.value(k), |k| self.interpolation(k)),
            };
            return value.unwrap_or(default);
        }
        let keys: &[ufbx::Keyframe] = &self.curve.keyframes;
        let (first, last) = (keys[0].time, keys[n - 1].time);
        let extrapolation = if t < first {
            &self.curve.pre_extrapolation
        } else {
            &self.curve.post_extrapolation
        };
        if (t < first || t > last) && extrapolation.mode != ufbx::ExtrapolationMode::Constant {
            return ufbx::evaluate_curve(self.curve, t, default);
        }
        let spot = locate(n, |k| keys[k].time, cursor, t);
        interpolate(spot, |k| keys[k].value, |k| keys[k].interpolation)
            .unwrap_or_else(|| ufbx::evaluate_curve(self.curve, t, default))
    }
}

/// Where a time falls among a curve's keys.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Spot {
    /// On this key, or before the first or after the last (ufbx's values at the ends).
    Key(usize),
    /// This far (0 to 1) from this key to the next.
    Between(usize, f64),
}

impl Spot {
    /// The key at or before the time (the first, before it).
    fn key(self) -> usize {
        match self {
            Spot::Key(i) | Spot::Between(i, _) => i,
        }
    }
}

/// The spot of `t` among `n` keys (two or more) at `time`, as ufbx's `evaluate_curve` finds it,
/// with `cursor` as [`Curve::at`] has it. The keys' times never go back.
#[inline(always)]
fn locate(n: usize, time: impl Fn(usize) -> f64, cursor: &mut usize, t: f64) -> Spot {
    if t < time(0) {
        return Spot::Key(0);
    }
    let mut i = (*cursor).min(n - 1);
    if time(i) > t {
        i = 0;
    }
    // The next key as times grow frame by frame; a search when the cursor is further behind (a
    // reader that starts in the middle). Either way the last key at or before `t`.
    if i + 1 < n && time(i + 1) <= t {
        i += 1;
        if i + 1 < n && time(i + 1) <= t {
            // time(lo) <= t, and time(hi) > t unless hi is the end.
            let (mut lo, mut hi) = (i + 1, n);
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if time(mid) <= t {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            i = lo;
        }
    }
    *cursor = i;
    if i + 1 == n {
        return Spot::Key(n - 1);
    }
    let (prev, next) = (time(i), time(i + 1));
    if prev == t {
        return Spot::Key(i);
    }
    let rcp_delta = 1.0 / (next - prev);
    Spot::Between(i, (t - prev) * rcp_delta)
}

/// The value at `spot` of keys of `value` and `interpolation`, as ufbx's `evaluate_curve`
/// computes it; `None` in a cubic segment.
#[inline(always)]
fn interpolate(
    spot: Spot,
    value: impl Fn(usize) -> f64,
    interpolation: impl Fn(usize) -> ufbx::Interpolation,
) -> Option<f64> {
    let (i, u) = match spot {
        Spot::Key(i) => return Some(value(i)),
        Spot::Between(i, u) => (i, u),
    };
    match interpolation(i) {
        ufbx::Interpolation::ConstantPrev => Some(value(i)),
        ufbx::Interpolation::ConstantNext => Some(value(i + 1)),
        ufbx::Interpolation::Linear => Some(value(i) * (1.0 - u) + value(i + 1) * u),
        ufbx::Interpolation::Cubic => None,
    }
}
