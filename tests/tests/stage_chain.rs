//! `cubist decimate`, `cubist stylize` and `cubist upsample` chained by hand, as the README
//! shows, on the shipped demo mesh.
// End-to-end test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use common::{root, run, stderr};

fn chain(lambda: &str) -> (cubist_mesh::TriMesh, cubist_mesh::TriMesh) {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let demo = root().join("data/creature.ply");
    let o = run(&[
        "decimate",
        demo.to_str().unwrap(),
        &p("coarse.ply"),
        "--faces",
        "800",
        "--history",
        &p("h.bin"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[
        "stylize",
        &p("coarse.ply"),
        &p("cubic.ply"),
        "--lambda",
        lambda,
        "--nonnegative-weights",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[
        "upsample",
        "--history",
        &p("h.bin"),
        "--coarse-deformed",
        &p("cubic.ply"),
        &p("full.ply"),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let full = cubist_io::read_mesh(std::path::Path::new(&p("full.ply"))).unwrap();
    (cubist_io::read_mesh(&demo).unwrap(), full)
}

#[test]
fn the_chain_keeps_the_input_faces_and_lambda_zero_gives_the_input_back() {
    let (input, out) = chain("0");
    assert_eq!(out.faces(), input.faces(), "upsampling restores the input's own faces and order");
    let diag = cubist_mesh::geometry::Aabb::of(input.positions()).unwrap().diagonal();
    let worst = input
        .positions()
        .iter()
        .zip(out.positions())
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(worst <= 1e-6 * diag, "lambda 0 moved a vertex by {worst} (diagonal {diag})");

    let (_, cubic) = chain("0.4");
    assert_eq!(cubic.faces(), input.faces());
    let moved = input.positions().iter().zip(cubic.positions()).filter(|(a, b)| a != b).count();
    assert!(moved > input.n_vertices() / 2, "lambda 0.4 deforms the mesh");
}

#[test]
fn upsample_rejects_a_corrupted_history_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let demo = root().join("data/creature.ply");
    assert!(
        run(&[
            "decimate",
            demo.to_str().unwrap(),
            &p("c.ply"),
            "--faces",
            "800",
            "--history",
            &p("h.bin"),
            "-q"
        ])
        .status
        .success()
    );
    let mut bytes = std::fs::read(p("h.bin")).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    std::fs::write(p("h.bin"), &bytes).unwrap();
    let o = run(&["upsample", "--history", &p("h.bin"), "--coarse-deformed", &p("c.ply"), &p("out.ply")]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("checksum"), "{}", stderr(&o));
    assert!(!std::path::Path::new(&p("out.ply")).exists());
}

/// `cubist stylize --decimated` stylizes with the pipeline's stylize stage's defaults
/// (Anderson acceleration, non-negative weights), and gives the same positions as the
/// pipeline's stage would for the same coarse mesh.
#[test]
fn stylize_decimated_uses_the_pipelines_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let demo = root().join("data/creature.ply");
    let o = run(&["decimate", demo.to_str().unwrap(), &p("coarse.ply"), "--faces", "800"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = |flags: &[&str], name: &str| {
        let mut args = vec!["stylize", "-q", "--report"];
        let (r, out) = (p(&format!("{name}.json")), p(&format!("{name}.ply")));
        args.extend([r.as_str(), "--lambda", "0.2"]);
        args.extend(flags);
        let coarse = p("coarse.ply");
        args.extend([coarse.as_str(), out.as_str()]);
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let json: serde_json::Value = serde_json::from_slice(&std::fs::read(r).unwrap()).unwrap();
        (json, cubist_io::read_mesh(std::path::Path::new(&out)).unwrap())
    };
    let (plain, _) = report(&[], "plain");
    let (decimated, mesh) = report(&["--decimated"], "decimated");
    let steps = |j: &serde_json::Value| j.to_string().contains("\"accelerated_steps\":0");
    assert!(steps(&plain), "{plain}");
    assert!(!steps(&decimated), "{decimated}");
    let params = cubist_stylize::Params { lambda: 0.2, ..cubist_stylize::Params::for_decimated() };
    let coarse = cubist_io::read_mesh(std::path::Path::new(&p("coarse.ply"))).unwrap();
    let direct = cubist_stylize::stylize(&coarse, &params).unwrap();
    assert_eq!(mesh.positions(), &direct.positions[..]);
}
