"""Files that do not behave: special files where a file is expected, files that declare more
than they hold, sparse files, symlink loops, planted files, and writes cut short by a failure
or a signal (issue 15).

Reads that could run away run in a child process under an address-space cap and a timeout
(a hang guard, not a timing): each must end with exit code 2 and a message naming the file,
never a traceback, a MemoryError or a hang.
"""

from __future__ import annotations

import json
import os
import re
import resource
import signal
import stat
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from children import default_signals

import facelsys.base.atomic
from facelsys.base.errors import MeshFormatError
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.io import MESH_FORMATS, check_writable, load_mesh, save_mesh

MEMORY = int(2.5 * 2**30)  # address space of a child: every hostile read must fit
TIMEOUT = 120  # a hang guard for a child, far above what any case takes
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def facelsys_capped(
    *args: str, cwd: Path | None = None, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """`facelsys ARGS` in a child under the memory cap and the hang guard."""
    return subprocess.run(
        [sys.executable, "-m", "facelsys.cli", *args],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        preexec_fn=_cap_memory,
        cwd=cwd,
        env={**os.environ, **(env or {})},
    )


def refused(done: subprocess.CompletedProcess[str], *fragments: str) -> str:
    """The error text of a command that refused its input cleanly (exit 2, no traceback)."""
    err = done.stderr
    assert done.returncode == 2, (done.returncode, err[-2000:])
    assert "Traceback" not in err and "MemoryError" not in err, err[-2000:]
    for fragment in fragments:
        assert fragment in err, (fragment, err[-2000:])
    return err


def cube(labels: int = 2) -> PolyMesh:
    mesh = make_seed("cube")
    names = [f"part{k}" for k in range(labels)]
    return mesh.replace(
        face_label=(np.arange(mesh.n_faces) % labels).astype(np.int32),
        labels=LabelTable.from_names(names),
    )


def listing(folder: Path) -> list[str]:
    return sorted(os.listdir(folder))


def temps(folder: Path) -> list[str]:
    return [name for name in listing(folder) if name.endswith(".tmp")]


# == writes ===================================================================================
def test_obj_and_mtl_are_committed_together(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """When either rename of the OBJ/MTL pair fails, both files stay as they were."""
    target = tmp_path / "m.obj"
    save_mesh(cube(2), target)
    before = {name: (tmp_path / name).read_bytes() for name in ("m.obj", "m.mtl")}
    replace = os.replace
    for failing in (".mtl", ".obj"):

        def fail_on(src, dst, failing=failing):
            if str(dst).endswith(failing):
                raise OSError(28, "No space left on device", str(dst))
            return replace(src, dst)

        monkeypatch.setattr(os, "replace", fail_on)
        with pytest.raises(OSError, match="No space"):
            save_mesh(cube(3), target)
        monkeypatch.setattr(os, "replace", replace)
        assert {name: (tmp_path / name).read_bytes() for name in before} == before, failing
        assert listing(tmp_path) == ["m.mtl", "m.obj"]
    save_mesh(cube(3), target)
    assert "part2" in (tmp_path / "m.mtl").read_text()
    assert load_mesh(target).labels.names == ("part0", "part1", "part2")


def test_an_mtl_that_facelsys_did_not_write_is_refused(tmp_path: Path) -> None:
    theirs = "# Blender MTL File\nnewmtl Brick\nKd 0.8 0.2 0.1\n"
    (tmp_path / "m.mtl").write_text(theirs)
    for attempt in (check_writable, lambda p: save_mesh(cube(), p)):
        with pytest.raises(MeshFormatError, match=r"m\.mtl: exists and was not written"):
            attempt(tmp_path / "m.obj")
    assert (tmp_path / "m.mtl").read_text() == theirs
    assert listing(tmp_path) == ["m.mtl"]
    done = facelsys_capped("seed", "cube", "-o", str(tmp_path / "m.obj"))
    refused(done, "m.mtl: exists and was not written by facelsys")
    assert (tmp_path / "m.mtl").read_text() == theirs
    # Its own MTL (and none at all) is no obstacle.
    save_mesh(cube(), tmp_path / "ours.obj")
    save_mesh(cube(3), tmp_path / "ours.obj")
    assert (tmp_path / "ours.mtl").read_text().startswith("# facelsys labels")


WRITER = r"""
import os, sys, time
import facelsys.base.atomic as atomic
import facelsys.io.obj as obj
import facelsys.io.ply as ply
from facelsys.io import save_mesh
from facelsys.core.seeds import make_seed

target, named = sys.argv[1], sys.argv[2] == "named"
if named:  # no O_TMPFILE: temporary files with names, as on other systems
    atomic._can_link = lambda folder, target: False

def stall(*args, **kwargs):
    yield b"x" * (1 << 20) if target.endswith(".ply") else b"# " + b"x" * (1 << 20) + b"\n"
    open(target + ".ready", "w").close()
    time.sleep(60)

ply._face_records = stall
obj._face_lines = stall
save_mesh(make_seed("cube"), target)
"""


def _start_writer(target: Path, named: bool) -> subprocess.Popen[bytes]:
    child = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(target), "named" if named else "unnamed"],
        stderr=subprocess.PIPE,
        preexec_fn=default_signals,
    )
    ready = Path(f"{target}.ready")
    deadline = time.monotonic() + TIMEOUT
    while not ready.exists():
        assert child.poll() is None, child.stderr.read().decode() if child.stderr else ""
        assert time.monotonic() < deadline, "the writer never got going"
        time.sleep(0.05)
    ready.unlink()
    return child


@pytest.mark.parametrize("named", [False, True], ids=["unnamed", "named"])
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["TERM", "HUP"])
@pytest.mark.parametrize("fmt", ["ply", "obj"])
def test_a_signal_mid_write_leaves_no_temporary_file(
    tmp_path: Path, fmt: str, signum: int, named: bool
) -> None:
    target = tmp_path / f"m.{fmt}"
    save_mesh(cube(), target)
    before = {name: (tmp_path / name).read_bytes() for name in listing(tmp_path)}
    child = _start_writer(target, named)
    if named:
        assert temps(tmp_path)  # the write is under way, in named temporary files
    child.send_signal(signum)
    child.wait(timeout=TIMEOUT)
    assert child.returncode == -signum  # still ended by the signal
    assert {name: (tmp_path / name).read_bytes() for name in listing(tmp_path)} == before


def test_after_sigkill_nothing_is_left_or_the_next_write_cleans_it(tmp_path: Path) -> None:
    target = tmp_path / "m.ply"
    for named in (False, True):
        child = _start_writer(target, named)
        child.kill()
        child.wait(timeout=TIMEOUT)
        if not named:
            assert temps(tmp_path) == []  # O_TMPFILE: the kernel dropped the unnamed file
        else:
            (stale,) = temps(tmp_path)
            assert re.fullmatch(rf"\.m\.ply\.[0-9a-f]{{6}}-{child.pid}-[0-9a-f]{{8}}\.tmp", stale)
            save_mesh(cube(), target)  # the next write of m.ply removes the dead one's file
            assert temps(tmp_path) == []
    assert listing(tmp_path) == ["m.ply"]


def test_stale_temporary_files_of_live_processes_or_others_are_kept(tmp_path: Path) -> None:
    host = facelsys.base.atomic._HOST
    alive = tmp_path / f".m.ply.{host}-{os.getppid()}-0123abcd.tmp"
    other_host = tmp_path / ".m.ply.ffffff-999999-0123abcd.tmp"
    other_name = tmp_path / f".n.ply.{host}-999999-0123abcd.tmp"
    for path in (alive, other_host, other_name):
        path.write_bytes(b"partial")
    save_mesh(cube(), tmp_path / "m.ply")
    assert alive.exists() and other_host.exists() and other_name.exists()


def test_a_symlink_output_is_written_through(tmp_path: Path) -> None:
    real = tmp_path / "real"
    real.mkdir()
    (real / "target.ply").write_bytes(b"old")
    os.chmod(real / "target.ply", 0o640)
    link = tmp_path / "out.ply"
    link.symlink_to(real / "target.ply")
    save_mesh(cube(), link)
    assert link.is_symlink() and os.readlink(link) == str(real / "target.ply")
    assert stat.S_IMODE(os.stat(real / "target.ply").st_mode) == 0o640
    assert load_mesh(link).n_faces == 6
    assert listing(real) == ["target.ply"] and listing(tmp_path) == ["out.ply", "real"]
    dangling = tmp_path / "new.ply"
    dangling.symlink_to(real / "made.ply")
    save_mesh(cube(), dangling)
    assert dangling.is_symlink() and load_mesh(real / "made.ply").n_faces == 6


def test_what_is_not_a_regular_file_is_not_written(tmp_path: Path) -> None:
    full = tmp_path / "full.ply"
    full.symlink_to("/dev/full")
    fifo = tmp_path / "pipe.ply"
    os.mkfifo(fifo)
    (tmp_path / "folder.ply").mkdir()
    loop = tmp_path / "loop.ply"
    loop.symlink_to(tmp_path / "loop2.ply")
    (tmp_path / "loop2.ply").symlink_to(loop)
    cases = {
        full: "a symlink to a character device",
        fifo: "a FIFO",
        tmp_path / "folder.ply": "a folder",
        loop: "a symlink loop",
    }
    before = listing(tmp_path)
    for path, words in cases.items():
        with pytest.raises(MeshFormatError, match=words):
            check_writable(path)
        with pytest.raises(MeshFormatError, match=words):
            save_mesh(cube(), path)
        refused(facelsys_capped("seed", "cube", "-o", str(path)), words)
    assert listing(tmp_path) == before
    assert os.readlink(full) == "/dev/full"
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


CONCURRENT = r"""
import sys
import numpy as np
from facelsys.io import save_mesh
from facelsys.core.labels import LabelTable
from facelsys.core.seeds import make_seed

k = int(sys.argv[2])
mesh = make_seed("cube")
names = [f"run{k}_{i}" for i in range(3)]
mesh = mesh.replace(face_label=(np.arange(6) % 3).astype(np.int32),
                    labels=LabelTable.from_names(names))
for _ in range(int(sys.argv[3])):
    save_mesh(mesh, sys.argv[1])
"""


def test_concurrent_writers_leave_a_matching_obj_and_mtl(tmp_path: Path) -> None:
    target = tmp_path / "m.obj"
    children = [
        subprocess.Popen([sys.executable, "-c", CONCURRENT, str(target), str(k), "20"])
        for k in range(4)
    ]
    for child in children:
        assert child.wait(timeout=TIMEOUT) == 0
    used = set(re.findall(r"^usemtl (\S+)$", target.read_text(), re.MULTILINE))
    defined = set(re.findall(r"^newmtl (\S+)$", (tmp_path / "m.mtl").read_text(), re.MULTILINE))
    assert used == defined and len(used) == 3
    assert listing(tmp_path) == ["m.mtl", "m.obj"]


# == rule files ===============================================================================
def write(path: Path, text: str | bytes) -> Path:
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


MAIN = "seed cube\nlabel A\npaint A\nimport {!r}\n".replace("{!r}", '"{}"')


def main_importing(folder: Path, target: str) -> Path:
    return write(folder / "main.flsys", MAIN.format(target))


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda d: "/dev/zero", "cannot import /dev/zero: not a .flsys file"),
        (lambda d: "/dev/urandom", "cannot import /dev/urandom: not a .flsys file"),
        (lambda d: (d / "z.flsys").symlink_to("/dev/zero") or "z.flsys", "leads to /dev/zero"),
        (lambda d: (d / "u.flsys").symlink_to("/dev/urandom") or "u.flsys", "leads to /dev/ura"),
        (lambda d: os.mkfifo(d / "p.flsys") or "p.flsys", "a FIFO (named pipe)"),
        (lambda d: (d / "d.flsys").mkdir() or "d.flsys", "a folder"),
        (lambda d: (d / "a.txt").symlink_to("/dev/zero") or "a.txt", "a.txt: not a .flsys file"),
    ],
    ids=["zero", "urandom", "link-zero", "link-urandom", "fifo", "folder", "txt-link"],
)
def test_an_import_of_a_special_file_is_refused(tmp_path: Path, make, words: str) -> None:
    main = main_importing(tmp_path, make(tmp_path))
    refused(facelsys_capped("check", str(main)), words, "main.flsys:4:1: error:")


def test_a_special_file_as_the_main_file_is_refused(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe.flsys")
    (tmp_path / "zero.flsys").symlink_to("/dev/zero")
    refused(facelsys_capped("check", str(tmp_path / "pipe.flsys")), "a FIFO")
    refused(facelsys_capped("run", str(tmp_path / "zero.flsys"), "-o", "x.ply"), "a character")


def test_symlink_loops_as_the_main_file_or_an_import(tmp_path: Path) -> None:
    (tmp_path / "loop.flsys").symlink_to(tmp_path / "loop2.flsys")
    (tmp_path / "loop2.flsys").symlink_to(tmp_path / "loop.flsys")
    refused(facelsys_capped("check", str(tmp_path / "loop.flsys")), "a symlink loop")
    main = main_importing(tmp_path, "loop.flsys")
    refused(facelsys_capped("check", str(main)), "main.flsys:4:1: error:", "a symlink loop")


def test_a_rule_file_over_the_limit_is_refused_before_it_is_read(tmp_path: Path) -> None:
    huge = tmp_path / "huge.flsys"
    with huge.open("wb") as out:
        out.write(b"seed cube\n")
        out.truncate(3 * 2**30)  # sparse: more than the child may allocate
    refused(facelsys_capped("check", str(huge)), "huge.flsys", "more than the 1.0 MiB")
    big = write(tmp_path / "big.flsys", "# padding\n" * 500_000)  # 5 MB of comments
    main = main_importing(tmp_path, "big.flsys")
    refused(facelsys_capped("check", str(main)), "main.flsys:4:1", "more than the 1.0 MiB")
    assert big.stat().st_size > 1 << 20


SECRET = "root:$6$SECRETHASH$abc:19000:0:99999:7:::\n"


def test_an_import_that_is_not_a_rule_file_is_never_echoed(tmp_path: Path) -> None:
    write(tmp_path / "shadow", SECRET)
    write(tmp_path / "notes.txt", SECRET)
    (tmp_path / "lib.flsys").symlink_to(tmp_path / "shadow")
    write(tmp_path / "binary.flsys", b"label A\n\0" + SECRET.encode())
    write(tmp_path / "latin.flsys", b"label A\n# caf\xe9 " + SECRET.encode())
    cases = {
        str(tmp_path / "shadow"): "shadow: not a .flsys file",
        "notes.txt": "cannot import notes.txt: not a .flsys file",
        "lib.flsys": "cannot import lib.flsys: it leads to",
        "binary.flsys": "binary data (a NUL byte",
        "latin.flsys": "not UTF-8 text",
    }
    for target, words in cases.items():
        done = facelsys_capped("check", "--json", str(main_importing(tmp_path, target)))
        assert "SECRETHASH" not in done.stdout + done.stderr, target
        assert done.returncode == 2 and words in done.stdout, (target, done.stdout)
        done = facelsys_capped("check", str(main_importing(tmp_path, target)))
        assert "SECRETHASH" not in done.stdout + done.stderr, target
        refused(done, words)
    # A rule file's own syntax errors still show its line.
    write(tmp_path / "broken.flsys", "label A\nrule A -> extrude(\n")
    err = refused(facelsys_capped("check", str(main_importing(tmp_path, "broken.flsys"))))
    assert "broken.flsys:3:1" in err or "broken.flsys:2:" in err
    assert "rule A -> extrude(" in err


def test_the_main_file_is_read_as_text_only(tmp_path: Path) -> None:
    write(tmp_path / "bin.flsys", b"seed cube\n\0\x01\x02" + SECRET.encode())
    done = facelsys_capped("check", str(tmp_path / "bin.flsys"))
    refused(done, "binary data (a NUL byte at byte 10)")
    assert "SECRETHASH" not in done.stderr


# == mesh files ===============================================================================
READER = r"""
import json, sys, traceback
from facelsys.io import load_mesh
for path in sys.argv[1:]:
    try:
        mesh = load_mesh(path, validate=False)
        result = {"ok": True, "faces": mesh.n_faces, "labels": list(mesh.labels.names)}
    except BaseException as error:  # what a command would have shown
        result = {"ok": False, "type": type(error).__name__, "message": str(error)}
    print(json.dumps({"path": path, **result}), flush=True)
"""


def read_capped(*paths: Path, env: dict[str, str] | None = None) -> dict[str, dict]:
    """`load_mesh` of each path in a child under the memory cap: the result by file name."""
    done = subprocess.run(
        [sys.executable, "-c", READER, *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        preexec_fn=_cap_memory,
        env={**os.environ, **(env or {})},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    results = [json.loads(line) for line in done.stdout.splitlines()]
    return {Path(r["path"]).name: r for r in results}


def format_error_of(result: dict, *fragments: str) -> str:
    assert not result["ok"] and result["type"] in ("MeshFormatError", "InputFileError"), result
    for fragment in fragments:
        assert fragment in result["message"], (fragment, result["message"])
    return result["message"]


FORMATS = tuple(MESH_FORMATS)  # every declared format, so a new one is tested here too


def test_special_files_are_not_read_as_meshes(tmp_path: Path) -> None:
    paths = {}
    for fmt in FORMATS:
        (tmp_path / f"zero.{fmt}").symlink_to("/dev/zero")
        (tmp_path / f"random.{fmt}").symlink_to("/dev/urandom")
        os.mkfifo(tmp_path / f"pipe.{fmt}")
        (tmp_path / f"folder.{fmt}").mkdir()
        (tmp_path / f"loop.{fmt}").symlink_to(f"loop.{fmt}")
        paths.update(
            {
                f"zero.{fmt}": "a character device, not a regular file",
                f"random.{fmt}": "a character device",
                f"pipe.{fmt}": "a FIFO (named pipe)",
                f"folder.{fmt}": "a folder",
                f"loop.{fmt}": "a symlink loop",
            }
        )
    results = read_capped(*(tmp_path / name for name in paths))
    for name, words in paths.items():
        format_error_of(results[name], name, words)


def test_an_mtl_that_is_a_special_file_is_refused(tmp_path: Path) -> None:
    save_mesh(cube(), tmp_path / "pipe.obj")
    (tmp_path / "pipe.mtl").unlink()
    os.mkfifo(tmp_path / "pipe.mtl")
    save_mesh(cube(), tmp_path / "zero.obj")
    (tmp_path / "zero.mtl").unlink()
    (tmp_path / "zero.mtl").symlink_to("/dev/zero")
    save_mesh(cube(), tmp_path / "absent.obj")
    (tmp_path / "absent.mtl").unlink()
    results = read_capped(tmp_path / "pipe.obj", tmp_path / "zero.obj", tmp_path / "absent.obj")
    format_error_of(results["pipe.obj"], "pipe.mtl", "a FIFO")
    format_error_of(results["zero.obj"], "zero.mtl", "a character device")
    assert results["absent.obj"]["ok"]  # a missing MTL: palette colours, as before


def sparse(path: Path, head: bytes, size: int) -> Path:
    with path.open("wb") as out:
        out.write(head)
        out.truncate(size)
    return path


PLY_HEAD = (
    b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
    b"property float y\nproperty float z\nelement face 1\n"
    b"property list uchar int vertex_indices\nend_header\n"
)


def test_sparse_files_are_refused_without_reading_them(tmp_path: Path) -> None:
    """2 GiB sparse files: over the 1 GiB default limit, refused by their size; 900 MB ones
    (under it): refused at the first NUL byte, or read only as far as their header says."""
    big, under = 2 * 2**30, 900 * 2**20
    files = {
        sparse(tmp_path / "big.obj", b"v 0 0 0\n", big): "more than the 1.0 GiB",
        sparse(tmp_path / "big.off", b"OFF\n3 1 0\n", big): "more than the 1.0 GiB",
        sparse(tmp_path / "big.ply", PLY_HEAD, big): "FACELSYS_MAX_INPUT_BYTES",
        sparse(tmp_path / "big.stl", b"", big): "more than the 1.0 GiB",
        sparse(tmp_path / "under.obj", b"v 0 0 0\n", under): "under.obj:2: binary data",
        sparse(tmp_path / "under.off", b"OFF\n3 1 0\n", under): "binary data (a NUL byte) at",
        sparse(tmp_path / "under.ply", PLY_HEAD, under): "fewer than 3 vertices",
        sparse(tmp_path / "under.stl", b"", under): "not an STL file",
    }
    results = read_capped(*files)
    for path, words in files.items():
        format_error_of(results[path.name], path.name, words)


def ply_ascii(vertex_rows: list[str], face_rows: list[str], face_props: str) -> bytes:
    head = (
        f"ply\nformat ascii 1.0\nelement vertex {len(vertex_rows)}\nproperty float x\n"
        f"property float y\nproperty float z\nelement face {len(face_rows)}\n{face_props}"
        "end_header\n"
    )
    return (head + "\n".join(vertex_rows + face_rows) + "\n").encode()


TRIANGLE = ["0 0 0", "1 0 0", "0 1 0"]
INDICES = "property list uchar int vertex_indices\n"


def test_declared_counts_are_checked_before_anything_is_allocated(tmp_path: Path) -> None:
    files = {
        # an ascii list length of 1e9: 7.45 GiB of indices were allocated before the check
        write(
            tmp_path / "length.ply",
            ply_ascii(TRIANGLE, ["1000000000 0 1 2"], INDICES.replace("uchar", "int")),
        ): "length.ply:13: wrong number of values for 'face'",
        write(tmp_path / "length8.ply", ply_ascii(TRIANGLE, ["1000000000 0 1 2"], INDICES)): (
            "length8.ply:13: a list length must be a whole number from 0 to 255 (uint8), not 1e+09"
        ),
        # 1e8 vertices of 12 bytes declared in a file of a few hundred bytes
        write(
            tmp_path / "declared.ply",
            PLY_HEAD.replace(b"vertex 3", b"vertex 100000000") + bytes(100),
        ): "element 'vertex' declares 100000000 records of at least 12 bytes",
        write(
            tmp_path / "ascii_declared.ply",
            ply_ascii(TRIANGLE, ["3 0 1 2"], INDICES).replace(b"vertex 3", b"vertex 99999999"),
        ): "element 'vertex' declares 99999999 records",
        write(tmp_path / "declared.off", "OFF\n99999999 1 0\n0 0 0\n"): (
            "declared.off:2: the file ends before all vertices and faces"
        ),
        write(tmp_path / "declared.stl", bytes(80) + struct.pack("<I", 10**8) + bytes(50)): (
            "a binary STL declaring 100000000 triangles"
        ),
    }
    results = read_capped(*files)
    for path, words in files.items():
        format_error_of(results[path.name], words)


def test_malformed_meshes_are_format_errors_with_their_place(tmp_path: Path) -> None:
    save_mesh(cube(), tmp_path / "nan.obj")
    write(tmp_path / "nan.mtl", "# made by hand\nnewmtl part0\nKd nan 0 0\nnewmtl part1\n")
    files = {
        write(tmp_path / "float_length.ply", ply_ascii(TRIANGLE, ["3 0 1 2"], INDICES).replace(
            b"list uchar int", b"list float int")): "float_length.ply:8: a list's length type",
        write(tmp_path / "half.ply", ply_ascii(TRIANGLE, ["4.5 0 1 2 2"], INDICES)): (
            "half.ply:13: a list length must be a whole number from 0 to 255 (uint8), not 4.5"
        ),
        write(tmp_path / "half_index.ply", ply_ascii(TRIANGLE, ["3 0 1 2.5"], INDICES)): (
            "half_index.ply:13: 'vertex_indices' must be a whole number"
        ),
        write(tmp_path / "byte.ply", ply_ascii(TRIANGLE, ["3 0 1 2 300"], INDICES
              + "property uchar red\n")): "byte.ply:14: 'red' must be a whole number from 0 to 255",
        write(tmp_path / "empty.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n"): "no faces",
        write(tmp_path / "empty.ply", ply_ascii(TRIANGLE, [], INDICES)): "no faces",
        tmp_path / "nan.obj": "nan.mtl:3: Kd values must be finite numbers",
        write(tmp_path / "nul.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\x003\n"): (
            "nul.obj:4: binary data (a NUL byte) at byte 29"
        ),
    }  # fmt: skip
    results = read_capped(*files)
    for path, words in files.items():
        format_error_of(results[path.name], path.name, words)


def test_stats_of_a_mesh_without_faces_is_a_clean_error(tmp_path: Path) -> None:
    write(tmp_path / "empty.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n")
    refused(facelsys_capped("stats", str(tmp_path / "empty.off")), "empty.off: no faces")


def glb_bytes(document: dict, binary: bytes) -> bytes:
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    length = 12 + 8 + len(text) + 8 + len(binary)
    return (
        struct.pack("<4sII", b"glTF", 2, length)
        + struct.pack("<I4s", len(text), b"JSON")
        + text
        + struct.pack("<I4s", len(binary), b"BIN\x00")
        + binary
    )


def points_glb(mode: int = 0, count: int = 3) -> bytes:
    positions = np.eye(3, dtype="<f4").tobytes()
    document = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": mode}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 1]}
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(positions)}],
        "buffers": [{"byteLength": len(positions)}],
    }  # fmt: skip
    return glb_bytes(document, positions)


def cube_3mf(tmp_path: Path, edit=None) -> Path:
    path = tmp_path / "cube.3mf"
    save_mesh(cube(3), path)
    if edit is None:
        return path
    with zipfile.ZipFile(path) as package:
        parts = {name: package.read(name) for name in package.namelist()}
    parts["3D/3dmodel.model"] = edit(parts["3D/3dmodel.model"])
    edited = tmp_path / "edited.3mf"
    with zipfile.ZipFile(edited, "w", zipfile.ZIP_DEFLATED) as package:
        for name, data in parts.items():
            package.writestr(name, data)
    return edited


def test_triangle_files_that_hold_other_things_are_format_errors(tmp_path: Path) -> None:
    bomb = b'<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">]>\n<model/>'
    files = {
        write(tmp_path / "points.glb", points_glb(0)): "primitive 0 of mesh 0 holds points",
        write(tmp_path / "strip.glb", points_glb(5)): "holds triangle strips",
        write(tmp_path / "overrun.glb", points_glb(4, 10**6)): (
            "accessor 0 declares 1000000 elements, more than buffer view 0 holds"
        ),
        write(tmp_path / "short.glb", points_glb(4)[:-8]): "the header declares",
    }
    index = cube_3mf(tmp_path, lambda xml: xml.replace(b'v3="', b'v3="9', 1))
    files[index.rename(tmp_path / "index.3mf")] = "triangle 0: vertex index 9"
    dtd = cube_3mf(tmp_path, lambda xml: bomb)
    files[dtd.rename(tmp_path / "dtd.3mf")] = "a DTD; 3MF parts have none"
    results = read_capped(*files)
    for path, words in files.items():
        format_error_of(results[path.name], path.name, words)


def test_a_3mf_that_unpacks_past_the_limit_is_refused(tmp_path: Path) -> None:
    padded = cube_3mf(
        tmp_path, lambda xml: xml.replace(b"<resources>", b" " * 3_000_000 + b"<resources>", 1)
    )
    assert padded.stat().st_size < 1_000_000  # it compresses well: a small zip bomb
    results = read_capped(padded, env={"FACELSYS_MAX_INPUT_BYTES": "2000000"})
    format_error_of(results["edited.3mf"], "unpacks to more than 2000000 bytes")
    assert read_capped(padded)["edited.3mf"]["ok"]


def test_3mf_is_read_without_trimesh_lxml_or_networkx(tmp_path: Path) -> None:
    path = cube_3mf(tmp_path)
    code = (
        "import sys\n"
        "for name in ('trimesh', 'lxml', 'networkx'):\n"
        "    sys.modules[name] = None  # as if not installed\n"
        f"{READER}"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=TIMEOUT
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["ok"], result
    assert result["faces"] == 12 and result["labels"] == ["part0", "part1", "part2"]


def test_the_input_limit_is_the_environment_s(tmp_path: Path) -> None:
    save_mesh(cube(), tmp_path / "m.ply")
    size = (tmp_path / "m.ply").stat().st_size
    results = read_capped(tmp_path / "m.ply", env={"FACELSYS_MAX_INPUT_BYTES": str(size - 1)})
    format_error_of(results["m.ply"], "set FACELSYS_MAX_INPUT_BYTES to read more")
    assert read_capped(tmp_path / "m.ply", env={"FACELSYS_MAX_INPUT_BYTES": str(size)})["m.ply"][
        "ok"
    ]
    done = facelsys_capped("stats", str(tmp_path / "m.ply"), env={"FACELSYS_MAX_INPUT_BYTES": "1G"})
    refused(done, "FACELSYS_MAX_INPUT_BYTES must be a positive whole number of bytes")


def test_cases_found_by_mutating_files(tmp_path: Path) -> None:
    """Byte mutations of small files of every format, kept as cases: each is a
    MeshFormatError (or, for the label, read), never another exception."""
    good = cube_3mf(tmp_path)
    data = bytearray(good.read_bytes())
    with zipfile.ZipFile(good) as package:
        info = package.getinfo("3D/3dmodel.model")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    data[start + info.compress_size // 2] ^= 0x20  # inside the deflated model
    files = {write(tmp_path / "crc.3mf", bytes(data)): "not a readable 3MF (zip) package"}
    encoding = cube_3mf(tmp_path, lambda xml: xml.replace(b"utf-8", b"uf-8", 1))
    files[encoding.rename(tmp_path / "encoding.3mf")] = "unknown encoding"
    positions = np.eye(3, dtype="<f4").tobytes()
    indices = np.array([0, 1, 7], dtype="<u4").tobytes()
    document = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 1]},
            {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 12},
        ],
        "buffers": [{"byteLength": 48}],
    }  # fmt: skip
    files[write(tmp_path / "index.glb", glb_bytes(document, positions + indices))] = (
        "triangle 0: vertex index 7 out of range (3 vertices)"
    )
    save_mesh(cube(), tmp_path / "label.ply")
    named = (tmp_path / "label.ply").read_bytes().replace(b"label 0 part0", b"label 0 *art", 1)
    write(tmp_path / "label.ply", named)
    results = read_capped(*files, tmp_path / "label.ply")
    for path, words in files.items():
        format_error_of(results[path.name], path.name, words)
    assert results["label.ply"]["ok"] and results["label.ply"]["labels"][0] == "_art"
