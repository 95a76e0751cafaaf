#!/usr/bin/env bash
# The evidence behind the pipeline's default `stylize.acceleration = { anderson = { m = 5 } }`:
# decimates every shared mesh to 2k, 5k and 20k faces and stylizes each coarse mesh as the
# pipeline does (negative cotangent weights counted as zero), once with the reference's plain
# iteration and once accelerated, printing iterations and final energies side by side.
#
#     cargo build --release -p cubist-decimate --example decimate_file
#     cargo build --release -p cubist-stylize --example stylize_file
#     scripts/accelerated_coarse.sh [WORK_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
meshes="$root/../shared/meshes"
work="${1:-$root/target/accelerated_coarse}"
bin="$root/target/release/examples"
mkdir -p "$work"
summary='import sys, json; r = json.load(sys.stdin); print(r["iterations"], "%.7f" % r["energy"], r["converged"])'
printf '%-20s %6s | %-26s | %-26s | %7s %9s\n' mesh faces "plain: its. energy conv." "anderson: its. energy conv." ratio "energy"
for mesh in spot.obj bumpy.obj cactus.obj fandisk.obj kleinBottle.obj rocker-arm.obj stanford-bunny.obj igea.ply igea-loop-1m.ply; do
    for n in 2000 5000 20000; do
        coarse="$work/${mesh%.*}-$n.ply"
        [ -f "$coarse" ] || "$bin/decimate_file" "$meshes/$mesh" "$coarse" --faces "$n" >/dev/null
        plain=$("$bin/stylize_file" "$coarse" 'nonnegative_weights = true' | python3 -c "$summary")
        fast=$("$bin/stylize_file" "$coarse" $'nonnegative_weights = true\nacceleration = { anderson = { m = 5 } }' |
            python3 -c "$summary")
        python3 -c 'import sys
mesh, n, plain, fast = sys.argv[1:]
(pi, pe, _), (ai, ae, _) = plain.split(), fast.split()
print("%-20s %6s | %-26s | %-26s | %6.1fx %+8.4f%%" % (mesh, n, plain, fast, int(pi) / int(ai), (float(ae) - float(pe)) / float(pe) * 100))' \
            "$mesh" "$n" "$plain" "$fast"
    done
done
