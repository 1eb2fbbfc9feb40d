"""Face-local operators: the registry and the operator families, one family a module.

Importing this package registers every operator in `OPERATORS`; `register_operator` adds one
more (checked), `unregister_operator` takes it away again.
"""

from facelsys.ops import extrusions, identity, polyhedral, stellations
from facelsys.ops.patch import rewrite
from facelsys.ops.recipe import Recipe, RewriteResult
from facelsys.ops.registry import (
    OPERATORS,
    Application,
    OperatorError,
    OperatorSpec,
    ParamSpec,
    RoleSpec,
    SafeRange,
    apply_operator,
    apply_operators,
    get_operator,
    register_operator,
    unregister_operator,
)

__all__ = [
    "OPERATORS",
    "Application",
    "OperatorError",
    "OperatorSpec",
    "ParamSpec",
    "Recipe",
    "RewriteResult",
    "RoleSpec",
    "SafeRange",
    "apply_operator",
    "apply_operators",
    "extrusions",
    "get_operator",
    "identity",
    "polyhedral",
    "register_operator",
    "rewrite",
    "stellations",
    "unregister_operator",
]
