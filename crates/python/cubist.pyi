"""Cubic stylization of 3D meshes (Liu and Jacobson 2019), hierarchical through progressive
meshes: decimate, stylize the coarse mesh, carry the result back to every vertex.

Meshes are two numpy arrays: ``V`` float64 of shape ``(n, 3)`` and ``F`` int32 or int64 of
shape ``(m, 3)`` (counter-clockwise faces), both C-contiguous. Arrays returned are float64
and int64 and own their memory. Every long computation releases the GIL.
"""

import os
from typing import Any, Literal, Mapping, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

Positions = npt.NDArray[np.float64]
"""float64, shape (n, 3), C-contiguous."""
Faces = Union[npt.NDArray[np.int32], npt.NDArray[np.int64]]
"""int32 or int64 (uint32 and uint64 are accepted too), shape (m, 3), C-contiguous."""
PathLike = Union[str, os.PathLike[str]]
Stage = Literal["load", "clean", "decimate", "stylize", "upsample", "write"]

class CubistError(Exception):
    """Base class of the errors cubist raises."""

class InputError(CubistError, ValueError):
    """A bad array or parameter; the message names the argument. Also a ValueError."""

class FileError(CubistError, OSError):
    """A file that cannot be read, parsed or written; the message names the file. Also an OSError."""

class CleanReport(TypedDict):
    welded_vertices: int
    degenerate_faces: int
    duplicate_faces: int
    unreferenced_vertices: int

class StylizeReport(TypedDict):
    """What a stylization did. Energies are in the reference's normalised frame."""

    iterations: int
    reldv: float
    energy: float
    energy_arap: float
    energy_cubeness: float
    admm_iterations_mean: float
    admm_not_converged: int
    converged: bool
    stopped: bool
    accelerated_steps: int
    rejected_steps: int
    vertices: int
    faces: int
    pinned: int
    seconds: dict[str, float]
    warnings: list[str]

def load(path: PathLike) -> tuple[Positions, npt.NDArray[np.int64]]:
    """Reads a mesh file (OBJ, PLY or STL, by extension) with the command line's readers.

    Returns ``(V, F)`` numbered as in the file (nothing is cleaned or welded). Raises
    ``FileError`` (an ``OSError``) naming the file and the line or element when it cannot be
    read or parsed, ``InputError`` for an unknown extension.
    """

def save(path: PathLike, V: Positions, F: Faces) -> None:
    """Writes a mesh file as the command line does (``.ply`` binary with double
    coordinates, ``.obj``, ``.stl``), through a temporary file renamed into place.

    Raises ``InputError`` for bad arrays or an unknown extension, ``FileError`` when the
    file cannot be written.
    """

def clean(V: Positions, F: Faces) -> tuple[Positions, npt.NDArray[np.int64], CleanReport]:
    """Drops degenerate faces, duplicate faces and unreferenced vertices, as the command
    line does before decimating or stylizing. The other functions never clean on their own,
    so their results stay numbered as the arrays given; ``stylize`` needs a clean mesh.
    """

class History:
    """The collapse history of a decimation: every edge collapse in order.

    ``len(history)`` is the number of collapses. A history made by ``decimate`` also holds
    the coarse faces and the decimation report; one read by ``History.load`` holds neither
    (the file records the coarse rest positions but not the faces), so ``upsample`` then
    needs ``coarse_F``.
    """

    def save(self, path: PathLike) -> None:
        """Writes the binary history of ``cubist decimate --history`` (versioned,
        checksummed), through a temporary file renamed into place."""
    @classmethod
    def load(cls, path: PathLike) -> "History":
        """Reads and validates a history written by ``save`` or ``cubist decimate --history``."""
    def __len__(self) -> int: ...
    @property
    def n_full_vertices(self) -> int:
        """Vertices of the mesh decimated."""
    @property
    def n_full_faces(self) -> int:
        """Faces of the mesh decimated."""
    @property
    def n_coarse_vertices(self) -> int:
        """Vertices of the coarse mesh."""
    @property
    def n_coarse_faces(self) -> int:
        """Faces of the coarse mesh."""
    @property
    def coarse_positions(self) -> Positions | None:
        """The coarse rest positions, or ``None`` when the history records none."""
    @property
    def coarse_faces(self) -> npt.NDArray[np.int64] | None:
        """The coarse faces, or ``None`` for a history read from a file."""
    @property
    def report(self) -> dict[str, Any] | None:
        """The decimation report (as ``cubist decimate --report``), or ``None`` for a
        history read from a file."""

def decimate(
    V: Positions,
    F: Faces,
    faces: int | None = None,
    ratio: float | None = None,
    max_error: float | None = None,
    *,
    lock_boundary: bool = False,
    boundary_weight: float = 2.0,
    optimal_placement: bool = True,
    max_normal_turn_deg: float = 60.0,
    min_quality: float = 0.1,
    polish: bool = True,
    exact_greedy: bool = False,
) -> tuple[Positions, npt.NDArray[np.int64], History]:
    """Quadric edge-collapse decimation (Garland and Heckbert 1997) with the command line's
    guards, recording every collapse.

    Stops at whichever target comes first: ``faces`` (a count), ``ratio`` (a fraction of the
    input's faces in ``(0, 1]``) or ``max_error`` (refuse collapses whose error exceeds this
    fraction of the bounding-box diagonal); at least one is needed. The keywords are the
    ``[decimate]`` table's fields with its defaults. The mesh is decimated as given
    (``cubist decimate --no-clean``). Returns ``(V2, F2, history)``; a missed target is a
    ``UserWarning`` and in ``history.report["warnings"]``.
    """

Handle = Union[int, Mapping[str, Sequence[float]]]
"""A vertex index, or ``{"nearest": [x, y, z]}``: the vertex nearest to a point."""
Orientation = Union[Mapping[str, Any], Sequence[Sequence[float]], npt.NDArray[np.float64]]
"""``{"euler_deg": [x, y, z]}``, ``{"matrix": [[...], [...], [...]]}`` or the 3x3 rotation itself."""
Target = Union[
    Literal["cube", "octahedron", "dodecahedron", "icosahedron", "rhombic_dodecahedron"],
    Mapping[str, Sequence[Sequence[float]]],
]
"""A built-in polyhedron, or ``{"normals": [[nx, ny, nz], ...]}``."""
Acceleration = Union[Literal["none"], Mapping[str, Mapping[str, int]]]
"""``"none"`` or ``{"anderson": {"m": 5}}``."""

def stylize(
    V: Positions,
    F: Faces,
    lam: float = 0.2,
    *,
    rho0: float = 1e-3,
    abstol: float = 1e-5,
    reltol: float = 1e-3,
    mu: float = 10.0,
    tau: float = 2.0,
    max_admm_iterations: int = 100,
    max_iterations: int = 1000,
    reldv_tolerance: float = 1e-3,
    axis_weights: Sequence[float] = (1.0, 1.0, 1.0),
    lambda_map: Sequence[float] | npt.NDArray[np.floating[Any]] | None = None,
    regions: Sequence[Mapping[str, Any]] = (),
    orientation: Orientation = ...,
    target: Target = "cube",
    labels: Sequence[int] | npt.NDArray[np.integer[Any]] | None = None,
    handles: Sequence[Handle] = (),
    gauge: Literal["pinned_vertex", "centroid"] = "pinned_vertex",
    monotone: bool = True,
    nonnegative_weights: bool = False,
    global_system: Literal["reference", "consistent"] = "reference",
    acceleration: Acceleration = "none",
    admm_start: Literal["reference", "zero"] = "reference",
) -> tuple[Positions, StylizeReport]:
    """Cubic stylization (Liu and Jacobson 2019) as ``cubist stylize``, with its defaults
    (the authors' program's).

    ``(V, F)`` must be a clean mesh (see ``clean``). ``lam`` is the cubeness weight lambda,
    ``>= 0``, useful 0 to about 1. The keywords are the ``[stylize]`` table's fields, in the
    same form as in TOML: ``regions=[{"select": {"box": {"min": [..], "max": [..]}},
    "lambda": 0.0, "rings": 3}]``; ``lambda_map`` is one lambda per vertex and ``labels`` one
    region label per vertex (for ``{"select": {"label": k}}``). ``nonnegative_weights=True``
    and ``acceleration={"anderson": {"m": 5}}`` are what the pipeline uses on decimated
    meshes.

    Returns ``(V2, report)``: deformed positions (same vertex order, same faces) and what the
    run did; warnings (not converged, lambda above the useful range) are also issued as
    ``UserWarning``s. Ctrl-C stops the run at the next iteration and raises
    ``KeyboardInterrupt``.
    """

def upsample(
    history: History,
    coarse_V: Positions | None,
    deformed_V: Positions,
    coarse_F: Faces | None = None,
    *,
    refine: int = 0,
    refine_tolerance: float = 1e-4,
    lam: float = 0.2,
) -> Positions:
    """Affine progressive-mesh upsampling (Manson and Schaefer 2011) as ``cubist upsample``:
    carries ``deformed_V``, a deformation of the coarse mesh ``coarse_V`` (``None``: the rest
    positions the history records), back to every vertex of the mesh decimated.

    ``coarse_F`` is needed only for a history read from a file. ``refine`` full-resolution
    stylization iterations (cubeness weight ``lam``) follow, stopping once reldV falls below
    ``refine_tolerance``; Ctrl-C stops them at the next iteration and raises
    ``KeyboardInterrupt``. Returns ``V_full`` in the full mesh's vertex order (its faces are
    the ``F`` given to ``decimate``).
    """

def run(
    config: PathLike | Mapping[str, Any],
    *,
    from_stage: Stage | None = None,
    until: Stage | None = None,
    force: bool = False,
    threads: int | None = None,
    **overrides: Any,
) -> dict[str, Any]:
    """Runs the cached pipeline (load, clean, decimate, stylize, upsample, write) as
    ``cubist run``.

    ``config`` is a TOML file (relative paths resolve against its directory) or a dict of
    the same tables (relative paths resolve against the working directory). Overrides are
    type-checked as ``--set``: ``stylize={"lambda": 0.4}`` or ``**{"stylize.lambda": 0.4}``.
    Returns the run report (what ``--report`` writes); raises ``InputError`` listing every
    problem of an invalid config. Ctrl-C stops the run before its next stage or at the next
    stylize or refine iteration and raises ``KeyboardInterrupt``; the stopped stage caches
    and writes nothing.
    """
