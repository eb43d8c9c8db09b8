"""The random numbers of a batch of envs: each env's own stream, read ahead in blocks.

:class:`Streams` holds, per env, the U[0, 1) numbers its generator has drawn ahead: the start
state and :data:`NOISE_BLOCK` steps of noise at each reset, then more blocks as steps use them
(the same numbers in a single and a vector env, whatever the batch size). Seeded streams are
drawn in batch without ``Generator`` objects (:class:`ps_envs.seeding.PCG64Batch`). Also the
seed rules of ``reset`` (:func:`check_seed`, :func:`seed_list`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ps_envs.seeding import PCG64Batch
from ps_envs.task import Task

__all__ = ["NOISE_BLOCK", "READ_AHEAD", "Streams", "check_seed", "seed_list"]

NOISE_BLOCK = 32
"""Steps of noise an env reserves at a time: with the start state at each reset, and again when
they are used up (the same in single and vector envs, whatever the batch size)."""
READ_AHEAD = 1024
"""Numbers an env's generator draws per call once its stream continues past the first reset
(autoresets, noise blocks); part of the speed, not of the numbers."""


class Streams:
    """The random draws of ``n`` envs, each one sequence of doubles from its own generator.

    A reset of env ``i`` takes the next ``start_draws`` numbers of its sequence for the start
    state, then reserves the next :data:`NOISE_BLOCK` steps of ``noise_draws`` numbers each; a
    step past the reserved block reserves the next block. Reserved numbers that a reset finds
    unused are skipped. Single envs (``n = 1``) and vector envs take the numbers alike, so they
    consume a generator identically.

    The numbers come from ``rng.random`` calls: the first after a new generator (the env calls
    :meth:`forget`) draws exactly what the reset needs, later ones read up to
    :data:`READ_AHEAD` numbers ahead, so that a continuing stream (autoreset, noise) costs one
    call per many episodes. The numbers each
    reset and step gets are those of one ``rng.random(k)`` call per reserve (a generator's
    doubles come in the same sequence whatever the calls' sizes); only the generator's state in
    between is ahead.

    A vector env's seeded generators are pending (``None`` in ``rngs``, :meth:`seed`): their
    streams are drawn in batch (:class:`ps_envs.seeding.PCG64Batch`), exactly what is reserved,
    and :meth:`make` makes one's ``Generator`` in the state the rule above would have it in.
    """

    def __init__(self, task: Task, n: int):
        self.task = task
        self.k, self.m = task.start_draws, task.noise_draws
        self.row = self.k + NOISE_BLOCK * self.m  # numbers a reset reserves
        self.width = max(self.row, READ_AHEAD) if self.row else 0
        self.buf = np.zeros((n, self.width))
        self._rows = list(self.buf)  # row views: each generator writes its row in place
        self._heads = [r[: self.row] for r in self._rows]  # what a reset of a new one takes
        self.pos = np.zeros(n, dtype=np.int64)  # next unreserved number of each row
        self.end = np.zeros(n, dtype=np.int64)  # numbers held in each row (0: a new generator)
        self.block = np.zeros(n, dtype=np.int64)  # where each env's noise block starts
        self.cursor = np.zeros(n, dtype=np.int64)  # each env's next step in its noise block
        self._flat = self.buf.reshape(-1)  # a view: the rows' numbers by flat index
        self._base = np.arange(n) * self.width  # flat index of each row's first number
        self._start_cols = np.arange(self.k)
        self._cols = np.arange(self.m)
        self.pending = np.zeros(n, dtype=bool)  # generators not made: streams in ``pcg``
        self.pcg = PCG64Batch(n, eager=self.row > 0)
        # a pending stream stands at ``pos``: its row holds the numbers before ``pos`` only

    def forget(self, envs: list[int]) -> None:
        """Drops the numbers read ahead for ``envs``: their generators were replaced."""
        self.pos[envs] = self.end[envs] = 0
        self.pending[envs] = False

    def seed(self, envs: list[int], seeds: list[int]) -> None:
        """Gives ``envs`` pending generators ``seeding.np_random(s)[0]`` of their ``seeds``."""
        self.forget(envs)
        self.pcg.seed(envs, seeds)
        self.pending[envs] = True

    def make(self, i: int) -> np.random.Generator:
        """Env ``i``'s pending generator, made in its state (it draws the numbers held ahead)."""
        rng = self.pcg.generator(i)
        p, e = int(self.pos[i]), int(self.end[i])
        if e > p:
            rng.random(out=self._rows[i][p:e])
        self.pending[i] = False
        return rng

    def _reserve(
        self, rngs: Sequence[np.random.Generator | None], envs: np.ndarray, size: int
    ) -> None:
        """Makes ``size`` numbers available from ``pos`` in the rows of ``envs``."""
        pending = self.pending[envs]
        if pending.any():
            self._reserve_pending(envs[pending], size)
            envs = envs[~pending]
        short = envs[self.pos[envs] + size > self.end[envs]]
        if not len(short):
            return
        fresh = self.end[short] == 0
        new = short[fresh]  # new generators (e.g. a seeded reset): exactly ``size`` numbers
        if len(new):
            heads = self._heads if size == self.row else [r[:size] for r in self._rows]
            for i in new.tolist():
                rng = rngs[i]
                assert rng is not None
                rng.random(out=heads[i])
            self.pos[new], self.end[new] = 0, size
        for i in short[~fresh].tolist():  # continuing streams: keep the rest, read ahead
            rng, row = rngs[i], self._rows[i]
            assert rng is not None
            p, e = int(self.pos[i]), int(self.end[i])
            kept = e - p
            row[:kept] = row[p:e]
            rng.random(out=row[kept:])
            self.pos[i], self.end[i] = 0, self.width

    def _reserve_pending(self, envs: np.ndarray, size: int) -> None:
        """:meth:`_reserve` for pending generators: the bookkeeping, and just ``size`` numbers."""
        p, e = self.pos[envs], self.end[envs]
        short = p + size > e
        if short.any():  # as _reserve: a new one holds ``size``, a continuing one reads ahead
            rows = envs[short]
            self.end[rows] = np.where(e[short] == 0, size, self.width)
            self.pos[rows] = 0
        at = (self._base[envs] + self.pos[envs])[:, None] + np.arange(size)
        self._flat[at] = self.pcg.random(envs, size)

    def start(self, rngs: Sequence[np.random.Generator | None], envs: np.ndarray) -> np.ndarray:
        """Reserves the start-state numbers and the first noise block of ``envs`` (indices).

        Returns:
            Their start-state numbers, shape ``(len(envs), start_draws)``.
        """
        if not self.row:
            return np.zeros((len(envs), 0))
        self._reserve(rngs, envs, self.row)
        at = self.pos[envs]
        u = self._flat.take((self._base[envs] + at)[:, None] + self._start_cols)
        self.block[envs] = at + self.k
        self.pos[envs] = at + self.row
        self.cursor[envs] = 0
        return u

    def noise(
        self, rngs: Sequence[np.random.Generator | None], running: np.ndarray | None
    ) -> np.ndarray | None:
        """One step's noise of every env; only the ``running`` ones (None: all) use theirs up.

        The other rows get numbers that their envs do not use (they are reset or frozen).
        """
        if not self.m:
            return None
        c = self.cursor
        full = c >= NOISE_BLOCK
        if running is not None:
            full &= running
        if full.any():
            envs = np.flatnonzero(full)
            size = NOISE_BLOCK * self.m
            self._reserve(rngs, envs, size)
            self.block[envs] = self.pos[envs]
            self.pos[envs] += size
            c[envs] = 0
        if running is None:  # every cursor is inside its block now
            at = self._base + self.block + c * self.m
        else:  # a frozen env's cursor may sit at its block's end: it reads its last numbers
            at = self._base + self.block + np.minimum(c, NOISE_BLOCK - 1) * self.m
        u = self._flat.take(at[:, None] + self._cols)
        c += 1 if running is None else running
        return self.task.step_noise(u)


ONE = np.zeros(1, dtype=np.int64)  # the env index of a single env


def check_seed(seed: Any, where: str) -> int:
    """A seed as a Python int, refused as ``gymnasium.utils.seeding.np_random`` refuses it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"Seed must be a python integer, actual type: {type(seed)}{where}")
    if seed < 0:
        raise ValueError(f"Seed must be greater or equal to zero, actual value: {seed}{where}")
    return int(seed)


def seed_list(seed: Any, n: int) -> list[int | None]:
    """The seeds of ``n`` sub-envs by ``SyncVectorEnv.reset``'s rule: ``s + i``, or a list.

    Raises:
        ValueError: a list of the wrong length, or a negative or non-integer seed.
    """
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        first = check_seed(seed, "")
        return [first + i for i in range(n)]
    if not isinstance(seed, (list, tuple, np.ndarray)):
        raise ValueError(
            f"seed must be None, an integer or a list of num_envs={n} integers or None, "
            f"got {type(seed)}"
        )
    if len(seed) != n:
        raise ValueError(
            "If seeds are passed as a list the length must match "
            f"num_envs={n} but got length={len(seed)}."
        )
    if isinstance(seed, list) and set(map(type, seed)) == {int} and min(seed) >= 0:
        return list(seed)  # the usual list (Python ints >= 0): kept as it is
    return [None if s is None else check_seed(s, f" (seed[{i}])") for i, s in enumerate(seed)]
