//! BVH benchmark: build time, memory and ray throughput on procedural
//! geodesic spheres (`mesh::subdivided_sphere`).
//!
//! `cargo bench --bench bvh` (plain `std::time::Instant`, no harness).
//! Reports, for a 1 003 520-triangle sphere and for the 5 × 250 880 =
//! 1 254 400-triangle scene: build time with 1 and 2 rayon threads, bytes
//! per triangle, SAH cost of the binary and the 4-wide tree, and rays/s
//! (closest hit and any hit) for primary-like (camera raster order) and
//! incoherent (random origin and direction) rays with 1 and 2 threads. Then the shipped benchmark scene
//! `scenes/bench/bench.toml` end to end (load + BVH build, render in one
//! pass, without the image write) with 1 and 2 threads at 16 and 64 spp:
//! CPU seconds, wall seconds and rays/s (see `docs/benchmarks.md`).

mod common;

use common::{cpu_seconds, incoherent_rays, pool, primary_rays};
use dofray::geometry::mesh::{Mesh, subdivided_sphere};
use dofray::geometry::shapes::{Primitives, PrimitivesBuilder};
use dofray::geometry::{Ray, Transform};
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

fn build(parts: &[(Mesh, Transform)], threads: usize) -> Primitives {
    pool(threads).install(|| {
        let mut b = PrimitivesBuilder::new();
        for (i, (m, t)) in parts.iter().enumerate() {
            b.add_mesh(m, t, i as u32);
        }
        b.build()
    })
}

/// Million rays per wall second and per CPU second; also the hit fraction.
fn trace(p: &Primitives, rays: &[Ray], threads: usize, any: bool) -> (f64, f64, f64) {
    let pool = pool(threads);
    let run = || {
        pool.install(|| {
            rays.par_chunks(1024)
                .map(|c| {
                    c.iter()
                        .filter(|r| {
                            if any {
                                p.occluded(r, f32::INFINITY)
                            } else {
                                p.intersect(r, f32::INFINITY).is_some()
                            }
                        })
                        .count()
                })
                .sum::<usize>()
        })
    };
    run(); // warm-up
    let t = Instant::now();
    let c = cpu_seconds();
    let mut hits = 0;
    let reps = 2;
    for _ in 0..reps {
        hits = run();
    }
    let s = t.elapsed().as_secs_f64() / reps as f64;
    let cs = (cpu_seconds() - c) / reps as f64;
    let n = rays.len() as f64;
    (n / s / 1e6, n / cs / 1e6, hits as f64 / n)
}

fn report(name: &str, parts: &[(Mesh, Transform)], eye: Vec3, target: Vec3, lo: Vec3, hi: Vec3) {
    println!("== {name}");
    let mut prims = None;
    for threads in [1, 2] {
        let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            drop(prims.take());
            let c = cpu_seconds();
            let p = build(parts, threads);
            best_cpu = best_cpu.min(cpu_seconds() - c);
            best = best.min(p.stats().build_seconds);
            prims = Some(p);
        }
        println!(
            "  build ({threads} thread(s)), best of 3: {best:.3} s wall (BVH only); {best_cpu:.2} CPU-s (add_mesh + BVH)"
        );
    }
    let p = prims.unwrap();
    let st = p.stats();
    println!(
        "  triangles {}  bvh nodes {} (4-wide)  depth {}  SAH cost {:.2} (binary {:.2})  bytes {:.1} MiB = {:.1} B/triangle ({:.1} read by traversal)",
        st.triangles,
        st.bvh_nodes,
        p.bvh().depth(),
        st.sah_wide,
        st.sah_binary,
        st.bytes as f64 / (1 << 20) as f64,
        st.bytes as f64 / st.triangles as f64,
        st.trace_bytes as f64 / st.triangles as f64
    );
    let primary = primary_rays(eye, target, 40.0, 512);
    let incoherent = incoherent_rays(lo, hi, 1 << 18);
    for (kind, rays) in [("primary", &primary), ("incoherent", &incoherent)] {
        for threads in [1, 2] {
            let (c, ccpu, hc) = trace(&p, rays, threads, false);
            let (a, acpu, _) = trace(&p, rays, threads, true);
            println!(
                "  {kind:<10} {threads} thread(s): closest {c:5.2} Mrays/s ({ccpu:5.2} per CPU-s), any-hit {a:5.2} Mrays/s ({acpu:5.2} per CPU-s), hit fraction {hc:.2}"
            );
        }
    }
}

/// The shipped benchmark scene, load + build and render, CPU and wall time.
fn bench_scene() {
    use dofray::scene::build::{Overrides, load_scene_file};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/bench/bench.toml");
    println!(
        "== {} (end to end, without the image write)",
        path.display()
    );
    for (threads, spp) in [(1i64, 16i64), (2, 16), (1, 64), (2, 64)] {
        let ov = Overrides {
            threads: Some(threads),
            spp: Some(spp),
            ..Default::default()
        };
        let (c0, t0) = (cpu_seconds(), Instant::now());
        let loaded = match pool(threads as usize).install(|| load_scene_file(&path, &ov)) {
            Ok(l) => l,
            Err(e) => {
                println!("  cannot load: {e}");
                return;
            }
        };
        let (c1, t1) = (cpu_seconds(), Instant::now());
        let r = dofray::render::render(&loaded.scene, &loaded.settings, None).unwrap();
        let c2 = cpu_seconds();
        let st = loaded.scene.primitives.stats();
        println!(
            "  {threads} thread(s), {spp} spp: load + BVH {:.2} CPU-s ({:.2} s wall, BVH {:.2} s wall, {:.1} B/triangle); render {:.2} CPU-s ({:.2} s wall), {} rays, {:.2} Mrays/s, {:.2} Mrays per CPU-s; total {:.2} CPU-s, {:.2} s wall",
            c1 - c0,
            (t1 - t0).as_secs_f64(),
            st.build_seconds,
            st.bytes as f64 / st.triangles.max(1) as f64,
            c2 - c1,
            t1.elapsed().as_secs_f64(),
            r.stats.rays,
            r.stats.rays as f64 / r.stats.seconds / 1e6,
            r.stats.rays as f64 / (c2 - c1) / 1e6,
            c2 - c0,
            t0.elapsed().as_secs_f64()
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--scene-only") {
        bench_scene();
        return;
    }
    let t = Instant::now();
    let big = subdivided_sphere(224);
    println!(
        "generated sphere f=224: {} triangles in {:.2} s",
        big.indices.len(),
        t.elapsed().as_secs_f64()
    );
    report(
        "1M-triangle sphere",
        &[(big, Transform::IDENTITY)],
        Vec3::new(0.3, 0.4, 3.0),
        Vec3::ZERO,
        Vec3::splat(-1.5),
        Vec3::splat(1.5),
    );
    let small = subdivided_sphere(112);
    let parts: Vec<(Mesh, Transform)> = (0..5)
        .map(|i| {
            let t = Transform::from_srt(
                Vec3::splat(1.0),
                Vec3::new(10.0 * i as f32, 20.0 * i as f32, 0.0),
                Vec3::new(2.2 * (i as f32 - 2.0), 0.3 * i as f32, -0.5 * i as f32),
            )
            .unwrap();
            (small.clone(), t)
        })
        .collect();
    report(
        "5 x 250k-triangle spheres",
        &parts,
        Vec3::new(0.0, 1.0, 8.0),
        Vec3::ZERO,
        Vec3::new(-6.0, -2.0, -4.0),
        Vec3::new(6.0, 3.0, 2.0),
    );
    bench_scene();
}
