//! A bounding volume hierarchy over axis-aligned boxes: the binned-SAH
//! split decisions (parallel with rayon, deterministic), the binary tree
//! they make, and the 4-wide tree the tracer walks ([`wide`], built
//! directly by [`build_wide`]).
//!
//! # Why a hand-written BVH (and not `obvhs` or `bvh`)
//!
//! * It is fast to build on the 2-core build machine (see
//!   `benches/bvh.rs` and `docs/benchmarks.md`), and the tree traced is
//!   the 4-wide one made from its decisions ([`wide`]), whose leaves are
//!   whole blocks of four primitives that the tracer tests at once
//!   (53 bytes per triangle for nodes and leaf blocks on the benchmark
//!   scene). `obvhs` (faster to trace with its 8-wide CWBVH) would add an
//!   indirection layer (its own primitive ids and triangle copies) and a
//!   dependency whose thread-count determinism we would have to verify.
//! * The primitives are stored in BVH leaf order by [`crate::geometry::shapes`],
//!   so a leaf is a contiguous range of slots in its blocks, with the
//!   tagged primitive references and the triangles' vertices, and no
//!   extra indirection or per-primitive "primitive id" table is needed;
//!   spheres, quads and triangles share one tree (an enum-like tag, no
//!   trait objects).
//! * The structure is bit-for-bit deterministic whatever the rayon thread
//!   count (the split decisions never depend on the schedule; min/max
//!   reductions are exact), which keeps renders reproducible.
//! * No `unsafe` anywhere in the hot path, and one dependency there:
//!   `arrayvec`, the traversal stack on the call stack with its slots
//!   never initialised (`wide.rs`; measured in docs/benchmarks.md).
//!
//! # Build
//!
//! Top-down binned SAH (Wald 2007): at each node the primitive centroids
//! are binned into [`BINS`] bins along each of the three axes (fewer for
//! small nodes: [`BINS_SMALL`], [`BINS_TINY`]); boxes are held in SIMD
//! `Vec4`s (the input index rides in the bits of `min.w`), nodes above
//! [`PARALLEL_BIN_THRESHOLD`] are binned in parallel over fixed chunks
//! (exact min/max and integer counts, so the result is schedule
//! independent), and the partition computes the children's centroid
//! bounds on the way, so no separate pass is needed; the split
//! plane minimising
//!
//! `C = C_trav · A(N) + A(L)·B(w_L) + A(R)·B(w_R)`
//!
//! (`A` = box surface area, `B(w) = ⌈w/4⌉` the [`LEAF_BLOCK`]s of four
//! lanes that the tracer tests at once ([`blocks`]) for the summed weight
//! `w` of a side's primitives (1 for a triangle, 4 for a primitive tested
//! alone: [`PrimRef::with_weight`]), `C_trav` = [`C_TRAV`] per block
//! test) is chosen and the primitives are partitioned in place. A node
//! of at most one block's weight is a leaf (its leaf cost `A(N)` is below
//! any split's); up to [`MAX_LEAF`] primitives it is a leaf when the leaf
//! cost `A(N)·B(w)` is not larger than the best split; and it is one
//! when no split separates the centroids
//! (then up to [`MAX_LEAF_DEGENERATE`] primitives; above that an object
//! median split is forced). Below depth [`MEDIAN_DEPTH`] the build switches
//! to median splits so the depth, and the traversal stack, stay bounded.
//! Nodes with more than [`PARALLEL_THRESHOLD`] primitives build their two
//! children with `rayon::join`; each subtree of at most that size fills
//! its own vector, and the nodes above them link the vectors (`Sub`), so
//! nothing is concatenated; one depth-first walk packs the whole tree.
//!
//! The scene's tree is the 4-wide one built directly from these split
//! decisions ([`build_wide`], `wide_build.rs`): it stores no binary tree.
//! [`Bvh::build_tagged`] builds the binary tree itself, which
//! [`wide::WideBvh::from_binary`] collapses to the same wide tree (the
//! tests compare them).
//!
//! The split search costs little per node: the three axes' sweeps run
//! side by side, only the best split's boxes are formed, nodes of two
//! primitives are leaves without binning (see `split_node`), large
//! nodes are binned into two or four bin sets, and the partition tests
//! one float per primitive.
//!
//! # Layout
//!
//! The binary build produces a depth-first binary tree (flat vectors for the
//! subtrees built in one task, linked above them, so no subtree is copied
//! into its parent's vector), which is then packed into
//! 64-byte [`BvhNode2`]s (one cache line) that hold the boxes and links of
//! both children, so one load feeds both box tests. A child link is a
//! 32-byte [`BvhNode`]: a leaf (`count > 0`) holds a range `first .. first +
//! count` into the caller's primitive array (permuted into
//! [`Bvh::order`]), an interior link the index of its node. The root link
//! is [`Bvh::root`].
//!
//! # Traversal
//!
//! The tracer walks the 4-wide tree ([`wide`]); the binary tree is the
//! reference the wide build is tested against, and is not traced.

pub mod wide;
mod wide_build;

pub use wide_build::build as build_wide;

use crate::geometry::Aabb;
use glam::{IVec4, Vec3, Vec4};
use rayon::prelude::*;

/// Number of SAH bins per axis (nodes with more than [`SMALL_NODE`]
/// primitives).
pub const BINS: usize = 16;
/// Bins per axis for nodes of at most [`SMALL_NODE`] primitives.
pub const BINS_SMALL: usize = 8;
/// Nodes up to this size use [`BINS_SMALL`] bins.
pub const SMALL_NODE: usize = 32;
/// Bins per axis for nodes of at most [`TINY_NODE`] primitives.
pub const BINS_TINY: usize = 4;
/// Nodes up to this size use [`BINS_TINY`] bins.
pub const TINY_NODE: usize = 6;
/// Primitives a leaf tests at once: the lanes of one leaf block (the
/// tracer stores each leaf as whole blocks of this many slots and tests
/// the triangles of a block in one SIMD test).
pub const LEAF_BLOCK: usize = 4;
/// Largest leaf the SAH may choose (two blocks; nodes of up to one block
/// are always leaves).
pub const MAX_LEAF: usize = 2 * LEAF_BLOCK;
/// Largest leaf made when the centroids cannot be separated.
pub const MAX_LEAF_DEGENERATE: usize = 16;
/// Nodes with more primitives than this build their children in parallel.
pub const PARALLEL_THRESHOLD: usize = 4096;
/// Nodes with more primitives than this bin them in parallel (fixed
/// chunks, exact min/max/count reductions: the result does not depend on
/// the schedule).
pub const PARALLEL_BIN_THRESHOLD: usize = 1 << 16;
const BIN_CHUNK: usize = 1 << 14;
/// Depth from which only median splits are made (bounds the tree depth to
/// `MEDIAN_DEPTH + 30` for at most 2³⁰ primitives).
pub const MEDIAN_DEPTH: u32 = 32;
/// Bound on the depth of the tree (binary levels below the root, hence
/// wide ones too): the median splits below [`MEDIAN_DEPTH`] halve a node,
/// and a scene holds fewer than 2³² primitives ([`crate::geometry::shapes`]:
/// 2³⁰ of each kind).
pub const MAX_TREE_DEPTH: u32 = MEDIAN_DEPTH + 32;
/// Cost of visiting a binary interior node (two box tests; half of a
/// 4-wide node's visit) relative to testing one leaf block of up to
/// [`LEAF_BLOCK`] primitives, in the SAH: `C = C_TRAV·A(N) + A(L)·B(w_L)
/// + A(R)·B(w_R)` with `B(w) = ⌈w/LEAF_BLOCK⌉` ([`blocks`]) of the sides'
/// summed weights ([`PrimRef::with_weight`]).
pub const C_TRAV: f32 = 1.0;

/// The lowest set bit of a non-zero 4-lane mask, as a lane index: the
/// `& 3` (no-op on such a mask) lets the compiler drop the bounds checks
/// of the per-lane arrays it indexes (child slots, leaf block lanes).
#[inline(always)]
pub(crate) fn lane(mask: u32) -> usize {
    debug_assert!(mask != 0 && mask < 16);
    (mask.trailing_zeros() & 3) as usize
}

/// `⌈n / LEAF_BLOCK⌉`: the leaf blocks `n` lanes fill, the SAH's
/// intersection cost of a leaf of weight `n` (its primitive count when
/// all are tested in blocks; the reported SAH costs count every
/// primitive as one lane).
#[inline(always)]
pub fn blocks(n: usize) -> f32 {
    n.div_ceil(LEAF_BLOCK) as f32
}

/// A child reference with its box, 32 bytes: either a leaf (`count > 0`,
/// primitives `a .. a + count`) or an interior node (`count == 0`, `a` =
/// index into [`Bvh::nodes`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhNode {
    /// Box minimum corner.
    pub min: [f32; 3],
    /// Interior: index of the node in [`Bvh::nodes`]. Leaf: index of the
    /// first primitive.
    pub a: u32,
    /// Box maximum corner.
    pub max: [f32; 3],
    /// Leaf: number of primitives (> 0). Interior: 0.
    pub count: u32,
}

/// An interior node: the boxes and links of its two children, one 64-byte
/// cache line (both boxes are tested from one load).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct BvhNode2 {
    pub children: [BvhNode; 2],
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
}

/// The tree: the root reference, the interior nodes, and the order in
/// which the caller must store its primitives (`order[i]` = input index of
/// the primitive at slot `i`).
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// The root (a leaf for tiny inputs; `count == 0` and `a == 0` with an
    /// empty box for an empty tree, which has no nodes).
    pub root: BvhNode,
    /// Interior nodes in depth-first order (node 0 is the root when the
    /// root is interior).
    pub nodes: Vec<BvhNode2>,
    pub order: Vec<u32>,
}

impl Default for Bvh {
    fn default() -> Self {
        Bvh {
            root: leaf_node(&Box4::EMPTY, 0, 0),
            nodes: Vec::new(),
            order: Vec::new(),
        }
    }
}

/// A box in SIMD registers (the `w` lanes are ignored).
#[derive(Clone, Copy, Debug)]
struct Box4 {
    min: Vec4,
    max: Vec4,
}

impl Box4 {
    const EMPTY: Box4 = Box4 {
        min: Vec4::splat(f32::INFINITY),
        max: Vec4::splat(f32::NEG_INFINITY),
    };
    #[inline(always)]
    fn grow_box(&mut self, min: Vec4, max: Vec4) {
        self.min = self.min.min(min);
        self.max = self.max.max(max);
    }
    #[inline(always)]
    fn grow(&mut self, p: Vec4) {
        self.grow_box(p, p);
    }
    #[inline(always)]
    fn union(&self, o: &Box4) -> Box4 {
        Box4 {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
    #[inline(always)]
    fn extent(&self) -> Vec3 {
        (self.max - self.min).truncate()
    }
    /// Surface area of a non-empty box: `2(xy + yz + zx)` of the extent,
    /// summed in that order (as [`Box4::surface_area`]); an empty box
    /// gives `+∞` or NaN.
    #[inline(always)]
    fn area_unchecked(&self) -> f32 {
        let e = self.max - self.min;
        let p = e * glam::Vec4Swizzles::yzxw(e);
        2.0 * ((p.x + p.y) + p.z)
    }
    #[inline(always)]
    fn surface_area(&self) -> f32 {
        let e = self.extent();
        if e.x < 0.0 || e.y < 0.0 || e.z < 0.0 {
            0.0
        } else {
            2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
        }
    }
}

/// A primitive during the build: its box, with the caller's tag stored in
/// the bits of `min.w` (32 bytes, moved by the in-place partition).
#[derive(Clone, Copy, Debug)]
pub struct PrimRef {
    min: Vec4,
    max: Vec4,
}

/// A primitive handed to [`Bvh::build_tagged`].
pub type BuildPrim = PrimRef;

impl PrimRef {
    /// Box `b` (finite, non-empty) with tag `tag`, tested in a block lane
    /// (weight 1, see [`PrimRef::with_weight`]).
    #[inline]
    pub fn new(b: &Aabb, tag: u32) -> Self {
        Self::with_weight(b, tag, 1)
    }

    /// Box `b` with tag `tag` and SAH weight `lanes`: the block lanes its
    /// test costs, 1 for a primitive tested with three others in one
    /// SIMD test, [`LEAF_BLOCK`] for one tested alone (its own block's
    /// worth). A leaf's intersection cost is `B(Σ weights)` ([`blocks`]).
    /// Stored in `max.w` (exact for these small integers).
    #[inline]
    pub fn with_weight(b: &Aabb, tag: u32, lanes: u32) -> Self {
        debug_assert!((1..=LEAF_BLOCK as u32).contains(&lanes));
        PrimRef {
            min: b.min.extend(f32::from_bits(tag)),
            max: b.max.extend(lanes as f32),
        }
    }

    /// The SAH weight given to [`PrimRef::with_weight`].
    #[inline(always)]
    fn weight(&self) -> u32 {
        self.max.w as u32
    }

    /// The box given to [`PrimRef::new`].
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: self.min.truncate(),
            max: self.max.truncate(),
        }
    }

    /// Twice the centroid (the factor ½ cancels in the binning).
    #[inline(always)]
    fn c2(&self) -> Vec4 {
        self.min + self.max
    }
    #[inline(always)]
    fn id(&self) -> u32 {
        self.min.w.to_bits()
    }
}

impl Bvh {
    /// Builds over primitive boxes (each must be non-empty and finite; the
    /// caller filters the others out). An empty input gives an empty tree.
    /// [`Bvh::order`] holds input indices.
    pub fn build(boxes: &[Aabb]) -> Bvh {
        assert!(boxes.len() < u32::MAX as usize, "too many primitives");
        Self::build_tagged(
            boxes
                .par_iter()
                .enumerate()
                .map(|(i, b)| BuildPrim::new(b, i as u32))
                .collect(),
        )
    }

    /// Builds over primitives given with a caller's tag each (the
    /// caller's compact primitive reference, say); [`Bvh::order`] holds
    /// the tags in leaf order. No intermediate box array is made.
    pub fn build_tagged(mut refs: Vec<BuildPrim>) -> Bvh {
        if refs.is_empty() {
            return Bvh::default();
        }
        let (bounds, cb) = bounds_and_centroids(&refs);
        let sub = build_par(&mut refs, 0, bounds, cb, 0);
        let order = refs.par_iter().map(PrimRef::id).collect();
        drop(refs);
        // Re-pack the depth-first binary tree so that a node holds the
        // boxes of both children.
        let mut nodes = Vec::with_capacity(sub.nodes() / 2 + 1);
        let root = pack_sub(&sub, &mut nodes);
        Bvh { root, nodes, order }
    }

    /// Bytes held by the nodes and the order array.
    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<BvhNode2>()
            + self.order.capacity() * std::mem::size_of::<u32>()
    }

    /// Number of tree nodes (interior and leaves).
    pub fn node_count(&self) -> usize {
        if self.root.is_leaf() {
            1
        } else {
            2 * self.nodes.len() + 1
        }
    }

    /// Box of the whole tree (empty for an empty tree).
    pub fn bounds(&self) -> Aabb {
        self.root.aabb()
    }

    fn is_empty(&self) -> bool {
        !self.root.is_leaf() && self.nodes.is_empty()
    }

    /// SAH cost of the tree relative to its root box:
    /// `Σ_interior C_trav·A(n)/A(root) + Σ_leaves B(|l|)·A(l)/A(root)`,
    /// `C_trav` = [`C_TRAV`], `B` = [`blocks`] (the expected cost of a
    /// random ray that hits the root box, in leaf block tests).
    pub fn sah_cost(&self) -> f64 {
        fn rec(nodes: &[BvhNode2], c: &BvhNode) -> f64 {
            let a = c.aabb().surface_area() as f64;
            if c.is_leaf() {
                a * blocks(c.count as usize) as f64
            } else {
                let [l, r] = &nodes[c.a as usize].children;
                C_TRAV as f64 * a + rec(nodes, l) + rec(nodes, r)
            }
        }
        let ar = self.root.aabb().surface_area() as f64;
        if self.is_empty() || ar <= 0.0 {
            return 0.0;
        }
        rec(&self.nodes, &self.root) / ar
    }

    /// Maximum depth (root = 0), for tests and statistics.
    pub fn depth(&self) -> usize {
        fn rec(nodes: &[BvhNode2], c: &BvhNode) -> usize {
            if c.is_leaf() {
                0
            } else {
                let [l, r] = &nodes[c.a as usize].children;
                1 + rec(nodes, l).max(rec(nodes, r))
            }
        }
        if self.is_empty() {
            0
        } else {
            rec(&self.nodes, &self.root)
        }
    }
}

/// Converts the flat depth-first subtree at `i` (first child `i + 1`,
/// second `i + a`) into packed nodes; returns its reference.
fn pack(flat: &[BvhNode], i: usize, out: &mut Vec<BvhNode2>) -> BvhNode {
    let n = flat[i];
    if n.is_leaf() {
        return n;
    }
    let k = out.len();
    out.push(BvhNode2 { children: [n; 2] });
    let l = pack(flat, i + 1, out);
    let r = pack(flat, i + n.a as usize, out);
    out[k].children = [l, r];
    BvhNode {
        a: k as u32,
        count: 0,
        ..n
    }
}

/// The box of the primitives and the box of their doubled centroids, in
/// one pass (in parallel over fixed chunks for large inputs; min/max are
/// exact, so the result does not depend on the schedule).
fn bounds_and_centroids(refs: &[PrimRef]) -> (Box4, Box4) {
    let f = |s: &[PrimRef]| {
        let (mut b, mut c) = (Box4::EMPTY, Box4::EMPTY);
        for r in s {
            b.grow_box(r.min, r.max);
            c.grow(r.c2());
        }
        (b, c)
    };
    if refs.len() > PARALLEL_BIN_THRESHOLD {
        refs.par_chunks(BIN_CHUNK).map(f).reduce(
            || (Box4::EMPTY, Box4::EMPTY),
            |a, b| (a.0.union(&b.0), a.1.union(&b.1)),
        )
    } else {
        f(refs)
    }
}

fn leaf_node(bounds: &Box4, first: u32, count: usize) -> BvhNode {
    BvhNode {
        min: bounds.min.truncate().to_array(),
        a: first,
        max: bounds.max.truncate().to_array(),
        count: count as u32,
    }
}

/// Bin indices (x, y, z lanes) of a doubled centroid: `x = (c − cmin)·scale`
/// clamped to `[0, nb − 1]` and truncated (the clamp in floats, which is
/// native SSE2, gives the truncation's integer clamp for every finite
/// `x`). [`partition_at`] compares the same `x` with the split bin, so
/// binning and partition agree exactly.
#[inline(always)]
fn bins_of(c2: Vec4, cmin: Vec4, scale: Vec4, nb: usize) -> IVec4 {
    ((c2 - cmin) * scale)
        .clamp(Vec4::ZERO, Vec4::splat((nb - 1) as f32))
        .as_ivec4()
}

/// A chosen split: axis, first bin of the right side, SAH cost, child
/// boxes, and the binning it was found with (`(c − cmin)·scale` on the
/// axis, see [`bins_of`]), which the partition reuses.
struct Split {
    axis: usize,
    bin: usize,
    cost: f32,
    left: Box4,
    right: Box4,
    scale: f32,
}

/// Per-axis bins: boxes and summed SAH weights ([`PrimRef::with_weight`];
/// the primitive count where every weight is 1).
#[derive(Clone, Copy)]
struct Bins<const N: usize> {
    b: [[Box4; N]; 3],
    n: [[u32; N]; 3],
}

impl<const N: usize> Bins<N> {
    fn new() -> Self {
        Bins {
            b: [[Box4::EMPTY; N]; 3],
            n: [[0; N]; 3],
        }
    }
    /// Adds the boxes and counts of `o` (in place: a `Bins<16>` is 1.7 kB).
    fn merge_from(&mut self, o: &Bins<N>) {
        for a in 0..3 {
            for i in 0..N {
                self.b[a][i] = self.b[a][i].union(&o.b[a][i]);
                self.n[a][i] += o.n[a][i];
            }
        }
    }
}

/// Bins `refs` into `bins`. Neighbouring primitives of a mesh usually
/// fall into the same bin, so the even and odd ones go to two bin sets
/// merged at the end: consecutive updates of one bin would otherwise wait
/// on each other's stores. (Min/max and counts are exact, so the result
/// is the same.)
fn bin_refs<const N: usize>(bins: &mut Bins<N>, refs: &[PrimRef], cmin: Vec4, scale: Vec4) {
    #[inline(always)]
    fn add<const N: usize>(bins: &mut Bins<N>, r: &PrimRef, cmin: Vec4, scale: Vec4) {
        let i = bins_of(r.c2(), cmin, scale, N);
        let (ix, iy, iz) = (i.x as usize, i.y as usize, i.z as usize);
        let w = r.weight();
        bins.b[0][ix].grow_box(r.min, r.max);
        bins.n[0][ix] += w;
        bins.b[1][iy].grow_box(r.min, r.max);
        bins.n[1][iy] += w;
        bins.b[2][iz].grow_box(r.min, r.max);
        bins.n[2][iz] += w;
    }
    if refs.len() < PAIRED_BINNING {
        for r in refs {
            add(bins, r, cmin, scale);
        }
        return;
    }
    if refs.len() < QUAD_BINNING {
        let mut odd = Bins::<N>::new();
        let mut pairs = refs.chunks_exact(2);
        for p in &mut pairs {
            add(bins, &p[0], cmin, scale);
            add(&mut odd, &p[1], cmin, scale);
        }
        for r in pairs.remainder() {
            add(bins, r, cmin, scale);
        }
        bins.merge_from(&odd);
        return;
    }
    let mut more = [Bins::<N>::new(); 3];
    let mut quads = refs.chunks_exact(4);
    for p in &mut quads {
        add(bins, &p[0], cmin, scale);
        add(&mut more[0], &p[1], cmin, scale);
        add(&mut more[1], &p[2], cmin, scale);
        add(&mut more[2], &p[3], cmin, scale);
    }
    for r in quads.remainder() {
        add(bins, r, cmin, scale);
    }
    for m in &more {
        bins.merge_from(m);
    }
}

/// Nodes with at least this many primitives are binned into four bin sets.
const QUAD_BINNING: usize = 512;

/// Nodes with fewer primitives are binned into one bin set: a second set
/// costs more to clear and merge than the store stalls it saves.
const PAIRED_BINNING: usize = 64;

/// Bins per axis and `(c − cmin)·scale` factors for a node.
fn bin_params(n: usize, cb: &Box4) -> (usize, Vec4) {
    let nb = if n <= TINY_NODE {
        BINS_TINY
    } else if n <= SMALL_NODE {
        BINS_SMALL
    } else {
        BINS
    };
    let ext = cb.extent();
    let mut scale = [0.0f32; 4];
    for a in 0..3 {
        if ext[a] > 0.0 {
            scale[a] = nb as f32 / ext[a];
        }
    }
    (nb, Vec4::from_array(scale))
}

fn find_split(refs: &[PrimRef], cb: &Box4) -> Option<Split> {
    if refs.len() <= TINY_NODE {
        find_split_n::<BINS_TINY>(refs, cb)
    } else if refs.len() <= SMALL_NODE {
        find_split_n::<BINS_SMALL>(refs, cb)
    } else {
        find_split_n::<BINS>(refs, cb)
    }
}

fn find_split_n<const N: usize>(refs: &[PrimRef], cb: &Box4) -> Option<Split> {
    let (nb, scale) = bin_params(refs.len(), cb);
    debug_assert_eq!(nb, N);
    let cmin = cb.min;
    // Filled in place: a `Bins<16>` is 1.7 kB, which a move would copy.
    let mut bins = Bins::<N>::new();
    if refs.len() > PARALLEL_BIN_THRESHOLD {
        bins = refs
            .par_chunks(BIN_CHUNK)
            .map(|c| {
                let mut b = Bins::<N>::new();
                bin_refs(&mut b, c, cmin, scale);
                b
            })
            .reduce(Bins::new, |mut a, b| {
                a.merge_from(&b);
                a
            });
    } else {
        bin_refs(&mut bins, refs, cmin, scale);
    }
    let ext = cb.extent();
    // The sweeps keep only the best (axis, bin, cost); its child boxes
    // are unions of the bins afterwards (min/max are exact, so they equal
    // the sweeps' running boxes).
    //
    // Both sweeps run the three axes side by side (three independent
    // dependency chains); the best split is then the first minimum in
    // (axis, bin) order, as a sweep of one axis after the other finds.
    // The unchecked area is used: a running box is empty only where one
    // side has no primitive, and those splits are never taken.
    // Weights, not counts: a side is empty exactly when its weight is 0.
    let total: u32 = bins.n[0].iter().sum();
    let (bb, bn) = (&bins.b, &bins.n);
    // Right-to-left: area·count of bins i.. .
    let mut right_cost = [[0.0f32; N]; 3];
    let mut acc = [Box4::EMPTY; 3];
    let mut nr = [0u32; 3];
    for i in (1..N).rev() {
        for a in 0..3 {
            acc[a] = acc[a].union(&bb[a][i]);
            nr[a] += bn[a][i];
            right_cost[a][i] = acc[a].area_unchecked() * blocks(nr[a] as usize);
        }
    }
    let mut cost = [[0.0f32; N]; 3];
    let mut valid = [[false; N]; 3];
    let mut acc = [Box4::EMPTY; 3];
    let mut nl = [0u32; 3];
    for i in 1..N {
        for a in 0..3 {
            acc[a] = acc[a].union(&bb[a][i - 1]);
            nl[a] += bn[a][i - 1];
            cost[a][i] = acc[a].area_unchecked() * blocks(nl[a] as usize) + right_cost[a][i];
            valid[a][i] = nl[a] != 0 && nl[a] != total;
        }
    }
    let mut best: Option<(usize, usize, f32)> = None;
    for a in 0..3 {
        if ext[a].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        for i in 1..N {
            if valid[a][i] && best.is_none_or(|b| cost[a][i] < b.2) {
                best = Some((a, i, cost[a][i]));
            }
        }
    }
    let (axis, bin, cost) = best?;
    let union = |s: &[Box4]| s.iter().fold(Box4::EMPTY, |acc, b| acc.union(b));
    Some(Split {
        axis,
        bin,
        cost,
        left: union(&bins.b[axis][..bin]),
        right: union(&bins.b[axis][bin..]),
        scale: scale[axis],
    })
}

/// Partitions `refs` by the split `s` found over centroid box `cb`: the
/// primitives whose bin on `s.axis` is below `s.bin` first. With [`bins_of`]'s
/// `x` on that axis (the same IEEE subtraction and product, as a
/// scalar), the bin `clamp(trunc(x), 0, nb − 1)` is below the integer
/// `1 ≤ s.bin < nb` exactly when `x < s.bin`, so the partition agrees with
/// the binning exactly.
fn partition_at(refs: &mut [PrimRef], cb: &Box4, s: &Split) -> (usize, Box4, Box4) {
    let (bin, scale) = (s.bin as f32, s.scale);
    let cmin = cb.min.to_array()[s.axis];
    let below = move |c2: f32| (c2 - cmin) * scale < bin;
    match s.axis {
        0 => partition(refs, |r| below(r.min.x + r.max.x)),
        1 => partition(refs, |r| below(r.min.y + r.max.y)),
        2 => partition(refs, |r| below(r.min.z + r.max.z)),
        a => unreachable!("split axis {a}"),
    }
}

/// In-place partition: elements satisfying `pred` first; returns their
/// count and the centroid bounds of both sides. Deterministic (pure
/// function of the input order).
fn partition(refs: &mut [PrimRef], pred: impl Fn(&PrimRef) -> bool) -> (usize, Box4, Box4) {
    let (mut lc, mut rc) = (Box4::EMPTY, Box4::EMPTY);
    let mut i = 0;
    let mut j = refs.len();
    loop {
        while i < j && pred(&refs[i]) {
            lc.grow(refs[i].c2());
            i += 1;
        }
        while i < j && !pred(&refs[j - 1]) {
            rc.grow(refs[j - 1].c2());
            j -= 1;
        }
        if i >= j {
            return (i, lc, rc);
        }
        refs.swap(i, j - 1);
        lc.grow(refs[i].c2());
        rc.grow(refs[j - 1].c2());
        i += 1;
        j -= 1;
    }
}

/// How a node is split: the left count and both children's boxes and
/// centroid boxes; `None`: the node is a leaf.
type NodeSplit = Option<(usize, Box4, Box4, Box4, Box4)>;

/// Decides the node over `refs` (box `bounds`, centroid box `cb`) and
/// partitions `refs` in place for a split.
fn split_node(refs: &mut [PrimRef], bounds: &Box4, cb: &Box4, depth: u32) -> NodeSplit {
    let n = refs.len();
    // The summed SAH weight, needed only where a leaf is allowed.
    let w = if n <= MAX_LEAF {
        refs.iter().map(|r| r.weight() as usize).sum()
    } else {
        usize::MAX
    };
    // One primitive is a leaf. So is any node of up to one block of
    // weight above the median depth: its leaf cost B(w)·A(N) = A(N) is
    // never above a split's C_TRAV·A(N) + (the split's cost, ≥ 0) as
    // C_TRAV ≥ 1, and with no split it is a leaf too (n ≤
    // MAX_LEAF_DEGENERATE); no binning is needed.
    const _: () =
        assert!(C_TRAV >= 1.0 && MAX_LEAF >= LEAF_BLOCK && MAX_LEAF_DEGENERATE >= MAX_LEAF);
    if n == 1 || (w <= LEAF_BLOCK && depth < MEDIAN_DEPTH) {
        return None;
    }
    let split = if depth < MEDIAN_DEPTH {
        find_split(refs, cb)
    } else {
        None
    };
    let r = match split {
        Some(s) => {
            let leaf_cost = bounds.surface_area() * blocks(w);
            let split_cost = C_TRAV * bounds.surface_area() + s.cost;
            if n <= MAX_LEAF && leaf_cost <= split_cost {
                return None;
            }
            let (mid, lc, rc) = partition_at(refs, cb, &s);
            (mid, s.left, s.right, lc, rc)
        }
        None => {
            if n <= MAX_LEAF_DEGENERATE && depth < MEDIAN_DEPTH {
                return None;
            }
            // Object median along the largest centroid extent (or just
            // halve the range when all centroids coincide).
            let mid = n / 2;
            let axis = cb.extent().max_position();
            if cb.extent()[axis] > 0.0 {
                refs.select_nth_unstable_by(mid, |a, b| {
                    a.c2()[axis]
                        .total_cmp(&b.c2()[axis])
                        .then(a.id().cmp(&b.id()))
                });
            }
            let (l, r) = refs.split_at(mid);
            let ((lb, lc), (rb, rc)) = (bounds_and_centroids(l), bounds_and_centroids(r));
            (mid, lb, rb, lc, rc)
        }
    };
    debug_assert!(r.0 > 0 && r.0 < n);
    Some(r)
}

/// The top of the tree as built in parallel: subtrees of at most
/// [`PARALLEL_THRESHOLD`] primitives are flat depth-first vectors, the
/// nodes above them are linked by boxes, so no subtree is ever copied
/// into its parent's vector; [`pack_sub`] walks it once.
enum Sub {
    Flat(Vec<BvhNode>),
    Split(Box4, Box<(Sub, Sub)>),
}

impl Sub {
    /// Number of flat nodes (interior and leaves).
    fn nodes(&self) -> usize {
        match self {
            Sub::Flat(v) => v.len(),
            Sub::Split(_, lr) => 1 + lr.0.nodes() + lr.1.nodes(),
        }
    }
}

/// Builds the subtree over `refs` (slots `first ..`), the children of
/// large nodes in parallel with `rayon::join` (the split decisions do not
/// depend on the schedule).
fn build_par(refs: &mut [PrimRef], first: u32, bounds: Box4, cb: Box4, depth: u32) -> Sub {
    let n = refs.len();
    if n <= PARALLEL_THRESHOLD {
        let mut v = Vec::with_capacity(n);
        build_rec(&mut v, refs, first, bounds, cb, depth);
        return Sub::Flat(v);
    }
    let Some((mid, lb, rb, lc, rc)) = split_node(refs, &bounds, &cb, depth) else {
        return Sub::Flat(vec![leaf_node(&bounds, first, n)]);
    };
    let (lrefs, rrefs) = refs.split_at_mut(mid);
    let rfirst = first + mid as u32;
    let lr = rayon::join(
        || build_par(lrefs, first, lb, lc, depth + 1),
        || build_par(rrefs, rfirst, rb, rc, depth + 1),
    );
    Sub::Split(bounds, Box::new(lr))
}

/// Packs a [`Sub`] into two-child nodes (depth first); returns its link.
fn pack_sub(sub: &Sub, out: &mut Vec<BvhNode2>) -> BvhNode {
    match sub {
        Sub::Flat(v) => pack(v, 0, out),
        Sub::Split(b, lr) => {
            let k = out.len();
            let link = BvhNode {
                a: k as u32,
                count: 0,
                ..leaf_node(b, 0, 0)
            };
            out.push(BvhNode2 {
                children: [link; 2],
            });
            let l = pack_sub(&lr.0, out);
            let r = pack_sub(&lr.1, out);
            out[k].children = [l, r];
            link
        }
    }
}

/// Builds the subtree over `refs` (slots `first ..`, box `bounds`,
/// centroid box `cb`) into `out`, depth first (second child at `i + a`).
fn build_rec(
    out: &mut Vec<BvhNode>,
    refs: &mut [PrimRef],
    first: u32,
    bounds: Box4,
    cb: Box4,
    depth: u32,
) {
    let n = refs.len();
    let Some((mid, lb, rb, lc, rc)) = split_node(refs, &bounds, &cb, depth) else {
        out.push(leaf_node(&bounds, first, n));
        return;
    };
    let parent = out.len();
    out.push(BvhNode {
        a: 0,
        count: 0,
        ..leaf_node(&bounds, 0, 0)
    });
    let (lrefs, rrefs) = refs.split_at_mut(mid);
    build_rec(out, lrefs, first, lb, lc, depth + 1);
    out[parent].a = (out.len() - parent) as u32;
    build_rec(out, rrefs, first + mid as u32, rb, rc, depth + 1);
}

/// A fixed-seed value in `[0, 1)` for the tests (a 64-bit LCG, its top 24
/// bits).
#[cfg(test)]
fn test_unit(s: &mut u64) -> f32 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*s >> 40) as f32) / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = seed;
        let mut rnd = move || test_unit(&mut s);
        (0..n)
            .map(|_| {
                let c = Vec3::new(rnd(), rnd(), rnd()) * 100.0;
                let e = Vec3::new(rnd(), rnd(), rnd());
                Aabb::from_points(c - e, c + e)
            })
            .collect()
    }

    fn check(bvh: &Bvh, boxes: &[Aabb], c: &BvhNode) -> usize {
        let b = c.aabb();
        if c.is_leaf() {
            for s in c.a..c.a + c.count {
                let pb = boxes[bvh.order[s as usize] as usize];
                assert!(b.min.cmple(pb.min).all() && b.max.cmpge(pb.max).all());
            }
            c.count as usize
        } else {
            let mut total = 0;
            for k in &bvh.nodes[c.a as usize].children {
                let cb = k.aabb();
                assert!(b.min.cmple(cb.min).all() && b.max.cmpge(cb.max).all());
                total += check(bvh, boxes, k);
            }
            total
        }
    }

    #[test]
    fn structure_is_valid() {
        for n in [1, 2, 3, 7, 100, 10_000] {
            let boxes = random_boxes(n, n as u64);
            let bvh = Bvh::build(&boxes);
            assert_eq!(check(&bvh, &boxes, &bvh.root), n);
            let mut seen = bvh.order.clone();
            seen.sort_unstable();
            assert!(seen.iter().enumerate().all(|(i, &v)| i as u32 == v));
        }
        assert!(Bvh::build(&[]).is_empty());
    }

    /// Leaves are sized in blocks: a node of one block's weight is a leaf
    /// (four weight-1 boxes, however far apart), but a primitive of a
    /// whole block's weight is split off from its neighbours when the SAH
    /// says so: one large box of weight 4 and three small boxes far from
    /// it make a leaf of the three and a leaf of the one.
    #[test]
    fn leaves_are_sized_by_their_block_weight() {
        let small =
            |x: f32| Aabb::from_points(Vec3::new(x, 0.0, 0.0), Vec3::new(x + 0.1, 0.1, 0.1));
        let big = Aabb::from_points(Vec3::splat(-10.0), Vec3::new(-8.0, 2.0, 2.0));
        let boxes = [big, small(20.0), small(21.0), small(22.0)];
        let prims = |w0: u32| {
            boxes
                .iter()
                .enumerate()
                .map(|(i, b)| BuildPrim::with_weight(b, i as u32, if i == 0 { w0 } else { 1 }))
                .collect::<Vec<_>>()
        };
        let light = Bvh::build_tagged(prims(1));
        assert!(
            light.root.is_leaf(),
            "four weight-1 boxes: one block, a leaf"
        );
        assert_eq!(light.root.count, 4);
        let heavy = Bvh::build_tagged(prims(LEAF_BLOCK as u32));
        assert!(!heavy.root.is_leaf(), "weight 7 is two blocks: split");
        let mut leaves: Vec<Vec<u32>> = heavy.nodes[0]
            .children
            .iter()
            .map(|c| {
                assert!(c.is_leaf());
                let mut v = heavy.order[c.a as usize..(c.a + c.count) as usize].to_vec();
                v.sort_unstable();
                v
            })
            .collect();
        leaves.sort();
        assert_eq!(leaves, vec![vec![0], vec![1, 2, 3]]);
    }

    #[test]
    fn degenerate_input_is_bounded() {
        // All boxes identical: no SAH split possible, median splits.
        let boxes = vec![Aabb::from_points(Vec3::ZERO, Vec3::ONE); 5000];
        let bvh = Bvh::build(&boxes);
        assert_eq!(check(&bvh, &boxes, &bvh.root), 5000);
        assert!(bvh.depth() <= MAX_TREE_DEPTH as usize);
    }

    #[test]
    fn deterministic_across_thread_counts() {
        // Above PARALLEL_BIN_THRESHOLD, so the root is binned in parallel.
        let boxes = random_boxes(100_000, 7);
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
