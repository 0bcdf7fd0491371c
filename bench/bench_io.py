"""Reading binary PLY meshes of mixed face sizes: mr.read_mesh against pymeshlab and VTK.

A quad-dominant mesh keeps a few triangles where its quads could not close (an Instant Meshes
remesh, an artist's base mesh): in a binary PLY every face record's position depends on the
sizes of all faces before it. mr walks runs of equal sizes with one numpy step each and, where
the runs are short, chases the rest block by block (``mr.io._chase_records``). Peers, on the
same files in the same run: pymeshlab's reader (vcglib, C++) and VTK's (``pyvista.read``),
and the same mesh with all quads (one structured view of the records: the format's limit).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

import mr  # noqa: E402
from mr import io  # noqa: E402

from _util import interleaved, table  # noqa: E402


def _split_some(quads: mr.Mesh, fraction: float, rng) -> mr.Mesh:
    """``quads`` with a ``fraction`` of its quads, at random places, split into two triangles."""
    Q = quads.face_indices.reshape(-1, 4)
    split = rng.random(len(Q)) < fraction
    sizes = np.where(split, 3, 4)
    sizes = np.concatenate([sizes, np.full(int(split.sum()), 3)])
    first = np.where(split[:, None], np.c_[Q[:, :3], np.full(len(Q), -1)], Q)
    idx = np.concatenate([first[first >= 0], Q[split][:, [0, 2, 3]].reshape(-1)])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    return mr.Mesh.from_flat(quads.vertices, idx, offsets)


def _every_other(quads: mr.Mesh) -> mr.Mesh:
    """Every other quad split into two triangles: faces of sizes 3, 3, 4, 3, 3, 4, ... (the
    worst case for a walk by runs: a run per face)."""
    Q = quads.face_indices.reshape(-1, 4)
    n = len(Q) // 2
    rec = np.empty((n, 10), np.int64)
    rec[:, 0:3] = Q[0:2 * n:2, :3]
    rec[:, 3:6] = Q[0:2 * n:2][:, [0, 2, 3]]
    rec[:, 6:10] = Q[1:2 * n:2]
    sizes = np.tile([3, 3, 4], n)
    return mr.Mesh.from_flat(quads.vertices, rec.reshape(-1), np.concatenate([[0], np.cumsum(sizes)]))


def main(quick: bool = False) -> str:
    import pymeshlab
    import pyvista as pv

    rng = np.random.default_rng(1)
    base = mr.datasets.load_data("bunny_semiregular")
    quads = mr.catmull_clark(base, 1 if quick else 3)
    meshes = {
        "all quads": quads,
        "1 % triangles, scattered": _split_some(quads, 0.01, rng),
        "10 % triangles, scattered": _split_some(quads, 0.10, rng),
        "every other face a triangle pair": _every_other(quads),
    }
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for name, m in meshes.items():
            p = Path(tmp) / (name.split()[0].replace("%", "pc") + f"_{len(paths)}.ply")
            mr.write_mesh(p, m)
            paths[name] = p
        limit = None
        for name, p in paths.items():
            def walk(p=p):
                old = io.CHASE_AFTER_RUNS
                io.CHASE_AFTER_RUNS = 10**12  # the run walk alone (before the chase)
                try:
                    return mr.read_mesh(p)
                finally:
                    io.CHASE_AFTER_RUNS = old

            def meshlab(p=p):
                ms = pymeshlab.MeshSet()
                ms.load_new_mesh(str(p))
                return ms.current_mesh().face_number()

            fns = {"mr": lambda p=p: mr.read_mesh(p), "walk": walk, "pymeshlab": meshlab,
                   "vtk": lambda p=p: pv.read(str(p))}
            best, outs = interleaved(fns, repeat=2 if quick else 3)
            m = meshes[name]
            assert outs["mr"].face_list()[:50] == m.face_list()[:50] and outs["mr"].n_faces == m.n_faces
            if limit is None:
                limit = best["mr"]
            rows.append([name, f"{m.n_faces:,}", f"{best['mr'] * 1e3:.0f}", f"{best['mr'] / limit:.2f}",
                         f"{best['walk'] * 1e3:.0f}", f"{best['pymeshlab'] * 1e3:.0f} ({best['pymeshlab'] / best['mr']:.2f}×)",
                         f"{best['vtk'] * 1e3:.0f} ({best['vtk'] / best['mr']:.2f}×)"])
    text = [
        "## Reading binary PLY of mixed face sizes",
        "",
        f"The shipped bunny subdivided {'once' if quick else 'three times'} "
        f"({quads.n_faces:,} quads), some quads split into two triangles, written by "
        "`mr.write_mesh` (binary little-endian). Times in ms, best of "
        f"{2 if quick else 3} interleaved runs of the public `mr.read_mesh` (vertices, faces, checks); "
        "'× all quads' is against the all-quad file (one structured view of its records); "
        "'walk' is the run walk alone (one numpy step per run of equal sizes, what mr did before "
        "the chase); pymeshlab and VTK (`pyvista.read`) read the same files, their ratio is against mr.",
        "",
        table(["faces", "count", "mr.read_mesh", "× all quads", "walk", "pymeshlab", "VTK"], rows),
    ]
    return "\n".join(text)


if __name__ == "__main__":
    print(main("--quick" in sys.argv))
