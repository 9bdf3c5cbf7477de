//! Sampling warps: maps from the unit square [0,1)² to other domains, with
//! their densities and, where useful, inverses.
//!
//! Each warp keeps stratification: nearby points of the square land near
//! each other, and equal areas map to equal areas (measure-preserving up to
//! the stated density), so a stratified input stays stratified.

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

/// Shirley–Chiu concentric map of [0,1)² onto the unit disk; area-preserving
/// (density 1/π) and low distortion.
#[inline]
pub fn square_to_concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, FRAC_PI_2 - FRAC_PI_4 * (o.x / o.y))
    };
    Vec2::new(r * theta.cos(), r * theta.sin())
}

/// Inverse of [`square_to_concentric_disk`].
pub fn concentric_disk_to_square(p: Vec2) -> Vec2 {
    let r = p.length();
    if r == 0.0 {
        return Vec2::splat(0.5);
    }
    let mut phi = p.y.atan2(p.x);
    if phi < -FRAC_PI_4 {
        phi += TAU;
    }
    let (a, b) = if phi < FRAC_PI_4 {
        (r, phi * r / FRAC_PI_4)
    } else if phi < 3.0 * FRAC_PI_4 {
        (-(phi - FRAC_PI_2) * r / FRAC_PI_4, r)
    } else if phi < 5.0 * FRAC_PI_4 {
        (-r, -(phi - PI) * r / FRAC_PI_4)
    } else {
        ((phi - 3.0 * FRAC_PI_2) * r / FRAC_PI_4, -r)
    };
    (Vec2::new(a, b) + Vec2::ONE) * 0.5
}

/// Cosine-weighted hemisphere around +z (Malley's method); density
/// `cos θ / π` per steradian.
#[inline]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`], 1/sr.
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) / PI
}

/// Uniform direction on the unit sphere; density `1/(4π)` per steradian.
#[inline]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = TAU * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_sphere`], 1/sr.
pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Uniform point in the triangle (barycentrics `(b0, b1)`, `b2 = 1−b0−b1`),
/// Heitz's low-distortion square-to-triangle map (2019).
#[inline]
pub fn square_to_triangle(u: Vec2) -> (f32, f32) {
    let (b0, b1);
    if u.x < u.y {
        b0 = u.x / 2.0;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0;
        b0 = u.x - b1;
    }
    (b0, b1)
}

/// Uniform point in a regular polygon with `n ≥ 3` corners on the unit
/// circle; corner `k` at angle `θₖ = π/2 + rotation + 2πk/n` (radians,
/// counter-clockwise from +x, so `rotation = 0` puts a corner at +y).
///
/// `u.x` picks one of the `n` equal-area wedges (centre, corner k, corner
/// k+1) and is rescaled to [0,1) for reuse, so the map is area-uniform and
/// stratification of `u` is kept within each wedge. Density `1/area` with
/// `area = n/2 · sin(2π/n)`.
pub fn square_to_polygon(u: Vec2, n: u32, rotation: f32) -> Vec2 {
    let nf = n as f32;
    let s = u.x * nf;
    let k = (s as u32).min(n - 1);
    let ux = s - k as f32;
    let a0 = FRAC_PI_2 + rotation + TAU * k as f32 / nf;
    let a1 = a0 + TAU / nf;
    let c0 = Vec2::new(a0.cos(), a0.sin());
    let c1 = Vec2::new(a1.cos(), a1.sin());
    // Uniform in the wedge triangle (0, c0, c1), parameterized so that u.y
    // is the radial coordinate: r = sqrt(u.y), then linear along the edge.
    let r = u.y.sqrt();
    c0 * (r * (1.0 - ux)) + c1 * (r * ux)
}

/// Area of the regular polygon of [`square_to_polygon`] (unit circumradius).
pub fn polygon_area(n: u32) -> f32 {
    0.5 * n as f32 * (TAU / n as f32).sin()
}

/// Uniform point in a regular polygon with curved blades: `n ≥ 3` corners on
/// the unit circle at the angles of [`square_to_polygon`], and between two
/// corners a boundary that blends the straight edge toward the circular arc.
///
/// In wedge coordinates (angle `ψ ∈ [−α, α]` from the wedge's mid-line,
/// `α = π/n`) the boundary radius is
/// `r_b(ψ)² = (1−k)·cos²α / cos²ψ + k`, `k = roundness ∈ [0, 1]`: the straight
/// edge (`r = cos α / cos ψ`) at `k = 0`, the unit circle at `k = 1`, and the
/// corners stay on the unit circle for every `k`.
///
/// Area-uniform without rejection: `u` is first mapped onto the unit disk
/// by the concentric map ([`square_to_concentric_disk`], which keeps 2D
/// stratification far better than a polar map), giving a radius `ρ` (`ρ²`
/// uniform) and an angle `φ` (uniform). The angle, measured from corner 0,
/// picks one of the `n` equal wedges and, rescaled, the wedge angle ψ by
/// inverting the wedge's area CDF `F(ψ) = ½[(1−k)cos²α·tan ψ + kψ]`
/// (Newton with a bisection bracket; monotone); the point is at radius
/// `ρ·r_b(ψ)`. Density `1/area`, area from [`rounded_polygon_area`].
pub fn square_to_rounded_polygon(u: Vec2, n: u32, rotation: f32, roundness: f32) -> Vec2 {
    let nf = n as f64;
    let d = square_to_concentric_disk(u);
    let rho2 = d.length_squared().min(1.0) as f64;
    if rho2 == 0.0 {
        return Vec2::ZERO;
    }
    // Angle from corner 0, as a fraction of the full turn.
    let corner0 = std::f64::consts::FRAC_PI_2 + rotation as f64;
    let turn = ((d.y as f64).atan2(d.x as f64) - corner0).rem_euclid(std::f64::consts::TAU)
        / std::f64::consts::TAU;
    let s = turn * nf;
    let wedge = (s as u32).min(n - 1);
    let ux = (s - wedge as f64).clamp(0.0, 1.0);
    let alpha = std::f64::consts::PI / nf;
    let k = roundness.clamp(0.0, 1.0) as f64;
    let a = (1.0 - k) * alpha.cos() * alpha.cos();
    // Twice the area CDF (odd in ψ) and its derivative r_b².
    let f = |p: f64| a * p.tan() + k * p;
    let total = f(alpha);
    let target = (2.0 * ux - 1.0) * total;
    let (mut lo, mut hi) = (-alpha, alpha);
    let mut psi = target / (a + k);
    psi = psi.clamp(lo, hi);
    for _ in 0..32 {
        let v = f(psi) - target;
        if v.abs() < 1e-12 {
            break;
        }
        if v > 0.0 {
            hi = psi;
        } else {
            lo = psi;
        }
        let c = psi.cos();
        let d = a / (c * c) + k;
        let mut next = psi - v / d;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - psi).abs() < 1e-10 {
            psi = next;
            break;
        }
        psi = next;
    }
    let c = psi.cos();
    let rb = (a / (c * c) + k).sqrt();
    let r = rb * rho2.sqrt();
    let angle = corner0 + std::f64::consts::TAU * wedge as f64 / nf + alpha + psi;
    Vec2::new((r * angle.cos()) as f32, (r * angle.sin()) as f32)
}

/// Whether unit lens point `a` lies in the rounded polygon of
/// [`square_to_rounded_polygon`] (`roundness` 0: the straight polygon of
/// [`square_to_polygon`]): with `ψ` the angle of `a` from the mid-line of
/// its wedge, `|a|² ≤ (1−k)·cos²α / cos²ψ + k`, `α = π/n`.
pub fn inside_rounded_polygon(a: Vec2, n: u32, rotation: f32, roundness: f32) -> bool {
    let alpha = std::f32::consts::PI / n as f32;
    let theta0 = std::f32::consts::FRAC_PI_2 + rotation;
    let t = (a.y.atan2(a.x) - theta0).rem_euclid(2.0 * alpha);
    let psi = t - alpha;
    let k = roundness.clamp(0.0, 1.0);
    let c = alpha.cos() / psi.cos();
    a.length_squared() <= (1.0 - k) * c * c + k
}

/// Area of the rounded polygon of [`square_to_rounded_polygon`] (unit
/// circumradius): `n·[(1−k)·sin α·cos α + k·α]`, `α = π/n`; the straight
/// polygon's area at `k = 0`, π at `k = 1`.
pub fn rounded_polygon_area(n: u32, roundness: f32) -> f32 {
    let alpha = PI / n as f32;
    let k = roundness.clamp(0.0, 1.0);
    n as f32 * ((1.0 - k) * alpha.sin() * alpha.cos() + k * alpha)
}

/// True if `p` lies inside the rounded polygon of
/// [`square_to_rounded_polygon`] (boundary included, tolerance `eps`).
pub fn rounded_polygon_contains(p: Vec2, n: u32, rotation: f32, roundness: f32, eps: f32) -> bool {
    let r = p.length();
    if r == 0.0 {
        return true;
    }
    let alpha = PI / n as f32;
    let k = roundness.clamp(0.0, 1.0);
    // Angle from the first wedge's mid-line, folded into [−α, α].
    let phi = p.y.atan2(p.x) - (FRAC_PI_2 + rotation + alpha);
    let w = TAU / n as f32;
    let psi = phi - w * (phi / w).round();
    let c = alpha.cos();
    let rb = ((1.0 - k) * c * c / (psi.cos() * psi.cos()) + k).sqrt();
    r <= rb + eps
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> impl Iterator<Item = Vec2> {
        (0..n * n).map(move |i| {
            Vec2::new(
                ((i % n) as f32 + 0.37) / n as f32,
                ((i / n) as f32 + 0.61) / n as f32,
            )
        })
    }

    #[test]
    fn concentric_round_trip() {
        for u in grid(40) {
            let p = square_to_concentric_disk(u);
            assert!(p.length() <= 1.0 + 1e-6);
            let back = concentric_disk_to_square(p);
            assert!((back - u).length() < 1e-4, "{u} -> {p} -> {back}");
        }
    }

    #[test]
    fn concentric_is_area_uniform() {
        // Equal-area annuli receive equal counts.
        let n = 400;
        let mut bins = [0usize; 4];
        for u in grid(n) {
            let r2 = square_to_concentric_disk(u).length_squared();
            bins[((r2 * 4.0) as usize).min(3)] += 1;
        }
        for b in bins {
            let expected = (n * n / 4) as f64;
            assert!(((b as f64) - expected).abs() / expected < 0.01, "{bins:?}");
        }
    }

    #[test]
    fn cosine_hemisphere_mean_cos() {
        // E[cos θ] under p = cos/π is 2/3.
        let n = 100;
        let mean: f32 = grid(n)
            .map(|u| square_to_cosine_hemisphere(u).z)
            .sum::<f32>()
            / (n * n) as f32;
        assert!((mean - 2.0 / 3.0).abs() < 2e-3, "{mean}");
    }

    #[test]
    fn polygon_corners_and_uniformity() {
        let n = 6;
        let rot = 0.3;
        let area = polygon_area(n);
        // Every sample lies inside the polygon (inside every edge half-plane).
        let corners: Vec<Vec2> = (0..n)
            .map(|k| {
                let a = FRAC_PI_2 + rot + TAU * k as f32 / n as f32;
                Vec2::new(a.cos(), a.sin())
            })
            .collect();
        let mut left = 0usize;
        let g = 120;
        for u in grid(g) {
            let p = square_to_polygon(u, n, rot);
            for k in 0..n as usize {
                let a = corners[k];
                let b = corners[(k + 1) % n as usize];
                let e = b - a;
                assert!(e.perp_dot(p - a) >= -1e-5, "outside edge {k}: {p}");
            }
            if p.x < 0.0 {
                left += 1;
            }
        }
        // Centrally symmetric shape: half the area is left of the y axis
        // (after rotation the polygon with even n is centrally symmetric).
        let frac = left as f32 / (g * g) as f32;
        assert!((frac - 0.5).abs() < 0.01, "{frac}");
        assert!((area - 2.598_076).abs() < 1e-4);
    }

    #[test]
    fn triangle_map_in_range() {
        for u in grid(30) {
            let (b0, b1) = square_to_triangle(u);
            assert!(b0 >= 0.0 && b1 >= 0.0 && b0 + b1 <= 1.0 + 1e-6);
        }
    }
}
