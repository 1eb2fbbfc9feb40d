"""Blender side of `bench_extrude.py`: extrude every face of a quad mesh in Blender, print JSON.

Runs inside the Blender venv (`benchmarks/.blender-venv`, `pip install bpy`: Blender as a
Python module, with its own numpy < 2), never in the project's environment:

    benchmarks/.blender-venv/bin/python benchmarks/blender_extrude.py DIR [--repeat N]

DIR holds `vertices.npy` (V, 3) float64 and `quads.npy` (F, 4) int, written by
`bench_extrude.py`. Every method is run once as a warm-up and then `--repeat` times; the
medians (and all runs) go to stdout as one JSON object on the last line. Blender evaluates
lazily, so every geometry-nodes timing ends by reading the evaluated mesh.

- `bmesh`: `bmesh.ops.extrude_discrete_faces(bm, faces=bm.faces[:])` on a fresh BMesh made
  from the mesh (the `from_mesh` copy is timed separately, not in the op's time); the caps stay
  in the parent's plane (the op does not move them).
- `gn_in_blender`: an object with a Geometry Nodes modifier, Group Input -> Extrude Mesh
  (Faces, Individual, offset = normal x 1) -> Group Output; the object's mesh is tagged as
  changed, then the time of `evaluated_depsgraph_get()` plus reading the evaluated mesh's
  vertex/face counts (the mesh lives in Blender before and after).
- `gn_numpy`: the same modifier, from numpy arrays to numpy arrays: a new mesh from the arrays
  with `foreach_set` (positions, corner vertices, face starts, then
  `update(calc_edges=True)`), evaluated, then positions, face starts and corner vertices read
  back with `foreach_get` into numpy arrays; sub-steps timed too. Positions and corner
  vertices go through the attribute API (`attributes["position"]`, `[".corner_vert"]`).
- `gn_numpy_classic`: the same through `vertices.co`, `loops.vertex_index` and
  `polygons.loop_total`, the element-wise RNA path most scripts use (measured here about 1 s
  slower at 1M faces, nearly all of it in `loops.foreach_get("vertex_index")`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from blender_timing import median_runs

# isort: off
import bpy  # first: importing bpy is what makes `bmesh` importable
import bmesh

# isort: on


def _load(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.load(folder / "vertices.npy")
    quads = np.load(folder / "quads.npy")
    return vertices, quads


def _clear_scene() -> None:
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for mesh in list(bpy.data.meshes):
        bpy.data.meshes.remove(mesh)


def mesh_from_arrays(
    name: str, vertices: np.ndarray, quads: np.ndarray, classic: bool = False
) -> bpy.types.Mesh:
    """A Blender mesh from (V, 3) positions and (F, 4) quads, through `foreach_set` only.

    By default the arrays go in through the attribute API (`position`, `.corner_vert`: one
    memcpy each); `classic` uses `vertices.co`, `loops.vertex_index` and `loop_total`, the
    older element-wise RNA path (several times slower). Edges are derived by Blender."""
    n_faces, k = quads.shape
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    positions = vertices.astype(np.float32).reshape(-1)
    corners = quads.astype(np.int32).reshape(-1)
    if classic:
        mesh.vertices.foreach_set("co", positions)
    else:
        mesh.attributes["position"].data.foreach_set("vector", positions)
    mesh.loops.add(n_faces * k)
    if classic:
        mesh.loops.foreach_set("vertex_index", corners)
    else:
        mesh.attributes[".corner_vert"].data.foreach_set("value", corners)
    mesh.polygons.add(n_faces)
    mesh.polygons.foreach_set("loop_start", np.arange(0, n_faces * k, k, dtype=np.int32))
    if classic:
        mesh.polygons.foreach_set("loop_total", np.full(n_faces, k, dtype=np.int32))
    mesh.update(calc_edges=True)
    return mesh


def mesh_to_arrays(
    mesh: bpy.types.Mesh, classic: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V, 3) float32 positions, (F,) face starts, (C,) corner vertices via `foreach_get`
    (attribute API by default, `classic`: `vertices.co` and `loops.vertex_index`)."""
    positions = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    starts = np.empty(len(mesh.polygons), dtype=np.int32)
    if classic:
        mesh.vertices.foreach_get("co", positions)
        mesh.loops.foreach_get("vertex_index", corners)
    else:
        mesh.attributes["position"].data.foreach_get("vector", positions)
        mesh.attributes[".corner_vert"].data.foreach_get("value", corners)
    mesh.polygons.foreach_get("loop_start", starts)
    return positions.reshape(-1, 3), starts, corners


def extrude_node_group() -> bpy.types.NodeTree:
    """Group Input -> Extrude Mesh (mode Faces, Individual) -> Group Output."""
    group = bpy.data.node_groups.new("extrude_individual", "GeometryNodeTree")
    group.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes = group.nodes
    g_in = nodes.new("NodeGroupInput")
    g_out = nodes.new("NodeGroupOutput")
    extrude = nodes.new("GeometryNodeExtrudeMesh")
    extrude.mode = "FACES"
    extrude.inputs["Individual"].default_value = True
    extrude.inputs["Offset Scale"].default_value = 1.0
    group.links.new(g_in.outputs[0], extrude.inputs["Mesh"])
    group.links.new(extrude.outputs["Mesh"], g_out.inputs[0])
    return group


def object_with_modifier(mesh: bpy.types.Mesh, group: bpy.types.NodeTree) -> bpy.types.Object:
    obj = bpy.data.objects.new(mesh.name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    modifier = obj.modifiers.new("extrude", "NODES")
    modifier.node_group = group
    return obj


def bench_bmesh(mesh: bpy.types.Mesh, repeat: int) -> dict:
    """The op's time: `bm.faces[:]` plus `extrude_discrete_faces`; `from_mesh` beside it."""

    def run():
        bm = bmesh.new()
        t0 = time.perf_counter()
        bm.from_mesh(mesh)
        t1 = time.perf_counter()
        faces = bm.faces[:]
        bmesh.ops.extrude_discrete_faces(bm, faces=faces)
        t2 = time.perf_counter()
        counts = (len(bm.verts), len(bm.faces))
        del faces
        bm.free()
        return counts, t2 - t1, {"from_mesh (not in the time)": t1 - t0}

    return median_runs(run, repeat)


def _evaluated_counts(obj: bpy.types.Object) -> tuple[tuple[int, int], bpy.types.Mesh]:
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph).data
    return (len(evaluated.vertices), len(evaluated.polygons)), evaluated


def bench_gn_in_blender(mesh: bpy.types.Mesh, group: bpy.types.NodeTree, repeat: int) -> dict:
    obj = object_with_modifier(mesh, group)

    def run():
        mesh.update_tag()  # the input changed: the modifier must run again
        t0 = time.perf_counter()
        counts, _ = _evaluated_counts(obj)
        return counts, time.perf_counter() - t0, {}

    try:
        return median_runs(run, repeat)
    finally:
        bpy.data.objects.remove(obj, do_unlink=True)


def bench_gn_numpy(
    vertices: np.ndarray,
    quads: np.ndarray,
    group: bpy.types.NodeTree,
    repeat: int,
    classic: bool = False,
) -> dict:
    def run():
        t0 = time.perf_counter()
        mesh = mesh_from_arrays("numpy_in", vertices, quads, classic)
        obj = object_with_modifier(mesh, group)
        t1 = time.perf_counter()
        _, evaluated = _evaluated_counts(obj)
        t2 = time.perf_counter()
        positions, starts, corners = mesh_to_arrays(evaluated, classic)
        t3 = time.perf_counter()
        counts = (len(positions), len(starts))
        del positions, starts, corners
        bpy.data.objects.remove(obj, do_unlink=True)
        bpy.data.meshes.remove(mesh)
        return (
            counts,
            t3 - t0,
            {
                "numpy -> mesh (foreach_set, calc_edges)": t1 - t0,
                "evaluate": t2 - t1,
                "mesh -> numpy (foreach_get)": t3 - t2,
            },
        )

    return median_runs(run, repeat)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--skip-bmesh", action="store_true")
    args = parser.parse_args()

    vertices, quads = _load(args.folder)
    _clear_scene()
    out: dict = {
        "blender": bpy.app.version_string,
        "numpy": np.__version__,
        "threads": bpy.context.scene.render.threads,
        "cpus": os.cpu_count(),
        "in_vertices": len(vertices),
        "in_faces": len(quads),
        "load_start": list(os.getloadavg()),
    }
    group = extrude_node_group()
    mesh = mesh_from_arrays("input", vertices, quads)
    out["in_edges"] = len(mesh.edges)
    out["gn_numpy"] = bench_gn_numpy(vertices, quads, group, args.repeat)
    out["gn_numpy_classic"] = bench_gn_numpy(vertices, quads, group, args.repeat, classic=True)
    out["gn_in_blender"] = bench_gn_in_blender(mesh, group, args.repeat)
    if not args.skip_bmesh:
        out["bmesh"] = bench_bmesh(mesh, args.repeat)
    out["load_end"] = list(os.getloadavg())
    sys.stdout.flush()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
