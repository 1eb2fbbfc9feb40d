"""Where a sweep's cases (and `facelsys fuzz --jobs`'s searches) run: a local process pool, or
a Dask distributed cluster, behind one call, `run_tasks(function, tasks, engine)`, which yields
each task with its result as they finish (not in order).

Local pool: `jobs` processes forked from a server (multiprocessing's forkserver) that has
imported the driver and loaded numba's kernels once (facelsys.sweep.preload), so a worker is warm
from its first case; `prestart` starts that server early, so its imports overlap the client's
own start and planning. Each worker holds one task at a time, sent down its own pipe, so the
client knows which case each worker runs and since when: a case past `timeout` seconds has its
worker killed (SIGKILL: a case stuck in native code answers nothing else) and is yielded as
`Crashed(timed_out=True)`; a worker that dies (killed by the kernel for memory, a crash in
native code) is yielded as `Crashed` with its task; a new worker takes the place of either and
the others go on. Workers ignore SIGINT (the client alone answers Ctrl-C, and ends them), and
each ends when its client is gone: a pipe whose only writer the client holds reads as closed
the moment the client dies, however it dies (no process id to be reused).

Dask: `distributed.Client(address)`; the scheduler retries a task whose worker died on
another worker (its `allowed-failures`, 3 by default) before giving up with KilledWorker,
which is yielded as `Crashed` too. With `timeout`, each task runs in a thread of its worker
that is waited for `timeout` seconds; past it the task answers `Crashed(timed_out=True)` and
the client has the worker's nanny restart that worker process (the stuck thread cannot be
stopped otherwise). Results come back to the client. Workers need facelsys installed, nothing
else: a task carries what it reads (facelsys.sweep.bundle).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

# Tasks kept queued per Dask thread beyond the one it runs.
QUEUED_PER_WORKER = 2
# Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 10
# What a pool worker says when it starts a task (then its result follows).
STARTED = "started"
# What the pool's server imports (and warms) once, for every worker it forks.
PRELOAD = ["facelsys.sweep.preload"]


@dataclass(frozen=True)
class Engine:
    """`jobs` local processes, or the Dask scheduler at `scheduler` (then `jobs` is the
    number of tasks kept queued per cluster thread); `timeout` seconds a task may take (None:
    no limit)."""

    jobs: int = 1
    scheduler: str | None = None
    timeout: float | None = None

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"the Dask cluster at {self.scheduler}"
        return f"{self.jobs} local process{'es' if self.jobs != 1 else ''}"


@dataclass(frozen=True)
class Crashed:
    """A task whose process died, that ran past its time (`timed_out`), or whose function
    raised (a bug): what is known of why."""

    message: str
    timed_out: bool = False
    worker: str | None = field(default=None, compare=False)  # a Dask worker to restart


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:
        return os.cpu_count() or 1


def run_tasks(
    function: Callable[[T], R], tasks: Iterable[T], engine: Engine
) -> Iterator[tuple[T, R | Crashed]]:
    """Each task with `function(task)` (or `Crashed`), as they finish. Closing the iterator
    (or a Ctrl-C while it waits) stops the workers; nothing is left running."""
    if engine.scheduler is not None:
        return _dask(function, tasks, engine.scheduler, engine.timeout)
    return _pool(function, tasks, engine.jobs, engine.timeout)


# -- the local pool ---------------------------------------------------------------------------
def _context():
    """The forkserver context, its server preloading PRELOAD."""
    import multiprocessing  # lazy: start-up

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    return context


def prestart(engine: Engine) -> None:
    """Start the pool's server now (it imports and warms in its own process while the client
    goes on), for a pool engine; nothing for Dask."""
    if engine.scheduler is None:
        from multiprocessing import forkserver  # lazy: start-up

        _context()
        forkserver.ensure_running()


def _serve(function: Callable[[Any], Any], tasks, life, threads: int) -> None:
    """A pool worker: tasks from `tasks` (None ends it), each answered on the same pipe; the
    process ends once `life` reads as closed (its client is gone). Ctrl-C is the client's to
    answer. numpy's arrays on 4 KB pages, as a command-line run has them
    (facelsys.base.memory: freed memory is handed back, so a case's peak memory is its own);
    `threads` for numba's kernels, so the pool's workers share the cores rather than each
    taking all. A worker starts no process, so "fork" is its default start method: a
    semaphore made in it is then unlinked at once, not named to the resource tracker, which
    would warn of it as leaked when the worker is ended mid-case."""
    import multiprocessing  # lazy: in the worker, not the client

    from facelsys.base.memory import avoid_huge_pages  # lazy: idem
    from facelsys.sweep.worker import use_threads  # lazy: idem

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    multiprocessing.set_start_method("fork", force=True)
    avoid_huge_pages()
    use_threads(threads)
    threading.Thread(target=_end_with, args=(life,), name="client-watch", daemon=True).start()
    while True:
        try:
            task = tasks.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        tasks.send(STARTED)  # the case's time starts now, not when the task was sent
        try:
            result = function(task)
        except Exception as error:  # the function's own bug: recorded, not fatal
            result = Crashed(f"{type(error).__name__}: {error}")
        tasks.send(result)


def _end_with(life) -> None:
    """End this process once the client's end of `life` is closed (it never writes)."""
    try:
        while True:
            life.recv_bytes()
    except (EOFError, OSError):
        os._exit(1)


@dataclass
class _Worker:
    process: Any
    tasks: Any  # the client's end of the worker's task pipe
    task: Any = None
    since: float | None = None  # when its task started (None: sent, not started yet)


class _Pool:
    """`jobs` workers, each running one task at a time (see the module docstring)."""

    def __init__(self, function: Callable[[Any], Any], jobs: int) -> None:
        self.context = _context()
        self.function = function
        self.threads = max(default_jobs() // jobs, 1)
        self.life, self.alive = self.context.Pipe(duplex=False)  # workers read, the client holds
        self.workers = [self._start() for _ in range(jobs)]

    def _start(self) -> _Worker:
        mine, theirs = self.context.Pipe()
        process = self.context.Process(
            target=_serve,
            args=(self.function, theirs, self.life, self.threads),
            name="facelsys-sweep-worker",
            daemon=True,
        )
        process.start()
        theirs.close()
        return _Worker(process, mine)

    def replace(self, worker: _Worker) -> _Worker:
        """End `worker` at once (SIGKILL) and start another in its place (returned)."""
        _kill(worker.process)
        worker.tasks.close()
        fresh = self._start()
        self.workers[self.workers.index(worker)] = fresh
        return fresh

    def close(self) -> None:
        """End every worker: idle ones are told to, busy ones killed (their tasks dropped)."""
        for worker in self.workers:
            if worker.task is None:
                with contextlib.suppress(OSError):  # it died meanwhile: joined below
                    worker.tasks.send(None)
            else:
                worker.process.kill()
        for worker in self.workers:
            worker.process.join(timeout=5)
            if worker.process.is_alive():
                _kill(worker.process)
            worker.tasks.close()
        self.alive.close()
        self.life.close()


def _kill(process) -> None:
    process.kill()
    process.join(timeout=5)


def _pool(
    function: Callable[[T], R], tasks: Iterable[T], jobs: int, timeout: float | None
) -> Iterator[tuple[T, Any]]:
    from multiprocessing.connection import wait  # lazy: start-up

    upcoming = iter(tasks)
    pool = _Pool(function, jobs)

    def feed(worker: _Worker) -> None:
        """The next task to an idle worker (a new worker if this one died meanwhile)."""
        task = next(upcoming, None)
        while task is not None:
            try:
                worker.tasks.send(task)
            except OSError:  # died since its last answer
                worker = pool.replace(worker)
                continue
            worker.task, worker.since = task, None
            return

    try:
        for worker in list(pool.workers):
            feed(worker)
        while True:
            busy = [w for w in pool.workers if w.task is not None]
            if not busy:
                return
            started = [w.since for w in busy if w.since is not None]
            left = None
            if timeout is not None and started:
                left = max(min(started) + timeout - time.monotonic(), 0.0)
            ready = set(wait([w.tasks for w in busy] + [w.process.sentinel for w in busy], left))
            for worker in busy:
                task = worker.task
                if worker.tasks in ready or worker.process.sentinel in ready:
                    result = _answer(worker)
                    if isinstance(result, str) and result == STARTED:
                        worker.since = time.monotonic()
                        continue
                    worker.task = None
                    # the next task goes out before this result is handled: the worker works
                    # while the client writes
                    feed(worker if worker.process.is_alive() else pool.replace(worker))
                    yield task, result
                elif (
                    timeout is not None
                    and worker.since is not None
                    and time.monotonic() - worker.since >= timeout
                ):
                    worker.task = None
                    feed(pool.replace(worker))
                    yield (
                        task,
                        Crashed(
                            f"ran past the {timeout:g} s a case may take (--case-timeout); its "
                            "worker process was killed",
                            timed_out=True,
                        ),
                    )
    finally:
        pool.close()


def _answer(worker: _Worker) -> Any:
    """What a worker whose pipe or process is ready answered: its result, or `Crashed` when
    it died without one."""
    try:
        if worker.tasks.poll():
            return worker.tasks.recv()
    except (EOFError, OSError):
        pass
    worker.process.join(timeout=5)
    code = worker.process.exitcode
    how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
    return Crashed(f"its worker process died ({how}: killed, or a crash)")


# -- Dask -------------------------------------------------------------------------------------
def check_scheduler(address: str) -> None:
    """A ValueError now, before anything is written, when no Dask scheduler answers at
    `address` within CONNECT_TIMEOUT seconds."""
    connect(address).close()


def connect(address: str):
    """A Dask client of the scheduler at `address`, or a ValueError naming it within
    CONNECT_TIMEOUT seconds whatever the peer does (`probe` first: Dask's own handshake waits
    forever on a peer that accepts and says nothing, and a failed Client prints its
    garbage-collection errors later)."""
    try:
        from distributed import Client  # lazy: start-up (Dask only for --scheduler)
    except ImportError:
        raise ValueError(
            "--scheduler needs Dask distributed: pip install 'facelsys[sweep]'"
        ) from None
    probe(address)
    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as error:
        raise ValueError(f"--scheduler {address}: cannot connect ({error})") from None


def probe(address: str) -> None:
    """A ValueError unless a Dask scheduler answers at `address` within CONNECT_TIMEOUT
    seconds: the asking runs in a daemon thread the deadline abandons (a name lookup or a
    peer that never answers cannot hold the command up), and whatever it raises (garbage
    from the peer read as a frame of exabytes) is the refusal's reason."""
    seconds = CONNECT_TIMEOUT
    outcome: list[str | None] = []
    asking = threading.Thread(
        target=lambda: outcome.append(_ask(address, seconds)),
        name="scheduler-probe",
        daemon=True,
    )
    asking.start()
    asking.join(seconds + 1)  # _ask keeps to the deadline itself; this in case it cannot
    if not outcome:
        raise ValueError(f"--scheduler {address}: no Dask scheduler answered in {seconds:g} s")
    if outcome[0] is not None:
        raise ValueError(f"--scheduler {address}: {outcome[0]}")


def _ask(address: str, seconds: float) -> str | None:
    """Why `address` is not a Dask scheduler answering within `seconds`, or None if it is."""
    import asyncio  # lazy: start-up
    import socket  # lazy: start-up

    from distributed.comm.addressing import parse_address, parse_host_port  # lazy: start-up

    deadline = time.monotonic() + seconds
    try:
        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls"):
            host, port = parse_host_port(location)
            socket.create_connection((host, port), timeout=deadline - time.monotonic()).close()
    except (ValueError, TypeError) as error:
        return f"not a scheduler address like tcp://host:8786 ({error})"
    except OSError as error:
        return f"cannot connect ({error.strerror or error})"
    try:
        identity = asyncio.run(_identity(address, deadline))
    except TimeoutError:
        return f"no Dask scheduler answered in {seconds:g} s"
    except Exception as error:  # whatever the peer's bytes make of Dask's reader
        return f"not a Dask scheduler (its handshake failed: {type(error).__name__}: {error})"
    kind = identity.get("type") if isinstance(identity, dict) else None
    if kind != "Scheduler":
        return f"not a Dask scheduler (it says it is {kind or 'nothing'})"
    return None


async def _identity(address: str, deadline: float) -> Any:
    """What the peer at `address` says it is, asked with Dask's own protocol."""
    import asyncio  # lazy: start-up

    from distributed.comm import connect as open_comm  # lazy: start-up

    async def ask() -> Any:
        comm = await open_comm(address, timeout=max(deadline - time.monotonic(), 0.1))
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    return await asyncio.wait_for(ask(), max(deadline - time.monotonic(), 0.1))


def _bounded(function: Callable[[T], R], task: T, timeout: float) -> R | Crashed:
    """`function(task)` on a Dask worker, waited for `timeout` seconds in a thread of its own;
    past it, `Crashed(timed_out=True)` naming this worker, which the client restarts."""
    from distributed import get_worker  # lazy: on a Dask worker

    outcome: list[Any] = []

    def run() -> None:
        try:
            outcome.append(function(task))
        except Exception as error:  # the function's own bug: recorded, not fatal
            outcome.append(Crashed(f"{type(error).__name__}: {error}"))

    worker = threading.Thread(target=run, name="facelsys-case", daemon=True)
    worker.start()
    worker.join(timeout)
    if outcome:
        return outcome[0]
    return Crashed(
        f"ran past the {timeout:g} s a case may take (--case-timeout); its Dask worker "
        "was restarted",
        timed_out=True,
        worker=get_worker().address,
    )


def _dask(
    function: Callable[[T], R], tasks: Iterable[T], address: str, timeout: float | None
) -> Iterator[tuple[T, Any]]:
    from distributed import as_completed  # lazy: start-up

    client = connect(address)
    upcoming = iter(tasks)
    running: dict[Any, T] = {}
    try:
        threads = sum(client.nthreads().values()) or 1
        room = threads * (1 + QUEUED_PER_WORKER)

        def submit() -> Any:
            task = next(upcoming, None)
            if task is None:
                return None
            if timeout is None:
                future = client.submit(function, task, pure=False)
            else:
                future = client.submit(_bounded, function, task, timeout, pure=False)
            running[future] = task
            return future

        first = [f for f in (submit() for _ in range(room)) if f is not None]
        finished = as_completed(first, loop=client.loop)
        for future in finished:
            task = running.pop(future)
            try:
                result = future.result()
            except Exception as error:  # KilledWorker, or the function's own bug
                result = Crashed(f"{type(error).__name__}: {error}")
            future.release()
            if isinstance(result, Crashed) and result.worker is not None:
                _restart(client, result.worker)
            yield task, result
            following = submit()
            if following is not None:
                finished.add(following)
    finally:
        if running:
            client.cancel(list(running))
        client.close()


def _restart(client: Any, worker: str) -> None:
    """Have the nanny of `worker` restart it (its stuck case's thread holds a core); a worker
    without a nanny cannot be, and goes on (its other tasks are not lost either way: the
    scheduler re-runs those of a restarted worker)."""
    with contextlib.suppress(Exception):  # no nanny, or the worker is gone already
        client.restart_workers([worker], raise_for_error=False)
