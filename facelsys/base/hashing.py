"""Counter-based random numbers: a hash of (seed, face lineage, generation, ...) per face.

A face's random draws depend only on who it is (its lineage: the chain of rules and role
indices that made it from a seed face), never on its position in the arrays, so results are
reproducible bit for bit whatever the face order. SplitMix64's finaliser mixes each part in.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from typing import Any

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64's output function on a uint64 array (wrapping arithmetic, in place on one
    temporary)."""
    z = np.add(np.asarray(x, dtype=np.uint64), _GOLDEN)
    z ^= z >> np.uint64(30)
    z *= _M1
    z ^= z >> np.uint64(27)
    z *= _M2
    z ^= z >> np.uint64(31)
    return z


def hash_parts(*parts: Any) -> np.ndarray:
    """A uint64 hash of the parts, broadcast elementwise (ints or integer arrays)."""
    h = np.uint64(0x853C49E6748FEA9B)
    with np.errstate(over="ignore"):
        for part in parts:
            value = np.asarray(part)
            if value.dtype != np.uint64:
                value = value.astype(np.int64).view(np.uint64)
            h = splitmix64(h ^ value)
    return np.asarray(h, dtype=np.uint64)


def uniform(*parts: Any) -> np.ndarray:
    """Floats in [0, 1) from the hash of the parts (53 random bits each)."""
    return (hash_parts(*parts) >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def seed_lineage(n_faces: int) -> np.ndarray:
    """Lineage ids of the faces of a seed or imported mesh: a hash of the face index."""
    return hash_parts(np.arange(n_faces, dtype=np.int64), 0x5EED)


def geometric_lineage(
    vertices: np.ndarray, face_offsets: np.ndarray, corner_vertex: np.ndarray
) -> np.ndarray:
    """Lineage ids of an imported mesh's faces from what they are, not where they are: a hash
    of each face's corner positions in cyclic order, read from its smallest-hashed corner. So a
    seed whose faces (or vertices) another tool renumbered, or whose faces start at another
    corner, draws the same random numbers face for face."""
    positions = np.ascontiguousarray(vertices, dtype=np.float64) + 0.0  # -0.0 as 0.0
    bits = positions.view(np.uint64).reshape(-1, 3)
    vertex_hash = hash_parts(bits[:, 0], bits[:, 1], bits[:, 2])
    corner_hash = vertex_hash[corner_vertex]
    degree = np.diff(face_offsets)
    face = np.repeat(np.arange(len(degree), dtype=np.int64), degree)
    index = np.arange(len(corner_vertex), dtype=np.int64) - face_offsets[face]
    # where each face's smallest corner hash sits: sort by (face, hash), take each face's first
    order = np.lexsort((corner_hash, face))
    start = index[order[face_offsets[:-1][degree > 0]]]
    first = np.zeros(len(degree), dtype=np.int64)
    first[degree > 0] = start
    position = (index - first[face]) % np.maximum(degree[face], 1)
    mixed = hash_parts(corner_hash, position)
    total = np.zeros(len(degree), dtype=np.uint64)
    with np.errstate(over="ignore"):
        np.add.at(total, face, mixed)
    return hash_parts(total, degree, 0x6E0)


def child_lineage(parent: np.ndarray, template: Any, index: Any) -> np.ndarray:
    """Lineage ids of faces made from `parent` lineages (already well mixed) by an operator
    template code and role index: one mixing round, as this runs on every new face."""
    parent = np.asarray(parent, dtype=np.uint64)
    code = np.asarray(template, dtype=np.uint64) << np.uint64(24)
    index = np.asarray(index)
    out = np.empty(np.broadcast_shapes(parent.shape, code.shape, index.shape), dtype=np.uint64)
    with np.errstate(over="ignore"):
        for part, scratch in _blocks(out):
            z = out[part]
            np.multiply(_rows(parent, part), _M2, out=z)
            z += _rows(code, part)
            z += _rows(index, part).astype(np.uint64)
            z += _GOLDEN
            _mix(z, scratch)
    return out


# Elements per block of a hashing round: the block and its scratch row stay in L2, where a
# round over whole arrays streams each of its dozen passes through memory (2.5x slower on
# 4M faces) and allocates a temporary for most of them.
HASH_BLOCK = 1 << 15


def _blocks(out: np.ndarray) -> Iterator[tuple[Any, np.ndarray]]:
    """Consecutive slices of the 1-D `out` (all of it, for any other shape) with a scratch
    array of each slice's shape."""
    if out.ndim != 1:
        yield ..., np.empty(out.shape, dtype=np.uint64)
        return
    n = len(out)
    scratch = np.empty(min(n, HASH_BLOCK), dtype=np.uint64)
    for start in range(0, n, HASH_BLOCK):
        stop = min(start + HASH_BLOCK, n)
        yield slice(start, stop), scratch[: stop - start]


def _rows(values: np.ndarray, part: Any) -> np.ndarray:
    """`values` in the rows of `part`; a scalar or one broadcast row as itself."""
    return values if values.ndim == 0 or len(values) == 1 else values[part]


def _mix(z: np.ndarray, scratch: np.ndarray) -> None:
    """SplitMix64's finaliser (after its golden-ratio add) on `z` in place."""
    for shift, factor in ((30, _M1), (27, _M2), (31, None)):
        np.right_shift(z, np.uint64(shift), out=scratch)
        z ^= scratch
        if factor is not None:
            z *= factor


# -- face paths: a face's identity by where it came from, in the words of a rule file -------
#
# A face's path is its seed face's index, then per rewrite that made it the role's name, its
# index i there and its rank among the parent's faces of that role and index (0 but for the
# layers of `extrude(segments: k)`, the fans of `icosahedral`, a scheme's vertex faces). Unlike
# the lineage (keyed by operator template codes, which random draws read), the path hash is
# keyed by role names: `3/top/sides.1` is the same face whichever operator made the `top`.

_PATH_SEED = 0x9A7B5EED


def role_code(role: str) -> int:
    """The 32-bit code of a role name in path hashes."""
    return zlib.crc32(role.encode())


def seed_paths(n_faces: int) -> np.ndarray:
    """Path hashes of the faces of a seed or imported mesh: a hash of the face index."""
    return hash_parts(np.arange(n_faces, dtype=np.int64), _PATH_SEED)


def child_path(parent: np.ndarray, role: Any, index: Any, rank: Any) -> np.ndarray:
    """Path hashes of faces made from `parent` path hashes as (`role` code, `index`, `rank`)
    segments, broadcast elementwise: one SplitMix64 round, block by block in place, as this
    runs on every new face."""
    parent = np.asarray(parent, dtype=np.uint64)
    index, role, rank = np.asarray(index), np.asarray(role), np.asarray(rank)
    shape = np.broadcast_shapes(parent.shape, index.shape, role.shape, rank.shape)
    out = np.empty(shape, dtype=np.uint64)
    constant = role.ndim == 0 and rank.ndim == 0  # one segment kind: one constant
    with np.errstate(over="ignore"):
        for part, scratch in _blocks(out):
            z = out[part]
            np.multiply(_rows(parent, part), _M2, out=z)
            z += np.multiply(_rows(index, part), _GOLDEN, dtype=np.uint64, casting="unsafe")
            if constant:
                z += np.uint64((int(role) + int(rank) * int(_M1) + int(_GOLDEN)) % (1 << 64))
            else:
                z += _rows(role, part).astype(np.uint64)
                z += np.multiply(_rows(rank, part), _M1, dtype=np.uint64, casting="unsafe")
                z += _GOLDEN
            _mix(z, scratch)
    return out
