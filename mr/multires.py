"""Multiresolution decomposition by repeated reverse Catmull–Clark (paper §5.2, Figure 13 a–b).

``decompose(fine, levels)`` peels ``levels`` Catmull–Clark levels off a fine quad mesh with
subdivision connectivity: at every level the fine mesh is unsubdivided
(:func:`mr.reverse.unsubdivide`), reversed (:func:`mr.reverse.reverse_catmull_clark`) and the
residual kept as :class:`~mr.reverse.Details`. :meth:`Multires.reconstruct` runs the pyramid
back up, ``F_{j+1} = P̃_j C_j + D_j``, and is lossless (to rounding) for any reverse method and
either detail frame; given edited coarse positions it returns the edited fine mesh, with local
frame details following the edit.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ._core.validation import real_array
from .errors import ROUND_TRIP_TOLERANCE, ConditioningWarning, ParameterError, TopologyError
from .mesh import Mesh
from .reverse import DETAIL_FRAMES, REVERSE_METHODS, Details, Unsubdivision, reverse_catmull_clark, unsubdivide

__all__ = ["Multires", "decompose"]


@dataclass(eq=False)
class Multires:
    """A Catmull–Clark multiresolution pyramid.

    Attributes
    ----------
    coarse : Mesh
        The coarsest mesh (reversed positions).
    details : list of Details
        One per level, **coarsest first, finest last**: ``details[j]`` lives on the vertices of
        ``unsubdivisions[j].fine`` (in that mesh's own vertex order).
    unsubdivisions : list of Unsubdivision
        Per level, coarsest first: the topology (coarse mesh, roles, permutation and the
        ``CatmullClark`` operator ``unsubdivisions[j].subdivision``).
    fine : Mesh
        The input mesh.
    method : str
        The reverse method used.
    """

    coarse: Mesh
    details: list
    unsubdivisions: list
    fine: Mesh
    method: str

    @property
    def levels(self) -> int:
        """Number of Catmull–Clark levels between :attr:`coarse` and :attr:`fine`."""
        return len(self.details)

    @property
    def operators(self) -> list:
        """The ``CatmullClark`` operator of every level, coarsest first."""
        return [u.subdivision for u in self.unsubdivisions]

    @property
    def meshes(self) -> list:
        """Topology (Mesh) of every level, coarsest first, ending with the fine mesh."""
        return [self.coarse] + [u.fine for u in self.unsubdivisions]

    def reconstruct(self, coarse=None, *, upto: int | None = None) -> Mesh:
        """Run the pyramid back up: ``F_{j+1} = P̃_j C_j + D_j``.

        Parameters
        ----------
        coarse : (n_coarse, 3) array_like of float, optional
            Edited coarse positions (default: :attr:`coarse`'s own).
        upto : int, optional
            Stop after this many levels (default: all, giving the fine mesh).

        Returns
        -------
        Mesh
            The fine mesh with the input's faces (identical arrays) and vertex order; exactly
            the input vertices (to rounding) if ``coarse`` is not given.
        """
        nc = self.coarse.n_vertices
        if coarse is None:
            C = self.coarse.vertices
        else:
            C = real_array(coarse, f"coarse (an ({nc}, 3) array)")
        if C.shape != (nc, 3):
            raise ParameterError(f"coarse must have shape {(nc, 3)}, got {C.shape}")
        if upto is not None and (isinstance(upto, bool) or not isinstance(upto, (int, np.integer))):
            raise ParameterError(f"upto must be an integer number of levels, got {upto!r}")
        n_up = self.levels if upto is None else int(upto)
        if not 0 <= n_up <= self.levels:
            raise ParameterError(f"upto must be in 0..{self.levels}, got {upto!r}")
        mesh = self.coarse.with_vertices(C)
        for us, det in zip(self.unsubdivisions[:n_up], self.details[:n_up]):
            base = us.subdivide(C)
            C = base + det.to_global(us.fine, base)
            mesh = us.fine.with_vertices(C)
        return mesh


def decompose(mesh: Mesh, levels=1, method: str = "exact", details: str = "global", *,
              lam: float = 0.3, boundary: str = "edge", prefer: str = "auto") -> Multires:
    """Decompose a fine quad mesh into a coarse mesh plus per-level details.

    Parameters
    ----------
    mesh : Mesh
        Fine all-quad mesh with ``levels`` levels of Catmull–Clark subdivision connectivity.
    levels : int >= 1 or "max"
        Levels to remove; ``"max"`` goes down until :func:`~mr.reverse.unsubdivide` fails or
        the coarse mesh is not all quads (a mesh with non-quad faces cannot be unsubdivided).
    method : {"exact", "least-squares", "smooth"}
        Reverse method per level (see :func:`~mr.reverse.reverse_catmull_clark`).
    details : {"global", "local"}
        Detail storage (local frames of the subdivided coarse surface follow edits).
    lam, boundary, prefer :
        Passed to the reverse / unsubdivide.

    Returns
    -------
    Multires

    Raises
    ------
    TopologyError
        If an integer ``levels`` cannot be removed (naming the level and the failing face).
    """
    if method not in REVERSE_METHODS:
        raise ParameterError(f"method must be one of {REVERSE_METHODS}, got {method!r}")
    if details not in DETAIL_FRAMES:
        raise ParameterError(f"details must be one of {DETAIL_FRAMES}, got {details!r}")
    if levels == "max":
        want = None
    elif isinstance(levels, (int, np.integer)) and not isinstance(levels, bool) and levels >= 1:
        want = int(levels)
    else:
        raise ParameterError(f"levels must be a positive integer or 'max', got {levels!r}")
    cur = mesh
    dets: list[Details] = []
    unsubs: list[Unsubdivision] = []
    while want is None or len(dets) < want:
        if want is None and (cur.n_faces == 0 or np.any(cur.face_sizes != 4)):
            break
        try:
            us = unsubdivide(cur, prefer=prefer, boundary=boundary)
        except TopologyError as exc:
            if want is None and dets:
                break
            raise TopologyError(f"level {len(dets) + 1} of {levels}: {exc}") from None
        coarse, det = reverse_catmull_clark(cur, method, details=details, lam=lam, unsubdivision=us)
        dets.append(det)
        unsubs.append(us)
        cur = coarse
    if method == "exact" and dets:
        # Rounding in the fine positions reaches the coarse ones amplified by Π ‖A_j‖∞; the
        # reconstruction stays exact regardless (the details absorb it).
        amp = float(np.prod([u.amplification for u in unsubs]))
        err = np.finfo(float).eps * amp
        if err > ROUND_TRIP_TOLERANCE:
            warnings.warn(
                f"decompose: {len(dets)} levels of exact reverse amplify rounding by up to {amp:.3g} "
                f"(estimated coarse-position error {err:.1e} relative, above {ROUND_TRIP_TOLERANCE:g}); "
                f"reconstruct() is still exact, but coarse positions recovered from exact "
                f"Catmull–Clark data may be off by that much. Use fewer levels or method='least-squares'.",
                ConditioningWarning, stacklevel=2)
    return Multires(coarse=cur, details=dets[::-1], unsubdivisions=unsubs[::-1], fine=mesh, method=method)
