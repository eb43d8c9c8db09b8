"""Pole balancing on a cart with three forces (Lagoudakis & Parr 2003), pole dynamics only."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ps_envs.checks import check_number
from ps_envs.core import ControlEnv, ControlVectorEnv
from ps_envs.integrators import DOP853, ExplicitRK, sin_cos
from ps_envs.task import Task, uniform, wrap_angle


@dataclass(frozen=True)
class CartPoleParams:
    """Physical constants of the Lagoudakis & Parr cart-pole."""

    m: float = 2.0  # kg, pole mass
    M: float = 8.0  # kg, cart mass
    l: float = 0.5  # m, pole length  # noqa: E741
    g: float = 9.8  # m/s^2
    dt: float = 0.1  # s, one env step
    force: float = 50.0  # N, magnitude of the pushing force of actions 0 and 2
    substeps: int = 2  # DOP853 steps per env step (accuracy: docs/envs.md, Integration)

    @property
    def alpha(self) -> float:
        """``1 / (m + M)`` (1/kg)."""
        return 1.0 / (self.m + self.M)


class CartPoleTask(Task):
    """Batched cart-pole; state ``[theta, omega]`` (rad, rad/s; theta wrapped, 0 = upright)."""

    state_dim = 2
    angle_indices = (0,)
    render_fps = 10

    def __init__(self, noise: float = 10.0, params: CartPoleParams = CartPoleParams()):
        self.noise = check_number(
            "noise", noise, "a finite number >= 0 (N)", lambda x: 0.0 <= x < math.inf
        )
        self.params = p = params
        self.integrator = ExplicitRK(DOP853, p.dt, p.substeps)
        # omega_dot = (g s - a1 omega^2 s c - alpha c u) / (2l/3 - a1 c^2), a1 = alpha m l / 2;
        # divided through by a1: (G s - c (omega^2 s + ub)) / (K0 - c^2), ub = (alpha / a1) u.
        a1 = p.alpha * p.m * p.l / 2.0
        self._g_a1 = np.array(p.g / a1)  # 0-d arrays: faster ufunc operands than floats
        self._k0_a1 = np.array((2.0 * p.l / 3.0) / a1)
        self._u_scale = p.alpha / a1
        high = np.array([np.pi, np.inf], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Discrete(3)

    start_draws = 1

    def start_state(self, u: np.ndarray) -> np.ndarray:
        """``theta ~ U(-pi/8, pi/8)``, ``omega = 0``."""
        s = np.zeros((len(u), 2))
        s[:, 0] = uniform(u[:, 0], -np.pi / 8, np.pi / 8)
        return s

    def rhs(self, z: np.ndarray, out: np.ndarray, ub: np.ndarray) -> None:
        """``d[theta, omega]/dt`` for ``z`` of shape ``(2, n)``; ``ub = (alpha/a1) u`` (n,)."""
        mul, add, sub = np.multiply, np.add, np.subtract  # positional out: fewest temporaries
        th, om = z[0], z[1]
        s, c = sin_cos(th)
        np.copyto(out[0], om)
        t = mul(om, om)
        mul(t, s, t)
        add(t, ub, t)
        mul(t, c, t)  # c (omega^2 s + ub)
        mul(s, self._g_a1, s)
        sub(s, t, s)  # numerator
        mul(c, c, c)
        sub(self._k0_a1, c, c)  # denominator
        np.divide(s, c, out[1])

    def advance(self, state: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Integrates the ODE over ``dt`` with the force (N, shape ``(n,)``) held constant.

        Returns the ``(n, 2)`` states at the end of the step, theta NOT wrapped.
        """
        ub = self._u_scale * np.asarray(force, dtype=np.float64)
        return self.integrator(self.rhs, state, ub)

    @property
    def noise_draws(self) -> int:
        """1 (the force noise), or 0 if ``noise == 0``."""
        return 1 if self.noise > 0 else 0

    def step_noise(self, u: np.ndarray) -> np.ndarray:
        """The force noise ``U(-noise, noise)`` N, one per env, shape ``(n,)``."""
        return uniform(u[:, 0], -self.noise, self.noise)

    def transition(self, state, action, noise):
        """Force ``(a - 1) 50 N`` plus the drawn noise (if any), then the ODE."""
        force = (action - 1) * self.params.force
        if noise is not None:
            force = force + noise
        new = self.advance(state, force)
        # |theta| > pi/2 on the unwrapped angle: also catches a pole that spun past the bottom.
        terminated = np.abs(new[:, 0]) > np.pi / 2
        new[:, 0] = wrap_angle(new[:, 0])
        return new, np.where(terminated, -1.0, 0.0), terminated

    def observe(self, state):
        """The state ``[theta, omega]`` as float32."""
        return state.astype(np.float32)

    def draw(self, state, size):
        """A pole on a cart (the cart does not move: its position is not modelled)."""
        from ps_envs.rendering import draw_cartpole

        return draw_cartpole(state, size)


class CartPoleEnv(ControlEnv):
    """Three-action pole balancing (``ps_envs/CartPole-v0``), pole only.

    ## Description
    The inverted pendulum on a cart of Lagoudakis & Parr (2003): a pole hinged on a cart must be
    kept upright (theta = 0) by pushing the cart left or right, under uniform force noise. Only
    the pole is modelled (no cart position or velocity, no track limits).

    ## Action Space
    ``Discrete(3)``; the nominal force is held constant over the step, plus noise:

    | Num | Action | Force (N) |
    |-----|--------|-----------|
    | 0   | push left  | -50 + noise |
    | 1   | no push    |   0 + noise |
    | 2   | push right | +50 + noise |

    The noise is U(-noise, noise) N (default noise = 10), one draw per env and step from the
    env's generator (``self.np_random``), drawn ``ps_envs.streams.NOISE_BLOCK`` steps at a time
    (at reset and when used up); with ``noise=0`` nothing is drawn. Sub-envs of a vector env
    reset with equal seeds share their start state and noise (common random numbers).

    ## Observation Space
    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0   | pole angle theta, wrapped to (-pi, pi], 0 = upright | -pi | pi | rad |
    | 1   | pole angular velocity omega (not clipped) | -inf | inf | rad/s |

    The observation is the float64 state ``env.unwrapped.state`` as float32.

    ## Rewards
    -1 on the step that ends the episode (the pole fell), else 0; range [-1, 0]. Dynamics, with
    m = 2 kg, M = 8 kg, l = 0.5 m, g = 9.8 m/s^2, alpha = 1 / (m + M), dt = 0.1 s:
    ``omega_dot = (g sin(theta) - alpha m (l/2) omega^2 sin(2 theta)/2 - alpha cos(theta) u) /
    (2l/3 - alpha m (l/2) cos^2(theta))``, ``theta_dot = omega``, integrated over the step with
    two DOP853 steps (to within 1e-6 of ``scipy.integrate.solve_ivp`` at tolerance 1e-12, see
    docs/envs.md).

    ## Starting State
    theta ~ U(-pi/8, pi/8), omega = 0. ``reset(options={"state": [theta, omega]})`` sets an
    exact state (theta wrapped).

    ## Episode End
    * Termination: |theta| > pi/2 after the step (the pole is below horizontal). The test uses
      the angle before wrapping, which differs from the wrapped one only if the pole turns by more
      than half a revolution in one step.
    * Truncation: after 300 steps (the registry's time limit).

    ## Arguments
    | Argument | Default | Meaning |
    |---|---|---|
    | ``render_mode`` | None | ``"human"`` or ``"rgb_array"`` (needs pygame-ce) |
    | ``noise`` | 10.0 | half-width (N) of the uniform force noise; 0 disables it |

    ## Source
    M. G. Lagoudakis and R. Parr, "Least-Squares Policy Iteration", JMLR 4, 2003 (the inverted
    pendulum experiment).
    Integration here: two fixed DOP853 steps per 0.1 s env step (see ``ps_envs.integrators``).

    ## Version History
    * v0: initial version.

    Example:
        >>> import gymnasium as gym, ps_envs
        >>> env = gym.make("ps_envs/CartPole-v0", noise=0.0)
        >>> env.reset(seed=0, options={"state": [0.0, 0.0]})[0]
        array([0., 0.], dtype=float32)
        >>> env.step(1)[:3]
        (array([0., 0.], dtype=float32), 0.0, False)
    """

    task_class = CartPoleTask


class CartPoleVectorEnv(ControlVectorEnv):
    """Native batched :class:`CartPoleEnv` (each sub-env's noise from its own generator)."""

    task_class = CartPoleTask
