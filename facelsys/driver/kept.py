"""Results kept between runs of an edited program, so a live session re-runs only from the first
generation whose inputs changed (issue 17's incremental re-runs).

Generation g's mesh depends on the painted seed, the random seed, the labels, the rules, and
the steps of generations 1..g; the `finally` steps depend on all of that, on their own steps
and on the generation count. Each kept mesh is stored under exactly that: the IR values
themselves (frozen dataclasses, compared by value; source positions do not count), and a
digest of the painted seed's arrays (a seed mesh file may change on disk). Params are folded
into the IR's expressions by the compiler, so a param (or a slider) counts only where it is
used: one read by the `finally` steps alone re-runs only them. A kept mesh is
what a cold run makes, bit for bit: `tests/test_kept.py` compares them.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from facelsys.core.mesh import PolyMesh
from facelsys.driver.run import Run

# Bytes of kept meshes, beyond which the oldest generations are dropped first.
DEFAULT_KEPT_BYTES = 2 << 30


def mesh_bytes(mesh: PolyMesh) -> int:
    """The memory a mesh's own arrays hold (vertices, corners, offsets, labels, attributes)."""
    arrays = [mesh.vertices, mesh.corner_vertex, mesh.face_offsets, mesh.face_label]
    return sum(a.nbytes for a in arrays) + sum(a.nbytes for a in mesh.face_attrs.values())


def _seed_digest(start: PolyMesh) -> bytes:
    digest = hashlib.blake2b(digest_size=16)
    for array in (start.vertices, start.corner_vertex, start.face_offsets, start.face_label):
        digest.update(array.tobytes())
    for name in sorted(start.face_attrs):
        digest.update(name.encode())
        digest.update(start.face_attrs[name].tobytes())
    return digest.digest()


def generation_keys(run: Run) -> list[Any]:
    """What generation 0..N of `run` depends on, one hashable value per generation."""
    program = run.program
    key: Any = (
        _seed_digest(run.start),
        run.interpreter.seed,
        program.labels,
        program.paints,
        program.rules,
    )
    keys = [key]
    for generation in range(1, run.generations + 1):
        key = (key, generation, program.steps_of(generation))
        keys.append(key)
    return keys


def final_key(run: Run, keys: list[Any]) -> Any:
    """What the mesh after the `finally` steps depends on."""
    return (keys[-1], run.generations, run.program.final)


@dataclass
class Kept:
    """Meshes of earlier runs by what they depend on: `result` runs a prepared `Run` from the
    last generation it can reuse. `budget` bounds the bytes kept (the newest generations of
    the last run are kept first); `reused` says how many generations the last call skipped."""

    budget: int = DEFAULT_KEPT_BYTES
    generations: list[tuple[Any, PolyMesh]] = field(default_factory=list)
    final: tuple[Any, PolyMesh] | None = None
    reused: int = 0
    numbers: list[int] = field(default_factory=list)  # the generation of each kept mesh

    def mesh(self, generation: int) -> PolyMesh | None:
        """The last run's mesh after `generation` generations (0: the painted seed), None when
        the budget dropped it or the run had fewer."""
        for number, (_, mesh) in zip(self.numbers, self.generations, strict=True):
            if number == generation:
                return mesh
        return None

    @property
    def bytes(self) -> int:
        kept = [mesh for _, mesh in self.generations]
        if self.final is not None:
            kept.append(self.final[1])
        return sum(mesh_bytes(mesh) for mesh in {id(m): m for m in kept}.values())

    def result(self, run: Run, progress: Callable[..., None] | None = None) -> PolyMesh:
        """`run.built(progress)`, reusing the latest kept generation whose inputs are the same
        (keys chain, so every earlier one is the same too); this run's meshes are kept."""
        keys = generation_keys(run)
        old = dict(self.generations)
        same = [g for g, key in enumerate(keys) if key in old]
        first = same[-1] if same else 0
        mesh = old[keys[first]] if same else run.start
        self.reused = first
        meshes = {g: old[keys[g]] for g in same}
        meshes[0] = meshes.get(0, run.start)
        for generation in range(first + 1, run.generations + 1):
            mesh = run.interpreter.run(mesh, generation, progress, first=generation)
            meshes[generation] = mesh
        done = final_key(run, keys)
        if self.final is not None and self.final[0] == done:
            finished = self.final[1]
        else:
            finished = run.interpreter.finish(mesh, run.generations)
        self.numbers = sorted(meshes)
        self.generations = [(keys[g], meshes[g]) for g in self.numbers]
        self.final = (done, finished)
        self._trim()
        return finished

    def _trim(self) -> None:
        """Drop the oldest generations until the kept meshes fit the budget (the final mesh
        and the last generation stay)."""
        while len(self.generations) > 1 and self.bytes > self.budget:
            self.generations.pop(0)
            self.numbers.pop(0)
