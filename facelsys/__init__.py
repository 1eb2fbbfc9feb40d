"""facelsys: labelled face-replacement systems that grow closed, oriented 2-manifold meshes.

The public API for scripts and notebooks. Names are loaded on first use (PEP 562), so
`import facelsys` and the command line's start (`facelsys --version`, a Ctrl-C during start-up)
cost no numpy, lark or mesh-library imports until something needs them.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from facelsys.base.lazy import lazy_attributes

__version__ = "0.1.0"

# public name -> the module that defines it
_EXPORTS = {
    "FacelsysError": "facelsys.base.errors",
    "MeshFormatError": "facelsys.base.errors",
    "MeshStructureError": "facelsys.base.errors",
    "MeshValidityError": "facelsys.core.validate",
    "TopologyError": "facelsys.base.errors",
    "BudgetError": "facelsys.base.errors",
    "CompileError": "facelsys.compiler.diagnostics",
    "ExpressionError": "facelsys.runtime.evaluate",
    "ProgramRunError": "facelsys.runtime.interpreter",
    "DEFAULT_MAX_FACES": "facelsys.base.limits",
    "load_mesh": "facelsys.io",
    "save_mesh": "facelsys.io",
    "family": "facelsys.driver",
    "generate": "facelsys.driver",
    "prepare": "facelsys.driver",
    "Run": "facelsys.driver",
    "LabelTable": "facelsys.core.labels",
    "PolyMesh": "facelsys.core.mesh",
    "SEEDS": "facelsys.core.seeds",
    "make_seed": "facelsys.core.seeds",
    "ValidationReport": "facelsys.core.validate",
    "require_valid": "facelsys.core.validate",
    "validate": "facelsys.core.validate",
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
    "Run",
    "TopologyError",
    "ValidationReport",
    "family",
    "generate",
    "load_mesh",
    "make_seed",
    "prepare",
    "require_valid",
    "save_mesh",
    "validate",
]

if TYPE_CHECKING:
    from facelsys.base.errors import (
        BudgetError,
        FacelsysError,
        MeshFormatError,
        MeshStructureError,
        TopologyError,
    )
    from facelsys.base.limits import DEFAULT_MAX_FACES
    from facelsys.compiler.diagnostics import CompileError
    from facelsys.core.labels import LabelTable
    from facelsys.core.mesh import PolyMesh
    from facelsys.core.seeds import SEEDS, make_seed
    from facelsys.core.validate import (
        MeshValidityError,
        ValidationReport,
        require_valid,
        validate,
    )
    from facelsys.driver import Run, family, generate, prepare
    from facelsys.io import load_mesh, save_mesh
    from facelsys.runtime.evaluate import ExpressionError
    from facelsys.runtime.interpreter import ProgramRunError


__getattr__ = lazy_attributes(__name__, _EXPORTS, globals())


def __dir__() -> list[str]:
    return sorted({*__all__, "__version__"})


def _show_meshes_in_ipython() -> None:
    """Inside a running IPython (a notebook's kernel) a PolyMesh shows itself in the viewer
    (facelsys/notebook/display.py); elsewhere this imports nothing."""
    if "IPython" in sys.modules:
        from facelsys.notebook.display import register_display  # lazy: start-up (IPython only)

        register_display()


_show_meshes_in_ipython()
