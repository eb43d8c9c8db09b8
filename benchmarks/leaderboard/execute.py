"""Running jobs: in this process, in a local pool of spawned processes, or on Dask.

Each finished job's rows, or the :class:`.model.Failure` of a job that raised, go to ``done`` in
the parent (which stores them), in completion order.
When anything interrupts the loop (an :class:`.signals.Interrupted`, an error), the local workers
are terminated and joined (killed if they do not exit within :data:`KILL_AFTER` seconds), or the
Dask futures cancelled, before the exception goes on: no process started here outlives the call.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.pool
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from typing import Any

from benchmarks.leaderboard.model import Failure, Job, Row
from benchmarks.leaderboard.plugins import solver_of
from benchmarks.leaderboard.threads import init_worker
from ps_solvers.protocol import ITERATIONS_PER_EPOCH
from ps_solvers.registry import make_solver
from ps_solvers.runner import EpochRecord, optimize_many

Outcome = list[Row] | Failure
"""What a job gives: its result rows, or the :class:`.model.Failure` of the error it raised."""
Done = Callable[[Outcome], None]


def run_job(job: Job) -> Outcome:
    """Runs one job (all its seeds batched); returns its rows, or its failure if it raised.

    Any ``Exception`` of the job (a plug-in's bug, a batch whose every episode diverged) is
    caught and returned, so the other jobs go on; picklable, for workers.
    """
    import ps_envs  # noqa: F401  (registers the IDs in a fresh worker)

    e = job.entry
    done = [0]  # epochs every run of the batch has finished

    def seen(_: int, record: EpochRecord) -> None:
        done[0] = max(done[0], record.epoch)

    start = time.perf_counter()
    try:
        results = optimize_many(
            make_solver(e.solver, **e.hp) if e.source is None else solver_of(e),
            e.task,
            list(job.seeds),
            epochs=job.epochs,
            iterations_per_epoch=ITERATIONS_PER_EPOCH,
            episodes=job.episodes,
            eval_episodes=job.eval_episodes,
            nonfinite="worst",  # a diverged episode ranks last instead of aborting the whole job
            callback=seen,
            crn=job.crn,
            policy=job.policy,
        )
    except Exception as err:
        epoch = min(done[0] + 1, job.epochs)
        text = f"{type(err).__name__}: {err}"
        return Failure(e.task, e.label, job.seeds, epoch, text, traceback.format_exc())
    wall = time.perf_counter() - start
    return [Row(e.task, e.label, r.seed, rec, wall) for r in results for rec in r.history]


def local_pool(workers: int) -> multiprocessing.pool.Pool:
    """A pool of spawned processes: a fresh numpy with one thread each (:mod:`.threads`)."""
    return multiprocessing.get_context("spawn").Pool(workers, initializer=init_worker)


KILL_AFTER = 5.0
"""Seconds the workers get to exit on SIGTERM before they are killed (SIGKILL)."""


def _in_pool(workers: int, jobs: Sequence[Job], done: Done) -> None:
    """The jobs in :func:`local_pool`; the workers are stopped if the loop is interrupted."""
    pool = local_pool(workers)
    try:
        results = pool.imap_unordered(run_job, jobs)
        workers_seen = _worker_pids(pool)
        for _ in jobs:
            while True:
                try:
                    rows = results.next(timeout=POLL)
                    break
                except multiprocessing.TimeoutError:
                    _check_workers(pool, workers_seen)
            done(rows)
        pool.close()
        pool.join()
    except BaseException:
        _stop(pool)
        raise


POLL = 1.0
"""Seconds between checks that no worker died while the results are awaited."""


class WorkerDied(RuntimeError):
    """A local worker process ended while jobs were running (killed, or crashed)."""


def _worker_pids(pool: multiprocessing.pool.Pool) -> set[int]:
    # Pool has no public list of its worker processes (multiprocessing.active_children() also
    # holds other children), and concurrent.futures' executor, which reports dead workers, has
    # no terminate(): so the pool's own list.
    return {p.pid for p in pool._pool if p.pid is not None}  # type: ignore[attr-defined]


def _check_workers(pool: multiprocessing.pool.Pool, seen: set[int]) -> None:
    """Raises if a worker died: ``Pool`` replaces it, but its job is lost and would never return.

    (``concurrent.futures`` reports this as ``BrokenProcessPool``; ``multiprocessing.Pool``,
    used here for its ``terminate``, waits forever.)
    """
    dead = [p.exitcode for p in pool._pool if p.exitcode is not None]  # type: ignore[attr-defined]
    if dead or _worker_pids(pool) != seen:  # workers never exit on their own: any change is a death
        raise WorkerDied(
            f"a leaderboard worker process died (exit code {dead or 'unknown'}); the finished runs "
            "are stored: rerun with --resume"
        )


def _stop(pool: multiprocessing.pool.Pool) -> None:
    """Terminates the pool (SIGTERM to every worker) and joins it, killing what lingers.

    A worker can block forever on the pool's task-queue lock that a terminated sibling held, and
    ``Pool.join`` has no timeout; so a timer sends SIGKILL to every child process still alive
    after :data:`KILL_AFTER` seconds (replacement workers the pool started meanwhile included).
    """
    timer = threading.Timer(KILL_AFTER, _kill_children)
    timer.daemon = True
    timer.start()
    try:
        pool.terminate()
        pool.join()
    finally:
        timer.cancel()


def _kill_children() -> None:
    for child in multiprocessing.active_children():
        child.kill()


class _ByValue:
    """Wraps a job or the job function so that even the standard pickle sends it by value.

    Dask pickles a task graph with the standard pickle first, which sends functions and classes
    of ``benchmarks`` by reference, and Dask workers do not have ``benchmarks/``. Unpickling
    calls ``cloudpickle.loads`` (installed with distributed) and gives back the object itself.
    """

    def __init__(self, obj: Any):
        self.obj = obj

    def __call__(self, *args: Any) -> Any:
        return self.obj(*args)

    def __reduce__(self) -> tuple[Any, tuple[bytes]]:
        import cloudpickle  # type: ignore[import-untyped]

        return cloudpickle.loads, (cloudpickle.dumps(self.obj),)


def _on_dask(address: str, jobs: Sequence[Job], done: Done) -> None:
    """Futures on the Dask scheduler at ``address``; cancelled if the loop is interrupted."""
    import cloudpickle
    from distributed import Client, as_completed

    import benchmarks.leaderboard as package

    cloudpickle.register_pickle_by_value(package)  # its functions and classes, by value
    task = _ByValue(run_job)
    with Client(address) as client:
        futures = [client.submit(task, _ByValue(j), pure=False) for j in jobs]
        try:
            for fut in as_completed(futures):
                done(fut.result())
        except BaseException:
            client.cancel(futures)
            raise


def execute(jobs: Sequence[Job], done: Done, workers: int, scheduler: str | None) -> None:
    """Runs ``jobs`` on Dask (``scheduler``), in ``workers`` local processes, or here (1)."""
    if not jobs:
        return
    if scheduler:
        _on_dask(scheduler, jobs, done)
    elif workers <= 1 or len(jobs) == 1:
        for job in jobs:
            done(run_job(job))
    else:
        _in_pool(min(workers, len(jobs)), jobs, done)
