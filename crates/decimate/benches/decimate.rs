//! Decimation benchmark: `cargo bench -p cubist-decimate` (peak memory with
//! `/usr/bin/time -v target/release/deps/decimate-*`).
//!
//! Runs the comparison cases single-threaded (the decimator is sequential): igea-loop-1m.ply to
//! 5k and 20k faces, stanford-bunny.obj and rocker-arm.obj to 1% of their faces, each the best
//! of a few runs, and prints wall and CPU time of the `decimate` call alone (history included)
//! with the report. Quality (Hausdorff) and the side-by-side with fast-simplification and
//! pymeshlab are in `scripts/compare_decimation.py`.

use std::path::Path;
use std::time::Instant;

use cubist_decimate::{Params, decimate};

const MESHES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes");

/// User + system CPU seconds of this process (Linux `/proc/self/stat`, 10 ms ticks).
fn cpu_seconds() -> f64 {
    let read = || -> Option<f64> {
        let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
        let rest = &stat[stat.rfind(')')? + 2..];
        let f: Vec<&str> = rest.split_whitespace().collect();
        Some((f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / 100.0)
    };
    read().unwrap_or(f64::NAN)
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument filters the cases by name.
    let filter: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let cases: [(&str, Option<usize>, Option<f64>); 4] = [
        ("igea-loop-1m.ply", Some(5000), None),
        ("igea-loop-1m.ply", Some(20000), None),
        ("stanford-bunny.obj", None, Some(0.01)),
        ("rocker-arm.obj", None, Some(0.01)),
    ];
    for (file, faces, ratio) in cases {
        if !filter.is_empty() && !filter.iter().any(|f| file.contains(f.as_str())) {
            continue;
        }
        let path = Path::new(MESHES).join(file);
        let mesh = match cubist_io::read_mesh(&path) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("skipping {file}: {e}");
                continue;
            }
        };
        let params = Params { target_faces: faces, target_ratio: ratio, ..Params::default() };
        let runs = if mesh.n_faces() > 500_000 { 3 } else { 5 };
        let (mut best_wall, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        let mut report = None;
        for _ in 0..runs {
            let (t, c) = (Instant::now(), cpu_seconds());
            let out = match decimate(&mesh, &params, &mut |_, _| {}) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("{file}: {e}");
                    break;
                }
            };
            best_wall = best_wall.min(t.elapsed().as_secs_f64());
            best_cpu = best_cpu.min(cpu_seconds() - c);
            report = Some(out.report);
        }
        if let Some(r) = report {
            println!(
                "{file:>20} {:>8} -> {:>6} faces  wall {best_wall:7.3} s  cpu {best_cpu:7.2} s  collapses {}  max error {:.3e}  rejected {:?}",
                mesh.n_faces(),
                r.faces,
                r.collapses,
                r.max_error_rel,
                r.rejected
            );
        }
    }
}
