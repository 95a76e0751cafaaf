#!/usr/bin/env bash
# The Python module's tests: builds the wheel with maturin from PyPI in a fresh venv, installs
# it, and runs the pytest suite in crates/python/tests against the command line built from the
# same sources in the same profile (the tests compare the two bit for bit).
#
# The dev profile (the workspace's: dependencies at opt-level 3, our crates at 1) reuses what
# `cargo test` already compiled, where a release build of the extension would compile every
# dependency again (several minutes on two cores). `pip install ./crates/python` builds release.
set -euo pipefail
cd "$(dirname "$0")/.."

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 -m venv "$tmp/venv"
py="$tmp/venv/bin/python"
"$py" -m pip install --quiet --disable-pip-version-check -r crates/python/requirements-test.txt

cargo build --locked -p cubist
"$tmp/venv/bin/maturin" build --locked --profile dev --strip --quiet \
    -m crates/python/Cargo.toml -i "$py" -o "$tmp/wheels"
"$py" -m pip install --quiet --disable-pip-version-check --no-deps "$tmp"/wheels/cubist-*.whl

CUBIST_CLI="$PWD/target/debug/cubist" "$py" -m pytest -q crates/python/tests
