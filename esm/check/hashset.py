"""A visited set of one-word keys as an open-addressing hash table, compiled with numba.

The numpy engine's sorted visited set pays `unique` + `searchsorted` + merges for every chunk;
here each candidate is looked up and inserted in one pass of compiled code (kernels.insert),
so the first occurrence of a new key is the one reported, as the sorted set's `unique` does.
Keys are non-negative (mixed-radix packing); a bucket holds its key + 1, 0 when empty. numba
compiles on first use and caches the machine code beside kernels.py (esm/check/jit.py), so the
compile cost is paid once per machine; the engine takes this set only for large searches
(`HASH_FROM`)."""
from __future__ import annotations

import numpy as np

MAX_LOAD = 0.55  # keys per bucket before the table grows (by half): at 0.7 probing took a third longer
FULL = 0.9  # keys per bucket never passed, even by a call that finds more new keys than expected



def _kernels():
    """The compiled loops (esm/check/kernels.py), imported on first use: numba takes a moment."""
    from . import kernels

    return kernels


def available() -> bool:
    """Whether numba imports here (a declared dependency; the sorted set is the fallback)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


class HashVisited:
    """A set of int64 keys ≥ 0; `fresh` inserts and says which were new."""

    def __init__(self, keys: np.ndarray):
        self.table = np.zeros(0, dtype=np.int64)
        self.forget_unkept(keys)

    def forget_unkept(self, stored: np.ndarray) -> None:
        """The set of the `stored` keys alone: without the candidates `fresh` inserted past
        where a search stopped, which its store never got (rebuilt, once, at the stop)."""
        self.size = 0
        self.table = None  # the old table freed before the new one is allocated
        self.table = np.zeros(_buckets(len(stored)), dtype=np.int64)  # empty (kernels.EMPTY)
        self.last_new = len(stored)  # keys the last `fresh` found new
        self.fresh(stored)
        self.last_new = 0  # those were the search's so far, not a chunk's

    @property
    def nbytes(self) -> int:
        return self.table.nbytes

    def fresh(self, keys: np.ndarray) -> np.ndarray:
        """The positions in `keys` of the first occurrences of keys not in the set (increasing),
        all of them inserted."""
        # Grow when the new keys to expect (twice the last call's: a BFS level's chunks find
        # alike numbers) would pass MAX_LOAD, or when all the candidates, were they new, would
        # pass FULL (linear probing must meet an empty bucket). Growing as if every candidate
        # were new left a third of the table empty for nothing.
        expected = self.size + min(len(keys), 2 * self.last_new)
        if expected > MAX_LOAD * len(self.table) or self.size + len(keys) > FULL * len(self.table):
            self._grow(max(expected, int((self.size + len(keys)) * MAX_LOAD / FULL) + 1))
        out = np.empty(len(keys), dtype=np.int64)
        found = _kernels().insert(self.table, np.ascontiguousarray(keys, dtype=np.int64), out)
        self.size += found
        self.last_new = found
        return out[:found]

    def numbering(self, keys: np.ndarray, dtype: np.dtype):
        """A function giving keys of the set their positions in `keys` (every key of the set,
        once each): a hash lookup per key, where a sorted copy would take a binary search."""
        values = np.empty(len(self.table), dtype=dtype)
        _kernels().number_buckets(self.table, np.ascontiguousarray(keys, dtype=np.int64), values)

        def numbers(found: np.ndarray) -> np.ndarray:
            out = np.empty(len(found), dtype=dtype)
            _kernels().numbers_of(self.table, values, np.ascontiguousarray(found, dtype=np.int64), out)
            return out
        return numbers

    def keep(self, keys: np.ndarray) -> None:
        """Nothing: `fresh` inserted them already (the sorted set's interface)."""

    def _grow(self, need: int) -> None:
        if need > MAX_LOAD * (2**32 - 1):
            raise MemoryError("the hash visited set holds at most 2.5 billion states")
        old, self.table = self.table, np.zeros(_buckets(need), dtype=np.int64)
        _kernels().rehash(old, self.table)


def _buckets(keys: int) -> int:
    """Room for `keys` at MAX_LOAD and half as many again (the table grows by half), at least
    1024 and below 2^32 (the bucket is the top 32 bits of the hash scaled to the size)."""
    return min(max(1024, int(1.5 * keys / MAX_LOAD)), 2**32 - 1)
