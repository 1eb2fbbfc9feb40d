"""Hostile input is normal input: whatever the rule file, mesh file, special file or number,
every command ends with exit 0, 1 or 2 and a message, never a traceback or a hang, and writes
nothing when it fails.

The cases (tests/hostile_cases.py) run in a worker process under a 2 GB address-space cap and
a 30 s alarm per case (tests/hostile_worker.py); a case that kills or hangs the worker is
reported and the worker restarted past it. Cases are made from a fixed random seed, so every
run tries the same ones.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

from hostile_cases import EXAMPLES, deep_programs, mesh_variants, mutations, special_files

import facelsys

HERE = Path(__file__).resolve().parent
MEMORY = 2 * 10**9  # the goal: no run over 2 GB that a budget should refuse
TIMEOUT = 30


def run_cases(cases: list[tuple[str, list[str]]], cwd: Path) -> dict[str, dict]:
    """Every case's result, by name; a case that killed or hung the worker says so."""
    results: dict[str, dict] = {}
    pending = list(cases)
    while pending:
        job = {"cases": pending, "timeout": TIMEOUT, "memory": MEMORY, "cwd": str(cwd)}
        process = subprocess.Popen(
            [sys.executable, str(HERE / "hostile_worker.py")],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert process.stdin is not None and process.stdout is not None
        process.stdin.write(json.dumps(job) + "\n")
        process.stdin.close()
        current = None
        try:
            for line in process.stdout:
                record = json.loads(line)
                if record.get("started"):
                    current = record["name"]
                else:
                    results[record["name"]] = record
                    current = None
            process.wait(timeout=TIMEOUT + 30)
        except subprocess.TimeoutExpired:
            process.kill()
        stderr = process.stderr.read() if process.stderr else ""
        if current is None:
            break
        results[current] = {
            "name": current,
            "code": process.returncode,
            "escaped": f"the worker died (exit {process.returncode}): {stderr[-2000:]}",
            "stderr": "",
            "stdout": "",
        }
        done = set(results)
        pending = [case for case in pending if case[0] not in done]
    return results


def said_why(result: dict) -> bool:
    """An error on stderr, or (exit 1 of validate and stats) the failed checks on stdout."""
    err, out = result["stderr"], result.get("stdout", "")
    return "facelsys: " in err or "error" in err or (result["code"] == 1 and "FAIL" in out)


def problems(results: dict[str, dict], outputs: dict[str, Path]) -> list[str]:
    found = []
    for name, result in sorted(results.items()):
        code, err = result["code"], result["stderr"]
        if result["escaped"]:
            found.append(f"{name}: {result['escaped'].strip().splitlines()[-1][:300]}")
        elif code not in (0, 1, 2):
            found.append(f"{name}: exit {code}")
        elif "Traceback" in err:
            found.append(f"{name}: a traceback on stderr")
        elif code != 0 and not said_why(result):
            found.append(f"{name}: exit {code} without a message")
        target = outputs.get(name)
        if code not in (None, 0) and target is not None and target.exists():
            found.append(f"{name}: exit {code} but {target.name} was written")
    return found


def assert_no_problems(results: dict[str, dict], outputs: dict[str, Path], expected: int) -> None:
    assert len(results) == expected
    found = problems(results, outputs)
    assert not found, f"{len(found)} of {expected} cases:\n" + "\n".join(found[:40])


def test_mutated_rule_files(tmp_path: Path) -> None:
    rng = random.Random(20261219)
    cases, outputs = [], {}
    for example in EXAMPLES:
        text = example.read_text()
        for k, mutated in enumerate(mutations(text, rng, 25)):
            name = f"{example.stem}-{k}"
            source = tmp_path / f"{name}.flsys"
            source.write_text(mutated, encoding="utf-8", errors="surrogatepass")
            for support in example.parent.glob("*.obj"):  # seed mesh files beside it
                target = tmp_path / support.name
                if not target.exists():
                    target.symlink_to(support)
            out = tmp_path / f"{name}.ply"
            outputs[f"run {name}"] = out
            cases.append(
                (
                    f"run {name}",
                    [
                        "run",
                        str(source),
                        "-o",
                        str(out),
                        "-q",
                        "--no-printability",
                        "--max-faces",
                        "100000",
                    ],
                )
            )
            if k % 3 == 0:
                cases.append((f"predict {name}", ["check", "--predict", str(source)]))
    assert_no_problems(run_cases(cases, tmp_path), outputs, len(cases))


def test_deep_nesting_and_huge_numbers(tmp_path: Path) -> None:
    cases, outputs = [], {}
    for name, text in deep_programs().items():
        source = tmp_path / f"{name}.flsys"
        source.write_text(text)
        out = tmp_path / f"{name}.ply"
        outputs[f"run {name}"] = out
        cases += [
            (f"run {name}", ["run", str(source), "-o", str(out), "-q", "--max-faces", "100000"]),
            (f"predict {name}", ["check", "--predict", str(source)]),
            (f"explain {name}", ["explain", str(source), "--face", "0", "-n", "2"]),
        ]
    spiky = str(EXAMPLES[0].parent / "spiky-cube.flsys")
    cases += [
        ("run -n 480", ["run", spiky, "-n", "480", "-o", str(tmp_path / "x.ply"), "-q"]),
        ("predict -n 480", ["check", "--predict", spiky, "-D", "h=2"]),
        ("explain -n 12", ["explain", spiky, "-n", "12", "--face", "0"]),
        ("view -n 480", ["view", spiky, "-n", "480", "-o", str(tmp_path / "x.html"), "-q"]),
        ("family 0..480", ["family", spiky, "--gens", "0..480", "-o", str(tmp_path / "f"), "-q"]),
        ("seed torus huge", ["seed", "torus", "100000", "100000", "-o", str(tmp_path / "t.ply")]),
        ("seed prism 1e30", ["seed", "prism(1e30)", "-o", str(tmp_path / "p.ply")]),
        ("-D huge", ["run", spiky, "-D", "h=1e308", "-o", str(tmp_path / "y.ply"), "-q"]),
        ("-D nan", ["run", spiky, "-D", "h=nan", "-o", str(tmp_path / "y.ply"), "-q"]),
    ]
    outputs["run -n 480"] = tmp_path / "x.ply"
    assert_no_problems(run_cases(cases, tmp_path), outputs, len(cases))


def test_special_files_where_files_go(tmp_path: Path) -> None:
    special = special_files(tmp_path)
    cases, outputs = [], {}
    for kind, path in special.items():
        importer = tmp_path / f"imports-{kind}.flsys"
        importer.write_text(f'import "{path}"\nseed cube\nlabel A\n')
        seeded = tmp_path / f"seeds-{kind}.flsys"
        seeded.write_text(f'seed mesh "{path}"\nlabel A\n')
        out = tmp_path / f"{kind}.ply"
        outputs[f"run seed {kind}"] = out
        cases += [
            (f"check {kind}", ["check", str(path)]),
            (f"import {kind}", ["check", str(importer)]),
            (f"run seed {kind}", ["run", str(seeded), "-o", str(out), "-q"]),
        ]
        as_mesh = tmp_path / f"mesh-{kind}.obj"  # the same special file, named as a mesh
        as_mesh.symlink_to(path)
        cases.append((f"validate {kind}", ["validate", str(as_mesh)]))
        mtl = tmp_path / f"mtllib-{kind}.obj"
        mtl.write_text(f"mtllib {path}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        cases.append((f"mtllib {kind}", ["stats", str(mtl)]))
    shadow = tmp_path / "shadow.flsys"
    shadow.write_text('import "/etc/shadow"\nseed cube\nlabel A\n')
    cases.append(("import /etc/shadow", ["check", str(shadow)]))
    cube = tmp_path / "cube.obj"
    facelsys.save_mesh(facelsys.make_seed("cube"), cube)
    cases += [
        ("write /dev/full", ["apply", "extrude", str(cube), "-o", "/dev/full.ply"]),
        ("write into a folder", ["apply", "extrude", str(cube), "-o", str(tmp_path)]),
        (
            "write a missing folder",
            ["apply", "extrude", str(cube), "-o", str(tmp_path / "no" / "x.ply")],
        ),
    ]
    results = run_cases(cases, tmp_path)
    assert_no_problems(results, outputs, len(cases))
    echoed = results["import /etc/shadow"]["stderr"]
    first = Path("/etc/shadow").read_text(errors="replace").split("\n", 1)[0]
    assert first[:8] not in echoed, "a file that is not a rule file was echoed"


def test_damaged_mesh_files(tmp_path: Path) -> None:
    cube = facelsys.make_seed("cube")
    files = {}
    for suffix in ("obj", "ply", "off", "stl", "glb", "3mf"):
        path = tmp_path / f"cube.{suffix}"
        facelsys.save_mesh(cube, path)
        files[suffix] = path.read_bytes()
    rng = random.Random(7)
    cases, outputs = [], {}
    for name, suffix, data in mesh_variants(files, rng, 8):
        path = tmp_path / f"{name}.{suffix}"
        path.write_bytes(data)
        out = tmp_path / f"{name}-out.ply"
        outputs[f"apply {name}"] = out
        cases += [
            (f"validate {name}", ["validate", str(path)]),
            (f"stats {name}", ["stats", str(path), "--json"]),
            (f"apply {name}", ["apply", "extrude", str(path), "-o", str(out), "-q"]),
        ]
    assert_no_problems(run_cases(cases, tmp_path), outputs, len(cases))


def test_the_harness_sees_what_a_user_would() -> None:
    """The harness itself: an escaping exception, a hang and a silent failure are reported."""
    results = {
        "boom": {"code": None, "stderr": "", "escaped": "Traceback ...\nTypeError: x"},
        "hung": {"code": None, "stderr": "", "escaped": "hang: past the alarm"},
        "quiet": {"code": 2, "stderr": "", "escaped": None},
        "fine": {"code": 2, "stderr": "facelsys: error: no", "escaped": None},
        "invalid": {"code": 1, "stderr": "", "stdout": "  FAIL closed", "escaped": None},
    }
    found = problems(results, {})
    assert sorted(f.split(":")[0] for f in found) == ["boom", "hung", "quiet"]


def test_the_worker_reports_a_traceback_and_survives_a_crash(tmp_path: Path) -> None:
    missing = str(tmp_path / "nothere.ply")
    results = run_cases([("ok", ["seeds"]), ("bad", ["validate", missing])], tmp_path)
    assert results["ok"]["code"] == 0 and results["bad"]["code"] == 2
    assert not problems(results, {})
