//! Upsampling 5k faces back to the 1.07M-face igea-loop-1m.ply (the case users run).
//!
//! `CARGO_TARGET_DIR=/work/target-upsample cargo bench -p cubist-upsample --bench upsample`
//!
//! The history is made once by `cubist-decimate` and cached under the target directory
//! (`CARGO_TARGET_TMPDIR`), keyed by the mesh's name, size and the target face count; only the
//! upsampling is timed. Peak memory is the process's resident high-water mark (`VmHWM`) reset
//! just before the timed runs, so it covers the history, the full mesh as read, the coarse
//! inputs and the upsampler's own buffers.
//!
//! The machine is shared, so absolute times drift; each run also times two anchors, decoding the
//! cached history file and one plain pass over the full positions, and prints the upsampler's
//! time as a multiple of each. A hash of the output's bits shows that the result is the same at
//! any thread count (`RAYON_NUM_THREADS=1`). `CUBIST_BENCH_KEPT_ONLY=1` skips the slow `Refit`
//! runs (for profiling).

use std::path::{Path, PathBuf};
use std::time::Instant;

use cubist_mesh::History;
use cubist_upsample::{Params, TransformUpdate, upsample};

const MESH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes/igea-loop-1m.ply");
const TARGET_FACES: usize = 5_000;
/// Timed runs of the default (and of the eight-times costlier `Refit`).
const RUNS: [usize; 2] = [5, 1];

fn main() {
    // `CUBIST_BENCH_MESH` measures another mesh (e.g. one small enough to stay in cache).
    let mesh = std::env::var("CUBIST_BENCH_MESH").unwrap_or_else(|_| MESH.to_owned());
    let path = Path::new(&mesh);
    if !path.exists() {
        eprintln!("note: {mesh} is absent; nothing to measure");
        return;
    }
    let full = cubist_io::read_mesh(path).expect("read igea-loop-1m");
    let (history, history_file) = cached_history(path, &full);
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let coarse = history.coarse_mesh(&full).expect("coarse mesh");
    // A smooth non-affine deformation (the unit ball's radial map towards the unit cube), so the
    // regularised branch of the fit is exercised as in a real stylization.
    let centre = cubist_mesh::geometry::Aabb::of(coarse.positions()).expect("non-empty").center();
    let deformed: Vec<[f64; 3]> = coarse
        .positions()
        .iter()
        .map(|p| {
            let d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
            let l2 = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let linf = d[0].abs().max(d[1].abs()).max(d[2].abs());
            let s = if linf > 0.0 { 0.5 + 0.5 * l2 / linf } else { 1.0 };
            [centre[0] + s * d[0], centre[1] + s * d[1], centre[2] + s * d[2]]
        })
        .collect();
    println!(
        "{stem}: {} -> {} faces, {} splits, history {:.1} MB",
        coarse.n_faces(),
        full.n_faces(),
        history.len(),
        history_bytes(&history) as f64 / 1e6
    );
    let anchors = Anchors::measure(&history_file, full.positions());
    println!(
        "anchors: history decode min {:.3} s, pass over positions min {:.4} s",
        anchors.decode_s, anchors.pass_s
    );
    let kept_only = std::env::var_os("CUBIST_BENCH_KEPT_ONLY").is_some();
    for (transform, runs) in [TransformUpdate::Kept, TransformUpdate::Refit].into_iter().zip(RUNS) {
        if kept_only && transform == TransformUpdate::Refit {
            continue;
        }
        let params = Params { transform, ..Params::default() };
        reset_peak_memory();
        let mut times = Vec::with_capacity(runs);
        let mut cpu_times = Vec::with_capacity(runs);
        let mut report = None;
        let mut hash = 0;
        for _ in 0..runs {
            let (t0, c0) = (Instant::now(), cpu_seconds());
            let out = upsample(&history, &coarse, &deformed, &params, &mut |_, _| {}).expect("upsample");
            times.push(t0.elapsed().as_secs_f64());
            cpu_times.push(cpu_seconds() - c0);
            hash = bits_hash(&out.positions);
            report = Some(out.report);
        }
        times.sort_by(f64::total_cmp);
        cpu_times.sort_by(f64::total_cmp);
        let report = report.expect("at least one run");
        println!(
            "{transform:?}: wall min {:.3} s, median {:.3} s; cpu min {:.3} s over {runs} runs; \
             peak RSS {:.0} MB (upsampler buffers {:.0} MB); {} fits, {} regularised, {} degenerate\n  \
             min wall = {:.2}x the history decode, {:.1}x the pass over positions; output hash {hash:016x}",
            times[0],
            times[runs / 2],
            cpu_times[0],
            peak_memory_mb(),
            report.working_bytes as f64 / 1e6,
            report.n_fits,
            report.n_regularized,
            report.n_degenerate,
            times[0] / anchors.decode_s,
            times[0] / anchors.pass_s,
        );
    }
}

/// Reference costs measured in the same run as the upsampler, so that ratios survive a noisy
/// machine.
struct Anchors {
    /// Decoding the serialised history (checksum and all): the least any upsampler must read.
    decode_s: f64,
    /// One pass over the full positions writing a transformed copy: the least any upsampler must
    /// write.
    pass_s: f64,
}

impl Anchors {
    const RUNS: usize = 5;

    fn measure(history_file: &[u8], positions: &[[f64; 3]]) -> Self {
        let mut decode_s = f64::INFINITY;
        let mut pass_s = f64::INFINITY;
        for _ in 0..Self::RUNS {
            let t0 = Instant::now();
            std::hint::black_box(History::from_bytes(std::hint::black_box(history_file)).expect("decode"));
            decode_s = decode_s.min(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            let moved: Vec<[f64; 3]> =
                std::hint::black_box(positions).iter().map(|p| [p[0] * 2.0, p[1] + 1.0, p[2]]).collect();
            std::hint::black_box(moved);
            pass_s = pass_s.min(t0.elapsed().as_secs_f64());
        }
        Self { decode_s, pass_s }
    }
}

/// FNV-1a over the bits of every coordinate: equal hashes mean byte-identical outputs.
fn bits_hash(positions: &[[f64; 3]]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for x in positions.iter().flatten() {
        h = (h ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The history of decimating `full` to [`TARGET_FACES`], with its serialised bytes.
fn cached_history(path: &Path, full: &cubist_mesh::TriMesh) -> (History, Vec<u8>) {
    let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let cache: PathBuf =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{stem}-{len}-{TARGET_FACES}.cubhist"));
    if let Ok(bytes) = std::fs::read(&cache) {
        match History::from_bytes(&bytes) {
            Ok(h) if h.n_full_vertices() == full.n_vertices() && h.n_full_faces() == full.n_faces() => {
                return (h, bytes);
            }
            _ => eprintln!("note: stale history cache {}; decimating again", cache.display()),
        }
    }
    let t0 = Instant::now();
    let params = cubist_decimate::Params::to_faces(TARGET_FACES);
    let dec = cubist_decimate::decimate(full, &params, &mut |_, _| {}).expect("decimate");
    eprintln!("decimated in {:.1} s; caching {}", t0.elapsed().as_secs_f64(), cache.display());
    let mut bytes = Vec::new();
    dec.history.write_to(&mut bytes).expect("serialise history");
    if let Err(e) = std::fs::write(&cache, &bytes) {
        eprintln!("note: could not cache the history: {e}");
    }
    (dec.history, bytes)
}

fn history_bytes(h: &History) -> usize {
    let removed: usize = (0..h.len()).map(|i| h.removed_faces(i).len()).sum();
    let renamed: usize = (0..h.len()).map(|i| h.renamed_corners(i).len()).sum();
    h.len() * (std::mem::size_of::<cubist_mesh::Collapse>() + 8) + removed * 16 + renamed * 4
}

/// User plus system CPU time of this process (`/proc/self/stat`, in clock ticks of 10 ms), which
/// stays meaningful when other jobs share the cores.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (ticks(11) + ticks(12)) / 100.0
}

/// Resets the kernel's resident-set high-water mark (Linux `clear_refs` value 5).
fn reset_peak_memory() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn peak_memory_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}
