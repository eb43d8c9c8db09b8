"""The convenience entry point: run a solver on a Gymnasium ID with the source's protocol.

Protocol defaults (the accelerated policy search study): an epoch is 2 iterations of 100 episodes
(one episode per sampled parameter vector); after each epoch, 100 episodes with parameters sampled
from the current search distribution (their mean undiscounted return is the plotted metric) and
100 episodes with the mean parameters. Solvers maximize the discounted return with the task's
discount from :data:`ps_envs.TASKS`.

:func:`optimize_many` runs several seeds of one solver in lockstep and evaluates all their
populations in ONE vector env (``len(seeds) * episodes`` sub-envs): each seed's solver is asked,
the concatenated populations are rolled out together, and each solver is told its own returns.
Solver randomness comes from ``np.random.default_rng(seed)`` per run; the episodes' start states
and noise come from the batch env, seeded from all the seeds together, so a seed's numbers depend
on which seeds share its batch (but are identical every time for the same call).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from ps_solvers.evaluation import evaluate, make_batch_env
from ps_solvers.policies import IdentityFeatures
from ps_solvers.protocol import default_discount, default_policy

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
    """LQR only: exact expected discounted return of the mean policy."""
    gap: float | None
    """LQR only: optimality gap ``(J* - J) / |J*|`` of the mean policy."""
    wall_time: float
    """Seconds since the start of the run."""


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
    """Why the run ended: ``"epochs"`` (budget used) or ``"target"`` (target return reached)."""
    optimal_return: float | None
    """LQR only: exact optimal expected discounted return J*."""

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serializable dict (the mean as a list)."""
        d = asdict(self)
        d["mean"] = self.mean.tolist()
        return d

    def to_json(self, path: str) -> None:
        """Writes :meth:`to_dict` as JSON to ``path``."""
        with open(path, "w") as f:
            json.dump(self.to_dict(), f, indent=1)


def _lqr_reference(env: gym.Env, policy: Any) -> Any:
    """The unwrapped env if it offers exact LQR returns for a linear state-feedback policy."""
    env = env.unwrapped
    if isinstance(policy.features, IdentityFeatures) and hasattr(env, "expected_return"):
        return env
    return None


def _sample(solver: Any, state: Any, rng: np.random.Generator, n: int) -> np.ndarray:
    """Samples for evaluation: ``solver.sample`` where asking prepares a tell (CMA-ES)."""
    if hasattr(solver, "sample"):
        return solver.sample(state, rng, n)
    return solver.ask(state, rng, n)


def optimize_many(
    solver: Any,
    env_id: str,
    seeds: Sequence[int],
    *,
    epochs: int = 100,
    iterations_per_epoch: int = 2,
    episodes: int = 100,
    eval_episodes: int = 100,
    gamma: float | None = None,
    policy: Any = None,
    target: float | None = None,
    env_kwargs: dict[str, Any] | None = None,
    nonfinite: str = "raise",
    progress: bool = False,
    callback: Callable[[int, EpochRecord], None] | None = None,
) -> list[Result]:
    """Runs ``solver`` once per seed on ``env_id``, all seeds batched in one vector env.

    Args:
        solver: an ask/tell solver (:mod:`ps_solvers.base`).
        env_id: a registered Gymnasium ID.
        seeds: one run per seed (solver randomness: ``np.random.default_rng(seed)``).
        epochs: number of epochs.
        iterations_per_epoch: solver updates per epoch.
        episodes: samples (= episodes) per iteration.
        eval_episodes: episodes of each of the two evaluations after every epoch.
        gamma: discount the solver maximizes (default: the task's, see :data:`ps_envs.TASKS`).
        policy: the policy (default :func:`ps_solvers.protocol.default_policy`).
        target: stop a run once its ``eval_return`` reaches this value.
        env_kwargs: keyword arguments for the env (e.g. ``dim`` for ``ps_envs/LQR-v0``).
        nonfinite: what to do with a non-finite training return (a diverged episode, see
            :func:`ps_solvers.evaluation.evaluate`): ``"raise"`` lets the solver raise its
            ``ValueError`` naming the samples; ``"worst"`` replaces it by the lowest finite return
            of that run's batch (so the sample ranks last). Evaluation means keep ``-inf``.
        progress: show a tqdm bar over epochs.
        callback: called as ``callback(run_index, record)`` after every epoch of every run.

    Returns:
        One :class:`Result` per seed, in order.

    Raises:
        ValueError: for non-positive budgets or an empty ``seeds``.
    """
    for name, value in [
        ("epochs", epochs),
        ("iterations_per_epoch", iterations_per_epoch),
        ("episodes", episodes),
        ("eval_episodes", eval_episodes),
    ]:
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if len(seeds) == 0:
        raise ValueError("seeds must not be empty")
    if nonfinite not in ("raise", "worst"):
        raise ValueError(f"nonfinite must be 'raise' or 'worst', got {nonfinite!r}")
    env_kwargs = dict(env_kwargs or {})
    gamma = default_discount(env_id) if gamma is None else float(gamma)
    probe = gym.make(env_id, **env_kwargs)  # spaces for the policy, exact LQR returns
    policy = default_policy(env_id, probe) if policy is None else policy
    lqr = _lqr_reference(probe, policy)
    j_star = float(lqr.optimal_return()) if lqr is not None else None
    n_runs = len(seeds)
    rngs = [np.random.default_rng(s) for s in seeds]
    env_rng = np.random.default_rng(np.random.SeedSequence([int(s) for s in seeds]))
    states = [solver.init(policy.n_params) for _ in seeds]
    histories: list[list[EpochRecord]] = [[] for _ in seeds]
    running = list(range(n_runs))
    stops = ["epochs"] * n_runs
    train_env = make_batch_env(env_id, n_runs * episodes, **env_kwargs)
    eval_env = (
        train_env
        if eval_episodes == episodes
        else make_batch_env(env_id, n_runs * eval_episodes, **env_kwargs)
    )
    start = time.perf_counter()
    bar = tqdm(total=epochs, desc=f"{solver.name} on {env_id}", unit="epoch", disable=not progress)

    def rollout(venv: Any, thetas: list[np.ndarray]) -> Any:
        # Runs that stopped early still fill their slots (with their last thetas) to keep
        # the batch size fixed; their returns are ignored.
        seed = int(env_rng.integers(2**31 - 1))
        return evaluate(venv, policy, np.concatenate(thetas), gamma=gamma, seed=seed)

    last = [np.zeros((episodes, policy.n_params)) for _ in seeds]
    for epoch in range(1, epochs + 1):
        for _ in range(iterations_per_epoch):
            for i in running:
                last[i] = solver.ask(states[i], rngs[i], episodes)
            train = np.split(rollout(train_env, last).discounted, n_runs)
            if nonfinite == "worst":
                train = [_worst_for_nonfinite(r) for r in train]
            for i in running:
                states[i] = solver.tell(states[i], last[i], train[i])
        sampled = [_sample(solver, states[i], rngs[i], eval_episodes) for i in range(n_runs)]
        means = [np.tile(solver.mean(states[i]), (eval_episodes, 1)) for i in range(n_runs)]
        ev_s, ev_m = rollout(eval_env, sampled), rollout(eval_env, means)
        evals = [
            np.split(x, n_runs)
            for x in (ev_s.undiscounted, ev_s.discounted, ev_m.undiscounted, ev_m.discounted)
        ]
        for i in list(running):
            rec = _record(
                epoch,
                episodes * iterations_per_epoch * epoch,
                train[i],
                [e[i] for e in evals],
                lqr,
                j_star,
                solver.mean(states[i]),
                policy,
                start,
            )
            histories[i].append(rec)
            if callback is not None:
                callback(i, rec)
            if target is not None and rec.eval_return >= target:
                stops[i] = "target"
                running.remove(i)
        bar.update(1)
        if not running:
            break
    bar.close()
    train_env.close()
    eval_env.close()
    wall = time.perf_counter() - start
    hyper = asdict(solver.params)
    return [
        Result(
            solver.name,
            env_id,
            int(seeds[i]),
            hyper,
            tuple(histories[i]),
            np.asarray(solver.mean(states[i])),
            histories[i][-1].episodes,
            wall,
            stops[i],
            j_star,
        )
        for i in range(n_runs)
    ]


def _worst_for_nonfinite(returns: np.ndarray) -> np.ndarray:
    """Replaces non-finite returns by the lowest finite one (raises if none is finite)."""
    finite = np.isfinite(returns)
    if finite.all():
        return returns
    if not finite.any():
        raise ValueError("every return of the batch is non-finite (all episodes diverged)")
    return np.where(finite, returns, returns[finite].min())


def _record(epoch, episodes, train, evals, lqr, j_star, mean, policy, start) -> EpochRecord:
    expected = gap = None
    if lqr is not None:
        gain = -policy.weights(mean[None])[0]  # u = W x = -K x
        expected = float(lqr.expected_return(gain))
        gap = (j_star - expected) / abs(j_star)
    return EpochRecord(
        epoch,
        episodes,
        float(np.mean(train)),
        *(float(np.mean(x)) for x in evals),
        expected,
        gap,
        time.perf_counter() - start,
    )


def optimize(solver: Any, env_id: str, *, seed: int = 0, **kwargs: Any) -> Result:
    """Runs ``solver`` on ``env_id`` with the protocol defaults; see :func:`optimize_many`.

    Example:
        >>> import ps_envs
        >>> from ps_solvers import make_solver, optimize
        >>> result = optimize(make_solver("REPS", epsilon=0.5), "ps_envs/LQR3-v0", epochs=5)
        >>> result.history[-1].gap < result.history[0].gap
        True
    """
    return optimize_many(solver, env_id, [seed], **kwargs)[0]
