"""Which vector envs seed each sub-env with its own seed of a list today.

Gymnasium's ``SyncVectorEnv`` (``make_batch_env`` of an ID without a native ``ps_envs`` vector
env) seeds sub-env i with ``seed[i]`` and gives each its own generator, so the equalities of
``tests/test_run_seeds.py`` hold for :data:`INDEPENDENT`. The native ``ps_envs`` vector envs do
so once the seeding change of branch seed15 is merged; until then they have ONE generator per
batch and the tests over :data:`NEEDS_SEED15` fail (on purpose neither skipped nor xfailed).
"""

INDEPENDENT = ["Pendulum-v1", "CartPole-v1"]
"""Gymnasium's own IDs, through ``SyncVectorEnv``."""

NEEDS_SEED15 = ["ps_envs/LQR3-v0", "ps_envs/Pendulum-v0", "ps_envs/CartPole-v0"]
"""Native IDs with a random start (and, on cart-pole, step noise): equal after seed15."""
