//! Which light next-event estimation samples at a shading point: the
//! finite emitters by a [`LightTree`] (each point and spot light, each
//! sphere and quad of an area light, each triangle of an emissive mesh),
//! the infinite ones (environment, directional) by their estimated
//! irradiance where the camera looks.
//!
//! An infinite light is picked with probability `p_infinite`, the share
//! of the infinite lights in [`super::selection_weights`] (the global
//! selection this replaced), and then among them by those weights; else
//! the tree picks a unit by its importance at the point. Without finite
//! units `p_infinite` is 1, without infinite lights 0.

use super::light_tree::{LightBounds, LightTree};
use crate::geometry::Aabb;
use crate::geometry::shapes::{PrimId, Primitives};
use crate::sampling::distribution::Distribution1D;
use crate::shading::light::{Light, luminance};
use glam::Vec3;
use std::f32::consts::PI;

/// One unit of the tree: a light, and for an area light the primitive of
/// its shape (sampled on its own).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightUnit {
    /// Index into the scene's lights.
    pub light: u32,
    /// The primitive of an area light; `None` for point and spot lights.
    pub prim: Option<PrimId>,
}

/// The pick of [`LightSampler::sample`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightPick {
    pub unit: LightUnit,
    /// Probability of the pick (dimensionless, > 0).
    pub pmf: f32,
}

/// Next-event estimation's light selection (see the module docs).
#[derive(Clone, Debug)]
pub struct LightSampler {
    tree: LightTree,
    units: Vec<LightUnit>,
    /// `(primitive, unit)` of the area lights' units, by primitive.
    unit_of_prim: Vec<(PrimId, u32)>,
    /// The infinite lights' indices, and the selection among them.
    infinite: Vec<u32>,
    infinite_select: Distribution1D,
    /// Probability of picking an infinite light.
    p_infinite: f32,
}

/// An area light's mean luminance over one primitive (W·m⁻²·sr⁻¹):
/// `(texture, scale, primitive)` → luminance.
pub type MeanRadiance<'a> = dyn Fn(u32, Vec3, PrimId) -> f32 + 'a;

impl LightSampler {
    /// The sampler over `lights`; `weights` are the global selection
    /// weights ([`super::selection_weights`], one per light), used for the
    /// split between the tree and the infinite lights and among the
    /// latter. `radiance` gives an area light's mean luminance over one
    /// of its primitives (exact for constant emission; for a texture an
    /// estimate, which only weighs the choice).
    pub fn new(
        lights: &[Light],
        weights: &[f32],
        primitives: &Primitives,
        radiance: &MeanRadiance<'_>,
    ) -> LightSampler {
        let mut units = Vec::new();
        let mut bounds = Vec::new();
        let mut infinite = Vec::new();
        let (mut w_inf, mut w_all) = (0.0f32, 0.0f32);
        for (i, l) in lights.iter().enumerate() {
            w_all += weights[i];
            let light = i as u32;
            match l {
                Light::Environment(_) | Light::Directional { .. } => {
                    infinite.push(light);
                    w_inf += weights[i];
                }
                Light::Point {
                    position,
                    intensity,
                } => {
                    units.push(LightUnit { light, prim: None });
                    bounds.push(point_bounds(
                        *position,
                        luminance(*intensity),
                        Vec3::Z,
                        -1.0,
                        0.0,
                    ));
                }
                Light::Spot(s) => {
                    // The full intensity within the inner cone, falling to
                    // 0 at the outer: θ_o the inner angle, θ_e the rest.
                    let (inner, outer) = (
                        s.cos_inner.clamp(-1.0, 1.0).acos(),
                        s.cos_outer.clamp(-1.0, 1.0).acos(),
                    );
                    units.push(LightUnit { light, prim: None });
                    bounds.push(point_bounds(
                        s.position,
                        luminance(s.intensity),
                        s.axis,
                        s.cos_inner,
                        (outer - inner).max(0.0).cos(),
                    ));
                }
                Light::Area {
                    shape,
                    radiance: tex,
                    scale,
                } => {
                    for part in primitives.emitter_parts(*shape) {
                        let phi = PI * radiance(*tex, *scale, part.prim) * part.area;
                        let (w, cos_o) = match part.normal {
                            Some(n) => (n, 1.0),
                            None => (Vec3::Z, -1.0),
                        };
                        units.push(LightUnit {
                            light,
                            prim: Some(part.prim),
                        });
                        bounds.push(LightBounds {
                            bounds: part.bounds,
                            phi,
                            w,
                            cos_theta_o: cos_o,
                            cos_theta_e: 0.0,
                            two_sided: false,
                        });
                    }
                }
            }
        }
        let tree = LightTree::build(&bounds);
        let mut unit_of_prim: Vec<(PrimId, u32)> = units
            .iter()
            .enumerate()
            .filter_map(|(k, u)| u.prim.map(|p| (p, k as u32)))
            .collect();
        unit_of_prim.sort_by_key(|(p, _)| p.raw());
        let p_infinite = if infinite.is_empty() {
            0.0
        } else if tree.is_empty() || w_all.is_nan() || w_all <= 0.0 {
            1.0
        } else {
            (w_inf / w_all).clamp(0.0, 1.0)
        };
        let inf_w: Vec<f32> = infinite.iter().map(|&i| weights[i as usize]).collect();
        LightSampler {
            tree,
            units,
            unit_of_prim,
            infinite_select: Distribution1D::new(&inf_w),
            infinite,
            p_infinite,
        }
    }

    /// Picks a light for the point `p` with normal `n` (`u` in [0, 1));
    /// `None` when no light can reach it.
    #[inline]
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<LightPick> {
        if u < self.p_infinite {
            let (k, pmf, _) = self.infinite_select.sample_discrete(u / self.p_infinite);
            return Some(LightPick {
                unit: LightUnit {
                    light: self.infinite[k],
                    prim: None,
                },
                pmf: self.p_infinite * pmf,
            });
        }
        let u = ((u - self.p_infinite) / (1.0 - self.p_infinite))
            .clamp(0.0, crate::sampling::sampler::ONE_MINUS_EPS);
        let (k, pmf) = self.tree.sample(p, n, u)?;
        Some(LightPick {
            unit: self.units[k as usize],
            pmf: (1.0 - self.p_infinite) * pmf,
        })
    }

    /// The probability that [`LightSampler::sample`] picks infinite light
    /// `light`.
    pub fn pmf_infinite(&self, light: u32) -> f32 {
        match self.infinite.iter().position(|&i| i == light) {
            Some(k) => self.p_infinite * self.infinite_select.pmf(k),
            None => 0.0,
        }
    }

    /// The probability that [`LightSampler::sample`] picks the unit of
    /// primitive `prim` (of an area light) at `(p, n)`; 0 if none has it.
    #[inline]
    pub fn pmf_prim(&self, p: Vec3, n: Vec3, prim: PrimId) -> f32 {
        let Ok(i) = self
            .unit_of_prim
            .binary_search_by_key(&prim.raw(), |(q, _)| q.raw())
        else {
            return 0.0;
        };
        (1.0 - self.p_infinite) * self.tree.pmf(p, n, self.unit_of_prim[i].1)
    }

    /// The finite units (the tree's leaves' contents, power 0 included).
    pub fn units(&self) -> &[LightUnit] {
        &self.units
    }

    /// Number of finite units in the tree (of power > 0).
    pub fn tree_units(&self) -> usize {
        self.tree.len()
    }

    /// Seconds the tree's build took, and the sampler's heap bytes.
    pub fn build_cost(&self) -> (f64, usize) {
        (
            self.tree.build_seconds,
            self.tree.heap_bytes()
                + self.units.capacity() * size_of::<LightUnit>()
                + self.unit_of_prim.capacity() * size_of::<(PrimId, u32)>(),
        )
    }
}

impl Default for LightSampler {
    /// No lights: nothing is ever picked.
    fn default() -> Self {
        LightSampler {
            tree: LightTree::default(),
            units: Vec::new(),
            unit_of_prim: Vec::new(),
            infinite: Vec::new(),
            infinite_select: Distribution1D::new(&[]),
            p_infinite: 0.0,
        }
    }
}

/// The bounds of a point emitter of luminance intensity `i` (W/sr) about
/// axis `w`: power `4π·i`.
fn point_bounds(p: Vec3, i: f32, w: Vec3, cos_o: f32, cos_e: f32) -> LightBounds {
    LightBounds {
        bounds: Aabb::from_points(p, p),
        phi: 4.0 * PI * i,
        w,
        cos_theta_o: cos_o,
        cos_theta_e: cos_e,
        two_sided: false,
    }
}
