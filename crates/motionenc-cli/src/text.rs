//! Text on pictures, with the bundled Noto Mono font (SIL Open Font License, `assets/fonts`):
//! labels must read the same on every machine, so no system font is looked up.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use tiny_skia::{Color, Pixmap};

/// The bundled font file.
pub const FONT_BYTES: &[u8] = include_bytes!("../assets/fonts/NotoMono-Regular.ttf");

/// The bundled font.
pub fn font() -> FontRef<'static> {
    // The bytes are compiled in and checked by the tests: parsing cannot fail at run time.
    FontRef::try_from_slice(FONT_BYTES).expect("bundled font parses")
}

/// Where a text is anchored horizontally.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    Left,
    Centre,
    Right,
}

/// Width of `text` in pixels at `size`.
#[must_use]
pub fn width(font: &FontRef<'_>, size: f32, text: &str) -> f32 {
    let scaled = font.as_scaled(PxScale::from(size));
    let mut w = 0.0;
    let mut previous = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            w += scaled.kern(p, id);
        }
        w += scaled.h_advance(id);
        previous = Some(id);
    }
    w
}

/// `text`, shortened in the middle with `...` until it is at most `max_width` pixels wide (the
/// ends of file names say the most).
#[must_use]
pub fn elide(font: &FontRef<'_>, size: f32, max_width: f32, text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut keep = chars.len();
    let mut out = String::from(text);
    while keep > 2 && width(font, size, &out) > max_width {
        keep -= 1;
        let head = keep / 2;
        let tail = keep - head;
        out = chars[..head]
            .iter()
            .chain(['.'; 3].iter())
            .chain(&chars[chars.len() - tail..])
            .collect();
    }
    out
}

/// How a text looks.
#[derive(Clone, Copy, Debug)]
pub struct Style {
    /// Height in pixels.
    pub size: f32,
    pub align: Align,
    pub color: Color,
    /// A one-pixel outline behind the text, so labels stay readable over lines.
    pub halo: Option<Color>,
}

/// Draws `text` with its baseline at `y`, anchored at `x` by the style's alignment, blending
/// its colour over the pixmap by each pixel's glyph coverage.
pub fn draw(
    pixmap: &mut Pixmap,
    font: &FontRef<'_>,
    style: &Style,
    (x, y): (f32, f32),
    text: &str,
) {
    let Style {
        size,
        align,
        color,
        halo,
    } = *style;
    let start = match align {
        Align::Left => x,
        Align::Centre => x - 0.5 * width(font, size, text),
        Align::Right => x - width(font, size, text),
    };
    if let Some(halo) = halo {
        for (dx, dy) in [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)] {
            glyphs(pixmap, font, size, (start + dx, y + dy), halo, text);
        }
    }
    glyphs(pixmap, font, size, (start, y), color, text);
}

fn glyphs(
    pixmap: &mut Pixmap,
    font: &FontRef<'_>,
    size: f32,
    (x, y): (f32, f32),
    color: Color,
    text: &str,
) {
    let scale = PxScale::from(size);
    let scaled = font.as_scaled(scale);
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    let mut caret = x;
    let mut previous = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            caret += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(scale, ab_glyph::point(caret, y));
        caret += scaled.h_advance(id);
        previous = Some(id);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue;
        };
        let bounds = outline.px_bounds();
        let pixels = pixmap.pixels_mut();
        outline.draw(|gx, gy, coverage| {
            let px = bounds.min.x as i64 + i64::from(gx);
            let py = bounds.min.y as i64 + i64::from(gy);
            if px < 0 || py < 0 || px >= w || py >= h {
                return;
            }
            let i = (py * w + px) as usize;
            pixels[i] = blend(pixels[i], color, coverage);
        });
    }
}

/// Source-over blend of `color` at `coverage` onto a premultiplied pixel.
#[inline]
fn blend(
    dst: tiny_skia::PremultipliedColorU8,
    color: Color,
    coverage: f32,
) -> tiny_skia::PremultipliedColorU8 {
    let a = (color.alpha() * coverage.clamp(0.0, 1.0)).clamp(0.0, 1.0);
    let mix = |s: f32, d: u8| (s * a * 255.0 + f32::from(d) * (1.0 - a)).round() as u8;
    let out_a = (a * 255.0 + f32::from(dst.alpha()) * (1.0 - a)).round() as u8;
    let (r, g, b) = (
        mix(color.red(), dst.red()).min(out_a),
        mix(color.green(), dst.green()).min(out_a),
        mix(color.blue(), dst.blue()).min(out_a),
    );
    tiny_skia::PremultipliedColorU8::from_rgba(r, g, b, out_a).unwrap_or(dst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_font_draws_dark_pixels_where_the_text_is() {
        let font = font();
        let mut pixmap = Pixmap::new(120, 30).unwrap();
        pixmap.fill(Color::WHITE);
        let style = Style {
            size: 16.0,
            align: Align::Left,
            color: Color::BLACK,
            halo: None,
        };
        draw(&mut pixmap, &font, &style, (4.0, 20.0), "t = 1.5 s");
        let dark = |x0: u32, x1: u32| {
            (x0..x1)
                .flat_map(|x| (0..30).map(move |y| (x, y)))
                .filter(|&(x, y)| pixmap.pixel(x, y).unwrap().red() < 100)
                .count()
        };
        let w = width(&font, 16.0, "t = 1.5 s");
        // A monospaced font: 9 equal advances, about half the pixel height each.
        let one = width(&font, 16.0, "t");
        assert!(
            (w - 9.0 * one).abs() < 0.01 && (7.0..10.0).contains(&one),
            "{w} {one}"
        );
        assert!(dark(4, 4 + w as u32) > 40);
        assert_eq!(dark(4 + w as u32 + 2, 120), 0);
    }

    #[test]
    fn elided_text_fits_and_keeps_both_ends() {
        let font = font();
        let name = "bandai-raise-up-both-hands_active_033.bvh";
        let short = elide(&font, 12.0, 150.0, name);
        assert!(width(&font, 12.0, &short) <= 150.0);
        assert!(
            short.starts_with("bandai") && short.ends_with("033.bvh") && short.contains("..."),
            "{short}"
        );
        assert_eq!(elide(&font, 12.0, 1000.0, name), name);
    }
}
