//! A 4-wide BVH collapsed from the binary one ([`super::Bvh`]), traced
//! with one SIMD slab test of all four child boxes at once.
//!
//! # Layout
//!
//! A [`Node4`] is 128 bytes (two cache lines): the six box planes of its
//! four children in structure-of-arrays form (`b[0..3]` = min x, y, z;
//! `b[3..6]` = max x, y, z, one [`Vec4`] lane per child), then the four
//! child links: `count[i] > 0` is a leaf holding primitives
//! `child[i] .. child[i] + count[i]` (in the binary tree's leaf order,
//! or, after [`WideBvh::align_leaves`], from a multiple of
//! [`super::LEAF_BLOCK`]),
//! `count[i] == 0` an interior node `child[i]` of [`WideBvh::nodes`], and
//! an unused slot has the empty box (min = +∞, max = −∞), which no ray
//! enters.
//!
//! # Collapse
//!
//! Each wide node starts from the two children of a binary node and
//! repeatedly replaces its interior child of largest surface area by that
//! child's two children until it has four children or only leaves
//! (Wald et al. 2008). Nodes are stored depth first. The collapse is a
//! pure function of the binary tree, so it is as deterministic as that.
//! The scene's tree applies the same rule while it builds
//! (`wide_build.rs`, [`super::build_wide`]), without a binary tree;
//! [`WideBvh::from_binary`] is the reference it is tested against.
//!
//! # Traversal
//!
//! The ray's reciprocal direction and origin are splatted into SIMD
//! registers once; per node the near and far planes of every axis are
//! picked by the sign of the direction (one array index per axis, the
//! same for all four lanes), giving the entry and exit distances of all
//! four children in six subtractions, six multiplications and the
//! min/max reductions, with the exit enlarged by `1 + 2γ₃` so that the
//! test is conservative (Ize 2013). A zero direction component with
//! the origin exactly on a plane gives `0·∞ = NaN`; the reductions are
//! ordered so that a NaN lane yields the other operand (SSE `maxps`/
//! `minps` return their second operand when either is NaN, as does
//! `f32::max`/`min`), i.e. that slab is ignored, which is exact.
//!
//! Closest hit: the children hit are visited nearest first (the others
//! are pushed with their entry distance, farthest first, and skipped when
//! popped beyond the closest hit so far). Any hit: no sorting, the first
//! leaf that reports a hit ends the traversal.

use super::{Bvh, BvhNode, lane};
use crate::geometry::Aabb;
use glam::{Vec3, Vec4};

/// The most entries a traversal stack holds: a wide node pushes at most
/// three of its children, and the tree is at most
/// [`super::MAX_TREE_DEPTH`] nodes deep (each wide level is at least
/// one binary level).
const STACK_CAPACITY: usize = 3 * super::MAX_TREE_DEPTH as usize + 1;

/// The traversal stack of a ray, on the call stack and never initialised
/// (`ArrayVec`: a length and uninitialised slots), so a ray neither
/// allocates, clears stack memory nor reaches thread-local storage. A
/// zeroed array cost 1.4 % of a shadow ray's instructions and 3.9 % of a
/// camera ray's; the reused vector per thread that replaced it cost 6 %
/// and 9 % in its thread-local access and moves (callgrind,
/// docs/benchmarks.md). [`STACK_CAPACITY`] bounds it, so a push cannot
/// overflow.
type Stack<T> = arrayvec::ArrayVec<T, STACK_CAPACITY>;

/// A 4-wide interior node: child boxes in SoA form and child links (see
/// the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Node4 {
    /// min x, min y, min z, max x, max y, max z; lane `i` = child `i`.
    b: [Vec4; 6],
    /// Leaf: first primitive. Interior: node index.
    child: [u32; 4],
    /// Leaf: primitive count (> 0). Interior or unused slot: 0.
    count: [u32; 4],
}

impl Node4 {
    pub(super) const EMPTY: Node4 = Node4 {
        b: [
            Vec4::INFINITY,
            Vec4::INFINITY,
            Vec4::INFINITY,
            Vec4::NEG_INFINITY,
            Vec4::NEG_INFINITY,
            Vec4::NEG_INFINITY,
        ],
        child: [0; 4],
        count: [0; 4],
    };

    /// Sets the box of slot `s` to the box of link `l`.
    pub(super) fn set_box(&mut self, s: usize, l: &BvhNode) {
        for ax in 0..3 {
            self.b[ax][s] = l.min[ax];
            self.b[3 + ax][s] = l.max[ax];
        }
    }

    /// Sets the link of slot `s`: a leaf of `count > 0` primitives from
    /// `child`, or (`count == 0`) interior node `child`.
    pub(super) fn set_link(&mut self, s: usize, child: u32, count: u32) {
        self.child[s] = child;
        self.count[s] = count;
    }

    /// The node with its interior links moved by `base` (a node vector
    /// appended at index `base`; leaves and unused slots unchanged).
    pub(super) fn shifted(mut self, base: u32) -> Node4 {
        for s in 0..4 {
            if self.count[s] == 0 && self.b[0][s] <= self.b[3][s] {
                self.child[s] += base;
            }
        }
        self
    }

    /// Box of child `i` (empty for an unused slot).
    pub fn child_box(&self, i: usize) -> Aabb {
        Aabb {
            min: Vec3::new(self.b[0][i], self.b[1][i], self.b[2][i]),
            max: Vec3::new(self.b[3][i], self.b[4][i], self.b[5][i]),
        }
    }

    /// Entry distances of the four children and the bit mask of those the
    /// ray enters within `[0, t_max]`.
    #[inline(always)]
    fn hit(&self, r: &WideRay, t_max: f32) -> (u32, Vec4) {
        let b = &self.b;
        let nx = (b[r.near[0]] - r.o[0]) * r.inv[0];
        let ny = (b[r.near[1]] - r.o[1]) * r.inv[1];
        let nz = (b[r.near[2]] - r.o[2]) * r.inv[2];
        let fx = (b[r.far[0]] - r.o[0]) * r.inv[0];
        let fy = (b[r.far[1]] - r.o[1]) * r.inv[1];
        let fz = (b[r.far[2]] - r.o[2]) * r.inv[2];
        // `x.max(acc)`: a NaN in `x` yields `acc` (see the module docs).
        let near = nz.max(ny.max(nx.max(Vec4::ZERO)));
        let far = fz.min(fy.min(fx.min(Vec4::INFINITY)));
        let far = (far * ROBUST_FAR).min(Vec4::splat(t_max));
        (near.cmple(far).bitmask(), near)
    }
}

/// `1 + 2γ₃`, γₙ = nε/(1 − nε), ε = 2⁻²⁴ (PBRT, Ize 2013): the exit
/// distance enlarged so that the slab test is conservative.
const ROBUST_FAR: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A ray prepared for [`Node4`] box tests: origin and reciprocal direction
/// splatted per axis, and the index into `Node4::b` of the near and far
/// plane of each axis.
#[derive(Clone, Copy, Debug)]
pub struct WideRay {
    o: [Vec4; 3],
    inv: [Vec4; 3],
    near: [usize; 3],
    far: [usize; 3],
}

impl WideRay {
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        let inv = d.recip();
        let neg = |k: usize| inv[k].is_sign_negative() as usize;
        Self {
            o: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            near: [3 * neg(0), 1 + 3 * neg(1), 2 + 3 * neg(2)],
            far: [3 - 3 * neg(0), 4 - 3 * neg(1), 5 - 3 * neg(2)],
        }
    }
}

/// The 4-wide tree: the root link and box, and the interior nodes.
#[derive(Clone, Debug, PartialEq)]
pub struct WideBvh {
    /// The root: a leaf for tiny inputs, else node 0; its box is the
    /// scene's (empty for an empty tree).
    root: BvhNode,
    pub nodes: Vec<Node4>,
}

impl WideBvh {
    /// Collapses a binary tree (same leaves, same primitive order).
    pub fn from_binary(bin: &Bvh) -> WideBvh {
        let mut nodes = Vec::with_capacity(bin.nodes.len() / 2 + 1);
        if !bin.root.is_leaf() && !bin.nodes.is_empty() {
            collapse(bin, bin.root.a as usize, &mut nodes);
        }
        nodes.shrink_to_fit();
        WideBvh {
            root: bin.root,
            nodes,
        }
    }

    /// The tree of root link `root` (interior: node 0) and `nodes`.
    pub(super) fn from_parts(root: BvhNode, nodes: Vec<Node4>) -> WideBvh {
        WideBvh { root, nodes }
    }

    fn is_empty(&self) -> bool {
        !self.root.is_leaf() && self.nodes.is_empty()
    }

    /// Lays the leaves out in whole blocks: each leaf's primitive slots
    /// `order[first .. first + count]` are copied to a new start that is a
    /// multiple of [`super::LEAF_BLOCK`], leaves in node order (so the
    /// leaves of one node lie side by side), and the links are moved
    /// there. Returns the new slot array: its length a multiple of
    /// `LEAF_BLOCK`, `pad` in the slots no leaf holds.
    pub fn align_leaves<T: Copy>(&mut self, order: &[T], pad: T) -> Vec<T> {
        const B: usize = super::LEAF_BLOCK;
        let mut out = Vec::with_capacity(order.len() + order.len() / 2);
        let mut place = |first: &mut u32, count: u32| {
            let src = &order[*first as usize..(*first + count) as usize];
            *first = out.len() as u32;
            out.extend_from_slice(src);
            out.resize(out.len().next_multiple_of(B), pad);
        };
        if self.root.is_leaf() {
            place(&mut self.root.a, self.root.count);
        }
        for n in &mut self.nodes {
            for s in 0..4 {
                if n.count[s] > 0 {
                    place(&mut n.child[s], n.count[s]);
                }
            }
        }
        out.shrink_to_fit();
        out
    }

    /// Every leaf link `(first, count)`: the root's for a tiny tree, else
    /// those of the nodes, in node and slot order.
    pub fn leaf_links(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        let root = self
            .root
            .is_leaf()
            .then_some((self.root.a, self.root.count));
        let nodes = self.nodes.iter().flat_map(|n| {
            (0..4)
                .filter(|&s| n.count[s] > 0)
                .map(|s| (n.child[s], n.count[s]))
        });
        root.into_iter().chain(nodes)
    }

    /// Bytes held by the nodes.
    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node4>()
    }

    /// Box of the whole tree.
    pub fn bounds(&self) -> Aabb {
        self.root.aabb()
    }

    /// Number of nodes, interior and leaves.
    pub fn node_count(&self) -> usize {
        self.nodes.len() + self.leaf_links().count()
    }

    /// Maximum depth of interior nodes below the root (root = 0).
    pub fn depth(&self) -> usize {
        fn rec(nodes: &[Node4], i: usize) -> usize {
            let n = &nodes[i];
            (0..4)
                .filter(|&k| n.count[k] == 0 && n.b[0][k] <= n.b[3][k])
                .map(|k| 1 + rec(nodes, n.child[k] as usize))
                .max()
                .unwrap_or(0)
        }
        if self.root.is_leaf() || self.nodes.is_empty() {
            0
        } else {
            rec(&self.nodes, 0)
        }
    }

    /// SAH cost of the tree relative to its root box:
    /// `Σ_interior C_trav·A(n)/A(root) + Σ_leaves B(|l|)·A(l)/A(root)`
    /// with `C_trav` = [`super::C_TRAV`] per node visit (one SIMD test of
    /// four boxes costs about as much as the binary tree's two) and `B` =
    /// [`super::blocks`].
    pub fn sah_cost(&self) -> f64 {
        let ar = self.root.aabb().surface_area() as f64;
        if self.is_empty() || ar <= 0.0 {
            return 0.0;
        }
        if self.root.is_leaf() {
            return super::blocks(self.root.count as usize) as f64;
        }
        fn rec(nodes: &[Node4], i: usize, a_self: f64) -> f64 {
            let n = &nodes[i];
            let mut c = super::C_TRAV as f64 * a_self;
            for k in 0..4 {
                let b = n.child_box(k);
                if b.is_empty() {
                    continue;
                }
                let a = b.surface_area() as f64;
                c += if n.count[k] > 0 {
                    a * super::blocks(n.count[k] as usize) as f64
                } else {
                    rec(nodes, n.child[k] as usize, a)
                };
            }
            c
        }
        rec(&self.nodes, 0, ar) / ar
    }

    /// Closest-hit traversal: `leaf(first, count, t_max)` intersects the
    /// primitives `first .. first + count` and lowers `*t_max` to the
    /// distance of any closer hit it finds; subtrees whose box starts
    /// beyond the current `t_max` are skipped.
    #[inline]
    pub fn traverse_closest(
        &self,
        ray: &WideRay,
        mut t_max: f32,
        mut leaf: impl FnMut(usize, usize, &mut f32),
    ) {
        if self.is_empty() {
            return;
        }
        if self.root.is_leaf() {
            leaf(self.root.a as usize, self.root.count as usize, &mut t_max);
            return;
        }
        let mut stack: Stack<(u32, u32, f32)> = Stack::new();
        let (mut a, mut count) = (0u32, 0u32);
        loop {
            if count > 0 {
                leaf(a as usize, count as usize, &mut t_max);
            } else {
                let n = &self.nodes[a as usize];
                let (mask, tn) = n.hit(ray, t_max);
                if mask != 0 {
                    let first = lane(mask);
                    if mask & (mask - 1) == 0 {
                        (a, count) = (n.child[first], n.count[first]);
                        continue;
                    }
                    let t = tn.to_array();
                    let rest = mask & (mask - 1);
                    if rest & (rest - 1) == 0 {
                        // Two children (the common case): go to the
                        // nearer (the first on a tie), push the other.
                        let second = lane(rest);
                        let (near, far) = if t[second] < t[first] {
                            (second, first)
                        } else {
                            (first, second)
                        };
                        stack.push((n.child[far], n.count[far], t[far]));
                        (a, count) = (n.child[near], n.count[near]);
                        continue;
                    }
                    // Three or four children: sort by entry distance
                    // (insertion sort, ties in child order), push all but
                    // the nearest, farthest first.
                    let mut ids = [0usize; 4];
                    let mut k = 0;
                    let mut m = mask;
                    while m != 0 {
                        let i = lane(m);
                        m &= m - 1;
                        let mut j = k;
                        while j > 0 && t[ids[j - 1]] > t[i] {
                            ids[j] = ids[j - 1];
                            j -= 1;
                        }
                        ids[j] = i;
                        k += 1;
                    }
                    for &i in ids[1..k].iter().rev() {
                        stack.push((n.child[i], n.count[i], t[i]));
                    }
                    (a, count) = (n.child[ids[0]], n.count[ids[0]]);
                    continue;
                }
            }
            loop {
                let Some((na, nc, t)) = stack.pop() else {
                    return;
                };
                if t <= t_max {
                    (a, count) = (na, nc);
                    break;
                }
            }
        }
    }

    /// Any-hit traversal: stops as soon as `leaf(first, count)` returns
    /// true and returns true then. Children are visited in slot order.
    #[inline]
    pub fn traverse_any(
        &self,
        ray: &WideRay,
        t_max: f32,
        mut leaf: impl FnMut(usize, usize) -> bool,
    ) -> bool {
        if self.is_empty() {
            return false;
        }
        if self.root.is_leaf() {
            return leaf(self.root.a as usize, self.root.count as usize);
        }
        let mut stack: Stack<(u32, u32)> = Stack::new();
        let (mut a, mut count) = (0u32, 0u32);
        loop {
            if count > 0 {
                if leaf(a as usize, count as usize) {
                    return true;
                }
            } else {
                let n = &self.nodes[a as usize];
                let (mut mask, _) = n.hit(ray, t_max);
                if mask != 0 {
                    let i = lane(mask);
                    mask &= mask - 1;
                    while mask != 0 {
                        let j = lane(mask);
                        mask &= mask - 1;
                        stack.push((n.child[j], n.count[j]));
                    }
                    (a, count) = (n.child[i], n.count[i]);
                    continue;
                }
            }
            let Some(next) = stack.pop() else {
                return false;
            };
            (a, count) = next;
        }
    }
}

/// Emits the wide node for binary interior node `i` and, depth first, its
/// interior descendants; returns its index.
fn collapse(bin: &Bvh, i: usize, out: &mut Vec<Node4>) -> u32 {
    let mut kids: [BvhNode; 4] = [bin.nodes[i].children[0]; 4];
    kids[1] = bin.nodes[i].children[1];
    let mut k = 2;
    while k < 4 {
        // The interior child of largest area (first on ties).
        let mut best: Option<(usize, f32)> = None;
        for (j, c) in kids[..k].iter().enumerate() {
            if !c.is_leaf() {
                let a = c.aabb().surface_area();
                if best.is_none_or(|(_, ba)| a > ba) {
                    best = Some((j, a));
                }
            }
        }
        let Some((j, _)) = best else { break };
        let [l, r] = bin.nodes[kids[j].a as usize].children;
        // Keep spatial order: l takes j's slot, r goes right after it.
        kids.copy_within(j + 1..k, j + 2);
        kids[j] = l;
        kids[j + 1] = r;
        k += 1;
    }
    let me = out.len();
    out.push(Node4::EMPTY);
    let mut node = Node4::EMPTY;
    for (s, c) in kids[..k].iter().enumerate() {
        for ax in 0..3 {
            node.b[ax][s] = c.min[ax];
            node.b[3 + ax][s] = c.max[ax];
        }
        if c.is_leaf() {
            node.child[s] = c.a;
            node.count[s] = c.count;
        } else {
            node.child[s] = collapse(bin, c.a as usize, out);
            node.count[s] = 0;
        }
    }
    out[me] = node;
    me as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::super::test_unit as rnd;

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                let c = Vec3::new(rnd(&mut s), rnd(&mut s), rnd(&mut s)) * 100.0;
                let e = Vec3::new(rnd(&mut s), rnd(&mut s), rnd(&mut s)) * 3.0;
                Aabb::from_points(c - e, c + e)
            })
            .collect()
    }

    /// Slab test of one box, f64 (reference).
    fn box_hit(b: &Aabb, o: Vec3, d: Vec3, t_max: f32) -> bool {
        let (mut t0, mut t1) = (0.0f64, t_max as f64);
        for k in 0..3 {
            let (lo, hi, o, d) = (b.min[k] as f64, b.max[k] as f64, o[k] as f64, d[k] as f64);
            if d == 0.0 {
                if o < lo || o > hi {
                    return false;
                }
                continue;
            }
            let (a, c) = ((lo - o) / d, (hi - o) / d);
            t0 = t0.max(a.min(c));
            t1 = t1.min(a.max(c));
        }
        t0 <= t1
    }

    /// Every leaf in the wide tree, with its box, against the binary one.
    fn leaves(w: &WideBvh) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        fn rec(w: &WideBvh, i: usize, v: &mut Vec<(u32, u32)>) {
            let n = &w.nodes[i];
            for k in 0..4 {
                if n.count[k] > 0 {
                    v.push((n.child[k], n.count[k]));
                } else if !n.child_box(k).is_empty() {
                    rec(w, n.child[k] as usize, v);
                }
            }
        }
        if w.root.is_leaf() {
            v.push((w.root.a, w.root.count));
        } else if !w.nodes.is_empty() {
            rec(w, 0, &mut v);
        }
        v
    }

    #[test]
    fn collapse_keeps_every_leaf_in_order() {
        for n in [1, 2, 5, 17, 1000, 20_000] {
            let boxes = random_boxes(n, n as u64 + 3);
            let bin = Bvh::build(&boxes);
            let w = WideBvh::from_binary(&bin);
            let l = leaves(&w);
            // Leaves tile 0..n in order.
            let mut next = 0;
            for (first, count) in l {
                assert_eq!(first, next);
                next += count;
            }
            assert_eq!(next as usize, n);
            assert!(w.depth() <= bin.depth());
            // Fewer nodes, no more bytes than the binary tree per node.
            assert!(w.nodes.len() <= bin.nodes.len());
        }
    }

    /// Every primitive box the ray enters must be reached by both
    /// traversals (the leaf callbacks see every candidate).
    #[test]
    fn traversal_reaches_every_box_the_ray_enters() {
        let boxes = random_boxes(3000, 11);
        let bin = Bvh::build(&boxes);
        let w = WideBvh::from_binary(&bin);
        let mut s = 99u64;
        for _ in 0..300 {
            let o = Vec3::new(rnd(&mut s), rnd(&mut s), rnd(&mut s)) * 120.0 - 10.0;
            let mut d = Vec3::new(rnd(&mut s), rnd(&mut s), rnd(&mut s)) * 2.0 - 1.0;
            if rnd(&mut s) < 0.2 {
                d.y = 0.0; // zero direction components
            }
            let d = d.normalize();
            let want: Vec<u32> = (0..boxes.len() as u32)
                .filter(|&i| box_hit(&boxes[i as usize], o, d, f32::INFINITY))
                .collect();
            let mut got = Vec::new();
            w.traverse_closest(&WideRay::new(o, d), f32::INFINITY, |f, c, _| {
                got.extend((f..f + c).map(|slot| bin.order[slot]));
            });
            got.sort_unstable();
            for i in &want {
                assert!(got.binary_search(i).is_ok(), "box {i} missed");
            }
            let mut any = Vec::new();
            w.traverse_any(&WideRay::new(o, d), f32::INFINITY, |f, c| {
                any.extend((f..f + c).map(|slot| bin.order[slot]));
                false
            });
            any.sort_unstable();
            for i in &want {
                assert!(any.binary_search(i).is_ok(), "box {i} missed (any)");
            }
        }
    }

    /// A deep tree makes the traversal push many entries: nested boxes
    /// `[0, 1.2^i]³` (the SAH peels the largest off at every
    /// level, a chain down to the median levels below
    /// [`super::super::MEDIAN_DEPTH`]), all entered by the ray, so each
    /// level pushes its siblings. The tree stays within
    /// [`super::super::MAX_TREE_DEPTH`] (which sizes the stack), and every
    /// primitive is visited once, by both traversals.
    #[test]
    fn deep_trees_fit_the_stack_and_visit_everything() {
        let n = 450;
        let boxes: Vec<Aabb> = (0..n)
            .map(|i| Aabb::from_points(Vec3::ZERO, Vec3::splat(1.2f32.powi(i as i32))))
            .collect();
        let bin = Bvh::build(&boxes);
        let w = WideBvh::from_binary(&bin);
        // Past the SAH levels into the median ones.
        let median = super::super::MEDIAN_DEPTH as usize;
        assert!(bin.depth() > median, "depth {}", bin.depth());
        assert!(w.depth() > 12, "depth {}", w.depth());
        assert!(w.depth() <= super::super::MAX_TREE_DEPTH as usize);
        let ray = WideRay::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
        let mut seen = vec![0u32; n];
        w.traverse_closest(&ray, f32::INFINITY, |f, c, _| {
            for slot in f..f + c {
                seen[bin.order[slot] as usize] += 1;
            }
        });
        assert!(seen.iter().all(|&k| k == 1));
        let mut seen = vec![0u32; n];
        w.traverse_any(&ray, f32::INFINITY, |f, c| {
            for slot in f..f + c {
                seen[bin.order[slot] as usize] += 1;
            }
            false
        });
        assert!(seen.iter().all(|&k| k == 1));
        // A traversal inside another's leaf callback (each has its own
        // stack) still visits everything, and so does the outer one.
        let (mut outer, mut leaves, mut inner) = (0usize, 0usize, 0usize);
        w.traverse_closest(&ray, f32::INFINITY, |_, c, _| {
            outer += c;
            leaves += 1;
            w.traverse_any(&ray, f32::INFINITY, |_, c| {
                inner += c;
                false
            });
        });
        assert_eq!(outer, n);
        assert_eq!(inner, leaves * n);
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let boxes = random_boxes(100_000, 5);
        let with = |t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| WideBvh::from_binary(&Bvh::build(&boxes)))
        };
        assert_eq!(with(1), with(2));
    }

    #[test]
    fn sah_cost_is_finite_and_bounded() {
        let boxes = random_boxes(20_000, 8);
        let bin = Bvh::build(&boxes);
        let w = WideBvh::from_binary(&bin);
        let (cb, cw) = (bin.sah_cost(), w.sah_cost());
        assert!(cb.is_finite() && cw.is_finite() && cw > 0.0);
        // The wide tree visits fewer nodes: its cost is below the binary.
        assert!(cw < cb, "wide {cw} binary {cb}");
    }
}
