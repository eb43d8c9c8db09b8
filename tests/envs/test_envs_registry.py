"""Registry-driven tests: every registered ps_envs ID gets the same checks."""

import inspect
import pickle
import typing
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import load_env_creator

import ps_envs

IDS = sorted(k for k in gym.registry if k.startswith("ps_envs/"))

# The check_env warnings each ID gives, as listed in docs/envs.md (short names from conftest.py's
# CHECK_ENV_WARNINGS, matched by their full text): unbounded observation or action components and
# action boxes that are not normalized to [-1, 1]. Any other warning, or a missing one, fails.
UNBOUNDED_OBS = ("observation low -inf", "observation high inf")
UNBOUNDED_ACTION = ("action low -inf", "action high inf")
EXPECTED_WARNINGS = {
    "ps_envs/Pendulum-v0": ("action not normalized",),
    "ps_envs/PendulumFixed-v0": ("action not normalized",),
    "ps_envs/CartPole-v0": UNBOUNDED_OBS,
    "ps_envs/ShipSteering-v0": (),
    "ps_envs/Segway-v0": (*UNBOUNDED_OBS, "action not normalized"),
    **{
        f"ps_envs/{name}-v0": (*UNBOUNDED_OBS, *UNBOUNDED_ACTION, "action not normalized")
        for name in ("LQR", "LQR3", "LQR5", "LQR7")
    },
}


def make_checked(env_id, **kwargs):
    kwargs = {**kwargs}
    if env_id == "ps_envs/CartPole-v0":
        kwargs.setdefault("noise", 0.0)
    return kwargs


def test_all_tasks_registered():
    expected = set(ps_envs.TASKS) | {"ps_envs/LQR-v0"}
    assert set(IDS) == expected
    for env_id, info in ps_envs.TASKS.items():
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == info.horizon
        assert spec.vector_entry_point is not None
        assert 0.0 < info.discount <= 1.0


def test_module_prefixed_make():
    env = gym.make("ps_envs:ps_envs/Pendulum-v0")
    assert env.spec.id == "ps_envs/Pendulum-v0"


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id, check_env_warnings):
    env = gym.make(env_id).unwrapped
    got = check_env_warnings(env, skip_render_check=False)
    assert sorted(got) == sorted(EXPECTED_WARNINGS[env_id])


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory(env_id):
    def run():
        env = gym.make(env_id)
        env.action_space.seed(5)
        obs, _ = env.reset(seed=123)
        out = [obs]
        for _ in range(30):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append(np.append(obs, r))
            if term or trunc:
                out.append(env.reset()[0])
        return out

    a, b = run(), run()
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("env_id", IDS)
def test_observations_are_float32_copies(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    state = env.unwrapped.state
    assert state.dtype == np.float64
    assert obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    obs[...] = 123.0
    np.testing.assert_array_equal(env.unwrapped.state, state)
    assert not np.shares_memory(env.step(env.action_space.sample())[0], env.unwrapped.state)


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_roundtrip(env_id):
    env = gym.make(env_id)
    env.reset(seed=7)
    env.action_space.seed(7)
    if env.step(env.action_space.sample())[2]:  # ended at once (the ship's corner start)
        env.reset(seed=8)
    clone = pickle.loads(pickle.dumps(env))
    action = env.action_space.sample()
    a = env.step(action)
    b = clone.step(action)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1:4] == b[1:4]


@pytest.mark.parametrize("env_id", IDS)
def test_single_and_vector_agree(env_id):
    """Same states and actions give identical next states, rewards and terminations."""
    kwargs = make_checked(env_id)
    n = 16
    venv = gym.make_vec(env_id, num_envs=n, **kwargs)
    envs = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, _ = venv.reset(seed=3)
    states = venv.unwrapped.state.copy()
    for env, s in zip(envs, states, strict=True):
        env.reset(options={"state": s})
    venv.single_action_space.seed(0)
    for _ in range(5):
        actions = np.stack([venv.single_action_space.sample() for _ in range(n)])
        vobs, vrew, vterm, _, _ = venv.step(actions)
        for i, env in enumerate(envs):
            o, r, t, _, _ = env.step(actions[i])
            np.testing.assert_array_equal(env.unwrapped.state, venv.unwrapped.state[i])
            np.testing.assert_array_equal(o, vobs[i])
            assert r == vrew[i] and t == vterm[i]
        if vterm.any():
            break


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions_raise(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        bad = [space.n, -1, 1.5, np.array([0, 1])]
    else:
        good = space.sample()
        bad = [np.append(good, 0.0), np.full(space.shape, np.nan), np.full(space.shape, np.inf)]
        bad.append(np.array(["a"] * space.shape[0]))
    for action in bad:
        with pytest.raises(ValueError, match="action"):
            env.step(action)


@pytest.mark.parametrize("env_id", IDS)
def test_reset_options(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    s = env.unwrapped.state.copy()
    env.step(env.action_space.sample())
    env.reset(options={"state": s})
    np.testing.assert_array_equal(env.unwrapped.state, s)
    assert env.unwrapped.state is not s
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"stat": s})
    with pytest.raises(ValueError, match="shape"):
        env.reset(options={"state": np.append(s, 0.0)})
    with pytest.raises(ValueError, match="finite"):
        env.reset(options={"state": np.full_like(s, np.nan)})


def _classes(env_id):
    spec = gym.spec(env_id)
    return [load_env_creator(spec.entry_point), load_env_creator(spec.vector_entry_point)]


@pytest.mark.parametrize("env_id", IDS)
def test_env_classes_take_their_tasks_arguments(env_id):
    """Both env classes of an ID build their task from its keyword arguments (but ``params``)."""
    single, vector = _classes(env_id)
    assert single.task_class is vector.task_class
    task_args = [p for p in inspect.signature(single.task_class).parameters if p != "params"]
    assert list(inspect.signature(single).parameters) == ["render_mode", *task_args]
    env_args = ["num_envs", "max_episode_steps", "render_mode", "autoreset_mode"]
    assert list(inspect.signature(vector).parameters) == [*env_args, *task_args]
    for cls in (single, vector):
        env = gym.make(env_id) if cls is single else gym.make_vec(env_id, num_envs=2)
        assert type(env.unwrapped.task) is single.task_class
        with pytest.raises(TypeError, match=rf"{cls.__name__} got unexpected .*\['colour'\]"):
            cls(colour=1)
        with pytest.raises(TypeError, match=r"\['params'\]"):
            cls(params=None)


def test_env_classes_pass_task_arguments_to_the_task():
    single, vector = _classes("ps_envs/CartPole-v0")
    assert single(noise=0.0).task.noise == 0.0
    assert vector(3, noise=2.5).task.noise == 2.5
    with pytest.raises(ValueError, match="noise must be a finite number >= 0"):
        vector(2, noise=-1.0)


def _task_arguments_of_type(env_id, kind):
    """The task arguments of ``env_id`` annotated ``kind`` (or ``kind | None``)."""
    task_class = _classes(env_id)[0].task_class
    hints = typing.get_type_hints(task_class.__init__)
    return [name for name, tp in hints.items() if tp in (kind, kind | None) and name != "params"]


# (a wrong value, the type name the message gives) per argument type
_WRONG_TYPES = {
    bool: [("no", "str"), (0, "int"), (1.0, "float"), (None, "NoneType")],
    int: [(2.5, "float"), (True, "bool"), (np.float64(3.0), "float64"), ("3", "str")],
    float: [("1", "str"), (True, "bool"), (np.bool_(True), "bool"), (1j, "complex")],
}


@pytest.mark.parametrize("kind", [bool, int, float])
@pytest.mark.parametrize("env_id", IDS)
def test_task_arguments_of_the_wrong_type_raise_type_error(env_id, kind):
    """Every bool, int and float task argument refuses other types, naming argument and type."""
    for cls in _classes(env_id):
        for name in _task_arguments_of_type(env_id, kind):
            for value, type_name in _WRONG_TYPES[kind]:
                with pytest.raises(TypeError, match=rf"^{name} must be .*, got {type_name} "):
                    cls(**{name: value})


@pytest.mark.parametrize("env_id", IDS)
def test_numpy_bools_are_bool_task_arguments(env_id):
    """``np.bool_(v)`` makes the env that ``v`` makes (same spaces, same seeded start)."""
    for cls in _classes(env_id):
        for name in _task_arguments_of_type(env_id, bool):
            for value in (False, True):
                a, b = cls(**{name: np.bool_(value)}), cls(**{name: value})
                assert a.observation_space == b.observation_space
                np.testing.assert_array_equal(a.reset(seed=0)[0], b.reset(seed=0)[0])


def test_every_task_has_a_type_checked_argument():
    """The type test above covers each task class (else it could pass vacuously)."""
    covered = {
        _classes(env_id)[0].task_class
        for env_id in IDS
        for kind in _WRONG_TYPES
        if _task_arguments_of_type(env_id, kind)
    }
    assert covered == {_classes(env_id)[0].task_class for env_id in IDS}


def test_ship_steering_refuses_a_string_for_small():
    """A non-empty string is truthy: before the check, ``small="no"`` gave the small field."""
    with pytest.raises(TypeError, match=r"small must be a bool \(True or False\), got str 'no'"):
        gym.make("ps_envs/ShipSteering-v0", small="no")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_envs": True}, "num_envs must be a positive integer, got bool True"),
        ({"num_envs": 2.0}, "num_envs must be a positive integer, got float 2.0"),
        ({"max_episode_steps": 5.0}, "max_episode_steps must be a positive integer or None, got"),
    ],
)
def test_vector_env_arguments_of_the_wrong_type_raise_type_error(kwargs, match):
    vector = _classes("ps_envs/Pendulum-v0")[1]
    with pytest.raises(TypeError, match=match):
        vector(**kwargs)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(("action", "shown"), [("a", "str 'a'"), (None, "NoneType None")])
def test_non_numeric_actions_report_their_type(env_id, action, shown):
    env = gym.make(env_id)
    env.reset(seed=0)
    if isinstance(env.action_space, gym.spaces.Discrete):
        allowed = r"action must be an integer in 0\.\.2"
    else:
        allowed = "action must be a number or array of numbers"
    with pytest.raises(ValueError, match=rf"^{allowed}, got {shown}$"):
        env.step(action)


def test_pendulum_action_errors_name_the_problem():
    env = gym.make("ps_envs/Pendulum-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"got list \[\['a'\]\]$"):
        env.step([["a"]])
    with pytest.raises(ValueError, match=r"got ndarray of dtype bool, shape \(1,\)$"):
        env.step(np.array([True]))
    with pytest.raises(ValueError, match=r"action must have shape \(1,\), got shape \(\)$"):
        env.step(0.5)  # a number, but the action is a 1-vector


def test_discrete_action_errors_show_numpy_numbers_as_numbers():
    env = gym.make("ps_envs/CartPole-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"^invalid discrete action 7: allowed are 0\.\.2$"):
        env.step(np.int64(7))
    with pytest.raises(ValueError, match=r"^action must be an integer in 0\.\.2, got float64 1\.0"):
        env.step(np.float64(1.0))


# (ID, kwargs, a start state and an action whose first step terminates)
_TERMINATING = [
    ("ps_envs/ShipSteering-v0", {}, [1.0, 1.0, -np.pi / 2, 0.0], [0.0]),  # leaves at y < 0
    ("ps_envs/LQR-v0", {"dim": 1, "max_pos": 5.0, "episodic": True}, [4.0], [2.0]),  # x' = 6
]
_AFTER_END = "calling 'step\\(\\)' even though this environment has already returned terminated"


def _terminate(env, state, action):
    env.reset(options={"state": state})
    assert env.step(np.asarray(action, dtype=env.action_space.dtype))[2]


@pytest.mark.parametrize("wrapped", [True, False], ids=["make", "unwrapped"])
@pytest.mark.parametrize(("env_id", "kwargs", "state", "action"), _TERMINATING)
def test_stepping_after_termination_warns_once_per_episode(env_id, kwargs, state, action, wrapped):
    """As Gymnasium's classic-control envs: one warning per episode, until the next reset."""
    env = gym.make(env_id, **kwargs)
    env = env if wrapped else env.unwrapped
    a = np.asarray(action, dtype=env.action_space.dtype)
    for _ in range(2):  # a second episode warns again
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no warning on the terminating step itself
            _terminate(env, state, action)
        with pytest.warns(UserWarning, match=_AFTER_END) as record:
            env.step(a)
        assert len(record) == 1
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            env.step(a)  # once per episode


def test_vector_env_does_not_warn_after_termination():
    """Native vector envs autoreset (or freeze) finished sub-envs: stepping on is defined."""
    env_id, kwargs, state, action = _TERMINATING[0]
    for mode in ("NextStep", "SameStep", "Disabled"):
        venv = gym.make_vec(env_id, num_envs=2, autoreset_mode=mode, **kwargs)
        venv.reset(options={"state": state})
        a = np.full((2, 1), action, dtype=np.float32)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert venv.step(a)[2].all()
            venv.step(a)
