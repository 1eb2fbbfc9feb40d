"""The program run for real on the seed, for counts the census cannot follow exactly (which
faces gain corners, labels taken from the faces around): the interpreter's own rules pass and
scheme kernels, step by step, while the census says the next step's exact size stays small.
"""

from __future__ import annotations

import numpy as np

from facelsys.base.errors import FacelsysError
from facelsys.base.provenance import GENERATION, RULE
from facelsys.core.mesh import PolyMesh
from facelsys.lang import ir
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.predict.counting import Predictor, TooMuchWork
from facelsys.runtime.predict.counts import Counts, initial_counts


class RealRun:
    """The program run for real on the seed, step by step, while the next step's exactly
    known size stays within `cap` faces."""

    def __init__(self, program: ir.Program, seed: PolyMesh, cap: float):
        self.interpreter = Interpreter(program)
        attrs = {
            **seed.face_attrs,
            RULE: np.full(seed.n_faces, -1, dtype=np.int32),
            GENERATION: np.zeros(seed.n_faces, dtype=np.int32),
        }
        self.mesh: PolyMesh | None = seed.replace(face_attrs=attrs)
        self.cap = cap
        self.sizer = Predictor(program)  # its notes are not the prediction's

    def step(self, step: ir.RulesPass | ir.Scheme, generation: int) -> Counts | None:
        """The counts after `step` on the real mesh, or None (and no mesh from now on) when
        the step would pass the cap or cannot run."""
        mesh = self.mesh
        assert mesh is not None
        now = initial_counts(mesh)
        try:
            if isinstance(step, ir.RulesPass):
                size = self.sizer.rules_pass(now, generation, bound=True).faces
            else:
                size = self.sizer.scheme(now, step, generation=generation).faces
            if size > self.cap:
                raise OverflowError
            if isinstance(step, ir.RulesPass):
                self.mesh = self.interpreter.rules_pass(mesh, generation)
            else:
                self.mesh = self.interpreter.scheme(mesh, step, generation)
        except (OverflowError, FacelsysError, TooMuchWork):
            self.mesh = None
            return None
        return initial_counts(self.mesh)

    def paint(self, at: int | str, generation: int) -> Counts | None:
        """The counts after the paint lines `at` applied to the real mesh (None when the
        real run has stopped)."""
        if self.mesh is None:
            return None
        try:
            self.mesh = self.interpreter.paint_at(self.mesh, at, generation)
        except FacelsysError:
            self.mesh = None
            return None
        return initial_counts(self.mesh)
