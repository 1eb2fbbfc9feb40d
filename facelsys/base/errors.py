"""Exception types shared by every part of facelsys.

Errors are types, not strings assembled at the raise site, so the command line can map them to
exit codes (2 for bad input, 1 for an invalid result) and tests can ask for exactly one kind.
"""

from __future__ import annotations


class FacelsysError(Exception):
    """Base of every error facelsys raises on purpose."""


class MeshStructureError(FacelsysError, ValueError):
    """Arrays that cannot form a polygon mesh: wrong shape, dtype or an index out of range."""


class TopologyError(FacelsysError):
    """A derived structure was asked of a mesh whose topology cannot provide it."""


class MeshFormatError(FacelsysError):
    """A mesh file could not be read or written: unknown format, malformed content."""


class BudgetError(FacelsysError, ValueError):
    """A run the prediction says would exceed its face budget; refused before it starts."""
