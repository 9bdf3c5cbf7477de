//! Real (exact) ray tracing through the surfaces of a prescription, in the
//! lens frame, and the exit-pupil bounds that camera rays are sampled in.
//!
//! Lens frame: millimetres; z along the optical axis, **+z toward the
//! object** (the camera's forward), the front vertex at z = 0, so surface
//! `i`'s vertex is at `z = −(distance behind the front vertex)`; x, y as
//! the camera's (right, up). A surface of radius `R` has its centre of
//! curvature at `z_vertex − R` (positive `R`: on the image side).

use super::prescription::Prescription;
use crate::camera::aperture::Aperture;
use glam::{DVec2, DVec3, Vec2, Vec3};
use rayon::prelude::*;

/// Index sets: the red, green (d line) and blue channel wavelengths of
/// [`super::glass::CHANNEL_WAVELENGTHS_UM`]; [`GREEN`] is the d line, used
/// without dispersion.
pub const CHANNELS: usize = 3;
/// The d-line index set.
pub const GREEN: usize = 1;

/// One surface with its constants.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceSurface {
    /// Vertex, lens-frame z (mm).
    pub z: f64,
    /// Signed radius, mm; infinite for flat.
    pub radius: f64,
    /// Clear radius², mm².
    pub semi_aperture2: f64,
    /// Index after the surface (toward the image), per channel.
    pub n_after: [f64; CHANNELS],
    /// Index before the surface (toward the object), per channel.
    pub n_before: [f64; CHANNELS],
    /// The aperture stop.
    pub is_stop: bool,
}

/// The surfaces, ready to trace; the stop radius (mm) may differ from the
/// prescription's (it is set by the f-number).
#[derive(Clone, Debug, PartialEq)]
pub struct LensSystem {
    pub surfaces: Vec<TraceSurface>,
    /// Stop radius, mm.
    pub stop_radius: f64,
}

/// A ray in the lens frame: origin (mm) and unit direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensRay {
    pub o: DVec3,
    pub d: DVec3,
}

/// Refracts unit direction `d` at unit normal `n` (either side) from index
/// `n1` to `n2`; `None` on total internal reflection.
#[inline]
pub fn refract(d: DVec3, n: DVec3, n1: f64, n2: f64) -> Option<DVec3> {
    let n = if d.dot(n) > 0.0 { -n } else { n };
    let eta = n1 / n2;
    let cos_i = -d.dot(n);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(eta * d + (eta * cos_i - cos_t) * n)
}

impl LensSystem {
    /// The surfaces of `p` with the stop at radius `stop_radius_mm`; the
    /// channels' indices at `lambdas_um` (µm; `None`: the d line).
    pub fn new(p: &Prescription, stop_radius_mm: f64, lambdas_um: [Option<f64>; CHANNELS]) -> Self {
        let vz = p.vertex_positions();
        let idx = |g: super::glass::Glass| -> [f64; CHANNELS] {
            std::array::from_fn(|c| match lambdas_um[c] {
                Some(l) => g.index(l),
                None => g.n_d,
            })
        };
        let surfaces = p
            .surfaces
            .iter()
            .enumerate()
            .map(|(i, s)| TraceSurface {
                z: -vz[i],
                radius: s.radius_mm,
                semi_aperture2: if i == p.stop {
                    stop_radius_mm * stop_radius_mm
                } else {
                    s.semi_aperture_mm * s.semi_aperture_mm
                },
                n_after: idx(s.glass),
                n_before: idx(p.before(i)),
                is_stop: i == p.stop,
            })
            .collect();
        Self {
            surfaces,
            stop_radius: stop_radius_mm,
        }
    }

    /// Lens-frame z of the rear vertex.
    pub fn rear_z(&self) -> f64 {
        self.surfaces.last().expect("surfaces").z
    }

    /// Where the ray meets surface `s` on its clear cap, and the unit
    /// normal there (pointing toward +z at the vertex); `None` if it misses
    /// the sphere or passes outside the clear aperture.
    #[inline]
    fn hit(s: &TraceSurface, r: &LensRay) -> Option<(DVec3, DVec3)> {
        let (p, n) = if s.radius.is_infinite() {
            if r.d.z == 0.0 {
                return None;
            }
            let t = (s.z - r.o.z) / r.d.z;
            if t < 0.0 {
                return None;
            }
            (r.o + t * r.d, DVec3::Z)
        } else {
            let c = DVec3::new(0.0, 0.0, s.z - s.radius);
            let oc = r.o - c;
            let b = oc.dot(r.d);
            let cc = oc.length_squared() - s.radius * s.radius;
            let disc = b * b - cc;
            if disc < 0.0 {
                return None;
            }
            let sq = disc.sqrt();
            // The root on the vertex-side cap: (p.z − c.z)·R > 0.
            let mut t = f64::INFINITY;
            for ti in [-b - sq, -b + sq] {
                if ti > 1e-9 && ti < t && (r.o.z + ti * r.d.z - c.z) * s.radius > 0.0 {
                    t = ti;
                }
            }
            if !t.is_finite() {
                return None;
            }
            let p = r.o + t * r.d;
            (p, (p - c) / s.radius)
        };
        if p.x * p.x + p.y * p.y > s.semi_aperture2 {
            return None;
        }
        Some((p, n))
    }

    /// Traces a ray leaving the sensor (toward +z) through every surface,
    /// back to front, at index set `ch`: the ray leaving the front surface
    /// and the stop's tint (the aperture shape at the stop, unit stop
    /// radius; `(1,1,1)` for a circle). `None` where a surface's clear
    /// aperture or the stop's shape blocks it, or on total internal
    /// reflection.
    #[inline]
    pub fn trace_from_sensor(
        &self,
        mut r: LensRay,
        ch: usize,
        stop: &Aperture,
    ) -> Option<(LensRay, Vec3)> {
        let mut tint = Vec3::ONE;
        for s in self.surfaces.iter().rev() {
            let (p, n) = Self::hit(s, &r)?;
            if s.is_stop {
                if !matches!(stop, Aperture::Circle) {
                    let a = Vec2::new(
                        (p.x / self.stop_radius) as f32,
                        (p.y / self.stop_radius) as f32,
                    );
                    tint = stop.pdf_weight(a)?.1;
                }
                r.o = p;
                continue;
            }
            r.d = refract(r.d, n, s.n_after[ch], s.n_before[ch])?;
            r.o = p;
        }
        Some((r, tint))
    }

    /// Where a ray leaving the sensor (toward +z) meets the stop, tracing
    /// back to front from the rear surface up to the stop at index set
    /// `ch` (the stop's clear radius is not checked: the chief-ray search
    /// of [`super::RealisticCore::chief_ray`] aims at its centre); `None`
    /// where a surface behind the stop blocks it or reflects it totally.
    pub fn stop_hit(&self, mut r: LensRay, ch: usize) -> Option<DVec3> {
        for s in self.surfaces.iter().rev() {
            if s.is_stop {
                if r.d.z == 0.0 {
                    return None;
                }
                let t = (s.z - r.o.z) / r.d.z;
                return (t >= 0.0).then(|| r.o + t * r.d);
            }
            let (p, n) = Self::hit(s, &r)?;
            r.d = refract(r.d, n, s.n_after[ch], s.n_before[ch])?;
            r.o = p;
        }
        None
    }

    /// Traces a ray coming from the scene (toward −z) through every
    /// surface, front to back, at index set `ch` (circular stop): the ray
    /// leaving the rear surface, or `None` where it is blocked or totally
    /// reflected.
    pub fn trace_from_scene(&self, mut r: LensRay, ch: usize) -> Option<LensRay> {
        for s in &self.surfaces {
            let (p, n) = Self::hit(s, &r)?;
            if !s.is_stop {
                r.d = refract(r.d, n, s.n_before[ch], s.n_after[ch])?;
            }
            r.o = p;
        }
        Some(r)
    }

    /// The sensor z that minimises the RMS spot radius of the rays from
    /// the axial object point at lens-frame z = `object_z` (mm) through a
    /// grid of points filling the front surface's clear aperture, index set
    /// `ch`: the rays leave as `p(z) = a + b·z` (xy), and
    /// `Σ|a + b·z|²` is least at `z = −Σa·b / Σb·b`. `None` if no ray gets
    /// through.
    pub fn best_focus_z(&self, object_z: f64, ch: usize) -> Option<f64> {
        let front = &self.surfaces[0];
        let h = front.semi_aperture2.sqrt();
        const N: usize = 48;
        let (mut ab, mut bb) = (0.0, 0.0);
        let mut count = 0;
        for i in 0..N {
            for j in 0..N {
                let x = h * (2.0 * (i as f64 + 0.5) / N as f64 - 1.0);
                let y = h * (2.0 * (j as f64 + 0.5) / N as f64 - 1.0);
                if x * x + y * y > h * h {
                    continue;
                }
                let o = DVec3::new(0.0, 0.0, object_z);
                let target = DVec3::new(x, y, front.z);
                let r = LensRay {
                    o,
                    d: (target - o).normalize(),
                };
                let Some(out) = self.trace_from_scene(r, ch) else {
                    continue;
                };
                if out.d.z >= -1e-9 {
                    continue;
                }
                let b = DVec2::new(out.d.x / out.d.z, out.d.y / out.d.z);
                let a = DVec2::new(out.o.x, out.o.y) - b * out.o.z;
                ab += a.dot(b);
                bb += b.dot(b);
                count += 1;
            }
        }
        (count > 0 && bb > 0.0).then(|| -ab / bb)
    }
}

/// Per radial distance on the sensor, the rectangle of the rear vertex
/// plane through which rays from a sensor point on the +x axis reach the
/// scene (pbrt-v4's exit-pupil bounds): rays are sampled only there.
#[derive(Clone, Debug, PartialEq)]
pub struct PupilBounds {
    /// Sensor radius covered, mm.
    pub max_radius: f64,
    /// `[min_x, min_y, max_x, max_y]` on the rear plane (mm), per bin of
    /// sensor radius; empty (min > max) where no ray passes.
    pub bins: Vec<[f64; 4]>,
}

/// Number of radial bins of [`PupilBounds`].
pub const PUPIL_BINS: usize = 32;
/// Grid side of the search over the rear plane, per bin.
const PUPIL_GRID: usize = 96;

impl PupilBounds {
    /// Bounds for a sensor at lens-frame z = `sensor_z`, covering sensor
    /// radii up to `max_radius` mm, for the index sets `channels`. Each bin
    /// `[r0, r1]` is searched from the sensor points at `r0`, the middle
    /// and `r1` over a `96×96` grid on a square of 1.5× the rear clear
    /// radius, then grown by one grid cell on every side.
    pub fn new(sys: &LensSystem, sensor_z: f64, max_radius: f64, channels: &[usize]) -> Self {
        let rear = sys.surfaces.last().expect("surfaces");
        let half = 1.5 * rear.semi_aperture2.sqrt();
        let cell = 2.0 * half / PUPIL_GRID as f64;
        let rz = sys.rear_z();
        let bins = (0..PUPIL_BINS)
            .map(|b| {
                let r0 = max_radius * b as f64 / PUPIL_BINS as f64;
                let r1 = max_radius * (b + 1) as f64 / PUPIL_BINS as f64;
                let mut bb = [f64::INFINITY, f64::INFINITY, -f64::INFINITY, -f64::INFINITY];
                for r in [r0, 0.5 * (r0 + r1), r1] {
                    let o = DVec3::new(r, 0.0, sensor_z);
                    for i in 0..PUPIL_GRID {
                        for j in 0..PUPIL_GRID {
                            let x = -half + (i as f64 + 0.5) * cell;
                            let y = -half + (j as f64 + 0.5) * cell;
                            let d = (DVec3::new(x, y, rz) - o).normalize();
                            let ok = channels.iter().any(|&ch| {
                                sys.trace_from_sensor(LensRay { o, d }, ch, &Aperture::Circle)
                                    .is_some()
                            });
                            if ok {
                                bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
                            }
                        }
                    }
                }
                if bb[0] <= bb[2] {
                    [
                        (bb[0] - cell).max(-half),
                        (bb[1] - cell).max(-half),
                        (bb[2] + cell).min(half),
                        (bb[3] + cell).min(half),
                    ]
                } else {
                    bb
                }
            })
            .collect();
        Self { max_radius, bins }
    }

    /// The bounds for sensor radius `r` (mm).
    #[inline]
    pub fn bin(&self, r: f64) -> &[f64; 4] {
        let b = ((r / self.max_radius) * PUPIL_BINS as f64) as usize;
        &self.bins[b.min(PUPIL_BINS - 1)]
    }
}

/// Number of bins of the sensor point's polar angle in [`StopBounds`] for a
/// stop that is not round.
pub const STOP_ANGLE_BINS: usize = 24;
/// Grid side of the search over a radial bin's [`PupilBounds`] rectangle,
/// per node of [`StopBounds`].
const STOP_GRID: usize = 48;
/// Number of rows (strips of equal height) of a [`StopCell`].
pub const STOP_ROWS: usize = 16;

/// One cell of [`StopBounds`]: a rectangle of the rear vertex plane (mm,
/// rotated frame) cut into 16 rows of equal height `row_h`, each open over
/// an interval `[x0, x1]` holding every passing ray; rays are sampled
/// uniformly over the union of the intervals (area `Σ(x1 − x0)·row_h`,
/// mm²): `u.y` picks the row by its width's share (and the height in
/// it), `u.x` the position along it, so both dimensions stay stratified.
#[derive(Clone, Debug, PartialEq)]
pub struct StopCell {
    /// Lowest y of the rectangle, mm.
    pub y0: f64,
    /// Row height, mm.
    pub row_h: f64,
    /// Per row, `[x0, x1]` (mm); `x0 = x1` where closed.
    pub rows: [[f64; 2]; STOP_ROWS],
    /// Running sums of the rows' widths (mm), `cdf[k]` before row `k`;
    /// `cdf[16]` the total.
    pub cdf: [f64; STOP_ROWS + 1],
}

impl StopCell {
    /// A cell no ray passes.
    const CLOSED: Self = Self {
        y0: 0.0,
        row_h: 0.0,
        rows: [[0.0; 2]; STOP_ROWS],
        cdf: [0.0; STOP_ROWS + 1],
    };

    /// Area sampled, mm².
    #[inline]
    pub fn area(&self) -> f64 {
        self.cdf[STOP_ROWS] * self.row_h
    }

    /// The point (rotated frame, mm) for `u` ∈ [0,1)², uniform over the
    /// open area; `None` if it is empty.
    #[inline]
    pub fn sample(&self, u: [f64; 2]) -> Option<[f64; 2]> {
        let total = self.cdf[STOP_ROWS];
        if !(total > 0.0 && self.row_h > 0.0) {
            return None;
        }
        let t = u[1] * total;
        let mut k = 0;
        while k + 1 < STOP_ROWS && self.cdf[k + 1] <= t {
            k += 1;
        }
        let [x0, x1] = self.rows[k];
        let w = x1 - x0;
        if w <= 0.0 {
            return None;
        }
        let fy = ((t - self.cdf[k]) / w).clamp(0.0, 1.0);
        Some([x0 + u[0] * w, self.y0 + (k as f64 + fy) * self.row_h])
    }
}

/// Exit-pupil bounds that know the stop's shape: per bin of sensor radius
/// *and* of the sensor point's polar angle `φ = atan2(y, x)` ∈ [0, 2π)
/// (radians), a [`StopCell`] of the rear vertex plane, in the frame rotated
/// by `φ` (the frame [`super::RealisticLens::lens_ray`] samples in), holding
/// the rays that pass the stop's actual shape. A round stop is rotationally
/// symmetric: one angle bin.
#[derive(Clone, Debug, PartialEq)]
pub struct StopBounds {
    /// Sensor radius covered, mm.
    pub max_radius: f64,
    /// Number of angle bins (1 for a round stop).
    pub angle_bins: usize,
    /// Index `radial·angle_bins + angle`.
    pub cells: Vec<StopCell>,
}

impl StopBounds {
    /// The bounds for `stop` from the round-stop bounds `pupil` (a shaped
    /// stop lies inside the round one, so its rays are a subset). At each
    /// node `(r_k, φ_m)` (`r_k = k·max_radius/32`, `k = 0..=32`;
    /// `φ_m = m·2π/24`, one angle for a round stop) rays from the sensor
    /// point at radius `r_k`, angle `φ_m` are traced through a `48×48` grid
    /// on the rectangle of the radial bins next to `r_k` (rotated frame),
    /// with the stop's shape. A cell's rectangle is the bounding box of its
    /// four corner nodes' passing points grown by one grid cell `g` on
    /// every side (clipped to the round-stop rectangle of its radial bin);
    /// a sub-rectangle is active where some passing point lies within `g`
    /// of it. The rotation across a 15° bin moves the pupil's outline by at
    /// most `1 − cos 7.5° ≈ 0.9 %` of its radius between nodes, under the
    /// margin `g` (~2 % of the pupil's diameter).
    pub fn new(
        sys: &LensSystem,
        sensor_z: f64,
        pupil: &PupilBounds,
        channels: &[usize],
        stop: &Aperture,
    ) -> Self {
        let na = if matches!(stop, Aperture::Circle) {
            1
        } else {
            STOP_ANGLE_BINS
        };
        let grid = StopNodes {
            sys,
            sensor_z,
            rz: sys.rear_z(),
            pupil,
            channels,
            stop,
            na,
        };
        // Node (k, m) at index k·na + m; nodes are independent, so found in
        // parallel (the result is the same whatever the thread count).
        let nodes: Vec<NodePoints> = (0..(PUPIL_BINS + 1) * na)
            .into_par_iter()
            .map(|idx| grid.node(idx))
            .collect();
        let mut cells = Vec::with_capacity(PUPIL_BINS * na);
        for b in 0..PUPIL_BINS {
            let clip = &pupil.bins[b];
            for m in 0..na {
                cells.push(StopCell::from_nodes(&nodes, na, b, m, clip));
            }
        }
        Self {
            max_radius: pupil.max_radius,
            angle_bins: na,
            cells,
        }
    }

    /// The cell for the sensor point at radius `r` (mm) and polar angle of
    /// direction cosines `(cs, sn)` (`(1, 0)` at the centre).
    #[inline]
    pub fn cell(&self, r: f64, cs: f64, sn: f64) -> &StopCell {
        let b = (((r / self.max_radius) * PUPIL_BINS as f64) as usize).min(PUPIL_BINS - 1);
        let m = if self.angle_bins == 1 {
            0
        } else {
            let phi = sn.atan2(cs).rem_euclid(std::f64::consts::TAU);
            ((phi / std::f64::consts::TAU * self.angle_bins as f64) as usize)
                .min(self.angle_bins - 1)
        };
        &self.cells[b * self.angle_bins + m]
    }
}

/// One node's rays that pass the stop: the points of the rear vertex plane
/// they cross (rotated frame, mm) and the node's grid cell `g` (mm, the
/// larger side; 0 where the node's domain is empty).
type NodePoints = (Vec<[f64; 2]>, f64);

/// What tracing a node of [`StopBounds::new`] needs: the lens, the sensor,
/// the round-stop bounds the grid is laid on and the stop's shape.
struct StopNodes<'a> {
    sys: &'a LensSystem,
    /// Sensor plane, lens-frame z (mm).
    sensor_z: f64,
    /// Rear vertex plane, lens-frame z (mm).
    rz: f64,
    pupil: &'a PupilBounds,
    /// Index sets traced; a ray passes if it passes in any of them.
    channels: &'a [usize],
    stop: &'a Aperture,
    /// Number of angle bins.
    na: usize,
}

impl StopNodes<'_> {
    /// Node `idx = k·na + m`: the sensor point at radius
    /// `r_k = k·max_radius/32` (mm) and angle `φ_m = m·2π/na` (radians).
    /// Its domain is the union of the round-stop rectangles of the radial
    /// bins `k − 1` and `k` (clamped at the ends); a `48×48` grid of cell
    /// centres `(px, py)` on it, in the frame rotated by `φ_m`, is turned
    /// back to `(cos φ·px − sin φ·py, sin φ·px + cos φ·py)` on the rear
    /// plane and traced from the sensor point with the stop's shape.
    fn node(&self, idx: usize) -> NodePoints {
        let (na, pupil) = (self.na, self.pupil);
        let (k, m) = (idx / na, idx % na);
        let r = pupil.max_radius * k as f64 / PUPIL_BINS as f64;
        let (a, b) = (
            &pupil.bins[k.saturating_sub(1)],
            &pupil.bins[k.min(PUPIL_BINS - 1)],
        );
        let dom = [
            a[0].min(b[0]),
            a[1].min(b[1]),
            a[2].max(b[2]),
            a[3].max(b[3]),
        ];
        if dom[0] > dom[2] || dom[1] > dom[3] {
            return (Vec::new(), 0.0);
        }
        let cw = (dom[2] - dom[0]) / STOP_GRID as f64;
        let chh = (dom[3] - dom[1]) / STOP_GRID as f64;
        let phi = std::f64::consts::TAU * m as f64 / na as f64;
        let (sn, cs) = phi.sin_cos();
        let o = DVec3::new(r * cs, r * sn, self.sensor_z);
        let mut pts = Vec::new();
        for i in 0..STOP_GRID {
            for j in 0..STOP_GRID {
                let px = dom[0] + (i as f64 + 0.5) * cw;
                let py = dom[1] + (j as f64 + 0.5) * chh;
                let p = DVec3::new(cs * px - sn * py, sn * px + cs * py, self.rz);
                let d = (p - o).normalize();
                let ok = self.channels.iter().any(|&ch| {
                    self.sys
                        .trace_from_sensor(LensRay { o, d }, ch, self.stop)
                        .is_some()
                });
                if ok {
                    pts.push([px, py]);
                }
            }
        }
        (pts, cw.max(chh))
    }
}

impl StopCell {
    /// Cell `(b, m)` (radial bin `b`, angle bin `m` of `na`) from the
    /// passing points of its four corner nodes `(b | b+1, m | m+1 mod na)`
    /// (`nodes` at index `k·na + m`): their bounding box grown by the
    /// margin `g` (the corners' largest grid cell, doubled for a shaped
    /// stop, which turns with the angle) and clipped to `clip`, the
    /// round-stop rectangle `[min_x, min_y, max_x, max_y]` of bin `b`
    /// (mm). Closed where that rectangle is empty.
    fn from_nodes(nodes: &[NodePoints], na: usize, b: usize, m: usize, clip: &[f64; 4]) -> Self {
        let corners = [(b, m), (b + 1, m), (b, (m + 1) % na), (b + 1, (m + 1) % na)];
        let mut bb = [f64::INFINITY, f64::INFINITY, -f64::INFINITY, -f64::INFINITY];
        let mut g = 0.0f64;
        for &(k, mm) in &corners {
            let (pts, c) = &nodes[k * na + mm];
            for p in pts {
                bb = [
                    bb[0].min(p[0]),
                    bb[1].min(p[1]),
                    bb[2].max(p[0]),
                    bb[3].max(p[1]),
                ];
            }
            g = g.max(*c);
        }
        // A shape turns with the angle: twice the margin.
        if na > 1 {
            g *= 2.0;
        }
        let rect = [
            (bb[0] - g).max(clip[0]),
            (bb[1] - g).max(clip[1]),
            (bb[2] + g).min(clip[2]),
            (bb[3] + g).min(clip[3]),
        ];
        if !(rect[0] < rect[2] && rect[1] < rect[3]) {
            return Self::CLOSED;
        }
        let pts = corners.iter().flat_map(|&(k, mm)| &nodes[k * na + mm].0);
        Self::from_points(rect, g, pts)
    }

    /// The cell on `rect` (`[min_x, min_y, max_x, max_y]`, mm) cut into
    /// [`STOP_ROWS`] rows of height `row_h = (max_y − min_y)/16`: a row is
    /// active over the x span of the passing points `pts` within the margin
    /// `g` (mm) of it, each point covering `[x − g, x + g]` in the rows
    /// `[y − g, y + g]` meets; the span is clipped to the rectangle, and a
    /// row no point reaches is closed (`x0 = x1`). `cdf` sums the widths.
    fn from_points<'p>(rect: [f64; 4], g: f64, pts: impl Iterator<Item = &'p [f64; 2]>) -> Self {
        let row_h = (rect[3] - rect[1]) / STOP_ROWS as f64;
        let row = |y: f64| {
            ((y - rect[1]) / row_h)
                .floor()
                .clamp(0.0, (STOP_ROWS - 1) as f64) as usize
        };
        let mut span = [[f64::INFINITY, -f64::INFINITY]; STOP_ROWS];
        for p in pts {
            for s in &mut span[row(p[1] - g)..=row(p[1] + g)] {
                s[0] = s[0].min(p[0] - g);
                s[1] = s[1].max(p[0] + g);
            }
        }
        let mut c = Self {
            y0: rect[1],
            row_h,
            ..Self::CLOSED
        };
        for (i, s) in span.iter().enumerate() {
            let (x0, x1) = (s[0].max(rect[0]), s[1].min(rect[2]));
            c.rows[i] = if x0 < x1 { [x0, x1] } else { [rect[0]; 2] };
            c.cdf[i + 1] = c.cdf[i] + (c.rows[i][1] - c.rows[i][0]);
        }
        c
    }
}
