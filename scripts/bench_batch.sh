#!/usr/bin/env bash
# Batch throughput and overhead (see crates/cli/examples/bench_batch.rs): `cubist batch --jobs 2`
# over 16 scans of 20k-270k faces against `cubist run` on each in turn, alternated rounds from
# empty caches, and an up-to-date rerun of 100 small scans.
#   scripts/bench_batch.sh [--rounds N] [--dir DIR]     throughput and overhead
#   scripts/bench_batch.sh --calibrate                  fit of the per-scan peak memory estimate
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -p cubist --bin cubist --example bench_batch
exec target/release/examples/bench_batch "$@"
