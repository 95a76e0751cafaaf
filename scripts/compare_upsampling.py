#!/usr/bin/env python3
"""Quality of the pipeline (decimate to N faces, stylize, upsample) against stylizing the full
mesh directly.

For each mesh and N, `cubist-upsample`'s `compare` example writes the direct result (cached)
and the pipeline result, which share the full mesh's connectivity. This script then reports:
- Hausdorff distance between the two surfaces, mean and max over both directions (pymeshlab,
  vertex + face sampling), in percent of the direct result's bounding-box diagonal;
- the fraction of faces whose normal differs by more than 30 degrees from its direct-run
  counterpart ("flips");
- cubeness of both: the area fraction of faces within 5 degrees of an axis-aligned normal.
Targets at N = 20k: mean < 0.5 %, max < 3 %, flips < 0.1 %, cubeness within 5 % (relative).

The stylization is defined only up to a translation per component. By default every run fixes
each component's area-weighted mean (`--gauge centroid`, cubist_stylize::Gauge::Centroid); with
`--gauge pinned` each pins the first corner of its mesh's first face (the reference's gauge),
and the coarse mesh's first face is another one. The script also reports the Hausdorff
distance after translating the pipeline's result onto the direct one's vertex centroid
("aligned"). The targets are checked on the raw distances. The coarse run counts negative
cotangent weights as zero as the pipeline's configs do (`--coarse-weights signed` to keep
them; the refinement does the same, as the pipeline's does); "cube coarse" is the stylized
coarse mesh's own cubeness.

What is compared, by default: the pipeline as `cubist run` runs it (Anderson acceleration;
`--acceleration none` for the reference's plain iteration everywhere) against the direct
stylization run to convergence (`--direct-tol`, default 1e-5): stopped at the reference's 1e-3
the direct run on the bunny is still forming facets, 2.9 % of its faces away from where it
converges, which is more than the targets allow the pipeline. `--refine N` refines with at most
N full-resolution iterations, stopping once reldV < `--refine-tol` (default the upsampler's
1e-4).

Set-up (from the repository root):
    python3 -m venv .venv && .venv/bin/pip install -r scripts/requirements.txt
    CARGO_TARGET_DIR=/work/target-upsample cargo build --release -p cubist-upsample --example compare
    .venv/bin/python scripts/compare_upsampling.py --example /work/target-upsample/release/examples/compare
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pymeshlab

from meshmetrics import hausdorff_both_ways

ROOT = Path(__file__).resolve().parent.parent
MESHES = ["bumpy.obj", "rocker-arm.obj", "stanford-bunny.obj"]
SIZES = [2000, 5000, 20000]
TARGETS = {"mean": 0.5, "max": 3.0, "flips": 0.1, "cubeness_rel": 5.0}


def load(path):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    m = ms.current_mesh()
    return m.vertex_matrix(), m.face_matrix()


def face_normals(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    area2 = np.linalg.norm(n, axis=1)
    unit = n / np.where(area2 > 0, area2, 1.0)[:, None]
    return unit, 0.5 * area2


def cubeness(v, f):
    unit, area = face_normals(v, f)
    aligned = np.abs(unit).max(axis=1) >= np.cos(np.radians(5.0))
    return float(area[aligned].sum() / area.sum())


def flips(va, vb, f):
    na, _ = face_normals(va, f)
    nb, _ = face_normals(vb, f)
    return float(np.mean((na * nb).sum(axis=1) < np.cos(np.radians(30.0))))


def hausdorff(a_path, b_path, samples):
    """Mean and max of both one-sided distances, in percent of b's bounding-box diagonal."""
    both = hausdorff_both_ways(a_path, b_path, samples, diagonal_of=1)
    return max(m for m, _ in both), max(x for _, x in both)


def translated_copy(src, dst, offset):
    """Writes `src` moved by `offset` to `dst` (pymeshlab keeps the faces as they are)."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(src))
    m = ms.current_mesh()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=m.vertex_matrix() + offset, face_matrix=m.face_matrix()))
    ms.save_current_mesh(str(dst), binary=True, save_vertex_normal=False)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--example", default=str(ROOT / "target/release/examples/compare"))
    ap.add_argument("--meshes-dir", default=str(ROOT.parent / "shared/meshes"))
    ap.add_argument("--out", default=str(ROOT / "target/compare_upsampling"))
    ap.add_argument("--mesh", action="append", help="mesh file name (repeatable); default: the three")
    ap.add_argument("--size", action="append", type=int, help="coarse face count (repeatable)")
    ap.add_argument("--transform", default="kept", choices=["kept", "refit"])
    ap.add_argument("--refine", type=int, default=0, help="refine_iterations")
    ap.add_argument("--gauge", default="centroid", choices=["centroid", "pinned"])
    ap.add_argument("--coarse-weights", default="nonnegative", choices=["nonnegative", "signed"])
    ap.add_argument("--direct-tol", type=float, default=1e-5, help="reldv_tolerance of the direct run")
    ap.add_argument("--refine-tol", type=float, help="reldv_tolerance of the refinement (default 1e-4)")
    ap.add_argument("--acceleration", default="anderson", choices=["none", "anderson"])
    args = ap.parse_args()
    out = Path(args.out)
    rows = []
    for mesh in args.mesh or MESHES:
        for n in args.size or SIZES:
            cmd = [args.example, str(Path(args.meshes_dir) / mesh), str(n), str(out), args.transform, str(args.refine),
                   "--gauge", args.gauge, "--coarse-weights", args.coarse_weights,
                   "--acceleration", args.acceleration]
            for flag, value in (("--direct-tol", args.direct_tol), ("--refine-tol", args.refine_tol)):
                if value is not None:
                    cmd += [flag, repr(value)]
            res = subprocess.run(cmd, capture_output=True, text=True)
            if res.returncode != 0:
                print(f"{mesh} {n}: compare failed:\n{res.stderr}", file=sys.stderr)
                continue
            info = json.loads(res.stdout.strip().splitlines()[-1])
            stem = Path(mesh).stem
            piped, direct = Path(info["pipeline"]), Path(info["direct"])
            vp, fp = load(piped)
            vd, fd = load(direct)
            assert np.array_equal(fp, fd), "the pipeline keeps the full mesh's faces"
            samples = max(len(fd), 100_000)
            h_mean, h_max = hausdorff(piped, direct, samples)
            aligned = piped.with_name(piped.stem + "-aligned.ply")
            translated_copy(piped, aligned, vd.mean(axis=0) - vp.mean(axis=0))
            a_mean, a_max = hausdorff(aligned, direct, samples)
            cp, cd = cubeness(vp, fp), cubeness(vd, fd)
            rows.append(dict(mesh=stem, n=n, h_mean=h_mean, h_max=h_max, a_mean=a_mean, a_max=a_max,
                             flips=100 * flips(vp, vd, fp),
                             cube_p=cp, cube_d=cd, cube_rel=100 * abs(cp - cd) / max(cd, 1e-12),
                             cube_c=info["cubeness_coarse"],
                             t_up=info["t_upsample"]))
    print(f"{'mesh':16} {'N':>6} {'H mean %':>9} {'H max %':>8} {'aligned':>8} {'al. max':>8} {'flips %':>8} "
          f"{'cube pipe':>9} {'cube dir':>8} {'dcube %':>8} {'cube coarse':>11} {'upsample s':>10}")
    failed = False
    for r in rows:
        ok = ""
        if r["n"] == 20000:
            checks = [r["h_mean"] < TARGETS["mean"], r["h_max"] < TARGETS["max"],
                      r["flips"] < TARGETS["flips"], r["cube_rel"] < TARGETS["cubeness_rel"]]
            ok = "  ok" if all(checks) else "  MISSES TARGET"
            failed |= not all(checks)
        print(f"{r['mesh']:16} {r['n']:6} {r['h_mean']:9.3f} {r['h_max']:8.3f} {r['a_mean']:8.3f} {r['a_max']:8.3f} "
              f"{r['flips']:8.3f} "
              f"{r['cube_p']:9.3f} {r['cube_d']:8.3f} {r['cube_rel']:8.1f} {r['cube_c']:11.3f} {r['t_up']:10.3f}{ok}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
