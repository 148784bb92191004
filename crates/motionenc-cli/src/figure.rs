//! Stick figures of clips seen from one fixed camera, drawn with `tiny-skia`: what `render`
//! puts in its GIFs and contact sheets.
//!
//! Everything is in metres (each clip scaled by its guessed or given unit), Y up. The camera
//! is orthographic and fixed for the whole motion (so nothing jitters): it looks from the side
//! of the direction of travel (or from the front three-quarters for motion on the spot), 15°
//! from above, and fits every pose of every figure plus the ground grid in the panel.

use ab_glyph::FontRef;
use glam::{DQuat, DVec2, DVec3};
use motionenc_core::Clip;
use tiny_skia::{Color, LineCap, Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::text::{self, Align};

/// Which side of the body a bone is on, for its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Left,
    Right,
    Centre,
}

/// Side of a joint from its name: `Left…`, `L…` before a capital (CMU's `LHipJoint`),
/// `…_L`, `….L`, `…Left…` and their right twins.
fn side_of(name: &str) -> Side {
    let lower = name.to_ascii_lowercase();
    let bare = name.rsplit(':').next().unwrap_or(name);
    let initial = |c: char| {
        let mut chars = bare.chars();
        chars.next() == Some(c) && chars.next().is_some_and(|n| n.is_ascii_uppercase())
    };
    if lower.contains("left") || lower.ends_with("_l") || lower.ends_with(".l") || initial('L') {
        Side::Left
    } else if lower.contains("right")
        || lower.ends_with("_r")
        || lower.ends_with(".r")
        || initial('R')
    {
        Side::Right
    } else {
        Side::Centre
    }
}

/// A clip sampled at the render times: every joint and end site, in metres.
pub struct Figure {
    pub title: String,
    /// Joint names (the first `names.len()` points of a frame are the joints).
    names: Vec<String>,
    /// Bones as (from, to) point indices, with the side of the bone's child.
    bones: Vec<(usize, usize, Side)>,
    /// Points per frame: joints, then end sites.
    stride: usize,
    /// `frames * stride` positions.
    points: Vec<DVec3>,
}

impl Figure {
    /// Samples `clip` at `times` (seconds from its first frame; held at the ends), scaled to
    /// metres by `scale` (metres per file unit) or the unit guessed from its skeleton.
    pub fn new(title: String, clip: &Clip, times: &[f64], scale: Option<f64>) -> Figure {
        let skeleton = clip.skeleton();
        let scale = scale.unwrap_or_else(|| skeleton.metres_per_unit());
        let joints = skeleton.joints();
        let mut bones = Vec::new();
        let mut ends = Vec::new();
        // A root with one child and no end site only places the body (Bandai's `joint_Root`
        // above `Hips`, at the origin or travelling): its link is no bone, and it is drawn
        // (and framed by the camera) where its child is.
        let placed: Vec<(usize, usize)> = joints
            .iter()
            .enumerate()
            .filter_map(|(j, joint)| {
                let p = joint.parent?;
                let only_child = joints.iter().filter(|c| c.parent == Some(p)).count() == 1;
                (joints[p].parent.is_none() && joints[p].end_site.is_none() && only_child)
                    .then_some((p, j))
            })
            .collect();
        for (j, joint) in joints.iter().enumerate() {
            if let Some(p) = joint
                .parent
                .filter(|&p| !placed.iter().any(|&(r, _)| r == p))
            {
                bones.push((p, j, side_of(&joint.name)));
            }
            if let Some(end) = joint.end_site {
                bones.push((j, joints.len() + ends.len(), side_of(&joint.name)));
                ends.push((j, end));
            }
        }
        let stride = joints.len() + ends.len();
        let start = clip.timeline().time(0);
        let mut points = Vec::with_capacity(times.len() * stride);
        let mut orient = vec![DQuat::IDENTITY; joints.len()];
        let mut pos = vec![DVec3::ZERO; joints.len()];
        for t in times {
            let pose = clip.pose_at(start + t);
            skeleton.world_transforms(&pose.rotations, &pose.translations, &mut orient, &mut pos);
            for &(root, child) in &placed {
                pos[root] = pos[child];
            }
            points.extend(pos.iter().map(|p| *p * scale));
            points.extend(
                ends.iter()
                    .map(|(j, e)| (pos[*j] + orient[*j] * *e) * scale),
            );
        }
        Figure {
            title,
            names: joints.iter().map(|j| j.name.clone()).collect(),
            bones,
            stride,
            points,
        }
    }

    fn frame(&self, f: usize) -> &[DVec3] {
        &self.points[f * self.stride..(f + 1) * self.stride]
    }

    fn frames(&self) -> usize {
        self.points.len() / self.stride.max(1)
    }

    /// The direction the figure faces, averaged over frames: left-to-right across the body
    /// (from its named sides) crossed with up; `None` if it has no named sides.
    fn facing(&self) -> Option<DVec3> {
        let (mut left, mut right) = (Vec::new(), Vec::new());
        for (j, name) in self.names.iter().enumerate() {
            match side_of(name) {
                Side::Left => left.push(j),
                Side::Right => right.push(j),
                Side::Centre => {}
            }
        }
        if left.is_empty() || right.is_empty() {
            return None;
        }
        let mean = |f: &[DVec3], set: &[usize]| {
            set.iter().map(|&j| f[j]).sum::<DVec3>() / set.len() as f64
        };
        let across: DVec3 = (0..self.frames())
            .map(|f| mean(self.frame(f), &left) - mean(self.frame(f), &right))
            .sum();
        let forward = across.cross(DVec3::Y);
        let forward = DVec3::new(forward.x, 0.0, forward.z);
        (forward.length() > 1e-9).then(|| forward.normalize())
    }
}

/// Grid spacing in metres for a floor of `extent` metres.
fn grid_step(extent: f64) -> f64 {
    match extent {
        e if e > 20.0 => 2.0,
        e if e > 8.0 => 1.0,
        _ => 0.5,
    }
}

/// A fixed orthographic camera fitted to some figures, in the pixel frame of one panel.
pub struct Camera {
    right: DVec3,
    up: DVec3,
    back: DVec3,
    /// Pixels per metre.
    zoom: f64,
    /// The screen-plane point (metres) at the panel's centre.
    centre: DVec2,
    width: f64,
    height: f64,
    /// Floor height (m) and grid lines on it.
    grid: Vec<(DVec3, DVec3)>,
    grid_step: f64,
}

/// Elevation of the camera above the horizon, and how far it turns from a pure side view
/// toward the figure's front: enough to see depth and the floor, little enough to read poses.
const ELEVATION_DEG: f64 = 15.0;
const AZIMUTH_DEG: f64 = 25.0;

impl Camera {
    /// The camera that shows every frame of `figures` in a `width` x `height` panel.
    pub fn fit(figures: &[Figure], width: u32, height: u32) -> Camera {
        let all = || figures.iter().flat_map(|f| f.points.iter().copied());
        let centroids: Vec<DVec2> = figures
            .iter()
            .flat_map(|fig| {
                (0..fig.frames()).map(move |f| {
                    let c = fig.frame(f).iter().sum::<DVec3>() / fig.stride as f64;
                    DVec2::new(c.x, c.z)
                })
            })
            .collect();
        let facing = figures.iter().find_map(Figure::facing).unwrap_or(DVec3::Z);
        let back = view_direction(&centroids, facing);

        // Floor: at the lowest point, spanning the motion plus a margin, on a round grid.
        let (lo, hi) = all().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p), hi.max(p))
        });
        let (lo, hi) = if lo.is_finite() {
            (lo, hi)
        } else {
            (DVec3::ZERO, DVec3::ONE)
        };
        let step = grid_step((hi.x - lo.x).max(hi.z - lo.z));
        let snap_lo = |v: f64| ((v - 0.1) / step).floor() * step;
        let snap_hi = |v: f64| ((v + 0.1) / step).ceil() * step;
        let (x0, x1, z0, z1) = (snap_lo(lo.x), snap_hi(hi.x), snap_lo(lo.z), snap_hi(hi.z));
        let floor = lo.y;
        let mut grid = Vec::new();
        let lines = |a: f64, b: f64| {
            let n = ((b - a) / step).round() as usize;
            (0..=n).map(move |i| a + i as f64 * step)
        };
        for x in lines(x0, x1) {
            grid.push((DVec3::new(x, floor, z0), DVec3::new(x, floor, z1)));
        }
        for z in lines(z0, z1) {
            grid.push((DVec3::new(x0, floor, z), DVec3::new(x1, floor, z)));
        }

        let mut camera = Camera {
            right: DVec3::Y.cross(back).normalize(),
            up: back.cross(DVec3::Y.cross(back).normalize()),
            back,
            zoom: 1.0,
            centre: DVec2::ZERO,
            width: f64::from(width),
            height: f64::from(height),
            grid,
            grid_step: step,
        };
        // Fit the figures (and the floor under them) with a margin for titles and labels.
        let screen = |p: DVec3| DVec2::new(p.dot(camera.right), p.dot(camera.up));
        let corners = [
            DVec3::new(x0, floor, z0),
            DVec3::new(x1, floor, z0),
            DVec3::new(x0, floor, z1),
            DVec3::new(x1, floor, z1),
        ];
        let (smin, smax) = all()
            .chain(corners)
            .map(screen)
            .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(a, b), p| {
                (a.min(p), b.max(p))
            });
        let span = (smax - smin).max(DVec2::splat(0.1));
        let usable = DVec2::new(camera.width * 0.9, camera.height * 0.78);
        camera.zoom = (usable / span).min_element();
        // Leave more room at the top, where the title goes.
        camera.centre = 0.5 * (smin + smax) + DVec2::new(0.0, 0.03 * camera.height / camera.zoom);
        camera
    }

    /// Pixel position of `p` in the panel (y down).
    #[inline]
    fn project(&self, p: DVec3) -> (f32, f32) {
        let s = DVec2::new(p.dot(self.right), p.dot(self.up)) - self.centre;
        (
            (0.5 * self.width + s.x * self.zoom) as f32,
            (0.5 * self.height - s.y * self.zoom) as f32,
        )
    }
}

/// The horizontal direction from the figure to the camera: a side view of the main direction
/// of travel turned toward the figure's front, or a front three-quarter view for motion on the
/// spot; raised by the elevation.
fn view_direction(centroids: &[DVec2], facing: DVec3) -> DVec3 {
    let n = centroids.len().max(1) as f64;
    let mean = centroids.iter().copied().sum::<DVec2>() / n;
    let (mut xx, mut xz, mut zz) = (0.0, 0.0, 0.0);
    for c in centroids {
        let d = *c - mean;
        xx += d.x * d.x;
        xz += d.x * d.y;
        zz += d.y * d.y;
    }
    let (xx, xz, zz) = (xx / n, xz / n, zz / n);
    // Largest eigenvalue and its eigenvector of the 2x2 covariance.
    let tr = xx + zz;
    let det = xx * zz - xz * xz;
    let l1 = 0.5 * tr + (0.25 * tr * tr - det).max(0.0).sqrt();
    let azimuth = AZIMUTH_DEG.to_radians();
    let horizontal = if l1.sqrt() > 0.2 {
        let axis = if xz.abs() > 1e-12 {
            DVec2::new(l1 - zz, xz)
        } else if xx >= zz {
            DVec2::X
        } else {
            DVec2::Y
        }
        .normalize();
        // Travel left to right on screen: from the first frame's place to the last's.
        let (first, last) = (centroids[0], centroids[centroids.len() - 1]);
        let axis = if (last - first).dot(axis) < 0.0 {
            -axis
        } else {
            axis
        };
        let travel = DVec3::new(axis.x, 0.0, axis.y);
        // The side from which the travel goes left to right (screen right = up x back),
        // turned toward the figure's front.
        let side = travel.cross(DVec3::Y);
        let turned = [azimuth, -azimuth].map(|a| DQuat::from_rotation_y(a) * side);
        if turned[0].dot(facing) >= turned[1].dot(facing) {
            turned[0]
        } else {
            turned[1]
        }
    } else {
        DQuat::from_rotation_y(azimuth) * facing
    };
    let e = ELEVATION_DEG.to_radians();
    (horizontal * e.cos() + DVec3::Y * e.sin()).normalize()
}

fn background() -> Color {
    Color::from_rgba8(250, 250, 247, 255)
}

fn side_color(side: Side) -> Color {
    match side {
        Side::Left => Color::from_rgba8(40, 100, 200, 255),
        Side::Right => Color::from_rgba8(210, 70, 40, 255),
        Side::Centre => Color::from_rgba8(60, 60, 60, 255),
    }
}

/// What to write on a panel.
pub struct Labels<'a> {
    pub title: Option<&'a str>,
    pub time: Option<f64>,
    pub joint_names: bool,
}

/// Draws frame `frame` of `figure` into the panel of `pixmap` whose top-left is `origin`:
/// background, floor grid, shadows, bones and joints, then the labels on top.
pub fn draw_panel(
    pixmap: &mut Pixmap,
    origin: (f32, f32),
    camera: &Camera,
    figure: &Figure,
    frame: usize,
    labels: &Labels<'_>,
    font: &FontRef<'_>,
) {
    let panel = Panel {
        origin,
        camera,
        figure,
        points: figure.frame(frame.min(figure.frames().saturating_sub(1))),
        bone_width: (camera.zoom * 0.035).clamp(1.5, 9.0) as f32,
    };
    panel.fill_background(pixmap);
    panel.draw_grid(pixmap);
    panel.draw_shadows(pixmap);
    panel.draw_bones(pixmap);
    panel.draw_joints(pixmap);
    panel.draw_labels(pixmap, labels, font);
}

/// One pose of a figure as a panel draws it: where the panel sits, its camera, the joints'
/// positions and the width of the bones.
struct Panel<'a> {
    origin: (f32, f32),
    camera: &'a Camera,
    figure: &'a Figure,
    points: &'a [DVec3],
    bone_width: f32,
}

impl Panel<'_> {
    /// From the panel's pixels to the pixmap's.
    fn to_pixmap(&self) -> Transform {
        Transform::from_translate(self.origin.0, self.origin.1)
    }

    /// The stroke of bones and their shadows: round ends, so that bones meet without gaps.
    fn bone_stroke(&self) -> Stroke {
        Stroke {
            width: self.bone_width,
            line_cap: LineCap::Round,
            ..Stroke::default()
        }
    }

    /// Strokes the segments `lines` (in panel pixels) as one path in `color`.
    fn stroke_lines(
        &self,
        pixmap: &mut Pixmap,
        lines: impl IntoIterator<Item = ((f32, f32), (f32, f32))>,
        color: Color,
        stroke: &Stroke,
    ) {
        let mut path = PathBuilder::new();
        for ((ax, ay), (bx, by)) in lines {
            path.move_to(ax, ay);
            path.line_to(bx, by);
        }
        let mut paint = Paint::default();
        paint.set_color(color);
        if let Some(path) = path.finish() {
            pixmap.stroke_path(&path, &paint, stroke, self.to_pixmap(), None);
        }
    }

    /// Fills the panel with the background colour.
    fn fill_background(&self, pixmap: &mut Pixmap) {
        let (x, y) = self.origin;
        let (w, h) = (self.camera.width as f32, self.camera.height as f32);
        if let Some(rect) = tiny_skia::Rect::from_xywh(x, y, w, h) {
            let mut paint = Paint::default();
            paint.set_color(background());
            pixmap.fill_rect(rect, &paint, Transform::identity(), None);
        }
    }

    /// The floor grid, in thin light lines.
    fn draw_grid(&self, pixmap: &mut Pixmap) {
        let camera = self.camera;
        let lines = camera
            .grid
            .iter()
            .map(|(a, b)| (camera.project(*a), camera.project(*b)));
        let thin = Stroke {
            width: 1.0,
            ..Stroke::default()
        };
        self.stroke_lines(pixmap, lines, Color::from_rgba8(205, 205, 200, 255), &thin);
    }

    /// Shadows of the bones on the floor (straight down): they give depth and contact.
    fn draw_shadows(&self, pixmap: &mut Pixmap) {
        let floor = self.camera.grid.first().map_or(0.0, |(a, _)| a.y);
        let on_floor = |p: DVec3| self.camera.project(DVec3::new(p.x, floor, p.z));
        let lines = self
            .figure
            .bones
            .iter()
            .map(|&(a, b, _)| (on_floor(self.points[a]), on_floor(self.points[b])));
        let shadow = Color::from_rgba8(0, 0, 0, 40);
        self.stroke_lines(pixmap, lines, shadow, &self.bone_stroke());
    }

    /// The bones far to near (so that near ones cover far ones), each in its side's colour.
    fn draw_bones(&self, pixmap: &mut Pixmap) {
        let (bones, points) = (&self.figure.bones, self.points);
        let mut order: Vec<usize> = (0..bones.len()).collect();
        let depth = |i: usize| {
            let (a, b, _) = bones[i];
            (points[a] + points[b]).dot(self.camera.back)
        };
        order.sort_by(|&i, &j| depth(i).total_cmp(&depth(j)));
        let stroke = self.bone_stroke();
        for i in order {
            let (a, b, side) = bones[i];
            let line = (
                self.camera.project(points[a]),
                self.camera.project(points[b]),
            );
            self.stroke_lines(pixmap, [line], side_color(side), &stroke);
        }
    }

    /// Every joint as a small dot.
    fn draw_joints(&self, pixmap: &mut Pixmap) {
        let mut paint = Paint::default();
        paint.set_color(Color::from_rgba8(30, 30, 30, 255));
        for p in &self.points[..self.figure.names.len()] {
            let (x, y) = self.camera.project(*p);
            if let Some(dot) = PathBuilder::from_circle(x, y, 0.45 * self.bone_width) {
                let fill = tiny_skia::FillRule::Winding;
                pixmap.fill_path(&dot, &paint, fill, self.to_pixmap(), None);
            }
        }
    }

    /// The joint names (when asked for), the title, the time and the grid's step, each on a
    /// halo of the background so that lines behind do not cut through the letters.
    fn draw_labels(&self, pixmap: &mut Pixmap, labels: &Labels<'_>, font: &FontRef<'_>) {
        let ink = Color::from_rgba8(30, 30, 30, 255);
        let (ox, oy) = self.origin;
        let (w, h) = (self.camera.width as f32, self.camera.height as f32);
        let big = (h / 22.0).clamp(11.0, 22.0);
        let small = (big * 0.72).max(9.0);
        let style = |size: f32, align: Align, color: Color| text::Style {
            size,
            align,
            color,
            halo: Some(background()),
        };
        if labels.joint_names {
            let names = style(small, Align::Left, Color::from_rgba8(70, 70, 70, 255));
            for (p, name) in self.points.iter().zip(&self.figure.names) {
                let (x, y) = self.camera.project(*p);
                text::draw(pixmap, font, &names, (ox + x + 4.0, oy + y - 3.0), name);
            }
        }
        if let Some(title) = labels.title {
            let title = text::elide(font, big, w - 8.0, title);
            let style = style(big, Align::Centre, ink);
            text::draw(pixmap, font, &style, (ox + 0.5 * w, oy + big * 1.3), &title);
        }
        if let Some(t) = labels.time {
            let style = style(small, Align::Left, ink);
            let time = format!("t = {t:.2} s");
            text::draw(pixmap, font, &style, (ox + 6.0, oy + h - 6.0), &time);
        }
        let step = format!("grid {} m", self.camera.grid_step);
        let style = style(small, Align::Right, Color::from_rgba8(120, 120, 120, 255));
        text::draw(pixmap, font, &style, (ox + w - 6.0, oy + h - 6.0), &step);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use motionenc_core::formats::bvh;

    fn bundled(name: &str) -> Clip {
        bvh::read(
            motionenc_testdata::workspace_root()
                .join("examples/data")
                .join(name),
        )
        .unwrap()
    }

    /// Every pose of every bundled clip lands inside the panel, head above feet, and a walk
    /// goes left to right.
    #[test]
    fn camera_fits_the_whole_motion_upright() {
        for name in [
            "m21-walk.bvh",
            "cmu-131_01.bvh",
            "bandai-raise-up-both-hands_active_033.bvh",
        ] {
            let clip = bundled(name);
            let times: Vec<f64> = (0..40)
                .map(|i| clip.timeline().duration() * f64::from(i) / 39.0)
                .collect();
            let figure = Figure::new(name.into(), &clip, &times, None);
            let camera = Camera::fit(std::slice::from_ref(&figure), 320, 240);
            let head = figure
                .names
                .iter()
                .position(|n| n.contains("Head"))
                .unwrap();
            let foot = figure
                .names
                .iter()
                .position(|n| n.contains("Foot") || n.contains("Ankle"))
                .unwrap();
            for f in 0..figure.frames() {
                for p in figure.frame(f) {
                    let (x, y) = camera.project(*p);
                    assert!(
                        (0.0..320.0).contains(&x) && (0.0..240.0).contains(&y),
                        "{name} frame {f}: ({x}, {y})"
                    );
                }
                let (_, head_y) = camera.project(figure.frame(f)[head]);
                let (_, foot_y) = camera.project(figure.frame(f)[foot]);
                assert!(
                    head_y + 20.0 < foot_y,
                    "{name} frame {f}: head at {head_y}, foot at {foot_y}"
                );
            }
            if name == "m21-walk.bvh" {
                let hips = |f: usize| camera.project(figure.frame(f)[0]).0;
                assert!(hips(figure.frames() - 1) > hips(0) + 50.0, "walks right");
            }
        }
    }

    /// Bandai's static `joint_Root` at the origin, 4 m from the body, is no bone and sits on
    /// the hips; every other joint keeps its bone to its parent.
    #[test]
    fn a_placement_root_is_no_bone() {
        let clip = bundled("bandai-raise-up-both-hands_active_033.bvh");
        let figure = Figure::new("bandai".into(), &clip, &[0.0], None);
        let joints = clip.skeleton().len();
        assert_eq!(figure.names[0], "joint_Root");
        assert!(figure.bones.iter().all(|&(a, _, _)| a != 0));
        assert_eq!(
            figure.bones.len(),
            joints - 2 + 5,
            "20 links and 5 end sites"
        );
        assert_eq!(figure.frame(0)[0], figure.frame(0)[1]);
        let cmu = bundled("cmu-131_01.bvh");
        let figure = Figure::new("cmu".into(), &cmu, &[0.0], None);
        let links = cmu
            .skeleton()
            .joints()
            .iter()
            .filter(|j| j.parent.is_some())
            .count();
        assert_eq!(
            figure
                .bones
                .iter()
                .filter(|&&(_, b, _)| b < cmu.skeleton().len())
                .count(),
            links
        );
    }

    #[test]
    fn sides_from_the_naming_schemes_of_the_fixtures() {
        for (name, side) in [
            ("LeftUpLeg", Side::Left),
            ("mixamorig:LeftArm", Side::Left),
            ("LHipJoint", Side::Left),
            ("UpperArm_L", Side::Left),
            ("RightFoot", Side::Right),
            ("RThumb", Side::Right),
            ("Shoulder_R", Side::Right),
            ("Hips", Side::Centre),
            ("LowerBack", Side::Centre),
            ("Root", Side::Centre),
            ("Spine", Side::Centre),
        ] {
            assert_eq!(side_of(name), side, "{name}");
        }
    }
}
