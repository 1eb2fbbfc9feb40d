"""Atomic file replacement: a writer that fails midway leaves no partial file behind, and a
group of files (an OBJ and its MTL) is committed all together or not at all.

Exports are often large and slicers or viewers may watch the output path, so every writer
writes a temporary file in the target's folder (same file system, so a rename is atomic),
flushes it to disk, and only then renames it over the target. What that guarantees:

- **Failure, Ctrl-C, SIGTERM, SIGHUP**: the temporary files are removed and every target is
  left as it was. While a write is open in the main thread, SIGTERM and SIGHUP (when their
  handler is the default one) raise inside the writer, the files are cleaned up, and the
  signal is then delivered again so the process still ends by it.
- **SIGKILL, power loss**: where the system allows (Linux `O_TMPFILE`), the data is written to
  an unnamed file that the kernel discards with the process; it gets a name only for the
  instant of the commit. Elsewhere temporary files are named `.NAME.<host>-<pid>-<random>.tmp`,
  and the next write of `NAME` removes those of processes of this host that no longer run.
- **Several files**: each is written in full and fsynced, then, holding a lock on the folder
  (so concurrent facelsys processes do not interleave their renames), each existing target is
  kept under a temporary hard link and the new files are renamed into place one by one; if a
  rename fails, the ones already made are rolled back to the kept files. Signals are held for
  the few system calls of the commit.
- **Symlinks**: a target that is a symlink is written through: the file it points to is
  replaced (atomically, in its own folder) and the link stays. A target, or a symlink's
  target, that exists and is not a regular file (a device such as `/dev/full`, a FIFO, a
  folder) is refused before anything is written, and so is a symlink loop.
- **Modes**: a replaced file keeps its permission bits; a new file gets 0o666 less the umask.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import hashlib
import os
import re
import secrets
import signal
import socket
import stat
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from facelsys.base.errors import MeshFormatError
from facelsys.base.files import SYMLINK_LOOP, file_kind

PathLike = str | os.PathLike[str]

_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
_HELD = {*_SIGNALS, signal.SIGINT}  # held during a commit's renames
_HOST = hashlib.sha256(socket.gethostname().encode()).hexdigest()[:6]
_TEMP = re.compile(r"\.(?P<name>.+)\.(?P<host>[0-9a-f]{6})-(?P<pid>\d+)-[0-9a-f]{8}\.tmp\Z")
_live: set[str] = set()  # named temporary files of this process, removed at exit
_live_lock = threading.Lock()


class WriteTargetError(MeshFormatError):
    """A path that facelsys will not write: not a regular file, a symlink to one, a loop."""


class _Terminated(BaseException):
    """SIGTERM or SIGHUP arrived while a file was being written (raised by our handler)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@dataclass
class _Target:
    given: Path  # the path as asked for (messages)
    real: Path  # where the bytes go: `given`, or the file its symlinks lead to
    mode: int  # permission bits for the new file
    exists: bool
    fd: int = -1
    unnamed: bool = False  # an O_TMPFILE file, named only at commit
    temp: str | None = None  # the temporary file's name, once it has one
    backup: str | None = None  # a hard link to the replaced file, for a rollback
    committed: bool = False
    handle: IO[Any] | None = field(default=None, repr=False)


def _kind(mode: int) -> str:

    return file_kind(mode)


def _resolve(path: PathLike, follow_symlinks: bool = True) -> _Target:
    """Where a write of `path` goes, refusing what must not be written. Without
    `follow_symlinks` a symlink at `path` is itself replaced by the new file."""
    given = Path(path)
    try:
        link = os.lstat(given)
    except FileNotFoundError:
        link = None
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise WriteTargetError(f"{given}: {SYMLINK_LOOP}; nothing written") from None
        raise
    real = given
    if link is not None and stat.S_ISLNK(link.st_mode) and not follow_symlinks:
        link = None  # replaced like a missing file: the new file takes the link's place
    if link is not None and stat.S_ISLNK(link.st_mode):
        try:
            status = os.stat(given)
        except FileNotFoundError:
            status = None  # a dangling link: the file it names is created
        except OSError as error:
            if error.errno == errno.ELOOP:
                raise WriteTargetError(f"{given}: {SYMLINK_LOOP}; nothing written") from None
            raise
        real = Path(os.path.realpath(given))
        if status is not None and not stat.S_ISREG(status.st_mode):
            raise WriteTargetError(
                f"{given}: a symlink to {_kind(status.st_mode)} ({real}); facelsys writes "
                "only regular files (give the path of a file instead)"
            )
    else:
        status = link
        if status is not None and not stat.S_ISREG(status.st_mode):
            raise WriteTargetError(
                f"{given}: {_kind(status.st_mode)}, not a regular file; facelsys writes only "
                "regular files"
            )
    folder = real.parent if str(real.parent) else Path(".")
    if not folder.is_dir():
        raise WriteTargetError(f"{given}: the folder {str(folder)!r} does not exist")
    if status is not None:
        mode = status.st_mode & 0o7777
    else:
        umask = os.umask(0o022)  # reading the umask means setting it; restore at once
        os.umask(umask)
        mode = 0o666 & ~umask
    return _Target(given, real, mode, status is not None)


def check_target(path: PathLike) -> None:
    """Raise `WriteTargetError` now if a write of `path` would be refused (see the module
    docstring), without creating anything."""
    _resolve(path)


def _folder(target: _Target) -> str:
    return str(target.real.parent) if str(target.real.parent) else "."


# -- temporary files ------------------------------------------------------------------------
_unnamed_ok: dict[int, bool] = {}  # per device: O_TMPFILE files can be linked into it


def _temp_name(target: _Target) -> str:
    return os.path.join(
        _folder(target), f".{target.real.name}.{_HOST}-{os.getpid()}-{secrets.token_hex(4)}.tmp"
    )


def _named_temp(target: _Target, mode: int = 0o600) -> tuple[int, str]:
    """A new file under a temporary name (registered for removal at exit)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    while True:
        name = _temp_name(target)
        try:
            fd = os.open(name, flags, mode)
        except FileExistsError:
            continue
        with _live_lock:
            _live.add(name)
        return fd, name


def _open_temp(target: _Target) -> None:
    """An unnamed O_TMPFILE file in the target's folder where the system can link one into
    it, else a named temporary file."""
    tmpfile = getattr(os, "O_TMPFILE", 0)
    if tmpfile and os.path.isdir("/proc/self/fd"):
        folder = _folder(target)
        device = os.stat(folder).st_dev
        if device not in _unnamed_ok:
            _unnamed_ok[device] = _can_link(folder, target)
        if _unnamed_ok[device]:
            try:
                target.fd = os.open(folder, _TMPFILE_FLAGS, 0o600)
            except OSError:
                pass
            else:
                target.unnamed = True
                return
    target.fd, target.temp = _named_temp(target)


_TMPFILE_FLAGS = getattr(os, "O_TMPFILE", 0) | os.O_WRONLY | getattr(os, "O_CLOEXEC", 0)


def _can_link(folder: str, target: _Target) -> bool:
    """Whether O_TMPFILE files can be made in `folder` and given a name there (linkat
    through /proc): tried once per file system, on a file of its own."""
    try:
        fd = os.open(folder, _TMPFILE_FLAGS, 0o600)
    except OSError:
        return False
    try:
        name = _temp_name(target)
        _link_fd(fd, name)
    except OSError:
        return False
    else:
        os.unlink(name)
        return True
    finally:
        os.close(fd)


def _link_fd(fd: int, name: str) -> None:
    """Give the file open as `fd` the name `name`: linkat(2) of /proc/self/fd/N with
    AT_SYMLINK_FOLLOW (os.link calls plain link(2), which would link the /proc symlink,
    unless a directory descriptor is given)."""
    folder = os.open(os.path.dirname(name) or ".", os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.link(
            f"/proc/self/fd/{fd}", os.path.basename(name), dst_dir_fd=folder, follow_symlinks=True
        )
    finally:
        os.close(folder)


def _name_unnamed(target: _Target) -> None:
    """Give an O_TMPFILE file its temporary name (the commit's first step)."""
    while True:
        name = _temp_name(target)
        with _live_lock:
            _live.add(name)
        try:
            _link_fd(target.fd, name)
        except FileExistsError:
            with _live_lock:
                _live.discard(name)
            continue
        except BaseException:
            with _live_lock:
                _live.discard(name)
            raise
        target.temp = name
        return


def _remove(name: str | None) -> None:
    if name is None:
        return
    with contextlib.suppress(FileNotFoundError):
        os.unlink(name)
    with _live_lock:
        _live.discard(name)


@atexit.register
def _remove_live() -> None:
    """Temporary files of writes that never finished (an exit from another thread)."""
    with _live_lock:
        names = list(_live)
    for name in names:
        with contextlib.suppress(OSError):
            os.unlink(name)


def remove_stale_temps(folder: PathLike, name: str) -> list[str]:
    """Remove `.NAME.<host>-<pid>-<random>.tmp` files in `folder` left by processes of this
    host that no longer run (killed mid-write), owned by this user; returns their names."""
    removed = []
    try:
        entries = os.listdir(folder)
    except OSError:
        return removed
    prefix = f".{name}."
    for entry in entries:
        if not entry.startswith(prefix):
            continue
        match = _TEMP.match(entry)
        if not match or match["name"] != name or match["host"] != _HOST:
            continue
        pid = int(match["pid"])
        if pid == os.getpid() or _alive(pid):
            continue
        full = os.path.join(folder, entry)
        try:
            if os.lstat(full).st_uid != os.geteuid():
                continue
            os.unlink(full)
        except OSError:
            continue
        removed.append(full)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: another user's live process
        return True
    return True


# -- signals --------------------------------------------------------------------------------
def _raise_terminated(signum: int, _frame: Any) -> None:
    raise _Terminated(signum)


@contextlib.contextmanager
def _signals_raise() -> Iterator[list[int]]:
    """While writing in the main thread, SIGTERM and SIGHUP whose handler is the default one
    raise `_Terminated` (so the temporary files are removed); yields the signals taken."""
    taken: list[int] = []
    if threading.current_thread() is threading.main_thread():
        for signum in _SIGNALS:
            with contextlib.suppress(ValueError, OSError):
                if signal.getsignal(signum) is signal.SIG_DFL:
                    signal.signal(signum, _raise_terminated)
                    taken.append(signum)
    try:
        yield taken
    finally:
        for signum in taken:
            with contextlib.suppress(ValueError, OSError):
                signal.signal(signum, signal.SIG_DFL)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGTERM, SIGHUP and SIGINT for the few system calls of a commit (main thread)."""
    held = False
    if hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread():
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
        held = True
    try:
        yield
    finally:
        if held:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def _folder_locks(folders: Sequence[str]) -> Iterator[None]:
    """Exclusive `flock`s on the folders (sorted, so two writers cannot deadlock): concurrent
    commits into one folder take turns. Best effort where folders cannot be locked."""
    import fcntl

    fds = []
    try:
        for folder in sorted(set(folders)):
            try:
                fd = os.open(folder, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
            except OSError:
                continue
            fds.append(fd)
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        for fd in fds:
            os.close(fd)  # closing releases the lock


# -- the write ------------------------------------------------------------------------------
@contextlib.contextmanager
def atomic_files(
    paths: Sequence[PathLike],
    mode: str = "wb",
    follow_symlinks: bool = True,
    permissions: int | None = None,
) -> Iterator[list[IO[Any]]]:
    """Open a temporary file for each of `paths` (`mode` "w" text UTF-8 or "wb") and move them
    all onto their paths only when the `with` block finishes without an exception; on any
    failure none is changed (see the module docstring). Without `follow_symlinks`, a symlink
    at a path is replaced by the new file instead of written through (for files such as
    caches in folders others may write to). `permissions` replaces the mode bits the files
    would get."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    targets = [_resolve(p, follow_symlinks) for p in paths]
    reals = [t.real for t in targets]
    if len({os.path.normcase(os.path.abspath(r)) for r in reals}) != len(reals):
        raise WriteTargetError(f"{targets[0].given}: the files to write are one and the same")
    for target in targets:
        remove_stale_temps(_folder(target), target.real.name)
    with _signals_raise() as taken:
        try:
            try:
                encoding = {"encoding": "utf-8", "newline": "\n"} if mode == "w" else {}
                for target in targets:
                    _open_temp(target)
                    target.handle = os.fdopen(target.fd, mode, **encoding)
                yield [t.handle for t in targets]  # type: ignore[misc]
                for target in targets:
                    handle = target.handle
                    assert handle is not None
                    handle.flush()
                    os.fsync(handle.fileno())
                    os.fchmod(handle.fileno(), target.mode if permissions is None else permissions)
                _commit(targets)
            finally:
                with _signals_held():  # a signal now must not cut the clean-up short
                    _close_and_clean(targets)
        except _Terminated as stop:
            if stop.signum in taken:  # ours to deliver: end the process as the signal would
                signal.signal(stop.signum, signal.SIG_DFL)
                os.kill(os.getpid(), stop.signum)
            raise
    for folder in dict.fromkeys(_folder(t) for t in targets):
        _fsync_directory(folder)


def _close_and_clean(targets: list[_Target]) -> None:
    """Close every temporary file; remove those not renamed into place."""
    for target in targets:
        if target.handle is not None:
            with contextlib.suppress(OSError):
                target.handle.close()
        elif target.fd >= 0:
            with contextlib.suppress(OSError):
                os.close(target.fd)
        if not target.committed:
            _remove(target.temp)


@contextlib.contextmanager
def atomic_write(
    path: PathLike, mode: str = "wb", follow_symlinks: bool = True, permissions: int | None = None
) -> Iterator[IO[Any]]:
    """Open a temporary file beside `path` for writing (`mode` "w" text UTF-8 or "wb"),
    and move it onto `path` only when the `with` block finishes without an exception (see
    `atomic_files` for the options)."""
    with atomic_files([path], mode, follow_symlinks, permissions) as (handle,):
        yield handle


def _commit(targets: list[_Target]) -> None:
    """Rename every temporary file onto its target, or, if one rename fails, put back the
    targets already replaced (from hard links kept for that) and raise."""
    with _signals_held(), _folder_locks([_folder(t) for t in targets]):
        done: list[_Target] = []
        try:
            for target in targets:
                if target.unnamed:
                    _name_unnamed(target)
                if target.exists and len(targets) > 1:
                    target.backup = _keep(target)
            for target in targets:
                assert target.temp is not None
                os.replace(target.temp, target.real)
                done.append(target)
                target.committed = True
        except BaseException:
            for target in reversed(done):
                with contextlib.suppress(OSError):
                    if target.backup is not None:
                        os.replace(target.backup, target.real)
                        target.backup = None
                    elif not target.exists:
                        os.unlink(target.real)
                    # else: no hard link could be kept; the new file stays (said above)
                target.committed = False
            raise
        finally:
            for target in targets:
                _remove(target.backup)
                if target.committed:
                    with _live_lock:
                        _live.discard(target.temp)  # renamed: the name is the target's now


def _keep(target: _Target) -> str | None:
    """A hard link to the file about to be replaced, under a temporary name (None where the
    file system has no hard links: that target then cannot be rolled back)."""
    while True:
        name = _temp_name(target)
        with _live_lock:
            _live.add(name)
        try:
            os.link(target.real, name, follow_symlinks=False)
        except FileExistsError:
            with _live_lock:
                _live.discard(name)
            continue
        except FileNotFoundError:  # removed meanwhile: nothing to keep
            with _live_lock:
                _live.discard(name)
            return None
        except OSError:
            with _live_lock:
                _live.discard(name)
            return None
        return name


def _fsync_directory(directory: str) -> None:
    """Make the rename itself durable (best effort: not every platform can open a folder)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
