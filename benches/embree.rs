//! The ray engine against its limit: dofray's BVH and Embree 3 trace the
//! same rays through the same geometry, one thread and two.
//!
//! ```sh
//! apt-get install libembree-dev        # Embree 3.13 (Debian bookworm)
//! cargo bench --bench embree --features embree
//! ```
//!
//! Optional: the `embree` cargo feature (off by default) pulls in the
//! `embree3` crate, which links the system's `libembree3`; CI does not
//! build this bench. Environment: `DOFRAY_BENCH_REPS` (timed repetitions
//! per engine, set and thread count; default 5), `DOFRAY_BENCH_SPP`
//! (camera rays per pixel; default 4), `DOFRAY_BENCH_SETS` (a comma list
//! of the sets to run, e.g. `incoherent`; default all),
//! `DOFRAY_EMBREE_VERBOSE=1` (Embree's device report: ISA, build settings),
//! `DOFRAY_EMBREE_HUGEPAGES=0` (Embree without transparent huge pages, its
//! Linux default; dofray's memory has them only where the system's
//! `transparent_hugepage/enabled` is `always`), `DOFRAY_EMBREE_ISA=sse2`
//! (or `sse4.2`, `avx`, `avx2`, `avx512`: Embree's kernels for that
//! instruction set; dofray's release build is SSE2), and
//! `DOFRAY_BENCH_PROFILE=dofray` (or `embree`): one pass of that engine
//! alone over each set on the main thread, nothing timed, for
//! `valgrind --tool=callgrind --collect-atstart=no
//! --toggle-collect='*count_hits*' --cache-sim=yes --branch-sim=yes`
//! (instruction, cache-miss and branch-miss counts per ray where the VM
//! has no hardware counters).
//!
//! Geometry: `scenes/bench/bench.toml` as dofray loads it (5 ×
//! `sphere250k.ply` = 1 254 400 triangles and the ground quad); Embree gets
//! the same world-space triangles ([`Primitives::world_triangles`]) as one
//! triangle mesh and the quad as a quad mesh, default scene flags and build
//! quality (medium).
//!
//! Ray sets, generated once and handed to both engines in the same order:
//! - camera: the bench camera (thin lens) at 640×360, `spp` rays per pixel
//!   in raster order, film jitter and lens sample from a fixed seed;
//! - shadow: from each camera ray's hit (dofray's), towards the point light,
//!   as the integrator spawns it (`spawn_ray_to`), where the light is on
//!   the viewer's side of the surface; segment queries (any hit);
//! - incoherent: origins uniform in the box of the meshes' vertices,
//!   directions uniform on the sphere (fixed seed), closest hit.
//!
//! Per set: a cross-check (hit or miss and the hit distance agree within
//! `1e-4·max(1, t)`; shadow: the occlusion answer agrees), then
//! `DOFRAY_BENCH_REPS` timed passes per engine and thread count (1, 2), the
//! engines alternating and their order swapped every repetition; printed:
//! median Mrays per wall second (all threads), per CPU second (per thread:
//! CPU time of the pool's threads, ns resolution), and dofray/Embree in
//! both (the median of the per-repetition ratios, with their range: the
//! two engines of a repetition ran in the same seconds, under the same
//! load). dofray's closest hit fills a whole [`Hit`] (shading
//! normal, uv, tangents); Embree's fills its `RTCHit` (t, u, v, `Ng`, ids).
//!
//! [`Hit`]: dofray::geometry::shapes::Hit

mod common;

use common::{Rng, incoherent_rays, pool, thread_cpu_seconds};
use dofray::geometry::shapes::Primitives;
use dofray::geometry::{Ray, spawn_ray_to};
use dofray::scene::build::{Overrides, load_scene_file};
use dofray::shading::light::Light;
use embree3::{
    BufferUsage, Config, Device, Format, GeometryKind, IntersectContext, Isa, RayHit, Scene,
};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::time::Instant;

/// Relative tolerance of the hit-distance cross-check: distances agree if
/// `|t_dofray − t_embree| ≤ T_TOL·max(1, t_dofray)` (world units).
const T_TOL: f32 = 1e-4;

/// Largest fraction of disagreeing rays per set before the bench fails
/// (edge and grazing hits may legitimately differ between two watertight
/// but different triangle tests; more than this means a broken setup).
const MAX_MISMATCH_FRACTION: f64 = 1e-3;

/// Rays per rayon task.
const CHUNK: usize = 1024;

/// A ray with the end of its segment, world units (∞ for closest-hit sets).
#[derive(Clone, Copy)]
struct Query {
    ray: Ray,
    t_max: f32,
}

/// The ray engines compared.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Engine {
    Dofray,
    Embree,
}

/// What is asked of a set: the closest hit, or whether anything is hit.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Closest,
    Any,
}

/// The bench scene in Embree: the device and the committed scene.
struct EmbreeScene {
    scene: Scene<'static>,
    /// Wall seconds of `rtcCommitScene` (the BVH build).
    build_seconds: f64,
}

/// Embree's scene of the same geometry as `p`: all triangles as one mesh,
/// the quads as one quad mesh. Spheres are not handed over (none in the
/// bench scene; refused if present).
fn embree_scene(p: &Primitives) -> EmbreeScene {
    assert_eq!(
        p.stats().spheres,
        0,
        "the Embree bench hands only triangles and quads to Embree"
    );
    let verbose = std::env::var("DOFRAY_EMBREE_VERBOSE").is_ok_and(|v| v == "1");
    // Embree asks for transparent huge pages (madvise) by default on Linux;
    // dofray's allocations get them only where the system enables them for
    // all memory. `DOFRAY_EMBREE_HUGEPAGES=0` turns them off for Embree.
    let hugepages = std::env::var("DOFRAY_EMBREE_HUGEPAGES").map_or(true, |v| v != "0");
    // `DOFRAY_EMBREE_ISA=sse2` (sse4.2, avx, avx2, avx512): Embree's
    // kernels for that instruction set instead of the best the CPU has.
    let isa = std::env::var("DOFRAY_EMBREE_ISA")
        .ok()
        .map(|v| match v.as_str() {
            "sse2" => Isa::Sse2,
            "sse4.2" => Isa::Sse4_2,
            "avx" => Isa::Avx,
            "avx2" => Isa::Avx2,
            "avx512" => Isa::Avx512,
            other => {
                panic!("DOFRAY_EMBREE_ISA={other}: expected sse2, sse4.2, avx, avx2 or avx512")
            }
        });
    let device = Device::with_config(Config {
        verbose: if verbose { 1 } else { 0 },
        hugepages,
        isa,
        ..Config::default()
    })
    .expect("Embree device");
    let mut scene = device.create_scene().expect("Embree scene");
    let (positions, tris) = p.world_triangles();
    let mut geometries = Vec::new();
    if !tris.is_empty() {
        let mut g = device
            .create_geometry(GeometryKind::TRIANGLE)
            .expect("Embree triangle geometry");
        g.set_new_buffer::<[f32; 3]>(BufferUsage::VERTEX, 0, Format::FLOAT3, 12, positions.len())
            .expect("vertex buffer")
            .iter_mut()
            .zip(positions)
            .for_each(|(dst, src)| *dst = src.to_array());
        g.set_new_buffer::<[u32; 3]>(BufferUsage::INDEX, 0, Format::UINT3, 12, tris.len())
            .expect("index buffer")
            .copy_from_slice(tris);
        geometries.push(g.commit());
    }
    let quads: Vec<[Vec3; 4]> = p.world_quads().collect();
    if !quads.is_empty() {
        let mut g = device
            .create_geometry(GeometryKind::QUAD)
            .expect("Embree quad geometry");
        g.set_new_buffer::<[f32; 3]>(BufferUsage::VERTEX, 0, Format::FLOAT3, 12, 4 * quads.len())
            .expect("vertex buffer")
            .iter_mut()
            .zip(quads.iter().flatten())
            .for_each(|(dst, src)| *dst = src.to_array());
        g.set_new_buffer::<[u32; 4]>(BufferUsage::INDEX, 0, Format::UINT4, 16, quads.len())
            .expect("index buffer")
            .iter_mut()
            .enumerate()
            .for_each(|(i, q)| {
                let b = 4 * i as u32;
                *q = [b, b + 1, b + 2, b + 3];
            });
        geometries.push(g.commit());
    }
    for g in &geometries {
        scene.attach_geometry(g);
    }
    let t = Instant::now();
    scene.commit();
    EmbreeScene {
        scene,
        build_seconds: t.elapsed().as_secs_f64(),
    }
}

/// The Embree ray of a query (segment `[0, t_max]`).
#[inline(always)]
fn embree_ray(q: &Query) -> embree3::Ray {
    embree3::Ray::segment(q.ray.o.to_array(), q.ray.d.to_array(), 0.0, q.t_max)
}

/// Embree's answer for one query: the hit distance (∞ for a miss) for
/// closest hit, 0 (occluded) or ∞ (free) for any hit.
#[inline(always)]
fn embree_trace(s: &Scene, ctx: &mut IntersectContext, q: &Query, kind: Kind) -> f32 {
    match kind {
        Kind::Closest => {
            let mut rh = RayHit::from(embree_ray(q));
            s.intersect(ctx, &mut rh);
            if rh.hit.is_valid() {
                rh.ray.tfar
            } else {
                f32::INFINITY
            }
        }
        Kind::Any => {
            let mut r = embree_ray(q);
            if s.occluded(ctx, &mut r) {
                0.0
            } else {
                f32::INFINITY
            }
        }
    }
}

/// dofray's answer for one query, in the convention of [`embree_trace`].
#[inline(always)]
fn dofray_trace(p: &Primitives, q: &Query, kind: Kind) -> f32 {
    match kind {
        Kind::Closest => p.intersect(&q.ray, q.t_max).map_or(f32::INFINITY, |h| h.t),
        Kind::Any => {
            if p.occluded(&q.ray, q.t_max) {
                0.0
            } else {
                f32::INFINITY
            }
        }
    }
}

/// The Embree context for a set: coherent for camera rays, else incoherent.
fn context(coherent: bool) -> IntersectContext {
    if coherent {
        IntersectContext::coherent()
    } else {
        IntersectContext::incoherent()
    }
}

/// The number of hits among `qs`, traced by `engine` on the calling
/// thread. Not inlined (one call per chunk of the timed runs), so that a
/// profiler can collect inside it alone.
#[inline(never)]
fn count_hits(
    engine: Engine,
    p: &Primitives,
    e: &Scene,
    qs: &[Query],
    kind: Kind,
    coherent: bool,
) -> usize {
    match engine {
        Engine::Dofray => qs
            .iter()
            .filter(|q| dofray_trace(p, q, kind).is_finite())
            .count(),
        Engine::Embree => {
            let mut ctx = context(coherent);
            qs.iter()
                .filter(|q| embree_trace(e, &mut ctx, q, kind).is_finite())
                .count()
        }
    }
}

/// Traces every query with `threads` rayon threads; returns the number of
/// hits (so no call is optimised away), wall seconds and CPU seconds.
fn run(
    engine: Engine,
    p: &Primitives,
    e: &Scene,
    set: &[Query],
    kind: Kind,
    coherent: bool,
    pool: &rayon::ThreadPool,
) -> (usize, f64, f64) {
    let (t0, c0) = (Instant::now(), thread_cpu_seconds());
    let hits = pool.install(|| {
        set.par_chunks(CHUNK)
            .map(|c| count_hits(engine, p, e, c, kind, coherent))
            .sum::<usize>()
    });
    (hits, t0.elapsed().as_secs_f64(), thread_cpu_seconds() - c0)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One thread: both engines' answers for every query, compared.
fn cross_check(name: &str, p: &Primitives, e: &Scene, set: &[Query], kind: Kind, coherent: bool) {
    let mut ctx = context(coherent);
    let (mut hit_miss, mut far, mut hits, mut worst) = (0usize, 0usize, 0usize, 0f32);
    for q in set {
        let a = dofray_trace(p, q, kind);
        let b = embree_trace(e, &mut ctx, q, kind);
        if a.is_finite() != b.is_finite() {
            hit_miss += 1;
        } else if a.is_finite() {
            hits += 1;
            let d = (a - b).abs() / a.max(1.0);
            worst = worst.max(d);
            if d > T_TOL {
                far += 1;
            }
        }
    }
    let bad = (hit_miss + far) as f64 / set.len() as f64;
    println!(
        "  cross-check {name}: {} rays, {hits} hit by both, {hit_miss} hit by one engine only, {far} distances differ by more than {T_TOL:e}·max(1, t) (largest relative difference {worst:.1e}); {:.4} % disagree",
        set.len(),
        100.0 * bad
    );
    assert!(
        bad <= MAX_MISMATCH_FRACTION,
        "{name}: {:.4} % of the rays disagree between dofray and Embree (more than {} %)",
        100.0 * bad,
        100.0 * MAX_MISMATCH_FRACTION
    );
}

/// Times a set: per thread count, `reps` passes per engine, alternating.
fn bench_set(
    name: &str,
    p: &Primitives,
    e: &Scene,
    set: &[Query],
    kind: Kind,
    coherent: bool,
    reps: usize,
) {
    for threads in [1usize, 2] {
        let pool = pool(threads);
        let n = set.len() as f64 / 1e6;
        let mut wall = [Vec::new(), Vec::new()];
        let mut cpu = [Vec::new(), Vec::new()];
        let (mut ratio, mut ratio_cpu) = (Vec::new(), Vec::new());
        // Warm-up: one untimed pass each (page faults, caches, pool start).
        let hd = run(Engine::Dofray, p, e, set, kind, coherent, &pool).0;
        let he = run(Engine::Embree, p, e, set, kind, coherent, &pool).0;
        for rep in 0..reps {
            let order = if rep % 2 == 0 {
                [Engine::Dofray, Engine::Embree]
            } else {
                [Engine::Embree, Engine::Dofray]
            };
            let (mut w, mut c) = ([0.0; 2], [0.0; 2]);
            for engine in order {
                let i = engine as usize;
                let (_, ws, cs) = run(engine, p, e, set, kind, coherent, &pool);
                w[i] = n / ws;
                c[i] = n / cs;
                wall[i].push(w[i]);
                cpu[i].push(c[i]);
            }
            ratio.push(w[0] / w[1]);
            ratio_cpu.push(c[0] / c[1]);
        }
        let range = |v: &[f64]| {
            v.iter()
                .fold((f64::INFINITY, 0f64), |(a, b), &r| (a.min(r), b.max(r)))
        };
        let ((lo, hi), (clo, chi)) = (range(&ratio), range(&ratio_cpu));
        println!(
            "  {name:<10} {threads} thread(s): dofray {:6.3} Mrays/s ({:6.3} per CPU-s), Embree {:6.3} Mrays/s ({:6.3} per CPU-s); dofray/Embree per CPU-s {:.3} ({clo:.3}–{chi:.3}), per wall s {:.3} ({lo:.3}–{hi:.3}); {reps} reps; hits {hd} / {he}",
            median(&mut wall[0]),
            median(&mut cpu[0]),
            median(&mut wall[1]),
            median(&mut cpu[1]),
            median(&mut ratio_cpu),
            median(&mut ratio),
        );
    }
}

/// Camera rays of the bench camera: `spp` per pixel, raster order, film
/// jitter and lens sample from a fixed seed (3).
fn camera_rays(scene: &dofray::scene::Scene, spp: usize) -> Vec<Query> {
    let cam = &scene.camera;
    let mut rng = Rng(3);
    let mut v = Vec::with_capacity(cam.width() as usize * cam.height() as usize * spp);
    for y in 0..cam.height() {
        for x in 0..cam.width() {
            for _ in 0..spp {
                let film = Vec2::new(x as f32 + rng.f(), y as f32 + rng.f());
                let u = Vec2::new(rng.f(), rng.f());
                v.push(Query {
                    ray: cam.generate_ray(film, u),
                    t_max: f32::INFINITY,
                });
            }
        }
    }
    v
}

/// Shadow rays towards the point light `light` (world) from dofray's
/// camera-ray hits, where the light is on the viewer's side of the
/// geometric surface (the integrator traces no other).
fn shadow_rays(p: &Primitives, camera: &[Query], light: Vec3) -> Vec<Query> {
    camera
        .par_iter()
        .filter_map(|q| {
            let h = p.intersect(&q.ray, q.t_max)?;
            let ng = if h.ng.dot(q.ray.d) > 0.0 { -h.ng } else { h.ng };
            if (light - h.p).dot(ng) <= 0.0 {
                return None;
            }
            let (ray, t_max) = spawn_ray_to(h.p, ng, light);
            Some(Query { ray, t_max })
        })
        .collect()
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(default)
}

fn main() {
    let reps = env_usize("DOFRAY_BENCH_REPS", 5);
    let spp = env_usize("DOFRAY_BENCH_SPP", 4);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/bench/bench.toml");
    let loaded = load_scene_file(&path, &Overrides::default()).expect("the bench scene");
    let scene = &loaded.scene;
    let p = &scene.primitives;
    let st = p.stats();
    let e = embree_scene(p);
    println!(
        "== {}: {} triangles, {} quads; BVH build (wall, 2 threads): dofray {:.2} s, Embree {:.2} s",
        path.display(),
        st.triangles,
        st.quads,
        st.build_seconds,
        e.build_seconds
    );
    let light = scene
        .lights
        .iter()
        .find_map(|l| match l {
            Light::Point { position, .. } => Some(*position),
            _ => None,
        })
        .expect("the bench scene's point light");
    let camera = camera_rays(scene, spp);
    let shadow = shadow_rays(p, &camera, light);
    let (positions, _) = p.world_triangles();
    let (lo, hi) = positions
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let incoherent: Vec<Query> = incoherent_rays(lo, hi, 1 << 19)
        .into_iter()
        .map(|ray| Query {
            ray,
            t_max: f32::INFINITY,
        })
        .collect();
    println!(
        "  rays: camera {} ({}×{}, {spp} per pixel), shadow {}, incoherent {} (origins in {lo:.2}–{hi:.2})",
        camera.len(),
        scene.camera.width(),
        scene.camera.height(),
        shadow.len(),
        incoherent.len()
    );
    let sets: [(&str, &[Query], Kind, bool); 3] = [
        ("camera", &camera, Kind::Closest, true),
        ("shadow", &shadow, Kind::Any, false),
        ("incoherent", &incoherent, Kind::Closest, false),
    ];
    // `DOFRAY_BENCH_SETS=camera,incoherent`: only those sets (for profiles).
    let only = std::env::var("DOFRAY_BENCH_SETS").ok();
    let wanted = |name: &str| {
        only.as_ref()
            .is_none_or(|o| o.split(',').any(|w| w == name))
    };
    // `DOFRAY_BENCH_PROFILE=dofray` (or `embree`): one untimed pass of
    // that engine alone on this thread, no cross-check, for instruction
    // and cache profiles (`valgrind --tool=callgrind
    // --toggle-collect=embree::count_hits`).
    if let Ok(engine) = std::env::var("DOFRAY_BENCH_PROFILE") {
        let engine = match engine.as_str() {
            "dofray" => Engine::Dofray,
            "embree" => Engine::Embree,
            other => panic!("DOFRAY_BENCH_PROFILE={other}: expected dofray or embree"),
        };
        for &(name, set, kind, coherent) in sets.iter().filter(|s| wanted(s.0)) {
            let hits = count_hits(engine, p, &e.scene, set, kind, coherent);
            println!("  profile {name}: {} rays, {hits} hits", set.len());
        }
        return;
    }
    for &(name, set, kind, coherent) in sets.iter().filter(|s| wanted(s.0)) {
        cross_check(name, p, &e.scene, set, kind, coherent);
    }
    for &(name, set, kind, coherent) in sets.iter().filter(|s| wanted(s.0)) {
        bench_set(name, p, &e.scene, set, kind, coherent, reps);
    }
}
