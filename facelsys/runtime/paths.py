"""The paths of chosen faces as text: what the page writes into the rule file when a user
repaints faces of the mesh shown at some generation (`facelsys.compiler.paths` defines the
path; `facelsys.runtime.path_identity` keeps each face's path hash as a run goes)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from facelsys.base.hashing import child_path, seed_paths
from facelsys.compiler.paths import segment_text
from facelsys.core.mesh import PolyMesh
from facelsys.lang import ir
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.path_identity import PATH, ROLES


class PreparedRun(Protocol):
    """What `face_paths` reads of a `facelsys.driver.run.Run`."""

    @property
    def program(self) -> ir.Program: ...

    @property
    def interpreter(self) -> Interpreter: ...

    @property
    def start(self) -> PolyMesh: ...

    @property
    def generations(self) -> int: ...


class KeptMeshes(Protocol):
    """What `face_paths` reads of a `facelsys.driver.kept.Kept`."""

    final: tuple[object, PolyMesh] | None

    def mesh(self, generation: int) -> PolyMesh | None: ...


class PathMismatch(RuntimeError):
    """A traced re-run's paths do not hash to the kept mesh's: the run is not the one the
    kept meshes came from (or a bug); no text is given rather than a wrong one."""


def face_paths(
    run: PreparedRun, kept: KeptMeshes | None, generation: int | str, faces: Sequence[int]
) -> list[str]:
    """The path text of `faces` (indices into the mesh after `generation` generations, or
    "final": after the `finally` steps) of the prepared `run`, whose meshes `kept` holds.

    A traced re-run of generations 1..k (`finally` too for "final") records each pass's
    segments; each face is walked back to its seed face, all faces at once per pass. Each
    text is checked against the face's path hash in the kept mesh (or the re-run's own when
    `kept` has not that generation): a `PathMismatch` when one differs."""
    count = run.generations if generation == ir.FINAL else int(generation)
    if generation != ir.FINAL and not 0 <= count <= run.generations:
        raise ValueError(f"generation {generation}: the run has 0..{run.generations}")
    interpreter = Interpreter(run.program, run.interpreter.seed)
    interpreter.path_trace = []
    mesh = interpreter.run(run.start, count) if count else run.start
    if generation == ir.FINAL:
        mesh = interpreter.finish(mesh, run.generations)
    chosen = np.asarray(faces, dtype=np.int64).reshape(-1)
    if len(chosen) and (chosen.min() < 0 or chosen.max() >= mesh.n_faces):
        raise ValueError(f"faces must be in 0..{mesh.n_faces - 1}")
    reference = _kept_mesh(kept, generation)
    if reference is None or reference.n_faces != mesh.n_faces:
        reference = mesh
    steps: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    current = chosen
    for step in reversed(interpreter.path_trace):
        steps.append((step.role[current], step.index[current], step.rank[current]))
        current = step.parent[current]
    steps.reverse()
    # The hashes of what was found, as the interpreter hashes, checked against the mesh's.
    hashes = seed_paths(int(current.max()) + 1 if len(current) else 0)[current]
    for role, index, rank in steps:
        made = role >= 0
        hashes[made] = child_path(hashes[made], ROLES.codes[role[made]], index[made], rank[made])
    expected = reference.face_attrs[PATH][chosen]
    if not np.array_equal(hashes, expected):
        wrong = int(chosen[np.flatnonzero(hashes != expected)[0]])
        raise PathMismatch(f"face {wrong}: its traced path does not hash to its kept path")
    names = ROLES.names
    columns = [(role.tolist(), index.tolist(), rank.tolist()) for role, index, rank in steps]
    texts = []
    for k, seed in enumerate(current.tolist()):
        parts = [str(seed)]
        for role, index, rank in columns:
            if role[k] >= 0:
                parts.append(segment_text(names[role[k]], index[k], rank[k]))
        texts.append("/".join(parts))
    return texts


def _kept_mesh(kept: KeptMeshes | None, generation: int | str) -> PolyMesh | None:
    if kept is None:
        return None
    if generation == ir.FINAL:
        return kept.final[1] if kept.final is not None else None
    return kept.mesh(int(generation))
