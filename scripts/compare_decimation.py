#!/usr/bin/env python3
"""Compare cubist's decimation with fast-simplification and pymeshlab on the same meshes.

For each case (mesh, target) this runs

* cubist: the binary given by --cubist, called as `BIN IN OUT --faces N --repeat 2`, which
  prints one JSON line with `decimate_seconds` (and `decimate_cpu_seconds`), the time of the
  decimation call alone, history recording included, and `warm_seconds`, the same for a second
  call in the same process. The default is the example
  `cargo build --release -p cubist-decimate --example decimate_file`;
* fast-simplification's `simplify`, timed around the call, in a fresh Python process for each
  case, twice in that process;
* pymeshlab's `meshing_decimation_quadric_edge_collapse` with every option passed explicitly
  (pymeshlab keeps options from an earlier call in the same process), at its defaults;

and prints one table (cubist runs as a binary, not the Python module, because the call is timed
inside its process, so no file round-trip is in what is timed either way, and the comparison
then needs no wheel build; `scripts/bench_python.py` times the module's call on the same
arrays against the binary's): decimation time (wall and CPU), faces reached, Hausdorff distance both
ways (mean and max, percent of the input's bounding-box diagonal, measured with pymeshlab's
`get_hausdorff_distance`), non-manifold edges and vertices, boundary edges and
self-intersecting faces. Every method gets the same input: the mesh with unreferenced vertices
removed (the bunny has 1,113).

Two times for the two fast methods, because on this machine (a virtual machine that zeroes
fresh pages slowly) the first call of a process spends a quarter of its time on the first
touch of the memory it allocates: "cold" is the first call in a fresh process (what one
command-line run costs), "warm" the second call in the same process (what a process that
decimates many meshes pays per mesh, and closer to the algorithms' own cost). Each method is
compared with the other in the same state; mixing them (a fresh cubist process against
fast-simplification called a second time) misstates the ratio by up to 1.5x.

`--rounds N` times the two fast methods N times, alternately; the table gives the medians and
the ratio line the median of the rounds' ratios. `--steady K` adds K more calls to each
process and a third ratio, "steady": the median of calls 3 to K + 2 (what a long-running
process pays per mesh once its allocator has settled: with mimalloc, cubist's second call
still faults in a fresh transparent huge page, 0-12 ms on this machine depending on the
host, and its later calls none; see `examples/decimate_file.rs`). On a shared host one round is noise (an A/A
comparison of one build with itself gave ratios from 0.8 to 1.2); five rounds or more make a
measurement.

Set-up (from the repository root):
    python3 -m venv .venv && .venv/bin/pip install -r scripts/requirements.txt
    cargo build --release -p cubist-decimate --example decimate_file
    .venv/bin/python scripts/compare_decimation.py
    .venv/bin/python scripts/compare_decimation.py --case ../shared/meshes/spot.obj:1%
    RAYON_NUM_THREADS=1 .venv/bin/python scripts/compare_decimation.py --rounds 5
    RAYON_NUM_THREADS=1 .venv/bin/python scripts/compare_decimation.py --rounds 9 --steady 3
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pymeshlab  # noqa: E402
import fast_simplification  # noqa: E402
from meshmetrics import hausdorff_both_ways  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT.parent / "shared" / "meshes"
DEFAULT_CASES = [
    f"{MESHES / 'igea-loop-1m.ply'}:5000",
    f"{MESHES / 'igea-loop-1m.ply'}:20000",
    f"{MESHES / 'stanford-bunny.obj'}:1%",
    f"{MESHES / 'rocker-arm.obj'}:1%",
]


def default_cubist():
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return str(target / "release" / "examples" / "decimate_file")


def load(path):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    return ms


def pymeshlab_decimate(ms, faces):
    """pymeshlab's quadric edge collapse, every option explicit (MeshLab's defaults)."""
    ms.meshing_decimation_quadric_edge_collapse(
        targetfacenum=faces,
        targetperc=0.0,
        qualitythr=0.3,
        preserveboundary=False,
        boundaryweight=1.0,
        preservenormal=False,
        preservetopology=False,
        optimalplacement=True,
        planarquadric=False,
        planarweight=0.001,
        qualityweight=False,
        autoclean=True,
        selected=False,
    )


def hausdorff(full_path, coarse_path, samples):
    """Mean and max distance both ways, in percent of the full mesh's bounding-box diagonal."""
    return hausdorff_both_ways(full_path, coarse_path, samples, diagonal_of=0)


def quality(path):
    ms = load(path)
    t = ms.get_topological_measures()
    ms.compute_selection_by_self_intersections_per_face()
    return {
        "nm_edges": t["non_two_manifold_edges"],
        "nm_vertices": t["non_two_manifold_vertices"],
        "boundary_edges": t["boundary_edges"],
        "self_intersecting": ms.current_mesh().selected_face_number(),
    }


def prepare(spec, work):
    """The input of case `spec` (MESH:FACES or MESH:PERCENT%) that every method gets: the mesh
    with unreferenced vertices removed, saved as a binary PLY and as NumPy arrays in `work`.
    Returns the mesh path, the input's face count, the target, the PLY and the arrays."""
    mesh_path, target = spec.rsplit(":", 1)
    mesh_path = Path(mesh_path)
    ms = load(mesh_path)
    ms.meshing_remove_unreferenced_vertices()
    n_faces = ms.current_mesh().face_number()
    faces = round(float(target[:-1]) / 100.0 * n_faces) if target.endswith("%") else int(target)
    src = work / f"{mesh_path.stem}-input.ply"
    if not src.exists():
        ms.save_current_mesh(str(src), binary=True)
    m = ms.current_mesh()
    arrays = work / f"{mesh_path.stem}-input.npz"
    if not arrays.exists():
        np.savez(arrays, points=m.vertex_matrix(), tris=m.face_matrix())
    return mesh_path, n_faces, faces, src, arrays


def cubist_calls(cubist, src, out, faces, calls, env=None):
    """`calls` decimations of `src` to `faces` in one fresh process of the cubist binary
    (environment `env`, default this one's); returns every call's seconds and the first
    call's CPU seconds (None off Linux)."""
    cmd = [cubist, str(src), str(out), "--faces", str(faces), "--repeat", str(calls)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"cubist failed on {src}: {proc.stderr}")
    line = json.loads(proc.stdout.strip().splitlines()[-1])
    seconds = line.get("calls_seconds") or [line["decimate_seconds"], line["warm_seconds"]]
    return seconds, line.get("decimate_cpu_seconds")


def fs_calls(arrays, faces, result, calls):
    """`calls` fast-simplification calls in one fresh Python process, the last result saved
    to `result`; returns every call's seconds and the first call's CPU seconds."""
    cmd = [sys.executable, __file__, "--fs-worker", str(arrays), str(faces), str(result), "--fs-calls", str(calls)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"fast-simplification failed on {arrays}: {proc.stderr}")
    t = json.loads(proc.stdout.strip().splitlines()[-1])
    return t["calls"], t["cold_cpu"]


def save_fs_result(result, out):
    """Writes fast-simplification's saved arrays `result` as the binary PLY `out`."""
    simplified = np.load(result)
    fs = pymeshlab.MeshSet()
    fs.add_mesh(pymeshlab.Mesh(vertex_matrix=simplified["points"], face_matrix=simplified["tris"]))
    fs.save_current_mesh(str(out), binary=True)


def pymeshlab_run(src, faces, out):
    """pymeshlab's decimation of `src` to `faces`, written to `out`; returns wall and CPU
    seconds of the call alone."""
    pm = load(src)
    t, c = time.perf_counter(), time.process_time()
    pymeshlab_decimate(pm, faces)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    pm.save_current_mesh(str(out), binary=True)
    return wall, cpu


def run_case(spec, cubist, work, rounds, steady):
    mesh_path, n_faces, faces, src, arrays = prepare(spec, work)
    stem = f"{mesh_path.stem}-{faces}"
    rows = []

    # cubist and fast-simplification (each in a process of its own, see the module doc),
    # alternated `rounds` times: the times reported are medians, and the ratio line gives the
    # median of the rounds' ratios, so that the host's drift cancels within a round.
    cubist_out = work / f"{stem}-cubist.ply"
    result = work / f"{stem}-fast-simplification.npz"
    timed = {"cubist": [], "fast-simplification": []}
    for _ in range(rounds):
        calls, cpu = cubist_calls(cubist, src, cubist_out, faces, 2 + steady)
        timed["cubist"].append((calls[0], calls[1], cpu, steady_of(calls)))
        calls, cpu = fs_calls(arrays, faces, result, 2 + steady)
        timed["fast-simplification"].append((calls[0], calls[1], cpu, steady_of(calls)))
    fs_out = work / f"{stem}-fast-simplification.ply"
    save_fs_result(result, fs_out)
    steady_s = {}
    for name, out in (("cubist", cubist_out), ("fast-simplification", fs_out)):
        cold, warm, cpu, steady_s[name] = (median_or_none(column) for column in zip(*timed[name]))
        rows.append((name, cold, warm, cpu, out))
    # The median of the rounds' ratios, per state (the columns of `timed`).
    states = {"cold": 0, "warm": 1, "steady": 3} if steady else {"cold": 0, "warm": 1}
    pairs = list(zip(timed["cubist"], timed["fast-simplification"]))
    ratio = {state: statistics.median(c[k] / f[k] for c, f in pairs) for state, k in states.items()}
    if steady:
        ratio["steady times"] = (steady_s["cubist"], steady_s["fast-simplification"])

    out = work / f"{stem}-pymeshlab.ply"
    wall, cpu = pymeshlab_run(src, faces, out)
    rows.append(("pymeshlab", wall, None, cpu, out))

    inp = quality(src)
    results = []
    for name, wall, warm, cpu, path in rows:
        loaded = load(path)
        got = loaded.current_mesh().face_number()
        (fm, fx), (cm, cx) = hausdorff(src, path, max(n_faces, 100_000))
        q = quality(path)
        results.append((name, wall, warm, cpu, got, fm, fx, cm, cx, q))
    return mesh_path.name, n_faces, faces, inp, results, ratio


def steady_of(calls):
    """The median of a process's calls after the second, or None when it made only two."""
    return statistics.median(calls[2:]) if len(calls) > 2 else None


def median_or_none(values):
    """The median of the values that are not None (CPU time is None off Linux), or None."""
    known = [v for v in values if v is not None]
    return statistics.median(known) if known else None


def fs_worker(arrays, faces, result, calls):
    """fast-simplification called `calls` times (at least once) in this fresh process; prints the
    times as JSON."""
    data = np.load(arrays)
    points = np.ascontiguousarray(data["points"], dtype=np.float64)
    tris = np.ascontiguousarray(data["tris"], dtype=np.int64)
    times = []
    for _ in range(max(calls, 1)):
        t, c = time.perf_counter(), time.process_time()
        p_out, f_out = fast_simplification.simplify(points, tris, target_count=faces)
        times.append((time.perf_counter() - t, time.process_time() - c))
    np.savez(result, points=p_out, tris=f_out)
    print(json.dumps({"calls": [t for t, _ in times], "cold_cpu": times[0][1]}))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cubist", default=default_cubist(), help="binary taking IN OUT --faces N (default: %(default)s)")
    ap.add_argument("--case", action="append", help="MESH:FACES or MESH:PERCENT%% (repeatable)")
    ap.add_argument("--work", help="directory for the outputs (default: a temporary one)")
    ap.add_argument(
        "--rounds", type=int, default=1, help="alternated timings of cubist and fast-simplification (default: 1)"
    )
    ap.add_argument(
        "--steady",
        type=int,
        default=0,
        help="more calls per process, for a steady-state ratio: median of calls 3 to K + 2 (default: 0, none)",
    )
    ap.add_argument("--fs-worker", nargs=3, metavar=("ARRAYS", "FACES", "RESULT"), help=argparse.SUPPRESS)
    ap.add_argument("--fs-calls", type=int, default=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.fs_worker:
        arrays, faces, result = args.fs_worker
        fs_worker(arrays, int(faces), result, args.fs_calls)
        return
    cases = args.case or DEFAULT_CASES
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.work) if args.work else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        header = (
            f"{'mesh':<20} {'target':>7} {'method':<20} {'cold s':>7} {'warm s':>7} {'cpu s':>6} {'faces':>6} "
            f"{'full->coarse mean/max %':>24} {'coarse->full mean/max %':>24} "
            f"{'nm edges':>8} {'nm verts':>8} {'bnd edges':>9} {'self-int':>8}"
        )
        print(header)
        print("-" * len(header))
        for spec in cases:
            try:
                name, n_faces, faces, inp, results, ratio = run_case(spec, args.cubist, work, args.rounds, args.steady)
            except RuntimeError as e:
                sys.exit(str(e))
            print(
                f"{name:<20} {faces:>7} {'(input)':<20} {'':>7} {'':>7} {'':>6} {n_faces:>6} {'':>24} {'':>24} "
                f"{inp['nm_edges']:>8} {inp['nm_vertices']:>8} {inp['boundary_edges']:>9} {inp['self_intersecting']:>8}"
            )
            for method, wall, warm, cpu, got, fm, fx, cm, cx, q in results:
                cpu_s = f"{cpu:6.2f}" if cpu is not None else f"{'':>6}"
                warm_s = f"{warm:7.3f}" if warm is not None else f"{'':>7}"
                print(
                    f"{'':<20} {'':>7} {method:<20} {wall:7.3f} {warm_s} {cpu_s} {got:>6} "
                    f"{fm:>11.4f} / {fx:<10.4f} {cm:>11.4f} / {cx:<10.4f} "
                    f"{q['nm_edges']:>8} {q['nm_vertices']:>8} {q['boundary_edges']:>9} {q['self_intersecting']:>8}"
                )
            steady = ""
            if args.steady:
                c_s, f_s = ratio["steady times"]
                steady = (
                    f", steady {ratio['steady']:.2f} ({c_s * 1e3:.1f} / {f_s * 1e3:.1f} ms,"
                    f" median of calls 3-{args.steady + 2})"
                )
            print(
                f"{'':<20} {'':>7} cubist / fast-simplification time: cold {ratio['cold']:.2f}, warm {ratio['warm']:.2f}"
                f"{steady} (median of {args.rounds} alternated round{'s' if args.rounds > 1 else ''})"
            )
            sys.stdout.flush()


if __name__ == "__main__":
    main()
