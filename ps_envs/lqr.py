"""Discounted linear-quadratic regulator (LQR); its exact optimum is in :mod:`ps_envs.lqr_math`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from ps_envs import LQR_DISCOUNT, LQR_HORIZON, lqr_math
from ps_envs.checks import check_bool, check_int, check_number, shown
from ps_envs.core import RENDER_SIZE, ControlEnv, ControlVectorEnv
from ps_envs.task import Task, uniform


@dataclass(frozen=True)
class LQRParams:
    """Constants of the LQR task (all dimensionless)."""

    default_dim: int = 3  # state dimension when neither dim nor matrices are given
    eps: float = 0.1  # default costs: Q = diag(1 - eps, eps, ...), R = diag(eps, 1 - eps, ...)
    init_half_width: float = 3.0  # random_init: x0 ~ U(-3, 3)^d
    init_value: float = 10.0  # fixed start x0 = 10 * ones(d) when max_pos is infinite
    init_fraction: float = 0.9  # fixed start x0 = 0.9 * max_pos * ones(d) when max_pos is finite
    out_penalty: float = 10.0  # episodic: leaving +-max_pos gives reward -10 * max_pos^2


def default_system(dim: int, params: LQRParams = LQRParams()) -> lqr_math.LQRSystem:
    """The default system of dimension ``dim``: A = B = I, diagonal Q, R (see LQREnv).

    Raises:
        TypeError: if ``dim`` is not an integer.
        ValueError: if ``dim`` is below 1.
    """
    dim = check_int("dim", dim, 1)
    q, r = np.full(dim, params.eps), np.full(dim, 1.0 - params.eps)
    q[0], r[0] = 1.0 - params.eps, params.eps
    return lqr_math.LQRSystem(np.eye(dim), np.eye(dim), np.diag(q), np.diag(r))


def _positive(name: str, value: Any) -> float:
    return check_number(name, value, "a positive number or inf", lambda x: x > 0)


def _sum_rows(x: np.ndarray) -> np.ndarray:
    """Row sums added column by column, so the rounding is the same for every batch size.

    (Matrix products go to BLAS, whose summation order depends on the batch size; the single
    env would then drift from the vector env in the last bit.)
    """
    out = x[:, 0].copy()
    for j in range(1, x.shape[1]):
        out += x[:, j]
    return out


def _matmul_rows(x: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``x @ M.T`` for a batch ``x`` of shape ``(n, k)``, batch-size independent (column order)."""
    out = x[:, :1] * M[:, 0]
    for j in range(1, x.shape[1]):
        out += x[:, j : j + 1] * M[:, j]
    return out


class LQRTask(Task):
    """Batched LQR dynamics ``x' = A x + B u``; the state is x, the action u (float64).

    Attributes:
        system: the :class:`ps_envs.lqr_math.LQRSystem`.
        A, B, Q, R: its read-only float64 matrices, shapes (d, d), (d, m), (d, d), (m, m).
        state_dim, action_dim: d and m.
        max_pos, max_action: the state and action bounds (inf: none).
        episodic: terminate (True) or clip the state (False) beyond ``+-max_pos``.
        random_init: start from ``U(-3, 3)^d`` instead of the fixed :attr:`x0`.
        x0: the fixed start state (read-only).
        state_scale: the value of a full state bar in the rendered frame: max_pos, or where
            that is infinite the start's extent (3 for ``random_init``, else 10, the fixed x0).
        action_scale: the same for the action bars: max_action, or where infinite state_scale.
    """

    render_fps = 30

    def __init__(
        self,
        dim: int | None = None,
        A: Any = None,
        B: Any = None,
        Q: Any = None,
        R: Any = None,
        max_pos: float = math.inf,
        max_action: float = math.inf,
        episodic: bool = False,
        random_init: bool = False,
        params: LQRParams = LQRParams(),
    ):
        given = {k: v for k, v in {"A": A, "B": B, "Q": Q, "R": R}.items() if v is not None}
        if given and len(given) < 4:
            missing = sorted({"A", "B", "Q", "R"} - set(given))
            raise ValueError(f"give all of A, B, Q, R or none of them; missing {missing}")
        if given:
            system = lqr_math.LQRSystem(A, B, Q, R)
            if dim is not None and check_int("dim", dim, 1) != system.state_dim:
                raise ValueError(f"dim={shown(dim)} does not match A of shape {system.A.shape}")
        else:
            system = default_system(params.default_dim if dim is None else dim, params)
        self.system = system
        A, B, Q, R = self.A, self.B, self.Q, self.R = system.A, system.B, system.Q, system.R
        self.state_dim, self.action_dim = system.state_dim, system.action_dim
        self.max_pos = _positive("max_pos", max_pos)
        self.max_action = _positive("max_action", max_action)
        self.episodic = check_bool("episodic", episodic)
        self.random_init = check_bool("random_init", random_init)
        self.params = params
        if self.random_init and self.max_pos < params.init_half_width:
            raise ValueError(
                f"random_init draws x0 ~ U(-{params.init_half_width}, {params.init_half_width})^d, "
                f"so max_pos must be >= {params.init_half_width}, got {shown(max_pos)}"
            )
        d = self.state_dim
        start = (
            params.init_value if math.isinf(self.max_pos) else params.init_fraction * self.max_pos
        )
        self.x0 = np.full(d, start)  # the fixed start state (used unless random_init)
        self.x0.flags.writeable = False
        # Rendering: bars against the bounds; unbounded, against the start's extent.
        if math.isinf(self.max_pos):
            self.state_scale = params.init_half_width if self.random_init else params.init_value
        else:
            self.state_scale = self.max_pos
        finite_action = not math.isinf(self.max_action)
        self.action_scale = self.max_action if finite_action else self.state_scale
        # Terminal observations of the episodic task lie outside +-max_pos: declare inf there.
        high = self.max_pos
        if self.episodic or high > np.finfo(np.float32).max:
            high = math.inf
        self.observation_space = spaces.Box(-high, high, shape=(d,), dtype=np.float32)
        self.action_space = spaces.Box(
            -self.max_action, self.max_action, shape=(self.action_dim,), dtype=np.float64
        )
        # Fast path: A = B = I and diagonal Q, R avoid the matrix-vector products.
        self._identity = (
            A.shape == B.shape and np.array_equal(A, B) and np.array_equal(A, np.eye(d))
        )
        self._q = np.diag(Q).copy() if np.array_equal(Q, np.diag(np.diag(Q))) else None
        self._r = np.diag(R).copy() if np.array_equal(R, np.diag(np.diag(R))) else None

    def start_moment(self) -> np.ndarray:
        """``E[x0 x0']`` of the start distribution: ``w^2 / 3 I`` (random) or ``x0 x0'``."""
        if self.random_init:
            return self.params.init_half_width**2 / 3.0 * np.eye(self.state_dim)
        return np.outer(self.x0, self.x0)

    @property
    def start_draws(self) -> int:
        """``d`` with ``random_init``, else 0."""
        return self.state_dim if self.random_init else 0

    def start_state(self, u: np.ndarray) -> np.ndarray:
        """``U(-3, 3)^d`` draws (``random_init``) or copies of the fixed start :attr:`x0`."""
        if self.random_init:
            w = self.params.init_half_width
            return uniform(u, -w, w)
        return np.tile(self.x0, (len(u), 1))

    def check_state(self, state: np.ndarray) -> np.ndarray:
        """Rejects start states outside ``+-max_pos``."""
        if np.any(np.abs(state) > self.max_pos):
            raise ValueError(f"options['state'] must lie within +-max_pos={self.max_pos}")
        return state

    def transition(self, state, action, noise):
        """``x' = A x + B u``, reward ``-(x'Qx + u'Ru)`` on ``x``; then the max_pos rule."""
        with np.errstate(over="ignore", invalid="ignore"):  # unstable policies may overflow
            xqx = state * self._q if self._q is not None else _matmul_rows(state, self.Q)
            xqx *= state  # row sums are x'Qx
            uru = action * self._r if self._r is not None else _matmul_rows(action, self.R)
            uru *= action
            if xqx.shape == uru.shape:
                xqx += uru
                cost = _sum_rows(xqx)
            else:
                cost = _sum_rows(xqx)
                cost += _sum_rows(uru)
            if self._identity:
                nxt = state + action
            else:
                nxt = _matmul_rows(state, self.A)
                nxt += _matmul_rows(action, self.B)
        reward = np.negative(cost, out=cost)
        terminated = np.zeros(len(state), dtype=bool)
        if not math.isinf(self.max_pos):
            if self.episodic:
                terminated = np.any(np.abs(nxt) > self.max_pos, axis=1)
                reward[terminated] = -self.params.out_penalty * self.max_pos**2
            else:
                np.clip(nxt, -self.max_pos, self.max_pos, out=nxt)
        return nxt, reward, terminated

    def observe(self, state):
        """The state as float32 (``inf`` beyond the float32 range)."""
        with np.errstate(over="ignore"):
            return state.astype(np.float32)

    def draw(self, state: np.ndarray, size: int, action: np.ndarray | None = None) -> np.ndarray:
        """Bars of the state and of the last action (None: none yet), see ``draw_lqr``."""
        from ps_envs.rendering import draw_lqr

        return draw_lqr(state, action, size, self.state_scale, self.action_scale)


class LQROptimality:
    """The env's own system and its exact optimum (shared by LQREnv and LQRVectorEnv)."""

    task: LQRTask
    discount: float = LQR_DISCOUNT
    """Discount of the optimality methods (the benchmark's 0.9)."""
    horizon: int
    """Default horizon of the optimality methods (see each env class)."""

    @property
    def system(self) -> lqr_math.LQRSystem:
        """The env's :class:`ps_envs.lqr_math.LQRSystem` (A, B, Q, R)."""
        return self.task.system

    @property
    def A(self) -> np.ndarray:
        """``(d, d)`` dynamics matrix (read-only)."""
        return self.task.A

    @property
    def B(self) -> np.ndarray:
        """``(d, m)`` input matrix (read-only)."""
        return self.task.B

    @property
    def Q(self) -> np.ndarray:
        """``(d, d)`` state cost (read-only)."""
        return self.task.Q

    @property
    def R(self) -> np.ndarray:
        """``(m, m)`` action cost (read-only)."""
        return self.task.R

    def optimal_gain(self, discount: float | None = None) -> np.ndarray:
        """The optimal gain ``K*`` (``u = -K* x``, ``(m, d)``) of :func:`lqr_math.optimal_gain`."""
        return lqr_math.optimal_gain(self.task.system, self._discount(discount))

    def expected_return(
        self, K: np.ndarray, horizon: int | None = None, discount: float | None = None
    ) -> float:
        """Exact expected discounted return of ``u = -K x`` from the env's start distribution.

        Uses the env's A, B, Q, R, :attr:`horizon`, :attr:`discount` (overridable here) and
        start distribution (fixed x0, or ``Sigma0 = 3 I`` for ``random_init``); exact only where
        ``max_pos`` / ``max_action`` never act, see :func:`lqr_math.expected_return`.
        """
        t = self.task
        start = {"Sigma0": t.start_moment()} if t.random_init else {"x0": t.x0}
        h = self.horizon if horizon is None else horizon
        return lqr_math.expected_return(K, t.system, self._discount(discount), h, **start)

    def optimal_return(self, horizon: int | None = None, discount: float | None = None) -> float:
        """:meth:`expected_return` of :meth:`optimal_gain` (the reference J*)."""
        return self.expected_return(self.optimal_gain(discount), horizon, discount)

    def acting_bound(self, K: np.ndarray, horizon: int | None = None) -> str | None:
        """Why the episodes of ``u = -K x`` may differ from :meth:`expected_return`, or None.

        A sentence naming the first bound that acts on an episode from some start the env draws
        within the horizon: ``max_action`` clipping an action, or ``max_pos`` clipping a state
        whose cost counts (or ending the episodic task). None: no bound acts (decided on the
        exact trajectories, :func:`lqr_math.peak_magnitudes`, up to round-off), so
        :meth:`expected_return` is the episodes' exact expected return.
        """
        t = self.task
        if math.isinf(t.max_action) and math.isinf(t.max_pos):
            return None
        h = self.horizon if horizon is None else horizon
        start = {"half_width": t.params.init_half_width} if t.random_init else {"x0": t.x0}
        u_peak, x_peak = lqr_math.peak_magnitudes(K, t.system, h, **start)
        # Step k's action is u_peak[k], its next state x_peak[k + 1]; a clipped last state
        # changes no reward, but the episodic task's termination there does (the penalty).
        u_out = np.flatnonzero(u_peak > t.max_action)
        x_out = np.flatnonzero(x_peak[1 : h + 1 if t.episodic else h] > t.max_pos)
        if len(u_out) and (not len(x_out) or u_out[0] <= x_out[0]):
            k = int(u_out[0])
            return (
                f"max_action={shown(t.max_action)} clips the actions of u = -K x "
                f"(|u| reaches {u_peak[k]:.4g} at step {k})"
            )
        if len(x_out):
            k = int(x_out[0])
            rule = "ends the episodes" if t.episodic else "clips the states"
            return (
                f"max_pos={shown(t.max_pos)} {rule} of u = -K x "
                f"(|x| reaches {x_peak[k + 1]:.4g} after step {k})"
            )
        return None

    def unknown_optimum(
        self, horizon: int | None = None, discount: float | None = None
    ) -> str | None:
        """Why :meth:`optimal_return` may not be this env's optimum, or None when it is J*.

        J* is the optimum of the unbounded LQR. Clipped actions only restrict the policies, so
        it stays this env's optimum while ``max_action`` does not act on :meth:`optimal_gain`;
        a finite ``max_pos`` changes the dynamics (clipping or termination), whose optimum is
        not known.
        """
        t = self.task
        if not math.isinf(t.max_pos):
            rule = "termination" if t.episodic else "state clipping"
            return (
                f"the {rule} at max_pos={shown(t.max_pos)} changes the dynamics: J* is the "
                "optimum of the unbounded LQR only"
            )
        why = self.acting_bound(self.optimal_gain(discount), horizon)
        return None if why is None else f"for the optimal gain, {why}"

    def _discount(self, discount: float | None) -> float:
        return self.discount if discount is None else discount


class LQREnv(LQROptimality, ControlEnv):
    """Discounted LQR (``ps_envs/LQR-v0``; ``ps_envs/LQR3-v0``, ``LQR5-v0``, ``LQR7-v0``).

    ## Description
    The linear system ``x' = A x + B u`` must be driven to the origin at a quadratic cost, the
    LQR benchmark of the policy-search literature (MushroomRL's ``LQR``). Its optimum is known
    exactly: :meth:`optimal_gain`, :meth:`expected_return` and :meth:`optimal_return` compute it
    for the env's own :attr:`system`, horizon, discount (0.9) and start distribution (on a
    ``gym.make`` env call them via ``env.unwrapped``); reference values are in docs/envs.md.

    ## Action Space
    | Num | Action | Min | Max |
    |-----|--------|-----|-----|
    | 0..m-1 | u (float64), clipped to the bounds | -max_action | max_action |

    ## Observation Space
    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0..d-1 | state x | -max_pos or -inf | max_pos or inf | - |

    The bounds are ``+-max_pos`` only for the non-episodic task (its state is clipped there); the
    episodic task declares ``+-inf`` since its terminal observation lies outside ``+-max_pos``.

    ## Rewards
    ``-(x'Qx + u'Ru)`` on the state before the transition, in ``(-inf, 0]``. Episodic task: the
    transition that takes a component of x beyond ``+-max_pos`` instead gives ``-10 max_pos^2``.
    Defaults for dimension d: A = B = I, Q = diag(0.9, 0.1, ..., 0.1), R = diag(0.1, 0.9, ..., 0.9).

    ## Starting State
    ``random_init=True`` (``LQR3/5/7-v0``): x0 ~ U(-3, 3)^d (needs max_pos >= 3); else
    x0 = 10 ones(d), or 0.9 max_pos ones(d) when max_pos is finite.
    ``reset(options={"state": x})`` sets an exact state (within ``+-max_pos``).
    Sub-envs of a vector env reset with equal seeds share their start state.

    ## Episode End
    Termination: only when ``episodic`` and a state component leaves ``+-max_pos`` (the
    non-episodic task clips the state to ``+-max_pos`` instead). Truncation: after 50 steps,
    the registry's time limit. The optimality methods use :attr:`horizon`: the vector env's is
    its ``max_episode_steps``; the single env's is 50 whatever its time limit, which
    Gymnasium's ``TimeLimit`` wrapper applies out of the env's sight: for
    ``gym.make(id, max_episode_steps=n)`` pass ``horizon=env.spec.max_episode_steps`` (or set
    ``env.unwrapped.horizon``). ``ps_solvers.optimize`` uses its episodes' horizon.

    ## Arguments
    | Argument | Default | Meaning |
    |---|---|---|
    | ``render_mode`` | None | ``"human"`` or ``"rgb_array"`` (needs pygame-ce), see Rendering |
    | ``dim`` | 3 | state = action dimension of the default system |
    | ``A, B, Q, R`` | None | a custom system (all four; Q PSD, R PD, symmetric, finite) |
    | ``max_pos`` | inf | state bound of the clipping / termination rule |
    | ``max_action`` | inf | action bound (actions are clipped) |
    | ``episodic`` | False | terminate instead of clipping at ``max_pos`` |
    | ``random_init`` | False | x0 ~ U(-3, 3)^d instead of the fixed start |

    The exact returns hold only where no bound acts: :meth:`acting_bound` tells whether one
    acts on the episodes of a gain, :meth:`unknown_optimum` whether J* is this env's optimum.
    Stable-Baselines3 needs a finite ``max_action``; 10 never acts on the optimal controller of
    the default systems (docs/envs.md, LQR optimality).

    ## Rendering
    There is no physical picture: the frame shows one bar per state component (upper half)
    and per component of the last action (lower half), up for positive values. A full state bar
    is ``max_pos``, or where that is infinite the start's extent (3 for ``random_init``, else 10,
    the fixed start); a full action bar is ``max_action``, or where infinite the state's scale.
    Values beyond the scale are drawn as full red bars; each half is labelled with its scale.
    The vector env renders ``"rgb_array"`` only, one frame per sub-env.

    ## Source
    MushroomRL ``LQR`` (Tosatto et al.), as used in accelerated mirror descent policy search.

    ## Version History
    * v0: initial version.

    Example:
        >>> import gymnasium as gym, ps_envs
        >>> env = gym.make("ps_envs/LQR-v0", dim=2)
        >>> env.reset(seed=0)[0]
        array([10., 10.], dtype=float32)
        >>> round(env.unwrapped.optimal_return(), 4)
        -130.6136
    """

    task: LQRTask
    task_class = LQRTask
    horizon: int = LQR_HORIZON
    """Horizon of the optimality methods: 50, the registered ``max_episode_steps``. Not the
    episodes' length: the single env never truncates, and the ``TimeLimit`` wrapper of
    ``gym.make(id, max_episode_steps=n)`` (``env.spec.max_episode_steps``) is invisible to it;
    for another limit pass ``horizon=n`` to the methods or set this attribute."""
    last_action: np.ndarray | None = None
    """The action of the last step as applied (clipped), for rendering; None after a reset
    and when ``render_mode`` is None."""

    def _applied(self, action: np.ndarray | None) -> None:
        """Remembers the applied action when rendering (None: a reset)."""
        self.last_action = action if self.render_mode is not None else None

    def _frame(self) -> np.ndarray:
        """The frame of :class:`ControlEnv`, with the last action drawn as well."""
        assert self.state is not None
        return self.task.draw(self.state, RENDER_SIZE, self.last_action)


class LQRVectorEnv(LQROptimality, ControlVectorEnv):
    """Native batched :class:`LQREnv`; its optimality methods use ``max_episode_steps``."""

    task: LQRTask
    task_class = LQRTask
    last_action: np.ndarray | None = None
    """Each sub-env's last applied (clipped) action, for rendering, ``(num_envs, m)``: NaN rows
    for sub-envs that have not acted since their reset; None before the first reset. Steps
    update it only when ``render_mode`` is set."""

    def _applied(
        self, actions: np.ndarray | None, skipped: np.ndarray | None, started: np.ndarray | None
    ) -> None:
        """Keeps :attr:`last_action`: applied actions (when rendering), NaN for new episodes."""
        if self.last_action is None:
            self.last_action = np.full((self.num_envs, self.task.action_dim), np.nan)
        if actions is not None:
            if self.render_mode is None:
                return
            acted = slice(None) if skipped is None else ~skipped
            self.last_action[acted] = actions[acted]
        if started is not None:
            self.last_action[started] = np.nan

    def _frame(self, i: int) -> np.ndarray:
        """The frame of sub-env ``i``: its state and last action."""
        assert self.state is not None and self.last_action is not None
        return self.task.draw(self.state[i], RENDER_SIZE, self.last_action[i])

    @property
    def horizon(self) -> int:  # type: ignore[override]  # read-only here: max_episode_steps
        """Horizon of the optimality methods: ``max_episode_steps``, the episodes' length.

        50 for an env without a time limit (whose episodes never end unless ``episodic``).
        """
        return LQR_HORIZON if self.max_episode_steps is None else self.max_episode_steps
