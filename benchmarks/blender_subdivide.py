"""Blender side of `bench_remesh.py`: Subdivision Surface modifier on a mesh, print JSON.

Runs inside the Blender venv (`benchmarks/.blender-venv`, `pip install bpy`: Blender as a
Python module, with its own numpy < 2), never in the project's environment:

    benchmarks/.blender-venv/bin/python benchmarks/blender_subdivide.py DIR [--repeat N]

DIR holds `vertices.npy` (V, 3) float64 and `faces.npy` (F, k) int (quads or triangles),
written by `bench_remesh.py`, and optionally `methods.txt`, one method name a line (default:
all methods that suit the face degree). Every method runs once as a warm-up and then up to
`--repeat` times (fewer when the timed runs pass `--budget` seconds; at least one); medians
and all runs go to stdout as one JSON object on the last line. Blender evaluates lazily, so
every timing ends by reading the evaluated mesh.

The modifier: Subdivision Surface, Catmull-Clark, levels 1 (viewport and render), no
creases, `use_limit_surface` on or off as the method says (off: the vertices are one
refinement step's Catmull-Clark points, the same as facelsys's `catmull_clark(smooth=1)`;
on: projected to the limit surface). The modifier's `quality` stays at Blender's default.

- `in_blender_limit` / `in_blender_nolimit`: an object with the modifier on a mesh already in
  Blender; the mesh is tagged as changed, then the time of `evaluated_depsgraph_get()` plus
  reading the evaluated mesh's vertex and face counts.
  Blender keeps the modifier's runtime data (its OpenSubdiv topology refiner) between
  evaluations of the same object while the topology does not change, so these runs reuse it.
- `fresh_limit` / `fresh_nolimit`: the same on a new object (new modifier) holding a copy of
  the mesh each run, both made outside the timer: the refiner is built inside the timer, as
  facelsys builds its topology on a fresh mesh.
- `numpy_limit` / `numpy_nolimit`: from numpy arrays to numpy arrays: a new mesh from the
  arrays through the attribute API (`attributes["position"]`, `[".corner_vert"]`,
  `polygons.loop_start`, then `update(calc_edges=True)`), the object and modifier, evaluate,
  then positions, face starts and corner vertices read back with `foreach_get` (attributes
  `position` and `.corner_vert`); sub-steps timed too.

With `--save-positions`, after the timings the evaluated positions of each `*_nolimit`
method's mesh are written to DIR as `positions_<method>.npy` (float32) for the caller to
compare with facelsys's (outside every timer).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import bpy
import numpy as np
from blender_timing import median_runs

METHODS = (
    "in_blender_limit",
    "in_blender_nolimit",
    "fresh_limit",
    "fresh_nolimit",
    "numpy_limit",
    "numpy_nolimit",
)


def _clear_scene() -> None:
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for mesh in list(bpy.data.meshes):
        bpy.data.meshes.remove(mesh)


def mesh_from_arrays(name: str, vertices: np.ndarray, faces: np.ndarray) -> bpy.types.Mesh:
    """A Blender mesh from (V, 3) positions and (F, k) faces via the attribute API."""
    n_faces, k = faces.shape
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.attributes["position"].data.foreach_set("vector", vertices.astype(np.float32).reshape(-1))
    mesh.loops.add(n_faces * k)
    mesh.attributes[".corner_vert"].data.foreach_set("value", faces.astype(np.int32).reshape(-1))
    mesh.polygons.add(n_faces)
    mesh.polygons.foreach_set("loop_start", np.arange(0, n_faces * k, k, dtype=np.int32))
    mesh.update(calc_edges=True)
    return mesh


def mesh_to_arrays(mesh: bpy.types.Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V, 3) float32 positions, (F,) face starts, (C,) corner vertices via `foreach_get`."""
    positions = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    starts = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.attributes["position"].data.foreach_get("vector", positions)
    mesh.attributes[".corner_vert"].data.foreach_get("value", corners)
    mesh.polygons.foreach_get("loop_start", starts)
    return positions.reshape(-1, 3), starts, corners


def object_with_subsurf(mesh: bpy.types.Mesh, limit: bool) -> bpy.types.Object:
    obj = bpy.data.objects.new(mesh.name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    mod = obj.modifiers.new("subsurf", "SUBSURF")
    mod.subdivision_type = "CATMULL_CLARK"
    mod.levels = 1
    mod.render_levels = 1
    mod.use_limit_surface = limit
    mod.use_creases = False
    return obj


def _evaluated(obj: bpy.types.Object) -> tuple[tuple[int, int, int], bpy.types.Mesh]:
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph).data
    counts = (len(evaluated.vertices), len(evaluated.polygons), len(evaluated.loops))
    return counts, evaluated


def bench_in_blender(mesh: bpy.types.Mesh, limit: bool, repeat: int, budget: float) -> dict:
    obj = object_with_subsurf(mesh, limit)

    def run():
        mesh.update_tag()  # the input changed: the modifier must run again
        t0 = time.perf_counter()
        counts, _ = _evaluated(obj)
        return counts, time.perf_counter() - t0, {}

    try:
        return median_runs(run, repeat, budget)
    finally:
        bpy.data.objects.remove(obj, do_unlink=True)


def bench_fresh(mesh: bpy.types.Mesh, limit: bool, repeat: int, budget: float) -> dict:
    """Like `bench_in_blender`, but every run evaluates a new object (with a new modifier)
    on a copy of the mesh, both made outside the timer: the modifier's runtime data (the
    OpenSubdiv topology refiner, which Blender keeps between evaluations of the same
    object while the topology stays the same) is built inside the timer, as facelsys builds
    its topology."""

    def run():
        copy = mesh.copy()
        obj = object_with_subsurf(copy, limit)
        t0 = time.perf_counter()
        counts, evaluated = _evaluated(obj)
        seconds = time.perf_counter() - t0
        del evaluated
        bpy.data.objects.remove(obj, do_unlink=True)
        bpy.data.meshes.remove(copy)
        return counts, seconds, {}

    return median_runs(run, repeat, budget)


def bench_numpy(
    vertices: np.ndarray, faces: np.ndarray, limit: bool, repeat: int, budget: float
) -> dict:
    def run():
        t0 = time.perf_counter()
        mesh = mesh_from_arrays("numpy_in", vertices, faces)
        obj = object_with_subsurf(mesh, limit)
        t1 = time.perf_counter()
        _, evaluated = _evaluated(obj)
        t2 = time.perf_counter()
        positions, starts, corners = mesh_to_arrays(evaluated)
        t3 = time.perf_counter()
        counts = (len(positions), len(starts), len(corners))
        del positions, starts, corners, evaluated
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

    return median_runs(run, repeat, budget)


def save_positions(mesh: bpy.types.Mesh, folder: Path, method: str) -> None:
    obj = object_with_subsurf(mesh, limit=False)
    try:
        mesh.update_tag()
        _, evaluated = _evaluated(obj)
        positions, _, _ = mesh_to_arrays(evaluated)
        np.save(folder / f"positions_{method}.npy", positions)
    finally:
        bpy.data.objects.remove(obj, do_unlink=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--budget", type=float, default=1e9, help="timed seconds per method")
    parser.add_argument("--save-positions", action="store_true")
    args = parser.parse_args()

    vertices = np.load(args.folder / "vertices.npy")
    faces = np.load(args.folder / "faces.npy")
    listed = args.folder / "methods.txt"
    methods = listed.read_text().split() if listed.exists() else list(METHODS)
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        raise SystemExit(f"unknown methods {unknown}; known: {METHODS}")
    _clear_scene()
    out: dict = {
        "blender": bpy.app.version_string,
        "numpy": np.__version__,
        "threads": bpy.context.scene.render.threads,
        "cpus": os.cpu_count(),
        "in_vertices": len(vertices),
        "in_faces": len(faces),
        "face_degree": int(faces.shape[1]),
        "load_start": list(os.getloadavg()),
        "methods": {},
    }
    mesh = mesh_from_arrays("input", vertices, faces)
    out["in_edges"] = len(mesh.edges)
    for method in methods:
        limit = method.endswith("_limit")
        if method.startswith("numpy"):
            out["methods"][method] = bench_numpy(vertices, faces, limit, args.repeat, args.budget)
        elif method.startswith("fresh"):
            out["methods"][method] = bench_fresh(mesh, limit, args.repeat, args.budget)
        else:
            out["methods"][method] = bench_in_blender(mesh, limit, args.repeat, args.budget)
    if args.save_positions and any(m.endswith("_nolimit") for m in methods):
        save_positions(mesh, args.folder, "nolimit")
    out["load_end"] = list(os.getloadavg())
    sys.stdout.flush()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
