//! Sample generators. Every value is a pure function of
//! `(pixel, sample index, dimension, seed)`, so renders do not depend on
//! thread count or tile order.
//!
//! Dimension layout of one camera sample (a [`SampleStream`]):
//! dimensions 0–1 the position inside the pixel ([`SampleStream::pixel_2d`]),
//! 2–3 the point on the lens ([`SampleStream::lens_2d`]), 4 onwards the
//! integrator's choices ([`SampleStream::get_1d`], [`SampleStream::get_2d`]).
//!
//! # The samplers
//!
//! | name | pixel + lens (dims 0–3) | integrator dims (4+) | best at |
//! | --- | --- | --- | --- |
//! | `independent` | hashed uniform random numbers | same | any spp |
//! | `stratified` | jittered `cols×rows` grid ([`grid_dims`]) over the pixel and, with another per-pixel permutation of the cells, over the lens | jittered 1D strata / 2D grid, permuted per dimension | spp with a square or 2:1 grid: 4, 8, 9, 16, 32, 64… |
//! | `uniform` | cell centres of the same grid, no jitter (biased; the classic banding, for teaching) | cell centres, permuted per dimension | as `stratified` |
//! | `sobol` | one 4D Owen-scrambled Sobol point (Burley 2020, `sobol_burley`): dims 0–1 pixel, 2–3 lens, a per-pixel seed | padded: each 1D / 2D request is Sobol dims 0 / 0–1 with its own per-pixel, per-dimension seed | powers of 2 |
//! | `zsobol` | Owen-scrambled Sobol indexed along a Morton (Z) curve over the pixels with per-digit random permutations (Ahmed & Wonka 2020, as pbrt-v4's `ZSobolSampler`): one sequence for the whole image, so error is spread as blue noise across pixels | same, each 1D / 2D request its own index permutation and scramble | powers of 2 |
//!
//! Sample counts outside a sampler's favourite ones still work and stay
//! unbiased (except `uniform`); [`SamplerKind::advice`] says why they
//! waste some of the pattern's quality, for the command line to warn.
//!
//! Limits: `sobol_burley` supports 2¹⁶ indices per sequence; `sobol` starts
//! a new, independently seeded sequence every 65 536 samples of a pixel
//! (each block is a full (0,2)-net; the pixel's estimate stays unbiased).
//! `zsobol` uses its own 64-bit-index Sobol generator for dimensions 0–1
//! and supports images up to 2¹⁶ pixels a side and 2²⁰ samples per pixel.
//! The generators themselves are in [`super::sobol`].

use super::sobol::{
    morton2, owen_to_unit, sobol_2d, sobol_4d, sobol_dim0, sobol_index_seed, sobol64_dim0,
    sobol64_dim1, zsobol_index,
};
use glam::Vec2;
use sobol_burley::parts::hash as hash32;

/// Which sample pattern to use (`[render] sampler`, `--sampler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// Independent uniform random numbers (hashed per dimension).
    Independent,
    /// Jittered k×l strata over the pixel and, independently permuted,
    /// over the lens.
    Stratified,
    /// Cell centres of the k×l grid, no jitter: shows the banding of
    /// uniform sampling (for teaching).
    Uniform,
    /// Owen-scrambled Sobol: pixel and lens as one 4D point, per-pixel
    /// seed.
    Sobol,
    /// Z-order (Morton) shuffled Owen-scrambled Sobol over the whole image:
    /// blue-noise error distribution across pixels.
    ZSobol,
}

impl SamplerKind {
    /// Scene-file / CLI name.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Stratified => "stratified",
            SamplerKind::Uniform => "uniform",
            SamplerKind::Sobol => "sobol",
            SamplerKind::ZSobol => "zsobol",
        }
    }

    /// Parses a scene-file / CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "independent" => SamplerKind::Independent,
            "stratified" => SamplerKind::Stratified,
            "uniform" => SamplerKind::Uniform,
            "sobol" => SamplerKind::Sobol,
            "zsobol" => SamplerKind::ZSobol,
            _ => return None,
        })
    }

    /// All names, for error messages.
    pub const NAMES: &'static [&'static str] =
        &["independent", "stratified", "uniform", "sobol", "zsobol"];

    /// A warning when `spp` is not a sample count this sampler is good at
    /// (not a power of 2 for `sobol` / `zsobol`; a strata grid more than 2:1
    /// for `stratified` / `uniform`), `None` when it is. Rendering still
    /// works: print this once, never fail on it.
    pub fn advice(self, spp: u32) -> Option<String> {
        let spp = spp.max(1);
        let pow2_below = 1u32 << (31 - spp.leading_zeros());
        match self {
            SamplerKind::Independent => None,
            SamplerKind::Sobol | SamplerKind::ZSobol => {
                if !spp.is_power_of_two() {
                    Some(format!(
                        "sampler '{}' is best at a power of 2 samples per pixel; {spp} spp breaks its (0,2)-net stratification (use {} or {})",
                        self.name(),
                        pow2_below,
                        pow2_below * 2
                    ))
                } else if self == SamplerKind::Sobol && spp > SOBOL_BLOCK {
                    Some(format!(
                        "sampler 'sobol' restarts its sequence every {SOBOL_BLOCK} samples; {spp} spp is {} independently scrambled blocks",
                        spp / SOBOL_BLOCK
                    ))
                } else {
                    None
                }
            }
            SamplerKind::Stratified | SamplerKind::Uniform => {
                let (cols, rows) = grid_dims(spp);
                if cols > 2 * rows {
                    let better: Vec<String> = (spp.saturating_sub(4).max(1)..=spp + 4)
                        .filter(|&n| {
                            let (c, r) = grid_dims(n);
                            c <= 2 * r && n != spp
                        })
                        .map(|n| n.to_string())
                        .collect();
                    Some(format!(
                        "sampler '{}' at {spp} spp uses a {cols}x{rows} grid of strata (elongated cells stratify poorly); prefer a count with a square or 2:1 grid such as {}",
                        self.name(),
                        better.join(", ")
                    ))
                } else {
                    None
                }
            }
        }
    }
}

/// The factorization `spp = cols · rows` with `cols ≥ rows` and the two as
/// close as possible (the "as square as n allows" grid): 16 → 4×4, 8 → 4×2,
/// 12 → 4×3, 7 → 7×1 (a prime gives a single row of strata).
pub fn grid_dims(n: u32) -> (u32, u32) {
    let n = n.max(1);
    let mut rows = (n as f64).sqrt() as u32;
    while rows > 1 && !n.is_multiple_of(rows) {
        rows -= 1;
    }
    (n / rows.max(1), rows.max(1))
}

/// Length of one `sobol_burley` sequence (its index limit, 2¹⁶).
pub const SOBOL_BLOCK: u32 = 1 << 16;

/// A sampler configuration shared by all threads.
#[derive(Clone, Debug)]
pub struct Sampler {
    pub kind: SamplerKind,
    /// Samples per pixel.
    pub spp: u32,
    /// User seed.
    pub seed: u64,
    /// Stratification grid (columns, rows), `cols·rows = spp`.
    grid: (u32, u32),
    /// `stratified` / `uniform` under adaptive sampling: the rounds, each
    /// `(first index, count, grid)`, each stratified on its own (see
    /// [`Sampler::with_rounds`]); empty = one stratification of `spp`.
    rounds: Vec<(u32, u32, (u32, u32))>,
    /// `zsobol`: log₂ of spp rounded up to a power of 2.
    log2_spp: u32,
}

impl Sampler {
    pub fn new(kind: SamplerKind, spp: u32, seed: u64) -> Self {
        let spp = spp.max(1);
        Self {
            kind,
            spp,
            seed,
            grid: grid_dims(spp),
            rounds: Vec::new(),
            log2_spp: spp.next_power_of_two().trailing_zeros(),
        }
    }

    /// For adaptive sampling: the sample counts a pixel can stop at,
    /// ascending (`targets`, the last = `spp`). `stratified` and `uniform`
    /// then stratify each round, the samples `targets[j-1] .. targets[j]`,
    /// on its own grid ([`grid_dims`] of its count; the first round keeps
    /// the cell permutation of a plain render), so a pixel that stops
    /// after any round has whole strata: one stratification of all `spp`
    /// samples would leave a pixel that stops at `spp / 8` with an eighth
    /// of the cells, which is no better than independent samples
    /// (`uniform`, whose points are cell centres, merges the first two
    /// rounds, which have the same count, so that it never repeats a
    /// point). The other samplers are sequences already and ignore this.
    pub fn with_rounds(mut self, targets: &[u32]) -> Self {
        // `uniform` uses cell centres: two rounds of the same count would
        // repeat the same points, so its first two rounds share one grid.
        let targets = if self.kind == SamplerKind::Uniform && targets.len() > 1 {
            &targets[1..]
        } else {
            targets
        };
        let mut start = 0;
        self.rounds = targets
            .iter()
            .filter_map(|&t| {
                let t = t.min(self.spp);
                (t > start).then(|| {
                    let r = (start, t - start, grid_dims(t - start));
                    start = t;
                    r
                })
            })
            .collect();
        if self.rounds.len() <= 1 {
            self.rounds.clear();
        }
        self
    }

    /// The stratification sample `index` belongs to: (index within it,
    /// its count, its grid, a salt for its cell permutations: 0 for the
    /// first).
    #[inline]
    fn stratum_set(&self, index: u32) -> (u32, u32, (u32, u32), u64) {
        if self.rounds.is_empty() {
            return (index % self.spp, self.spp, self.grid, 0);
        }
        let j = self
            .rounds
            .partition_point(|&(start, _, _)| start <= index)
            .saturating_sub(1);
        let (start, count, grid) = self.rounds[j];
        let salt = if start == 0 { 0 } else { mix64(start as u64) };
        ((index - start) % count, count, grid, salt)
    }

    /// The stratification grid (columns, rows).
    pub fn grid(&self) -> (u32, u32) {
        self.grid
    }

    /// [`SamplerKind::advice`] for this sampler's spp.
    pub fn advice(&self) -> Option<String> {
        self.kind.advice(self.spp)
    }

    /// The sample stream of sample `index` (0-based, `< spp`) of pixel
    /// `(px, py)`.
    #[inline]
    pub fn start(&self, px: u32, py: u32, index: u32) -> SampleStream<'_> {
        let pixel_hash = mix64(self.seed ^ mix64(((py as u64) << 32) | px as u64));
        let morton = if self.kind == SamplerKind::ZSobol {
            morton2(px, py)
        } else {
            0
        };
        SampleStream {
            sampler: self,
            pixel_hash,
            morton,
            index,
            dim: 0,
            sobol_camera: None,
        }
    }
}

/// The sequence of sample values for one camera sample.
pub struct SampleStream<'a> {
    sampler: &'a Sampler,
    pixel_hash: u64,
    /// `zsobol`: the Morton code of the pixel.
    morton: u64,
    index: u32,
    dim: u32,
    /// `sobol`: the 4D point of dims 0–3 (pixel, lens), computed on the
    /// first camera request and kept for the other (one SIMD evaluation
    /// instead of two).
    sobol_camera: Option<[f32; 4]>,
}

/// Dimension index of the pixel offset.
pub const DIM_PIXEL: u32 = 0;
/// Dimension index of the lens point.
pub const DIM_LENS: u32 = 2;
/// First dimension handed to the integrator.
pub const DIM_INTEGRATOR: u32 = 4;

impl SampleStream<'_> {
    /// Offset inside the pixel, [0,1)².
    #[inline]
    pub fn pixel_2d(&mut self) -> Vec2 {
        self.dim = DIM_PIXEL;
        self.camera_2d()
    }

    /// Point on the unit square to be warped onto the aperture, [0,1)².
    #[inline]
    pub fn lens_2d(&mut self) -> Vec2 {
        self.dim = DIM_LENS;
        self.camera_2d()
    }

    /// The next integrator dimension, [0,1).
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        if self.dim < DIM_INTEGRATOR {
            self.dim = DIM_INTEGRATOR;
        }
        let d = self.dim;
        self.dim += 1;
        let s = self.sampler;
        match s.kind {
            SamplerKind::Independent => self.random(d, self.index),
            SamplerKind::Stratified | SamplerKind::Uniform => {
                let (local, n, _, salt) = s.stratum_set(self.index);
                let cell = permute(local, n, (self.dim_hash(d) ^ salt) as u32);
                let j = if s.kind == SamplerKind::Uniform {
                    0.5
                } else {
                    self.random(d, self.index)
                };
                ((cell as f32 + j) / n as f32).min(ONE_MINUS_EPS)
            }
            SamplerKind::Sobol => {
                let (i, seed) = sobol_index_seed(self.index, self.dim_hash(d) as u32);
                sobol_dim0(i, seed)
            }
            SamplerKind::ZSobol => {
                let i = self.zsobol_index(d);
                owen_to_unit(sobol64_dim0(i), self.zsobol_scramble(d))
            }
        }
    }

    /// The next two integrator dimensions, [0,1)², stratified as a pair.
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        if self.dim < DIM_INTEGRATOR {
            self.dim = DIM_INTEGRATOR;
        }
        let d = self.dim;
        self.dim += 2;
        match self.sampler.kind {
            SamplerKind::Independent => {
                Vec2::new(self.random(d, self.index), self.random(d + 1, self.index))
            }
            SamplerKind::Stratified | SamplerKind::Uniform => self.grid_2d(d),
            SamplerKind::Sobol => {
                // Dims 0–1 of the pair's own sequence.
                let (i, seed) = sobol_index_seed(self.index, self.dim_hash(d) as u32);
                sobol_2d(i, seed)
            }
            SamplerKind::ZSobol => self.zsobol_2d(d),
        }
    }

    /// A uniform value for (pixel, `index`, `dim`) from the hash.
    #[inline]
    fn random(&self, dim: u32, index: u32) -> f32 {
        let h = mix64(self.pixel_hash ^ mix64(((dim as u64) << 32) | index as u64));
        to_unit(h)
    }

    /// A hash of (pixel, seed, dimension):
    /// `mix64(pixel_hash ^ mix64(dim ^ DIM_KEY))`, the inner hash from
    /// [`DIM_SALTS`] for the first dimensions.
    #[inline]
    fn dim_hash(&self, dim: u32) -> u64 {
        let salt = match DIM_SALTS.get(dim as usize) {
            Some(&s) => s,
            None => mix64(dim as u64 ^ DIM_KEY),
        };
        mix64(self.pixel_hash ^ salt)
    }

    /// The pixel or lens pair (dims 0–1 or 2–3).
    #[inline]
    fn camera_2d(&mut self) -> Vec2 {
        let d = self.dim;
        self.dim += 2;
        match self.sampler.kind {
            SamplerKind::Independent => {
                Vec2::new(self.random(d, self.index), self.random(d + 1, self.index))
            }
            SamplerKind::Stratified | SamplerKind::Uniform => self.grid_2d(d),
            SamplerKind::Sobol => {
                // Dims 0–3 are one 4D point; the per-pixel seed decorrelates
                // pixels.
                let p = *self.sobol_camera.get_or_insert_with(|| {
                    let seed = (self.pixel_hash ^ (self.pixel_hash >> 32)) as u32;
                    let (i, seed) = sobol_index_seed(self.index, seed);
                    sobol_4d(i, seed)
                });
                if d == DIM_PIXEL {
                    Vec2::new(p[0], p[1])
                } else {
                    Vec2::new(p[2], p[3])
                }
            }
            SamplerKind::ZSobol => self.zsobol_2d(d),
        }
    }

    /// One sample of the jittered (or centred) `cols×rows` grid; the cells
    /// are permuted per pixel and per dimension pair, which decorrelates
    /// the pixel, the lens and the integrator's pairs.
    fn grid_2d(&self, d: u32) -> Vec2 {
        let s = self.sampler;
        let (local, n, (cols, rows), salt) = s.stratum_set(self.index);
        // The seed must be hashed *after* combining pixel and dimension:
        // `(pixel_hash ^ c_d) as u32` gives the pixel and lens pairs seeds
        // that differ by a constant xor, which correlates the pixel and lens
        // cells (through `permute`'s final offset) and biases the estimate.
        let cell = permute(local, n, (self.dim_hash(d) ^ salt) as u32);
        let (cx, cy) = (cell % cols, cell / cols);
        let (jx, jy) = if s.kind == SamplerKind::Uniform {
            (0.5, 0.5)
        } else {
            (self.random(d, self.index), self.random(d + 1, self.index))
        };
        Vec2::new(
            ((cx as f32 + jx) / cols as f32).min(ONE_MINUS_EPS),
            ((cy as f32 + jy) / rows as f32).min(ONE_MINUS_EPS),
        )
    }

    /// `zsobol`: the Sobol index of this sample for dimension `d`.
    #[inline]
    fn zsobol_index(&self, d: u32) -> u64 {
        zsobol_index(
            self.morton,
            self.index,
            self.sampler.log2_spp,
            mix64(self.sampler.seed ^ mix64(d as u64 ^ 0x9e37_79b9_7f4a_7c15)),
        )
    }

    /// `zsobol`: the Owen scramble of dimension `d` (one per image).
    #[inline]
    fn zsobol_scramble(&self, d: u32) -> u32 {
        let h = mix64(self.sampler.seed ^ mix64(d as u64 ^ 0x2545_f491_4f6c_dd1d));
        hash32((h ^ (h >> 32)) as u32)
    }

    /// `zsobol`: a 2D point (Sobol dims 0–1) for dimension pair `d, d+1`.
    #[inline]
    fn zsobol_2d(&self, d: u32) -> Vec2 {
        let i = self.zsobol_index(d);
        Vec2::new(
            owen_to_unit(sobol64_dim0(i), self.zsobol_scramble(d)),
            owen_to_unit(sobol64_dim1(i), self.zsobol_scramble(d + 1)),
        )
    }
}

/// The largest f32 below 1.
pub const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

/// The key of the per-dimension hash (`SampleStream::dim_hash`).
const DIM_KEY: u64 = 0x5bd1_e995_0000_0000;

/// `mix64(dim ^ DIM_KEY)` for the first 128 dimensions (camera, lens
/// light sampling and 17 bounces of the integrator's 7 each), computed at
/// compile time: one hash less per sample value.
static DIM_SALTS: [u64; 128] = {
    let mut t = [0u64; 128];
    let mut d = 0;
    while d < t.len() {
        t[d] = mix64(d as u64 ^ DIM_KEY);
        d += 1;
    }
    t
};

/// A 64-bit finalizer (splitmix64 / Stafford variant 13): a bijective,
/// well-avalanched mix.
#[inline]
pub const fn mix64(mut x: u64) -> u64 {
    x ^= x >> 30;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^= x >> 31;
    x
}

/// Top 24 bits of a hash as a float in [0,1).
#[inline]
pub fn to_unit(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// A random permutation of `0..n` indexed by `i`, chosen by `seed`
/// (Kensler 2013, "Correlated multi-jittered sampling", cycle-walking hash).
pub fn permute(mut i: u32, n: u32, seed: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= seed;
        i = i.wrapping_mul(0xe170_893d);
        i ^= seed >> 16;
        i ^= (i & w) >> 4;
        i ^= seed >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= seed >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | seed >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    (i.wrapping_add(seed)) % n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_as_square_as_possible() {
        assert_eq!(grid_dims(16), (4, 4));
        assert_eq!(grid_dims(8), (4, 2));
        assert_eq!(grid_dims(12), (4, 3));
        assert_eq!(grid_dims(7), (7, 1));
        assert_eq!(grid_dims(1), (1, 1));
    }

    #[test]
    fn permute_is_a_permutation() {
        for n in [1u32, 2, 5, 16, 17, 100] {
            for seed in [0u32, 1, 0xdead_beef] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let p = permute(i, n, seed);
                    assert!(p < n);
                    assert!(!seen[p as usize]);
                    seen[p as usize] = true;
                }
            }
        }
    }

    #[test]
    fn stratified_puts_one_sample_per_cell_in_pixel_and_lens() {
        let s = Sampler::new(SamplerKind::Stratified, 12, 7);
        let (cols, rows) = s.grid();
        for (px, py) in [(0, 0), (13, 5)] {
            let mut pix = vec![0; 12];
            let mut lens = vec![0; 12];
            for i in 0..12 {
                let mut st = s.start(px, py, i);
                let p = st.pixel_2d();
                let l = st.lens_2d();
                for (v, count) in [(p, &mut pix), (l, &mut lens)] {
                    assert!((0.0..1.0).contains(&v.x) && (0.0..1.0).contains(&v.y));
                    let c =
                        (v.x * cols as f32) as usize + (v.y * rows as f32) as usize * cols as usize;
                    count[c] += 1;
                }
            }
            assert!(pix.iter().all(|&c| c == 1), "{pix:?}");
            assert!(lens.iter().all(|&c| c == 1), "{lens:?}");
        }
    }

    #[test]
    fn stratified_rounds_are_each_stratified() {
        // Adaptive rounds 16, 32, 64, 100: samples 0..16, 16..32, 32..64 and
        // 64..100 each put one sample in every cell of their own grid, for
        // the pixel, the lens and an integrator pair and 1D value.
        let targets = [16u32, 32, 64, 100];
        let s = Sampler::new(SamplerKind::Stratified, 100, 3).with_rounds(&targets);
        let plain = Sampler::new(SamplerKind::Stratified, 16, 3);
        let mut start = 0;
        for &end in &targets {
            let n = end - start;
            let (cols, rows) = grid_dims(n);
            let mut counts = vec![vec![0u32; n as usize]; 4];
            for i in start..end {
                let mut st = s.start(5, 9, i);
                let pts = [st.pixel_2d(), st.lens_2d(), st.get_2d()];
                for (k, v) in pts.iter().enumerate() {
                    let c =
                        (v.x * cols as f32) as usize + (v.y * rows as f32) as usize * cols as usize;
                    counts[k][c] += 1;
                }
                counts[3][(st.get_1d() * n as f32) as usize] += 1;
                if end == 16 {
                    // The first round is exactly a plain 16-sample render.
                    let mut p = plain.start(5, 9, i);
                    assert_eq!(pts[0], p.pixel_2d());
                    assert_eq!(pts[1], p.lens_2d());
                }
            }
            for c in &counts {
                assert!(c.iter().all(|&k| k == 1), "round {start}..{end}: {c:?}");
            }
            start = end;
        }
    }

    #[test]
    fn deterministic_and_pixel_dependent() {
        let s = Sampler::new(SamplerKind::Independent, 4, 1);
        let a = s.start(3, 4, 2).get_2d();
        assert_eq!(a, s.start(3, 4, 2).get_2d());
        assert_ne!(a, s.start(4, 4, 2).get_2d());
        let other_seed = Sampler::new(SamplerKind::Independent, 4, 2);
        assert_ne!(a, other_seed.start(3, 4, 2).get_2d());
    }

    const ALL: [SamplerKind; 5] = [
        SamplerKind::Independent,
        SamplerKind::Stratified,
        SamplerKind::Uniform,
        SamplerKind::Sobol,
        SamplerKind::ZSobol,
    ];

    /// The first `dims` values (pixel, lens, then 1D integrator values) of
    /// sample `i` of pixel `(x, y)`.
    fn values(s: &Sampler, x: u32, y: u32, i: u32) -> Vec<f32> {
        let mut st = s.start(x, y, i);
        let p = st.pixel_2d();
        let l = st.lens_2d();
        let a = st.get_1d();
        let b = st.get_2d();
        let c = st.get_1d();
        let d = st.get_2d();
        vec![p.x, p.y, l.x, l.y, a, b.x, b.y, c, d.x, d.y]
    }

    #[test]
    fn names_round_trip() {
        for k in ALL {
            assert_eq!(SamplerKind::from_name(k.name()), Some(k));
            assert!(SamplerKind::NAMES.contains(&k.name()));
        }
        assert_eq!(SamplerKind::NAMES.len(), ALL.len());
        assert_eq!(SamplerKind::from_name("halton"), None);
    }

    #[test]
    fn every_sampler_is_in_unit_interval_deterministic_and_pixel_dependent() {
        for k in ALL {
            for spp in [1u32, 12, 16] {
                let s = Sampler::new(k, spp, 3);
                let mut seqs = Vec::new();
                for (x, y) in [(0u32, 0u32), (1, 0), (0, 1), (57, 31)] {
                    let mut seq = Vec::new();
                    for i in 0..spp {
                        let v = values(&s, x, y, i);
                        assert!(v.iter().all(|&u| (0.0..1.0).contains(&u)), "{k:?} {v:?}");
                        assert_eq!(v, values(&s, x, y, i), "{k:?} not deterministic");
                        seq.extend(v);
                    }
                    seqs.push(seq);
                }
                // Cell centres of a 1-sample grid are the same everywhere.
                if k == SamplerKind::Uniform && spp == 1 {
                    continue;
                }
                for a in 0..seqs.len() {
                    for b in a + 1..seqs.len() {
                        assert_ne!(
                            seqs[a], seqs[b],
                            "{k:?} spp {spp}: pixels {a} and {b} agree"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn seed_changes_every_sampler() {
        for k in ALL {
            let a = Sampler::new(k, 16, 1);
            let b = Sampler::new(k, 16, 2);
            let va: Vec<f32> = (0..16).flat_map(|i| values(&a, 5, 7, i)).collect();
            let vb: Vec<f32> = (0..16).flat_map(|i| values(&b, 5, 7, i)).collect();
            assert_ne!(va, vb, "{k:?}");
        }
    }

    #[test]
    fn uniform_uses_cell_centres_one_per_cell() {
        let s = Sampler::new(SamplerKind::Uniform, 8, 0);
        let (cols, rows) = s.grid();
        let mut seen = [false; 8];
        for i in 0..8 {
            let l = s.start(2, 3, i).lens_2d();
            let (fx, fy) = (l.x * cols as f32, l.y * rows as f32);
            assert!((fx.fract() - 0.5).abs() < 1e-6 && (fy.fract() - 0.5).abs() < 1e-6);
            let c = fx as usize + fy as usize * cols as usize;
            assert!(!seen[c]);
            seen[c] = true;
        }
    }

    #[test]
    fn stratified_integrator_dimensions_are_stratified_too() {
        let s = Sampler::new(SamplerKind::Stratified, 16, 9);
        let mut cells1 = [0; 16];
        let mut cells2 = [0; 16];
        for i in 0..16 {
            let mut st = s.start(4, 4, i);
            let a = st.get_1d();
            let b = st.get_2d();
            cells1[(a * 16.0) as usize] += 1;
            cells2[(b.x * 4.0) as usize + 4 * (b.y * 4.0) as usize] += 1;
        }
        assert!(cells1.iter().all(|&c| c == 1) && cells2.iter().all(|&c| c == 1));
    }

    /// True if the points form a (0,m,2)-net in base 2: every elementary
    /// interval of area 2⁻ᵐ holds exactly one point.
    fn is_02_net(points: &[(f32, f32)]) -> bool {
        let n = points.len();
        assert!(n.is_power_of_two());
        let m = n.trailing_zeros();
        (0..=m).all(|a| {
            let (nx, ny) = (1usize << a, 1usize << (m - a));
            let mut count = vec![0u8; n];
            for &(x, y) in points {
                count[(x * nx as f32) as usize + nx * (y * ny as f32) as usize] += 1;
            }
            count.iter().all(|&c| c == 1)
        })
    }

    #[test]
    fn sobol_pixel_dimensions_are_a_02_sequence() {
        // 256 samples: every aligned block of 2^m consecutive samples is a
        // (0,m,2)-net, for every m.
        let s = Sampler::new(SamplerKind::Sobol, 256, 11);
        for (x, y) in [(0, 0), (3, 9), (1000, 700)] {
            let p: Vec<(f32, f32)> = (0..256)
                .map(|i| {
                    let v = s.start(x, y, i).pixel_2d();
                    (v.x, v.y)
                })
                .collect();
            for m in 0..=8 {
                for block in p.chunks(1 << m) {
                    assert!(is_02_net(block), "pixel ({x},{y}) block of {}", 1 << m);
                }
            }
        }
    }

    #[test]
    fn sobol_padded_integrator_pairs_are_02_nets() {
        let s = Sampler::new(SamplerKind::Sobol, 64, 2);
        let p: Vec<(f32, f32)> = (0..64)
            .map(|i| {
                let mut st = s.start(8, 1, i);
                st.get_1d();
                let v = st.get_2d();
                (v.x, v.y)
            })
            .collect();
        assert!(is_02_net(&p));
    }

    #[test]
    fn zsobol_pixel_and_lens_samples_of_a_pixel_are_02_nets() {
        for m in 0..=8u32 {
            let s = Sampler::new(SamplerKind::ZSobol, 1 << m, 5);
            for (x, y) in [(0, 0), (1, 0), (17, 33)] {
                let mut pix = Vec::new();
                let mut lens = Vec::new();
                for i in 0..1 << m {
                    let mut st = s.start(x, y, i);
                    let p = st.pixel_2d();
                    let l = st.lens_2d();
                    pix.push((p.x, p.y));
                    lens.push((l.x, l.y));
                }
                assert!(
                    is_02_net(&pix) && is_02_net(&lens),
                    "spp {} pixel ({x},{y})",
                    1 << m
                );
            }
        }
    }

    #[test]
    fn sobol_beyond_the_crate_limit_stays_valid() {
        let s = Sampler::new(SamplerKind::Sobol, 1 << 17, 0);
        let a = values(&s, 1, 2, 70_000);
        assert!(a.iter().all(|&u| (0.0..1.0).contains(&u)));
        assert_eq!(a, values(&s, 1, 2, 70_000));
        assert_ne!(a, values(&s, 1, 2, 70_000 - SOBOL_BLOCK));
    }

    #[test]
    fn advice_warns_only_off_the_sweet_spot() {
        assert!(SamplerKind::Sobol.advice(12).is_some());
        assert!(SamplerKind::ZSobol.advice(12).is_some());
        assert!(SamplerKind::Sobol.advice(16).is_none());
        assert!(SamplerKind::Sobol.advice(1 << 17).is_some());
        assert!(SamplerKind::Stratified.advice(7).is_some());
        assert!(SamplerKind::Uniform.advice(13).is_some());
        for n in [1, 2, 4, 8, 9, 12, 16, 32, 64] {
            assert!(SamplerKind::Stratified.advice(n).is_none(), "{n}");
        }
        assert!(SamplerKind::Independent.advice(7).is_none());
    }

    /// `sobol`'s 2D requests take dims 0–1 of `sample_4d`: bit for bit the
    /// values of two `sample` calls (what the sampler computed before),
    /// and the pixel and lens pairs of a stream are one 4D point however
    /// the stream caches it.
    #[test]
    fn sobol_4d_equals_scalar_and_stream_is_one_point() {
        for seed in [0u32, 1, 0xdead_beef, 12345] {
            for i in [0u32, 1, 2, 7, 100, 4095, 65535] {
                let p = sobol_burley::sample_4d(i, 0, seed);
                for (k, v) in p.iter().enumerate() {
                    assert_eq!(
                        v.to_bits(),
                        sobol_burley::sample(i, k as u32, seed).to_bits()
                    );
                }
            }
        }
        let s = Sampler::new(SamplerKind::Sobol, 16, 3);
        for i in 0..16 {
            let mut a = s.start(5, 7, i);
            let (pixel, lens) = (a.pixel_2d(), a.lens_2d());
            let seed = (a.pixel_hash ^ (a.pixel_hash >> 32)) as u32;
            let p = sobol_burley::sample_4d(i, 0, seed);
            assert_eq!([pixel.x, pixel.y, lens.x, lens.y], p);
            // The lens alone (no pixel request first) is the same pair.
            assert_eq!(s.start(5, 7, i).lens_2d(), lens);
        }
    }
}
