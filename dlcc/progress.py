"""Progress on the terminal: k of N on stderr, shown on a terminal and silent when piped (tqdm), but for the
lines a long command asks for (one per simulation or stage, piped or not).

A study does not know in advance how many simulations its exact search will need (the bracket
and the root finder decide), so the total of a simulation bar is an estimate
(:func:`dlcc.study.expected_simulations`) that grows when it is passed and is set to the count
reached when the work ends.
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class SimulationProgress:
    """A bar of simulations, usable as the ``on_simulation(label, result)`` callback of a study.

    Parameters
    ----------
    description : str
        Shown before the bar (for example ``"case1 run"``).
    expected : int
        Estimated number of simulations.
    lines : bool
        Also print one line per finished simulation above the bar (engine, label, payload, status,
        wall time), on a terminal and in a piped log alike.
    show : bool, optional
        Draw the bar; default: only when stderr is a terminal.
    """

    def __init__(self, description: str, expected: int, lines: bool = False, show: bool | None = None) -> None:
        self.total = max(int(expected), 1)
        self.count = 0
        self._bar = tqdm(total=self.total, desc=description, unit="sim", file=sys.stderr, leave=False,
                         dynamic_ncols=True, disable=None if show is None else not show)
        self._lines = lines

    def __call__(self, label: str, result) -> None:
        if self.count >= self.total:
            self.total = self.count + max(1, self.total // 4)  # the estimate was passed: grow it
            self._bar.total = self.total
        self.count += 1
        self._bar.set_postfix_str(f"{label} {result.payload_kg:.4g} kg", refresh=False)
        self._bar.update()
        if self._lines:
            tqdm.write(f"  {result.engine:8s} {label:40s} {result.payload_kg:9.3f} kg  {result.status:9s} "
                       f"{result.wall_time_s:6.2f} s", file=sys.stderr)

    def close(self) -> None:
        """End the bar at the count reached (the estimate is replaced by the truth)."""
        self.total = self._bar.total = self.count
        self._bar.close()

    def __enter__(self) -> SimulationProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class StageProgress:
    """A bar of the named stages of a long command (``dlcc report``): ``stage(name)`` as each begins.

    Parameters
    ----------
    description : str
        Shown before the bar, and at the start of each line.
    total : int
        Number of stages.
    show : bool, optional
        Draw the bar; default: only when stderr is a terminal.
    lines : bool
        Also print one line per finished stage (k of N, its name and wall time [s]) on stderr, on a terminal
        and in a piped log alike: a command that runs for minutes is not silent in a log.
    """

    def __init__(self, description: str, total: int, show: bool | None = None, lines: bool = False) -> None:
        self._bar = tqdm(total=total, desc=description, unit="stage", file=sys.stderr, leave=False,
                         dynamic_ncols=True, disable=None if show is None else not show)
        self.description, self.total, self._lines = description, total, lines
        self.stages: list[str] = []
        self.stage_times_s: list[float] = []  # wall time of each finished stage
        self.done = 0
        self._started = 0.0

    def __call__(self, name: str) -> None:
        """Stage ``name`` begins: the one before it (if any) is done."""
        if self.stages:
            self._finish_one()
        self.stages.append(name)
        self._started = time.perf_counter()
        self._bar.set_postfix_str(name)

    def _finish_one(self) -> None:
        self.done += 1
        self.stage_times_s.append(time.perf_counter() - self._started)
        self._bar.update()
        if self._lines:
            tqdm.write(f"{self.description}: stage {self.done} of {self.total} done in "
                       f"{self.stage_times_s[-1]:.1f} s: {self.stages[self.done - 1]}", file=sys.stderr)

    def close(self) -> None:
        """The last stage is done."""
        if len(self.stages) > self.done:
            self._finish_one()
        self._bar.close()

    def __enter__(self) -> StageProgress:
        return self

    def __exit__(self, kind, err, tb) -> None:
        if kind is None:
            self.close()
            return
        if self._lines and len(self.stages) > self.done:  # an interrupt or an error: that stage did not finish
            tqdm.write(f"{self.description}: stage {self.done + 1} of {self.total} stopped after "
                       f"{time.perf_counter() - self._started:.1f} s: {self.stages[self.done]}", file=sys.stderr)
        self._bar.close()
