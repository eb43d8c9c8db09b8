"""Ship steering (Ghavamzadeh & Mahadevan 2003): steer a ship at constant speed through a gate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ps_envs.checks import check_bool, shown
from ps_envs.core import ControlEnv, ControlVectorEnv
from ps_envs.task import Task, uniform, wrap_angle

Point = tuple  # (x, y): floats or broadcastable arrays


def segments_intersect(p1: Point, p2: Point, q1: Point, q2: Point) -> np.ndarray:
    """Whether segments ``p1-p2`` and ``q1-q2`` share a point (inclusive), vectorized.

    Touching (an endpoint on the other segment) counts, collinear overlapping segments
    intersect, collinear disjoint or parallel ones do not; a zero-length segment is a point.
    The test is orientation signs plus a bounding-box overlap check, which settles the
    collinear cases.

    Args:
        p1: ``(x, y)`` start of the first segments; each coordinate a float or an array.
        p2: ``(x, y)`` end of the first segments.
        q1: ``(x, y)`` start of the second segments.
        q2: ``(x, y)`` end of the second segments.

    Returns:
        A bool array of the broadcast shape of all coordinates.
    """
    (ax, ay), (bx, by), (cx, cy), (dx, dy) = p1, p2, q1, q2
    gx, gy, sx, sy = dx - cx, dy - cy, bx - ax, by - ay
    o1 = np.sign(gx * (ay - cy) - gy * (ax - cx))  # side of p1 w.r.t. line q
    o2 = np.sign(gx * (by - cy) - gy * (bx - cx))  # side of p2 w.r.t. line q
    o3 = np.sign(sx * (cy - ay) - sy * (cx - ax))  # side of q1 w.r.t. line p
    o4 = np.sign(sx * (dy - ay) - sy * (dx - ax))  # side of q2 w.r.t. line p
    return (o1 * o2 <= 0) & (o3 * o4 <= 0) & _overlap(ax, bx, cx, dx) & _overlap(ay, by, cy, dy)


def _overlap(a, b, c, d):
    """Whether the intervals spanned by ``a, b`` and by ``c, d`` overlap (inclusive)."""
    return np.maximum(np.minimum(a, b), np.minimum(c, d)) <= np.minimum(
        np.maximum(a, b), np.maximum(c, d)
    )


@dataclass(frozen=True)
class ShipSteeringParams:
    """Constants of the ship steering task; the defaults are the small field."""

    field: float = 150.0  # m, the field is the square [0, field]^2
    gate: tuple[tuple[float, float], tuple[float, float]] = ((100.0, 120.0), (120.0, 100.0))  # m
    speed: float = 3.0  # m/s, constant forward speed v
    time_constant: float = 5.0  # s, T of the turning-rate response
    dt: float = 0.2  # s, one explicit Euler sub-step
    n_substeps: int = 3  # Euler sub-steps per env step
    max_turn_rate: float = np.pi / 12  # rad/s, bound of the desired turning rate r
    random_start: bool = False  # start uniformly over the field instead of [0, 0, pi/2, 0]
    reward_step: float = -1.0  # per step inside the field
    reward_exit: float = -100.0  # when the ship leaves the field
    reward_gate: float = 0.0  # when the ship passes the gate

    def __post_init__(self):
        if not 0.0 < self.dt < self.time_constant:
            # dt / T < 1 keeps theta_dot a convex combination of itself and r (bounded by r's bound)
            raise ValueError(
                f"need 0 < dt < time_constant, got dt={self.dt}, T={self.time_constant}"
            )


LARGE_FIELD = ShipSteeringParams(
    field=1000.0, gate=((350.0, 400.0), (450.0, 400.0)), random_start=True
)
"""The large variant (``small=False``): field 1000, gate (350, 400)-(450, 400), random start."""

_NAMES = ("x", "y", "theta", "theta_dot")


class ShipSteeringTask(Task):
    """Batched ship steering; state ``[x, y, theta, theta_dot]`` (m, m, rad, rad/s)."""

    state_dim = 4
    angle_indices = (2,)
    render_fps = 30

    def __init__(self, small: bool = True, params: ShipSteeringParams | None = None):
        small = check_bool("small", small)
        if params is None:
            params = ShipSteeringParams() if small else LARGE_FIELD
        self.params = params
        p = self.params
        self.action_space = spaces.Box(
            -p.max_turn_rate, p.max_turn_rate, shape=(1,), dtype=np.float32
        )
        (cx, cy), (dx, dy) = p.gate
        m = 2.0 * p.speed * p.dt  # > the length of one sub-step's move, a margin for rounding
        self._gate_box = (min(cx, dx) - m, max(cx, dx) + m, min(cy, dy) - m, max(cy, dy) + m)
        w = float(self.action_space.high[0])  # float32 bound: |theta_dot| <= |r| <= w
        self._low = np.array([0.0, 0.0, -np.pi, -w])
        self._high = np.array([p.field, p.field, np.pi, w])
        # float32(pi) > pi and float32(w) == w, so the float32 box holds every observation
        self.observation_space = spaces.Box(
            self._low.astype(np.float32), self._high.astype(np.float32), dtype=np.float32
        )

    @property
    def start_draws(self) -> int:
        """3 (x, y, theta) with ``random_start``, else 0."""
        return 3 if self.params.random_start else 0

    def start_state(self, u: np.ndarray) -> np.ndarray:
        """``[0, 0, pi/2, 0]``; random start: x, y ~ U(0, F), theta ~ U(-pi, pi), theta_dot 0."""
        p = self.params
        if not p.random_start:
            return np.tile([0.0, 0.0, np.pi / 2, 0.0], (len(u), 1))
        s = np.zeros((len(u), 4))
        s[:, :3] = uniform(u, np.array([0.0, 0.0, -np.pi]), np.array([p.field, p.field, np.pi]))
        s[:, 2] = wrap_angle(s[:, 2])
        return s

    def transition(self, state, action, noise):
        """Three Euler sub-steps; sub-envs that end in a sub-step stay frozen for the rest."""
        p = self.params
        vdt, k, n = p.speed * p.dt, p.dt / p.time_constant, len(state)
        x, y, th, w = np.array(state.T)  # contiguous rows: faster ufuncs than strided columns
        r = action[:, 0].astype(np.float64)
        reward = np.full(n, p.reward_step)
        done = np.zeros(n, dtype=bool)
        for sub in range(p.n_substeps):
            nx = np.cos(th)
            nx *= vdt
            nx += x  # x + v dt cos(theta)
            ny = np.sin(th)
            ny *= vdt
            ny += y
            nth = wrap_angle(np.add(th, w * p.dt))  # in-range angles stay bit-identical
            nw = np.subtract(r, w)
            nw *= k
            nw += w  # theta_dot + (r - theta_dot) dt / T
            ended = np.flatnonzero(done) if sub else ()
            if len(ended):  # freeze sub-envs that ended in an earlier sub-step
                nx[ended], ny[ended], nth[ended], nw[ended] = (v[ended] for v in (x, y, th, w))
            out = np.minimum(nx, ny) < 0.0
            out |= np.maximum(nx, ny) > p.field
            hit = self._gate_hits(x, y, nx, ny)
            if len(ended):
                out[ended] = hit[ended] = False
            if out.any():
                hit &= ~out
                i = np.flatnonzero(out)
                nx[i], ny[i] = np.clip(nx[i], 0.0, p.field), np.clip(ny[i], 0.0, p.field)
                reward[i] = p.reward_exit
            reward[hit] = p.reward_gate
            done |= out
            done |= hit
            x, y, th, w = nx, ny, nth, nw
        new = np.empty((n, 4))
        new[:, 0], new[:, 1], new[:, 2], new[:, 3] = x, y, th, w
        return new, reward, done

    def _gate_hits(self, x, y, nx, ny):
        """Gate test of the moves ``(x, y) -> (nx, ny)`` (each at most ``v dt`` long).

        Only moves ending within ``2 v dt`` of the gate's bounding box can touch it; the exact
        test runs on those alone (usually none), which keeps the batched step fast. The y band
        is checked first over the batch, the x band only on the rows inside it.
        """
        (cx, cy), (dx, dy) = self.params.gate
        x_lo, x_hi, y_lo, y_hi = self._gate_box
        hit = np.zeros(len(x), dtype=bool)
        near = ny >= y_lo
        near &= ny <= y_hi
        if not near.any():
            return hit
        i = np.flatnonzero(near)
        i = i[(nx[i] >= x_lo) & (nx[i] <= x_hi)]
        if len(i):
            hit[i] = segments_intersect((x[i], y[i]), (nx[i], ny[i]), (cx, cy), (dx, dy))
        return hit

    def observe(self, state):
        """The state itself, as float32."""
        return state.astype(np.float32)

    def check_state(self, state):
        """Rejects states outside the declared bounds (x, y in the field, |theta_dot| <= r max)."""
        bad = (state < self._low) | (state > self._high)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise ValueError(
                f"options['state'] component {_NAMES[col]} = {shown(state[row, col])} is outside "
                f"the allowed range [{shown(self._low[col])}, {shown(self._high[col])}]"
            )
        return state

    def draw(self, state, size):
        """The field, the gate and the ship's position and heading."""
        from ps_envs.rendering import draw_ship

        return draw_ship(state, size, self.params.field, self.params.gate)


class ShipSteeringEnv(ControlEnv):
    """Ship steering through a gate (``ps_envs/ShipSteering-v0``, small field).

    ## Description
    A ship moves at constant speed v = 3 m/s; the action sets its desired turning rate, to which
    the actual rate responds with time constant T = 5 s. The ship must pass through a gate
    without leaving the square field. One env step is 3 explicit Euler sub-steps of dt = 0.2 s,
    each from the sub-step's start values: ``x += v cos(theta) dt``, ``y += v sin(theta) dt``,
    ``theta = wrap(theta + theta_dot dt)``, ``theta_dot += (r - theta_dot) dt / T``.

    ## Action Space
    | Num | Action | Min | Max |
    |-----|--------|-----|-----|
    | 0   | desired turning rate r (rad/s), clipped to the bounds | -pi/12 | pi/12 |

    ## Observation Space
    The state itself, as float32 (F = 150 m, or 1000 m with ``small=False``).

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0   | x           | 0   | F   | m    |
    | 1   | y           | 0   | F   | m    |
    | 2   | theta (heading, from the x axis) | -pi | pi | rad |
    | 3   | theta_dot   | -pi/12 | pi/12 | rad/s |

    The theta_dot bound holds because ``theta_dot' = (1 - dt/T) theta_dot + (dt/T) r`` is a
    convex combination of theta_dot and r when dt/T = 0.04 < 1 (also in floating point: the
    rounded result lies between the two).

    ## Rewards
    After each sub-step: if the ship is strictly outside ``[0, F]^2``, x and y are clipped into
    the field, the reward is -100 and the episode terminates; else if the segment from the old
    to the new position touches the gate (inclusive test), the reward is 0 and the episode
    terminates; else the reward is -1 and the next sub-step follows. An env step returns the
    reward of its last sub-step (-1 for an ordinary step), so rewards are in {-100, -1, 0}.
    A ship that ends its episode in sub-step 1 or 2 does not move in the remaining ones.

    ## Starting State
    ``[0, 0, pi/2, 0]`` (on the field's corner, heading along +y; the boundary is inside).
    ``small=False``: x, y ~ U(0, 1000), theta ~ U(-pi, pi), theta_dot = 0 (a choice: the paper
    gives no start distribution for the heading and rate). ``reset(options={"state": s})`` sets
    an exact state (theta wrapped); states outside the observation bounds raise ``ValueError``.

    ## Episode End
    Terminates on leaving the field or passing the gate; truncated after 400 steps by the
    registry's time limit.

    ## Arguments
    | Argument | Default | Meaning |
    |---|---|---|
    | ``render_mode`` | None | ``"human"`` or ``"rgb_array"`` (needs pygame-ce) |
    | ``small`` | True | False: field 1000, gate (350, 400)-(450, 400), random start |

    ## Source
    M. Ghavamzadeh and S. Mahadevan, "Hierarchical policy gradient algorithms", ICML 2003
    (after Miller et al., "Neural Networks for Control", 1990). Deviation: the observation is
    the raw state (no scaling).

    ## Version History
    * v0: initial version.

    Example:
        >>> import gymnasium as gym, ps_envs
        >>> env = gym.make("ps_envs/ShipSteering-v0")
        >>> env.reset(seed=0)[0]
        array([0.       , 0.       , 1.5707964, 0.       ], dtype=float32)
    """

    task_class = ShipSteeringTask


class ShipSteeringVectorEnv(ControlVectorEnv):
    """Native batched :class:`ShipSteeringEnv` (``small=False`` for the large field)."""

    task_class = ShipSteeringTask
