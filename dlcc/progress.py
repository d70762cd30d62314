"""Progress on the terminal: k of N on stderr, shown on a terminal and silent when piped (tqdm).

A study does not know in advance how many simulations its exact search will need (the bracket
and the root finder decide), so the total of a simulation bar is an estimate
(:func:`dlcc.study.expected_simulations`) that grows when it is passed and is set to the count
reached when the work ends.
"""

from __future__ import annotations

import sys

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
    """A bar of the named stages of a long command (``dlcc report``): ``stage(name)`` as each begins."""

    def __init__(self, description: str, total: int, show: bool | None = None) -> None:
        self._bar = tqdm(total=total, desc=description, unit="stage", file=sys.stderr, leave=False,
                         dynamic_ncols=True, disable=None if show is None else not show)
        self.stages: list[str] = []
        self.done = 0

    def __call__(self, name: str) -> None:
        """Stage ``name`` begins: the one before it (if any) is done."""
        if self.stages:
            self._finish_one()
        self.stages.append(name)
        self._bar.set_postfix_str(name)

    def _finish_one(self) -> None:
        self.done += 1
        self._bar.update()

    def close(self) -> None:
        """The last stage is done."""
        if len(self.stages) > self.done:
            self._finish_one()
        self._bar.close()

    def __enter__(self) -> StageProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
