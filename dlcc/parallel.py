"""Worker pools that let go at once when the caller is interrupted.

The compiled integrator and MuJoCo's rollouts release the GIL, so independent runs go to
threads; design sweeps go to processes. The standard ``with ThreadPoolExecutor(...)`` waits for
its running tasks on the way out of an exception, so a Ctrl-C would wait for every simulation
in flight (seconds to minutes, a compiled kernel cannot be interrupted). These pools cancel
what has not started and return at once; the command line then ends the process
(:func:`dlcc.cli.console_main`), and with it the threads still in a kernel.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


@contextmanager
def thread_pool(workers: int) -> Iterator[ThreadPoolExecutor]:
    """A :class:`ThreadPoolExecutor` that waits for its tasks on normal exit only.

    On an exception (Ctrl-C included) queued tasks are cancelled and the running ones are left
    behind instead of waited for.
    """
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def thread_map(fn: Callable[[T], R], items: list[T], workers: int) -> list[R]:
    """``[fn(x) for x in items]`` on up to ``workers`` threads, in order (see :func:`thread_pool`)."""
    if workers <= 1 or len(items) <= 1:
        return [fn(x) for x in items]
    with thread_pool(min(workers, len(items))) as pool:
        return list(pool.map(fn, items))


def was_interrupted(err: BaseException | None) -> bool:
    """True for Ctrl-C, also when it landed inside a compiled call and came back wrapped in a SystemError.

    numba's dispatcher reports a KeyboardInterrupt raised while it was entering a kernel as
    ``SystemError: CPUDispatcher(...) returned a result with an exception set``, the interrupt
    being the error's context.
    """
    while err is not None:
        if isinstance(err, KeyboardInterrupt):
            return True
        if not isinstance(err, SystemError):
            return False
        err = err.__cause__ or err.__context__
    return False


def _ignore_interrupts() -> None:
    """Worker initializer: Ctrl-C reaches the whole process group; only the parent handles it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _call_indexed(job: tuple[Callable[..., Any], int, tuple]) -> tuple[int, Any]:
    fn, index, args = job
    return index, fn(*args)


def process_map_unordered(fn: Callable[..., R], arguments: list[tuple], workers: int) -> Iterator[tuple[int, R]]:
    """Yield ``(i, fn(*arguments[i]))`` as each call finishes, on up to ``workers`` processes.

    Workers ignore SIGINT; when the caller stops iterating (an interrupt, an error, or
    ``close()``) they are terminated at once rather than left to finish their tasks.
    """
    if not arguments:
        return
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    jobs: Iterable = ((fn, i, args) for i, args in enumerate(arguments))
    pool = ctx.Pool(processes=min(workers, len(arguments)), initializer=_ignore_interrupts)
    try:
        yield from pool.imap_unordered(_call_indexed, jobs)
        pool.close()
        pool.join()
    finally:
        pool.terminate()
