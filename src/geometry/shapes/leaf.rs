//! The tracer's leaf storage: every BVH leaf is one or more whole
//! [`LeafBlock`]s of [`LEAF_BLOCK`] slots, which hold the primitive
//! references of the leaf and, for its triangles, their world vertices in
//! structure-of-arrays form, so that one SIMD test
//! ([`super::triangle::intersect4`]) tests the triangles of a block at
//! once and the traversal reads no index and no vertex array.
//!
//! The BVH's leaves start at multiples of [`LEAF_BLOCK`]
//! ([`crate::geometry::bvh::wide::WideBvh::align_leaves`]); leaf slot `s`
//! is lane `s % 4` of block `s / 4`, and the slots past a leaf's end in its
//! last block hold [`PrimRef::PAD`].
//!
//! Memory: 160 bytes per block (144 of vertices, 16 of references).

use super::{PrimData, PrimRef};
use crate::geometry::bvh::LEAF_BLOCK;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

const _: () = assert!(LEAF_BLOCK == 4, "a block is one Vec4 lane per slot");

/// One block of four leaf slots.
#[derive(Clone, Copy, Debug)]
pub(super) struct LeafBlock {
    /// World vertex `v` (0, 1, 2), axis `k` (x, y, z) of the triangles of
    /// the four lanes: `p[3·v + k]`, lane `j` = slot `j` (finite: a
    /// triangle with a non-finite vertex is dropped when its mesh is
    /// added). A lane that holds no triangle has NaN in `p[0]`, and in
    /// `p[1]` too when it is padding, +0 there when it holds another kind
    /// of primitive: [`LeafBlock::lanes`] reads the kinds from these two
    /// vectors.
    pub(super) p: [Vec4; 9],
    /// The primitive of each slot; [`PrimRef::PAD`] where the leaf has
    /// ended.
    pub(super) refs: [PrimRef; 4],
}

impl LeafBlock {
    /// The block of `slots` (up to four references; the rest are padding).
    fn new(slots: &[PrimRef], d: &PrimData) -> LeafBlock {
        let mut p = [Vec4::NAN; 9];
        let mut refs = [PrimRef::PAD; 4];
        for (j, &r) in slots.iter().enumerate() {
            refs[j] = r;
            if r.is_triangle() {
                let (p0, p1, p2) = d.tri_vertices(r.index() as usize);
                for (v, q) in [p0, p1, p2].into_iter().enumerate() {
                    for k in 0..3 {
                        p[3 * v + k][j] = q[k];
                    }
                }
            } else {
                // A used lane of another kind (see `p`).
                p[1][j] = 0.0;
            }
        }
        LeafBlock { p, refs }
    }

    /// Bit masks of the lanes holding a triangle and of those holding
    /// another kind of primitive (tested one by one).
    #[inline(always)]
    pub(super) fn lanes(&self) -> (u32, u32) {
        // Two compares of a vector with itself: false exactly in NaN lanes
        // (see `p`), no per-slot loop over the references.
        let tri = self.p[0].cmpeq(self.p[0]).bitmask();
        let used = self.p[1].cmpeq(self.p[1]).bitmask();
        (tri, used & !tri)
    }

    /// World vertices of the triangle in lane `j` (the floats stored).
    #[inline(always)]
    pub(super) fn vertices(&self, j: usize) -> [Vec3; 3] {
        let p = &self.p;
        let v = |v: usize| Vec3::new(p[3 * v][j], p[3 * v + 1][j], p[3 * v + 2][j]);
        [v(0), v(1), v(2)]
    }
}

/// The blocks of a leaf slot array whose length is a multiple of
/// [`LEAF_BLOCK`] (as [`crate::geometry::bvh::wide::WideBvh::align_leaves`]
/// returns it).
pub(super) fn blocks(slots: &[PrimRef], d: &PrimData) -> Vec<LeafBlock> {
    debug_assert_eq!(slots.len() % LEAF_BLOCK, 0);
    slots
        .par_chunks(LEAF_BLOCK)
        .map(|c| {
            let n = c.iter().take_while(|r| **r != PrimRef::PAD).count();
            LeafBlock::new(&c[..n], d)
        })
        .collect()
}
