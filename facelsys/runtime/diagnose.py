"""Why a run's result is invalid, in the rule file's terms: what the failed checks mean for
this mesh, which rules made the faces at fault, and what would fix it.

For most failed checks the faces the validator names, and the rules that made them, say it
all (`blame`). One check needs more: a signed volume that is not positive on a mesh whose
topology is sound (closed, manifold, oriented, connected). The signed volume adds up, over
space, how many times the surface winds around each point. It is negative when every face
points inward (inside-out) — and also when the surface crosses itself: a negative extrusion
whose pit runs through its neighbours' pits winds the space where they overlap the wrong way,
although every pair of neighbouring faces agrees on orientation. The two need different
fixes, so `diagnose` looks for crossings with the self-intersection detector
(`intersect.py`, the printability report's) and, when it finds some, says so in place of
"inside-out": which rules made the crossing faces, what went wrong, and — for operators the
registry gives a `clamp` parameter — that `clamp: true` limits each extrusion to the room
it has.

Cost. The search runs only on that failure path (sound topology, volume not positive), and
is bounded twice. In size: a mesh of up to `SEARCH_TRIANGLES` triangles is searched whole;
a larger one in `WINDOWS` regions of about `SEARCH_TRIANGLES / WINDOWS` triangles each: the
faces whose bounding boxes lie nearest a sampled face (one sample per rule and generation
that made faces, the largest groups first, so each rule's faces get looked at), searched
among themselves. In work: the detector's grid is O(T log T), but where thousands of boxes
pile up (deep pits crossing hundreds of neighbours) its candidate pairs grow as their
square, so each search may examine `PAIRS_PER_TRIANGLE` candidates per triangle (plus
`BASE_PAIRS`). A mesh without pile-ups needs about 40, so only small meshes are searched
to the end; the failure path wants the cause named, not every crossing counted. A bounded
search says so: "at least N faces intersect", and how much of the mesh it searched. What
it reports is always real (every pair intersects); where it did not look, it claims
nothing. Measured here (2 shared cores): 2 ms for the issue's cube, 0.3 s at 120k faces,
0.6 s at 2M, 1.3 s at 5M, under the run's own peak memory."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from facelsys.base.arrays import distinct
from facelsys.base.provenance import GENERATION, RULE
from facelsys.base.wording import plural
from facelsys.compiler.printer import expression_text
from facelsys.core.intersect import RELATIVE_TOLERANCE, PairBudget, self_intersections
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import EXAMPLES_SHOWN, TOPOLOGY_CHECKS, Check, ValidationReport
from facelsys.lang import ir
from facelsys.lang.semantics import FUNCTIONS, number_query
from facelsys.ops.registry import OPERATORS

# Coordinates beyond this make areas, volumes and the detector's products overflow.
MEASURABLE = 1e100
SEARCH_TRIANGLES = 60_000  # searched whole up to this many; in windows beyond
WINDOWS = 4
PAIRS_PER_TRIANGLE = 25  # candidate pairs a search may examine, per triangle searched
BASE_PAIRS = 20_000  # and on top, so tiny meshes are always searched to the end
BOX_CHUNK = 1 << 18  # faces whose corner values are gathered at once
SAMPLE_SEED = 0  # window centres are drawn reproducibly: the same mesh, the same message

SEED, SCHEME = -1, -2  # origins of faces no rule made: the painted seed, a global scheme


@dataclass(frozen=True)
class CrossingSearch:
    """What the bounded search for crossing faces found: face `pairs` (K, 2), a <= b, sorted,
    every one a real intersection; `searched` of the mesh's `total` faces were looked at,
    in `windows` regions (0: the whole mesh); `cut` when the candidate-pair budget stopped a
    search before its end."""

    pairs: np.ndarray
    searched: int
    total: int
    windows: int
    cut: bool

    @property
    def faces(self) -> np.ndarray:
        """Sorted ids of every face in some crossing pair."""
        return distinct(self.pairs)

    @property
    def complete(self) -> bool:
        """Was every pair of the mesh examined (so no crossing means none)?"""
        return self.windows == 0 and not self.cut

    def scope(self) -> str:
        """How far the search went, for a message: '' when it was complete."""
        parts = []
        if self.windows:
            parts.append(
                f"{self.searched:,} of the {self.total:,} faces searched, in "
                f"{plural(self.windows, 'sampled region')}"
            )
        if self.cut:
            parts.append("the search stopped at its budget of candidate pairs")
        return "; ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        return {
            "pairs": self.pairs[:100].tolist(),
            "pair_count": len(self.pairs),
            "faces": self.faces[:100].tolist(),
            "face_count": len(self.faces),
            "searched_faces": self.searched,
            "windows": self.windows,
            "complete": self.complete,
        }


@dataclass(frozen=True)
class Diagnosis:
    """What went wrong with an invalid mesh, for the error message.

    `cause`: "crossing" (the surface crosses itself: the volume's sign says nothing about
    orientation), "inside_out" (a complete search found no crossing: the faces point
    inward), "no_crossing_found" (a bounded search found none: inside-out, or crossing where
    it did not look; the volume message says both), "unmeasurable" (coordinates so far out
    that volumes and the search overflow: nothing is searched), or "" (the failed checks' own
    words say
    it: the search did not run). `suffix` follows "the result is not a valid mesh" in the error
    line: the crossing's account, or ' (faces made by the rules at f:3, ...)'. `report` is the
    validator's report with the volume check reworded to match (and naming the crossing
    faces); `search` is what the crossing search found (None when it did not run)."""

    cause: str
    suffix: str
    report: ValidationReport
    search: CrossingSearch | None = None
    rules: tuple[int, ...] = ()
    sources: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"cause": self.cause, "message": self.suffix.lstrip(": ")}
        if self.search is not None:
            out["search"] = self.search.to_dict()
        out["rules"] = [
            {"rule": k, "source": source}
            for k, source in zip(self.rules, self.sources, strict=True)
        ]
        return out


def diagnose(
    program: ir.Program | None,
    mesh: PolyMesh,
    report: ValidationReport,
    search_triangles: int | None = None,
) -> Diagnosis:
    """The diagnosis of `mesh`, invalid by `report` (its `validate` report), made by
    `program` (None for a mesh from a file: then faces are not traced to rules).

    The crossing search runs only when the topology checks pass and the volume check fails,
    within `search_triangles` (`SEARCH_TRIANGLES` by default; see the module docstring for
    its bounds); otherwise this is `blame`'s suffix and the report as it is."""
    plain = Diagnosis("", blame(program, mesh, report), report)
    if report.ok or not _volume_in_doubt(report):
        return plain
    reach = float(np.abs(mesh.vertices).max()) if mesh.n_vertices else 0.0
    if not reach < MEASURABLE:  # products of such coordinates overflow: nothing to search
        suffix = (
            f"{plain.suffix}: coordinates reach {reach:.3g}, too far out to measure (a height "
            "or offset far beyond the shape's size?)"
        )
        return dataclasses.replace(plain, suffix=suffix, cause="unmeasurable")
    search = find_crossings(mesh, search_triangles)
    volume = report.check("volume")
    if len(search.pairs) == 0:
        if search.complete:
            return dataclasses.replace(plain, cause="inside_out", search=search)
        hedge = (
            f"; or the surface crosses itself where the search for crossings did not look "
            f"({search.scope()})"
        )
        reworded = dataclasses.replace(volume, message=volume.message + hedge)
        return dataclasses.replace(
            plain, report=_with_check(report, reworded), search=search, cause="no_crossing_found"
        )
    reason = "the surface crosses itself"
    if report.volume is not None and report.volume < 0:
        reason += ", not because it is inside-out (neighbouring faces agree in orientation)"
    count = _count_text(search, listed=False)
    message = f"signed volume {report.volume:.6g} is not positive because {reason}: {count}"
    reworded = dataclasses.replace(volume, message=message, faces=search.faces)
    origins = _origins(mesh, search.pairs)
    known = len(program.rules) if program is not None else 0  # a rule index of this program
    rules = tuple(sorted({int(k) for pair in origins for k in pair if 0 <= k < known}))
    return Diagnosis(
        "crossing",
        ": " + _crossing_account(program, search, origins, rules),
        _with_check(report, reworded),
        search,
        rules,
        tuple(program.rules[k].source for k in rules) if program is not None else (),
    )


def blame(program: ir.Program | None, mesh: PolyMesh, report: ValidationReport) -> str:
    """' (faces made by the rules at file:line, ...)' for the faces the failed checks name,
    or '' (no such faces, no program, or the mesh records no rules)."""
    if program is None or RULE not in mesh.face_attrs:
        return ""
    faces = distinct(np.concatenate([check.faces for check in report.failures] or [[]]))
    made_by = np.unique(mesh.face_attrs[RULE][faces.astype(np.int64)]) if len(faces) else []
    sources = [program.rules[k].source for k in made_by if 0 <= k < len(program.rules)]
    return f" (faces made by the rules at {', '.join(sources)})" if sources else ""


def _volume_in_doubt(report: ValidationReport) -> bool:
    """Sound topology and a failed volume check: the one case a crossing search explains."""
    names = {check.name for check in report.checks}
    if not all(report.check(name).ok for name in TOPOLOGY_CHECKS if name in names):
        return False
    return "volume" in names and report.check("volume").ok is False


def _with_check(report: ValidationReport, check: Check) -> ValidationReport:
    checks = tuple(check if c.name == check.name else c for c in report.checks)
    return dataclasses.replace(report, checks=checks)


# -- the bounded search ----------------------------------------------------------------


def find_crossings(
    mesh: PolyMesh,
    triangles: int | None = None,
    windows: int = WINDOWS,
    pairs_per_triangle: int = PAIRS_PER_TRIANGLE,
) -> CrossingSearch:
    """Face pairs of `mesh` that cross or touch, searched within bounds: the whole mesh up
    to `triangles` triangles (`SEARCH_TRIANGLES` by default), else `windows` regions of
    about `triangles / windows`; each search examines at most `pairs_per_triangle` candidate
    pairs per triangle (plus `BASE_PAIRS`). The detector's tolerance is the whole mesh's in
    every region."""
    triangles = SEARCH_TRIANGLES if triangles is None else triangles
    n_faces = mesh.n_faces
    n_triangles = int(np.maximum(mesh.face_degree - 2, 0).sum())
    low, high = mesh.solid_measures.bounds  # the validator's, cached: the detector's default
    tol = max(RELATIVE_TOLERANCE * float(np.linalg.norm(high - low)), 1e-300)
    if n_triangles <= triangles:
        budget = PairBudget(BASE_PAIRS + pairs_per_triangle * n_triangles)
        hits = self_intersections(mesh, tol=tol, budget=budget)
        return CrossingSearch(hits.pairs, n_faces, n_faces, 0, budget.cut)
    lo, hi = _face_boxes(mesh)
    per_window = max(1, triangles // windows)
    wanted = max(1, min(n_faces, int(per_window * n_faces / max(n_triangles, 1))))
    searched = np.zeros(n_faces, dtype=bool)
    found, cut = [], False
    for centre in _window_centres(mesh, windows):
        faces = _nearest_boxes(lo, hi, 0.5 * (lo[:, centre] + hi[:, centre]), wanted)
        searched[faces] = True
        budget = PairBudget(BASE_PAIRS + pairs_per_triangle * per_window)
        hits = self_intersections(_submesh(mesh, faces), tol=tol, budget=budget)
        found.append(faces[hits.pairs])
        cut |= budget.cut
    pairs = np.concatenate(found) if found else np.zeros((0, 2), np.int64)
    pairs = np.unique(np.sort(pairs, axis=1), axis=0) if len(pairs) else pairs.reshape(0, 2)
    return CrossingSearch(pairs, int(searched.sum()), n_faces, windows, cut)


def _face_boxes(mesh: PolyMesh) -> tuple[np.ndarray, np.ndarray]:
    """(3, F) lower and upper corners of every face's bounding box, one coordinate per
    contiguous row: one axis at a time, column by column on a uniform-degree mesh (no (C, 3)
    corner table, no reduction over a short axis). In float32 where the coordinates fit
    (half the memory traffic): the boxes only choose the search regions, and rounding keeps
    every min and max in order."""
    low, high = mesh.solid_measures.bounds
    fits = max(float(np.abs(low).max()), float(np.abs(high).max())) < 1e38
    dtype = np.float32 if fits else np.float64
    n_faces = mesh.n_faces
    lo, hi = np.empty((3, n_faces), dtype), np.empty((3, n_faces), dtype)
    degree = mesh.topology.uniform_degree
    offsets = mesh.face_offsets
    for axis in range(3):
        column = mesh.vertices[:, axis].astype(dtype)
        for start in range(0, n_faces, BOX_CHUNK):  # corner values a block of faces at a time
            stop = min(start + BOX_CHUNK, n_faces)
            values = np.take(column, mesh.corner_vertex[offsets[start] : offsets[stop]])
            low_part, high_part = lo[axis, start:stop], hi[axis, start:stop]
            if degree:
                table = values.reshape(-1, degree)
                low_part[:], high_part[:] = table[:, 0], table[:, 0]
                for k in range(1, degree):
                    np.minimum(low_part, table[:, k], out=low_part)
                    np.maximum(high_part, table[:, k], out=high_part)
            else:
                starts = offsets[start:stop] - offsets[start]
                low_part[:] = np.minimum.reduceat(values, starts)
                high_part[:] = np.maximum.reduceat(values, starts)
    return lo, hi


def _window_centres(mesh: PolyMesh, count: int) -> list[int]:
    """`count` face ids to centre the search regions on: one per (rule, generation) that made
    faces, the groups with the most faces first, then again round the groups; random within a
    group, reproducibly."""
    rng = np.random.default_rng(SAMPLE_SEED)
    n_faces = mesh.n_faces
    key = np.zeros(n_faces, dtype=np.int64)
    if RULE in mesh.face_attrs:
        key = mesh.face_attrs[RULE].astype(np.int64) + 2  # -1 (no rule) becomes 1
        if GENERATION in mesh.face_attrs:
            generation = mesh.face_attrs[GENERATION].astype(np.int64)
            key = key * (int(generation.max()) + 1) + generation
    sizes = np.bincount(key)  # keys count rules and generations: a short array
    groups = np.flatnonzero(sizes)
    groups = groups[np.argsort(-sizes[groups], kind="stable")][:count]
    members = [np.flatnonzero(key == g) for g in groups]
    centres: list[int] = []
    for k in range(min(count, n_faces)):
        pool = members[k % len(members)]
        for _ in range(8):  # a face not drawn yet, if the group has one
            face = int(pool[rng.integers(len(pool))])
            if face not in centres:
                break
        centres.append(face)
    return list(dict.fromkeys(centres))


def _nearest_boxes(lo: np.ndarray, hi: np.ndarray, point: np.ndarray, count: int) -> np.ndarray:
    """Sorted ids of the `count` faces whose boxes (3, F) come nearest `point` (Chebyshev
    distance, 0 inside): a box-shaped region around it, every face reaching into it included."""
    gap = np.maximum(lo[0] - point[0], point[0] - hi[0])
    for axis in (1, 2):
        np.maximum(gap, lo[axis] - point[axis], out=gap)
        np.maximum(gap, point[axis] - hi[axis], out=gap)
    if count >= len(gap):
        return np.arange(len(gap))
    return np.sort(np.argpartition(gap, count - 1)[:count])


def _submesh(mesh: PolyMesh, faces: np.ndarray) -> PolyMesh:
    """The faces `faces` of `mesh` alone, on their own vertices (numbered anew). Each face is
    triangulated as in the whole mesh, so a crossing found here is one of the mesh's."""
    degree = np.diff(mesh.face_offsets)[faces]
    offsets = np.zeros(len(faces) + 1, dtype=np.int64)
    np.cumsum(degree, out=offsets[1:])
    corners = np.repeat(mesh.face_offsets[faces] - offsets[:-1], degree) + np.arange(offsets[-1])
    used, local = np.unique(mesh.corner_vertex[corners], return_inverse=True)
    return PolyMesh(mesh.vertices[used], offsets, local.reshape(-1))


# -- the account in the rule file's terms ------------------------------------------------


def _origins(mesh: PolyMesh, pairs: np.ndarray) -> np.ndarray:
    """(K, 2) what made each face of each pair, sorted within the pair: a rule index, `SEED`
    or `SCHEME` (-1 made after generation 0: a global scheme)."""
    if RULE not in mesh.face_attrs:
        return np.full(pairs.shape, SEED, dtype=np.int64)
    made = mesh.face_attrs[RULE][pairs].astype(np.int64)
    if GENERATION in mesh.face_attrs:
        made[(made < 0) & (mesh.face_attrs[GENERATION][pairs] > 0)] = SCHEME
    return np.sort(made, axis=1)


def _count_text(search: CrossingSearch, listed: bool = True) -> str:
    """'24 faces intersect (faces 6, 7, ... and 16 more)', 'at least ...' and the search's
    scope when it was bounded; without `listed`, no face ids."""
    faces = search.faces
    verb = "intersects" if len(faces) == 1 else "intersect"
    notes = []
    if listed:
        shown = ", ".join(str(f) for f in faces[:EXAMPLES_SHOWN].tolist())
        more = len(faces) - EXAMPLES_SHOWN
        notes.append(
            f"face{'s' if len(faces) > 1 else ''} {shown}"
            + (f" and {more:,} more" if more > 0 else "")
        )
    if not search.complete:
        notes.append(search.scope())
    least = "" if search.complete else "at least "
    note = f" ({'; '.join(notes)})" if notes else ""
    return f"{least}{plural(len(faces), 'face')} {verb}{note}"


def _crossing_account(
    program: ir.Program | None,
    search: CrossingSearch,
    origins: np.ndarray,
    rules: Sequence[int],
) -> str:
    """'the faces made by the rule at f:3 (extrude, height -0.6 * size) cross each other:
    24 faces intersect (...); why; what fixes it'."""
    count = _count_text(search)
    if program is None or (not rules and np.all(origins == SEED)):
        return f"faces cross each other: {count}"
    groups, sizes = np.unique(origins, axis=0, return_counts=True)
    order = np.argsort(-sizes, kind="stable")
    clauses = []
    for a, b in groups[order[:3]].tolist():
        subject = _made_by(program, a)
        other = "each other" if a == b else _made_by(program, b, "those")
        clauses.append(f"{subject} cross {other}")
    if len(groups) > 3:
        clauses.append(f"and the faces of {len(groups) - 3} more pairs of rules cross")
    parts = ["; ".join(clauses) + f": {count}"]
    parts.extend(_advice(program, rules))
    return "; ".join(parts)


def _made_by(program: ir.Program, origin: int, pronoun: str = "the faces") -> str:
    if origin == SEED:
        return "the seed's faces"
    if origin == SCHEME:
        return f"{pronoun} made by a global scheme"
    if origin >= len(program.rules):  # a mesh recording another program's rules
        return f"{pronoun} made by rule {origin}"
    source = program.rules[origin].source
    return f"{pronoun} made by the rule at {source} ({_rule_text(program, origin)})"


def _rule_text(program: ir.Program, k: int) -> str:
    """'extrude, height -0.6 * size': each alternative's operators, nested ones after
    'then'."""
    chains = []
    for alternative in program.rules[k].alternatives:
        chains.append("; then ".join(_apply_text(program, a) for a in _applies(alternative.apply)))
    return " | ".join(chains)


def _apply_text(program: ir.Program, apply: ir.Apply) -> str:
    args = dict(apply.args)
    if "height" in args:
        return f"{apply.operator}, height {expression_text(args['height'], program.labels)}"
    return apply.operator


def _applies(apply: ir.Apply) -> Iterator[ir.Apply]:
    """`apply` and the operators nested in its outputs, depth first."""
    yield apply
    for _, output in apply.outputs:
        if isinstance(output, ir.Apply):
            yield from _applies(output)


def _advice(program: ir.Program, rules: Sequence[int]) -> list[str]:
    """Why the crossing rules' operators cross, and what fixes each (clamp only where the
    registry gives the operator a `clamp` parameter)."""
    whys: list[str] = []
    fixes: list[str] = []
    several = len(rules) > 1
    for k in rules:
        where = f" at {program.rules[k].source}" if several else ""
        moving = [
            a
            for alt in program.rules[k].alternatives
            for a in _applies(alt.apply)
            if a.operator in OPERATORS and OPERATORS[a.operator].params
        ]
        for apply in moving:
            why = _why(apply)
            if why not in whys:
                whys.append(why)
        wide = [a for a in moving if _wide(a)]
        clampable = [
            a
            for a in moving
            if "clamp" in {p.name for p in OPERATORS[a.operator].params}
            and not _constant(dict(a.args).get("clamp"))
            and a not in wide
        ]
        clamped = [a for a in moving if _constant(dict(a.args).get("clamp"))]
        if clampable:
            names = _names(clampable)
            that = f"the {names}{where}" if several else f"that {names}"
            fixes.append(f"`clamp: true` on {that} limits each extrusion to the room it has")
        for apply in wide:
            scale = _scale(apply)
            fixes.append(
                f"the {apply.operator}{where} has caps as wide as their faces or wider (scale "
                f"{scale:g}), so neighbouring walls meet at any height, which `clamp` cannot "
                "clear (it only shortens heights); with a scale below 1, `clamp: true` can "
                "limit each extrusion to the room it has"
            )
        if clamped:
            fixes.append(
                f"the {_names(clamped)}{where} already has `clamp: true`, which clears each "
                "extrusion of the mesh of its own generation only: faces made later, or by "
                "unclamped rules, can still run into it"
            )
    return whys + fixes


def _wide(apply: ir.Apply) -> bool:
    """Does `apply` make caps at least as wide as their faces (a constant scale of 1 or more,
    given or by default)? Then neighbouring side walls stand on, or lean over, each other's
    edges at any height: `clamp`, which only shortens heights, stops with a `ClampError`."""
    scale = _scale(apply)
    return scale is not None and scale >= 1.0


def _scale(apply: ir.Apply) -> float | None:
    """The constant cap scale of `apply` (given, or the registry's default) where the
    registry says it is the cap's size relative to its face; else None."""
    spec = next((p for p in OPERATORS[apply.operator].params if p.name == "scale"), None)
    if spec is None or "relative to the parent" not in spec.doc:
        return None
    given = dict(apply.args).get("scale")
    if given is not None:
        return _constant(given)
    return None if callable(spec.default) else float(spec.default)


def _names(applies: Sequence[ir.Apply]) -> str:
    names = list(dict.fromkeys(a.operator for a in applies))
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _why(apply: ir.Apply) -> str:
    height = dict(apply.args).get("height")
    if height is None:
        spec = next((p for p in OPERATORS[apply.operator].params if p.name == "height"), None)
        default = spec.default if spec is not None else None
        sign = None if default is None else 1 if callable(default) else np.sign(default)
    else:
        sign = _sign(height)
    if sign is not None and sign < 0:
        return "a pit deeper than the room beside it crosses its neighbours' pits"
    return "an extrusion reaching further than the room beside it runs into its neighbours'"


# -- expressions, read statically --------------------------------------------------------


def _sign(e: ir.Expr) -> float | None:
    """+1 or -1 when `e` has that sign for every face, whatever the face; else None."""
    if isinstance(e, ir.Const):
        return float(np.sign(e.value)) or None
    if isinstance(e, ir.Query):
        return 1.0 if number_query(e.name)[0].positive else None
    if isinstance(e, ir.Unary) and e.op == "-":
        inner = _sign(e.operand)
        return None if inner is None else -inner
    if isinstance(e, ir.Func):  # by the function's own rule (abs and sqrt: may be 0)
        return FUNCTIONS[e.name].sign([_sign(a) for a in e.args])
    if isinstance(e, ir.Binary):
        return _sign_of(e.op, _sign(e.left), _sign(e.right))
    if isinstance(e, ir.Chain):  # ((a op b) op c) ...
        sign = _sign(e.operands[0])
        for op, operand in zip(e.ops, e.operands[1:], strict=True):
            sign = _sign_of(op, sign, _sign(operand))
        return sign
    return None


def _sign_of(op: str, left: float | None, right: float | None) -> float | None:
    """The sign of `left op right` from its operands' signs, when it is known."""
    if left is None or right is None:
        return None
    if op in ("*", "/"):
        return left * right
    if op == "+":
        return left if left == right else None
    if op == "-":
        return left if right == -left else None
    return None


def _constant(e: ir.Expr | None) -> float | None:
    """The value of `e` when it is the same for every face (a number, maybe negated)."""
    if isinstance(e, ir.Const):
        return e.value
    if isinstance(e, ir.Unary) and e.op == "-":
        inner = _constant(e.operand)
        return None if inner is None else -inner
    return None
