"""Rendering: rgb_array frames, human mode on a dummy display, the missing-pygame error."""

import importlib.util
import math
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import DependencyNotInstalled

import ps_envs  # noqa: F401
from ps_envs import rendering as R
from ps_envs.lqr import LQRVectorEnv

pytest.importorskip("pygame")

# id -> (module, two start states that must look different)
ENVS = {
    "ps_envs/Pendulum-v0": ("ps_envs.pendulum", [0.0, 0.0], [1.0, 0.0]),
    "ps_envs/PendulumFixed-v0": ("ps_envs.pendulum", [0.0, 0.0], [1.0, 0.0]),
    "ps_envs/ShipSteering-v0": ("ps_envs.ship_steering", [10.0, 10.0, 0.0, 0.0], [100.0, 50.0, 1.0, 0.0]),  # noqa: E501
    "ps_envs/CartPole-v0": ("ps_envs.cartpole", [0.0, 0.0], [0.5, 0.0]),
    "ps_envs/Segway-v0": ("ps_envs.segway", [0.0, 0.0, 0.0], [0.5, 0.0, 0.0]),
    "ps_envs/LQR-v0": ("ps_envs.lqr", [0.0, 0.0, 0.0], [5.0, -5.0, 20.0]),
    "ps_envs/LQR3-v0": ("ps_envs.lqr", [0.0, 0.0, 0.0], [1.0, -2.0, 0.5]),
    "ps_envs/LQR5-v0": ("ps_envs.lqr", [0.0] * 5, [1.0, -2.0, 0.5, 0.0, 3.0]),
    "ps_envs/LQR7-v0": ("ps_envs.lqr", [0.0] * 7, [1.0, -2.0, 0.5, 0.0, 3.0, -1.0, 2.0]),
}  # fmt: skip
SMALL_GATE = ((100.0, 120.0), (120.0, 100.0))


def _require(env_id):
    module = ENVS[env_id][0]
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} does not exist yet")


def _is_frame(frame, size=500):
    return frame.shape == (size, size, 3) and frame.dtype == np.uint8


def test_every_registered_id_renders():
    assert set(ENVS) == {k for k in gym.registry if k.startswith("ps_envs/")}


@pytest.mark.parametrize("env_id", ENVS)
def test_rgb_array_frames_follow_the_state(env_id):
    _require(env_id)
    _, a, b = ENVS[env_id]
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    assert _is_frame(env.render())
    env.reset(options={"state": a})
    fa = env.render()
    env.reset(options={"state": b})
    fb = env.render()
    env.reset(options={"state": a})
    assert _is_frame(fa) and _is_frame(fb)
    assert not np.array_equal(fa, fb)
    np.testing.assert_array_equal(env.render(), fa)  # same state, same picture
    env.close()


@pytest.mark.parametrize("env_id", ENVS)
def test_human_mode_on_dummy_display(env_id, monkeypatch):
    _require(env_id)
    import pygame

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gym.make(env_id, render_mode="human")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env.render() is None
    assert pygame.display.get_surface().get_size() == (500, 500)
    env.close()
    assert not pygame.display.get_init()


@pytest.mark.parametrize("env_id", ENVS)
def test_missing_pygame_raises(env_id, monkeypatch):
    _require(env_id)
    monkeypatch.setitem(sys.modules, "pygame", None)  # makes `import pygame` fail
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)  # only render needs pygame
    with pytest.raises(DependencyNotInstalled, match=r'pip install "policy-search-gym\[render\]"'):
        env.render()


@pytest.mark.parametrize("env_id", ENVS)
def test_vector_render_gives_one_frame_per_env(env_id):
    _require(env_id)
    _, a, b = ENVS[env_id]
    venv = gym.make_vec(env_id, num_envs=3, render_mode="rgb_array")
    venv.reset(seed=0, options={"state": np.array([a, b, a])})
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    assert all(_is_frame(f) for f in frames)
    np.testing.assert_array_equal(frames[0], frames[2])
    assert not np.array_equal(frames[0], frames[1])


def _pixels(frame, color):
    """(rows, cols) of the pixels of exactly this color."""
    return np.nonzero(np.all(frame == np.array(color, dtype=np.uint8), axis=-1))


def test_pendulum_rod_points_up_at_zero():
    up, down, left = (R.draw_pendulum(np.array([th, 0.0]), 500) for th in (0.0, np.pi, np.pi / 2))
    rows, cols = _pixels(up, R.ROD)
    assert rows.min() < 200 and rows.max() < 300  # the rod goes up from the pivot (row 250)
    rows, _ = _pixels(down, R.ROD)
    assert rows.min() > 200 and rows.max() > 300
    _, cols = _pixels(left, R.ROD)  # theta > 0 turns counter-clockwise
    assert cols.min() < 200 and cols.max() < 300


def test_cartpole_and_segway_lean_right_for_positive_angle():
    for draw, state, color in [
        (R.draw_cartpole, [0.6, 0.0], R.POLE),
        (R.draw_segway, [0.6, 0.0, 0.0], R.POLE),
    ]:
        for sign in (1.0, -1.0):
            s = np.array(state) * sign
            _, cols = _pixels(draw(s, 500), color)
            right = np.mean(cols > 250)
            assert (right > 0.9) if sign > 0 else (right < 0.1)
    upright = R.draw_cartpole(np.array([0.0, 0.0]), 500)
    _, cols = _pixels(upright, R.POLE)
    assert abs(cols.mean() - 250) < 5


def test_segway_wheel_velocity_bar():
    still = R.draw_segway(np.array([0.0, 0.0, 0.0]), 500)
    fast = R.draw_segway(np.array([0.0, 0.0, 25.0]), 500)
    back = R.draw_segway(np.array([0.0, 0.0, -25.0]), 500)
    bar = slice(400, 500)  # the bar is drawn below the wheel
    assert len(_pixels(still[bar], R.AXLE)[0]) == 0
    assert np.all(_pixels(fast[bar], R.AXLE)[1] >= 249)
    assert np.all(_pixels(back[bar], R.AXLE)[1] <= 251)


@pytest.mark.parametrize("heading", [0.0, 1.0, np.pi / 2, -2.5])
def test_ship_position_and_heading(heading):
    frame = R.draw_ship(np.array([37.5, 112.5, heading, 0.0]), 500, 150.0, SMALL_GATE)
    rows, cols = _pixels(frame, R.SHIP)
    cr, cc = rows.mean(), cols.mean()
    assert cr < 250 and cc < 250  # (F/4, 3F/4): the upper-left quadrant
    far = np.argmax((rows - cr) ** 2 + (cols - cc) ** 2)  # the nose
    angle = math.atan2(-(rows[far] - cr), cols[far] - cc)
    assert abs(math.remainder(angle - heading, 2 * math.pi)) < 0.3
    grows, gcols = _pixels(frame, R.GATE)
    assert grows.mean() < 250 and gcols.mean() > 250  # gate middle (110, 110): upper right


def test_draw_checks_size():
    assert _is_frame(R.draw_pendulum(np.zeros(2), 64), size=64)
    with pytest.raises(ValueError, match="size must be a positive integer"):
        R.draw_pendulum(np.zeros(2), 0)


# ------------------------------------------------------------------------------ LQR bar charts
# draw_lqr's world square is [-1, 1]^2 on 500 px (250 px per unit); the state panel's zero line
# is at y = 0.45 (row 137.5), the action panel's at y = -0.5 (row 375); a full bar is 0.35
# units (87.5 px); bar i of k is centred at x = -0.9 + (i + 1/2) 1.8 / k.
STATE_ZERO_ROW, ACTION_ZERO_ROW, FULL_BAR_PX = 137.5, 375.0, 87.5


def _bar_rows(frame, col, color):
    """(first, last) row of the pixels of exactly this color in one column."""
    rows = np.flatnonzero(np.all(frame[:, col] == np.array(color, dtype=np.uint8), axis=-1))
    return (rows.min(), rows.max()) if len(rows) else None


def test_lqr_state_bars_follow_sign_and_scale():
    frame = R.draw_lqr(np.array([1.5, -3.0, 6.0]), None, 500, 3.0, 1.0)
    # bar centres at x = -0.6, 0, 0.6: columns 100, 250, 400
    top, bottom = _bar_rows(frame, 100, R.STATE_BAR)  # 1.5 / 3: half a bar, upwards
    assert abs(bottom - STATE_ZERO_ROW) <= 2 and abs((bottom - top) - FULL_BAR_PX / 2) <= 2
    top, bottom = _bar_rows(frame, 250, R.STATE_BAR)  # -3 / 3: a full bar, downwards
    assert abs(top - STATE_ZERO_ROW) <= 2 and abs((bottom - top) - FULL_BAR_PX) <= 2
    assert _bar_rows(frame, 400, R.STATE_BAR) is None  # 6 / 3 is beyond the scale: red
    top, bottom = _bar_rows(frame, 400, R.OFF_SCALE)
    assert abs(bottom - STATE_ZERO_ROW) <= 2 and abs((bottom - top) - FULL_BAR_PX) <= 2
    assert len(_pixels(frame, R.ACTION_BAR)[0]) == 0  # no action: no action bars


def test_lqr_action_bars():
    frame = R.draw_lqr(np.zeros(2), np.array([0.5, -2.0]), 500, 1.0, 1.0)
    # action bars centred at x = -0.45, 0.45: columns 137.5, 362.5
    top, bottom = _bar_rows(frame, 137, R.ACTION_BAR)
    assert abs(bottom - ACTION_ZERO_ROW) <= 2 and abs((bottom - top) - FULL_BAR_PX / 2) <= 2
    top, bottom = _bar_rows(frame, 362, R.OFF_SCALE)  # -2 beyond the scale 1: red, downwards
    assert abs(top - ACTION_ZERO_ROW) <= 2 and abs((bottom - top) - FULL_BAR_PX) <= 2
    assert len(_pixels(frame, R.STATE_BAR)[0]) == 0  # a zero state draws no bars
    np.testing.assert_array_equal(
        R.draw_lqr(np.zeros(2), np.array([np.nan, 1.0]), 500, 1.0, 1.0),
        R.draw_lqr(np.zeros(2), None, 500, 1.0, 1.0),
    )


def test_lqr_env_frame_shows_the_clipped_last_action():
    env = gym.make("ps_envs/LQR-v0", dim=2, max_action=1.0, render_mode="rgb_array")
    env.reset(seed=0)
    x0 = env.unwrapped.state.copy()
    np.testing.assert_array_equal(env.render(), R.draw_lqr(x0, None, 500, 10.0, 1.0))
    env.step(np.array([3.0, -0.5]))
    np.testing.assert_array_equal(
        env.render(), R.draw_lqr(x0 + [1.0, -0.5], np.array([1.0, -0.5]), 500, 10.0, 1.0)
    )
    env.reset()
    assert env.unwrapped.last_action is None


@pytest.mark.parametrize(
    ("mode", "second_step_shows_action"),
    [("NextStep", False), ("SameStep", False), ("Disabled", True)],
)
def test_lqr_vector_frames_forget_the_action_at_reset(mode, second_step_shows_action):
    venv = LQRVectorEnv(2, max_episode_steps=1, render_mode="rgb_array", dim=2, autoreset_mode=mode)
    venv.reset(seed=0)
    a = np.array([[1.0, 2.0], [-3.0, 0.5]])
    venv.step(a)  # both episodes end here
    frames = venv.render()
    if mode != "SameStep":  # SameStep resets at once: the new episode has no action yet
        for f, x, u in zip(frames, venv.state, a, strict=True):
            np.testing.assert_array_equal(f, R.draw_lqr(x, u, 500, 10.0, 10.0))
    venv.step(np.zeros((2, 2)))  # NextStep: resets, Disabled: frozen; the action is unused
    for f, x, u in zip(venv.render(), venv.state, a, strict=True):
        expected = R.draw_lqr(x, u if second_step_shows_action else None, 500, 10.0, 10.0)
        np.testing.assert_array_equal(f, expected)
    venv.reset(options={"reset_mask": np.array([True, False])})
    assert np.isnan(venv.last_action[0]).all()


def test_lqr_vector_same_step_frame_shows_the_first_action_after_an_autoreset():
    venv = LQRVectorEnv(
        2, max_episode_steps=2, render_mode="rgb_array", dim=2, autoreset_mode="SameStep"
    )
    venv.reset(seed=0)
    venv.step(np.zeros((2, 2)))
    venv.step(np.zeros((2, 2)))  # both episodes end and are reset at once
    assert np.isnan(venv.last_action).all()
    a = np.array([[1.0, 2.0], [-3.0, 0.5]])
    venv.step(a)  # the new episodes' first action
    for f, x, u in zip(venv.render(), venv.state, a, strict=True):
        np.testing.assert_array_equal(f, R.draw_lqr(x, u, 500, 10.0, 10.0))
