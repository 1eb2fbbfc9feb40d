"""Face-count prediction through every global scheme: the census against the kernels, and
predicted counts against real runs of random programs mixing extrusions and schemes."""

from __future__ import annotations

import dataclasses
from collections import Counter, defaultdict

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from facelsys.catalogue import default_catalogue
from facelsys.compiler import compile_source
from facelsys.core.mesh import PolyMesh
from facelsys.lang import ir
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.runtime.predict import SIMULATE_FACES, check_budget, predict
from facelsys.runtime.predict.prediction import predict_once
from facelsys.schemes import SCHEMES
from facelsys.testing import operated_meshes

CATALOGUE = default_catalogue()

SELECTIVE = [n for n, s in SCHEMES.items() if any(p.name == "degree" for p in s.params)]


def _hist(values) -> dict[int, float]:
    return {int(k): float(c) for k, c in Counter(values.tolist()).items()}


@settings(max_examples=12, deadline=None)
@given(operated_meshes(max_steps=2, max_faces=300), st.sampled_from([3, 4, 5]))
def test_census_says_what_every_kernel_makes(mesh: PolyMesh, degree: int) -> None:
    faces = _hist(mesh.face_degree)
    valence = _hist(mesh.topology.vertex_valence)
    for name, spec in SCHEMES.items():
        for args in [{}, {"degree": degree}] if name in SELECTIVE else [{}]:
            result = spec.kernel(mesh, **args)
            out = result.mesh
            census = spec.census.made(args, faces, valence, mesh.n_vertices)
            assert census is not None
            expected: dict[tuple[str, int], float] = defaultdict(float)
            for n, items in census.per_face.items():
                for role, size, count, _ in items:
                    expected[(role, size)] += count * faces[n]
            for role, size, count, _ in census.shared:
                expected[(role, size)] += count
            roles = [result.roles[r] for r in result.role.tolist()]
            got = Counter(zip(roles, out.face_degree.tolist(), strict=True))
            assert sum(expected.values()) == out.n_faces, (name, args)
            if census.exact_degrees:
                assert {k: v for k, v in expected.items() if v} == dict(got), (name, args)
            assert census.vertices == out.n_vertices, (name, args)
            if census.valence is not None:
                assert {k: v for k, v in census.valence.items() if v} == _hist(
                    out.topology.vertex_valence
                ), (name, args)


def _program(text: str):
    program = compile_source(text, catalogue=CATALOGUE).program
    return program, painted_seed(program, seed_mesh(program, None), program.random_seed)


def _run(program, mesh: PolyMesh) -> list[PolyMesh]:
    interpreter = Interpreter(program)
    mesh = interpreter.start()
    meshes = [mesh]
    out = interpreter.run(mesh, program.generations, progress=lambda g, n, m: meshes.append(m))
    meshes[-1] = interpreter.finish(out)
    return meshes


def _per_label(mesh: PolyMesh) -> dict[str, float]:
    names = mesh.labels.names
    return {names[k]: float(c) for k, c in Counter(mesh.face_label.tolist()).items()}


def _assert_matches(prediction, meshes: list[PolyMesh]) -> None:
    assert [row.faces for row in prediction.rows] == [m.n_faces for m in meshes]
    assert prediction.rows[-1].vertices == meshes[-1].n_vertices
    for row, mesh in zip(prediction.rows, meshes, strict=True):
        assert {k: v for k, v in row.per_label.items() if v} == _per_label(mesh)


LABELS = ("A", "B", "C")
OPERATORS = ("extrude", "inset", "stellate", "octahedral", "keep")
SCHEME_NAMES = sorted(SCHEMES)


@st.composite
def programs(draw) -> str:
    seed = draw(st.sampled_from(["cube", "tetrahedron", "prism(5)", "pyramid(4)", "octahedron"]))
    lines = [f"seed {seed}", f"generations {draw(st.integers(1, 2))}"]
    lines += [f"label {name}" for name in LABELS] + ["paint A", "paint B where face == 0"]
    for label in draw(st.lists(st.sampled_from(LABELS), min_size=1, max_size=2, unique=True)):
        operator = draw(st.sampled_from(OPERATORS))
        roles = {"extrude": ("top", "sides"), "inset": ("top", "sides"), "stellate": ("sides",),
                 "octahedral": ("top", "sides", "corners"), "keep": ()}[operator]  # fmt: skip
        outputs = ", ".join(
            f"{role}: {draw(st.sampled_from((*LABELS, '[A, C]', '[B, C] start 1')))}"
            for role in roles
            if draw(st.booleans())
        )
        lines.append(f"rule {label} -> {operator}" + (f" {{ {outputs} }}" if outputs else ""))

    def scheme() -> str:
        name = draw(st.sampled_from(SCHEME_NAMES))
        spec = SCHEMES[name]
        args = ""
        if any(p.name == "degree" for p in spec.params) and draw(st.booleans()):
            args = f"(degree: {draw(st.sampled_from([3, 4, 5]))})"
        roles = [r.name for r in spec.roles if draw(st.booleans())]
        mapping = ", ".join(f"{role}: {draw(st.sampled_from(LABELS))}" for role in roles)
        return name + args + (f" {{ {mapping} }}" if mapping else "")

    where = draw(st.sampled_from(["each", "at", "finally", "each+finally"]))
    if where.startswith("each"):
        order = draw(st.booleans())
        lines.append(f"each {{ {'rules ' if order else ''}{scheme()}{'' if order else ' rules'} }}")
    if where == "at":
        lines.append(f"at 1 {{ rules {scheme()} }}")
    if where.endswith("finally"):
        lines.append(f"finally {{ {scheme()}{draw(st.sampled_from(['', ' times 2']))} }}")
    return "\n".join(lines) + "\n"


def _run_by_steps(program) -> tuple[list[PolyMesh], int]:
    """The run one rules pass or one scheme application at a time (as the prediction's real
    run goes): each generation's mesh, the last one after the finally steps, and the most
    faces any step made."""
    interpreter = Interpreter(program)
    mesh = interpreter.start()
    meshes, most = [mesh], mesh.n_faces

    def apply(step, generation: int, final: bool = False) -> None:
        nonlocal mesh, most
        if isinstance(step, ir.RulesPass):
            mesh = interpreter.rules_pass(mesh, generation)
        else:
            for _ in range(step.times):
                once = dataclasses.replace(step, times=1)
                mesh = interpreter.scheme(mesh, once, generation, final)
                most = max(most, mesh.n_faces)
        most = max(most, mesh.n_faces)

    for generation in range(1, program.generations + 1):
        for step in program.steps_of(generation):
            apply(step, generation)
        meshes.append(mesh)
    for step in program.final:
        apply(step, program.generations + 1, final=True)
    meshes[-1] = mesh
    return meshes, most


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs())
@example(  # the finally steps pass the simulation's reach: 200,450 faces
    "seed cube\ngenerations 2\nlabel A\nlabel B\nlabel C\npaint A\npaint B where face == 0\n"
    "rule A -> octahedral\neach { rules bevel }\nfinally { bevel times 2 }\n"
)
def test_prediction_equals_the_run_for_random_programs(text: str) -> None:
    """Exact wherever the prediction can follow the run on the real mesh (no step past
    SIMULATE_FACES faces); past that the census goes on alone, and where it cannot be exact
    (faces at vertices and edges of mixed labels) it says so and where the real run ended."""
    program, mesh = _program(text)
    meshes, most = _run_by_steps(program)
    prediction = predict(program, mesh)
    if most <= SIMULATE_FACES:
        assert prediction.exact, (text, prediction.notes)
    elif not prediction.exact:
        assert prediction.notes and prediction.topology_until < program.generations, text
    if prediction.exact:
        _assert_matches(prediction, meshes)
    census, _ = predict_once(program, mesh, None, None)
    if census.exact:  # the census alone, where it claims to be exact, is
        _assert_matches(census, meshes)


@pytest.mark.parametrize(
    "steps",
    [
        "finally { dual ambo truncate(degree: 3) }",
        "each { rules corner_cutting { edge: C, vertex: C } }",
        "each { truncate { vertex: C } rules } finally { bevel { vertex: B, edge: C } }",
        "at 2 { dual_kis(degree: 4) } finally { honeycomb { vertex: C } }",
        "each { rules snub { vertex: C, edge: C } }",
    ],
)
def test_the_census_alone_is_exact_where_the_labels_are_known(steps: str) -> None:
    text = (
        "seed cube\ngenerations 2\nlabel A\nlabel B\nlabel C\npaint A\n"
        "rule A -> extrude { top: A, sides: A }\nrule C -> inset { top: C, sides: C }\n"
        + steps
        + "\n"
    )
    program, mesh = _program(text)
    census, needs_topology = predict_once(program, mesh, None, None)
    assert census.exact and not needs_topology, census.notes
    assert census.topology_until == 0
    _assert_matches(census, _run(program, mesh))


def test_mixed_labels_are_counted_on_the_topology_within_the_budget() -> None:
    text = (
        "seed cube\ngenerations 3\nlabel A\nlabel B\npaint A\npaint B where face == 0\n"
        "rule B -> extrude { top: B, sides: A }\neach { rules dual ambo }\n"
    )
    program, mesh = _program(text)
    census, needs_topology = predict_once(program, mesh, None, None)
    assert needs_topology and not census.exact
    actual = _run(program, mesh)
    assert census.rows[1].faces == actual[1].n_faces  # valences estimated, totals exact
    prediction = predict(program, mesh)
    assert prediction.exact and prediction.topology_until == 3
    _assert_matches(prediction, actual)
    # A budget at generation 1's size: the real mesh stops before generation 2, the census
    # goes on from generation 1's real counts.
    budget = int(prediction.rows[1].faces)
    small = predict(program, mesh, max_faces=budget)
    assert small.topology_until == 1
    assert [row.faces for row in small.rows[:3]] == [m.n_faces for m in actual[:3]]
    message = check_budget(program, mesh, 3, budget)
    assert message is not None and "generation 2" in message


@st.composite
def stochastic_programs(draw) -> str:
    """Programs whose runs differ by seed: weighted alternatives and random-start moduli,
    with labels that grow differently."""
    seed = draw(st.sampled_from(["cube", "tetrahedron", "prism(5)", "octahedron"]))
    lines = [f"seed {seed}", f"generations {draw(st.integers(1, 3))}"]
    lines += [f"label {name}" for name in LABELS] + ["paint A"]
    targets = ("A", "B", "C", "[A, B] start random", "[A, B, C] start random", "[B, C] start 1")

    def action() -> str:
        operator = draw(st.sampled_from(OPERATORS))
        roles = {"extrude": ("top", "sides"), "inset": ("top", "sides"), "stellate": ("sides",),
                 "octahedral": ("top", "sides", "corners"), "keep": ()}[operator]  # fmt: skip
        outputs = ", ".join(f"{role}: {draw(st.sampled_from(targets))}" for role in roles)
        return operator + (f" {{ {outputs} }}" if outputs else "")

    guards = ("", " when degree == 3", " when degree == 4", " when size > 0.3", " when gen == 2")
    for label in draw(st.lists(st.sampled_from(LABELS), min_size=1, max_size=3, unique=True)):
        for guard in draw(st.lists(st.sampled_from(guards), min_size=1, max_size=2, unique=True)):
            weight = draw(st.sampled_from([None, 30, 50, 80]))
            body = action()
            if weight is not None:
                body = f"{weight}%: {body} | {100 - weight}%: {action()}"
            lines.append(f"rule {label}{guard} -> {body}")
    scheme = draw(st.sampled_from(["", "dual", "kis", "catmull_clark", "simplest { vertex: C }"]))
    if scheme:
        lines.append(f"each {{ rules {scheme} }}")
    return "\n".join(lines) + "\n"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stochastic_programs())
@example(  # sides split 2:1 or 1:2 by a drawn start, and only A grows: 64-100 faces by seed
    "seed tetrahedron\ngenerations 3\nlabel A\nlabel B\npaint A\n"
    "rule A -> extrude(height: 0.3 * size, scale: 0.5) { top: B, sides: [A, B] start random }\n"
)
@example(  # an undecided guard: faces may skip the first rule and take the growing one
    "seed prism(5)\ngenerations 3\nlabel A\nlabel B\nlabel C\npaint A\n"
    "rule C when size > 0.3 -> keep\nrule C -> extrude { top: A, sides: A }\n"
    "each { rules simplest { vertex: C } }\n"
)
@example(  # ... and then the valences a scheme reads are open too
    "seed prism(5)\ngenerations 3\nlabel A\nlabel B\nlabel C\npaint A\n"
    "rule C when size > 0.3 -> keep\nrule C when degree == 4 -> extrude { top: A, sides: A }\n"
    "each { rules simplest { vertex: C } }\n"
)
def test_max_faces_bounds_every_seed_of_a_stochastic_program(text: str) -> None:
    """No run exceeds max faces, whatever its seed (runs differ by seed), unless the
    prediction says its max is an estimate; a program whose runs can differ is never called
    exact."""
    program, mesh = _program(text)
    prediction = predict(program, mesh)
    runs = []
    for seed in range(8):
        interpreter = Interpreter(program, seed)
        mesh = interpreter.start()
        counts = [mesh.n_faces]
        for generation in range(1, program.generations + 1):
            mesh = interpreter.run(mesh, generation, first=generation)
            counts.append(mesh.n_faces)
        runs.append(counts)
        for row, faces in zip(prediction.rows, counts, strict=True):
            assert faces <= row.faces_max or not prediction.bounded, (seed, row.generation, text)
    if len({tuple(r) for r in runs}) > 1:
        assert not prediction.exact


def test_a_late_geometric_guard_leaves_the_generations_before_it_exact() -> None:
    # `gen == 4 and center.z > 0` is false in generations 1-3 whatever the geometry: those are
    # counted exactly; generation 4 relabels by where faces are, which only a run can tell.
    text = (
        "seed cube\ngenerations 4\nlabel A\nlabel B\nlabel C\npaint A\npaint B where face == 0\n"
        "rule B -> extrude(scale: 0.5) { top: B, sides: A }\n"
        "rule A when gen == 4 and center.z > 0 -> relabel { face: C }\n"
        "rule A when gen < 4 or normal.x > 2 -> extrude(height: 0.1) { top: A, sides: A }\n"
    )
    program, mesh = _program(text)
    prediction = predict(program, mesh)
    assert not prediction.exact and prediction.exact_until == 3
    actual = _run(program, mesh)
    for row, real in zip(prediction.rows[:4], actual[:4], strict=True):
        assert (row.faces, row.faces_max) == (real.n_faces, real.n_faces)
    assert prediction.rows[4].faces_max >= actual[4].n_faces
    table = prediction.table()
    assert "(generations up to 3 counted exactly)" in table
    assert f"{actual[3].n_faces:,}" in table.splitlines()[4]
    assert prediction.to_dict()["exact_until"] == 3


@pytest.mark.parametrize(
    ("guard", "truth"),
    [
        ("gen == 4 and center.z > 0", {3: 0.0, 4: None}),
        ("center.z > 0 and gen == 4", {3: 0.0, 4: None}),
        ("gen < 2 or normal.x > 2", {1: 1.0, 2: None}),
        ("normal.x > 2 or gen < 2", {1: 1.0, 2: None}),
        ("gen == 1 and gen < 3 and center.z > 0", {1: None, 2: 0.0}),
    ],
)
def test_a_known_side_decides_and_and_or(guard: str, truth: dict) -> None:
    from facelsys.lang import semantics

    text = f"seed cube\nlabel A\npaint A\nrule A when {guard} -> keep\n"
    rule = compile_source(text, catalogue=CATALOGUE).program.rules[0]
    for generation, want in truth.items():
        assert semantics.value(rule.guard, {"gen": float(generation)}, ()) == want
