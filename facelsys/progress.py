"""The progress line of long commands, on stderr: the generations (faces so far, time) and what
the wait is for after them (validating, checking printability, writing).

Silent for a run under PROGRESS_AFTER seconds. Past it a ticker keeps the line alive while a
step runs, so a long step (a printability check of millions of triangles can take a minute)
never looks frozen: on a terminal the line is rewritten every TICK seconds; in a log (stderr
not a terminal) a line is added every LOG_TICK seconds.

On a terminal the line stays at the bottom: while it is shown, whatever else the command
prints (a warning, the summary) first clears it, and the ticker draws it again below.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from facelsys.core.mesh import PolyMesh

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report it
# Seconds a run goes before it shows progress.
PROGRESS_AFTER = 1.0
# Seconds between rewrites of the line on a terminal, and between lines in a log.
TICK = 1.0
LOG_TICK = 10.0
CLEAR_TO_END = "\x1b[K"


class ProgressLine:
    """A context manager: leaving stops the ticker and ends an open line. Called after each
    generation (`progress(generation, total, mesh)`); `phase(what)` names the next wait."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.stream = sys.stderr  # the line's own stream, never the clearing wrapper
        self.wrapped: list[tuple[str, object]] = []
        self.start = time.perf_counter()
        self.shown = False
        self.last_line = 0.0  # when a line was last printed
        self.current = "running"
        self.open_line = False  # a carriage-return line is on the terminal, unfinished
        self.lock = threading.RLock()
        self.stopped = threading.Event()
        self.ticker: threading.Thread | None = None
        if not quiet:
            for name in ("stdout", "stderr"):
                stream = getattr(sys, name)
                if stream.isatty():
                    self.wrapped.append((name, stream))
                    setattr(sys, name, _ClearsTheLine(stream, self))
            self.ticker = threading.Thread(target=self._tick, name="progress", daemon=True)
            self.ticker.start()

    def __enter__(self) -> ProgressLine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stopped.set()
        if self.ticker is not None:
            self.ticker.join(timeout=1.0)
        with self.lock:
            self.clear()
            for name, stream in self.wrapped:
                setattr(sys, name, stream)
            self.wrapped = []

    def clear(self) -> None:
        """Take the open line off the terminal (the ticker draws it again)."""
        with self.lock:
            if self.open_line:
                self.stream.write("\r" + CLEAR_TO_END)
                self.stream.flush()
                self.open_line = False

    def _tick(self) -> None:
        """Say what is running once past PROGRESS_AFTER, then keep saying it (with the time)."""
        wait = min(PROGRESS_AFTER, TICK)
        while not self.stopped.wait(wait):
            with self.lock:
                if self.stopped.is_set():
                    return
                now = time.perf_counter()
                elapsed = now - self.start
                if elapsed < PROGRESS_AFTER:
                    continue
                if not self.shown or self.stream.isatty() or now - self.last_line >= LOG_TICK:
                    self._show(f"{self.current} ({elapsed:.1f} s so far)", final=False)
            wait = TICK

    def _show(self, text: str, final: bool = True) -> None:
        """Print `text` (under the lock): over the open line on a terminal unless final."""
        self.shown = True
        self.last_line = time.perf_counter()
        tty = self.stream.isatty()
        keep_open = not final and tty
        clear = CLEAR_TO_END if tty else ""
        self.stream.write(f"\r{text}{clear}" + ("" if keep_open else "\n"))
        self.stream.flush()
        self.open_line = keep_open

    def __call__(self, generation: int, total: int, mesh: PolyMesh) -> None:
        elapsed = time.perf_counter() - self.start
        with self.lock:
            self.current = (
                f"generation {generation + 1}/{total}, from {mesh.n_faces:,} faces"
                if generation < total
                else f"finishing {mesh.n_faces:,} faces"
            )
            if self.quiet or (elapsed < PROGRESS_AFTER and not self.shown):
                return
            self._show(
                f"generation {generation}/{total}: {mesh.n_faces:,} faces, {elapsed:.1f} s",
                final=generation == total,
            )

    def phase(self, what: str) -> None:
        """Say what the wait is for now (at once past PROGRESS_AFTER, else when the ticker
        first speaks); the ticker keeps the time on it up to date."""
        elapsed = time.perf_counter() - self.start
        with self.lock:
            self.current = what
            if self.quiet or (elapsed < PROGRESS_AFTER and not self.shown):
                return
            self._show(f"{what} ({elapsed:.1f} s so far)", final=False)


class _ClearsTheLine:
    """A terminal stream that clears the open progress line before anything is written."""

    def __init__(self, stream: object, progress: ProgressLine) -> None:
        self._stream = stream
        self._progress = progress

    def write(self, text: str) -> int:
        with self._progress.lock:
            if text:
                self._progress.clear()
            return self._stream.write(text)  # type: ignore[attr-defined]

    def __getattr__(self, name: str) -> object:
        return getattr(self._stream, name)


def interrupted() -> None:
    """What a Ctrl-C ends a command with: one line (`facelsys.launch` says it during start-up,
    `facelsys.cli.errors` after), on a terminal first off the line the ^C was echoed on."""
    step_off = "\n" if sys.stderr.isatty() else ""
    print(f"{step_off}facelsys: interrupted; nothing written", file=sys.stderr)
