"""Real meshes: the scans pymeshlab ships, and the semi-regular meshes shipped with mr.

pymeshlab installs real scans in ``pymeshlab/tests/sample_meshes/`` (docs/design.md §9); we use them
instead of downloading anything, so tests and notebooks run on a machine without a network.

The semi-regular meshes live in the repository's top-level ``data/`` folder (with their
provenance in ``data/README.md`` and their generator ``data/make_data.py``). That folder is
installed as the package ``mr.data``, so :data:`DATA_DIR` is found with
:mod:`importlib.resources` the same way from a wheel install, an editable install and a source
checkout (where ``mr.data`` is not importable and ``data/`` next to ``mr/`` is used).
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

from ._core.validation import check_int
from .errors import MeshError, ParameterError
from .mesh import Mesh

__all__ = ["SCANS", "scan_path", "load_scan", "quad_scan", "load_data", "data_path", "DATA_DIR"]

#: Sample scans shipped by pymeshlab, by short name.
SCANS = {"bunny": "bunny.obj", "cow": "cow.obj", "bone": "bone.ply", "airplane": "airplane.obj",
         "bunny10k": "bunny10k_textured.obj"}  # bunny10k: an open scan with holes (10k triangles)


def _data_dir() -> Path:
    """The folder of the shipped meshes: the package ``mr.data`` if installed, else ``data/``."""
    try:
        root = importlib.resources.files("mr.data")
    except ModuleNotFoundError:  # a source checkout on sys.path, not installed
        return Path(__file__).resolve().parent.parent / "data"
    # pip installs wheels unpacked, so the package is a folder on disk (pyvista reads paths)
    return Path(os.fspath(root))


#: The folder of the shipped meshes (``data/`` in the repository, ``mr/data/`` once installed;
#: see data/README.md for what ships).
DATA_DIR = _data_dir()


def scan_path(name: str) -> Path:
    """Path of one of pymeshlab's sample scans.

    Parameters
    ----------
    name : {"bunny", "cow", "bone", "airplane", "bunny10k"}
        Short name, a key of :data:`SCANS`.

    Returns
    -------
    Path
        The file inside pymeshlab's installed ``tests/sample_meshes/``.

    Raises
    ------
    ParameterError
        Unknown ``name``.
    FileNotFoundError
        pymeshlab was installed without its sample meshes.

    Examples
    --------
    >>> from mr import datasets
    >>> datasets.scan_path("bunny").name
    'bunny.obj'
    """
    import pymeshlab

    if not isinstance(name, str) or name not in SCANS:
        raise ParameterError(f"unknown scan {name!r}; choose one of {sorted(SCANS)}")
    path = Path(os.path.dirname(pymeshlab.__file__)) / "tests" / "sample_meshes" / SCANS[name]
    if not path.exists():
        raise FileNotFoundError(f"pymeshlab's sample scan is missing: {path}")
    return path


def _check_target(target_faces, allow_none=True):
    if target_faces is None and allow_none:
        return None
    return check_int(target_faces, "target_faces", 4)


def _meshset(name: str, target_faces: int | None):
    import pymeshlab

    target_faces = _check_target(target_faces)
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(scan_path(name)))
    # Clean what scans carry: duplicated and unreferenced vertices break manifold topology.
    ms.meshing_remove_duplicate_vertices()
    ms.meshing_remove_unreferenced_vertices()
    if target_faces is not None and ms.current_mesh().face_number() > target_faces:
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=int(target_faces), preservetopology=True, preserveboundary=True
        )
    return ms


def load_scan(name: str = "bunny", target_faces: int | None = None) -> Mesh:
    """A real triangle scan, optionally decimated with pymeshlab's quadric edge collapse.

    Parameters
    ----------
    name : {"bunny", "cow", "bone", "airplane", "bunny10k"}
        One of :data:`SCANS`.
    target_faces : int >= 4, optional
        Decimate to about this many triangles (None: the full scan).

    Returns
    -------
    Mesh
        Triangle mesh (pymeshlab's bunny is closed, Euler characteristic 2; the cow has a
        non-manifold vertex; airplane and bone carry unreferenced vertices, removed here).

    Examples
    --------
    >>> from mr import datasets
    >>> bunny = datasets.load_scan("bunny", target_faces=500)
    >>> bunny.is_closed, int(bunny.face_sizes.max())
    (True, 3)
    """
    ms = _meshset(name, target_faces)
    m = ms.current_mesh()
    return Mesh(m.vertex_matrix(), m.face_matrix())


def quad_scan(name: str = "bunny", target_faces: int = 1000) -> Mesh:
    """A decimated scan with triangles paired into quads (pymeshlab's smart pairing).

    The result is a real quad-dominant mesh *without* subdivision connectivity; one
    Catmull–Clark step turns it into an all-quad mesh that has it.

    Parameters
    ----------
    name : {"bunny", "cow", "bone", "airplane", "bunny10k"}
        One of :data:`SCANS`.
    target_faces : int >= 4
        Triangles before pairing (about half as many faces after).

    Returns
    -------
    Mesh
        Quad-dominant mesh (triangles remain where the pairing left them).

    Examples
    --------
    >>> from mr import datasets
    >>> quads = datasets.quad_scan("bunny", 1000)
    >>> quads.n_faces < 1000
    True
    """
    ms = _meshset(name, _check_target(target_faces, allow_none=False))
    tri = ms.current_mesh()
    tri = Mesh(tri.vertex_matrix(), tri.face_matrix())
    ms.meshing_tri_to_quad_by_smart_triangle_pairing()
    try:
        return Mesh.from_pymeshlab(ms.current_mesh(), polygons=True)
    except MeshError:
        # pymeshlab's pairing sometimes folds two triangles onto three vertices (a degenerate
        # "quad"); pair along existing edges instead (mr.remesh.pair_triangles)
        from .remesh import pair_triangles

        return pair_triangles(tri)


def load_data(name: str) -> Mesh:
    """Load a mesh shipped with mr by file name or stem.

    Parameters
    ----------
    name : str
        A file name in :data:`DATA_DIR` (``"bunny_base.ply"``) or its stem
        (``"bunny_base"``, read as ``.ply``); data/README.md lists what ships.

    Returns
    -------
    Mesh

    Raises
    ------
    MeshError
        ``name`` is not a plain file name (a directory part, ``".."``).
    FileNotFoundError
        No such file ships.

    Examples
    --------
    >>> from mr import datasets
    >>> datasets.load_data("bunny_base").n_faces
    1200
    """
    from .io import read_mesh

    name = _data_name(name)
    return read_mesh(data_path(name if Path(name).suffix else name + ".ply"))


def _data_name(name) -> str:
    """A plain file name inside the data folder (no directories: ``"../x"`` would leave it)."""
    if not isinstance(name, (str, os.PathLike)):
        raise MeshError(f"a data file name must be a str, got {type(name).__name__}")
    name = os.fspath(name)
    if not name or Path(name).name != name or name in (".", ".."):
        raise MeshError(f"{name!r} is not a file name inside {DATA_DIR} (no directories allowed)")
    return name


def data_path(filename: str) -> Path:
    """Path of a file shipped with mr (the meshes and their README).

    Parameters
    ----------
    filename : str
        A plain file name in :data:`DATA_DIR`, with its suffix.

    Returns
    -------
    Path
        An existing file, wherever mr is installed.

    Raises
    ------
    MeshError
        ``filename`` has a directory part.
    FileNotFoundError
        No such file ships.

    Examples
    --------
    >>> from mr import datasets
    >>> datasets.data_path("bunny_semiregular.ply").is_file()
    True
    """
    path = DATA_DIR / _data_name(filename)
    if not path.is_file():
        raise FileNotFoundError(f"no such data file: {path}; see data/README.md for what ships")
    return path
