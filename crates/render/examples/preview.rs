//! Renders a procedural shape to a PNG: `cargo run --release -p cubist-render --example preview
//! -- [cube|pebble|torus|octahedron|big] [VIEW] [OUT.png]`.

use std::io::BufWriter;

use cubist_mesh::shapes;
use cubist_render::{RenderParams, View, render};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let shape = args.next().unwrap_or_else(|| "pebble".into());
    let view: View = args.next().as_deref().unwrap_or("iso").parse()?;
    let out = args.next().unwrap_or_else(|| format!("/tmp/{shape}-{view}.png"));
    let mesh = match shape.as_str() {
        "cube" => shapes::cube(2),
        "torus" => shapes::torus(48, 24, 2.0, 0.6),
        "octahedron" => shapes::octahedron(),
        // 1,310,720 faces: the size of a full-resolution scan, for timing.
        "big" => shapes::pebble(8),
        _ => shapes::pebble(4),
    };
    let start = std::time::Instant::now();
    let image = render(&mesh, &RenderParams { view, ..Default::default() })?;
    let elapsed = start.elapsed();
    image.write_png(BufWriter::new(std::fs::File::create(&out)?))?;
    println!(
        "{out}: {} faces, {view} view, rendered in {:.1} ms",
        mesh.n_faces(),
        elapsed.as_secs_f64() * 1e3
    );
    Ok(())
}
