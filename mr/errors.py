"""The one exception family of mr.

Every problem with user input is reported as a :class:`MeshError` (a ``ValueError``) whose
message names the offending element (vertex, face, edge, parameter) and says what to do.
"""

__all__ = ["MeshError", "TopologyError", "ParameterError", "MeshFileError", "ConditioningWarning", "FormatWarning",
           "ROUND_TRIP_TOLERANCE"]


class MeshError(ValueError):
    """Bad input to mr: invalid geometry, topology, parameters or files.

    Examples
    --------
    >>> import mr
    >>> try:
    ...     mr.read_mesh("mesh.xyz")
    ... except MeshError as e:  # every mr input error, also a ValueError
    ...     print(type(e).__name__, isinstance(e, ValueError))
    MeshFileError True
    """


class TopologyError(MeshError):
    """The mesh connectivity does not allow the operation (non-manifold, no subdivision
    connectivity, odd cycle where a 2-colouring is needed, ...).

    Examples
    --------
    >>> import mr
    >>> try:
    ...     mr.vertex_coloring(mr.shapes.tetrahedron())  # triangles: no red/green split
    ... except TopologyError as e:
    ...     print(str(e)[:35])
    the mesh graph is not bipartite (no
    """


class ParameterError(MeshError):
    """A numeric or string parameter is out of its documented range.

    Examples
    --------
    >>> import mr, numpy as np
    >>> try:
    ...     mr.curves.fair(np.arange(8.0), 2.0)
    ... except ParameterError as e:
    ...     print(e)
    omega must lie in [0, 1/2) (the curve omega of Eq. 14), got 2.0
    """


class MeshFileError(MeshError):
    """A mesh file cannot be read or written (unknown format, truncated, garbage).

    Examples
    --------
    >>> import mr
    >>> try:
    ...     mr.read_mesh("mesh.xyz")
    ... except MeshFileError as e:
    ...     print(str(e)[:33])
    unsupported mesh format '.xyz' fo
    """


class ConditioningWarning(UserWarning):
    """An operation is exact in exact arithmetic but its inverse amplifies rounding so much
    that a round trip cannot meet 1e-9 relative (fairing with ω near 1 or many iterations,
    exact reverse Catmull–Clark near valence 3). The message gives the estimated factor.

    Examples
    --------
    >>> import warnings, mr, numpy as np
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     _ = mr.curves.unfair(np.arange(8.0), 0.25, iterations=20, closed=False)
    >>> [w.category.__name__ for w in caught]
    ['ConditioningWarning']
    """


class FormatWarning(UserWarning):
    """A file format cannot hold part of what is written: :func:`mr.write_mesh` of a creased
    mesh to OBJ, OFF, VTK or VTP, which have no creases (PLY keeps them).

    Examples
    --------
    >>> import warnings, tempfile, pathlib, mr
    >>> creased = mr.shapes.cube().with_sharpness(edge_sharpness=([[0, 1]], [2.0]))
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     mr.write_mesh(pathlib.Path(tempfile.mkdtemp()) / "c.obj", creased)
    >>> [w.category.__name__ for w in caught]
    ['FormatWarning']
    """


#: Relative round-trip error above which an operation warns with :class:`ConditioningWarning`.
ROUND_TRIP_TOLERANCE = 1e-9
