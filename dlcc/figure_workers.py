"""Worker processes that draw a study's figures, started before the study so that matplotlib loads meanwhile.

matplotlib holds the GIL and takes about 0.4 s to import and 0.1–0.3 s per figure: drawing is most of what
``dlcc run`` spends outside its simulations. :class:`FigureWorkers` forks its processes at once (before any
thread of the run starts) and each imports :mod:`dlcc.plots` there, while the parent simulates; the study is
then sent to them (pickled: about 7 MB, a few milliseconds) and each draws its share of the figures. Where fork
does not exist, the figures are drawn in the calling process, one after the other.
"""

from __future__ import annotations

import multiprocessing as mp
import os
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


class FigureWorkers:
    """Processes ready to draw figures (a context manager; they end with it, at once on an exception).

    Parameters
    ----------
    workers : int, optional
        Processes to start (default: the CPU count, at most :data:`MAX_FIGURE_WORKERS`). With 1, or without
        fork, none is started and :meth:`draw` draws in the calling process.
    """

    def __init__(self, workers: int | None = None) -> None:
        n = min(workers or _cores(), MAX_FIGURE_WORKERS)
        self._pool = None
        if n > 1 and "fork" in mp.get_all_start_methods():
            try:
                self._pool = mp.get_context("fork").Pool(processes=n, initializer=_load_plotting)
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
        n = self._workers
        done = sorted(pair for share in self._pool.starmap(_draw_share, [(study, k, n, out_dir) for k in range(n)])
                      for pair in share)
        return [path for _, path in done]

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
