"""facelsys: labelled face-replacement systems that grow closed, oriented 2-manifold meshes.

The public API for scripts and notebooks; the command line (`facelsys.cli`) calls only this.
"""

from facelsys.errors import (
    FacelsysError,
    MeshFormatError,
    MeshStructureError,
    MeshValidityError,
    TopologyError,
)
from facelsys.io import load_mesh, save_mesh
from facelsys.runtime.interpreter import family, generate
from facelsys.runtime.labels import LabelTable
from facelsys.runtime.mesh import PolyMesh
from facelsys.runtime.seeds import SEEDS, make_seed
from facelsys.runtime.validate import ValidationReport, require_valid, validate

__version__ = "0.1.0"

__all__ = [
    "SEEDS",
    "FacelsysError",
    "LabelTable",
    "MeshFormatError",
    "MeshStructureError",
    "MeshValidityError",
    "PolyMesh",
    "TopologyError",
    "ValidationReport",
    "family",
    "generate",
    "load_mesh",
    "make_seed",
    "require_valid",
    "save_mesh",
    "validate",
]
