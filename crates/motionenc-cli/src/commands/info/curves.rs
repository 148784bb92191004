//! `motionenc info FILE.mcurve [--json]`: what a curve file holds (encoding, windows, size,
//! compression ratio, the clip it decodes to), as text or one JSON object.

use std::path::Path;

use motionenc_core::formats::mcurve::{self, CurveFile, Space, TimeInversion};
use motionenc_core::formats::tracks::TrackFile;
use serde::Serialize;

use crate::print::print_stdout;

/// The JSON description of a curve file.
#[derive(Serialize)]
struct CurveInfo {
    file: String,
    file_size: u64,
    format_version: u32,
    /// `joint`, or `latent:<model>`.
    space: String,
    encoding: String,
    precision: &'static str,
    window_frames: u32,
    windows: usize,
    /// Values per curve sample.
    dims: usize,
    /// `exact` or `lookup:<samples>` (Bezier sampling).
    inversion: String,
    frames: usize,
    duration_s: f64,
    fps: Option<f64>,
    joints: usize,
    channels: usize,
    /// Size of the encoded frames as float32 channels: `4 * channels * frames`.
    raw_bytes: usize,
    /// `raw_bytes / file_size`.
    ratio: f64,
}

pub fn run(path: &Path, json: bool) -> anyhow::Result<()> {
    let file = mcurve::read(path)?;
    let file_size = std::fs::metadata(path)?.len();
    let mut info = match &file {
        mcurve::Mcurve::Windows(windows) => describe(windows, path, file_size),
        mcurve::Mcurve::Tracks(tracks) => describe_tracks(tracks, path, file_size),
    };
    // The version the file was written in (it read, so its header is whole).
    let mut header = [0u8; 12];
    std::io::Read::read_exact(&mut std::fs::File::open(path)?, &mut header)?;
    info.format_version = u32::from_le_bytes([header[8], header[9], header[10], header[11]]);
    let text = if json {
        serde_json::to_string(&info)? + "\n"
    } else {
        text(&info)
    };
    print_stdout(&text)
}

fn describe(file: &CurveFile, path: &Path, file_size: u64) -> CurveInfo {
    let skeleton = file.skeleton();
    let raw_bytes = 4 * skeleton.channel_count() * file.timeline.len();
    CurveInfo {
        file: path.display().to_string(),
        file_size,
        format_version: mcurve::FORMAT_VERSION,
        space: match &file.space {
            Space::Joint => "joint".into(),
            Space::Latent { model, .. } => format!("latent:{model}"),
        },
        encoding: file.encoding.label(),
        precision: file.precision().name(),
        window_frames: file.fit.window_frames,
        windows: file.windows.len(),
        dims: file.dims(),
        inversion: match file.fit.inversion {
            TimeInversion::Exact => "exact".into(),
            TimeInversion::Lookup { samples } => format!("lookup:{samples}"),
        },
        frames: file.timeline.len(),
        duration_s: file.timeline.duration(),
        fps: file.timeline.fps(),
        joints: skeleton.len(),
        channels: skeleton.channel_count(),
        raw_bytes,
        ratio: raw_bytes as f64 / file_size as f64,
    }
}

fn describe_tracks(file: &TrackFile, path: &Path, file_size: u64) -> CurveInfo {
    use motionenc_core::formats::tracks::{RotationTrack as R, TranslationTrack as T};
    let skeleton = &file.skeleton;
    let raw_bytes = 4 * skeleton.channel_count() * file.timeline.len();
    let animated = file
        .joints
        .iter()
        .map(|j| {
            usize::from(matches!(j.rotation, R::Animated { .. }))
                + usize::from(matches!(j.translation, T::Animated(_)))
        })
        .sum::<usize>();
    CurveInfo {
        file: path.display().to_string(),
        file_size,
        format_version: mcurve::FORMAT_VERSION,
        space: "joint".into(),
        encoding: "bounded".into(),
        precision: "quantised",
        window_frames: 0,
        windows: animated,
        dims: 0,
        inversion: "none".into(),
        frames: file.timeline.len(),
        duration_s: file.timeline.duration(),
        fps: file.timeline.fps(),
        joints: skeleton.len(),
        channels: skeleton.channel_count(),
        raw_bytes,
        ratio: raw_bytes as f64 / file_size as f64,
    }
}

fn text(info: &CurveInfo) -> String {
    let rate = match info.fps {
        Some(fps) => format!("{fps:.3} fps"),
        None => "variable".into(),
    };
    if info.encoding == "bounded" {
        return format!(
            "file:       {}\n\
             size:       {} bytes (.mcurve version {})\n\
             encoding:   error-bounded tracks ({} animated)\n\
             frames:     {} over {:.4} s ({rate})\n\
             joints:     {} ({} channels)\n\
             ratio:      {:.2} against float32 channels ({} bytes)\n",
            info.file,
            info.file_size,
            info.format_version,
            info.windows,
            info.frames,
            info.duration_s,
            info.joints,
            info.channels,
            info.ratio,
            info.raw_bytes,
        );
    }
    format!(
        "file:       {}\n\
         size:       {} bytes (.mcurve version {})\n\
         space:      {}\n\
         encoding:   {} ({}, {} dims, {}-frame windows, {} inversion)\n\
         windows:    {}\n\
         frames:     {} over {:.4} s ({rate})\n\
         joints:     {} ({} channels)\n\
         ratio:      {:.2} against float32 channels ({} bytes)\n",
        info.file,
        info.file_size,
        info.format_version,
        info.space,
        info.encoding,
        info.precision,
        info.dims,
        info.window_frames,
        info.inversion,
        info.windows,
        info.frames,
        info.duration_s,
        info.joints,
        info.channels,
        info.ratio,
        info.raw_bytes,
    )
}
