"""Notebooks: a PolyMesh shows itself in the browser viewer inline (`display`: registered with
IPython by class name when `facelsys` is imported inside one), `show(mesh, ...)` with other
bounds, and `live(path)`, a rule file as a live widget with param and generation sliders.

Names load on first use (PEP 562): anywidget and the driver are imported by `live` alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from facelsys.base.lazy import lazy_attributes

# public name -> the module that defines it
_EXPORTS = {
    "INLINE_FACES": "facelsys.notebook.display",
    "MeshView": "facelsys.notebook.display",
    "show": "facelsys.notebook.display",
    "LIVE_FACES": "facelsys.notebook.widget",
    "Live": "facelsys.notebook.widget",
    "live": "facelsys.notebook.widget",
}
__all__ = ["INLINE_FACES", "LIVE_FACES", "Live", "MeshView", "live", "show"]

if TYPE_CHECKING:
    from facelsys.notebook.display import INLINE_FACES, MeshView, show
    from facelsys.notebook.widget import LIVE_FACES, Live, live


__getattr__ = lazy_attributes(__name__, _EXPORTS, globals())


def __dir__() -> list[str]:
    return sorted(__all__)
