"""Progress for people and for log files (issue 34): a tqdm bar on a terminal, one line every
:data:`LOG_EVERY_S` seconds otherwise (``nohup``, CI, Ray and SLURM logs), nothing when disabled.

A bar redraws itself with carriage returns many times a second; written to a file, a 2,000-step
training left 1,790 of them (143 KB). Off a terminal :class:`LineProgress` writes whole lines instead:
``train: 1200/2000 steps (60 %), 85.1 steps/s, 14 s elapsed, takeover=0.12``.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from tqdm import tqdm

LOG_EVERY_S = 30.0  # seconds between two progress lines off a terminal


class LineProgress:
    """tqdm's ``update`` / ``set_postfix`` / ``refresh`` / ``close`` interface, as a line every ``every``
    seconds (and one at :meth:`close`) on ``stream``.

    Args:
        total: the count at completion.
        initial: the count already done (a resumed run).
        unit: what is counted ("step", "run").
        desc: the line's prefix.
        every: seconds between lines.
        stream: where lines go (default ``sys.stderr``, read at each write).
    """

    def __init__(self, total: int, *, initial: int = 0, unit: str = "it", desc: str = "progress",
                 every: float = LOG_EVERY_S, stream: TextIO | None = None) -> None:
        self.total, self.n, self.unit, self.desc, self.every = total, initial, unit, desc, every
        self._initial, self._stream, self._postfix = initial, stream, ""
        self._start = self._last = time.monotonic()
        self._closed = False

    def update(self, n: int = 1) -> None:
        self.n += n
        if time.monotonic() - self._last >= self.every:
            self._write()

    def set_postfix(self, ordered_dict: dict[str, Any] | None = None, refresh: bool = True, **values: Any) -> None:
        """tqdm's signature; the values go on the next line written (``refresh`` is tqdm's, ignored)."""
        values = {**(ordered_dict or {}), **values}
        self._postfix = ", ".join(f"{k}={v}" for k, v in values.items())

    def refresh(self) -> None:
        """A line now if the interval has passed (tqdm redraws its bar here)."""
        if time.monotonic() - self._last >= self.every:
            self._write()

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self.n != self._initial:
                self._write()

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _write(self) -> None:
        now = time.monotonic()
        self._last, elapsed = now, now - self._start
        rate = (self.n - self._initial) / elapsed if elapsed > 0 else 0.0
        share = f" ({100 * self.n / self.total:.0f} %)" if self.total else ""
        extra = f", {self._postfix}" if self._postfix else ""
        stream = self._stream or sys.stderr
        stream.write(f"{self.desc}: {self.n}/{self.total} {self.unit}s{share}, {rate:.1f} {self.unit}s/s, "
                     f"{elapsed:.0f} s elapsed{extra}\n")
        stream.flush()


def progress(total: int, *, enabled: bool, initial: int = 0, unit: str = "it", desc: str = "progress",
             stream: TextIO | None = None) -> Any:
    """A progress display: a tqdm bar when ``enabled`` and ``stream`` (default stderr) is a terminal, a
    :class:`LineProgress` when enabled off a terminal, a disabled tqdm (which shows nothing) otherwise."""
    out = stream or sys.stderr
    if enabled and not (hasattr(out, "isatty") and out.isatty()):
        return LineProgress(total, initial=initial, unit=unit, desc=desc, stream=stream)
    return tqdm(total=total, initial=initial, unit=unit, desc=desc, disable=not enabled, dynamic_ncols=True,
                file=out)
