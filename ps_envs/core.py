"""A task wrapped as a single and as a vector Gymnasium env.

Every task in ``ps_envs`` is a :class:`ps_envs.task.Task`: its spaces, its start distribution
and ONE batched, pure-numpy ``step(state, action, rng)`` over arrays of shape
``(n, state_dim)``. :class:`ControlEnv` calls it with ``n = 1`` and :class:`ControlVectorEnv`
with ``n = num_envs``; a task's two env classes only name the task in ``task_class``. Their
random numbers come from :class:`ps_envs.streams.Streams`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ps_envs.checks import check_int
from ps_envs.streams import ONE, Streams, seed_list
from ps_envs.task import Task, make_task, sign_env_class

__all__ = ["ControlEnv", "ControlVectorEnv", "draws_step_noise", "native_vector_class"]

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


RENDER_SIZE = 500  # px, square frames

_STEP_AFTER_TERMINATED = (  # Gymnasium's classic-control message (cartpole.py)
    "You are calling 'step()' even though this environment has already returned terminated = "
    "True. You should always call 'reset()' once you receive 'terminated = True' -- any further "
    "steps are undefined behavior."
)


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
        sign_env_class(cls, ("render_mode",))

    def __init__(self, render_mode: str | None = None, **task_kwargs: Any):
        self.task = make_task(type(self), task_kwargs)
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
        self._streams = Streams(self.task, 1)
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

        Each reset draws from ``self.np_random`` the start state, then
        :data:`ps_envs.streams.NOISE_BLOCK` steps of noise (refilled when used up), also when
        ``options["state"]`` is given.
        """
        super().reset(seed=seed)
        options = _check_options(options, _ALLOWED_OPTIONS)
        given = self.task.parse_state(options["state"], 1) if "state" in options else None
        u = self._streams.start(self._rng(), ONE)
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
        sign_env_class(cls, ("num_envs", "max_episode_steps", "render_mode", "autoreset_mode"))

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
        task = self.task = make_task(type(self), task_kwargs)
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
        self._streams = Streams(task, self.num_envs)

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
        seeds = seed_list(seed, self.num_envs)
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
    return make_task(creator, task_kwargs).noisy
