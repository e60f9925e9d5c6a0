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

The result of an item never depends on where it ran: the study's items carry their
own seeds.
"""

from __future__ import annotations

import multiprocessing
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

__all__ = ["ExecutionError", "check_scheduler", "map_unordered"]

T = TypeVar("T")

CONNECT_TIMEOUT = 20.0
"""Seconds to wait for a Dask scheduler to answer before giving up [s]."""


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

    Raises
    ------
    ExecutionError
        One line: which item failed and why, or why the cluster is out of reach;
        raised once the items already running have ended (and been yielded), the
        items not started yet being cancelled.
    """
    items = list(items)
    if scheduler is not None:
        yield from _on_dask(fn, items, scheduler, describe, retries)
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


def _client(scheduler: str):
    try:
        from distributed import Client
    except ImportError:
        raise ExecutionError(
            "--scheduler needs Dask distributed: pip install 'vsrc[cluster]'"
        ) from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError, ValueError for a malformed address
        why = " ".join(f"{type(exc).__name__}: {exc}".split())
    raise ExecutionError(f"cannot reach the Dask scheduler at {scheduler!r}: {why}")


def check_scheduler(scheduler: str) -> int:
    """Connect to a Dask scheduler and count its workers; :class:`ExecutionError` (one
    line) when it cannot be reached, the address is malformed, or distributed is not
    installed. For callers that must refuse a bad address before writing anything."""
    client = _client(scheduler)
    try:
        return len(client.scheduler_info().get("workers", {}))
    finally:
        client.close()


def _on_dask(fn, items, scheduler, describe, retries):
    from distributed import as_completed

    client = _client(scheduler)
    try:
        futures = {
            client.submit(_call, fn, item, describe, pure=False, retries=retries): item
            for item in items
        }
        failure: ExecutionError | None = None
        try:
            for fut in as_completed(futures, loop=client.loop):
                if fut.cancelled():
                    continue
                item = futures[fut]
                try:
                    result = _result(fut, item, describe)
                except ExecutionError as exc:
                    if failure is None:
                        failure = exc
                        client.cancel([f for f in futures if f.status == "pending"])
                    continue
                yield item, result
        finally:
            client.cancel([f for f in futures if not f.done()])
        if failure is not None:
            raise failure
    finally:
        client.close()
