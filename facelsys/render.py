"""Pictures: offscreen renders of labelled meshes, and contact sheets of a family.

pyvista (VTK) renders polygons directly with label colours per face, lighting and edges, with
no GPU and no display (software OpenGL): 100k faces in well under a second here. The VTK cell
array is built from the CSR arrays in one numpy pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from facelsys.base.atomic import atomic_write
from facelsys.core.labels import face_colors, first_argument
from facelsys.core.mesh import PolyMesh

VIEWS = {
    "iso": ((1.0, -1.4, 0.9), (0.0, 0.0, 1.0)),
    "front": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "back": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "side": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "top": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "bottom": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
}
EDGE_LIMIT = 200_000  # above this many faces edges would only darken the picture
BACKGROUND = "white"


# Sheet panels zoom out to this share of the fitted size, leaving room for their captions.
CAPTION_ZOOM = 0.78


def _pyvista():
    import pyvista  # lazy: start-up (pyvista and VTK take about a second to import)
    import vtk  # lazy: start-up

    vtk.vtkLogger.SetStderrVerbosity(vtk.vtkLogger.VERBOSITY_OFF)  # no X server chatter
    pyvista.OFF_SCREEN = True
    return pyvista


def polydata(mesh: PolyMesh):
    """The mesh as a pyvista PolyData with an `rgb` colour per face (its label's, or the
    shade of its label's palette or ramp its first argument picks)."""
    pv = _pyvista()
    degree = mesh.face_degree
    cells = np.empty(mesh.n_faces + mesh.n_corners, dtype=np.int64)
    heads = mesh.face_offsets[:-1] + np.arange(mesh.n_faces)
    cells[heads] = degree
    mask = np.ones(len(cells), dtype=bool)
    mask[heads] = False
    cells[mask] = mesh.corner_vertex
    data = pv.PolyData(np.asarray(mesh.vertices), cells)
    first = first_argument(mesh.face_attrs, mesh.n_faces)
    data.cell_data["rgb"] = face_colors(mesh.labels, mesh.face_label, first)
    return data


def _add(plotter, mesh: PolyMesh, view: str, edges: bool | None, lighting: bool = True) -> None:
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; views: {', '.join(VIEWS)}")
    show_edges = mesh.n_faces <= EDGE_LIMIT if edges is None else edges
    plotter.add_mesh(
        polydata(mesh),
        scalars="rgb",
        rgb=True,
        show_edges=show_edges,
        edge_color="#303030",
        line_width=0.5,
        lighting=lighting,
        smooth_shading=False,
    )
    direction, up = VIEWS[view]
    centre = mesh.bounds.mean(axis=0)
    extent = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0])) or 1.0
    position = centre + np.asarray(direction) / np.linalg.norm(direction) * extent * 1.6
    plotter.camera_position = [tuple(position), tuple(centre), up]
    plotter.reset_camera()


def _save(plotter, path: Path) -> None:
    path = Path(path)
    with atomic_write(path, "wb") as handle:
        image = plotter.screenshot(return_img=True)
        from PIL import Image  # lazy: start-up

        Image.fromarray(image).save(handle, format="PNG")
    plotter.close()


def render(
    mesh: PolyMesh,
    path: str | Path,
    size: tuple[int, int] = (1024, 768),
    view: str = "iso",
    edges: bool | None = None,
    lighting: bool = True,
) -> None:
    """Write a PNG of `mesh` seen from `view`, faces in their label colours (exactly those
    colours with `lighting` off)."""
    pv = _pyvista()
    plotter = pv.Plotter(off_screen=True, window_size=list(size))
    plotter.set_background(BACKGROUND)
    _add(plotter, mesh, view, edges, lighting)
    _save(plotter, Path(path))


def contact_sheet(
    meshes: Sequence[tuple[str, PolyMesh]],
    path: str | Path,
    panel: tuple[int, int] = (480, 400),
    view: str = "iso",
) -> None:
    """One PNG with a panel per (caption, mesh), captions written under each picture."""
    pv = _pyvista()
    count = len(meshes)
    columns = min(count, 4)
    rows = math.ceil(count / columns)
    plotter = pv.Plotter(
        off_screen=True, shape=(rows, columns), window_size=[panel[0] * columns, panel[1] * rows]
    )
    plotter.set_background(BACKGROUND)
    for k, (caption, mesh) in enumerate(meshes):
        plotter.subplot(k // columns, k % columns)
        _add(plotter, mesh, view, None)
        plotter.camera.zoom(CAPTION_ZOOM)  # a margin, so the caption never covers the model
        plotter.add_text(caption, position="lower_edge", font_size=10, color="black")
    _save(plotter, Path(path))
