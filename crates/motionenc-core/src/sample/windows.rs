//! The paper's fixed-shape window files, sampled: the window curve's value at a time is a
//! feature vector, turned into a pose directly (joint space) or through the pose VAE's
//! decoder (latent space: the global part, the latent code, then the joints above the
//! model's root in joint space).

#[cfg(feature = "model")]
use std::borrow::Cow;

use glam::{DQuat, DVec3};

use super::{Poses, SamplerError};
#[cfg(feature = "model")]
use crate::curve::MAX_ROWS;
use crate::curve::{Curve, Inversion, Piecewise, WindowCurve};
use crate::features::FeatureLayout;
use crate::formats::windows::{Space, TimeInversion, WindowFile};
#[cfg(feature = "model")]
use crate::model::{DecodeScratch, DecoderRows, PoseModel, GLOBAL_DIMS};
use crate::timeline::Timeline;

impl WindowFile {
    /// The file's curves, rebuilt window by window and set to sample as the file says.
    pub fn curves(&self) -> Result<Piecewise, SamplerError> {
        curves(self)
    }
}

/// [`WindowFile::curves`].
pub(crate) fn curves(file: &WindowFile) -> Result<Piecewise, SamplerError> {
    let windows = (0..file.windows.len())
        .map(|window| {
            let domain = file.windows[window].domain;
            let params = file.window_params(window);
            WindowCurve::from_params(file.encoding, file.dims(), domain, &params)
                .map(|curve| with_inversion(curve, file.inversion))
                .map_err(|source| SamplerError::Window { window, source })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Piecewise::new(windows).map_err(SamplerError::Piecewise)
}

/// `window` set to sample by `inversion` when it is a Bezier curve.
pub(crate) fn with_inversion(window: WindowCurve, inversion: TimeInversion) -> WindowCurve {
    match (window, inversion) {
        (WindowCurve::Bezier(b), TimeInversion::Lookup { samples }) => {
            WindowCurve::Bezier(b.with_inversion(Inversion::Lookup(samples as usize)))
        }
        (window, _) => window,
    }
}

/// A window file ready to sample.
#[derive(Clone, Debug)]
pub(crate) struct Windows {
    curves: Piecewise,
    layout: FeatureLayout,
    #[cfg(feature = "model")]
    latent: Option<Latent>,
}

/// What latent windows need besides their curves.
#[cfg(feature = "model")]
#[derive(Clone, Debug)]
struct Latent {
    model: Cow<'static, PoseModel>,
    /// Values of the latent code in each curve value (after the global ones).
    dims: usize,
    /// Each window's rows, split: the latent code's through the decoder, the others as they
    /// are.
    windows: Vec<LatentRows>,
}

/// One latent window's curve as weighted rows (see [`WindowCurve::rows`]).
#[cfg(feature = "model")]
#[derive(Clone, Debug)]
struct LatentRows {
    /// The latent code's rows through the decoder's linear parts.
    decoder: DecoderRows,
    /// The other values' rows: the global part, then the joints above the model's root.
    rest: Vec<f64>,
}

#[cfg(feature = "model")]
impl LatentRows {
    fn new(window: &WindowCurve, model: &PoseModel, latent: usize) -> LatentRows {
        let (rows, values) = (window.row_count(), window.dims());
        let all = window.rows();
        let code = GLOBAL_DIMS..GLOBAL_DIMS + latent;
        let mut codes = Vec::with_capacity(rows * latent);
        let mut rest = Vec::with_capacity(rows * (values - latent));
        for row in all.chunks_exact(values) {
            codes.extend(row[code.clone()].iter().map(|&v| v as f32));
            rest.extend_from_slice(&row[..GLOBAL_DIMS]);
            rest.extend_from_slice(&row[code.end..]);
        }
        LatentRows {
            decoder: model.decoder_rows(&codes, rows),
            rest,
        }
    }
}

/// Working space of [`Windows::sample`].
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    features: Vec<f64>,
    rotations: Vec<DQuat>,
    translations: Vec<DVec3>,
    #[cfg(feature = "model")]
    weights: Vec<f32>,
    #[cfg(feature = "model")]
    body: Vec<f32>,
    #[cfg(feature = "model")]
    body64: Vec<f64>,
    #[cfg(feature = "model")]
    decode: DecodeScratch,
}

impl Scratch {
    /// The pose the last [`Windows::sample`] wrote.
    pub(crate) fn pose(&self) -> (&[DQuat], &[DVec3]) {
        (&self.rotations, &self.translations)
    }
}

impl Windows {
    /// Joint-space curves of `layout`.
    pub(crate) fn joint(curves: Piecewise, layout: FeatureLayout) -> Windows {
        Windows {
            curves,
            layout,
            #[cfg(feature = "model")]
            latent: None,
        }
    }

    /// A joint-space file, or a latent one of the embedded model.
    pub(crate) fn new(file: &WindowFile) -> Result<Windows, SamplerError> {
        match &file.space {
            Space::Joint => Ok(Windows::joint(curves(file)?, file.layout.clone())),
            #[cfg(feature = "model")]
            Space::Latent { model, .. } => {
                if *model != crate::model::embedded_id() {
                    return Err(SamplerError::Latent {
                        model: model.clone(),
                    });
                }
                let embedded = PoseModel::embedded().map_err(SamplerError::Model)?;
                Windows::latent(file, Cow::Borrowed(embedded))
            }
            #[cfg(not(feature = "model"))]
            Space::Latent { .. } => Err(SamplerError::NeedsModel),
        }
    }

    /// Like [`new`](Windows::new), latent codes decoded by `model`, which must be the one the
    /// file names (`model::model_id`).
    #[cfg(feature = "model")]
    pub(crate) fn with_model(
        file: &WindowFile,
        model: &PoseModel,
    ) -> Result<Windows, SamplerError> {
        match &file.space {
            Space::Joint => Windows::new(file),
            Space::Latent { model: id, .. } => {
                let given = crate::model::id_of(model);
                if *id != given {
                    return Err(SamplerError::WrongModel {
                        file: id.clone(),
                        given,
                    });
                }
                Windows::latent(file, Cow::Owned(model.vae_only()))
            }
        }
    }

    #[cfg(feature = "model")]
    fn latent(file: &WindowFile, model: Cow<'static, PoseModel>) -> Result<Windows, SamplerError> {
        let (values, dims) = (file.dims(), model.info.latent);
        // Files may carry the moving joints above the model's root after the latent code.
        match values.checked_sub(GLOBAL_DIMS + dims) {
            Some(extra) if extra == 0 || extra == file.layout.dims() => {
                let curves = curves(file)?;
                let windows = curves
                    .windows()
                    .iter()
                    .map(|w| LatentRows::new(w, &model, dims))
                    .collect();
                Ok(Windows {
                    curves,
                    layout: file.layout.clone(),
                    latent: Some(Latent {
                        model,
                        dims,
                        windows,
                    }),
                })
            }
            _ => Err(SamplerError::LatentDims {
                file: values,
                model: GLOBAL_DIMS + dims,
            }),
        }
    }

    /// Writes the pose at file time `t` (clamped to the curves) into `scratch`.
    pub(crate) fn sample(&self, t: f64, scratch: &mut Scratch) {
        let joints = self.layout.skeleton.len();
        scratch.rotations.resize(joints, DQuat::IDENTITY);
        scratch.translations.resize(joints, DVec3::ZERO);
        #[cfg(feature = "model")]
        if let Some(latent) = &self.latent {
            // The window's row weights at `t` give both the decoder's input and the values
            // outside the code.
            let t = self.curves.domain().clamp(t);
            let index = self.curves.window_index(t);
            let (window, rows) = (&self.curves.windows()[index], &latent.windows[index]);
            let n = window.row_count();
            let mut weights = [0.0; MAX_ROWS];
            window.weights_at(t, &mut weights[..n]);
            let rest = rows.rest.len() / n;
            scratch.features.clear();
            scratch.features.resize(rest, 0.0);
            for (w, row) in weights[..n].iter().zip(rows.rest.chunks_exact(rest)) {
                for (f, r) in scratch.features.iter_mut().zip(row) {
                    *f += w * r;
                }
            }
            scratch.weights.clear();
            scratch
                .weights
                .extend(weights[..n].iter().map(|&w| w as f32));
            latent.model.decode_rows_into(
                &rows.decoder,
                &scratch.weights,
                &mut scratch.decode,
                &mut scratch.body,
            );
            scratch.body64.clear();
            scratch
                .body64
                .extend(scratch.body.iter().map(|&v| f64::from(v)));
            let (global, above) = scratch.features.split_at(GLOBAL_DIMS);
            self.compose(
                latent,
                global,
                above,
                &scratch.body64,
                &mut scratch.rotations,
                &mut scratch.translations,
            );
            return;
        }
        scratch.features.resize(self.curves.dims(), 0.0);
        self.curves.sample_clamped(t, &mut scratch.features);
        self.layout.decode_pose_into(
            &scratch.features,
            &mut scratch.rotations,
            &mut scratch.translations,
        );
    }

    /// The poses at the times of `timeline`, frame-major (latent codes decoded as one batch).
    pub(crate) fn poses(&self, timeline: &Timeline) -> Poses {
        let (frames, joints, dims) = (
            timeline.len(),
            self.layout.skeleton.len(),
            self.curves.dims(),
        );
        let mut rotations = vec![DQuat::IDENTITY; frames * joints];
        let mut translations = vec![DVec3::ZERO; frames * joints];
        let mut features = vec![0.0; frames * dims];
        for f in 0..frames {
            self.curves
                .sample_clamped(timeline.time(f), &mut features[f * dims..(f + 1) * dims]);
        }
        let row = |f: usize| &features[f * dims..(f + 1) * dims];
        let pose = |f: usize| f * joints..(f + 1) * joints;
        #[cfg(feature = "model")]
        if let Some(latent) = &self.latent {
            let codes: Vec<f32> = (0..frames)
                .flat_map(|f| &row(f)[GLOBAL_DIMS..GLOBAL_DIMS + latent.dims])
                .map(|&v| v as f32)
                .collect();
            let body: Vec<f64> = latent
                .model
                .decode(&codes, frames)
                .into_iter()
                .map(f64::from)
                .collect();
            let d = latent.model.layout.body_dims();
            for f in 0..frames {
                let (global, rest) = row(f).split_at(GLOBAL_DIMS);
                self.compose(
                    latent,
                    global,
                    &rest[latent.dims..],
                    &body[f * d..(f + 1) * d],
                    &mut rotations[pose(f)],
                    &mut translations[pose(f)],
                );
            }
            return (rotations, translations);
        }
        for f in 0..frames {
            self.layout.decode_pose_into(
                row(f),
                &mut rotations[pose(f)],
                &mut translations[pose(f)],
            );
        }
        (rotations, translations)
    }

    /// The pose of a latent file's values at one time: its `global` part, the `body` the
    /// decoder made of its code, and the joints `above` the model's root (empty if the file
    /// has none).
    #[cfg(feature = "model")]
    fn compose(
        &self,
        latent: &Latent,
        global: &[f64],
        above: &[f64],
        body: &[f64],
        rotations: &mut [DQuat],
        translations: &mut [DVec3],
    ) {
        let scale = self.layout.scale;
        let global = [
            global[0] * scale,
            global[1] * scale,
            global[2] * scale,
            global[3],
        ];
        latent.model.layout.compose_pose(
            &global,
            body,
            &self.layout.skeleton,
            rotations,
            translations,
        );
        if !above.is_empty() {
            self.layout
                .decode_features_into(above, rotations, translations);
        }
    }
}

#[cfg(all(test, feature = "encode", feature = "bvh"))]
mod tests {
    use crate::clip::Clip;
    use crate::encode::windows::{self, Encoded};
    use crate::encode::WindowsSpec;
    use crate::formats::bvh;
    use crate::formats::mcurve;
    use crate::formats::windows::Space;
    use crate::model::{self, PoseModel};
    use crate::rotation::rotation_angle_deg;
    use crate::sample::{LocalPose, Sampler, SamplerError};
    use crate::{fk, units};

    /// The bundled Bandai clip: the skeleton the embedded model was trained on.
    fn bandai() -> Clip {
        let path = motionenc_testdata::workspace_root()
            .join("examples/data/bandai-raise-up-both-hands_active_033.bvh");
        bvh::read(&path).unwrap()
    }

    /// Sampling one pose at a time (f32 out, the decoder one row at a time) gives the poses of
    /// the whole-clip decode (f64, one batch) that the encoder measured: the same maximum
    /// joint error as its report, and every joint within `degrees` and `cm` of that decode.
    fn assert_samples_match_the_report(encoded: &Encoded, clip: &Clip, degrees: f64, cm: f64) {
        let sampler = Sampler::from_bytes(&encoded.bytes).unwrap();
        let timeline = clip.timeline();
        let decoded = sampler.clip(timeline).unwrap();
        let cm_per_unit = units::cm_per_unit(clip.skeleton());
        let world = |c: &Clip| fk::clip_world_positions(c);
        let (_, max) = fk::position_error(&world(clip), &world(&decoded));
        let reported = encoded.report.max_joint_error_cm;
        assert!((max * cm_per_unit - reported).abs() < 1e-9 * reported.max(1.0));
        let mut pose = LocalPose::new(clip.skeleton().len());
        let (mut worst_deg, mut worst_cm) = (0.0f64, 0.0f64);
        for f in 0..clip.frames() {
            sampler.sample_into(timeline.time(f) - timeline.time(0), &mut pose);
            for j in 0..clip.skeleton().len() {
                let q = pose.rotations[j].as_dquat();
                worst_deg = worst_deg.max(rotation_angle_deg(q, decoded.rotations(f)[j]));
                let p = pose.translations[j].as_dvec3();
                worst_cm = worst_cm.max(p.distance(decoded.translations(f)[j]) * cm_per_unit);
            }
        }
        assert!(worst_deg < degrees, "{worst_deg} degrees");
        assert!(worst_cm < cm, "{worst_cm} cm");
    }

    #[test]
    fn joint_windows_sample_as_the_encoder_measured() {
        let clip = bandai();
        let encoded = windows::encode(&clip, &WindowsSpec::default()).unwrap();
        assert!(encoded.report.max_joint_error_cm > 0.01);
        // f32 rounding only.
        assert_samples_match_the_report(&encoded, &clip, 1e-3, 1e-4);
    }

    #[test]
    fn latent_windows_sample_through_the_decoder_one_pose_at_a_time() {
        let clip = bandai();
        let embedded = PoseModel::embedded().unwrap();
        let encoded = windows::encode(
            &clip,
            &WindowsSpec {
                model: Some(embedded),
                ..WindowsSpec::default()
            },
        )
        .unwrap();
        assert!(matches!(encoded.file.space, Space::Latent { .. }));
        // One row against a batch: the products sum in another order.
        assert_samples_match_the_report(&encoded, &clip, 0.05, 0.01);

        let given = Sampler::with_model(embedded)
            .from_bytes(&encoded.bytes)
            .unwrap();
        let mut a = LocalPose::new(clip.skeleton().len());
        let mut b = a.clone();
        given.sample_into(0.4, &mut a);
        Sampler::from_bytes(&encoded.bytes)
            .unwrap()
            .sample_into(0.4, &mut b);
        assert_eq!(a.rotations, b.rotations);

        // A file of another model: refused by the embedded one, given or not.
        let mut foreign = encoded.file.clone();
        let Space::Latent { dims, .. } = foreign.space else {
            panic!("latent windows");
        };
        foreign.space = Space::Latent {
            model: "another model".into(),
            dims,
        };
        let foreign = mcurve::to_bytes(&foreign).unwrap();
        assert!(matches!(
            Sampler::with_model(embedded).from_bytes(&foreign),
            Err(SamplerError::WrongModel { file, given }) if file == "another model" && given == model::embedded_id()
        ));
        assert!(matches!(
            Sampler::from_bytes(&foreign),
            Err(SamplerError::Latent { model }) if model == "another model"
        ));
    }
}
