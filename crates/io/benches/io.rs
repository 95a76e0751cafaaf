//! Reading and writing speed on the million-face benchmark mesh, beside a plain `fs::read`.
//!
//! Run with `cargo bench -p cubist-io` (release profile). Set `CUBIST_BENCH_MESH` to use another
//! PLY file and `CUBIST_BENCH_REPEATS` to change the number of repetitions (default 7). Reports
//! the minimum and median wall time of each step and each read's ratio to the plain read of the
//! same file, measured in the same run. Skips with a note when the mesh is absent.
#![allow(missing_docs)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cubist_io::{PlyEncoding, StlEncoding, WriteOptions, read_mesh, write_mesh};

/// CPU time of this thread in nanoseconds (Linux: `/proc/thread-self/schedstat`), so that the
/// numbers stay meaningful on a machine shared with other builds, where wall time mostly
/// measures waiting for a core.
fn cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// Minimum and median wall time, and minimum CPU time (zero where unavailable).
struct Timing {
    min: Duration,
    median: Duration,
    cpu_min: Duration,
}

fn time<T>(repeats: usize, mut f: impl FnMut() -> T) -> Timing {
    let mut wall = Vec::with_capacity(repeats);
    let mut cpu = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let cpu_start = cpu_ns();
        let start = Instant::now();
        std::hint::black_box(f());
        wall.push(start.elapsed());
        if let (Some(a), Some(b)) = (cpu_start, cpu_ns()) {
            cpu.push(Duration::from_nanos(b.saturating_sub(a)));
        }
    }
    wall.sort();
    cpu.sort();
    Timing { min: wall[0], median: wall[wall.len() / 2], cpu_min: cpu.first().copied().unwrap_or_default() }
}

fn report(label: &str, t: &Timing, baseline: Option<&Timing>) {
    let ratio = baseline.map_or(String::new(), |b| {
        let cpu = if b.cpu_min.is_zero() {
            String::new()
        } else {
            format!(", cpu {:.1}x", t.cpu_min.as_secs_f64() / b.cpu_min.as_secs_f64())
        };
        format!("  (wall {:.1}x{cpu} the plain read)", t.min.as_secs_f64() / b.min.as_secs_f64())
    });
    println!(
        "{label:<40} min {:>7.1} ms  median {:>7.1} ms  cpu min {:>7.1} ms{ratio}",
        t.min.as_secs_f64() * 1e3,
        t.median.as_secs_f64() * 1e3,
        t.cpu_min.as_secs_f64() * 1e3,
    );
}

fn main() {
    let mesh_path: PathBuf = std::env::var_os("CUBIST_BENCH_MESH").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/meshes/igea-loop-1m.ply"),
        PathBuf::from,
    );
    if !mesh_path.exists() {
        println!("skipping: benchmark mesh {} not found", mesh_path.display());
        return;
    }
    let repeats: usize = std::env::var("CUBIST_BENCH_REPEATS").ok().and_then(|s| s.parse().ok()).unwrap_or(7);
    let dir = tempfile::tempdir().expect("temporary directory");
    let mesh = read_mesh(&mesh_path).expect("benchmark mesh reads");
    println!(
        "{}: {} vertices, {} faces, {} repeats",
        mesh_path.display(),
        mesh.n_vertices(),
        mesh.n_faces(),
        repeats
    );

    let plain = time(repeats, || std::fs::read(&mesh_path).expect("read").len());
    report("plain fs::read (ply)", &plain, None);
    report("read_mesh (binary ply)", &time(repeats, || read_mesh(&mesh_path).expect("read")), Some(&plain));
    let name = mesh_path.display().to_string();
    report(
        "fs::read + ply-rs-bw typed records",
        &time(repeats, || {
            let bytes = std::fs::read(&mesh_path).expect("read");
            cubist_io::ply::read_ply_reference(&bytes, &name).expect("read")
        }),
        Some(&plain),
    );

    let outputs = [
        ("write binary ply", "out.ply", WriteOptions::default()),
        (
            "write ascii ply",
            "out-ascii.ply",
            WriteOptions { ply_encoding: PlyEncoding::Ascii, ..WriteOptions::default() },
        ),
        ("write obj", "out.obj", WriteOptions::default()),
        ("write binary stl", "out.stl", WriteOptions::default()),
        (
            "write ascii stl",
            "out-ascii.stl",
            WriteOptions { stl_encoding: StlEncoding::Ascii, ..WriteOptions::default() },
        ),
    ];
    for (label, file, opts) in outputs {
        let path = dir.path().join(file);
        report(label, &time(repeats, || write_mesh(&path, &mesh, &opts).expect("write")), None);
    }
    for file in ["out-ascii.ply", "out.obj", "out.stl", "out-ascii.stl"] {
        let path = dir.path().join(file);
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let plain = time(repeats, || std::fs::read(&path).expect("read").len());
        report(&format!("plain fs::read ({file}, {} MB)", size / 1_000_000), &plain, None);
        report(
            &format!("read_mesh ({file})"),
            &time(repeats, || read_mesh(&path).expect("read")),
            Some(&plain),
        );
    }
}
