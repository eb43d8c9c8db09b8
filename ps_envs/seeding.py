"""Many seeded generators at once, drawing bit for bit as ``gymnasium.utils.seeding.np_random``'s.

``seeding.np_random(s)`` is ``Generator(PCG64(SeedSequence(s)))``, ~30 us per seed, most of it
numpy's per-word Python loops: hashing ``s`` into the SeedSequence's pool (``mix_entropy``) and the
pool into PCG64's four seed words (``generate_state``). A vector env reseeds thousands of sub-envs
per rollout, so :func:`np_randoms` runs both hashes for all seeds at once in uint32 array
arithmetic (the algorithm of ``numpy/random/bit_generator.pyx``; its hash constants advance
independently of the data) and hands each PCG64 its precomputed words.
``tests/envs/test_seeding.py`` checks states, draws and spawns against numpy's for seeds of 1 to
10 words.

Most sub-envs never need a generator object at all: a seeded one draws a few doubles per
episode. :class:`PCG64Batch` holds many seeded PCG64 states as uint64 arrays and draws their
doubles in batch (``pcg64.h``'s 128-bit LCG and XSL-RR output; ``random()`` is
``(next >> 11) * 2**-53``); it makes a stream's ``Generator`` only when asked, in the state the
batch has it at. ``tests/envs/test_seeding.py`` checks its draws, states and spawns against numpy's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.random.bit_generator import ISpawnableSeedSequence

__all__ = ["PCG64Batch", "np_randoms"]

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


_M64 = (1 << 64) - 1
PCG_MULT = 0x2360ED051FC65DA44385DF649FCCF645  # pcg64.h: PCG_DEFAULT_MULTIPLIER_128
_U32 = np.uint64(0xFFFFFFFF)
_MULT_HI, _MULT_LO = np.uint64(PCG_MULT >> 64), np.uint64(PCG_MULT & _M64)
_MULT_LO_HALVES = (np.uint64((PCG_MULT & _M64) >> 32), np.uint64(PCG_MULT & 0xFFFFFFFF))
_SHIFT = {k: np.uint64(k) for k in (1, 11, 32, 58, 63, 64)}


def _mulhi(x: np.ndarray, c_halves: tuple[np.uint64, np.uint64]) -> np.ndarray:
    """The high 64 bits of the 128-bit products ``x * c`` (uint64 ``x``, constant ``c``)."""
    x1, x0 = x >> _SHIFT[32], x & _U32
    c1, c0 = c_halves
    p01, p10 = x0 * c1, x1 * c0
    mid = ((x0 * c0) >> _SHIFT[32]) + (p01 & _U32) + (p10 & _U32)
    return x1 * c1 + (p01 >> _SHIFT[32]) + (p10 >> _SHIFT[32]) + (mid >> _SHIFT[32])


class PCG64Batch:
    """The PCG64 streams of ``n`` seeded generators, drawn in batch; generators made if asked.

    Stream ``i`` is that of ``seeding.np_random(seeds[i])[0]`` (``Generator(PCG64(
    SeedSequence(s)))``): :meth:`random` gives the doubles its ``random`` calls would, and
    :meth:`generator` makes that Generator in the state the stream has reached.

    Args:
        n: number of streams (none seeded yet).
        eager: compute the PCG64 states at :meth:`seed` (False: a stream that never draws
            costs nothing until its generator is asked for).
    """

    def __init__(self, n: int, eager: bool = True):
        self.eager = eager
        self.seeds: list[int] = [0] * n
        self.words = np.zeros((n, POOL), dtype=np.uint64)  # PCG64's seed words per stream
        self.hi, self.lo = np.zeros(n, dtype=np.uint64), np.zeros(n, dtype=np.uint64)  # state
        self.inc_hi, self.inc_lo = np.zeros(n, dtype=np.uint64), np.zeros(n, dtype=np.uint64)
        self.known = np.zeros(n, dtype=bool)  # words and state computed

    def seed(self, streams: Sequence[int] | np.ndarray, seeds: Sequence[int]) -> None:
        """Restarts ``streams`` from ``SeedSequence(s)`` of their ``seeds`` (Python ints >= 0)."""
        streams = np.asarray(streams, dtype=np.int64)
        if len(streams) == len(self.seeds) and (streams == np.arange(len(streams))).all():
            self.seeds = list(seeds)
        else:
            for i, s in zip(streams.tolist(), seeds, strict=True):
                self.seeds[i] = s
        self.known[streams] = False
        if self.eager and len(streams):
            self._start(streams)

    def _start(self, streams: np.ndarray) -> None:
        """PCG64's seeding of ``streams`` from their words (``pcg_setseq_128_srandom_r``)."""
        words = _all_seed_words([self.seeds[i] for i in streams.tolist()])
        self.words[streams] = words
        w = [words[:, j] for j in range(POOL)]  # state = w0:w1, initseq = w2:w3
        inc_hi = (w[2] << _SHIFT[1]) | (w[3] >> _SHIFT[63])  # inc = initseq << 1 | 1
        inc_lo = (w[3] << _SHIFT[1]) | np.uint64(1)
        self.inc_hi[streams], self.inc_lo[streams] = inc_hi, inc_lo
        hi, lo = self._step(np.zeros_like(inc_hi), np.zeros_like(inc_lo), inc_hi, inc_lo)
        lo2 = lo + w[1]  # state += initstate
        hi, lo = hi + w[0] + (lo2 < lo), lo2
        self.hi[streams], self.lo[streams] = self._step(hi, lo, inc_hi, inc_lo)
        self.known[streams] = True

    @staticmethod
    def _step(
        hi: np.ndarray, lo: np.ndarray, inc_hi: np.ndarray, inc_lo: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One LCG step: ``state * PCG_MULT + inc`` mod 2**128."""
        new_hi = _mulhi(lo, _MULT_LO_HALVES) + lo * _MULT_HI + hi * _MULT_LO
        new_lo = lo * _MULT_LO
        out_lo = new_lo + inc_lo
        return new_hi + inc_hi + (out_lo < new_lo), out_lo

    def random(self, streams: np.ndarray, size: int) -> np.ndarray:
        """The next ``size`` doubles of each of ``streams``: ``(len(streams), size)`` float64.

        As ``rng.random(size)`` of each one's Generator (its stream advances by ``size``).
        """
        unknown = streams[~self.known[streams]]
        if len(unknown):
            self._start(unknown)
        hi, lo = self.hi[streams], self.lo[streams]
        inc_hi, inc_lo = self.inc_hi[streams], self.inc_lo[streams]
        out = np.empty((size, len(streams)), dtype=np.uint64)
        for t in range(size):  # step, then the XSL-RR output of the new state
            hi, lo = self._step(hi, lo, inc_hi, inc_lo)
            x, rot = hi ^ lo, hi >> _SHIFT[58]
            out[t] = (x >> rot) | (x << ((_SHIFT[64] - rot) & _SHIFT[63]))
        self.hi[streams], self.lo[streams] = hi, lo
        return (out.T >> _SHIFT[11]).astype(np.float64) * 2.0**-53

    def generator(self, i: int) -> np.random.Generator:
        """Stream ``i``'s ``Generator``, in the state its stream has reached (a new object)."""
        if not self.known[i]:
            return np_randoms([self.seeds[i]])[0]  # it has not drawn
        rng = np.random.Generator(np.random.PCG64(_SeedSequence(self.seeds[i], self.words[i])))
        state = {
            "state": (int(self.hi[i]) << 64) | int(self.lo[i]),
            "inc": (int(self.inc_hi[i]) << 64) | int(self.inc_lo[i]),
        }
        rng.bit_generator.state = {**rng.bit_generator.state, "state": state}
        return rng
