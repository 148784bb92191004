//! `motionenc info FILE [--json]`: what a clip holds (skeleton with channels, frames,
//! duration, frame rate or "variable", file size), as text or one JSON object.

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::{Clip, Timeline};
use serde::Serialize;

use crate::files::{extension, has_extension};
use crate::input::{read_input, InputArgs};
use crate::print::print_stdout;

mod curves;

#[derive(clap::Args)]
pub struct InfoArgs {
    /// The clip (.bvh, AMASS .npz, .glb/.gltf, .fbx) or curve file (.mcurve) to describe.
    pub file: PathBuf,
    #[command(flatten)]
    pub input: InputArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The JSON description of a clip (`joints`, `frames`, `duration_s`, `fps` are the fields
/// scripts rely on).
#[derive(Serialize)]
struct Info<'a> {
    file: String,
    file_size: u64,
    frames: usize,
    duration_s: f64,
    /// Frames per second; `null` for a variable frame rate.
    fps: Option<f64>,
    frame_time_s: Option<f64>,
    variable_rate: bool,
    channels: usize,
    joints: Vec<JointInfo<'a>>,
    /// A glTF or FBX file's animations (the clip described is the one `--animation` names, or
    /// the first); absent for formats of one clip.
    #[serde(skip_serializing_if = "Option::is_none")]
    animations: Option<Vec<AnimationEntry>>,
}

#[derive(Serialize)]
struct AnimationEntry {
    index: usize,
    name: Option<String>,
    channels: usize,
    start_s: f64,
    end_s: f64,
}

#[derive(Serialize)]
struct JointInfo<'a> {
    name: &'a str,
    parent: Option<&'a str>,
    offset: [f64; 3],
    channels: Vec<&'static str>,
    end_site: Option<[f64; 3]>,
}

/// Indentation of the joint tree stops growing past this depth.
const MAX_INDENT: usize = 32;

pub fn run(args: InfoArgs) -> anyhow::Result<()> {
    if has_extension(&args.file, "mcurve") {
        return curves::run(&args.file, args.json);
    }
    let read = read_input(&args.file, &args.input)?;
    let clip = read.clip;
    let file_size = std::fs::metadata(&args.file)
        .with_context(|| format!("{}: cannot read", args.file.display()))?
        .len();
    let mut info = describe(&clip, args.file.display().to_string(), file_size);
    if matches!(extension(&args.file).as_str(), "glb" | "gltf" | "fbx") {
        info.animations = Some(
            read.animations
                .into_iter()
                .map(|a| AnimationEntry {
                    index: a.index,
                    name: a.name,
                    channels: a.channels,
                    start_s: a.span.0,
                    end_s: a.span.1,
                })
                .collect(),
        );
    }
    let text = if args.json {
        serde_json::to_string(&info)? + "\n"
    } else {
        text(&clip, &info)
    };
    print_stdout(&text)
}

fn describe(clip: &Clip, file: String, file_size: u64) -> Info<'_> {
    let joints = clip.skeleton().joints();
    let timeline = clip.timeline();
    Info {
        file,
        file_size,
        frames: clip.frames(),
        duration_s: timeline.duration(),
        fps: timeline.fps(),
        frame_time_s: timeline.step(),
        variable_rate: matches!(timeline, Timeline::Variable(_)),
        channels: clip.skeleton().channel_count(),
        animations: None,
        joints: joints
            .iter()
            .map(|j| JointInfo {
                name: &j.name,
                parent: j.parent.map(|p| joints[p].name.as_str()),
                offset: j.offset.to_array(),
                channels: j.channels.iter().map(|c| c.name()).collect(),
                end_site: j.end_site.map(|e| e.to_array()),
            })
            .collect(),
    }
}

fn text(clip: &Clip, info: &Info<'_>) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(out, "file:       {}", info.file);
    let _ = writeln!(out, "size:       {} bytes", info.file_size);
    if let Some(animations) = &info.animations {
        let _ = writeln!(out, "animations: {}", animations.len());
        for a in animations {
            let name = a
                .name
                .as_deref()
                .map_or_else(String::new, |n| format!(" `{n}`"));
            let _ = writeln!(
                out,
                "  {}{name}: {} channels, {:.4} to {:.4} s",
                a.index, a.channels, a.start_s, a.end_s
            );
        }
    }
    let _ = writeln!(out, "frames:     {}", info.frames);
    let _ = writeln!(out, "duration:   {:.4} s", info.duration_s);
    let _ = match (info.fps, info.frame_time_s) {
        (Some(fps), Some(step)) => {
            writeln!(out, "frame rate: {fps:.3} fps (frame time {step} s)")
        }
        _ => writeln!(
            out,
            "frame rate: variable (median frame time {:.6} s)",
            clip.timeline().nominal_step()
        ),
    };
    let _ = writeln!(
        out,
        "joints:     {} ({} channels)",
        info.joints.len(),
        info.channels
    );
    let mut depth = vec![0usize; info.joints.len()];
    for (j, joint) in clip.skeleton().joints().iter().enumerate() {
        depth[j] = joint.parent.map_or(0, |p| depth[p] + 1);
        let indent = "  ".repeat(1 + depth[j].min(MAX_INDENT));
        let channels = info.joints[j].channels.join(" ");
        let end = if joint.end_site.is_some() {
            "  + End Site"
        } else {
            ""
        };
        let _ = writeln!(out, "{indent}{}  [{channels}]{end}", joint.name);
    }
    out
}
