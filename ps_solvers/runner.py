"""Run a solver on a Gymnasium ID with the source's protocol (:func:`optimize`).

An epoch is ``iterations_per_epoch`` updates of ``episodes`` episodes each (one per sampled
parameter vector), then two evaluations of ``eval_episodes`` episodes: of policies sampled from
the search distribution and of the mean policy. Each epoch gives every run an
:class:`EpochRecord`, each run a :class:`Result`. The protocol, the batching of seeds, the
seeding and the common random numbers of ``crn=True`` are described in docs/solvers.md
("The runner").
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import ps_envs
from ps_envs.lqr import LQROptimality
from ps_solvers.base import Solver
from ps_solvers.contracts import (
    check_policy,
    check_solver,
    diagnostics_of,
    gain_of,
    hyperparameters_of,
    init_state,
)
from ps_solvers.diagnostics import Diagnostics
from ps_solvers.evaluation import EpisodeReturns, evaluate, make_batch_env
from ps_solvers.io import write_json_atomic
from ps_solvers.protocol import (
    EPISODES_PER_ITERATION,
    ITERATIONS_PER_EPOCH,
    default_discount,
    default_policy,
    policy_for,
)
from ps_solvers.validation import shown

__all__ = ["EpochRecord", "Result", "optimize", "optimize_many"]


@dataclass(frozen=True)
class EpochRecord:
    """Evaluation after one epoch."""

    epoch: int
    """1-based epoch number."""
    episodes: int
    """Training episodes used so far (evaluation episodes not counted)."""
    train_return: float
    """Mean discounted return of the samples of the epoch's last iteration."""
    eval_return: float
    """Mean undiscounted return of policies sampled from the search distribution."""
    eval_discounted: float
    """Mean discounted return of the same episodes."""
    mean_return: float
    """Mean undiscounted return of the mean policy."""
    mean_discounted: float
    """Mean discounted return of the mean policy."""
    expected_return: float | None
    """Exact expected discounted return of the mean policy over the episodes' horizon and with
    the run's discount, if the task has an exact optimum (:attr:`ps_envs.TaskInfo.exact_optimum`),
    the policy is linear in the state and no bound of the env (``max_action``, ``max_pos``) acts
    on its episodes; else None (:attr:`Result.gap_note` says why)."""
    gap: float | None
    """Optimality gap ``(J* - J) / |J*|`` of the mean policy (None where ``expected_return`` or
    :attr:`Result.optimal_return` is)."""
    wall_time: float
    """Seconds since the start of the run."""
    diagnostics: Diagnostics
    """Search diagnostics of the epoch's last update."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Diagnostics a solver reports beyond the known ones (:mod:`ps_solvers.contracts`)."""

    def to_dict(self) -> dict[str, Any]:
        """The record as one flat mapping, the fields of ``diagnostics`` in its place.

        None values are kept, so the records of every solver have the same keys; ``extra`` is
        a key only where a solver reported extra diagnostics.
        """
        skip = ("diagnostics", "extra")
        flat = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}
        return flat | asdict(self.diagnostics) | ({"extra": self.extra} if self.extra else {})

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> EpochRecord:
        """The record of a :meth:`to_dict` mapping; diagnostics it lacks read as None.

        Keys that are not fields are ignored (a leaderboard row's task, label and seed).

        Raises:
            ValueError: a field without a default is missing.
        """
        values: dict[str, Any] = {}
        for f in fields(cls):
            if f.name == "diagnostics":
                values[f.name] = Diagnostics(
                    **{g.name: doc.get(g.name) for g in fields(Diagnostics)}
                )
            elif f.name in doc:
                values[f.name] = doc[f.name]
            elif f.default is MISSING and f.default_factory is MISSING:
                raise ValueError(f"a record lacks {f.name!r}: {dict(doc)}")
        return cls(**values)


@dataclass(frozen=True)
class Result:
    """Outcome of :func:`optimize` (pycma's ``CMAEvolutionStrategyResult``, named fields)."""

    solver: str
    env_id: str
    seed: int
    hyperparameters: dict[str, Any]
    history: tuple[EpochRecord, ...]
    mean: np.ndarray = field(repr=False)
    """Final mean parameter vector."""
    episodes: int
    """Training episodes used."""
    wall_time: float
    """Seconds (for a batched run: of the whole batch)."""
    stop: str
    """Why the run ended: ``"epochs"`` (budget used) or ``"target"`` (target return reached);
    in an exception's :data:`PARTIAL` results ``"error: ..."`` or ``"interrupted"``."""
    optimal_return: float | None
    """Exact optimal expected discounted return J* over the episodes' horizon, with the run's
    discount (None where no record can have a ``gap``; :attr:`gap_note` says why)."""
    crn: int = 0
    """Shared starts per iteration of common random numbers (``optimize(..., crn=m)``): 0 none,
    1 one episode seed for the whole population (``crn=True``), m each candidate on m."""
    gap_note: str | None = None
    """Why records have no ``gap`` (and which), e.g. ``"no gap: the task has no exact optimum"``
    or a bound of the env that acts on the mean policy's episodes; None: every record has one."""

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serializable dict of the fields (history entries: :meth:`EpochRecord.to_dict`).

        ``crn`` is ``false`` / ``true`` for no or one shared start, else the number of starts.
        """
        d = asdict(self)
        d["crn"] = self.crn if self.crn > 1 else bool(self.crn)  # as before multi-start CRN
        d["history"] = [rec.to_dict() for rec in self.history]
        d["mean"] = self.mean.tolist()
        return d

    def to_json(self, path: str) -> None:
        """Writes :meth:`to_dict` as JSON to ``path``, atomically (temporary file + rename)."""
        write_json_atomic(path, self.to_dict())


def optimize_many(
    solver: Solver,
    env_id: str,
    seeds: Sequence[int],
    *,
    epochs: int = 100,
    iterations_per_epoch: int = ITERATIONS_PER_EPOCH,
    episodes: int = EPISODES_PER_ITERATION,
    eval_episodes: int = EPISODES_PER_ITERATION,
    gamma: float | None = None,
    policy: Any = None,
    target: float | None = None,
    env_kwargs: dict[str, Any] | None = None,
    nonfinite: str = "raise",
    progress: bool = False,
    callback: Callable[[int, EpochRecord], None] | None = None,
    crn: bool | int = False,
) -> list[Result]:
    """Runs ``solver`` once per seed on ``env_id``, all seeds batched in one vector env.

    Args:
        solver: an ask/tell solver (:class:`ps_solvers.base.Solver`).
        env_id: a registered Gymnasium ID.
        seeds: one run per seed (solver randomness: ``np.random.default_rng(seed)``; the seeds
            of its episodes from a second generator derived from the seed alone, so a run's
            numbers do not depend on the other seeds of the batch).
        epochs: number of epochs.
        iterations_per_epoch: solver updates per epoch.
        episodes: samples (= episodes) per iteration.
        eval_episodes: episodes of each of the two evaluations after every epoch.
        gamma: discount to maximize (default :func:`ps_solvers.protocol.default_discount`).
        policy: the policy object, or the name of a policy class of
            :data:`ps_solvers.protocol.POLICIES` (``"fourier"``, ``"rbf"``, ``"mlp"``, built by
            :func:`ps_solvers.protocol.policy_for`); default the source's,
            :func:`ps_solvers.protocol.default_policy`.
        target: stop a run once its ``eval_return`` reaches this value.
        env_kwargs: keyword arguments for the env (e.g. ``dim`` for ``ps_envs/LQR-v0``).
        nonfinite: for a non-finite training return (a diverged episode, see
            :func:`ps_solvers.evaluation.evaluate`), ``"raise"`` (the solver's ``ValueError``) or
            ``"worst"`` (the run's lowest finite return). Evaluation means keep ``-inf``.
        progress: show a tqdm bar over epochs.
        callback: called as ``callback(run_index, record)`` after every epoch of every run.
        crn: train under common random numbers (docs/solvers.md): ``True`` or ``1``, each
            run's population of an iteration gets one episode seed, so its episodes share their
            start state and noise; an int ``m >= 2``, each iteration draws ``m`` episode seeds
            and the population is ``episodes // m`` candidates (``m`` must divide
            ``episodes``), each rolled out on all ``m``, its training return the mean of its
            ``m`` discounted returns. ``False`` or ``0``: independent episodes. Evaluations
            are unaffected.

    Returns:
        One :class:`Result` per seed, in order.

    An exception raised during the epochs (a solver's error, Ctrl-C) carries the runs' finished
    epochs in its ``partial`` attribute (:data:`PARTIAL`: a list of :class:`Result`, one per
    run with a finished epoch), so a long run's work is not lost.

    Raises:
        TypeError: a solver or policy lacking a required part of its contract
            (:mod:`ps_solvers.contracts`, docs/extending.md).
        ValueError: for non-positive budgets, an empty ``seeds``, an unknown ``nonfinite``, a
            ``crn`` that is not a bool or an int >= 0 dividing ``episodes``, or an unknown
            policy name.
    """
    check_solver(solver)
    if policy is not None and not isinstance(policy, str):
        check_policy(policy)
    _check_arguments(epochs, iterations_per_epoch, episodes, eval_episodes, seeds, nonfinite)
    starts = crn_starts(crn, episodes)
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:  # the probe env, the batch envs and the bar
        task = _Task.make(env_id, dict(env_kwargs or {}), gamma, policy, stack)
        envs = _BatchEnvs.make(task, len(seeds), episodes, eval_episodes, stack)
        exact = _Exact.make(task, envs.train)
        desc = f"{solver.name} on {env_id}"
        bar = stack.enter_context(tqdm(total=epochs, desc=desc, unit="epoch", disable=not progress))
        budget = epochs * iterations_per_epoch * episodes
        population = episodes // max(starts, 1)
        runs = _Runs.start(
            solver, seeds, task.policy.n_params, population, budget, iterations_per_epoch
        )
        try:
            for epoch in range(1, epochs + 1):
                for _ in range(iterations_per_epoch):
                    train = _train(solver, runs, task, envs.train, episodes, nonfinite, starts)
                evals = _evaluate(solver, runs, task, envs, eval_episodes)
                used = episodes * iterations_per_epoch * epoch
                for i in list(runs.running):
                    state = runs.states[i]
                    ev = [e[i] for e in evals]
                    record, why = _record(
                        solver, state, task, exact, epoch, used, train[i], ev, start
                    )
                    runs.add(i, record, why, target, callback)
                bar.update(1)
                if not runs.running:
                    break
        except (Exception, KeyboardInterrupt) as err:  # the finished epochs go with the error
            wall = time.perf_counter() - start

            def so_far() -> list[Result]:
                return _results(solver, task, exact, seeds, runs, wall, starts)

            _attach_partial(err, runs, so_far)
            raise
    return _results(solver, task, exact, seeds, runs, time.perf_counter() - start, starts)


PARTIAL = "partial"
"""The attribute of an exception raised inside :func:`optimize_many`'s epochs that holds the
runs' finished epochs (a list of :class:`Result`, ``stop`` ``"error: ..."`` or
``"interrupted"``; runs without a finished epoch are left out)."""


def _attach_partial(
    err: BaseException, runs: _Runs, results_of: Callable[[], list[Result]]
) -> None:
    """Sets ``err.partial`` (:data:`PARTIAL`): the runs with a finished epoch, from ``results_of``.

    The runs still going when ``err`` was raised get it as their ``stop``.
    """
    why = "interrupted" if isinstance(err, KeyboardInterrupt) else f"error: {err}"
    for i in runs.running:  # the runs still going when it failed
        runs.stops[i] = why
    done = [i for i, h in enumerate(runs.histories) if h]
    try:
        results = results_of()
    except Exception:  # e.g. a solver whose mean fails on the state it failed in
        return
    setattr(err, PARTIAL, [results[i] for i in done])


def optimize(solver: Solver, env_id: str, *, seed: int = 0, **kwargs: Any) -> Result:
    """Runs ``solver`` on ``env_id`` with the protocol defaults; see :func:`optimize_many`.

    Example:
        >>> import ps_envs
        >>> from ps_solvers import make_solver, optimize
        >>> result = optimize(make_solver("REPS", epsilon=0.5), "ps_envs/LQR3-v0", epochs=5)
        >>> result.history[-1].gap < result.history[0].gap
        True
    """
    return optimize_many(solver, env_id, [seed], **kwargs)[0]


def _check_arguments(
    epochs: int,
    iterations_per_epoch: int,
    episodes: int,
    eval_episodes: int,
    seeds: Sequence[int],
    nonfinite: str,
) -> None:
    """Raises ``ValueError`` for a non-positive budget, no seeds or an unknown ``nonfinite``."""
    for name, value in [
        ("epochs", epochs),
        ("iterations_per_epoch", iterations_per_epoch),
        ("episodes", episodes),
        ("eval_episodes", eval_episodes),
    ]:
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {shown(value)}")
    if len(seeds) == 0:
        raise ValueError("seeds must not be empty")
    if nonfinite not in ("raise", "worst"):
        raise ValueError(f"nonfinite must be 'raise' or 'worst', got {nonfinite!r}")


def _one_mean_episode(env_id: str, env_kwargs: dict[str, Any]) -> bool:
    """Whether one episode per seed evaluates the mean policy exactly.

    True for the IDs that :data:`ps_envs.TASKS` declares deterministic (fixed start, no noise)
    made without extra kwargs (one such as ``random_start`` could make their episodes differ).
    """
    info = ps_envs.TASKS.get(env_id)
    return info is not None and info.deterministic and not env_kwargs


@dataclass(frozen=True)
class _Task:
    """What the epochs need to know about the task."""

    env_id: str
    env_kwargs: dict[str, Any]
    policy: Any
    gamma: float
    one_mean_episode: bool
    """One mean-policy episode per seed instead of ``eval_episodes`` (:func:`_one_mean_episode`)."""

    @classmethod
    def make(
        cls,
        env_id: str,
        env_kwargs: dict[str, Any],
        gamma: float | None,
        policy: Any,
        stack: contextlib.ExitStack,
    ) -> _Task:
        """Reads the policy spaces from a probe env closed by ``stack``."""
        probe = stack.enter_context(contextlib.closing(gym.make(env_id, **env_kwargs)))
        if policy is None:
            policy = default_policy(env_id, probe)
        elif isinstance(policy, str):
            policy = policy_for(env_id, policy, probe)
        return cls(
            env_id=env_id,
            env_kwargs=env_kwargs,
            policy=policy,
            gamma=default_discount(env_id) if gamma is None else float(gamma),
            one_mean_episode=_one_mean_episode(env_id, env_kwargs),
        )


@dataclass(frozen=True)
class _Exact:
    """The exact reference of a batch's mean policies: the LQR of its episodes, or why none.

    The LQR is the batch env's own (its system, start distribution and bounds), with the
    episodes' horizon (the batch env's ``max_episode_steps``) and the run's discount.
    """

    lqr: LQROptimality | None
    """The batch env's unwrapped LQR env (None: no exact returns, see ``why``)."""
    horizon: int | None
    """The episodes' time limit (None where ``lqr`` is)."""
    gamma: float
    j_star: float | None
    """J* (None: see ``why``)."""
    why: str | None
    """Why there is no J* (None: there is)."""

    @classmethod
    def make(cls, task: _Task, venv: gym.vector.VectorEnv) -> _Exact:
        """The reference for the episodes of ``venv`` (a batch env of ``task``)."""
        info = ps_envs.task_info(task.env_id)
        unwrapped = venv.unwrapped
        horizon = getattr(unwrapped, "max_episode_steps", None)
        lqr = unwrapped if isinstance(unwrapped, LQROptimality) else None
        if info is None or not info.exact_optimum:
            why = "the task has no exact optimum"
        elif lqr is None:
            why = f"the batch env {type(unwrapped).__name__} carries no exact optimum"
        elif (no_gain := gain_of(task.policy, np.zeros(task.policy.n_params))[1]) is not None:
            why = no_gain  # expected_return takes a gain
        elif horizon is None:
            why = "the episodes have no time limit (max_episode_steps=None)"
        elif not 0.0 < task.gamma <= 1.0:
            why = f"the exact returns need a discount in (0, 1], got {shown(task.gamma)}"
        else:
            unknown = lqr.unknown_optimum(horizon, task.gamma)
            if unknown is not None:
                return cls(lqr, horizon, task.gamma, None, f"J* is unknown: {unknown}")
            j_star = float(lqr.optimal_return(horizon, task.gamma))
            return cls(lqr, horizon, task.gamma, j_star, None)
        return cls(None, None, task.gamma, None, why)

    def of(self, gain: np.ndarray | None) -> tuple[float | None, float | None, str | None]:
        """``(expected_return, gap, why)`` of the mean policy ``u = -gain x`` (None: none)."""
        if self.lqr is None:
            return None, None, self.why
        if gain is None:
            return None, None, "the policy is not linear in the state at the mean"
        shape = self.lqr.B.T.shape
        if gain.shape != shape:
            return None, None, f"the policy's gain has shape {gain.shape}; the LQR needs {shape}"
        bound = self.lqr.acting_bound(gain, self.horizon)
        if bound is not None:
            why = f"the mean policy's return is not exact: {bound}"
            return None, None, why if self.why is None else f"{why}; {self.why}"
        expected = float(self.lqr.expected_return(gain, self.horizon, self.gamma))
        if self.j_star is None:
            return expected, None, self.why
        return expected, (self.j_star - expected) / abs(self.j_star), None


@dataclass(frozen=True)
class _BatchEnvs:
    """The vector envs of a batch of runs (each one sub-env per episode)."""

    train: gym.vector.VectorEnv
    """``n_runs * episodes`` sub-envs."""
    evaluation: gym.vector.VectorEnv
    """``n_runs * eval_episodes`` sub-envs, plus ``n_runs`` for one mean-policy episode per run
    if ``task.one_mean_episode`` (``train`` itself when the sizes agree)."""

    @classmethod
    def make(
        cls,
        task: _Task,
        n_runs: int,
        episodes: int,
        eval_episodes: int,
        stack: contextlib.ExitStack,
    ) -> _BatchEnvs:
        """Makes the envs; ``stack`` closes each once."""

        def make(num_envs: int) -> gym.vector.VectorEnv:
            env = make_batch_env(task.env_id, num_envs, **task.env_kwargs)
            return stack.enter_context(contextlib.closing(env))

        train = make(n_runs * episodes)
        n_eval = n_runs * eval_episodes + (n_runs if task.one_mean_episode else 0)
        return cls(train, train if n_eval == train.num_envs else make(n_eval))


def _episode_seeds(seed: int) -> np.random.Generator:
    """The generator of the episode seeds of the run of ``seed`` (docs/solvers.md, "The runner").

    ``np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])``: derived from the run's
    seed alone, and independent of its solver generator ``np.random.default_rng(seed)``.
    """
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])


_SEED_BOUND = 2**63 - 1
"""Episode seeds are drawn uniformly from ``[0, _SEED_BOUND)``."""


@dataclass
class _Runs:
    """The runs of one batch as the epoch loop advances them (mutable bookkeeping)."""

    rngs: list[np.random.Generator]
    """Solver randomness, ``np.random.default_rng(seed)`` per run."""
    seed_rngs: list[np.random.Generator]
    """Each run's episode seeds, :func:`_episode_seeds` of its seed."""
    states: list[Any]
    last: list[np.ndarray]
    """Each run's last asked samples (a stopped run keeps filling its batch slots with them)."""
    histories: list[list[EpochRecord]]
    no_gap: list[dict[int, str]]
    """Per run, why its records of some epochs have no gap: epoch -> reason."""
    stops: list[str]
    running: list[int]
    """Indices of the runs that have not reached ``target``."""

    @classmethod
    def start(
        cls,
        solver: Solver,
        seeds: Sequence[int],
        dim: int,
        episodes: int,
        budget: int,
        iterations_per_epoch: int,
    ) -> _Runs:
        """Initial solver states, one run per seed (``init`` told the budgets it names)."""
        n = len(seeds)
        return cls(
            rngs=[np.random.default_rng(s) for s in seeds],
            seed_rngs=[_episode_seeds(s) for s in seeds],
            states=[init_state(solver, dim, episodes, budget, iterations_per_epoch) for _ in seeds],
            last=[np.zeros((episodes, dim)) for _ in seeds],
            histories=[[] for _ in seeds],
            no_gap=[{} for _ in seeds],
            stops=["epochs"] * n,
            running=list(range(n)),
        )

    def draw(self, n: int) -> list[np.ndarray]:
        """The next ``n`` episode seeds of every run (stopped runs too, for their slots)."""
        return [rng.integers(_SEED_BOUND, size=n) for rng in self.seed_rngs]

    def rollout(
        self,
        task: _Task,
        venv: gym.vector.VectorEnv,
        thetas: list[np.ndarray],
        seeds: list[np.ndarray],
    ) -> EpisodeReturns:
        """One episode per row of the concatenated ``thetas``, each with its seed in ``seeds``."""
        return evaluate(
            venv,
            task.policy,
            np.concatenate(thetas),
            gamma=task.gamma,
            seed=np.concatenate(seeds).tolist(),
        )

    def add(
        self,
        i: int,
        record: EpochRecord,
        no_gap: str | None,
        target: float | None,
        callback: Callable[[int, EpochRecord], None] | None,
    ) -> None:
        """Appends run ``i``'s epoch record and why it has no gap (if so); checks ``target``.

        A run whose ``eval_return`` reaches ``target`` stops.
        """
        self.histories[i].append(record)
        if no_gap is not None:
            self.no_gap[i][record.epoch] = no_gap
        if callback is not None:
            callback(i, record)
        if target is not None and record.eval_return >= target:
            self.stops[i] = "target"
            self.running.remove(i)


def _train(
    solver: Solver,
    runs: _Runs,
    task: _Task,
    venv: gym.vector.VectorEnv,
    episodes: int,
    nonfinite: str,
    crn: int,
) -> list[np.ndarray]:
    """One iteration of every running run: ask, roll out together, tell; the returns per run.

    Each run draws ``episodes`` episode seeds. With ``crn = m >= 1`` it asks ``episodes // m``
    candidates and rolls each out on the first ``m`` seeds (candidate by candidate: rows
    ``c m .. c m + m - 1`` are candidate ``c`` on seeds ``0 .. m - 1``); a candidate's return
    is the mean of its ``m`` (after ``nonfinite``). ``m = 1`` is the whole population on the
    first seed.
    """
    m = max(crn, 1)
    for i in runs.running:
        runs.last[i] = solver.ask(runs.states[i], runs.rngs[i], episodes // m)
    seeds = runs.draw(episodes)
    thetas = runs.last
    if crn:
        seeds = [np.tile(s[:crn], episodes // crn) for s in seeds]
    if crn > 1:
        thetas = [np.repeat(x, crn, axis=0) for x in runs.last]
    train = np.split(runs.rollout(task, venv, thetas, seeds).discounted, len(runs.last))
    if nonfinite == "worst":
        train = [_worst_for_nonfinite(r) for r in train]
    if crn > 1:
        train = [r.reshape(-1, crn).mean(axis=1) for r in train]
    for i in runs.running:
        runs.states[i] = solver.tell(runs.states[i], runs.last[i], train[i])
    return train


def crn_starts(crn: bool | int, episodes: int) -> int:
    """The shared starts per iteration of ``crn`` (0: none): ``True`` is 1, ``False`` 0.

    Raises:
        ValueError: ``crn`` not a bool or an int >= 0, or an ``m >= 2`` that does not divide
            ``episodes`` (the population is ``episodes // m`` candidates of ``m`` episodes).
    """
    if isinstance(crn, (bool, np.bool_)):
        return int(crn)
    if not isinstance(crn, (int, np.integer)) or crn < 0:
        raise ValueError(
            f"crn must be True, False or a number of shared starts >= 1, got {shown(crn)}"
        )
    if crn > 1 and episodes % crn:
        raise ValueError(
            f"crn={int(crn)} needs episodes divisible by {int(crn)} (got {episodes}): each of "
            f"episodes // crn candidates is rolled out on the {int(crn)} shared starts; "
            f"divisors of {episodes}: {[d for d in range(1, episodes + 1) if episodes % d == 0]}"
        )
    return int(crn)


def _worst_for_nonfinite(returns: np.ndarray) -> np.ndarray:
    """Replaces non-finite returns by the lowest finite one (raises if none is finite)."""
    finite = np.isfinite(returns)
    if finite.all():
        return returns
    if not finite.any():
        raise ValueError("every return of the batch is non-finite (all episodes diverged)")
    return np.where(finite, returns, returns[finite].min())


def _evaluate(
    solver: Solver, runs: _Runs, task: _Task, envs: _BatchEnvs, eval_episodes: int
) -> list[list[np.ndarray]]:
    """Returns of sampled and of mean policies per run, ``eval_episodes`` of each.

    Returns:
        ``[sampled undiscounted, sampled discounted, mean undiscounted, mean discounted]``, each
        a list of one ``(eval_episodes,)`` array per run.
    """
    n_runs = len(runs.states)
    states, rngs = runs.states, runs.rngs
    sampled = [solver.sample(states[i], rngs[i], eval_episodes) for i in range(n_runs)]
    means = [solver.mean(states[i])[None] for i in range(n_runs)]
    sampled_seeds, mean_seeds = runs.draw(eval_episodes), runs.draw(eval_episodes)
    if task.one_mean_episode:  # every mean-policy episode is the same: one per run, copied
        first = [s[:1] for s in mean_seeds]  # in the sampled policies' batch
        both = runs.rollout(task, envs.evaluation, [*sampled, *means], [*sampled_seeds, *first])
        n = n_runs * eval_episodes
        ev_s = [both.undiscounted[:n], both.discounted[:n]]
        ev_m = [np.repeat(x[n:], eval_episodes) for x in (both.undiscounted, both.discounted)]
    else:
        ev = runs.rollout(task, envs.evaluation, sampled, sampled_seeds)
        repeated = [np.repeat(m, eval_episodes, 0) for m in means]
        full = runs.rollout(task, envs.evaluation, repeated, mean_seeds)
        ev_s = [ev.undiscounted, ev.discounted]
        ev_m = [full.undiscounted, full.discounted]
    return [np.split(x, n_runs) for x in (*ev_s, *ev_m)]


def _record(
    solver: Solver,
    state: Any,
    task: _Task,
    exact: _Exact,
    epoch: int,
    episodes: int,
    train: np.ndarray,
    evals: list[np.ndarray],
    start: float,
) -> tuple[EpochRecord, str | None]:
    """One run's record of an epoch, and why it has no gap (None: it has one).

    From the run's returns, its solver state and the exact reference.
    """
    mean = solver.mean(state)
    gain = None
    if exact.lqr is not None:
        k, _ = gain_of(task.policy, mean)  # u = K x = -(-K) x
        gain = None if k is None else -k
    expected, gap, why = exact.of(gain)
    eval_return, eval_discounted, mean_return, mean_discounted = (float(np.mean(x)) for x in evals)
    diagnostics, extra = diagnostics_of(solver, state)
    return EpochRecord(
        epoch=epoch,
        episodes=episodes,
        train_return=float(np.mean(train)),
        eval_return=eval_return,
        eval_discounted=eval_discounted,
        mean_return=mean_return,
        mean_discounted=mean_discounted,
        expected_return=expected,
        gap=gap,
        wall_time=time.perf_counter() - start,
        diagnostics=diagnostics,
        extra=extra,
    ), why


def _results(
    solver: Solver,
    task: _Task,
    exact: _Exact,
    seeds: Sequence[int],
    runs: _Runs,
    wall: float,
    crn: int,
) -> list[Result]:
    """One :class:`Result` per run."""
    hyper = hyperparameters_of(solver)
    return [
        Result(
            solver=solver.name,
            env_id=task.env_id,
            seed=int(seed),
            hyperparameters=hyper,
            history=tuple(history),
            mean=np.asarray(solver.mean(state)),
            episodes=history[-1].episodes if history else 0,
            wall_time=wall,
            stop=stop,
            optimal_return=exact.j_star,
            crn=crn,
            gap_note=_gap_note(no_gap, len(history)),
        )
        for seed, state, history, stop, no_gap in zip(
            seeds, runs.states, runs.histories, runs.stops, runs.no_gap, strict=True
        )
    ]


def _gap_note(no_gap: dict[int, str], n_epochs: int) -> str | None:
    """:attr:`Result.gap_note` from the reasons of the epochs without a gap (None: there are none).

    ``"no gap: <reason>"`` when every epoch has the same reason, else the epochs without a gap
    (``1-3, 7``) and the reason of the first of them.
    """
    if not no_gap:
        return None
    epochs = sorted(no_gap)
    first = no_gap[epochs[0]]
    if len(epochs) == n_epochs and len(set(no_gap.values())) == 1:
        return f"no gap: {first}"
    return f"no gap in epochs {_ranges(epochs)} (epoch {epochs[0]}: {first})"


def _ranges(numbers: list[int]) -> str:
    """Sorted distinct integers as ranges: ``[1, 2, 3, 7]`` -> ``"1-3, 7"``."""
    parts, lo = [], numbers[0]
    for prev, nxt in zip(numbers, [*numbers[1:], None], strict=True):
        if nxt != prev + 1:
            parts.append(str(lo) if lo == prev else f"{lo}-{prev}")
            lo = nxt if nxt is not None else lo
    return ", ".join(parts)
