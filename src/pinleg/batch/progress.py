"""Progress of a batch: a tqdm bar over the jobs on a terminal with how many are ok, failed and running;
plain lines when stderr is not a terminal (at most every 5 s and at the end, :class:`pinleg._progress.PlainBar`);
or the caller's callable ``(done, total)``."""

from __future__ import annotations

from .._progress import tqdm_bar
from ..errors import OptionError


class BatchProgress:
    """Call :meth:`finished` as each job ends, :meth:`close` at the end (also as a context manager)."""

    def __init__(self, progress, total: int):
        if not (progress is None or isinstance(progress, bool) or callable(progress)):
            raise OptionError(f"progress must be True, False or a callable (done, total), got {progress!r}")
        self.total, self.ok, self.failed = int(total), 0, 0
        self.callback = progress if callable(progress) and not isinstance(progress, bool) else None
        self.bar = tqdm_bar(total=self.total, desc="batch", unit="jobs") if progress is True else None
        if self.bar is not None:
            self.bar.set_postfix_str(self._state(0))

    @property
    def done(self) -> int:
        return self.ok + self.failed

    def _state(self, running: int) -> str:
        return f"ok {self.ok}, failed {self.failed}, running {running}"

    def finished(self, ok: bool, running: int) -> None:
        """One more job ended (``ok`` or not); ``running`` jobs are on the workers now."""
        if ok:
            self.ok += 1
        else:
            self.failed += 1
        if self.callback is not None:
            self.callback(self.done, self.total)
        elif self.bar is not None:
            self.bar.set_postfix_str(self._state(running), refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(self._state(0), refresh=False)
            self.bar.close()
            self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
