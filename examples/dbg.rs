use dofray::scene_build::*;
use std::path::Path;
fn main() {
    let text = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();
    let l = load_scene_str(&text, Path::new("x"), Path::new("."), &Overrides::default()).unwrap();
    let img = dofray::render::render(&l.scene, &l.settings, None).unwrap();
    let w = img.width as usize;
    let mut maxv = 0.0f32; let mut cnt = 0;
    for (i,p) in img.pixels.iter().enumerate() { if p.x > 0.0 { cnt += 1; } if p.x > maxv { maxv = p.x; println!("max at {} {} = {}", i % w, i / w, p.x);} }
    println!("nonzero {cnt}, coc {}", l.scene.camera.coc_pixels(10.0));
}
