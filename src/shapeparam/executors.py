"""One executor interface for parallel work: standard :mod:`concurrent.futures` executors.

Everything in shapeparam that runs work in parallel (batches of designs, finite-difference flow
gradients, chunked point sets) takes an ``executor`` argument and goes through
:func:`get_executor`:

* ``None`` — a :class:`~concurrent.futures.ProcessPoolExecutor` (``spawn``/``forkserver`` start,
  so no worker inherits half-used state), owned and shut down by the caller's ``with`` block;
* an existing :class:`concurrent.futures.Executor` — used as is (not shut down);
* a ``dask.distributed.Client`` — its :meth:`~distributed.Client.get_executor`, so the same code
  runs on a Dask cluster (a ``LocalCluster`` or any scheduler address);
* ``"serial"`` — runs each task in the calling process, in order (debugging, tests).

Nothing here is home-made scheduling: the executors are the standard library's or Dask's.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from .errors import InputError

__all__ = ["SerialExecutor", "default_start_method", "get_executor"]


class SerialExecutor(Executor):
    """An executor that runs each submitted call at once, in the calling process."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future
            future.set_exception(exc)
        return future


def default_start_method() -> str:
    """``"forkserver"`` where available (POSIX), else ``"spawn"``."""
    methods = multiprocessing.get_all_start_methods()
    return "forkserver" if "forkserver" in methods else "spawn"


@contextmanager
def get_executor(executor: Any = None, *, max_workers: int | None = None) -> Iterator[Executor]:
    """A :class:`concurrent.futures.Executor` for ``executor``, as a context manager.

    Parameters
    ----------
    executor : None, "serial", Executor or dask.distributed.Client
        See the module docstring.
    max_workers : int, optional
        Worker processes of the default pool (default: ``os.cpu_count()``).

    Yields
    ------
    concurrent.futures.Executor
        Shut down on exit only if it was created here.

    Raises
    ------
    InputError
        ``executor`` is none of the accepted kinds, or ``max_workers`` is not positive.
    """
    if max_workers is not None and (not isinstance(max_workers, int) or max_workers < 1):
        raise InputError(f"`max_workers` must be a positive integer, got {max_workers!r}")
    if executor is None:
        ctx = multiprocessing.get_context(default_start_method())
        pool = ProcessPoolExecutor(max_workers=max_workers or os.cpu_count() or 1, mp_context=ctx)
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    if isinstance(executor, str):
        if executor != "serial":
            raise InputError(
                f"`executor` must be None, 'serial', an Executor or a dask Client, got {executor!r}"
            )
        yield SerialExecutor()
        return
    if isinstance(executor, Executor):
        yield executor
        return
    get = getattr(executor, "get_executor", None)  # dask.distributed.Client
    if callable(get):
        yield get()
        return
    raise InputError(
        f"`executor` must be None, 'serial', a concurrent.futures.Executor or a "
        f"dask.distributed.Client, got {type(executor).__name__}"
    )
