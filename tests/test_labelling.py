"""Modulus labelling of new faces: L[(i + start) mod m], random starts reproducible and
independent of face order."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.core import seeds
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.ops import apply_operator
from facelsys.ops.recipe import LINEAGE, lineage_of
from facelsys.runtime.labelling import RoleLabels, label_roles, modulus_labels

TABLE = LabelTable.from_names(["Body", "A", "B", "C", "Top"])


def _hexagonal_prism() -> PolyMesh:
    return seeds.prism(6).replace(labels=TABLE)


def test_modulus_formula() -> None:
    assert modulus_labels(np.arange(6), [1, 2], 0).tolist() == [1, 2, 1, 2, 1, 2]
    assert modulus_labels(np.arange(6), [1, 2, 3], 1).tolist() == [2, 3, 1, 2, 3, 1]
    assert modulus_labels(np.arange(4), [4], 3).tolist() == [4, 4, 4, 4]


def test_sides_alternate_and_top_gets_its_label() -> None:
    mesh = _hexagonal_prism()
    result = apply_operator(mesh, "extrude", [1])
    labels = label_roles(
        result,
        [{"sides": RoleLabels((1, 2)), "top": RoleLabels((4,))}],
        lineage_of(mesh),
    )
    sides = np.flatnonzero(result.role_mask(0, "sides"))
    by_index = labels[sides][np.argsort(result.index[sides])]
    assert by_index.tolist() == [1, 2, 1, 2, 1, 2]
    assert labels[result.role_mask(0, "top")].tolist() == [4]
    untouched = result.group < 0
    assert np.all(labels[untouched] == 0)


def test_modulus_equal_to_degree_gives_every_side_its_own_label() -> None:
    mesh = seeds.prism(3).replace(labels=TABLE)
    result = apply_operator(mesh, "stellate", [0])
    labels = label_roles(result, [{"sides": RoleLabels((1, 2, 3), start=2)}], lineage_of(mesh))
    sides = np.flatnonzero(result.role_mask(0, "sides"))
    assert labels[sides][np.argsort(result.index[sides])].tolist() == [3, 1, 2]


def test_unknown_role_is_an_error() -> None:
    mesh = _hexagonal_prism()
    result = apply_operator(mesh, "stellate", [0])
    with pytest.raises(ValueError, match="stellate has no role 'top'"):
        label_roles(result, [{"top": RoleLabels((1,))}], lineage_of(mesh))
    with pytest.raises(ValueError, match="at least one label"):
        RoleLabels(())


def _random_side_labels(mesh: PolyMesh, seed: int, generation: int = 0) -> dict[int, int]:
    result = apply_operator(mesh, "extrude", None)
    labels = label_roles(
        result,
        [{"sides": RoleLabels((1, 2, 3), start=None)}],
        lineage_of(mesh),
        seed=seed,
        generation=generation,
    )
    lineage = result.mesh.face_attrs[LINEAGE]
    sides = result.role_mask(0, "sides")
    return dict(zip(lineage[sides].tolist(), labels[sides].tolist(), strict=True))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.randoms(use_true_random=False))
def test_random_start_ignores_face_order(seed: int, rng) -> None:
    mesh = seeds.torus(6, 4).replace(labels=TABLE)
    order = list(range(mesh.n_faces))
    rng.shuffle(order)
    faces = mesh.faces()
    lineage = lineage_of(mesh)
    shuffled = PolyMesh.from_faces(
        mesh.vertices,
        [faces[k] for k in order],
        labels=TABLE,
        face_attrs={LINEAGE: lineage[order]},
    )
    assert _random_side_labels(mesh, seed) == _random_side_labels(shuffled, seed)


def test_random_start_is_random_but_reproducible() -> None:
    mesh = seeds.torus(12, 6).replace(labels=TABLE)
    first = _random_side_labels(mesh, seed=7)
    assert first == _random_side_labels(mesh, seed=7)
    assert first != _random_side_labels(mesh, seed=8)
    assert first != _random_side_labels(mesh, seed=7, generation=1)
    # Phases differ between parents: not every face's side 0 gets the same label.
    result = apply_operator(mesh, "extrude", None)
    labels = label_roles(
        result, [{"sides": RoleLabels((1, 2, 3), start=None)}], lineage_of(mesh), seed=7
    )
    side0 = result.role_mask(0, "sides") & (result.index == 0)
    assert len(set(labels[side0].tolist())) == 3
    # Yet within a parent the pattern still cycles through all three labels.
    for parent in range(5):
        sides = np.flatnonzero(result.role_mask(0, "sides") & (result.parent == parent))
        ordered = labels[sides][np.argsort(result.index[sides])]
        assert len(set(ordered.tolist())) == 3 or len(ordered) < 3
