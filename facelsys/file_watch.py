"""Hearing a rule file (and its imports and seed mesh) saved, for `watch` and the notebook's
live widget alike: the operating system's file notifications where they can be had
(watchfiles, on the files' folders, a few ms after an editor's save), polling file stamps where
they cannot (no watchfiles, no inotify watches left).

Either way the caller's `changed` is called on every notification and on every poll, and
decides for itself, from the files' stamps, whether anything really changed: so a missed
notification costs at most one poll interval, and the loop needs no state of its own.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from pathlib import Path

POLL_SECONDS = 0.25  # the fallback, and how often notifications are checked against stamps
NOTIFY_DEBOUNCE_MS = 30  # notifications of one save arrive within this (an editor's rename)

Stamp = tuple[int, int] | None


def stamp(path: Path) -> Stamp:
    """What a save changes: modification time (ns) and size; None for a missing file."""
    try:
        info = os.stat(path)
    except OSError:
        return None
    return info.st_mtime_ns, info.st_size


def watch_files(
    files: Callable[[], set[Path]],
    changed: Callable[[], None],
    stop: threading.Event,
    said: Callable[[str], None] = lambda how: None,
) -> None:
    """Call `changed` whenever one of `files()` may have changed, until `stop` is set. The
    file set is asked again after every call, and a new folder is watched when it grows.
    `said` hears how: "watchfiles" or, when notifications cannot be had, "polling"."""
    try:
        import watchfiles  # lazy: start-up (only watching needs it)

        while not stop.is_set():
            watched = set(files())
            folders = sorted({str(path.parent) for path in watched if path.parent.is_dir()})
            if not folders:
                raise OSError("no folder to watch")
            said("watchfiles")
            for _ in watchfiles.watch(
                *folders,
                stop_event=stop,
                debounce=NOTIFY_DEBOUNCE_MS,
                step=10,
                rust_timeout=int(POLL_SECONDS * 1000),
                yield_on_timeout=True,
                raise_interrupt=False,
            ):
                changed()  # also on a timeout: a change the notifications missed
                if set(files()) != watched:
                    break  # an import or a seed file came or went: watch its folder too
    except (ImportError, OSError, RuntimeError):  # no watchfiles, or no inotify watches left
        said("polling")
        while not stop.wait(POLL_SECONDS):
            changed()
