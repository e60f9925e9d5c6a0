"""Where the trials of a study run: this process, local worker processes, or a Dask cluster.

:func:`map_unordered` applies a picklable top-level function to every item and yields
``(item, result)`` as each finishes, in the order they finish. What a worker does
with its item is the caller's: the study runner's local workers save their own
trials (they share its filesystem), a cluster's workers only compute and the caller
saves what comes back, so a worker on another machine needs no shared filesystem.
Either way a killed worker costs only its in-flight items.

* ``jobs=1``: a plain loop in this process.
* ``jobs=N``: a :class:`concurrent.futures.ProcessPoolExecutor` of N processes
  (``fork``, so the workers inherit the parent's compiled kernels; ``spawn`` when the
  parent runs other threads, which forking could break).
* ``scheduler="tcp://HOST:PORT"`` (or any address ``distributed.Client`` takes): the
  items run on an existing Dask distributed cluster. Dask reschedules the items of a
  worker that dies on the others (up to the scheduler's ``allowed-failures``); items
  that raise are retried ``retries`` times. Needs ``pip install 'vsrc[cluster]'``.

  Nothing on the cluster's side can make the run wait without end or fill the
  terminal: the scheduler must complete Dask's handshake within
  :data:`CONNECT_TIMEOUT` (an address that is malformed, unreachable, or something
  other than a Dask scheduler is one line, and the process exits at once after it);
  a scheduler without a worker for ``worker_timeout`` seconds (none came, or the last
  one died) or one that does not answer for that long ends the run in one line, and
  so does a scheduler whose connection is lost. distributed's own log is kept out of
  the terminal while the items run (its records are dropped: the scheduler's and
  workers' logs are where they run).

The result of an item never depends on where it ran: the study's items carry their
own seeds.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import multiprocessing
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from typing import Any, TypeVar

__all__ = [
    "CONNECT_TIMEOUT",
    "WORKER_TIMEOUT",
    "ExecutionError",
    "check_scheduler",
    "check_worker_timeout",
    "map_unordered",
]

T = TypeVar("T")

CONNECT_TIMEOUT = 20.0
"""Seconds a Dask scheduler has to accept the connection and complete Dask's
handshake before the run gives up [s] (a refused connection is retried until then, as
distributed does, for a scheduler still starting)."""

WORKER_TIMEOUT = 60.0
"""Seconds a run on a Dask cluster waits while its scheduler has no worker (or does not
answer) before it gives up [s]: ``--worker-timeout``'s default."""

_POLL = 0.05  # [s] between looks at the finished items of a Dask run
_DASK_LOGGERS = ("distributed", "tornado", "bokeh")  # those distributed gives a handler


class ExecutionError(RuntimeError):
    """An item failed, a worker died for good, or the cluster could not be reached.

    The message is one line naming the item (through the caller's ``describe``).
    Pickles, so it crosses process boundaries intact.
    """


def map_unordered(
    fn: Callable[[T], Any],
    items: Iterable[T],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    describe: Callable[[T], str] = repr,
    retries: int = 2,
    worker_timeout: float = WORKER_TIMEOUT,
) -> Iterator[tuple[T, Any]]:
    """Yield ``(item, fn(item))`` for every item, as each finishes.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled to the workers).
    items : iterable
        Picklable items.
    jobs : int
        Local worker processes when ``scheduler`` is None (1: this process).
    scheduler : str, optional
        Address of a Dask distributed scheduler; the cluster's workers run the items.
    describe : callable
        One-line description of an item, for error messages.
    retries : int
        Times a Dask item that raised is retried before the run fails.
    worker_timeout : float
        Seconds to wait while the Dask scheduler has no worker, or does not answer,
        before the run fails [s], finite and > 0 (:data:`WORKER_TIMEOUT`).

    Raises
    ------
    ExecutionError
        One line: which item failed and why, or why the cluster is out of reach;
        raised once the items already running have ended (and been yielded), the
        items not started yet being cancelled. On a Dask cluster also, at once, when
        the scheduler has had no worker, or not answered, for ``worker_timeout``
        seconds, or its connection was lost.
    """
    items = list(items)
    if scheduler is not None:
        check_worker_timeout(worker_timeout)
        yield from _on_dask(fn, items, scheduler, describe, retries, worker_timeout)
    elif jobs == 1 or len(items) <= 1:
        for item in items:
            yield item, _call(fn, item, describe)
    else:
        yield from _on_processes(fn, items, jobs, describe)


def _call(fn, item, describe):
    try:
        return fn(item)
    except ExecutionError:
        raise
    except Exception as exc:
        message = _failed(describe(item), exc)
    # Raised outside the handler: no __context__ to drag along, which matters once
    # distributed (tblib) pickles exception chains and the cause cannot be unpickled.
    raise ExecutionError(message)


def _failed(what: str, exc: BaseException) -> str:
    why = " ".join(f"{type(exc).__name__}: {exc}".split())
    return f"{what}: failed: {why}"


def _on_processes(fn, items, jobs, describe):
    # fork: the workers inherit the parent's loaded kernels; but forking a process that
    # runs other threads (an event loop left by a Dask client, say) can kill the
    # children, so such a process spawns fresh workers (which load the kernels' cache).
    context = multiprocessing.get_context("fork" if threading.active_count() == 1 else "spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=context) as pool:
        futures = {pool.submit(_call, fn, item, describe): item for item in items}
        failure: ExecutionError | None = None
        try:
            for fut in as_completed(futures):  # waiters installed once: O(n), not O(n²)
                if fut.cancelled():
                    continue
                item = futures[fut]
                try:
                    result = _result(fut, item, describe)
                except ExecutionError as exc:
                    if failure is None:  # stop starting items; let running ones end
                        failure = exc
                        for other in futures:
                            other.cancel()
                    continue
                yield item, result
        finally:
            for fut in futures:
                fut.cancel()
        if failure is not None:
            raise failure


def _result(fut, item, describe):
    try:
        return fut.result()
    except ExecutionError:
        raise
    except Exception as exc:  # a dead worker (BrokenProcessPool), an unpicklable error
        message = _failed(describe(item), exc)
    raise ExecutionError(message)


def check_worker_timeout(worker_timeout: float) -> float:
    """``worker_timeout`` as a float [s]; ``ValueError`` unless it is finite and > 0."""
    if (
        isinstance(worker_timeout, bool)
        or not isinstance(worker_timeout, int | float)
        or not (math.isfinite(worker_timeout) and worker_timeout > 0)
    ):
        raise ValueError(f"worker timeout must be a finite number > 0 [s], got {worker_timeout!r}")
    return float(worker_timeout)


@contextlib.contextmanager
def _dask_logs_kept_out() -> Iterator[None]:
    """While the block runs, the records of distributed's loggers (and of tornado and
    bokeh, which it configures alike) go nowhere: distributed gives several of them
    (``distributed``, ``distributed.client``, …) a handler to stderr each, which would
    print a lost connection as dozens of lines of tracebacks. Every logger under those
    names gets a :class:`logging.NullHandler` instead and stops propagating; their
    handlers and propagation are restored afterwards."""
    with contextlib.suppress(ImportError):
        import distributed  # noqa: F401 - its import configures the loggers

    saved = []
    for name in list(logging.root.manager.loggerDict):
        if name.partition(".")[0] in _DASK_LOGGERS:
            logger = logging.getLogger(name)
            saved.append((logger, logger.handlers, logger.propagate))
            logger.handlers = [logging.NullHandler()]
            logger.propagate = False
    try:
        yield
    finally:
        for logger, handlers, propagate in saved:
            logger.handlers = handlers
            logger.propagate = propagate


class _DaemonThreads(ThreadPoolExecutor):
    """An executor whose calls each run in a daemon thread, for the probe's event loop:
    a name lookup that hangs (a DNS server that does not answer) must not hold the
    process at exit, as a :class:`ThreadPoolExecutor`'s threads do (they are joined)."""

    def submit(self, fn, /, *args, **kwargs):
        future: Future = Future()

        def run():
            if future.set_running_or_notify_cancel():
                try:
                    future.set_result(fn(*args, **kwargs))
                except BaseException as exc:  # handed to the waiting loop
                    future.set_exception(exc)

        threading.Thread(target=run, name="vsrc-dask-lookup", daemon=True).start()
        return future


def _probe(scheduler: str, timeout: float) -> None:
    """Connect to ``scheduler`` and complete Dask's handshake within ``timeout`` [s],
    or raise :class:`ExecutionError` (one line).

    distributed bounds the connection attempts but not the handshake that follows: a
    listener that accepts and never answers (any other TCP server) held
    ``distributed.Client`` for minutes, and a name lookup left hanging held the
    process at exit. The probe runs in its own event loop in a daemon thread, its
    lookups in daemon threads, so neither can outlive the ``timeout``."""
    from distributed.comm import connect

    outcome: list[BaseException | None] = []

    async def handshake():
        # distributed's own bound first, for its words (refused, unknown host); ours
        # 1 s later for what it leaves unbounded (a lookup, the handshake)
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout), timeout + 1.0)
        await comm.close()

    def run():
        loop = asyncio.new_event_loop()
        loop.set_default_executor(_DaemonThreads())
        try:
            loop.run_until_complete(handshake())
            outcome.append(None)
        except BaseException as exc:  # handed to the caller
            outcome.append(exc)
        finally:
            with contextlib.suppress(Exception):
                loop.close()

    thread = threading.Thread(target=run, name="vsrc-dask-probe", daemon=True)
    thread.start()
    thread.join(timeout + 3.0)
    if outcome and outcome[0] is None:
        return
    exc = outcome[0] if outcome else None
    if exc is None or isinstance(exc, asyncio.TimeoutError):
        why = f"no answer as a Dask scheduler within {timeout:g} s"
    elif isinstance(exc, ValueError | TypeError):  # distributed's words for a bad address
        why = f"not an address Dask can use: {_why(exc)}"
    elif isinstance(exc, OSError):  # refused, unknown host, … retried until the timeout
        why = _why(exc)
    else:  # an answer that is not Dask's handshake (MemoryError: a length of 3 EiB…)
        why = f"it answered, but not as a Dask scheduler ({_why(exc)})"
    raise ExecutionError(f"cannot reach the Dask scheduler at {scheduler!r}: {why}")


def _why(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _client(scheduler: str):
    try:
        from distributed import Client
    except ImportError:
        raise ExecutionError(
            "--scheduler needs Dask distributed: pip install 'vsrc[cluster]'"
        ) from None
    _probe(scheduler, CONNECT_TIMEOUT)
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError: it went away since the probe
        why = _why(exc)
    raise ExecutionError(f"cannot reach the Dask scheduler at {scheduler!r}: {why}")


def check_scheduler(scheduler: str) -> int:
    """Connect to a Dask scheduler and count its workers; :class:`ExecutionError` (one
    line) when it cannot be reached, the address is malformed, or distributed is not
    installed. For callers that must refuse a bad address before writing anything."""
    with _dask_logs_kept_out():
        client = _client(scheduler)
        try:
            return len(client.nthreads(callback_timeout=CONNECT_TIMEOUT))
        except Exception as exc:  # it went away since the handshake
            why = _why(exc)
        finally:
            _close(client)
    raise ExecutionError(f"cannot reach the Dask scheduler at {scheduler!r}: {why}")


class _WorkerWatch:
    """How long the Dask scheduler has been without a worker (or without answering),
    asked at most every second; :meth:`check` raises once that reaches the timeout."""

    def __init__(self, client, scheduler: str, timeout: float):
        self.client, self.scheduler, self.timeout = client, scheduler, timeout
        self.every = min(1.0, timeout / 4)  # [s] between questions to the scheduler
        self.last_seen = self.next_look = time.monotonic()  # workers last seen [s]
        self.answered = True

    def check(self) -> None:
        now = time.monotonic()
        if now < self.next_look:
            return
        try:
            workers = self.client.nthreads(callback_timeout=min(self.timeout, 10.0))
            self.answered = True
        except Exception:  # no answer in time, or the connection is gone
            workers, self.answered = {}, False
        now = self.next_look = time.monotonic()
        self.next_look += self.every
        if workers:
            self.last_seen = now
        elif now - self.last_seen >= self.timeout:
            what = (f"has had no worker for {self.timeout:g} s (start workers: dask worker "
                    f"{self.scheduler}; or give them longer: --worker-timeout)"
                    if self.answered else f"has not answered for {self.timeout:g} s")  # fmt: skip
            raise ExecutionError(f"the Dask scheduler at {self.scheduler!r} {what}")


def _on_dask(fn, items, scheduler, describe, retries, worker_timeout):
    with _dask_logs_kept_out():
        client = _client(scheduler)  # (distributed is there: _client said so otherwise)
        try:
            from distributed import as_completed

            futures = {
                client.submit(_call, fn, item, describe, pure=False, retries=retries): item
                for item in items
            }
            yield from _finished(client, futures, scheduler, describe, worker_timeout,
                                 as_completed(futures, loop=client.loop))  # fmt: skip
        finally:
            _close(client)


def _finished(client, futures, scheduler, describe, worker_timeout, finished):
    """Yield ``(item, result)`` of the Dask ``futures`` as they finish (see
    :func:`map_unordered`), watching the workers while none does."""
    watch = _WorkerWatch(client, scheduler, worker_timeout)
    failure: ExecutionError | None = None
    try:
        while not finished.is_empty():
            batch = finished.next_batch(block=False)
            if not batch:
                try:
                    watch.check()
                except ExecutionError as exc:  # nothing will finish: stop waiting
                    raise (failure or exc) from None
                time.sleep(_POLL)
                continue
            for fut in batch:
                item = futures[fut]
                if fut.cancelled():
                    if failure is None:  # not by us: distributed cancels every item of
                        failure = _lost(client, scheduler, describe(item))  # a lost link
                    continue
                try:
                    result = _result(fut, item, describe)
                except ExecutionError as exc:
                    if failure is None:
                        failure = exc
                        client.cancel([f for f in futures if f.status == "pending"])
                    continue
                yield item, result
    finally:
        with contextlib.suppress(Exception):
            client.cancel([f for f in futures if not f.done()])
    if failure is not None:
        raise failure


def _lost(client, scheduler: str, what: str) -> ExecutionError:
    """Why an item we did not cancel was: the link to the scheduler broke (distributed
    then cancels every item), or someone cancelled it on the cluster."""
    if client.status != "running":
        return ExecutionError(
            f"lost the connection to the Dask scheduler at {scheduler!r} (it stopped, or "
            "the network failed): the items not finished did not run"
        )
    return ExecutionError(f"{what}: cancelled on the Dask cluster (by another client?)")


def _close(client) -> None:
    """Close ``client`` within :data:`CONNECT_TIMEOUT` whatever state its scheduler is
    in (distributed waits up to twice its connect timeout, then raises), and stop its
    event loop's thread even then, so that nothing is left to complain at exit."""
    try:
        client.close(timeout=CONNECT_TIMEOUT)
    except Exception:  # a scheduler that stopped answering
        with contextlib.suppress(Exception):
            client._loop_runner.stop()  # what close() does after a clean close
