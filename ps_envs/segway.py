"""Segway (two-wheeled inverted pendulum) balancing, after X. Jia (2015)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ps_envs.checks import check_bool
from ps_envs.core import ControlEnv, ControlVectorEnv
from ps_envs.integrators import DOP853, ExplicitRK, sin_cos
from ps_envs.task import Task, uniform, wrap_angle


@dataclass(frozen=True)
class SegwayParams:
    """Physical constants of the segway of X. Jia (2015)."""

    Mr: float = 0.6  # kg, wheel mass
    Mp: float = 2.55  # kg, body (pendulum) mass
    Ip: float = 0.026  # kg m^2, body moment of inertia
    Ir: float = 9.08e-4  # kg m^2, wheel moment of inertia
    l: float = 0.138  # m, distance from the wheel axis to the body's centre of mass  # noqa: E741
    r: float = 0.055  # m, wheel radius
    g: float = 9.81  # m/s^2
    dt: float = 0.01  # s, one env step
    max_torque: float = 5.0  # N m
    substeps: int = 1  # DOP853 steps per env step (accuracy: docs/envs.md, Integration)


class SegwayTask(Task):
    """Batched segway; state ``[alpha, omega_p, omega_r]`` (rad, rad/s, rad/s; 0 = upright)."""

    state_dim = 3
    angle_indices = (0,)
    render_fps = 100

    def __init__(self, random_start: bool = False, params: SegwayParams = SegwayParams()):
        self.random_start = check_bool("random_start", random_start)
        self.params = p = params
        self.integrator = ExplicitRK(DOP853, p.dt, p.substeps)
        # With P = Mp r l (so h2 = P cos(alpha)), E = h2, A1 = P sin(alpha) omega_p^2 + u and
        # A2 = u - g l Mp sin(alpha), the formulas of SegwayEnv's Rewards section are
        # omega_p_dot = -(E A1 + h1 A2) / D and omega_r_dot = (h3 A1 + E A2) / D, D = h1 h3 - E^2.
        # (0-d arrays: faster ufunc operands than Python floats)
        self._P = np.array(p.Mp * p.r * p.l)
        self._h1 = np.array((p.Mr + p.Mp) * p.r**2 + p.Ir)
        self._h3 = np.array(p.l**2 * p.Mp + p.Ip)
        self._glm = np.array(p.g * p.l * p.Mp)
        self._h1h3 = self._h1 * self._h3
        self._one = np.array(1.0)
        high = np.array([np.pi, np.inf, np.inf], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Box(-p.max_torque, p.max_torque, shape=(1,), dtype=np.float32)

    @property
    def start_draws(self) -> int:
        """1 (alpha) with ``random_start``, else 0."""
        return 1 if self.random_start else 0

    def start_state(self, u: np.ndarray) -> np.ndarray:
        """``[-pi/8, 0, 0]``, or with ``random_start`` ``alpha ~ U(-pi/2, pi/2)``, rates 0."""
        s = np.zeros((len(u), 3))
        if self.random_start:
            s[:, 0] = uniform(u[:, 0], -np.pi / 2, np.pi / 2)
        else:
            s[:, 0] = -np.pi / 8
        return s

    def rhs(self, z: np.ndarray, out: np.ndarray, u: np.ndarray) -> None:
        """``d[alpha, omega_p, omega_r]/dt`` for ``z`` of shape ``(3, n)``; torque ``u`` (n,)."""
        mul, add, sub = np.multiply, np.add, np.subtract  # positional out: fewest temporaries
        wp = z[1]
        s, e = sin_cos(z[0])
        mul(e, self._P, e)  # E = h2
        np.copyto(out[0], wp)
        a1 = mul(wp, wp)
        mul(a1, s, a1)
        mul(a1, self._P, a1)
        add(a1, u, a1)  # A1
        mul(s, self._glm, s)
        a2 = sub(u, s, s)  # A2
        dinv = mul(e, e)
        sub(self._h1h3, dinv, dinv)
        np.divide(self._one, dinv, dinv)  # 1 / D
        p = mul(a1, e, out[1])
        mul(a2, self._h1, out[2])
        add(p, out[2], p)
        mul(p, dinv, p)
        np.negative(p, p)  # omega_p_dot
        r = mul(a1, self._h3, out[2])
        mul(e, a2, e)
        add(r, e, r)
        mul(r, dinv, r)  # omega_r_dot

    def advance(self, state: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Integrates the ODE over ``dt`` with the torque (N m, ``(n,)``) held constant.

        Returns the ``(n, 3)`` states at the end of the step, alpha NOT wrapped.
        """
        return self.integrator(self.rhs, state, np.asarray(torque, dtype=np.float64))

    def transition(self, state, action, noise):
        """Integrates with the clipped torque, then applies the reward and termination rules."""
        new = self.advance(state, action[:, 0])
        alpha = new[:, 0]
        # |alpha| > pi/2 on the unwrapped angle: also catches a body that spun past the bottom.
        terminated = np.abs(alpha) > np.pi / 2
        reward = -(3.0 * alpha**2 + 0.1 * new[:, 1] ** 2 + 0.1 * new[:, 2] ** 2)
        reward[terminated] = -10000.0
        new[:, 0] = wrap_angle(alpha)
        return new, reward, terminated

    def observe(self, state):
        """The state ``[alpha, omega_p, omega_r]`` as float32."""
        return state.astype(np.float32)

    def draw(self, state, size):
        """A wheel and a body leaning by alpha."""
        from ps_envs.rendering import draw_segway

        return draw_segway(state, size)


class SegwayEnv(ControlEnv):
    """Segway balancing (``ps_envs/Segway-v0``).

    ## Description
    A two-wheeled inverted pendulum (Jia 2015): a body on a wheel axle must be balanced upright
    (pitch alpha = 0) with a motor torque between body and wheels, while keeping the pitch rate
    and the wheel velocity small.

    ## Action Space
    | Num | Action | Min | Max |
    |-----|--------|-----|-----|
    | 0   | torque u (N m), clipped to the bounds, held constant over the step | -5.0 | 5.0 |

    ## Observation Space
    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0   | pitch alpha, wrapped to (-pi, pi], 0 = upright | -pi | pi | rad |
    | 1   | pitch rate omega_p | -inf | inf | rad/s |
    | 2   | wheel velocity omega_r | -inf | inf | rad/s |

    The observation is the float64 state ``env.unwrapped.state`` as float32.

    ## Rewards
    ``-(3 alpha^2 + 0.1 omega_p^2 + 0.1 omega_r^2)`` on the state after the step, or -10000 on
    the step that ends the episode; so in ``(-inf, 0]``. Dynamics (Mr = 0.6 kg, Mp = 2.55 kg,
    Ip = 0.026 kg m^2, Ir = 9.08e-4 kg m^2, l = 0.138 m, r = 0.055 m, g = 9.81 m/s^2, dt = 0.01 s),
    with h1 = (Mr + Mp) r^2 + Ir, h2 = Mp r l cos(alpha), h3 = l^2 Mp + Ip, D = h1 h3 - h2^2:
    ``alpha_dot = omega_p``,
    ``omega_p_dot = -(h2 l Mp r sin(alpha) omega_p^2 - g h1 l Mp sin(alpha) + (h2 + h1) u) / D``,
    ``omega_r_dot = (h3 l Mp r sin(alpha) omega_p^2 - g h2 l Mp sin(alpha) + (h3 + h2) u) / D``,
    integrated over the step with one DOP853 step (to within 1e-6 of
    ``scipy.integrate.solve_ivp`` at tolerance 1e-12, see docs/envs.md).

    ## Starting State
    ``[-pi/8, 0, 0]``; with ``random_start=True`` alpha ~ U(-pi/2, pi/2) and zero rates.
    ``reset(options={"state": [alpha, omega_p, omega_r]})`` sets an exact state (alpha wrapped).

    ## Episode End
    * Termination: |alpha| > pi/2 after the step (the body fell), with reward -10000. The test
      uses the angle before wrapping, which differs from the wrapped one only if the body turns
      by more than half a revolution in one step.
    * Truncation: after 300 steps (the registry's time limit).

    ## Arguments
    | Argument | Default | Meaning |
    |---|---|---|
    | ``render_mode`` | None | ``"human"`` or ``"rgb_array"`` (needs pygame-ce) |
    | ``random_start`` | False | draw the start pitch from U(-pi/2, pi/2) |

    ## Source
    X. Jia, "Deep Learning for Actor-Critic Reinforcement Learning", 2015, as implemented by
    MushroomRL's ``Segway`` (same constants, dynamics, reward and start). Deviations from
    MushroomRL: its declared pitch bounds have low > high (here valid ones); it integrates with
    ``odeint`` and terminates on the wrapped angle (here one DOP853 step, unwrapped angle).

    ## Version History
    * v0: initial version.

    Example:
        >>> import gymnasium as gym, ps_envs
        >>> env = gym.make("ps_envs/Segway-v0")
        >>> env.reset(seed=0)[0]
        array([-0.3926991,  0.       ,  0.       ], dtype=float32)
    """

    task_class = SegwayTask


class SegwayVectorEnv(ControlVectorEnv):
    """Native batched :class:`SegwayEnv` (``random_start=True`` for a random start pitch)."""

    task_class = SegwayTask
