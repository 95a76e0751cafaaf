"""Fixtures: the `cubist` command line to compare against, and the small meshes."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import cubist

REPO = Path(__file__).resolve().parents[3]
PEBBLE = REPO / "data" / "creature.ply"


def _cli_path() -> Path:
    """The command line built from the same sources as the module: `CUBIST_CLI`, or the
    release build, or the debug build of the workspace."""
    if "CUBIST_CLI" in os.environ:
        return Path(os.environ["CUBIST_CLI"])
    for profile in ("release", "debug"):
        path = REPO / "target" / profile / "cubist"
        if path.exists():
            return path
    return REPO / "target" / "release" / "cubist"


@pytest.fixture(scope="session")
def cli():
    """Runs `cubist ARGS...` quietly and fails the test with its standard error if it fails."""
    path = _cli_path()
    if not path.exists():
        pytest.fail(f"{path} does not exist: build it with `cargo build --release -p cubist` or set CUBIST_CLI")

    def run(*args):
        done = subprocess.run([str(path), "--quiet", *map(str, args)], capture_output=True, text=True)
        assert done.returncode == 0, f"cubist {' '.join(map(str, args))} failed:\n{done.stderr}"
        return done

    return run


@pytest.fixture(scope="session")
def pebble():
    """The demo creature (20,480 faces) as (V, F)."""
    return cubist.load(PEBBLE)


@pytest.fixture(scope="session")
def small(tmp_path_factory):
    """The demo creature decimated to 500 faces by the command line: (path, V, F)."""
    path = tmp_path_factory.mktemp("small") / "creature-500.ply"
    binary = _cli_path()
    subprocess.run([str(binary), "--quiet", "decimate", str(PEBBLE), str(path), "--faces", "500"], check=True)
    V, F = cubist.load(path)
    return path, V, F


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two arrays have the same shape, dtype and bytes."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
