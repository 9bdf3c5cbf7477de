//! Writes the benchmark mesh `scenes/bench/sphere250k.ply`: a subdivided
//! icosahedron sphere of 20·112² = 250,880 triangles, unit radius
//! (binary little-endian PLY).
//!
//! `cargo run --release --example make_bench_mesh [OUT.ply]`

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/bench/sphere250k.ply".into());
    let mesh = dofray::geometry::mesh::subdivided_sphere(112);
    dofray::geometry::mesh::write_ply_binary(&mesh, std::path::Path::new(&out))
        .expect("write mesh");
    println!(
        "wrote {out}: {} triangles, {} vertices",
        mesh.indices.len(),
        mesh.positions.len()
    );
}
