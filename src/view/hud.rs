//! Composition of what the window shows into a pixel buffer: the image in
//! its view mode ([`compose_image`]), then the HUD and the key map as text
//! ([`draw_text_box`]) with the font bundled for plots (DejaVu Sans,
//! `assets/fonts/`, rasterized by `ab_glyph`).
//!
//! The buffer holds one `u32` per pixel, `0x00RRGGBB` (8-bit sRGB, the
//! layout window libraries such as minifb take), row-major, top row first.

use super::state::ViewMode;
use crate::io::image::tonemap::{View, to_srgb8};
use crate::render::Rendered;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use glam::Vec3;

/// The bundled font.
static FONT_DATA: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Text size of the HUD, pixels.
pub const TEXT_PX: f32 = 14.0;

/// Linear RGB → 8-bit display code values: the scene's view (`[film]`
/// exposure and tone curve, [`View::display`]) then the sRGB encoding of
/// `encode_srgb8`: [`to_srgb8`], the encoding of `dofray render`'s PNG. The one place where
/// the viewer maps radiance to the screen.
pub fn display_rgb8(c: Vec3, view: View) -> [u8; 3] {
    to_srgb8(c, view.exposure_ev, view.tonemap)
}

/// Packs 8-bit RGB as `0x00RRGGBB`.
pub fn pack(c: [u8; 3]) -> u32 {
    (c[0] as u32) << 16 | (c[1] as u32) << 8 | c[2] as u32
}

/// Unpacks `0x00RRGGBB`.
pub fn unpack(p: u32) -> [u8; 3] {
    [(p >> 16) as u8, (p >> 8) as u8, p as u8]
}

/// |CoC| (pixels) at which the signed-CoC colour map saturates.
pub const COC_SCALE_PX: f32 = 16.0;

/// Highlight colour of focus peaking (8-bit sRGB).
pub const PEAKING_RGB: [u8; 3] = [40, 255, 60];

/// The false colour of depth `t` ∈ [0, 1] (0 near, 1 far): a warm-to-cool
/// ramp yellow → red → purple → blue, 8-bit sRGB.
pub fn depth_colour(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 4] = [
        [255.0, 230.0, 90.0],
        [230.0, 60.0, 50.0],
        [130.0, 40.0, 150.0],
        [30.0, 60.0, 170.0],
    ];
    ramp(&STOPS, t)
}

/// The diverging colour of signed CoC `c` pixels: blue (in front, `c < 0`)
/// → white (0, the focus plane) → red (behind), saturating at
/// ±[`COC_SCALE_PX`].
pub fn coc_colour(c: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 3] = [
        [40.0, 80.0, 220.0],
        [250.0, 250.0, 250.0],
        [220.0, 50.0, 40.0],
    ];
    let t = if c.is_finite() {
        0.5 + 0.5 * (c / COC_SCALE_PX).clamp(-1.0, 1.0)
    } else {
        1.0
    };
    ramp(&STOPS, t)
}

fn ramp(stops: &[[f32; 3]], t: f32) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (stops.len() - 1) as f32;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f32;
    let (a, b) = (stops[i], stops[i + 1]);
    std::array::from_fn(|k| (a[k] + (b[k] - a[k]) * f).round() as u8)
}

fn layer<'a>(image: &'a Rendered, name: &str) -> Option<&'a [f32]> {
    image
        .layers
        .iter()
        .find(|l| l.name == name)
        .map(|l| l.data.as_slice())
}

/// The image of `mode`, scaled by nearest neighbour to `width × height`
/// (a preview's block covers `width / image.width` pixels): beauty through
/// `view` in display sRGB ([`display_rgb8`]); depth false colour (log depth between the nearest and the
/// farthest finite depth of the image, misses black); signed CoC; focus
/// peaking (beauty, with pixels whose |CoC| < `in_focus_px` in
/// [`PEAKING_RGB`]). Modes whose layer is missing show the beauty image.
pub fn compose_image(
    image: &Rendered,
    mode: ViewMode,
    view: View,
    in_focus_px: f32,
    width: u32,
    height: u32,
) -> Vec<u32> {
    let (iw, ih) = (image.width as usize, image.height as usize);
    let src: Vec<[u8; 3]> = match (mode, layer(image, "depth"), layer(image, "coc")) {
        (ViewMode::Depth, Some(d), _) => {
            let finite = d.iter().copied().filter(|z| z.is_finite() && *z > 0.0);
            let (lo, hi) = finite.fold((f32::INFINITY, 0.0f32), |(a, b), z| (a.min(z), b.max(z)));
            let (llo, lhi) = (lo.ln(), hi.ln());
            d.iter()
                .map(|&z| {
                    if z.is_finite() && z > 0.0 {
                        depth_colour((z.ln() - llo) / (lhi - llo).max(1e-6))
                    } else {
                        [0, 0, 0]
                    }
                })
                .collect()
        }
        (ViewMode::Coc, _, Some(c)) => c.iter().map(|&c| coc_colour(c)).collect(),
        (ViewMode::FocusPeaking, _, Some(c)) => image
            .pixels
            .iter()
            .zip(c)
            .map(|(&p, &c)| {
                if c.abs() < in_focus_px {
                    PEAKING_RGB
                } else {
                    display_rgb8(p, view)
                }
            })
            .collect(),
        _ => image
            .pixels
            .iter()
            .map(|&p| display_rgb8(p, view))
            .collect(),
    };
    let mut out = vec![0u32; width as usize * height as usize];
    for y in 0..height as usize {
        let sy = (y * ih / height.max(1) as usize).min(ih.saturating_sub(1));
        for x in 0..width as usize {
            let sx = (x * iw / width.max(1) as usize).min(iw.saturating_sub(1));
            if let Some(c) = src.get(sy * iw + sx) {
                out[y * width as usize + x] = pack(*c);
            }
        }
    }
    out
}

/// Draws `lines` in a box with a translucent dark background at `(x, y)`
/// (top-left, pixels) into `buf` (`width` pixels wide, `0x00RRGGBB`).
pub fn draw_text_box(buf: &mut [u32], width: u32, x: i64, y: i64, lines: &[String]) {
    let Ok(font) = FontRef::try_from_slice(FONT_DATA) else {
        return; // the bundled font always parses (tested)
    };
    let sf = font.as_scaled(PxScale::from(TEXT_PX));
    let line_h = (sf.ascent() - sf.descent() + sf.line_gap()).ceil() as i64 + 2;
    let text_w = |s: &str| -> f32 { s.chars().map(|c| sf.h_advance(sf.glyph_id(c))).sum() };
    let box_w = lines.iter().map(|l| text_w(l)).fold(0.0, f32::max).ceil() as i64 + 12;
    let box_h = line_h * lines.len() as i64 + 8;
    let height = buf.len() as i64 / width.max(1) as i64;
    for py in y.max(0)..(y + box_h).min(height) {
        for px in x.max(0)..(x + box_w).min(width as i64) {
            let i = (py * width as i64 + px) as usize;
            let c = unpack(buf[i]);
            buf[i] = pack(c.map(|v| (v as u32 * 2 / 5) as u8));
        }
    }
    for (k, line) in lines.iter().enumerate() {
        let baseline = y as f32 + 4.0 + sf.ascent() + (k as i64 * line_h) as f32;
        let mut pen = x as f32 + 6.0;
        for ch in line.chars() {
            let id = sf.glyph_id(ch);
            let g = id.with_scale_and_position(TEXT_PX, ab_glyph::point(pen, baseline));
            if let Some(og) = font.outline_glyph(g) {
                let bb = og.px_bounds();
                og.draw(|gx, gy, cov| {
                    let (px, py) = (bb.min.x as i64 + gx as i64, bb.min.y as i64 + gy as i64);
                    if px >= 0 && py >= 0 && px < width as i64 && py < height {
                        let i = (py * width as i64 + px) as usize;
                        let c = unpack(buf[i]);
                        let a = cov.clamp(0.0, 1.0);
                        buf[i] = pack(c.map(|v| (v as f32 * (1.0 - a) + 255.0 * a).round() as u8));
                    }
                });
            }
            pen += sf.h_advance(id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_font_parses() {
        assert!(FontRef::try_from_slice(FONT_DATA).is_ok());
    }

    #[test]
    fn text_is_drawn_inside_its_box() {
        let (w, h) = (200u32, 60u32);
        let mut buf = vec![pack([100, 100, 100]); (w * h) as usize];
        draw_text_box(&mut buf, w, 10, 10, &["f/2.8".to_string()]);
        // Background darkened where the box is, untouched outside it.
        assert_eq!(unpack(buf[0]), [100, 100, 100]);
        assert_eq!(unpack(buf[(11 * w + 11) as usize]), [40, 40, 40]);
        // Some glyph pixels are bright.
        let bright = buf.iter().filter(|&&p| unpack(p)[0] > 200).count();
        assert!(bright > 20, "{bright} bright pixels");
    }

    #[test]
    fn colour_maps_meet_their_ends() {
        assert_eq!(coc_colour(0.0), [250, 250, 250]);
        assert_eq!(coc_colour(-1e9), [40, 80, 220]);
        assert_eq!(coc_colour(1e9), [220, 50, 40]);
        assert_eq!(depth_colour(0.0), [255, 230, 90]);
        assert_eq!(depth_colour(1.0), [30, 60, 170]);
        assert_eq!(
            display_rgb8(Vec3::new(0.0, 1.0, 2.0), View::CLIP),
            [0, 255, 255]
        );
    }

    /// The window shows the beauty as the batch PNG encodes it: through
    /// the scene's exposure and tone curve (AgX by default, not clipped).
    #[test]
    fn the_beauty_is_shown_through_the_scene_view_as_the_png_writes_it() {
        let view = View {
            exposure_ev: 1.0,
            tonemap: crate::io::image::tonemap::Tonemap::DEFAULT,
        };
        let pixels = vec![Vec3::new(0.02, 0.3, 4.0), Vec3::splat(0.18)];
        let image = Rendered {
            width: 2,
            height: 1,
            pixels: pixels.clone(),
            spp: vec![1; 2],
            layers: Vec::new(),
            stats: Default::default(),
        };
        let buf = compose_image(&image, ViewMode::Beauty, view, 1.0, 2, 1);
        let png = crate::io::image::tonemap::to_srgb8_slice(&pixels, 1.0, view.tonemap);
        assert_eq!(unpack(buf[0]), [png[0], png[1], png[2]]);
        assert_eq!(unpack(buf[1]), [png[3], png[4], png[5]]);
        assert_ne!(unpack(buf[0]), display_rgb8(pixels[0], View::CLIP));
    }
}
