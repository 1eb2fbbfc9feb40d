"""Where a sweep's cases (and `facelsys fuzz --jobs`'s searches) run: a local process pool, or
a Dask distributed cluster, behind one call, `run_tasks(function, tasks, engine)`, which yields
each task with its result as they finish (not in order).

Local pool: `jobs` processes from a fork server that has imported the driver once, so a worker
starts in milliseconds; they ignore SIGINT (the client alone answers Ctrl-C, and ends them).
At most two tasks per worker are queued, so a Ctrl-C loses little and memory stays bounded.
A worker that dies (killed by the kernel for memory, a crash in native code) breaks the pool:
the tasks that were running are then re-run one at a time in a new pool, and a task that kills
its worker alone is yielded as `Crashed`; the others go on.

Dask: `distributed.Client(address)`; the scheduler retries a task whose worker died on
another worker (its `allowed-failures`, 3 by default) before giving up with KilledWorker,
which is yielded as `Crashed` too. Results come back to the client. Workers need facelsys
installed, nothing else: a task carries what it reads (facelsys.sweep.bundle).
"""

from __future__ import annotations

import gc
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

# Tasks queued per worker beyond the one it runs.
QUEUED_PER_WORKER = 2
# Seconds between a pool worker's checks that its client still runs.
CLIENT_CHECK = 1.0
# Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 10


@dataclass(frozen=True)
class Engine:
    """`jobs` local processes, or the Dask scheduler at `scheduler` (then `jobs` is the
    number of tasks kept queued per cluster thread)."""

    jobs: int = 1
    scheduler: str | None = None

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"the Dask cluster at {self.scheduler}"
        return f"{self.jobs} local process{'es' if self.jobs != 1 else ''}"


@dataclass(frozen=True)
class Crashed:
    """A task whose process died (or whose function raised, a bug): what is known of why."""

    message: str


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
        return _dask(function, tasks, engine.scheduler)
    return _pool(function, tasks, engine.jobs)


# -- the local pool ---------------------------------------------------------------------------
def _worker_start(client: int) -> None:
    """A pool worker: Ctrl-C is the client's to answer, and a worker ends when its client
    process is gone (killed, so it could not end them); numpy's arrays on 4 KB pages, as a
    command-line run has them (facelsys.base.memory; freed memory is handed back, so a case's
    peak memory is its own). A worker starts no process, so "fork" is its default start
    method: a semaphore made in it (numba's threading-layer lock) is then unlinked at once, not
    named to the resource tracker, which would warn of it as leaked when the worker is ended
    mid-case (a Ctrl-C, the kernel's SIGKILL)."""
    import multiprocessing  # lazy: in the worker, not the client

    from facelsys.base.memory import avoid_huge_pages  # lazy: idem

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    multiprocessing.set_start_method("fork", force=True)
    avoid_huge_pages()
    threading.Thread(target=_end_with, args=(client,), name="client-watch", daemon=True).start()


def _end_with(client: int) -> None:
    """End this process once `client` no longer runs (checked every CLIENT_CHECK seconds)."""
    while True:
        time.sleep(CLIENT_CHECK)
        try:
            os.kill(client, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:  # the pid is someone else's now: the client is gone too
            os._exit(1)


def _new_pool(jobs: int):
    import multiprocessing  # lazy: start-up
    from concurrent.futures import ProcessPoolExecutor  # lazy: start-up

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["facelsys.sweep.worker", "facelsys.driver.run", "facelsys.io"])
    return ProcessPoolExecutor(
        jobs, mp_context=context, initializer=_worker_start, initargs=(os.getpid(),)
    )


def _stop(pool, now: bool = True) -> None:
    """Free the pool: its processes ended `now` (the running tasks dropped), else once idle."""
    if not now:
        pool.shutdown(wait=True)
        return
    processes = list(getattr(pool, "_processes", {}).values())  # no public call before 3.14
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)
    pool.shutdown(wait=True, cancel_futures=True)  # its queues closed: nothing left behind


def _pool(function: Callable[[T], R], tasks: Iterable[T], jobs: int) -> Iterator[tuple[T, Any]]:
    from concurrent.futures import FIRST_COMPLETED, wait  # lazy: start-up
    from concurrent.futures.process import BrokenProcessPool  # lazy: start-up

    upcoming = iter(tasks)
    suspects: list[T] = []  # running when a worker died: re-run one at a time
    pool = _new_pool(jobs)
    running: dict[Any, T] = {}
    finished = False
    try:
        while True:
            alone = bool(suspects)
            room = 1 if alone else jobs * (1 + QUEUED_PER_WORKER)
            while len(running) < room:
                task = suspects.pop(0) if alone else next(upcoming, None)
                if task is None:
                    break
                running[pool.submit(function, task)] = task
                if alone:
                    break
            if not running:
                finished = True
                return
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = False
            for future in done:
                task = running.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken = True
                    if alone:
                        yield task, Crashed("its worker process died (killed, or a crash)")
                    else:
                        suspects.append(task)
                    continue
                except Exception as error:  # the function's own bug: recorded, not fatal
                    result = Crashed(f"{type(error).__name__}: {error}")
                yield task, result
            if broken:
                suspects.extend(running.values())
                running.clear()
                _stop(pool)
                pool = _new_pool(jobs)
    finally:
        _stop(pool, now=not finished)
        del pool
        gc.collect()  # the pool's queues (in reference cycles) unregister their semaphores now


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


def _dask(function: Callable[[T], R], tasks: Iterable[T], address: str) -> Iterator[tuple[T, Any]]:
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
            future = client.submit(function, task, pure=False)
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
            yield task, result
            following = submit()
            if following is not None:
                finished.add(following)
    finally:
        if running:
            client.cancel(list(running))
        client.close()
