//! Fixed-shape windows, the paper's encodings: a [`Clip`] to a `.mcurve` [`WindowFile`], sampled
//! back at any times by the [`Sampler`].
//!
//! Two spaces ([`encode_windows`]): in joint space the curves run through the clip's own features and
//! work for any skeleton; in the latent space of a pose model they run through the pose VAE's
//! per-frame codes plus four joint-space channels for the global part (root translation,
//! divided by the skeleton's size, and heading), as in the paper.
//!
//! Encoding turns the clip into per-frame features ([`FeatureLayout`]), fits them window by
//! window ([`fit_piecewise`]), rounds the parameters to the file's precision and then measures
//! the clip decoded from the file's own bytes against the original ([`WindowsReport`]), so the
//! reported error is exactly what a reader of the file gets. Decoding is the
//! [`Sampler`]'s: it samples the curves at any timeline and rebuilds poses (6D rotations
//! renormalised).
//!
//! ```no_run
//! use motionenc_core::encode::{encode, EncodeSpec, WindowsSpec};
//! use motionenc_core::formats::bvh;
//! use motionenc_core::Sampler;
//! let clip = bvh::read("walk.bvh").unwrap();
//! let encoded = encode(&clip, &EncodeSpec::windows(WindowsSpec::default())).unwrap();
//! let report = &encoded.report;
//! println!("{}: {:.1}x, {:.2} cm", report.stored(), report.ratio, report.errors.mean_joint_error_cm);
//! let (start, _) = clip.timeline().span();
//! let at_60 = motionenc_core::Timeline::at_rate(start, clip.timeline().duration(), 60.0).unwrap();
//! let back = Sampler::from_bytes(&encoded.bytes).unwrap().clip(&at_60).unwrap();
//! ```

use crate::clip::Clip;
use crate::curve::{Curve, Piecewise};
use crate::encode::{EncodeError, WindowsSpec};
use crate::features::FeatureLayout;
use crate::fit::{fit_piecewise, Ends};
use crate::formats::mcurve;
use crate::formats::windows::{self, Space, WindowFile};
use crate::model::{ModelError, PoseModel, GLOBAL_DIMS};
#[cfg(test)]
use crate::sample::decode_bytes;
#[cfg(doc)]
use crate::Sampler;

pub(crate) mod report;

#[cfg(test)]
use report::WindowsReport;

#[cfg(test)]
use report::measure;

/// An encoded clip: the file, its bytes, and what it cost (the crate's tests look at all three).
#[cfg(test)]
#[derive(Clone, Debug)]
pub(crate) struct Encoded {
    pub file: WindowFile,
    pub bytes: Vec<u8>,
    pub report: WindowsReport,
}

/// The features of `clip` and the curves fitted to them, in full precision.
fn fit(clip: &Clip, options: &WindowsSpec<'_>) -> Result<(FeatureLayout, Piecewise), EncodeError> {
    if clip.frames() < 2 {
        return Err(EncodeError::TooFewFrames(clip.frames()));
    }
    if !(2..=windows::MAX_WINDOW_FRAMES).contains(&options.window_frames) {
        return Err(EncodeError::BadWindow(options.window_frames));
    }
    let layout = FeatureLayout::for_clip(clip);
    if layout.dims() == 0 {
        return Err(EncodeError::Static);
    }
    let z = layout.encode_clip(clip);
    let times = clip.timeline().times();
    let curves = fit_piecewise(
        options.encoding,
        &times,
        &z,
        layout.dims(),
        options.window_frames as usize,
        Ends::Pinned,
    )?;
    Ok((layout, curves))
}

/// The curve file of `curves` fitted to `clip`, with its bytes (parameters rounded to the
/// options' precision).
fn store(
    space: Space,
    layout: FeatureLayout,
    clip: &Clip,
    options: &WindowsSpec<'_>,
    curves: &Piecewise,
) -> Result<(WindowFile, Vec<u8>), EncodeError> {
    let mut file = WindowFile {
        space,
        layout,
        timeline: clip.timeline().clone(),
        encoding: options.encoding,
        window_frames: options.window_frames,
        inversion: options.inversion,
        windows: Vec::with_capacity(curves.windows().len()),
    };
    for window in curves.windows() {
        file.push_window(window.domain(), &window.params(), options.precision)?;
    }
    let bytes = mcurve::to_bytes(&file)?;
    Ok((file, bytes))
}

/// Encodes a clip, in joint space or in the latent space of `model`, and measures the result
/// (on the clip decoded from the file's bytes, in centimetres by
/// [`Skeleton::cm_per_unit`](crate::Skeleton::cm_per_unit)).
///
/// In latent space the curves run through `[global; latent]` per frame, where global is the
/// root translation divided by the skeleton's size and the heading in radians; the file names
/// the model by its identifier. The crate's tests' encoder: others go through
/// [`crate::encode::encode`].
#[cfg(test)]
pub(crate) fn encode(clip: &Clip, options: &WindowsSpec<'_>) -> Result<Encoded, EncodeError> {
    let (file, bytes) = encode_windows(clip, options)?;
    let decoded = decode_bytes(&bytes, clip.timeline(), options.model)?;
    let cm = crate::units::cm_per_unit(clip.skeleton());
    let report = measure(clip, &decoded, &file, bytes.len(), cm);
    Ok(Encoded {
        file,
        bytes,
        report,
    })
}

/// The windows file of `clip` and its bytes, without measuring them: in joint space, or in
/// the latent space of `model` (see [`encode_latent`]).
pub(crate) fn encode_windows(
    clip: &Clip,
    options: &WindowsSpec<'_>,
) -> Result<(WindowFile, Vec<u8>), EncodeError> {
    let Some(model) = options.model else {
        let (layout, curves) = fit(clip, options)?;
        return store(Space::Joint, layout, clip, options, &curves);
    };
    if clip.frames() < 2 {
        return Err(EncodeError::TooFewFrames(clip.frames()));
    }
    if !(2..=windows::MAX_WINDOW_FRAMES).contains(&options.window_frames) {
        return Err(EncodeError::BadWindow(options.window_frames));
    }
    let layout = above_root(FeatureLayout::for_clip(clip), model.layout.root);
    let (z, dims) = latent_trajectory(clip, model, &layout)?;
    let curves = fit_piecewise(
        options.encoding,
        &clip.timeline().times(),
        &z,
        dims,
        options.window_frames as usize,
        Ends::Pinned,
    )?;
    let space = Space::Latent {
        model: crate::model::id_of(model),
        dims: dims as u32,
    };
    store(space, layout, clip, options, &curves)
}

/// `layout` restricted to the joints above the model's `root` (a `Root` node that carries the
/// travel in some files): the model rebuilds the root and below, these joints ride along in
/// joint space so that latent files carry every channel the clip moves.
fn above_root(mut layout: FeatureLayout, root: usize) -> FeatureLayout {
    let joints = layout.skeleton.joints();
    let mut ancestors = Vec::new();
    let mut parent = joints.get(root).and_then(|j| j.parent);
    while let Some(p) = parent {
        ancestors.push(p);
        parent = joints[p].parent;
    }
    layout.rotation_joints.retain(|j| ancestors.contains(j));
    layout.translation_joints.retain(|j| ancestors.contains(j));
    layout
}

impl PoseModel {
    /// The per-frame vectors latent windows' curves run through, frame-major, and their
    /// width: `[tx, ty, tz] / scale`, the heading in radians, the latent code, then the
    /// joint-space features of `layout` (the joints above the model's root that move).
    pub fn latent_trajectory(
        &self,
        clip: &Clip,
        layout: &FeatureLayout,
    ) -> Result<(Vec<f64>, usize), ModelError> {
        latent_trajectory(clip, self, layout)
    }
}

/// [`PoseModel::latent_trajectory`].
pub(crate) fn latent_trajectory(
    clip: &Clip,
    model: &PoseModel,
    layout: &FeatureLayout,
) -> Result<(Vec<f64>, usize), ModelError> {
    let scale = layout.scale;
    let (global, latent) = model.encode_clip(clip)?;
    let l = latent.len() / clip.frames().max(1);
    let extra = layout.dims();
    let dims = GLOBAL_DIMS + l + extra;
    let mut z = vec![0.0; clip.frames() * dims];
    for (f, row) in z.chunks_exact_mut(dims).enumerate() {
        let g = &global[f * GLOBAL_DIMS..(f + 1) * GLOBAL_DIMS];
        for k in 0..3 {
            row[k] = g[k] / scale;
        }
        row[3] = g[3];
        for (out, &v) in row[GLOBAL_DIMS..GLOBAL_DIMS + l]
            .iter_mut()
            .zip(&latent[f * l..(f + 1) * l])
        {
            *out = f64::from(v);
        }
        if extra > 0 {
            layout.encode_pose(
                clip.rotations(f),
                clip.translations(f),
                &mut row[GLOBAL_DIMS + l..],
            );
        }
    }
    Ok((z, dims))
}

// The tests run on real clips, read from BVH.
#[cfg(all(test, feature = "bvh"))]
mod tests {
    use motionenc_testdata::{bandai_sample, fixture_bvhs, skip_unless};

    use super::*;
    use crate::curve::Encoding;
    use crate::formats::windows::{Precision, TimeInversion};
    use crate::sample::{with_inversion, Sampler, SamplerError};
    use crate::timeline::Timeline;

    /// The clip fitted with curves and sampled at the times of `timeline` (full precision, no
    /// file): resampling through the curves. A clip with one frame, or in which nothing moves,
    /// holds its pose (what any curve through it would give).
    fn resample(
        clip: &Clip,
        options: &WindowsSpec<'_>,
        timeline: &Timeline,
    ) -> Result<Clip, EncodeError> {
        let (layout, curves) = match fit(clip, options) {
            Err(EncodeError::TooFewFrames(_) | EncodeError::Static) => {
                return Ok(clip.resample_slerp(timeline.clone()));
            }
            fitted => fitted?,
        };
        let curves = match options.inversion {
            TimeInversion::Exact => curves,
            inversion => Piecewise::new(
                curves
                    .into_windows()
                    .into_iter()
                    .map(|w| with_inversion(w, inversion))
                    .collect(),
            )
            .map_err(SamplerError::Piecewise)?,
        };
        let sampler = Sampler::of_curves(layout, curves, clip.timeline().clone());
        Ok(sampler.clip(timeline).map_err(SamplerError::from)?)
    }

    use crate::fk;
    use crate::formats::bvh;
    use crate::rotation::rotation_angle_deg;
    use crate::units::cm_per_unit;

    /// The clip `file` holds at the times of `timeline`.
    fn decode(file: &WindowFile, timeline: &Timeline) -> Result<Clip, SamplerError> {
        Ok(Sampler::of_windows(file)?.clip(timeline)?)
    }

    fn fixtures() -> Option<Vec<(String, Clip)>> {
        let files = skip_unless(fixture_bvhs(), "fixtures")?;
        Some(
            files
                .iter()
                .map(|p| {
                    let name = p.file_name().unwrap().to_string_lossy().into_owned();
                    (name, bvh::read(p).unwrap())
                })
                .collect(),
        )
    }

    /// The fixture `name`, or `None` (said on stderr) without `../shared`; one missing from
    /// a `../shared` that is there fails the test.
    fn fixture(name: &str) -> Option<Clip> {
        let found = fixtures()?.into_iter().find(|(n, _)| n == name);
        Some(found.unwrap_or_else(|| panic!("no fixture {name}")).1)
    }

    fn at_rate(clip: &Clip, fps: f64) -> Timeline {
        let (start, _) = clip.timeline().span();
        Timeline::at_rate(start, clip.timeline().duration(), fps).unwrap()
    }

    /// With the defaults (Bezier-4, 30 frames, f32) every fixture keeps its mean joint error
    /// under 1 cm and its largest under 12 cm (the worst fixtures come close to both).
    #[test]
    fn round_trip_and_resample_on_every_fixture() {
        // The bundled clips always, the fixtures of `../shared` when it is there.
        let mut clips: Vec<(String, Clip)> = motionenc_testdata::bundled_bvhs()
            .iter()
            .map(|p| (p.display().to_string(), bvh::read(p).unwrap()))
            .collect();
        assert_eq!(clips.len(), 3);
        if let Some(fixtures) = fixtures() {
            assert!(fixtures.len() >= 20);
            clips.extend(fixtures);
        }
        for (name, clip) in &clips {
            let encoded = encode(clip, &WindowsSpec::default()).unwrap();
            let r = &encoded.report;
            assert!(r.mean_joint_error_cm < 1.0, "{name}: {r:?}");
            assert!(r.max_joint_error_cm < 12.0, "{name}: {r:?}");
            assert!(r.mean_rotation_error_deg < 3.5, "{name}: {r:?}");
            assert!(r.ratio > 1.0, "{name}: {r:?}");
            assert_eq!(
                r.raw_bytes,
                4 * clip.skeleton().channel_count() * clip.frames()
            );
            assert_eq!(r.encoded_bytes, encoded.bytes.len());

            // What a reader of the bytes gets is what was measured.
            let file = mcurve::from_bytes(&encoded.bytes)
                .unwrap()
                .into_windows()
                .unwrap();
            let back = decode(&file, &file.timeline).unwrap();
            assert_eq!(back.frames(), clip.frames());
            let (mean, max) = fk::position_error(
                &fk::clip_world_positions(clip),
                &fk::clip_world_positions(&back),
            );
            assert!((mean * r.cm_per_unit - r.mean_joint_error_cm).abs() < 1e-9);
            assert!((max * r.cm_per_unit - r.max_joint_error_cm).abs() < 1e-9);

            // Through the curves at 60 fps, close to slerp between the frames.
            let timeline = at_rate(clip, 60.0);
            let resampled = resample(clip, &WindowsSpec::default(), &timeline).unwrap();
            assert_eq!(resampled.frames(), timeline.len());
            let slerped = clip.resample_slerp(timeline);
            let (mean, _) = fk::position_error(
                &fk::clip_world_positions(&resampled),
                &fk::clip_world_positions(&slerped),
            );
            assert!(mean * r.cm_per_unit < 1.0, "{name}: {mean}");
        }
    }

    #[test]
    fn identical_input_gives_identical_bytes() {
        let Some(files) = skip_unless(bandai_sample(2), "Bandai set") else {
            return;
        };
        for path in files {
            let clip = bvh::read(&path).unwrap();
            for options in [
                WindowsSpec::default(),
                WindowsSpec {
                    encoding: Encoding::DEFAULT_SINE,
                    precision: Precision::F16,
                    ..WindowsSpec::default()
                },
            ] {
                let a = encode(&clip, &options).unwrap().bytes;
                let single = rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .unwrap();
                let b = single.install(|| encode(&clip, &options).unwrap().bytes);
                assert_eq!(a, b, "{}", path.display());
            }
        }
    }

    #[test]
    fn f16_halves_the_parameters_at_little_cost() {
        let Some(clip) = fixture("walk.bvh") else {
            return;
        };
        let full = encode(&clip, &WindowsSpec::default()).unwrap().report;
        let half = WindowsSpec {
            precision: Precision::F16,
            ..WindowsSpec::default()
        };
        let half = encode(&clip, &half).unwrap().report;
        assert_eq!(half.precision, "f16");
        assert!(
            half.ratio > 1.7 * full.ratio,
            "{} vs {}",
            half.ratio,
            full.ratio
        );
        assert!(half.mean_joint_error_cm < full.mean_joint_error_cm + 0.05);
    }

    #[test]
    fn decodes_at_any_times() {
        let Some(clip) = fixture("walk.bvh") else {
            return;
        };
        let encoded = encode(&clip, &WindowsSpec::default()).unwrap();
        let original = decode(&encoded.file, clip.timeline()).unwrap();
        let (start, end) = clip.timeline().span();
        // Between frames, at the ends, and beyond them (held).
        let times = vec![start - 1.0, start, (start + end) / 2.0, end, end + 1.0];
        let some = decode(&encoded.file, &Timeline::variable(times).unwrap()).unwrap();
        assert_eq!(some.frames(), 5);
        for (frame, original_frame) in [
            (0, 0),
            (1, 0),
            (3, clip.frames() - 1),
            (4, clip.frames() - 1),
        ] {
            for (a, b) in some
                .rotations(frame)
                .iter()
                .zip(original.rotations(original_frame))
            {
                assert!(rotation_angle_deg(*a, *b) < 1e-6);
            }
        }
        // Mid-clip, the curve is near the slerp of the neighbouring source frames.
        let cm = cm_per_unit(clip.skeleton());
        let slerp = clip.pose_at((start + end) / 2.0);
        let a = fk::world_positions(clip.skeleton(), some.rotations(2), some.translations(2));
        let b = fk::world_positions(clip.skeleton(), &slerp.rotations, &slerp.translations);
        assert!(fk::position_error(&a, &b).0 * cm < 2.0);
    }

    /// The paper's nearest-of-1000 lookup, kept for comparison, samples close to the exact
    /// inversion, and a file remembers which one it was encoded with.
    #[test]
    fn lookup_inversion_is_stored_and_close_to_exact() {
        let Some(clip) = fixture("walk.bvh") else {
            return;
        };
        let lookup = WindowsSpec {
            inversion: TimeInversion::Lookup { samples: 1000 },
            ..WindowsSpec::default()
        };
        let exact = encode(&clip, &WindowsSpec::default()).unwrap().report;
        let encoded = encode(&clip, &lookup).unwrap();
        let file = mcurve::from_bytes(&encoded.bytes)
            .unwrap()
            .into_windows()
            .unwrap();
        assert_eq!(file.inversion, TimeInversion::Lookup { samples: 1000 });
        let r = encoded.report;
        assert!(
            r.mean_joint_error_cm < exact.mean_joint_error_cm + 0.05,
            "{r:?}"
        );
        assert!(r.mean_joint_error_cm != exact.mean_joint_error_cm);
    }

    #[test]
    fn refuses_what_cannot_be_fitted() {
        let Some(clip) = fixture("walk.bvh") else {
            return;
        };
        let one = clip.slice(0..1);
        assert!(matches!(
            encode(&one, &WindowsSpec::default()),
            Err(EncodeError::TooFewFrames(1))
        ));
        let pose = clip.pose(0);
        let still = Clip::new(
            clip.skeleton().clone(),
            Timeline::uniform(0.0, 0.1, 2).unwrap(),
            [pose.rotations.clone(), pose.rotations].concat(),
            [pose.translations.clone(), pose.translations].concat(),
        )
        .unwrap();
        assert!(matches!(
            encode(&still, &WindowsSpec::default()),
            Err(EncodeError::Static)
        ));
        let short = WindowsSpec {
            window_frames: 1,
            ..WindowsSpec::default()
        };
        assert!(matches!(
            encode(&clip, &short),
            Err(EncodeError::BadWindow(1))
        ));
        let mut file = encode(&clip, &WindowsSpec::default()).unwrap().file;
        file.space = Space::Latent {
            model: "vae-1".into(),
            dims: 32,
        };
        let e = decode(&file, clip.timeline()).unwrap_err();
        assert!(e.to_string().contains("vae-1"), "{e}");
    }
}
