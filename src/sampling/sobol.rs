//! The Sobol generators behind the samplers (`sampler.rs`).
//!
//! * `sobol`: Owen-scrambled Sobol points (Burley 2020), bit for bit those
//!   of the `sobol_burley` crate, computed faster: the Sobol value by two
//!   table lookups instead of the crate's loop over the index bits
//!   ([`sobol_4d`]), a 2D request in scalar code ([`sobol_2d`]), and
//!   dimension 0 without the Sobol step at all ([`sobol_dim0`]). Each is
//!   tested against the crate over every index below 2¹⁶.
//! * `zsobol`: a 64-bit-index Sobol generator for dimensions 0–1
//!   ([`sobol64_dim0`], [`sobol64_dim1`]) and the Morton-ordered sample
//!   index of Ahmed and Wonka 2020 ([`zsobol_index`]).

use super::sampler::{SOBOL_BLOCK, mix64};
use glam::Vec2;
use sobol_burley::parts::{
    Int4, hash as hash32, hash_int4, owen_scramble_int4_rev, owen_scramble_rev, sobol_int4_rev,
    u32_to_f32_norm,
};
use std::sync::OnceLock;

/// Base-4 digits of the Morton pixel index in `zsobol`: image sides up to
/// 2¹⁶ pixels (the scene builder allows 2¹⁵).
const ZSOBOL_PIXEL_DIGITS: u32 = 16;

/// `sobol_burley` takes indices below 2¹⁶: sample `index` of a pixel is
/// sample `index mod 2¹⁶` of a sequence seeded by `(seed, index div 2¹⁶)`.
#[inline]
pub fn sobol_index_seed(index: u32, seed: u32) -> (u32, u32) {
    if index < SOBOL_BLOCK {
        (index, seed)
    } else {
        (
            index % SOBOL_BLOCK,
            hash32(seed ^ (index / SOBOL_BLOCK).wrapping_mul(0x9e37_79b9)),
        )
    }
}

/// The bit-reversed Sobol values (dimensions 0–3) of the top two index
/// bytes: `[0][b]` of the bit-reversed index `b << 24`, `[1][b]` of
/// `b << 16` (`sobol_burley::parts::sobol_int4_rev(_, 0)`). 8 KiB, built
/// once.
fn sobol_tables() -> &'static [[[u32; 4]; 256]; 2] {
    static TABLES: OnceLock<[[[u32; 4]; 256]; 2]> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut t = [[[0u32; 4]; 256]; 2];
        for b in 0..256u32 {
            t[0][b as usize] = sobol_int4_rev(b << 24, 0).into();
            t[1][b as usize] = sobol_int4_rev(b << 16, 0).into();
        }
        t
    })
}

/// `sobol_burley::sample_4d(index, 0, seed)`, bit for bit, with the Sobol
/// evaluation by table: the crate's bit-reversed Sobol value is the xor of
/// the direction vectors of the set bits among the top 16 bits of the
/// (bit-reversed, shuffled) index, so it is the xor of one entry per
/// byte of `sobol_tables` instead of a loop over the bits (data
/// dependent, so mispredicted). `index < 2¹⁶`. Tested against the crate
/// over every index.
#[inline]
pub fn sobol_4d(index: u32, seed: u32) -> [f32; 4] {
    let (sobol, s) = sobol_rev_lanes(index, seed);
    let scramble = Int4::from(SCRAMBLE_SET0.map(|c| s ^ c));
    owen_scramble_int4_rev(sobol.into(), hash_int4(scramble))
        .reverse_bits()
        .to_f32_norm()
}

/// The crate's per-lane scramble constants of dimension set 0 (see
/// `scramble_base`).
const SCRAMBLE_SET0: [u32; 4] = [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8];

/// The crate's index shuffle: the bit-reversed `index` Owen-scrambled by
/// `seed`, which makes each seed's sequence a different, statistically
/// independent Sobol sequence.
#[inline(always)]
fn shuffled_rev(index: u32, seed: u32) -> u32 {
    owen_scramble_rev(index.reverse_bits(), hash32(seed ^ 0x79c6_8e4a))
}

/// The crate's scramble base of sequence `seed`: lane `k` is scrambled
/// with `hash(scramble_base(seed) ^ SCRAMBLE_SET0[k])`.
#[inline(always)]
fn scramble_base(seed: u32) -> u32 {
    seed.wrapping_mul(0x9c8f_2d3b)
}

/// The crate's bit-reversed, unscrambled Sobol lanes (dimensions 0–3) of
/// sample `index` of the sequence `seed` (its index shuffled by `seed`,
/// then looked up in `sobol_tables`), and the lanes' scramble base.
#[inline(always)]
fn sobol_rev_lanes(index: u32, seed: u32) -> ([u32; 4], u32) {
    let shuffled_rev = shuffled_rev(index, seed);
    let t = sobol_tables();
    let hi = t[0][(shuffled_rev >> 24) as usize];
    let lo = t[1][((shuffled_rev >> 16) & 0xff) as usize];
    (std::array::from_fn(|k| hi[k] ^ lo[k]), scramble_base(seed))
}

/// Dimensions 0–1 of [`sobol_4d`] (so of `sobol_burley::sample_4d(index,
/// 0, seed)`), bit for bit, in scalar code: the crate's lanes are
/// independent, and two scalar lanes cost less than its four SIMD ones
/// (its 32-bit lane multiply is emulated below SSE4.1). `index < 2¹⁶`.
#[inline]
pub fn sobol_2d(index: u32, seed: u32) -> Vec2 {
    let (sobol, s) = sobol_rev_lanes(index, seed);
    let lane = |k: usize| {
        let scramble = hash32(s ^ SCRAMBLE_SET0[k]);
        u32_to_f32_norm(owen_scramble_rev(sobol[k], scramble).reverse_bits())
    };
    Vec2::new(lane(0), lane(1))
}

/// `sobol_burley::sample(index, 0, seed)`, bit for bit, without its Sobol
/// evaluation loop: dimension 0 is van der Corput, whose value is the
/// bit-reversed index, so the crate's bit-reversed Sobol value of the
/// bit-reversed (shuffled) index is that index's top 16 bits (the crate's
/// index range) reversed once more; only the index shuffle and the Owen
/// scramble remain. `index < 2¹⁶`. Tested against the crate.
#[inline]
pub fn sobol_dim0(index: u32, seed: u32) -> f32 {
    let sobol_rev = (shuffled_rev(index, seed) & 0xffff_0000).reverse_bits();
    // The crate's scramble for dimension 0: `ds = 0`, the first constant.
    let scramble = scramble_base(seed) ^ SCRAMBLE_SET0[0];
    u32_to_f32_norm(owen_scramble_rev(sobol_rev, hash32(scramble)).reverse_bits())
}

/// Owen-scrambles a 32-bit fixed-point value (Burley's hash-based
/// scramble) and maps it to [0,1).
#[inline]
pub fn owen_to_unit(x: u32, scramble: u32) -> f32 {
    u32_to_f32_norm(owen_scramble_rev(x.reverse_bits(), scramble).reverse_bits())
}

/// Sobol dimension 0 (van der Corput) of a 64-bit index, as a 32-bit
/// fraction.
#[inline]
pub fn sobol64_dim0(i: u64) -> u32 {
    (i.reverse_bits() >> 32) as u32
}

/// Sobol dimension 1 (primitive polynomial x + 1: direction numbers
/// `v₀ = ½`, `vₖ = vₖ₋₁ ⊕ (vₖ₋₁ >> 1)`, the Pascal matrix mod 2) of a
/// 64-bit index, as a 32-bit fraction.
#[inline]
pub fn sobol64_dim1(mut i: u64) -> u32 {
    let mut v = 1u64 << 63;
    let mut r = 0u64;
    while i != 0 {
        if i & 1 == 1 {
            r ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    (r >> 32) as u32
}

/// Interleaves the bits of `x` (even bits) and `y` (odd bits).
#[inline]
pub fn morton2(x: u32, y: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut v = v as u64;
        v = (v | (v << 16)) & 0x0000_ffff_0000_ffff;
        v = (v | (v << 8)) & 0x00ff_00ff_00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        v = (v | (v << 1)) & 0x5555_5555_5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}

/// The 24 permutations of four base-4 digits.
const PERMUTATIONS_4: [[u8; 4]; 24] = [
    [0, 1, 2, 3],
    [0, 1, 3, 2],
    [0, 2, 1, 3],
    [0, 2, 3, 1],
    [0, 3, 2, 1],
    [0, 3, 1, 2],
    [1, 0, 2, 3],
    [1, 0, 3, 2],
    [1, 2, 0, 3],
    [1, 2, 3, 0],
    [1, 3, 2, 0],
    [1, 3, 0, 2],
    [2, 1, 0, 3],
    [2, 1, 3, 0],
    [2, 0, 1, 3],
    [2, 0, 3, 1],
    [2, 3, 0, 1],
    [2, 3, 1, 0],
    [3, 1, 2, 0],
    [3, 1, 0, 2],
    [3, 2, 1, 0],
    [3, 2, 0, 1],
    [3, 0, 2, 1],
    [3, 0, 1, 2],
];

/// The global Sobol index of sample `index` of the pixel with Morton code
/// `morton` (Ahmed & Wonka 2020, pbrt-v4 `ZSobolSampler::GetSampleIndex`):
/// the index `morton·2^log2_spp + index` written in base 4, each digit
/// permuted by one of the 24 permutations chosen by a hash of the digits
/// above it and of the dimension (`dim_hash`). With an odd `log2_spp` the
/// lowest binary digit is flipped by a hash instead. A pixel's samples stay
/// one aligned block of `2^log2_spp` indices (a (0,m,2)-net in dims 0–1),
/// and neighbouring pixels get well-spread, decorrelated blocks.
pub fn zsobol_index(morton: u64, index: u32, log2_spp: u32, dim_hash: u64) -> u64 {
    let m = (morton << log2_spp) | index as u64;
    let odd = log2_spp & 1;
    let digits = ZSOBOL_PIXEL_DIGITS + log2_spp.div_ceil(2);
    let mut out = 0u64;
    // Above the highest non-zero digit every digit and its `higher` are 0:
    // one hash serves all those levels (same result, fewer hashes).
    let zero_digit = PERMUTATIONS_4[((mix64(dim_hash) >> 24) % 24) as usize][0] as u64;
    for i in (odd..digits).rev() {
        let shift = 2 * i - odd;
        if m >> shift == 0 {
            out |= zero_digit << shift;
            continue;
        }
        let digit = (m >> shift) & 3;
        let higher = m >> (shift + 2);
        let p = (mix64(higher ^ dim_hash) >> 24) % 24;
        out |= (PERMUTATIONS_4[p as usize][digit as usize] as u64) << shift;
    }
    if odd == 1 {
        out |= (m & 1) ^ (mix64((m >> 1) ^ dim_hash) & 1);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sobol_4d`, `sobol_2d` and `sobol_dim0` against the crate, bit for
    /// bit, over every index with four seeds each.
    #[test]
    fn sobol_4d_2d_and_dim0_are_sobol_burleys() {
        let mut seed = 0x9e37_79b9u32;
        for index in 0..SOBOL_BLOCK {
            seed = hash32(seed ^ index);
            for s in [0, 1, seed, u32::MAX] {
                assert_eq!(
                    sobol_dim0(index, s).to_bits(),
                    sobol_burley::sample(index, 0, s).to_bits(),
                    "dim 0: index {index}, seed {s}"
                );
                let want = sobol_burley::sample_4d(index, 0, s).map(f32::to_bits);
                assert_eq!(
                    sobol_4d(index, s).map(f32::to_bits),
                    want,
                    "index {index}, seed {s}"
                );
                let p = sobol_2d(index, s);
                assert_eq!(
                    [p.x.to_bits(), p.y.to_bits()],
                    [want[0], want[1]],
                    "2D: index {index}, seed {s}"
                );
            }
        }
    }

    #[test]
    fn own_sobol_matches_sobol_burley_unscrambled() {
        use sobol_burley::parts::sobol_rev;
        for i in 0..4096u32 {
            assert_eq!(
                sobol64_dim0(i as u64),
                sobol_rev(i.reverse_bits(), 0).reverse_bits()
            );
            assert_eq!(
                sobol64_dim1(i as u64),
                sobol_rev(i.reverse_bits(), 1).reverse_bits()
            );
        }
    }

    #[test]
    fn zsobol_index_is_a_bijection_within_the_image() {
        // 4x4 pixels, 8 spp: the 128 (pixel, sample) pairs get distinct
        // indices, and each pixel's 8 indices form one aligned block.
        let mut all = Vec::new();
        for y in 0..4 {
            for x in 0..4 {
                let idx: Vec<u64> = (0..8)
                    .map(|i| zsobol_index(morton2(x, y), i, 3, 99))
                    .collect();
                let base = idx[0] >> 3;
                assert!(idx.iter().all(|&v| v >> 3 == base));
                all.extend(idx);
            }
        }
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), 128);
    }

    #[test]
    fn permutation_table_is_complete() {
        let mut t: Vec<[u8; 4]> = PERMUTATIONS_4.to_vec();
        for p in &t {
            let mut q = *p;
            q.sort_unstable();
            assert_eq!(q, [0, 1, 2, 3]);
        }
        t.sort_unstable();
        t.dedup();
        assert_eq!(t.len(), 24);
    }

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton2(0b11, 0), 0b0101);
        assert_eq!(morton2(0, 0b11), 0b1010);
        assert_eq!(morton2(0xffff, 0xffff), 0xffff_ffff);
    }
}
