//! `motionenc info FILE.mcurve [--json]`: what a curve file holds (its windows, or how its
//! tracks are stored; size, compression ratio, the clip it decodes to), as text or one JSON
//! object.

use std::path::Path;

use motionenc_core::Mcurve;
use motionenc_core::{Skeleton, Timeline};
use motionenc_core::{Space, TimeInversion, TrackFile, TrackKind, WindowFile};
use serde::Serialize;

use crate::print::print_stdout;

/// The JSON description of a curve file: the fields of every file, then those of its kind
/// (`windows` for the paper's fixed-shape windows, `tracks` for error-bounded tracks).
#[derive(Serialize)]
struct CurveInfo {
    file: String,
    file_size: u64,
    format_version: u32,
    /// Bytes of the file that hold the skeleton (names, parents, offsets, channels).
    skeleton_bytes: usize,
    /// `joint`, or `latent:<model>`.
    space: String,
    /// The windows' curve (`bezier-4`, `sine-6`, ...), or `bounded` for tracks.
    encoding: String,
    frames: usize,
    duration_s: f64,
    fps: Option<f64>,
    joints: usize,
    channels: usize,
    /// Size of the encoded frames as float32 channels: `4 * channels * frames`.
    raw_bytes: usize,
    /// `raw_bytes / file_size`.
    ratio: f64,
    #[serde(flatten)]
    body: Body,
}

/// What only one kind of file has: a windows file's fields beside the others (as they
/// always were), a track file's under `tracks`.
#[derive(Serialize)]
#[serde(untagged)]
enum Body {
    Windows {
        precision: &'static str,
        window_frames: u32,
        windows: usize,
        /// Values per curve sample.
        dims: usize,
        /// `exact` or `lookup:<samples>` (Bezier sampling).
        inversion: String,
    },
    Tracks {
        tracks: Tracks,
    },
}

/// How a track file's joints are stored, rotations and translations apart.
#[derive(Serialize)]
struct Tracks {
    rotations: Kinds,
    translations: Kinds,
    /// Quantised values of all animated tracks' control points.
    control_values: usize,
}

/// How many tracks keep the rest pose, hold one value, or follow a curve.
#[derive(Default, Serialize)]
struct Kinds {
    rest: usize,
    constant: usize,
    animated: usize,
}

impl Kinds {
    fn count(&mut self, kind: TrackKind) {
        match kind {
            TrackKind::Rest => self.rest += 1,
            TrackKind::Constant => self.constant += 1,
            TrackKind::Animated { .. } => self.animated += 1,
        }
    }
}

pub fn run(path: &Path, json: bool) -> anyhow::Result<()> {
    let file = Mcurve::read(path)?;
    let file_size = std::fs::metadata(path)?.len();
    let mut info = match &file {
        Mcurve::Windows(windows) => describe(windows, path, file_size),
        Mcurve::Tracks(tracks) => describe_tracks(tracks, path, file_size),
    };
    // The version the file was written in (it read, so its header is whole).
    let mut header = [0u8; 12];
    std::io::Read::read_exact(&mut std::fs::File::open(path)?, &mut header)?;
    info.format_version = u32::from_le_bytes([header[8], header[9], header[10], header[11]]);
    info.skeleton_bytes = file.skeleton_bytes();
    let text = if json {
        serde_json::to_string(&info)? + "\n"
    } else {
        text(&info)
    };
    print_stdout(&text)
}

fn describe(file: &WindowFile, path: &Path, file_size: u64) -> CurveInfo {
    let body = Body::Windows {
        precision: file.precision().name(),
        window_frames: file.window_frames,
        windows: file.windows.len(),
        dims: file.dims(),
        inversion: match file.inversion {
            TimeInversion::Exact => "exact".into(),
            TimeInversion::Lookup { samples } => format!("lookup:{samples}"),
        },
    };
    let space = match &file.space {
        Space::Joint => "joint".into(),
        Space::Latent { model, .. } => format!("latent:{model}"),
    };
    let encoding = file.encoding.label();
    common(
        file.skeleton(),
        &file.timeline,
        path,
        file_size,
        space,
        encoding,
        body,
    )
}

fn describe_tracks(file: &TrackFile, path: &Path, file_size: u64) -> CurveInfo {
    let mut tracks = Tracks {
        rotations: Kinds::default(),
        translations: Kinds::default(),
        control_values: 0,
    };
    for [r, t] in file.track_kinds() {
        tracks.rotations.count(r);
        tracks.translations.count(t);
        for kind in [r, t] {
            if let TrackKind::Animated { control_values } = kind {
                tracks.control_values += control_values;
            }
        }
    }
    let body = Body::Tracks { tracks };
    let (skeleton, timeline) = (file.skeleton(), file.timeline());
    common(
        skeleton,
        timeline,
        path,
        file_size,
        "joint".into(),
        "bounded".into(),
        body,
    )
}

/// The fields of every curve file.
fn common(
    skeleton: &Skeleton,
    timeline: &Timeline,
    path: &Path,
    file_size: u64,
    space: String,
    encoding: String,
    body: Body,
) -> CurveInfo {
    let raw_bytes = 4 * skeleton.channel_count() * timeline.len();
    CurveInfo {
        file: path.display().to_string(),
        file_size,
        format_version: Mcurve::FORMAT_VERSION,
        skeleton_bytes: 0,
        space,
        encoding,
        frames: timeline.len(),
        duration_s: timeline.duration(),
        fps: timeline.fps(),
        joints: skeleton.len(),
        channels: skeleton.channel_count(),
        raw_bytes,
        ratio: raw_bytes as f64 / file_size as f64,
        body,
    }
}

fn text(info: &CurveInfo) -> String {
    let rate = match info.fps {
        Some(fps) => format!("{fps:.3} fps"),
        None => "variable".into(),
    };
    let head = format!(
        "file:       {}\n\
         size:       {} bytes (.mcurve version {}; {} without the skeleton)\n",
        info.file,
        info.file_size,
        info.format_version,
        info.file_size.saturating_sub(info.skeleton_bytes as u64),
    );
    let body = match &info.body {
        Body::Tracks { tracks } => {
            let kinds = |k: &Kinds| {
                format!("{} animated, {} constant, {} at rest", k.animated, k.constant, k.rest)
            };
            format!(
                "encoding:   error-bounded tracks ({} quantised control values)\n\
                 rotations:  {}\n\
                 offsets:    {}\n",
                tracks.control_values,
                kinds(&tracks.rotations),
                kinds(&tracks.translations),
            )
        }
        Body::Windows {
            precision,
            window_frames,
            windows,
            dims,
            inversion,
        } => format!(
            "space:      {}\n\
             encoding:   {} ({precision}, {dims} dims, {window_frames}-frame windows, {inversion} inversion)\n\
             windows:    {windows}\n",
            info.space, info.encoding,
        ),
    };
    let tail = format!(
        "frames:     {} over {:.4} s ({rate})\n\
         joints:     {} ({} channels)\n\
         ratio:      {:.2} against float32 channels ({} bytes)\n",
        info.frames, info.duration_s, info.joints, info.channels, info.ratio, info.raw_bytes,
    );
    head + &body + &tail
}
