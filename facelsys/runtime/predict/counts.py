"""What the prediction counts: faces as groups (label, label arguments, degree) -> count, with
vertices and, when known, vertices by valence (`Counts`); the rows it answers
(`GenerationCounts`, `Prediction`) and their table."""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.runtime.paint import LABEL_ARGS

Group = tuple[int, tuple[float, ...], int]  # label, label args, degree


@dataclass
class Counts:
    """Faces per group, with vertex totals and, when known, vertices by valence."""

    groups: dict[Group, float] = field(default_factory=lambda: defaultdict(float))
    vertices: float = 0.0
    valence: dict[int, float] | None = None

    @property
    def faces(self) -> float:
        return sum(self.groups.values())


@dataclass(frozen=True)
class GenerationCounts:
    generation: int
    faces: float
    vertices: float
    edges: float
    faces_max: float
    per_label: dict[str, float]


@dataclass(frozen=True)
class Prediction:
    rows: tuple[GenerationCounts, ...]
    exact: bool
    notes: tuple[str, ...]
    after_finally: bool = False  # the last row counts the output, after `finally`
    expected_known: bool = True  # False: a guard could not be decided; only max faces holds
    topology_until: int = 0  # generations up to this one were counted on the real mesh
    exact_until: int = 0  # generations up to this one were counted exactly (inexact: later)
    bounded: bool = True  # False: max faces rests on estimated degrees or labels, no bound
    # Why the rows stop short, when the run is too much to count or to run ("generation 9
    # is more than the prediction can count ..."), or "": a budget check refuses it.
    unpredicted: str = ""
    # Paint lines whose paths named no face in the real run the prediction made.
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        extra = {"paint_warnings": list(self.warnings)} if self.warnings else {}
        return {
            "exact": self.exact,
            "notes": list(self.notes),
            "last_row_after_finally": self.after_finally,
            "expected_known": self.expected_known,
            "topology_until": self.topology_until,
            "exact_until": self.exact_until,
            "bounded": self.bounded,
            "unpredicted": self.unpredicted or None,
            "generations": [row.__dict__ for row in self.rows],
            **extra,
        }

    def table(self) -> str:
        lines = [f"{'gen':>4} {'faces':>14} {'max faces':>14} {'vertices':>14} {'edges':>14}"]
        for row in self.rows:
            faces, vertices, edges = (
                (_count(row.faces), _count(row.vertices), _count(row.edges))
                if self.expected_known or row.generation <= self.exact_until
                else ("?", "?", "?")
            )
            lines.append(
                f"{row.generation:>4} {faces:>14} {_count(row.faces_max):>14} "
                f"{vertices:>14} {edges:>14}"
            )
        if self.after_finally:
            lines.append(f"(generation {self.rows[-1].generation}: after the finally steps)")
        if self.topology_until:
            lines.append(f"(generations up to {self.topology_until} counted on the real mesh)")
        if not self.bounded:
            lines.append("(max faces is an estimate, not a bound: it rests on estimated counts)")
        if not self.exact and self.exact_until:
            lines.append(f"(generations up to {self.exact_until} counted exactly)")
        lines.append("exact" if self.exact else "inexact: " + "; ".join(self.notes))
        lines += [f"warning: {warning}" for warning in self.warnings]
        return "\n".join(lines)


def _count(value: float) -> str:
    if not math.isfinite(value):
        return "inf" if value > 0 else "?"
    return f"{value:,.0f}" if abs(value - round(value)) < 1e-6 else f"{value:,.1f}"


def initial_counts(mesh: PolyMesh) -> Counts:
    """Groups of the painted seed, and its vertices by valence."""
    counts = Counts(vertices=float(mesh.n_vertices))
    args = mesh.face_attrs.get(LABEL_ARGS, np.zeros((mesh.n_faces, 0)))
    if mesh.n_faces and args.shape[1] == 0:
        # No label arguments: one int64 key per face, (label, degree) in the same order as
        # the rows below (a 1-D sort, not np.unique over rows, which is 10x slower).
        span = np.int64(mesh.face_degree.max()) + 1
        keys = mesh.face_label.astype(np.int64) * span + mesh.face_degree
        found, tally = np.unique(keys, return_counts=True)
        for key, count in zip(found.tolist(), tally, strict=True):
            counts.groups[(key // int(span), (), key % int(span))] += count
    else:
        keys = np.column_stack([mesh.face_label, mesh.face_degree, args]) if mesh.n_faces else []
        rows, tally = np.unique(np.asarray(keys, dtype=np.float64), axis=0, return_counts=True)
        for row, count in zip(rows, tally, strict=True):
            counts.groups[(int(row[0]), tuple(float(v) for v in row[2:]), int(row[1]))] += count
    if mesh.topology.is_closed_manifold_edges:
        number = np.bincount(mesh.topology.vertex_valence)
        valence = np.flatnonzero(number)
        counts.valence = {int(k): float(number[k]) for k in valence}
    return counts


def generation_row(
    generation: int,
    expected: Counts,
    bound: Counts,
    euler: int,
    names: list[str],
    seed: PolyMesh,
) -> GenerationCounts:
    """One generation's row: expected counts, the bound's max faces, faces per label name
    (a label the seed mesh brought is named from it)."""
    per_label: dict[str, float] = defaultdict(float)
    for (label, _, _), count in expected.groups.items():
        name = names[label] if label < len(names) else seed.labels.names[label]
        per_label[name] += count
    faces = expected.faces
    return GenerationCounts(
        generation,
        faces,
        expected.vertices,
        expected.vertices + faces - euler,
        # Counts are whole: no rounding noise over a budget (and past 1.8e308, infinite).
        math.floor(bound.faces + 1e-6) if math.isfinite(bound.faces) else bound.faces,
        dict(per_label),
    )
