//! `motionenc plot`: the fitted curves of a few feature dimensions of a `.mcurve` over time,
//! with the per-frame values they were fitted to (from `--against`, the source clip) as dots
//! and a windows file's window boundaries marked: the picture that shows what the encoding
//! did. Error-bounded tracks are drawn in the same joint-space features, sampled from the
//! tracks as a reader samples them.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use motionenc_core::curve::Curve;
use motionenc_core::features::FeatureLayout;
use motionenc_core::Mcurve;
use motionenc_core::{Sampler, Timeline};
use motionenc_core::{Space, WindowFile};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::files::extension;
use crate::input::read_clip;
use crate::output::write_file;
use crate::text::FONT_BYTES;

/// Plot the fitted curves of a curve file against the frames they were fitted to.
#[derive(clap::Args)]
pub struct PlotArgs {
    /// The curve file (.mcurve).
    pub input: PathBuf,
    /// The picture to write: `.svg` or `.png`.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Feature dimensions to plot, comma-separated (6D rotation components of each moving
    /// joint, then its scaled translations; for track files, the joints that move in it).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    pub dims: Vec<usize>,
    /// The clip the file was encoded from: its frames' feature values are drawn as dots.
    #[arg(long)]
    pub against: Option<PathBuf>,
    /// Size of the picture, e.g. `1000x700` (default: 1000 wide, 240 per dimension).
    #[arg(long, value_parser = crate::picture::parse_size)]
    pub size: Option<(u32, u32)>,
}

/// Curve samples per source frame: enough for the curve to look smooth between the dots.
const SAMPLES_PER_FRAME: usize = 8;
/// At most this many dimensions in one picture (each gets its own panel).
const MAX_DIMS: usize = 12;

/// The name of feature dimension `d` of `layout`, e.g. `LeftArm rot6d[2]` or `Hips pos.y`.
fn dim_name(layout: &FeatureLayout, d: usize) -> String {
    let joints = layout.skeleton.joints();
    let rotations = 6 * layout.rotation_joints.len();
    if d < rotations {
        let joint = &joints[layout.rotation_joints[d / 6]].name;
        format!("{joint} rot6d[{}]", d % 6)
    } else {
        let k = d - rotations;
        let joint = &joints[layout.translation_joints[k / 3]].name;
        format!("{joint} pos.{}", ["x", "y", "z"][k % 3])
    }
}

/// The name of dimension `d` of a latent-space file: the four global channels, then the
/// latent code.
fn latent_dim_name(d: usize) -> String {
    match d {
        0..=2 => format!("root pos.{} / size", ["x", "y", "z"][d]),
        3 => "heading (rad)".into(),
        _ => format!("latent[{}]", d - 4),
    }
}

/// The values to draw: per dimension, the curve sampled densely and (with a source clip)
/// the frames' own values.
struct Series {
    name: String,
    curve: Vec<(f64, f64)>,
    frames: Vec<(f64, f64)>,
}

/// What a file holds, as plot draws it: the feature dimensions of a layout (or a latent
/// file's), sampled from the windows' curves or from the tracks through the sampler.
struct Drawn {
    layout: FeatureLayout,
    latent: bool,
    dims: usize,
    frames: usize,
    span: (f64, f64),
    /// The windows' boundaries (none for tracks).
    boundaries: Vec<f64>,
    /// The encoding, for the title.
    label: String,
    curves: Curves,
}

enum Curves {
    Windows(motionenc_core::curve::Piecewise),
    Tracks(Box<Sampler>),
}

impl Drawn {
    fn windows(file: WindowFile, path: &Path) -> anyhow::Result<Drawn> {
        let curves = file
            .curves()
            .with_context(|| format!("{}: cannot rebuild the curves", path.display()))?;
        let boundaries = file
            .windows
            .iter()
            .map(|w| w.domain.start)
            .chain(file.windows.last().map(|w| w.domain.end))
            .collect();
        Ok(Drawn {
            latent: matches!(file.space, Space::Latent { .. }),
            dims: file.dims(),
            frames: file.timeline.len(),
            span: file.timeline.span(),
            boundaries,
            label: format!("{}, {} windows", file.encoding.label(), file.windows.len()),
            layout: file.layout,
            curves: Curves::Windows(curves),
        })
    }

    /// Error-bounded tracks, drawn as the joint-space features of the poses they sample to
    /// (the layout of the joints that move in the file).
    fn tracks(path: &Path) -> anyhow::Result<Drawn> {
        let sampler = Sampler::open(path)?;
        let timeline = sampler.timeline().clone();
        let decoded = sampler
            .clip(&timeline)
            .with_context(|| format!("{}: cannot decode", path.display()))?;
        let layout = FeatureLayout::for_clip(&decoded);
        Ok(Drawn {
            latent: false,
            dims: layout.dims(),
            frames: timeline.len(),
            span: timeline.span(),
            boundaries: Vec::new(),
            label: "error-bounded tracks".into(),
            layout,
            curves: Curves::Tracks(Box::new(sampler)),
        })
    }

    /// The values of every dimension at `times`, time-major.
    fn sample(&self, times: &[f64]) -> anyhow::Result<Vec<f64>> {
        Ok(match &self.curves {
            Curves::Windows(curves) => {
                let mut out = vec![0.0; times.len() * self.dims];
                for (t, z) in times.iter().zip(out.chunks_exact_mut(self.dims)) {
                    curves.sample_clamped(*t, z);
                }
                out
            }
            Curves::Tracks(sampler) => {
                let dense = sampler.clip(&Timeline::variable(times.to_vec())?)?;
                self.layout.encode_clip(&dense)
            }
        })
    }
}

pub fn run(args: PlotArgs) -> anyhow::Result<()> {
    let svg = match extension(&args.output).as_str() {
        "svg" => true,
        "png" => false,
        _ => bail!(
            "{}: unsupported plot format (expected a file ending in .svg or .png)",
            args.output.display()
        ),
    };
    let drawn = match Mcurve::read(&args.input)? {
        Mcurve::Windows(file) => Drawn::windows(file, &args.input)?,
        Mcurve::Tracks(_) => Drawn::tracks(&args.input)?,
    };
    let dims = drawn.dims;
    if args.dims.is_empty() || args.dims.len() > MAX_DIMS {
        bail!("--dims: give 1 to {MAX_DIMS} dimensions");
    }
    if let Some(bad) = args.dims.iter().find(|&&d| d >= dims) {
        bail!(
            "--dims: dimension {bad} does not exist (the file has {dims}, 0 to {})",
            dims - 1
        );
    }
    let source = match &args.against {
        Some(path) => {
            let clip = read_clip(path)?;
            if !clip.skeleton().same_topology(&drawn.layout.skeleton) {
                bail!(
                    "{}: not the skeleton {} was encoded from",
                    path.display(),
                    args.input.display()
                );
            }
            Some(clip)
        }
        None => None,
    };

    // Dense samples over the encoded span.
    let (start, end) = drawn.span;
    let n = (drawn.frames * SAMPLES_PER_FRAME).max(2);
    let times: Vec<f64> = (0..n)
        .map(|i| start + (end - start) * i as f64 / (n - 1) as f64)
        .collect();
    let dense = drawn.sample(&times)?;
    let mut series: Vec<Series> = args
        .dims
        .iter()
        .map(|&d| Series {
            name: if drawn.latent {
                latent_dim_name(d)
            } else {
                dim_name(&drawn.layout, d)
            },
            curve: (0..n).map(|i| (times[i], dense[i * dims + d])).collect(),
            frames: Vec::new(),
        })
        .collect();
    if let Some(clip) = &source {
        let values = if drawn.latent {
            // The latent codes of the source, through the embedded model (the one `encode`
            // uses by default).
            let model = crate::model::load(None)?;
            model.latent_trajectory(clip, &drawn.layout)?.0
        } else {
            drawn.layout.encode_clip(clip)
        };
        for f in 0..clip.frames() {
            let t = clip.timeline().time(f);
            for (s, &d) in series.iter_mut().zip(&args.dims) {
                s.frames.push((t, values[f * dims + d]));
            }
        }
    }
    let title = format!(
        "{} ({}){}",
        args.input
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        drawn.label,
        if source.is_some() {
            ""
        } else {
            ": curves only, pass --against to see the frames"
        }
    );
    let boundaries = &drawn.boundaries;
    let size = args.size.unwrap_or((1000, 60 + 240 * series.len() as u32));

    let inputs: Vec<PathBuf> = std::iter::once(args.input.clone())
        .chain(args.against.clone())
        .collect();
    // Both backends measure text with the font (the SVG names it for the viewer).
    register_font();
    if svg {
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
            draw(&root, &title, &series, boundaries, (start, end))?;
            root.present().context("cannot draw the plot")?;
        }
        write_file(&args.output, &inputs, |w| Ok(w.write_all(text.as_bytes())?))
    } else {
        let (w, h) = size;
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
            draw(&root, &title, &series, boundaries, (start, end))?;
            root.present().context("cannot draw the plot")?;
        }
        let rgba: Vec<u8> = rgb
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect();
        let pixmap = tiny_skia::Pixmap::from_vec(
            rgba,
            tiny_skia::IntSize::from_wh(w, h).context("empty picture")?,
        )
        .context("cannot make the picture")?;
        let png = pixmap.encode_png().context("cannot encode the PNG")?;
        write_file(&args.output, &inputs, |w| Ok(w.write_all(&png)?))
    }
}

/// plotters lays text out with a registered font: the bundled one, registered once.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bundled font is checked by the text module's tests.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
    });
}

/// Decimals that tell ticks `step` apart.
fn decimals(step: f64) -> usize {
    if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 8.0) as usize + 1
    } else {
        2
    }
}

/// One panel per series, stacked, sharing the time axis.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[Series],
    boundaries: &[f64],
    (start, end): (f64, f64),
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let failed =
        |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("cannot draw the plot: {e}");
    root.fill(&WHITE).map_err(failed)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(failed)?;
    let curve_color = RGBColor(40, 100, 200);
    let dot_color = RGBColor(30, 30, 30);
    let window_color = RGBColor(200, 120, 40);

    // The legend, on its own row so it covers no data.
    let (legend, root) = root.split_vertically(26);
    let font: TextStyle = ("sans-serif", 13).into();
    let mut x = 70;
    let y = 13;
    let entry = |x: &mut i32, label: &str| -> anyhow::Result<()> {
        legend
            .draw(&Text::new(label.to_owned(), (*x + 22, y - 7), font.clone()))
            .map_err(failed)?;
        *x += 22 + legend.estimate_text_size(label, &font).map_err(failed)?.0 as i32 + 24;
        Ok(())
    };
    legend
        .draw(&PathElement::new(
            [(x, y), (x + 16, y)],
            curve_color.stroke_width(2),
        ))
        .map_err(failed)?;
    entry(&mut x, "fitted curve")?;
    if series.iter().any(|s| !s.frames.is_empty()) {
        legend
            .draw(&Circle::new((x + 8, y), 3, dot_color.filled()))
            .map_err(failed)?;
        entry(&mut x, "frames it was fitted to")?;
    }
    if !boundaries.is_empty() {
        legend
            .draw(&PathElement::new(
                [(x + 8, y - 7), (x + 8, y + 7)],
                window_color,
            ))
            .map_err(failed)?;
        entry(&mut x, "window boundaries")?;
    }

    let panels = root.split_evenly((series.len(), 1));
    for (i, (panel, s)) in panels.iter().zip(series).enumerate() {
        let (lo, hi) = s
            .curve
            .iter()
            .chain(&s.frames)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, v)| {
                (lo.min(*v), hi.max(*v))
            });
        let pad = ((hi - lo) * 0.08).max(1e-3);
        let last = i + 1 == series.len();
        let mut chart = ChartBuilder::on(panel)
            .margin(8)
            .x_label_area_size(if last { 36 } else { 18 })
            .y_label_area_size(60)
            .caption(&s.name, ("sans-serif", 15))
            .build_cartesian_2d(start..end, (lo - pad)..(hi + pad))
            .map_err(failed)?;
        let mut mesh = chart.configure_mesh();
        let decimals = decimals((hi - lo) / 5.0);
        let label = move |v: &f64| {
            // Ticks at a rounding error from zero would read `-0.00`.
            let v = if v.abs() < 1e-9 { 0.0 } else { *v };
            format!("{v:.decimals$}")
        };
        mesh.light_line_style(RGBColor(238, 238, 238))
            .y_labels(5)
            .y_label_formatter(&label)
            .label_style(("sans-serif", 12));
        if last {
            mesh.x_desc("time (s)");
        }
        mesh.draw().map_err(failed)?;
        for &b in boundaries {
            let style = ShapeStyle::from(window_color.mix(0.7)).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(
                    [(b, lo - pad), (b, hi + pad)],
                    4,
                    3,
                    style,
                ))
                .map_err(failed)?;
        }
        chart
            .draw_series(LineSeries::new(
                s.curve.iter().copied(),
                curve_color.stroke_width(2),
            ))
            .map_err(failed)?;
        if !s.frames.is_empty() {
            chart
                .draw_series(
                    s.frames
                        .iter()
                        .map(|&(t, v)| Circle::new((t, v), 2, dot_color.filled())),
                )
                .map_err(failed)?;
        }
    }
    Ok(())
}
