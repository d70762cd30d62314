"""Worker processes that draw a study's figures, started before the study so that matplotlib loads meanwhile.

matplotlib holds the GIL and takes about 0.4 s to import and 0.1–0.3 s per figure: drawing is most of what
``dlcc run`` spends outside its simulations. :class:`FigureWorkers` forks one process at once (before any thread
of the run starts), which imports :mod:`dlcc.plots` while the parent simulates; the study is then sent to it
(pickled: about 7 MB, a few milliseconds), and it forks the other drawing processes from itself, which start with
matplotlib loaded, and draws its own share of the figures while they draw theirs. One import instead of one per
drawing process: on two cores two imports competed with the study for them (``dlcc run case1 --no-exact`` as a
whole process, median 2.56 s against 2.25 s with one import, 8 alternated pairs; docs/speed.md). Where fork does not
exist, the figures are drawn in the calling process, one after the other.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import signal
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing.pool import ExceptionWithTraceback
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

from dlcc.errors import OutputError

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


def _share_plan(study: StudyResult, shares: int) -> list[list[int]]:
    """The figure indices each of ``shares`` drawing processes draws (:func:`figure_shares` of the drawing costs)."""
    from dlcc.plots import figure_costs

    return figure_shares(figure_costs(study), shares)


def _draw(study: StudyResult, indices: list[int], out_dir: Path) -> list[tuple[int, Path]]:
    """Draw ``study``'s figures ``indices`` into ``out_dir``: (index, file) pairs."""
    from dlcc.plots import figure_drawers

    drawers = figure_drawers(study)
    return [(i, drawers[i](study, out_dir)) for i in indices]


def _draw_in_forks(study: StudyResult, shares: int, out_dir: Path) -> list[tuple[int, Path]]:
    """In the worker: draw share 0 of ``shares`` here and every other share that has a figure in a process forked from
    this one (which has matplotlib loaded); the (index, file) pairs of all of them.

    Every forked process has ended when this returns or raises: if a share fails here, the forked ones are killed;
    a forked share's error (with its traceback) is raised here once all have ended. If this worker is terminated
    (``Pool.terminate``, on the caller's interrupt or error), it kills the forked processes it has not reaped first.
    A share whose process cannot be forked is drawn here.
    """
    plan = _share_plan(study, shares)
    children: dict[int, int] = {}  # pid -> read end of its pipe, until the process is reaped

    def end_children(signum, frame) -> None:  # Pool.terminate() sends SIGTERM to its workers
        for pid in children:
            _kill(pid)
        os._exit(1)

    before = signal.signal(signal.SIGTERM, end_children)
    pairs: list[tuple[int, Path]] = []
    failure: BaseException | None = None
    try:
        for k in range(1, shares):
            if not plan[k]:
                continue
            with _sigterm_blocked():  # no SIGTERM between the fork and the record
                child = _fork_share(study, plan[k], out_dir, children)
            if not child:
                pairs += _draw(study, plan[k], out_dir)
        pairs += _draw(study, plan[0], out_dir)
    except BaseException as exc:  # noqa: BLE001 - raised below, once the forked processes are gone
        failure = exc
        for pid in children:
            _kill(pid)
    finally:
        try:
            for pid, read in list(children.items()):
                try:
                    with os.fdopen(read, "rb") as pipe:
                        data = pipe.read()
                except BaseException as exc:  # noqa: BLE001 - this process is killed, the others still reaped
                    data = b""
                    failure = exc if failure is None else failure
                    _kill(pid)
                with _sigterm_blocked():  # reaped and forgotten at once: never killed once reaped
                    status = _reap(pid)
                    del children[pid]
                result = _result_of(pid, data, status)
                if isinstance(result, BaseException):
                    failure = result if failure is None else failure
                else:
                    pairs += result
        finally:
            signal.signal(signal.SIGTERM, before)
    if failure is not None:
        if not isinstance(failure, Exception):  # the pool's worker catches Exception only: it would hang the caller
            raise RuntimeError(f"drawing the figures ended: {failure!r}") from failure
        raise failure
    return pairs


@contextmanager
def _sigterm_blocked() -> Iterator[None]:
    """SIGTERM held back (delivered at the end) in this block; the signal mask as it was afterwards."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:  # already gone
        pass


def _reap(pid: int) -> int:
    """Wait for the forked process ``pid``; its wait status (−1 if it cannot be waited for)."""
    try:
        return os.waitpid(pid, 0)[1]
    except OSError:
        return -1


def _fork_share(study: StudyResult, indices: list[int], out_dir: Path, children: dict[int, int]) -> bool:
    """Fork a process that draws the figures ``indices`` and sends its result through a pipe, recorded in
    ``children`` (pid -> the pipe's read end); False where no pipe or process can be had."""
    try:
        read, write = os.pipe()
    except OSError:
        return False
    try:
        pid = os.fork()
    except OSError:
        os.close(read)
        os.close(write)
        return False
    if pid == 0:
        _draw_share_and_exit(study, indices, out_dir, read, write)
    children[pid] = read
    os.close(write)
    return True


def _draw_share_and_exit(study: StudyResult, indices: list[int], out_dir: Path, read: int, write: int) -> None:
    """The forked process: draw the figures ``indices``, write their pairs (or the error, with its traceback) to
    ``write``, and end (``os._exit``: never back into the pool's loop, whatever happens)."""
    status = 1
    try:
        os.close(read)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
        try:
            data = pickle.dumps(_draw(study, indices, out_dir))
        except BaseException as exc:  # noqa: BLE001 - sent to the worker, which raises it
            text = "".join(traceback.format_exception(exc))
            if not isinstance(exc, Exception):
                exc = RuntimeError(f"drawing figures {indices} ended:\n{text}")
            try:
                data = pickle.dumps(ExceptionWithTraceback(exc, exc.__traceback__))
                pickle.loads(data)  # an error that pickles but does not unpickle is sent as its text
            except Exception:  # noqa: BLE001 - an error that does not pickle: its text does
                data = pickle.dumps(RuntimeError(f"drawing figures {indices} failed:\n{text}"))
        with os.fdopen(write, "wb") as pipe:
            pipe.write(data)
        status = 0
    finally:
        os._exit(status)


def _result_of(pid: int, data: bytes, status: int) -> list[tuple[int, Path]] | BaseException:
    """What the forked process ``pid`` sent (``data``: its pairs, or its error), ended with wait status ``status``."""
    if not data:
        return RuntimeError(f"the figure process {pid} ended without a result (wait status {status})")
    try:
        return pickle.loads(data)
    except Exception as exc:  # noqa: BLE001 - a truncated result
        return RuntimeError(f"the figure process {pid} sent a result that cannot be read: {exc!r}")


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
        """Write every figure of ``study`` into ``out_dir`` (:func:`dlcc.plots.plot_study`); the files, in order.

        Raises :class:`dlcc.errors.OutputError` where a file cannot be written (the folder, a full disk).
        """
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            if not study.runs:
                return []
            if self._pool is None:
                return [path for _, path in _draw(study, _share_plan(study, 1)[0], out_dir)]
            return [path for _, path in sorted(self._pool.apply(_draw_in_forks, (study, self._workers, out_dir)))]
        except OSError as err:
            raise OutputError(f"writing the figures into {out_dir} failed: {err}") from err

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
