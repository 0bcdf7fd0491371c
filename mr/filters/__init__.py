"""Multiresolution filter banks (Sadeghi & Samavati, Figure 1, §3–5).

* :mod:`mr.filters.curve` — curve banks (chaikin, cubic B-spline, their smooth and Laplacian
  versions, several levels, scan sections); ``omega`` there is the *curve* ω of Eq. 14.
* :mod:`mr.filters.surface` — one Catmull–Clark level of a surface; ``omega`` there is the
  *mesh* ω of Eq. 17.

Every public name of both is re-exported here, so ``mr.filters.X`` keeps working.
"""

from . import curve, surface
from .curve import *  # noqa: F401,F403  (the names of curve.__all__)
from .surface import *  # noqa: F401,F403  (the names of surface.__all__)

__all__ = [*curve.__all__, *surface.__all__]
