"""Compiled loops (numba) for the numpy engine's large searches: unpacking keys into rows, and
finding the moves whose activities hold in each frontier state, already in the reference's order.

Imported only when numba imports and the search is large (vectorised.HASH_FROM, as the hash set
of esm/check/hashset.py): importing numba costs more than it saves on a small space. Each
function gives exactly the arrays of its numpy counterpart in vectorised.py (tests run both),
and the machine code is cached beside this module (esm/check/jit.py), so compiling is paid
once per machine."""
from __future__ import annotations

import numpy as np

from .jit import njit

FLOAT_SIZES = 2**32  # slot sizes up to this are divided in floating point (exact, see _digits)
FLOAT_SPAN = 2**62  # … when the word's values stay below this (no int64 overflow in q * size)
BLOCK = 256  # states matched between two checks of the output's room


@njit(nogil=True)
def _digits(values, slots, sizes, lo, out, by_float):
    """Write the mixed-radix digits of `values` (one word per state, consumed) into rows
    `out[slot]`, `slots` least significant first.

    Division by a slot's size is the cost of unpacking, and integer division does not pipeline;
    so where `by_float` says it is exact it is done in float64: a first quotient within 2^11 of
    the true one (v < 2^62, relative error 3·2^-53), then the remainder, below 2^44 and so exact
    in a double, divided again, which leaves the quotient off by at most one (the remainder's
    error, 2^-40, is below the gap 1/size between its quotients), fixed by one step."""
    n = len(values)
    for j in range(len(slots)):
        s = slots[j]
        size, low = sizes[s], lo[s]
        row = out[s]
        if size == 1:
            for i in range(n):
                row[i] = low
        elif not by_float or size > FLOAT_SIZES:
            for i in range(n):
                v = values[i]
                q = v // size
                row[i] = v - q * size + low
                values[i] = q
        else:
            inv = 1.0 / size
            for i in range(n):
                v = values[i]
                q = np.int64(np.float64(v) * inv)
                r = v - q * size
                q2 = np.int64(np.float64(r) * inv)
                q += q2
                r -= q2 * size
                step = np.int64(r >= size) - np.int64(r < 0)
                row[i] = r - step * size + low
                values[i] = q + step


def unpack(words: np.ndarray, slots: list[np.ndarray], sizes: np.ndarray, lo: np.ndarray,
           spans: list[int]) -> np.ndarray:
    """Rows (n, variables), column-major, from keys as an (n, words) int64 array; `slots[k]`
    are word k's slots least significant first, `spans[k]` how many values word k holds."""
    out = np.empty((len(sizes), len(words)), dtype=np.int64)
    for k, word_slots in enumerate(slots):
        _digits(np.array(words[:, k], dtype=np.int64), word_slots, sizes, lo, out, spans[k] <= FLOAT_SPAN)
    return out.T


@njit(nogil=True)
def match(rows, keys, delta, lead_slot, lead_lo, lead_codes, lead_base, code_start, record_move,
          second_slot, second_code, more_start, more_slot, more_code, free, width, ordered, guess):
    """The (state, move) pairs whose activities all hold, by state, then by move: the order of
    the reference; with one-word `keys` (else empty), the successors' keys too (the state's key
    plus the move's `delta`). `rows` is (variables, n). A move is found through its lead
    participant's (slot, code): records code_start[t]..code_start[t + 1] - 1 for code t of lead
    slot j (t = lead_base[j] + code - lead_lo[j]), each a move, its second participant's (slot,
    code) and the rest's (more_start[e]..); moves with no activity (`free`) hold everywhere
    (vectorised._match_index makes the arrays). `width` bounds the moves of one state;
    `ordered`: the lead slots meet their moves in increasing order, so a state's moves are
    written as found, with no sorting."""
    n = rows.shape[1]
    with_keys = len(keys) > 0
    cap = max(guess, 16)
    source = np.empty(cap, dtype=np.int64)
    move = np.empty(cap, dtype=np.int32)
    succ = np.empty(cap if with_keys else 0, dtype=np.int64)
    found = 0
    buf = np.empty(width, dtype=np.int32)
    for block in range(0, n, BLOCK):
        last = min(block + BLOCK, n)
        if found + (last - block) * width > cap:  # room for the block's moves: checked per
            cap = max(2 * cap, found + (last - block) * width)  # block, not per state, so that
            source = _grown(source, found, cap)  # the arrays stay put in the loop below
            move = _grown(move, found, cap)
            if with_keys:
                succ = _grown(succ, found, cap)
        found = _match_block(rows, keys, delta, lead_slot, lead_lo, lead_codes, lead_base, code_start,
                             record_move, second_slot, second_code, more_start, more_slot, more_code,
                             free, ordered, block, last, source, move, succ, found, buf)
    return source[:found], move[:found], succ[:found]


@njit(nogil=True)
def _match_block(rows, keys, delta, lead_slot, lead_lo, lead_codes, lead_base, code_start, record_move,
                 second_slot, second_code, more_start, more_slot, more_code, free, ordered,
                 first, last, source, move, succ, found, buf):
    """kernels.match over states first..last-1, the arrays having room; the new `found`."""
    with_keys = len(keys) > 0
    for i in range(first, last):
        key = keys[i] if with_keys else 0
        count = 0
        for j in range(len(lead_slot)):
            c = rows[lead_slot[j], i] - lead_lo[j]
            if c < 0 or c >= lead_codes[j]:
                continue
            t = lead_base[j] + c
            for e in range(code_start[t], code_start[t + 1]):
                ok = np.int64(rows[second_slot[e], i] == second_code[e])
                for o in range(more_start[e], more_start[e + 1]):
                    ok &= np.int64(rows[more_slot[o], i] == more_code[o])
                m = record_move[e]
                if ordered:  # written in place, kept (counted) only if it holds: no branch
                    source[found] = i
                    move[found] = m
                    if with_keys:
                        succ[found] = key + delta[m]
                    found += ok
                else:
                    buf[count] = m
                    count += ok
        if ordered:
            continue
        for f in free:
            buf[count] = f
            count += 1
        _sort_small(buf, count)
        for a in range(count):
            source[found] = i
            move[found] = buf[a]
            if with_keys:
                succ[found] = key + delta[buf[a]]
            found += 1
    return found


@njit(nogil=True)
def _grown(array, used, cap):
    bigger = np.empty(cap, dtype=array.dtype)
    bigger[:used] = array[:used]
    return bigger


@njit(nogil=True)
def _sort_small(buf, count):
    """Insertion sort of buf[:count]: a state has few moves."""
    for a in range(1, count):
        m = buf[a]
        b = a - 1
        while b >= 0 and buf[b] > m:
            buf[b + 1] = buf[b]
            b -= 1
        buf[b + 1] = m


# ---------------------------------------------------------------- the hash set (hashset.py)

EMPTY = 0  # an empty bucket: a bucket holds its key + 1 (keys are ≥ 0 and < 2^63 - 1), so a
# table starts as np.zeros, pages the kernel hands out zeroed (no pass filling them)
GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # Fibonacci hashing


@njit(nogil=True)
def _home(k, size):
    """The home bucket of k (a key + 1): the top 32 bits of its hash scaled to the size (no
    division)."""
    return (((np.uint64(k) * GOLDEN) >> np.uint64(32)) * size) >> np.uint64(32)


@njit(nogil=True)
def _put(table, k, b, size):
    """Put k (a key + 1) in the table, probing linearly from bucket b; whether it was not there.
    A full table is an error after one cycle (the callers grow it long before: FULL)."""
    for _ in range(len(table)):
        held = table[b]
        if held == k:
            return False
        if held == EMPTY:
            table[b] = k
            return True
        b += np.uint64(1)
        if b == size:
            b = np.uint64(0)
    raise RuntimeError("the hash visited set is full")


@njit(nogil=True)
def insert(table, keys, fresh):
    """Insert `keys` into `table`, in order; write the positions of those not there before
    (first occurrences only) into `fresh`, increasing; return how many. (Probing the keys in
    the order of their home buckets, to sweep a large table once, was slower: the sort costs
    more than the misses it saves.)"""
    size = np.uint64(len(table))
    found = 0
    for i in range(len(keys)):
        held = keys[i] + 1
        if _put(table, held, _home(held, size), size):
            fresh[found] = i
            found += 1
    return found


@njit(nogil=True)
def rehash(old, table):
    """Insert the keys of table `old` into the empty `table`, in bucket order (so the new
    table is written nearly in order too: a bucket is monotone in the hash)."""
    size = np.uint64(len(table))
    for b in range(len(old)):
        k = old[b]
        if k != EMPTY:
            _put(table, k, _home(k, size), size)


@njit(nogil=True)
def number_buckets(table, keys, values):
    """values[b] = i for the bucket b that holds keys[i] (every key is in the table)."""
    size = np.uint64(len(table))
    for i in range(len(keys)):
        values[_find(table, keys[i] + 1, size)] = i


@njit(nogil=True)
def numbers_of(table, values, keys, out):
    """out[i] = the number number_buckets gave keys[i] (every key is in the table)."""
    size = np.uint64(len(table))
    for i in range(len(keys)):
        out[i] = values[_find(table, keys[i] + 1, size)]


@njit(nogil=True)
def _find(table, k, size):
    """The bucket holding k (a key + 1, in the table). A key not there is an error, at the first
    empty bucket or after one cycle: a caller's mistake must not probe for ever."""
    b = _home(k, size)
    for _ in range(len(table)):
        held = table[b]
        if held == k:
            return b
        if held == EMPTY:
            break
        b += np.uint64(1)
        if b == size:
            b = np.uint64(0)
    raise LookupError("a state looked up is not in the hash visited set")
