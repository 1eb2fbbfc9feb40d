"""Face path identities at run time: each face's path hash, and paint lines that name faces by
path (`facelsys.runtime.paths` gives chosen faces' paths as text).

A face's path (`facelsys.compiler.paths`) is its seed face's index, then a (role, index, rank)
segment per rewrite that made it. The interpreter keeps its hash in the face attribute `path`
(`facelsys.base.hashing.child_path`), beside the lineage and independent of it: the lineage
is keyed by operator template codes and drives random draws, the path by role names, which
the rule file spells. A pass's new faces get theirs in one vectorized step per block of faces
(`rewrite_paths`, `scheme_paths`); kept faces keep theirs, and so do faces `keep`/`relabel`
give a label (an identity rewrite adds no segment).

`paint L at K on ...` lines apply after generation K's steps: the faces whose path hash is one
of the line's take the label (`apply_paints`, a sorted search over the hashes, no loop over
faces). A path no face has (an edit removed that lineage) is reported as a `Miss`, which
`paint_warnings` turns into a located warning.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from facelsys.base.hashing import child_path, role_code, seed_paths
from facelsys.compiler.diagnostics import FlsysWarning, Span
from facelsys.compiler.paths import split
from facelsys.core.mesh import PolyMesh, frozen
from facelsys.lang import ir
from facelsys.ops.recipe import LINEAGE, Recipe, RewriteResult
from facelsys.runtime.evaluate import FaceContext, evaluate
from facelsys.runtime.paint import LABEL_ARGS
from facelsys.schemes.result import SchemeResult

PATH = "path"  # the face attribute: each face's path hash (uint64)
SHOWN_MISSES = 5  # paths a warning names; it counts the rest


def paths_of(mesh: PolyMesh) -> np.ndarray:
    """The mesh's face path hashes (a seed's, from its face indices, when it has none yet:
    as `ops.recipe.lineage_of` does for the lineage)."""
    if PATH in mesh.face_attrs:
        return mesh.face_attrs[PATH]
    return seed_paths(mesh.n_faces)


# -- the segments a pass adds -------------------------------------------------------------


@dataclass(frozen=True)
class PathStep:
    """What one pass did to paths, kept when tracing (`face_paths`): per output face its face
    in the mesh before (`parent`), and its segment, `role` (index into `ROLES.names`; -1: no
    segment, the face was kept), `index` and `rank`."""

    parent: np.ndarray
    role: np.ndarray
    index: np.ndarray
    rank: np.ndarray


class _Roles:
    """Role names seen by this process, numbered, with their path codes (runs on other
    threads may add names at once: under a lock)."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.ids: dict[str, int] = {}
        self.codes = np.zeros(0, dtype=np.uint64)
        self.lock = threading.Lock()

    def id(self, name: str) -> int:
        found = self.ids.get(name)
        if found is None:
            with self.lock:
                found = self.ids.get(name)
                if found is None:
                    self.codes = np.append(self.codes, np.uint64(role_code(name)))
                    self.names.append(name)
                    found = self.ids[name] = len(self.names) - 1
        return found


ROLES = _Roles()


def _identity(recipe: Recipe) -> bool:
    """A recipe that makes the face itself again (`keep`, `relabel`): no segment."""
    faces = recipe.faces
    return recipe.rings == 0 and recipe.apexes == 0 and len(faces) == 1 and faces[0].ring_face == 0


@lru_cache(maxsize=256)
def _template_table(recipe: Recipe) -> tuple[np.ndarray, np.ndarray]:
    """(role id, rank) of each template of `recipe`; role id -1 for an identity recipe."""
    if _identity(recipe):
        return np.full(len(recipe.faces), -1, dtype=np.int32), np.zeros(
            len(recipe.faces), dtype=np.int32
        )
    roles = np.array([ROLES.id(t.role) for t in recipe.faces], dtype=np.int32)
    return roles, recipe.role_layers()


def rewrite_paths(
    before: np.ndarray, result: RewriteResult, trace: list[PathStep] | None
) -> np.ndarray:
    """(F_out,) path hashes after a rewrite pass, from `before` (the old faces'): each block of
    new faces one vectorized hash; kept faces and identity rewrites keep theirs."""
    paths = before[result.parent]
    role = np.full(len(paths), -1, dtype=np.int32) if trace is not None else None
    rank = np.zeros(len(paths), dtype=np.int32) if trace is not None else None
    tables = [_template_table(recipe) for recipe in result.recipes]  # once per group
    for block in result.blocks:
        roles, ranks = tables[block.group]
        role_id = int(roles[block.template])
        if role_id < 0:
            continue
        faces = slice(block.start, block.stop)
        layer = int(ranks[block.template])
        paths[faces] = child_path(paths[faces], ROLES.codes[role_id], result.index[faces], layer)
        if role is not None and rank is not None:
            role[faces] = role_id
            rank[faces] = layer
    if trace is not None and role is not None and rank is not None:
        trace.append(PathStep(result.parent, role, result.index.astype(np.int64), rank))
    return paths


def scheme_paths(
    before: np.ndarray, result: SchemeResult, trace: list[PathStep] | None
) -> np.ndarray:
    """(F_out,) path hashes after a scheme step: every face is new, with its role's segment.
    Faces of one role and index under one parent (a scheme's vertex faces) are told apart by
    their rank among them in the order the scheme makes them."""
    ids = np.array([ROLES.id(r) for r in result.roles], dtype=np.int32)[result.role]
    rank = _ranks(result, len(before))
    paths = child_path(before[result.parent], ROLES.codes[ids], result.index, rank)
    if trace is not None:
        trace.append(PathStep(result.parent, ids, result.index.astype(np.int64), rank))
    return paths


def _ranks(result: SchemeResult, parents: int) -> np.ndarray:
    """(F_out,) each face's rank among the faces of its role with its parent and index, in
    output order (0 for almost all). A role's (parent, index) pairs are counted in one
    `bincount` when they span few more values than there are faces (a sort otherwise, and
    for the faces of a role where some pair repeats)."""
    rank = np.zeros(len(result.parent), dtype=np.int32)
    for role in range(len(result.roles)):
        faces = (
            np.arange(len(rank)) if len(result.roles) == 1 else np.flatnonzero(result.role == role)
        )
        if len(faces) < 2:
            continue
        index = result.index[faces].astype(np.int64)
        span = int(index.max()) + 1
        key = result.parent[faces].astype(np.int64) * span + index
        if parents * span <= 8 * len(faces) + 1024 and np.bincount(key).max() <= 1:
            continue
        order = np.argsort(key, kind="stable")
        ordered = key[order]
        starts = np.ones(len(order), dtype=bool)
        starts[1:] = ordered[1:] != ordered[:-1]
        positions = np.arange(len(order))
        first = np.maximum.accumulate(np.where(starts, positions, 0))
        rank[faces[order]] = positions - first
    return rank


# -- from text ----------------------------------------------------------------------------


@lru_cache(maxsize=64)
def path_hashes(paths: tuple[str, ...]) -> np.ndarray:
    """(P,) the path hashes of canonical path texts (the IR's), in their order: the k-th
    segments of all paths at least k long hashed at once (paths sorted by length, so they
    are a suffix), from flat arrays of all segments (no padding to the longest path)."""
    seeds = np.empty(len(paths), dtype=np.int64)
    lengths = np.empty(len(paths), dtype=np.int64)
    flat: list[tuple[int, int, int]] = []
    for k, text in enumerate(paths):
        seed, steps = split(text)
        seeds[k], lengths[k] = seed, len(steps)
        flat += [(ROLES.id(role), index, rank) for role, index, rank in steps]
    if not len(paths):
        return np.zeros(0, dtype=np.uint64)
    hashes = seed_paths(int(seeds.max()) + 1)[seeds]
    segments = np.array(flat, dtype=np.int64).reshape(-1, 3)
    starts = np.zeros(len(paths), dtype=np.int64)
    np.cumsum(lengths[:-1], out=starts[1:])
    order = np.argsort(lengths, kind="stable")
    by_length = lengths[order]
    for depth in range(int(by_length[-1])):
        rows = order[np.searchsorted(by_length, depth, side="right") :]
        step = segments[starts[rows] + depth]
        hashes[rows] = child_path(hashes[rows], ROLES.codes[step[:, 0]], step[:, 1], step[:, 2])
    hashes.flags.writeable = False
    return hashes


# -- paint lines ------------------------------------------------------------------------


@dataclass(frozen=True)
class Miss:
    """Paths of a paint line that named no face when it applied: the line is number `paint`
    of the program's lines `at` that generation (`ir.Program.paints_at`); the first few
    paths, and how many of its `total`."""

    at: int | str
    paint: int
    missing: tuple[str, ...]
    count: int
    total: int


def apply_paints(
    program: ir.Program, mesh: PolyMesh, at: int | str, seed: int, generation: int
) -> tuple[PolyMesh, tuple[Miss, ...]]:
    """`mesh` with the program's paint lines `at` applied in file order (later lines win),
    their label arguments evaluated per face (`gen` is `generation`); the same mesh when
    there are none. Also the paths that named no face."""
    chosen_paints = list(enumerate(program.paints_at(at)))
    if not chosen_paints:
        return mesh, ()
    paths = paths_of(mesh)
    labels = mesh.face_label.copy()
    args = mesh.face_attrs[LABEL_ARGS].copy()
    misses = []
    for k, paint in chosen_paints:
        hashes = path_hashes(paint.paths)
        order = np.argsort(hashes)
        ordered = hashes[order]
        spot = np.minimum(np.searchsorted(ordered, paths), len(ordered) - 1)
        found = ordered[spot] == paths
        faces = np.flatnonzero(found)
        hit = np.zeros(len(hashes), dtype=bool)
        hit[order[spot[found]]] = True
        if not hit.all():
            lost = np.flatnonzero(~hit)
            shown = tuple(paint.paths[j] for j in lost[:SHOWN_MISSES])
            misses.append(Miss(at, k, shown, len(lost), len(hashes)))
        if not len(faces):
            continue
        labels[faces] = paint.label.label
        if paint.label.args:
            ctx = FaceContext(
                mesh,
                faces,
                mesh.face_attrs[LINEAGE][faces],
                generation,
                seed,
                args[faces],
                face_labels=labels,
            )
            name = program.labels[paint.label.label].name
            for j, expr in enumerate(paint.label.args):
                what = f"{paint.source}: paint {name} at {at}: argument {j + 1} of label {name}"
                args[faces, j] = evaluate(expr, ctx, what)
    attrs = {**mesh.face_attrs, LABEL_ARGS: frozen(args)}
    return mesh.replace(face_label=frozen(labels), face_attrs=attrs), tuple(misses)


def paint_warnings(program: ir.Program, misses: Sequence[Miss]) -> list[FlsysWarning]:
    """A located warning per paint line with paths that named no face, in file order."""
    out = []
    lines = [(program.paints_at(miss.at)[miss.paint], miss) for miss in misses]
    for paint, miss in sorted(lines, key=lambda pair: program.path_paints.index(pair[0])):
        name = program.labels[paint.label.label].name
        when = "after the finally steps" if paint.at == ir.FINAL else f"at generation {paint.at}"
        listed = ", ".join(miss.missing) + (", ..." if miss.count > len(miss.missing) else "")
        if miss.count == miss.total:
            message = (
                f"paint {name} at {paint.at}: no face {when} has "
                f"{'its path' if miss.total == 1 else f'any of its {miss.total:,} paths'} "
                f"({listed})"
            )
        else:
            message = (
                f"paint {name} at {paint.at}: {miss.count:,} of its {miss.total:,} paths name "
                f"no face {when}: {listed}"
            )
        out.append(
            FlsysWarning(
                message,
                _span(paint),
                "an edit no longer makes those faces (or not by then): paint them again, "
                "or remove the paths",
            )
        )
    return out


def _span(paint: ir.PathPaint) -> Span | None:
    file, _, line = paint.source.rpartition(":")
    if not file or not line.isdigit():
        return None
    row = int(line)
    return Span(file, row, max(1, paint.column), row, max(paint.column + 1, paint.end_column))
