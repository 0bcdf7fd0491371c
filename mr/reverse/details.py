"""Details of a reverse subdivision: ``D = F − P̃ C`` per fine vertex (docs/design.md §5).

Kept in local frames of the subdivided coarse surface (``"local"``, the default everywhere:
they follow an edit of the coarse mesh) or as global vectors (``"global"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core.validation import as_points, check_choice, largest_magnitude
from ..errors import ParameterError
from ..geometry import global_vectors
from ..mesh import Mesh

__all__ = ["Details", "DETAIL_FRAMES"]

#: Choices of detail storage.
DETAIL_FRAMES = ("global", "local")


@dataclass(frozen=True, eq=False)
class Details:
    """Residual of a reverse subdivision, ``D = F − P̃ C``, per fine vertex (fine order).

    Parameters
    ----------
    vectors : (n_fine, 3) array_like of float
        Global ``(x, y, z)`` offsets if ``frame == "global"``; else coordinates
        ``(tangent, bitangent, normal)`` in the frames of :func:`~mr.geometry.detail_frames`
        computed on the subdivided coarse mesh ``P̃ C`` (docs/design.md §5). Stored read-only.
    frame : {"local", "global"}

    Examples
    --------
    >>> import numpy as np
    >>> d = Details(np.zeros((4, 3)), "global")
    >>> d.norm(), d.frame
    (0.0, 'global')
    """

    vectors: np.ndarray
    frame: str = "local"

    def __post_init__(self):
        check_choice(self.frame, "frame", DETAIL_FRAMES)
        given = self.vectors
        # a read-only float64 array is kept as it is (the reverse hands over its own); any other
        # input is copied, so that the caller's array is never frozen or shared
        keep = (isinstance(given, np.ndarray) and given.dtype == np.float64 and not given.flags.writeable
                and given.flags.c_contiguous)
        vec, _ = as_points(given, what="details", row="fine vertex", copy=not keep, error=ParameterError)
        if np.ndim(given) != 2 or vec.shape[1] != 3:
            raise ParameterError(f"details must have shape (n_fine, 3), got {np.shape(given)}")
        vec.setflags(write=False)
        object.__setattr__(self, "vectors", vec)

    def to_global(self, fine: Mesh, base) -> np.ndarray:
        """(n_fine, 3) global offsets, frames (if local) recomputed on ``base`` = ``P̃ C``.

        Parameters
        ----------
        fine : Mesh
            Fine topology (the fine mesh; only its faces are used).
        base : (n_fine, 3) float
            The subdivided coarse positions ``P̃ C`` in fine order.

        Returns
        -------
        (n_fine, 3) float64
            A fresh array.

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> Details(np.ones((26, 3)), "global").to_global(fine, fine.vertices)[0].tolist()
        [1.0, 1.0, 1.0]
        """
        if self.frame == "global":
            return np.array(self.vectors)
        return global_vectors(fine, self.vectors, base)

    def add_to(self, fine: Mesh, base) -> np.ndarray:
        """(n_fine, 3) ``base + to_global(fine, base)``: the fine positions, as a fresh array
        (one pass over the level less than adding the offsets).

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> d = Details(np.ones((26, 3)), "global")
        >>> bool(np.array_equal(d.add_to(fine, fine.vertices), fine.vertices + d.to_global(fine, fine.vertices)))
        True
        """
        if self.frame == "global":
            B, _ = as_points(base, self.vectors.shape[0], "base", row="fine vertex", error=ParameterError)
            if B.shape != self.vectors.shape:  # (one coordinate would broadcast over three)
                raise ParameterError(f"base must have shape {self.vectors.shape}, like the details, got {np.shape(base)}")
            return np.add(B, self.vectors)
        return global_vectors(fine, self.vectors, base, add_positions=True)

    def norm(self) -> float:
        """Frobenius norm ``‖D‖`` (frame independent: the frames are orthonormal).

        Examples
        --------
        >>> Details(np.full((1, 3), 2.0)).norm() == float(np.sqrt(12))
        True
        """
        # scaled by the largest entry where the squares would overflow or underflow
        big = largest_magnitude(self.vectors)
        if big == 0.0 or 1e-150 < big < 1e150:
            return float(np.linalg.norm(self.vectors))
        return float(big * np.linalg.norm(self.vectors / big))
