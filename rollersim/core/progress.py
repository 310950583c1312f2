"""Progress of long runs on stderr, in one style: tqdm's.

A long run reports ``report(done, total)``: once when it starts (``done`` = 0, or what a resumed run already
holds) and after each piece of work. On a terminal the report is a tqdm bar with rate and ETA, redrawn in
place. In a log (stderr not a terminal) a bar redrawn by carriage returns would be one endless line, so the
report is one line each time the run passes a quarter (25, 50, 75 and 100 %), with tqdm's figures. A run of
one piece prints nothing: it is over before a bar would tell anything.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

#: A log line: the bar's figures without the bar, which means something only when redrawn in place.
_LOG_FORMAT = "{desc}: {percentage:.0f}% {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}]"
#: Bar refresh interval (s) and rate smoothing: steady ETAs when tasks finish unevenly (a sweep's threads).
_MININTERVAL, _SMOOTHING = 0.5, 0.1


class Progress:
    """The progress report ``report(done, total)`` of long runs, on stderr (see the module notes).

    The first call opens a run at `done`; the call that reaches `total` closes it, and the next call opens
    another. Use it as a context manager so that a run that fails half-way also closes its bar (before the
    error message, which would otherwise share its line).

    Parameters
    ----------
    what : str
        What runs: the label of the bar and of the log lines (``"controlled"``, ``"sweep"``).
    unit : str
        What `done` and `total` count (``"chunk"``, ``"case"``).
    file : text stream, optional
        Where to write (default: `sys.stderr` when created); a terminal when its ``isatty()`` says so.

    Examples
    --------
    >>> with Progress("turbine") as report:     # doctest: +SKIP
    ...     write_loads(spec, "loads.nc", progress=report)
    """

    def __init__(self, what: str, *, unit: str = "chunk", file: TextIO | None = None):
        self.what = what
        self.unit = unit
        self.file = sys.stderr if file is None else file
        self._tty = self.file.isatty()
        self._bar = None  # terminal: the tqdm bar of the open run
        self._start: tuple[float, int] | None = None  # log: (time, done) when the open run started
        self._quarters = 0  # log: quarters of the open run passed and reported

    def __call__(self, done: int, total: int) -> None:
        """Report that `done` of `total` pieces of the run are done."""
        if total <= 1:
            return
        if self._tty:
            self._terminal(done, total)
        else:
            self._log(done, total)
        if done >= total:
            self.close()

    def _terminal(self, done: int, total: int) -> None:
        if self._bar is None:
            from tqdm import tqdm  # noqa: PLC0415  (tqdm only once a bar is drawn: keeps `rollersim --help` fast)

            self._bar = tqdm(
                total=total,
                initial=done,
                desc=self.what,
                unit=self.unit,
                file=self.file,
                mininterval=_MININTERVAL,
                smoothing=_SMOOTHING,
            )
        else:
            self._bar.update(done - self._bar.n)

    def _log(self, done: int, total: int) -> None:
        now = time.monotonic()
        quarters = 4 * done // total
        if self._start is None:
            self._start, self._quarters = (now, done), quarters  # what a resumed run holds is not news
            return
        if quarters <= self._quarters:
            return
        self._quarters = quarters
        from tqdm import tqdm  # noqa: PLC0415  (as in `_terminal`)

        t0, initial = self._start
        line = tqdm.format_meter(
            done, total, now - t0, prefix=self.what, unit=self.unit, initial=initial, bar_format=_LOG_FORMAT
        )
        # The line and its newline in one write: print() writes them apart, and a signal between the two left
        # the run's "interrupted" line glued to an unfinished progress line (tests/reliability/test_hangs.py).
        self.file.write(line + "\n")
        self.file.flush()

    def close(self) -> None:
        """End the open run (if any): a terminal bar is left at its last state, on its own line."""
        if self._bar is not None:
            self._bar.close()
        self._bar, self._start, self._quarters = None, None, 0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
