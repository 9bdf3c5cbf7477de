//! The 4-wide tree built top down in one pass, with the binary build's
//! split decisions ([`super::split_node`]) and the collapse rule of
//! [`WideBvh::from_binary`]: no binary tree is stored, packed or walked.
//!
//! A wide node starts from the two children of a binary split and
//! repeatedly opens its interior child of largest surface area (first on
//! ties) until it has four children or only leaves; opening a child means
//! deciding its own binary split, which partitions its primitives in
//! place exactly as the binary build does. Every binary node is decided
//! once, on its own slice of primitives, so the tree, the primitive order
//! and the nodes (depth first, children in slot order) are those of
//! `WideBvh::from_binary(&Bvh::build_tagged(refs))`; the tests check it.
//!
//! Nodes over more than [`PARALLEL_THRESHOLD`] primitives build their
//! children in parallel (rayon); the parts are linked ([`Part`]) and
//! copied once, in depth-first order and in parallel, into the final
//! vector.

use super::wide::{Node4, WideBvh};
use super::{
    Box4, BuildPrim, BvhNode, C_TRAV, NodeSplit, PARALLEL_THRESHOLD, PrimRef, blocks,
    bounds_and_centroids, leaf_node, split_node,
};
use rayon::prelude::*;

/// A binary node while a wide node is assembled: primitives `lo .. hi`
/// of the slice being built, its box and centroid box, its binary depth,
/// and its split (`None`: a leaf).
#[derive(Clone, Copy)]
struct Kid {
    lo: usize,
    hi: usize,
    bounds: Box4,
    depth: u32,
    split: NodeSplit,
}

impl Kid {
    /// Decides the binary node over `refs`, which start at `lo` in the
    /// slice being built (partitioning them in place when it splits).
    fn decide(refs: &mut [PrimRef], lo: usize, bounds: Box4, cb: Box4, depth: u32) -> Kid {
        let split = split_node(refs, &bounds, &cb, depth);
        Kid {
            lo,
            hi: lo + refs.len(),
            bounds,
            depth,
            split,
        }
    }

    /// Surface area as the collapse measures it (the box of the binary
    /// link, `Aabb::surface_area`).
    fn area(&self) -> f32 {
        leaf_node(&self.bounds, 0, 0).aabb().surface_area()
    }

    /// The same node with its range starting at 0 (for its own slice).
    fn rebased(&self) -> Kid {
        Kid {
            lo: 0,
            hi: self.hi - self.lo,
            ..*self
        }
    }

    /// SAH term of a leaf, `B(|l|)·A(l)` ([`blocks`]).
    fn leaf_cost(&self) -> f64 {
        self.area() as f64 * blocks(self.hi - self.lo) as f64
    }
}

/// The children of the wide node at the interior binary node `top` (its
/// range is the whole of `refs`): up to four, in slot order (their ranges
/// tile `top`'s in order). Adds `C_TRAV·A` of every binary node opened to
/// `sah`.
fn kids_of(refs: &mut [PrimRef], top: &Kid, sah: &mut f64) -> ([Kid; 4], usize) {
    let open = |refs: &mut [PrimRef], k: &Kid, sah: &mut f64| {
        let (mid, lb, rb, lc, rc) = k.split.expect("only interior nodes are opened");
        *sah += C_TRAV as f64 * k.area() as f64;
        let (l, r) = refs[k.lo..k.hi].split_at_mut(mid);
        let d = k.depth + 1;
        let mut left = move || Kid::decide(l, k.lo, lb, lc, d);
        let mut right = move || Kid::decide(r, k.lo + mid, rb, rc, d);
        // Large children are decided (binned and partitioned) in parallel.
        if k.hi - k.lo > PARALLEL_THRESHOLD {
            rayon::join(left, right)
        } else {
            (left(), right())
        }
    };
    let (l, r) = open(refs, top, sah);
    let mut kids = [l, r, l, r];
    let mut k = 2;
    while k < 4 {
        let mut best: Option<(usize, f32)> = None;
        for (j, c) in kids[..k].iter().enumerate() {
            if c.split.is_some() {
                let a = c.area();
                if best.is_none_or(|(_, ba)| a > ba) {
                    best = Some((j, a));
                }
            }
        }
        let Some((j, _)) = best else { break };
        let (l, r) = open(refs, &kids[j], sah);
        kids.copy_within(j + 1..k, j + 2);
        kids[j] = l;
        kids[j + 1] = r;
        k += 1;
    }
    (kids, k)
}

/// The kid's box in slot `s` of `node`; a leaf kid also gets its link
/// (primitives from slot `first + lo`) and adds `B(|l|)·A(l)` to `sah`.
fn place(node: &mut Node4, s: usize, c: &Kid, first: u32, sah: &mut f64) {
    let l = leaf_node(&c.bounds, first + c.lo as u32, c.hi - c.lo);
    node.set_box(s, &l);
    if c.split.is_none() {
        node.set_link(s, l.a, l.count);
        *sah += c.leaf_cost();
    }
}

/// Builds the wide subtree at interior node `top` (range = all of
/// `refs`, first primitive slot `first`) into `out`, depth first; returns
/// its node index.
fn build_flat(
    out: &mut Vec<Node4>,
    refs: &mut [PrimRef],
    top: &Kid,
    first: u32,
    sah: &mut f64,
) -> u32 {
    let (kids, k) = kids_of(refs, top, sah);
    let me = out.len();
    out.push(Node4::EMPTY);
    let mut node = Node4::EMPTY;
    for (s, c) in kids[..k].iter().enumerate() {
        place(&mut node, s, c, first, sah);
        if c.split.is_some() {
            let i = build_flat(
                out,
                &mut refs[c.lo..c.hi],
                &c.rebased(),
                first + c.lo as u32,
                sah,
            );
            node.set_link(s, i, 0);
        }
    }
    out[me] = node;
    me as u32
}

/// A built part of the tree: a depth-first node vector (links local to
/// it), or a node built above the parallel threshold with the parts of
/// its interior children by slot.
enum Part {
    Flat(Vec<Node4>),
    Split(Node4, Vec<(usize, Part)>),
}

impl Part {
    /// Lays the part out depth first from index `base`: appends its
    /// pieces (with their first index) to `pieces`, fills the links of its
    /// nodes above the threshold, and returns the index after it.
    fn lay_out<'a>(&'a self, base: u32, pieces: &mut Vec<(u32, Piece<'a>)>) -> u32 {
        match self {
            Part::Flat(v) => {
                pieces.push((base, Piece::Flat(v)));
                base + v.len() as u32
            }
            Part::Split(node, kids) => {
                let k = pieces.len();
                pieces.push((base, Piece::Node(*node)));
                let mut node = *node;
                let mut next = base + 1;
                for (s, p) in kids {
                    node.set_link(*s, next, 0);
                    next = p.lay_out(next, pieces);
                }
                pieces[k].1 = Piece::Node(node);
                next
            }
        }
    }

    /// The final node vector, written in parallel (each node is a copy of
    /// its piece's, the links of a flat part moved by its first index).
    fn flatten(&self) -> Vec<Node4> {
        let mut pieces = Vec::new();
        let total = self.lay_out(0, &mut pieces) as usize;
        let starts: Vec<usize> = pieces.iter().map(|p| p.0 as usize).collect();
        let mut out = Vec::with_capacity(total);
        out.par_extend((0..total).into_par_iter().map(|i| {
            let k = starts.partition_point(|&s| s <= i) - 1;
            match pieces[k].1 {
                Piece::Node(n) => n,
                Piece::Flat(v) => v[i - starts[k]].shifted(starts[k] as u32),
            }
        }));
        out
    }
}

/// A run of the final node vector: one node built above the parallel
/// threshold (links final), or a flat part (links local to it).
#[derive(Clone, Copy)]
enum Piece<'a> {
    Node(Node4),
    Flat(&'a [Node4]),
}

/// Builds the part at interior node `top` (see [`build_flat`]); the
/// subtree's SAH terms are returned (summed in slot order, so the total
/// does not depend on the schedule).
fn build_part(refs: &mut [PrimRef], top: &Kid, first: u32) -> (Part, f64) {
    let mut sah = 0.0;
    if refs.len() <= PARALLEL_THRESHOLD {
        // About n/5 nodes for leaves of 1–4 primitives.
        let mut v = Vec::with_capacity(refs.len() / 4 + 1);
        build_flat(&mut v, refs, top, first, &mut sah);
        return (Part::Flat(v), sah);
    }
    let (kids, k) = kids_of(refs, top, &mut sah);
    let mut node = Node4::EMPTY;
    let mut jobs = Vec::with_capacity(4);
    let mut rest = refs;
    for (s, c) in kids[..k].iter().enumerate() {
        place(&mut node, s, c, first, &mut sah);
        let (mine, tail) = rest.split_at_mut(c.hi - c.lo);
        rest = tail;
        if c.split.is_some() {
            jobs.push((s, mine, c.rebased(), first + c.lo as u32));
        }
    }
    let parts: Vec<(usize, (Part, f64))> = jobs
        .into_par_iter()
        .map(|(s, r, kid, f)| (s, build_part(r, &kid, f)))
        .collect();
    let mut linked = Vec::with_capacity(parts.len());
    for (s, (p, c)) in parts {
        sah += c;
        linked.push((s, p));
    }
    (Part::Split(node, linked), sah)
}

/// The wide tree over `refs`, the tags in leaf order, and the SAH cost of
/// the binary tree it was collapsed from (relative to the root box, as
/// [`super::Bvh::sah_cost`]; summed in another order, so equal to it up
/// to rounding).
pub fn build(mut refs: Vec<BuildPrim>) -> (WideBvh, Vec<u32>, f64) {
    if refs.is_empty() {
        return (
            WideBvh::from_parts(super::Bvh::default().root, Vec::new()),
            Vec::new(),
            0.0,
        );
    }
    let n = refs.len();
    let (bounds, cb) = bounds_and_centroids(&refs);
    let root = Kid::decide(&mut refs, 0, bounds, cb, 0);
    let root_link = leaf_node(&bounds, 0, n);
    let (nodes, sah) = if root.split.is_some() {
        let (part, sah) = build_part(&mut refs, &root, 0);
        (part.flatten(), sah)
    } else {
        (Vec::new(), root.leaf_cost())
    };
    let order = refs.par_iter().map(PrimRef::id).collect();
    let root_link = if nodes.is_empty() {
        root_link
    } else {
        BvhNode {
            a: 0,
            count: 0,
            ..root_link
        }
    };
    let ar = root.area() as f64;
    let sah = if ar > 0.0 { sah / ar } else { 0.0 };
    (WideBvh::from_parts(root_link, nodes), order, sah)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::geometry::bvh::Bvh;
    use glam::Vec3;

    /// `n` boxes: random (`clustered == false`) or in a few tight clusters
    /// with many identical boxes (degenerate centroids, median splits).
    fn boxes(n: usize, seed: u64, clustered: bool) -> Vec<Aabb> {
        let mut s = seed;
        let mut rnd = move || super::super::test_unit(&mut s);
        (0..n)
            .map(|i| {
                let c = if clustered {
                    Vec3::splat((i % 3) as f32 * 10.0)
                } else {
                    Vec3::new(rnd(), rnd(), rnd()) * 100.0
                };
                let e = Vec3::new(rnd(), rnd(), rnd()) * if clustered { 0.0 } else { 2.0 } + 0.5;
                Aabb::from_points(c - e, c + e)
            })
            .collect()
    }

    fn prims(b: &[Aabb]) -> Vec<BuildPrim> {
        b.iter()
            .enumerate()
            .map(|(i, b)| BuildPrim::new(b, i as u32))
            .collect()
    }

    /// The direct build equals the binary build collapsed: same nodes,
    /// same leaf order, same binary SAH up to summation order.
    #[test]
    fn direct_build_is_the_collapsed_binary_build() {
        // 0, 1, 2 primitives; small trees; above the parallel threshold
        // (so parts are built in parallel and linked); clustered inputs
        // that force median splits down to MEDIAN_DEPTH and beyond.
        let cases = [
            (0, false),
            (1, false),
            (2, false),
            (3, false),
            (5, false),
            (17, false),
            (1000, false),
            (3 * PARALLEL_THRESHOLD + 7, false),
            (100_000, false),
            (40, true),
            (3 * PARALLEL_THRESHOLD, true),
        ];
        for (n, clustered) in cases {
            let b = boxes(n, n as u64 + 11, clustered);
            let bin = Bvh::build_tagged(prims(&b));
            let expect = WideBvh::from_binary(&bin);
            let (w, order, sah) = build(prims(&b));
            assert_eq!(w, expect, "n = {n}, clustered = {clustered}");
            assert_eq!(order, bin.order, "n = {n}");
            let s = bin.sah_cost();
            assert!(
                (sah - s).abs() <= 1e-12 * s.max(1.0),
                "n = {n}: SAH {sah} against {s}"
            );
        }
    }

    #[test]
    fn direct_build_is_the_same_on_any_thread_count() {
        let b = boxes(200_000, 5, false);
        let with = |t: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| build(prims(&b)))
        };
        let one = with(1);
        for t in [2, 3, 8] {
            let other = with(t);
            assert_eq!(other.0, one.0, "{t} threads");
            assert_eq!(other.1, one.1, "{t} threads");
            assert_eq!(other.2.to_bits(), one.2.to_bits(), "{t} threads");
        }
    }
}
