"""Classic control tasks for policy search, registered as Gymnasium environments.

Importing ``ps_envs`` registers the IDs in :data:`TASKS` (plus the configurable ``ps_envs/LQR-v0``);
each has a native batched version for ``gymnasium.make_vec``::

    import gymnasium as gym
    import ps_envs

    env = gym.make("ps_envs/Pendulum-v0")
    envs = gym.make_vec("ps_envs/Pendulum-v0", num_envs=1000)
"""

# Imports under private names: dir(ps_envs) shows only the public names of __all__ (and the
# submodules).
from dataclasses import dataclass as _dataclass
from typing import Any as _Any

from gymnasium.envs.registration import register as _register_id
from gymnasium.envs.registration import registry as _registry

__version__ = "0.2.0"
"""The distribution's version (its one source: pyproject.toml reads it from here)."""


@_dataclass(frozen=True)
class ScoreScale:
    """Fixed returns that map a task's returns to normalized scores, the same in every run.

    ``score = (J - zero) / (one - zero)``, with ``J`` the discounted return (the task's protocol
    discount, :attr:`TaskInfo.discount`) of a run's final mean policy: on the LQR tasks the exact
    expected discounted return (``expected_return``), elsewhere ``mean_discounted`` (the mean
    over the evaluation episodes).
    """

    zero: float
    """The discounted return of the W = 0 policy: the mean policy of every solver's initial
    search distribution (``benchmarks/score_scales.py``)."""
    one: float | None
    """The reference discounted return: LQR, the exact optimum J*; the other tasks, an external
    reference computed from the task alone, without any solver of the board
    (``benchmarks/references.py``) (None: not set)."""
    source: str
    """Where the two numbers come from."""


@_dataclass(frozen=True)
class TaskInfo:
    """One benchmark task of the policy-search protocol."""

    id: str
    """Gymnasium ID."""
    horizon: int
    """``max_episode_steps`` of the ID (episodes are truncated there)."""
    discount: float
    """Discount factor the solver protocol optimizes with."""
    summary: str
    """One-line description."""
    deterministic: bool = False
    """Fixed start state and no noise: every episode of one policy is the same (a policy's
    return is one number, so one episode evaluates it exactly)."""
    exact_optimum: bool = False
    """The env carries its exact optimum J* and the exact expected return of any linear policy
    (``optimal_return``, ``expected_return``): the LQR tasks."""
    scale: ScoreScale | None = None
    """The 0 and 1 of the task's normalized score (None: not set)."""


LQR_DISCOUNT = 0.9
"""Discount of the configurable ``ps_envs/LQR-v0`` (same as the fixed-dimension LQR IDs)."""
LQR_HORIZON = 50
"""Episode length of every LQR ID (its ``max_episode_steps``) and of the LQR envs' exact
optimality methods."""

_ZERO = "zero: the W = 0 policy's discounted return, benchmarks/score_scales.py"
_LQR = "zero: exact expected return of u = 0; one: the exact optimum J* (discount 0.9, 50 steps)"
_LQR_RETURNS = {3: (-32.829925418158446, -4.867091623918826), 5: (-38.79900276691452,
    -6.764458220019842), 7: (-44.76808011567059, -8.661824816120857)}  # fmt: skip
_DP = (
    "finite-horizon DP over 200 steps on a 360 x 301 (theta, theta_dot) grid and 41 torques, "
    "its greedy policy run closed-loop in the env"
)


def _external(zero: float, zero_se: float | None, one: float, how: str) -> ScoreScale:
    """The scale of a task without an exact optimum (``zero_se`` None: one episode, exact)."""
    episodes = (
        "one episode"
        if zero_se is None
        else f"mean of 100,000 episodes, seeds 0-99999; standard error {zero_se}"
    )
    return ScoreScale(zero, one, f"{_ZERO} ({episodes}); one: {how} (benchmarks/references.py)")


TASKS: dict[str, TaskInfo] = {
    t.id: t
    for t in (
        TaskInfo(
            "ps_envs/Pendulum-v0", 200, 1.0, "pendulum swing-up, random start",
            scale=_external(-1218.0518310090054, 1.13, -136.2067324443962,
                f"{_DP}, mean of 5,000 episodes, seeds 0-4999; standard error 1.05"),
        ),
        TaskInfo(
            "ps_envs/PendulumFixed-v0", 200, 1.0, "pendulum swing-up, hanging start", True,
            scale=_external(-1973.9208802178748, None, -300.84931775176295,
                f"{_DP}, one episode"),
        ),
        TaskInfo(
            "ps_envs/CartPole-v0", 300, 0.95, "three-action pole balancing (pole only)",
            scale=_external(-0.8375344268023123, 0.000139, 0.0,
                "the supremum (every reward is -1 or 0), attained by a bang-bang rule "
                "in 5,000 of 5,000 episodes"),
        ),
        TaskInfo(
            "ps_envs/ShipSteering-v0", 400, 0.99, "ship through a gate (small field)", True,
            scale=_external(-99.99999999999994, None, -58.705032886611114,
                "the best open-loop turn programme of a bang-bang search (full turn for 6 "
                "steps, then none: the gate at step 89, undiscounted -88; the straight-line "
                "bound allows at best step 87, -86)"),
        ),
        TaskInfo(
            "ps_envs/Segway-v0", 300, 0.97, "segway balancing", True,
            scale=_external(-4640.091115995215, None, -176.97366779264354,
                "the best linear state feedback (the protocol's policy class) found by "
                "Nelder-Mead from the discrete LQR gain of the linearization about upright"),
        ),
        *(
            TaskInfo(
                f"ps_envs/LQR{d}-v0",
                LQR_HORIZON,
                LQR_DISCOUNT,
                f"{d}-d LQR, random initial state",
                exact_optimum=True,
                scale=ScoreScale(*_LQR_RETURNS[d], _LQR),
            )
            for d in (3, 5, 7)
        ),
    )
}  # fmt: skip
"""The benchmark tasks: ID -> :class:`TaskInfo` (horizon, discount, summary, determinism).

The one home of the horizons: the registry's ``max_episode_steps`` is taken from here (vector-env
constructors default to no time limit and get it from ``gymnasium.make_vec``)."""


CONFIGURABLE: dict[str, TaskInfo] = {
    "ps_envs/LQR-v0": TaskInfo(
        "ps_envs/LQR-v0",
        LQR_HORIZON,
        LQR_DISCOUNT,
        "LQR of any dimension (``dim``) or system (``A, B, Q, R``)",
        exact_optimum=True,
    )
}
"""The registered IDs that are not benchmark tasks: ``ps_envs/LQR-v0`` (configured by kwargs)."""


def task_info(env_id: str) -> TaskInfo | None:
    """The :class:`TaskInfo` of a registered ``ps_envs`` ID (None for any other ID)."""
    return TASKS.get(env_id) or CONFIGURABLE.get(env_id)


def short_name(env_id: str) -> str:
    """A task's short name: ``ps_envs/LQR3-v0`` -> ``LQR3`` (other IDs are returned as given)."""
    if env_id.startswith("ps_envs/") and env_id.endswith("-v0"):
        return env_id[len("ps_envs/") : -len("-v0")]
    return env_id


_ENTRY: dict[str, tuple[str, str, dict[str, _Any]]] = {
    "Pendulum": ("pendulum:PendulumEnv", "pendulum:PendulumVectorEnv", {}),
    "PendulumFixed": (
        "pendulum:PendulumEnv",
        "pendulum:PendulumVectorEnv",
        {"fixed_start": True},
    ),
    "CartPole": ("cartpole:CartPoleEnv", "cartpole:CartPoleVectorEnv", {}),
    "ShipSteering": ("ship_steering:ShipSteeringEnv", "ship_steering:ShipSteeringVectorEnv", {}),
    "Segway": ("segway:SegwayEnv", "segway:SegwayVectorEnv", {}),
    "LQR3": ("lqr:LQREnv", "lqr:LQRVectorEnv", {"dim": 3, "random_init": True}),
    "LQR5": ("lqr:LQREnv", "lqr:LQRVectorEnv", {"dim": 5, "random_init": True}),
    "LQR7": ("lqr:LQREnv", "lqr:LQRVectorEnv", {"dim": 7, "random_init": True}),
}


def _register(name: str, entry: str, vector_entry: str, kwargs: dict, steps: int) -> None:
    env_id = f"ps_envs/{name}-v0"
    if env_id in _registry:
        return
    _register_id(
        id=env_id,
        entry_point=f"ps_envs.{entry}",
        vector_entry_point=f"ps_envs.{vector_entry}",
        max_episode_steps=steps,
        kwargs=kwargs,
    )


for _name, (_entry, _vector_entry, _kwargs) in _ENTRY.items():
    _register(_name, _entry, _vector_entry, _kwargs, TASKS[f"ps_envs/{_name}-v0"].horizon)
_register("LQR", "lqr:LQREnv", "lqr:LQRVectorEnv", {}, CONFIGURABLE["ps_envs/LQR-v0"].horizon)

__all__ = [
    "CONFIGURABLE",
    "LQR_DISCOUNT",
    "LQR_HORIZON",
    "TASKS",
    "ScoreScale",
    "TaskInfo",
    "short_name",
    "task_info",
]
