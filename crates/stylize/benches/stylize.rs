//! Benchmarks of cubic stylization: `cargo bench -p cubist-stylize [-- [--targets] MESH...]`.
//!
//! Prints the rotation fit's cost, then for each mesh (default: spot.obj, bumpy.obj and igea.ply
//! from `shared/meshes`), on one thread and on two, the precomputation time, iterations, energy
//! and the per-iteration split between local and global step, beside the authors' program's
//! measured figures (quoted constants) and the ratios; then, with Anderson acceleration
//! (`m = 5`), the wall time from the precomputation until the energy is within 0.5 % of the
//! reference's final energy, against the reference's total time.
//!
//! With `--targets` (default mesh: bumpy.obj) it instead compares the cost per outer iteration
//! of every target polyhedron side by side: each target runs a fixed number of outer
//! iterations from the rest shape, the targets interleaved over several rounds so that a
//! passing load on the machine hits them all alike, and the best round of each is reported
//! with its ratio to the cube.

use std::hint::black_box;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::time::Instant;

use cubist_mesh::{CleanParams, clean};
use cubist_stylize::rotation::{fit_rotation, fit_rotation_horn, fit_rotation_near, fit_rotation_svd, mul};
use cubist_stylize::{Params, Polyhedron, Stylizer};

/// A seeded xorshift generator of uniform values in `[-1, 1)`: fixed inputs without a rand
/// dependency.
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn rotation_fit() {
    let mut next = uniform(0x1234_5678);
    let inputs: Vec<[[f64; 3]; 3]> = (0..100_000).map(|_| [0; 3].map(|_| [0; 3].map(|_| next()))).collect();
    let fallbacks = inputs.iter().filter(|s| fit_rotation_horn(s).is_none()).count();
    for (name, f) in [
        ("fit_rotation (Horn + fallback)", fit_rotation as fn(&[[f64; 3]; 3]) -> [[f64; 3]; 3]),
        ("fit_rotation_svd (nalgebra)", fit_rotation_svd),
    ] {
        let t = Instant::now();
        let mut acc = 0.0;
        for s in &inputs {
            acc += f(black_box(s))[0][0];
        }
        black_box(acc);
        let ns = t.elapsed().as_secs_f64() * 1e9 / inputs.len() as f64;
        println!("{name}: {ns:.0} ns per fit");
    }
    println!("Horn fallback rate on random matrices: {:.3}%", 100.0 * fallbacks as f64 / inputs.len() as f64);
    // The local step's situation: a start 1e-4 rad from the answer (a rotation about (1, 2, 2)).
    let (c, s) = (1e-4f64.cos(), 1e-4f64.sin());
    let k = [1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0];
    let nudge: [[f64; 3]; 3] = [0, 1, 2].map(|i| {
        [0, 1, 2].map(|j| {
            let cross = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]][i][j];
            c * f64::from(u8::from(i == j)) + s * cross + (1.0 - c) * k[i] * k[j]
        })
    });
    let guesses: Vec<[[f64; 3]; 3]> = inputs.iter().map(|s| mul(&nudge, &fit_rotation(s))).collect();
    let t = Instant::now();
    let mut acc = 0.0;
    for (s, g) in inputs.iter().zip(&guesses) {
        acc += fit_rotation_near(black_box(s), black_box(g))[0][0];
    }
    black_box(acc);
    let ns = t.elapsed().as_secs_f64() * 1e9 / inputs.len() as f64;
    println!("fit_rotation_near (warm start 1e-4 rad away): {ns:.0} ns per fit");
}

/// The authors' program, rebuilt from their code and run serially on this machine (g++ -O3
/// -march=native): outer iterations, final energy, milliseconds per outer iteration and
/// seconds of precomputation, where measured. Quoted constants: the program is not part of
/// the project.
struct Reference {
    file: &'static str,
    iterations: usize,
    energy: f64,
    ms_per_iteration: Option<f64>,
    precompute_s: Option<f64>,
}

const REFERENCE: &[Reference] = &[
    Reference {
        file: "spot.obj",
        iterations: 127,
        energy: 0.523821,
        ms_per_iteration: Some(7.0),
        precompute_s: None,
    },
    Reference {
        file: "bumpy.obj",
        iterations: 181,
        energy: 0.493249,
        ms_per_iteration: Some(53.5),
        precompute_s: None,
    },
    Reference {
        file: "igea.ply",
        iterations: 306,
        energy: 0.593777,
        ms_per_iteration: None,
        precompute_s: Some(3.57),
    },
];

/// Stylizes `path` on one thread and then on two, and prints each run's figures beside the
/// reference's.
fn mesh(path: &std::path::Path) {
    for threads in [1, 2] {
        match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
            Ok(pool) => pool.install(|| mesh_on(path, threads)),
            Err(e) => println!("cannot start {threads} threads: {e}"),
        }
    }
}

fn mesh_on(path: &std::path::Path, threads: usize) {
    let Ok(raw) = cubist_io_read(path) else {
        println!("{}: not readable, skipped", path.display());
        return;
    };
    let m = clean(&raw, &CleanParams::default()).mesh;
    let t = Instant::now();
    let stylizer = match Stylizer::new(&m, &Params::default()) {
        Ok(s) => s,
        Err(e) => {
            println!("{}: {e}", path.display());
            return;
        }
    };
    let pre = t.elapsed().as_secs_f64();
    let out = match stylizer.run(None, &mut |_| ControlFlow::Continue(())) {
        Ok(o) => o,
        Err(e) => {
            println!("{}: {e}", path.display());
            return;
        }
    };
    let r = &out.report;
    let it = r.iterations as f64;
    let name =
        path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    println!(
        "{name} ({threads} thread{}): {} vertices, precompute {:.0} ms, {} iterations (converged {}), energy {:.5} (arap {:.5}, cubeness {:.5}), run {:.3} s",
        if threads == 1 { "" } else { "s" },
        m.n_vertices(),
        pre * 1e3,
        r.iterations,
        r.converged,
        r.energy,
        r.energy_arap,
        r.energy_cubeness,
        r.seconds.local + r.seconds.global,
    );
    println!(
        "    per iteration: {:.2} ms = local {:.2} ms + global {:.2} ms; ADMM {:.2} iterations per vertex",
        (r.seconds.local + r.seconds.global) * 1e3 / it,
        r.seconds.local * 1e3 / it,
        r.seconds.global * 1e3 / it,
        r.admm_iterations_mean,
    );
    if let Some(rf) = REFERENCE.iter().find(|rf| rf.file == name) {
        let per_it = (r.seconds.local + r.seconds.global) * 1e3 / it;
        let mut line = format!(
            "    reference: {} iterations ({:+.1} %), energy {:.6} ({:+.2} %)",
            rf.iterations,
            100.0 * (r.iterations as f64 / rf.iterations as f64 - 1.0),
            rf.energy,
            100.0 * (r.energy / rf.energy - 1.0)
        );
        if let Some(ms) = rf.ms_per_iteration {
            line.push_str(&format!(", {ms:.1} ms per iteration ({:.1}x faster)", ms / per_it));
        }
        if let Some(p) = rf.precompute_s {
            line.push_str(&format!(", precompute {p:.2} s ({:.1}x faster)", p / pre));
        }
        println!("{line}");
        anderson_to_reference(&m, rf);
    }
}

/// Energy within this share of the reference's final energy counts as reaching it (the
/// tolerance of tests/reference.rs).
const REACHED: f64 = 0.005;

/// The reference's total time to its result: precomputation plus its iterations, the parts it
/// was not measured for counted as zero (so the ratio printed against it is a lower bound).
fn reference_total_s(rf: &Reference) -> f64 {
    rf.precompute_s.unwrap_or(0.0) + rf.iterations as f64 * rf.ms_per_iteration.unwrap_or(0.0) * 1e-3
}

/// Anderson acceleration (`m = 5`) from the precomputation on: the wall time until the energy
/// is within [`REACHED`] of the reference's final one, against the reference's total.
fn anderson_to_reference(m: &cubist_mesh::TriMesh, rf: &Reference) {
    let params =
        Params { acceleration: cubist_stylize::Acceleration::Anderson { m: 5 }, ..Params::default() };
    let t = Instant::now();
    let stylizer = match Stylizer::new(m, &params) {
        Ok(s) => s,
        Err(e) => {
            println!("    anderson: {e}");
            return;
        }
    };
    let mut reached = None;
    let out = stylizer.run(None, &mut |info| {
        if info.energy <= rf.energy * (1.0 + REACHED) {
            reached = Some((info.iteration, t.elapsed().as_secs_f64()));
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    let total = reference_total_s(rf);
    let bound = if rf.precompute_s.is_some() && rf.ms_per_iteration.is_some() {
        ""
    } else {
        " (lower bound: part unmeasured)"
    };
    match (out, reached) {
        (Ok(_), Some((it, s))) => println!(
            "    anderson m=5 to the reference's energy +{:.1} %: {it} iterations, {s:.3} s from precompute; reference total {total:.2} s{bound}: {:.1}x sooner",
            100.0 * REACHED,
            total / s
        ),
        (Ok(o), None) => println!(
            "    anderson m=5: stopped at {} iterations, energy {:.6}, without reaching the reference's {:.6}",
            o.report.iterations, o.report.energy, rf.energy
        ),
        (Err(e), _) => println!("    anderson: {e}"),
    }
}

/// Outer iterations per timed run and interleaved rounds of [`targets`]: 40 iterations cover
/// the ADMM warm-up (the first outer iterations take several ADMM iterations per vertex, later
/// ones one or two), and the best of 3 rounds filters other processes' load.
const TARGET_ITERATIONS: usize = 40;
const TARGET_ROUNDS: usize = 3;

/// Twelve fixed normals that form no tight frame (a seeded scatter on the sphere).
fn general_normals() -> Vec<[f64; 3]> {
    let mut next = uniform(0x2545_f491);
    (0..12).map(|_| [next(), next(), next()]).collect()
}

fn targets(path: &std::path::Path) {
    let Ok(raw) = cubist_io_read(path) else {
        println!("{}: not readable, skipped", path.display());
        return;
    };
    let m = clean(&raw, &CleanParams::default()).mesh;
    let list = [
        ("cube", Polyhedron::Cube),
        ("octahedron", Polyhedron::Octahedron),
        ("rhombic dodecahedron", Polyhedron::RhombicDodecahedron),
        ("dodecahedron", Polyhedron::Dodecahedron),
        ("icosahedron", Polyhedron::Icosahedron),
        ("12 general normals", Polyhedron::Normals(general_normals())),
    ];
    let mut stylizers = Vec::new();
    for (name, target) in &list {
        match Stylizer::new(&m, &Params { target: target.clone(), ..Params::default() }) {
            Ok(s) => stylizers.push((*name, s)),
            Err(e) => {
                println!("{}: {name}: {e}", path.display());
                return;
            }
        }
    }
    let mut best = vec![(f64::INFINITY, 0.0, 0.0); stylizers.len()];
    for _ in 0..TARGET_ROUNDS {
        for ((_, s), b) in stylizers.iter().zip(best.iter_mut()) {
            let mut admm = 0.0;
            let out = s.run(None, &mut |info| {
                admm += info.admm_iterations_mean;
                if info.iteration >= TARGET_ITERATIONS {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            });
            let Ok(out) = out else { continue };
            let r = &out.report;
            let it = r.iterations.max(1) as f64;
            let ms = (r.seconds.local + r.seconds.global) * 1e3 / it;
            if ms < b.0 {
                *b = (ms, r.seconds.local * 1e3 / it, admm / it);
            }
        }
    }
    println!(
        "{}: {} vertices, {TARGET_ITERATIONS} outer iterations per run, best of {TARGET_ROUNDS} interleaved rounds",
        path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into()),
        m.n_vertices(),
    );
    let cube = best[0].0;
    for ((name, _), (ms, local, admm)) in stylizers.iter().zip(&best) {
        println!(
            "    {name:>22}: {ms:7.2} ms per iteration (local {local:6.2} ms), {admm:.2} ADMM iterations per vertex, {:.2}x the cube",
            ms / cube
        );
    }
}

fn cubist_io_read(path: &std::path::Path) -> Result<cubist_mesh::TriMesh, cubist_io::Error> {
    cubist_io::read_mesh(path)
}

fn main() {
    let compare_targets = std::env::args().any(|a| a == "--targets");
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes"));
    if compare_targets {
        let paths: Vec<PathBuf> = if args.is_empty() {
            vec![dir.join("bumpy.obj")]
        } else {
            args.iter().map(PathBuf::from).collect()
        };
        for p in &paths {
            targets(p);
        }
        return;
    }
    rotation_fit();
    let paths: Vec<PathBuf> = if args.is_empty() {
        ["spot.obj", "bumpy.obj", "igea.ply"].iter().map(|n| dir.join(n)).collect()
    } else {
        args.iter().map(PathBuf::from).collect()
    };
    for p in &paths {
        mesh(p);
    }
}
