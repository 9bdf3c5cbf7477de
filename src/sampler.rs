//! Sample generators. Every value is a pure function of
//! `(pixel, sample index, dimension, seed)`, so renders do not depend on
//! thread count or tile order.
//!
//! Dimension layout of one camera sample (a [`SampleStream`]):
//! dimensions 0–1 the position inside the pixel ([`SampleStream::pixel_2d`]),
//! 2–3 the point on the lens ([`SampleStream::lens_2d`]), 4 onwards the
//! integrator's choices ([`SampleStream::get_1d`], [`SampleStream::get_2d`]).

use glam::Vec2;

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
}

impl SamplerKind {
    /// Scene-file / CLI name.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Stratified => "stratified",
            SamplerKind::Uniform => "uniform",
        }
    }

    /// Parses a scene-file / CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "independent" => SamplerKind::Independent,
            "stratified" => SamplerKind::Stratified,
            "uniform" => SamplerKind::Uniform,
            _ => return None,
        })
    }

    /// All names, for error messages.
    pub const NAMES: &'static [&'static str] = &["independent", "stratified", "uniform"];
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
}

impl Sampler {
    pub fn new(kind: SamplerKind, spp: u32, seed: u64) -> Self {
        Self {
            kind,
            spp: spp.max(1),
            seed,
            grid: grid_dims(spp),
        }
    }

    /// The stratification grid (columns, rows).
    pub fn grid(&self) -> (u32, u32) {
        self.grid
    }

    /// The sample stream of sample `index` (0-based, `< spp`) of pixel
    /// `(px, py)`.
    #[inline]
    pub fn start(&self, px: u32, py: u32, index: u32) -> SampleStream<'_> {
        let pixel_hash = mix64(self.seed ^ mix64(((py as u64) << 32) | px as u64));
        SampleStream {
            sampler: self,
            pixel_hash,
            index,
            dim: 0,
        }
    }
}

/// The sequence of sample values for one camera sample.
pub struct SampleStream<'a> {
    sampler: &'a Sampler,
    pixel_hash: u64,
    index: u32,
    dim: u32,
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
        self.grid_2d()
    }

    /// Point on the unit square to be warped onto the aperture, [0,1)².
    #[inline]
    pub fn lens_2d(&mut self) -> Vec2 {
        self.dim = DIM_LENS;
        self.grid_2d()
    }

    /// The next integrator dimension, [0,1).
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        if self.dim < DIM_INTEGRATOR {
            self.dim = DIM_INTEGRATOR;
        }
        let v = self.random(self.dim, self.index);
        self.dim += 1;
        v
    }

    /// The next two integrator dimensions, [0,1)².
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        let x = self.get_1d();
        let y = self.get_1d();
        Vec2::new(x, y)
    }

    /// A uniform value for (pixel, `index`, `dim`) from the hash.
    #[inline]
    fn random(&self, dim: u32, index: u32) -> f32 {
        let h = mix64(self.pixel_hash ^ mix64(((dim as u64) << 32) | index as u64));
        to_unit(h)
    }

    /// A 2D sample at the current dimension pair, stratified per kind.
    fn grid_2d(&mut self) -> Vec2 {
        let d = self.dim;
        self.dim += 2;
        let s = self.sampler;
        match s.kind {
            SamplerKind::Independent => {
                Vec2::new(self.random(d, self.index), self.random(d + 1, self.index))
            }
            SamplerKind::Stratified | SamplerKind::Uniform => {
                let (cols, rows) = s.grid;
                let n = cols * rows;
                // A different permutation of the strata per pixel and per
                // dimension pair decorrelates pixel and lens.
                let cell = permute(
                    self.index % n,
                    n,
                    (self.pixel_hash ^ mix64(d as u64)) as u32,
                );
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
        }
    }
}

/// The largest f32 below 1.
pub const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

/// A 64-bit finalizer (splitmix64 / Stafford variant 13): a bijective,
/// well-avalanched mix.
#[inline]
pub fn mix64(mut x: u64) -> u64 {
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
    fn deterministic_and_pixel_dependent() {
        let s = Sampler::new(SamplerKind::Independent, 4, 1);
        let a = s.start(3, 4, 2).get_2d();
        assert_eq!(a, s.start(3, 4, 2).get_2d());
        assert_ne!(a, s.start(4, 4, 2).get_2d());
        let other_seed = Sampler::new(SamplerKind::Independent, 4, 2);
        assert_ne!(a, other_seed.start(3, 4, 2).get_2d());
    }
}
