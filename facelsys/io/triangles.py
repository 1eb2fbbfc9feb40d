"""Reading the triangle formats: STL (facelsys's own reader), GLB (checked, then trimesh) and
the welding they share with 3MF (`facelsys.io.threemf`).

These files store triangles, often with each material's vertices copied apart (a GLB holds
one primitive per material). Connectivity is rebuilt by welding vertices whose float32
coordinates are exactly equal — the file's own positions, not a tolerance — so nothing is
repaired: a file whose triangles do not close up still fails validation. Each GLB primitive's
material becomes a label named after it. glTF's Y-up is turned back to facelsys's Z-up,
undoing what the GLB writer does.

STL: binary when the size is exactly 84 + 50 x the triangle count in its header, else ascii
(`solid ... facet ... vertex x y z ... endsolid`, read a block of lines at a time); one
label. GLB: the container is checked before trimesh sees it — version 2, the declared length
equal to the file's, chunks inside the file, every accessor inside its buffer view and every
view inside its buffer, no external files, no required extensions, triangle lists only
(points, lines and strips are refused by name).
"""

from __future__ import annotations

import io
import json
import struct
from typing import Any

import numpy as np

from facelsys.base.files import open_input, read_input, text_blocks
from facelsys.core.labels import LabelTable, sanitize_label_name
from facelsys.core.mesh import PolyMesh
from facelsys.io._common import PathLike, assemble, format_error, parse_tokens

_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
_GLTF_MODES = {0: "points", 1: "lines", 2: "line loops", 3: "line strips", 5: "triangle strips",
               6: "triangle fans"}  # fmt: skip
_COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def weld(
    path: PathLike,
    points: np.ndarray,
    triangles: np.ndarray,
    face_label: np.ndarray,
    labels: LabelTable,
    validate: bool,
) -> PolyMesh:
    """The mesh of `triangles` (rows of indices into `points`) with exactly equal float32
    positions welded into one vertex."""
    if not len(triangles):
        raise format_error(path, "the file holds no triangles")
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    outside = (triangles < 0) | (triangles >= len(points))
    if outside.any():
        k = int(np.argmax(outside.any(axis=1)))
        raise format_error(
            path,
            f"triangle {k}: vertex index {int(triangles[k][outside[k]][0])} out of range "
            f"({len(points)} vertices)",
        )
    key = np.ascontiguousarray(points.astype(np.float32)).view(np.dtype((np.void, 12)))
    _, first, inverse = np.unique(key.reshape(-1), return_index=True, return_inverse=True)
    corners = inverse.reshape(-1)[triangles.reshape(-1)]
    degree = np.full(len(corners) // 3, 3, dtype=np.int64)
    return assemble(path, points[first], degree, corners, face_label, labels, validate)


# -- STL ------------------------------------------------------------------------------------
def load_stl(path: PathLike, validate: bool = True) -> PolyMesh:
    """A binary or ascii STL's triangles, welded; one label."""
    with open_input(path) as (handle, size):
        head = handle.read(84)
        if len(head) == 84:
            (count,) = struct.unpack_from("<I", head, 80)
            if 84 + 50 * count == size:
                body = handle.read(50 * count)
                if len(body) != 50 * count:
                    raise format_error(path, "the file shrank while being read")
                records = np.frombuffer(body, _STL_RECORD, count)
                points = records["corners"].reshape(-1, 3).astype(np.float64)
                triangles = np.arange(3 * count, dtype=np.int64).reshape(-1, 3)
                return weld(path, points, triangles, _one_label(count), _L0, validate)
        if head.lstrip()[:5].lower() != b"solid":
            if len(head) < 84:
                raise format_error(path, f"{size} bytes: too short for a binary STL")
            (count,) = struct.unpack_from("<I", head, 80)
            raise format_error(
                path,
                f"not an STL file: a binary STL declaring {count} triangles has "
                f"{84 + 50 * count} bytes, this file has {size}, and it does not start with "
                "'solid' (ascii)",
            )
        handle.seek(0)
        points = _ascii_stl_points(path, handle)
    triangles = np.arange(len(points), dtype=np.int64).reshape(-1, 3)
    return weld(path, points, triangles, _one_label(len(triangles)), _L0, validate)


_L0 = LabelTable.from_names(["L0"])


def _one_label(count: int) -> np.ndarray:
    return np.zeros(count, dtype=np.int32)


def _ascii_stl_points(path: PathLike, handle: Any) -> np.ndarray:
    """The `vertex x y z` points of an ascii STL, three per facet."""
    blocks: list[np.ndarray] = []
    last = 0
    for first, lines in text_blocks(handle, path, "an ascii STL file"):
        rows = [
            (number, parts[1:])
            for number, line in enumerate(lines, first)
            if (parts := line.split()) and parts[0].lower() == "vertex"
        ]
        short = next((number for number, row in rows if len(row) != 3), None)
        if short is not None:
            raise format_error(path, "a vertex needs three coordinates", short)
        if rows:
            numbers = [number for number, _ in rows]
            tokens = [t for _, row in rows for t in row]
            blocks.append(
                parse_tokens(path, tokens, numbers, [3] * len(rows), np.float64, "coordinate")
            )
            last = numbers[-1]
    points = np.concatenate(blocks).reshape(-1, 3) if blocks else np.zeros((0, 3))
    if len(points) % 3:
        raise format_error(path, "a facet needs three vertices", last)
    return points


# -- GLB ------------------------------------------------------------------------------------
def load_glb(path: PathLike, validate: bool = True) -> PolyMesh:
    """A GLB's triangle primitives, welded, one label per material; Z-up."""
    import trimesh

    data = read_input(path)
    _check_glb(path, data)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type="glb", process=False)
    except Exception as error:  # trimesh raises many kinds on a bad file
        raise format_error(path, f"cannot read: {error}") from None
    if isinstance(loaded, trimesh.Scene):
        parts = []
        for node in loaded.graph.nodes_geometry:
            transform, name = loaded.graph.get(node)
            parts.append((name, loaded.geometry[name].copy().apply_transform(transform)))
    else:
        parts = [("L0", loaded)]
    names: list[str] = []
    vertices, faces, labels = [], [], []
    base = 0
    for k, (name, mesh) in enumerate(parts):
        if not isinstance(mesh, trimesh.Trimesh):
            raise format_error(path, f"{name!r} is not a triangle mesh ({type(mesh).__name__})")
        material = getattr(getattr(mesh.visual, "material", None), "name", None)
        label = sanitize_label_name(str(material or name or f"L{k}"))
        if label not in names:
            names.append(label)
        vertices.append(np.asarray(mesh.vertices, dtype=np.float64))
        faces.append(np.asarray(mesh.faces, dtype=np.int64) + base)
        labels.append(np.full(len(mesh.faces), names.index(label), dtype=np.int32))
        base += len(mesh.vertices)
    if not parts:
        raise format_error(path, "the file holds no triangles")
    points = np.concatenate(vertices)
    points = np.stack([points[:, 0], -points[:, 2], points[:, 1]], axis=1) + 0.0  # Y-up -> Z-up
    return weld(
        path,
        points,
        np.concatenate(faces).reshape(-1, 3),
        np.concatenate(labels),
        LabelTable.from_names(names),
        validate,
    )


def _check_glb(path: PathLike, data: bytes) -> None:
    """Refuse a GLB whose container or JSON declares more than the file holds, or anything
    but self-contained triangle lists (see the module docstring)."""
    if len(data) < 20 or data[:4] != b"glTF":
        raise format_error(path, "not a binary glTF (GLB) file: no 'glTF' header")
    version, length = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise format_error(path, f"glTF version {version}; facelsys reads version 2")
    if length != len(data):
        raise format_error(path, f"the header declares {length} bytes; the file has {len(data)}")
    json_length, json_type = struct.unpack_from("<I4s", data, 12)
    if json_type != b"JSON" or 20 + json_length > len(data):
        raise format_error(path, "the first chunk is not a JSON chunk inside the file")
    bin_length = 0
    at = 20 + json_length
    if at + 8 <= len(data):
        bin_length, bin_type = struct.unpack_from("<I4s", data, at)
        if bin_type != b"BIN\x00" or at + 8 + bin_length > len(data):
            raise format_error(path, f"the chunk at byte {at} is not a BIN chunk inside the file")
    try:
        document = json.loads(data[20 : 20 + json_length])
    except (ValueError, RecursionError):
        raise format_error(path, "the JSON chunk is not valid JSON") from None
    if not isinstance(document, dict):
        raise format_error(path, "the JSON chunk is not a glTF document")
    required = document.get("extensionsRequired") or []
    if required:
        raise format_error(path, f"needs glTF extensions facelsys does not read: {required}")
    buffers = _list(path, document, "buffers")
    for i, buffer in enumerate(buffers):
        uri = buffer.get("uri") if isinstance(buffer, dict) else None
        if uri is not None and not str(uri).startswith("data:"):
            raise format_error(path, f"buffer {i} is the external file {uri!r}; facelsys reads "
                               "self-contained GLB files only")  # fmt: skip
        stored = bin_length if i == 0 and uri is None else len(data)
        if _int(path, buffer, "byteLength", f"buffer {i}") > stored:
            raise format_error(path, f"buffer {i} is longer than the file's binary chunk")
    views = _list(path, document, "bufferViews")
    for i, view in enumerate(views):
        where = f"buffer view {i}"
        buffer = _int(path, view, "buffer", where)
        if not 0 <= buffer < len(buffers):
            raise format_error(path, f"{where} names buffer {buffer}, which does not exist")
        end = _int(path, view, "byteOffset", where, 0) + _int(path, view, "byteLength", where)
        if end > _int(path, buffers[buffer], "byteLength", f"buffer {buffer}"):
            raise format_error(path, f"{where} runs past the end of buffer {buffer}")
    for i, accessor in enumerate(_list(path, document, "accessors")):
        where = f"accessor {i}"
        if "sparse" in accessor:
            raise format_error(path, f"{where} is sparse; facelsys does not read sparse accessors")
        if "bufferView" not in accessor:
            continue
        view = _int(path, accessor, "bufferView", where)
        if not 0 <= view < len(views):
            raise format_error(path, f"{where} names buffer view {view}, which does not exist")
        width = _COMPONENT_BYTES.get(accessor.get("componentType"), 0) * _TYPE_SIZES.get(
            accessor.get("type"), 0
        )
        if not width:
            raise format_error(path, f"{where} has an unknown component type or type")
        count = _int(path, accessor, "count", where)
        stride = _int(path, views[view], "byteStride", f"buffer view {view}", 0) or width
        need = _int(path, accessor, "byteOffset", where, 0) + (
            (count - 1) * stride + width if count else 0
        )
        if need > _int(path, views[view], "byteLength", f"buffer view {view}"):
            raise format_error(
                path, f"{where} declares {count} elements, more than buffer view {view} holds"
            )
    for m, mesh in enumerate(_list(path, document, "meshes")):
        for p, primitive in enumerate(mesh.get("primitives") or []):
            mode = primitive.get("mode", 4) if isinstance(primitive, dict) else None
            if mode != 4:
                kind = _GLTF_MODES.get(mode, f"mode {mode!r}")
                raise format_error(
                    path,
                    f"primitive {p} of mesh {m} holds {kind}; facelsys reads triangle lists "
                    "(glTF mode 4) only",
                )


def _list(path: PathLike, document: dict[str, Any], key: str) -> list[dict[str, Any]]:
    items = document.get(key) or []
    if not isinstance(items, list) or not all(isinstance(item, dict) for item in items):
        raise format_error(path, f"glTF {key!r} is not a list of objects")
    return items


def _int(
    path: PathLike, item: dict[str, Any], key: str, where: str, default: int | None = None
) -> int:
    value = item.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise format_error(path, f"{where}: {key} must be a whole number >= 0, not {value!r}")
    return value
