"""Running jobs: in this process, in a local pool of spawned processes, or on Dask.

Each finished job's rows, or the :class:`.model.Failure` of a job that raised, go to ``done`` in
the parent (which stores them), in completion order.
When anything interrupts the loop (an :class:`.signals.Interrupted`, an error), the local workers
are terminated and joined (killed if they do not exit within :data:`KILL_AFTER` seconds), or the
Dask futures cancelled, before the exception goes on: no process started here outlives the call.
The local pool is ``concurrent.futures.ProcessPoolExecutor``, which reports a dead worker
(``multiprocessing.Pool`` would wait forever for its job, and its ``terminate`` can block on a
queue lock the dead worker held).
"""

from __future__ import annotations

import multiprocessing
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from benchmarks.leaderboard.data.model import Failure, Job, Row
from benchmarks.leaderboard.run.plugins import solver_of
from benchmarks.leaderboard.run.threads import init_worker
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


def local_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of spawned processes: a fresh numpy with one thread each (:mod:`.threads`)."""
    context = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(workers, mp_context=context, initializer=init_worker)


KILL_AFTER = 5.0
"""Seconds the workers get to exit after SIGTERM before they are killed (SIGKILL)."""


def _in_pool(workers: int, jobs: Sequence[Job], done: Done) -> None:
    """The jobs in :func:`local_pool`; the workers are stopped if the loop is interrupted.

    A worker that dies (killed, or crashed) breaks the pool
    (``concurrent.futures.process.BrokenProcessPool``): :class:`WorkerDied`, never a wait for
    a job that will not come back.
    """
    pool = local_pool(workers)
    try:
        futures = [pool.submit(run_job, job) for job in jobs]
        for future in as_completed(futures):
            done(future.result())
        pool.shutdown()
    except BrokenProcessPool as err:  # from submit or from a job's result
        _stop(pool)
        raise WorkerDied(
            f"a leaderboard worker process died ({err}); the finished runs are stored: "
            "rerun with --resume"
        ) from None
    except BaseException:
        _stop(pool)
        raise


class WorkerDied(RuntimeError):
    """A local worker process ended while jobs were running (killed, or crashed)."""


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stops the pool: its queued jobs cancelled, SIGTERM to every worker, then SIGKILL.

    The workers are this process's children (``multiprocessing.active_children``); any still
    alive :data:`KILL_AFTER` seconds after SIGTERM is killed, then all are joined, so none
    outlives the call.
    """
    pool.shutdown(wait=False, cancel_futures=True)
    children = multiprocessing.active_children()
    for child in children:
        child.terminate()
    deadline = time.monotonic() + KILL_AFTER
    for child in children:
        child.join(max(0.0, deadline - time.monotonic()))
    for child in children:
        if child.is_alive():
            child.kill()
        child.join()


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
