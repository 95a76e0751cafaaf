#!/usr/bin/env python3
"""What a large collection costs on a Slurm cluster, from measured runs of one scan.

Runs `cubist run CONFIG` cold (each run with its own empty cache) RUNS times under
`/usr/bin/time -v`, reads each run's `--report` (wall and CPU per stage) and the cache folder
it filled (bytes per stage entry), and prints the per-scan figures and the cost of SCANS such
scans on N nodes of CORES cores, with the shared filesystem's bandwidth as the stated limit.

    scripts/scale_on_paper.py --cubist target/release/cubist --config configs/igea-1m.toml

The numbers in docs/many-scans.md ("Scale on paper") come from this command.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile


def measure(cubist, config, work):
    cache = os.path.join(work, "cache")
    out = os.path.join(work, "out.ply")
    report = os.path.join(work, "run.json")
    cmd = [
        "/usr/bin/time", "-v", cubist, "run", config, "-q",
        "--set", f'cache.dir="{cache}"', "--set", f'output.path="{out}"', "--report", report,
    ]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"cubist run failed:\n{p.stderr}")
    peak_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))
    with open(report) as f:
        r = json.load(f)
    stage_bytes = {}
    for slot in sorted(os.listdir(cache)):
        d = os.path.join(cache, slot)
        stage_bytes[slot] = sum(
            os.path.getsize(os.path.join(d, e)) for e in os.listdir(d) if e.endswith(".entry")
        )
    stage_bytes["output"] = os.path.getsize(out)
    return {
        "wall_s": r["wall_s"],
        "cpu_s": r["cpu_s"],
        "peak_bytes": peak_kb * 1024,
        "stages": {s["stage"]: s["wall_s"] for s in r["stages"]},
        "faces": max(s["counts"]["faces_out"] or 0 for s in r["stages"]),
        "bytes": stage_bytes,
    }


def hours(s):
    return f"{s / 3600:.1f} h" if s >= 3600 else f"{s / 60:.0f} min"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cubist", default="target/release/cubist")
    ap.add_argument("--config", default="configs/igea-1m.toml")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--scans", type=int, default=10_000)
    ap.add_argument("--cores", type=int, default=2, help="cores per node")
    ap.add_argument("--nodes", default="1,10,100")
    ap.add_argument("--node-mem-gib", type=float, default=24.0, help="memory per node")
    ap.add_argument("--fs-gbps", default="1,10,100", help="shared filesystem write bandwidths, GB/s")
    args = ap.parse_args()

    runs = []
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory() as work:
            runs.append(measure(args.cubist, args.config, work))
    wall = statistics.median(r["wall_s"] for r in runs)
    cpu = statistics.median(r["cpu_s"] for r in runs)
    peak = max(r["peak_bytes"] for r in runs)
    written = runs[0]["bytes"]
    total_bytes = sum(written.values())
    print(f"input faces: {runs[0]['faces']:,}; {args.runs} cold runs")
    print(f"wall per scan: min {min(r['wall_s'] for r in runs):.2f} s, median {wall:.2f} s; "
          f"CPU median {cpu:.2f} s; peak RSS max {peak / 2**20:.0f} MiB")
    print("stage wall, median s: " + ", ".join(
        f"{k} {statistics.median(r['stages'][k] for r in runs):.2f}" for k in runs[0]["stages"]))
    print("bytes written per scan: " + ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in written.items())
          + f"; total {total_bytes / 1e6:.1f} MB")

    # A scan uses about cpu/wall cores; tasks per node are bounded by cores and by memory.
    cores_per_scan = max(1.0, cpu / wall)
    by_cores = max(1, int(args.cores / cores_per_scan))
    by_mem = max(1, int(args.node_mem_gib * 2**30 * 0.9 / peak))
    per_node = min(by_cores, by_mem)
    # Running `per_node` scans at once on `cores` cores: each takes cpu * per_node / cores
    # when the node is CPU-bound, never less than its measured wall time.
    scan_s = max(wall, cpu * per_node / args.cores)
    print()
    print(f"{per_node} scan(s) at once per {args.cores}-core node "
          f"(cores allow {by_cores}, {args.node_mem_gib:g} GiB allows {by_mem}), {scan_s:.1f} s each")
    print()
    gbps = [float(x) for x in args.fs_gbps.split(",")]
    print("| nodes | wall for {:,} scans | core-hours | write rate needed | bound by |".format(args.scans))
    print("|---|---|---|---|---|")
    for n in [int(x) for x in args.nodes.split(",")]:
        tasks = n * per_node
        compute_s = args.scans / tasks * scan_s
        rate = total_bytes / scan_s * tasks  # bytes/s while all tasks write
        fs_s = args.scans * total_bytes / (gbps[0] * 1e9)
        limit = f"filesystem at {gbps[0]:g} GB/s" if fs_s > compute_s else "CPU"
        core_h = args.scans * cpu / 3600
        print(f"| {n} | {hours(max(compute_s, fs_s))} | {core_h:.1f} | {rate / 1e9:.2f} GB/s | {limit} |")
    print()
    for g in gbps:
        tasks = g * 1e9 * scan_s / total_bytes
        print(f"a {g:g} GB/s filesystem saturates at {tasks:.0f} concurrent tasks "
              f"({tasks / per_node:.0f} nodes)")


if __name__ == "__main__":
    main()
