"""Test-session setup (single-threaded BLAS, headless SDL) and the check_env warning fixture."""

import os
import re
import warnings

import pytest
from gymnasium.utils.env_checker import check_env

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # tiny matrices: threads only add overhead here
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

# needs rliable (tests/data/make_rliable_reference.py says how); its output is committed
collect_ignore = ["data/make_rliable_reference.py"]

CHECK_ENV_WARNINGS = {
    "observation low -inf": "A Box observation space minimum value is -infinity. "
    "This is probably too low.",
    "observation high inf": "A Box observation space maximum value is infinity. "
    "This is probably too high.",
    "action low -inf": "A Box action space minimum value is -infinity. This is probably too low.",
    "action high inf": "A Box action space maximum value is infinity. This is probably too high.",
    "action not normalized": "For Box action spaces, we recommend using a symmetric and "
    "normalized space (range=[-1, 1] or [0, 1]). See "
    "https://stable-baselines3.readthedocs.io/en/master/guide/rl_tips.html for more information.",
}
"""The full texts of the check_env warnings docs/envs.md accepts, by short name."""

_LOGGER_FORMAT = re.compile(r"\x1b\[33mWARN: (.*)\x1b\[0m", re.DOTALL)  # gymnasium.logger.warn
_NAMES = {text: name for name, text in CHECK_ENV_WARNINGS.items()}


@pytest.fixture
def check_env_warnings():
    """Runs Gymnasium's ``check_env`` on an env and returns the warnings it gave, in order.

    A warning whose text equals one of :data:`CHECK_ENV_WARNINGS` (after removing the logger's
    colour codes and ``WARN:`` prefix) is returned by its short name, any other message verbatim.
    """

    def run(env, **kwargs):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env, **kwargs)
        out = []
        for w in caught:
            message = str(w.message)
            match = _LOGGER_FORMAT.fullmatch(message)
            out.append(_NAMES.get(match.group(1), message) if match else message)
        return out

    return run
