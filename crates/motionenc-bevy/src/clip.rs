//! A `.mcurve` file as a Bevy asset: its sampler, read once, and the poses that the joints'
//! curves read from it.
//!
//! Bevy's animation system evaluates one joint property at a time (every curve of every
//! target, on several threads), while a `.mcurve` file samples the whole pose in one call. So
//! each clip keeps, per thread, the last pose it sampled and the time it was sampled at: the
//! first joint of a character evaluated at a time samples the pose, the others (and the other
//! characters at the same time) read it.

use std::cell::RefCell;
use std::sync::Arc;

use bevy_asset::io::Reader;
use bevy_asset::{Asset, AssetLoader, LoadContext};
use bevy_curve::{Curve, Interval};
use bevy_math::{Quat, Vec3};
use bevy_reflect::{Reflect, TypePath};
use motionenc_core::{LocalPose, Sampler, SamplerError, Skeleton};
use thiserror::Error;
use thread_local::ThreadLocal;

/// A clip read from a `.mcurve` file, ready to play on any character whose joints share its
/// joints' names (see [`McurveRig`](crate::McurveRig)).
#[derive(Asset, TypePath, Clone, Debug)]
pub struct McurveClip {
    source: Arc<PoseSource>,
}

impl McurveClip {
    /// The clip of `sampler`, named `name` in warnings (the loader names it by its path).
    #[must_use]
    pub fn new(sampler: Sampler, name: impl Into<String>) -> McurveClip {
        McurveClip {
            source: Arc::new(PoseSource::new(sampler, name.into(), true)),
        }
    }

    /// The clip of a `.mcurve` file's bytes.
    pub fn from_bytes(bytes: &[u8], name: impl Into<String>) -> Result<McurveClip, SamplerError> {
        Ok(McurveClip::new(Sampler::from_bytes(bytes)?, name))
    }

    /// The same clip with every joint curve sampling the whole pose itself, without the
    /// per-thread pose: what the cache saves, for the benchmark that decides it.
    #[doc(hidden)]
    #[must_use]
    pub fn without_pose_cache(&self) -> McurveClip {
        McurveClip {
            source: Arc::new(PoseSource::new(
                self.source.sampler.clone(),
                self.source.name.clone(),
                false,
            )),
        }
    }

    /// The sampler the joints' curves read.
    #[must_use]
    pub fn sampler(&self) -> &Sampler {
        &self.source.sampler
    }

    /// The clip's joints.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        self.source.sampler.skeleton()
    }

    /// How warnings name the clip.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.source.name
    }

    /// Seconds from the first frame to the last: the domain of every joint's curve.
    #[must_use]
    pub fn duration(&self) -> f32 {
        self.source.domain.end()
    }

    /// Whether joint `j`'s translation ever leaves its rest offset; only such joints get a
    /// translation curve, so the others keep the character's own bone lengths.
    #[must_use]
    pub fn translates(&self, j: usize) -> bool {
        self.source.moving[j]
    }

    pub(crate) fn source(&self) -> &Arc<PoseSource> {
        &self.source
    }
}

/// The sampler, and one cached pose per thread.
pub(crate) struct PoseSource {
    sampler: Sampler,
    name: String,
    domain: Interval,
    moving: Vec<bool>,
    cache: Option<ThreadLocal<RefCell<Cached>>>,
}

/// The last pose one thread sampled, and when.
struct Cached {
    /// `f32::NAN` before the first sample, so that no time matches it.
    time: f32,
    pose: LocalPose,
}

impl std::fmt::Debug for PoseSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PoseSource")
            .field("name", &self.name)
            .field("joints", &self.sampler.skeleton().len())
            .field("domain", &self.domain)
            .field("cached", &self.cache.is_some())
            .finish_non_exhaustive()
    }
}

impl PoseSource {
    fn new(sampler: Sampler, name: String, cached: bool) -> PoseSource {
        let duration = sampler.duration() as f32;
        // A one-frame clip has an empty span; its curves are constant.
        let domain = Interval::new(0.0, duration.max(0.0)).unwrap_or(Interval::UNIT);
        let moving = moving_translations(&sampler);
        PoseSource {
            sampler,
            name,
            domain,
            moving,
            cache: cached.then(ThreadLocal::new),
        }
    }

    /// `read` of the pose at `t` seconds from the clip's start.
    #[inline]
    fn with_pose<R>(&self, t: f32, read: impl FnOnce(&LocalPose) -> R) -> R {
        let joints = self.sampler.skeleton().len();
        match &self.cache {
            Some(cache) => {
                let cell = cache.get_or(|| {
                    RefCell::new(Cached {
                        time: f32::NAN,
                        pose: LocalPose::new(joints),
                    })
                });
                let mut cached = cell.borrow_mut();
                if cached.time.to_bits() != t.to_bits() {
                    self.sampler.sample_into(f64::from(t), &mut cached.pose);
                    cached.time = t;
                }
                read(&cached.pose)
            }
            None => {
                let mut pose = LocalPose::new(joints);
                self.sampler.sample_into(f64::from(t), &mut pose);
                read(&pose)
            }
        }
    }
}

/// For each joint, whether its sampled translation differs from its rest offset at any of
/// the clip's frames (exactly: a joint left out keeps the character's offset, which must then
/// be what the file says).
fn moving_translations(sampler: &Sampler) -> Vec<bool> {
    let skeleton = sampler.skeleton();
    let offsets: Vec<[f32; 3]> = skeleton
        .joints()
        .iter()
        .map(|j| j.offset.as_vec3().to_array())
        .collect();
    let mut moving = vec![false; skeleton.len()];
    let mut pose = LocalPose::new(skeleton.len());
    let timeline = sampler.timeline();
    let start = timeline.time(0);
    for i in 0..timeline.len() {
        sampler.sample_into(timeline.time(i) - start, &mut pose);
        for ((m, t), o) in moving.iter_mut().zip(&pose.translations).zip(&offsets) {
            *m |= t.to_array() != *o;
        }
    }
    moving
}

/// A joint's rotation from the clip, turned into the character's frames:
/// `before * q * after` (see [`crate::rig`]).
#[derive(Clone, Debug, Reflect)]
#[reflect(opaque, Clone, Debug)]
pub(crate) struct JointRotation {
    pub source: Arc<PoseSource>,
    pub joint: usize,
    pub before: Quat,
    pub after: Quat,
}

impl Curve<Quat> for JointRotation {
    #[inline]
    fn domain(&self) -> Interval {
        self.source.domain
    }

    #[inline]
    fn sample_unchecked(&self, t: f32) -> Quat {
        let q = self.source.with_pose(t, |pose| {
            Quat::from_array(pose.rotations[self.joint].to_array())
        });
        self.before * q * self.after
    }
}

/// A joint's translation from the clip, turned into the character's frame and units:
/// `turn * (scale * p) + shift` (see [`crate::rig`]).
#[derive(Clone, Debug, Reflect)]
#[reflect(opaque, Clone, Debug)]
pub(crate) struct JointTranslation {
    pub source: Arc<PoseSource>,
    pub joint: usize,
    pub turn: Quat,
    pub scale: f32,
    pub shift: Vec3,
}

impl Curve<Vec3> for JointTranslation {
    #[inline]
    fn domain(&self) -> Interval {
        self.source.domain
    }

    #[inline]
    fn sample_unchecked(&self, t: f32) -> Vec3 {
        let p = self.source.with_pose(t, |pose| {
            Vec3::from_array(pose.translations[self.joint].to_array())
        });
        self.turn * (self.scale * p) + self.shift
    }
}

/// Loads `.mcurve` files as [`McurveClip`]s; a file that is not a readable `.mcurve` is a
/// load error (the asset's load state says why), never a panic.
#[derive(Clone, Copy, Debug, Default, TypePath)]
pub struct McurveLoader;

/// Why a `.mcurve` asset did not load.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum McurveLoadError {
    #[error("reading the file: {0}")]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    File(#[from] SamplerError),
}

impl AssetLoader for McurveLoader {
    type Asset = McurveClip;
    type Settings = ();
    type Error = McurveLoadError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        load_context: &mut LoadContext<'_>,
    ) -> Result<McurveClip, McurveLoadError> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let name = load_context.path().to_string();
        Ok(McurveClip::from_bytes(&bytes, name)?)
    }

    fn extensions(&self) -> &[&str] {
        &["mcurve"]
    }
}
