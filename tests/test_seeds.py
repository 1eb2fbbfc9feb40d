"""Every seed shape keeps its declaration's promises: the face count from the arguments alone
(what budgets are checked with, before building) is the built mesh's, the built mesh is a
closed, oriented, centred, unit-sized 2-manifold, and each parameter refuses what its kind
refuses, in the checker's words and in `make_seed`'s."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.core.seeds import SEEDS, check_seed_args, make_seed, seed_faces
from facelsys.core.validate import validate

VALUES = {  # what each kind of parameter draws, kept small enough to build quickly
    "sides": st.integers(3, 12).map(float),
    "positive": st.floats(0.05, 3.0),
    "fraction": st.floats(0.05, 0.95),
}
BAD = {"sides": (2.0, 3.5), "positive": (0.0, -1.0), "fraction": (0.0, 1.0)}


@st.composite
def seed_calls(draw: st.DrawFn) -> tuple[str, tuple[float, ...]]:
    name = draw(st.sampled_from(sorted(SEEDS)))
    parameters = SEEDS[name].parameters
    given_count = draw(st.integers(0, len(parameters)))
    return name, tuple(draw(VALUES[p.kind]) for p in parameters[:given_count])


@settings(max_examples=60, deadline=None)
@given(seed_calls())
def test_declared_face_count_is_the_built_one(call: tuple[str, tuple[float, ...]]) -> None:
    name, args = call
    assert check_seed_args(name, args) is None
    mesh = make_seed(name, *args)
    assert seed_faces(name, args) == mesh.n_faces
    assert validate(mesh).ok
    extent = mesh.vertices.max(0) - mesh.vertices.min(0)
    assert extent.max() == pytest.approx(1.0)
    assert np.allclose((mesh.vertices.max(0) + mesh.vertices.min(0)) / 2, 0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(n for n, s in SEEDS.items() if s.parameters))
def test_each_parameter_refuses_what_its_kind_refuses(name: str) -> None:
    parameters = SEEDS[name].parameters
    for k, param in enumerate(parameters):
        for bad in BAD[param.kind]:
            args = (*(3.0 if p.kind == "sides" else 0.5 for p in parameters[:k]), bad)
            problem = check_seed_args(name, args)
            assert problem and f"seed {name}: {param.name} must" in problem
            with pytest.raises(ValueError):
                make_seed(name, *args)


def test_too_many_arguments_are_refused() -> None:
    assert "at most 2 parameters" in check_seed_args("prism", (5.0, 1.0, 1.0))
    assert "at most 0 parameters" in check_seed_args("cube", (1.0,))
