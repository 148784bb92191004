//! The protocol of the paper's Table 1 on any clips of the model's skeleton: which windows are
//! scored, which rows each table has, and how they are made (`motionenc eval` prints it).
//!
//! Each clip is cut into disjoint windows:
//! - reconstruction, windows of [`Protocol::window`] frames: the true latent trajectory (the
//!   VAE's codes of every frame) is fitted with a Bezier (4 control points), sine-3 and sine-6
//!   curve at the frames' times, sampled back and decoded; the VAE row decodes the codes
//!   themselves;
//! - point-to-point generation, for each gap G of [`Protocol::gaps`], spans of G + 1 frames
//!   from key to key, with a frame beside each key (which the generators and the Hermite use
//!   for the keys' velocities): latent LERP, the Bezier, sine-3 and sine-6 generators (their
//!   mean curves), joint-space SLERP and the joint-space Hermite, each exactly as
//!   [`crate::model::inbetween`] makes it, and the method `motionenc inbetween` picks by
//!   default ([`Method::choose`], given the whole clip but the frames between
//!   the keys: it rehearses on the clip's other frames). Neighbouring spans share a key, as a
//!   chain of in-betweens would.
//!
//! The scores are [`Scores`], with the true global part everywhere. A clip shorter than a
//! table's windows is listed as skipped for that table.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

use super::Scores;
use crate::clip::Clip;
use crate::curve::{Curve, Encoding};
use crate::fit::{fit_piecewise, Ends, FitError};
use crate::model::{inbetween, InbetweenError, Method, ModelError, PoseModel};

/// The take number a file stem ends in (`walk_010` -> 10).
fn take_number(path: &Path) -> Option<u32> {
    let stem = path.file_stem()?.to_str()?;
    let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    stem[stem.len() - digits..].parse().ok()
}

/// The generation row of the method `motionenc inbetween` picks by default, after
/// [`Method::ALL`]'s rows.
const DEFAULT_ROW: &str = "default";

/// [`Protocol::MIN_GAP`].
pub(crate) const MIN_GAP: usize = 2;

/// The reconstruction rows, in order: the VAE alone, then each curve through its codes.
const RECONSTRUCTION: [(&str, Option<Encoding>); 4] = [
    ("vae", None),
    ("bezier4", Some(Encoding::Bezier { control_points: 4 })),
    (
        "sine3",
        Some(Encoding::Sine {
            curves: 3,
            local_curves: 0,
        }),
    ),
    (
        "sine6",
        Some(Encoding::Sine {
            curves: 6,
            local_curves: 0,
        }),
    ),
];

/// What the numbers of a [`Row`] are measured in.
const UNITS: [(&str, &str); 4] = [
    (
        "joint_angle_mse_per_sequence",
        "rad^2: squared geodesic angle of every body joint's local rotation, summed over a window's frames and joints, mean over windows",
    ),
    (
        "mpjpe_cm",
        "cm: mean over frames and joints of the world-position distance",
    ),
    (
        "max_joint_error_cm",
        "cm: largest world-position distance of any joint in any frame",
    ),
    ("rotation_error_deg", "degrees: mean geodesic angle over frames and body joints"),
];

/// Why clips cannot be scored.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EvalError {
    #[error("windows of {0} frames: need at least 2")]
    BadWindow(usize),
    #[error("a gap of {0} frames: need at least {MIN_GAP} frames between the keys")]
    BadGap(usize),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("fitting the latent codes: {0}")]
    Fit(#[from] FitError),
    #[error(transparent)]
    Inbetween(#[from] InbetweenError),
    /// A clip could not be read or scored (`source` says why).
    #[error("{name}")]
    Clip {
        name: String,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A path given is neither a file nor a folder.
    #[error("{}: no such file or folder", .0.display())]
    NotFound(PathBuf),
    #[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
    #[error(transparent)]
    Read(#[from] crate::formats::ReadError),
    /// The folders given hold `clips` clips, none of them a validation take.
    #[error(
        "none of the {0} clips in the folders given is a validation take (take number divisible \
         by 10); every clip can be scored instead"
    )]
    NoValidationTakes(usize),
    /// No clip is as long as any table's windows (`longest`: the longest windows).
    #[error(
        "every clip is shorter than its windows ({clips} clips; reconstruction needs {window} \
         frames, a gap G needs G + 3 (a frame beside each key), up to {longest})"
    )]
    TooShort {
        clips: usize,
        window: usize,
        longest: usize,
    },
}

/// Which windows are scored.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Protocol {
    /// Frames per reconstruction window.
    pub window: usize,
    /// Frames from the first key pose to the last, one generation table each.
    pub gaps: Vec<usize>,
}

impl Protocol {
    /// The fewest frames from key to key: a gap needs a frame between its keys to generate.
    pub const MIN_GAP: usize = MIN_GAP;

    /// Whether the clip at `path` is a validation take: one whose file stem ends in a take
    /// number divisible by 10 (`dataset-2_walk_normal_010`). Training holds these out, and
    /// they are what `eval` scores by default.
    #[must_use]
    pub fn is_validation(path: &Path) -> bool {
        take_number(path).is_some_and(|n| n % 10 == 0)
    }

    #[cfg(any(feature = "bvh", feature = "npz", feature = "gltf", feature = "fbx"))]
    /// The clips to score, sorted: every file of `data` named, and each folder's validation
    /// takes (every clip of it with `all`).
    pub fn clips_to_score(data: &[PathBuf], all: bool) -> Result<Vec<PathBuf>, EvalError> {
        let (mut files, mut in_folders) = (Vec::new(), 0);
        for path in data {
            if !path.is_dir() {
                if !path.is_file() {
                    return Err(EvalError::NotFound(path.clone()));
                }
                files.push(path.clone());
                continue;
            }
            let clips = crate::formats::clip_files(std::slice::from_ref(path))?;
            in_folders += clips.len();
            files.extend(
                clips
                    .into_iter()
                    .filter(|p| all || Protocol::is_validation(p)),
            );
        }
        if files.is_empty() && in_folders > 0 {
            return Err(EvalError::NoValidationTakes(in_folders));
        }
        files.sort();
        Ok(files)
    }

    /// Reconstruction windows of `window` frames (by default the model's generator window)
    /// and a generation table per gap.
    pub fn new(
        model: &PoseModel,
        window: Option<usize>,
        gaps: Vec<usize>,
    ) -> Result<Protocol, EvalError> {
        let window = window.unwrap_or(model.info.window);
        if window < 2 {
            return Err(EvalError::BadWindow(window));
        }
        if let Some(&g) = gaps.iter().find(|&&g| g < MIN_GAP) {
            return Err(EvalError::BadGap(g));
        }
        Ok(Protocol { window, gaps })
    }

    /// The tables of the clips at `paths`, each read by `read` and scored on its own, in
    /// parallel (no two clips need be held at once).
    pub fn evaluate<E>(
        &self,
        model: &PoseModel,
        paths: &[PathBuf],
        read: impl Fn(&Path) -> Result<Clip, E> + Sync,
    ) -> Result<Table1, EvalError>
    where
        E: Into<Box<dyn std::error::Error + Send + Sync>>,
    {
        let per_clip = paths
            .par_iter()
            .map(|path| {
                let name = path.display().to_string();
                let tally = match read(path) {
                    Ok(clip) => Tally::of_clip(model, self, &clip, &name).map_err(Into::into),
                    Err(e) => Err(e.into()),
                };
                tally.map_err(|source| EvalError::Clip { name, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut tally = Tally::new(self);
        for t in per_clip {
            tally.merge(t);
        }
        tally.tables(model, self, paths.len())
    }

    /// The longest windows of any table.
    fn longest(&self) -> usize {
        self.gaps
            .iter()
            .map(|g| g + 3)
            .chain([self.window])
            .max()
            .unwrap_or(self.window)
    }
}

/// Running scores of one clip or of many: the reconstruction rows, then per gap the
/// generation rows (in [`Method::ALL`]'s order, then the default's), with the clips too short
/// for each table and how often the default picked each method.
#[derive(Clone, Debug, Default)]
pub(crate) struct Tally {
    recon: Vec<Scores>,
    recon_skipped: Vec<String>,
    generation: Vec<Vec<Scores>>,
    generation_skipped: Vec<Vec<String>>,
    picked: Vec<BTreeMap<&'static str, usize>>,
}

impl Tally {
    /// Nothing scored yet.
    #[must_use]
    pub(crate) fn new(protocol: &Protocol) -> Tally {
        let gaps = protocol.gaps.len();
        Tally {
            recon: vec![Scores::default(); RECONSTRUCTION.len()],
            recon_skipped: Vec::new(),
            generation: vec![vec![Scores::default(); Method::ALL.len() + 1]; gaps],
            generation_skipped: vec![Vec::new(); gaps],
            picked: vec![BTreeMap::new(); gaps],
        }
    }

    /// The scores of one clip, called `name` where it is listed as skipped.
    pub(crate) fn of_clip(
        model: &PoseModel,
        protocol: &Protocol,
        clip: &Clip,
        name: &str,
    ) -> Result<Tally, EvalError> {
        model.check_skeleton(clip.skeleton())?;
        let mut tally = Tally::new(protocol);
        let window = protocol.window;
        if clip.frames() < window {
            tally.recon_skipped.push(name.to_string());
        }
        for w in windows(clip, window, window) {
            merge_rows(&mut tally.recon, &reconstruction(model, &w)?);
        }
        for (g, &gap) in protocol.gaps.iter().enumerate() {
            if clip.frames() < gap + 3 {
                tally.generation_skipped[g].push(name.to_string());
            }
            for start in starts(clip, gap + 3, gap) {
                let w = clip.slice(start..start + gap + 3);
                let mut rows = generation(model, &w)?;
                // The default's in-between is its method's, already scored in `rows`.
                let picked = Method::choose(model, clip, start + 1, start + 1 + gap, None)?.method;
                let k = Method::ALL
                    .iter()
                    .position(|&m| m == picked)
                    .expect("a method");
                rows.push(rows[k].clone());
                merge_rows(&mut tally.generation[g], &rows);
                *tally.picked[g].entry(method_name(picked)).or_default() += 1;
            }
        }
        Ok(tally)
    }

    /// Adds the scores of other clips into these.
    pub(crate) fn merge(&mut self, other: Tally) {
        merge_rows(&mut self.recon, &other.recon);
        self.recon_skipped.extend(other.recon_skipped);
        for (a, b) in self.generation.iter_mut().zip(&other.generation) {
            merge_rows(a, b);
        }
        for (a, b) in self
            .generation_skipped
            .iter_mut()
            .zip(other.generation_skipped)
        {
            a.extend(b);
        }
        for (a, b) in self.picked.iter_mut().zip(other.picked) {
            for (method, n) in b {
                *a.entry(method).or_default() += n;
            }
        }
    }

    /// The tables of `clips` clips, errors in centimetres by the model's skeleton; an error
    /// when no window of any table was scored.
    pub(crate) fn tables(
        &self,
        model: &PoseModel,
        protocol: &Protocol,
        clips: usize,
    ) -> Result<Table1, EvalError> {
        let scored = self.recon[0].sequences()
            + self
                .generation
                .iter()
                .map(|g| g[0].sequences())
                .sum::<usize>();
        if scored == 0 {
            return Err(EvalError::TooShort {
                clips,
                window: protocol.window,
                longest: protocol.longest(),
            });
        }
        let cm = crate::units::cm_per_unit(&model.layout.skeleton);
        let table = |gap: Option<usize>, frames, rows: Vec<Row>, skipped: &[String]| Table {
            gap,
            frames_per_sequence: frames,
            sequences: rows.first().map_or(0, |r| r.sequences),
            skipped_clips: skipped.to_vec(),
            rows,
            default_picked: BTreeMap::new(),
        };
        let recon = RECONSTRUCTION
            .iter()
            .zip(&self.recon)
            .map(|((name, _), s)| Row::new(name, s, cm))
            .collect();
        // A generator the model has none of has no row: it is named in `not_trained`.
        let trained = |m: &Method| m.generator().is_none_or(|k| model.generator(k).is_some());
        let not_trained = Method::ALL
            .iter()
            .filter(|m| !trained(m))
            .map(|m| method_name(*m))
            .collect();
        let generation = protocol
            .gaps
            .iter()
            .zip(&self.generation)
            .zip(&self.generation_skipped)
            .zip(&self.picked)
            .map(|(((&gap, rows), skipped), picked)| {
                let mut named: Vec<Row> = Method::ALL
                    .iter()
                    .zip(rows)
                    .filter(|(m, _)| trained(m))
                    .map(|(m, s)| Row::new(method_name(*m), s, cm))
                    .collect();
                named.push(Row::new(DEFAULT_ROW, &rows[Method::ALL.len()], cm));
                let mut t = table(Some(gap), gap + 1, named, skipped);
                t.default_picked = picked.clone();
                t
            })
            .collect();
        Ok(Table1 {
            clips,
            units: UNITS.iter().copied().collect(),
            reconstruction: table(None, protocol.window, recon, &self.recon_skipped),
            generation,
            not_trained,
        })
    }
}

/// The tables: reconstruction, then generation at each gap.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Table1 {
    /// Clips given (those too short for a table are in its `skipped_clips`).
    pub clips: usize,
    /// What each number of a row is measured in, by its name.
    pub units: std::collections::BTreeMap<&'static str, &'static str>,
    pub reconstruction: Table,
    pub generation: Vec<Table>,
    /// The generators the model was trained without (their rows are left out of the
    /// generation tables rather than scored as nothing).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub not_trained: Vec<&'static str>,
}

/// One table: its windows and a row per method.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Table {
    /// Generation: frames from key to key.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<usize>,
    pub frames_per_sequence: usize,
    /// Windows scored.
    pub sequences: usize,
    pub skipped_clips: Vec<String>,
    pub rows: Vec<Row>,
    /// Generation: how many of the windows the default row's method picked, by method.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub default_picked: BTreeMap<&'static str, usize>,
}

/// One method's scores, `None` where it scored nothing (no window of the table's length).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    pub method: &'static str,
    /// Windows scored.
    #[serde(skip)]
    pub sequences: usize,
    pub joint_angle_mse_per_sequence: Option<f64>,
    pub mpjpe_cm: Option<f64>,
    pub max_joint_error_cm: Option<f64>,
    pub rotation_error_deg: Option<f64>,
}

impl Row {
    fn new(method: &'static str, s: &Scores, cm: f64) -> Row {
        let some = s.sequences() > 0;
        Row {
            method,
            sequences: s.sequences(),
            joint_angle_mse_per_sequence: some.then(|| s.angle_mse_per_sequence()),
            mpjpe_cm: some.then(|| s.mean_position_error() * cm),
            max_joint_error_cm: some.then(|| s.max_position_error() * cm),
            rotation_error_deg: some.then(|| s.mean_rotation_error_deg()),
        }
    }
}

/// The row name of a generation method (the generators under their curve family's name).
fn method_name(method: Method) -> &'static str {
    method.generator().map_or(method.name(), |k| k.name())
}

fn merge_rows(into: &mut [Scores], from: &[Scores]) {
    into.iter_mut().zip(from).for_each(|(a, b)| a.merge(b));
}

/// The first frames of windows of `len` frames of a clip, one every `step` frames.
fn starts(clip: &Clip, len: usize, step: usize) -> impl Iterator<Item = usize> {
    let frames = clip.frames();
    (0..)
        .map(move |k| k * step)
        .take_while(move |start| start + len <= frames)
}

/// Windows of `len` frames of a clip starting every `step` frames.
fn windows(clip: &Clip, len: usize, step: usize) -> impl Iterator<Item = Clip> + '_ {
    starts(clip, len, step).map(move |start| clip.slice(start..start + len))
}

/// Reconstruction scores of one window, a row per entry of [`RECONSTRUCTION`].
fn reconstruction(model: &PoseModel, window: &Clip) -> Result<Vec<Scores>, EvalError> {
    let layout = &model.layout;
    let (l, n) = (model.info.latent, window.frames());
    let (_, body) = layout.split_clip(window);
    let body32: Vec<f32> = body.iter().map(|&v| v as f32).collect();
    let z = model.encode(&body32, n);
    let times = window.timeline().times();
    let mut rows = Vec::new();
    for (_, encoding) in RECONSTRUCTION {
        let path = match encoding {
            None => z.clone(),
            Some(e) => fit_and_sample(e, &times, &z, l)?,
        };
        let decoded: Vec<f64> = model.decode(&path, n).into_iter().map(f64::from).collect();
        let mut s = Scores::default();
        s.add_window(layout, window, &decoded);
        rows.push(s);
    }
    Ok(rows)
}

/// Generation scores of one window between its second and its last but one frame, a row
/// per method: the frames beside the keys are there for the methods that use the keys'
/// velocities, and only the frames from key to key are scored.
fn generation(model: &PoseModel, context: &Clip) -> Result<Vec<Scores>, EvalError> {
    let (from, to) = (1, context.frames() - 2);
    let window = context.slice(from..to + 1);
    let mut rows = Vec::new();
    for method in Method::ALL {
        let mut s = Scores::default();
        // A model without this generator leaves its row empty.
        if method
            .generator()
            .is_none_or(|k| model.generator(k).is_some())
        {
            let made = inbetween(
                model,
                context,
                from,
                to,
                method,
                window.timeline().clone(),
                None,
            )?;
            let (_, body) = model.layout.split_clip(&made);
            s.add_window(&model.layout, &window, &body);
        }
        rows.push(s);
    }
    Ok(rows)
}

/// Fits `z` (`frames x l`, frame-major) at the frames' `times` with one window of `encoding`
/// (the same fitters `encode` uses, through the window's end codes) and samples the fit back
/// at the same times.
fn fit_and_sample(
    encoding: Encoding,
    times: &[f64],
    z: &[f32],
    l: usize,
) -> Result<Vec<f32>, FitError> {
    let n = times.len();
    let z64: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
    let curve = fit_piecewise(encoding, times, &z64, l, n, Ends::Pinned)?;
    let mut out = Vec::with_capacity(n * l);
    let mut row = vec![0.0; l];
    for &t in times {
        curve.sample_clamped(t, &mut row);
        out.extend(row.iter().map(|&v| v as f32));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn take_numbers_split_every_tenth_take() {
        let p = Path::new("x/dataset-2_walk_normal_010.bvh");
        assert_eq!(take_number(p), Some(10));
        assert!(Protocol::is_validation(p));
        assert!(!Protocol::is_validation(Path::new(
            "dataset-2_walk_normal_011.bvh"
        )));
        assert!(!Protocol::is_validation(Path::new("clip.bvh")));
        assert_eq!(take_number(Path::new("take7.bvh")), Some(7));
    }

    #[test]
    #[cfg(feature = "bvh")]
    fn the_clips_scored_are_the_files_named_and_the_folders_validation_takes() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["a_010.bvh", "b_002.bvh", "c_020.bvh"] {
            std::fs::write(dir.path().join(name), "").unwrap();
        }
        let named = dir.path().join("b_002.bvh");
        let data = [dir.path().to_path_buf(), named.clone()];
        let names = |all| -> Vec<String> {
            let files = Protocol::clips_to_score(&data, all).unwrap();
            let name = |p: &PathBuf| p.file_name().unwrap().to_string_lossy().into_owned();
            files.iter().map(name).collect()
        };
        assert_eq!(names(false), ["a_010.bvh", "b_002.bvh", "c_020.bvh"]);
        assert_eq!(names(true).len(), 4);
        let only_training = [named.clone()];
        assert_eq!(
            Protocol::clips_to_score(&only_training, false).unwrap(),
            [named]
        );
        std::fs::remove_file(dir.path().join("a_010.bvh")).unwrap();
        std::fs::remove_file(dir.path().join("c_020.bvh")).unwrap();
        let folder = [dir.path().to_path_buf()];
        let err = Protocol::clips_to_score(&folder, false).unwrap_err();
        assert!(matches!(err, EvalError::NoValidationTakes(1)), "{err}");
        let missing = [dir.path().join("nothing.bvh")];
        let err = Protocol::clips_to_score(&missing, false).unwrap_err();
        assert!(err
            .to_string()
            .ends_with("nothing.bvh: no such file or folder"));
    }

    #[test]
    fn fits_reproduce_curves_of_their_own_family() {
        let n = 30;
        let times: Vec<f64> = (0..n).map(|i| i as f64 / 30.0).collect();
        let s: Vec<f64> = times.iter().map(|t| t / times[n - 1]).collect();
        // A sine curve is fitted (nearly) exactly by sine-3.
        let z: Vec<f32> = s
            .iter()
            .map(|u| (0.3 + 0.7 * (std::f64::consts::PI * 2.0 * u + 0.4).sin()) as f32)
            .collect();
        let enc = Encoding::Sine {
            curves: 3,
            local_curves: 0,
        };
        let fit = fit_and_sample(enc, &times, &z, 1).unwrap();
        for (a, b) in fit.iter().zip(&z) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        // A cubic is a degree-5 Bezier: fitted exactly, ends kept.
        let z: Vec<f32> = s.iter().map(|u| (u * u * u - 0.5 * u) as f32).collect();
        let fit = fit_and_sample(Encoding::Bezier { control_points: 4 }, &times, &z, 1).unwrap();
        for (a, b) in fit.iter().zip(&z) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn bad_windows_and_gaps_are_refused() {
        let model = PoseModel::embedded().unwrap();
        let p = Protocol::new(model, None, vec![10, 30, 60]).unwrap();
        assert_eq!(p.window, model.info.window);
        assert!(matches!(
            Protocol::new(model, Some(1), vec![10]),
            Err(EvalError::BadWindow(1))
        ));
        assert!(matches!(
            Protocol::new(model, None, vec![10, 1]),
            Err(EvalError::BadGap(1))
        ));
    }

    /// On a 54-frame Bandai clip with the defaults: one reconstruction window, generation at
    /// gaps 10 and 30, the clip listed as too short for gap 60, every row of the embedded
    /// model and the default's filled where there were windows.
    #[cfg(feature = "bvh")]
    #[test]
    fn a_short_clip_fills_the_tables_it_is_long_enough_for() {
        let model = PoseModel::embedded().unwrap();
        let path = motionenc_testdata::workspace_root()
            .join("examples/data/bandai-raise-up-both-hands_active_033.bvh");
        let clip = crate::formats::bvh::read(&path).unwrap();
        let p = Protocol::new(model, None, vec![10, 30, 60]).unwrap();
        let mut all = Tally::new(&p);
        all.merge(Tally::of_clip(model, &p, &clip, "clip").unwrap());
        let t = all.tables(model, &p, 1).unwrap();
        // `evaluate` reads and scores each clip the same way, and names a clip it cannot read.
        let read = |p: &Path| crate::formats::bvh::read(p);
        let mut by_path = t.clone();
        by_path.generation[2].skipped_clips = vec![path.display().to_string()];
        let evaluated = p.evaluate(model, std::slice::from_ref(&path), read);
        assert_eq!(evaluated.unwrap(), by_path);
        let missing = PathBuf::from("no/such.bvh");
        let err = p.evaluate(model, &[missing], read).unwrap_err();
        assert!(
            matches!(&err, EvalError::Clip { name, .. } if name == "no/such.bvh"),
            "{err}"
        );
        assert_eq!(t.reconstruction.sequences, 1);
        assert_eq!(t.reconstruction.rows.len(), 4);
        let sequences: Vec<usize> = t.generation.iter().map(|g| g.sequences).collect();
        assert_eq!(sequences, [5, 1, 0]);
        assert_eq!(t.generation[2].skipped_clips, ["clip"]);
        assert!(t.generation[0].rows.iter().all(|r| r.mpjpe_cm.is_some()));
        assert!(t.generation[2].rows.iter().all(|r| r.mpjpe_cm.is_none()));
        assert!(t.not_trained.is_empty());
        // The default's row comes last, and says what it picked for every window.
        for (g, n) in t.generation.iter().zip([5, 1, 0]) {
            assert_eq!(g.rows.last().map(|r| r.method), Some(DEFAULT_ROW));
            assert_eq!(g.default_picked.values().sum::<usize>(), n);
        }
        // A model without the sine generators has no rows for them, and names them.
        let mut fewer = model.clone();
        fewer
            .generators
            .retain(|(k, _)| *k == crate::model::GeneratorKind::Bezier4);
        let mut tally = Tally::new(&p);
        tally.merge(Tally::of_clip(&fewer, &p, &clip, "clip").unwrap());
        let t = tally.tables(&fewer, &p, 1).unwrap();
        assert_eq!(t.not_trained, ["sine3", "sine6"]);
        let rows: Vec<&str> = t.generation[0].rows.iter().map(|r| r.method).collect();
        assert!(
            !rows.contains(&"sine3") && rows.contains(&"bezier4"),
            "{rows:?}"
        );
        assert!(t.generation[0].rows.iter().all(|r| r.mpjpe_cm.is_some()));
        let long = Protocol::new(model, Some(100), vec![60]).unwrap();
        let none = Tally::of_clip(model, &long, &clip, "clip").unwrap();
        assert!(matches!(
            none.tables(model, &long, 1),
            Err(EvalError::TooShort { longest: 100, .. })
        ));
    }
}
