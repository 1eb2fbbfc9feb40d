"""Adding an operator and a scheme through the public registration API only: the language,
`facelsys ops` and the prediction find them, and they are gone again after; registration
refuses declarations that could not work as they say."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

from facelsys.core.mesh import PolyMesh
from facelsys.launch import run_command
from facelsys.ops import (
    OPERATORS,
    OperatorSpec,
    ParamSpec,
    RoleSpec,
    SafeRange,
    get_operator,
    register_operator,
)
from facelsys.ops.recipe import FaceTemplate, Recipe, apex, parent
from facelsys.ops.selection import Selection
from facelsys.schemes import (
    SCHEMES,
    Part,
    Parts,
    SchemeResult,
    SchemeSpec,
    assemble,
    fixed,
    get_scheme,
    register_scheme,
    same,
    twice,
)
from facelsys.testing import registered


def _tent_place(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    apex_points = sel.centroid + sel.normal * p["height"][:, None]
    return np.zeros((0, sel.n_corners, 3)), apex_points[None]


SIDE = (parent(0), parent(1), apex(0))  # the triangle on parent edge i
TENT = OperatorSpec(
    name="tent",
    summary="a pyramid of triangles over the face",
    params=(
        ParamSpec(
            "height",
            "apex height",
            lambda sel: 0.5 * sel.size,
            "0.5 * size",
            safe=SafeRange(0.1, 1.0, per_size=True),
        ),
    ),
    roles=(RoleSpec("sides", "triangle i on parent edge i"),),
    recipe=lambda c: Recipe(
        "tent", 0, 1, (FaceTemplate("sides", (parent(0), parent(1), apex(0))),)
    ),
    place=_tent_place,
)


def fan(mesh: PolyMesh, lift: float = 0.0) -> SchemeResult:
    """Every n-gon split into n triangles at its centroid, raised by `lift` sizes."""
    topo = mesh.topology
    centres = mesh.face_centroids + mesh.face_normals * (lift * mesh.face_sizes)[:, None]
    cv, face = mesh.corner_vertex, topo.corner_face
    tris = np.stack([cv, cv[topo.next_corner], mesh.n_vertices + face], axis=1).reshape(-1)
    block = ("child", 3, tris, face, topo.corner_index)
    return assemble(mesh, np.concatenate([mesh.vertices, centres]), [block], 12345)


FAN = SchemeSpec(
    name="fan",
    summary="a triangle fan on every face",
    params=(ParamSpec("lift", "centre lift in face sizes", 0.0, "0", safe=SafeRange(0, 0.5)),),
    roles=(RoleSpec("child", "triangle i at old corner i"),),
    kernel=fan,
    census=Parts(
        (Part("child", "corner", fixed(3)),),
        (Part("vertex", "vertex", twice), Part("face", "face", same)),
    ),
    aliases=("fanned",),
)

PROGRAM = """seed cube
generations 2
label A
label B
label C
paint A
paint B where face == 0
rule A -> tent(height: 0.3 * size) { sides: C }
rule B -> extrude { top: A, sides: B }
each { rules fan(lift: 0.1) { child: C } }
finally { dual_fanned }
"""


def _cli(capsys, *argv: str) -> tuple[int, str]:
    code = run_command(list(argv))
    return code, capsys.readouterr().out


def _listed(listing: str) -> set[str]:
    """The first word of each line of `facelsys ops`: every operator's and scheme's name."""
    return {line.split()[0].rstrip(":") for line in listing.splitlines() if line.strip()}


def test_a_registered_operator_and_scheme_are_in_the_language_ops_and_prediction(
    tmp_path: Path, capsys
) -> None:
    path = tmp_path / "plugin.flsys"
    path.write_text(PROGRAM)
    with registered(TENT, FAN):
        code, listing = _cli(capsys, "ops")
        assert code == 0
        assert {"tent", "fan", "fanned", "dual_fan", "dual_fanned"} <= _listed(listing)
        code, out = _cli(capsys, "check", "--predict", "--json", str(path))
        assert code == 0, out
        prediction = json.loads(out)["prediction"]
        code, out = _cli(capsys, "run", str(path), "-o", str(tmp_path / "out.ply"), "--json")
        assert code == 0, out
        result = json.loads(out)
        assert result["valid"]
        assert prediction["exact"], prediction["notes"]
        last = prediction["generations"][-1]
        assert (last["faces"], last["vertices"]) == (result["faces"], result["vertices"])
    assert "tent" not in OPERATORS
    assert not {"fan", "fanned", "dual_fan", "dual_fanned"} & set(SCHEMES)
    code, listing = _cli(capsys, "ops")
    assert not {"tent", "fan", "fanned", "dual_fan", "dual_fanned"} & _listed(listing)
    code, _ = _cli(capsys, "check", str(path))
    assert code == 2  # unknown operator again: the compiler reads the live registries


def test_registration_derives_aliases_and_the_dual() -> None:
    with registered(FAN):
        assert get_scheme("fanned").alias_of == "fan"
        assert get_scheme("fanned").kernel is fan
        dual = get_scheme("dual_fan")
        assert dual.dual_of == "fan" and get_scheme("dual_fanned").alias_of == "dual_fan"
        assert [r.name for r in dual.roles] == ["face", "vertex"]  # made at vertices, faces
        assert dual.params == FAN.params


def _refused(spec, match: str) -> None:
    register = register_scheme if isinstance(spec, SchemeSpec) else register_operator
    with pytest.raises(ValueError, match=match):
        register(spec)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"name": "kis"}, "registered twice"),
        ({"aliases": ("expand",)}, "registered twice"),
        ({"name": "extrude"}, "an operator has that name"),
        ({"name": "2fan"}, "not a name a rule file can spell"),
        ({"name": "dual_fan"}, "dual_ names are the registry's"),
        ({"roles": (RoleSpec("child", "a"), RoleSpec("child", "b"))}, "roles repeat"),
        ({"roles": (RoleSpec("kid", "a"),)}, "its census makes roles"),
        ({"params": ()}, None),
        ({"params": (dataclasses.replace(FAN.params[0], default=0.5),)}, "in the kernel"),
        ({"params": (dataclasses.replace(FAN.params[0], name="rise"),)}, "no parameter 'rise'"),
        ({"params": (FAN.params[0], FAN.params[0])}, "parameters repeat"),
        ({"params": (dataclasses.replace(FAN.params[0], low=1.0),)}, "default of 'lift'"),
        ({"dual_of": "kis"}, "the registry's to set"),
    ],
)
def test_scheme_registration_refuses_what_could_not_work(change: dict, match: str | None) -> None:
    spec = dataclasses.replace(FAN, **change)
    if match is None:  # a kernel parameter the spec leaves out keeps its default: fine
        with registered(spec):
            assert get_scheme("fan").params == ()
        return
    before = dict(SCHEMES)
    _refused(spec, match)
    assert before == SCHEMES  # nothing half-registered


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"name": "extrude"}, "registered twice"),
        ({"name": "tent!"}, "not a name a rule file can spell"),
        ({"params": get_operator("extrude").params}, "parameters repeat"),  # clamp twice
        ({"roles": ()}, "at least one role"),
        ({"roles": (RoleSpec("top", "t"),)}, "undeclared roles"),
        ({"params": (dataclasses.replace(TENT.params[0], default=-1.0, low=0.0),)}, "default"),
        ({"params": (dataclasses.replace(TENT.params[0], kind="text"),)}, "unknown kind"),
    ],
)
def test_operator_registration_refuses_what_could_not_work(change: dict, match: str) -> None:
    before = dict(OPERATORS)
    _refused(dataclasses.replace(TENT, **change), match)
    assert before == OPERATORS
