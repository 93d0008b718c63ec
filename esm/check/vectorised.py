"""A vectorised breadth-first explorer: whole BFS levels at a time over numpy arrays of states.

States are packed into one int64 key each (mixed radix over the variables' types), so the
visited set is a sorted array and membership is `searchsorted`. Each level is expanded action by
action over all of its states at once; the candidates are then put back in the order the
reference explorer (`esm.check.reference`) would produce them — by source state, then by action — so
both engines discover the same states in the same order, report the same first violations and
rebuild the same shortest traces. The reference stays the oracle: tests compare the two.
Large searches (HASH_FROM states on, when numba imports) run the hot loops compiled
(esm/check/kernels.py: unpacking, matching the moves' activities, the hash visited set); the
numpy code beside each gives the same arrays, and is what runs without numba.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..base.errors import is_interrupt
from ..base.text import count
from ..lang.evaluate import evaluate
from ..lang.model import Action, Const, Expr, System, Variable
from . import hashset
from .moves import Move, moves_of
from .product import Product, RuntimeFault, Step
from .reference import (
    DEFAULT_MAX_MEMORY,
    DEFAULT_MAX_STATES,
    STATE_KINDS,
    Exploration,
    MemoryBudget,
    Violation,
    _with_violation,
    witness,
)
from .trace import Trace
from .vector_eval import Bounds, evaluate_many_checked, fits

HASH_FROM = 1 << 17  # stored states from which the visited set is a compiled hash table
NARROW_LEVELS = 256  # BFS levels after which a narrow search goes on compiled (narrow.py) …
NARROW_WIDTH = 16  # … if its levels held fewer states than this on average
CHUNK = 1 << 16  # frontier states expanded together at most; bounds the memory of one expansion
STATE_BYTES = 112  # per stored state (a bound, with the temporaries): key, parent, move, visited set
WORD_BYTES = 40  # per stored state and word of its key beyond the first: the key, the visited set


def state_bytes(packing: "Packing") -> int:
    """What a stored state costs, its key's words counted."""
    return STATE_BYTES + WORD_BYTES * (packing.words - 1)
GRAPH_EDGE_BYTES = 12  # per edge of a kept graph: source, target (int32), move


def expansion_bytes(variables: int, successors: float) -> int:
    """What one frontier state costs while its chunk is expanded: its row unpacked, and per
    successor a candidate (key, source, move, sorted copies) and its row unpacked to check it."""
    return int(48 * variables + successors * (24 * variables + 64))


class _Chunking:
    """How many frontier states to expand at once: as many as fit in a quarter of the memory
    bound (the rest is for the stored states), judged by the most successors per state seen so
    far, with a margin of two (a BFS level's fan-out rarely jumps more than that)."""

    def __init__(self, variables: int, max_memory: int):
        self.variables, self.memory = variables, max_memory // 4
        self.fanout = 1.0

    def observe(self, states: int, successors: int) -> None:
        if states:
            self.fanout = max(self.fanout, successors / states)

    @property
    def size(self) -> int:
        return max(1, min(CHUNK, self.memory // expansion_bytes(self.variables, 2 * self.fanout)))


WORD_VALUES = 2**63 - 1  # values one word of a key holds (tests make it small, to cut states up)


class NotPackable(Exception):
    """A variable has too many values for one 63-bit word of the numpy engine's key."""


@dataclass
class _Move:
    """A move of the product (esm.check.moves) with each update's variable, for the range check."""

    actions: tuple[Action, ...]
    activities: tuple[tuple[int, int, int], ...]  # (activity slot, source code, dest code)
    guards: tuple[Expr, ...]
    updates: tuple[tuple[int, Expr, Variable], ...]
    move: Move


class Packing:
    """Mixed-radix packing of states (tuples of ints) into keys and back.

    The slots are cut into runs whose values fit one 63-bit word each (the last slot varies
    fastest, as in a single word). A state of one word is an int64 key; a state of several
    words is a key of `words` × 8 bytes (a numpy void, compared and sorted bytewise: the
    visited set needs an order, not the numeric one), whose words `words_of` gives as an
    (n, words) int64 array. So more variables, wider types and fifo contents stay on the engine."""

    def __init__(self, variables: list[Variable]):
        wide = next((v for v in variables if not fits((v.type.lo, v.type.hi))), None)
        if wide is not None:
            raise NotPackable(f"the values of {wide.qualname} ({wide.type}) do not fit in 64 bits")
        huge = next((v for v in variables if v.type.size >= 2**63), None)
        if huge is not None:  # said in bits: a float of the count itself overflows past 2^1024
            raise NotPackable(f"{huge.qualname} ({huge.type}) needs {(huge.type.size - 1).bit_length()} "
                              "bits; at most 63 fit in a word of the numpy engine's key")
        sizes = [v.type.size for v in variables]
        word, mult = [0] * len(sizes), [1] * len(sizes)
        used, w = 1, 0
        for i in range(len(sizes) - 1, -1, -1):
            if used > 1 and used * sizes[i] > WORD_VALUES:
                used, w = 1, w + 1
            word[i], mult[i] = w, used
            used *= sizes[i]
        self.words = w + 1
        self.lo = np.array([v.type.lo for v in variables], dtype=np.int64)
        self.bounds = [(v.type.lo, v.type.hi) for v in variables]
        self.sizes = np.array(sizes, dtype=np.int64)
        self.mult = np.array(mult, dtype=np.int64)
        self.word = self.words - 1 - np.array(word, dtype=np.int64)  # word 0 holds the first slots
        self.dtype = np.dtype(np.int64) if self.words == 1 else np.dtype((np.void, 8 * self.words))
        self._slots = [np.flatnonzero(self.word == k) for k in range(self.words)]
        self._low_first = [slots[::-1].copy() for slots in self._slots]  # for kernels.unpack
        self.spans = [int(np.prod([sizes[s] for s in slots], dtype=object)) for slots in self._slots]

    def pack(self, rows: np.ndarray) -> np.ndarray:
        if self.words == 1:
            return ((rows - self.lo) * self.mult).sum(axis=1)
        words = np.empty((len(rows), self.words), dtype=np.int64)
        for k, slots in enumerate(self._slots):
            words[:, k] = ((rows[:, slots] - self.lo[slots]) * self.mult[slots]).sum(axis=1)
        return self.keys_of(words)

    def unpack(self, keys: np.ndarray, compiled: bool = False) -> np.ndarray:
        """Rows of values (column-major) from keys; `compiled`: by kernels.unpack, the same rows."""
        if compiled:
            from . import kernels

            return kernels.unpack(self.words_of(keys), self._low_first, self.sizes, self.lo, self.spans)
        if self.words == 1:  # column-major: the engine reads rows column by column
            return ((keys[None, :] // self.mult[:, None]) % self.sizes[:, None] + self.lo[:, None]).T
        words = self.words_of(keys)
        rows = np.empty((len(keys), len(self.lo)), dtype=np.int64, order="F")
        for k, slots in enumerate(self._slots):
            rows[:, slots] = (words[:, k, None] // self.mult[slots]) % self.sizes[slots] + self.lo[slots]
        return rows

    def words_of(self, keys: np.ndarray) -> np.ndarray:
        """The keys as an (n, words) int64 array (a view where it can be)."""
        if self.words == 1:
            return keys[:, None]
        return np.ascontiguousarray(keys).view(np.int64).reshape(len(keys), self.words)

    def keys_of(self, words: np.ndarray) -> np.ndarray:
        """Keys from an (n, words) int64 array."""
        if self.words == 1:
            return words[:, 0]
        return np.ascontiguousarray(words, dtype=np.int64).view(self.dtype).reshape(len(words))

    def shift(self, keys: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Keys plus a change of their words (one int64 per key for one word, else (n, words))."""
        if self.words == 1:
            return keys + delta
        return self.keys_of(self.words_of(keys) + delta)

    def delta(self, n: int, constant: dict[int, int]) -> np.ndarray:
        """A change for n keys, starting at `constant` (slot -> change of its value) in each."""
        if self.words == 1:
            return np.full(n, sum(d * int(self.mult[s]) for s, d in constant.items()), dtype=np.int64)
        row = np.zeros(self.words, dtype=np.int64)
        for s, d in constant.items():
            row[self.word[s]] += d * int(self.mult[s])
        return np.tile(row, (n, 1))

    def add(self, delta: np.ndarray, slot: np.ndarray, change: np.ndarray) -> None:
        """Add `change` of the value of `slot` (per key) to `delta`, in place."""
        if self.words == 1:
            delta += change * self.mult[slot]
        else:
            delta[np.arange(len(delta)), self.word[slot]] += change * self.mult[slot]


class _Visited:
    """A set of keys: a sorted main array plus a small sorted buffer merged when it grows,
    so that inserting n keys costs O(n log n) overall."""

    def __init__(self, dtype: np.dtype = np.dtype(np.int64)) -> None:
        self.main = np.empty(0, dtype=dtype)
        self.buffer = np.empty(0, dtype=dtype)

    @property
    def nbytes(self) -> int:
        return self.main.nbytes + self.buffer.nbytes

    def contains(self, keys: np.ndarray) -> np.ndarray:
        return _member(self.main, keys) | _member(self.buffer, keys)

    def fresh(self, keys: np.ndarray) -> np.ndarray:
        """The positions in `keys` of the first occurrences of keys not in the set, increasing
        (not inserted: `keep` inserts those the search keeps)."""
        uniq, first = np.unique(keys, return_index=True)
        return np.sort(first[~self.contains(uniq)])

    def keep(self, keys: np.ndarray) -> None:
        self.add(keys)

    def forget_unkept(self, stored: np.ndarray) -> None:
        """Nothing: the set holds only what `keep` got, the `stored` keys."""

    def add(self, keys: np.ndarray) -> None:
        self.buffer = np.sort(np.concatenate([self.buffer, keys]))
        if len(self.buffer) * 8 > len(self.main):
            self.main = np.sort(np.concatenate([self.main, self.buffer]))
            self.buffer = self.buffer[:0]


def _member(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    if len(sorted_keys) == 0:
        return np.zeros(len(keys), dtype=bool)
    pos = np.searchsorted(sorted_keys, keys)
    pos[pos == len(sorted_keys)] = 0
    return sorted_keys[pos] == keys


def _moves(system: System) -> list[_Move]:
    """The product's moves, in the reference's order."""
    variables = system.variables
    return [_Move(m.actions, m.activities, m.guards, tuple((s, e, variables[_first_slot(s)]) for s, e in m.updates), m)
            for m in moves_of(system)]


def _first_slot(target) -> int:
    """A slot of an assignment target (for a run-time indexed one, its first member's: all
    members have one type)."""
    return target if isinstance(target, int) else target.slots[0]


def _target_slots(target, rows: np.ndarray, bounds: Bounds) -> tuple[np.ndarray, np.ndarray]:
    """The slot an assignment writes in each row, and the rows whose run-time index is out of
    range (their slot is then the first member's)."""
    if isinstance(target, int):
        return np.full(len(rows), target, dtype=np.int64), np.zeros(len(rows), dtype=bool)
    index, err = evaluate_many_checked(target.index, rows, bounds)
    bad = np.asarray(err | (index < target.lo) | (index > target.hi), dtype=bool)
    offset = np.where(bad, 0, index - target.lo).astype(np.int64)
    return np.asarray(target.slots, dtype=np.int64)[offset], bad


class _ActivityGroups:
    """The frontier states by activity: for each (activity slot, code), the increasing indexes of
    the states in it, made on first use by one stable counting sort of the slot's column, so
    that a move selects its states without masking the whole frontier."""

    def __init__(self, frontier: np.ndarray):
        self.frontier = frontier
        self.groups: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # slot -> (order, starts)

    def of(self, slot: int, code: int) -> np.ndarray:
        if slot not in self.groups:
            column = self.frontier[:, slot]
            small = column.astype(np.uint8) if len(column) and column.max() < 256 and column.min() >= 0 else column
            order = np.argsort(small, kind="stable")  # radix sort for one-byte codes
            starts = np.searchsorted(small[order], np.arange(int(column.max(initial=0)) + 2))
            self.groups[slot] = (order, starts)
        order, starts = self.groups[slot]
        if code < 0 or code + 1 >= len(starts):
            return order[:0]
        return order[starts[code]: starts[code + 1]]

    def select(self, activities: tuple[tuple[int, int, int], ...]) -> np.ndarray:
        """The states in every participant's source activity, increasing."""
        if not activities:
            return np.arange(len(self.frontier))
        picked = [self.of(slot, src) for slot, src, _ in activities]
        first = min(range(len(picked)), key=lambda k: len(picked[k]))
        sel = picked[first]
        for k, (slot, src, _) in enumerate(activities):
            if k != first and len(sel):
                sel = sel[self.frontier[sel, slot] == src]
        return sel


class _Gathered:
    """The frontier's rows `sel` as vector_eval reads them, column by column: only the columns an
    expression reads are gathered, never whole rows."""

    def __init__(self, frontier: np.ndarray, sel: np.ndarray):
        self.frontier, self.sel = frontier, sel
        self.shape = (len(sel), frontier.shape[1])
        self.columns: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.sel)

    def __getitem__(self, index):
        rows, column = index
        if isinstance(rows, slice):  # [:, slot]: one column, kept for the move's other reads
            found = self.columns.get(column)
            if found is None:
                found = self.columns[column] = self.frontier[self.sel, column]
            return found
        return self.frontier[self.sel[rows], column]


@dataclass
class _Expansion:
    """The successors of a chunk of frontier states, in the reference's order."""

    source: np.ndarray  # index within the chunk
    move: np.ndarray
    keys: np.ndarray  # packed successor states
    fault_state: np.ndarray  # chunk indexes of states where a move has a run-time fault
    fault_move: np.ndarray  # … and those moves


class _MoveTable:
    """The moves as the search applies them: each one's constant change of the key (its
    activities' codes), those whose guards or updates must be evaluated, and for the compiled
    matching (kernels.match) the moves indexed by their lead participant's activity."""

    def __init__(self, moves: list[_Move], packing: Packing):
        self.moves, self.packing = moves, packing
        changes = [packing.delta(1, {slot: dest - src for slot, src, dest in m.activities})[0] for m in moves]
        self.delta = np.array(changes, dtype=np.int64).reshape((len(moves),) + (() if packing.words == 1 else (packing.words,)))
        self.evaluated = np.array([bool(m.updates) or any(not (isinstance(g, Const) and g.value != 0) for g in m.guards)
                                   for m in moves], dtype=bool)
        self._index: tuple | None = None
        self.fanout = 4.0  # most pairs per state seen: the compiled matching's first allocation

    def match(self, frontier: np.ndarray, frontier_keys: np.ndarray, compiled: bool) -> tuple:
        """The (state, move) pairs of the frontier whose activities hold, by state, then move,
        and the successors' keys (their activities changed; None where not computed here)."""
        if compiled:
            from . import kernels

            one_word = self.packing.words == 1
            source, move, keys = kernels.match(
                np.ascontiguousarray(frontier.T), frontier_keys if one_word else frontier_keys[:0].view(np.int64),
                self.delta if one_word else self.delta[:0, 0], *self.index(), int(self.fanout * len(frontier)) + 16)
            self.fanout = max(self.fanout, 1.1 * len(source) / max(len(frontier), 1))
            return source, move, keys if one_word else None
        groups = _ActivityGroups(frontier)
        sources, ids = [], []
        for mi, move in enumerate(self.moves):
            sel = groups.select(move.activities)
            if len(sel):
                sources.append(sel)
                ids.append(mi)
        if not sources:
            return np.empty(0, np.int64), np.empty(0, np.int32), None
        order = _by_source(sources, len(frontier))
        move = np.repeat(np.array(ids, dtype=np.int32), [len(s) for s in sources])
        return np.concatenate(sources)[order], move[order], None

    def index(self) -> tuple:
        """The arrays kernels.match reads (made once)."""
        if self._index is None:
            self._index = _match_index(self.moves, self.packing)
        return self._index


def _match_index(moves: list[_Move], packing: Packing) -> tuple:
    """The moves as kernels.match finds them: by the (slot, code) of their lead (first)
    participant's activity, one record per move: the move, its second participant's (slot,
    code) (the lead's own where there is none: a check that always holds) and the range of the
    rest in `more`; moves without an activity apart (`free`)."""
    by_lead: dict[int, dict[int, list[int]]] = {}
    free = []
    for mi, move in enumerate(moves):
        acts = move.activities
        if not acts:
            free.append(mi)
        elif 0 <= acts[0][1] - packing.lo[acts[0][0]] < packing.sizes[acts[0][0]]:
            by_lead.setdefault(acts[0][0], {}).setdefault(acts[0][1], []).append(mi)
    lead = sorted(by_lead)
    lo = [int(packing.lo[s]) for s in lead]
    codes = [int(packing.sizes[s]) for s in lead]
    records = [m for j, s in enumerate(lead) for c in range(codes[j]) for m in by_lead[s].get(lo[j] + c, [])]
    start = np.cumsum([0] + [len(by_lead[s].get(lo[j] + c, [])) for j, s in enumerate(lead) for c in range(codes[j])])
    second = [(moves[m].activities[1] if len(moves[m].activities) > 1 else moves[m].activities[0])[:2]
              for m in records]  # alone, the lead's own (slot, code): a check that holds
    rest = [[(slot, src) for slot, src, _ in moves[m].activities[2:]] for m in records]
    more = [p for r in rest for p in r]
    # Widest state: the longest list of each lead slot, and every free move.
    width = sum(max(len(x) for x in by_lead[s].values()) for s in lead) + len(free)
    spans = [(min(min(x) for x in by_lead[s].values()), max(max(x) for x in by_lead[s].values())) for s in lead]
    ordered = not free and all(a[1] < b[0] for a, b in zip(spans, spans[1:]))
    i64 = (lambda xs: np.array(xs, dtype=np.int64))
    return (i64(lead), i64(lo), i64(codes), i64(np.cumsum([0] + codes)[:-1]), i64(start),
            np.array(records, dtype=np.int32), i64([s for s, _ in second]), i64([c for _, c in second]),
            i64(np.cumsum([0] + [len(r) for r in rest])), i64([s for s, _ in more]), i64([c for _, c in more]),
            np.array(free, dtype=np.int32), max(width, 1), ordered)


def _expand(frontier: np.ndarray, frontier_keys: np.ndarray, table: _MoveTable,
            compiled: bool = False) -> _Expansion:
    """Every enabled move from every frontier state. A successor's key is its source's key plus
    the change of the few slots the move writes, so successors are never packed in full.
    `compiled`: the activities are matched by kernels.match (else by numpy, the same pairs)."""
    packing = table.packing
    source, move, keys = table.match(frontier, frontier_keys, compiled)
    if keys is None:
        keys = packing.shift(frontier_keys[source], table.delta[move])
    faults, fault_moves = [], []
    picked = np.flatnonzero(table.evaluated[move]) if table.evaluated.any() else move[:0]
    if len(picked):  # moves with guards or updates, each over the states where its activities hold
        enabled = np.ones(len(move), dtype=bool)
        by_move = picked[np.argsort(move[picked], kind="stable")]
        for pos in np.split(by_move, np.flatnonzero(np.diff(move[by_move])) + 1):
            mi = int(move[pos[0]])
            sel = source[pos]
            ok, error, change = _evaluate(table.moves[mi], frontier, sel, packing)
            enabled[pos] = ok
            if change is not None:
                keys[pos] = packing.shift(keys[pos], change)
            if error.any():
                faults.append(sel[error])
                fault_moves.append(np.full(int(error.sum()), mi, dtype=np.int32))
        if not enabled.all():
            keep = np.flatnonzero(enabled)
            source, move, keys = source[keep], move[keep], keys[keep]
    fault_state = np.concatenate(faults) if faults else np.empty(0, np.int64)
    fault_move = np.concatenate(fault_moves) if faults else np.empty(0, np.int32)
    return _Expansion(source, move, keys, fault_state, fault_move)


def _evaluate(move: _Move, frontier: np.ndarray, sel: np.ndarray, packing: Packing):
    """A move's guards and updates over the frontier states `sel` (its activities hold there):
    where it is enabled, where it has a run-time fault, and the change of the key its updates
    make (None without updates). The packing's bounds are the slots' type ranges, for the
    exactness of the arithmetic (vector_eval)."""
    bounds = packing.bounds
    sub = _Gathered(frontier, sel)
    enabled = np.ones(len(sel), dtype=bool)
    error = np.zeros(len(sel), dtype=bool)
    for guard in move.guards:  # the reference evaluates the second guard only if the first holds
        if isinstance(guard, Const) and guard.value != 0:
            continue  # true everywhere, and no error
        value, err = evaluate_many_checked(guard, sub, bounds)
        error |= enabled & err
        enabled &= (value != 0) & ~err
    if not move.updates:
        return enabled, error, None
    delta = packing.delta(len(sel), {})
    written: list[np.ndarray] = []
    for target, expr, var in move.updates:
        value, err = evaluate_many_checked(expr, sub, bounds)
        slot, slot_err = _target_slots(target, sub, bounds)
        bad = enabled & (err | slot_err | (value < var.type.lo) | (value > var.type.hi))
        for other in written:  # two run-time indexes naming one member: a run-time error
            bad |= enabled & (slot == other)
        error |= bad
        enabled &= ~bad
        written.append(slot)
        # Where enabled the value is within its type, so int64 even if computed exactly.
        old = sub[:, target] if isinstance(target, int) else sub[np.arange(len(sel)), slot]
        new = np.where(enabled, value, old).astype(np.int64)
        packing.add(delta, slot, new - old)
    return enabled, error, delta


def _by_source(sources: list[np.ndarray], states: int) -> np.ndarray:
    """The order that sorts the candidates (concatenated move by move) by source state, moves
    in order within a source: a counting sort, since a move meets each source at most once."""
    counts = np.zeros(states, dtype=np.int64)
    for src in sources:
        counts[src] += 1
    start = np.cumsum(counts) - counts  # where each source's candidates begin
    order = np.empty(int(counts.sum()), dtype=np.int64)
    at = 0
    for src in sources:
        order[start[src]] = np.arange(at, at + len(src))
        start[src] += 1
        at += len(src)
    return order


class _Store:
    """Discovered states by index: packed key, parent index, move from the parent, BFS level."""

    def __init__(self, capacity: int = 1024, dtype: np.dtype = np.dtype(np.int64), moves: int = 2**31 - 1):
        self.keys = np.empty(capacity, dtype=dtype)
        self.parent = np.empty(capacity, dtype=np.int32)  # int64 once there are 2^31 states
        self.move = np.empty(capacity, dtype=np.int16 if moves < 2**15 else np.int32)
        self.size = 0

    @property
    def nbytes(self) -> int:
        return self.keys.nbytes + self.parent.nbytes + self.move.nbytes

    def append(self, keys: np.ndarray, parents: np.ndarray, moves: np.ndarray) -> None:
        need = self.size + len(keys)
        self.reserve(need)
        self.keys[self.size: need] = keys
        self.parent[self.size: need] = parents
        self.move[self.size: need] = moves
        self.size = need

    def reserve(self, need: int) -> None:
        """Room for `need` states, with little slack (bytes per state)."""
        if need > len(self.keys):
            cap = max(need, len(self.keys) * 9 // 8)
            for name in ("keys", "parent", "move"):
                self._grow(name, cap)

    def _grow(self, name: str, cap: int) -> None:
        """Make room for `cap` states in array `name`: in place where nothing else holds the
        array (realloc, which moves the pages of a large array without copying them), else by
        a copy."""
        if not (name == "parent" and cap >= 2**31 and self.parent.dtype != np.int64):
            try:
                getattr(self, name).resize(cap, refcheck=True)
                return
            except ValueError:  # a view of it is alive (or a tracer holds it)
                pass
        old = getattr(self, name)
        new = np.empty(cap, dtype=np.int64 if name == "parent" and cap >= 2**31 else old.dtype)
        new[: self.size] = old[: self.size]
        setattr(self, name, new)


def explore_vectorised(system: System, *, max_states: int = DEFAULT_MAX_STATES, deadlock: bool = True,
                       properties: list[str] | None = None, stop_early: bool = True,
                       on_progress: Callable[[Exploration], None] | None = None,
                       max_memory: int = DEFAULT_MAX_MEMORY, keep_graph: bool = False,
                       partial_graph: bool = False) -> Exploration:
    """Breadth-first exploration as `esm.check.reference.explore` does it (same states, same order, same
    verdicts and traces), level by level over numpy arrays. Raises NotPackable for state spaces
    whose states cannot be packed into 63 bits. `max_memory` bounds the bytes used (estimated;
    it stops the search as `max_states` does, at a different count than the reference's).
    With `keep_graph`, a complete search also gives its state graph as arrays (`VectorGraph`);
    with `partial_graph` too, so does one stopped by `max_states`: the graph of the states it
    expanded (`VectorGraph.expanded`), whose steps all lead to stored states."""
    search = _VectorSearch(system, max_states, deadlock, properties, stop_early, max_memory)
    result = search.run(on_progress)
    partial = partial_graph and result.limit == "states" and not result.interrupted
    if keep_graph and (result.complete or partial):
        if result.states * state_bytes(search.packing) + result.transitions * GRAPH_EDGE_BYTES > max_memory:
            result.stop_at_limit("memory")  # the verdicts found stand; the graph is given up
            return result
        try:
            began = time.monotonic()
            result.graph = state_graph(search, search.processed if partial else search.store.size)
            result.stored_bytes += result.graph.nbytes
            result.seconds += time.monotonic() - began  # the graph is part of the check's time
        except MemoryError:
            result.stop_at_limit("out-of-memory")
        except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C while the edges are made
            if not is_interrupt(exc):
                raise
            result.interrupted = True  # the statistics stand
    return result


@dataclass
class VectorGraph:
    """A state graph as arrays: state i is `keys[i]` (0 the initial state, discovery order);
    edge e goes from `source[e]` to `target[e]` by `moves[move[e]]`, in the reference's order."""

    packing: Packing
    moves: list[_Move]
    keys: np.ndarray
    source: np.ndarray
    target: np.ndarray
    move: np.ndarray
    expanded: int = -1  # states 0..expanded-1 have all their steps here; −1: every state
    cache: dict = field(default_factory=dict)  # what liveness derives from it, by fairness

    def __post_init__(self) -> None:
        if self.expanded < 0:
            self.expanded = len(self.keys)

    def states(self, indexes) -> list[tuple[int, ...]]:
        """The states at `indexes`, as the tuples the rest of the checker uses."""
        rows = self.packing.unpack(self.keys[np.asarray(indexes, dtype=np.int64)])
        return [tuple(int(v) for v in row) for row in rows]

    def step(self, move: int, source: tuple[int, ...]) -> Step:
        """The step `move` is, taken from state `source`."""
        return _step(self.moves[move], source)

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.keys, self.source, self.target, self.move))


def state_graph(search: "_VectorSearch", expanded: int) -> VectorGraph:
    """The edges of the states 0..expanded-1 of a search (all of whose successors it stored), by
    expanding them once more (chunk by chunk) and numbering each successor: by the compiled
    hash set where the search had one, else by binary search in the sorted keys. The edges are
    written in place (their count is the search's transitions, at most)."""
    store, packing = search.store, search.packing
    keys = store.keys[: store.size].copy()
    index = np.dtype(np.int32 if store.size < 2**31 else np.int64)
    if isinstance(search.visited, hashset.HashVisited):
        number = search.visited.numbering(keys, index)
    else:
        order = np.argsort(keys, kind="stable")
        ordered = keys[order]

        def number(found: np.ndarray) -> np.ndarray:
            return order[np.searchsorted(ordered, found)].astype(index)
    room = search.result.transitions
    source, target, move = np.empty(room, index), np.empty(room, index), np.empty(room, np.int32)
    at = 0
    for begin in range(0, expanded, CHUNK):
        frontier_keys = keys[begin: min(begin + CHUNK, expanded)]
        ex = _expand(packing.unpack(frontier_keys, search.compiled), frontier_keys, search.table,
                     search.compiled)
        end = at + len(ex.keys)
        if end > room:  # not expected (the search counted every step), but never a wrong graph
            room = max(end, 2 * room)
            source, target, move = (np.resize(a, room) for a in (source, target, move))
        source[at:end], target[at:end], move[at:end] = begin + ex.source, number(ex.keys), ex.move
        at = end
    source, target, move = (a[:at].copy() if at < room else a for a in (source, target, move))
    return VectorGraph(packing, search.moves, keys, source, target, move, expanded)


class _VectorSearch:
    def __init__(self, system: System, max_states: int, deadlock: bool,
                 properties: list[str] | None, stop_early: bool, max_memory: int = DEFAULT_MAX_MEMORY):
        self.system = system
        self.packing = Packing(system.variables)
        self.moves = _moves(system)
        self.table = _MoveTable(self.moves, self.packing)
        self.compiled = False  # compiled loops (kernels.py), taken with the hash set for large searches
        self.props = [p for p in system.properties if (properties is None or p.name in properties)
                      and p.kind in STATE_KINDS]
        self.chunking = _Chunking(len(system.variables), max_memory)
        budget = MemoryBudget(max_memory - self.chunking.memory, state_bytes(self.packing))
        self.max_states, self.deadlock, self.stop_early = max_states, deadlock, stop_early
        self.cap = min(max_states, budget.states)  # states allowed by both limits
        self.result = Exploration(system, engine="numpy", max_memory=max_memory)
        self.store = _Store(dtype=self.packing.dtype, moves=len(self.moves))
        self.visited = _Visited(self.packing.dtype)
        self.processed = 0  # frontier states expanded so far
        self.narrow = None  # the compiled narrow search (narrow.py) once taken, False if refused

    def trace_to(self, i: int) -> Trace:
        return _trace(self.system, self.packing, self.moves, self.store, i)

    def run(self, on_progress) -> Exploration:
        result, store = self.result, self.store
        start = time.monotonic()
        initial = np.array([self.system.initial_state()], dtype=np.int64)
        key = self.packing.pack(initial)
        store.append(key, np.array([-1]), np.array([-1], dtype=np.int32))
        self.visited.add(key)
        for name, k in self._first_violations(initial).items():
            self._record_invariant(name, k)
        frontier_start, level, finished = 0, 0, False
        try:
            while True:
                if frontier_start >= store.size:
                    finished = True
                    break
                level_end = store.size
                stop = False
                begin = frontier_start
                while begin < level_end:
                    end = min(begin + self.chunking.size, level_end)
                    stop = self._expand_chunk(begin, end)
                    begin = end
                    if store.size > level_end:
                        result.depth = level + 1
                    if on_progress is not None:
                        result.states, result.seconds = store.size, time.monotonic() - start
                        on_progress(result)
                    if stop:
                        break
                if stop:
                    break
                frontier_start, level = level_end, level + 1
                if frontier_start < store.size and self._stays_narrow(level):
                    finished = self._run_narrow(frontier_start, level, on_progress, start)
                    break
        except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C, maybe inside compiled code
            if not is_interrupt(exc):
                raise
            result.interrupted = True
        except MemoryError:  # the estimate was short: stop as at the bound, with what was found
            result.stop_at_limit("out-of-memory")
        result.states = store.size
        result.seconds = time.monotonic() - start
        result.complete = (finished or self.processed >= store.size) and not (
            result.interrupted or result.limit_reached)
        result.stored_bytes = store.nbytes + self.visited.nbytes
        return result

    def _stays_narrow(self, level: int) -> bool:
        """Whether to go on with the compiled narrow search (esm/check/narrow.py): after
        NARROW_LEVELS levels of fewer than NARROW_WIDTH states each on average, when numba
        imports and the spec compiles. Each BFS level costs the loop above a millisecond."""
        if self.narrow is not None or level < NARROW_LEVELS or self.store.size >= NARROW_WIDTH * level:
            return False
        self.narrow = False
        if not hashset.available():
            return False
        from .narrow import NarrowSearch, NotCompilable

        try:
            self.narrow = NarrowSearch(self)
        except NotCompilable:
            return False
        return True

    def _run_narrow(self, frontier_start: int, level: int, on_progress, start: float) -> bool:
        """The search from the level at `frontier_start` on, in compiled calls (narrow.py),
        the verdicts recorded between calls; whether it explored everything."""
        from . import narrow as N

        result, store = self.result, self.store
        search = self.narrow.compiled()
        if not isinstance(self.visited, hashset.HashVisited):
            self.visited = hashset.HashVisited(store.keys[: store.size])
        budget = MemoryBudget(result.max_memory, N.STATE_BYTES)
        self.cap = cap = min(self.max_states, budget.states)
        regs = np.zeros(N.REGISTERS, dtype=np.int64)
        regs[[N.SIZE, N.NEXT, N.LEVEL, N.LEVEL_END]] = store.size, frontier_start, level, store.size
        regs[N.TRANSITIONS], regs[N.ADDED] = result.transitions, self.visited.size
        regs[N.DEADLOCK] = N.UNDECIDED if result.deadlock is None else N.DECIDED_BEFORE
        regs[N.FAULT_STATE] = N.UNDECIDED if result.runtime_error is None else N.DECIDED_BEFORE
        decided = np.array([N.DECIDED_BEFORE if self._decided(p.name) else N.UNDECIDED for p in self.props],
                           dtype=np.int64)
        while True:
            store.reserve(store.size + self.narrow.width)
            status = search(store.keys, store.parent, store.move, self.visited.table, regs, decided, cap,
                            self.deadlock, self.stop_early, hashset.MAX_LOAD)
            store.size, self.processed = int(regs[N.SIZE]), int(regs[N.NEXT])
            self.visited.size = int(regs[N.ADDED])
            result.transitions = int(regs[N.TRANSITIONS])
            result.depth = int(regs[N.LEVEL]) + int(store.size > regs[N.LEVEL_END])
            self._narrow_verdicts(regs, decided)
            if status == N.GROW:
                store.reserve(store.size + 2 * self.narrow.width)
                if self.visited.size + self.narrow.width > hashset.MAX_LOAD * len(self.visited.table):
                    self.visited._grow(self.visited.size + self.narrow.width)
            elif status == N.LIMIT:
                result.stop_at_limit("states" if cap == self.max_states else "memory")
            elif status != N.PAUSED:
                return status == N.FINISHED
            if on_progress is not None:
                result.states, result.seconds = store.size, time.monotonic() - start
                on_progress(result)
            if result.limit_reached:
                return False

    def _narrow_verdicts(self, regs: np.ndarray, decided: np.ndarray) -> None:
        """Record what a compiled call found (the states deciding properties, a deadlock, a
        run-time fault), with their traces, as _expand_chunk does."""
        from . import narrow as N

        for p, found in zip(self.props, decided):
            if found >= 0:
                self._record_invariant(p.name, int(found))
        decided[decided >= 0] = N.DECIDED_BEFORE
        if regs[N.DEADLOCK] >= 0 and self.result.deadlock is None:
            self.result.deadlock = Violation(
                "deadlock", "deadlock", "deadlock: no step is possible",
                _with_violation(self.trace_to(int(regs[N.DEADLOCK])), {"kind": "deadlock"}))
        if regs[N.FAULT_STATE] >= 0 and self.result.runtime_error is None:
            self.result.runtime_error = _runtime_violation(self.system, int(regs[N.FAULT_STATE]), self.trace_to)

    def _choose_compiled(self) -> None:
        """From HASH_FROM states on, when numba imports, the compiled loops (esm/check/kernels.py)
        and for one-word keys the compiled hash set (esm/check/hashset.py): below, numba's import
        would cost more than it saves."""
        if self.compiled or self.store.size < HASH_FROM or not hashset.available():
            return
        self.compiled = True
        if self.packing.words == 1:
            self.visited = hashset.HashVisited(self.store.keys[: self.store.size])

    def _decided(self, name: str) -> bool:
        return name in self.result.violations or name in self.result.witnesses

    def _first_violations(self, rows: np.ndarray) -> dict[str, int]:
        """For each property not yet decided: the first row of `rows` violating it (an
        invariant) or satisfying it (a `reachable`; a row where it cannot be computed does not)."""
        found = {}
        for p in self.props:
            if self._decided(p.name) or not len(rows):
                continue
            value, err = evaluate_many_checked(p.formula, rows, self.packing.bounds)
            hit = (value == 0) | err if p.kind == "invariant" else (value != 0) & ~err
            bad = np.nonzero(hit)[0]
            if len(bad):
                found[p.name] = int(bad[0])
        return found

    def _record_invariant(self, name: str, index: int) -> None:
        """Record the first state found that decides property `name`: a counterexample, or a
        `reachable`'s witness."""
        if any(p.name == name and p.kind == "reachable" for p in self.props):
            self.result.witnesses[name] = witness(name, self.trace_to(index))
            return
        trace = self.trace_to(index)
        formula = next(p.formula for p in self.props if p.name == name)
        self.result.violations[name] = Violation(
            "invariant", name, f"property `{name}` is violated{_fault_note(formula, trace.states[-1])}",
            _with_violation(trace, {"kind": "invariant", "property": name}))

    def _expand_chunk(self, begin: int, end: int) -> bool:
        """Expand frontier states begin..end-1 exactly as the reference would, state by state and
        move by move; returns True when the reference would have stopped within this chunk."""
        result, store = self.result, self.store
        self._choose_compiled()
        frontier_keys = store.keys[begin:end].copy()  # no view: the store can then grow in place
        frontier = self.packing.unpack(frontier_keys, self.compiled)
        ex = _expand(frontier, frontier_keys, self.table, self.compiled)
        self.chunking.observe(len(frontier), len(ex.keys))
        fresh = self.visited.fresh(ex.keys)  # new states, by candidate position
        # The reference stops at the first candidate that would be a state beyond max_states.
        room = max(self.cap - store.size, 0)
        limit_at = int(fresh[room]) if room < len(fresh) else None
        added = fresh[:room] if limit_at is not None else fresh
        # A state with a faulty step is no deadlock: the run-time error is reported instead.
        dead = np.empty(0, np.int64)
        if self.deadlock and result.deadlock is None:  # else nobody asks (--no-deadlock)
            moving = np.zeros(len(frontier), dtype=bool)  # a mask, not setdiff1d: no sort
            moving[ex.source] = moving[ex.fault_state] = True
            dead = np.flatnonzero(~moving)
            dead = dead[~valid_ends(self.system, frontier[dead], self.packing.bounds)]
        if limit_at is not None:
            dead = dead[dead < ex.source[limit_at]]
        # What the reference finds here, and at which frontier state (chunk index) it finds it.
        pending = any(not self._decided(p.name) for p in self.props)
        violations = self._first_violations(self.packing.unpack(ex.keys[added], self.compiled)) if pending else {}
        found_at = {name: int(ex.source[added[k]]) for name, k in violations.items()}
        if self.deadlock and result.deadlock is None and len(dead):
            found_at["deadlock"] = int(dead[0])
        stop_after = self._all_found_at(found_at)
        if stop_after is not None and (limit_at is None or stop_after < ex.source[limit_at]):
            cut = int(np.searchsorted(ex.source, stop_after, side="right"))
            fault_bound = (stop_after, len(self.moves))
            self.processed = begin + stop_after + 1
        elif limit_at is not None:
            cut, stop_after = limit_at, None
            fault_bound = (int(ex.source[limit_at]), int(ex.move[limit_at]))
            self.processed = begin + fault_bound[0]  # the states before the one stopped in (narrow.py too)
            result.stop_at_limit("states" if self.cap == self.max_states else "memory")
        else:
            cut, fault_bound = len(ex.keys), (len(frontier), 0)
            self.processed = end
        result.transitions += cut
        kept = fresh[fresh < cut]
        first_new = store.size
        kept_keys = ex.keys[kept]
        store.append(kept_keys, begin + ex.source[kept], ex.move[kept])
        self.visited.keep(kept_keys)
        if len(kept) < len(fresh):  # stopped within the chunk (a limit, every check failed)
            self.visited.forget_unkept(store.keys[: store.size])
        self._record_fault(ex, begin, fault_bound)
        if "deadlock" in found_at and (stop_after is None or found_at["deadlock"] <= stop_after):
            result.deadlock = Violation(
                "deadlock", "deadlock", "deadlock: no step is possible",
                _with_violation(self.trace_to(begin + found_at["deadlock"]), {"kind": "deadlock"}))
        for name, k in violations.items():  # `kept` is a prefix of `added`
            if k < len(kept):
                self._record_invariant(name, first_new + k)
        return stop_after is not None or result.limit_reached

    def _all_found_at(self, found_at: dict[str, int]) -> int | None:
        """With stop_early: the chunk index of the frontier state after which every check has
        failed, if that happens in this chunk."""
        if not self.stop_early or not (self.props or self.deadlock):
            return None
        needed = [p.name for p in self.props if not self._decided(p.name)]
        if self.deadlock and self.result.deadlock is None:
            needed.append("deadlock")
        if not all(n in found_at for n in needed):
            return None
        return max((found_at[n] for n in needed), default=0)  # none left: all failed at the start

    def _record_fault(self, ex: "_Expansion", begin: int, bound: tuple[int, int]) -> None:
        """The first run-time fault (by state, then move) before `bound`, as the reference meets it."""
        if self.result.runtime_error is not None or not len(ex.fault_state):
            return
        order = np.lexsort((ex.fault_move, ex.fault_state))
        state, move = int(ex.fault_state[order[0]]), int(ex.fault_move[order[0]])
        if (state, move) < bound:
            self.result.runtime_error = _runtime_violation(self.system, begin + state, self.trace_to)


def valid_ends(system: System, rows: np.ndarray, bounds: Bounds) -> np.ndarray:
    """Which of `rows` satisfy one of the file's `end` declarations (see reference.valid_end)."""
    ends = np.zeros(len(rows), dtype=bool)
    for formula in system.ends:
        if len(rows):
            value, err = evaluate_many_checked(formula, rows, bounds)
            ends |= (value != 0) & ~err
    return ends


def _fault_note(formula: Expr, state) -> str:
    """Why a property could not be computed in `state` (as the reference says it), or ""."""
    from ..lang.evaluate import EvalError, evaluate

    try:
        evaluate(formula, state)
    except EvalError as exc:
        return f" ({exc})"
    return ""


def _runtime_violation(system: System, index: int, trace_to) -> Violation:
    trace = trace_to(index)
    state = trace.states[-1]
    fault = next(x for x in Product(system).successors(state) if isinstance(x, RuntimeFault))
    trace.violation = {"kind": "runtime", "message": fault.message,
                       "step": [a.text for a in fault.step.actions]}
    return Violation("runtime", "runtime", fault.message, trace)


def _trace(system: System, packing: Packing, moves: list[_Move], store: _Store, i: int) -> Trace:
    path = []
    while i >= 0:
        path.append(i)
        i = int(store.parent[i])
    path.reverse()
    rows = packing.unpack(store.keys[np.array(path)])
    states = [tuple(int(v) for v in row) for row in rows]
    steps = [(_step(moves[int(store.move[path[k]])], states[k - 1]), states[k]) for k in range(1, len(path))]
    return Trace(system, states[0], steps)


def _step(move: _Move, source: tuple[int, ...]) -> Step:
    """The product step a move is, from `source` (its message's values are computed there)."""
    m = move.move
    codes = tuple(evaluate(v, source) for v in m.values)
    return Step(m.actions, codes[0] if codes else None, m.kind, m.channel, codes, m.place)


PROBE_STATES = 20_000
WIDE = 64  # average states per BFS level above which whole-level expansion pays


def engine_choice(system: System, max_memory: int = DEFAULT_MAX_MEMORY,
                  max_states: int | None = None) -> tuple[str, str]:
    """("numpy" or "reference", why): numpy when the states pack and the space is wide (many
    states per BFS level), or narrow but compiled whole (narrow.py); else the reference: a deep,
    narrow search pays numpy's per-level overhead at every level. Decided by a short probe with
    the reference explorer (at most PROBE_STATES states and `max_memory`); a search of at most
    that many states (`max_states`) is the reference's, so no probe explores past the user's limit."""
    try:
        Packing(system.variables)
    except NotPackable as exc:
        return "reference", f"auto: {exc}"
    from .reference import explore

    if max_states is not None and max_states <= PROBE_STATES:  # the probe would be the search
        return "reference", f"auto: at most {count(max_states, 'state')} (--max-states)"
    probe = explore(system, max_states=PROBE_STATES, deadlock=False, properties=[], stop_early=False,
                    max_memory=max_memory)
    if probe.interrupted:  # Ctrl-C during the probe stops the command, not just the probe
        raise KeyboardInterrupt
    if probe.complete:
        return "reference", f"auto: {count(probe.states, 'state')} in all"
    width = probe.states / (probe.depth + 1)
    per_level = f"auto: {count(round(width), 'state')} per level"
    if width >= WIDE:
        return "numpy", per_level
    if narrow_compiles(system):
        return "numpy", per_level + ", searched compiled"
    return "reference", per_level + ", too few for numpy"


def narrow_compiles(system: System) -> bool:
    """Whether the numpy engine would take the compiled narrow search (narrow.py) for `system`:
    numba imports, its states are one word and every expression compiles."""
    if not hashset.available():
        return False
    from .narrow import NarrowSearch, NotCompilable

    try:
        NarrowSearch(_VectorSearch(system, 1, True, None, True))
    except (NotCompilable, NotPackable):
        return False
    return True
