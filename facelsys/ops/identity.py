"""`keep` and `relabel`: the face itself, unchanged, so that a rule can give it a new label."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache

import numpy as np

from facelsys.ops.recipe import FaceTemplate, Recipe
from facelsys.ops.registry import OperatorSpec, RoleSpec, register_operator
from facelsys.ops.selection import Selection


@cache
def _identity_recipe(name: str) -> Recipe:
    return Recipe(name, 0, 0, (FaceTemplate("face", ring_face=0),))


def _place_nothing(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((0, sel.n_corners, 3)), np.zeros((0, len(sel), 3))


FACE = RoleSpec("face", "the face itself (keeps its label unless the rule gives one)")

keep = register_operator(
    OperatorSpec(
        name="keep",
        summary="keep the face as it is",
        params=(),
        roles=(FACE,),
        recipe=lambda c: _identity_recipe("keep"),
        place=_place_nothing,
    )
)

relabel = register_operator(
    OperatorSpec(
        name="relabel",
        summary="keep the face's geometry and give it the label of its `face` role",
        params=(),
        roles=(FACE,),
        recipe=lambda c: _identity_recipe("relabel"),
        place=_place_nothing,
    )
)
