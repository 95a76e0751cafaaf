#!/usr/bin/env bash
# Smoke test of the Python comparison scripts: builds their venv from scripts/requirements.txt,
# builds the release decimation example they call, and runs the decimation comparison on the
# shipped demo mesh, checking that every method produced a row.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r scripts/requirements.txt

cargo build --release --locked -p cubist-decimate --example decimate_file

out=$(.venv/bin/python scripts/compare_decimation.py --case data/pebble.ply:2000)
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
echo "scripts: 1 passed, 0 failed"
