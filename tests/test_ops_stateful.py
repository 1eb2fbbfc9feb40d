"""Random operator sequences: whatever is applied, in any order, the mesh stays a closed,
oriented, connected 2-manifold with its Euler characteristic, and stays fully valid while
every extrusion goes outward."""

from __future__ import annotations

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule

from facelsys.core.validate import TOPOLOGY_CHECKS, validate
from facelsys.ops import OPERATORS, apply_operator
from facelsys.testing import closed_meshes, operator_params

MAX_FACES = 4000


class OperatorSequence(RuleBasedStateMachine):
    @initialize(mesh=closed_meshes(max_labels=1))
    def start(self, mesh) -> None:
        self.mesh = mesh
        self.euler = validate(mesh).euler_characteristic
        self.outward_only = True
        self.history: list[str] = []

    @rule(data=st.data())
    def apply_random_operator(self, data: st.DataObject) -> None:
        mesh = self.mesh
        if mesh.n_faces >= MAX_FACES:  # big enough: a precondition would leave no rule to run
            return
        name = data.draw(st.sampled_from(sorted(OPERATORS)), label="operator")
        count = data.draw(st.integers(1, min(mesh.n_faces, 40)), label="faces")
        faces = np.sort(
            np.array(
                data.draw(
                    st.lists(
                        st.integers(0, mesh.n_faces - 1),
                        min_size=count,
                        max_size=count,
                        unique=True,
                    ),
                    label="selection",
                )
            )
        )
        params = data.draw(operator_params(name, mesh, faces), label="params")
        for key in ("height", "spike"):
            if key in params and np.any(np.asarray(params[key]) < 0):
                self.outward_only = False
        self.history.append(f"{name}({len(faces)} faces, {sorted(params)})")
        self.mesh = apply_operator(mesh, name, faces, **params).mesh

    @invariant()
    def stays_a_closed_manifold(self) -> None:
        report = validate(self.mesh)
        for name in TOPOLOGY_CHECKS:
            assert report.check(name).ok, f"after {self.history}: {report}"
        assert report.euler_characteristic == self.euler

    @invariant()
    def outward_sequences_stay_fully_valid(self) -> None:
        if self.outward_only:
            report = validate(self.mesh)
            assert report.ok, f"after {self.history}: {report}"


OperatorSequence.TestCase.settings = settings(max_examples=40, stateful_step_count=8, deadline=None)
TestOperatorSequence = OperatorSequence.TestCase
