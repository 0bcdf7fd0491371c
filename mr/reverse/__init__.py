"""Reverse Catmull–Clark: detect subdivision connectivity, invert the rules, keep the details.

This is the first step of the paper's Figure 13 pipeline (§5.2, Figure 13 a→b): a fine quad mesh
with subdivision connectivity is split into a coarse mesh ``C`` and details ``D`` such that
``F = P̃ C + D`` exactly (``P̃`` the Catmull–Clark matrix of the coarse mesh; docs/design.md
§1, §6). One concept per module:

``connectivity``
    :func:`unsubdivide` finds the coarse topology and returns an :class:`Unsubdivision` (the
    precompute class: ``apply(C)`` gives ``P̃ C``, ``subdivide(C)`` the fine Mesh). All checks
    run on the fine quads (lockstep walks around face points and vertex fans).
``labelling``
    Which fine vertices are vertex, edge and face points: components and breadth-first
    parities of the quad-diagonal graph, the candidate labellings of each component and the
    ``prefer="auto"`` estimate that ranks them.
``rules``
    The inverse Catmull–Clark rules, written once and derived from the forward weights of
    :mod:`mr.subdivision`: quad-local (the fast path), as a sparse matrix, and the
    valence-3 / null-space special cases.
``solvers``
    :func:`exact_reverse_matrix`, :func:`reverse_catmull_clark` (exact, least squares, smooth)
    and :func:`reverse_positions`.
``details``
    :class:`Details`, ``D = F − P̃ C`` in local frames (default) or global vectors.

Valence 3
---------
The interior vertex rule has weight ``(k − 3)/k`` on the old vertex after eliminating the edge
points, so an interior valence-3 vertex cannot be recovered from its own vertex point. It is
recovered from the edge relation ``v + a = 4 e'_{va} − f'_1 − f'_2`` with an already recovered
neighbour ``a`` (averaged over all such neighbours), in breadth-first layers away from the
vertices the direct rule recovers. A *closed component whose vertices all have valence 3* (the
cube, prisms, the dodecahedron) has no such anchor; there the edge relations are solved in least
squares per component (batched dense pseudo-inverses, components are small). Catmull–Clark is
**not injective** on such a component when its graph is bipartite (the cube!): adding ``t·s``
(``s = ±1`` alternating over the 2-colouring, any ``t ∈ R³``) to the coarse vertices changes no
fine point (face sums and edge sums of ``s`` vanish and the valence-3 vertex rule
``v/3 + Σv_j/9`` cancels it). No reverse can recover that component of the coarse positions;
we return the minimum-norm solution (``Σ s_i v_i = 0``), which is the original whenever the
base satisfies it — every parallelepiped, in particular the cube, does — and in every case
``P̃ C = F`` holds exactly, so details and reconstruction stay exact.

Examples
--------
>>> import mr
>>> fine = mr.catmull_clark(mr.shapes.cube(), 2)
>>> us = mr.unsubdivide(fine)
>>> coarse, details = mr.reverse_catmull_clark(fine, unsubdivision=us)
>>> coarse.n_vertices, details.frame
(26, 'local')
"""

from .connectivity import Unsubdivision, unsubdivide
from .details import DETAIL_FRAMES, Details
from .labelling import PREFER
from .solvers import REVERSE_METHODS, exact_reverse_matrix, fine_details, reverse_catmull_clark, reverse_positions

__all__ = [
    "Unsubdivision",
    "Details",
    "unsubdivide",
    "exact_reverse_matrix",
    "reverse_catmull_clark",
    "reverse_positions",
    "fine_details",
    "PREFER",
    "REVERSE_METHODS",
    "DETAIL_FRAMES",
]
