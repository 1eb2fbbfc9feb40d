"""`displace`, the random vertex displacement step (the paper's terrain): the offsets it draws,
what it reads at a vertex, what it leaves alone (faces, labels, lineage, paths, provenance,
the prediction), its reproducibility whatever the vertex and face order, its errors, and the
terrain example's printability."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import facelsys
from facelsys.base.hashing import geometric_lineage
from facelsys.catalogue import schemes_text
from facelsys.cli import main
from facelsys.compiler.diagnostics import CompileError
from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.driver import compile_program
from facelsys.io import load_mesh, save_mesh
from facelsys.lang import ir
from facelsys.lang.semantics import QUERIES, Context, ExpressionError
from facelsys.ops import apply_operator
from facelsys.ops.recipe import LINEAGE
from facelsys.runtime.evaluate import FaceContext, evaluate
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.predict import predict
from facelsys.schemes import SCHEMES
from facelsys.schemes.displace import VertexStep, VertexView, displaced, step_key

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TERRAIN = EXAMPLES / "terrain.flsys"


def _write(tmp_path: Path, text: str, name: str = "p.flsys") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _program(steps: str, seed: str = "cube", generations: int = 2, rules: str = "") -> str:
    return (
        f"seed {seed}\ngenerations {generations}\nrandom 5\nlabel A\nlabel B\npaint A\n"
        f"{steps}\n{rules}\n"
    )


# -- the step as the language sees it ----------------------------------------------------


def test_displace_is_a_registered_step_with_no_role(tmp_path: Path) -> None:
    spec = SCHEMES["displace"]
    assert isinstance(spec, VertexStep) and spec.roles == ()
    assert [p.name for p in spec.params] == ["amount", "free"]
    assert "displace: random vertex displacement" in schemes_text()
    path = _write(tmp_path, _program("each { displace { face: B } }"))
    with pytest.raises(CompileError, match="displace has no role 'face'"):
        compile_program(path)


def test_a_vertex_step_needs_its_move() -> None:
    spec = SCHEMES["displace"]
    with pytest.raises(ValueError, match="a vertex step needs its move"):
        dataclasses.replace(spec, move=None)


def test_the_census_keeps_every_face_and_vertex() -> None:
    census = SCHEMES["displace"].census
    made = census.made({}, {3: 4.0, 5: 2.0}, {3: 6.0, 4: 1.0}, 7.0)
    assert dict(made.per_face) == {3: [("face", 3, 1.0, 0)], 5: [("face", 5, 1.0, 0)]}
    assert made.valence == {3: 6.0, 4: 1.0} and made.vertices == 7.0 and not made.shared
    unknown = census.made({}, {4: 6.0}, None, 8.0)
    assert unknown.valence is None and unknown.vertices == 8.0


@pytest.mark.parametrize(
    ("amount", "message"),
    [
        ("any neighbour is A", "neighbour context is not available here"),
        ("i", "unknown name 'i'"),
        ("face", "unknown name 'face'"),
    ],
)
def test_amount_reads_vertex_queries_only(tmp_path: Path, amount: str, message: str) -> None:
    path = _write(tmp_path, _program(f"each {{ displace(amount: {amount}) }}"))
    with pytest.raises(CompileError, match=message):
        compile_program(path)


def test_other_scheme_arguments_stay_constant(tmp_path: Path) -> None:
    path = _write(tmp_path, _program("each { loop_style(length: size) }"))
    with pytest.raises(CompileError, match="'size' is per face; a constant is needed here"):
        compile_program(path)
    path = _write(tmp_path, _program("each { displace(free: size > 1) }"))
    with pytest.raises(CompileError, match="per face; a constant is needed here"):
        compile_program(path)


def test_amount_is_an_expression_tree_in_the_ir(tmp_path: Path) -> None:
    text = _program("each { displace(amount: 0.1 * size * max(0, center.z) / gen, free: true) }")
    program = compile_program(_write(tmp_path, text)).program
    (step,) = program.each[1:] if isinstance(program.each[0], ir.RulesPass) else program.each
    assert isinstance(step, ir.Scheme) and step.name == "displace"
    args = dict(step.args)
    assert isinstance(args["amount"], ir.Chain) and args["free"] == ir.Const(1.0, True)


# -- what it does -------------------------------------------------------------------------


def _run(path: Path, seed: int | None = None) -> PolyMesh:
    return facelsys.generate(path, seed=seed)


def test_only_vertex_positions_change(tmp_path: Path) -> None:
    """Faces, labels, label arguments, lineage, paths and provenance are the program's without
    the step, which adds no path segment: a path painted after it names the same face."""
    rules = "rule A -> extrude(height: 0.3 * size) { top: B }\npaint A at 2 on 0/top\n"
    meshes, misses = [], []
    for name, steps in (("a", "each { rules }"), ("b", "each { rules displace(amount: size) }")):
        path = _write(tmp_path, _program(steps, rules=rules), f"{name}.flsys")
        interpreter = Interpreter(compile_program(path).program)
        meshes.append(interpreter.run(interpreter.start(path.parent), 2))
        misses.append(interpreter.misses)
    a, b = meshes
    assert np.array_equal(a.face_offsets, b.face_offsets)
    assert np.array_equal(a.corner_vertex, b.corner_vertex)
    assert np.array_equal(a.face_label, b.face_label)
    assert a.face_attrs.keys() == b.face_attrs.keys()
    for name in a.face_attrs:
        assert np.array_equal(a.face_attrs[name], b.face_attrs[name]), name
    assert np.all(np.any(a.vertices != b.vertices, axis=1))
    assert [m[2] for m in misses] == [(), ()]  # the painted path found its face after the step


def test_along_the_normal_within_the_amount() -> None:
    mesh = apply_operator(seeds.icosahedron(), "extrude", [0, 3, 7]).mesh
    view = VertexView(mesh)
    amount = 0.05 + 0.1 * np.arange(mesh.n_vertices) / mesh.n_vertices
    offset = displaced(view, step_key(1, 1, 0), amount, 0.0) - mesh.vertices
    length = np.linalg.norm(offset, axis=1)
    assert np.all(length <= amount)
    assert np.allclose(np.cross(offset, view.face_normals), 0.0, atol=1e-15)
    assert np.all(np.abs(np.einsum("ij,ij->i", offset, view.face_normals)) > 0)
    # A sign drawn per vertex: about as many vertices go out as in.
    outward = np.einsum("ij,ij->i", offset, view.face_normals) > 0
    assert 0.25 < outward.mean() < 0.75


def test_free_offsets_fill_the_ball() -> None:
    mesh = seeds.torus(48, 24)
    view = VertexView(mesh)
    offset = displaced(view, step_key(3, 2, 0), 0.01, 1.0) - mesh.vertices
    length = np.linalg.norm(offset, axis=1)
    assert np.all(length <= 0.01 * (1 + 1e-12))
    # Uniform in the ball: the fraction within radius r is r^3; directions have mean 0.
    assert abs(np.mean(length < 0.01 * 0.5 ** (1 / 3)) - 0.5) < 0.05
    assert np.all(np.abs(np.mean(offset / length[:, None], axis=0)) < 0.05)
    # Not along the normals.
    along = np.abs(np.einsum("ij,ij->i", offset / length[:, None], view.face_normals))
    assert np.mean(along) < 0.7


def test_amount_is_read_at_every_vertex(tmp_path: Path) -> None:
    """`center` is the vertex's position: vertices below the middle stay where they are."""
    text = _program("each { loop_style displace(amount: 0.3 * size * max(0, center.z)) }")
    moved = _run(_write(tmp_path, text, "a.flsys"))
    plain = _run(_write(tmp_path, _program("each { loop_style }"), "b.flsys"))
    low = plain.vertices[:, 2] <= 0
    assert np.array_equal(moved.vertices[low], plain.vertices[low])
    assert not np.array_equal(moved.vertices[~low], plain.vertices[~low])


def _reference(mesh: PolyMesh) -> dict[str, np.ndarray]:
    """The vertex queries from their definitions, vertex by vertex."""
    faces = mesh.faces()
    out = {name: np.zeros(mesh.n_vertices) for name in ("degree", "size", "area")}
    normal = np.zeros((mesh.n_vertices, 3))
    lengths: dict[int, list[float]] = {v: [] for v in range(mesh.n_vertices)}
    areas: dict[int, list[float]] = {v: [] for v in range(mesh.n_vertices)}
    for face in faces:
        points = mesh.vertices[face]
        newell = sum(np.cross(points[k], points[(k + 1) % len(face)]) for k in range(len(face)))
        for k, v in enumerate(face):
            lengths[v].append(float(np.linalg.norm(points[(k + 1) % len(face)] - points[k])))
            areas[v].append(0.5 * float(np.linalg.norm(newell)))
            normal[v] += newell
    for v in range(mesh.n_vertices):
        out["degree"][v] = len(lengths[v])
        out["size"][v] = np.mean(lengths[v])
        out["area"][v] = np.mean(areas[v])
    out["normal"] = normal / np.linalg.norm(normal, axis=1)[:, None]
    out["center"] = mesh.vertices
    return out


def test_the_vertex_queries_are_their_definitions() -> None:
    mesh = apply_operator(seeds.cube(), "stellate", [1, 4]).mesh
    view = VertexView(mesh)
    ctx = FaceContext(view, np.arange(mesh.n_vertices), view.identity, 3, 9)  # type: ignore[arg-type]
    reference = _reference(mesh)
    for name, query in QUERIES.items():
        if query.context is Context.GENERATION:
            assert evaluate(ir.Query(name), ctx)[0] == 3.0
            continue
        if query.context is not Context.FACE:
            continue  # roles and paint lines: not in a step's scope
        # Every per-face query has a meaning at a vertex; a new one needs it in VertexView.
        if query.fields:
            for k, field in enumerate(query.fields):
                values = evaluate(ir.Query(f"{name}.{field}"), ctx)
                assert np.allclose(values, reference[name][:, k], atol=1e-12), name
        else:
            assert np.allclose(evaluate(ir.Query(name), ctx), reference[name]), name
    draws = evaluate(ir.Rand(0), ctx)
    assert len(np.unique(draws)) == mesh.n_vertices


def test_times_draws_anew_and_the_finally_steps_run(tmp_path: Path) -> None:
    once = _run(_write(tmp_path, _program("finally { displace }", generations=0), "a.flsys"))
    twice = _run(
        _write(tmp_path, _program("finally { displace times 2 }", generations=0), "b.flsys")
    )
    cube = seeds.cube()
    first = once.vertices - cube.vertices
    second = twice.vertices - once.vertices
    assert np.all(np.linalg.norm(first, axis=1) > 0)
    assert not np.allclose(np.abs(second), np.abs(first))


# -- reproducible ---------------------------------------------------------------------------


def test_same_seed_same_bytes_other_seed_other_mesh(tmp_path: Path) -> None:
    path = _write(tmp_path, _program("each { loop_style displace(amount: 0.2 * size) }"))
    out = [tmp_path / f"{k}.ply" for k in range(3)]
    for target, seed in zip(out, (None, None, 6), strict=True):
        argv = ["run", str(path), "-q", "--no-printability", "-o", str(target)]
        assert main([*argv, "--seed", str(seed)] if seed else argv) == 0
    assert out[0].read_bytes() == out[1].read_bytes()
    assert out[0].read_bytes() != out[2].read_bytes()
    a, c = load_mesh(out[0]), load_mesh(out[2])
    assert np.array_equal(a.corner_vertex, c.corner_vertex)
    assert np.all(np.any(a.vertices != c.vertices, axis=1))


def _renumbered(mesh: PolyMesh, rng: np.random.Generator) -> PolyMesh:
    """The same surface, its vertices and faces listed in another order (each face still
    from the same corner), as another tool may save it."""
    new_id = rng.permutation(mesh.n_vertices)
    vertices = np.empty_like(mesh.vertices)
    vertices[new_id] = mesh.vertices
    faces = [new_id[face].tolist() for face in mesh.faces()]
    order = rng.permutation(len(faces))
    return PolyMesh.from_faces(vertices, [faces[k] for k in order])


def _by_lineage(mesh: PolyMesh) -> dict[int, bytes]:
    """Each face's corner positions, by face lineage (unique here)."""
    lineage = mesh.face_attrs[LINEAGE]
    assert len(np.unique(lineage)) == mesh.n_faces
    return {int(lineage[f]): mesh.vertices[mesh.face(f)].tobytes() for f in range(mesh.n_faces)}


def test_a_renumbered_seed_mesh_gives_the_same_positions_bit_for_bit(tmp_path: Path) -> None:
    """Draws follow each vertex's identity and per-vertex sums run in an order read off it,
    so the same surface listed in another order is displaced to the same positions."""
    base = apply_operator(seeds.dodecahedron(), "extrude", [0, 5]).mesh
    other = _renumbered(base, np.random.default_rng(4))
    assert np.array_equal(
        np.sort(geometric_lineage(base.vertices, base.face_offsets, base.corner_vertex)),
        np.sort(geometric_lineage(other.vertices, other.face_offsets, other.corner_vertex)),
    )
    steps = (
        "each { loop_style displace(amount: 0.4 * size * (1 + center.x)) "
        "displace(amount: 0.1 * size, free: true) }"
    )
    results = []
    for name, mesh in (("a", base), ("b", other)):
        save_mesh(mesh, tmp_path / f"{name}.ply")
        text = _program(steps, seed=f'mesh "{name}.ply"', generations=3)
        results.append(_run(_write(tmp_path, text, f"{name}.flsys")))
    a, b = results
    assert not np.array_equal(a.vertices, b.vertices)  # listed in another order
    assert _by_lineage(a) == _by_lineage(b)


def test_vertex_identities_are_distinct_after_every_scheme() -> None:
    """Faces a scheme makes at old vertices and edges share their parent's lineage; refining
    by the neighbours tells the vertices apart from the lineages alone (positions play no
    part: the same surface moved elsewhere keeps its identities)."""
    base = SCHEMES["loop_style"].kernel(seeds.cube()).mesh
    snubbed = SCHEMES["snub"].kernel(base).mesh
    for name in sorted(n for n, s in SCHEMES.items() if not s.alias_of):
        for mesh in (SCHEMES[name].kernel(base).mesh, SCHEMES[name].kernel(snubbed).mesh):
            identity = VertexView(mesh).identity
            assert len(np.unique(identity)) == mesh.n_vertices, name
            moved = mesh.replace(vertices=2.0 * mesh.vertices)
            assert np.array_equal(VertexView(moved).identity, identity), name


def test_vertices_no_lineage_tells_apart_take_their_position() -> None:
    """A cube whose faces all carry one lineage: its corners look alike, so their positions
    tell them apart."""
    cube = seeds.cube()
    alike = cube.replace(face_attrs={LINEAGE: np.zeros(cube.n_faces, dtype=np.uint64)})
    identity = VertexView(alike).identity
    assert len(np.unique(identity)) == cube.n_vertices
    moved = alike.replace(vertices=2.0 * alike.vertices)
    assert not np.array_equal(VertexView(moved).identity, identity)


# -- bounded ------------------------------------------------------------------------------


def test_an_amount_beyond_the_largest_number_is_a_located_error(tmp_path: Path) -> None:
    path = _write(tmp_path, _program("each { displace(amount: 1e308 * size / size * 10) }"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warnings on the way
        with pytest.raises(ExpressionError) as caught:
            _run(path)
    message = str(caught.value)
    assert "scheme displace at " in message and "p.flsys:7:" in message
    assert "parameter 'amount'" in message and "of 8 vertices" in message


def test_positions_beyond_the_largest_number_are_a_located_error(tmp_path: Path) -> None:
    """An amount near the largest number on a mesh already that far out: some new positions
    are infinite, which the step refuses (no nan passed on)."""
    path = _write(tmp_path, _program("each { displace(amount: 1.7e308, free: true) }"))
    program = compile_program(path).program
    interpreter = Interpreter(program)
    start = interpreter.start(path.parent)
    far = start.replace(vertices=start.vertices * 1.7e308)
    (step,) = [s for s in program.each if isinstance(s, ir.Scheme)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ExpressionError) as caught:
            interpreter.scheme(far, step, 1)
    message = str(caught.value)
    assert message.startswith("scheme displace at ")
    assert "p.flsys:7 (generation 1) moves " in message
    assert "of 8 vertices to positions that are not finite" in message


def test_an_amount_not_finite_at_some_vertices_says_how_many(tmp_path: Path) -> None:
    path = _write(tmp_path, _program("each { displace(amount: 1 / max(0, center.z)) }"))
    with pytest.raises(ExpressionError, match=r"for 4 of 8 vertices: .*divides by zero"):
        _run(path)


# -- the prediction -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "steps",
    [
        "each { rules displace(amount: 0.1 * size) }",
        "each { loop_style displace(free: true) rules }",
        "at 2 { displace times 3 } finally { catmull_clark displace }",
    ],
)
def test_the_prediction_is_exact(tmp_path: Path, steps: str) -> None:
    rules = "rule A -> extrude(height: 0.2 * size) { top: B, sides: [A, B] }\n"
    path = _write(tmp_path, _program(steps, generations=3, rules=rules))
    program = compile_program(path).program
    interpreter = Interpreter(program)
    start = interpreter.start(path.parent)
    counts: list[int] = []
    mesh = interpreter.run(start, 3, progress=lambda g, n, m: counts.append(m.n_faces))
    mesh = interpreter.finish(mesh)
    prediction = predict(program, start)
    assert prediction.exact
    rows = prediction.rows
    assert [r.faces for r in rows[:-1]] == [start.n_faces, *counts[:-1]]
    assert rows[-1].faces == mesh.n_faces and rows[-1].vertices == mesh.n_vertices
    labels = {name: count for name, count in mesh.label_counts().items() if count}
    assert {k: v for k, v in rows[-1].per_label.items() if v} == labels


# -- the terrain ----------------------------------------------------------------------------


def _report(capsys, *argv: str) -> tuple[int, dict]:
    code = main(["run", *argv, "-q", "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_the_terrain_prints_and_a_large_relief_is_reported(tmp_path: Path, capsys) -> None:
    code, report = _report(capsys, str(TERRAIN), "-o", str(tmp_path / "t.stl"))
    assert code == 0 and report["printability"]["printable"] is True
    assert report["printability"]["findings"] == []
    code, report = _report(capsys, str(TERRAIN), "-D", "relief=2", "-o", str(tmp_path / "x.stl"))
    assert code == 0 and report["printability"]["printable"] is False
    checks = [f["check"] for f in report["printability"]["findings"]]
    assert "self_intersection" in checks


def test_the_terrain_without_its_colouring_is_predicted_exactly(tmp_path: Path) -> None:
    """The colours come from guards that read the geometry (so the example's prediction is a
    bound); the Loop-style remeshing and displacement alone are counted exactly."""
    text = TERRAIN.read_text()
    plain = "\n".join(line for line in text.splitlines() if "gen == 5" not in line)
    path = _write(tmp_path, plain, "terrain.flsys")
    program = compile_program(path).program
    interpreter = Interpreter(program)
    start = interpreter.start(path.parent)
    mesh = interpreter.finish(interpreter.run(start, program.generations))
    prediction = predict(program, start)
    assert prediction.exact and prediction.rows[-1].faces == mesh.n_faces
    assert prediction.rows[-1].faces == facelsys.generate(TERRAIN).n_faces
