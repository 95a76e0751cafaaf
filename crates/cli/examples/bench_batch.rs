//! Throughput of `cubist batch` against `cubist run` on each scan in turn, the cost of a batch
//! whose outputs are all up to date, and the calibration of the per-scan memory estimate.
//!
//! ```text
//! cargo build --release -p cubist --example bench_batch --bin cubist
//! target/release/examples/bench_batch [--rounds N] [--dir DIR] [--calibrate]
//! ```
//!
//! The collection: 16 scans of 20k to 270k faces (the shared meshes of that size when
//! `../shared/meshes` is there, procedural ones for the rest). Each round runs, alternating
//! which goes first, `cubist run` on every scan one after another and `cubist batch --jobs 2`
//! over all of them, each from an empty cache; the figures are the min and median over rounds
//! of the wall time, and their ratio. Then a 100-scan collection of small meshes is batched
//! once and rerun up to date, `--rounds` times. `--calibrate` instead runs `/usr/bin/time -v
//! cubist run` on meshes of 5k to 1M faces and fits peak RSS = a + b * faces.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const SHARED: [&str; 4] = ["rocker-arm.obj", "bumpy.obj", "stanford-bunny.obj", "igea.ply"];

fn cubist_bin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().join("cubist")
}

fn shared(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/meshes").join(name);
    p.exists().then_some(p)
}

/// 16 scans of 20k-270k faces under `dir/scans`.
fn collection(dir: &Path) -> Vec<PathBuf> {
    let scans = dir.join("scans");
    std::fs::create_dir_all(&scans).unwrap();
    let mut out = Vec::new();
    for name in SHARED {
        if let Some(p) = shared(name) {
            let to = scans.join(name);
            std::fs::copy(&p, &to).unwrap();
            out.push(to);
        }
    }
    let mut k = 0;
    while out.len() < 16 {
        // Tori of 2 * a * b faces, from 20k to 270k, with a : b as the radii (1 : 0.3) so
        // that the faces are near-equilateral.
        let faces = 20_000 + (250_000 * k) / 11;
        let b = ((faces as f64 * 0.3 / 2.0).sqrt()) as usize;
        let a = faces / (2 * b);
        let mesh = cubist_mesh::shapes::torus(a, b, 1.0, 0.3);
        let to = scans.join(format!("torus-{:06}.ply", mesh.n_faces()));
        cubist_io::write_mesh(&to, &mesh, &Default::default()).unwrap();
        out.push(to);
        k += 1;
    }
    out
}

fn timed(cmd: &mut Command) -> f64 {
    let t = Instant::now();
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{:?} failed:\n{}", cmd, String::from_utf8_lossy(&out.stderr));
    t.elapsed().as_secs_f64()
}

fn min_median(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let rounds: usize = flag("--rounds").map_or(3, |r| r.parse().unwrap());
    let keep = flag("--dir").map(PathBuf::from);
    let tmp = tempfile::tempdir().unwrap();
    let dir = keep.unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&dir).unwrap();
    let bin = cubist_bin();
    assert!(bin.exists(), "{} missing: build it with --bin cubist", bin.display());
    if args.iter().any(|a| a == "--calibrate") {
        calibrate(&bin, &dir);
        return;
    }

    let scans = collection(&dir);
    let faces: Vec<u64> = scans.iter().map(|s| cubist_pipeline::estimate::face_count(s)).collect();
    println!(
        "collection: {} scans, {} to {} faces, {} in all",
        scans.len(),
        faces.iter().min().unwrap(),
        faces.iter().max().unwrap(),
        faces.iter().sum::<u64>()
    );
    let batch_toml = dir.join("batch.toml");
    std::fs::write(
        &batch_toml,
        "[input]\nglob = \"scans/*.*\"\n[output]\ndir = \"out-batch\"\n[cache]\ndir = \"cache-batch\"\n",
    )
    .unwrap();
    let singles: Vec<PathBuf> = scans
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let p = dir.join(format!("run-{i:02}.toml"));
            let text = format!(
                "[input]\npath = \"{}\"\n[output]\ndir = \"out-run\"\n[cache]\ndir = \"cache-run\"\n",
                s.display()
            );
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let clear = |d: &str| {
        let _ = std::fs::remove_dir_all(dir.join(d));
    };
    let mut seq = Vec::new();
    let mut bat = Vec::new();
    for r in 0..rounds {
        let run_all = || {
            clear("cache-run");
            singles.iter().map(|c| timed(Command::new(&bin).arg("run").arg(c).arg("--quiet"))).sum::<f64>()
        };
        let batch_all = || {
            clear("cache-batch");
            clear("out-batch");
            timed(Command::new(&bin).arg("batch").arg(&batch_toml).args(["--jobs", "2", "--quiet"]))
        };
        if r % 2 == 0 {
            seq.push(run_all());
            bat.push(batch_all());
        } else {
            bat.push(batch_all());
            seq.push(run_all());
        }
        println!("round {r}: run in turn {:.2} s, batch --jobs 2 {:.2} s", seq[r], bat[r]);
    }
    let (smin, smed) = min_median(&mut seq);
    let (bmin, bmed) = min_median(&mut bat);
    println!("run in turn:      min {smin:.2} s, median {smed:.2} s");
    println!("batch --jobs 2:   min {bmin:.2} s, median {bmed:.2} s");
    println!("throughput ratio: {:.2}x (min), {:.2}x (median)", smin / bmin, smed / bmed);
    // One more cold batch for its memory: /usr/bin/time gives the largest process (a worker),
    // the report every scan's own peak.
    clear("cache-batch");
    clear("out-batch");
    let report = dir.join("batch-report.json");
    let t = Command::new("/usr/bin/time")
        .arg("-v")
        .arg(&bin)
        .arg("batch")
        .arg(&batch_toml)
        .args(["--jobs", "2", "--quiet", "--report"])
        .arg(&report)
        .output();
    if let Ok(o) = t {
        let text = String::from_utf8_lossy(&o.stderr);
        if let Some(l) = text.lines().find(|l| l.contains("Maximum resident set size")) {
            println!("cold batch under /usr/bin/time -v: {}", l.trim());
        }
    }
    if let Ok(bytes) = std::fs::read(&report) {
        let r: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        let mut peaks: Vec<u64> =
            r["scans"].as_array().unwrap().iter().filter_map(|s| s["peak_rss_bytes"].as_u64()).collect();
        peaks.sort_unstable();
        let two: u64 = peaks.iter().rev().take(2).sum();
        println!(
            "largest two scan peaks together {} MiB, budget {} MiB",
            two >> 20,
            r["memory_budget_bytes"].as_u64().unwrap_or(0) >> 20
        );
    }

    // Up-to-date overhead on 100 small scans.
    let small = dir.join("small");
    std::fs::create_dir_all(small.join("scans")).unwrap();
    for i in 0..100 {
        let mesh = cubist_mesh::shapes::torus(20 + i, 10, 1.0, 0.3);
        cubist_io::write_mesh(&small.join(format!("scans/t{i:03}.ply")), &mesh, &Default::default()).unwrap();
    }
    let small_toml = small.join("batch.toml");
    std::fs::write(&small_toml, "[input]\nglob = \"scans/*.ply\"\n[decimate]\ntarget_faces = 300\n").unwrap();
    timed(Command::new(&bin).arg("batch").arg(&small_toml).arg("--quiet"));
    let mut up = (0..rounds.max(3))
        .map(|_| timed(Command::new(&bin).arg("batch").arg(&small_toml).arg("--quiet")))
        .collect::<Vec<_>>();
    let (umin, umed) = min_median(&mut up);
    println!("up-to-date batch of 100 scans: min {umin:.3} s, median {umed:.3} s");
}

/// `/usr/bin/time -v cubist run` on meshes of 5k to 1M faces; least-squares line of the peak.
fn calibrate(bin: &Path, dir: &Path) {
    let mut meshes: Vec<PathBuf> = Vec::new();
    for n in [4, 5, 6, 7] {
        let p = dir.join(format!("ico{n}.ply"));
        cubist_io::write_mesh(&p, &cubist_mesh::shapes::icosphere(n), &Default::default()).unwrap();
        meshes.push(p);
    }
    for name in ["spot.obj", "stanford-bunny.obj", "igea.ply", "igea-loop-1m.ply"] {
        meshes.extend(shared(name));
    }
    let mut points = Vec::new();
    for m in &meshes {
        let cfg = dir.join("calibrate.toml");
        std::fs::write(
            &cfg,
            format!(
                "[input]\npath = \"{}\"\n[output]\npath = \"cal-out.ply\"\n[cache]\ndir = \"cal-cache\"\n",
                m.display()
            ),
        )
        .unwrap();
        let _ = std::fs::remove_dir_all(dir.join("cal-cache"));
        let o = Command::new("/usr/bin/time")
            .arg("-v")
            .arg(bin)
            .arg("run")
            .arg(&cfg)
            .arg("--quiet")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stderr);
        let kb: u64 = text
            .lines()
            .find_map(|l| l.trim().strip_prefix("Maximum resident set size (kbytes): "))
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(0);
        let faces = cubist_pipeline::estimate::face_count(m);
        println!("{:>9} faces  peak {:>7.1} MiB  {}", faces, kb as f64 / 1024.0, m.display());
        points.push((faces as f64, kb as f64 * 1024.0));
    }
    let n = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / n, sy / n);
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let worst = points.iter().map(|p| p.1 - (a + b * p.0)).fold(f64::MIN, f64::max);
    println!(
        "fit: peak = {:.1} MiB + {:.0} bytes/face (largest excess over the line {:.1} MiB)",
        a / 1048576.0,
        b,
        worst / 1048576.0
    );
    println!(
        "estimate in use: {} MiB + {} bytes/face",
        cubist_pipeline::estimate::BASE_PEAK_BYTES >> 20,
        cubist_pipeline::estimate::PEAK_BYTES_PER_FACE
    );
}
