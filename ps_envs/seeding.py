"""Many seeded generators at once, drawing bit for bit as ``gymnasium.utils.seeding.np_random``'s.

``seeding.np_random(s)`` is ``Generator(PCG64(SeedSequence(s)))``, ~30 us per seed, most of it
numpy's per-word Python loops: hashing ``s`` into the SeedSequence's pool (``mix_entropy``) and the
pool into PCG64's four seed words (``generate_state``). A vector env reseeds thousands of sub-envs
per rollout, so :func:`np_randoms` runs both hashes for all seeds at once in uint32 array
arithmetic (the algorithm of ``numpy/random/bit_generator.pyx``; its hash constants advance
independently of the data) and hands each PCG64 its precomputed words. ``tests/test_seeding.py``
checks states, draws and spawns against numpy's for seeds of 1 to 10 words.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.random.bit_generator import ISpawnableSeedSequence

__all__ = ["np_randoms"]

POOL = 4  # uint32 words: numpy's DEFAULT_POOL_SIZE
INIT_A, MULT_A = 0x43B0D7E5, 0x931E8875  # hashmix of the entropy (mix_entropy)
INIT_B, MULT_B = 0x8B51F9DD, 0x58F38DED  # hashmix of the pool (generate_state)
MIX_MULT_L, MIX_MULT_R = 0xCA01F9DD, 0x4973F715
XSHIFT = 16
_MASK = 0xFFFFFFFF


class _Hash:
    """numpy's ``hashmix`` with its running constant; the constant never depends on the data."""

    def __init__(self, init: int, mult: int):
        self.const, self.mult = init, mult

    def __call__(self, value: np.ndarray) -> np.ndarray:
        before = self.const
        self.const = (self.const * self.mult) & _MASK
        value = (value ^ np.uint32(before)) * np.uint32(self.const)
        return value ^ (value >> np.uint32(XSHIFT))


def _mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    result: np.ndarray = np.uint32(MIX_MULT_L) * x - np.uint32(MIX_MULT_R) * y
    return result ^ (result >> np.uint32(XSHIFT))


def _pools(entropy: np.ndarray) -> np.ndarray:
    """``SeedSequence(s).pool`` of seeds whose uint32 words are the rows of ``entropy`` (n, k)."""
    n, k = entropy.shape
    hashmix = _Hash(INIT_A, MULT_A)
    zero = np.zeros(n, dtype=np.uint32)
    mixer = [hashmix(entropy[:, i] if i < k else zero) for i in range(POOL)]
    for src in range(POOL):
        for dst in range(POOL):
            if src != dst:
                mixer[dst] = _mix(mixer[dst], hashmix(mixer[src]))
    for src in range(POOL, k):
        for dst in range(POOL):
            mixer[dst] = _mix(mixer[dst], hashmix(entropy[:, src]))
    return np.stack(mixer, axis=1)


def _seed_words(pools: np.ndarray) -> np.ndarray:
    """``generate_state(4, np.uint64)`` of the pools (n, 4): PCG64's seed words, (n, 4) uint64."""
    hashmix = _Hash(INIT_B, MULT_B)
    low_high = [hashmix(pools[:, i % POOL]).astype(np.uint64) for i in range(2 * POOL)]
    words = [low_high[2 * j] | (low_high[2 * j + 1] << np.uint64(32)) for j in range(POOL)]
    return np.stack(words, axis=1)


def _all_seed_words(seeds: list[int]) -> np.ndarray:
    """PCG64's seed words of ``SeedSequence(s)`` for each seed, shape (n, 4) uint64.

    A seed's entropy is its little-endian uint32 words (0 is one word); seeds are hashed in
    groups of equal word counts.
    """
    try:
        small = np.array(seeds, dtype=np.uint64)  # the usual case: every seed < 2**64
    except OverflowError:
        small = None
    if small is not None:
        low, high = (small & np.uint64(_MASK)).astype(np.uint32), (small >> np.uint64(32))
        groups = {1: np.flatnonzero(high == 0), 2: np.flatnonzero(high != 0)}
        entropy = np.stack([low, high.astype(np.uint32)], axis=1)
        pools = np.empty((len(seeds), POOL), dtype=np.uint32)
        for k, rows in groups.items():
            pools[rows] = _pools(entropy[rows, :k])
        return _seed_words(pools)
    counts = [max(1, -(-s.bit_length() // 32)) for s in seeds]
    pools = np.empty((len(seeds), POOL), dtype=np.uint32)
    for k in set(counts):
        members = [i for i, c in enumerate(counts) if c == k]
        words = [[(seeds[i] >> (32 * j)) & _MASK for j in range(k)] for i in members]
        pools[members] = _pools(np.array(words, dtype=np.uint32))
    return _seed_words(pools)


class _SeedSequence(ISpawnableSeedSequence):
    """``SeedSequence(entropy)`` with its PCG64 seed words precomputed, itself built if asked.

    ``PCG64.__init__`` asks for ``generate_state(4, np.uint64)``: the precomputed words. All else
    (``spawn``, ``pool``, ``state``, other ``generate_state`` calls, ``repr``, pickling) goes to
    the real ``np.random.SeedSequence(entropy)``, made on first use, so it answers as numpy's.
    """

    __slots__ = ("entropy", "_words", "_real")

    def __init__(self, entropy: int, words: np.ndarray):
        self.entropy = entropy
        self._words: np.ndarray | None = words
        self._real: np.random.SeedSequence | None = None

    def real(self) -> np.random.SeedSequence:
        """The ``np.random.SeedSequence(entropy)`` this one stands for (made once)."""
        if self._real is None:
            self._real = np.random.SeedSequence(self.entropy)
        return self._real

    def generate_state(self, n_words: int, dtype: Any = np.uint32) -> np.ndarray:
        """As ``SeedSequence.generate_state``; PCG64's request is answered from the words."""
        words, self._words = self._words, None  # PCG64's request comes first, and once
        if words is not None and n_words == POOL and dtype is np.uint64:
            return words
        return self.real().generate_state(n_words, dtype)

    def spawn(self, n_children: int) -> list[Any]:  # numpy's SeedSequences, not stand-ins
        """As ``SeedSequence.spawn`` (the children are numpy's SeedSequences)."""
        return self.real().spawn(n_children)

    def __getattr__(self, name: str) -> Any:  # pool, state, spawn_key, n_children_spawned, ...
        if name.startswith("__") or name in _SeedSequence.__slots__:
            raise AttributeError(name)
        return getattr(self.real(), name)

    def __reduce__(self) -> Any:  # pickles (and copies) as the real SeedSequence
        return self.real().__reduce__()

    def __repr__(self) -> str:
        return repr(self.real())


def np_randoms(seeds: Sequence[int]) -> list[np.random.Generator]:
    """``[gymnasium.utils.seeding.np_random(s)[0] for s in seeds]``, ~5x faster for 1000s.

    Each generator is fresh and in the state ``np_random(s)`` gives: every draw, and every
    ``spawn``, is the same. Its ``bit_generator.seed_seq`` is a stand-in for
    ``SeedSequence(s)`` that answers as it does. The seeds must be Python ints >= 0 (the caller
    checks).
    """
    seeds = list(seeds)
    words = _all_seed_words(seeds)
    return [
        np.random.Generator(np.random.PCG64(_SeedSequence(s, row)))
        for s, row in zip(seeds, words, strict=True)
    ]
