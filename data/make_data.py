"""Regenerate the semi-regular meshes shipped in ``data/`` from pymeshlab's sample scans.

Run from the repository root::

    .venv/bin/python data/make_data.py            # (re)write the files, print counts + hashes
    .venv/bin/python data/make_data.py --check    # regenerate in a temp folder, compare bytes

Every file is produced by :func:`mr.remesh.semi_regular` with the parameters in :data:`JOBS`
and written as binary PLY by pyvista (``to_pyvista().save(path, binary=True,
recompute_normals=False)``: float32 coordinates, polygons kept). The pipeline is
deterministic (pymeshlab's quadric decimation and pairing, VTK's closest-point locator and
mr's greedy pairing have no randomness), so ``--check`` compares the files byte for byte.
See ``data/README.md`` for the provenance table.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mr.datasets import scan_path  # noqa: E402
from mr.mesh import Mesh  # noqa: E402
from mr.remesh import semi_regular  # noqa: E402

#: Fraction of the bunny's height (y axis) below which the open bunny is cut away.
CLIP_HEIGHT = 0.3

#: name -> (scan, clip, semi_regular keyword arguments)
#: The remesher these files were made with (before Instant Meshes): decimate and pair, plain
#: closest-point projection, no feature lines; kept so that ``--check`` stays byte-identical.
OLD = dict(remesher="pairing", refine=False, feature_angle=None)

JOBS = {
    "bunny": ("bunny", False, dict(target_faces=19_200, levels=2, **OLD)),
    "airplane": ("airplane", False, dict(target_faces=8_000, levels=2, **OLD)),
    "bunny_open": ("bunny", True, dict(target_faces=8_000, levels=2, **OLD)),
}


def load_raw_scan(name: str) -> Mesh:
    """A pymeshlab sample scan exactly as pymeshlab reads it (no cleaning: semi_regular does it)."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(scan_path(name)))
    m = ms.current_mesh()
    return Mesh(m.vertex_matrix(), m.face_matrix())


def open_bunny() -> Mesh:
    """pymeshlab's bunny cut by the plane y = y_min + 0.3 (y_max - y_min); the top part is kept.

    pyvista's ``clip`` (vtkClipPolyData) leaves triangles and some quads along the cut;
    :func:`semi_regular` fans those into triangles.
    """
    scan = load_raw_scan("bunny")
    pd = scan.to_pyvista()
    b = pd.bounds
    y = b[2] + CLIP_HEIGHT * (b[3] - b[2])
    return Mesh.from_pyvista(pd.clip(normal=(0.0, -1.0, 0.0), origin=(0.0, y, 0.0)))


def write_ply(mesh: Mesh, path: Path) -> None:
    mesh.to_pyvista().save(str(path), binary=True, recompute_normals=False)


def generate(out_dir: Path) -> list[dict]:
    """Write ``<name>_semiregular.ply`` and ``<name>_base.ply`` for every job; return a summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, (scan_name, clip, kwargs) in JOBS.items():
        scan = open_bunny() if clip else load_raw_scan(scan_name)
        t0 = time.perf_counter()
        r = semi_regular(scan, **kwargs)
        dt = time.perf_counter() - t0
        for suffix, mesh in (("semiregular", r.fine), ("base", r.base)):
            write_ply(mesh, out_dir / f"{name}_{suffix}.ply")
        s = r.distance_stats
        rows.append(dict(
            name=name, scan=scan_name, clip=clip, kwargs=kwargs, seconds=dt,
            scan_v=r.scan.n_vertices, scan_f=r.scan.n_faces,
            base_v=r.base.n_vertices, base_f=r.base.n_faces,
            base_tris=int(np.sum(r.base.face_sizes == 3)), base_quads=int(np.sum(r.base.face_sizes == 4)),
            fine_v=r.fine.n_vertices, fine_f=r.fine.n_faces, levels=r.levels,
            boundary_edges=int(r.fine.boundary_edges.size), components=r.fine.n_components,
            flipped=int(r.flipped.sum()), flip_fraction=r.flip_fraction,
            rel_mean=s["rel_mean"], rel_max=s["rel_max"], rim=r.rim_length_ratio, repairs=r.repairs,
        ))
    return rows


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="regenerate into a temp folder and compare")
    args = parser.parse_args(argv)
    data_dir = Path(__file__).resolve().parent
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            generate(Path(tmp))
            bad = []
            for f in sorted(Path(tmp).glob("*.ply")):
                same = (data_dir / f.name).exists() and sha256(f) == sha256(data_dir / f.name)
                print(f"{f.name:32s} {'identical' if same else 'DIFFERS'}")
                bad += [] if same else [f.name]
            return 1 if bad else 0
    rows = generate(data_dir)
    for r in rows:
        print(
            f"{r['name']}: scan {r['scan_v']} v / {r['scan_f']} f; base {r['base_v']} v / {r['base_f']} f "
            f"({r['base_quads']} quads, {r['base_tris']} tris); fine {r['fine_v']} v / {r['fine_f']} quads, "
            f"{r['levels']} levels, {r['boundary_edges']} boundary edges, {r['components']} component(s); "
            f"flipped {r['flipped']} ({r['flip_fraction']:.4%}); projection mean {r['rel_mean']:.4%} max "
            f"{r['rel_max']:.4%} of bbox diag; rim length ratio {r['rim']:.4f}; {r['seconds']:.2f} s; "
            f"repairs {list(r['repairs'])}"
        )
    for f in sorted(data_dir.glob("*.ply")):
        print(f"{f.name:32s} {os.path.getsize(f):9d} bytes  sha256 {sha256(f)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
