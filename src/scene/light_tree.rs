//! Many-light sampling by importance: a bounding volume hierarchy over the
//! scene's finite emitters (a light tree), after Conty Estevez and Kulla
//! (2018) in the form of pbrt-v4's `BVHLightSampler`.
//!
//! Each emitter (a point or spot light, a sphere, a quad, one triangle of
//! an emissive mesh) is a *unit* with [`LightBounds`]: a box, its power,
//! and the cone of its normals and emission. An interior node bounds its
//! children the same way. At a shading point `p` with normal `n` the tree
//! is walked from the root, each child chosen in proportion to its
//! [`LightBounds::importance`] at `(p, n)`, an upper-bound-like estimate
//! of what the node's lights deliver there; the product of the choices is
//! the unit's probability, and [`LightTree::pmf`] recomputes it for a unit
//! found by BSDF sampling by walking the unit's path from the root (its
//! bit trail). Both walk the same nodes with the same arithmetic, so MIS
//! weights agree exactly.
//!
//! Units of zero power (black, zero-area, NaN radiance) are not in the
//! tree: their probability is 0, and BSDF sampling alone finds them (with
//! MIS weight 1), so the estimate stays unbiased.

use crate::geometry::Aabb;
use glam::Vec3;
use std::f32::consts::PI;

/// A cone of directions: unit axis `w` and the cosine of its half-angle
/// (`-1`: the whole sphere).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cone {
    w: Vec3,
    cos_theta: f32,
}

impl Cone {
    const SPHERE: Cone = Cone {
        w: Vec3::Z,
        cos_theta: -1.0,
    };

    /// The smallest cone (of pbrt-v4's construction) holding both.
    fn union(a: Cone, b: Cone) -> Cone {
        let theta_a = a.cos_theta.clamp(-1.0, 1.0).acos();
        let theta_b = b.cos_theta.clamp(-1.0, 1.0).acos();
        let theta_d = angle_between(a.w, b.w);
        if (theta_d + theta_b).min(PI) <= theta_a {
            return a;
        }
        if (theta_d + theta_a).min(PI) <= theta_b {
            return b;
        }
        let theta_o = 0.5 * (theta_a + theta_d + theta_b);
        if theta_o >= PI {
            return Cone::SPHERE;
        }
        let wr = a.w.cross(b.w);
        if wr.length_squared() < 1e-12 {
            return Cone::SPHERE;
        }
        let w = glam::Quat::from_axis_angle(wr.normalize(), theta_o - theta_a) * a.w;
        Cone {
            w: w.normalize(),
            cos_theta: theta_o.cos(),
        }
    }
}

/// The angle between two unit vectors, radians, accurate near 0 and π.
fn angle_between(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        PI - 2.0 * ((a + b).length() * 0.5).clamp(-1.0, 1.0).asin()
    } else {
        2.0 * ((b - a).length() * 0.5).clamp(-1.0, 1.0).asin()
    }
}

/// What bounds a unit's or a node's emission (pbrt-v4's `LightBounds`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBounds {
    /// World-space box of the emitting surface (a point for point lights).
    pub bounds: Aabb,
    /// Power, luminance-weighted watts: `π · L · area` for a one-sided
    /// diffuse emitter of luminance `L` (W·m⁻²·sr⁻¹), `4π · I` for a point
    /// light of luminance intensity `I` (W/sr). Only its ratios matter.
    pub phi: f32,
    /// Unit axis of the cone of surface normals (or a spot's axis).
    pub w: Vec3,
    /// Cosine of the normal cone's half-angle `θ_o` (1: one direction, a
    /// flat emitter; −1: all, a sphere or a point light).
    pub cos_theta_o: f32,
    /// Cosine of the emission angle `θ_e` around each normal (0: a
    /// diffuse emitter's hemisphere; a spot's cone otherwise).
    pub cos_theta_e: f32,
    /// Emits from both sides (never for dofray's emitters today; kept so
    /// the bound is pbrt's).
    pub two_sided: bool,
}

impl LightBounds {
    /// The bounds of both (power summed, cones joined).
    fn union(a: &LightBounds, b: &LightBounds) -> LightBounds {
        if a.phi <= 0.0 {
            return *b;
        }
        if b.phi <= 0.0 {
            return *a;
        }
        let cone = Cone::union(
            Cone {
                w: a.w,
                cos_theta: a.cos_theta_o,
            },
            Cone {
                w: b.w,
                cos_theta: b.cos_theta_o,
            },
        );
        LightBounds {
            bounds: a.bounds.union(&b.bounds),
            phi: a.phi + b.phi,
            w: cone.w,
            cos_theta_o: cone.cos_theta,
            cos_theta_e: a.cos_theta_e.min(b.cos_theta_e),
            two_sided: a.two_sided || b.two_sided,
        }
    }

    fn centroid(&self) -> Vec3 {
        self.bounds.center()
    }

    /// The importance of these lights for a point `p` with unit normal
    /// `n` (`Vec3::ZERO`: a point in a medium, no cosine): `φ · cos θ' ·
    /// cos θ'_i / d²`, where `d²` is the squared distance to the box's
    /// centre, at least the squared half-diagonal (so that points in or
    /// near the box do not blow up; pbrt-v4 clamps to the half-diagonal
    /// unsquared), `θ'` is the angle between the direction from the box
    /// to `p` and the normal cone, less the cone's and the box's angular
    /// spread (0 where the lights cannot face `p`: beyond `θ_o + θ_e`),
    /// and `θ'_i` the angle at `p` between `n` and the box, less the
    /// box's spread (two-sided: surfaces that transmit are covered).
    /// Dimension: power per area; ≥ 0.
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        NodeBounds::new(self).importance(p, n)
    }
}

fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// `cos(max(0, θ_a − θ_b))` from sines and cosines.
#[inline]
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// `sin(max(0, θ_a − θ_b))` from sines and cosines.
#[inline]
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

/// A node, depth first: an interior node's first child follows it, the
/// second is at `child`; a leaf holds its units (one, or up to
/// [`LEAF_MAX`] in a Morton-built tree), picked among by power. Its
/// bounds are kept in the form [`NodeBounds::importance`] reads.
#[derive(Clone, Copy, Debug)]
struct Node {
    b: NodeBounds,
    child: u32,
    leaf: bool,
    /// The node's units are leaf positions `first .. first + count` (in
    /// depth-first order, [`LightTree::order`]).
    first: u32,
    count: u32,
}

impl Node {
    /// Whether a walk for the point `p` stops here and picks among the
    /// node's units by power alone: a cluster of more than one unit whose
    /// normals lie within 30° of one axis and whose bounding sphere is
    /// within a tenth of its distance from `p` (about 6°), where the
    /// importance would vary little among them and the levels below
    /// would cost more than they gain (on 254,080 emissive triangles the
    /// walks took 40 % of the render).
    #[inline]
    fn stops(&self, p: Vec3) -> bool {
        self.count > 1
            && self.b.cos_o >= CLUSTER_COS
            && self.b.r2 < CLUSTER_TAN2 * (p - self.b.center).length_squared()
    }
}

/// Most units in a leaf of a Morton-built tree (a tree of one unit per
/// leaf over 254,080 triangles is 32 MiB of nodes, and its walks waited
/// on memory).
const LEAF_MAX: usize = 8;

/// See [`Node::stops`]: `cos 30°`.
const CLUSTER_COS: f32 = 0.866_025_4;
/// See [`Node::stops`]: `0.1²`.
const CLUSTER_TAN2: f32 = 0.01;

/// [`LightBounds`] with what the importance needs computed once: the
/// box's bounding sphere (centre, squared radius) and the normal cone's
/// sine.
#[derive(Clone, Copy, Debug)]
struct NodeBounds {
    center: Vec3,
    r2: f32,
    w: Vec3,
    phi: f32,
    cos_o: f32,
    sin_o: f32,
    cos_e: f32,
    two_sided: bool,
}

impl NodeBounds {
    fn new(lb: &LightBounds) -> NodeBounds {
        NodeBounds {
            center: lb.bounds.center(),
            r2: 0.25 * lb.bounds.extent().length_squared(),
            w: lb.w,
            phi: lb.phi,
            cos_o: lb.cos_theta_o,
            sin_o: safe_sqrt(1.0 - lb.cos_theta_o * lb.cos_theta_o),
            cos_e: lb.cos_theta_e,
            two_sided: lb.two_sided,
        }
    }

    /// [`LightBounds::importance`], the same value.
    #[inline]
    fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        let to = p - self.center;
        let dist2 = to.length_squared();
        let d2 = dist2.max(self.r2);
        if d2.is_nan() || d2 <= 0.0 {
            return 0.0;
        }
        let wi = if dist2 > 0.0 {
            to / dist2.sqrt()
        } else {
            Vec3::Z
        };
        let mut cos_w = self.w.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        // The bounding sphere's angular radius from p (all directions
        // from inside it).
        let (sin_b, cos_b) = if dist2 <= self.r2 {
            (0.0, -1.0)
        } else {
            let s2 = self.r2 / dist2;
            (s2.sqrt(), safe_sqrt(1.0 - s2))
        };
        let cos_x = cos_sub_clamped(sin_w, cos_w, self.sin_o, self.cos_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, self.sin_o, self.cos_o);
        let cos_p = cos_sub_clamped(sin_x, cos_x, sin_b, cos_b);
        if cos_p <= self.cos_e {
            return 0.0;
        }
        let mut imp = self.phi * cos_p / d2;
        if n != Vec3::ZERO {
            let cos_i = wi.dot(n).abs();
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            imp *= cos_sub_clamped(sin_i, cos_i, sin_b, cos_b);
        }
        if imp.is_finite() { imp.max(0.0) } else { 0.0 }
    }
}

/// Marks a unit without a trail (not in the tree): bit 63 is never set
/// in a trail, the tree having at most [`MAX_DEPTH`] levels.
const NO_TRAIL: u64 = u64::MAX;

/// Most levels a tree may have: the bit trails are 64 bits.
const MAX_DEPTH: u32 = 63;

/// The light tree over a set of units (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct LightTree {
    nodes: Vec<Node>,
    /// Per unit: its root-to-leaf path (bit `k` set: second child at
    /// level `k`), or [`NO_TRAIL`] for a unit not in the tree (no power).
    trails: Vec<u64>,
    /// The units in depth-first leaf order, and for each unit its
    /// position there.
    order: Vec<u32>,
    position: Vec<u32>,
    /// Prefix sums of the units' power in leaf order (`cum[0] = 0`).
    cum: Vec<f64>,
    /// Seconds the build took (wall clock).
    pub build_seconds: f64,
}

impl LightTree {
    /// Builds the tree over `units` (indexed as given); units whose power
    /// is not finite and positive, or whose box is empty or not finite,
    /// are left out.
    pub fn build(units: &[LightBounds]) -> LightTree {
        let start = std::time::Instant::now();
        let mut items: Vec<(u32, LightBounds)> = units
            .iter()
            .enumerate()
            .filter(|(_, lb)| {
                lb.phi.is_finite()
                    && lb.phi > 0.0
                    && !lb.bounds.is_empty()
                    && lb.bounds.min.is_finite()
                    && lb.bounds.max.is_finite()
            })
            .map(|(i, lb)| (i as u32, *lb))
            .collect();
        let codes = morton_order(&mut items);
        let mut tree = LightTree {
            nodes: Vec::with_capacity(2 * items.len()),
            trails: vec![NO_TRAIL; units.len()],
            order: Vec::with_capacity(items.len()),
            position: vec![u32::MAX; units.len()],
            cum: vec![0.0],
            build_seconds: 0.0,
        };
        if !items.is_empty() {
            let n = items.len();
            tree.build_node(&mut items, &codes, 0, n, 0, 0);
        }
        tree.nodes.shrink_to_fit();
        tree.build_seconds = start.elapsed().as_secs_f64();
        tree
    }

    /// Number of units in the tree.
    pub fn len(&self) -> usize {
        self.trails.iter().filter(|&&t| t != NO_TRAIL).count()
    }

    /// True when no unit has power.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.nodes.capacity() * size_of::<Node>()
            + self.trails.capacity() * size_of::<u64>()
            + (self.order.capacity() + self.position.capacity()) * size_of::<u32>()
            + self.cum.capacity() * size_of::<f64>()
    }

    /// Builds the subtree over `items[start..end]` at `depth` with
    /// root-to-here path `trail`; returns its bounds. In a tree of more
    /// than [`SAH_MAX`] units (`codes`, the items' sorted Morton codes,
    /// not empty) it splits at the first Morton bit in which they differ,
    /// as a linear BVH does (a cheap build for the many triangles of an
    /// emissive mesh, whose neighbours share their orientation too), down
    /// to leaves of at most [`LEAF_MAX`] units; in a smaller tree, where
    /// pbrt-v4's cost `φ · M_Ω · K_r · area(box)` summed over the two
    /// halves is least, among 12 buckets per axis of the centroids' box
    /// (`M_Ω` the solid-angle measure of the normal and emission cones,
    /// `K_r` the box's longest edge over its edge along the split axis);
    /// at the middle when no split is better or the depth would exceed
    /// the trails' 64 bits.
    fn build_node(
        &mut self,
        items: &mut [(u32, LightBounds)],
        codes: &[u32],
        start: usize,
        end: usize,
        depth: u32,
        trail: u64,
    ) -> LightBounds {
        if end - start == 1 || (!codes.is_empty() && end - start <= LEAF_MAX) {
            let first = self.order.len() as u32;
            let mut lb = items[start].1;
            for &(unit, ref u) in &items[start..end] {
                if unit != items[start].0 {
                    lb = LightBounds::union(&lb, u);
                }
                self.trails[unit as usize] = trail;
                self.position[unit as usize] = self.order.len() as u32;
                self.order.push(unit);
                let c = self.cum[self.cum.len() - 1] + f64::from(u.phi);
                self.cum.push(c);
            }
            self.nodes.push(Node {
                b: NodeBounds::new(&lb),
                child: items[start].0,
                leaf: true,
                first,
                count: (end - start) as u32,
            });
            return lb;
        }
        // Middle splits take ⌈log₂ count⌉ more levels: use them when the
        // cost's splits could run past the trails' bits.
        let levels = usize::BITS - (end - start - 1).leading_zeros();
        let mid = if depth + levels >= MAX_DEPTH {
            (start + end) / 2
        } else if !codes.is_empty() {
            let (a, b) = (codes[start], codes[end - 1]);
            if a == b {
                (start + end) / 2
            } else {
                let bit = 31 - (a ^ b).leading_zeros();
                start + codes[start..end].partition_point(|c| c >> bit & 1 == 0)
            }
        } else {
            split(&mut items[start..end]).map_or((start + end) / 2, |m| start + m)
        };
        let at = self.nodes.len();
        self.nodes.push(Node {
            b: NodeBounds::new(&items[start].1),
            child: 0,
            leaf: false,
            first: self.order.len() as u32,
            count: (end - start) as u32,
        });
        let a = self.build_node(items, codes, start, mid, depth + 1, trail);
        self.nodes[at].child = self.nodes.len() as u32;
        let b = self.build_node(items, codes, mid, end, depth + 1, trail | 1 << depth);
        let lb = LightBounds::union(&a, &b);
        self.nodes[at].b = NodeBounds::new(&lb);
        lb
    }

    /// Picks a unit for the point `p` with normal `n` (`Vec3::ZERO`: none)
    /// with `u` in [0, 1): `(unit, probability)`, or `None` when no light
    /// can reach `p`.
    pub fn sample(&self, p: Vec3, n: Vec3, mut u: f32) -> Option<(u32, f32)> {
        let mut i = 0usize;
        let mut pmf = 1.0f32;
        loop {
            let node = self.nodes.get(i)?;
            if node.leaf || node.stops(p) {
                if i == 0 && node.b.importance(p, n) <= 0.0 {
                    return None;
                }
                let k = self.pick_by_power(node, u);
                let share = self.power_share(node, k);
                return (share > 0.0).then(|| (self.order[k], pmf * share));
            }
            let (c0, c1) = (i + 1, node.child as usize);
            let w0 = self.nodes[c0].b.importance(p, n);
            let w1 = self.nodes[c1].b.importance(p, n);
            if w0 + w1 <= 0.0 {
                return None;
            }
            let p0 = w0 / (w0 + w1);
            if u < p0 {
                pmf *= p0;
                u = (u / p0).min(ONE_MINUS_EPS);
                i = c0;
            } else {
                pmf *= 1.0 - p0;
                u = ((u - p0) / (1.0 - p0)).clamp(0.0, ONE_MINUS_EPS);
                i = c1;
            }
        }
    }

    /// The probability that [`LightTree::sample`] picks `unit` at `(p,
    /// n)`; 0 for a unit not in the tree or that cannot reach `p`.
    pub fn pmf(&self, p: Vec3, n: Vec3, unit: u32) -> f32 {
        let Some(mut trail) = self
            .trails
            .get(unit as usize)
            .copied()
            .filter(|&t| t != NO_TRAIL)
        else {
            return 0.0;
        };
        let mut i = 0usize;
        let mut pmf = 1.0f32;
        loop {
            let node = &self.nodes[i];
            if node.leaf || node.stops(p) {
                if i == 0 && node.b.importance(p, n) <= 0.0 {
                    return 0.0;
                }
                return pmf * self.power_share(node, self.position[unit as usize] as usize);
            }
            let (c0, c1) = (i + 1, node.child as usize);
            let w0 = self.nodes[c0].b.importance(p, n);
            let w1 = self.nodes[c1].b.importance(p, n);
            if w0 + w1 <= 0.0 {
                return 0.0;
            }
            // The same arithmetic as `sample`.
            let p0 = w0 / (w0 + w1);
            if trail & 1 == 0 {
                pmf *= p0;
                i = c0;
            } else {
                pmf *= 1.0 - p0;
                i = c1;
            }
            trail >>= 1;
        }
    }

    /// The leaf position in `node`'s range picked by power with `u`: the
    /// `k` with `cum[k] ≤ cum[first] + u·(cum[end] − cum[first]) < cum[k + 1]`.
    fn pick_by_power(&self, node: &Node, u: f32) -> usize {
        let (a, b) = (node.first as usize, (node.first + node.count) as usize);
        let target = self.cum[a] + f64::from(u) * (self.cum[b] - self.cum[a]);
        let k = a + self.cum[a + 1..=b].partition_point(|&c| c <= target);
        k.min(b - 1)
    }

    /// The power of leaf position `k` over that of `node`'s units.
    /// 1 for a single unit (whatever the sums' precision); 0 where the
    /// sums cannot tell its power from nothing (then `pick_by_power` never
    /// picks it either).
    fn power_share(&self, node: &Node, k: usize) -> f32 {
        if node.count == 1 {
            return 1.0;
        }
        let (a, b) = (node.first as usize, (node.first + node.count) as usize);
        let total = self.cum[b] - self.cum[a];
        if total > 0.0 {
            ((self.cum[k + 1] - self.cum[k]) / total) as f32
        } else {
            0.0
        }
    }
}

const ONE_MINUS_EPS: f32 = crate::sampling::sampler::ONE_MINUS_EPS;

/// The split of `items` (reordered in place) into `[..m]` and `[m..]` of
/// least cost (see [`LightTree::build_node`]); `None` when every centroid
/// coincides or no split separates them. A bucket's normal cone is
/// bounded in two cheap passes (the mean axis, then the widest item
/// around it; [`Bucket`]) rather than by pbrt's exact unions item by
/// item, which made the build 15× the BVH's on 250,000 emissive
/// triangles; the nodes' own bounds are the exact unions.
fn split(items: &mut [(u32, LightBounds)]) -> Option<usize> {
    let mut bounds = Aabb::EMPTY;
    let mut cbounds = Aabb::EMPTY;
    for (_, lb) in items.iter() {
        bounds = bounds.union(&lb.bounds);
        cbounds.grow(lb.centroid());
    }
    let ext = bounds.extent();
    let cext = cbounds.extent();
    let mut best: Option<(f32, usize, usize)> = None;
    let bucket = |c: Vec3, dim: usize| -> usize {
        let t = (c[dim] - cbounds.min[dim]) / cext[dim];
        ((BUCKETS as f32 * t) as usize).min(BUCKETS - 1)
    };
    for dim in 0..3 {
        if cext[dim].is_nan() || cext[dim] <= 0.0 {
            continue;
        }
        let mut b = [Bucket::EMPTY; BUCKETS];
        for (_, lb) in items.iter() {
            b[bucket(lb.centroid(), dim)].add(lb);
        }
        let axes: [Vec3; BUCKETS] = std::array::from_fn(|k| b[k].w_sum.normalize_or(Vec3::Z));
        for (_, lb) in items.iter() {
            let k = bucket(lb.centroid(), dim);
            b[k].widen(axes[k], lb);
        }
        let lbs: [Option<LightBounds>; BUCKETS] = std::array::from_fn(|k| b[k].bounds(axes[k]));
        let kr = ext.max_element() / ext[dim].max(1e-30);
        // Costs of [0..=i] | [i+1..]: prefix and suffix unions.
        let mut below = [None; BUCKETS];
        let mut acc: Option<LightBounds> = None;
        for i in 0..BUCKETS {
            acc = join(acc, lbs[i]);
            below[i] = acc;
        }
        let mut above: Option<LightBounds> = None;
        for i in (0..BUCKETS - 1).rev() {
            above = join(above, lbs[i + 1]);
            let (Some(l), Some(r)) = (below[i], above) else {
                continue;
            };
            let cost = cost(&l, kr) + cost(&r, kr);
            if cost.is_finite() && best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, dim, i));
            }
        }
    }
    let (_, dim, i) = best?;
    let mut m = 0;
    for j in 0..items.len() {
        if bucket(items[j].1.centroid(), dim) <= i {
            items.swap(j, m);
            m += 1;
        }
    }
    (m > 0 && m < items.len()).then_some(m)
}

/// A tree of at most this many units is built by the cost of [`split`];
/// a larger one by Morton order alone (measured on 254,080 emissive
/// triangles: the cost's build took 0.64–0.94 s, 9–13× the BVH's, for
/// no better sampling; docs/sampling.md).
const SAH_MAX: usize = 4096;

/// Sorts `items` by the 30-bit Morton code of their centroids in the
/// centroids' box (10 bits per axis) and returns the sorted codes; empty
/// when there are at most [`SAH_MAX`] items (the cost then splits them
/// all).
fn morton_order(items: &mut [(u32, LightBounds)]) -> Vec<u32> {
    if items.len() <= SAH_MAX {
        return Vec::new();
    }
    let mut cb = Aabb::EMPTY;
    for (_, lb) in items.iter() {
        cb.grow(lb.centroid());
    }
    let scale = Vec3::splat(1023.0) / cb.extent().max(Vec3::splat(1e-30));
    let spread = |x: u32| -> u32 {
        // Bits 0..10 of x to every third bit.
        let mut x = x & 0x3ff;
        x = (x | x << 16) & 0x030000ff;
        x = (x | x << 8) & 0x0300f00f;
        x = (x | x << 4) & 0x030c30c3;
        (x | x << 2) & 0x09249249
    };
    // Sort 64-bit keys (code, then position), then gather the items.
    let mut keys: Vec<u64> = items
        .iter()
        .enumerate()
        .map(|(i, it)| {
            let q = ((it.1.centroid() - cb.min) * scale).clamp(Vec3::ZERO, Vec3::splat(1023.0));
            let code = spread(q.x as u32) << 2 | spread(q.y as u32) << 1 | spread(q.z as u32);
            u64::from(code) << 32 | i as u64
        })
        .collect();
    keys.sort_unstable();
    let sorted: Vec<(u32, LightBounds)> =
        keys.iter().map(|k| items[(*k as u32) as usize]).collect();
    items.copy_from_slice(&sorted);
    keys.into_iter().map(|k| (k >> 32) as u32).collect()
}

/// Buckets per axis of the build's cost evaluation.
const BUCKETS: usize = 12;

/// What the build gathers of one bucket's items: box, power, the sum of
/// their axes, and the cosine of the widest angle from the mean axis that
/// any item's normal cone reaches (`min_cos`, from the second pass).
#[derive(Clone, Copy)]
struct Bucket {
    bounds: Aabb,
    phi: f32,
    w_sum: Vec3,
    min_cos: f32,
    cos_e: f32,
    two_sided: bool,
}

impl Bucket {
    const EMPTY: Bucket = Bucket {
        bounds: Aabb::EMPTY,
        phi: 0.0,
        w_sum: Vec3::ZERO,
        min_cos: 1.0,
        cos_e: 1.0,
        two_sided: false,
    };

    fn add(&mut self, lb: &LightBounds) {
        self.bounds = self.bounds.union(&lb.bounds);
        self.phi += lb.phi;
        self.w_sum += lb.w;
        self.cos_e = self.cos_e.min(lb.cos_theta_e);
        self.two_sided |= lb.two_sided;
    }

    /// Widens the cone about `axis` to hold `lb`'s: the angle `α` to its
    /// axis plus its half-angle `θ_o`, `cos(α + θ_o) = cos α cos θ_o −
    /// sin α sin θ_o`, or −1 (the sphere) when `α + θ_o ≥ π`, that is when
    /// `cos θ_o ≤ −cos α`.
    fn widen(&mut self, axis: Vec3, lb: &LightBounds) {
        let ca = axis.dot(lb.w).clamp(-1.0, 1.0);
        let co = lb.cos_theta_o;
        let c = if co <= -ca {
            -1.0
        } else {
            ca * co - safe_sqrt(1.0 - ca * ca) * safe_sqrt(1.0 - co * co)
        };
        self.min_cos = self.min_cos.min(c);
    }

    fn bounds(&self, axis: Vec3) -> Option<LightBounds> {
        (self.phi > 0.0).then_some(LightBounds {
            bounds: self.bounds,
            phi: self.phi,
            w: axis,
            cos_theta_o: self.min_cos,
            cos_theta_e: self.cos_e,
            two_sided: self.two_sided,
        })
    }
}

fn join(a: Option<LightBounds>, b: Option<LightBounds>) -> Option<LightBounds> {
    match (a, b) {
        (Some(a), Some(b)) => Some(LightBounds::union(&a, &b)),
        (a, None) => a,
        (None, b) => b,
    }
}

/// pbrt-v4's split cost of one side: `φ · M_Ω · K_r · area(box)`, with
/// `M_Ω = 2π(1 − cos θ_o) + π/2 · (2θ_w sin θ_o − cos(θ_o − 2θ_w) −
/// 2θ_o sin θ_o + cos θ_o)`, `θ_w = min(θ_o + θ_e, π)`.
fn cost(b: &LightBounds, kr: f32) -> f32 {
    let theta_o = b.cos_theta_o.clamp(-1.0, 1.0).acos();
    let theta_e = b.cos_theta_e.clamp(-1.0, 1.0).acos();
    let theta_w = (theta_o + theta_e).min(PI);
    let sin_o = safe_sqrt(1.0 - b.cos_theta_o * b.cos_theta_o);
    let m_omega = 2.0 * PI * (1.0 - b.cos_theta_o)
        + PI / 2.0
            * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                + b.cos_theta_o);
    b.phi * m_omega * kr * b.bounds.surface_area()
}

#[cfg(test)]
mod tests;
