"""Face-local operators: the registry and the extrusion family, one family a module.

Importing this package registers every operator in `OPERATORS`.
"""

from facelsys.ops import extrusions, identity, polyhedral, stellations
from facelsys.ops.patch import rewrite
from facelsys.ops.recipe import Recipe, RewriteResult
from facelsys.ops.registry import (
    OPERATORS,
    Application,
    OperatorError,
    OperatorSpec,
    apply_operator,
    apply_operators,
    get_operator,
)

__all__ = [
    "OPERATORS",
    "Application",
    "OperatorError",
    "OperatorSpec",
    "Recipe",
    "RewriteResult",
    "apply_operator",
    "apply_operators",
    "extrusions",
    "get_operator",
    "identity",
    "polyhedral",
    "rewrite",
    "stellations",
]
