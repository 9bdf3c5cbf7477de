use dofray::render::{self, Adaptive, relative_mse};
use dofray::sampler::SamplerKind;
use dofray::scene_build::{Overrides, load_scene_file};
use glam::Vec3;
use std::path::Path;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sampler = SamplerKind::from_name(&args[1]).unwrap();
    let min: u32 = args[2].parse().unwrap();
    let max: u32 = args[3].parse().unwrap();
    let uspp: u32 = args[4].parse().unwrap();
    let ov = Overrides {
        width: Some(160),
        height: Some(120),
        aovs: Some(vec![]),
        ..Default::default()
    };
    let l = load_scene_file(Path::new("scenes/adaptive_defocus.toml"), &ov).unwrap();
    let refp = Path::new("/tmp/adref.bin");
    let reference: Vec<Vec3> = if refp.exists() {
        let b = std::fs::read(refp).unwrap();
        b.chunks(12)
            .map(|c| {
                Vec3::new(
                    f32::from_le_bytes(c[0..4].try_into().unwrap()),
                    f32::from_le_bytes(c[4..8].try_into().unwrap()),
                    f32::from_le_bytes(c[8..12].try_into().unwrap()),
                )
            })
            .collect()
    } else {
        let mut s = l.settings.clone();
        s.adaptive = None;
        s.spp = 4096;
        s.sampler = SamplerKind::Independent;
        s.seed = 99;
        let r = render::render(&l.scene, &s, None).unwrap().pixels;
        let b: Vec<u8> = r
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(|f| f.to_le_bytes())
            .collect();
        std::fs::write(refp, b).unwrap();
        r
    };
    let mut u = l.settings.clone();
    u.adaptive = None;
    u.spp = uspp;
    u.sampler = sampler;
    u.seed = 1;
    let ur = render::render(&l.scene, &u, None).unwrap();
    let eu = relative_mse(&ur.pixels, &reference);
    let (mut lo, mut hi) = (1e-3f32.ln(), 2.0f32.ln());
    let mut best = None;
    for _ in 0..12 {
        let mid = 0.5 * (lo + hi);
        let mut s = u.clone();
        s.adaptive = Some(Adaptive {
            min_spp: min,
            max_spp: max,
            threshold: mid.exp(),
            confidence: 0.95,
        });
        s.spp = max;
        let r = render::render(&l.scene, &s, None).unwrap();
        if r.mean_spp() <= uspp as f64 {
            hi = mid;
            best = Some(r);
        } else {
            lo = mid;
        }
    }
    let a = best.unwrap();
    let ea = relative_mse(&a.pixels, &reference);
    let side = |img: &[Vec3], left: bool| {
        let f = |v: &[Vec3]| -> Vec<Vec3> {
            v.iter()
                .enumerate()
                .filter(|(i, _)| ((i % 160) < 80) == left)
                .map(|(_, c)| *c)
                .collect()
        };
        relative_mse(&f(img), &f(&reference))
    };
    println!(
        "uniform L {:.5} R {:.5}; adaptive L {:.5} R {:.5}",
        side(&ur.pixels, true),
        side(&ur.pixels, false),
        side(&a.pixels, true),
        side(&a.pixels, false)
    );
    let mut hist = std::collections::BTreeMap::new();
    for &n in &a.spp {
        *hist.entry(n).or_insert(0) += 1;
    }
    println!("{hist:?}");
    // uniform at same sampler but with the adaptive-sized sampler
    println!(
        "{} min {min} max {max}: uniform {uspp} relMSE {eu:.5}; adaptive thr {:.4} mean {:.2} relMSE {ea:.5}; ratio {:.3}",
        args[1],
        hi.exp(),
        a.mean_spp(),
        ea / eu
    );
}
