"""mr: multiresolution editing of curves and surfaces with local fairing and local inverse.

Implements Sadeghi & Samavati, "Local Fairing with Local Inverse" (Graphics Interface 2013).
"""

from .errors import ConditioningWarning, FormatWarning, MeshError, MeshFileError, ParameterError, TopologyError
from .mesh import Mesh
from .subdivision import CatmullClark, catmull_clark, catmull_clark_matrix
from .io import read_mesh, write_mesh
from .coloring import check_coloring, vertex_coloring
from .geometry import detail_frames, umbrella_energy
from .reverse import Details, Unsubdivision, exact_reverse_matrix, reverse_catmull_clark, unsubdivide
from .multires import Multires, decompose
from .editor import Editor
from .viewer import Viewer, view
from .fairing import AdaptiveFairing, LocalFairing, adaptive_fairing, fair
from . import analysis, conditioning, creases, curves, datasets, figures, filters, geometry, remesh, render, shapes
from .remesh import SemiRegular, semi_regular

__all__ = [
    "Mesh",
    "CatmullClark",
    "catmull_clark",
    "catmull_clark_matrix",
    "read_mesh",
    "unsubdivide",
    "exact_reverse_matrix",
    "detail_frames",
    "reverse_catmull_clark",
    "Unsubdivision",
    "Details",
    "decompose",
    "Multires",
    "Editor",
    "view",
    "Viewer",
    "vertex_coloring",
    "check_coloring",
    "LocalFairing",
    "AdaptiveFairing",
    "adaptive_fairing",
    "fair",
    "umbrella_energy",
    "write_mesh",
    "curves",
    "creases",
    "conditioning",
    "geometry",
    "render",
    "analysis",
    "datasets",
    "shapes",
    "filters",
    "figures",
    "remesh",
    "semi_regular",
    "SemiRegular",
    "MeshError", "MeshFileError", "ParameterError", "TopologyError", "ConditioningWarning", "FormatWarning"]
__version__ = "0.1.0"
