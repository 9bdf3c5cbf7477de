//! A bounding volume hierarchy over axis-aligned boxes: binned-SAH build
//! (parallel with rayon, deterministic) and ordered stack traversal.
//!
//! # Why a hand-written BVH (and not `obvhs` or `bvh`)
//!
//! * It meets the build target on the 2-core build machine (see
//!   `benches/bvh.rs`): a 1 003 520-triangle mesh takes 1.2 CPU-seconds
//!   including `add_mesh` (measured on the shared machine, load average
//!   ≈ 11, so wall-clock figures there were 3× higher), at 58 bytes per
//!   triangle for all primitive and BVH storage. `obvhs` (faster to trace
//!   with its 8-wide CWBVH) would add an indirection layer (its own
//!   primitive ids and triangle copies) and a dependency whose
//!   thread-count determinism we would have to verify.
//! * The primitives are stored in BVH leaf order by [`crate::primitives`],
//!   so a leaf is a contiguous range of tagged primitive references and no
//!   extra indirection or per-primitive "primitive id" table is needed;
//!   spheres, quads and triangles share one tree (an enum-like tag, no
//!   trait objects).
//! * The structure is bit-for-bit deterministic whatever the rayon thread
//!   count (the split decisions never depend on the schedule; min/max
//!   reductions are exact), which keeps renders reproducible.
//! * No dependency and no `unsafe` anywhere in the hot path.
//!
//! # Build
//!
//! Top-down binned SAH (Wald 2007): at each node the primitive centroids
//! are binned into [`BINS`] bins along each of the three axes; the split
//! plane minimising
//!
//! `C = C_trav · A(N) + C_isect · (A(L)·|L| + A(R)·|R|)`
//!
//! (`A` = box surface area, `C_isect = 1`, `C_trav` = [`C_TRAV`]) is chosen and the
//! primitives are partitioned in place. A node becomes a leaf when it holds
//! at most [`MAX_LEAF`] primitives and the leaf cost `A(N)·|N|` is not
//! larger than the best split, or when no split separates the centroids
//! (then up to [`MAX_LEAF_DEGENERATE`] primitives; above that an object
//! median split is forced). Below depth [`MEDIAN_DEPTH`] the build switches
//! to median splits so the depth, and the traversal stack, stay bounded.
//! Nodes with more than [`PARALLEL_THRESHOLD`] primitives build their two
//! children with `rayon::join`; each subtree fills its own vector and the
//! vectors are concatenated, which works without any fix-up because child
//! links are relative.
//!
//! # Layout
//!
//! Flattened depth-first array of 32-byte [`BvhNode`]s: the first child of
//! interior node `i` is `i + 1`, the second is `i + offset`. Leaves hold a
//! range `first .. first + count` into the caller's primitive array
//! (permuted into [`Bvh::order`]).
//!
//! # Traversal
//!
//! Both children are tested against the ray (slab test with precomputed
//! reciprocal direction, far distance enlarged by `1 + 2γ₃` as in Ize 2013
//! so that the test is conservative), the nearer is visited first and the
//! farther is pushed with its entry distance; popped entries beyond the
//! current closest hit are skipped.

use crate::geometry::Aabb;
use glam::Vec3;

/// Number of SAH bins per axis.
pub const BINS: usize = 16;
/// Largest leaf the SAH may choose.
pub const MAX_LEAF: usize = 4;
/// Largest leaf made when the centroids cannot be separated.
pub const MAX_LEAF_DEGENERATE: usize = 16;
/// Nodes with more primitives than this build their children in parallel.
pub const PARALLEL_THRESHOLD: usize = 4096;
/// Depth from which only median splits are made (bounds the tree depth to
/// `MEDIAN_DEPTH + 32`).
pub const MEDIAN_DEPTH: u32 = 48;
/// Cost of visiting an interior node (two box tests) relative to one
/// primitive test, in the SAH: `C = C_TRAV·A(N) + A(L)·|L| + A(R)·|R|`.
pub const C_TRAV: f32 = 2.0;
/// Traversal stack size (≥ the largest possible depth).
const STACK_SIZE: usize = 96;

/// One node of the flattened tree, 32 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhNode {
    /// Box minimum corner.
    pub min: [f32; 3],
    /// Interior: offset of the second child from this node (first child is
    /// the next node). Leaf: index of the first primitive.
    pub a: u32,
    /// Box maximum corner.
    pub max: [f32; 3],
    /// Leaf: number of primitives (> 0). Interior: 0.
    pub count: u32,
}

impl BvhNode {
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    /// The node's box.
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: Vec3::from_array(self.min),
            max: Vec3::from_array(self.max),
        }
    }

    /// Slab test: entry distance of the ray into the box if it overlaps
    /// `[0, t_max]`.
    ///
    /// The near and far planes per axis are chosen by the sign of the
    /// direction (Williams et al. 2005), so a zero direction component
    /// gives `±∞` or, for an origin exactly on that face, `0·∞ = NaN`;
    /// `f32::max`/`min` return the other operand for a NaN, so that face
    /// is ignored, which is exact (the ray stays in the slab plane).
    #[inline(always)]
    fn hit(&self, r: &BoxRay, t_max: f32) -> Option<f32> {
        let pick = |k: usize| {
            if r.neg[k] {
                (self.max[k], self.min[k])
            } else {
                (self.min[k], self.max[k])
            }
        };
        let (nx, fx) = pick(0);
        let (ny, fy) = pick(1);
        let (nz, fz) = pick(2);
        let near = ((nx - r.o[0]) * r.inv[0])
            .max((ny - r.o[1]) * r.inv[1])
            .max((nz - r.o[2]) * r.inv[2])
            .max(0.0);
        let far = ((fx - r.o[0]) * r.inv[0])
            .min((fy - r.o[1]) * r.inv[1])
            .min((fz - r.o[2]) * r.inv[2])
            * ROBUST_FAR;
        let far = far.min(t_max);
        if near <= far { Some(near) } else { None }
    }
}

/// `1 + 2γ₃`, γₙ = nε/(1 − nε), ε = 2⁻²⁴ (PBRT, Ize 2013).
const ROBUST_FAR: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Ray data precomputed for box tests.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay {
    o: [f32; 3],
    /// `1/d` per component (`±∞` for a zero component, sign of the zero).
    inv: [f32; 3],
    /// `inv < 0` per component: the max face is the near one.
    neg: [bool; 3],
}

impl BoxRay {
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        let inv = d.recip().to_array();
        Self {
            o: o.to_array(),
            inv,
            neg: inv.map(|v| v.is_sign_negative()),
        }
    }
}

/// The tree: nodes plus the order in which the caller must store its
/// primitives (`order[i]` = input index of the primitive at slot `i`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh {
    pub nodes: Vec<BvhNode>,
    pub order: Vec<u32>,
}

/// A primitive during the build: its box and input index (32 bytes, moved
/// by the in-place partition for locality).
#[derive(Clone, Copy, Debug)]
struct PrimRef {
    min: Vec3,
    id: u32,
    max: Vec3,
}

impl PrimRef {
    /// Twice the centroid (the factor ½ cancels in the binning).
    #[inline]
    fn c2(&self) -> Vec3 {
        self.min + self.max
    }
}

#[derive(Clone, Copy)]
struct Bin {
    b: Aabb,
    n: u32,
}

const EMPTY_BIN: Bin = Bin {
    b: Aabb::EMPTY,
    n: 0,
};

impl Bvh {
    /// Builds over primitive boxes (each must be non-empty and finite; the
    /// caller filters the others out). An empty input gives an empty tree.
    pub fn build(boxes: &[Aabb]) -> Bvh {
        assert!(boxes.len() < u32::MAX as usize, "too many primitives");
        if boxes.is_empty() {
            return Bvh::default();
        }
        let mut refs: Vec<PrimRef> = boxes
            .iter()
            .enumerate()
            .map(|(i, b)| PrimRef {
                min: b.min,
                id: i as u32,
                max: b.max,
            })
            .collect();
        let bounds = bounds_of(&refs);
        let mut nodes = Vec::with_capacity(boxes.len() / 2 + 1);
        build_rec(&mut nodes, &mut refs, 0, bounds, 0);
        nodes.shrink_to_fit();
        let order = refs.iter().map(|r| r.id).collect();
        Bvh { nodes, order }
    }

    /// Bytes held by the nodes and the order array.
    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<BvhNode>()
            + self.order.capacity() * std::mem::size_of::<u32>()
    }

    /// Box of the whole tree (empty for an empty tree).
    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, BvhNode::aabb)
    }

    /// Closest-hit traversal. `leaf(first, count, t_max)` intersects the
    /// primitives `first .. first + count` and lowers `*t_max` to the
    /// distance of any closer hit it finds; leaves whose box starts beyond
    /// the current `t_max` are skipped.
    #[inline]
    pub fn traverse_closest(
        &self,
        ray: &BoxRay,
        mut t_max: f32,
        mut leaf: impl FnMut(usize, usize, &mut f32),
    ) {
        let Some(root) = self.nodes.first() else {
            return;
        };
        if root.hit(ray, t_max).is_none() {
            return;
        }
        let mut stack = [(0u32, 0f32); STACK_SIZE];
        let mut sp = 0usize;
        let mut idx = 0usize;
        loop {
            let node = &self.nodes[idx];
            if node.is_leaf() {
                leaf(node.a as usize, node.count as usize, &mut t_max);
            } else {
                let l = idx + 1;
                let r = idx + node.a as usize;
                let hl = self.nodes[l].hit(ray, t_max);
                let hr = self.nodes[r].hit(ray, t_max);
                match (hl, hr) {
                    (Some(tl), Some(tr)) => {
                        if tl <= tr {
                            stack[sp] = (r as u32, tr);
                            idx = l;
                        } else {
                            stack[sp] = (l as u32, tl);
                            idx = r;
                        }
                        sp += 1;
                        continue;
                    }
                    (Some(_), None) => {
                        idx = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        idx = r;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the next entry still in front of the closest hit.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (n, t) = stack[sp];
                if t <= t_max {
                    idx = n as usize;
                    break;
                }
            }
        }
    }

    /// Any-hit traversal: stops as soon as `leaf(first, count)` returns
    /// true and returns true then.
    #[inline]
    pub fn traverse_any(
        &self,
        ray: &BoxRay,
        t_max: f32,
        mut leaf: impl FnMut(usize, usize) -> bool,
    ) -> bool {
        let Some(root) = self.nodes.first() else {
            return false;
        };
        if root.hit(ray, t_max).is_none() {
            return false;
        }
        let mut stack = [0u32; STACK_SIZE];
        let mut sp = 0usize;
        let mut idx = 0usize;
        loop {
            let node = &self.nodes[idx];
            if node.is_leaf() {
                if leaf(node.a as usize, node.count as usize) {
                    return true;
                }
            } else {
                let l = idx + 1;
                let r = idx + node.a as usize;
                let hl = self.nodes[l].hit(ray, t_max);
                let hr = self.nodes[r].hit(ray, t_max);
                match (hl, hr) {
                    (Some(tl), Some(tr)) => {
                        let (near, far) = if tl <= tr { (l, r) } else { (r, l) };
                        stack[sp] = far as u32;
                        sp += 1;
                        idx = near;
                        continue;
                    }
                    (Some(_), None) => {
                        idx = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        idx = r;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            idx = stack[sp] as usize;
        }
    }

    /// Maximum depth (root = 0), for tests and statistics.
    pub fn depth(&self) -> usize {
        fn rec(nodes: &[BvhNode], i: usize) -> usize {
            let n = &nodes[i];
            if n.is_leaf() {
                0
            } else {
                1 + rec(nodes, i + 1).max(rec(nodes, i + n.a as usize))
            }
        }
        if self.nodes.is_empty() {
            0
        } else {
            rec(&self.nodes, 0)
        }
    }
}

fn bounds_of(refs: &[PrimRef]) -> Aabb {
    let mut b = Aabb::EMPTY;
    for r in refs {
        b.min = b.min.min(r.min);
        b.max = b.max.max(r.max);
    }
    b
}

fn centroid_bounds(refs: &[PrimRef]) -> Aabb {
    let mut b = Aabb::EMPTY;
    for r in refs {
        b.grow(r.c2());
    }
    b
}

fn leaf_node(bounds: Aabb, first: u32, count: usize) -> BvhNode {
    BvhNode {
        min: bounds.min.to_array(),
        a: first,
        max: bounds.max.to_array(),
        count: count as u32,
    }
}

/// Bin index of a (doubled) centroid coordinate; the same function is used
/// for binning and partitioning so both agree exactly.
#[inline(always)]
fn bin_of(c: f32, cmin: f32, scale: f32) -> usize {
    (((c - cmin) * scale) as usize).min(BINS - 1)
}

/// A chosen split: axis, first bin of the right side, child boxes.
struct Split {
    axis: usize,
    bin: usize,
    cost: f32,
    left: Aabb,
    right: Aabb,
}

fn find_split(refs: &[PrimRef], cb: &Aabb) -> Option<Split> {
    let ext = cb.extent();
    let mut bins = [[EMPTY_BIN; BINS]; 3];
    let mut scale = [0.0f32; 3];
    for a in 0..3 {
        if ext[a] > 0.0 {
            scale[a] = BINS as f32 / ext[a];
        }
    }
    let cmin = cb.min;
    for r in refs {
        let c = r.c2();
        for a in 0..3 {
            let b = &mut bins[a][bin_of(c[a], cmin[a], scale[a])];
            b.n += 1;
            b.b.min = b.b.min.min(r.min);
            b.b.max = b.b.max.max(r.max);
        }
    }
    let mut best: Option<Split> = None;
    for (a, bins) in bins.iter().enumerate() {
        if ext[a].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        // Right-to-left sweep: area·count of bins i.. .
        let mut right_cost = [0.0f32; BINS];
        let mut right_box = [Aabb::EMPTY; BINS];
        let mut acc = Aabb::EMPTY;
        let mut n = 0u32;
        for i in (1..BINS).rev() {
            acc = acc.union(&bins[i].b);
            n += bins[i].n;
            right_box[i] = acc;
            right_cost[i] = acc.surface_area() * n as f32;
        }
        let mut acc = Aabb::EMPTY;
        let mut nl = 0u32;
        let total = refs.len() as u32;
        for i in 1..BINS {
            acc = acc.union(&bins[i - 1].b);
            nl += bins[i - 1].n;
            if nl == 0 || nl == total {
                continue;
            }
            let cost = acc.surface_area() * nl as f32 + right_cost[i];
            if best.as_ref().is_none_or(|b| cost < b.cost) {
                best = Some(Split {
                    axis: a,
                    bin: i,
                    cost,
                    left: acc,
                    right: right_box[i],
                });
            }
        }
    }
    best
}

/// In-place partition: elements satisfying `pred` first; returns their
/// count. Deterministic (pure function of the input order).
fn partition(refs: &mut [PrimRef], pred: impl Fn(&PrimRef) -> bool) -> usize {
    let mut i = 0;
    let mut j = refs.len();
    loop {
        while i < j && pred(&refs[i]) {
            i += 1;
        }
        while i < j && !pred(&refs[j - 1]) {
            j -= 1;
        }
        if i >= j {
            return i;
        }
        refs.swap(i, j - 1);
        i += 1;
        j -= 1;
    }
}

/// Builds the subtree over `refs` (slots `first ..`) into `out`.
fn build_rec(out: &mut Vec<BvhNode>, refs: &mut [PrimRef], first: u32, bounds: Aabb, depth: u32) {
    let n = refs.len();
    if n == 1 {
        out.push(leaf_node(bounds, first, 1));
        return;
    }
    let cb = centroid_bounds(refs);
    let split = if depth < MEDIAN_DEPTH {
        find_split(refs, &cb)
    } else {
        None
    };
    let (mid, lb, rb) = match split {
        Some(s) => {
            let leaf_cost = bounds.surface_area() * n as f32;
            let split_cost = C_TRAV * bounds.surface_area() + s.cost;
            if n <= MAX_LEAF && leaf_cost <= split_cost {
                out.push(leaf_node(bounds, first, n));
                return;
            }
            let ext = cb.extent();
            let scale = BINS as f32 / ext[s.axis];
            let (axis, cmin, bin) = (s.axis, cb.min[s.axis], s.bin);
            let mid = partition(refs, |r| bin_of(r.c2()[axis], cmin, scale) < bin);
            (mid, s.left, s.right)
        }
        None => {
            if n <= MAX_LEAF_DEGENERATE && depth < MEDIAN_DEPTH {
                out.push(leaf_node(bounds, first, n));
                return;
            }
            // Object median along the largest centroid extent (or just
            // halve the range when all centroids coincide).
            let mid = n / 2;
            let axis = cb.extent().max_position();
            if cb.extent()[axis] > 0.0 {
                refs.select_nth_unstable_by(mid, |a, b| {
                    a.c2()[axis].total_cmp(&b.c2()[axis]).then(a.id.cmp(&b.id))
                });
            }
            let (l, r) = refs.split_at(mid);
            (mid, bounds_of(l), bounds_of(r))
        }
    };
    debug_assert!(mid > 0 && mid < n);
    let parent = out.len();
    out.push(BvhNode {
        min: bounds.min.to_array(),
        a: 0,
        max: bounds.max.to_array(),
        count: 0,
    });
    let (lrefs, rrefs) = refs.split_at_mut(mid);
    let rfirst = first + mid as u32;
    if n > PARALLEL_THRESHOLD {
        let (lv, rv) = rayon::join(
            || {
                let mut v = Vec::new();
                build_rec(&mut v, lrefs, first, lb, depth + 1);
                v
            },
            || {
                let mut v = Vec::new();
                build_rec(&mut v, rrefs, rfirst, rb, depth + 1);
                v
            },
        );
        out[parent].a = 1 + lv.len() as u32;
        out.extend_from_slice(&lv);
        out.extend_from_slice(&rv);
    } else {
        build_rec(out, lrefs, first, lb, depth + 1);
        out[parent].a = (out.len() - parent) as u32;
        build_rec(out, rrefs, rfirst, rb, depth + 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let c = Vec3::new(rnd(), rnd(), rnd()) * 100.0;
                let e = Vec3::new(rnd(), rnd(), rnd());
                Aabb::from_points(c - e, c + e)
            })
            .collect()
    }

    fn check(bvh: &Bvh, boxes: &[Aabb], i: usize) -> usize {
        let n = &bvh.nodes[i];
        let b = n.aabb();
        if n.is_leaf() {
            for s in n.a..n.a + n.count {
                let pb = boxes[bvh.order[s as usize] as usize];
                assert!(b.min.cmple(pb.min).all() && b.max.cmpge(pb.max).all());
            }
            n.count as usize
        } else {
            for c in [i + 1, i + n.a as usize] {
                let cb = bvh.nodes[c].aabb();
                assert!(b.min.cmple(cb.min).all() && b.max.cmpge(cb.max).all());
            }
            check(bvh, boxes, i + 1) + check(bvh, boxes, i + n.a as usize)
        }
    }

    #[test]
    fn structure_is_valid() {
        for n in [1, 2, 3, 7, 100, 10_000] {
            let boxes = random_boxes(n, n as u64);
            let bvh = Bvh::build(&boxes);
            assert_eq!(check(&bvh, &boxes, 0), n);
            let mut seen = bvh.order.clone();
            seen.sort_unstable();
            assert!(seen.iter().enumerate().all(|(i, &v)| i as u32 == v));
        }
        assert!(Bvh::build(&[]).nodes.is_empty());
    }

    #[test]
    fn degenerate_input_is_bounded() {
        // All boxes identical: no SAH split possible, median splits.
        let boxes = vec![Aabb::from_points(Vec3::ZERO, Vec3::ONE); 5000];
        let bvh = Bvh::build(&boxes);
        assert_eq!(check(&bvh, &boxes, 0), 5000);
        assert!(bvh.depth() < STACK_SIZE);
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let boxes = random_boxes(50_000, 7);
        let build_with = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| Bvh::build(&boxes))
        };
        let a = build_with(1);
        let b = build_with(2);
        let c = build_with(3);
        assert_eq!(a, b);
        assert_eq!(a, c);
    }
}
