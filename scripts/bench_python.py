#!/usr/bin/env python3
"""What calling cubist from Python costs: `cubist.decimate` on numpy arrays against the Rust
library call on the same mesh, and against `fast_simplification.simplify` on the same arrays;
and the time of `import cubist`.

Three kinds of process, each started afresh and alternated round by round (the order reversed
every other round, so that the host's drift cancels):

* rust: the example `decimate_file IN OUT --faces N --repeat K`, which times the library call
  `cubist_decimate::decimate` alone (the mesh already read) and prints every call's time;
* cubist: this script as a worker, timing `cubist.decimate(V, F, faces=N)` K times on arrays
  read once by `cubist.load` (the same reader, so the same numbers): the conversions in and
  out, the history's coarse positions and the returned `History` are inside what is timed;
* fast-simplification: the same worker timing `fast_simplification.simplify(V, F,
  target_count=N)` on the same arrays.

Call 1 of a process is "cold" (it pays for the first touch of the memory it allocates, a
quarter of the time on this virtual machine), calls 2 to K "warm". The ratios are per round
(cold with cold, warm medians with warm medians), then summarised by their median and minimum.

Set-up (from the repository root; the module in release mode, as `pip install` builds it):
    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install maturin numpy fast-simplification==0.2.0
    /tmp/venv/bin/pip install ./crates/python
    cargo build --release -p cubist-decimate --example decimate_file
    /tmp/venv/bin/python scripts/bench_python.py --rounds 10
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

ROOT = Path(__file__).resolve().parent.parent
MESH = ROOT.parent / "shared" / "meshes" / "igea-loop-1m.ply"


def worker(method, arrays, faces, calls):
    """Times `calls` decimations by `method` on the arrays saved at `arrays`; prints JSON."""
    import numpy as np

    data = np.load(arrays)
    V, F = np.ascontiguousarray(data["V"]), np.ascontiguousarray(data["F"])
    if method == "cubist":
        import cubist

        def call():
            return cubist.decimate(V, F, faces=faces)
    else:
        import fast_simplification

        def call():
            return fast_simplification.simplify(V, F, target_count=faces)

    times, result = [], None
    for _ in range(calls):
        # The previous result is freed before the clock starts, as the example frees its own.
        result = None
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
    print(json.dumps({"calls": times, "faces": len(result[1])}))


def run_worker(method, arrays, faces, calls):
    cmd = [sys.executable, __file__, "--worker", method, str(arrays), str(faces), str(calls)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{method} worker failed: {proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_rust(example, mesh, out, faces, calls):
    cmd = [str(example), str(mesh), str(out), "--faces", str(faces), "--repeat", str(calls)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{example} failed: {proc.stderr}")
    line = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"calls": line["calls_seconds"], "faces": line["report"]["faces"]}


def import_seconds():
    """`import cubist` in a fresh interpreter, timed inside it (interpreter start-up excluded)."""
    code = "import time; t = time.perf_counter(); import cubist; print(time.perf_counter() - t)"
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def summary(values):
    return f"min {min(values):.3f}, median {statistics.median(values):.3f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", type=Path, default=MESH, help="default: %(default)s")
    ap.add_argument("--faces", type=int, default=5000, help="target face count (default: %(default)s)")
    ap.add_argument("--rounds", type=int, default=10, help="alternated rounds (default: %(default)s)")
    ap.add_argument("--calls", type=int, default=3, help="calls per process, at least 2 (default: %(default)s)")
    ap.add_argument(
        "--example",
        type=Path,
        default=Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "examples" / "decimate_file",
        help="the Rust timing binary (default: %(default)s)",
    )
    ap.add_argument("--worker", nargs=4, metavar=("METHOD", "ARRAYS", "FACES", "CALLS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        method, arrays, faces, calls = args.worker
        worker(method, arrays, int(faces), int(calls))
        return
    calls = max(args.calls, 2)

    import numpy as np

    import cubist

    imports = [import_seconds() for _ in range(args.rounds)]
    print(f"import cubist: {summary([s * 1e3 for s in imports])} ms ({args.rounds} fresh interpreters)")

    methods = ["rust", "cubist", "fast-simplification"]
    times = {m: [] for m in methods}
    with tempfile.TemporaryDirectory() as tmp:
        arrays = Path(tmp) / "arrays.npz"
        V, F = cubist.load(args.mesh)
        np.savez(arrays, V=V, F=F)
        print(f"{args.mesh.name}: {len(V)} vertices, {len(F)} faces -> {args.faces} faces, "
              f"{args.rounds} rounds of {calls} calls per process, RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'unset')}")
        for r in range(args.rounds):
            order = methods if r % 2 == 0 else methods[::-1]
            for m in order:
                if m == "rust":
                    got = run_rust(args.example, args.mesh, Path(tmp) / "rust.ply", args.faces, calls)
                else:
                    got = run_worker(m, arrays, args.faces, calls)
                times[m].append((got["calls"][0], statistics.median(got["calls"][1:]), got["faces"]))
            print(f"  round {r + 1}: " + ", ".join(f"{m} {times[m][-1][0]:.3f}/{times[m][-1][1]:.3f} s" for m in methods))
            sys.stdout.flush()

    print(f"{'method':<20} {'cold s':>22} {'warm s':>22} {'faces':>6}")
    for m in methods:
        cold, warm, faces = zip(*times[m])
        print(f"{m:<20} {summary(cold):>22} {summary(warm):>22} {faces[-1]:>6}")
    for a, b in (("cubist", "rust"), ("cubist", "fast-simplification")):
        for state, k in (("cold", 0), ("warm", 1)):
            ratios = [x[k] / y[k] for x, y in zip(times[a], times[b])]
            print(f"{a} / {b} {state}: median {statistics.median(ratios):.3f}, min {min(ratios):.3f}")


if __name__ == "__main__":
    main()
