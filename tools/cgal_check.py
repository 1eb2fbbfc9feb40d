"""Issue 19's check: the printability report's full self-intersection search on a held-back
result of about 5M faces, compared with CGAL's exact answer on sample boxes.

Run from the repository root (libigl with its CGAL module in a folder of its own, GPL, so never
a dependency: `pip install --target /tmp/bench-peers libigl`):

    python tools/cgal_check.py --peer-path /tmp/bench-peers [--samples 40] [--seed 19]

The program (PROGRAM below, written here, not an example nor bench_run.py's): a cube made a
planar 256 x 256 grid on each side by eight non-smoothing Catmull-Clark steps (393,216 quads,
every one flat, so neighbouring walls are exactly where the arithmetic puts them), then every
quad extruded three times over (`repeat: 3`: 13 faces a quad, 5,111,808 faces, 10.2M
triangles), by the cube side it is on:
- top (Fin): straight walls, scale 1, so the walls of neighbouring extrusions stand on their
  shared edge face to face: flat contact, millions of coplanar pairs (fold-overs of edge
  neighbours, overlaps of triangles two quads apart whose cap corners coincide but are not
  shared);
- +x (Twist): twisted 20 degrees a step at scale 1: the non-planar walls of neighbours cross;
- -x and +y (Pit): negative extrusions widening 1.25 a step: neighbouring pits cross under the
  surface, and near the cube's edges they poke out through the next side;
- -y and -z (Clean): tapering towers (scale 0.8): nothing touches in the middle of those sides.
So the samples meet every kind the report knows: crossing, coplanar contact, contact at
coincident (distinct) vertices, and clean areas.

What it does: runs `facelsys.core.intersect.self_intersections(mesh)` without a cap (every
triangle pair; the time and counts printed), then draws `--samples` boxes (seeded; 40 % centred
on a found pair, 40 % on a random point of the surface, area-weighted, 20 % in clean areas:
boxes none of whose triangles is in a pair found), each holding about `--triangles` triangles
(every triangle whose bounding box overlaps the box). CGAL
(`igl.copyleft.cgal.remesh_self_intersections(V, F, detect_only=True)`) runs on each box's
triangles with their vertices, and its pairs are compared with facelsys's pairs that have both
triangles in the box.

Neighbours, handled alike on both sides: facelsys ignores the contact of two triangles at what
they share by vertex id (the shared vertex; the shared edge, unless they fold over). CGAL
(libigl's SelfIntersectMesh) counts as shared every vertex shared by id *or by position*: it
reports a pair sharing two vertices only if the two are coplanar and overlap, a pair sharing
one only if an edge opposite it meets the other triangle, and never two triangles at the same
three positions. So a pair facelsys reports and CGAL does not is explained when its exact
distance is within facelsys's tolerance (1e-10 of the diagonal), where the distance is taken
beyond what the two share by id, computed here in exact rationals (fractions.Fraction; every
double is one), independently of both: 0 if an edge of one meets the other (exact orientation
tests), else the least of the vertex-triangle and edge-edge distances. Pairs touching only at
coincident vertices (distinct ids, one position: a pinch) are real contact at distance 0 that
CGAL leaves out by design, and are counted apart. A pair CGAL reports and facelsys does not is
a miss; a facelsys pair farther than the tolerance is a false positive: both are printed
loudly, with the triangles' coordinates, and the exit code is 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

PROGRAM = """
# tools/cgal_check.py's held-back program: flat contact, crossings and clean areas at 5.1M faces.
seed cube
generations 1
label Grid #c8c8c8
label Fin #2864ff
label Twist #e03c28
label Pit #2b2b2b
label Clean #28c864
paint Grid
at 1 { catmull_clark times 8 rules }
rule Grid when center.z > 0.45 -> extrude(height: 0.3 * size, repeat: 3) { top: Fin }
rule Grid when center.x > 0.45 -> extrude(height: 0.4 * size, twist: 20, repeat: 3) { top: Twist }
rule Grid when center.x < -0.45 or center.y > 0.45 ->
    extrude(height: -0.6 * size, scale: 1.25, repeat: 3) { top: Pit }
rule Grid -> extrude(height: 0.3 * size, scale: 0.8, repeat: 3) { top: Clean }
"""

SHOWN = 3  # explained pairs printed per sample (all misses and false positives are)


# -- the result and facelsys's search -------------------------------------------------------


def build():
    """PROGRAM's result, run through the driver (`facelsys.generate`, as `facelsys run`)."""
    from facelsys.driver.api import generate

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "held_back.flsys"
        path.write_text(PROGRAM)
        return generate(path, max_faces=None, validate=False)


# -- exact geometry (Fractions: every double is a rational) ---------------------------------

Point = tuple[Fraction, Fraction, Fraction]


def _sub(a: Point, b: Point) -> Point:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a: Point, b: Point) -> Fraction:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Point, b: Point) -> Point:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _orient(a: Point, b: Point, c: Point, d: Point) -> Fraction:
    """Six times the signed volume of abcd (exact)."""
    return _dot(_cross(_sub(b, a), _sub(c, a)), _sub(d, a))


def _sign(x: Fraction) -> int:
    return (x > 0) - (x < 0)


def _drop(p: Point, axis: int) -> tuple[Fraction, Fraction]:
    """p in the plane of the other two axes (a projection that keeps a non-degenerate
    triangle non-degenerate when `axis` is its normal's largest component)."""
    return (p[1], p[2]) if axis == 0 else (p[0], p[2]) if axis == 1 else (p[0], p[1])


def _orient2(a, b, c) -> Fraction:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_segment2(a, b, p) -> bool:
    """p, collinear with ab, lies on the closed segment ab."""
    return min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def _segments_meet2(p, q, a, b) -> bool:
    d1, d2 = _sign(_orient2(a, b, p)), _sign(_orient2(a, b, q))
    d3, d4 = _sign(_orient2(p, q, a)), _sign(_orient2(p, q, b))
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    return (
        (d1 == 0 and _on_segment2(a, b, p))
        or (d2 == 0 and _on_segment2(a, b, q))
        or (d3 == 0 and _on_segment2(p, q, a))
        or (d4 == 0 and _on_segment2(p, q, b))
    )


def _inside2(a, b, c, p) -> bool:
    s = {_sign(_orient2(a, b, p)), _sign(_orient2(b, c, p)), _sign(_orient2(c, a, p))}
    return not (1 in s and -1 in s)


def segment_meets_triangle(p: Point, q: Point, tri: tuple[Point, Point, Point]) -> bool:
    """The closed segment pq and the closed (non-degenerate) triangle share a point."""
    a, b, c = tri
    dp, dq = _sign(_orient(a, b, c, p)), _sign(_orient(a, b, c, q))
    if dp * dq > 0:
        return False
    if dp == 0 and dq == 0:  # in the triangle's plane: a 2D question
        n = _cross(_sub(b, a), _sub(c, a))
        axis = max(range(3), key=lambda k: abs(n[k]))
        a2, b2, c2, p2, q2 = (_drop(v, axis) for v in (a, b, c, p, q))
        if _inside2(a2, b2, c2, p2) or _inside2(a2, b2, c2, q2):
            return True
        return any(_segments_meet2(p2, q2, u, v) for u, v in ((a2, b2), (b2, c2), (c2, a2)))
    # pq crosses (or ends on) the plane: the line pq passes through the triangle iff it sees
    # the triangle's edges all turning one way.
    s = {_sign(_orient(p, q, a, b)), _sign(_orient(p, q, b, c)), _sign(_orient(p, q, c, a))}
    return not (1 in s and -1 in s)


def _point_segment2(p: Point, a: Point, b: Point) -> Fraction:
    """Squared distance from p to the segment ab."""
    ab = _sub(b, a)
    t = _dot(_sub(p, a), ab) / _dot(ab, ab)
    t = min(max(t, Fraction(0)), Fraction(1))
    d = _sub(p, (a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]))
    return _dot(d, d)


def _segment_segment2(p: Point, q: Point, a: Point, b: Point) -> Fraction:
    """Squared distance between the segments pq and ab: the least of the endpoint cases and,
    where both closest points are inside, the interior one."""
    best = min(
        _point_segment2(p, a, b),
        _point_segment2(q, a, b),
        _point_segment2(a, p, q),
        _point_segment2(b, p, q),
    )
    u, v, w = _sub(q, p), _sub(b, a), _sub(p, a)
    uu, uv, vv, uw, vw = _dot(u, u), _dot(u, v), _dot(v, v), _dot(u, w), _dot(v, w)
    den = uu * vv - uv * uv
    if den > 0:
        s, t = (uv * vw - vv * uw) / den, (uu * vw - uv * uw) / den
        if 0 <= s <= 1 and 0 <= t <= 1:
            d = _sub((p[0] + s * u[0], p[1] + s * u[1], p[2] + s * u[2]), a)
            d = _sub(d, (t * v[0], t * v[1], t * v[2]))
            best = min(best, _dot(d, d))
    return best


def _point_triangle2(p: Point, tri: tuple[Point, Point, Point]) -> Fraction:
    """Squared distance from p to the closed triangle."""
    a, b, c = tri
    n = _cross(_sub(b, a), _sub(c, a))
    h = _dot(_sub(p, a), n)
    nn = _dot(n, n)
    foot = tuple(p[k] - h * n[k] / nn for k in range(3))
    edges = ((a, b), (b, c), (c, a))
    if all(_dot(_cross(_sub(v, u), _sub(foot, u)), n) >= 0 for u, v in edges):
        return h * h / nn
    return min(_point_segment2(p, u, v) for u, v in edges)


def segment_triangle2(p: Point, q: Point, tri: tuple[Point, Point, Point]) -> Fraction:
    """Squared distance between a segment and a closed triangle."""
    if segment_meets_triangle(p, q, tri):
        return Fraction(0)
    a, b, c = tri
    return min(
        _point_triangle2(p, tri),
        _point_triangle2(q, tri),
        *(_segment_segment2(p, q, u, v) for u, v in ((a, b), (b, c), (c, a))),
    )


def triangle_triangle2(s: tuple[Point, Point, Point], t: tuple[Point, Point, Point]) -> Fraction:
    """Squared distance between two closed triangles: 0 if an edge of one meets the other,
    else the least vertex-triangle or edge-edge distance (where disjoint triangles are
    nearest)."""
    edges_s = ((s[0], s[1]), (s[1], s[2]), (s[2], s[0]))
    edges_t = ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))
    if any(segment_meets_triangle(p, q, t) for p, q in edges_s) or any(
        segment_meets_triangle(p, q, s) for p, q in edges_t
    ):
        return Fraction(0)
    return min(
        *(_point_triangle2(p, t) for p in s),
        *(_point_triangle2(p, s) for p in t),
        *(_segment_segment2(p, q, a, b) for p, q in edges_s for a, b in edges_t),
    )


def beyond_shared2(ids_a, ids_b, pa: tuple, pb: tuple) -> Fraction:
    """Squared distance between two triangles beyond what they share by vertex id: for one
    shared vertex, how near the edge opposite it in either comes to the other triangle (the
    two meet beyond the vertex iff one of those edges meets the other); for a shared edge,
    how near they come to folding over it: the opposite vertex of either to the other
    triangle, and the two pairs of unshared edges (coplanar neighbours overlap iff one of
    those touches); for none, the plain distance."""
    shared = [(i, ids_b.index(v)) for i, v in enumerate(ids_a) if v in ids_b]
    if not shared:
        return triangle_triangle2(pa, pb)
    if len(shared) == 1:
        i, j = shared[0]
        return min(
            segment_triangle2(pa[(i + 1) % 3], pa[(i + 2) % 3], pb),
            segment_triangle2(pb[(j + 1) % 3], pb[(j + 2) % 3], pa),
        )
    (i0, j0), (i1, j1) = shared[:2]
    ka, kb = 3 - i0 - i1, 3 - j0 - j1  # the opposite corners
    return min(
        _point_triangle2(pa[ka], pb),
        _point_triangle2(pb[kb], pa),
        _segment_segment2(pa[i1], pa[ka], pb[j0], pb[kb]),
        _segment_segment2(pa[i0], pa[ka], pb[j1], pb[kb]),
    )


# -- samples ---------------------------------------------------------------------------------


@dataclass
class Sample:
    kind: str
    centre: np.ndarray
    triangles: int = 0
    cgal: int = 0
    facelsys: int = 0
    both: int = 0
    only_cgal: int = 0
    only_facelsys: int = 0
    coincident: int = 0  # of only_facelsys: touching at coincident, distinct vertices
    farthest: float = 0.0  # exact distance (beyond what is shared) of the farthest only-facelsys
    false_positive: int = 0
    seconds: float = 0.0


class Boxes:
    """The triangles' boxes and centroids, and the boxes drawn around chosen centres."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, target: int):
        corners = vertices[triangles]
        self.lo, self.hi = corners.min(axis=1), corners.max(axis=1)
        self.centroid = corners.mean(axis=1)
        self.area = 0.5 * np.linalg.norm(
            np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
        )
        self.target = target

    def around(self, centre: np.ndarray) -> np.ndarray:
        """Ids of the triangles whose boxes overlap the cube around `centre` that holds the
        `target` nearest centroids (Chebyshev distance)."""
        reach = np.abs(self.centroid - centre).max(axis=1)
        r = float(np.partition(reach, self.target)[self.target])
        lo, hi = centre - r, centre + r
        return np.flatnonzero(np.all((self.lo <= hi) & (self.hi >= lo), axis=1))


def cgal_pairs(cgal, vertices: np.ndarray, triangles: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """CGAL's intersecting pairs among triangles `ids`, as sorted keys of global ids."""
    used, local = np.unique(triangles[ids], return_inverse=True)
    sub_v = np.ascontiguousarray(vertices[used])
    sub_f = np.ascontiguousarray(local.reshape(-1, 3).astype(np.int64))
    found = np.asarray(cgal.remesh_self_intersections(sub_v, sub_f, detect_only=True)[2])
    pairs = np.sort(ids[found.reshape(-1, 2).astype(np.int64)], axis=1)
    return np.unique(pairs[:, 0] * np.int64(len(triangles)) + pairs[:, 1])


def load() -> str:
    """The 1-minute load average (other engineers share the machine)."""
    return Path("/proc/loadavg").read_text().split()[0]


def fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(repr(float(x)) for x in p) + ")"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--peer-path", action="append", default=[], metavar="DIR")
    parser.add_argument("--samples", type=int, default=40, help="boxes compared (default 40)")
    parser.add_argument("--triangles", type=int, default=3000, help="triangles a box, about")
    parser.add_argument("--seed", type=int, default=19, help="seed of the boxes drawn")
    args = parser.parse_args(argv)
    if not 1 <= args.samples <= 10_000 or not 10 <= args.triangles <= 200_000:
        parser.error("--samples must be 1..10000 and --triangles 10..200000")
    sys.stdout.reconfigure(line_buffering=True)  # progress shows when piped to a file
    sys.path.insert(0, str(ROOT))
    sys.path.extend(args.peer_path)
    try:
        from igl.copyleft import cgal
    except ImportError:
        print(
            "cgal_check: needs libigl's CGAL module: pip install --target DIR libigl, then "
            "--peer-path DIR",
            file=sys.stderr,
        )
        return 2
    from facelsys.core.intersect import FLAT, self_intersections

    print(f"load {load()}, {os.cpu_count()} cores")
    start = time.perf_counter()
    mesh = build()
    print(
        f"built the held-back result: {mesh.n_faces:,} faces in {time.perf_counter() - start:.1f} s"
    )
    start = time.perf_counter()
    found = self_intersections(mesh)
    search = time.perf_counter() - start
    vertices, triangles = mesh.vertices, found.triangles
    n = len(triangles)
    pairs = found.triangle_pairs
    flat = int(np.count_nonzero(found.kinds == FLAT))
    print(
        f"facelsys full search (no cap): {search:.1f} s, {n:,} triangles, {len(pairs):,} "
        f"triangle pairs ({flat:,} flat, {len(pairs) - flat:,} crossing), {len(found):,} "
        f"face pairs, {len(found.faces):,} faces; load {load()}"
    )
    tol = Fraction(found.tolerance)
    keys = np.sort(pairs, axis=1)
    keys = np.unique(keys[:, 0] * np.int64(n) + keys[:, 1])
    first, second = keys // n, keys % n
    flagged = np.zeros(n, dtype=bool)
    flagged[pairs.reshape(-1)] = True
    boxes = Boxes(vertices, triangles, args.triangles)
    rng = np.random.default_rng(args.seed)
    n_pair = round(0.4 * args.samples)
    n_clean = round(0.2 * args.samples)
    kinds = ["pair"] * n_pair + ["surface"] * (args.samples - n_pair - n_clean)
    kinds += ["clean"] * n_clean
    weights = boxes.area / boxes.area.sum()
    clean_pool = np.flatnonzero(~flagged)
    samples: list[Sample] = []
    exact = {}  # vertex id -> exact point

    def point(v: int) -> Point:
        if v not in exact:
            exact[v] = tuple(Fraction(float(x)) for x in vertices[v])
        return exact[v]

    print(
        f"\n{len(kinds)} samples of about {args.triangles:,} triangles each (seed {args.seed}); "
        f"tolerance {float(tol):.3g}"
    )
    for number, kind in enumerate(kinds):
        tries = 0
        while True:
            if kind == "pair":
                t = int(pairs[rng.integers(len(pairs)), 0]) if len(pairs) else int(rng.integers(n))
            elif kind == "surface":
                t = int(rng.choice(n, p=weights))
            else:
                t = int(clean_pool[rng.integers(len(clean_pool))])
            ids = boxes.around(boxes.centroid[t])
            tries += 1  # a clean box: none of its triangles in any pair found
            if kind != "clean" or not flagged[ids].any() or tries >= 200:
                break
        in_box = np.zeros(n, dtype=bool)
        in_box[ids] = True
        mine = keys[in_box[first] & in_box[second]]
        sample = Sample(kind, boxes.centroid[t], len(ids))
        clock = time.perf_counter()
        theirs = cgal_pairs(cgal, vertices, triangles, ids)
        sample.cgal, sample.facelsys = len(theirs), len(mine)
        sample.both = len(np.intersect1d(theirs, mine, assume_unique=True))
        missed = np.setdiff1d(theirs, mine, assume_unique=True)
        extra = np.setdiff1d(mine, theirs, assume_unique=True)
        sample.only_cgal, sample.only_facelsys = len(missed), len(extra)
        print(
            f"[{number + 1}/{len(kinds)}] {kind} box at {fmt(sample.centre)}: {len(ids):,} "
            f"triangles, CGAL {sample.cgal:,}, facelsys {sample.facelsys:,}, both "
            f"{sample.both:,}, only CGAL {sample.only_cgal:,}, only facelsys "
            f"{sample.only_facelsys:,}"
        )
        for key in missed.tolist():
            i, j = divmod(key, n)
            print(f"  MISS: triangles {i} and {j} intersect (CGAL), facelsys did not report them")
            for t_id in (i, j):
                print(f"    {t_id}: {[fmt(vertices[v]) for v in triangles[t_id]]}")
        shown = 0
        for key in extra.tolist():
            i, j = divmod(key, n)
            ids_a, ids_b = triangles[i].tolist(), triangles[j].tolist()
            pa = tuple(point(v) for v in ids_a)
            pb = tuple(point(v) for v in ids_b)
            own_a = {pa[k] for k in range(3) if ids_a[k] not in ids_b}
            own_b = {pb[k] for k in range(3) if ids_b[k] not in ids_a}
            coincident = bool(own_a & own_b)  # a common point beyond the shared: distance 0
            d2 = Fraction(0) if coincident else beyond_shared2(ids_a, ids_b, pa, pb)
            distance = float(d2) ** 0.5
            sample.coincident += coincident
            sample.farthest = max(sample.farthest, distance)
            if d2 > tol * tol:
                sample.false_positive += 1
                print(
                    f"  FALSE POSITIVE: triangles {i} and {j} are {distance:.6g} apart "
                    f"({distance / float(tol):.3g} x the tolerance)"
                )
                for t_id in (i, j):
                    print(f"    {t_id}: {[fmt(vertices[v]) for v in triangles[t_id]]}")
            elif shown < SHOWN:
                shown += 1
                what = "coincident vertices, " if coincident else ""
                print(
                    f"  within tolerance: {i}, {j}: {what}exact distance {distance:.3g} "
                    f"(squared {d2.numerator:.3g}/{d2.denominator:.3g})"
                    if d2
                    else f"  within tolerance: {i}, {j}: {what}exact distance 0"
                )
        sample.seconds = time.perf_counter() - clock
        if len(extra):
            print(
                f"  only facelsys: {sample.coincident:,} touch at coincident vertices, the "
                f"farthest of the rest {sample.farthest:.3g} apart (exact); "
                f"{sample.seconds:.1f} s"
            )
        samples.append(sample)
    return summary(samples, search, float(tol))


def summary(samples: list[Sample], search: float, tol: float) -> int:
    """The table by kind of box, the totals, and the verdict (exit code)."""
    print(
        "\nkind     boxes  triangles   CGAL  facelsys    both  only CGAL  only facelsys  "
        "(coincident)  farthest  false pos.  seconds"
    )
    groups = {k: [s for s in samples if s.kind == k] for k in ("pair", "surface", "clean")}
    groups["all"] = samples
    for kind, group in groups.items():
        if not group:
            continue

        def total(name: str, group: list[Sample] = group) -> int:
            return sum(getattr(s, name) for s in group)

        far = max(s.farthest for s in group)
        print(
            f"{kind:8} {len(group):5} {total('triangles'):10,} {total('cgal'):6,} "
            f"{total('facelsys'):9,} {total('both'):7,} {total('only_cgal'):10,} "
            f"{total('only_facelsys'):14,} {total('coincident'):13,} {far:9.2g} "
            f"{total('false_positive'):11,} {sum(s.seconds for s in group):8.1f}"
        )
    misses = sum(s.only_cgal for s in samples)
    false = sum(s.false_positive for s in samples)
    print(
        f"\nfull search {search:.1f} s; tolerance {tol:.3g}; {len(samples)} boxes; "
        f"{sum(s.cgal + s.only_facelsys for s in samples):,} pairs compared; "
        f"{misses} misses, {false} false positives"
    )
    if misses or false:
        print("FAIL: facelsys and CGAL disagree beyond the tolerance (see MISS / FALSE POSITIVE)")
        return 1
    print(
        "OK: every pair CGAL finds, facelsys finds; every other pair facelsys finds is "
        "within the tolerance"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
