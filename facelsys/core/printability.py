"""Is a valid mesh printable? Self-intersections, thin features, float32 safety, planarity.

The validator guarantees a closed oriented 2-manifold; a printer (and the slicer before it)
also needs the surface to be embedded — no face crossing or lying on another —, features no
smaller than it can lay down, coordinates that survive the float32 of STL and 3MF, and faces
flat enough that any triangulation of them is the same surface. Each finding names the faces
and, when the mesh carries provenance (`rule`, `generation` face attributes from a run), the
rules and generations that made them.

Lengths are in model units; `units` says what one model unit is (mm by default, as 3MF
assumes), so the report can also say them in millimetres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from facelsys.base.arrays import distinct
from facelsys.base.provenance import GENERATION, RULE
from facelsys.base.wording import plural
from facelsys.core.intersect import (
    FoundCap,
    Intersections,
    candidate_pairs,
    default_tolerance,
    self_intersections,
)
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate

UNITS_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
NON_PLANAR = 1e-3  # corner distance from the face's plane, relative to its mean edge length
ZERO_AREA = 1e-12  # area over perimeter squared: the validator's zero-area limit
# Findings that are facts about the shape rather than defects: bent faces print (as one of their
# triangulations) and every smoothed result has them. They are notes: the mesh is still
# printable, and only --strict (which refuses any finding) counts them.
ADVISORY_CHECKS = frozenset({"non_planar"})
LISTED = 100  # faces, pairs and regions a finding lists (its counts say how many in all)


@dataclass(frozen=True)
class ContactRegion:
    """Faces in contact with each other, joined through touching pairs (a connected group):
    how many faces and pairs, whether some pair lies flat on each other (coplanar contact:
    'flat contact'; else the faces cross or touch across: 'crossing'), its smallest face and
    its bounding box."""

    faces: int
    pairs: int
    flat: bool
    face: int
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    @property
    def kind(self) -> str:
        return "flat contact" if self.flat else "crossing"

    def to_dict(self) -> dict[str, Any]:
        return {
            "faces": self.faces,
            "pairs": self.pairs,
            "kind": self.kind,
            "face": self.face,
            "bbox": [list(self.lo), list(self.hi)],
        }


@dataclass(frozen=True)
class Finding:
    """One printability problem: which check, a sentence, and the faces at fault."""

    check: str
    message: str
    faces: np.ndarray
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    regions: tuple[ContactRegion, ...] = ()  # the largest LISTED, largest first
    region_count: int = 0

    @property
    def advisory(self) -> bool:
        """A note, not a defect (see ADVISORY_CHECKS)."""
        return self.check in ADVISORY_CHECKS

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "check": self.check,
            "kind": "note" if self.advisory else "defect",
            "message": self.message,
            "count": len(self.faces),
            "faces": self.faces[:LISTED].tolist(),
        }
        if len(self.pairs):
            out["pairs"] = self.pairs[:LISTED].tolist()
            out["pair_count"] = len(self.pairs)
        if self.region_count:
            out["regions"] = [r.to_dict() for r in self.regions]
            out["region_count"] = self.region_count
        return out


@dataclass(frozen=True)
class PrintabilityReport:
    """Findings (empty: printable as far as these checks go) and the measured extremes."""

    findings: tuple[Finding, ...]
    units: str
    min_feature: float | None
    min_edge_length: float
    min_wall_thickness: float | None  # only measured up to min_feature
    max_non_planarity: float
    complete: bool = True  # False: the self-intersection search stopped early (verdict, cap)

    @property
    def ok(self) -> bool:
        """Printable: no finding but notes."""
        return all(f.advisory for f in self.findings)

    @property
    def flawless(self) -> bool:
        """No finding at all, notes included: what --strict asks for."""
        return not self.findings

    @property
    def defects(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if not f.advisory)

    def to_dict(self) -> dict[str, Any]:
        return {
            "printable": self.ok,
            "notes": len(self.findings) - len(self.defects),
            "units": self.units,
            "min_feature": self.min_feature,
            "min_edge_length": self.min_edge_length,
            "min_wall_thickness": self.min_wall_thickness,
            "max_non_planarity": self.max_non_planarity,
            "complete": self.complete,
            "findings": [f.to_dict() for f in self.findings],
        }

    def lines(self) -> list[str]:
        """One line per defect (for warnings), or one saying the mesh is printable."""
        if self.ok:
            checked = f", features >= {self.min_feature:g} {self.units}" if self.min_feature else ""
            planar = ", planar faces" if self.flawless else ""
            notes = len(self.findings)
            noted = f" ({plural(notes, 'note')})" if notes else ""
            return [f"printable: no self-intersection, float32-safe{planar}{checked}{noted}"]
        return [f.message for f in self.defects]


def printability(
    mesh: PolyMesh,
    min_feature: float | None = None,
    units: str = "mm",
    rule_sources: Sequence[str] | None = None,
    verdict: bool = False,
    most: int | None = None,
) -> PrintabilityReport:
    """Every printability check on a valid mesh. `min_feature` (model units) turns on the
    short-edge and thin-wall checks; `rule_sources[k]` names rule k in messages. With
    `verdict` (what --strict and fuzz ask: printable or not), the self-intersection search,
    the costly check, stops at its first pair (the same pair on every run); with `most`, once
    it has about that many touching triangle pairs (a report that stays bounded in time
    where millions of faces touch: it then says "at least")."""
    if units not in UNITS_MM:
        raise ValueError(f"unknown unit {units!r}; use one of {', '.join(UNITS_MM)}")
    findings: list[Finding] = []
    cap = None if most is None else FoundCap(most)
    triangulated = triangulate(mesh)  # once, for the search, the walls and the float32 check
    hits = self_intersections(mesh, first=verdict, cap=cap, triangulated=triangulated)
    cut = cap is not None and cap.cut
    if len(hits):
        findings.append(_intersection_finding(mesh, hits, rule_sources, verdict, cut))

    # the shortest edge from the validator's reductions: no per-corner array unless asked
    min_edge = mesh.solid_measures.shortest_edge if mesh.n_corners else 0.0
    thickness = None
    if min_feature is not None:
        short = mesh.corner_edge_lengths < min_feature
        if np.any(short):
            faces = distinct(mesh.topology.corner_face[short])
            findings.append(
                Finding(
                    "short_edge",
                    f"{plural(len(distinct(mesh.topology.edge_of_corner[short])), 'edge')} "
                    f"shorter than {_length(min_feature, units)} "
                    f"(shortest {_length(min_edge, units)}, in face {faces[0]}"
                    f"{_provenance(mesh, faces, rule_sources)})",
                    faces,
                )
            )
        walls = wall_thickness(mesh, min_feature, triangulated)
        thin = np.flatnonzero(walls < min_feature)
        if len(thin):
            thickness = float(walls[thin].min())
            worst = int(thin[np.argmin(walls[thin])])
            findings.append(
                Finding(
                    "thin_wall",
                    f"{plural(len(thin), 'face')} on walls thinner than "
                    f"{_length(min_feature, units)} "
                    f"(thinnest {_length(thickness, units)} behind face {worst}"
                    f"{_provenance(mesh, thin, rule_sources)})",
                    thin,
                )
            )

    collapsed = float32_collapse(mesh, triangulated)
    if len(collapsed):
        findings.append(
            Finding(
                "float32",
                f"{len(collapsed)} faces lose an edge, vanish, flip or overflow when "
                "coordinates are rounded to float32 as STL and 3MF store them "
                f"(e.g. face {collapsed[0]}"
                f"{_provenance(mesh, collapsed, rule_sources)})",
                collapsed,
            )
        )

    deviation = non_planarity(mesh)
    bent = np.flatnonzero(deviation > NON_PLANAR)
    if len(bent):
        worst = int(bent[np.argmax(deviation[bent])])
        findings.append(
            Finding(
                "non_planar",
                f"{len(bent)} faces are not planar (up to {deviation[worst]:.2%} of their "
                f"size off their plane, face {worst}{_provenance(mesh, bent, rule_sources)}); "
                "printers get one of their triangulations",
                bent,
            )
        )
    return PrintabilityReport(
        tuple(findings),
        units,
        min_feature,
        min_edge,
        thickness,
        float(deviation.max()) if len(deviation) else 0.0,
        not (verdict and len(hits)) and not cut,
    )


def _intersection_finding(
    mesh: PolyMesh,
    hits: Intersections,
    rule_sources: Sequence[str] | None,
    verdict: bool,
    cut: bool = False,
) -> Finding:
    """The self-intersection finding: how many pairs, grouped in regions of faces in contact
    (largest first), each flat contact or crossing; or, for a verdict, the first pair."""
    a, b = hits.pairs[0]
    provenance = _provenance(mesh, hits.faces, rule_sources)
    if verdict:
        message = (
            f"faces {a} and {b} intersect or touch{provenance} (the search stopped at this "
            "first pair)"
        )
        return Finding("self_intersection", message, hits.faces, hits.pairs)
    from facelsys.core import intersect_kernels as kernels  # lazy: numba, ~0.3 s to import

    label, faces, _, flat, box, smallest = kernels.contact_regions(
        mesh.n_faces,
        hits.triangle_pairs,
        hits.kinds,
        hits.triangle_face,
        hits.triangles,
        np.ascontiguousarray(mesh.vertices, dtype=np.float64),
    )
    # pairs of faces per region, as the finding counts them (not the triangle pairs)
    pairs = np.bincount(label[hits.pairs[:, 0]], minlength=len(faces))
    largest = np.argsort(-faces, kind="stable")[:LISTED]
    regions = tuple(
        ContactRegion(
            int(faces[r]),
            int(pairs[r]),
            bool(flat[r]),
            int(smallest[r]),
            tuple(float(x) for x in box[r, :3]),
            tuple(float(x) for x in box[r, 3:]),
        )
        for r in largest.tolist()
    )
    top, count = regions[0], len(faces)
    example = f"e.g. faces {a} and {b}{provenance}"
    if count == 1:
        grouped = f"in one region ({top.kind}; {example})"
    else:
        where = ", ".join(f"{(lo + hi) / 2:.4g}" for lo, hi in zip(top.lo, top.hi, strict=True))
        grouped = (
            f"in {count:,} regions (largest {top.faces:,} faces, {top.kind}, around ({where}); "
            f"{example})"
        )
    message = f"{len(hits.pairs):,} pairs of faces intersect or touch {grouped}"
    if cut:  # the search stopped at its cap: these are some of the pairs, not all
        message = (
            f"at least {message} (the search stopped there, with so many in contact; "
            "--printability finds them all)"
        )
    return Finding("self_intersection", message, hits.faces, hits.pairs, regions, count)


def _length(value: float, units: str) -> str:
    text = f"{value:.4g} {units}"
    return text if units == "mm" else f"{text} ({value * UNITS_MM[units]:.4g} mm)"


def _provenance(mesh: PolyMesh, faces: np.ndarray, rule_sources: Sequence[str] | None) -> str:
    """'; made by the rule at f.flsys:3 (generation 2), ...' for the faces' rules, or ''."""
    if RULE not in mesh.face_attrs or len(faces) == 0:
        return ""
    rules = mesh.face_attrs[RULE][faces]
    generations = mesh.face_attrs.get(GENERATION)
    made = generations[faces] if generations is not None else np.zeros(len(faces), np.int32)
    parts = []
    for rule in np.unique(rules).tolist():
        mine = rules == rule
        if rule < 0 and np.all(made[mine] == 0):
            parts.append("the seed")
            continue
        # Rule -1 after generation 0: a global scheme (remeshing) made the face.
        name = "a global scheme" if rule < 0 else _rule_name(rule, rule_sources)
        if generations is not None:
            gens = np.unique(made[mine]).tolist()
            name += f" (generation{'s' if len(gens) > 1 else ''} {_ranges(gens)})"
        parts.append(name)
    return "; made by " + ", ".join(parts[:6]) + (", ..." if len(parts) > 6 else "")


def _rule_name(rule: int, rule_sources: Sequence[str] | None) -> str:
    if rule_sources is not None and rule < len(rule_sources):
        return f"the rule at {rule_sources[rule]}"
    return f"rule {rule}"


def _ranges(values: list[int]) -> str:
    return ", ".join(str(v) for v in values[:5]) + (", ..." if len(values) > 5 else "")


def wall_thickness(
    mesh: PolyMesh, reach: float, triangulated: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """(F,) distance from each face's centroid, along its inward normal, to the nearest other
    face — where that is closer than `reach`; inf elsewhere. One segment per face, joined
    with the triangles by the detector's grid. `triangulated`: `triangulate(mesh)`, when the
    caller has it."""

    triangles, tri_face = triangulate(mesh) if triangulated is None else triangulated
    corners = mesh.vertices[triangles]
    start = mesh.face_centroids
    end = start - mesh.face_normals * reach
    t_lo, t_hi = corners.min(axis=1), corners.max(axis=1)
    s_lo, s_hi = np.minimum(start, end), np.maximum(start, end)
    tol = default_tolerance(mesh.vertices)
    boxes = np.concatenate([np.concatenate([t_lo, s_lo]), np.concatenate([t_hi, s_hi])], axis=1)
    boxes[:, :3] -= tol
    boxes[:, 3:] += tol
    n_tris = len(triangles)
    query = np.zeros(len(boxes), dtype=bool)
    query[n_tris:] = True
    out = np.full(mesh.n_faces, np.inf)
    for a, b in candidate_pairs(boxes, np.ones(len(boxes), dtype=bool), query, among_query=False):
        seg, tri = np.where(a >= n_tris, a, b) - n_tris, np.where(a >= n_tris, b, a)
        keep = tri_face[tri] != seg
        seg, tri = seg[keep], tri[keep]
        t = _segment_hits(start[seg], end[seg], corners[tri])
        hit = np.isfinite(t)
        np.minimum.at(out, seg[hit], t[hit] * reach)
    return out


def _segment_hits(p: np.ndarray, q: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(P,) where segment p-q meets the triangle (fraction of its length), inf where not
    (Möller-Trumbore)."""
    d = q - p
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    h = np.cross(d, e2)
    det = np.einsum("px,px->p", e1, h)
    ok = np.abs(det) > 1e-300
    det = np.where(ok, det, 1.0)
    s = p - tri[:, 0]
    u = np.einsum("px,px->p", s, h) / det
    qv = np.cross(s, e1)
    v = np.einsum("px,px->p", d, qv) / det
    t = np.einsum("px,px->p", e2, qv) / det
    eps = 1e-9
    inside = ok & (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps) & (t > eps) & (t <= 1)
    return np.where(inside, t, np.inf)


def float32_collapse(
    mesh: PolyMesh, triangulated: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Sorted ids of faces with a triangle that, coordinates rounded to float32, loses an edge
    (two corners land on one point), gets no area (the validator's zero-area limit), turns
    over (its normal reverses) or overflows (a coordinate beyond float32's range).
    `triangulated`: `triangulate(mesh)`, when the caller has it."""
    from facelsys.core import printability_kernels as kernels  # lazy: numba, ~0.3 s to import

    triangles, tri_face = triangulate(mesh) if triangulated is None else triangulated
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    bad = kernels.float32_flags(vertices, np.ascontiguousarray(triangles), ZERO_AREA)
    return distinct(tri_face[bad])


def non_planarity(mesh: PolyMesh) -> np.ndarray:
    """(F,) largest distance of a face's corners from its plane (Newell normal through the
    centroid), relative to its mean edge length; 0 for triangles (to rounding)."""
    from facelsys.core import printability_kernels as kernels  # lazy: numba, ~0.3 s to import

    return kernels.plane_deviation(
        np.ascontiguousarray(mesh.vertices, dtype=np.float64),
        mesh.face_offsets,
        mesh.corner_vertex,
        mesh.face_centroids,
        mesh.face_normals,
        mesh.face_sizes,
    )
