use dofray::scene_build::*;
use std::path::Path;
use glam::*;
fn main() {
    let text = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();
    let l = load_scene_str(&text, Path::new("x"), Path::new("."), &Overrides::default()).unwrap();
    let s = &l.scene;
    println!("lights {}: pmfs {:?}", s.lights.len(), (0..s.lights.len()).map(|i| s.light_select.pmf(i)).collect::<Vec<_>>());
    for shape in 0..s.shapes.len() as u32 { println!("shape {shape} area {}", s.primitives.shape_area(shape)); }
    // sample the lamp shape
    let lamp = 2;
    for i in 0..5 { let u = Vec2::new(i as f32 / 5.0 + 0.1, 0.3); let ss = s.primitives.sample_shape(lamp, u); println!("{:?}", ss); }
    // shadow test from floor point
    let p = Vec3::new(0.0, 0.0, 1.0);
    let mut occl = 0;
    for i in 0..100 { let u = Vec2::new((i%10) as f32/10.0+0.05, (i/10) as f32/10.0+0.05); let ss = s.primitives.sample_shape(lamp, u);
      let (r, t) = dofray::geometry::spawn_ray_to(p, Vec3::Y, ss.p); if s.primitives.occluded(&r, t) { occl += 1; if occl < 3 { println!("occluded: {:?} t {t} hit {:?}", r, s.primitives.intersect(&r, t)); } } }
    println!("occluded {occl}/100");
}
