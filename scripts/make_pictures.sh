#!/usr/bin/env bash
# Regenerates the pictures in docs/targets/ (the README's before/after and docs/targets.md's
# table): the demo creature under each target config, rendered at 240x240.
#   scripts/make_pictures.sh            (from the repository root; builds cubist in release)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p cubist
cubist=target/release/cubist
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$cubist" render -q data/creature.ply docs/targets/input.png --size 240x240
for name in demo:cubic octahedron rhombic_dodecahedron dodecahedron icosahedron regions; do
    config=${name%%:*}
    picture=${name#*:}
    "$cubist" run -q "configs/$config.toml" --set "output.path=\"$out/$picture.ply\"" \
        --set "cache.dir=\"$out/cache\"" --set "report.preview=\"$out/$picture-preview.png\""
    "$cubist" render -q "$out/$picture.ply" "docs/targets/$picture.png" --size 240x240
done
