"""Shared machinery: a task is one batched dynamics function, wrapped as a single and a vector env.

Every task in ``ps_envs`` is a :class:`Task`: its spaces, its start distribution and ONE batched,
pure-numpy ``step(state, action, rng)`` over arrays of shape ``(n, state_dim)``. :class:`ControlEnv`
calls it with ``n = 1`` and :class:`ControlVectorEnv` with ``n = num_envs``; a task's two env
classes only name the task in ``task_class``.
"""

from __future__ import annotations

import abc
import functools
import inspect
import reprlib
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import load_env_creator
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ps_envs.checks import check_int, shown
from ps_envs.seeding import PCG64Batch

__all__ = [
    "NOISE_BLOCK",
    "READ_AHEAD",
    "ControlEnv",
    "ControlVectorEnv",
    "Task",
    "draws_step_noise",
    "native_vector_class",
    "uniform",
    "wrap_angle",
]

NOISE_BLOCK = 32
"""Steps of noise an env reserves at a time: with the start state at each reset, and again when
they are used up (the same in single and vector envs, whatever the batch size)."""
READ_AHEAD = 1024
"""Numbers an env's generator draws per call once its stream continues past the first reset
(autoresets, noise blocks); part of the speed, not of the numbers."""


def uniform(u: np.ndarray, low: Any, high: Any) -> np.ndarray:
    """Maps U[0, 1) numbers ``u`` to U[low, high) as ``np.random.Generator.uniform`` does."""
    return low + (high - low) * u


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Wraps angles to (-pi, pi].

    Args:
        x: angles in radians, any shape.

    Returns:
        The angles shifted by multiples of 2 pi into (-pi, pi]; angles already in range are
        returned unchanged (bit for bit).
    """
    x = np.array(x, dtype=np.float64)  # a fresh array
    flat = x.reshape(-1)
    i = np.flatnonzero(np.abs(flat) >= np.pi)  # the rest is in range (or NaN): kept as it is
    if len(i):
        flat[i] = _wrap_all(flat[i])
    return x


def _wrap_all(x: np.ndarray) -> np.ndarray:
    """:func:`wrap_angle` computed for every entry (the fast path calls it on a few)."""
    y = np.mod(x + np.pi, 2.0 * np.pi) - np.pi  # in [-pi, pi)
    y = np.where(y == -np.pi, np.pi, y)
    return np.where((x > -np.pi) & (x <= np.pi), x, y)


class Task(abc.ABC):
    """A control task as batched pure functions; subclasses fill in the physics.

    Attributes:
        state_dim: length of the internal float64 state vector.
        angle_indices: state components that are angles (wrapped when a state is set by reset).
        observation_space: the single-env observation space.
        action_space: the single-env action space.
        render_fps: frames per second for rendering.
    """

    state_dim: int
    angle_indices: tuple[int, ...] = ()
    observation_space: spaces.Box
    action_space: spaces.Space
    render_fps: int = 30

    @property
    def start_draws(self) -> int:
        """U[0, 1) numbers one start state takes (0: a fixed start)."""
        return 0

    @property
    def noise_draws(self) -> int:
        """U[0, 1) numbers one step's noise of one env takes (0: noise-free steps)."""
        return 0

    @abc.abstractmethod
    def start_state(self, u: np.ndarray) -> np.ndarray:
        """Start states ``(n, state_dim)`` from U[0, 1) numbers ``u``, ``(n, start_draws)``."""

    def initial_state(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draws ``n`` start states, ``(n, state_dim)`` float64, from ``rng.random``."""
        return self.start_state(rng.random((n, self.start_draws)))

    @abc.abstractmethod
    def transition(
        self, state: np.ndarray, action: np.ndarray, noise: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One transition of a batch, a pure function of its arguments.

        Args:
            state: ``(n, state_dim)`` float64 states (not modified).
            action: validated actions, ``(n, *action_shape)`` (the Box dtype, or int64 indices
                for discrete spaces), already clipped to the action bounds.
            noise: the step's random inputs from :meth:`draw_noise` (row ``i`` for state
                ``i``), or None for tasks without noise.

        Returns:
            ``(next_state (n, state_dim) float64, reward (n,) float64, terminated (n,) bool)``.
        """

    def step_noise(self, u: np.ndarray) -> np.ndarray | None:
        """One step's random inputs of ``n`` envs (row ``i`` for env ``i``; None: noise-free).

        Args:
            u: U[0, 1) numbers, shape ``(n, noise_draws)``.
        """
        return None

    def draw_noise(self, rng: np.random.Generator, n: int) -> np.ndarray | None:
        """The random inputs of one step of ``n`` envs, one row per env (None: no noise)."""
        return self.step_noise(rng.random((n, self.noise_draws))) if self.noisy else None

    @property
    def noisy(self) -> bool:
        """Whether the steps draw random numbers (``noise_draws > 0``)."""
        return self.noise_draws > 0

    def step(
        self, state: np.ndarray, action: np.ndarray, rng: np.random.Generator | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`transition` with noise drawn from ``rng`` (``None`` only for noise-free tasks)."""
        if not self.noisy:
            return self.transition(state, action, None)
        if rng is None:
            raise ValueError(f"{type(self).__name__} draws step noise: pass a np.random.Generator")
        return self.transition(state, action, self.draw_noise(rng, len(state)))

    @abc.abstractmethod
    def observe(self, state: np.ndarray) -> np.ndarray:
        """Observations of a batch of states, ``(n, obs_dim)`` float32 (a fresh array)."""

    def draw(self, state: np.ndarray, size: int) -> np.ndarray:
        """Renders one state as an ``(size, size, 3)`` uint8 RGB frame (needs pygame-ce)."""
        raise NotImplementedError(f"{type(self).__name__} has no rendering")

    # ----------------------------------------------------------------------------------------
    def validate_action(self, action: Any, batch: int | None) -> np.ndarray:
        """Checks an action (or a batch of ``batch`` actions) and returns it as an array.

        Box actions of any real dtype (floats or integers, as Gymnasium's classic-control envs
        accept them) are clipped to the space's bounds and cast to its dtype; discrete actions
        must be integers in range.

        Raises:
            ValueError: not numbers (the message gives the type), wrong shape, non-finite
                values, or an invalid discrete action.
        """
        space = self.action_space
        lead = () if batch is None else (batch,)
        a = _as_array(action)
        if isinstance(space, spaces.Discrete):
            if a is None or a.dtype.kind not in "iu":
                raise ValueError(
                    f"action must be an integer in {space.start}..{space.start + space.n - 1}"
                    f"{'' if batch is None else ' per env'}, got {_what(action)}"
                )
            if a.shape != lead:
                raise ValueError(
                    f"action must have shape {lead} for {space} "
                    f"(one integer per env), got shape {a.shape}"
                )
            bad = (a < space.start) | (a >= space.start + space.n)
            if np.any(bad):
                raise ValueError(
                    f"invalid discrete action{_show(a, bad)}: allowed are "
                    f"{space.start}..{space.start + space.n - 1}"
                )
            return a.astype(np.int64)
        assert isinstance(space, spaces.Box)
        if a is None or a.dtype.kind not in "fiu":
            raise ValueError(f"action must be a number or array of numbers, got {_what(action)}")
        shape = lead + space.shape
        if a.shape != shape:
            raise ValueError(f"action must have shape {shape}, got shape {a.shape}")
        finite = np.isfinite(a)
        if np.count_nonzero(finite) < finite.size:  # cheaper than finite.all() per step
            rows = None if batch is None else ~finite.reshape(len(a), -1).all(axis=1)
            raise ValueError(f"action must be finite, got{_show(a, rows)}")
        bounds = self._action_bounds
        if bounds is None and a.dtype.kind == "f":  # unbounded: clipping changes nothing
            return a.astype(space.dtype)
        low, high = (space.low, space.high) if bounds is None else bounds
        # clip first, then cast: no overflow for huge values, same result as cast-then-clip
        return np.clip(a, low, high).astype(space.dtype)

    @functools.cached_property
    def _action_bounds(self) -> tuple[Any, Any] | None:
        """The Box action bounds for ``np.clip``: None if all infinite, floats if uniform.

        (The same clip, without broadcasting the bounds over each row.)
        """
        space = self.action_space
        assert isinstance(space, spaces.Box)
        low, high = np.asarray(space.low, np.float64), np.asarray(space.high, np.float64)
        if np.isneginf(low).all() and np.isposinf(high).all():
            return None
        if (low == low.flat[0]).all() and (high == high.flat[0]).all():
            return float(low.flat[0]), float(high.flat[0])
        return space.low, space.high

    def parse_state(self, value: Any, n: int) -> np.ndarray:
        """Validates ``options["state"]``: ``(state_dim,)`` (broadcast) or ``(n, state_dim)``.

        Returns:
            A float64 copy of shape ``(n, state_dim)`` with angle components wrapped.

        Raises:
            ValueError: wrong shape or non-finite entries.
        """
        s = np.array(value, dtype=np.float64)
        d = self.state_dim
        if s.shape == (d,):
            s = np.tile(s, (n, 1))
        elif s.shape != (n, d):
            allowed = f"({d},)" if n == 1 else f"({d},) or ({n}, {d})"
            raise ValueError(f"options['state'] must have shape {allowed}, got {s.shape}")
        if not np.all(np.isfinite(s)):
            given = reprlib.repr(np.array(value, dtype=np.float64).tolist())
            raise ValueError(f"options['state'] must be finite, got {given}")
        for i in self.angle_indices:
            s[:, i] = wrap_angle(s[:, i])
        return self.check_state(s)

    def check_state(self, state: np.ndarray) -> np.ndarray:
        """Hook for task-specific checks of a state set by reset; returns the state."""
        return state


def _as_array(action: Any) -> np.ndarray | None:
    """``np.asarray(action)``, or None for what is no array (ragged nested sequences)."""
    try:
        return np.asarray(action)
    except (ValueError, TypeError):
        return None


def _what(action: Any) -> str:
    """What was given as an action, for errors: its type and a short repr, or an array's dtype.

    E.g. ``str 'a'``, ``NoneType None``, ``ndarray of dtype <U1, shape (1,)``.
    """
    if isinstance(action, np.ndarray):
        return f"ndarray of dtype {action.dtype}, shape {action.shape}"
    text = shown(action) if isinstance(action, np.generic) else reprlib.repr(action)
    return f"{type(action).__name__} {text}"


def _show(a: np.ndarray, bad: np.ndarray | None = None, limit: int = 5) -> str:
    """Short description of offending entries (sub-env indices for batches), for errors."""
    if a.ndim == 0 or bad is None:
        return f" {a.tolist()!r}" if a.size <= limit else f" (an array of shape {a.shape})"
    idx = np.flatnonzero(bad)
    more = f", ... ({idx.size} in total)" if idx.size > limit else ""
    return f" at index {idx[:limit].tolist()}{more}: {a[idx[:limit]].tolist()}"


_ALLOWED_OPTIONS = ("state",)


def _check_options(options: dict[str, Any] | None, allowed: tuple[str, ...]) -> dict[str, Any]:
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; allowed: {list(allowed)}")
    return options


class _Streams:
    """The random draws of ``n`` envs, each one sequence of doubles from its own generator.

    A reset of env ``i`` takes the next ``start_draws`` numbers of its sequence for the start
    state, then reserves the next :data:`NOISE_BLOCK` steps of ``noise_draws`` numbers each; a
    step past the reserved block reserves the next block. Reserved numbers that a reset finds
    unused are skipped. Single envs (``n = 1``) and vector envs take the numbers alike, so they
    consume a generator identically.

    The numbers come from ``rng.random`` calls: the first after a new generator (the env calls
    :meth:`forget`) draws exactly what the reset needs, later ones read up to
    :data:`READ_AHEAD` numbers ahead, so that a continuing stream (autoreset, noise) costs one
    call per many episodes. The numbers each
    reset and step gets are those of one ``rng.random(k)`` call per reserve (a generator's
    doubles come in the same sequence whatever the calls' sizes); only the generator's state in
    between is ahead.

    A vector env's seeded generators are pending (``None`` in ``rngs``, :meth:`seed`): their
    streams are drawn in batch (:class:`ps_envs.seeding.PCG64Batch`), exactly what is reserved,
    and :meth:`make` makes one's ``Generator`` in the state the rule above would have it in.
    """

    def __init__(self, task: Task, n: int):
        self.task = task
        self.k, self.m = task.start_draws, task.noise_draws
        self.row = self.k + NOISE_BLOCK * self.m  # numbers a reset reserves
        self.width = max(self.row, READ_AHEAD) if self.row else 0
        self.buf = np.zeros((n, self.width))
        self._rows = list(self.buf)  # row views: each generator writes its row in place
        self._heads = [r[: self.row] for r in self._rows]  # what a reset of a new one takes
        self.pos = np.zeros(n, dtype=np.int64)  # next unreserved number of each row
        self.end = np.zeros(n, dtype=np.int64)  # numbers held in each row (0: a new generator)
        self.block = np.zeros(n, dtype=np.int64)  # where each env's noise block starts
        self.cursor = np.zeros(n, dtype=np.int64)  # each env's next step in its noise block
        self._flat = self.buf.reshape(-1)  # a view: the rows' numbers by flat index
        self._base = np.arange(n) * self.width  # flat index of each row's first number
        self._start_cols = np.arange(self.k)
        self._cols = np.arange(self.m)
        self.pending = np.zeros(n, dtype=bool)  # generators not made: streams in ``pcg``
        self.pcg = PCG64Batch(n, eager=self.row > 0)
        # a pending stream stands at ``pos``: its row holds the numbers before ``pos`` only

    def forget(self, envs: list[int]) -> None:
        """Drops the numbers read ahead for ``envs``: their generators were replaced."""
        self.pos[envs] = self.end[envs] = 0
        self.pending[envs] = False

    def seed(self, envs: list[int], seeds: list[int]) -> None:
        """Gives ``envs`` pending generators ``seeding.np_random(s)[0]`` of their ``seeds``."""
        self.forget(envs)
        self.pcg.seed(envs, seeds)
        self.pending[envs] = True

    def make(self, i: int) -> np.random.Generator:
        """Env ``i``'s pending generator, made in its state (it draws the numbers held ahead)."""
        rng = self.pcg.generator(i)
        p, e = int(self.pos[i]), int(self.end[i])
        if e > p:
            rng.random(out=self._rows[i][p:e])
        self.pending[i] = False
        return rng

    def _reserve(
        self, rngs: Sequence[np.random.Generator | None], envs: np.ndarray, size: int
    ) -> None:
        """Makes ``size`` numbers available from ``pos`` in the rows of ``envs``."""
        pending = self.pending[envs]
        if pending.any():
            self._reserve_pending(envs[pending], size)
            envs = envs[~pending]
        short = envs[self.pos[envs] + size > self.end[envs]]
        if not len(short):
            return
        fresh = self.end[short] == 0
        new = short[fresh]  # new generators (e.g. a seeded reset): exactly ``size`` numbers
        if len(new):
            heads = self._heads if size == self.row else [r[:size] for r in self._rows]
            for i in new.tolist():
                rng = rngs[i]
                assert rng is not None
                rng.random(out=heads[i])
            self.pos[new], self.end[new] = 0, size
        for i in short[~fresh].tolist():  # continuing streams: keep the rest, read ahead
            rng, row = rngs[i], self._rows[i]
            assert rng is not None
            p, e = int(self.pos[i]), int(self.end[i])
            kept = e - p
            row[:kept] = row[p:e]
            rng.random(out=row[kept:])
            self.pos[i], self.end[i] = 0, self.width

    def _reserve_pending(self, envs: np.ndarray, size: int) -> None:
        """:meth:`_reserve` for pending generators: the bookkeeping, and just ``size`` numbers."""
        p, e = self.pos[envs], self.end[envs]
        short = p + size > e
        if short.any():  # as _reserve: a new one holds ``size``, a continuing one reads ahead
            rows = envs[short]
            self.end[rows] = np.where(e[short] == 0, size, self.width)
            self.pos[rows] = 0
        at = (self._base[envs] + self.pos[envs])[:, None] + np.arange(size)
        self._flat[at] = self.pcg.random(envs, size)

    def start(self, rngs: Sequence[np.random.Generator | None], envs: np.ndarray) -> np.ndarray:
        """Reserves the start-state numbers and the first noise block of ``envs`` (indices).

        Returns:
            Their start-state numbers, shape ``(len(envs), start_draws)``.
        """
        if not self.row:
            return np.zeros((len(envs), 0))
        self._reserve(rngs, envs, self.row)
        at = self.pos[envs]
        u = self._flat.take((self._base[envs] + at)[:, None] + self._start_cols)
        self.block[envs] = at + self.k
        self.pos[envs] = at + self.row
        self.cursor[envs] = 0
        return u

    def noise(
        self, rngs: Sequence[np.random.Generator | None], running: np.ndarray | None
    ) -> np.ndarray | None:
        """One step's noise of every env; only the ``running`` ones (None: all) use theirs up.

        The other rows get numbers that their envs do not use (they are reset or frozen).
        """
        if not self.m:
            return None
        c = self.cursor
        full = c >= NOISE_BLOCK
        if running is not None:
            full &= running
        if full.any():
            envs = np.flatnonzero(full)
            size = NOISE_BLOCK * self.m
            self._reserve(rngs, envs, size)
            self.block[envs] = self.pos[envs]
            self.pos[envs] += size
            c[envs] = 0
        if running is None:  # every cursor is inside its block now
            at = self._base + self.block + c * self.m
        else:  # a frozen env's cursor may sit at its block's end: it reads its last numbers
            at = self._base + self.block + np.minimum(c, NOISE_BLOCK - 1) * self.m
        u = self._flat.take(at[:, None] + self._cols)
        c += 1 if running is None else running
        return self.task.step_noise(u)


_ONE = np.zeros(1, dtype=np.int64)  # the env index of a single env


def _check_seed(seed: Any, where: str) -> int:
    """A seed as a Python int, refused as ``gymnasium.utils.seeding.np_random`` refuses it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"Seed must be a python integer, actual type: {type(seed)}{where}")
    if seed < 0:
        raise ValueError(f"Seed must be greater or equal to zero, actual value: {seed}{where}")
    return int(seed)


def _seed_list(seed: Any, n: int) -> list[int | None]:
    """The seeds of ``n`` sub-envs by ``SyncVectorEnv.reset``'s rule: ``s + i``, or a list.

    Raises:
        ValueError: a list of the wrong length, or a negative or non-integer seed.
    """
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        first = _check_seed(seed, "")
        return [first + i for i in range(n)]
    if not isinstance(seed, (list, tuple, np.ndarray)):
        raise ValueError(
            f"seed must be None, an integer or a list of num_envs={n} integers or None, "
            f"got {type(seed)}"
        )
    if len(seed) != n:
        raise ValueError(
            "If seeds are passed as a list the length must match "
            f"num_envs={n} but got length={len(seed)}."
        )
    if isinstance(seed, list) and set(map(type, seed)) == {int} and min(seed) >= 0:
        return list(seed)  # the usual list (Python ints >= 0): kept as it is
    return [None if s is None else _check_seed(s, f" (seed[{i}])") for i, s in enumerate(seed)]


RENDER_SIZE = 500  # px, square frames

_STEP_AFTER_TERMINATED = (  # Gymnasium's classic-control message (cartpole.py)
    "You are calling 'step()' even though this environment has already returned terminated = "
    "True. You should always call 'reset()' once you receive 'terminated = True' -- any further "
    "steps are undefined behavior."
)

_TASK_ONLY = ("self", "params")  # task constructor arguments that the envs do not take


def _sign(env_class: Any, env_args: tuple[str, ...]) -> None:
    """Gives a task's env class the signature ``(env_args..., *, task arguments...)``.

    Runs for the classes that set ``task_class``; stores the task's argument names in
    ``env_class._task_args``.
    """
    task_class = env_class.__dict__.get("task_class")
    if task_class is None:
        return
    own = inspect.signature(env_class.__init__).parameters
    task = [
        p.replace(kind=inspect.Parameter.KEYWORD_ONLY)
        for name, p in inspect.signature(task_class).parameters.items()
        if name not in _TASK_ONLY
    ]
    env_class._task_args = tuple(p.name for p in task)
    env_class.__signature__ = inspect.Signature([own[name] for name in env_args] + task)


def _make_task(env_class: Any, task_kwargs: dict[str, Any]) -> Task:
    """``env_class.task_class(**task_kwargs)``, refusing the arguments the env does not take.

    Raises:
        TypeError: an argument that is not one of the task's.
    """
    allowed: tuple[str, ...] = env_class._task_args
    unknown = sorted(set(task_kwargs) - set(allowed))
    if unknown:
        raise TypeError(
            f"{env_class.__name__} got unexpected keyword argument(s) {unknown}; "
            f"its task arguments are {list(allowed)}"
        )
    return env_class.task_class(**task_kwargs)


class ControlEnv(gym.Env):
    """A single Gymnasium env over a :class:`Task` (the batched step with ``n = 1``).

    A task's env is a subclass that names its task in :attr:`task_class`; the constructor's
    keyword arguments other than ``render_mode`` build the task.

    Args:
        render_mode: ``"human"``, ``"rgb_array"`` or None.
        **task_kwargs: the task's arguments (the class docstring's Arguments table).

    Raises:
        TypeError: an argument the task does not take, or a task argument of the wrong type
            (e.g. ``small="no"``; :mod:`ps_envs.checks`).
        ValueError: an invalid ``render_mode`` or task argument.

    Attributes:
        task: the :class:`Task` instance.
        state: the float64 internal state (None before the first reset); observations are
            fresh float32 arrays. ``truncated`` is always False: the registry's ``TimeLimit``
            wrapper truncates.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    task_class: type[Task]
    """The task this env runs (set by each task's env class)."""
    _task_args: tuple[str, ...] = ()  # the task's argument names (set with task_class)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _sign(cls, ("render_mode",))

    def __init__(self, render_mode: str | None = None, **task_kwargs: Any):
        self.task = _make_task(type(self), task_kwargs)
        self.observation_space = self.task.observation_space
        self.action_space = self.task.action_space
        self.metadata = {**self.metadata, "render_fps": self.task.render_fps}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.state: np.ndarray | None = None
        self._ended: str | None = None  # "terminated", then "warned" once stepped on; None: not
        self._window: Any = None
        self._streams = _Streams(self.task, 1)
        self._drawn_from: np.random.Generator | None = None  # the generator of _streams' numbers

    def _rng(self) -> tuple[np.random.Generator]:
        """``(self.np_random,)``, first dropping numbers read ahead from a replaced generator."""
        rng = self.np_random
        if rng is not self._drawn_from:
            self._streams.forget([0])
            self._drawn_from = rng
        return (rng,)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; ``options={"state": s}`` sets the exact start state.

        Each reset draws from ``self.np_random`` the start state, then :data:`NOISE_BLOCK` steps
        of noise (refilled when used up), also when ``options["state"]`` is given.
        """
        super().reset(seed=seed)
        options = _check_options(options, _ALLOWED_OPTIONS)
        given = self.task.parse_state(options["state"], 1) if "state" in options else None
        u = self._streams.start(self._rng(), _ONE)
        s = self.task.start_state(u) if given is None else given
        self.state = s[0]
        self._ended = None
        self._applied(None)
        if self.render_mode == "human":
            self.render()
        return self.task.observe(s)[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Applies one action; see the task's docstring for the dynamics and reward.

        Stepping on after ``terminated=True`` without a reset is undefined behaviour, as in
        Gymnasium's classic-control envs: the dynamics go on, and the first such step of an
        episode warns (``gymnasium.logger.warn``).
        """
        if self.state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = self.task.validate_action(action, None)
        if self._ended == "terminated":
            gym.logger.warn(_STEP_AFTER_TERMINATED)
            self._ended = "warned"
        noise = self._streams.noise(self._rng(), None)
        s, r, term = self.task.transition(self.state[None, :], a[None], noise)
        self.state = s[0]
        if term[0] and self._ended is None:
            self._ended = "terminated"
        self._applied(a)
        if self.render_mode == "human":
            self.render()
        return self.task.observe(s)[0], float(r[0]), bool(term[0]), False, {}

    def render(self) -> np.ndarray | None:
        """Returns an RGB frame (``"rgb_array"``) or shows it in a window (``"human"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make()")
            return None
        if self.state is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        frame = self._frame()
        if self.render_mode == "human":
            if self._window is None:
                from ps_envs.rendering import Window

                self._window = Window(self.task.render_fps)
            self._window.show(frame)
            return None
        return frame

    def _applied(self, action: np.ndarray | None) -> None:
        """Hook called with each step's validated action, and with None by reset (a no-op)."""

    def _frame(self) -> np.ndarray:
        """Hook: the RGB frame of the current state (envs that draw more override it)."""
        assert self.state is not None
        return self.task.draw(self.state, RENDER_SIZE)

    def close(self) -> None:
        """Closes the render window, if any."""
        if self._window is not None:
            self._window.close()
            self._window = None


class ControlVectorEnv(VectorEnv):
    """A native batched env over a :class:`Task` (the batched step with ``n = num_envs``).

    A task's vector env is a subclass that names its task in :attr:`task_class`. It truncates
    episodes itself at ``max_episode_steps`` and autoresets finished sub-envs per
    ``autoreset_mode``: ``NEXT_STEP`` (the step after an episode ends resets that sub-env,
    ignoring its action and returning reward 0), ``SAME_STEP`` (the reset observation is returned
    at once, the last one in ``info["final_obs"]`` masked by ``info["_final_obs"]``) or
    ``DISABLED`` (reset finished sub-envs with ``reset(options={"reset_mask": mask})``). In
    ``DISABLED`` mode a finished sub-env that is not reset is frozen: its dynamics are not
    computed, and each step returns its last observation, reward 0 and the flags its episode
    ended with; its step counter and its noise stream stop.

    Seeding follows ``gymnasium.vector.SyncVectorEnv``: sub-env ``i`` owns a generator and
    behaves exactly like the single env reset with its own seed (``reset(seed=s)`` seeds it
    with ``s + i``, a list gives each sub-env its entry, None keeps its stream). Sub-envs given
    equal seeds share their start states and noise (common random numbers).

    Args:
        num_envs: number of sub-envs, a positive integer.
        max_episode_steps: truncation length, or None (no truncation).
        render_mode: ``"rgb_array"`` or None.
        autoreset_mode: a :class:`gymnasium.vector.AutoresetMode` or its value.
        **task_kwargs: the task's arguments (the single env's Arguments table).

    Raises:
        TypeError: an argument the task does not take, or one of the wrong type (e.g. a float
            ``num_envs``; :mod:`ps_envs.checks`).
        ValueError: an invalid env or task argument.

    Example:
        >>> import gymnasium as gym, ps_envs
        >>> envs = gym.make_vec("ps_envs/PendulumFixed-v0", num_envs=2)
        >>> envs.reset(seed=0)[0].shape
        (2, 3)
    """

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 30,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    task_class: type[Task]
    """The task this env runs (set by each task's vector env class)."""
    _task_args: tuple[str, ...] = ()  # the task's argument names (set with task_class)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _sign(cls, ("num_envs", "max_episode_steps", "render_mode", "autoreset_mode"))

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **task_kwargs: Any,
    ):
        num_envs = check_int("num_envs", num_envs, 1)
        if max_episode_steps is not None:
            max_episode_steps = check_int("max_episode_steps", max_episode_steps, 1, or_none=True)
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            allowed = [m.value for m in AutoresetMode]
            raise ValueError(
                f"autoreset_mode must be one of {allowed}, got {autoreset_mode!r}"
            ) from None
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        task = self.task = _make_task(type(self), task_kwargs)
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode, "render_fps": task.render_fps}
        self.single_observation_space = task.observation_space
        self.single_action_space = task.action_space
        self.observation_space = batch_space(task.observation_space, self.num_envs)
        self.action_space = batch_space(task.action_space, self.num_envs)
        self.state: np.ndarray | None = None
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self.prev_done = np.zeros(self.num_envs, dtype=bool)
        self._terminated = np.zeros(self.num_envs, dtype=bool)  # last step's flags
        self._rngs: list[np.random.Generator | None] = []  # sub-env i's (None: pending)
        self._seeds: list[int] = []
        self._streams = _Streams(task, self.num_envs)

    @property  # type: ignore[misc]  # as SyncVectorEnv: a tuple, read-only
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        """The sub-envs' generators, as ``SyncVectorEnv.np_random`` (empty before a reset).

        A seeded sub-env's generator is made here, the first time it is asked for, in the state
        its draws so far have left it in.
        """
        made = [
            rng if rng is not None else self._streams.make(i) for i, rng in enumerate(self._rngs)
        ]
        self._rngs = list(made)
        return tuple(made)

    @property
    def np_random_seed(self) -> tuple[int, ...]:  # type: ignore[override]
        """The seeds of the sub-envs' generators (fresh entropy for those seeded by None)."""
        return tuple(self._seeds)

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets all sub-envs, or those in ``options["reset_mask"]``.

        Args:
            seed: ``s``: sub-env ``i`` is seeded with ``s + i``; a list of ``num_envs`` seeds
                (int or None) seeds sub-env ``i`` with entry ``i``; None (or a None entry)
                keeps the sub-env's generator (fresh entropy the first time). Sub-envs that are
                not reset ignore their seeds. A reset sub-env draws from its generator as
                :meth:`ControlEnv.reset` does.
            options: a dict with any of

                * ``"state"``: ``(state_dim,)`` or ``(num_envs, state_dim)`` exact start states
                  (only the reset rows are used).
                * ``"reset_mask"``: ``(num_envs,)`` bool array, the sub-envs to reset (the first
                  reset resets all).

        Returns:
            ``(observations, {})``: the ``(num_envs, obs_dim)`` observations of all sub-envs.

        Raises:
            ValueError: a seed list of the wrong length, a negative or non-integer seed,
                unknown options, or an option of the wrong shape or dtype.
        """
        seeds = _seed_list(seed, self.num_envs)
        options = _check_options(options, ("state", "reset_mask"))
        mask = options.get("reset_mask")
        if mask is None or self.state is None:
            mask = np.ones(self.num_envs, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,):
                raise ValueError(
                    f"`options['reset_mask']` must have shape `({self.num_envs},)`, "
                    f"got {mask.shape}"
                )
            if mask.dtype != np.bool_:
                raise ValueError(
                    f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}"
                )
        given = None
        if "state" in options:
            given = self.task.parse_state(options["state"], self.num_envs)[mask]
        self._seed(seeds, mask)
        new = self._start(mask)
        if given is not None:
            new = given
        if self.state is None:
            self.state = new
        else:
            self.state[mask] = new
        self.steps[mask] = 0
        self.prev_done[mask] = False
        self._terminated[mask] = False
        self._applied(None, None, mask)
        return self.task.observe(self.state), {}

    def _seed(self, seeds: list[int | None], mask: np.ndarray) -> None:
        """Reseeds the reset sub-envs given a seed (all sub-envs at the first reset).

        A seeded sub-env's generator is pending (made when :attr:`np_random` is read); one
        seeded by None at the first reset draws fresh entropy.
        """
        n = self.num_envs
        first = not self._rngs
        every = first or np.count_nonzero(mask) == n
        if every and None not in seeds:  # the usual seeded reset: every sub-env
            chosen: list[int] = seeds  # type: ignore[assignment]  # no None
            self._streams.seed(list(range(n)), chosen)
            self._rngs, self._seeds = [None] * n, list(chosen)
            return
        if first:
            self._rngs, self._seeds = [None] * n, [0] * n
        rows = range(n) if every else np.flatnonzero(mask).tolist()
        reseed = [i for i in rows if seeds[i] is not None]
        chosen = [seeds[i] for i in reseed]  # type: ignore[misc]  # not None
        self._streams.seed(reseed, chosen)
        for i, s in zip(reseed, chosen, strict=True):
            self._rngs[i], self._seeds[i] = None, s
        if first and len(reseed) < self.num_envs:
            for i in sorted(set(range(self.num_envs)) - set(reseed)):
                self._rngs[i], self._seeds[i] = seeding.np_random()
            self._streams.forget(sorted(set(range(self.num_envs)) - set(reseed)))

    def _start(self, mask: np.ndarray) -> np.ndarray:
        """Draws the start states (and first noise blocks) of the ``mask`` sub-envs."""
        return self.task.start_state(self._streams.start(self._rngs, np.flatnonzero(mask)))

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every sub-env; finished ones are autoreset per ``autoreset_mode``.

        Args:
            actions: one action per sub-env, in the batched :attr:`action_space`.

        Returns:
            ``(observations, rewards, terminated, truncated, info)``, arrays over the sub-envs;
            ``info`` holds ``"final_obs"`` / ``"_final_obs"`` in ``SAME_STEP`` mode.

        Raises:
            gymnasium.error.ResetNeeded: before the first reset.
            ValueError: actions of the wrong shape, non-finite or invalid.
        """
        if self.state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = self.task.validate_action(actions, self.num_envs)
        mode = self.autoreset_mode
        n_done = int(np.count_nonzero(self.prev_done))  # cheaper than prev_done.any()
        idle = self.prev_done if n_done and mode is AutoresetMode.DISABLED else None
        resting = n_done and mode is not AutoresetMode.SAME_STEP and self._streams.m
        noise = self._streams.noise(self._rngs, ~self.prev_done if resting else None)
        state, reward, terminated = self._transition(a, idle, noise)
        self.steps += 1
        if idle is not None:  # frozen: last state and flags, reward 0, no step
            self.steps -= idle
            terminated |= idle & self._terminated
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, dtype=bool)
        else:
            truncated = self.steps >= self.max_episode_steps
        info: dict[str, Any] = {}
        if n_done and mode is AutoresetMode.NEXT_STEP:
            d = self.prev_done
            state[d] = self._start(d)
            self.steps[d] = 0
            reward[d] = 0.0
            terminated[d] = False
            truncated[d] = False
        self.state = state
        done = terminated | truncated
        obs = self.task.observe(state)
        started = self.prev_done if mode is AutoresetMode.NEXT_STEP else None
        if mode is AutoresetMode.SAME_STEP and done.any():
            started = done
            final = np.empty(self.num_envs, dtype=object)
            for i in np.flatnonzero(done):
                final[i] = obs[i].copy()
            info = {"final_obs": final, "_final_obs": done.copy()}
            state[done] = self._start(done)
            self.steps[done] = 0
            obs[done] = self.task.observe(state[done])
        skipped = None if mode is AutoresetMode.SAME_STEP else self.prev_done
        self._applied(a, skipped, started)
        self.prev_done = done
        self._terminated = terminated.copy()  # reset writes to it; the caller keeps its own
        return obs, reward, terminated, truncated, info

    def _applied(
        self, actions: np.ndarray | None, skipped: np.ndarray | None, started: np.ndarray | None
    ) -> None:
        """Hook called at the end of every reset and step (a no-op here).

        Args:
            actions: the step's validated actions (None for a reset).
            skipped: bool mask of the sub-envs whose action was not applied (autoreset in
                ``NEXT_STEP`` mode, or frozen); None: every action was applied.
            started: bool mask of the sub-envs that now start a new episode (reset or
                autoreset); None: none.
        """

    def _transition(
        self, action: np.ndarray, idle: np.ndarray | None, noise: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The task's transition of the batch with ``noise``; ``idle`` rows keep their state.

        Idle rows get reward 0 and ``terminated=False`` (the caller sets what they return).
        The transition is elementwise, so the running rows get the same bits whether the idle
        rows are computed and discarded (while fewer than an eighth of the batch is idle) or
        skipped.
        """
        assert self.state is not None
        n_idle = 0 if idle is None else int(np.count_nonzero(idle))
        with np.errstate(over="ignore", invalid="ignore"):
            if n_idle == 0:
                return self.task.transition(self.state, action, noise)
            assert idle is not None
            if 8 * n_idle < self.num_envs:  # gathering the running rows would cost more
                state, reward, terminated = self.task.transition(self.state, action, noise)
                state[idle] = self.state[idle]
                reward[idle] = 0.0
                terminated[idle] = False
                return state, reward, terminated
            run = np.flatnonzero(~idle)
            state = self.state.copy()
            reward = np.zeros(self.num_envs)
            terminated = np.zeros(self.num_envs, dtype=bool)
            if len(run):
                sub = None if noise is None else noise[run]
                state[run], reward[run], terminated[run] = self.task.transition(
                    self.state[run], action[run], sub
                )
        return state, reward, terminated

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame per sub-env (``render_mode="rgb_array"``; None without it or a reset)."""
        if self.render_mode is None or self.state is None:
            return None
        return tuple(self._frame(i) for i in range(self.num_envs))

    def _frame(self, i: int) -> np.ndarray:
        """Hook: the RGB frame of sub-env ``i`` (envs that draw more override it)."""
        assert self.state is not None
        return self.task.draw(self.state[i], RENDER_SIZE)


def native_vector_class(env_id: str) -> type[ControlVectorEnv] | None:
    """The :class:`ControlVectorEnv` subclass of ``env_id``'s ``vector_entry_point``, or None.

    Raises:
        gymnasium.error.Error: if ``env_id`` is not registered.
    """
    creator: Any = gym.spec(env_id).vector_entry_point
    if isinstance(creator, str):
        creator = load_env_creator(creator)
    return creator if isinstance(creator, type) and issubclass(creator, ControlVectorEnv) else None


def draws_step_noise(env_id: str, **kwargs: Any) -> bool | None:
    """Whether the native vector env of ``env_id`` made with ``kwargs`` draws step noise.

    Decided from its task (:attr:`Task.noisy` of ``task_class`` built with the registered and
    the given task arguments), without building the env.

    Args:
        env_id: a registered Gymnasium ID.
        **kwargs: the keyword arguments ``gymnasium.make_vec`` would get.

    Returns:
        True or False for an ID whose ``vector_entry_point`` is a :class:`ControlVectorEnv`,
        None for any other ID.

    Raises:
        gymnasium.error.Error: if ``env_id`` is not registered.
        ValueError: an invalid task argument.
    """
    creator = native_vector_class(env_id)
    if creator is None:
        return None
    given = {**gym.spec(env_id).kwargs, **kwargs}
    task_kwargs = {k: v for k, v in given.items() if k in creator._task_args}
    return _make_task(creator, task_kwargs).noisy
