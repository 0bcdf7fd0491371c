"""Multiresolution filter banks (Sadeghi & Samavati, Figure 1, §3–5).

* :mod:`mr.filters.curve` — curve banks (chaikin, cubic B-spline, their smooth and Laplacian
  versions, several levels, scan sections); ``omega`` there is the *curve* ω of Eq. 14.
* :mod:`mr.filters.surface` — one Catmull–Clark level of a surface; ``omega`` there is the
  *mesh* ω of Eq. 17.

Everything is re-exported here, so ``mr.filters.X`` works for every public name of both.
"""

from .curve import (
    Filters,
    chaikin,
    cubic_bspline,
    decompose_levels,
    detail_energy,
    filters_factory,
    laplacian_filters,
    optimal_detail_omega,
    rect_bandwidth,
    reconstruct_levels,
    scan_section,
    smooth_filters,
    trial_filters,
)
from .surface import SurfaceFilters, surface_filters

__all__ = [
    "Filters",
    "chaikin",
    "cubic_bspline",
    "trial_filters",
    "smooth_filters",
    "laplacian_filters",
    "detail_energy",
    "optimal_detail_omega",
    "filters_factory",
    "decompose_levels",
    "reconstruct_levels",
    "rect_bandwidth",
    "scan_section",
    "SurfaceFilters",
    "surface_filters",
]
