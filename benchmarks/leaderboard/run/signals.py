"""SIGTERM and SIGINT stop the leaderboard with an exception, never in the middle of a write.

While :class:`StopOnSignals` is active, either signal raises :class:`Interrupted` in the main
thread, so the executors can stop their workers on the way out (:mod:`.execute`). Inside
:meth:`StopOnSignals.deferred` (appending a job's rows) the signal is held until the block ends,
so ``results.jsonl`` never gets a torn line. Signals after the first are ignored: the parent is
already stopping.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any

SIGNALS = (signal.SIGTERM, signal.SIGINT)


class Interrupted(Exception):
    """Raised in the main thread on SIGTERM or SIGINT."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(self.name)

    @property
    def name(self) -> str:
        """``"SIGTERM"`` or ``"SIGINT"``."""
        return signal.Signals(self.signum).name

    @property
    def exit_status(self) -> int:
        """The shell's status for a process ended by the signal: 128 + its number (143, 130)."""
        return 128 + self.signum


class StopOnSignals:
    """Context manager: turns SIGTERM and SIGINT into :class:`Interrupted` while active."""

    def __init__(self) -> None:
        self.received: int | None = None
        self._deferring = False
        self._raised = False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopOnSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._handle) for s in SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.received is not None:
            return
        self.received = signum
        if not self._deferring:
            self._raise()

    def _raise(self) -> None:
        self._raised = True
        raise Interrupted(self.received or signal.SIGTERM)

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        """A block that a signal does not cut: it raises when the block has ended."""
        self._deferring = True
        try:
            yield
        finally:
            self._deferring = False
        if self.received is not None and not self._raised:
            self._raise()
