//! `cubist info MESH [--json]`: counts, bounding box, topology and defects of a mesh file.
//!
//! The JSON form is a stable interface (schema `cubist-info/1`, documented in the README):
//! fields are only ever added, never renamed or removed, within a schema version. The counts are
//! those of the file as stored, before any cleaning.

use std::path::PathBuf;

use anyhow::Context as _;
use cubist_mesh::{Topology, geometry::Aabb};
use serde::Serialize;

use crate::progress::Context;

/// Arguments of `cubist info`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh file (OBJ, PLY or STL).
    pub mesh: PathBuf,
    /// Print a JSON object (schema `cubist-info/1`) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The `--json` document.
#[derive(Debug, Serialize)]
struct Info {
    schema: &'static str,
    file: String,
    vertices: usize,
    faces: usize,
    edges: usize,
    bounding_box: Option<BoundingBox>,
    components: usize,
    boundary_loops: usize,
    boundary_edges: usize,
    non_manifold_edges: usize,
    non_manifold_vertices: usize,
    unreferenced_vertices: usize,
    degenerate_faces: usize,
    duplicate_faces: usize,
    /// Total genus, when every component is an oriented manifold.
    genus: Option<i64>,
    per_component: Vec<cubist_mesh::topology::ComponentTopology>,
    /// Open edges that exact welding would close (null when no two vertices share a position).
    seams: Option<cubist_mesh::Seams>,
}

#[derive(Debug, Serialize)]
struct BoundingBox {
    min: [f64; 3],
    max: [f64; 3],
    diagonal: f64,
}

/// Runs `cubist info`.
pub fn run(args: Args, _ctx: &Context) -> anyhow::Result<()> {
    let mesh = cubist_io::read_mesh(&args.mesh)?;
    let topo = Topology::new(&mesh);
    let bb = Aabb::of(mesh.positions());
    let genus = topo.components.iter().map(|c| c.genus).sum::<Option<i64>>();
    let info = Info {
        schema: "cubist-info/1",
        file: args.mesh.display().to_string(),
        vertices: topo.vertices,
        faces: topo.faces,
        edges: topo.edges,
        bounding_box: bb.map(|b| BoundingBox { min: b.min, max: b.max, diagonal: b.diagonal() }),
        components: topo.components.len(),
        boundary_loops: topo.boundary_loops,
        boundary_edges: topo.boundary_edges,
        non_manifold_edges: topo.non_manifold_edges,
        non_manifold_vertices: topo.non_manifold_vertices,
        unreferenced_vertices: topo.unreferenced_vertices,
        degenerate_faces: topo.degenerate_faces,
        duplicate_faces: topo.duplicate_faces,
        genus,
        per_component: topo.components,
        seams: cubist_mesh::Seams::find(&mesh),
    };
    if args.json {
        let text = serde_json::to_string_pretty(&info).context("serialising the report")?;
        println!("{text}");
        return Ok(());
    }
    print_table(&info);
    Ok(())
}

fn print_table(i: &Info) {
    println!("{}", i.file);
    println!("  vertices               {}", i.vertices);
    println!("  faces                  {}", i.faces);
    println!("  edges                  {}", i.edges);
    if let Some(b) = &i.bounding_box {
        println!("  bounding box min       {:?}", b.min);
        println!("  bounding box max       {:?}", b.max);
        println!("  diagonal               {}", b.diagonal);
    }
    println!("  components             {}", i.components);
    println!("  boundary loops         {} ({} edges)", i.boundary_loops, i.boundary_edges);
    println!("  non-manifold edges     {}", i.non_manifold_edges);
    println!("  non-manifold vertices  {}", i.non_manifold_vertices);
    println!("  unreferenced vertices  {}", i.unreferenced_vertices);
    println!("  degenerate faces       {}", i.degenerate_faces);
    println!("  duplicate faces        {}", i.duplicate_faces);
    match i.genus {
        Some(g) => println!("  genus                  {g}"),
        None => println!("  genus                  undefined (non-manifold or inconsistently oriented)"),
    }
    if let Some(s) = i.seams.filter(cubist_mesh::Seams::should_weld) {
        println!("  hint: it {}", s.advice());
    }
    if i.per_component.len() > 1 {
        println!("  per component (V, E, F, boundary loops, Euler characteristic, genus):");
        for (ci, c) in i.per_component.iter().enumerate().take(20) {
            let g = c.genus.map_or("-".to_string(), |g| g.to_string());
            println!(
                "    {ci:>4}: {} {} {} {} {} {g}",
                c.vertices, c.edges, c.faces, c.boundary_loops, c.euler_characteristic
            );
        }
        if i.per_component.len() > 20 {
            println!("    ... {} more", i.per_component.len() - 20);
        }
    }
}
