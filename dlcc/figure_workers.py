"""Worker processes that draw a study's figures, started before the study so that matplotlib loads meanwhile.

matplotlib holds the GIL and takes about 0.4 s to import and 0.1–0.3 s per figure: drawing is most of what
``dlcc run`` spends outside its simulations. :class:`FigureWorkers` forks one process at once (before any thread
of the run starts), which imports :mod:`dlcc.plots` while the parent simulates; the study is then sent to it
(pickled: about 7 MB, a few milliseconds), and it forks the other drawing processes from itself, which start with
matplotlib loaded, and draws its own share of the figures while they draw theirs. One import instead of one per
drawing process: on two cores two imports competed with the study for them (``dlcc run case1 --no-exact`` as a
whole process, median 2.44 s against 2.24 s with one import, six runs each; docs/speed.md). Where fork does not
exist, the figures are drawn in the calling process, one after the other.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import signal
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dlcc.study import StudyResult

#: Figures of a study (path, deviation, flexural, coefficients, one torque per joint, joints): the most
#: workers that can have something to draw for a two-link arm.
MAX_FIGURE_WORKERS = 7


def _load_plotting() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle; import matplotlib now, not at the first figure.

    An import that fails here is left to fail again in the first task, where the pool reports it to the
    caller (an initializer that raises would have the pool fork failing workers for ever).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import dlcc.plots  # noqa: F401
    except Exception:  # noqa: BLE001 - reported by the task, see above
        pass


def _cores() -> int:
    """CPUs this process may run on (its affinity, which containers narrow), else the CPU count."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def figure_shares(costs: list[float], shares: int) -> list[list[int]]:
    """The figures (indices into ``costs``) of each of ``shares`` workers: the costliest first, each to the share
    with the least so far (longest processing time first), so that the last worker done is soon done."""
    loads, out = [0.0] * shares, [[] for _ in range(shares)]
    for i in sorted(range(len(costs)), key=lambda k: (-costs[k], k)):
        k = min(range(shares), key=lambda s: (loads[s], s))
        out[k].append(i)
        loads[k] += costs[i]
    return [sorted(share) for share in out]


def _draw_share(study: StudyResult, share: int, shares: int, out_dir: Path) -> list[tuple[int, Path]]:
    """Draw share ``share`` of :func:`figure_shares` of ``study``'s figures into ``out_dir``: (index, file) pairs."""
    from dlcc.plots import figure_costs, figure_drawers

    drawers = figure_drawers(study)
    return [(i, drawers[i](study, out_dir)) for i in figure_shares(figure_costs(study), shares)[share]]


def _draw_in_forks(study: StudyResult, shares: int, out_dir: Path) -> list[tuple[int, Path]]:
    """In the worker: draw share 0 of ``shares`` here and every other share in a process forked from this one (which
    has matplotlib loaded); the (index, file) pairs of all of them.

    A forked process sends its pairs, or the exception its share raised, back through a pipe and ends; an exception
    is raised here after every process has ended. If this worker is terminated (the caller's interrupt or error), it
    ends its forked processes first. A share whose process cannot be forked is drawn here.
    """
    children: list[tuple[int, int]] = []  # (pid, read end of its pipe)
    pairs: list[tuple[int, Path]] = []

    def end_children(signum, frame) -> None:  # Pool.terminate() sends SIGTERM to its workers
        for pid, _ in children:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        os._exit(1)

    before = signal.signal(signal.SIGTERM, end_children)
    try:
        for k in range(1, shares):
            try:
                read, write = os.pipe()
                pid = os.fork()
            except OSError:  # no process to be had: this share is drawn here
                pairs += _draw_share(study, k, shares, out_dir)
                continue
            if pid == 0:  # the forked process: its share, sent back, and out (never back into the pool's loop)
                status = 0
                try:
                    os.close(read)
                    signal.signal(signal.SIGTERM, signal.SIG_DFL)
                    try:
                        result: object = _draw_share(study, k, shares, out_dir)
                    except BaseException as exc:  # noqa: BLE001 - re-raised in the worker
                        result = exc
                    with os.fdopen(write, "wb") as pipe:
                        pickle.dump(result, pipe)
                except BaseException:  # noqa: BLE001 - nothing left to report to
                    status = 1
                finally:
                    os._exit(status)
            os.close(write)
            children.append((pid, read))
        pairs += _draw_share(study, 0, shares, out_dir)
        failure: BaseException | None = None
        for pid, read in children:
            with os.fdopen(read, "rb") as pipe:
                data = pipe.read()
            os.waitpid(pid, 0)
            result = pickle.loads(data) if data else RuntimeError(f"the figure process {pid} ended without a result")
            if isinstance(result, BaseException):
                failure = failure or result
            else:
                pairs += result
        children.clear()
        if failure is not None:
            raise failure
        return pairs
    finally:
        signal.signal(signal.SIGTERM, before)


class FigureWorkers:
    """Processes ready to draw figures (a context manager; they end with it, at once on an exception).

    Parameters
    ----------
    workers : int, optional
        Processes that draw (default: the CPU count, at most :data:`MAX_FIGURE_WORKERS`): one is started now,
        the others forked from it by :meth:`draw` (module docstring). With 1, or without fork, none is started and
        :meth:`draw` draws in the calling process.
    """

    def __init__(self, workers: int | None = None) -> None:
        n = min(workers or _cores(), MAX_FIGURE_WORKERS)
        self._pool = None
        if n > 1 and "fork" in mp.get_all_start_methods():
            try:
                self._pool = mp.get_context("fork").Pool(processes=1, initializer=_load_plotting)
            except OSError:  # no processes to be had (limits): the figures are drawn here
                self._pool = None
        self._workers = n if self._pool is not None else 1

    @property
    def parallel(self) -> bool:
        """Whether the figures are drawn by worker processes (else in the calling process)."""
        return self._pool is not None

    def draw(self, study: StudyResult, out_dir: Path) -> list[Path]:
        """Write every figure of ``study`` into ``out_dir`` (:func:`dlcc.plots.plot_study`); the files, in order."""
        out_dir.mkdir(parents=True, exist_ok=True)
        if not study.runs:
            return []
        if self._pool is None:
            return [path for _, path in _draw_share(study, 0, 1, out_dir)]
        return [path for _, path in sorted(self._pool.apply(_draw_in_forks, (study, self._workers, out_dir)))]

    def __enter__(self) -> FigureWorkers:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None, tb: TracebackType | None) -> None:
        if self._pool is None:
            return
        if kind is None:
            self._pool.close()
            self._pool.join()
        else:
            self._pool.terminate()  # an interrupt or an error: do not wait for the figures
