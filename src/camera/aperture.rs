//! Aperture shapes: where on the lens a camera ray starts.
//!
//! An [`Aperture`] maps a point of the unit square to a point of the
//! aperture in *unit* lens coordinates (the aperture's circumradius is 1;
//! the camera scales by `aperture_radius`). Lens coordinates: x to the
//! camera's right, y to the camera's up, seen from behind the camera
//! looking into the scene.
//!
//! Every map is area-uniform and keeps the stratification of its input:
//! no rejection loops.

use crate::camera::desc::ApertureDesc;
use crate::io::image::RgbImage;
use crate::params::{Ctx, KeyPath, Kind, R};
use crate::sampling::distribution::Distribution2D;
use crate::sampling::warp;
use crate::shading::light::luminance;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_SQRT_2;
use std::sync::Arc;

/// The shape of the aperture stop.
///
/// `repr(C)` lays every variant's fields out in declaration order, so
/// `blades` and `rotation` sit at the same offsets in `Polygon` and
/// `Rounded`. With Rust's own layout they were swapped, and the optimizer,
/// which computes both variants' loop-invariant terms before it branches,
/// read the integer `blades` as a float: a denormal, whose microcode
/// assists cost about 120 ns per pixel and pass (the viewer's many short
/// passes paid them 6 times over; measured with `perf annotate`).
#[derive(Clone, Debug, PartialEq)]
#[repr(C)]
pub enum Aperture {
    /// A disk of radius 1 (concentric map). The default.
    Circle,
    /// The axis-aligned square inscribed in the unit circle (corners on the
    /// circle, half-side 1/√2): the 4-blade polygon rotated by 45°.
    Square,
    /// A regular polygon with `blades` corners on the unit circle; see
    /// [`warp::square_to_polygon`] for the corner angles.
    Polygon {
        /// Number of blades (corners), 3 to 16.
        blades: u32,
        /// Rotation, radians, counter-clockwise; 0 puts a corner at +y.
        rotation: f32,
    },
    /// A regular polygon with curved blades (`roundness` in (0, 1]: 0 is the
    /// straight [`Aperture::Polygon`], 1 the circle); see
    /// [`warp::square_to_rounded_polygon`].
    Rounded {
        /// Number of blades (corners), 3 to 16.
        blades: u32,
        /// Rotation, radians, counter-clockwise; 0 puts a corner at +y.
        rotation: f32,
        /// 0 straight blades … 1 circle.
        roundness: f32,
    },
    /// A custom aperture image (a mask; brighter = more light), importance
    /// sampled by luminance; see [`ImageAperture`].
    Image(Arc<ImageAperture>),
}

impl Aperture {
    /// A point of the aperture for `u` ∈ [0,1)², unit circumradius.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec2 {
        self.sample_weighted(u).0
    }

    /// A point of the aperture and the RGB weight the ray through it
    /// carries: `(1,1,1)` for every shape but a coloured image, whose
    /// weight is `colour / luminance` of the pixel sampled (see
    /// [`ImageAperture::sample`]).
    #[inline]
    pub fn sample_weighted(&self, u: Vec2) -> (Vec2, Vec3) {
        match self {
            Aperture::Circle => (warp::square_to_concentric_disk(u), Vec3::ONE),
            Aperture::Square => ((2.0 * u - Vec2::ONE) * FRAC_1_SQRT_2, Vec3::ONE),
            Aperture::Polygon { blades, rotation } => {
                (warp::square_to_polygon(u, *blades, *rotation), Vec3::ONE)
            }
            Aperture::Rounded {
                blades,
                rotation,
                roundness,
            } => (
                warp::square_to_rounded_polygon(u, *blades, *rotation, *roundness),
                Vec3::ONE,
            ),
            Aperture::Image(img) => img.sample(u),
        }
    }

    /// The inverse view of [`Aperture::sample_weighted`]: the density of
    /// its points at unit lens point `a`, per unit area of unit lens
    /// coordinates, and the weight a ray through `a` carries; `None` outside
    /// the aperture. Uniform shapes have density `1/unit_area`; an image
    /// has its importance density there.
    pub fn pdf_weight(&self, a: Vec2) -> Option<(f32, Vec3)> {
        let inside = match self {
            Aperture::Circle => a.length_squared() <= 1.0,
            Aperture::Square => a.x.abs().max(a.y.abs()) <= FRAC_1_SQRT_2,
            Aperture::Polygon { blades, rotation } => {
                warp::inside_rounded_polygon(a, *blades, *rotation, 0.0)
            }
            Aperture::Rounded {
                blades,
                rotation,
                roundness,
            } => warp::inside_rounded_polygon(a, *blades, *rotation, *roundness),
            Aperture::Image(img) => return img.pdf_weight(a),
        };
        inside.then(|| (1.0 / self.unit_area(), Vec3::ONE))
    }

    /// Radius of a circle about the lens centre holding the aperture, unit
    /// lens coordinates: 1 for the shapes (their corners lie on the unit
    /// circle), the farthest open pixel corner for an image.
    pub fn max_radius(&self) -> f32 {
        match self {
            Aperture::Image(img) => img.max_radius,
            Aperture::Circle
            | Aperture::Square
            | Aperture::Polygon { .. }
            | Aperture::Rounded { .. } => 1.0,
        }
    }

    /// Area of the unit-circumradius aperture (π for the circle); for an
    /// image, its open area ([`ImageAperture::open_area`]).
    pub fn unit_area(&self) -> f32 {
        match self {
            Aperture::Circle => std::f32::consts::PI,
            Aperture::Square => 2.0,
            Aperture::Polygon { blades, .. } => warp::polygon_area(*blades),
            Aperture::Rounded {
                blades, roundness, ..
            } => warp::rounded_polygon_area(*blades, *roundness),
            Aperture::Image(img) => img.open_area,
        }
    }

    /// Short description for logs and metadata.
    pub fn describe(&self) -> String {
        match self {
            Aperture::Circle => "circle".into(),
            Aperture::Square => "square".into(),
            Aperture::Polygon { blades, rotation } => {
                format!(
                    "polygon(blades={blades}, rotation_deg={})",
                    rotation.to_degrees()
                )
            }
            Aperture::Rounded {
                blades,
                rotation,
                roundness,
            } => format!(
                "polygon(blades={blades}, rotation_deg={}, roundness={roundness})",
                rotation.to_degrees()
            ),
            Aperture::Image(img) => format!(
                "image({}x{}, open_area={})",
                img.width, img.height, img.open_area
            ),
        }
    }
}

/// A custom aperture from an image: a transmission mask (linear RGB,
/// brighter = more light; grey or colour).
///
/// Geometry (unit lens coordinates, x right, y up, seen from behind the
/// camera looking into the scene — the image is oriented as it is seen on
/// screen: its top row is lens +y, its left column lens −x):
/// - the image is centred on its luminance-weighted centroid;
/// - the half of its **larger side** maps to radius 1 (`2/max(w, h)` lens
///   units per pixel), so a disk drawn touching the edges of a square image
///   is the [`Aperture::Circle`] of the same `aperture_radius`.
///
/// Sampling: a [`Distribution2D`] over the pixels' luminance picks a pixel
/// with probability ∝ its luminance and a uniform point in it (importance
/// sampling by inverting the CDF, no rejection, stratification kept). The
/// ray then carries the weight `colour/luminance` of that pixel (white for
/// grey images), so a pixel's contribution is ∝ its colour.
///
/// Exposure: a render averages over the samples, so the image's overall
/// brightness cancels; the camera multiplies by [`ImageAperture::exposure`]
/// (`open_area/π`: the mask's light relative to the unit circle) unless
/// `keep_exposure` asks for the exposure of the circular aperture of the
/// same radius.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageAperture {
    pub width: u32,
    pub height: u32,
    dist: Distribution2D,
    /// Per-pixel ray weight `colour / luminance` (zero for black pixels).
    tint: Vec<Vec3>,
    /// Luminance-weighted centroid, continuous pixel coordinates (x right,
    /// y down).
    pub centroid: Vec2,
    /// Unit lens units per pixel: `2/max(width, height)`.
    pub scale: f32,
    /// `∫ luminance dA` over the image in unit lens coordinates (π for a
    /// white disk of radius 1).
    pub open_area: f32,
    /// True if some pixel is not grey (rays carry an RGB weight).
    pub coloured: bool,
    /// Largest distance from the centre of any open pixel's corner, unit
    /// lens coordinates (the radius of a circle holding the aperture).
    pub max_radius: f32,
}

/// Why an image cannot be an aperture ([`ImageAperture::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ApertureImageError {
    /// No pixels (or fewer than `width × height`).
    #[error("the aperture image is empty")]
    Empty,
    /// Every pixel is black (or negative, or not finite).
    #[error("the aperture image is black: no light would pass")]
    Black,
}

impl ImageAperture {
    /// From a linear RGB image; negative or non-finite values count as 0.
    /// Errors if no pixel lets light through.
    pub fn new(img: &RgbImage) -> Result<Self, ApertureImageError> {
        let (w, h) = (img.width as usize, img.height as usize);
        if w == 0 || h == 0 || img.pixels.len() != w * h {
            return Err(ApertureImageError::Empty);
        }
        let clean = |c: Vec3| {
            let f = |x: f32| if x.is_finite() && x > 0.0 { x } else { 0.0 };
            Vec3::new(f(c.x), f(c.y), f(c.z))
        };
        let pixels: Vec<Vec3> = img.pixels.iter().map(|&c| clean(c)).collect();
        let lum: Vec<f32> = pixels.iter().map(|&c| luminance(c)).collect();
        let total: f64 = lum.iter().map(|&l| l as f64).sum();
        if total <= 0.0 {
            return Err(ApertureImageError::Black);
        }
        let (mut cx, mut cy) = (0.0f64, 0.0f64);
        for (i, &l) in lum.iter().enumerate() {
            cx += l as f64 * ((i % w) as f64 + 0.5);
            cy += l as f64 * ((i / w) as f64 + 0.5);
        }
        let centroid = Vec2::new((cx / total) as f32, (cy / total) as f32);
        let scale = 2.0 / w.max(h) as f32;
        let tint = pixels
            .iter()
            .zip(&lum)
            .map(|(&c, &l)| if l > 0.0 { c / l } else { Vec3::ZERO })
            .collect();
        let coloured = pixels.iter().any(|c| {
            (c.x - c.y).abs() > 1e-6 * c.max_element() || (c.y - c.z).abs() > 1e-6 * c.max_element()
        });
        let mut max_radius = 0.0f32;
        for (i, &l) in lum.iter().enumerate() {
            if l > 0.0 {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                for (cx, cy) in [(x, y), (x + 1.0, y), (x, y + 1.0), (x + 1.0, y + 1.0)] {
                    let d = Vec2::new(cx - centroid.x, centroid.y - cy) * scale;
                    max_radius = max_radius.max(d.length());
                }
            }
        }
        Ok(Self {
            max_radius,
            width: img.width,
            height: img.height,
            dist: Distribution2D::new(&lum, w, h),
            tint,
            centroid,
            scale,
            open_area: (total * (scale as f64) * (scale as f64)) as f32,
            coloured,
        })
    }

    /// A lens point (unit coordinates) and its RGB ray weight for
    /// `u` ∈ [0,1)².
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, Vec3) {
        let (p, _) = self.dist.sample(u);
        let px = p.x * self.width as f32;
        let py = p.y * self.height as f32;
        let i = (px as usize).min(self.width as usize - 1);
        let j = (py as usize).min(self.height as usize - 1);
        let lens = Vec2::new(px - self.centroid.x, self.centroid.y - py) * self.scale;
        (lens, self.tint[j * self.width as usize + i])
    }

    /// Density of [`ImageAperture::sample`] at unit lens point `a` (per unit
    /// area of unit lens coordinates) and the ray weight of the pixel
    /// there; `None` outside the image or on a black pixel.
    pub fn pdf_weight(&self, a: Vec2) -> Option<(f32, Vec3)> {
        let x = a.x / self.scale + self.centroid.x;
        let y = self.centroid.y - a.y / self.scale;
        let (w, h) = (self.width as f32, self.height as f32);
        if !(x >= 0.0 && y >= 0.0 && x < w && y < h) {
            return None;
        }
        let pdf = self.dist.pdf(Vec2::new(x / w, y / h));
        if pdf <= 0.0 {
            return None;
        }
        let (i, j) = (x as usize, y as usize);
        Some((
            pdf / (w * h * self.scale * self.scale),
            self.tint[j * self.width as usize + i],
        ))
    }

    /// The default exposure factor `open_area/π`: the mask's light relative
    /// to the open unit circle.
    pub fn exposure(&self) -> f32 {
        self.open_area / std::f32::consts::PI
    }

    /// The lens point (unit coordinates) of continuous pixel position
    /// `(x, y)` (x right, y down), the inverse of the geometry used by
    /// [`ImageAperture::sample`].
    pub fn pixel_to_lens(&self, x: f32, y: f32) -> Vec2 {
        Vec2::new(x - self.centroid.x, self.centroid.y - y) * self.scale
    }
}

/// The apertures `aperture = "…"` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NamedAperture {
    Circle,
    Square,
}

impl Kind for NamedAperture {
    const NAMES: &'static [&'static str] = &["circle", "square"];
    fn from_name(name: &str) -> Option<Self> {
        match name {
            "circle" => Some(NamedAperture::Circle),
            "square" => Some(NamedAperture::Square),
            _ => None,
        }
    }
    fn name(self) -> &'static str {
        match self {
            NamedAperture::Circle => "circle",
            NamedAperture::Square => "square",
        }
    }
}

/// A custom aperture image to load.
pub(crate) struct ApertureImagePlan {
    pub(crate) file: std::path::PathBuf,
    pub(crate) key: KeyPath,
    /// Keep exposure 1 instead of the image's [`ImageAperture::exposure`].
    pub(crate) keep_exposure: bool,
}

/// A validated `[camera.lens] aperture`.
pub(crate) enum ApertureSpec {
    /// A shape, ready.
    Shape(Aperture),
    /// An image, loaded with the other assets.
    Image(ApertureImagePlan),
}

impl ApertureSpec {
    /// `[camera.lens] aperture`: `"circle"` (default), `"square"`, a
    /// polygon `{ blades, rotation_deg, roundness }` or `{ image,
    /// keep_exposure }` (loaded with the other assets).
    pub(crate) fn from_desc(cx: &Ctx, path: &KeyPath, a: Option<&ApertureDesc>) -> R<ApertureSpec> {
        Ok(ApertureSpec::Shape(match a {
            None => Aperture::Circle,
            Some(ApertureDesc::Named(n)) => match cx.kind(path, n)? {
                NamedAperture::Circle => Aperture::Circle,
                NamedAperture::Square => Aperture::Square,
            },
            Some(ApertureDesc::Polygon(p)) => {
                let keys = cx.locator.keys(path);
                if let Some(img) = &p.image {
                    for k in ["blades", "rotation_deg", "roundness"] {
                        if keys.iter().any(|x| x == k) {
                            return Err(cx.err(&path.key(k), "cannot be combined with image"));
                        }
                    }
                    let plan = ApertureImagePlan {
                        file: cx.asset_path(img),
                        key: path.key("image"),
                        keep_exposure: p.keep_exposure.unwrap_or(false),
                    };
                    // The image is loaded with the other assets.
                    return Ok(ApertureSpec::Image(plan));
                }
                if keys.iter().any(|x| x == "keep_exposure") {
                    return Err(cx.err(
                        &path.key("keep_exposure"),
                        "only applies to an image aperture",
                    ));
                }
                let blades = *cx.required(
                    &path.key("blades"),
                    &p.blades,
                    "a polygonal aperture (or give image)",
                )?;
                if !(3..=16).contains(&blades) {
                    return Err(cx.err(
                        &path.key("blades"),
                        format!("must be between 3 and 16 (got {blades})"),
                    ));
                }
                let rot = cx
                    .finite(&path.key("rotation_deg"), p.rotation_deg)?
                    .to_radians();
                let k = cx.finite(&path.key("roundness"), p.roundness.unwrap_or(0.0))?;
                if !(0.0..=1.0).contains(&k) {
                    return Err(cx.err(
                        &path.key("roundness"),
                        format!("must be between 0 and 1 (got {k})"),
                    ));
                }
                if k == 0.0 {
                    Aperture::Polygon {
                        blades: blades as u32,
                        rotation: rot,
                    }
                } else {
                    Aperture::Rounded {
                        blades: blades as u32,
                        rotation: rot,
                        roundness: k,
                    }
                }
            }
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An image aperture's samples lie within its `max_radius` (used to
    /// bound the aperture when culling lens lights), and `pdf_weight`
    /// finds them inside with a positive density.
    #[test]
    fn image_aperture_samples_lie_within_max_radius() {
        // An off-centre L shape in a 5×4 image.
        let rows = ["#....", "#....", "#....", "###.."];
        let pixels = rows
            .iter()
            .flat_map(|r| r.chars())
            .map(|c| Vec3::splat(if c == '#' { 1.0 } else { 0.0 }))
            .collect();
        let img = ImageAperture::new(&RgbImage {
            width: 5,
            height: 4,
            pixels,
        })
        .unwrap();
        let ap = Aperture::Image(Arc::new(img));
        assert!(ap.max_radius() > 0.5 && ap.max_radius() < 2.0);
        for k in 0..400 {
            let u = Vec2::new((k as f32 * 0.618_034).fract(), (k as f32 + 0.5) / 400.0);
            let a = ap.sample(u);
            assert!(a.length() <= ap.max_radius() * 1.0001, "{a}");
            assert!(ap.pdf_weight(a).is_some_and(|(p, _)| p > 0.0), "{a}");
        }
    }

    /// `pdf_weight` is the inverse view of the samplers: every sampled
    /// point is inside with density 1/area, and the inside test covers the
    /// stated area (a 1000×1000 grid over [−1, 1]², within 0.5%).
    #[test]
    fn pdf_weight_matches_the_samplers() {
        for ap in [
            Aperture::Circle,
            Aperture::Square,
            Aperture::Polygon {
                blades: 6,
                rotation: 0.3,
            },
            Aperture::Rounded {
                blades: 5,
                rotation: -0.2,
                roundness: 0.4,
            },
        ] {
            for k in 0..500 {
                let u = Vec2::new((k as f32 * 0.618_034).fract(), (k as f32 + 0.5) / 500.0);
                let (pdf, w) = ap
                    .pdf_weight(ap.sample(u) * 0.9999)
                    .unwrap_or_else(|| panic!("{ap:?}: sample {u} outside"));
                assert!((pdf * ap.unit_area() - 1.0).abs() < 1e-5 && w == Vec3::ONE);
            }
            let n = 1000;
            let inside = (0..n * n)
                .filter(|i| {
                    let a = Vec2::new(
                        -1.0 + 2.0 * ((i % n) as f32 + 0.5) / n as f32,
                        -1.0 + 2.0 * ((i / n) as f32 + 0.5) / n as f32,
                    );
                    ap.pdf_weight(a).is_some()
                })
                .count();
            let area = 4.0 * inside as f32 / (n * n) as f32;
            assert!(
                (area / ap.unit_area() - 1.0).abs() < 0.005,
                "{ap:?}: {area}"
            );
        }
    }

    #[test]
    fn shapes_stay_inside_unit_circle() {
        let shapes = [
            Aperture::Circle,
            Aperture::Square,
            Aperture::Polygon {
                blades: 5,
                rotation: 0.2,
            },
        ];
        for a in &shapes {
            for i in 0..64 {
                for j in 0..64 {
                    let u = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                    assert!(a.sample(u).length() <= 1.0 + 1e-5);
                }
            }
        }
    }

    #[test]
    fn square_is_axis_aligned_and_inscribed() {
        let a = Aperture::Square;
        let c = a.sample(Vec2::new(0.999_999, 0.999_999));
        assert!((c.x - FRAC_1_SQRT_2).abs() < 1e-5 && (c.y - FRAC_1_SQRT_2).abs() < 1e-5);
        assert!((a.unit_area() - 2.0).abs() < 1e-6);
    }

    /// SplitMix64 uniform numbers in [0,1) for the statistical tests.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            ((z >> 40) as f32 / (1u64 << 24) as f32).min(1.0 - f32::EPSILON)
        }
        fn vec2(&mut self) -> Vec2 {
            Vec2::new(self.next(), self.next())
        }
    }

    /// Pearson χ² of `counts` against `expected` (bins with expected < 5
    /// pooled); returns (χ², degrees of freedom).
    fn chi2(counts: &[f64], expected: &[f64]) -> (f64, usize) {
        let (mut x2, mut dof) = (0.0, 0usize);
        let (mut pc, mut pe) = (0.0, 0.0);
        for (&c, &e) in counts.iter().zip(expected) {
            if e < 5.0 {
                pc += c;
                pe += e;
                continue;
            }
            x2 += (c - e) * (c - e) / e;
            dof += 1;
        }
        if pe >= 5.0 {
            x2 += (pc - pe) * (pc - pe) / pe;
            dof += 1;
        } else {
            assert!(
                pc <= pe + 10.0,
                "samples where the density is ~0: {pc} vs {pe}"
            );
        }
        (x2, dof.saturating_sub(1))
    }

    /// χ² of `n` samples of a polygon-like aperture over a 16×16 grid on
    /// [−1,1]², expected counts from the exact inside test.
    fn polygon_chi2(
        a: &Aperture,
        contains: &dyn Fn(Vec2) -> bool,
        area: f32,
        points: &[Vec2],
    ) -> (f64, usize) {
        const G: usize = 16;
        const SUB: usize = 48;
        let mut counts = vec![0.0; G * G];
        for &u in points {
            let p = a.sample(u);
            let i = (((p.x + 1.0) * 0.5 * G as f32) as usize).min(G - 1);
            let j = (((p.y + 1.0) * 0.5 * G as f32) as usize).min(G - 1);
            counts[j * G + i] += 1.0;
        }
        let cell = 2.0 / G as f32;
        let mut expected = vec![0.0; G * G];
        for j in 0..G {
            for i in 0..G {
                let mut inside = 0usize;
                for b in 0..SUB {
                    for c in 0..SUB {
                        let p = Vec2::new(
                            -1.0 + cell * (i as f32 + (c as f32 + 0.5) / SUB as f32),
                            -1.0 + cell * (j as f32 + (b as f32 + 0.5) / SUB as f32),
                        );
                        inside += contains(p) as usize;
                    }
                }
                let a_cell = cell * cell * inside as f32 / (SUB * SUB) as f32;
                expected[j * G + i] = points.len() as f64 * (a_cell / area) as f64;
            }
        }
        chi2(&counts, &expected)
    }

    fn random_points(n: usize, seed: u64) -> Vec<Vec2> {
        let mut r = Rng(seed);
        (0..n).map(|_| r.vec2()).collect()
    }

    /// One jittered point per cell of an `n × n` grid.
    fn stratified_points(n: usize, seed: u64) -> Vec<Vec2> {
        let mut r = Rng(seed);
        (0..n * n)
            .map(|k| {
                Vec2::new(
                    ((k % n) as f32 + r.next()) / n as f32,
                    ((k / n) as f32 + r.next()) / n as f32,
                )
            })
            .collect()
    }

    #[test]
    fn rounded_polygon_chi_squared_and_stratification() {
        for (blades, rot, k) in [
            (6u32, 0.3f32, 0.0f32),
            (5, 0.0, 0.5),
            (3, 1.0, 0.8),
            (9, 0.2, 1.0),
        ] {
            let a = Aperture::Rounded {
                blades,
                rotation: rot,
                roundness: k,
            };
            let area = a.unit_area();
            let inside = |p: Vec2| warp::rounded_polygon_contains(p, blades, rot, k, 0.0);
            // Every sample inside the shape.
            for u in random_points(20_000, 7) {
                assert!(
                    warp::rounded_polygon_contains(a.sample(u), blades, rot, k, 1e-4),
                    "{blades} {k} {u}"
                );
            }
            let (x2, dof) = polygon_chi2(
                &a,
                &inside,
                area,
                &random_points(200_000, 11 + blades as u64),
            );
            let limit = dof as f64 + 5.0 * (2.0 * dof as f64).sqrt();
            assert!(
                x2 < limit,
                "blades {blades} roundness {k}: chi2 {x2:.1} > {limit:.1} (dof {dof})"
            );
            // Stratified input: far more even than independent samples.
            let (xs, dofs) = polygon_chi2(&a, &inside, area, &stratified_points(256, 3));
            eprintln!(
                "rounded polygon n={blades} k={k}: chi2 {x2:.1} (dof {dof}) random, {xs:.1} (dof {dofs}) stratified"
            );
            assert!(
                xs < 0.25 * dofs as f64,
                "stratification lost: chi2 {xs:.1} for dof {dofs}"
            );
        }
        // Areas: polygon at k = 0, circle at k = 1.
        assert!((warp::rounded_polygon_area(6, 0.0) - warp::polygon_area(6)).abs() < 1e-5);
        assert!((warp::rounded_polygon_area(6, 1.0) - std::f32::consts::PI).abs() < 1e-5);
    }

    #[test]
    fn straight_polygon_chi_squared_and_stratification() {
        let a = Aperture::Polygon {
            blades: 6,
            rotation: 0.3,
        };
        let inside = |p: Vec2| warp::rounded_polygon_contains(p, 6, 0.3, 0.0, 0.0);
        let (x2, dof) = polygon_chi2(&a, &inside, a.unit_area(), &random_points(200_000, 5));
        assert!(
            x2 < dof as f64 + 5.0 * (2.0 * dof as f64).sqrt(),
            "chi2 {x2} dof {dof}"
        );
        let (xs, dofs) = polygon_chi2(&a, &inside, a.unit_area(), &stratified_points(256, 9));
        eprintln!("polygon n=6: chi2 {x2:.1} (dof {dof}) random, {xs:.1} (dof {dofs}) stratified");
        assert!(xs < 0.25 * dofs as f64, "chi2 {xs} dof {dofs}");
    }

    fn test_image() -> RgbImage {
        // 12×8, a gradient with a dark hole and a few black pixels.
        let (w, h) = (12u32, 8u32);
        let pixels = (0..w * h)
            .map(|k| {
                let (x, y) = (k % w, k / w);
                let v = if (x == 3 && y == 2) || x == 11 {
                    0.0
                } else {
                    0.1 + 0.9 * (x as f32 / w as f32) * (1.0 - y as f32 / (2.0 * h as f32))
                };
                Vec3::new(v, v * 0.5, v * 0.25 + 0.01 * (v > 0.0) as u8 as f32)
            })
            .collect();
        RgbImage {
            width: w,
            height: h,
            pixels,
        }
    }

    /// Counts per image pixel of lens samples mapped back to the image.
    fn image_counts(img: &ImageAperture, points: &[Vec2]) -> Vec<f64> {
        let (w, h) = (img.width as usize, img.height as usize);
        let mut counts = vec![0.0; w * h];
        for &u in points {
            let (p, _) = img.sample(u);
            let x = p.x / img.scale + img.centroid.x;
            let y = img.centroid.y - p.y / img.scale;
            let i = (x.floor() as isize).clamp(0, w as isize - 1) as usize;
            let j = (y.floor() as isize).clamp(0, h as isize - 1) as usize;
            counts[j * w + i] += 1.0;
        }
        counts
    }

    #[test]
    fn image_sampler_chi_squared_and_stratification() {
        let src = test_image();
        let img = ImageAperture::new(&src).unwrap();
        let lum: Vec<f64> = src.pixels.iter().map(|&c| luminance(c) as f64).collect();
        let total: f64 = lum.iter().sum();
        let n = 200_000;
        let expected: Vec<f64> = lum.iter().map(|l| n as f64 * l / total).collect();
        let counts = image_counts(&img, &random_points(n, 21));
        for (c, e) in counts.iter().zip(&expected) {
            if *e == 0.0 {
                assert_eq!(*c, 0.0, "a black pixel was sampled");
            }
        }
        let (x2, dof) = chi2(&counts, &expected);
        assert!(
            x2 < dof as f64 + 5.0 * (2.0 * dof as f64).sqrt(),
            "chi2 {x2} dof {dof}"
        );
        let m = 256;
        let expected_s: Vec<f64> = lum.iter().map(|l| (m * m) as f64 * l / total).collect();
        let (xs, dofs) = chi2(&image_counts(&img, &stratified_points(m, 2)), &expected_s);
        eprintln!("image: chi2 {x2:.1} (dof {dof}) random, {xs:.1} (dof {dofs}) stratified");
        assert!(xs < 0.25 * dofs as f64, "chi2 {xs} dof {dofs}");
    }

    #[test]
    fn image_aperture_is_centred_scaled_and_tinted() {
        let src = test_image();
        let img = ImageAperture::new(&src).unwrap();
        // Centred on the weighted centroid: the mean lens point is 0.
        let pts = stratified_points(200, 4);
        let mean = pts.iter().map(|&u| img.sample(u).0).sum::<Vec2>() / pts.len() as f32;
        assert!(mean.length() < 2e-3, "{mean}");
        assert!((img.scale - 2.0 / 12.0).abs() < 1e-7);
        assert!(img.coloured);
        // The ray weight is colour / luminance of the pixel it came from,
        // so its luminance is 1.
        for &u in pts.iter().step_by(97) {
            let (_, wgt) = img.sample(u);
            assert!((luminance(wgt) - 1.0).abs() < 1e-4, "{wgt}");
        }
        // Orientation: a single lit pixel at the top-left sits at lens
        // (−, +) relative to one at the bottom-right.
        let mut two = RgbImage {
            width: 4,
            height: 4,
            pixels: vec![Vec3::ZERO; 16],
        };
        two.pixels[0] = Vec3::ONE;
        two.pixels[15] = Vec3::ONE;
        let a = ImageAperture::new(&two).unwrap();
        let p = a.sample(Vec2::new(0.5, 0.1)).0; // first half of the CDF: top row
        let q = a.sample(Vec2::new(0.5, 0.9)).0;
        assert!(p.x < 0.0 && p.y > 0.0 && q.x > 0.0 && q.y < 0.0, "{p} {q}");
        // A white disk filling a square image is the unit circle: open area π.
        let n = 256u32;
        let disk = RgbImage {
            width: n,
            height: n,
            pixels: (0..n * n)
                .map(|k| {
                    let p = Vec2::new((k % n) as f32 + 0.5, (k / n) as f32 + 0.5)
                        / (n as f32 / 2.0)
                        - Vec2::ONE;
                    Vec3::splat((p.length() <= 1.0) as u8 as f32)
                })
                .collect(),
        };
        let d = ImageAperture::new(&disk).unwrap();
        assert!(
            (d.open_area - std::f32::consts::PI).abs() < 0.01,
            "{}",
            d.open_area
        );
        assert!((d.exposure() - 1.0).abs() < 0.01);
        assert!(
            ImageAperture::new(&RgbImage {
                width: 2,
                height: 1,
                pixels: vec![Vec3::ZERO; 2]
            })
            .is_err()
        );
    }
}
