"""Tests of mr.remesh.semi_regular and of the semi-regular meshes shipped in data/."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial import cKDTree

import mr
from mr.datasets import DATA_DIR, load_scan
from mr.errors import MeshError, ParameterError, TopologyError
from mr.mesh import Mesh
from mr.geometry import face_vector_areas
from mr.remesh import SemiRegular, closest_points, pair_triangles
from mr.remesh import semi_regular as _semi_regular

#: These tests pin down the decimate-and-pair remesher (the fallback of Instant Meshes) with the
#: plain closest-point projection; tests/test_semi_regular_quality.py tests the default path.
PAIRING = dict(remesher="pairing", refine=False, feature_angle=None)


def semi_regular(*args, **kwargs):
    return _semi_regular(*args, **{**PAIRING, **kwargs})
from mr.subdivision import catmull_clark


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def scan():
    """A real closed scan: pymeshlab's bunny decimated to 10k triangles (keeps the test fast)."""
    return load_scan("bunny", target_faces=10_000)


@pytest.fixture(scope="module")
def open_scan(scan):
    """The same bunny cut by a horizontal plane at 30 % of its height (top part kept)."""
    pd = scan.to_pyvista()
    b = pd.bounds
    y = b[2] + 0.3 * (b[3] - b[2])
    return Mesh.from_pyvista(pd.clip(normal=(0.0, -1.0, 0.0), origin=(0.0, y, 0.0)))


@pytest.fixture(scope="module")
def closed_result(scan):
    return semi_regular(scan, target_faces=4000, levels=2)


@pytest.fixture(scope="module")
def open_result(open_scan):
    return semi_regular(open_scan, target_faces=4000, levels=2)


# ----------------------------------------------------------------------------- reference helpers
def on_triangle(points, tri):
    """Distance of each point to the plane of its triangle, and whether its barycentric
    coordinates are inside (with a small tolerance): a slow, readable check of 'on the scan'."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    area2 = np.einsum("ij,ij->i", n, n)
    plane = np.abs(np.einsum("ij,ij->i", points - a, n)) / np.sqrt(area2)
    la = np.einsum("ij,ij->i", np.cross(c - b, points - b), n) / area2
    lb = np.einsum("ij,ij->i", np.cross(a - c, points - c), n) / area2
    lc = 1 - la - lb
    bary = np.stack([la, lb, lc], axis=1)
    return plane, bary.min(axis=1)


def point_segment_distance(points, p0, p1):
    """(p, s) distances from every point to every segment, brute force."""
    d = p1 - p0
    t = np.einsum("psk,sk->ps", points[:, None, :] - p0[None], d) / np.einsum("sk,sk->s", d, d)
    t = np.clip(t, 0, 1)
    closest = p0[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def check_semi_regular(r: SemiRegular, levels: int, boundary: str = "edge"):
    fine = r.fine
    assert np.all(fine.face_sizes == 4)
    assert fine.is_manifold
    ref = catmull_clark(r.base, levels, boundary)
    np.testing.assert_array_equal(fine.faces, ref.faces)  # subdivision connectivity, exactly
    np.testing.assert_array_equal(r.subdivided.faces, ref.faces)
    np.testing.assert_allclose(r.subdivided.vertices, ref.vertices, rtol=0, atol=1e-12 * r.scan.bbox_diagonal)
    assert fine.n_components == r.base.n_components
    assert fine.is_closed == r.base.is_closed
    np.testing.assert_allclose(r.distance, np.linalg.norm(fine.vertices - r.subdivided.vertices, axis=1), atol=1e-15)


# ----------------------------------------------------------------------------- closed scan
def test_closed_scan_topology_and_counts(closed_result, scan):
    r = closed_result
    check_semi_regular(r, 2)
    assert r.levels == 2 and r.decimated
    assert r.base.is_closed and r.fine.is_closed
    assert r.fine.euler_characteristic == scan.euler_characteristic == 2
    # target_faces counts fine quads: within the documented 5 % tolerance
    assert abs(r.fine.n_faces / 4000 - 1) <= 0.05
    # base ~ target / 4**levels faces
    assert abs(r.base.n_faces / (4000 / 16) - 1) <= 0.1


def test_fine_vertices_lie_on_scan(closed_result):
    r = closed_result
    cells, P = closest_points(r.scan, r.fine.vertices)
    diag = r.scan.bbox_diagonal
    # the vertices are fixed points of the projection ...
    assert np.abs(P - r.fine.vertices).max() < 1e-12 * diag
    # ... and lie on the triangle the locator names (independent barycentric check)
    plane, bary_min = on_triangle(r.fine.vertices, r.scan.vertices[r.scan.faces[cells]])
    assert plane.max() < 1e-10 * diag
    assert bary_min.min() > -1e-8


def test_projection_is_closest(closed_result):
    # the reported distance is never larger than the distance to the nearest scan vertex
    r = closed_result
    idx = np.arange(0, r.fine.n_vertices, 37)
    pts = r.subdivided.vertices[idx]
    d_vertex = np.linalg.norm(pts[:, None, :] - r.scan.vertices[None], axis=2).min(axis=1)
    assert np.all(r.distance[idx] <= d_vertex + 1e-12)
    assert r.distance.max() > 0  # real, non-subdivision detail


def test_closed_scan_flips_and_stats(closed_result):
    r = closed_result
    # measured: 0 of 4000 faces flip on this scan (0.1 % at 2000 faces); allow 0.5 %
    assert r.flip_fraction <= 0.005
    s = r.distance_stats
    assert 0 < s["mean"] <= s["rms"] <= s["max"]
    assert s["rel_max"] == pytest.approx(s["max"] / r.scan.bbox_diagonal)
    assert s["rel_max"] < 0.05  # the base is a decimation of the scan, not far from it
    assert np.isnan(r.rim_length_ratio)
    assert "quads" in r.summary()


def test_flip_flags_match_normals(closed_result):
    r = closed_result
    dots = np.einsum("ij,ij->i", face_vector_areas(r.subdivided), face_vector_areas(r.fine))
    np.testing.assert_array_equal(r.flipped, dots < 0)


def test_deterministic(scan, closed_result):
    again = semi_regular(scan, target_faces=4000, levels=2)
    np.testing.assert_array_equal(again.fine.vertices, closed_result.fine.vertices)
    np.testing.assert_array_equal(again.base.face_indices, closed_result.base.face_indices)


def test_no_projection_is_plain_subdivision(scan):
    r = semi_regular(scan, target_faces=1000, levels=1, project=False)
    check_semi_regular(r, 1)
    np.testing.assert_array_equal(r.fine.vertices, r.subdivided.vertices)
    assert r.flip_fraction == 0 and r.distance.max() == 0


@pytest.mark.parametrize("levels", [1, 3])
def test_levels(scan, levels):
    r = semi_regular(scan, target_faces=2000, levels=levels, boundary="corner")
    check_semi_regular(r, levels, "corner")
    assert abs(r.fine.n_faces / 2000 - 1) <= 0.05


# ----------------------------------------------------------------------------- open scan
def test_open_scan(open_result, open_scan):
    r = open_result
    check_semi_regular(r, 2)
    assert not r.fine.is_closed
    assert r.fine.n_components == open_scan.n_components == 1
    assert r.fine.euler_characteristic == 1  # a disc, like the cut scan
    # measured: 1 of 3964 faces (0.025 %) flips, next to the rim; allow 1 %
    assert r.flip_fraction <= 0.01


def test_open_scan_rim_on_scan_rim(open_result):
    r = open_result
    rim = r.fine.is_boundary_vertex
    e = r.scan.edges[r.scan.boundary_edges]
    d = point_segment_distance(r.fine.vertices[rim], r.scan.vertices[e[:, 0]], r.scan.vertices[e[:, 1]]).min(axis=1)
    assert d.max() < 1e-9 * r.scan.bbox_diagonal
    assert 0.98 < r.rim_length_ratio <= 1.0 + 1e-9
    # the interior is on the surface too
    _, P = closest_points(r.scan, r.fine.vertices)
    assert np.abs(P - r.fine.vertices).max() < 1e-12 * r.scan.bbox_diagonal


# ----------------------------------------------------------------------------- awkward scans
def test_several_components(scan):
    V = scan.vertices
    two = Mesh(np.vstack([V, V + [1.5, 0, 0]]), np.vstack([scan.faces, scan.faces + len(V)]))
    r = semi_regular(two, target_faces=4000)
    check_semi_regular(r, 2)
    assert r.fine.n_components == 2
    # each fine component projects onto its own copy: x separates them
    xs = r.fine.vertices[:, 0]
    labels = r.fine.components
    spans = [(xs[labels == k].min(), xs[labels == k].max()) for k in range(2)]
    spans.sort()
    assert spans[0][1] < spans[1][0]


def test_non_manifold_scan_repaired_or_refused():
    cow = load_scan("cow")  # ships with one non-manifold vertex
    assert not cow.is_manifold
    r = semi_regular(cow, target_faces=2000)
    check_semi_regular(r, 2)
    assert any("non-manifold" in s for s in r.repairs)
    with pytest.raises(TopologyError, match="vertex"):
        semi_regular(cow, target_faces=2000, repair=False)


def test_non_manifold_edge_repaired():
    # a tetrahedron with a fin: edge (0, 1) has three faces
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, -1, 0.3]], float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3], [0, 1, 4]])
    with pytest.raises(TopologyError, match="edge"):
        semi_regular(Mesh(V, F), target_faces=100, repair=False)
    r = semi_regular(Mesh(V, F), target_faces=100)
    check_semi_regular(r, 2)
    assert any("non-manifold edges" in s for s in r.repairs)


def test_duplicates_cleaned(scan):
    # a scan stored with every face twice and an unreferenced vertex
    V = np.vstack([scan.vertices, [[9.0, 9, 9]]])
    F = np.vstack([scan.faces, scan.faces])
    r = semi_regular(Mesh(V, F), target_faces=1000)
    check_semi_regular(r, 2)
    assert r.scan.n_faces == scan.n_faces and r.scan.n_vertices == scan.n_vertices


def test_tiny_scan_skips_decimation():
    small = load_scan("bone", target_faces=200)
    r = semi_regular(small, target_faces=100_000)
    assert not r.decimated
    # the scan's own vertices, but for those of two faces after pairing (dissolved)
    dissolved = sum(int(k) for note in r.repairs for k in re.findall(r"(\d+) base vert(?:ex|ices) with two faces dissolved", note))
    assert r.base.n_vertices == small.n_vertices - dissolved
    d, _ = cKDTree(small.vertices).query(r.base.vertices)
    assert d.max() == 0.0
    check_semi_regular(r, 2)
    assert r.fine.n_faces == r.base.n_corners * 4


def test_polygon_scan_and_path(tmp_path, scan):
    quads = mr.catmull_clark(Mesh(scan.vertices, scan.faces), 1)  # a quad "scan"
    path = tmp_path / "quad_scan.ply"
    quads.to_pyvista().save(str(path), binary=True, recompute_normals=False)
    for arg in (path, str(path)):
        r = semi_regular(arg, target_faces=2000, method="remesh")
        check_semi_regular(r, 2)
        assert r.scan.n_faces == 2 * quads.n_faces  # fanned into triangles


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("bad", [42, None, np.zeros((3, 3)), [[0, 1, 2]]])
def test_bad_scan_type(bad):
    with pytest.raises(ParameterError, match="scan must be"):
        semi_regular(bad)


@pytest.mark.parametrize("tf", [0, -5, 2.5, True, "1000"])
def test_bad_target(scan, tf):
    with pytest.raises(ParameterError, match="target_faces"):
        semi_regular(scan, target_faces=tf)


@pytest.mark.parametrize("kw", [dict(levels=0), dict(levels=1.0), dict(boundary="crease"), dict(pairing="x")])
def test_bad_parameters(scan, kw):
    with pytest.raises(ParameterError):
        semi_regular(scan, target_faces=1000, **kw)


def test_empty_and_missing(tmp_path):
    with pytest.raises(MeshError, match="no faces"):
        semi_regular(Mesh(np.zeros((0, 3)), np.zeros((0, 3), int)))
    with pytest.raises(MeshError, match="no faces"):
        semi_regular(Mesh(np.eye(3), np.zeros((0, 3), int)))
    with pytest.raises(FileNotFoundError, match="nope.ply"):
        semi_regular(tmp_path / "nope.ply")


# ----------------------------------------------------------------------------- pairing and normals
def _canonical_triangles(faces):
    """Triangles as rotation-invariant (orientation-keeping) tuples."""
    f = np.asarray(faces)
    k = np.argmin(f, axis=1)
    r = np.stack([f[np.arange(len(f)), (k + i) % 3] for i in range(3)], axis=1)
    return set(map(tuple, r.tolist()))


def test_pair_triangles_recovers_grid():
    # a k x k grid of squares, each split along a diagonal: the best pairing is the squares
    k = 6
    x, y = np.meshgrid(np.arange(k + 1.0), np.arange(k + 1.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    a = (i * (k + 1) + j).ravel()
    b, c, d = a + (k + 1), a + (k + 2), a + 1
    tris = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    q = pair_triangles(Mesh(V, tris))
    assert q.n_faces == k * k and np.all(q.face_sizes == 4)
    np.testing.assert_allclose(face_vector_areas(q)[:, 2], 2.0)  # unit squares, orientation kept


def test_pair_triangles_partitions_input():
    tri = load_scan("bunny", target_faces=1000)
    q = pair_triangles(tri)
    assert q.is_manifold and q.is_consistently_oriented
    P = q.padded_faces()
    quads = P[q.face_sizes == 4]
    tris_left = P[q.face_sizes == 3, :3]
    # each quad (a, d, b, c) is the union of the input triangles (a, b, c) and (b, a, d)
    rebuilt = np.concatenate([quads[:, [0, 2, 3]], quads[:, [2, 0, 1]], tris_left])
    assert len(rebuilt) == tri.n_faces
    assert _canonical_triangles(rebuilt) == _canonical_triangles(tri.faces)
    assert np.mean(q.face_sizes == 4) > 0.7  # quad-dominant


def test_quad_normals_diagonals_equal_newell(closed_result):
    fine = closed_result.fine
    tri = Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]) + 10, [[0, 1, 2]])
    mixed = Mesh(np.vstack([fine.vertices, tri.vertices]),
                 fine.face_list() + [[fine.n_vertices, fine.n_vertices + 1, fine.n_vertices + 2]])
    n_diag = face_vector_areas(fine)  # diagonal cross product
    n_newell = face_vector_areas(mixed)[:-1]  # Newell path (mixed sizes)
    np.testing.assert_allclose(n_newell, n_diag, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(face_vector_areas(mixed)[-1], [0, 0, 1])


# ----------------------------------------------------------------------------- shipped data
def _readme_table():
    text = (DATA_DIR / "README.md").read_text()
    rows = {}
    for line in text.splitlines():
        m = re.match(r"\|\s*`([\w.]+\.ply)`\s*\|(.*)\|\s*$", line)
        if m:
            cells = [c.strip() for c in m.group(2).split("|")]
            rows[m.group(1)] = dict(
                vertices=int(cells[0]), faces=int(cells[1]), sizes=cells[2], levels=int(cells[3]),
                boundary=int(cells[4]), components=int(cells[5]),
            )
    return rows


def _load(path):
    import pyvista as pv

    return Mesh.from_pyvista(pv.read(str(path)))


def test_shipped_files_match_readme():
    table = _readme_table()
    assert len(table) == 6
    total = 0
    for name, row in table.items():
        path = DATA_DIR / name
        total += path.stat().st_size
        m = _load(path)
        assert (m.n_vertices, m.n_faces) == (row["vertices"], row["faces"]), name
        assert "/".join(map(str, np.unique(m.face_sizes).tolist())) == row["sizes"], name
        assert m.is_manifold, name
        assert m.boundary_edges.size == row["boundary"], name
        assert m.n_components == row["components"], name
        if name.endswith("_semiregular.ply"):
            assert np.all(m.face_sizes == 4)
            base = _load(DATA_DIR / name.replace("_semiregular", "_base"))
            np.testing.assert_array_equal(catmull_clark(base, row["levels"]).faces, m.faces)
    assert total < 10 * 2**20


def test_shipped_bunny_is_on_the_scan():
    fine = _load(DATA_DIR / "bunny_semiregular.ply")
    bunny = load_scan("bunny")
    _, P = closest_points(bunny, fine.vertices)
    # float32 storage: within single-precision rounding of the scan
    assert np.abs(P - fine.vertices).max() < 1e-6 * bunny.bbox_diagonal
    assert fine.n_faces == 19_200


@pytest.mark.parametrize("scale, offset", [(1.0, (5e5, 5e6, 100.0)), (1e-15, (0.0, 0.0, 0.0)), (1e-120, (0.0, 0.0, 0.0)),
                                          (1e-300, (0.0, 0.0, 0.0))])
def test_a_scan_in_world_coordinates_or_at_extreme_size_remeshes_in_a_unit_frame(scale, offset):
    # Instant Meshes works in float32 (at a 5e6 offset a unit sphere has no digits left and its
    # field grew until the process was killed); pymeshlab's null-face test is absolute
    import warnings

    sphere = mr.Mesh(*_pymeshlab_sphere())
    ref = mr.semi_regular(sphere, 500)
    moved = sphere.with_vertices(sphere.vertices * scale + np.array(offset))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = mr.semi_regular(moved, 500)
    assert abs(r.fine.n_faces / ref.fine.n_faces - 1) < 0.25
    q = r.quality()
    assert q["distance_max"] < 0.01 and q["folded"] == 0.0
    # everything is handed back where the scan is, in its units
    np.testing.assert_allclose(r.scan.bbox_diagonal, moved.bbox_diagonal, rtol=1e-6)
    np.testing.assert_allclose(r.fine.vertices.mean(axis=0), moved.vertices.mean(axis=0), atol=0.05 * moved.bbox_diagonal)
    assert r.distance.max() <= 2.0 * ref.distance.max() * scale  # projection distances in the scan's units


def _pymeshlab_sphere():
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.create_sphere(subdiv=3)
    m = ms.current_mesh()
    return m.vertex_matrix(), m.face_matrix()


def test_orientation_fix_with_faces_sharing_two_edges():
    # two faces around a valence-2 vertex share two edges: one link between them, not a
    # doubled weight (which read every flip there as a Möbius band)
    from mr.remesh import orient_coherently

    f = mr.datasets.load_data("bunny_semiregular")  # 46 valence-2 vertices
    for i in (10, 500, 1100):
        F = f.faces.copy()
        F[i] = F[i][::-1]
        fixed, n = orient_coherently(mr.Mesh(f.vertices, F))
        assert n == 1 and np.array_equal(fixed.faces, f.faces)
    # and "auto" keeps such a mesh's hierarchy, reversing the face back (reported)
    r = mr.semi_regular(mr.Mesh(f.vertices, F), levels=2)
    assert r.method_used == "keep" and r.levels == 2 and np.array_equal(r.fine.faces, f.faces)
    assert "1 faces of the input reversed" in r.report


def test_a_vertex_joining_many_fans_is_split_into_all_of_them():
    from scipy.spatial.transform import Rotation

    b = mr.datasets.load_scan("bunny", 2000)
    V0 = b.vertices - b.vertices[0]
    K = 6  # six copies of the bunny meeting at one vertex
    V = np.vstack([V0 @ Rotation.from_euler("z", 360 / K * k, degrees=True).as_matrix().T for k in range(K)])
    F = np.vstack([b.faces + k * len(V0) for k in range(K)])
    F[np.isin(F, np.arange(K) * len(V0))] = 0
    scan, repairs = mr.remesh.clean_scan(mr.Mesh(V, F))
    assert scan.is_manifold and scan.n_components == K
    assert any(f"+{K - 1} vertices in {K - 1} rounds" in r for r in repairs)


def test_clean_scan_without_repairs_still_removes_duplicate_faces():
    # (the input's own manifold check waits for the cleaned copy when there are duplicates)
    c = mr.shapes.cube()
    twice = mr.Mesh(c.vertices, np.vstack([c.faces, c.faces]))
    mesh, repairs = mr.remesh.clean_scan(twice, repair=False)
    assert mesh.n_faces == 12 and repairs == ("duplicate faces removed: 0 vertices, 12 faces",)


def test_reversing_flipped_faces_keeps_the_creases():
    c = mr.catmull_clark(mr.shapes.cube(), 2)
    F = c.faces.copy()
    F[0] = F[0, ::-1]
    flipped = mr.Mesh(c.vertices, F).with_sharpness(edge_sharpness=(c.edges[:10], 3.0))
    for method in ("auto", "subdivide"):
        r = mr.semi_regular(flipped, levels=2, method=method)
        kept = r.fine if method == "auto" else r.base
        assert kept.is_consistently_oriented and kept.sharp_edges.size == 10
        assert np.all(kept.edge_sharpness[kept.sharp_edges] == 3.0)


def test_a_failed_instant_meshes_try_slower_than_usual_is_not_retried(monkeypatch):
    # (a thin sheet with creases: a try took 68 s and ended in std::bad_alloc; three more sizes
    # would have followed)
    from mr.remesh import instant

    calls = []

    def failing(*args, **kw):
        calls.append(args[1])
        raise RuntimeError("std::bad_alloc")

    monkeypatch.setattr(instant, "instant_quads", failing)
    monkeypatch.setattr(instant, "RETRY_SECONDS", (0.0, 0.0))  # every try is "slow"
    parts, failed, notes = instant.instant_base(mr.datasets.load_scan("bone", 3000), 400)
    assert len(calls) == 1 and not parts and "not tried at other sizes" in failed[0][2]
    monkeypatch.setattr(instant, "RETRY_SECONDS", (1e9, 0.0))
    calls.clear()
    instant.instant_base(mr.datasets.load_scan("bone", 3000), 400)
    assert len(calls) == len(instant.RETRY_SCALES)


def test_boundary_loops_match_a_walk_along_the_rim():
    from mr.remesh.instant import boundary_loops

    def walk(mesh):  # the reference: follow each rim edge's successor, loops in rim-edge order
        ec = mesh.edge_corners
        c = ec[np.flatnonzero(ec[:, 1] < 0), 0]
        u, v = mesh.face_indices[c], mesh.face_indices[mesh.next_corner[c]]
        if np.unique(u).size != u.size or np.unique(v).size != v.size:
            return None
        nxt, loops, seen = dict(zip(u.tolist(), v.tolist())), [], set()
        for s in u.tolist():
            loop, x = [], s
            while x not in seen:
                seen.add(x)
                loop.append(x)
                x = nxt[x]
            if loop:
                loops.append(loop)
        return loops

    s = mr.datasets.load_scan("bunny", 3000)
    g = mr.shapes.grid(8, 8)
    meshes = [mr.shapes.grid(3, 2), mr.shapes.cube(), mr.shapes.torus(6, 4)]
    meshes += [mr.Mesh(s.vertices, s.faces[np.random.default_rng(k).random(s.n_faces) > 0.05]) for k in range(10)]
    meshes += [mr.Mesh(g.vertices, g.faces[np.random.default_rng(k).random(g.n_faces) > 0.3]) for k in range(10)]
    for m in meshes:
        assert boundary_loops(m) == walk(m)
    assert [len(loop) for loop in boundary_loops(mr.shapes.grid(3, 2))] == [10]
