"""Exception types shared by every part of facelsys.

Errors are types, not strings assembled at the raise site, so the command line can map them to
exit codes (2 for bad input, 1 for an invalid result) and tests can ask for exactly one kind.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from facelsys.runtime.validate import ValidationReport


class FacelsysError(Exception):
    """Base of every error facelsys raises on purpose."""


class MeshStructureError(FacelsysError, ValueError):
    """Arrays that cannot form a polygon mesh: wrong shape, dtype or an index out of range."""


class TopologyError(FacelsysError):
    """A derived structure was asked of a mesh whose topology cannot provide it."""


class MeshValidityError(FacelsysError):
    """A mesh is not a closed, oriented, connected 2-manifold; carries the full report."""

    def __init__(self, message: str, report: ValidationReport) -> None:
        super().__init__(message)
        self.report = report


class MeshFormatError(FacelsysError):
    """A mesh file could not be read or written: unknown format, malformed content."""
