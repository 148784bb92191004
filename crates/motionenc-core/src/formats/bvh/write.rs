//! Writing a [`Clip`] as BVH text: each joint's channel layout and End Site, Euler angles
//! nearest the previous frame's, the Frame Time in its shortest exact text.

use glam::{DQuat, DVec3};

use crate::clip::Clip;
use crate::rotation::{unwrap_near, Axis, EulerOrder};
use crate::skeleton::{Channel, Joint, Skeleton};
use crate::timeline::Timeline;

/// Indentation stops growing past this depth, so a pathologically deep hierarchy still
/// writes in size linear in its joints.
const MAX_INDENT: usize = 32;

/// Writes `clip` as BVH text to `w` as it is made, a few rows at a time (no memory beyond
/// the clip itself): its skeleton with every joint's channel layout and End Site, and one
/// motion row per frame. A variable timeline is written with its nominal (median) frame time,
/// since BVH has only a frame rate. Into a `Vec<u8>` it makes the text in memory.
pub fn write(clip: &Clip, w: impl std::io::Write) -> std::io::Result<()> {
    write_frames(
        clip.skeleton(),
        clip.timeline(),
        |f, rotations, translations| {
            rotations.copy_from_slice(clip.rotations(f));
            translations.copy_from_slice(clip.translations(f));
        },
        w,
    )
}

/// Writes, as [`write()`] does, a clip of `skeleton` at the times of `timeline` whose frames
/// `frame(f, rotations, translations)` fills in one at a time as they are written (e.g. from a
/// [`Sampler`](crate::Sampler)'s frames): memory follows the writer's buffer, not the clip's
/// length.
pub fn write_frames(
    skeleton: &Skeleton,
    timeline: &Timeline,
    frame: impl FnMut(usize, &mut [DQuat], &mut [DVec3]),
    mut w: impl std::io::Write,
) -> std::io::Result<()> {
    let mut hierarchy = String::new();
    write_hierarchy(skeleton, &mut hierarchy);
    w.write_all(hierarchy.as_bytes())?;
    write_motion(skeleton, timeline, frame, |text| {
        w.write_all(text.as_bytes())
    })
}

fn indent(out: &mut String, depth: usize) {
    out.extend(std::iter::repeat_n('\t', depth.min(MAX_INDENT)));
}

fn write_hierarchy(skeleton: &Skeleton, out: &mut String) {
    use std::fmt::Write;
    let joints = skeleton.joints();
    let mut children = vec![Vec::new(); joints.len()];
    for (j, joint) in joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            children[p].push(j);
        }
    }
    enum Step {
        Open(usize, usize),
        Close(usize, usize),
    }
    out.push_str("HIERARCHY\n");
    let mut stack: Vec<Step> = joints
        .iter()
        .enumerate()
        .rev()
        .filter(|(_, j)| j.parent.is_none())
        .map(|(i, _)| Step::Open(i, 0))
        .collect();
    while let Some(step) = stack.pop() {
        match step {
            Step::Open(j, depth) => {
                let joint = &joints[j];
                indent(out, depth);
                let keyword = if joint.parent.is_some() {
                    "JOINT"
                } else {
                    "ROOT"
                };
                let _ = writeln!(out, "{keyword} {}", joint.name);
                indent(out, depth);
                out.push_str("{\n");
                indent(out, depth + 1);
                let o = joint.offset;
                let _ = writeln!(out, "OFFSET {} {} {}", o.x, o.y, o.z);
                if !joint.channels.is_empty() {
                    indent(out, depth + 1);
                    let _ = write!(out, "CHANNELS {}", joint.channels.len());
                    for c in &joint.channels {
                        out.push(' ');
                        out.push_str(c.name());
                    }
                    out.push('\n');
                }
                stack.push(Step::Close(j, depth));
                stack.extend(children[j].iter().rev().map(|&c| Step::Open(c, depth + 1)));
            }
            Step::Close(j, depth) => {
                if let Some(e) = joints[j].end_site {
                    indent(out, depth + 1);
                    out.push_str("End Site\n");
                    indent(out, depth + 1);
                    out.push_str("{\n");
                    indent(out, depth + 2);
                    let _ = writeln!(out, "OFFSET {} {} {}", e.x, e.y, e.z);
                    indent(out, depth + 1);
                    out.push_str("}\n");
                }
                indent(out, depth);
                out.push_str("}\n");
            }
        }
    }
}

/// How a joint's rotation becomes the angles of its rotation channels.
#[derive(Clone, Copy)]
enum AngleLayout {
    None,
    /// One channel: the twist about this axis.
    Single(Axis),
    /// Two or three channels: the first `count` angles of this order.
    Euler(EulerOrder, usize),
}

impl AngleLayout {
    fn of(joint: &Joint) -> AngleLayout {
        match joint.rotation_axes()[..] {
            [] => AngleLayout::None,
            [a] => AngleLayout::Single(a),
            [a, b] => {
                let c = [Axis::X, Axis::Y, Axis::Z]
                    .into_iter()
                    .find(|x| *x != a && *x != b)
                    .unwrap_or(Axis::X);
                EulerOrder::from_axes([a, b, c])
                    .map_or(AngleLayout::None, |o| AngleLayout::Euler(o, 2))
            }
            [a, b, c] => EulerOrder::from_axes([a, b, c])
                .map_or(AngleLayout::None, |o| AngleLayout::Euler(o, 3)),
            _ => AngleLayout::None,
        }
    }

    /// The angles (degrees) of `q`, each nearest the same angle of the previous frame.
    fn angles(self, q: DQuat, previous: [f64; 3]) -> [f64; 3] {
        match self {
            AngleLayout::None => [0.0; 3],
            AngleLayout::Single(axis) => {
                let along = DVec3::new(q.x, q.y, q.z).dot(axis.unit());
                let angle = (2.0 * along.atan2(q.w)).to_degrees();
                [unwrap_near(angle, previous[0]), 0.0, 0.0]
            }
            AngleLayout::Euler(order, 3) => order.angles_near(q, previous),
            AngleLayout::Euler(order, _) => {
                let [a, b, _] = order.angles_near(q, [previous[0], previous[1], 0.0]);
                [a, b, 0.0]
            }
        }
    }
}

/// Text is handed to `emit` in pieces of about this many bytes.
const MOTION_CHUNK: usize = 1 << 16;

/// The `MOTION` section, handed to `emit` in pieces of about [`MOTION_CHUNK`] bytes.
fn write_motion<E>(
    skeleton: &Skeleton,
    timeline: &Timeline,
    mut frame: impl FnMut(usize, &mut [DQuat], &mut [DVec3]),
    mut emit: impl FnMut(&str) -> Result<(), E>,
) -> Result<(), E> {
    use std::fmt::Write;
    let joints = skeleton.joints();
    let mut rotations = vec![DQuat::IDENTITY; joints.len()];
    let mut translations = vec![DVec3::ZERO; joints.len()];
    let layouts: Vec<AngleLayout> = joints.iter().map(AngleLayout::of).collect();
    let mut previous = vec![[0.0; 3]; joints.len()];
    let mut out = String::with_capacity(2 * MOTION_CHUNK);
    let _ = writeln!(out, "MOTION\nFrames: {}", timeline.len());
    // `{}` of an f64 is the shortest text that parses back to the same number.
    let _ = writeln!(out, "Frame Time: {}", timeline.nominal_step());
    for f in 0..timeline.len() {
        if out.len() >= MOTION_CHUNK {
            emit(&out)?;
            out.clear();
        }
        frame(f, &mut rotations, &mut translations);
        let mut first = true;
        for (j, joint) in joints.iter().enumerate() {
            let angles = layouts[j].angles(rotations[j], previous[j]);
            previous[j] = angles;
            let mut next_angle = 0;
            for &channel in &joint.channels {
                let t = translations[j];
                let v = match channel {
                    Channel::Xposition => t.x,
                    Channel::Yposition => t.y,
                    Channel::Zposition => t.z,
                    _ => {
                        next_angle += 1;
                        angles[next_angle - 1]
                    }
                };
                if !first {
                    out.push(' ');
                }
                first = false;
                let _ = write!(out, "{v:.6}");
            }
        }
        out.push('\n');
    }
    emit(&out)
}
