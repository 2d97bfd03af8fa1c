"""A progress bar with an ETA for a sweep, on stderr.

On a terminal it redraws one line as runs finish::

    [########------------]  41/120 runs  34%  12:05 elapsed  ETA 23:10  main door pfcbg seed 4

Elsewhere (a log file, CI) it is quiet until ``close``, which prints the final line. The
ETA is the remaining runs at the mean pace of the finished ones (runs of one plan differ
in length, and the plans interleave them, so the pace settles after a few runs).
"""

import shutil
import sys
import time
from types import TracebackType
from typing import TextIO

from evaluation.study.records import RunRecord

BAR_WIDTH = 20


def clock(seconds: float) -> str:
    """``m:ss`` or ``h:mm:ss``."""
    s = max(0, round(seconds))
    h, rest = divmod(s, 3600)
    m, sec = divmod(rest, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class Progress:
    """``update(record)`` per finished run, ``close()`` at the end (or a ``with``)."""

    def __init__(self, total: int, stream: TextIO | None = None, tty: bool | None = None) -> None:
        self.total = total
        self.done = 0
        self.stream = sys.stderr if stream is None else stream
        self.tty = self.stream.isatty() if tty is None else tty
        self.t0 = time.monotonic()
        self.last = ""
        self._closed = False
        if self.tty and total:
            self._draw()

    def eta_s(self) -> float | None:
        if self.done == 0:
            return None
        elapsed = time.monotonic() - self.t0
        return elapsed / self.done * (self.total - self.done)

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        filled = round(frac * BAR_WIDTH)
        eta = self.eta_s()
        parts = [
            f"[{'#' * filled}{'-' * (BAR_WIDTH - filled)}]",
            f"{self.done:>{len(str(self.total))}}/{self.total} runs",
            f"{frac:4.0%}",
            f"{clock(time.monotonic() - self.t0)} elapsed",
            "ETA --:--" if eta is None else f"ETA {clock(eta)}",
        ]
        if self.last:
            parts.append(self.last)
        return "  ".join(parts)

    def _draw(self) -> None:
        # cut to the terminal's width: a wrapped line would not be redrawn in place
        width = shutil.get_terminal_size((120, 24)).columns
        self.stream.write("\r\x1b[2K" + self.line()[: max(20, width - 1)])
        self.stream.flush()

    def update(self, record: RunRecord) -> None:
        self.done += 1
        s = record.spec
        self.last = f"{s.part} {s.variant} {s.learner} seed {s.seed}"
        if self.tty:
            self._draw()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if not self.total:
            return
        self.last = ""
        if self.tty:
            self._draw()
            self.stream.write("\n")
        else:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
