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

and prints one table: decimation time (wall and CPU), faces reached, Hausdorff distance both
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

Set-up (from the repository root):
    python3 -m venv .venv && .venv/bin/pip install -r scripts/requirements.txt
    cargo build --release -p cubist-decimate --example decimate_file
    .venv/bin/python scripts/compare_decimation.py
    .venv/bin/python scripts/compare_decimation.py --case ../shared/meshes/spot.obj:1%
"""

import argparse
import json
import os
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


def run_case(spec, cubist, work):
    mesh_path, target = spec.rsplit(":", 1)
    mesh_path = Path(mesh_path)
    ms = load(mesh_path)
    ms.meshing_remove_unreferenced_vertices()
    n_faces = ms.current_mesh().face_number()
    faces = round(float(target[:-1]) / 100.0 * n_faces) if target.endswith("%") else int(target)
    stem = f"{mesh_path.stem}-{faces}"
    src = work / f"{mesh_path.stem}-input.ply"
    if not src.exists():
        ms.save_current_mesh(str(src), binary=True)
    rows = []

    # cubist
    out = work / f"{stem}-cubist.ply"
    cmd = [cubist, str(src), str(out), "--faces", str(faces), "--repeat", "2"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"cubist failed on {src}: {proc.stderr}")
    line = json.loads(proc.stdout.strip().splitlines()[-1])
    rows.append(("cubist", line["decimate_seconds"], line.get("warm_seconds"), line.get("decimate_cpu_seconds"), out))

    # fast-simplification, in a process of its own (see the module doc)
    m = ms.current_mesh()
    arrays = work / f"{mesh_path.stem}-input.npz"
    if not arrays.exists():
        np.savez(arrays, points=m.vertex_matrix(), tris=m.face_matrix())
    result = work / f"{stem}-fast-simplification.npz"
    cmd = [sys.executable, __file__, "--fs-worker", str(arrays), str(faces), str(result)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"fast-simplification failed on {src}: {proc.stderr}")
    times = json.loads(proc.stdout.strip().splitlines()[-1])
    simplified = np.load(result)
    out = work / f"{stem}-fast-simplification.ply"
    fs = pymeshlab.MeshSet()
    fs.add_mesh(pymeshlab.Mesh(vertex_matrix=simplified["points"], face_matrix=simplified["tris"]))
    fs.save_current_mesh(str(out), binary=True)
    rows.append(("fast-simplification", times["cold"], times["warm"], times["cold_cpu"], out))

    # pymeshlab
    pm = load(src)
    t, c = time.perf_counter(), time.process_time()
    pymeshlab_decimate(pm, faces)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    out = work / f"{stem}-pymeshlab.ply"
    pm.save_current_mesh(str(out), binary=True)
    rows.append(("pymeshlab", wall, None, cpu, out))

    inp = quality(src)
    results = []
    for name, wall, warm, cpu, path in rows:
        loaded = load(path)
        got = loaded.current_mesh().face_number()
        (fm, fx), (cm, cx) = hausdorff(src, path, max(n_faces, 100_000))
        q = quality(path)
        results.append((name, wall, warm, cpu, got, fm, fx, cm, cx, q))
    return mesh_path.name, n_faces, faces, inp, results


def fs_worker(arrays, faces, result):
    """fast-simplification called twice in this fresh process; prints both times as JSON."""
    data = np.load(arrays)
    points = np.ascontiguousarray(data["points"], dtype=np.float64)
    tris = np.ascontiguousarray(data["tris"], dtype=np.int64)
    times = []
    for _ in range(2):
        t, c = time.perf_counter(), time.process_time()
        p_out, f_out = fast_simplification.simplify(points, tris, target_count=faces)
        times.append((time.perf_counter() - t, time.process_time() - c))
    np.savez(result, points=p_out, tris=f_out)
    print(json.dumps({"cold": times[0][0], "cold_cpu": times[0][1], "warm": times[1][0]}))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cubist", default=default_cubist(), help="binary taking IN OUT --faces N (default: %(default)s)")
    ap.add_argument("--case", action="append", help="MESH:FACES or MESH:PERCENT%% (repeatable)")
    ap.add_argument("--work", help="directory for the outputs (default: a temporary one)")
    ap.add_argument("--fs-worker", nargs=3, metavar=("ARRAYS", "FACES", "RESULT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.fs_worker:
        arrays, faces, result = args.fs_worker
        fs_worker(arrays, int(faces), result)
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
            name, n_faces, faces, inp, results = run_case(spec, args.cubist, work)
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
            by = {r[0]: r for r in results}
            (_, c_cold, c_warm, *_), (_, f_cold, f_warm, *_) = by["cubist"], by["fast-simplification"]
            warm_ratio = f", warm {c_warm / f_warm:.2f}" if c_warm is not None else ""
            print(f"{'':<20} {'':>7} cubist / fast-simplification time: cold {c_cold / f_cold:.2f}{warm_ratio}")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
