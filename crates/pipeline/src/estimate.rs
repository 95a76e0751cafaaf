//! What a scan will cost before it runs: its face count, read cheaply from the file's header,
//! and the peak memory of a `cubist run` on it, a straight line in the face count.
//!
//! The batch scheduler admits a scan only while the estimates of the running ones fit in the
//! memory budget, and the Slurm script asks for the largest estimate of a shard per task; the
//! shards are balanced by face count. An estimate that is off costs a little throughput or a
//! task's memory margin, never a result, so cheap beats exact: a PLY's `element face` line, a
//! binary STL's count field, an OBJ's `f` lines (the one format with no count, counted in one
//! pass over the bytes).

use std::io::Read;
use std::path::Path;

/// Resident memory of a `cubist run` before any mesh: the binary, its allocator's arenas and
/// the thread stacks. `scripts/bench_batch.sh calibrate` measures it (the intercept of the peak
/// against the face count, `/usr/bin/time -v` over meshes of 6k to 1M faces).
pub const BASE_PEAK_BYTES: u64 = 40 << 20;

/// Peak resident bytes per input face of a `cubist run` with the pipeline's defaults: the
/// cleaned and upsampled meshes, the decimator's working set, the collapse history and the
/// upsampler's working set scale with the input (`docs/decimation.md` and
/// `docs/upsampling.md` count them). Measured on igea-loop-1m (1,074,744 faces,
/// `configs/igea-1m.toml`, `/usr/bin/time -v`), where the upsample stage sets the peak: cold
/// with the cache off 260-279 MiB (10 runs), cold into a fresh cache 297-306 MiB, i.e. up to
/// 259 bytes per face above [`BASE_PEAK_BYTES`]; the spread is the allocator's, which keeps
/// freed pages resident for a while (the live data peak at 220 MiB), so the slope is raised
/// by a twentieth above the worst run. A full-resolution refinement (`[refine] iterations`)
/// needs more.
pub const PEAK_BYTES_PER_FACE: u64 = 272;

/// How much of the machine's memory a batch uses when given no budget: half, leaving the
/// rest to the page cache and to whatever else runs.
pub const DEFAULT_BUDGET_FRACTION: f64 = 0.5;

/// Largest PLY header read; the reader refuses longer ones (see `cubist_io`).
const MAX_PLY_HEADER: u64 = 1 << 20;

/// The estimated peak resident memory of one scan's run, bytes.
pub fn peak_bytes(faces: u64) -> u64 {
    BASE_PEAK_BYTES + PEAK_BYTES_PER_FACE * faces
}

/// The input's face count, from its header where it has one; `0` for a file that cannot be
/// read (the scan then fails when it runs, with the reader's message).
pub fn face_count(path: &Path) -> u64 {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let counted = match ext.as_str() {
        "ply" => ply_faces(path),
        "stl" => stl_faces(path),
        "obj" => obj_faces(path),
        _ => None,
    };
    counted.unwrap_or(0)
}

/// `element face N`; for faces stored as triangle strips, twice the vertex count (a closed
/// surface has about two faces per vertex).
fn ply_faces(path: &Path) -> Option<u64> {
    let mut head = Vec::new();
    std::fs::File::open(path).ok()?.take(MAX_PLY_HEADER).read_to_end(&mut head).ok()?;
    let end = head.windows(10).position(|w| w == b"end_header")?;
    let text = String::from_utf8_lossy(&head[..end]);
    let mut vertices = None;
    for line in text.lines() {
        let mut words = line.split_whitespace();
        if words.next() != Some("element") {
            continue;
        }
        match (words.next(), words.next().and_then(|n| n.parse::<u64>().ok())) {
            (Some("face"), Some(n)) => return Some(n),
            (Some("vertex"), Some(n)) => vertices = Some(n),
            _ => {}
        }
    }
    vertices.map(|v| 2 * v)
}

/// A binary STL's count when the file's size agrees with it; otherwise (ASCII) the `facet`
/// lines counted.
fn stl_faces(path: &Path) -> Option<u64> {
    let len = std::fs::metadata(path).ok()?.len();
    let mut head = [0u8; 84];
    std::fs::File::open(path).ok()?.read_exact(&mut head).ok();
    let n = u64::from(u32::from_le_bytes([head[80], head[81], head[82], head[83]]));
    if len == 84 + 50 * n {
        return Some(n);
    }
    let bytes = std::fs::read(path).ok()?;
    Some(bytes.split(|&b| b == b'\n').filter(|l| l.trim_ascii_start().starts_with(b"facet")).count() as u64)
}

/// Lines starting with `f` followed by a space or tab.
fn obj_faces(path: &Path) -> Option<u64> {
    let bytes = std::fs::read(path).ok()?;
    Some(
        bytes
            .split(|&b| b == b'\n')
            .filter(|l| {
                let l = l.trim_ascii_start();
                l.len() > 1 && l[0] == b'f' && (l[1] == b' ' || l[1] == b'\t')
            })
            .count() as u64,
    )
}

/// The machine's memory (`MemTotal` of `/proc/meminfo`), bytes; `None` where there is no
/// such file.
pub fn machine_memory_bytes() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The default memory budget of a batch: [`DEFAULT_BUDGET_FRACTION`] of the machine's memory
/// (4 GiB where it cannot be read).
pub fn default_budget_bytes() -> u64 {
    machine_memory_bytes().map_or(4 << 30, |m| (m as f64 * DEFAULT_BUDGET_FRACTION) as u64)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn counts_from_headers_match_the_meshes() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = cubist_mesh::shapes::pebble(2);
        for (name, ascii) in
            [("m.ply", false), ("m.obj", false), ("m.stl", false), ("a.stl", true), ("a.ply", true)]
        {
            let p = dir.path().join(name);
            let opts = if ascii {
                cubist_io::WriteOptions {
                    ply_encoding: cubist_io::PlyEncoding::Ascii,
                    stl_encoding: cubist_io::StlEncoding::Ascii,
                }
            } else {
                cubist_io::WriteOptions::default()
            };
            cubist_io::write_mesh(&p, &mesh, &opts).unwrap();
            assert_eq!(face_count(&p), mesh.n_faces() as u64, "{name}");
        }
        std::fs::write(dir.path().join("junk.ply"), b"not a mesh").unwrap();
        assert_eq!(face_count(&dir.path().join("junk.ply")), 0);
        assert_eq!(face_count(&dir.path().join("missing.obj")), 0);
        assert!(peak_bytes(1_000_000) > peak_bytes(10));
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn budget_is_half_the_machine() {
        let m = machine_memory_bytes().unwrap();
        assert!(default_budget_bytes() <= m / 2 + 1 && default_budget_bytes() >= m / 2 - 1);
    }
}
