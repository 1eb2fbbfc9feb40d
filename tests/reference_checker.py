"""An independent, deliberately naive checker: plain Python sets, dicts and walks, no numpy
topology, no shared code with `facelsys`. The validator is tested against it."""

from __future__ import annotations

from collections import Counter, defaultdict


def topology_ok(n_vertices: int, faces: list[list[int]]) -> dict[str, bool]:
    """Verdicts of the combinatorial checks for a polygon soup given as vertex-index lists."""
    verdict: dict[str, bool] = {}
    verdict["face_degree"] = all(len(f) >= 3 for f in faces)
    verdict["repeated_vertex"] = all(len(set(f)) == len(f) for f in faces)
    used = {v for f in faces for v in f}
    verdict["unused_vertex"] = len(used) == n_vertices

    directed = Counter()
    undirected = Counter()
    for f in faces:
        for i, a in enumerate(f):
            b = f[(i + 1) % len(f)]
            directed[(a, b)] += 1
            undirected[frozenset((a, b))] += 1
    verdict["closed"] = all(n != 1 for n in undirected.values())
    verdict["edge_manifold"] = all(n <= 2 for n in undirected.values())
    verdict["oriented"] = all(
        not (undirected[frozenset(e)] == 2 and (directed[e] != 1 or directed[e[::-1]] != 1))
        for e in directed
    )

    # Vertex fans: the link of v is the set of edges (prev, next) of its faces; a manifold
    # vertex's link is a single cycle.
    if all(verdict[k] for k in ("closed", "edge_manifold", "oriented", "repeated_vertex")):
        link: dict[int, dict[int, int]] = defaultdict(dict)
        for f in faces:
            for i, v in enumerate(f):
                link[v][f[i - 1]] = f[(i + 1) % len(f)]
        fans_ok = True
        for successor in link.values():
            start = next(iter(successor))
            seen, cur = set(), start
            while cur not in seen and cur in successor:
                seen.add(cur)
                cur = successor[cur]
            fans_ok &= len(seen) == len(successor)
        verdict["vertex_manifold"] = fans_ok

    # Connectivity through shared edges (breadth-first over faces).
    faces_of_edge: dict[frozenset, list[int]] = defaultdict(list)
    for k, f in enumerate(faces):
        for i, a in enumerate(f):
            faces_of_edge[frozenset((a, f[(i + 1) % len(f)]))].append(k)
    seen_faces, frontier = {0}, [0]
    while frontier:
        k = frontier.pop()
        f = faces[k]
        for i, a in enumerate(f):
            for other in faces_of_edge[frozenset((a, f[(i + 1) % len(f)]))]:
                if other not in seen_faces:
                    seen_faces.add(other)
                    frontier.append(other)
    verdict["connected"] = len(seen_faces) == len(faces)
    return verdict


def euler_characteristic(faces: list[list[int]]) -> int:
    vertices = {v for f in faces for v in f}
    edges = {frozenset((a, f[(i + 1) % len(f)])) for f in faces for i, a in enumerate(f)}
    return len(vertices) - len(edges) + len(faces)
