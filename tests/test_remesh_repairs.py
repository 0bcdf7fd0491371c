"""Repairs of remeshing input and of Instant Meshes' output: fins on non-manifold edges
(``clean_scan``), and the rims of flat or nearly flat open scans (``match_rims``)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import mr
from mr.errors import TopologyError
from mr.mesh import Mesh
from mr.remesh import clean_scan, closest_on_lines, instant
from mr.remesh.clean import _remove_fins

FIN_NOTE = "repaired by removing the faces hanging off them"


def sphere():
    import pyvista as pv

    return mr.Mesh.from_pyvista(pv.Sphere(theta_resolution=30, phi_resolution=30).triangulate().clean())


def with_faces(mesh, new_vertices, new_faces):
    """``mesh`` (uniform faces) with extra vertices (numbered after its own) and faces."""
    V = np.vstack([mesh.vertices, np.reshape(new_vertices, (-1, 3))])
    return mr.Mesh(V, [list(f) for f in mesh.face_list()] + [list(f) for f in new_faces])


def assert_fins_removed(mesh, original, notes):
    assert mesh.is_closed and mesh.is_manifold
    assert mesh.n_faces == original.n_faces and mesh.n_vertices == original.n_vertices
    assert sum(FIN_NOTE in x for x in notes) == 1
    assert not any("repaired by removing faces" in x for x in notes)  # (pymeshlab had nothing left)


# ----------------------------------------------------------------------------- fins
def test_a_fin_on_a_sphere_is_removed_and_the_scan_stays_closed():
    s = sphere()
    a, b = s.faces[100, :2]
    m = with_faces(s, (s.vertices[a] + s.vertices[b]) * 0.75, [[a, b, s.n_vertices]])
    c, notes = clean_scan(m)
    assert_fins_removed(c, s, notes)
    assert notes == ("non-manifold edges: 1 repaired by removing the faces hanging off them: 1 vertices, 1 faces",)
    np.testing.assert_array_equal(c.vertices, s.vertices)  # (the sphere's own, in order)
    # the scan stays closed: field-aligned quads, not the open-scan fallback
    r = mr.semi_regular(m, target_faces=2000, levels=2)
    assert r.remesher == "instant" and r.scan.is_closed
    assert r.quality()["irregular"] <= 0.15


def test_a_fin_of_two_triangles_goes_whole():
    # a quad fin split into two triangles: the second touches the surface only at a vertex,
    # and goes with the first (not left as a fan that pymeshlab splits into a component)
    s = sphere()
    a, b = s.faces[300, :2]
    out = (s.vertices[a] + s.vertices[b]) * 0.8
    n = s.n_vertices
    m = with_faces(s, [out, out + 0.5 * (s.vertices[a] - s.vertices[b])], [[a, b, n], [a, n, n + 1]])
    c, notes = clean_scan(m)
    assert_fins_removed(c, s, notes)
    assert c.n_components == 1


def test_two_fins_on_one_edge():
    s = sphere()
    a, b = s.faces[50, :2]
    n = s.n_vertices
    mid = (s.vertices[a] + s.vertices[b]) / 2
    m = with_faces(s, [mid * 1.3, mid * 1.3 + [0, 0, 0.2]], [[a, b, n], [b, a, n + 1]])
    assert m.edge_face_count.max() == 4
    c, notes = clean_scan(m)
    assert_fins_removed(c, s, notes)


def test_a_fin_on_a_quad_dominant_mesh():
    q = mr.catmull_clark(mr.shapes.cube(), 2)  # 96 quads, closed; made quad-dominant
    tri = mr.Mesh(q.vertices, q.faces[:10]).triangulate()
    mixed = mr.Mesh(q.vertices, [list(f) for f in tri.faces] + [list(f) for f in q.faces[10:]])
    a, b = q.faces[50, :2]
    up = 0.3 * (q.vertices[a] + q.vertices[b])
    m = with_faces(mixed, [q.vertices[a] + up, q.vertices[b] + up],
                   [[a, b, q.n_vertices + 1, q.n_vertices]])  # a quad fin on edge (a, b)
    assert m.nonmanifold_edges.size == 1
    c, notes = clean_scan(m)
    assert c.is_closed and c.is_manifold and c.n_faces == 2 * q.n_faces and c.n_vertices == q.n_vertices
    assert notes == ("non-manifold edges: 1 repaired by removing the faces hanging off them: 2 vertices, 2 faces",)


def test_the_quad_bunny_stays_closed():
    # mr.datasets' quad bunny, triangulated, has 7 fins (after its 7 duplicate faces go);
    # pymeshlab's repair alone left it open, with a face reversed
    c, notes = clean_scan(mr.datasets.quad_scan("bunny", 600))
    assert c.is_closed and c.is_consistently_oriented
    assert notes == ("duplicate faces removed: 0 vertices, 7 faces",
                     "non-manifold edges: 7 repaired by removing the faces hanging off them: 7 vertices, 7 faces")


def three_sheets():
    """Three 4 × 4 triangulated sheets at 120° meeting along the z axis (4 edges with three
    faces each, none of those faces on a sheet's outer rim)."""
    g = mr.shapes.grid(4, 4).triangulate()  # x in [0, 1] away from the axis, y along it
    parts, offset = [], 0
    V = []
    for k in range(3):
        t = 2 * np.pi * k / 3
        X = g.vertices
        V.append(np.stack([X[:, 0] * np.cos(t), X[:, 0] * np.sin(t), X[:, 1]], axis=1))
        parts.append(g.faces + offset)
        offset += g.n_vertices
    V = np.vstack(V)
    F = np.vstack(parts)
    # weld the three copies of the axis (x = 0)
    axis = np.flatnonzero(np.isclose(g.vertices[:, 0], 0))
    for k in (1, 2):
        F[np.isin(F, axis + k * g.n_vertices)] -= k * g.n_vertices
    used, inv = np.unique(F, return_inverse=True)
    return mr.Mesh(V[used], inv.reshape(F.shape))


def test_three_sheets_meeting_at_an_edge_are_left_to_pymeshlab():
    m = three_sheets()
    assert m.nonmanifold_edges.size == 4
    out, edges, faces, vertices = _remove_fins(m)
    assert out is m and (edges, faces, vertices) == (0, 0, 0)  # nothing dangles: unchanged
    c, notes = clean_scan(m)
    assert c.is_manifold
    assert not any(FIN_NOTE in x for x in notes)
    assert any("non-manifold edges: 4 repaired by removing faces" in x for x in notes)


def test_a_fin_is_refused_without_repairs():
    s = sphere()
    a, b = s.faces[100, :2]
    m = with_faces(s, (s.vertices[a] + s.vertices[b]) * 0.75, [[a, b, s.n_vertices]])
    with pytest.raises(TopologyError, match="edge"):
        clean_scan(m, repair=False)


# ----------------------------------------------------------------------------- flat open scans
def disk():
    import pyvista as pv

    return mr.Mesh.from_pyvista(pv.Disc(inner=0, outer=1, r_res=15, c_res=60).triangulate().clean())


def square():
    import pyvista as pv

    return mr.Mesh.from_pyvista(pv.Plane(i_resolution=40, j_resolution=40).triangulate().clean())


def check_rims_on_the_scan(r):
    rim = r.scan.edges[r.scan.boundary_edges]
    P = r.fine.vertices[r.fine.is_boundary_vertex]
    assert np.linalg.norm(closest_on_lines(r.scan.vertices, rim, P) - P, axis=1).max() < 1e-9 * r.scan.bbox_diagonal


def check_quality(r):
    q = r.quality()
    assert r.remesher == "instant", r.report
    assert q["irregular"] <= 0.15
    assert q["distance_mean"] <= 0.001 and q["distance_max"] <= 0.005 and q["folded"] <= 0.0005


@pytest.mark.parametrize("target", [2000, 8000])
def test_a_flat_disk_gets_field_aligned_quads(target):
    r = mr.semi_regular(disk(), target_faces=target, levels=2)
    check_quality(r)
    check_rims_on_the_scan(r)
    assert len(instant.boundary_loops(r.fine)) == 1


@pytest.mark.parametrize("target", [1000, 2000, 4000, 8000])
def test_a_flat_square_gets_field_aligned_quads(target):
    r = mr.semi_regular(square(), target_faces=target, levels=2)
    check_quality(r)
    check_rims_on_the_scan(r)
    assert len(instant.boundary_loops(r.fine)) == 1


def test_a_wavy_square_gets_field_aligned_quads():
    s = square()
    X = s.vertices.copy()
    X[:, 2] = 0.1 * np.sin(3 * X[:, 0]) * np.cos(2 * X[:, 1])
    check_quality(mr.semi_regular(s.with_vertices(X), target_faces=4000, levels=2))


def test_a_small_hole_inside_a_disk_is_kept():
    d = disk()
    keep = np.linalg.norm(d.face_centroids() - [0.4, 0.0, 0.0], axis=1) > 0.15
    holed = mr.Mesh(d.vertices, d.faces[keep])
    r = mr.semi_regular(holed, target_faces=2000, levels=2)
    check_quality(r)
    check_rims_on_the_scan(r)
    assert len(instant.boundary_loops(r.scan)) == len(instant.boundary_loops(r.fine)) == 2
    assert r.fine.euler_characteristic == r.scan.euler_characteristic == 0
    # the fine mesh's inner rim is the hole's
    inner = min(instant.boundary_loops(r.fine), key=len)
    assert np.abs(np.linalg.norm(r.fine.vertices[inner] - [0.4, 0, 0], axis=1) - 0.15).max() < 0.05


def test_match_rims_keeps_a_receded_rim_and_fills_a_hole_next_to_it():
    scan = mr.shapes.grid(12, 12).triangulate()  # the unit square
    g = mr.shapes.grid(10, 10)  # quads of edge 0.09 over [0.05, 0.95]^2: a rim about one edge inside
    holes = [12, 55]  # one row in from its rim; in the middle
    q = mr.Mesh(g.vertices * [0.9, 0.9, 1] + [0.05, 0.05, 0], g.faces[~np.isin(np.arange(100), holes)])
    loops = instant.boundary_loops(q)
    matched = instant.match_rims(q, loops, scan)
    outer = int(np.argmax([len(l) for l in loops]))
    assert matched[outer] == 0 and np.all(np.delete(matched, outer) == -1)
    filled, n = instant._fill_spurious_holes(q, scan)
    assert n == 2 and len(instant.boundary_loops(filled)) == 1
    # a rim 3 edges inside the scan's follows no rim of it
    far = mr.Mesh(g.vertices * [0.625, 0.625, 1] + [0.1875, 0.1875, 0], g.faces)
    assert instant.match_rims(far, instant.boundary_loops(far), scan).tolist() == [-1]


def _perforated(n, cells, hole, inset=0.0):
    """A unit plate of ``n`` x ``n`` quads with a lattice of square holes (``hole`` quads wide,
    one every ``cells`` quads), the plate shrunk by ``inset`` quads on every side."""
    g = mr.shapes.grid(n, n)
    F = g.faces.reshape(n, n, 4)
    keep = np.ones((n, n), bool)
    lo = (cells - hole) // 2
    for i in range(n // cells):
        for j in range(n // cells):
            keep[cells * i + lo: cells * i + lo + hole, cells * j + lo: cells * j + lo + hole] = False
    V = (g.vertices - 0.5) * (1 - 2 * inset / n) + 0.5
    V[:, 2] = 0
    return mr.Mesh(V, F[keep].reshape(-1, 4))


def _all_pairs_match(q, loops, scan):
    """match_rims by its definition, every loop against every rim loop (point-segment distances
    in numpy): the oracle of the pruned search."""
    u, v, lab, k = mr.remesh.clean.rim_edges(scan)
    X, S = q.vertices, scan.vertices
    h = float(np.median(np.linalg.norm(X[q.edges[:, 0]] - X[q.edges[:, 1]], axis=1)))

    def dist(points, a, b):  # (p, m) distances from points to segments a-b
        ab = b - a
        t = np.clip(np.einsum("pmi,mi->pm", points[:, None] - a[None], ab) / np.einsum("mi,mi->m", ab, ab), 0, 1)
        return np.linalg.norm(points[:, None] - (a[None] + t[..., None] * ab[None]), axis=2)

    to_rim = np.array([[np.median(dist(X[l], S[u[lab == j]], S[v[lab == j]]).min(axis=1)) for j in range(k)]
                       for l in map(np.asarray, loops)])
    from_rim = np.array([[np.median(dist(S[u[lab == j]], X[l], X[np.roll(l, -1)]).min(axis=1)) for j in range(k)]
                         for l in map(np.asarray, loops)])
    near = np.array([np.median(dist(X[l], S[u], S[v]).min(axis=1)) for l in map(np.asarray, loops)])
    near = near <= instant.NEAR_RIM_EDGES * h
    out = np.full(len(loops), -1)
    out[near] = np.argmin(to_rim[near], axis=1)
    cost = np.maximum(to_rim, from_rim)
    ok = (cost <= instant.RIM_MATCH_EDGES * h) & ~near[:, None]
    ok[:, np.unique(out[near])] = False
    free_q, free_s = np.ones(len(loops), bool), np.ones(k, bool)
    for c in np.argsort(np.where(ok, cost, np.inf), axis=None)[: int(ok.sum())]:
        i, j = divmod(int(c), k)
        if free_q[i] and free_s[j]:
            out[i], free_q[i], free_s[j] = j, False, False
    return out


@pytest.mark.parametrize("inset, cells, hole, followed", [(0.0, 8, 2, 37), (1.0, 8, 4, 37), (0.5, 8, 3, 37),
                                                          (2.0, 8, 4, 36), (0.0, 16, 2, 1)])
def test_match_rims_of_a_scan_with_many_holes_is_its_definition(inset, cells, hole, followed):
    # 36 holes in the scan; the quads' loops on them, a quad row (or half of one) inside them,
    # two rows inside (the outer rim no longer followed), or holes of their own elsewhere: the
    # pruned search (a scan with 400 holes took 124 s of semi_regular) matches exactly what
    # all pairs give
    scan = _perforated(48, 8, 4).triangulate()
    q = _perforated(48, cells, hole, inset)
    loops = instant.boundary_loops(q)
    assert mr.remesh.clean.rim_edges(scan)[3] == 37
    got = instant.match_rims(q, loops, scan)
    np.testing.assert_array_equal(got, _all_pairs_match(q, loops, scan))
    assert (got >= 0).sum() == followed


def test_semi_regular_reports_its_stages_as_they_start():
    said = []
    r = mr.semi_regular(mr.datasets.load_scan("bone"), 4000, 1, progress=said.append)
    assert [m.split(" ")[0] for m in said] == ["cleaning", "quad", "1"]
    assert "Instant Meshes" in said[1] and "fitted level by level" in said[2]
    said.clear()
    mr.semi_regular(mr.datasets.load_scan("bone"), 4000, 1, remesher="pairing", progress=said.append)
    assert "decimation and triangle pairing" in said[1]
    with pytest.raises(mr.MeshError, match="progress must be a callable"):
        mr.semi_regular(mr.datasets.load_scan("bone"), 4000, 1, progress="yes")


def test_a_large_sheet_hanging_off_an_edge_is_not_a_fin():
    # a 128-triangle panel glued to a 200-triangle sheet by one edge: left to pymeshlab (which
    # removes a face there), not deleted whole as a fin would be
    from mr.remesh.clean import MAX_FIN_FACES

    g = mr.shapes.grid(10, 10).triangulate()
    g = Mesh(g.vertices, g.faces[:200])
    p = mr.shapes.grid(8, 8).triangulate()
    a, b = g.edges[np.flatnonzero(g.edge_face_count == 2)[0]]  # an interior edge of the sheet
    # the panel's first rim edge is put on the sheet's edge (a, b), its other vertices above it
    pa, pb = p.edges[p.boundary_edges[0]]
    P = p.vertices.copy()
    P[:, 2] = P[:, 1]
    P += g.vertices[a] - P[pa]
    P[pb] = g.vertices[b]
    idx = np.arange(p.n_vertices) + g.n_vertices
    idx[pa], idx[pb] = a, b
    m = Mesh(np.vstack([g.vertices, P]), np.vstack([g.faces, idx[p.faces]]))
    assert m.nonmanifold_edges.size == 1
    out, edges, faces, vertices = _remove_fins(m)
    assert faces == 0 and p.n_faces > MAX_FIN_FACES



# --------------------------------------------------------------- base vertices of two faces

def _cyclic(faces):
    """Faces as a set of tuples, each rotated to start at its smallest vertex (orientation kept)."""
    out = set()
    for f in faces:
        k = int(np.argmin(f))
        out.add(tuple(int(v) for v in np.roll(f, -k)))
    return out


def _split(mesh, quads):
    """``mesh`` with each of ``quads`` cut in two by a new vertex at its centre joined to two
    opposite corners: the new vertices have two faces each."""
    faces = [list(f) for f in mesh.face_list()]
    V = [mesh.vertices]
    n = mesh.n_vertices
    for q in quads:
        p0, p1, p2, p3 = faces[q]
        V.append(mesh.vertices[[p0, p1, p2, p3]].mean(axis=0, keepdims=True))
        faces[q] = [n, p0, p1, p2]
        faces.append([n, p2, p3, p0])
        n += 1
    return mr.Mesh(np.vstack(V), faces)


def test_dissolving_two_valent_vertices_gives_the_quads_back():
    from mr.remesh.clean import dissolve_two_valent

    cube = mr.catmull_clark(mr.shapes.cube())  # 24 quads
    split = _split(cube, [0, 5, 11, 17])
    assert split.is_manifold and split.is_consistently_oriented
    out, k = dissolve_two_valent(split)
    assert k == 4 and out.is_consistently_oriented and out.is_closed
    np.testing.assert_array_equal(out.vertices, cube.vertices)
    assert _cyclic(out.face_list()) == _cyclic(cube.face_list())
    assert dissolve_two_valent(cube) == (cube, 0)  # nothing to do: the same mesh


def test_dissolving_goes_on_to_a_neighbour_left_with_two_faces_if_asked():
    from mr.remesh.clean import dissolve_two_valent

    X = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0], [0.75, 0.5, 0]])
    # the square (0, 1, 2, 3) cut by 4 into (4, 0, 1, 2) and (4, 2, 3, 0), the first cut again
    # by 5 between 4 and 1: 5 has two faces, and 4 has two once 5 is gone
    m = mr.Mesh(X, [[5, 4, 0, 1], [5, 1, 2, 4], [4, 2, 3, 0]])
    assert m.is_manifold and m.is_consistently_oriented
    out, k = dissolve_two_valent(m)  # 4 was no dart of the input: it stays
    assert k == 1 and _cyclic(out.face_list()) == {(0, 1, 2, 4), (0, 4, 2, 3)}
    out, k = dissolve_two_valent(m, cascade=True)
    assert k == 2 and _cyclic(out.face_list()) == {(0, 1, 2, 3)}


def test_a_chain_of_darts_sharing_faces_goes_in_rounds():
    """Darts u, w, x, each sharing a face with the next: no two merges of a round share a
    face, and every dart of the input goes (u and x first, then w)."""
    from mr.remesh.clean import dissolve_two_valent

    cube = mr.catmull_clark(mr.shapes.cube())
    faces = [list(f) for f in cube.face_list()]
    p0, p1, p2, p3 = faces[0]
    n = cube.n_vertices
    u, w, x = n, n + 1, n + 2
    centre = cube.vertices[faces[0]].mean(axis=0)
    faces[0] = [u, p0, p1, p2]
    faces += [[w, p0, u, p2], [x, p2, p3, p0], [x, p0, w, p2]]
    m = mr.Mesh(np.vstack([cube.vertices, [centre, centre, centre]]), faces)
    assert m.is_manifold and m.is_consistently_oriented
    assert np.flatnonzero(m.vertex_face_count == 2).tolist() == [u, w, x]
    out, k = dissolve_two_valent(m)
    assert k == 3 and _cyclic(out.face_list()) == _cyclic(cube.face_list())


def test_dissolving_n_gons_components_and_unused_vertices():
    from mr.remesh.clean import dissolve_two_valent

    # a pentagon and a hexagon round v = 7 make a 7-gon; a second component (a split square
    # far away) and an unused vertex keep their order
    X = np.vstack([np.random.default_rng(0).random((8, 3)), [[9.0, 9, 9]],
                   [[10.0, 0, 0], [11, 0, 0], [11, 1, 0], [10, 1, 0], [10.5, 0.5, 0]]])
    faces = [[7, 0, 1, 2, 3], [7, 3, 4, 5, 6, 0], [13, 9, 10, 11], [13, 11, 12, 9]]
    m = mr.Mesh(X, faces)
    assert m.is_manifold and m.is_consistently_oriented
    out, k = dissolve_two_valent(m)
    assert k == 2 and out.n_vertices == 12 and out.n_components == 3  # (the unused vertex counts)
    np.testing.assert_array_equal(out.vertices, np.delete(X, [7, 13], axis=0))
    assert _cyclic(out.face_list()) == _cyclic([[0, 1, 2, 3, 4, 5, 6], [8, 9, 10, 11]])


def test_dissolving_refuses_unoriented_input_and_keeps_closed_triples():
    from mr.remesh.clean import dissolve_two_valent

    X = np.random.default_rng(1).random((5, 3))
    # a closed surface of three quads: merging two of them would make a pillow of two faces
    # on the same four vertices
    triple = mr.Mesh(X, [[4, 3, 2, 1], [0, 1, 2, 3], [0, 3, 4, 1]])
    assert triple.is_manifold and triple.is_consistently_oriented
    assert dissolve_two_valent(triple)[1] == 0
    flipped = mr.Mesh(X[:5], [[4, 0, 1, 2], [4, 0, 3, 2]])  # the second face turned over
    with pytest.raises(mr.MeshError, match="dissolve_two_valent"):
        dissolve_two_valent(flipped)
    with pytest.raises(mr.MeshError, match="cascade"):
        dissolve_two_valent(triple, cascade="yes")
    with pytest.raises(mr.MeshError, match="mr.Mesh"):
        dissolve_two_valent("a mesh")


def test_dissolving_leaves_rims_pillows_and_triangle_pairs():
    from mr.remesh.clean import dissolve_two_valent

    g = mr.shapes.grid(3, 3)  # boundary vertices with two faces stay
    assert dissolve_two_valent(g)[1] == 0
    X = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    pillow = mr.Mesh(X, [[0, 1, 2, 3], [0, 3, 2, 1]])  # every vertex has two faces
    assert dissolve_two_valent(pillow)[1] == 0
    X = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, 0.4, 0]])
    # a triangle and a quad round vertex 3: one triangle
    tri_quad = mr.Mesh(X, [[3, 0, 1], [3, 1, 2, 0]])
    out, k = dissolve_two_valent(tri_quad)
    assert k == 1 and _cyclic(out.face_list()) == {(0, 1, 2)}


def test_instant_bases_lose_their_darts_and_paired_bases_keep_them():
    """Instant Meshes' base of pymeshlab's airplane at 20 000 fine quads has 2 darts; they are
    dissolved. A paired base keeps its own (dissolving them folded more fine faces)."""
    from mr.remesh import semi_regular

    def darts(b):
        return int(np.count_nonzero((b.vertex_face_count == 2) & ~b.is_boundary_vertex))

    r = semi_regular(mr.datasets.load_scan("airplane"), 20000)
    assert r.remesher == "instant"
    assert any(re.search(r"\d+ base vert(?:ex|ices) with two faces dissolved", note) for note in r.repairs)
    assert darts(r.base) == 0
    paired = semi_regular(mr.datasets.load_scan("bone"), 4000, remesher="pairing")
    assert darts(paired.base) > 0 and not any("dissolved" in note for note in paired.repairs)
    assert abs(paired.fine.n_faces / 4000 - 1) <= 0.05


def test_darts_on_both_sides_of_a_face_make_no_pillow_and_creases_stay():
    from mr.remesh.clean import dissolve_two_valent

    X = np.random.default_rng(2).random((6, 3))
    # the quad (0, 1, 2, 3) split by a dart on top and one underneath: merging both in one
    # round would give two faces on the same four vertices
    m = mr.Mesh(X, [[4, 0, 1, 2], [4, 2, 3, 0], [5, 0, 3, 2], [5, 2, 1, 0]])
    out, k = dissolve_two_valent(m)
    assert k == 1 and out.n_faces == 3 and out.is_manifold and out.is_consistently_oriented
    sets = [frozenset(f) for f in out.face_list()]
    assert len(set(sets)) == len(sets)
    # an edge's sharpness and a vertex's stay where their vertices do
    g = mr.shapes.grid(3, 3)
    split = _split(g, [4])  # the middle quad, cut by a dart
    sharp = split.with_sharpness(edge_sharpness=([[0, 1]], [2.0]), vertex_sharpness=([15], [10.0]))
    out, k = dissolve_two_valent(sharp)
    assert k == 1
    e = out.edges[out.sharp_edges]
    assert e.tolist() == [[0, 1]] and out.edge_sharpness[out.sharp_edges].tolist() == [2.0]
    assert np.flatnonzero(out.vertex_sharpness).tolist() == [15] and out.vertex_sharpness[15] == 10.0


def test_split_seams_are_welded_on_the_paths_that_keep_or_subdivide_the_mesh():
    from mr.remesh import weld_coincident

    cube = mr.shapes.cube()
    closed, merged = weld_coincident(cube)
    assert closed is cube and merged == 0  # (nothing on a closed mesh's boundary to look at)
    # a quad soup, as exporters write split normals: every face its own four corners
    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 1)
    soup = mr.Mesh(fine.vertices[fine.faces].reshape(-1, 3), np.arange(4 * fine.n_faces).reshape(-1, 4))
    r = mr.semi_regular(soup, levels=2)
    assert r.method_used == "keep" and r.levels == 2 and r.fine.is_closed and r.fine.n_components == 1
    assert any("576 duplicate boundary vertices merged" in x for x in r.repairs)
    ed = mr.Editor(soup, levels=2, prepare="auto")
    assert ed.fine.n_vertices == fine.n_vertices and ed.move([0], [0.0, 0.01, 0.0]).changed.size > 25
    base = mr.Mesh(cube.vertices[cube.faces].reshape(-1, 3), np.arange(24).reshape(6, 4))
    s = mr.semi_regular(base, levels=1, method="subdivide")
    assert s.base.n_vertices == 8 and s.base.is_closed and "16 duplicate boundary vertices merged" in s.report
    # creases follow the weld (a sharp edge of the soup's first face)
    creased = base.with_sharpness(edge_sharpness=([[0, 1]], [2.0]))
    welded, _ = weld_coincident(creased)
    assert np.count_nonzero(welded.edge_sharpness == 2.0) == 1
    # a merge that would make the mesh non-manifold is not made: two squares touching at a corner
    bow = mr.Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0], [2, 2, 0], [1, 2, 0]],
                  [[0, 1, 2, 3], [4, 5, 6, 7]])
    same, merged = weld_coincident(bow)
    assert same is bow and merged == 0


def test_a_strip_thinner_than_its_quads_skips_instant_meshes():
    # a 10 x 1e-4 strip of 20 triangles: Instant Meshes' fields took 59 s to fail on it
    strip = mr.shapes.grid(10, 1, size=(10.0, 1e-4)).triangulate()
    res = mr.semi_regular(strip, 20000, levels=2)
    assert "too thin for field-aligned quads of its share (1250): about 0.0001 wide" in str(res.report)
    assert res.method_used == "remesh" and res.base.n_faces == 10
    assert np.abs(res.fine.vertices[:, 1]).max() <= 1e-4 + 1e-12  # (the fine mesh stays on the strip)


def test_many_components_split_and_orient_in_a_few_passes():
    from mr.remesh import orient_coherently
    from mr.remesh.instant import _split_components

    tet = mr.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    n = 3000  # (one pass over the whole mesh per component: 0.44 s here, 30 s at 30,000; orient 3.8 s)
    rng = np.random.default_rng(0)
    V = np.vstack([tet.vertices + 3.0 * i for i in range(n)])
    F = np.vstack([tet.faces + 4 * i for i in range(n)])
    perm = rng.permutation(V.shape[0])  # vertices of the components interleaved
    inv = np.argsort(perm)
    F[::4] = F[::4, ::-1]  # one face of every tetrahedron flipped
    mesh = mr.Mesh(V[perm], inv[F])
    fixed, flipped = orient_coherently(mesh)
    assert fixed.is_consistently_oriented and flipped == n
    parts = _split_components(fixed)
    assert len(parts) == n
    for i in (0, 1234, n - 1):  # in order of first face, vertices by id, faces in order
        p = parts[i]
        used = np.unique(fixed.faces[4 * i:4 * i + 4])
        np.testing.assert_array_equal(p.vertices, fixed.vertices[used])
        np.testing.assert_array_equal(used[p.faces], fixed.faces[4 * i:4 * i + 4])
