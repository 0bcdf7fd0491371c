"""The one exception family of mr.

Every problem with user input is reported as a :class:`MeshError` (a ``ValueError``) whose
message names the offending element (vertex, face, edge, parameter) and says what to do.
"""

__all__ = ["MeshError", "TopologyError", "ParameterError", "MeshFileError", "ConditioningWarning", "ROUND_TRIP_TOLERANCE"]


class MeshError(ValueError):
    """Bad input to mr: invalid geometry, topology, parameters or files."""


class TopologyError(MeshError):
    """The mesh connectivity does not allow the operation (non-manifold, no subdivision
    connectivity, odd cycle where a 2-colouring is needed, ...)."""


class ParameterError(MeshError):
    """A numeric or string parameter is out of its documented range."""


class MeshFileError(MeshError):
    """A mesh file cannot be read or written (unknown format, truncated, garbage)."""


class ConditioningWarning(UserWarning):
    """An operation is exact in exact arithmetic but its inverse amplifies rounding so much
    that a round trip cannot meet 1e-9 relative (fairing with ω near 1 or many iterations,
    exact reverse Catmull–Clark near valence 3). The message gives the estimated factor."""


#: Relative round-trip error above which an operation warns with :class:`ConditioningWarning`.
ROUND_TRIP_TOLERANCE = 1e-9
