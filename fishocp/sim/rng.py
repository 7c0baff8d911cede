"""Many generators ``numpy.random.default_rng([*prefix, r])`` at once (Monte Carlo seeding).

``default_rng(seed)`` is ``Generator(PCG64(SeedSequence(seed)))``; the PCG64 state is a function of
``SeedSequence(seed).generate_state(4, uint64)`` only.  :func:`generators` computes that for all
runs at once (numpy's SeedSequence hash, vectorised over ``r`` in uint32 arithmetic) and hands each
PCG64 a minimal :class:`numpy.random.bit_generator.ISeedSequence` that returns it, so PCG64 performs
its own seeding: every generator is in the state ``default_rng([*prefix, r])`` would be in (tested:
state dicts and draws equal).  About 14 us per generator against 30-110 us for ``default_rng``.

Only ``bit_generator.seed_seq`` differs (a :class:`_Words` instead of a SeedSequence: ``spawn`` is not
available); nothing in the closed loop uses it.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.random import PCG64, Generator
from numpy.random.bit_generator import ISeedSequence

from fishocp.core.errors import ProblemError

__all__ = ["generators", "seed_words"]

_INIT_A, _MULT_A = 0x43B0D7E5, 0x931E8875
_INIT_B, _MULT_B = 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_XSHIFT = 16
_POOL = 4
_M32 = 0xFFFFFFFF


def _int_words(n: int) -> list[int]:
    """``numpy.random.bit_generator._int_to_uint32_array`` (little-endian 32-bit words; 0 -> [0])."""
    if n < 0:
        raise ProblemError(f"seeds must be non-negative (got {n})")
    if n == 0:
        return [0]
    out = []
    while n > 0:
        out.append(n & _M32)
        n >>= 32
    return out


class _Words(ISeedSequence):
    """An ISeedSequence that returns precomputed ``generate_state(4, uint64)`` words."""

    __slots__ = ("words",)

    def __init__(self, words: np.ndarray) -> None:
        self.words = words

    def generate_state(self, n_words: int, dtype=np.uint32) -> np.ndarray:
        if n_words != 4 or np.dtype(dtype) != np.dtype(np.uint64):
            raise NotImplementedError("only PCG64's generate_state(4, uint64) is precomputed")
        return self.words.copy()


def seed_words(prefix: Sequence[int], runs: Sequence[int] | np.ndarray) -> np.ndarray:
    """``SeedSequence([*prefix, r]).generate_state(4, np.uint64)`` for every ``r`` in ``runs``: (R, 4) uint64.

    Vectorised over ``r`` (all ``r < 2**32``); ``prefix`` entries may be any non-negative ints.
    """
    r = np.asarray(runs, dtype=np.int64)
    if r.size and (r.min() < 0 or r.max() > _M32):
        raise ProblemError(f"run indices must be in [0, 2**32) (got {int(r.min())}..{int(r.max())})")
    R = r.size
    words = [np.full(R, w, dtype=np.uint32) for p in prefix for w in _int_words(int(p))]
    words.append(r.astype(np.uint32))
    with np.errstate(over="ignore"):
        h = np.uint32(_INIT_A)

        def hashmix(v):
            nonlocal h
            v = v ^ h
            h = np.uint32((int(h) * _MULT_A) & _M32)
            v = v * h
            return v ^ (v >> np.uint32(_XSHIFT))

        def mix(x, y):
            res = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
            return res ^ (res >> np.uint32(_XSHIFT))

        zero = np.zeros(R, dtype=np.uint32)
        pool = [hashmix(words[i] if i < len(words) else zero) for i in range(_POOL)]
        for src in range(_POOL):
            for dst in range(_POOL):
                if src != dst:
                    pool[dst] = mix(pool[dst], hashmix(pool[src]))
        for src in range(_POOL, len(words)):
            for dst in range(_POOL):
                pool[dst] = mix(pool[dst], hashmix(words[src]))
        hb = _INIT_B
        state = []
        for i in range(8):
            v = pool[i % _POOL] ^ np.uint32(hb)
            hb = (hb * _MULT_B) & _M32
            v = v * np.uint32(hb)
            state.append(v ^ (v >> np.uint32(_XSHIFT)))
    s = np.stack(state, axis=1).astype(np.uint64)            # (R, 8) 32-bit words
    return s[:, 0::2] | (s[:, 1::2] << np.uint64(32))          # little-endian pairs -> (R, 4)


def generators(prefix: Sequence[int], runs: Sequence[int] | np.ndarray) -> list[Generator]:
    """Generators in the state of ``default_rng([*prefix, r])`` for each ``r``."""
    return [Generator(PCG64(_Words(w))) for w in seed_words(prefix, runs)]
