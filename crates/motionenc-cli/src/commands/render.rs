//! `motionenc render`: an animated GIF (or a PNG contact sheet) of a clip's stick figure, alone
//! or beside another clip (input vs reconstruction, ground truth vs generated).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use tiny_skia::{Color, Pixmap};

use crate::figure::{draw_panel, Camera, Figure, Labels};
use crate::files::extension;
use crate::input::load_clip;
use crate::output::write_file;
use crate::text::{self, Align};

/// Draw a clip's stick figure as an animated GIF, or a PNG contact sheet of frames.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The clip to draw (.bvh), or a curve file (.mcurve), sampled at the GIF's frame times.
    pub input: PathBuf,
    /// The picture to write: `.gif` (animated) or `.png` (contact sheet of 12 frames).
    #[arg(short, long)]
    pub output: PathBuf,
    /// A second clip or curve file drawn beside the first, from the same camera (e.g. input
    /// vs reconstruction).
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// Frames per second of the GIF (default 25; GIF delays are whole hundredths of a second).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Size of the whole picture, e.g. `640x480` (default: 480x480 per figure for a GIF,
    /// 1200x900 for a contact sheet).
    #[arg(long, value_parser = crate::picture::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Write every joint's name beside it.
    #[arg(long)]
    pub labels: bool,
}

/// Default GIF rate: 4/100 s per frame, which every GIF player honours exactly.
const DEFAULT_FPS: f64 = 25.0;
/// Frames on a contact sheet, as columns x rows (one figure; two side by side).
const SHEET_SINGLE: (u32, u32) = (4, 3);
const SHEET_COMPARE: (u32, u32) = (3, 4);

pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let sheet = match extension(&args.output).as_str() {
        "gif" => false,
        "png" => true,
        _ => bail!(
            "{}: unsupported picture format (expected a file ending in .gif or .png)",
            args.output.display()
        ),
    };
    // GIF delays are whole centiseconds (browsers slow anything under 2 to 10): the frame
    // step is the delay, and clips (curve files above all) are sampled at that rate.
    let delay = if sheet {
        None
    } else {
        let fps = args.fps.unwrap_or(DEFAULT_FPS);
        if !(fps.is_finite() && fps > 0.0) {
            bail!("--fps must be a positive number, got {fps}");
        }
        Some((100.0 / fps).round().clamp(2.0, 65535.0) as u16)
    };
    let rate = delay.map(|d| 100.0 / f64::from(d));
    let mut clips = vec![(args.input.clone(), load_clip(&args.input, rate)?)];
    if let Some(other) = &args.compare {
        clips.push((other.clone(), load_clip(other, rate)?));
    }
    let duration = clips
        .iter()
        .map(|(_, c)| c.timeline().duration())
        .fold(0.0, f64::max);
    let titles = titles(&clips.iter().map(|(p, _)| p.as_path()).collect::<Vec<_>>());
    let panels = clips.len() as u32;

    let bytes = if sheet {
        let (cols, rows) = if panels == 1 {
            SHEET_SINGLE
        } else {
            SHEET_COMPARE
        };
        let times: Vec<f64> = (0..cols * rows)
            .map(|i| duration * f64::from(i) / f64::from(cols * rows - 1))
            .collect();
        let figures = figures(&clips, &titles, &times);
        let (w, h) = args.size.unwrap_or((1200, 900));
        contact_sheet(&figures, &times, (w, h), (cols, rows), args.labels)?
    } else {
        let delay = delay.unwrap_or(4);
        let step = f64::from(delay) / 100.0;
        let frames = (duration / step).floor() as usize + 1;
        let times: Vec<f64> = (0..frames).map(|i| i as f64 * step).collect();
        let figures = figures(&clips, &titles, &times);
        let (w, h) = args.size.unwrap_or((480 * panels, 480));
        animation(&figures, &times, (w, h), delay, args.labels)?
    };
    let inputs: Vec<PathBuf> = clips.iter().map(|(p, _)| p.clone()).collect();
    write_file(&args.output, &inputs, |w| Ok(w.write_all(&bytes)?))
}

/// Panel titles: the files' names, or their paths when the names are the same.
fn titles(paths: &[&Path]) -> Vec<String> {
    let name = |p: &Path| {
        p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    };
    let names: Vec<String> = paths.iter().map(|p| name(p)).collect();
    if names.len() == 2 && names[0] == names[1] {
        paths.iter().map(|p| p.display().to_string()).collect()
    } else {
        names
    }
}

fn figures(
    clips: &[(PathBuf, motionenc_core::Clip)],
    titles: &[String],
    times: &[f64],
) -> Vec<Figure> {
    clips
        .iter()
        .zip(titles)
        .map(|((_, clip), title)| Figure::new(title.clone(), clip, times, None))
        .collect()
}

fn blank(w: u32, h: u32) -> anyhow::Result<Pixmap> {
    let mut pixmap = Pixmap::new(w, h).with_context(|| format!("cannot make a {w}x{h} picture"))?;
    pixmap.fill(Color::WHITE);
    Ok(pixmap)
}

/// The figures of a picture side by side, the camera they share and how they are labelled.
struct Scene<'a> {
    figures: &'a [Figure],
    camera: Camera,
    panel_width: u32,
    panel_height: u32,
    joint_names: bool,
    font: ab_glyph::FontRef<'static>,
}

impl<'a> Scene<'a> {
    /// A scene of `figures` in panels of `panel_width` x `panel_height`.
    fn new(figures: &'a [Figure], panel_width: u32, panel_height: u32, joint_names: bool) -> Self {
        Scene {
            figures,
            camera: Camera::fit(figures, panel_width, panel_height),
            panel_width,
            panel_height,
            joint_names,
            font: text::font(),
        }
    }

    /// Draws moment `frame` (at `time`) of every figure, the first panel's top-left at
    /// `origin`, with the figures' titles when `titles`.
    fn draw(&self, pixmap: &mut Pixmap, origin: (f32, f32), frame: usize, time: f64, titles: bool) {
        for (i, figure) in self.figures.iter().enumerate() {
            let labels = Labels {
                title: titles.then_some(figure.title.as_str()),
                time: (i == 0).then_some(time),
                joint_names: self.joint_names,
            };
            let x = origin.0 + (i as u32 * self.panel_width) as f32;
            draw_panel(
                pixmap,
                (x, origin.1),
                &self.camera,
                figure,
                frame,
                &labels,
                &self.font,
            );
            if i > 0 {
                // A thin line between the figures (over the panel's edge), so the two floors do not
                // run together.
                let mut paint = tiny_skia::Paint::default();
                paint.set_color(Color::from_rgba8(225, 225, 222, 255));
                if let Some(rect) =
                    tiny_skia::Rect::from_xywh(x, origin.1, 1.0, self.panel_height as f32)
                {
                    pixmap.fill_rect(rect, &paint, tiny_skia::Transform::identity(), None);
                }
            }
        }
    }
}

/// An animated GIF, looping, one frame per time.
fn animation(
    figures: &[Figure],
    times: &[f64],
    (w, h): (u32, u32),
    delay: u16,
    joint_names: bool,
) -> anyhow::Result<Vec<u8>> {
    let (gw, gh) = (u16::try_from(w)?, u16::try_from(h)?);
    let scene = Scene::new(figures, w / figures.len() as u32, h, joint_names);
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, gw, gh, &[])?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        for (f, t) in times.iter().enumerate() {
            let mut pixmap = blank(w, h)?;
            scene.draw(&mut pixmap, (0.0, 0.0), f, *t, true);
            let mut rgba = pixmap.take();
            let mut frame = gif::Frame::from_rgba_speed(gw, gh, &mut rgba, 10);
            frame.delay = delay;
            encoder.write_frame(&frame)?;
        }
    }
    Ok(out)
}

/// A PNG of `cols x rows` moments, with the titles once on top.
fn contact_sheet(
    figures: &[Figure],
    times: &[f64],
    (w, h): (u32, u32),
    (cols, rows): (u32, u32),
    joint_names: bool,
) -> anyhow::Result<Vec<u8>> {
    let header = (h / 24).clamp(18, 40);
    let cell_w = w / cols;
    let cell_h = (h - header) / rows;
    let scene = Scene::new(figures, cell_w / figures.len() as u32, cell_h, joint_names);
    let font = &scene.font;
    let mut pixmap = blank(w, h)?;
    let heading = match figures {
        [one] => one.title.clone(),
        [left, right, ..] => format!("left: {}   right: {}", left.title, right.title),
        [] => String::new(),
    };
    let size = header as f32 * 0.6;
    let heading = text::elide(font, size, w as f32 - 16.0, &heading);
    text::draw(
        &mut pixmap,
        font,
        &text::Style {
            size,
            align: Align::Centre,
            color: Color::BLACK,
            halo: None,
        },
        (w as f32 * 0.5, header as f32 * 0.75),
        &heading,
    );
    for (i, t) in times.iter().enumerate() {
        let (c, r) = (i as u32 % cols, i as u32 / cols);
        let origin = ((c * cell_w) as f32, (header + r * cell_h) as f32);
        scene.draw(&mut pixmap, origin, i, *t, false);
    }
    // Cell borders, so moments do not run into each other.
    let mut paint = tiny_skia::Paint::default();
    paint.set_color(Color::from_rgba8(110, 110, 110, 255));
    for c in 1..cols {
        if let Some(r) = tiny_skia::Rect::from_xywh(
            (c * cell_w) as f32,
            header as f32,
            2.0,
            (rows * cell_h) as f32,
        ) {
            pixmap.fill_rect(r, &paint, tiny_skia::Transform::identity(), None);
        }
    }
    for r in 0..=rows {
        if let Some(rect) =
            tiny_skia::Rect::from_xywh(0.0, (header + r * cell_h) as f32, w as f32, 2.0)
        {
            pixmap.fill_rect(rect, &paint, tiny_skia::Transform::identity(), None);
        }
    }
    pixmap.encode_png().context("cannot encode the PNG")
}
