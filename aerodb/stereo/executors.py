"""Running frame-by-frame work through a :class:`concurrent.futures.Executor`.

The long jobs of the stereo pipeline (rendering synthetic recordings,
tracking chunks of frames) go through an executor: a process pool by
default, a thread pool, or a cluster (a ``dask.distributed.Client``, whose
``get_executor()`` gives a :class:`concurrent.futures.Executor`).
:func:`bounded_map` keeps only a few jobs in flight so that memory stays
bounded whatever the number of jobs, and yields the results in order.
"""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from aerodb.errors import StereoError

__all__ = ["as_executor", "bounded_map"]


def as_executor(executor: Any) -> cf.Executor:
    """Return ``executor`` as a :class:`concurrent.futures.Executor`.

    Accepts an Executor, a ``dask.distributed.Client`` (its ``get_executor()``)
    or any object with ``submit(fn, *args)`` returning futures.

    Raises
    ------
    StereoError
        Anything else.
    """
    if isinstance(executor, cf.Executor):
        return executor
    get = getattr(executor, "get_executor", None)  # dask.distributed.Client
    if callable(get):
        return get()
    if callable(getattr(executor, "submit", None)):
        return executor
    raise StereoError(
        f"{executor!r} is not a concurrent.futures.Executor (nor a dask.distributed Client)"
    )


def bounded_map(
    executor: cf.Executor, fn: Callable[[Any], Any], jobs: Iterable[Any], ahead: int
) -> Iterator[Any]:
    """``executor.map(fn, jobs)`` with at most ``ahead`` jobs in flight; results in order.

    ``Executor.map`` submits every job at once, so the results of a long
    run would pile up in memory while the caller consumes them; this
    submits the next job only when the oldest one's result is taken.
    """
    pending: list[cf.Future] = []
    it = iter(jobs)
    for job in it:
        pending.append(executor.submit(fn, job))
        if len(pending) >= max(1, ahead):
            break
    while pending:
        result = pending.pop(0).result()
        nxt = next(it, _END)
        if nxt is not _END:
            pending.append(executor.submit(fn, nxt))
        yield result


_END = object()
