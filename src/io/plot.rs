//! A small log-log line plot written as PNG, for the convergence tool.
//!
//! Drawn directly into an sRGB buffer (written by the PNG codec of
//! [`crate::io::image`]); text
//! is rasterized with `ab_glyph` from the bundled DejaVu Sans font
//! (`assets/fonts/`, Bitstream Vera licence), so no system font or
//! font library is needed.

use super::ImageError;
use super::image::write_png_rgb8 as write_rgb8;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use std::path::Path;

/// The bundled font.
static FONT_DATA: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// One data series: a name for the legend and its (x, y) points (both
/// positive; non-positive or non-finite points are skipped).
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// An optional fitted line `log y = slope·log x + intercept` (natural
    /// logs), drawn dashed over the points' x range.
    pub fit: Option<(f64, f64)>,
}

/// A log-log plot.
#[derive(Clone, Debug)]
pub struct LogLogPlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Image size, pixels.
    pub width: u32,
    pub height: u32,
}

/// Series colours (Okabe–Ito, colour-blind safe).
const COLORS: [[u8; 3]; 8] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
    [0, 0, 0],
    [240, 228, 66],
];

struct Canvas {
    w: u32,
    h: u32,
    px: Vec<[f32; 3]>,
}

impl Canvas {
    fn new(w: u32, h: u32) -> Self {
        Self {
            w,
            h,
            px: vec![[1.0; 3]; (w * h) as usize],
        }
    }

    /// Blends `color` (sRGB bytes) over pixel `(x, y)` with coverage `a`.
    fn blend(&mut self, x: i64, y: i64, color: [u8; 3], a: f32) {
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 || a <= 0.0 {
            return;
        }
        let a = a.min(1.0);
        let p = &mut self.px[(y as u32 * self.w + x as u32) as usize];
        for c in 0..3 {
            p[c] = p[c] * (1.0 - a) + color[c] as f32 / 255.0 * a;
        }
    }

    /// An anti-aliased disk of radius `r` at `(cx, cy)`.
    fn disk(&mut self, cx: f64, cy: f64, r: f64, color: [u8; 3]) {
        let (x0, x1) = ((cx - r - 1.0).floor() as i64, (cx + r + 1.0).ceil() as i64);
        let (y0, y1) = ((cy - r - 1.0).floor() as i64, (cy + r + 1.0).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                self.blend(x, y, color, (r + 0.5 - d).clamp(0.0, 1.0) as f32);
            }
        }
    }

    /// A line of width `2·r` from a to b (coverage by distance to the
    /// segment); `dash` = (on, off) lengths in pixels, or none.
    fn line(
        &mut self,
        a: (f64, f64),
        b: (f64, f64),
        r: f64,
        color: [u8; 3],
        dash: Option<(f64, f64)>,
    ) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt().max(1e-9);
        let (x0, x1) = (
            (a.0.min(b.0) - r - 1.0).floor() as i64,
            (a.0.max(b.0) + r + 1.0).ceil() as i64,
        );
        let (y0, y1) = (
            (a.1.min(b.1) - r - 1.0).floor() as i64,
            (a.1.max(b.1) + r + 1.0).ceil() as i64,
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (qx, qy) = (x as f64 + 0.5 - a.0, y as f64 + 0.5 - a.1);
                let t = ((qx * dx + qy * dy) / (len * len)).clamp(0.0, 1.0);
                if let Some((on, off)) = dash
                    && (t * len) % (on + off) > on
                {
                    continue;
                }
                let d = ((qx - t * dx).powi(2) + (qy - t * dy).powi(2)).sqrt();
                self.blend(x, y, color, (r + 0.5 - d).clamp(0.0, 1.0) as f32);
            }
        }
    }

    fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, color: [u8; 3]) {
        for y in y0..y1 {
            for x in x0..x1 {
                self.blend(x, y, color, 1.0);
            }
        }
    }

    /// Draws `text` at size `size` px; `anchor` (0..1, 0..1) is the point
    /// of the text box placed at `(x, y)` (0,0 top-left, 1,1 bottom-right).
    #[allow(clippy::too_many_arguments)]
    fn text(
        &mut self,
        font: &FontRef,
        text: &str,
        x: f64,
        y: f64,
        size: f32,
        anchor: (f64, f64),
        color: [u8; 3],
    ) {
        let sf = font.as_scaled(PxScale::from(size));
        let mut width = 0.0f32;
        let mut prev = None;
        for ch in text.chars() {
            let id = sf.glyph_id(ch);
            if let Some(p) = prev {
                width += sf.kern(p, id);
            }
            width += sf.h_advance(id);
            prev = Some(id);
        }
        let height = sf.ascent() - sf.descent();
        let ox = x - anchor.0 * width as f64;
        let baseline = y - anchor.1 * height as f64 + sf.ascent() as f64;
        let mut pen = 0.0f32;
        let mut prev = None;
        for ch in text.chars() {
            let id = sf.glyph_id(ch);
            if let Some(p) = prev {
                pen += sf.kern(p, id);
            }
            let g =
                id.with_scale_and_position(size, ab_glyph::point(ox as f32 + pen, baseline as f32));
            if let Some(og) = font.outline_glyph(g) {
                let bb = og.px_bounds();
                og.draw(|gx, gy, c| {
                    self.blend(
                        bb.min.x as i64 + gx as i64,
                        bb.min.y as i64 + gy as i64,
                        color,
                        c,
                    );
                });
            }
            pen += sf.h_advance(id);
            prev = Some(id);
        }
    }

    fn to_rgb8(&self) -> Vec<u8> {
        self.px
            .iter()
            .flat_map(|p| p.iter().map(|&c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8))
            .collect()
    }
}

/// Powers of `base` covering `[lo, hi]` (exponents, inclusive).
fn decades(lo: f64, hi: f64, base: f64) -> (i32, i32) {
    let a = (lo.ln() / base.ln() + 1e-9).floor() as i32;
    let b = (hi.ln() / base.ln() - 1e-9).ceil() as i32;
    (a, b.max(a + 1))
}

/// Formats a power of ten compactly: 1e-3, 0.01, 0.1, 1, 10, 100, 1e3.
fn fmt_pow10(e: i32) -> String {
    match e {
        -2..=0 => format!("{}", 10f64.powi(e)),
        1..=2 => format!("{}", 10i64.pow(e as u32)),
        _ => format!("1e{e}"),
    }
}

/// The plot area and its log-log mapping.
#[derive(Clone, Copy)]
struct Axes {
    /// Decade exponents of the x axis (base 2) and the y axis (base 10).
    xe0: i32,
    xe1: i32,
    ye0: i32,
    ye1: i32,
    /// Natural logs of the axis ends.
    lx0: f64,
    lx1: f64,
    ly0: f64,
    ly1: f64,
    /// The plot area, pixels.
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
}

impl Axes {
    /// Data point → pixel position.
    fn map(&self, x: f64, y: f64) -> (f64, f64) {
        let Axes {
            lx0,
            lx1,
            ly0,
            ly1,
            left,
            right,
            top,
            bottom,
            ..
        } = *self;
        (
            left + (x.ln() - lx0) / (lx1 - lx0) * (right - left),
            bottom - (y.ln() - ly0) / (ly1 - ly0) * (bottom - top),
        )
    }
}

const GRID: [u8; 3] = [225, 225, 225];
const INK: [u8; 3] = [40, 40, 40];

impl LogLogPlot {
    /// The image size, pixels (at least 200 × 150).
    fn size(&self) -> (u32, u32) {
        (self.width.max(200), self.height.max(150))
    }

    /// Renders the plot to an 8-bit sRGB buffer (`width·height·3` bytes).
    pub fn render_rgb8(&self) -> Result<Vec<u8>, ImageError> {
        let font =
            FontRef::try_from_slice(FONT_DATA).map_err(|e| ImageError::Font(e.to_string()))?;
        let (w, h) = self.size();
        let mut cv = Canvas::new(w, h);
        let ax = self.axes(w, h)?;
        draw_grid(&mut cv, &font, &ax);
        self.draw_frame_and_labels(&mut cv, &font, &ax);
        self.draw_series(&mut cv, &font, &ax);
        Ok(cv.to_rgb8())
    }

    /// Axis ranges covering every positive finite point, in whole decades.
    fn axes(&self, w: u32, h: u32) -> Result<Axes, ImageError> {
        let pts = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        };
        if pts().next().is_none() {
            return Err(ImageError::NothingToPlot);
        }
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts() {
            xmin = xmin.min(x);
            xmax = xmax.max(x);
            ymin = ymin.min(y);
            ymax = ymax.max(y);
        }
        let (xe0, xe1) = decades(xmin, xmax, 2.0);
        let (ye0, ye1) = decades(ymin, ymax, 10.0);
        let (lx0, lx1) = (xe0 as f64 * 2f64.ln(), xe1 as f64 * 2f64.ln());
        let (ly0, ly1) = (ye0 as f64 * 10f64.ln(), ye1 as f64 * 10f64.ln());
        let (left, right, top, bottom) = (80.0, w as f64 - 230.0, 48.0, h as f64 - 58.0);
        Ok(Axes {
            xe0,
            xe1,
            ye0,
            ye1,
            lx0,
            lx1,
            ly0,
            ly1,
            left,
            right,
            top,
            bottom,
        })
    }

    /// The frame, the title and the axis labels.
    fn draw_frame_and_labels(&self, cv: &mut Canvas, font: &FontRef, ax: &Axes) {
        let Axes {
            left,
            right,
            top,
            bottom,
            ..
        } = *ax;
        let ink = INK;
        // Frame.
        cv.line((left, top), (right, top), 0.6, ink, None);
        cv.line((left, bottom), (right, bottom), 0.6, ink, None);
        cv.line((left, top), (left, bottom), 0.6, ink, None);
        cv.line((right, top), (right, bottom), 0.6, ink, None);
        cv.text(
            font,
            &self.title,
            (left + right) / 2.0,
            12.0,
            17.0,
            (0.5, 0.0),
            ink,
        );
        cv.text(
            font,
            &self.x_label,
            (left + right) / 2.0,
            bottom + 28.0,
            15.0,
            (0.5, 0.0),
            ink,
        );
        cv.text(font, &self.y_label, left, top - 6.0, 15.0, (0.0, 1.0), ink);
    }

    /// Each series: its fitted line (dashed), its polyline, its points and
    /// its legend entry.
    fn draw_series(&self, cv: &mut Canvas, font: &FontRef, ax: &Axes) {
        let Axes { right, top, .. } = *ax;
        let map = |x: f64, y: f64| ax.map(x, y);
        let ink = INK;
        for (k, s) in self.series.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let p: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
                .map(|&(x, y)| map(x, y))
                .collect();
            if let Some((slope, icpt)) = s.fit {
                let xs: Vec<f64> = s.points.iter().map(|q| q.0).filter(|x| *x > 0.0).collect();
                let (a, b) = (
                    xs.iter().cloned().fold(f64::MAX, f64::min),
                    xs.iter().cloned().fold(f64::MIN, f64::max),
                );
                if a < b {
                    let y = |x: f64| (slope * x.ln() + icpt).exp();
                    cv.line(map(a, y(a)), map(b, y(b)), 0.7, color, Some((6.0, 4.0)));
                }
            }
            for seg in p.windows(2) {
                cv.line(seg[0], seg[1], 1.2, color, None);
            }
            for &(x, y) in &p {
                cv.disk(x, y, 3.5, color);
            }
            // Legend entry.
            let ly = top + 10.0 + k as f64 * 24.0;
            let lx = right + 16.0;
            cv.rect(
                lx as i64,
                ly as i64 - 2,
                lx as i64 + 22,
                ly as i64 + 2,
                color,
            );
            cv.text(font, &s.label, lx + 30.0, ly, 14.0, (0.0, 0.5), ink);
        }
    }

    /// Renders and writes the plot as PNG, atomically.
    pub fn write_png(&self, path: &Path) -> Result<(), ImageError> {
        let rgb = self.render_rgb8()?;
        let (w, h) = self.size();
        write_rgb8(path, w, h, &rgb).map_err(|e| match e {
            ImageError::Write { path, message } => ImageError::WritePlot { path, message },
            other => other,
        })
    }
}

/// The grid lines, ticks and tick labels of both axes.
fn draw_grid(cv: &mut Canvas, font: &FontRef, ax: &Axes) {
    let Axes {
        xe0,
        xe1,
        ye0,
        ye1,
        left,
        right,
        top,
        bottom,
        ..
    } = *ax;
    let map = |x: f64, y: f64| ax.map(x, y);
    let (grid, ink) = (GRID, INK);
    for e in xe0..=xe1 {
        let (x, _) = map(2f64.powi(e), 1.0);
        cv.line((x, top), (x, bottom), 0.5, grid, None);
        cv.text(
            font,
            &format!("{}", 2f64.powi(e)),
            x,
            bottom + 6.0,
            14.0,
            (0.5, 0.0),
            ink,
        );
    }
    for e in ye0..=ye1 {
        let (_, y) = map(1.0, 10f64.powi(e));
        cv.line((left, y), (right, y), 0.5, grid, None);
        for m in 2..10 {
            let (_, ym) = map(1.0, m as f64 * 10f64.powi(e));
            if e < ye1 {
                cv.line((left, ym), (left + 5.0, ym), 0.5, ink, None);
            }
        }
        cv.text(font, &fmt_pow10(e), left - 8.0, y, 14.0, (1.0, 0.5), ink);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_renders_and_draws_something() {
        let p = LogLogPlot {
            title: "test".into(),
            x_label: "spp".into(),
            y_label: "relative MSE".into(),
            series: vec![Series {
                label: "a".into(),
                points: vec![(1.0, 1.0), (4.0, 0.25), (16.0, 0.0625)],
                fit: Some((-1.0, 0.0)),
            }],
            width: 640,
            height: 400,
        };
        let rgb = p.render_rgb8().unwrap();
        assert_eq!(rgb.len(), 640 * 400 * 3);
        // Some coloured pixels of the series and some dark text pixels.
        assert!(rgb.chunks(3).any(|c| c == [0, 114, 178]));
        assert!(
            rgb.chunks(3)
                .filter(|c| c[0] < 80 && c[1] < 80 && c[2] < 80)
                .count()
                > 100
        );
    }

    #[test]
    fn decade_ranges_cover_data() {
        assert_eq!(decades(1.0, 256.0, 2.0), (0, 8));
        assert_eq!(decades(0.003, 0.2, 10.0), (-3, 0));
    }
}
