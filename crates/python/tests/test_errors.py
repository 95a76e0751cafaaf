"""Bad arrays, parameters and files raise clear exceptions naming the argument or file."""

import numpy as np
import pytest

import cubist
from conftest import PEBBLE


@pytest.fixture()
def tetra():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int64)
    return V, F


def test_the_exception_hierarchy():
    assert issubclass(cubist.InputError, cubist.CubistError) and issubclass(cubist.InputError, ValueError)
    assert issubclass(cubist.FileError, cubist.CubistError) and issubclass(cubist.FileError, OSError)
    assert cubist.InputError.__module__ == "cubist"


@pytest.mark.parametrize("function", ["save", "decimate", "stylize", "clean"])
def test_each_function_checks_its_arrays(tetra, tmp_path, function):
    V, F = tetra

    def call(V, F):
        if function == "save":
            return cubist.save(tmp_path / "x.ply", V, F)
        if function == "decimate":
            return cubist.decimate(V, F, faces=2)
        return getattr(cubist, function)(V, F)

    cases = [
        (V.astype(np.float32), F, r"V must have dtype float64, got float32 \(pass V.astype\(numpy.float64\)\)"),
        (V, F.astype(np.float64), r"F must have an integer dtype \(int32 or int64\), got float64"),
        (V, F.astype(np.int16), r"F must have an integer dtype"),
        (V[:, :2].copy(), F, r"V must have shape \(n, 3\), got shape \[4, 2\]"),
        (V.ravel(), F, r"V must have shape \(n, 3\), got shape \[12\]"),
        (V, F[:, :2].copy(), r"F must have shape \(n, 3\)"),
        (np.asfortranarray(V), F, r"V must be C-contiguous"),
        (V, np.asfortranarray(F), r"F must be C-contiguous"),
        (np.repeat(V, 2, axis=0)[::2], F, r"V must be C-contiguous"),
        (V.tolist(), F, r"V must be a numpy array of float64 with shape \(n, 3\), got a list"),
        (V, np.where(F == 3, 4, F), r"F: face 1 refers to vertex 4, but there are 4 vertices"),
        (V, np.where(F == 3, -1, F), r"F: face 1 refers to vertex -1"),
        (V, np.where(F == 3, 2**40, F), r"F: face 1 refers to vertex 1099511627776"),
        (np.where(np.arange(12).reshape(4, 3) == 7, np.nan, V), F, r"V: vertex 2 has a non-finite coordinate NaN \(axis 1\)"),
        (np.where(np.arange(12).reshape(4, 3) == 0, np.inf, V), F, r"V: vertex 0 has a non-finite coordinate inf"),
    ]
    for bad_V, bad_F, message in cases:
        with pytest.raises(cubist.InputError, match=message):
            call(bad_V, bad_F)
    # Other integer widths and an ndarray subclass are fine.
    call(V.view(np.matrix).view(np.ndarray), F.astype(np.uint32))


def test_upsample_checks_its_arrays():
    V, F = cubist.load(PEBBLE)
    V2, F2, history = cubist.decimate(V, F, faces=500)
    with pytest.raises(cubist.InputError, match=r"deformed_V has 3 vertices, but the history's coarse mesh has"):
        cubist.upsample(history, V2, V2[:3].copy())
    with pytest.raises(cubist.InputError, match=r"deformed_V: vertex 0 has a non-finite coordinate NaN"):
        cubist.upsample(history, V2, np.where(np.arange(V2.size).reshape(V2.shape) == 0, np.nan, V2))
    with pytest.raises(cubist.InputError, match=r"coarse_V must have dtype float64"):
        cubist.upsample(history, V2.astype(np.float32), V2)
    with pytest.raises(cubist.InputError, match=r"upsample: undoing collapse \d+: .*the coarse mesh does not belong to this history"):
        cubist.upsample(history, V2, V2, F2[::-1].copy())
    with pytest.raises(TypeError):
        cubist.upsample("history", V2, V2)


def test_parameters_are_named(tetra):
    V, F = tetra
    with pytest.raises(cubist.InputError, match="no decimation target: pass faces, ratio or max_error"):
        cubist.decimate(V, F)
    with pytest.raises(cubist.InputError, match=r"ratio = 1.5 is out of range \(expected \(0, 1\]\)"):
        cubist.decimate(V, F, ratio=1.5)
    with pytest.raises(cubist.InputError, match="pass it as faces="):
        cubist.decimate(V, F, target_faces=2)
    with pytest.raises(cubist.InputError, match="decimate option min_qualty: unknown field"):
        cubist.decimate(V, F, faces=2, min_qualty=0.2)
    with pytest.raises(cubist.InputError, match="decimate option polish: invalid type"):
        cubist.decimate(V, F, faces=2, polish="yes")
    with pytest.raises(cubist.InputError, match="lam must be a finite number >= 0, got NaN"):
        cubist.stylize(V, F, lam=float("nan"))
    with pytest.raises(cubist.InputError, match="parameter lambda must be finite and >= 0"):
        cubist.stylize(V, F, lam=-1.0)
    with pytest.raises(cubist.InputError, match="pass it as lam="):
        cubist.stylize(V, F, **{"lambda": 0.3})
    with pytest.raises(cubist.InputError, match="stylize option axis_weight: unknown field"):
        cubist.stylize(V, F, axis_weight=[1, 1, 0])
    with pytest.raises(cubist.InputError, match="stylize option target: unknown variant `cubbe`"):
        cubist.stylize(V, F, target="cubbe")
    with pytest.raises(cubist.InputError, match=r"stylize option lambda_map\[1\] must be a finite number"):
        cubist.stylize(V, F, lambda_map=np.array([0.1, np.nan, 0.1, 0.1]))
    with pytest.raises(cubist.InputError, match="lambda_map has 3 entries but the mesh has 4 vertices"):
        cubist.stylize(V, F, lambda_map=np.array([0.1, 0.1, 0.1]))
    with pytest.raises(cubist.InputError, match="handle 0 refers to vertex 9"):
        cubist.stylize(V, F, handles=[9])
    with pytest.raises(cubist.InputError, match="rotation"):
        cubist.stylize(V, F, orientation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(cubist.InputError, match="unreferenced|not used by any face"):
        cubist.stylize(np.vstack([V, [[9.0, 9.0, 9.0]]]), F)


def test_files_are_named(tetra, tmp_path):
    V, F = tetra
    with pytest.raises(cubist.FileError, match="nope.ply: cannot read: no such file or directory") as e:
        cubist.load(tmp_path / "nope.ply")
    assert isinstance(e.value, OSError)
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    with pytest.raises(cubist.FileError, match="bad.obj: line 3: face index 7"):
        cubist.load(tmp_path / "bad.obj")
    with pytest.raises(cubist.InputError, match="unknown mesh format"):
        cubist.load(tmp_path / "scan.off")
    with pytest.raises(cubist.InputError, match="unknown mesh format"):
        cubist.save(tmp_path / "scan.off", V, F)
    with pytest.raises(cubist.FileError, match="cannot"):
        cubist.save(tmp_path / "missing-dir" / "x.ply", V, F)
    (tmp_path / "bad.hist").write_bytes(b"CUBHIST\0garbage")
    with pytest.raises(cubist.FileError, match="bad.hist: history file"):
        cubist.History.load(tmp_path / "bad.hist")
    with pytest.raises(cubist.FileError, match="cannot read the configuration"):
        cubist.run(tmp_path / "nope.toml")
    (tmp_path / "bad.toml").write_text('[input]\npath = "nope.ply"\n[stylize]\nlambda = -1\n')
    with pytest.raises(cubist.InputError, match="stylize.lambda"):
        cubist.run(tmp_path / "bad.toml")
