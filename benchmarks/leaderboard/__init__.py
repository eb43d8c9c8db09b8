"""Leaderboard: the source's policy-search comparison, reproducible, resumable and parallel.

Every (task, solver) of a preset is run for several seeds with the protocol of
:mod:`ps_solvers.runner` (an epoch = 2 iterations of 100 episodes, then the evaluation); the
hyperparameters come from ``benchmarks/hyperparameters.json``. Output in ``--out DIR``:
``results.jsonl`` (one row per task, label, seed and epoch), ``run.json``, ``leaderboard.md``
(rankings, claims, captioned figures), one learning-curve PNG per task, ``overview.png`` and,
when the rows carry the search diagnostics, one ``<task>-diagnostics.png`` per task. From the
repository root::

    python -m benchmarks.leaderboard --preset quick --out results/quick   # < 3 min, 2 cores
    python -m benchmarks.leaderboard --preset full --out results/full --resume
    python -m benchmarks.leaderboard --preset tuned --out results/tuned --compare results/full
    python -m benchmarks.leaderboard --preset crn --out results/crn --compare results/tuned
    python -m benchmarks.leaderboard --help

An *entry* is (task, label): a solver with its hyperparameters; the label is the solver plus
ablation overrides, e.g. ``ADMD-1[init_cov=0.5]``. A *run* is one seed of an entry: what
``--resume`` and the progress bar count. A *job* batches ``seeds_per_job`` seeds of one entry into
one vector env (:func:`ps_solvers.runner.optimize_many`); each run is seeded on its own, so the
numbers are the same with any ``--seeds-per-job`` and ``--jobs`` (neither is part of a run's
identity), on resume and on Dask workers of the same CPU type (numpy's SIMD kernels, e.g. its
cosine, may round differently on another CPU). On a Dask cluster::

    dask scheduler                                        # prints tcp://HOST:8786
    OMP_NUM_THREADS=1 dask worker tcp://HOST:8786 --nworkers 8 --nthreads 1   # on each machine
    python -m benchmarks.leaderboard --preset full --out results/full --scheduler tcp://HOST:8786

Workers need this repository's packages installed (``pip install -e .``), not ``benchmarks/``
(the jobs and the job function are sent by value).

Rerunning with ``--resume`` on a finished directory runs nothing and rewrites the report and plots
from the stored rows; with an added ``--solver`` it runs only the new label's runs
(``run.json``: ``additions``). A job that raises is recorded in ``failed.jsonl`` while the
others go on; the report lists it ("Failed runs"), the exit status is 1 and ``--resume``
retries it. SIGTERM or Ctrl-C stops the local workers (or cancels the Dask futures),
keeps every finished job's rows, prints the command that resumes, and exits 143 / 130.

Diverged episodes (e.g. PGPE's mean drifting to an unstable LQR gain until the state overflows)
do not abort a run: their training return is replaced by the worst finite return of the batch
(``optimize_many(..., nonfinite="worst")``), and evaluation means keep ``-inf``.

Five wings, each importing only the wings below it (``lint-imports`` checks this in CI, see
``[tool.importlinter]`` in ``pyproject.toml`` and ``docs/leaderboard.md``), and inside each
wing its modules in layers:

* :mod:`.run`: the entry point :mod:`.run.cli` (``__main__``), :mod:`.run.execute` (in
  process, a local process pool, Dask), :mod:`.run.plugins` (``--solver`` plug-ins),
  :mod:`.run.signals`, :mod:`.run.threads`;
* :mod:`.report`: :mod:`.report.page` (``leaderboard.md``), its across-tasks, claims and CRN
  sections, :mod:`.report.plots`, :mod:`.report.text`;
* :mod:`.presets`: strategy objects and their one registry;
* :mod:`.analysis`: pure functions of rows: :mod:`.analysis.scoring` (the one ranking rule),
  :mod:`.analysis.stats`, :mod:`.analysis.aggregate`, :mod:`.analysis.across`,
  :mod:`.analysis.claims`, :mod:`.analysis.readings`;
* :mod:`.data`: :mod:`.data.model` (``Label``, ``Entry``, ``Run``, ``Job``, ``Experiment``,
  ``Row``), :mod:`.data.config` (the options), :mod:`.data.provenance`, :mod:`.data.table`
  (the hyperparameter table), :mod:`.data.store` (``results.jsonl``, ``run.json``).

In docstrings ``.store`` and the like name a module of this package by its own name. This
package's ``__init__`` imports nothing, so that a spawned worker can set its thread variables
(:mod:`.run.threads`) before numpy loads.
"""
