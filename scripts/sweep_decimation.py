#!/usr/bin/env python3
"""Compare cubist's decimation with pymeshlab's over a range of face targets on one mesh.

At a few hundred faces a single target is a lottery: a few collapses more or less change which
features survive, and the ratio of the two methods' distances swings by 10% between nearby
targets (rocker-arm: cubist's coarse->full mean is 7-10% worse than pymeshlab's at 201 and 210
faces, 1-2% better at 190 and 230). A change to the decimator should be judged by its
ratios to pymeshlab over many targets, which this prints: per target the four distances of
`compare_decimation.py` (full->coarse and coarse->full, mean and max, percent of the diagonal)
for cubist and their ratios to pymeshlab's, then the geometric mean of each ratio over all
targets (below 1: cubist is closer to the input) and the self-intersecting faces cubist made.

Extra arguments after `--` go to the cubist binary, so variants can be compared without
rebuilding:

    cargo build --release -p cubist-decimate --example decimate_file
    .venv/bin/python scripts/sweep_decimation.py ../shared/meshes/rocker-arm.obj \\
        --targets 120,140,160,180,190,195,201,205,210,220,230,245,260,280,300,330,360,400,500,600
    .venv/bin/python scripts/sweep_decimation.py ../shared/meshes/rocker-arm.obj -- --min-quality 0.05

pymeshlab's results are cached by (input, target) in `--work` (default: `cubist-sweep` in the
temporary directory), since they do not change between variants.
"""

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

from compare_decimation import default_cubist, hausdorff, load, pymeshlab_decimate, quality


def distances(src, out, n_faces):
    (fm, fx), (cm, cx) = hausdorff(src, out, max(n_faces, 100_000))
    return [fm, fx, cm, cx]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh", help="input mesh")
    ap.add_argument("--targets", help="comma-separated face counts (default: 0.6%%..3%% of the input's faces)")
    ap.add_argument("--cubist", default=default_cubist(), help="binary taking IN OUT --faces N (default: %(default)s)")
    ap.add_argument(
        "--work",
        default=str(Path(tempfile.gettempdir()) / "cubist-sweep"),
        help="directory for the input copy and pymeshlab's cache (default: %(default)s)",
    )
    argv = sys.argv[1:]
    split = argv.index("--") if "--" in argv else len(argv)
    args = ap.parse_args(argv[:split])
    flags = argv[split + 1 :]

    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    mesh = Path(args.mesh)
    ms = load(mesh)
    ms.meshing_remove_unreferenced_vertices()
    n_faces = ms.current_mesh().face_number()
    src = work / f"{mesh.stem}-input.ply"
    if not src.exists():
        ms.save_current_mesh(str(src), binary=True)
    if args.targets:
        targets = [int(t) for t in args.targets.split(",")]
    else:
        targets = sorted({round(p / 1000 * n_faces) for p in (6, 8, 9, 10, 11, 12, 15, 20, 30)})

    cache_path = work / "pymeshlab.json"
    cache = json.loads(cache_path.read_text()) if cache_path.exists() else {}
    log_ratio = [0.0] * 4
    self_intersecting = 0
    if flags:
        print(f"cubist flags: {' '.join(flags)}")
    print(f"{'target':>7} {'cubist f->c mean/max, c->f mean/max %':>40} {'ratio to pymeshlab':>28}")
    with tempfile.TemporaryDirectory() as tmp:
        for t in targets:
            key = f"{src.resolve()}:{t}"
            if key not in cache:
                pm = load(src)
                pymeshlab_decimate(pm, t)
                out = Path(tmp) / f"pymeshlab-{t}.ply"
                pm.save_current_mesh(str(out), binary=True)
                cache[key] = distances(src, out, n_faces)
                cache_path.write_text(json.dumps(cache, indent=1))
            out = Path(tmp) / f"cubist-{t}.ply"
            proc = subprocess.run(
                [args.cubist, str(src), str(out), "--faces", str(t), *flags], capture_output=True, text=True
            )
            if proc.returncode != 0:
                sys.exit(f"cubist failed on {src} at {t} faces: {proc.stderr}")
            ours = distances(src, out, n_faces)
            self_intersecting += quality(out)["self_intersecting"]
            ratios = [a / b for a, b in zip(ours, cache[key])]
            for i, r in enumerate(ratios):
                log_ratio[i] += math.log(r)
            print(
                f"{t:>7} {' '.join(f'{d:9.4f}' for d in ours)} {' '.join(f'{r:6.3f}' for r in ratios)}"
                + ("  (all <= 1)" if all(r <= 1.0 for r in ratios) else "")
            )
            sys.stdout.flush()
    g = [math.exp(x / len(targets)) for x in log_ratio]
    print(
        f"geometric mean of the ratios over {len(targets)} targets: full->coarse {g[0]:.3f} / {g[1]:.3f}, "
        f"coarse->full {g[2]:.3f} / {g[3]:.3f}; self-intersecting faces made by cubist: {self_intersecting}"
    )


if __name__ == "__main__":
    main()
