"""A control task: its spaces, its start distribution and one batched dynamics function.

:class:`Task` is what every task in ``ps_envs`` subclasses; :mod:`ps_envs.core` wraps a task as
a single and a vector Gymnasium env. Here too: the U[0, 1) -> U[low, high) map of the start
states (:func:`uniform`), angle wrapping (:func:`wrap_angle`), the checks of actions and start
states a task applies, and how an env class takes its task's arguments (:func:`sign_env_class`,
:func:`make_task`).
"""

from __future__ import annotations

import abc
import functools
import inspect
import reprlib
from typing import Any

import numpy as np
from gymnasium import spaces

from ps_envs.checks import shown

__all__ = ["Task", "make_task", "sign_env_class", "uniform", "wrap_angle"]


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


_TASK_ONLY = ("self", "params")  # task constructor arguments that the envs do not take


def sign_env_class(env_class: Any, env_args: tuple[str, ...]) -> None:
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


def make_task(env_class: Any, task_kwargs: dict[str, Any]) -> Task:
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
