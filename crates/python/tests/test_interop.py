"""Working beside other Python code: trimesh, threads, Ctrl-C."""

import _thread
import threading
import time

import numpy as np
import pytest
import trimesh

import cubist
from conftest import PEBBLE, same_bits


def _interrupted(call, after):
    """Runs `call` with Ctrl-C pressed `after` seconds in; returns how long it took to raise
    KeyboardInterrupt."""
    timer = threading.Timer(after, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        call()
    stopped = time.perf_counter() - start
    timer.join()
    return stopped

# A stylization of the whole pebble (10,242 vertices) that runs long enough to watch: every
# outer iteration, no early stop.
LONG = {"reldv_tolerance": 1e-12, "max_iterations": 50}


def test_trimesh_round_trip(small):
    path, V, F = small
    scan = trimesh.load(path, process=False)
    S, report = cubist.stylize(scan.vertices, scan.faces, lam=0.3)
    cubic = trimesh.Trimesh(S, F, process=False)
    assert cubic.vertices.shape == V.shape and np.array_equal(cubic.faces, F)
    assert cubic.is_watertight and cubic.volume > 0
    assert report["converged"]
    # cubist's double-precision PLY read back by trimesh, bit for bit.
    cubist.save(path.parent / "cubic.ply", cubic.vertices, cubic.faces)
    back = trimesh.load(path.parent / "cubic.ply", process=False)
    assert same_bits(np.ascontiguousarray(back.vertices), S) and np.array_equal(back.faces, F)


def test_the_readme_example(tmp_path):
    scan = trimesh.load(PEBBLE, process=False)
    V2, F2, history = cubist.decimate(scan.vertices, scan.faces, faces=1000)
    S, report = cubist.stylize(V2, F2, lam=0.3, nonnegative_weights=True, acceleration={"anderson": {"m": 5}})
    cubic = trimesh.Trimesh(cubist.upsample(history, V2, S), scan.faces, process=False)
    assert report["converged"] and cubic.is_watertight
    # Cubic: the area facing along an axis grows well beyond the round input's.
    aligned = np.abs(cubic.face_normals).max(axis=1) > np.cos(np.radians(10))
    before = np.abs(scan.face_normals).max(axis=1) > np.cos(np.radians(10))
    assert cubic.area_faces[aligned].sum() > 2 * scan.area_faces[before].sum()


def test_the_gil_is_released_during_a_stylization(pebble):
    V, F = pebble
    result = {}
    # Four times the long run, so that it lasts well beyond the 0.2 s below on a fast host.
    longer = dict(LONG, max_iterations=4 * LONG["max_iterations"])

    def work():
        start = time.perf_counter()
        result["report"] = cubist.stylize(V, F, **longer)[1]
        result["seconds"] = time.perf_counter() - start

    worker = threading.Thread(target=work)
    ticks = 0
    worker.start()
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert result["report"]["iterations"] == longer["max_iterations"]
    # With the GIL held for the whole call this thread would wake up about once; released,
    # it wakes up every millisecond or so (at least a fifth as often on a loaded machine).
    assert result["seconds"] > 0.2, result
    assert ticks > 0.2 * result["seconds"] / 0.001, (ticks, result)


def test_ctrl_c_stops_a_stylization_at_the_next_iteration(pebble):
    V, F = pebble
    # Timed warm (a second call), so that the interrupt lands inside the call it is aimed at.
    full = cubist.stylize(V, F, **LONG)
    start = time.perf_counter()
    cubist.stylize(V, F, **LONG)
    whole = time.perf_counter() - start
    assert full[1]["iterations"] == LONG["max_iterations"]
    # Ctrl-C a tenth of the way through.
    stopped = _interrupted(lambda: cubist.stylize(V, F, **LONG), whole / 10)
    assert stopped < whole / 2, (stopped, whole)
    # The module keeps working afterwards.
    assert same_bits(cubist.stylize(V, F, **LONG)[0], full[0])


def test_ctrl_c_stops_a_pipeline_run_and_caches_nothing_partial(tmp_path):
    config = {
        "input": {"path": str(PEBBLE)},
        "output": {"path": str(tmp_path / "out.ply")},
        "cache": {"dir": str(tmp_path / "cache")},
        "decimate": {"target_faces": 1000},
        "refine": {"iterations": 60, "tolerance": 1e-12},
    }
    cubist.run(config)
    expected = (tmp_path / "out.ply").read_bytes()
    (tmp_path / "out.ply").unlink()
    # Timed warm: every stage but the full-resolution refinement (and the write) from the cache.
    start = time.perf_counter()
    cubist.run(config, from_stage="refine")
    whole = time.perf_counter() - start
    (tmp_path / "out.ply").unlink()
    stopped = _interrupted(lambda: cubist.run(config, from_stage="refine"), whole / 10)
    assert stopped < whole / 2, (stopped, whole)
    assert not (tmp_path / "out.ply").exists()
    # The interrupted refinement left the first run's entry as it was: read back, it gives
    # the same bytes.
    report = cubist.run(config)
    assert {s["stage"]: s["cache"] for s in report["stages"]}["refine"] == "hit"
    assert (tmp_path / "out.ply").read_bytes() == expected


def test_results_are_plain_writeable_arrays(pebble):
    V, F = pebble
    V2, F2, history = cubist.decimate(V, F, faces=500)
    for a in (V2, F2, history.coarse_positions, history.coarse_faces):
        assert a.flags.c_contiguous and a.flags.writeable and a.flags.aligned
    V2 += 1.0  # owned memory: nothing else sees it
    assert not same_bits(V2, history.coarse_positions)


def test_warnings_are_issued(small):
    _, V, F = small
    with pytest.warns(UserWarning, match="did not converge"):
        _, report = cubist.stylize(V, F, max_iterations=2)
    assert len(report["warnings"]) == 1 and not report["converged"]
    with pytest.warns(UserWarning) as record:
        _, report = cubist.stylize(V, F, lam=3.0, max_iterations=2)
    messages = [str(w.message) for w in record]
    assert any(m.startswith("lambda 3 is above 2") for m in messages), messages
    assert messages == report["warnings"]
