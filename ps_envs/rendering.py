"""Offscreen drawing of the tasks' states as RGB frames, with pygame-ce (the ``render`` extra).

Every ``draw_*`` function returns a fresh ``(size, size, 3)`` uint8 RGB array drawn on an
offscreen ``pygame.Surface`` (no window or display needed). pygame is imported only inside these
functions; without it they raise :class:`gymnasium.error.DependencyNotInstalled`. Drawing uses
world coordinates with y pointing up; theta = 0 is upright everywhere.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from ps_envs.checks import shown

__all__ = ["draw_cartpole", "draw_lqr", "draw_pendulum", "draw_segway", "draw_ship"]

WHITE = (255, 255, 255)
BLACK = (0, 0, 0)
ROD = (204, 77, 77)  # Gymnasium's pendulum red
POLE = (202, 152, 101)  # Gymnasium's cart-pole pole
AXLE = (129, 132, 203)
WATER = (215, 232, 250)
GATE = (0, 160, 0)
SHIP = (30, 30, 120)
GRID = (170, 170, 170)
STATE_BAR = AXLE
ACTION_BAR = POLE
OFF_SCALE = ROD  # a bar clipped at the edge of its scale


def _pygame():
    """Imports pygame-ce, or raises DependencyNotInstalled with the install command."""
    try:
        import pygame
        from pygame import gfxdraw
    except ImportError as e:
        raise DependencyNotInstalled(
            "rendering needs pygame-ce, which is not installed: run "
            '`pip install "policy-search-gym[render]"`'
        ) from e
    return pygame, gfxdraw


class Window:
    """Shows frames in a pygame window at ``fps`` frames per second ("human" render mode)."""

    def __init__(self, fps: int):
        self.fps = fps
        self.window: Any = None  # pygame.Surface once shown
        self.clock: Any = None  # pygame.time.Clock once shown

    def show(self, frame: np.ndarray) -> None:
        """Displays an ``(h, w, 3)`` uint8 frame, opening the window on first use."""
        pygame, _ = _pygame()
        if self.window is None:
            pygame.display.init()
            self.window = pygame.display.set_mode(frame.shape[1::-1])
            self.clock = pygame.time.Clock()
        surf = pygame.surfarray.make_surface(np.transpose(frame, (1, 0, 2)))
        self.window.blit(surf, (0, 0))
        pygame.event.pump()
        pygame.display.flip()
        self.clock.tick(self.fps)

    def close(self) -> None:
        """Closes the window."""
        if self.window is not None:
            _pygame()[0].display.quit()
            self.window = None


class _Canvas:
    """A white square surface showing the world square ``center +- half`` (y up)."""

    def __init__(self, size: int, center: tuple[float, float], half: float):
        pygame, gfxdraw = _pygame()
        if not isinstance(size, (int, np.integer)) or size < 1:
            raise ValueError(f"size must be a positive integer (pixels), got {shown(size)}")
        self.pygame, self.gfx, self.size = pygame, gfxdraw, int(size)
        self.surf = pygame.Surface((self.size, self.size))
        self.surf.fill(WHITE)
        self.center, self.scale = center, self.size / (2.0 * half)

    def px(self, x: float, y: float) -> tuple[float, float]:
        """Pixel coordinates of a world point."""
        h = self.size / 2.0
        return (h + (x - self.center[0]) * self.scale, h - (y - self.center[1]) * self.scale)

    def polygon(self, points: list[tuple[float, float]], color: tuple[int, int, int]) -> None:
        """A filled, anti-aliased polygon through world points."""
        pts = [self.px(x, y) for x, y in points]
        self.gfx.aapolygon(self.surf, pts, color)
        self.gfx.filled_polygon(self.surf, pts, color)

    def rod(self, p0, p1, width: float, color) -> None:
        """A bar of the given world width from ``p0`` to ``p1``."""
        (x0, y0), (x1, y1) = p0, p1
        n = math.hypot(x1 - x0, y1 - y0) or 1.0
        ox, oy = -(y1 - y0) / n * width / 2, (x1 - x0) / n * width / 2
        corners = [(x0 + ox, y0 + oy), (x1 + ox, y1 + oy), (x1 - ox, y1 - oy), (x0 - ox, y0 - oy)]
        self.polygon(corners, color)

    def circle(self, x: float, y: float, radius: float, color, filled: bool = True) -> None:
        """A circle of world radius ``radius`` (at least one pixel)."""
        cx, cy = (int(round(c)) for c in self.px(x, y))
        rad = max(1, int(round(radius * self.scale)))
        self.gfx.aacircle(self.surf, cx, cy, rad, color)
        if filled:
            self.gfx.filled_circle(self.surf, cx, cy, rad, color)

    def line(self, p0, p1, color, width: int = 1) -> None:
        """A straight line of ``width`` pixels between world points."""
        self.pygame.draw.line(self.surf, color, self.px(*p0), self.px(*p1), width)

    def text(self, x: float, y: float, message: str, pixels: int, centered: bool = False) -> None:
        """Black text ``pixels`` high below a world point: its top-left or top-middle corner."""
        if not self.pygame.font.get_init():
            self.pygame.font.init()
        font = self.pygame.font.Font(None, max(1, int(pixels)))
        image = font.render(message, True, BLACK)
        px, py = self.px(x, y)
        self.surf.blit(image, (px - image.get_width() / 2 if centered else px, py))

    def frame(self) -> np.ndarray:
        """The picture as a ``(size, size, 3)`` uint8 array (rows top to bottom)."""
        pixels = self.pygame.surfarray.array3d(self.surf)  # indexed [x, y]
        return np.ascontiguousarray(np.transpose(pixels, (1, 0, 2)))


def draw_pendulum(state: np.ndarray, size: int) -> np.ndarray:
    """Draws a pendulum as Gymnasium's ``Pendulum-v1`` does (without its torque arrow image).

    Args:
        state: ``[theta, theta_dot]``; the rod points up at theta = 0, theta > 0 turns it
            counter-clockwise.
        size: frame side in pixels.

    Returns:
        A ``(size, size, 3)`` uint8 RGB frame.

    Raises:
        DependencyNotInstalled: pygame-ce is missing.
    """
    c = _Canvas(size, (0.0, 0.0), 2.2)
    th = float(state[0])
    tip = (-math.sin(th), math.cos(th))
    c.rod((0.0, 0.0), tip, 0.2, ROD)
    c.circle(0.0, 0.0, 0.1, ROD)
    c.circle(*tip, 0.1, ROD)
    c.circle(0.0, 0.0, 0.05, BLACK)
    return c.frame()


def draw_cartpole(state: np.ndarray, size: int) -> np.ndarray:
    """Draws a pole hinged on a fixed cart (the cart's position is not part of the state).

    Args:
        state: ``[theta, omega]``; the pole is upright at theta = 0 and leans to the right
            (+x) for theta > 0, as in Gymnasium's ``CartPole``.
        size: frame side in pixels.

    Returns:
        A ``(size, size, 3)`` uint8 RGB frame.

    Raises:
        DependencyNotInstalled: pygame-ce is missing.
    """
    c = _Canvas(size, (0.0, 0.0), 1.2)
    th = float(state[0])
    c.line((-1.2, -0.5), (1.2, -0.5), BLACK)  # track
    c.polygon([(-0.3, -0.5), (0.3, -0.5), (0.3, -0.2), (-0.3, -0.2)], BLACK)  # cart
    pivot = (0.0, -0.2)
    c.rod(pivot, (0.9 * math.sin(th), -0.2 + 0.9 * math.cos(th)), 0.08, POLE)
    c.circle(*pivot, 0.04, AXLE)
    return c.frame()


def draw_ship(
    state: np.ndarray,
    size: int,
    field: float,
    gate: tuple[tuple[float, float], tuple[float, float]],
) -> np.ndarray:
    """Draws the square field, the gate and the ship (a triangle pointing along its heading).

    Args:
        state: ``[x, y, theta, theta_dot]``; theta is the heading from the +x axis.
        size: frame side in pixels.
        field: side of the field ``[0, field]^2`` (m).
        gate: the gate's end points ``((x1, y1), (x2, y2))`` (m).

    Returns:
        A ``(size, size, 3)`` uint8 RGB frame.

    Raises:
        DependencyNotInstalled: pygame-ce is missing.
    """
    c = _Canvas(size, (field / 2, field / 2), 0.55 * field)
    corners = [(0.0, 0.0), (field, 0.0), (field, field), (0.0, field)]
    c.polygon(corners, WATER)
    for i in range(4):
        c.line(corners[i], corners[(i + 1) % 4], BLACK)
    c.line(gate[0], gate[1], GATE, max(2, size // 100))
    x, y, th = float(state[0]), float(state[1]), float(state[2])
    ln = 0.04 * field  # ship length in world units
    hx, hy, nx, ny = math.cos(th), math.sin(th), -math.sin(th), math.cos(th)
    nose = (x + ln * hx, y + ln * hy)
    back = (x - 0.5 * ln * hx, y - 0.5 * ln * hy)
    w = 0.35 * ln
    port, starboard = (back[0] + w * nx, back[1] + w * ny), (back[0] - w * nx, back[1] - w * ny)
    c.polygon([nose, port, starboard], SHIP)
    return c.frame()


def draw_segway(state: np.ndarray, size: int) -> np.ndarray:
    """Draws a wheel with a pitched body, and a bar for the wheel velocity.

    Args:
        state: ``[alpha, omega_p, omega_r]``; the body is upright at alpha = 0 and leans to the
            right (+x) for alpha > 0; the bar under the wheel has length ``omega_r / 50``
            (clipped to one) of its full scale, to the right for omega_r > 0.
        size: frame side in pixels.

    Returns:
        A ``(size, size, 3)`` uint8 RGB frame.

    Raises:
        DependencyNotInstalled: pygame-ce is missing.
    """
    c = _Canvas(size, (0.0, 0.0), 0.4)  # m: wheel radius 0.055, body to 2 l = 0.276
    alpha, omega_r = float(state[0]), float(state[2])
    hub, radius = (0.0, -0.15), 0.055
    c.line((-0.4, hub[1] - radius), (0.4, hub[1] - radius), BLACK)  # ground
    top = (hub[0] + 0.276 * math.sin(alpha), hub[1] + 0.276 * math.cos(alpha))
    c.rod(hub, top, 0.05, POLE)
    c.circle(*hub, radius, BLACK)
    c.circle(*hub, 0.3 * radius, AXLE)
    bar = 0.3 * float(np.clip(omega_r / 50.0, -1.0, 1.0))
    if bar != 0.0:
        c.rod((0.0, -0.3), (bar, -0.3), 0.02, AXLE)
    return c.frame()


def draw_lqr(
    state: np.ndarray,
    action: np.ndarray | None,
    size: int,
    state_scale: float,
    action_scale: float,
) -> np.ndarray:
    """Draws the state components and the last action as bars (the LQR has no physical picture).

    The upper half shows one bar per state component x_i, the lower half one per action
    component u_j, each from its panel's zero line, up for positive values; a full-height bar
    (the grey lines) is ``+-state_scale`` or ``+-action_scale``. A value beyond its scale is
    drawn clipped to the full height, in red. Each panel is labelled with its scale.

    Args:
        state: ``(d,)`` state x.
        action: ``(m,)`` last action u, or None (or NaN) when no action was taken since the
            reset: the lower panel then shows no bars.
        size: frame side in pixels.
        state_scale: the value of a full-height state bar (> 0).
        action_scale: the value of a full-height action bar (> 0).

    Returns:
        A ``(size, size, 3)`` uint8 RGB frame.

    Raises:
        DependencyNotInstalled: pygame-ce is missing.
    """
    c = _Canvas(size, (0.0, 0.0), 1.0)
    x = np.asarray(state, dtype=np.float64).reshape(-1)
    u = None if action is None else np.asarray(action, dtype=np.float64).reshape(-1)
    if u is not None and not np.all(np.isfinite(u)):
        u = None
    _bar_panel(c, x, 0.45, state_scale, STATE_BAR, f"state x (full bar: ±{state_scale:g})")
    label = f"last action u (full bar: ±{action_scale:g})" if u is not None else "no action yet"
    _bar_panel(c, u, -0.5, action_scale, ACTION_BAR, label)
    return c.frame()


def _bar_panel(
    c: _Canvas, values: np.ndarray | None, zero: float, scale: float, color, label: str
) -> None:
    """One row of bars around the zero line at height ``zero`` (full height 0.35 world units).

    The bars are numbered from 1 under the panel while there is room for the numbers.
    """
    half = 0.35
    c.text(-0.95, zero + half + 0.12, label, c.size // 22)
    for level in (zero - half, zero + half):
        c.line((-0.9, level), (0.9, level), GRID)
    c.line((-0.9, zero), (0.9, zero), BLACK)
    if values is None or len(values) == 0:
        return
    slot = 1.8 / len(values)
    if len(values) <= 20:
        for i in range(len(values)):
            c.text(-0.9 + (i + 0.5) * slot, zero - half - 0.015, str(i + 1), c.size // 30, True)
    for i, v in enumerate(values):
        ratio = v / scale
        off = not abs(ratio) <= 1.0  # beyond the scale, inf or NaN (an overflowed state)
        height = half * (math.copysign(1.0, ratio) if off else ratio)
        if height == 0.0:
            continue
        mid = -0.9 + (i + 0.5) * slot
        w = 0.3 * slot
        corners = [
            (mid - w, zero),
            (mid + w, zero),
            (mid + w, zero + height),
            (mid - w, zero + height),
        ]
        c.polygon(corners, OFF_SCALE if off else color)
