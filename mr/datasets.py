"""Real meshes: the scans pymeshlab ships, and the semi-regular meshes in the repository's data/.

pymeshlab installs real scans in ``pymeshlab/tests/sample_meshes/`` (docs/design.md §9); we use them
instead of downloading anything, so tests and notebooks run on a machine without a network.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import MeshError, ParameterError
from .mesh import Mesh

__all__ = ["SCANS", "scan_path", "load_scan", "quad_scan", "load_data", "data_path", "DATA_DIR"]

#: Sample scans shipped by pymeshlab, by short name.
SCANS = {"bunny": "bunny.obj", "cow": "cow.obj", "bone": "bone.ply", "airplane": "airplane.obj"}

#: The repository's data folder (meshes with provenance, see data/README.md).
DATA_DIR = Path(__file__).resolve().parent.parent / "data"


def scan_path(name: str) -> Path:
    """Path of one of pymeshlab's sample scans (``"bunny"``, ``"cow"``, ``"bone"``, ``"airplane"``)."""
    import pymeshlab

    if not isinstance(name, str) or name not in SCANS:
        raise MeshError(f"unknown scan {name!r}; choose one of {sorted(SCANS)}")
    path = Path(os.path.dirname(pymeshlab.__file__)) / "tests" / "sample_meshes" / SCANS[name]
    if not path.exists():
        raise FileNotFoundError(f"pymeshlab's sample scan is missing: {path}")
    return path


def _check_target(target_faces, allow_none=True):
    if target_faces is None and allow_none:
        return None
    if isinstance(target_faces, (bool, np.bool_)) or not isinstance(target_faces, (int, np.integer)) \
            or target_faces < 4:
        raise ParameterError(
            f"target_faces must be an integer >= 4{' or None' if allow_none else ''}, got {target_faces!r}"
        )
    return int(target_faces)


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
    name : str
        One of :data:`SCANS`.
    target_faces : int, optional
        Decimate to about this many triangles.

    Returns
    -------
    Mesh
        Triangle mesh (pymeshlab's bunny is closed, Euler characteristic 2; the cow has a
        non-manifold vertex; airplane and bone carry unreferenced vertices, removed here).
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
    name : str
    target_faces : int
        Triangles before pairing (about half as many faces after).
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
    """Load a mesh shipped in ``data/`` by file name or stem (e.g. ``"bunny_semiregular"``)."""
    from .io import read_mesh

    path = DATA_DIR / _data_name(name)
    if not path.suffix:
        path = path.with_suffix(".ply")
    if not path.exists():
        raise FileNotFoundError(f"no such data file: {path}; see data/README.md for what ships")
    return read_mesh(path)


def _data_name(name) -> str:
    """A plain file name inside ``data/`` (no directories: ``"../x"`` would leave the folder)."""
    if not isinstance(name, (str, os.PathLike)):
        raise MeshError(f"a data file name must be a str, got {type(name).__name__}")
    name = os.fspath(name)
    if not name or Path(name).name != name or name in (".", ".."):
        raise MeshError(f"{name!r} is not a file name inside {DATA_DIR} (no directories allowed)")
    return name


def data_path(filename: str) -> Path:
    """Path of a file in the repository's ``data/`` folder."""
    path = DATA_DIR / _data_name(filename)
    if not path.exists():
        raise FileNotFoundError(f"no such data file: {path}")
    return path
