#!/usr/bin/env bash
# Smoke test of the Python comparison scripts: builds their venv from scripts/requirements.txt,
# builds the release decimation example they call, runs the decimation comparison on the
# shipped demo mesh, checking that every method produced a row, checks that the Hausdorff
# measure gives the same numbers twice, and runs bench.py's cheapest comparison (the demo job,
# one round) into a temporary directory.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r scripts/requirements.txt

cargo build --release --locked -p cubist-decimate --example decimate_file

out=$(.venv/bin/python scripts/compare_decimation.py --case data/creature.ply:2000)
echo "$out"
for method in cubist fast-simplification pymeshlab; do
    if ! grep -qE "^ +$method +[0-9]" <<<"$out"; then
        echo "compare_decimation.py printed no row for $method" >&2
        exit 1
    fi
done
if ! grep -qE "time: cold [0-9.]+, warm [0-9.]+" <<<"$out"; then
    echo "compare_decimation.py printed no cold and warm time ratio" >&2
    exit 1
fi
# The Hausdorff measure is reproducible: the same pair measured twice in one script gives the
# same numbers (MeshLab's sampler is process-wide; see meshmetrics.py).
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
target/release/examples/decimate_file data/creature.ply "$tmp/creature-500.ply" --faces 500 >/dev/null
(cd scripts && ../.venv/bin/python - "$tmp/creature-500.ply" <<'PY'
import sys
from meshmetrics import hausdorff_both_ways
first, second = (hausdorff_both_ways("../data/creature.ply", sys.argv[1], 20000) for _ in range(2))
assert first == second, f"the same pair measured {first} and then {second}"
assert all(mean > 0 and peak >= mean for mean, peak in first), first
PY
)
# bench.py plans every comparison, and one round of the demo job goes end to end: built,
# timed, and written as a document with the demo's table and a JSON file with one sample.
plan=$(.venv/bin/python scripts/bench.py --quick --dry-run)
for comparison in decimation stylize upsample io pipeline scaling batch demo; do
    if ! grep -q "^run $comparison: " <<<"$plan"; then
        echo "bench.py --dry-run planned no $comparison" >&2
        exit 1
    fi
done
.venv/bin/python scripts/bench.py --quick --only demo --rounds 1 --out "$tmp/bench"
if ! grep -q '^## The demo job' "$tmp/bench/benchmarks.md" || grep -q 'Failed' "$tmp/bench/benchmarks.md"; then
    echo "bench.py wrote no demo table:" >&2
    cat "$tmp/bench/benchmarks.md" >&2
    exit 1
fi
.venv/bin/python - "$tmp/bench/benchmarks.json" <<'PY'
import json, sys
raw = json.load(open(sys.argv[1]))
demo = raw["comparisons"]["demo"]
assert demo["status"] == "ok", demo
assert len(demo["raw"]["wall_s"]["samples"]) == 1, demo["raw"]["wall_s"]
assert raw["machine"]["cores"] >= 1 and raw["git"]["commit"], raw["machine"]
PY
echo "scripts: 3 passed, 0 failed"
