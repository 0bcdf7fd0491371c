"""semi_regular as the one way in (issue 15): methods, robustness on every offline sample scan,
quality thresholds on representative scans, broken inputs."""

from __future__ import annotations

import os

import numpy as np
import pytest

import mr
from mr.errors import TopologyError
from mr.mesh import Mesh
from mr.remesh import UNFOLD_BUDGET, closest_on_lines, feature_edges, instant



def test_instant_meshes_is_installed():
    # a dependency of the package (pyproject.toml): its absence must fail, not skip, the quality tests
    assert instant.available()


def pv_example(name):
    from pyvista import examples

    return os.path.join(os.path.dirname(examples.__file__), name + ".ply")


def sample_path(name):
    import pymeshlab

    return os.path.join(os.path.dirname(pymeshlab.__file__), "tests", "sample_meshes", name)


SAMPLES = {
    "bunny": lambda: mr.datasets.load_scan("bunny", 20_000),
    "cow": lambda: sample_path("cow.obj"),
    "bone": lambda: sample_path("bone.ply"),
    "airplane": lambda: sample_path("airplane.obj"),
    "bunny10k_open": lambda: sample_path("bunny10k_textured.obj"),
    "pv_ant_15_components": lambda: pv_example("ant"),
    "pv_nut": lambda: pv_example("nut"),
    "pv_sphere": lambda: pv_example("sphere"),
    "pv_airplane_open": lambda: pv_example("airplane"),
}


def check_hierarchy(r):
    fine = r.fine
    assert np.all(fine.face_sizes == 4) and fine.is_manifold and fine.is_consistently_oriented
    np.testing.assert_array_equal(fine.faces, mr.catmull_clark(r.base, r.levels, r.boundary).faces)
    mr.unsubdivide(fine)  # what the editor needs
    assert np.isfinite(fine.vertices).all()


# ----------------------------------------------------------------------------- robustness
@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_every_sample_scan(name):
    r = mr.semi_regular(SAMPLES[name](), target_faces=4000, levels=1)
    assert r.method_used == "remesh" and set(r.remesher.split("+")) <= {"instant", "tube", "pairing", "hybrid"}
    check_hierarchy(r)
    if name == "cow":  # Instant Meshes loses its thin parts: the patched base is made too, and here loses
        assert r.remesher == "pairing" and "kept the paired one" in r.report
    assert r.report.startswith("remeshed:")
    q = r.quality()
    assert q["distance_mean"] < 0.005  # every scan: the fine mesh is on the scan


# ----------------------------------------------------------------------------- quality
@pytest.fixture(scope="module")
def results():
    return {n: mr.semi_regular(SAMPLES[n](), target_faces=20_000, levels=2)
            for n in ("bone", "pv_sphere", "airplane", "pv_ant_15_components")}


@pytest.mark.parametrize("name, remesher", [("bone", "instant"), ("pv_sphere", "instant"), ("airplane", "instant"),
                                            ("pv_ant_15_components", "instant+tube")])
def test_quality_thresholds(results, name, remesher):
    """Every goal of issue 15 (the ant's scan folds itself on 5.7 % of its triangles, at its
    knife-thin legs: the fine copies of those folds are smoothed out within the budget)."""
    r = results[name]
    q = r.quality()
    assert r.remesher == remesher
    assert q["irregular"] <= 0.15
    assert q["distance_mean"] <= 0.001
    assert q["distance_max"] <= 0.005
    assert q["folded"] <= 0.0005


def test_field_aligned_beats_pairing():
    scan = mr.datasets.load_scan("bone")
    im = mr.semi_regular(scan, 8000, 2)
    old = mr.semi_regular(scan, 8000, 2, remesher="pairing")
    assert im.quality()["irregular"] <= 0.15 < 0.4 < old.quality()["irregular"]


def test_instant_meshes_prints_nothing(capfd):
    mr.semi_regular(mr.datasets.load_scan("bone"), 2000, 1)
    out, err = capfd.readouterr()
    assert "Instant" not in out + err and "Collapsing" not in out + err


def test_feature_lines_of_a_cad_part():
    r = mr.semi_regular(pv_example("nut"), target_faces=20_000, levels=2, feature_angle=60)
    assert len(r.base_features) >= 10
    assert len(r.fine_features) == 4 * len(r.base_features)
    # fine feature vertices lie on the scan's feature lines
    lines = r.scan.edges[feature_edges(r.scan, 60)]
    fv = np.unique(r.fine_features)
    P = r.fine.vertices[fv]
    d = np.linalg.norm(closest_on_lines(r.scan.vertices, lines, P) - P, axis=1)
    assert d.max() < 1e-9 * r.scan.bbox_diagonal
    assert r.quality()["folded"] <= 0.0005
    # the feature lines are infinitely sharp creases of the base and of the fine mesh
    for m, pairs in ((r.base, r.base_features), (r.fine, r.fine_features)):
        assert m.has_creases
        sharp = np.sort(m.edges[m.edge_sharpness >= mr.creases.INFINITE], axis=1)
        np.testing.assert_array_equal(np.unique(sharp, axis=0), np.unique(np.sort(pairs, axis=1), axis=0))
    np.testing.assert_array_equal(mr.catmull_clark(r.base, r.levels).edge_sharpness > 0,
                                  r.fine.edge_sharpness > 0)


def test_no_features_no_creases():
    r = mr.semi_regular(pv_example("sphere"), target_faces=2000, levels=1)
    assert len(r.base_features) == 0 and not r.base.has_creases and not r.fine.has_creases


# ----------------------------------------------------------------------------- methods
def test_auto_methods():
    tri = mr.datasets.load_scan("bone", 2000)
    assert mr.semi_regular(tri, 2000, 1).method_used == "remesh"
    artist = mr.datasets.quad_scan("bunny", 600)  # quads and some triangles
    r = mr.semi_regular(artist, levels=2)
    assert r.method_used == "subdivide" and r.base is artist  # exactly the artist's mesh
    check_hierarchy(r)
    np.testing.assert_array_equal(r.fine.vertices, mr.catmull_clark(artist, 2).vertices)
    kept = mr.semi_regular(r.fine, levels=3)
    assert kept.method_used == "keep" and kept.fine is r.fine and kept.levels >= 1
    assert "kept" in kept.report
    forced = mr.semi_regular(artist, 2000, 1, method="remesh")
    assert forced.method_used == "remesh"


def test_subdivide_ngons_and_orientation():
    c = mr.shapes.cube()
    ngon = Mesh.from_flat(c.vertices, np.concatenate([c.faces[:5].ravel(), c.faces[5][::-1]]),
                          np.arange(0, 25, 4))  # one face reversed
    r = mr.semi_regular(ngon, levels=1, method="subdivide")
    assert r.base.is_consistently_oriented and "reversed" in r.report
    check_hierarchy(r)


# ----------------------------------------------------------------------------- broken input
@pytest.fixture(scope="module")
def bone():
    return mr.datasets.load_scan("bone")


def test_flipped_patch_is_reoriented(bone):
    F = bone.faces.copy()
    F[:300] = F[:300, ::-1]
    r = mr.semi_regular(Mesh(bone.vertices, F), 4000, 1)
    assert any("orientation" in x for x in r.repairs)
    check_hierarchy(r)


def test_nonmanifold_fan_is_repaired(bone):
    V = np.vstack([bone.vertices, bone.vertices[bone.faces[0]].mean(0) + 0.01])
    F = np.vstack([bone.faces, [[bone.faces[0, 0], bone.faces[0, 1], len(V) - 1]]])  # a fin
    r = mr.semi_regular(Mesh(V, F), 4000, 1)
    assert any("non-manifold" in x for x in r.repairs)
    check_hierarchy(r)


def test_holes_and_two_components(bone):
    keep = np.ones(bone.n_faces, bool)
    keep[[5, 900, 1800]] = False  # three one-triangle holes: too small for any base, closed
    centre = bone.vertices[bone.faces[1200, 0]]
    near = np.linalg.norm(bone.face_centroids() - centre, axis=1) < 0.08 * bone.bbox_diagonal
    keep[near] = False  # and one hole a few base faces wide, kept
    holed = Mesh(bone.vertices, bone.faces[keep])
    two = Mesh(np.vstack([holed.vertices, holed.vertices + [holed.bbox_diagonal, 0, 0]]),
               np.vstack([holed.faces, holed.faces + holed.n_vertices]))
    r = mr.semi_regular(two, 4000, 1)
    check_hierarchy(r)
    assert r.fine.n_components == 2 and not r.fine.is_closed
    from mr.remesh.pairing import topology_signature

    assert topology_signature(r.fine)[2] == 2  # the wide hole of each copy
    assert any("closed 6 hole(s)" in note for note in r.repairs)


def test_small_holes_are_closed_and_decimation_that_changes_topology_is_refused():
    # a scan riddled with one-triangle holes (a base of a few hundred faces cannot keep them):
    # they are closed and the result has the scan's topology otherwise
    from mr.remesh.pairing import topology_signature

    s = mr.datasets.load_scan("bunny", 6000)
    keep = np.random.default_rng(1).random(s.n_faces) > 0.02
    r = mr.semi_regular(Mesh(s.vertices, s.faces[keep]), target_faces=4000)
    check_hierarchy(r)
    assert topology_signature(r.fine)[0] == topology_signature(r.scan)[0] == 1
    assert any("hole(s) of the scan with rims shorter than" in note for note in r.repairs)
    assert topology_signature(r.scan)[2] <= 3  # (of ~100 holes, the few wider ones stay)
    # a thin closed box decimated below its thickness: the repaired decimation is another
    # surface, so no base is made from it and the error says why, in the scan's terms
    import pyvista as pv

    box = Mesh.from_pyvista(pv.Box(bounds=(0, 1, 0, 1, 0, 0.05), level=30, quads=False).triangulate().clean())
    with pytest.raises(TopologyError, match="cannot be decimated to .* without changing its topology"):
        mr.semi_regular(box, target_faces=4000, remesher="pairing")


def test_non_orientable_input_is_named():
    N = 24
    t = np.linspace(0, 2 * np.pi, N, endpoint=False)
    V = [[(1 + s * np.cos(a / 2)) * np.cos(a), (1 + s * np.cos(a / 2)) * np.sin(a), s * np.sin(a / 2)]
         for a in t for s in (-0.3, 0.3)]
    F = []
    for i in range(N):
        j = (i + 1) % N
        c, d = (2 * j + 1, 2 * j) if j == 0 else (2 * j, 2 * j + 1)
        F += [[2 * i, c, d], [2 * i, d, 2 * i + 1]]
    with pytest.raises(TopologyError, match="scan is non-orientable"):
        mr.semi_regular(Mesh(np.array(V), F), 2000, 1)


def test_subdivide_refuses_nonmanifold_input():
    fin = Mesh(np.eye(5, 3), [[0, 1, 2, 3], [0, 1, 4, 2], [1, 0, 3, 4]])
    with pytest.raises(TopologyError, match="on the input mesh"):
        mr.semi_regular(fin, method="subdivide")


# ----------------------------------------------------------------------------- fitting
def test_line_casts_match_a_sphere():
    from mr.remesh._locate import TriangleLocator

    import pyvista as pv

    # evenly sized triangles (a UV sphere's pole fans are the documented blind spot)
    sphere = mr.Mesh.from_pyvista(pv.Icosphere(radius=1.0, nsub=4))
    loc = TriangleLocator(sphere.vertices, sphere.faces)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origins = 0.9 * d  # inside, 0.1 below the surface along the normal
    cells, X, s = loc.cast(origins, 2.0 * d, 0.1, facing=0.0)
    assert np.all(cells >= 0)
    # every hit is on the line, on its triangle's plane, and on the polyhedral sphere's side
    np.testing.assert_allclose(X, origins + s[:, None] * 2.0 * d, atol=1e-12)
    tri = sphere.vertices[sphere.faces[cells]]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert np.abs(np.einsum("ij,ij->i", X - tri[:, 0], n)).max() < 1e-12
    assert np.all((np.linalg.norm(X, axis=1) > 0.99) & (np.linalg.norm(X, axis=1) <= 1 + 1e-12))
    assert np.all(s > 0)
    # the back of the sheet does not count with facing=0; too short a reach misses
    assert np.all(loc.cast(origins, -d, 0.5, facing=0.0)[0] == -1)
    assert np.all(loc.cast(origins, d, 0.05)[0] == -1)


@pytest.fixture(scope="module")
def bunny_results():
    scan = sample_path("bunny.obj")
    return mr.semi_regular(scan, 20_000, 2), mr.semi_regular(scan, 20_000, 2, refine=False)


def test_fitting_reaches_the_ear_tips(bunny_results):
    fitted, plain = bunny_results
    q, q0 = fitted.quality(), plain.quality()
    # the plain closest-point projection leaves the ear tips uncovered (about 2 %)
    assert q0["distance_max"] > 0.01
    assert q["distance_max"] <= 0.005 and q["distance_mean"] <= 0.001 and q["folded"] <= 0.0005
    assert q["irregular"] <= 0.15
    check_hierarchy(fitted)
    # the fitted vertices are on the scan
    _, P = mr.remesh.closest_points(fitted.scan, fitted.fine.vertices)
    assert np.abs(P - fitted.fine.vertices).max() < 1e-9 * fitted.scan.bbox_diagonal


def test_cad_part_passes_the_thresholds():
    r = mr.semi_regular(pv_example("nut"), 20_000, 2)
    q = r.quality()
    assert r.remesher == "instant"
    assert q["distance_max"] <= 0.005 and q["distance_mean"] <= 0.001 and q["folded"] <= 0.0005


def test_knife_edges_are_rounded_within_the_budget_and_stay_creases():
    """pyvista's airplane: wings and tail whose trailing edges turn by up to 164° (the scan folds
    on 2.7 % of its triangles). Their fine copies fold; the unfold may move the feature
    vertices there, within the distance budget of the surface and of the lines (pinned, 0.95 % of
    the fine faces folded; smoothed, 0.12 %; with the solve for what smoothing leaves, none)."""
    r = mr.semi_regular(pv_example("airplane"), 20_000, 2)
    q = r.quality()
    assert q["folded"] <= 0.0005
    assert q["distance_max"] <= 0.005 and q["distance_mean"] <= 0.001 and q["irregular"] <= 0.15
    # the knife edges are still creases of the base; the fine feature vertices the unfold moved
    # (141, 107 of them on knife edges) stay within the budget of the scan's feature lines
    assert len(r.base_features) >= 60 and r.base.has_creases
    lines = r.scan.edges[feature_edges(r.scan, r.feature_angle)]
    X = r.fine.vertices[np.unique(r.fine_features)]
    off = np.linalg.norm(closest_on_lines(r.scan.vertices, lines, X) - X, axis=1) / r.scan.bbox_diagonal
    assert np.mean(off < 1e-9) >= 0.4
    assert off.max() <= UNFOLD_BUDGET


# ----------------------------------------------------------------------------- open scans
def holed(mesh, centres, radius):
    """``mesh`` without the faces whose centroid is within ``radius`` of one of ``centres``."""
    C = mesh.face_centroids()
    keep = np.ones(mesh.n_faces, bool)
    for c in centres:
        keep &= np.linalg.norm(C - c, axis=1) > radius
    return Mesh(mesh.vertices, mesh.faces[keep])


def test_instant_meshes_keeps_the_holes_of_an_open_scan(bone):
    # two holes several base faces wide: Instant Meshes closes them, the cut opens them again
    V = bone.vertices
    scan = holed(bone, [V[np.argmax(V[:, 0])], V[np.argmax(V[:, 1])]], 0.05 * bone.bbox_diagonal)
    r = mr.semi_regular(scan, 8000, 2)
    assert r.remesher == "instant" and any("over holes" in x for x in r.repairs)
    check_hierarchy(r)
    loops = instant.boundary_loops(r.fine)
    assert len(loops) == len(instant.boundary_loops(r.scan)) == 2
    assert r.fine.euler_characteristic == r.scan.euler_characteristic
    # the rims are on the scan's rims
    rim = r.scan.edges[r.scan.boundary_edges]
    P = r.fine.vertices[r.fine.is_boundary_vertex]
    assert np.linalg.norm(closest_on_lines(r.scan.vertices, rim, P) - P, axis=1).max() < 1e-9 * r.scan.bbox_diagonal
    q = r.quality()
    assert q["irregular"] <= 0.15 and q["distance_mean"] <= 0.001 and q["folded"] <= 0.0005


def test_cut_holes_removes_the_faces_over_a_hole():
    g = mr.shapes.grid(8, 8)
    inside = np.linalg.norm(g.face_centroids()[:, :2] - g.face_centroids()[:, :2].mean(0), axis=1)
    hole = inside < np.sort(inside)[4] + 1e-9  # the 4 middle faces
    scan = Mesh(g.vertices, g.faces[~hole]).triangulate()
    cut, n = instant.cut_holes(g, scan)
    assert n == hole.sum() and cut.n_faces == g.n_faces - n
    assert instant.check_against(cut, scan) == ""
    # a scan without holes: nothing to cut
    assert instant.cut_holes(g, g.triangulate())[1] == 0


def test_check_against_names_a_lost_hole():
    g = mr.shapes.grid(8, 8)
    c = g.face_centroids()
    hole = np.linalg.norm(c[:, :2] - c[:, :2].mean(0), axis=1) < 0.3 * np.ptp(c[:, 0])
    scan = Mesh(g.vertices, g.faces[~hole]).triangulate()
    assert "boundary loops" in instant.check_against(g, scan)


def test_check_against_names_a_topology_change_by_euler_characteristic():
    # a torus of quads for a sphere-like scan: χ + loops 0 instead of 2 (genus 1 instead of 0)
    why = instant.check_against(mr.shapes.torus(8, 6), mr.shapes.cube().triangulate())
    assert why == "Euler characteristic + boundary loops 0 instead of 2 (2 − 2·genus)"


def test_feature_lines_need_smooth_sides():
    from mr.remesh import clean_scan
    from mr.remesh.fitting import crease_lines

    nut, _ = clean_scan(pv_example("nut"))
    cow, _ = clean_scan(sample_path("cow.obj"))
    # a CAD part: every edge sharper than 60° is a line between smooth faces
    np.testing.assert_array_equal(crease_lines(nut, 60.0), feature_edges(nut, 60.0))
    # a coarse organic scan: most of its sharp edges have bent edges beside them
    assert len(crease_lines(cow, 60.0)) < 0.5 * len(feature_edges(cow, 60.0))
    # the kept ones have no edge bent between 20° and 60° in their two triangles
    from mr.creases import dihedral_angles

    a = dihedral_angles(cow)
    kept = crease_lines(cow, 60.0)
    side = cow.corner_edge.reshape(-1, 3)[cow.corner_face[cow.edge_corners[kept]]].reshape(-1)
    assert not np.any((a[side] >= 20.0) & (a[side] <= 60.0))


def test_maybe_far_never_misses_a_far_point(bone):
    from mr.remesh import closest_points
    from mr.remesh._project import maybe_far

    rng = np.random.default_rng(5)
    h = 0.01 * bone.bbox_diagonal
    pts = bone.vertices[rng.integers(0, bone.n_vertices, 3000)] + rng.normal(0, h, (3000, 3))
    d = np.linalg.norm(closest_points(bone, pts)[1] - pts, axis=1)
    flagged = np.zeros(len(pts), bool)
    flagged[maybe_far(bone, pts, h)] = True
    assert np.all(flagged[d > h])  # every far point is flagged
    assert np.all(d[~flagged] <= h)  # an unflagged point is near
    assert flagged.sum() < 0.5 * len(pts)  # and the filter spares most exact queries


def test_open_scan_with_five_holes_keeps_field_aligned_quads():
    r = mr.semi_regular(sample_path("bunny10k_textured.obj"), 20_000, 2)
    assert r.remesher == "instant"
    check_hierarchy(r)
    n_scan = len(instant.boundary_loops(r.scan))
    n_fine = len(instant.boundary_loops(r.fine))
    # same genus; every hole wider than a base face is open
    assert r.fine.euler_characteristic + n_fine == r.scan.euler_characteristic + n_scan
    assert n_scan - 1 <= n_fine <= n_scan
    q = r.quality()
    # every threshold: a rim vertex is pulled into the notch of a hole the rim cut across
    # (0.78 % of the diagonal from the scan without it)
    assert q["irregular"] <= 0.15 and q["distance_mean"] <= 0.001 and q["folded"] <= 0.0005
    assert q["distance_max"] <= 0.005


def test_a_rim_vertex_is_pulled_into_a_notch_of_the_scans_rim():
    from mr.remesh.fitting import _pull_rim_notches
    from mr.remesh.unfold import umbrella

    # the scan: a fine triangulated square with a notch cut into its top edge around x = 0.5;
    # the surface: a 3 x 3 quad grid over it, whose top rim cuts straight across the notch
    tri = mr.shapes.grid(12, 12).triangulate()
    c = tri.face_centroids()
    scan = mr.Mesh(tri.vertices, tri.faces[~((np.abs(c[:, 0] - 0.5) < 0.08) & (c[:, 1] > 0.9))])
    mesh = mr.shapes.grid(3, 3)
    P = mesh.vertices.copy()
    rim = mesh.is_boundary_vertex
    A, W = umbrella(mesh)
    pulled = _pull_rim_notches(mesh, scan, P, A, W, rim.copy(), rim, np.zeros(mesh.n_vertices, bool),
                               0.05, 2 / 3, 2, 3)
    assert pulled.sum() in (1, 2) and rim[pulled].all()  # the top rim vertices next to the notch
    for tip in P[pulled]:
        assert abs(tip[0] - 0.5) < 0.1 and tip[1] < 0.95  # in the notch, on the scan's rim
        assert np.min(np.linalg.norm(scan.vertices[scan.is_boundary_vertex] - tip, axis=1)) < 1e-12
    np.testing.assert_array_equal(P[rim & ~pulled], mesh.vertices[rim & ~pulled])  # the rest of the rim stays
    # no notch deeper than the gap: nothing moves
    Q = mesh.vertices.copy()
    assert not _pull_rim_notches(mesh, scan, Q, A, W, rim.copy(), rim, np.zeros(mesh.n_vertices, bool),
                                 0.5, 2 / 3, 2, 3).any()
    np.testing.assert_array_equal(Q, mesh.vertices)


# ----------------------------------------------------------------------------- hybrid bases

def test_zip_loops_makes_an_oriented_annulus():
    from mr.remesh.hybrid import zip_loops

    t = np.linspace(0, 2 * np.pi, 11, endpoint=False)
    A = np.stack([np.cos(t), np.sin(t), 0 * t], 1)
    s = np.linspace(0, 2 * np.pi, 5, endpoint=False) + 0.3
    B = np.stack([0.4 * np.cos(s), 0.4 * np.sin(s), 0 * s], 1)
    T = zip_loops(A, B)
    strip = Mesh(np.vstack([A, B]), T)
    assert strip.is_manifold and strip.is_consistently_oriented
    assert strip.euler_characteristic == 0 and len(instant.boundary_loops(strip)) == 2
    # A is traversed in its own direction, B backwards (half-edges of the strip)
    half = {(int(a), int(b)) for f in T for a, b in zip(f, np.roll(f, -1))}
    assert all((i, (i + 1) % 11) in half for i in range(11))
    assert all((11 + (j + 1) % 5, 11 + j) in half for j in range(5))
    # planar: every triangle faces the same way
    n = np.cross(strip.vertices[T[:, 1]] - strip.vertices[T[:, 0]], strip.vertices[T[:, 2]] - strip.vertices[T[:, 0]])
    assert np.all(np.sign(n[:, 2]) == np.sign(n[0, 2]))


def test_hybrid_base_keeps_the_cows_thin_parts_with_fewer_irregular_vertices():
    # Instant Meshes loses the cow's tail and horns at every size: the default falls back to
    # pairing (57 % irregular); the hybrid keeps the quads elsewhere and patches those parts
    r = mr.semi_regular(sample_path("cow.obj"), 20_000, 2, remesher="hybrid")
    assert r.remesher == "hybrid"
    assert any(instant.PATCHED in x for x in r.repairs)
    check_hierarchy(r)
    assert instant.check_against(r.base, r.scan) == "" and instant._coverage(r.base, r.scan) == ""
    q = r.quality()
    assert q["irregular"] <= 0.25 and q["distance_mean"] <= 0.001 and q["distance_max"] <= 0.005
    # a scan Instant Meshes covers is not patched
    bone = mr.semi_regular(sample_path("bone.ply"), 4000, 1, remesher="hybrid")
    assert bone.remesher == "instant"


def test_patch_lost_parts_on_a_mesh_that_lost_nothing():
    from mr.remesh.hybrid import patch_lost_parts

    sphere = mr.catmull_clark(mr.shapes.cube(), 2)
    assert patch_lost_parts(sphere, sphere.triangulate()) == (None, "nothing lost")


def test_instant_meshes_input_is_clustered_deterministically():
    from scipy.spatial import cKDTree

    scan = mr.datasets.load_scan("bunny")  # 28k vertices: more than 12 per wanted quad
    a = instant._clustered(scan, 1000)
    b = instant._clustered(scan, 1000)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    want = instant.INPUT_PER_QUAD * 1000
    assert 0.5 * want < a.n_vertices < 2 * want
    # every clustered vertex is a mean of nearby scan vertices: near the scan
    h = np.sqrt(np.linalg.norm(mr.geometry.face_vector_areas(scan), axis=1).sum() / want)
    d, _ = cKDTree(scan.vertices).query(a.vertices)
    assert d.max() < 2 * h
    # a scan with few vertices goes in as it is
    assert instant._clustered(scan, 10_000) is scan
    assert instant._field_inputs(scan, 10_000) == [scan]


def test_instant_meshes_gets_the_cleaned_copy_first_then_the_copy_as_it_is():
    scan = mr.datasets.load_scan("bunny")
    cleaned, raw = instant._field_inputs(scan, 1250)
    assert cleaned.is_manifold and cleaned.is_consistently_oriented
    assert not raw.is_manifold  # the clustering pinched it
    np.testing.assert_array_equal(raw.faces, instant._clustered(scan, 1250).faces)
    # at 1000 quads a pinch makes the copy non-orientable: only the copy as it is
    (only,) = instant._field_inputs(scan, 1000)
    np.testing.assert_array_equal(only.faces, instant._clustered(scan, 1000).faces)


def _bunny_100k():
    """pymeshlab's bunny re-tessellated to 100k triangles (as bench/bench_remesh.py makes it)."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(sample_path("bunny.obj"))
    ms.meshing_surface_subdivision_midpoint(iterations=1, threshold=pymeshlab.PercentageValue(0.0))
    ms.meshing_decimation_quadric_edge_collapse(targetfacenum=100_000, preservetopology=True)
    m = ms.current_mesh()
    return mr.Mesh(m.vertex_matrix(), m.face_matrix())


@pytest.mark.slow
def test_a_scan_whose_clustered_copy_pinches_remeshes_the_same_at_every_call():
    """Instant Meshes returns other quads at every call on the pinched copy of this scan (four
    calls, four meshes); on the cleaned copy the whole remesh repeats bit for bit."""
    scan = _bunny_100k()
    a = mr.semi_regular(scan, 20_000, 2)
    b = mr.semi_regular(scan, 20_000, 2)
    assert a.remesher == "instant"
    np.testing.assert_array_equal(a.fine.vertices, b.fine.vertices)
    np.testing.assert_array_equal(a.fine.faces, b.fine.faces)
    q = a.quality()
    assert q["irregular"] <= 0.15 and q["distance_mean"] <= 0.001 and q["distance_max"] <= 0.005
    assert q["folded"] <= 0.0005


def test_orientation_of_randomly_flipped_faces_in_two_components():
    from mr.remesh import orient_coherently

    m = mr.catmull_clark(mr.shapes.cube(), 3).triangulate()
    F = m.faces.copy()
    flip = np.random.default_rng(1).random(len(F)) < 0.3
    F[flip] = F[flip][:, ::-1]
    two = Mesh(np.vstack([m.vertices, m.vertices + 5.0]), np.vstack([F, F + m.n_vertices]))
    fixed, n = orient_coherently(two)
    assert fixed.is_consistently_oriented
    assert n == 2 * flip.sum()  # each component keeps its majority's orientation
    np.testing.assert_array_equal(fixed.faces[: len(F)], m.faces)


def test_degenerate_and_duplicate_quads_are_dropped():
    q = Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 2, 0]],
             [[0, 1, 2, 3], [0, 0, 1, 2], [1, 1, 2, 2], [3, 2, 1, 0], [0, 1, 4, 2]], validate=False)
    d, n = instant._drop_degenerate(q)
    assert n == 2 and d.face_list() == [[0, 1, 2, 3], [0, 1, 2], [0, 1, 4, 2]]


def _pillow(n):
    """Two n × n grids glued along their rims: a closed all-quad sphere with 4 valence-2 corners."""
    g = mr.shapes.grid(n, n)
    V, F, rim = g.vertices, g.face_list(), g.is_boundary_vertex
    inner = np.flatnonzero(~rim)
    remap = np.arange(len(V))
    remap[inner] = len(V) + np.arange(len(inner))
    return Mesh(np.vstack([V, V[inner] - [0, 0, 1]]),
                [list(f) for f in F] + [[int(remap[i]) for i in f[::-1]] for f in F])


def test_irregular_floor_is_a_floor_and_exact_for_quad_topologies():
    from mr.remesh import irregular_floor, irregular_fraction

    cube = mr.shapes.cube()
    two = Mesh(np.vstack([cube.vertices, cube.vertices + 3.0]), np.vstack([cube.faces, cube.faces + 8]))
    torus = mr.shapes.torus(8, 6)
    cases = ((cube, 4), (two, 8), (mr.catmull_clark(cube, 2), 4), (torus, 0), (mr.shapes.grid(3, 3), 0),
             (mr.catmull_clark(mr.shapes.cube(), 1).triangulate(), 4), (_pillow(1), 4), (_pillow(2), 4), (_pillow(3), 4))
    for m, floor in cases:
        interior = int(np.count_nonzero((m.vertex_face_count > 0) & ~m.is_boundary_vertex))
        assert irregular_floor(m) * interior == pytest.approx(floor)
        if np.all(m.face_sizes == 4):
            assert irregular_fraction(m) >= irregular_floor(m)
    assert irregular_fraction(_pillow(2)) == irregular_floor(_pillow(2))  # the pillows reach it
    # Σ (4 − valence) = 4χ on closed quad meshes: the identity behind the floor
    for m in (cube, mr.catmull_clark(cube, 2), torus, _pillow(3),
              mr.unsubdivide(mr.datasets.load_data("bunny_semiregular")).coarse):
        assert int(np.sum(4 - m.valence)) == 4 * m.euler_characteristic
    bowtie = Mesh(np.vstack([cube.vertices, cube.vertices + cube.vertices[6] - cube.vertices[0]]),
                  np.vstack([cube.faces, cube.faces + 8]))
    bowtie = Mesh(bowtie.vertices, np.where(bowtie.faces == 8, 6, bowtie.faces))  # the cubes share a corner
    with pytest.raises(TopologyError, match="irregular_floor needs a manifold"):
        irregular_floor(bowtie)


def test_the_ants_small_parts_set_its_irregular_floor():
    # pyvista's ant: 912 triangles in 15 closed parts of genus 0, each of which needs 4
    # irregular vertices in any quad base (8 without valence 2): 6 % of this base's interior
    # vertices are forced by the topology (most of the rest of its 29 % come from pairing
    # the six legs, which Instant Meshes breaks into pieces)
    from mr.remesh import irregular_floor

    r = mr.semi_regular(pv_example("ant"), target_faces=20_000, levels=2)
    q = r.quality()
    floor = irregular_floor(r.base)
    assert r.base.n_components == 15
    assert floor == pytest.approx(60 / np.count_nonzero(~r.base.is_boundary_vertex & (r.base.vertex_face_count > 0)))
    assert floor < q["irregular"]


# ----------------------------------------------------------------------------- folds the scan has
def _ridge():
    """A 12 × 12 grid with a knife-thin ridge (7 vertices raised 8 edge lengths): a scan that
    folds itself (12 faces), and the fine mesh that copies it."""
    g = mr.shapes.grid(12, 12)
    P = g.vertices.copy()
    P[np.arange(3, 10) + 6 * 13, 2] += 8 / 12
    return g, P, g.with_vertices(P).triangulate()


def test_unfold_smooths_out_a_fold_of_the_scan_within_the_budget():
    from mr.remesh.unfold import unfold
    from mr.remesh.quality import folded_faces, two_sided_distance

    g, P, scan = _ridge()
    assert folded_faces(g.with_vertices(P)).sum() == 12
    Q, moved = unfold(g, scan, P, g.is_boundary_vertex, 0.5)
    fine = g.with_vertices(Q)
    assert moved > 0 and not folded_faces(fine).any()
    assert two_sided_distance(scan, fine)["max"] * scan.bbox_diagonal <= 0.5
    np.testing.assert_array_equal(Q[g.is_boundary_vertex], P[g.is_boundary_vertex])


@pytest.mark.parametrize("budget", [0.0, 0.05])
def test_unfold_keeps_a_fold_whose_removal_costs_more_than_the_budget(budget):
    """Even its least flattening opens more than these budgets between the surfaces: nothing moves."""
    from mr.remesh.unfold import unfold

    g, P, scan = _ridge()
    Q, moved = unfold(g, scan, P, g.is_boundary_vertex, budget)
    assert moved == 0
    np.testing.assert_array_equal(Q, P)


def test_unfold_smooths_out_what_the_budget_allows_and_solves_for_the_rest():
    """Flattening the whole ridge by smoothing opens 0.45; under 0.2 smoothing opens part of it,
    and the least-squares solve the rest, within the same 0.2."""
    from mr.remesh.unfold import unfold
    from mr.remesh.quality import folded_faces, two_sided_distance

    g, P, scan = _ridge()
    Q, moved = unfold(g, scan, P, g.is_boundary_vertex, 0.2, solve=False)
    assert moved > 0 and 0 < folded_faces(g.with_vertices(Q)).sum() < 12
    Q, moved = unfold(g, scan, P, g.is_boundary_vertex, 0.2)
    fine = g.with_vertices(Q)
    assert moved > 0 and not folded_faces(fine).any()
    assert two_sided_distance(scan, fine)["max"] * scan.bbox_diagonal <= 0.2
    np.testing.assert_array_equal(Q[g.is_boundary_vertex], P[g.is_boundary_vertex])


def test_fold_solve_opens_a_knife_edge_that_smoothing_cannot():
    """A 16° wedge (its sides' normals 164° apart, as on pyvista's airplane's tail) meshed by
    quads with its edge as a crease: smoothing leaves the fine faces across the edge folded;
    the solve rounds the edge with uneven rows within 0.25 of the wedge (its rows are 0.375
    apart; the smallest rounding it found opens 0.21)."""
    from mr.remesh.unfold import DistanceBudget, solve_folds, unfold
    from mr.remesh.quality import folded_faces, two_sided_distance

    half = np.radians(8.0)
    n = 6  # vertex rows along the edge; columns: 4 on the upper side, the edge, 4 on the lower
    s = np.linspace(0.0, 1.5, 5)[::-1]
    rows = []
    for y in np.linspace(0.0, 2.0, n):
        up = [(-t * np.cos(half), y, t * np.sin(half)) for t in s[:-1]]
        lo = [(-t * np.cos(half), y, -t * np.sin(half)) for t in s[::-1][1:]]
        rows.append(up + [(0.0, y, 0.0)] + lo)
    V = np.array(rows, float).reshape(-1, 3)
    k = 9
    quads = [[r * k + c, r * k + c + 1, (r + 1) * k + c + 1, (r + 1) * k + c] for r in range(n - 1) for c in range(k - 1)]
    wedge = Mesh(V, quads)
    scan = wedge.triangulate()
    assert folded_faces(wedge).sum() == 2 * (n - 1)  # the two faces across the edge, in every row
    pinned = wedge.is_boundary_vertex
    lines = scan.edges[feature_edges(scan, 60.0)]
    on_lines = np.zeros(wedge.n_vertices, bool)
    on_lines[np.arange(n) * k + 4] = True
    Q, moved = unfold(wedge, scan, V, pinned, 0.25, lines=lines, on_lines=on_lines, solve=False)
    assert folded_faces(wedge.with_vertices(Q)).sum() == 2 * (n - 1)
    Q, moved = solve_folds(wedge, V, pinned, DistanceBudget(wedge, scan, V, 0.25, lines, on_lines))
    fine = wedge.with_vertices(Q)
    assert moved > 0 and not folded_faces(fine).any()
    assert two_sided_distance(scan, fine)["max"] * scan.bbox_diagonal <= 0.25
    np.testing.assert_array_equal(Q[pinned], V[pinned])


def test_fold_tracker_follows_moves_as_a_full_measure_does():
    from mr.remesh.quality import FoldedFaces, folded_faces

    g, P, _ = _ridge()
    folds = FoldedFaces(g, P)
    np.testing.assert_array_equal(folds.faces, folded_faces(g.with_vertices(P)))
    rng = np.random.default_rng(0)
    for _ in range(5):
        ids = rng.choice(g.n_vertices, 20, replace=False)
        P = P.copy()
        P[ids] += rng.normal(scale=0.3, size=(20, 3))
        folds.moved(P, ids)
        np.testing.assert_array_equal(folds.faces, folded_faces(g.with_vertices(P)))
    assert folds.faces.any()


def test_unfold_moves_no_pinned_vertex():
    from mr.remesh.unfold import unfold

    g, P, scan = _ridge()
    Q, moved = unfold(g, scan, P, np.ones(g.n_vertices, bool), 1.0)
    assert moved == 0
    np.testing.assert_array_equal(Q, P)


def _captured_solve(P, quads, hinges, free, **kw):
    """The residual and Jacobian functions open_folds hands to least_squares."""
    import scipy.optimize

    from mr.remesh import fold_solve

    seen = {}

    def capture(fun, x0, jac, **_):
        seen.update(fun=fun, jac=jac)
        raise ValueError("captured")  # open_folds then moves nothing

    real = scipy.optimize.least_squares
    scipy.optimize.least_squares = capture
    try:
        X = fold_solve.open_folds(P, quads, hinges, free, **kw)
    finally:
        scipy.optimize.least_squares = real
    np.testing.assert_array_equal(X, np.asarray(P)[free])
    return seen["fun"], seen["jac"]


def test_fold_solve_jacobian_is_the_derivative_of_its_residuals():
    from scipy.optimize import approx_fprime

    rng = np.random.default_rng(1)
    g = mr.shapes.grid(4, 4)
    P = g.vertices.copy()
    P[:, 2] = rng.normal(scale=0.6, size=len(P))
    P[:, :2] += rng.normal(scale=0.15, size=(len(P), 2))
    hinges = g.edge_faces[g.edge_faces[:, 1] >= 0]
    fun, jac = _captured_solve(P, g.faces, hinges, np.arange(len(P)), target=30.0, corner_target=20.0)
    x = P.ravel()
    r = fun(x)
    assert np.count_nonzero(r[:len(hinges)] > 0) > 5 and np.count_nonzero(r[len(hinges):len(hinges) + 4 * g.n_faces] > 0) > 5
    J = jac(x).toarray()
    numeric = np.array([approx_fprime(x, lambda y, i=i: fun(y)[i], 1e-7) for i in range(J.shape[0])])
    np.testing.assert_allclose(J, numeric, atol=1e-5 * np.abs(J).max())


def test_fold_solve_survives_a_collapsed_face():
    """A face of zero area next to a fold: its normal is short, not a division by zero."""
    from mr.remesh.fold_solve import open_folds

    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.2, 0, 0.05], [0.2, 1, 0.05],
                  [0.2, 0, 0.05], [0.2, 1, 0.05]], float)  # the third quad collapsed onto an edge
    quads = np.array([[0, 1, 2, 3], [1, 4, 5, 2], [4, 6, 7, 5]])
    with np.errstate(all="raise"):
        X = open_folds(P, quads, [[0, 1], [1, 2]], [4, 5, 6, 7])
    assert np.isfinite(X).all()


def test_fold_solve_work_is_bounded(monkeypatch):
    """No cluster beyond SOLVE_MAX_TOTAL vertices in all is solved for (the ridge's one cluster
    has more than 10)."""
    from importlib import import_module

    unfold = import_module("mr.remesh.unfold")  # the module (its function has the same name)
    g, P, scan = _ridge()
    budget = unfold.DistanceBudget(g, scan, P, 0.2)
    monkeypatch.setattr(unfold, "SOLVE_MAX_TOTAL", 10)
    Q, moved = unfold.solve_folds(g, P, g.is_boundary_vertex, budget)
    assert moved == 0
    np.testing.assert_array_equal(Q, P)
    monkeypatch.setattr(unfold, "SOLVE_MAX_TOTAL", 10_000)
    Q, moved = unfold.solve_folds(g, P, g.is_boundary_vertex, budget)
    assert 10 < moved <= unfold.SOLVE_MAX_VERTICES


def test_distance_budget_sees_a_far_scan_vertex_get_farther():
    """A scan vertex 3.0 above a face (beyond a 0.1 budget already, far from every moved vertex)
    may not get farther: lowering the face's corners is over budget, raising them is not."""
    from mr.remesh.unfold import DistanceBudget

    g = mr.shapes.grid(4, 4)
    c = g.face_centroids()[5]
    tip = Mesh(np.vstack([c + [0, 0, 3.0], c + [0.01, 0, 3.0], c + [0, 0.01, 3.0]]), [[0, 1, 2]])
    scan = Mesh(np.vstack([g.vertices, tip.vertices]), np.vstack([g.triangulate().faces, tip.faces + g.n_vertices]))
    budget = DistanceBudget(g, scan, g.vertices, 0.1)
    corners = np.zeros(g.n_vertices, bool)
    corners[g.faces[5]] = True
    for dz, over in ((-0.05, True), (0.05, False)):
        Q = g.vertices.copy()
        Q[corners, 2] += dz
        far_scan, off, _ = budget.over(Q, corners)
        assert (far_scan.shape[0] > 0) == over and not off.any()


def test_fold_repairs_refuse_a_mesh_that_is_not_all_quads():
    from mr.remesh.unfold import DistanceBudget, unfold

    m = mr.shapes.mixed_patch()  # faces of 4, 4, 3, 5 and 4 corners
    with pytest.raises(TopologyError, match="all-quad mesh .*: face 2 has 3 corners"):
        DistanceBudget(m, m.triangulate(), m.vertices, 0.1)
    with pytest.raises(TopologyError, match="face 2 has 3 corners"):
        unfold(m, m.triangulate(), m.vertices, m.is_boundary_vertex, 0.1)
