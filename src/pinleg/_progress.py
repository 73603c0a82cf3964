"""Progress of long work, for the Python API and the command line: a tqdm bar on a terminal, plain lines when
stderr is not one (a log file, CI), or the caller's own callback ``(done, total)``."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from .errors import OptionError

#: A progress callback: called with (items done, items in all).
ProgressCallback = Callable[[int, int], None]


def tqdm_bar(iterable=None, **kw):
    """A tqdm bar on stderr when it is a terminal (tqdm imported only then); otherwise a :class:`PlainBar`,
    which writes plain lines (no carriage returns or cursor codes) to a log file or a pipe."""
    if not sys.stderr.isatty():
        return PlainBar(iterable, desc=kw.get("desc", ""), total=kw.get("total"), unit=kw.get("unit", "it"),
                        disable=kw.get("disable", False))
    from tqdm.auto import tqdm

    return tqdm(iterable, file=sys.stderr, dynamic_ncols=True, **kw)


class PlainBar:
    """What a tqdm bar does, as plain lines on stderr: ``desc: done/total unit (p %)`` at most every
    ``interval`` s and once at the end (or ``desc: 12 s`` for a bar without a total). Iterate over it, or
    call ``update(n)``; ``set_postfix_str``, ``refresh`` and ``close`` as tqdm's."""

    def __init__(self, iterable=None, desc: str = "", total=None, unit: str = "it", disable: bool = False,
                 interval: float = 5.0):
        self.iterable, self.desc, self.unit, self.disable, self.interval = iterable, desc, unit, disable, interval
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)
        self.total, self.n, self.postfix, self.closed = total, 0, "", False
        self._shown: int | None = None
        self.t0 = self._last = time.monotonic()

    def __iter__(self):
        for item in self.iterable:
            yield item
            self.update(1)
        self.close()

    def update(self, n: int = 1) -> None:
        self.n += n
        if time.monotonic() - self._last >= self.interval:
            self._print()

    def refresh(self) -> None:
        if time.monotonic() - self._last >= self.interval:
            self._print()

    def set_postfix_str(self, text: str = "", refresh: bool = True) -> None:
        self.postfix = str(text)

    def close(self) -> None:
        """The last line, unless it is already shown (or, without a total, unless a line was shown at all:
        a short wait needs none)."""
        if not self.closed and self._shown != self.n and (self.n if self.total is not None else self._shown):
            self._print()
        self.closed = True

    def _print(self) -> None:
        self._last, self._shown = time.monotonic(), self.n
        if self.disable:
            return
        if self.total is None:
            line = f"{self.desc}: {self._last - self.t0:.0f} s"
        else:
            line = f"{self.desc}: {self.n}/{self.total} {self.unit} ({100.0 * self.n / max(self.total, 1):.0f} %)"
        print(line + (f" [{self.postfix}]" if self.postfix else ""), file=sys.stderr, flush=True)


class Progress:
    """``progress`` as an entry point takes it: False/None (nothing), True (a bar on a terminal, else a plain
    line at most every 5 s and at the end) or a callable ``(done, total)``. Call :meth:`update` with the count
    done so far, :meth:`close` at the end (also as a context manager)."""

    def __init__(self, progress, total: int, desc: str):
        if not (progress is None or isinstance(progress, bool) or callable(progress)):
            raise OptionError(f"progress must be True, False or a callable (done, total), got {progress!r}")
        self.total, self.done = int(total), 0
        self.callback = progress if callable(progress) and not isinstance(progress, bool) else None
        self.bar = tqdm_bar(total=self.total, desc=desc, unit="targets", leave=False) if progress is True else None

    @property
    def enabled(self) -> bool:
        return self.callback is not None or self.bar is not None

    def update(self, done: int) -> None:
        if done == self.done:
            return
        step, self.done = done - self.done, done
        if self.callback is not None:
            self.callback(done, self.total)
        elif self.bar is not None:
            self.bar.update(step)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Ticker:
    """A tqdm line with the elapsed time, refreshed from a thread while a long call without its own progress
    (the network's training) runs in this one."""

    def __init__(self, desc: str, enabled: bool):
        self.desc, self.enabled = desc, enabled

    def __enter__(self):
        if not self.enabled:
            return self
        import threading

        self.bar = tqdm_bar(total=None, desc=self.desc, bar_format="{desc}: {elapsed}", leave=False)
        self.stop = threading.Event()

        def tick():
            while not self.stop.wait(0.5):
                self.bar.refresh()

        self.thread = threading.Thread(target=tick, daemon=True)
        self.thread.start()
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.stop.set()
            self.thread.join()
            self.bar.close()
