//! End-to-end tests of `motionenc render` (and `plot`): the pictures decode, have the asked
//! size and timing, and show a figure that moves.

use std::path::{Path, PathBuf};

mod common;
use common::{assert_each_refused, example, motionenc};

fn run(args: &[&std::ffi::OsStr]) {
    let out = motionenc().args(args).output().expect("run motionenc");
    assert!(
        out.status.success(),
        "motionenc {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Decoded GIF frames as RGBA, and each frame's delay (1/100 s).
fn gif_frames(path: &Path) -> (u16, u16, Vec<(Vec<u8>, u16)>) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let (w, h) = (decoder.width(), decoder.height());
    let mut frames = Vec::new();
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((frame.width, frame.height), (w, h));
        frames.push((frame.buffer.to_vec(), frame.delay));
    }
    (w, h, frames)
}

/// Pixels of the bones' side colours (strongly blue or red), i.e. the figure itself.
fn figure_pixels(rgba: &[u8]) -> usize {
    rgba.chunks_exact(4)
        .filter(|p| {
            let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
            (b - r > 80 && b - g > 40) || (r - b > 80 && r - g > 60)
        })
        .count()
}

#[test]
fn gif_of_a_walk_has_the_rate_size_and_a_moving_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let gif = tmp.path().join("walk.gif");
    let input = example("m21-walk.bvh");
    run(&[
        "render".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        gif.as_os_str(),
        "--fps".as_ref(),
        "20".as_ref(),
        "--size".as_ref(),
        "320x240".as_ref(),
    ]);
    let clip = motionenc_core::formats::bvh::read(&input).unwrap();
    let (w, h, frames) = gif_frames(&gif);
    assert_eq!((w, h), (320, 240));
    let expected = (clip.timeline().duration() / 0.05).floor() as usize + 1;
    assert_eq!(frames.len(), expected);
    assert!(frames.iter().all(|(_, delay)| *delay == 5));
    for (i, (rgba, _)) in frames.iter().enumerate() {
        assert!(figure_pixels(rgba) > 200, "frame {i} shows no figure");
    }
    let first = &frames[0].0;
    let last = &frames[frames.len() - 1].0;
    let changed = first
        .chunks_exact(4)
        .zip(last.chunks_exact(4))
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 1000,
        "the figure does not move ({changed} pixels differ)"
    );
}

#[test]
fn compare_gif_shows_two_figures_side_by_side() {
    let tmp = tempfile::tempdir().unwrap();
    let gif = tmp.path().join("cmp.gif");
    let a = example("bandai-raise-up-both-hands_active_033.bvh");
    let b = example("m21-walk.bvh");
    run(&[
        "render".as_ref(),
        a.as_os_str(),
        "--compare".as_ref(),
        b.as_os_str(),
        "-o".as_ref(),
        gif.as_os_str(),
        "--labels".as_ref(),
    ]);
    let (w, h, frames) = gif_frames(&gif);
    assert_eq!((w, h), (960, 480));
    // Each half has a figure in it.
    let (rgba, _) = &frames[frames.len() / 2];
    let half = |left: bool| -> Vec<u8> {
        rgba.chunks_exact(4 * w as usize)
            .flat_map(|row| {
                let (l, r) = row.split_at(row.len() / 2);
                if left { l } else { r }.to_vec()
            })
            .collect()
    };
    assert!(figure_pixels(&half(true)) > 200);
    assert!(figure_pixels(&half(false)) > 200);
    let _ = h;
}

#[test]
fn png_contact_sheet_decodes_at_the_asked_size() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("sheet.png");
    let input = example("cmu-131_01.bvh");
    run(&[
        "render".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
        "--size".as_ref(),
        "800x600".as_ref(),
    ]);
    let sheet = tiny_skia::Pixmap::load_png(&png).unwrap();
    assert_eq!((sheet.width(), sheet.height()), (800, 600));
    assert!(figure_pixels(sheet.data()) > 12 * 50);
}

#[test]
fn render_refuses_bad_sizes_and_formats_with_one_error_line() {
    assert_each_refused(
        "render",
        &example("m21-walk.bvh"),
        &[
            (vec!["-o", "x.jpg"], "unsupported picture format"),
            (vec!["-o", "x.gif", "--size", "12x9000"], "out of range"),
            (vec!["-o", "x.gif", "--size", "big"], "WIDTHxHEIGHT"),
            (
                vec!["-o", "x.gif", "--fps", "0"],
                "--fps must be a positive",
            ),
        ],
    );
}

/// A curve file of the bundled walk in the paper's fixed-shape windows (what `plot` draws),
/// encoded by the CLI, in `dir`.
fn encoded_walk(dir: &Path) -> (PathBuf, PathBuf) {
    let input = example("m21-walk.bvh");
    let curves = dir.join("walk.mcurve");
    run(&[
        "encode".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        curves.as_os_str(),
        "--encoding".as_ref(),
        "bezier".as_ref(),
    ]);
    (input, curves)
}

/// Plots `dims` of `curves` against `input` into `svg`: the SVG's text, and the input's frames.
fn plot_against(curves: &Path, input: &Path, dims: &str, svg: &Path) -> (String, usize) {
    run(&[
        "plot".as_ref(),
        curves.as_os_str(),
        "-o".as_ref(),
        svg.as_os_str(),
        "--dims".as_ref(),
        dims.as_ref(),
        "--against".as_ref(),
        input.as_os_str(),
    ]);
    let text = std::fs::read_to_string(svg).unwrap();
    let frames = motionenc_core::formats::bvh::read(input).unwrap().frames();
    (text, frames)
}

/// The size of the PNG at `path`, and how many of its pixels are the curves' blue.
fn blue_pixels(path: &Path) -> ((u32, u32), usize) {
    let picture = tiny_skia::Pixmap::load_png(path).unwrap();
    let blue = picture
        .pixels()
        .iter()
        .filter(|p| p.blue() > 150 && p.red() < 100)
        .count();
    ((picture.width(), picture.height()), blue)
}

#[test]
fn plot_draws_every_frame_as_a_dot_and_the_curves_in_svg_and_png() {
    let tmp = tempfile::tempdir().unwrap();
    let (input, curves) = encoded_walk(tmp.path());
    let svg = tmp.path().join("plot.svg");
    let (text, frames) = plot_against(&curves, &input, "0,5,120", &svg);
    // One dot per frame and dimension, plus the legend's.
    assert_eq!(text.matches("<circle").count(), 3 * frames + 1);
    assert!(text.contains("Hips rot6d[0]") && text.contains("Hips rot6d[5]"));
    assert!(
        text.contains("Hips pos.x"),
        "dim 120 is the hips' translation"
    );
    assert!(text.contains("window boundaries") && text.contains("time (s)"));
    // One fitted polyline per dimension, in the curve colour (the legend's swatch is a fourth).
    let curves_drawn = text
        .matches(r##"<polyline fill="none" opacity="1" stroke="#2864C8""##)
        .count();
    assert_eq!(curves_drawn, 4);

    let png = tmp.path().join("plot.png");
    run(&[
        "plot".as_ref(),
        curves.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
        "--size".as_ref(),
        "700x500".as_ref(),
    ]);
    let (size, blue) = blue_pixels(&png);
    assert_eq!(size, (700, 500));
    assert!(
        blue > 500,
        "the fitted curves are drawn ({blue} blue pixels)"
    );
}

#[test]
fn plot_refuses_missing_dims_and_foreign_clips() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, curves) = encoded_walk(tmp.path());
    let other = example("cmu-131_01.bvh");
    for (extra, message) in [
        (vec!["--dims", "500"], "does not exist"),
        (
            vec!["--against", other.to_str().unwrap()],
            "not the skeleton",
        ),
    ] {
        let out = motionenc()
            .arg("plot")
            .arg(&curves)
            .arg("-o")
            .arg(tmp.path().join("p.svg"))
            .args(&extra)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.starts_with("error: ") && stderr.contains(message),
            "{stderr}"
        );
    }
}

/// The default file, error-bounded tracks, is drawn too: its tracks as sampled, every frame
/// of the source a dot, and no windows to mark.
#[test]
fn plot_draws_a_track_file_against_its_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let input = example("m21-walk.bvh");
    let tracks = example("m21-walk.mcurve");
    let svg = tmp.path().join("tracks.svg");
    let (text, frames) = plot_against(&tracks, &input, "0,1,2", &svg);
    assert_eq!(text.matches("<circle").count(), 3 * frames + 1);
    assert!(text.contains("error-bounded tracks") && text.contains("Hips rot6d[0]"));
    assert!(!text.contains("window boundaries"));
    let png = tmp.path().join("tracks.png");
    run(&[
        "plot".as_ref(),
        tracks.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
    ]);
    let (_, blue) = blue_pixels(&png);
    assert!(blue > 500, "the tracks are drawn ({blue} blue pixels)");
}
