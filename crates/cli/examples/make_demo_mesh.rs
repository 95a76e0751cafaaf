//! Writes `data/creature.ply`, the demo mesh the README's main job runs on: the procedural
//! [`cubist_mesh::shapes::creature`] at 5 subdivisions (10,242 vertices, 20,480 faces).
//!
//! `cargo run -p cubist --example make_demo_mesh [OUT]`. The test
//! `tests/tests/demo_mesh.rs` checks that the shipped file is exactly this mesh.

fn main() -> anyhow::Result<()> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "data/creature.ply".to_string());
    let mesh = cubist_mesh::shapes::creature(5);
    cubist_io::write_mesh(std::path::Path::new(&out), &mesh, &cubist_io::WriteOptions::default())?;
    println!("wrote {out}: {} vertices, {} faces", mesh.n_vertices(), mesh.n_faces());
    Ok(())
}
