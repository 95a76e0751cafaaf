"""Every function against the `cubist` command line on the same input and parameters: the
same crates and defaults, so the same bits."""

import json

import numpy as np
import pytest

import cubist
from conftest import PEBBLE, same_bits


def test_load_reads_what_the_cli_writes(cli, pebble, tmp_path):
    V, F = pebble
    assert V.dtype == np.float64 and V.shape == (10242, 3) and V.flags.c_contiguous
    assert F.dtype == np.int64 and F.shape == (20480, 3) and F.flags.c_contiguous
    for ext in ("obj", "ply", "stl"):
        cli("convert", PEBBLE, tmp_path / f"p.{ext}")
    V_obj, F_obj = cubist.load(tmp_path / "p.obj")
    assert same_bits(V_obj, V) and same_bits(F_obj, F)
    # STL stores single-precision corners per face, unshared.
    V_stl, F_stl = cubist.load(str(tmp_path / "p.stl"))
    assert F_stl.shape == F.shape
    assert np.array_equal(V_stl[F_stl], V[F].astype(np.float32).astype(np.float64))


def test_save_writes_the_cli_bytes(cli, pebble, tmp_path):
    V, F = pebble
    for ext in ("ply", "obj", "stl"):
        cli("convert", PEBBLE, tmp_path / f"cli.{ext}")
        cubist.save(tmp_path / f"py.{ext}", V, F.astype(np.int32))
        assert (tmp_path / f"py.{ext}").read_bytes() == (tmp_path / f"cli.{ext}").read_bytes(), ext


def test_clean_matches_the_cli(cli, tmp_path):
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [5, 5, 5]], dtype=np.float64)
    F = np.array([[0, 1, 2], [0, 2, 3], [2, 0, 1], [0, 0, 3], [0, 3, 1]], dtype=np.int64)
    cubist.save(tmp_path / "dirty.ply", V, F)
    cli("convert", tmp_path / "dirty.ply", tmp_path / "clean.ply", "--clean")
    V2, F2, report = cubist.clean(V, F)
    V_cli, F_cli = cubist.load(tmp_path / "clean.ply")
    assert same_bits(V2, V_cli) and same_bits(F2, F_cli)
    assert report == {"welded_vertices": 0, "degenerate_faces": 1, "duplicate_faces": 1, "unreferenced_vertices": 1}


def test_decimate_matches_the_cli(cli, pebble, tmp_path):
    V, F = pebble
    cli("decimate", PEBBLE, tmp_path / "c.ply", "--faces", "2000", "--history", tmp_path / "c.hist",
        "--report", tmp_path / "c.json")
    V2, F2, history = cubist.decimate(V, F, faces=2000)
    V_cli, F_cli = cubist.load(tmp_path / "c.ply")
    assert same_bits(V2, V_cli) and same_bits(F2, F_cli)
    history.save(tmp_path / "py.hist")
    assert (tmp_path / "py.hist").read_bytes() == (tmp_path / "c.hist").read_bytes()
    assert len(history) == 10242 - len(V2)
    assert (history.n_full_vertices, history.n_full_faces) == (10242, 20480)
    assert (history.n_coarse_vertices, history.n_coarse_faces) == (V2.shape[0], F2.shape[0])
    assert same_bits(history.coarse_positions, V2) and same_bits(history.coarse_faces, F2)
    cli_report = json.loads((tmp_path / "c.json").read_text())
    for key in ("input_faces", "faces", "vertices", "collapses", "max_error_rel", "stop", "rejected"):
        assert history.report[key] == cli_report[key], key


def test_decimate_options_match_the_cli(cli, pebble, tmp_path):
    V, F = pebble
    cli("decimate", PEBBLE, tmp_path / "c.ply", "--ratio", "0.05", "--no-polish", "--exact-greedy", "--lock-boundary")
    V2, F2, _ = cubist.decimate(V, F, ratio=0.05, polish=False, exact_greedy=True, lock_boundary=True)
    V_cli, F_cli = cubist.load(tmp_path / "c.ply")
    assert same_bits(V2, V_cli) and same_bits(F2, F_cli)


def test_stylize_matches_the_cli(cli, small, tmp_path):
    path, V, F = small
    cli("stylize", path, tmp_path / "s.ply", "--lambda", "0.4", "--nonnegative-weights", "--report", tmp_path / "s.json")
    S, report = cubist.stylize(V, F, lam=0.4, nonnegative_weights=True)
    assert same_bits(S, cubist.load(tmp_path / "s.ply")[0])
    cli_report = json.loads((tmp_path / "s.json").read_text())
    for key in ("iterations", "reldv", "energy", "energy_arap", "energy_cubeness", "converged", "pinned"):
        assert report[key] == cli_report[key], key
    assert report["converged"] and report["warnings"] == []


def test_stylize_controls_match_a_cli_config(cli, small, tmp_path):
    """Every kind of control of the `[stylize]` table, given as keywords and as TOML."""
    path, V, F = small
    n = len(V)
    lambda_map = np.linspace(0.1, 0.5, n)
    labels = (np.arange(n) % 3).astype(np.int64)
    toml = """
        [stylize]
        axis_weights = [1.0, 1.0, 0.5]
        orientation = { euler_deg = [0.0, 0.0, 30.0] }
        handles = [3, { nearest = [0.0, 0.0, 1.0] }]
        acceleration = { anderson = { m = 5 } }
        gauge = "centroid"
        max_iterations = 40

        [[stylize.regions]]
        select = { box = { min = [-2.0, -2.0, 0.0], max = [2.0, 2.0, 2.0] } }
        lambda = 0.0
        rings = 2

        [[stylize.regions]]
        select = { label = 1 }
        orientation = { matrix = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]] }
    """
    (tmp_path / "s.toml").write_text(toml)
    (tmp_path / "lambda.txt").write_text("".join(f"{float(x)!r}\n" for x in lambda_map))
    (tmp_path / "labels.txt").write_text("".join(f"{x}\n" for x in labels))
    cli("stylize", path, tmp_path / "s.ply", "--config", tmp_path / "s.toml", "--lambda", "0.3",
        "--lambda-map", tmp_path / "lambda.txt", "--labels", tmp_path / "labels.txt")
    S, report = cubist.stylize(
        V, F, lam=0.3,
        axis_weights=[1, 1, 0.5],
        orientation={"euler_deg": [0, 0, 30]},
        handles=[np.int64(3), {"nearest": (0.0, 0.0, 1.0)}],
        acceleration={"anderson": {"m": 5}},
        gauge="centroid",
        max_iterations=40,
        regions=[
            {"select": {"box": {"min": [-2, -2, 0], "max": [2, 2, 2]}}, "lambda": 0.0, "rings": 2},
            {"select": {"label": 1}, "orientation": np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])},
        ],
        lambda_map=lambda_map,
        labels=labels,
    )
    assert same_bits(S, cubist.load(tmp_path / "s.ply")[0])
    assert report["accelerated_steps"] > 0


@pytest.mark.parametrize("target", ["octahedron", {"normals": [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]}])
def test_stylize_targets_match_the_cli(cli, small, tmp_path, target):
    path, V, F = small
    text = f'target = "{target}"' if isinstance(target, str) else "target = { normals = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]] }"
    (tmp_path / "t.toml").write_text(text + "\nmax_iterations = 30\n")
    cli("stylize", path, tmp_path / "s.ply", "--config", tmp_path / "t.toml")
    S, _ = cubist.stylize(V, F, target=target, max_iterations=30)
    assert same_bits(S, cubist.load(tmp_path / "s.ply")[0])


def test_upsample_matches_the_cli(cli, pebble, tmp_path):
    V, F = pebble
    V2, F2, history = cubist.decimate(V, F, faces=1000)
    S, _ = cubist.stylize(V2, F2, lam=0.3, nonnegative_weights=True, max_iterations=50)
    history.save(tmp_path / "h.hist")
    cubist.save(tmp_path / "deformed.ply", S, F2)
    cli("upsample", "--history", tmp_path / "h.hist", "--coarse-deformed", tmp_path / "deformed.ply",
        tmp_path / "full.ply")
    V_cli, F_cli = cubist.load(tmp_path / "full.ply")
    assert same_bits(F_cli, F)
    full = cubist.upsample(history, V2, S)
    assert same_bits(full, V_cli)
    # A history read back holds no faces: they come with the call, and the rest positions
    # may come from the file.
    loaded = cubist.History.load(tmp_path / "h.hist")
    assert loaded.coarse_faces is None and loaded.report is None and len(loaded) == len(history)
    assert same_bits(cubist.upsample(loaded, None, S, F2.astype(np.int32)), V_cli)
    with pytest.raises(cubist.InputError, match="coarse_F"):
        cubist.upsample(loaded, V2, S)


def test_upsample_refinement_matches_the_cli(cli, pebble, tmp_path):
    V, F = pebble
    V2, F2, history = cubist.decimate(V, F, faces=1000)
    S, _ = cubist.stylize(V2, F2, lam=0.3, nonnegative_weights=True, max_iterations=50)
    history.save(tmp_path / "h.hist")
    cubist.save(tmp_path / "deformed.ply", S, F2)
    cli("upsample", "--history", tmp_path / "h.hist", "--coarse-deformed", tmp_path / "deformed.ply",
        tmp_path / "full.ply", "--refine", "3", "--lambda", "0.3")
    full = cubist.upsample(history, V2, S, refine=3, lam=0.3)
    assert same_bits(full, cubist.load(tmp_path / "full.ply")[0])


def _config(tmp_path, name):
    (tmp_path / name).write_text(
        f'[input]\npath = "{PEBBLE}"\n[output]\npath = "out-{name}.ply"\n'
        f'[cache]\ndir = "cache-{name}"\n[decimate]\ntarget_faces = 1000\n[stylize]\nlambda = 0.2\n'
    )
    return tmp_path / name


def test_run_matches_the_cli(cli, tmp_path):
    cli("run", _config(tmp_path, "cli.toml"), "--set", "stylize.lambda=0.3")
    report = cubist.run(_config(tmp_path, "py.toml"), stylize={"lambda": 0.3})
    expected = (tmp_path / "out-cli.toml.ply").read_bytes()
    assert (tmp_path / "out-py.toml.ply").read_bytes() == expected
    assert [s["stage"] for s in report["stages"]] == ["load", "clean", "decimate", "stylize", "upsample", "refine", "write"]
    assert all(s["cache"] != "hit" for s in report["stages"])
    # The same run again reads every stage from the cache; a dotted override recomputes
    # from the stylization on.
    again = cubist.run(str(_config(tmp_path, "py.toml")), **{"stylize.lambda": 0.3})
    assert {s["stage"]: s["cache"] for s in again["stages"]}["upsample"] == "hit"
    changed = cubist.run(_config(tmp_path, "py.toml"), stylize={"lambda": 0.35})
    caches = {s["stage"]: s["cache"] for s in changed["stages"]}
    assert caches["decimate"] == "hit" and caches["stylize"] != "hit"


def test_run_takes_a_dict(cli, tmp_path, monkeypatch):
    cli("run", _config(tmp_path, "cli.toml"), "--until", "stylize")
    monkeypatch.chdir(tmp_path)
    config = {
        "input": {"path": str(PEBBLE)},
        "output": {"path": "out-dict.ply"},
        "cache": {"dir": "cache-cli.toml"},
        "decimate": {"target_faces": 1000},
        "stylize": {"lambda": 0.2},
    }
    report = cubist.run(config, until="stylize")
    # Same parameters, same cache: the dict's run finds the command line's entries.
    assert {s["stage"]: s["cache"] for s in report["stages"]}["stylize"] == "hit"
    with pytest.raises(cubist.InputError, match="lamda"):
        cubist.run(config, stylize={"lamda": 0.3})
    with pytest.raises(cubist.InputError, match="until"):
        cubist.run(config, until="polish")
