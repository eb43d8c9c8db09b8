"""One BLAS/OpenMP thread per process, set before numpy loads (it reads these at import).

Nothing here imports numpy, and neither does this package's ``__init__``: a spawned pool worker
unpickles :func:`init_worker` (importing this module) before any job, so the variables are in
place when the job's first import loads numpy.
"""

from __future__ import annotations

import multiprocessing.util
import os
import signal
import sys
from types import FrameType

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_thread_per_process() -> None:
    """Sets each of :data:`THREAD_VARIABLES` that is unset to 1 (a value already set stays)."""
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


def init_worker() -> None:
    """Initializer of a local worker: one thread; Ctrl-C is the parent's; SIGTERM exits cleanly.

    A terminal's Ctrl-C sends SIGINT to the whole process group; the workers ignore it (no
    traceback per worker) and the parent stops them. SIGTERM (how the parent stops them) exits
    through ``SystemExit`` (once: further SIGTERMs are ignored), so the worker's exit handlers
    run: multiprocessing unregisters the worker's semaphores (e.g. tqdm's lock) and the resource
    tracker has no "leaked" warning. A SIGTERM after those handlers have run is ignored (the
    worker is exiting anyway).
    """
    one_thread_per_process()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit)


RETRY = 0.01
"""Seconds after which a SIGTERM that arrived inside a finalizer exits (see :func:`_exit`)."""


def _exit(signum: int, frame: FrameType | None) -> None:
    # Later SIGTERMs are ignored: one arriving while the exit handlers run (e.g. tqdm's monitor
    # thread's) would raise SystemExit inside them and print a traceback to the shared stderr.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # A worker already on its way out (its job loop ended, its exit handlers have run) just
    # finishes: SystemExit raised inside the interpreter's threading shutdown is printed as
    # "Exception ignored ... Traceback" (seen when the pool stops after a worker was killed).
    if multiprocessing.util.is_exiting():
        return
    # Inside a finalizer (e.g. tqdm's __del__ run by the garbage collector) SystemExit would be
    # printed as "Exception ignored ... Traceback" and swallowed: exit RETRY seconds later.
    if _in_finalizer(frame):
        signal.signal(signal.SIGALRM, lambda _, later: _exit(signum, later))
        signal.setitimer(signal.ITIMER_REAL, RETRY)
        return
    sys.exit(128 + signum)


def _in_finalizer(frame: FrameType | None) -> bool:
    """Whether ``frame`` or a frame it was called from is a ``__del__`` method's."""
    while frame is not None:
        if frame.f_code.co_name == "__del__":
            return True
        frame = frame.f_back
    return False
