#!/usr/bin/env python3
"""Compare cubist's decimation with fast-simplification and pymeshlab on the same meshes.

For each case (mesh, target) this runs

* cubist: the binary given by --cubist, called as `BIN IN OUT --faces N`, which prints one JSON
  line with `decimate_seconds` (and `decimate_cpu_seconds`): the time of the decimation call
  alone, history recording included. The default is the example
  `cargo build --release -p cubist-decimate --example decimate_file`; `cubist decimate` prints
  the same line;
* fast-simplification's `simplify` (timed around the call);
* pymeshlab's `meshing_decimation_quadric_edge_collapse` with every option passed explicitly
  (pymeshlab keeps options from an earlier call in the same process), at its defaults;

and prints one table: decimation time (wall and CPU), faces reached, Hausdorff distance both
ways (mean and max, percent of the input's bounding-box diagonal, measured with pymeshlab's
`get_hausdorff_distance`), non-manifold edges and vertices, boundary edges and
self-intersecting faces. Every method gets the same input: the mesh with unreferenced vertices
removed (the bunny has 1,113).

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
    proc = subprocess.run([cubist, str(src), str(out), "--faces", str(faces)], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"cubist failed on {src}: {proc.stderr}")
    line = json.loads(proc.stdout.strip().splitlines()[-1])
    rows.append(("cubist", line["decimate_seconds"], line.get("decimate_cpu_seconds"), out))

    # fast-simplification
    m = ms.current_mesh()
    points = np.ascontiguousarray(m.vertex_matrix(), dtype=np.float64)
    tris = np.ascontiguousarray(m.face_matrix(), dtype=np.int64)
    t, c = time.perf_counter(), time.process_time()
    p_out, f_out = fast_simplification.simplify(points, tris, target_count=faces)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    out = work / f"{stem}-fast-simplification.ply"
    fs = pymeshlab.MeshSet()
    fs.add_mesh(pymeshlab.Mesh(vertex_matrix=p_out, face_matrix=f_out))
    fs.save_current_mesh(str(out), binary=True)
    rows.append(("fast-simplification", wall, cpu, out))

    # pymeshlab
    pm = load(src)
    t, c = time.perf_counter(), time.process_time()
    pymeshlab_decimate(pm, faces)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    out = work / f"{stem}-pymeshlab.ply"
    pm.save_current_mesh(str(out), binary=True)
    rows.append(("pymeshlab", wall, cpu, out))

    inp = quality(src)
    results = []
    for name, wall, cpu, path in rows:
        loaded = load(path)
        got = loaded.current_mesh().face_number()
        (fm, fx), (cm, cx) = hausdorff(src, path, max(n_faces, 100_000))
        q = quality(path)
        results.append((name, wall, cpu, got, fm, fx, cm, cx, q))
    return mesh_path.name, n_faces, faces, inp, results


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cubist", default=default_cubist(), help="binary taking IN OUT --faces N (default: %(default)s)")
    ap.add_argument("--case", action="append", help="MESH:FACES or MESH:PERCENT%% (repeatable)")
    ap.add_argument("--work", help="directory for the outputs (default: a temporary one)")
    args = ap.parse_args()
    cases = args.case or DEFAULT_CASES
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.work) if args.work else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        header = (
            f"{'mesh':<20} {'target':>7} {'method':<20} {'wall s':>7} {'cpu s':>6} {'faces':>6} "
            f"{'full->coarse mean/max %':>24} {'coarse->full mean/max %':>24} "
            f"{'nm edges':>8} {'nm verts':>8} {'bnd edges':>9} {'self-int':>8}"
        )
        print(header)
        print("-" * len(header))
        for spec in cases:
            name, n_faces, faces, inp, results = run_case(spec, args.cubist, work)
            print(
                f"{name:<20} {faces:>7} {'(input)':<20} {'':>7} {'':>6} {n_faces:>6} {'':>24} {'':>24} "
                f"{inp['nm_edges']:>8} {inp['nm_vertices']:>8} {inp['boundary_edges']:>9} {inp['self_intersecting']:>8}"
            )
            for method, wall, cpu, got, fm, fx, cm, cx, q in results:
                cpu_s = f"{cpu:6.2f}" if cpu is not None else f"{'':>6}"
                print(
                    f"{'':<20} {'':>7} {method:<20} {wall:7.3f} {cpu_s} {got:>6} "
                    f"{fm:>11.4f} / {fx:<10.4f} {cm:>11.4f} / {cx:<10.4f} "
                    f"{q['nm_edges']:>8} {q['nm_vertices']:>8} {q['boundary_edges']:>9} {q['self_intersecting']:>8}"
                )
            sys.stdout.flush()


if __name__ == "__main__":
    main()
