"""Results kept between runs of an edited program, so a live session re-runs only from the first
generation whose inputs changed (issue 17's incremental re-runs).

Generation g's mesh depends on the painted seed, the random seed, the labels, the rules, the
steps of generations 1..g and the `paint ... at K` lines of generations 0..g-1; the `finally`
steps depend on all of that, on generation N's paint lines, their own steps and on the
generation count. Generation g's own paint lines apply to its kept mesh as it is shown
(`Kept.mesh(g)`), a vectorized relabelling done again when only they changed: a repaint at
generation 3 re-runs generations 4.. only. Each kept mesh is stored under exactly that: the IR
values themselves (frozen dataclasses, compared by value; source positions do not count), and a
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

from facelsys.compiler.diagnostics import FlsysWarning
from facelsys.core.mesh import PolyMesh
from facelsys.driver.run import Run
from facelsys.lang import ir
from facelsys.runtime.path_identity import Miss, paint_warnings

# Bytes of kept meshes, beyond which the oldest generations are dropped first.
DEFAULT_KEPT_BYTES = 2 << 30


def _arrays(mesh: PolyMesh) -> list[Any]:
    arrays = [mesh.vertices, mesh.corner_vertex, mesh.face_offsets, mesh.face_label]
    return arrays + list(mesh.face_attrs.values())


def mesh_bytes(mesh: PolyMesh) -> int:
    """The memory a mesh's own arrays hold (vertices, corners, offsets, labels, attributes)."""
    return sum(a.nbytes for a in _arrays(mesh))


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
        key = (key, generation, program.paints_at(generation - 1), program.steps_of(generation))
        keys.append(key)
    return keys


def final_key(run: Run, keys: list[Any]) -> Any:
    """What the mesh after the `finally` steps depends on."""
    program = run.program
    return (
        keys[-1],
        run.generations,
        program.paints_at(run.generations),
        program.final,
        program.paints_at(ir.FINAL),
    )


@dataclass(frozen=True)
class Entry:
    """One kept generation: its mesh before its own paint lines (`made`), as shown after them,
    those lines (to tell whether `shown` still holds) and the paths they found no face for."""

    made: PolyMesh
    shown: PolyMesh
    paints: tuple[ir.PathPaint, ...]
    misses: tuple[Miss, ...]


@dataclass
class Kept:
    """Meshes of earlier runs by what they depend on: `result` runs a prepared `Run` from the
    last generation it can reuse. `budget` bounds the bytes kept (the newest generations of
    the last run are kept first); `reused` says how many generations the last call skipped."""

    budget: int = DEFAULT_KEPT_BYTES
    generations: list[tuple[Any, Entry]] = field(default_factory=list)
    final: tuple[Any, PolyMesh] | None = None
    reused: int = 0
    numbers: list[int] = field(default_factory=list)  # the generation of each kept mesh
    # The last result's paint lines that named faces no longer made, located in its program.
    warnings: list[FlsysWarning] = field(default_factory=list)
    final_misses: tuple[Miss, ...] = ()

    def mesh(self, generation: int) -> PolyMesh | None:
        """The last run's mesh after `generation` generations (0: the painted seed), as shown
        (its paint lines applied), None when the budget dropped it or the run had fewer."""
        for number, (_, entry) in zip(self.numbers, self.generations, strict=True):
            if number == generation:
                return entry.shown
        return None

    @property
    def bytes(self) -> int:
        """The memory the kept meshes hold, each array once (a generation's mesh as shown
        shares all but its labels with the mesh as made)."""
        kept = [m for _, entry in self.generations for m in (entry.made, entry.shown)]
        if self.final is not None:
            kept.append(self.final[1])
        arrays = {id(a): a for mesh in kept for a in _arrays(mesh)}
        return sum(a.nbytes for a in arrays.values())

    def result(self, run: Run, progress: Callable[..., None] | None = None) -> PolyMesh:
        """`run.built(progress)`, reusing the latest kept generation whose inputs are the same
        (keys chain, so every earlier one is the same too); this run's meshes are kept, and
        `warnings` says which paint lines named faces the run did not make."""
        program, interpreter = run.program, run.interpreter
        keys = generation_keys(run)
        old = dict(self.generations)
        same = [g for g, key in enumerate(keys) if key in old]
        first = same[-1] if same else 0
        self.reused = first
        entries = {g: self._shown(old[keys[g]], g, run) for g in same}
        if 0 not in entries:
            entries[0] = Entry(
                run.start, run.start, program.paints_at(0), interpreter.misses.get(0, ())
            )
        mesh = entries[first].shown
        for generation in range(first + 1, run.generations + 1):
            made = interpreter.run(mesh, generation, progress, first=generation, paint=False)
            mesh = interpreter.paint_at(made, generation)
            paints = program.paints_at(generation)
            entries[generation] = Entry(made, mesh, paints, interpreter.misses.get(generation, ()))
        done = final_key(run, keys)
        if self.final is not None and self.final[0] == done:
            finished = self.final[1]
        else:
            finished = interpreter.finish(mesh, run.generations)
            self.final_misses = interpreter.misses.get(ir.FINAL, ())
        self.numbers = sorted(entries)
        self.generations = [(keys[g], entries[g]) for g in self.numbers]
        self.final = (done, finished)
        misses = [m for g in self.numbers for m in entries[g].misses]
        self.warnings = paint_warnings(program, [*misses, *self.final_misses])
        self._trim()
        return finished

    @staticmethod
    def _shown(entry: Entry, generation: int, run: Run) -> Entry:
        """A kept generation, its paint lines applied again when they changed."""
        paints = run.program.paints_at(generation)
        if paints == entry.paints or generation == 0:
            return entry
        shown = run.interpreter.paint_at(entry.made, generation)
        return Entry(entry.made, shown, paints, run.interpreter.misses.get(generation, ()))

    def _trim(self) -> None:
        """Drop the oldest generations until the kept meshes fit the budget (the final mesh
        and the last generation stay)."""
        while len(self.generations) > 1 and self.bytes > self.budget:
            self.generations.pop(0)
            self.numbers.pop(0)
