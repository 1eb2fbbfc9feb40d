"""facelsys: labelled face-replacement systems that grow closed, oriented 2-manifold meshes.

The public API for scripts and notebooks. Names are loaded on first use (PEP 562), so
`import facelsys` and the command line's start (`facelsys --version`, a Ctrl-C during start-up)
cost no numpy, lark or mesh-library imports until something needs them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# public name -> the module that defines it
_EXPORTS = {
    "FacelsysError": "facelsys.errors",
    "MeshFormatError": "facelsys.errors",
    "MeshStructureError": "facelsys.errors",
    "MeshValidityError": "facelsys.errors",
    "TopologyError": "facelsys.errors",
    "BudgetError": "facelsys.runtime.interpreter",
    "CompileError": "facelsys.compiler.diagnostics",
    "ExpressionError": "facelsys.runtime.evaluate",
    "ProgramRunError": "facelsys.runtime.interpreter",
    "DEFAULT_MAX_FACES": "facelsys.limits",
    "load_mesh": "facelsys.io",
    "save_mesh": "facelsys.io",
    "family": "facelsys.runtime.interpreter",
    "generate": "facelsys.runtime.interpreter",
    "LabelTable": "facelsys.runtime.labels",
    "PolyMesh": "facelsys.runtime.mesh",
    "SEEDS": "facelsys.runtime.seeds",
    "make_seed": "facelsys.runtime.seeds",
    "ValidationReport": "facelsys.runtime.validate",
    "require_valid": "facelsys.runtime.validate",
    "validate": "facelsys.runtime.validate",
}

__all__ = [
    "DEFAULT_MAX_FACES",
    "SEEDS",
    "BudgetError",
    "CompileError",
    "ExpressionError",
    "FacelsysError",
    "LabelTable",
    "MeshFormatError",
    "MeshStructureError",
    "MeshValidityError",
    "PolyMesh",
    "ProgramRunError",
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

if TYPE_CHECKING:
    from facelsys.compiler.diagnostics import CompileError
    from facelsys.errors import (
        FacelsysError,
        MeshFormatError,
        MeshStructureError,
        MeshValidityError,
        TopologyError,
    )
    from facelsys.io import load_mesh, save_mesh
    from facelsys.limits import DEFAULT_MAX_FACES
    from facelsys.runtime.evaluate import ExpressionError
    from facelsys.runtime.interpreter import BudgetError, ProgramRunError, family, generate
    from facelsys.runtime.labels import LabelTable
    from facelsys.runtime.mesh import PolyMesh
    from facelsys.runtime.seeds import SEEDS, make_seed
    from facelsys.runtime.validate import ValidationReport, require_valid, validate


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'facelsys' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*__all__, "__version__"})
