"""The grammar ships in the wheel: build one, install it in a fresh venv, compile there.

The checkout is installed editable, where `facelsys.grammar` maps to `grammar/` at the top of
the repository; a wheel must carry `facelsys/grammar/flsys.lark` itself. The venv runs from an
empty folder, and the test checks that `facelsys` and its grammar are imported from the venv.

The venv's dependencies (lark, numpy, ...) are the test environment's own: a `.pth` file puts
this interpreter's site-packages folders on the venv's path, after the venv's own, so nothing is
downloaded. It is not made with `--system-site-packages`: from inside a test venv that would
show the *base* interpreter's packages, which a fresh machine does not have (the test passed only
where someone had installed the dependencies there by hand). The test checks that no module
comes from outside the venv and the test environment.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

import facelsys
from facelsys.compiler.parse import grammar_text

CHECKOUT = Path(facelsys.__file__).resolve().parents[1]
SNIPPET = textwrap.dedent(
    """
    import json, sys
    from importlib import resources
    import facelsys
    from facelsys.catalogue import default_catalogue
    from facelsys.compiler import compile_source
    from facelsys.compiler.parse import grammar_text
    program = compile_source(
        "seed cube\\nlabel A\\nrule A -> extrude(height: 0.5 * size) { top: A }\\n",
        catalogue=default_catalogue(),
    ).program
    print(json.dumps({
        "facelsys": facelsys.__file__,
        "grammar": str(resources.files("facelsys.grammar").joinpath("flsys.lark")),
        "grammar_text": grammar_text(),
        "prefix": sys.prefix,
        "rules": len(program.rules),
    }))
    print("OK")
    """
)


def run(*command: str | Path, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    result = subprocess.run(
        [str(c) for c in command],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    return result


def build_wheel(tmp_path: Path, env: dict[str, str]) -> Path:
    """Build from a copy of the project files, so the build leaves nothing in the checkout."""
    source = tmp_path / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(CHECKOUT / name, source / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in ("facelsys", "grammar"):
        shutil.copytree(CHECKOUT / name, source / name, ignore=ignore)
    wheels = tmp_path / "wheels"
    attempts = []
    for extra in ([], ["--no-build-isolation"]):  # isolated first; offline fallback
        result = run(
            sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", *extra,
            "-w", wheels, source, cwd=tmp_path, env=env,
        )  # fmt: skip
        attempts.append(result.stdout + result.stderr)
        found = sorted(wheels.glob("facelsys-*.whl"))
        if result.returncode == 0 and found:
            return found[0]
    pytest.fail("could not build a wheel:\n" + "\n----\n".join(attempts))


PURELIB = "import sysconfig; print(sysconfig.get_paths()['purelib'])"


def environment_folders() -> list[str]:
    """This interpreter's own site-packages folders (the test venv's, not the base's)."""
    paths = sysconfig.get_paths()
    return sorted({paths["purelib"], paths["platlib"]})


# In the venv: where every module comes from, as JSON, to check that none is the base's.
ORIGINS_SNIPPET = textwrap.dedent(
    """
    import json, sys
    import facelsys, lark, manifold3d, numpy, scipy, trimesh
    from facelsys.catalogue import default_catalogue
    from facelsys.compiler import compile_source
    compile_source(
        "seed cube\\nlabel A\\nrule A -> extrude { top: A }\\n", catalogue=default_catalogue()
    )
    files = sorted({
        getattr(m, "__file__", None) or "" for m in list(sys.modules.values())
    } - {""})
    print(json.dumps({"files": files, "path": sys.path, "base": sys.base_prefix}))
    """
)


@dataclass(frozen=True)
class Installed:
    wheel: Path
    venv: Path
    python: Path
    elsewhere: Path  # an empty folder to run from
    env: dict[str, str]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Installed:
    """The wheel, built from a copy of the checkout and installed into a fresh venv."""
    tmp_path = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    wheel = build_wheel(tmp_path, env)
    venv = tmp_path / "venv"
    result = run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stderr
    python = venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    result = run(python, "-c", PURELIB, cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stderr
    # The test environment's packages, as plain path entries: a .pth line is appended to
    # sys.path, the .pth files in that folder (the editable install's finder) are not run.
    (Path(result.stdout.strip()) / "facelsys-test-env.pth").write_text(
        "".join(f"{folder}\n" for folder in environment_folders())
    )
    # pip comes from the test environment but installs into the venv (its sys.prefix);
    # --ignore-installed: never touch the editable install outside the venv
    result = run(
        python, "-m", "pip", "install", "--no-deps", "--no-index", "--ignore-installed",
        "--quiet", wheel, cwd=tmp_path, env=env,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    return Installed(wheel, venv, python, elsewhere, env)


GRAMMAR_SNIPPET = textwrap.dedent(
    """
    import json, sys, sysconfig
    from pathlib import Path
    from lark import Lark
    path = Path(sysconfig.get_paths()["purelib"]) / "facelsys" / "grammar" / "flsys.lark"
    text = path.read_text(encoding="utf-8")
    Lark(text, parser="lalr", strict=True).parse(
        "seed cube\\nlabel A\\nrule A -> extrude(height: 0.5 * size) { top: A }\\n"
    )
    print(json.dumps({"path": str(path), "text": text, "prefix": sys.prefix}))
    print("OK")
    """
)


@pytest.mark.slow
def test_wheel_installs_the_grammar(installed: Installed) -> None:
    """Without importing facelsys: the grammar file is in the venv and parses a program."""
    assert "facelsys/grammar/flsys.lark" in zipfile.ZipFile(installed.wheel).namelist()
    result = run(installed.python, "-c", GRAMMAR_SNIPPET, cwd=installed.elsewhere,
                 env=installed.env)  # fmt: skip
    assert result.returncode == 0, result.stderr
    *_, data_line, ok = result.stdout.strip().splitlines()
    assert ok == "OK"
    data = json.loads(data_line)
    venv_root = installed.venv.resolve()
    assert Path(data["prefix"]).resolve() == venv_root
    assert Path(data["path"]).resolve().is_relative_to(venv_root)
    assert data["text"] == grammar_text()


def package_dirs() -> set[str]:
    """Every folder of the source tree with an __init__.py, as a dotted package name."""
    found = {
        ".".join(init.parent.relative_to(CHECKOUT).parts)
        for init in (CHECKOUT / "facelsys").rglob("__init__.py")
        if "__pycache__" not in init.parts
    }
    return found | {"facelsys.grammar"}


def test_pyproject_lists_every_package() -> None:
    listed = set(tomllib.loads((CHECKOUT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "packages"
    ])  # fmt: skip
    assert package_dirs() <= listed, sorted(package_dirs() - listed)


@pytest.mark.slow
def test_installed_wheel_compiles_a_program(installed: Installed) -> None:
    result = run(installed.python, "-c", SNIPPET, cwd=installed.elsewhere, env=installed.env)
    assert result.returncode == 0, result.stderr
    *_, data_line, ok = result.stdout.strip().splitlines()
    assert ok == "OK"
    data = json.loads(data_line)
    venv_root = installed.venv.resolve()
    assert Path(data["prefix"]).resolve() == venv_root
    assert Path(data["facelsys"]).resolve().is_relative_to(venv_root), data["facelsys"]
    assert not Path(data["facelsys"]).resolve().is_relative_to(CHECKOUT)
    assert Path(data["grammar"]).resolve().is_relative_to(venv_root), data["grammar"]
    assert data["grammar_text"] == grammar_text()
    assert data["rules"] == 1

    # the wheel's console script, on a rule file outside the checkout
    rule_file = installed.elsewhere / "spiky.flsys"
    rule_file.write_text("seed cube\nlabel A\nrule A -> extrude(height: 0.5 * size) { top: A }\n")
    script = installed.venv / ("Scripts/facelsys.exe" if os.name == "nt" else "bin/facelsys")
    result = run(script, "check", rule_file, cwd=installed.elsewhere, env=installed.env)
    assert result.returncode == 0, result.stderr
    assert "ok (1 rule, 0 warnings)" in result.stdout


@pytest.mark.slow
def test_wheel_venv_sees_no_base_packages(installed: Installed) -> None:
    """Every module the installed wheel loads comes from the venv, the test environment or the
    standard library: none from the base interpreter's site-packages, which a fresh machine
    leaves empty (a venv that saw them passed here and failed there)."""
    result = run(installed.python, "-c", ORIGINS_SNIPPET, cwd=installed.elsewhere,
                 env=installed.env)  # fmt: skip
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout.strip().splitlines()[-1])
    base = Path(data["base"]).resolve()
    allowed = [installed.venv.resolve(), *(Path(f).resolve() for f in environment_folders())]
    stdlib = Path(sysconfig.get_paths()["stdlib"]).resolve()
    base_site = [
        Path(entry).resolve()
        for entry in data["path"]
        if entry and "site-packages" in entry and Path(entry).resolve().is_relative_to(base)
    ]
    assert base_site == [], f"the base interpreter's site-packages is on the path: {base_site}"
    for name in data["files"]:
        origin = Path(name).resolve()
        if any(origin.is_relative_to(folder) for folder in allowed):
            continue
        assert origin.is_relative_to(stdlib) and "site-packages" not in origin.parts, name
