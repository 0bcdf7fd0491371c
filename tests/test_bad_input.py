"""A catalogue of bad inputs across the whole public API (issue 10, first bullet).

Every case of :data:`CASES` builds a small input, calls one public function and checks that

* it raises the right exception: a :class:`mr.MeshError` subclass (``FileNotFoundError`` for a
  missing file), with a message naming the problem and the element (regex on "face 3",
  "vertex 7", "omega", ...);
* no warning is emitted (warnings are turned into errors inside the call, and leaked file
  handles, reported as unraisable ``ResourceWarning``, are collected and fail the case);
* nothing is printed to stderr (VTK's C++ logger must not flood the terminal);
* the caller's input arrays are unchanged afterwards (dtype, shape and values);
* it finishes: a SIGALRM guard turns a hang into a failure after ``HANG_SECONDS``.

A case that documents a known gap can be marked ``xfail(strict=True)`` with the fix it needs
in the reason (``C(..., xfail="...")``); once fixed it turns into an XPASS failure and the mark
must go. None is marked now.

:data:`ISOLATED` documents, per operation, what mr does with isolated vertices (vertices in no
face), which real scans carry: each either works correctly (asserted) or refuses clearly.
:data:`ORIENTATION` does the same for inconsistently oriented and non-manifold meshes.
"""

from __future__ import annotations

import contextlib
import gc
import json
import re
import signal
import sys
import threading
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import mr
from mr import curves, datasets, filters, remesh, shapes
from mr.errors import MeshError, MeshFileError, ParameterError, TopologyError

HANG_SECONDS = 20


# --------------------------------------------------------------------------------- harness
@contextlib.contextmanager
def _hang_guard(seconds=HANG_SECONDS):
    """Fail instead of hanging (SIGALRM; only usable in the main thread)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "SIGALRM"):
        yield
        return

    def _raise(signum, frame):
        raise TimeoutError(f"case did not finish within {seconds} s (hang)")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@contextlib.contextmanager
def _strict():
    """Warnings are errors; unraisable exceptions (e.g. ResourceWarning of a leaked file) are
    collected and reported."""
    unraisable = []
    old_hook = sys.unraisablehook
    sys.unraisablehook = lambda u: unraisable.append(u)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            yield unraisable
            gc.collect()
    finally:
        sys.unraisablehook = old_hook


def _snapshot(arrays):
    return [(a.dtype, a.shape, a.copy()) for a in arrays]


def _check_unchanged(arrays, snaps):
    for k, (a, (dt, shape, copy)) in enumerate(zip(arrays, snaps)):
        assert a.dtype == dt and a.shape == shape, f"input {k} changed dtype/shape"
        assert np.array_equal(a, copy, equal_nan=a.dtype.kind in "fc"), f"input {k} was modified in place"


def _run_raises(build, exc, match, tmp_path, capfd):
    built = build(tmp_path)
    if callable(built):
        built = (built,)
    call, inputs, post = (tuple(built) + (None, None))[:3]
    inputs = list(inputs or [])
    snaps = _snapshot(inputs)
    capfd.readouterr()
    with _hang_guard(), _strict() as unraisable:
        with pytest.raises(exc, match=match) as info:
            call()
    assert isinstance(info.value, (MeshError, FileNotFoundError)), type(info.value)
    assert not unraisable, [str(u.exc_value) for u in unraisable]
    assert capfd.readouterr().err == "", "stderr output (warning flood)"
    _check_unchanged(inputs, snaps)
    if post is not None:
        post()


def C(id, build, exc, match, xfail=None):
    marks = [pytest.mark.xfail(strict=True, reason=xfail)] if xfail else []
    return pytest.param(build, exc, match, id=id, marks=marks)


# --------------------------------------------------------------------------------- inputs
RNG = np.random.default_rng(10)
V4 = RNG.random((4, 3))
TRIS = np.array([[0, 1, 2], [0, 2, 3]])
CUBE = shapes.cube()
TET = shapes.tetrahedron()
GRID = shapes.grid(2, 2)
CC1 = mr.catmull_clark(CUBE)  # 26 vertices, 1 level of subdivision connectivity
PATCH = shapes.mixed_patch()


def with_isolated(mesh, point=(9.0, 9.0, 9.0)):
    """``mesh`` plus one vertex in no face (the last one)."""
    return mr.Mesh(np.r_[mesh.vertices, [point]], mesh.face_list() if not mesh.is_uniform else mesh.faces)


def flipped(mesh, keep=1):
    """``mesh`` with every face but the first ``keep`` reversed (inconsistent orientation)."""
    F = mesh.faces
    return mr.Mesh(mesh.vertices, np.r_[F[:keep], F[keep:, ::-1]])


NONMANIFOLD_EDGE = mr.Mesh(RNG.random((5, 3)), [[0, 1, 2], [1, 0, 3], [0, 1, 4]])
BOWTIE = mr.Mesh(RNG.random((5, 3)), [[0, 1, 2], [0, 3, 4]])
EMPTY = mr.Mesh(np.zeros((0, 3)), [])


def mesh_case(verts, faces, **kw):
    """Build ``mr.Mesh(verts, faces)``; numpy inputs are checked for modification."""
    def build(tmp):
        inputs = [a for a in (verts, faces) if isinstance(a, np.ndarray)]
        return (lambda: mr.Mesh(verts, faces, **kw)), inputs
    return build


def call(fn, *inputs):
    """A case calling ``fn()``; ``inputs`` are arrays it receives (checked afterwards)."""
    return lambda tmp: (fn, list(inputs))


def nan_row(V, row, col=0, value=np.nan):
    W = np.array(V, dtype=float)
    W[row, col] = value
    return W


# ---- files
def _write(tmp, name, data: bytes):
    p = tmp / name
    p.write_bytes(data)
    return p


def file_case(name, data_fn):
    """``read_mesh`` of a file whose bytes are ``data_fn(tmp)``."""
    def build(tmp):
        p = _write(tmp, name, data_fn(tmp))
        return lambda: mr.read_mesh(p)
    return build


def good_bytes(suffix, binary=True, mesh=PATCH):
    def make(tmp):
        p = tmp / f"good{suffix}"
        mr.write_mesh(p, mesh, binary=binary)
        return p.read_bytes()
    return make


def cut(suffix, at, binary=True):
    """A valid file of ``suffix`` cut after fraction ``at`` of its bytes."""
    return lambda tmp: good_bytes(suffix, binary)(tmp)[: int(len(good_bytes(suffix, binary)(tmp)) * at)]


GARBAGE = np.random.default_rng(3).bytes(2000)
OBJ_TEXT = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n"
OFF_TEXT = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"
PLY_ASCII = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
             "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n1 1 0\n0 1 0\n")


# ---- editing sessions
def _editor():
    return mr.Editor(CC1, levels=1)


def _session(tmp, edit=True):
    ed = _editor()
    if edit:
        ed.move([0], [0.0, 0.0, 0.1])
    return ed.save(tmp / "session.npz")


def _arrays(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _save_arrays(path, arrays, recompute_checksum):
    from mr.editor.session import _checksum

    arrays = dict(arrays)
    if recompute_checksum:  # a crafted file: the checksum matches, the content is bad
        arrays.pop("checksum", None)
        arrays["checksum"] = np.array(_checksum(arrays))
    np.savez(path, **arrays)
    return path


def session_case(change, recompute_checksum=True):
    """``Editor.load`` of a saved session whose arrays went through ``change(dict)``."""
    def build(tmp):
        arrays = _arrays(_session(tmp))
        change(arrays)
        p = _save_arrays(tmp / "tampered.npz", arrays, recompute_checksum)
        return lambda: mr.Editor.load(p)
    return build


def _set(key, value):
    def change(a):
        a[key] = value(a) if callable(value) else value
    return change


def session_bytes_case(data_fn):
    def build(tmp):
        raw = _session(tmp).read_bytes()
        p = _write(tmp, "broken.npz", data_fn(raw))
        return lambda: mr.Editor.load(p)
    return build


def editor_case(action, *inputs):
    """An edit that must fail and leave the editor as it was (history, fine mesh)."""
    def build(tmp):
        ed = _editor()
        before = ed.fine.vertices.copy()

        def post():
            assert not ed.can_undo, "a failed edit was recorded in the history"
            assert np.array_equal(ed.fine.vertices, before), "a failed edit changed the mesh"
        return (lambda: action(ed)), list(inputs), post
    return build


# --------------------------------------------------------------------------------- catalogue
NAN_V = nan_row(V4, 3)
INF_V = nan_row(V4, 2, 1, np.inf)
FRAC_F = np.array([[0, 1, 2], [0, 2.5, 3]])
CPLX_V = V4.astype(complex)
OBJ_F = np.array([[0, 1, 2], [0, None, 3]], dtype=object)
STR_F = np.array([["0", "1", "2"]])
BIG_U = np.array([[0, 1, 2**64 - 1]], dtype=np.uint64)
OOB_F = np.array([[0, 1, 2], [0, 2, 7]])
NEG_F = np.array([[0, 1, 2], [3, -1, 0]])
REP_F = np.array([[0, 1, 2], [0, 3, 3]])
CC_V = CC1.vertices.copy()
CC_NAN = nan_row(CC_V, 7)
CUBE_V = CUBE.vertices.copy()
CURVE8 = RNG.random((8, 2))
CURVE_NAN = nan_row(CURVE8, 5)

_SUB = "needs fix in mr/subdivision.py"
_REV = "needs fix in mr/reverse.py"
_MUL = "needs fix in mr/multires.py"
_FAI = "needs fix in mr/fairing.py"
_REM = "needs fix in mr/remesh.py"

CASES = [
    # ---------------------------------------------------------------- mr.Mesh
    C("mesh-nan-coordinate", mesh_case(NAN_V, TRIS), MeshError, r"vertex 3 has a non-finite"),
    C("mesh-inf-coordinate", mesh_case(INF_V, TRIS), MeshError, r"vertex 2 has a non-finite"),
    C("mesh-vertices-2d-points", mesh_case(V4[:, :2].copy(), TRIS), MeshError, r"shape \(n, 3\)"),
    C("mesh-vertices-complex", mesh_case(CPLX_V, TRIS), MeshError, r"vertices must be real"),
    C("mesh-vertices-int-beyond-float", mesh_case([[10 ** 400, 0, 0]] * 4, TRIS), MeshError, r"int too large to convert to float"),
    C("mesh-vertices-datetimes", mesh_case(V4.astype("datetime64[s]"), TRIS), MeshError, r"dates or durations"),
    C("mesh-from-flat-offsets-huge-float", call(lambda: mr.Mesh.from_flat(V4, [0, 1, 2], [0, 1e30, 3])), MeshError, r"face_offsets must be"),
    C("mesh-vertices-strings", mesh_case(np.array([["0", "0", "0"]] * 4), TRIS), MeshError, r"vertices must be numbers"),
    C("mesh-faces-fractional-float", mesh_case(V4, FRAC_F), MeshError, r"face 1 has a non-integer vertex index 2\.5"),
    C("mesh-faces-complex", mesh_case(V4, TRIS.astype(complex)), MeshError, r"complex"),
    C("mesh-faces-object-with-None", mesh_case(V4, OBJ_F), MeshError, r"face 1 .*None"),
    C("mesh-faces-strings", mesh_case(V4, STR_F), MeshError, r"integer vertex indices"),
    C("mesh-faces-bool", mesh_case(V4, np.array([[True, False, True]])), MeshError, r"booleans"),
    C("mesh-faces-uint64-wraps", mesh_case(V4, BIG_U), MeshError, r"face 0 refers to vertex 18446744073709551615"),
    C("mesh-faces-huge-float", mesh_case(V4, np.array([[0.0, 1.0, 1e30]])), MeshError, r"face 0 .*out of range"),
    C("mesh-faces-3d-array", mesh_case(V4, np.zeros((2, 3, 1), int)), MeshError, r"shape \(2, 3, 1\)"),
    C("mesh-faces-nested-2d-face", mesh_case(V4, [[0, 1, 2], [[0, 1], [2, 3]]]), MeshError, r"face 1 must be a flat"),
    C("mesh-faces-string", mesh_case(V4, "012"), MeshError, r"got a string"),
    C("mesh-index-out-of-range", mesh_case(V4, OOB_F), MeshError, r"face 1 refers to vertex 7, but the mesh has 4"),
    C("mesh-index-negative", mesh_case(V4, NEG_F), MeshError, r"face 1 refers to vertex -1"),
    C("mesh-face-two-vertices", mesh_case(V4, [[0, 1, 2], [0, 1]]), MeshError, r"face 1 has 2 vertices"),
    C("mesh-faces-(m,0)-array", mesh_case(V4, np.zeros((2, 0), int)), MeshError, r"face 0 has 0 vertices"),
    C("mesh-face-repeated-vertex", mesh_case(V4, REP_F), MeshError, r"face 1 uses vertex 3 more than once"),
    C("mesh-from_flat-bad-offsets", call(lambda: mr.Mesh.from_flat(V4, [0, 1, 2, 3], [1, 4])), MeshError, r"face_offsets must start at 0"),
    C("mesh-from_flat-fractional-index", call(lambda: mr.Mesh.from_flat(V4, [0, 1.5, 2], [0, 3])), MeshError, r"face 0 has a non-integer"),
    C("mesh-with_vertices-nan", call(lambda: CUBE.with_vertices(nan_row(CUBE_V, 5))), MeshError, r"vertex 5 has a non-finite"),
    C("mesh-with_vertices-wrong-shape", call(lambda: CUBE.with_vertices(CUBE_V[:5]), CUBE_V), MeshError, r"shape \(8, 3\)"),
    C("mesh-face-index-out-of-range", call(lambda: CUBE.face(6)), MeshError, r"face 6 does not exist"),
    C("mesh-nonmanifold-edge-named", call(lambda: NONMANIFOLD_EDGE.require_manifold("x")), TopologyError, r"edge 0 \(vertices \[0, 1\]\) is shared by 3 faces"),
    C("mesh-bowtie-vertex-named", call(lambda: BOWTIE.require_manifold("x")), TopologyError, r"vertex 0 joins 2 separate fans"),
    C("mesh-inconsistent-orientation-named", call(lambda: flipped(CUBE).require_consistent_orientation("x")), TopologyError, r"edge \d+ .* same direction by faces 0 and \d+"),
    # ---------------------------------------------------------------- read_mesh / write_mesh
    C("io-missing-file-obj", lambda tmp: (lambda: mr.read_mesh(tmp / "nope.obj")), FileNotFoundError, r"nope\.obj"),
    C("io-missing-file-ply-in-missing-dir", lambda tmp: (lambda: mr.read_mesh(tmp / "no" / "x.ply")), FileNotFoundError, r"x\.ply"),
    C("io-path-not-a-path", call(lambda: mr.read_mesh(None)), MeshFileError, r"str or os\.PathLike, got NoneType"),
    C("io-unknown-suffix", lambda tmp: (lambda: mr.read_mesh(_write(tmp, "x.stl", b"solid"))), MeshFileError, r"unsupported mesh format '\.stl'"),
    C("io-write-not-a-mesh", lambda tmp: (lambda: mr.write_mesh(tmp / "x.obj", V4)), MeshError, r"needs an mr\.Mesh, got ndarray"),
    *[C(f"io-empty-{s[1:]}", file_case(f"e{s}", lambda tmp: b""), MeshFileError, r"is empty") for s in (".obj", ".off", ".ply", ".vtk", ".vtp")],
    *[C(f"io-binary-garbage-{s[1:]}", file_case(f"g{s}", lambda tmp: GARBAGE), MeshFileError, m)
      for s, m in ((".obj", r"binary data where text"), (".off", r"binary data where text"),
                   (".ply", r"missing 'ply' magic"), (".vtk", r"VTK could not read it"),
                   (".vtp", r"VTK could not read it"))],
    C("io-obj-truncated-in-face-line", file_case("t.obj", lambda tmp: OBJ_TEXT[:-4].encode()), MeshFileError, r"face 1 has 1 vertices"),
    C("io-obj-truncated-in-vertex-line", file_case("t.obj", lambda tmp: OBJ_TEXT[:30].encode()), MeshFileError, r"vertex 3 has 2 coordinates"),
    C("io-obj-index-not-a-number", file_case("t.obj", lambda tmp: OBJ_TEXT.replace("f 1 3 4", "f 1 3 x").encode()), MeshFileError, r"face 1: vertex index 'x' is not an integer"),
    C("io-obj-index-zero", file_case("t.obj", lambda tmp: OBJ_TEXT.replace("f 1 3 4", "f 0 3 4").encode()), MeshFileError, r"face 1 uses vertex index 0"),
    C("io-obj-index-out-of-range", file_case("t.obj", lambda tmp: OBJ_TEXT.replace("f 1 3 4", "f 1 3 9").encode()), MeshFileError, r"face 1 refers to vertex 8 .*defines 4 vertices"),
    C("io-obj-nan-coordinate", file_case("t.obj", lambda tmp: OBJ_TEXT.replace("v 1 1 0", "v 1 nan 0").encode()), MeshFileError, r"vertex 2 has a non-finite"),
    C("io-off-truncated", file_case("t.off", lambda tmp: OFF_TEXT[:-3].encode()), MeshFileError, r"face 1 announces 3 vertices but its line holds 2"),
    C("io-off-vertex-line-short", file_case("t.off", lambda tmp: OFF_TEXT.replace("1 1 0\n", "1 1\n").encode()), MeshFileError, r"vertex 2 has 2 coordinates"),
    C("io-off-huge-face-size", file_case("t.off", lambda tmp: OFF_TEXT.replace("3 0 2 3", "99999999999 0 2 3").encode()), MeshFileError, r"face 1 announces 99999999999 vertices"),
    C("io-off-bad-header", file_case("t.off", lambda tmp: b"OFF\nfour 2 0\n"), MeshFileError, r"header count 0: 'four' is not an integer"),
    C("io-ply-ascii-truncated", file_case("t.ply", lambda tmp: (PLY_ASCII + "3 0 1 2\n3 0 2").encode()), MeshFileError, r"face 1 announces 3 vertices but its line holds 2"),
    C("io-ply-ascii-face-line-short-mid-file", file_case("t.ply", lambda tmp: (PLY_ASCII + "3 0 1\n3 0 2 3\n").encode()), MeshFileError, r"face 0 announces 3 vertices but its line holds 2"),
    C("io-ply-ascii-cut-in-vertices", file_case("t.ply", cut(".ply", 0.93, binary=False)), MeshFileError, r"truncated"),
    C("io-ply-binary-truncated-faces", file_case("t.ply", cut(".ply", 0.95)), MeshFileError, r"truncated: face \d+ of 5"),
    C("io-ply-binary-truncated-vertices", file_case("t.ply", cut(".ply", 0.5)), MeshFileError, r"truncated: element 'vertex'"),
    C("io-ply-unknown-property-type", file_case("t.ply", lambda tmp: PLY_ASCII.replace("property float y", "property quad y").encode()), MeshFileError, r"malformed PLY header line 'property quad y'"),
    C("io-vtk-binary-truncated", file_case("t.vtk", cut(".vtk", 0.6)), MeshFileError, r"truncated or corrupt"),
    C("io-vtk-ascii-truncated-in-points", file_case("t.vtk", cut(".vtk", 0.5, binary=False)), MeshFileError, r"truncated: POINTS announces 10 points"),
    C("io-vtk-ascii-truncated-in-cells", file_case("t.vtk", cut(".vtk", 0.9, binary=False)), MeshFileError, r"truncated or corrupt"),
    C("io-vtp-truncated", file_case("t.vtp", cut(".vtp", 0.7)), MeshFileError, r"truncated or corrupt"),
    # ---------------------------------------------------------------- Catmull-Clark
    C("cc-nonmanifold-edge", call(lambda: mr.catmull_clark(NONMANIFOLD_EDGE)), TopologyError, r"edge 0 .* shared by 3 faces"),
    C("cc-bowtie", call(lambda: mr.CatmullClark(BOWTIE)), TopologyError, r"vertex 0 joins 2 separate fans"),
    C("cc-levels-negative", call(lambda: mr.catmull_clark(CUBE, levels=-1)), ParameterError, r"levels"),
    C("cc-levels-string", call(lambda: mr.catmull_clark(CUBE, levels="2")), ParameterError, r"levels"),
    C("cc-boundary-rule", call(lambda: mr.catmull_clark(CUBE, boundary="crease")), ParameterError, r"boundary"),
    C("cc-apply-wrong-rows", call(lambda: mr.CatmullClark(CUBE).apply(CUBE_V[:7]), CUBE_V), ParameterError, r"8 rows \(one per coarse vertex\)"),
    C("cc-not-a-mesh", call(lambda: mr.catmull_clark(CUBE_V), CUBE_V), MeshError, r"mr\.Mesh"),
    C("cc-apply-nan", call(lambda: mr.CatmullClark(CUBE).apply(nan_row(CUBE_V, 3)), CUBE_V), MeshError, r"vertex 3"),
    C("cc-apply-strings", call(lambda: mr.CatmullClark(CUBE).apply("abc")), MeshError, r"float|number"),
    # ---------------------------------------------------------------- reverse / unsubdivide / decompose
    C("unsub-triangles", call(lambda: mr.unsubdivide(TET)), TopologyError, r"face 0 has 3 vertices"),
    C("unsub-no-subdivision-connectivity", call(lambda: mr.unsubdivide(shapes.grid(3, 3))), TopologyError, r"no Catmull–Clark subdivision connectivity.*face \d+"),
    C("unsub-odd-cycle-torus", call(lambda: mr.unsubdivide(shapes.torus(3, 4))), TopologyError, r"odd cycle"),
    C("unsub-empty-mesh", call(lambda: mr.unsubdivide(EMPTY)), TopologyError, r"at least one face"),
    C("unsub-vertex_points-out-of-range", call(lambda: mr.unsubdivide(CC1, vertex_points=[100])), ParameterError, r"vertex_points"),
    C("unsub-vertex_points-fractional", call(lambda: mr.unsubdivide(CC1, vertex_points=np.array([1.5]))), ParameterError, r"vertex_points"),
    C("unsub-vertex_points-string", call(lambda: mr.unsubdivide(CC1, vertex_points="a")), ParameterError, r"vertex_points"),
    C("unsub-nonmanifold-fine-mesh", call(lambda: mr.unsubdivide(mr.Mesh(RNG.random((8, 3)), [[0, 1, 2, 3], [1, 0, 4, 5], [0, 1, 6, 7]]))),
      TopologyError, r"edge 0 .* 3 faces"),
    C("rcc-lam-string", call(lambda: mr.reverse_catmull_clark(CC1, "smooth", lam="x")), ParameterError, r"lam"),
    C("rcc-lam-nan", call(lambda: mr.reverse_catmull_clark(CC1, "smooth", lam=np.nan)), ParameterError, r"lam"),
    C("rcc-method", call(lambda: mr.reverse_catmull_clark(CC1, "magic")), ParameterError, r"method"),
    C("decompose-too-many-levels", call(lambda: mr.decompose(CC1, 2)), TopologyError, r"level 2 of 2"),
    C("decompose-levels-zero", call(lambda: mr.decompose(CC1, 0)), ParameterError, r"levels"),
    C("decompose-not-a-mesh", call(lambda: mr.decompose("mesh")), MeshError, r"mr\.Mesh"),
    C("reconstruct-wrong-shape", call(lambda: mr.decompose(CC1).reconstruct(CUBE_V[:7]), CUBE_V), ParameterError, r"coarse must have shape \(8, 3\)"),
    C("reconstruct-nan", call(lambda: mr.decompose(CC1).reconstruct(nan_row(CUBE_V, 4))), MeshError, r"vertex 4 has a non-finite"),
    C("reconstruct-upto-out-of-range", call(lambda: mr.decompose(CC1).reconstruct(upto=5)), ParameterError, r"upto"),
    C("reconstruct-strings", call(lambda: mr.decompose(CC1).reconstruct("abc")), MeshError, r"coarse"),
    C("reconstruct-complex", call(lambda: mr.decompose(CC1).reconstruct(CUBE_V.astype(complex))), MeshError, r"real|complex"),
    C("reconstruct-upto-fractional", call(lambda: mr.decompose(CC1).reconstruct(upto=0.5)), ParameterError, r"upto"),
    # ---------------------------------------------------------------- fairing
    *[C(f"fairing-omega-{name}", call(lambda w=w: mr.LocalFairing(CUBE, omega=w)), ParameterError, r"omega")
      for name, w in (("1", 1.0), ("negative", -0.1), ("nan", np.nan), ("inf", np.inf), ("None", None))],
    C("fairing-omega-string", call(lambda: mr.LocalFairing(CUBE, omega="0.5")), ParameterError, r"omega"),
    C("fair-omega-1", call(lambda: mr.fair(CUBE, omega=1)), ParameterError, r"omega"),
    C("adaptive-omega-nan", call(lambda: mr.AdaptiveFairing(CUBE, omega=np.nan)), ParameterError, r"omega"),
    C("adaptive-threshold-nan", call(lambda: mr.AdaptiveFairing(CUBE, threshold=np.nan)), ParameterError, r"threshold"),
    C("fairing-iterations-negative", call(lambda: mr.LocalFairing(CUBE, iterations=-1)), ParameterError, r"iterations"),
    C("fairing-apply-nan", call(lambda: mr.LocalFairing(CUBE).apply(nan_row(CUBE_V, 6)), CUBE_V), MeshError, r"vertex 6"),
    C("fairing-apply-wrong-rows", call(lambda: mr.LocalFairing(CUBE).apply(CUBE_V[:7]), CUBE_V), MeshError, r"8 rows \(one per vertex\)"),
    C("fairing-bad-coloring", call(lambda: mr.LocalFairing(CUBE, coloring=np.zeros(8, int))), ParameterError, r"edge \(0, 1\)"),
    C("fairing-bipartite-demanded-on-triangles", call(lambda: mr.LocalFairing(TET, coloring="bipartite")), TopologyError, r"odd cycle of length 3"),
    C("fairing-cotangent-on-quads", call(lambda: mr.LocalFairing(CUBE, weights="cotangent")), ParameterError, r"face 0 has 4 vertices"),
    C("fairing-apply-complex", call(lambda: mr.LocalFairing(CUBE).apply(CUBE_V.astype(complex))), MeshError, r"real|complex"),
    C("fairing-step-class-string", call(lambda: mr.LocalFairing(CUBE).step(CUBE_V, "a"), CUBE_V), ParameterError, r"class index"),
    # ---------------------------------------------------------------- colouring
    C("coloring-bipartite-odd-cycle", call(lambda: mr.vertex_coloring(TET, "bipartite")), TopologyError, r"edge \(\d+, \d+\) closes an odd cycle"),
    C("coloring-method", call(lambda: mr.vertex_coloring(CUBE, "rainbow")), ParameterError, r"method"),
    C("coloring-seed-string", call(lambda: mr.vertex_coloring(TET, "greedy", seed="x")), ParameterError, r"seed"),
    C("coloring-seed-negative", call(lambda: mr.vertex_coloring(TET, "greedy", seed=-1)), ParameterError, r"seed"),
    C("coloring-priority-nan", call(lambda: mr.coloring.greedy_coloring(TET, priority=np.array([0, 1, np.nan, 2]))), ParameterError, r"vertex 2"),
    C("check_coloring-conflict", call(lambda: mr.check_coloring(CUBE, np.zeros(8, int))), ParameterError, r"edge \(0, 1\)"),
    C("check_coloring-wrong-shape", call(lambda: mr.check_coloring(CUBE, [0, 1])), ParameterError, r"shape \(8,\)"),
    C("check_coloring-nan-label", call(lambda: mr.check_coloring(CUBE, nan_row(np.zeros((8, 1)), 7)[:, 0])), ParameterError, r"vertex 7"),
    C("check_coloring-object-None", call(lambda: mr.check_coloring(CUBE, np.array([0, 1, 1, 0, 1, 0, 0, None], dtype=object))), ParameterError, r"vertex 7"),
    C("check_coloring-strings", call(lambda: mr.check_coloring(CUBE, list("01100101"))), ParameterError, r"integer labels"),
    # ---------------------------------------------------------------- curves
    C("curve-omega-half", call(lambda: curves.fair(CURVE8, omega=0.5), CURVE8), ParameterError, r"omega = 1/2 makes the fairing singular"),
    C("curve-omega-half-inverse", call(lambda: curves.unfair(CURVE8, omega=0.5), CURVE8), ParameterError, r"omega = 1/2"),
    C("curve-omega-half-subdivision", call(lambda: curves.subdivide(CURVE8, omega=0.5), CURVE8), ParameterError, r"omega = 1/2"),
    C("curve-omega-nan", call(lambda: curves.fair(CURVE8, omega=np.nan), CURVE8), ParameterError, r"omega must be a finite"),
    C("curve-omega-string", call(lambda: curves.fair(CURVE8, omega="0.25"), CURVE8), ParameterError, r"omega must be a real number"),
    C("curve-omega-above-half", call(lambda: curves.CurveFairing(8, omega=0.7)), ParameterError, r"omega must lie in \[0, 1/2\)"),
    C("curve-nan-point", call(lambda: curves.fair(CURVE_NAN), CURVE_NAN), MeshError, r"points: point 5"),
    C("curve-complex", call(lambda: curves.fair(CURVE8.astype(complex))), MeshError, r"real"),
    C("curve-too-few-points", call(lambda: curves.fair(CURVE8[:2])), MeshError, r"2 points"),
    C("curve-odd-closed-2x2-blocks", call(lambda: curves.block_diagonal_factors(np.eye(2), np.eye(2), 7)), MeshError, r"n = 7: 2×2 block factors need an even n"),
    C("curve-odd-closed-corner-cutting", call(lambda: curves.corner_cutting_atoms(9)), MeshError, r"n = 9"),
    C("curve-odd-cycle-2-colouring", call(lambda: mr.vertex_coloring(curves.laplacian_operator(7), "bipartite")), TopologyError, r"odd cycle of length 7"),
    C("curve-grid-nan", call(lambda: curves.fair_grid(nan_row(np.zeros((4, 4)), 2, 1))), MeshError, r"grid\[2, 1\]"),
    # ---------------------------------------------------------------- filters
    C("filters-smooth-omega-half", call(lambda: filters.smooth_filters(filters.chaikin(8), omega=0.5)), ParameterError, r"omega = 1/2"),
    C("filters-factory-omega-checked-early", call(lambda: filters.filters_factory(omega=np.nan)), ParameterError, r"omega"),
    C("filters-decompose-wrong-rows", call(lambda: filters.chaikin(8).decompose(CURVE8), CURVE8), MeshError, r"F must have 16 rows"),
    C("filters-decompose-nan", call(lambda: filters.chaikin(4).decompose(CURVE_NAN), CURVE_NAN), MeshError, r"F: point 5 has a non-finite"),
    C("filters-odd-fine-count", call(lambda: filters.decompose_levels(RNG.random((15, 2)), filters.filters_factory(), 1)), MeshError, r"level 1 of 1 .*even number of fine points, got 15"),
    C("filters-too-many-levels", call(lambda: filters.decompose_levels(RNG.random((16, 2)), filters.filters_factory(), 10)), MeshError, r"level 3 of 10"),
    C("filters-laplacian-lam", call(lambda: filters.laplacian_filters(filters.chaikin(8), lam=0.7)), ParameterError, r"lam"),
    C("filters-scan-section-normal", call(lambda: filters.scan_section(CUBE, normal="w")), ParameterError, r"normal must be one of"),
    C("filters-scan-section-origin-nan", call(lambda: filters.scan_section(CUBE, origin=[0, 0, np.nan])), ParameterError, r"origin = \[0\.0, 0\.0, nan\] is not finite"),
    C("filters-scan-section-misses", call(lambda: filters.scan_section(CUBE, origin=[0, 0, 10])), MeshError, r"does not cut the mesh"),
    C("filters-surface-triangles", call(lambda: filters.surface_filters(TET)), TopologyError, r"face 0 has 3 vertices"),
    C("filters-surface-omega", call(lambda: filters.surface_filters(CC1, omega=1.5)), ParameterError, r"omega"),
    # ---------------------------------------------------------------- remesh
    C("remesh-target-faces-zero", call(lambda: remesh.semi_regular(TET, target_faces=0)), ParameterError, r"target_faces"),
    C("remesh-levels-zero", call(lambda: remesh.semi_regular(TET, levels=0)), ParameterError, r"levels"),
    C("remesh-not-a-mesh", call(lambda: mr.semi_regular(5)), ParameterError, r"scan must be an mr\.Mesh or a path"),
    C("remesh-no-faces", call(lambda: mr.semi_regular(mr.Mesh(V4, []))), MeshError, r"no faces"),
    C("remesh-nonmanifold-no-repair", call(lambda: mr.semi_regular(NONMANIFOLD_EDGE, 100, repair=False)), TopologyError, r"edge 0 .* 3 faces"),
    C("remesh-missing-file", lambda tmp: (lambda: mr.semi_regular(tmp / "scan.ply")), FileNotFoundError, r"scan\.ply"),
    C("remesh-levels-beyond-the-target", call(lambda: mr.semi_regular(TET, 500, levels=12)), ParameterError, r"target_faces=500 at levels=12 leaves .* use levels <= 3"),
    C("remesh-tolerance-nan", call(lambda: mr.semi_regular(TET, 100, tolerance=np.nan)), ParameterError, r"tolerance"),
    C("remesh-beyond-memory", call(lambda: mr.semi_regular(TET.triangulate(), 10**13)), ParameterError,
      r"a remesh to target_faces=10,000,000,000,000 fine quads would need about 1e\+16 bytes; this machine has .*: use target_faces <= [0-9,]+$"),
    C("editor-remesh-beyond-memory", call(lambda: mr.Editor(TET.triangulate(), prepare="remesh", target_faces=10**13)),
      ParameterError, r"a remesh to target_faces=10,000,000,000,000 fine quads would need"),
    # ---------------------------------------------------------------- Editor
    C("editor-id-out-of-range", editor_case(lambda ed: ed.move([8], [0, 0, 1])), ParameterError, r"coarse vertex ids: id 8 is out of range 0\.\.7"),
    C("editor-id-negative", editor_case(lambda ed: ed.move([-1], [0, 0, 1])), ParameterError, r"coarse vertex ids: id -1 "),
    C("editor-id-float", editor_case(lambda ed: ed.move([1.5], [0, 0, 1])), ParameterError, r"must be integers"),
    C("editor-id-string", editor_case(lambda ed: ed.set(["a"], [0, 0, 1])), ParameterError, r"must be integers"),
    C("editor-delta-nan", editor_case(lambda ed: ed.move([0, 3], np.array([[0, 0, 1], [np.nan, 0, 0]]))), ParameterError, r"coarse vertex 3"),
    C("editor-delta-wrong-shape", editor_case(lambda ed: ed.move([0, 1], np.zeros((3, 3)))), ParameterError, r"shape \(3,\) or \(2, 3\)"),
    C("editor-delta-complex", editor_case(lambda ed: ed.move([0], [1j, 0, 0])), ParameterError, r"real"),
    C("editor-region-radius-nan", editor_case(lambda ed: ed.move_region(0, [0, 0, 1], np.nan)), ParameterError, r"radius"),
    C("editor-region-radius-string", editor_case(lambda ed: ed.move_region(0, [0, 0, 1], "x")), ParameterError, r"radius"),
    C("editor-region-delta-inf", editor_case(lambda ed: ed.move_region(2, [np.inf, 0, 1], 2.0)), ParameterError, r"coarse vertex 2"),
    C("editor-delta-overflows-the-frames", editor_case(lambda ed: ed.move([1], [0, 0, 1.7e308])), ParameterError, r"vertex 1 of level 0 would move to .* beyond ±1e\+60"),
    C("editor-set-far-beyond-the-frames", editor_case(lambda ed: ed.set([2], [0, 0, 1e155])), ParameterError, r"vertex 2 of level 0"),
    C("editor-region-delta-huge", editor_case(lambda ed: ed.move_region(0, [0, 0, 1e308], 2.0)), ParameterError, r"beyond ±1e\+60"),
    C("editor-omega-string", call(lambda: mr.Editor(CC1, omega="x")), ParameterError, r"omega"),
    C("editor-levels-string", call(lambda: mr.Editor(CC1, levels="x")), ParameterError, r"levels"),
    C("editor-no-subdivision-connectivity", call(lambda: mr.Editor(TET)), TopologyError, r"face 0 has 3 vertices"),
    C("session-missing", lambda tmp: (lambda: mr.Editor.load(tmp / "none.npz")), FileNotFoundError, r"none\.npz"),
    C("session-tampered-value", session_case(_set("smooth", lambda a: a["smooth"] + 1e-9), recompute_checksum=False), MeshFileError, r"checksum mismatch"),
    C("session-missing-array", session_case(lambda a: a.pop("smooth"), recompute_checksum=False), MeshFileError, r"missing \['smooth'\]"),
    C("session-truncated", session_bytes_case(lambda raw: raw[: len(raw) // 2]), MeshFileError, r"not an mr editing session"),
    C("session-empty", session_bytes_case(lambda raw: b""), MeshFileError, r"is empty"),
    C("session-garbage", session_bytes_case(lambda raw: GARBAGE), MeshFileError, r"not an \.npz archive"),
    C("session-crafted-undo-row", session_case(_set("h0_old", lambda a: a["h0_old"] + 1.0)), MeshFileError, r"undo step 0: its rows before the edit"),
    C("session-crafted-deeply-nested-params", session_case(_set("params", "[" * 100000 + "]" * 100000)), MeshFileError, r"params are not valid JSON"),
    C("session-crafted-vertices-string", session_case(_set("vertices", np.array("abc"))), MeshFileError, r"vertices must be an \(n, 3\) float array, got \(\) <U3"),
    C("session-crafted-vertices-2d", session_case(_set("vertices", lambda a: a["vertices"][:, :2])), MeshFileError, r"vertices must be an \(n, 3\) float array, got \(\d+, 2\)"),
    C("decompose-edge-sharpness-not-a-pair", call(lambda: mr.decompose(mr.catmull_clark(CUBE, 2), 2, edge_sharpness=3.0)), ParameterError, r"edge_sharpness must be a pair"),
    C("creases-from-blender-string", call(lambda: mr.creases.from_blender("a")), MeshError, r"Blender crease values \(in \[0, 1\]\) must be numbers, got 'a'"),
    C("creases-sharpness-as-strings", call(lambda: CUBE.with_sharpness(edge_sharpness=([[0, 1]], ["1"]))), MeshError, r"edge_sharpness values must be numbers"),
    C("creases-edge-id-huge-float", call(lambda: CUBE.with_sharpness(edge_sharpness=(np.array([[0.0, 1e30]]), 1.0))), MeshError, r"edge sharpness id 1e\+30 \(edge 0, end 2\) is not a whole number"),
    C("creases-to-blender-nan", call(lambda: mr.creases.to_blender(np.nan)), MeshError, r"sharpness must not be NaN"),
    C("creases-decrement-nan", call(lambda: mr.creases.decrement([1.0, np.nan])), MeshError, r"sharpness must not be NaN"),
    C("creases-vertex-rules-boundary", call(lambda: mr.creases.vertex_rules(CUBE, "x")), ParameterError, r"boundary must be one of"),
    C("shapes-grid-height-not-a-function", call(lambda: shapes.grid(2, 3, height=np.zeros(5))), ParameterError, r"height must be a function"),
    C("catmull-clark-more-than-memory", call(lambda: mr.catmull_clark(CUBE, 40)), ParameterError, r"catmull_clark\(levels=40\) .* would need about"),
    C("curve-subdivide-more-than-memory", call(lambda: curves.subdivide(V4, 60)), ParameterError, r"subdivide\(levels=60\) of 4 points would need"),
    C("semi-regular-unvalidated-nan-vertex", call(lambda: mr.semi_regular(mr.Mesh(NAN_V, TRIS, validate=False), 100)), MeshError, r"vertex 3 has a non-finite"),
    C("session-crafted-nan-smooth", session_case(_set("smooth", lambda a: nan_row(a["smooth"], 5))), MeshFileError, r"coarse vertex 5 is not finite"),
    C("session-crafted-history-ids", session_case(_set("h0_ids", np.array([999]))), MeshFileError, r"history entry 0 has invalid vertex ids of level 0"),
    C("session-crafted-history-count", session_case(_set("n_history", np.array(4))), MeshFileError, r"history entry 1 of 4 is missing"),
    C("session-crafted-params-key", session_case(_set("params", np.array(json.dumps({"levels": 1, "evil": 1})))), MeshFileError, r"\['evil'\]"),
    C("session-crafted-params-json", session_case(_set("params", np.array("{levels"))), MeshFileError, r"not valid JSON"),
    C("session-crafted-omega", session_case(_set("params", np.array(json.dumps({"levels": 1, "omega": 2.0})))), MeshFileError, r"omega"),
    C("session-crafted-faces", session_case(_set("face_indices", lambda a: np.where(np.arange(a["face_indices"].size) == 0, 999, a["face_indices"]))), MeshFileError, r"face 0 refers to vertex 999"),
    # ---------------------------------------------------------------- datasets / shapes / viewer
    C("datasets-unknown-scan", call(lambda: datasets.load_scan("dragon")), MeshError, r"unknown scan 'dragon'"),
    C("datasets-scan-name-list", call(lambda: datasets.load_scan(["bunny"])), MeshError, r"unknown scan"),
    C("datasets-target-faces-negative", call(lambda: datasets.load_scan("bone", target_faces=-1)), ParameterError, r"target_faces"),
    C("datasets-target-faces-nan", call(lambda: datasets.load_scan("bone", target_faces=np.nan)), ParameterError, r"target_faces"),
    C("datasets-quad-target-string", call(lambda: datasets.quad_scan("bone", target_faces="100")), ParameterError, r"target_faces"),
    C("datasets-missing-data-file", call(lambda: datasets.load_data("nope")), FileNotFoundError, r"nope"),
    C("datasets-path-traversal", call(lambda: datasets.data_path("../pyproject.toml")), MeshError, r"not a file name inside"),
    C("shapes-torus-too-small", call(lambda: shapes.torus(2, 4)), ParameterError, r"nu must be an integer >= 3"),
    C("viewer-not-an-editor", call(lambda: mr.Viewer("editor", off_screen=True)), MeshError, r"needs an mr\.Editor"),
    # found by a user-style test of the public API (each was a raw exception or a silent NaN)
    C("cc-levels-0-not-a-mesh", call(lambda: mr.catmull_clark(None, 0)), MeshError, r"mesh must be an mr\.Mesh"),
    C("fairing-step-inverse-flag", call(lambda: mr.LocalFairing(CUBE, 0.5).step(CUBE.vertices, 0, inverse="yes")),
      ParameterError, r"inverse must be True or False, got 'yes'"),
    C("coarseness-weights-shape", call(lambda: mr.fairing.coarseness(CUBE, W=sp.eye_array(3))), ParameterError,
      r"explicit weights must have shape \(8, 8\)"),
    C("umbrella-energy-weights-string", call(lambda: mr.umbrella_energy(CUBE, weights="x")), ParameterError,
      r"weights must be one of"),
    C("surface-filters-other-unsubdivision",
      call(lambda: mr.filters.surface_filters(CC1, unsubdivision=mr.unsubdivide(mr.catmull_clark(TET))), ),
      ParameterError, r"unsubdivision is of a mesh with 14 vertices and 12 faces, not of this one \(26 vertices"),
    C("reverse-unsubdivision-string", call(lambda: mr.reverse_catmull_clark(CC1, unsubdivision="x")), ParameterError,
      r"unsubdivision must be an mr\.Unsubdivision"),
    C("exact-reverse-matrix-none", call(lambda: mr.exact_reverse_matrix(None)), ParameterError, r"got NoneType"),
    C("detail-frames-nan", call(lambda: mr.detail_frames(CUBE, nan_row(CUBE.vertices, 3))), ParameterError,
      r"vertices: vertex 3 has a non-finite coordinate"),
    C("detail-frames-negative-scale", call(lambda: mr.detail_frames(CUBE, scale=-1.0)), ParameterError,
      r"scale must be a finite number in \(0, inf\)"),
    C("vector-areas-string", call(lambda: mr.geometry.face_vector_areas(CUBE, "x")), ParameterError,
      r"vertices must be real numbers"),
    C("to-local-shapes", call(lambda: mr.geometry.to_local(np.zeros((3, 3)), np.zeros((2, 3, 3)))), ParameterError,
      r"vectors must have 2 rows"),
    C("local-coordinates-rows", call(lambda: mr.geometry.local_coordinates(CUBE, np.zeros((3, 3)), CUBE.vertices)),
      ParameterError, r"vectors must have 8 rows"),
    C("details-nan", call(lambda: mr.Details(np.full((3, 3), np.nan))), ParameterError,
      r"details: fine vertex 0 has a non-finite coordinate"),
    C("details-string", call(lambda: mr.Details("x")), ParameterError, r"details must be real numbers"),
    C("dihedral-angles-nan", call(lambda: mr.creases.dihedral_angles(CUBE, np.full((8, 3), np.nan))), ParameterError,
      r"vertex 0 has a non-finite coordinate"),
    C("edge-ids-string", call(lambda: CUBE.edge_ids("x")), ParameterError, r"pairs must be a \(k, 2\) array"),
    C("padded-faces-fill-string", call(lambda: CUBE.padded_faces(fill="x")), ParameterError, r"fill must be an integer"),
    C("write-mesh-binary-flag", lambda tmp: (lambda: mr.write_mesh(tmp / "c.ply", CUBE, binary="x"), []),
      ParameterError, r"binary must be True or False, got 'x'"),
]


@pytest.mark.parametrize("build,exc,match", CASES)
def test_bad_input(build, exc, match, tmp_path, capfd):
    _run_raises(build, exc, match, tmp_path, capfd)


def test_catalogue_size():
    assert len(CASES) >= 40


# --------------------------------------------------------------------------------- isolated vertices
def _iso_cc():
    """Catmull–Clark cube plus an isolated vertex (index 26): has subdivision connectivity."""
    return with_isolated(CC1)


def iso_catmull_clark():
    m = with_isolated(CUBE)
    fine = mr.catmull_clark(m, levels=2)
    ref = mr.catmull_clark(CUBE, levels=2)
    # the isolated vertex keeps its index and position; the rest is unchanged
    assert fine.n_vertices == ref.n_vertices + 1
    np.testing.assert_array_equal(fine.vertices[8], [9.0, 9.0, 9.0])
    np.testing.assert_allclose(np.delete(fine.vertices, 8, axis=0), ref.vertices, rtol=0, atol=1e-15)


def iso_unsubdivide_and_exact_reverse():
    m = _iso_cc()
    coarse, det = mr.reverse_catmull_clark(m)
    assert coarse.n_vertices == 9 and coarse.is_isolated[-1]
    np.testing.assert_array_equal(coarse.vertices[-1], [9.0, 9.0, 9.0])
    assert np.abs(det.vectors).max() < 1e-13


def iso_decompose_reconstruct():
    m = _iso_cc()
    for details in ("global", "local"):
        r = mr.decompose(m, 1, details=details).reconstruct()
        assert np.abs(r.vertices - m.vertices).max() < 1e-13


def iso_fairing_holds_it():
    m = with_isolated(CUBE)
    F = mr.LocalFairing(m, omega=0.5)
    Y = F.apply()
    np.testing.assert_array_equal(Y[-1], m.vertices[-1])
    assert np.abs(F.inverse(Y) - m.vertices).max() < 1e-13
    A = mr.AdaptiveFairing(m, omega=0.5)
    np.testing.assert_array_equal(A.apply()[-1], m.vertices[-1])


def iso_coloring():
    m = with_isolated(TET)
    for method in ("greedy", "auto"):
        lab = mr.vertex_coloring(m, method)
        assert lab[-1] == 0
        mr.check_coloring(m, lab)
    assert mr.vertex_coloring(with_isolated(CUBE))[-1] == 0


def iso_editor_edit_moves_only_it():
    ed = mr.Editor(_iso_cc(), levels=1)
    before = ed.fine.vertices.copy()
    ed.move([8], [0.0, 0.0, 1.0])
    moved = np.flatnonzero(np.any(ed.fine.vertices != before, axis=1))
    assert moved.tolist() == [26]
    np.testing.assert_allclose(ed.fine.vertices[26], [9.0, 9.0, 10.0])
    np.testing.assert_allclose(ed.fine.vertices, ed.full_recompute().vertices, rtol=0, atol=1e-13)


def iso_io_round_trip(tmp_path):
    m = with_isolated(PATCH)
    for s in (".obj", ".off", ".ply", ".vtk", ".vtp"):
        r = mr.read_mesh(mr.write_mesh(tmp_path / f"iso{s}", m) or tmp_path / f"iso{s}")
        assert r.n_vertices == m.n_vertices and r.is_isolated[-1]
        np.testing.assert_array_equal(r.vertices, m.vertices)


def iso_topology_counts():
    m = with_isolated(CUBE)
    assert m.euler_characteristic == 2  # isolated vertices are not counted in V − E + F
    assert m.n_components == 2 and m.is_manifold and m.is_closed
    assert not m.is_boundary_vertex[-1]


def iso_semi_regular_drops_it():
    out = mr.semi_regular(with_isolated(TET), target_faces=100)
    assert not np.any(out.fine.is_isolated)  # clean_scan removes unreferenced vertices


def iso_surface_filters():
    # a torus, not the cube: Catmull–Clark is not injective on the cube, which the bank refuses
    fine = with_isolated(mr.catmull_clark(shapes.torus(4, 4)))
    bank = filters.surface_filters(fine)
    F = np.random.default_rng(0).normal(size=fine.vertices.shape)
    C, D = bank.decompose(F)
    assert np.abs(bank.reconstruct(C, D) - F).max() < 1e-12
    with pytest.raises(TopologyError, match="not injective"):
        filters.surface_filters(_iso_cc())


ISOLATED = {
    "catmull_clark-keeps-it-in-place": iso_catmull_clark,
    "reverse_catmull_clark-keeps-it-as-isolated-coarse-vertex": iso_unsubdivide_and_exact_reverse,
    "decompose-reconstruct-round-trip": iso_decompose_reconstruct,
    "LocalFairing-AdaptiveFairing-hold-it": iso_fairing_holds_it,
    "vertex_coloring-gives-it-colour-0": iso_coloring,
    "Editor-edit-moves-only-it": iso_editor_edit_moves_only_it,
    "read_mesh-write_mesh-keep-it": iso_io_round_trip,
    "Mesh-topology-counts-ignore-it-in-euler": iso_topology_counts,
    "semi_regular-drops-it-when-cleaning": iso_semi_regular_drops_it,
    "surface_filters-round-trip": iso_surface_filters,
}


@pytest.mark.parametrize("name", list(ISOLATED))
def test_isolated_vertices(name, tmp_path):
    fn = ISOLATED[name]
    with _hang_guard(), _strict():
        fn(tmp_path) if fn.__code__.co_argcount else fn()


# --------------------------------------------------------------------------------- orientation, non-manifold
def orient_catmull_clark_works():
    # Catmull–Clark does not depend on orientation: same positions, faces keep their own
    a, b = mr.catmull_clark(flipped(CUBE)), mr.catmull_clark(CUBE)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert not a.is_consistently_oriented


def orient_fairing_works():
    np.testing.assert_array_equal(mr.LocalFairing(flipped(CUBE)).apply(), mr.LocalFairing(CUBE).apply())


def orient_unsubdivide_works_or_refuses():
    m = flipped(CC1)  # same edges as CC1, faces 1.. reversed
    try:
        coarse, det = mr.reverse_catmull_clark(m)
    except TopologyError as exc:
        assert "orient" in str(exc), f"refused without naming the orientation problem: {exc}"
        return
    assert coarse.n_vertices == 8 and np.abs(det.vectors).max() < 1e-13


def nonmanifold_fairing_uses_edge_graph():
    F = mr.LocalFairing(NONMANIFOLD_EDGE, omega=0.5)
    assert np.abs(F.inverse(F.apply()) - NONMANIFOLD_EDGE.vertices).max() < 1e-13


def nonmanifold_io_round_trip(tmp_path):
    for s in (".obj", ".ply"):
        mr.write_mesh(tmp_path / f"nm{s}", NONMANIFOLD_EDGE)
        r = mr.read_mesh(tmp_path / f"nm{s}")
        assert not r.is_manifold and np.array_equal(r.face_indices, NONMANIFOLD_EDGE.face_indices)


ORIENTATION = {
    "inconsistent-orientation-catmull_clark-works": orient_catmull_clark_works,
    "inconsistent-orientation-LocalFairing-works": orient_fairing_works,
    "inconsistent-orientation-unsubdivide-works-or-names-orientation": orient_unsubdivide_works_or_refuses,
    "nonmanifold-LocalFairing-works-on-edge-graph": nonmanifold_fairing_uses_edge_graph,
    "nonmanifold-read_mesh-write_mesh-keep-it": nonmanifold_io_round_trip,
}


@pytest.mark.parametrize("fn", list(ORIENTATION.values()), ids=list(ORIENTATION))
def test_orientation_and_nonmanifold(fn, tmp_path):
    with _hang_guard(), _strict():
        fn(tmp_path) if fn.__code__.co_argcount else fn()


def test_valid_inputs_still_accepted():
    """The checks do not reject what is valid: whole-number float faces, object arrays of
    ints, ragged lists, empty meshes, meshes without faces."""
    with _strict():
        ref = mr.Mesh(V4, TRIS)
        for faces in (TRIS.astype(float), TRIS.astype(object), TRIS.tolist(), [np.array(f) for f in TRIS]):
            np.testing.assert_array_equal(mr.Mesh(V4, faces).face_indices, ref.face_indices)
        ragged = mr.Mesh(PATCH.vertices, np.array(PATCH.face_list(), dtype=object))
        np.testing.assert_array_equal(ragged.face_offsets, PATCH.face_offsets)
        assert EMPTY.n_vertices == 0 and EMPTY.n_edges == 0 and EMPTY.is_manifold
        assert mr.Mesh(V4, []).n_components == 4
        assert mr.Mesh(V4, np.zeros((0, 3), int)).n_faces == 0
        assert CUBE.face(-1).tolist() == CUBE.faces[-1].tolist()
        assert mr.catmull_clark(EMPTY).n_vertices == 0
        assert mr.LocalFairing(EMPTY).apply().shape == (0, 3)


# ----------------------------------------------------------------------------- found by testing as a user (2026-12-17)
def test_editor_refuses_a_mesh_too_small_for_its_frames():
    fine = mr.datasets.load_data("bunny_semiregular")
    with pytest.raises(mr.MeshError, match="bounding-box diagonal is .* below 1e-60"):
        mr.Editor(fine.with_vertices(fine.vertices * 1e-90), levels=1)
    # just above the bound the editor works and scales: the same edit, scaled, gives the same mesh
    tiny = mr.Editor(fine.with_vertices(fine.vertices * 1e-55), levels=2)
    unit = mr.Editor(fine, levels=2)
    tiny.move([701], np.array([0.0, 0.01, 0.0]) * 1e-55)
    unit.move([701], [0.0, 0.01, 0.0])
    assert np.abs(tiny.level_vertices(2) / 1e-55 - unit.level_vertices(2)).max() <= 1e-14 * fine.bbox_diagonal


def test_full_recompute_is_the_state_at_any_omega():
    # the state applies the rows of the assembled S⁻¹; the full recompute applies all of it
    for omega, iterations in ((0.9, 3), (0.7, 3), (0.5, 1)):
        ed = mr.Editor(mr.catmull_clark(mr.shapes.grid(5, 4), 2), levels=2, omega=omega, iterations=iterations)
        ed.move([3], [0.0, 0.0, 0.1])
        ed.move([7], [0.1, 0.0, 0.1], level=1)
        ed.move([2], [0.1, 0.0, 0.0], level=2)
        np.testing.assert_array_equal(ed.full_recompute().vertices, ed.level_vertices(2))


def test_nonfinite_rows_name_the_vertex_of_their_level():
    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
    with pytest.raises(mr.MeshError, match="vertex 5 of level 2 would move"):
        ed.move([5], [0, -np.inf, 0], level=2)
    with pytest.raises(mr.MeshError, match="coarse vertex 5 would move"):
        ed.move([5], [0, np.nan, 0])


def test_session_paths_and_crafted_rows(tmp_path):
    from mr.editor.session import _checksum

    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
    ed.move([0], [0, 0, 0.1])
    ed.move([4], [0, 0.05, 0], level=1)
    for bad in ("", "."):
        with pytest.raises(mr.MeshFileError, match="must name a file"):
            ed.save(bad)
    upper = ed.save(tmp_path / "s.NPZ")  # an upper-case suffix is the suffix
    assert upper.name == "s.NPZ"
    np.testing.assert_array_equal(mr.Editor.load(upper).fine.vertices, ed.fine.vertices)
    ed.undo()
    ed.undo()
    z = dict(np.load(ed.save(tmp_path / "src.npz")))
    for key, value in (("f0_new", 1e200), ("f1_new", 1e70)):  # a crafted redo with a fresh checksum
        c = dict(z)
        c.pop("checksum")
        c[key] = np.full_like(c[key], value)
        c["checksum"] = np.array(_checksum(c))
        np.savez_compressed(tmp_path / "crafted.npz", **c)
        with pytest.raises(mr.MeshFileError, match="beyond"):
            mr.Editor.load(tmp_path / "crafted.npz")
    # crafted fields with a fresh checksum: every message names the file
    n = z["vertices"].shape[0]
    for key, value, msg in (("f0_old", lambda a: a + 1.0, r"redo step 0: its rows before the edit"),
                            ("vertex_sharpness", lambda a: np.zeros((n, 2)), rf"one number per vertex, shape \({n},\)"),
                            ("vertex_sharpness", lambda a: np.ones(5), rf"one number per vertex, shape \({n},\)")):
        c = dict(z)
        c.pop("checksum")
        c[key] = value(c[key])
        c["checksum"] = np.array(_checksum(c))
        np.savez_compressed(tmp_path / "crafted.npz", **c)
        with pytest.raises(mr.MeshFileError, match=re.escape(str(tmp_path / "crafted.npz")) + ": .*" + msg):
            mr.Editor.load(tmp_path / "crafted.npz")


def test_vertex_normals_updates_check_their_ids():
    from mr.geometry import VertexNormals

    m = mr.catmull_clark(mr.shapes.torus(6, 4), 1)
    N = VertexNormals(m)
    N.full(m.vertices)
    assert N.update(m.vertices, [])[0].size == 0
    for bad, what in (([-1], "out of range"), ([m.n_vertices], "out of range"), ([1.5], "integers"), ([-2, 3], "out of range")):
        with pytest.raises(mr.MeshError, match=what):
            N.update(m.vertices, bad)


def test_inverses_that_overflow_are_refused():
    import warnings

    P = np.random.default_rng(0).standard_normal((10, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mr.ConditioningWarning)
        F = mr.LocalFairing(mr.shapes.cube(), 0.5, iterations=1000)
        # (refused before its passes: the estimate says it would overflow)
        with pytest.raises(mr.ParameterError, match="LocalFairing: iterations = 1000 at omega = 0.5: .* use fewer"):
            F.inverse(F.apply())
        calls = ((lambda: mr.curves.unfair(P, iterations=1000), "unfair"),
                 (lambda: mr.curves.CurveFairing(10).inverse(P, iterations=2000), "CurveFairing.inverse"),
                 (lambda: mr.curves.unfair_grid(np.ones((9, 9)) + np.eye(9), iterations=2000), "unfair_grid"))
        for call, who in calls:
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)  # (numpy's overflow warnings are held back)
                with pytest.raises(mr.MeshError, match=f"{who}: the inverse overflowed"):
                    call()


def test_the_curve_inverse_warning_names_the_curve_inverse():
    with pytest.warns(mr.ConditioningWarning, match=r"the inverse S⁻¹ \(Eqs. 14–16 undone\)"):
        mr.curves.unfair(np.random.default_rng(0).standard_normal((10, 2)), iterations=30)


def test_huge_and_tiny_meshes_unsubdivide_and_decompose():
    import warnings

    f = mr.catmull_clark(mr.shapes.torus(6, 8), 2)
    ref = mr.unsubdivide(f)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for s in (1e155, 1e300, 1e-200):
            big = f.with_vertices(f.vertices * s)
            us = mr.unsubdivide(big)  # (the labelling's scores overflowed: an OverflowError)
            np.testing.assert_array_equal(us.coarse.faces, ref.coarse.faces)
            g = mr.decompose(big, 2, details="global")
            assert np.abs(g.reconstruct().vertices - big.vertices).max() <= 1e-14 * big.bbox_diagonal
            # local details: the frames are computed on the positions scaled by a power of two
            # (NaN frames at 1e155 before, then a refusal beyond 1e60)
            loc = mr.decompose(big, 2)
            assert np.abs(loc.reconstruct().vertices - big.vertices).max() <= 1e-14 * big.bbox_diagonal
            np.testing.assert_allclose(loc.details[-1].vectors / s, mr.decompose(f, 2).details[-1].vectors,
                                       rtol=0, atol=1e-14 * f.bbox_diagonal)


def test_a_session_of_a_mesh_near_the_coordinate_bound_reloads(tmp_path):
    # the reversed coarse mesh lies outside the fine one's box: smooth positions beyond ±1e60
    # are the state, not an edit, and a session holding them as undo rows must reload
    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 2)
    fine = fine.with_vertices(fine.vertices * (0.99e60 / np.abs(fine.vertices).max()))
    ed = mr.Editor(fine, levels=2)
    assert np.abs(ed.level_vertices(0)).max() > 1e60
    ed.set([6], [[0.0, 0.0, 0.0]])
    back = mr.Editor.load(ed.save(tmp_path / "s.npz"))
    np.testing.assert_array_equal(back.fine.vertices, ed.fine.vertices)


def test_an_editor_whose_local_inverse_overflows_is_refused(monkeypatch):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mr.ConditioningWarning)
        fine = mr.catmull_clark(mr.shapes.cube(), 2)
        with pytest.raises(mr.ParameterError, match="Editor: iterations = 400 at omega = 0.5: .* use fewer iterations"):
            mr.Editor(fine, levels=1, iterations=400)  # (refused before the build)
        # and what the estimate lets through is still checked after the inverse
        from mr.editor import editor as editor_module

        monkeypatch.setattr(editor_module, "check_inverse_fits", lambda *args: None)
        with pytest.raises(mr.MeshError, match="local inverse S⁻¹ puts coarse vertex .* use fewer iterations"):
            mr.Editor(fine, levels=1, iterations=400)


# ---------------------------------------------------------------- magnitudes near float64's limits
def test_operators_refuse_inputs_whose_sums_overflow():
    torus = mr.shapes.torus(4, 6)
    huge = np.full((24, 3), 1e308)  # a constant: every fairing keeps it, but its sums of neighbours overflow
    for call in (lambda: mr.LocalFairing(torus).inverse(huge),
                 lambda: mr.filters.curve.chaikin(8).decompose(np.full(16, 1.7e308)),
                 lambda: mr.filters.curve.smooth_filters(mr.filters.curve.chaikin(8)).decompose(np.full(16, 1.7e308))):
        with pytest.raises(mr.ParameterError, match=r"overflowed: its input reaches 1\.?7?e\+308 in magnitude"):
            call()
    bank = mr.filters.curve.chaikin(8)
    with pytest.raises(mr.ParameterError, match=r"reconstruct overflowed: its input reaches 1\.7e\+308"):
        bank.reconstruct(np.full(8, 1.7e308), np.full(8, 1.7e308))
    # the exact reverse: finite coarse positions exist (6.9e307), but the rules' sums overflow
    f0 = mr.catmull_clark(torus)
    f = f0.with_vertices(f0.vertices * (5e307 / np.abs(f0.vertices).max()))
    for call in (lambda: mr.reverse_catmull_clark(f, details="global"), lambda: mr.decompose(f, 1)):
        with pytest.raises(mr.ParameterError, match=r"the reverse Catmull–Clark overflowed: its input reaches 5e\+307"):
            call()
    with pytest.raises(mr.ParameterError, match=r"umbrella_energy overflowed: its input reaches 1e\+160.*sum of squares"):
        mr.umbrella_energy(mr.shapes.cube().with_vertices(mr.shapes.cube().vertices * 1e160))
    # an inverse that overflows on moderate input still names the amplification
    with pytest.raises(mr.MeshError, match="amplifies what the fairing damped"):
        mr.conditioning.inverse_result("unfair", lambda: np.array([np.inf]), np.ones(1))


def test_normals_frames_and_weights_do_not_depend_on_the_scale():
    rng = np.random.default_rng(1)
    quads = mr.catmull_clark(mr.shapes.cube())
    quads = quads.with_vertices(quads.vertices + 0.05 * rng.normal(size=quads.vertices.shape))
    tris = mr.shapes.torus(6, 8).triangulate()
    tris = tris.with_vertices(tris.vertices + 0.05 * rng.normal(size=tris.vertices.shape))
    N0, F0 = mr.geometry.vertex_normals(quads), mr.detail_frames(quads)
    W0 = {k: mr.fairing.fairing_weights(tris, k) for k in ("cotangent", "inverse-distance")}
    c0 = mr.fairing.coarseness(quads)
    A0 = mr.AdaptiveFairing(quads, 0.5)
    for s in (2.0 ** -700, 1e-200, 1e-80, 1e80, 1e155, 1e300):
        # (before: (0, 0, 1) normals below 1e-77, NaN above 1e154, uniform weights, NaN coarseness)
        m = quads.with_vertices(quads.vertices * s)
        np.testing.assert_allclose(mr.geometry.vertex_normals(m), N0, rtol=0, atol=1e-15)
        np.testing.assert_allclose(mr.detail_frames(m), F0, rtol=0, atol=1e-14)
        np.testing.assert_allclose(mr.fairing.coarseness(m), c0, rtol=1e-14, atol=1e-15)
        for kind, W in W0.items():
            assert abs(mr.fairing.fairing_weights(tris.with_vertices(tris.vertices * s), kind) - W).max() < 1e-14
        if s < 1e300:  # (the fairing's own sums of neighbours overflow at 1e300)
            A = mr.AdaptiveFairing(m, 0.5)
            assert [x.tolist() for x in A.stack] == [x.tolist() for x in A0.stack]
        v = rng.normal(size=(m.n_vertices, 3))
        back = mr.geometry.global_vectors(m, mr.geometry.local_coordinates(m, v, m.vertices), m.vertices,
                                          add_positions=True)
        np.testing.assert_allclose(back, m.vertices + v, rtol=1e-14, atol=1e-14)
    # within the range nothing is scaled: the same bits
    assert np.array_equal(mr.geometry.vertex_normals(quads.with_vertices(quads.vertices * 1e20)),
                          mr.geometry.vertex_normals(quads.with_vertices(quads.vertices * 1e20)))
    assert mr.geometry.rescaled(quads.vertices * 1e20)[1] == 1.0


def test_details_frames_and_out_arrays_are_checked():
    fine = mr.catmull_clark(mr.shapes.cube())
    d = mr.Details(np.ones((26, 3)), "global")
    for base in (np.arange(26.0)[:, None], np.zeros((26, 2))):
        with pytest.raises(mr.ParameterError, match=r"base must have shape \(26, 3\), like the details"):
            d.add_to(fine, base)
    assert mr.Details(np.full((2, 3), 1e300), "global").norm() == pytest.approx(np.sqrt(6) * 1e300, rel=1e-15)
    assert mr.Details(np.full((2, 3), 1e-300), "global").norm() == pytest.approx(np.sqrt(6) * 1e-300, rel=1e-15)
    with pytest.raises(mr.ParameterError, match=r"frames: frame 0 has a non-finite entry"):
        mr.geometry.to_local(np.ones((1, 3)), np.full((1, 3, 3), np.nan))
    with pytest.raises(mr.ParameterError, match=r"frames: frame 1 has a non-finite entry"):
        mr.geometry.to_global(np.ones((2, 3)), np.stack([np.eye(3), np.full((3, 3), np.inf)]))
    cube = mr.shapes.cube()
    for out in (np.zeros((8, 3), int), np.zeros((8, 3), np.float32), np.zeros((3, 3)), [0.0] * 24,
                np.zeros((3, 8)).T):
        with pytest.raises(mr.ParameterError, match=r"out must be a writeable C-contiguous \(8, 3\) float64 array"):
            mr.geometry.local_coordinates(cube, np.full((8, 3), 0.9), cube.vertices, out=out)


def test_boolean_coordinates_are_refused():
    cube = mr.shapes.cube()
    flags = np.ones((8, 3), bool)
    for call in (lambda: mr.LocalFairing(cube).apply(flags), lambda: mr.CatmullClark(cube).apply(flags),
                 lambda: mr.geometry.vertex_normals(cube, flags)):
        with pytest.raises(mr.MeshError, match="must be real numbers, got an array of dtype bool"):
            call()
    mres = mr.decompose(mr.catmull_clark(cube, 2), 1)
    with pytest.raises(mr.MeshError, match="dtype bool"):
        mres.reconstruct(np.ones(mres.coarse.vertices.shape, bool))
    # a 0/1 pattern is still a matrix
    assert mr.curves.cyclic_bandwidth(np.eye(4, dtype=bool)) == 0


def test_messages_of_empty_class_lists_and_short_detail_sequences():
    empty = mr.Mesh(np.zeros((0, 3)), [])
    with pytest.raises(mr.ParameterError, match="no colour classes"):
        mr.LocalFairing(empty).step(np.zeros((0, 3)), 0)
    with pytest.raises(mr.ParameterError, match="detail sequence of cubic_bspline has 2 points"):
        mr.filters.curve.smooth_filters(mr.filters.curve.cubic_bspline(3, closed=False), detail_omega=0.2)
