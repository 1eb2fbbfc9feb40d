"""A PolyMesh shown in a notebook: the browser viewer's self-contained page (facelsys/viewer)
in a sandboxed `<iframe srcdoc=...>`, so it draws offline, in the saved notebook too, and its
ids and script cannot clash with the notebook's or another mesh's.

The core layer knows nothing of notebooks: `register_display` tells the running IPython to
format the class `facelsys.core.mesh.PolyMesh` *by name* (`for_type_by_name`), and
`facelsys/__init__.py` calls it when it is imported inside IPython. Nothing of the viewer
(numpy, the page) is imported until a mesh is shown, and outside IPython nothing at all.

The page embeds the mesh, which stays in the notebook file: above `INLINE_FACES` faces the
output says so and how to show it anyway, instead of writing tens of megabytes into the
notebook and freezing the browser.
"""

from __future__ import annotations

import html
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from facelsys.core.mesh import PolyMesh

INLINE_FACES = 100_000  # a bigger mesh is not embedded unless asked (show(mesh, max_faces=...))
HEIGHT = 440  # pixels of the inline viewer; the frame can be dragged taller
LISTED_LABELS = 8  # the text form names at most this many labels


def mesh_text(mesh: PolyMesh) -> str:
    """One line for text/plain: faces, vertices and the faces of each label."""
    counts = mesh.label_counts()
    listed = [f"{name} {count:,}" for name, count in list(counts.items())[:LISTED_LABELS]]
    if len(counts) > LISTED_LABELS:
        listed.append(f"and {len(counts) - LISTED_LABELS} more")
    labels = f"; labels {', '.join(listed)}" if listed else ""
    return f"PolyMesh: {mesh.n_faces:,} faces, {mesh.n_vertices:,} vertices{labels}"


def embedded_bytes(mesh: PolyMesh) -> int:
    """About how many bytes the inline page of `mesh` adds to a notebook (its payload in
    base64), from the counts alone: nothing is built to refuse a mesh."""
    triangles = mesh.n_corners - 2 * mesh.n_faces
    payload = 12 * mesh.n_vertices + 17 * triangles + 8 * mesh.n_faces
    return payload * 4 // 3


def _megabytes(count: int) -> str:
    return f"{count / 1e6:.1f} MB" if count >= 1e5 else f"{count / 1e3:.0f} kB"


@dataclass(frozen=True)
class MeshView:
    """A mesh as a notebook shows it: `max_faces` bounds what is embedded (None: no bound),
    `height` is the viewer's in pixels. `facelsys.notebook.show(mesh, ...)` makes one."""

    mesh: PolyMesh
    max_faces: int | None = INLINE_FACES
    height: int = HEIGHT
    title: str = "PolyMesh"

    def _repr_mimebundle_(self, include: Any = None, exclude: Any = None) -> dict[str, str]:
        return {"text/plain": mesh_text(self.mesh), "text/html": self.html()}

    def html(self) -> str:
        """The viewer page in a sandboxed frame, or, over `max_faces`, why not and how."""
        mesh = self.mesh
        if self.max_faces is not None and mesh.n_faces > self.max_faces:
            return _refusal(mesh, self.max_faces)
        from facelsys.render import EDGE_LIMIT  # lazy: numpy and the viewer, only when shown
        from facelsys.viewer import mesh_payload, page  # lazy: as above

        summary = mesh_text(mesh).removeprefix("PolyMesh: ")
        config = {"mode": "static", "edges": mesh.n_faces <= EDGE_LIMIT}
        text = page(self.title, config, mesh_payload(mesh))
        return (
            f'<div class="facelsys-mesh" style="resize:vertical;overflow:hidden;'
            f'height:{int(self.height)}px;min-height:120px;border:1px solid #d0d0d0">'
            f'<iframe srcdoc="{html.escape(text, quote=True)}" sandbox="allow-scripts" '
            f'title="{html.escape(summary, quote=True)}" '
            'style="width:100%;height:100%;border:0;display:block"></iframe></div>'
        )


def _refusal(mesh: PolyMesh, max_faces: int) -> str:
    size = _megabytes(embedded_bytes(mesh))
    return (
        '<div class="facelsys-mesh-refused" style="padding:6px 10px;border:1px solid #e0a090;'
        'background:#fff4f2;border-radius:4px">'
        f"<b>{html.escape(mesh_text(mesh))}</b><br>"
        f"Not drawn inline: over {max_faces:,} faces, the embedded page would add about {size} "
        "to the notebook. Draw it anyway with "
        f"<code>facelsys.notebook.show(mesh, max_faces={mesh.n_faces})</code>, or write a page "
        'with <code>facelsys.viewer.write_view(mesh, "mesh.html", "title")</code> '
        "(<code>facelsys view</code> on the command line).</div>"
    )


def show(
    mesh: PolyMesh, max_faces: int | None = INLINE_FACES, height: int = HEIGHT, title: str = ""
) -> MeshView:
    """`mesh` for a notebook cell's output, with its own face bound, height and title (a
    PolyMesh shows itself with the defaults)."""
    return MeshView(mesh, max_faces, height, title or "PolyMesh")


def mesh_bundle(mesh: PolyMesh) -> dict[str, str]:
    """IPython's mime bundle of a PolyMesh: text/plain and the inline viewer."""
    return MeshView(mesh)._repr_mimebundle_()


def register_display() -> bool:
    """Have the running IPython show every PolyMesh with `mesh_bundle`; False (and nothing
    done, nothing imported) outside IPython."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is None:
        return False
    formatter = shell.display_formatter.mimebundle_formatter
    formatter.for_type_by_name("facelsys.core.mesh", "PolyMesh", mesh_bundle)
    return True
