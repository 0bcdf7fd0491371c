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

from ._core.validation import check_choice, check_int, real_array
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

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(4, 6), 2)
    >>> mres = mr.decompose(fine, 2)
    >>> mres.levels, [m.n_vertices for m in mres.meshes]
    (2, [24, 96, 384])
    >>> [d.vectors.shape[0] for d in mres.details]  # coarsest first
    [96, 384]
    """

    coarse: Mesh
    details: list
    unsubdivisions: list
    fine: Mesh
    method: str

    @property
    def levels(self) -> int:
        """Number of Catmull–Clark levels between :attr:`coarse` and :attr:`fine` (``len(details)``)."""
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

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.torus(4, 6), 2)
        >>> mres = mr.decompose(fine, 2, "least-squares")
        >>> bool(np.allclose(mres.reconstruct().vertices, fine.vertices))
        True
        >>> mres.reconstruct(upto=1).n_vertices
        96
        """
        nc = self.coarse.n_vertices
        if coarse is None:
            C = self.coarse.vertices
        else:
            C = real_array(coarse, f"coarse (an ({nc}, 3) array)")
        if C.shape != (nc, 3):
            raise ParameterError(f"coarse must have shape {(nc, 3)}, got {C.shape}")
        n_up = self.levels if upto is None else check_int(upto, "upto", 0, self.levels)
        mesh = self.coarse.with_vertices(C)
        for us, det in zip(self.unsubdivisions[:n_up], self.details[:n_up]):
            base = us.apply(C)
            C = base + det.to_global(us.fine, base)
            mesh = us.fine.with_vertices(C)
        return mesh


def decompose(mesh: Mesh, levels=1, method: str = "exact", details: str = "local", *,
              lam: float = 0.3, boundary: str = "edge", prefer: str = "auto") -> Multires:
    """Decompose a fine quad mesh into a coarse mesh plus per-level details (paper §5.2).

    Repeated :func:`~mr.reverse.reverse_catmull_clark`: ``F_{j+1} = P̃_j C_j + D_j`` at every
    level (docs/design.md §1, §7).

    Parameters
    ----------
    mesh : Mesh
        Fine all-quad mesh with ``levels`` levels of Catmull–Clark subdivision connectivity.
    levels : int >= 1 or "max"
        Levels to remove; ``"max"`` goes down until :func:`~mr.reverse.unsubdivide` fails or
        the coarse mesh is not all quads (a mesh with non-quad faces cannot be unsubdivided).
    method : {"exact", "least-squares", "smooth"}
        Reverse method per level (see :func:`~mr.reverse.reverse_catmull_clark`).
    details : {"local", "global"}
        Detail storage: local frames of the subdivided coarse surface (the default; they
        follow edits, docs/design.md §5) or global vectors.
    lam, boundary, prefer :
        Passed to the reverse / unsubdivide.

    Returns
    -------
    Multires

    Raises
    ------
    TopologyError
        If an integer ``levels`` cannot be removed (naming the level and the failing face).

    Examples
    --------
    >>> import mr
    >>> mres = decompose(mr.catmull_clark(mr.shapes.cube(), 2), "max")
    >>> mres.levels, mres.coarse.n_vertices, mres.details[0].frame
    (2, 8, 'local')
    """
    check_choice(method, "method", REVERSE_METHODS)
    check_choice(details, "details", DETAIL_FRAMES)
    want = None  # "max"
    if not (isinstance(levels, str) and levels == "max"):
        try:
            want = check_int(levels, "levels", 1)
        except ParameterError:
            raise ParameterError(f"levels must be a positive integer or 'max', got {levels!r}") from None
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
