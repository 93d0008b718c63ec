"""The compiled narrow search: a breadth-first search whose levels hold a few states each (an
unbounded counter holds one) runs inside one compiled call, not level by level.

The numpy engine pays about a millisecond of array calls per BFS level, so a search of one state
per level ran at 750 states/s there, and at 56,000 on the reference engine. Here the spec's
moves, guards, updates, properties and `end` declarations are written out as Python source over
one state's values, compiled by numba, and the search's loop runs in compiled code: the states in
the store's arrays (key, parent, move) and the compiled hash set (esm/check/hashset.py), about
35 bytes a state. The order is the reference's (state by state, move by move), so the states, the
counts, the verdicts and the traces are the same. Every value the code computes must fit int64
by the interval analysis (esm/lang/intervals.py); a spec where one might not is `NotCompilable`
and stays on the numpy engine's loop, as does a state of several words."""
from __future__ import annotations

import numpy as np

from ..lang.intervals import Bounds, Interval, hull, interval_of
from ..lang.model import Binary, Cond, Const, Count, Expr, Select, Slot, Unary
from .vector_eval import fits

STATE_BYTES = 40  # per stored state, a bound: key, parent, move (1/8 slack), hash table at its emptiest
PAUSE_STATES = 1 << 18  # states expanded per call: progress and Ctrl-C between calls
# What a call says when it returns (RUNNING is never returned).
RUNNING, FINISHED, PAUSED, GROW, LIMIT, STOPPED = range(6)
# Registers of a search kept between calls (an int64 array).
SIZE, NEXT, LEVEL, LEVEL_END, TRANSITIONS, DEADLOCK, FAULT_STATE, FAULT_MOVE, ADDED = range(9)
REGISTERS = 9
UNDECIDED, DECIDED_BEFORE = -1, -2  # a property's entry in `decided` (else the state deciding it)


class NotCompilable(Exception):
    """The spec has an expression whose values may leave int64 (or a state of several words)."""


_COMPARE = {"=": "==", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}


class _Source:
    """Python source of one function over a state's values `row`, written line by line; each
    expression leaves its value in a fresh local and sets `err` where the reference would raise."""

    def __init__(self, bounds: Bounds, constants: dict[str, np.ndarray]):
        self.bounds, self.constants = bounds, constants
        self.lines: list[str] = []
        self.count = 0

    def fresh(self) -> str:
        self.count += 1
        return f"t{self.count}"

    def emit(self, depth: int, text: str) -> None:
        self.lines.append("    " * depth + text)

    def value(self, e: Expr, depth: int) -> tuple[str, Interval]:
        """Emit the code of `e` at indentation `depth`: its local's name and its interval."""
        name, iv = self._value(e, depth)
        if not fits(iv):
            raise NotCompilable(f"a value may leave 64 bits ({iv[0]}..{iv[1]})")
        return name, iv

    def _value(self, e: Expr, d: int) -> tuple[str, Interval]:
        t = self.fresh()
        if isinstance(e, Const):
            self.emit(d, f"{t} = np.int64({e.value})")
            return t, (e.value, e.value)
        if isinstance(e, Slot):
            self.emit(d, f"{t} = row[{e.index}]")
            return t, self.bounds[e.index]
        if isinstance(e, Unary):
            a, ia = self.value(e.arg, d)
            if e.op == "not":
                self.emit(d, f"{t} = np.int64(1) if {a} == 0 else np.int64(0)")
                return t, (0, 1)
            if e.op == "abs":
                self.emit(d, f"{t} = abs({a})")
                return t, (0 if ia[0] <= 0 <= ia[1] else min(abs(ia[0]), abs(ia[1])), max(abs(ia[0]), abs(ia[1])))
            self.emit(d, f"{t} = -{a}")
            return t, (-ia[1], -ia[0])
        if isinstance(e, Cond):
            c, _ = self.value(e.cond, d)
            self.emit(d, f"if {c} != 0:")
            a, ia = self.value(e.then, d + 1)
            self.emit(d + 1, f"{t} = {a}")
            self.emit(d, "else:")
            b, ib = self.value(e.other, d + 1)
            self.emit(d + 1, f"{t} = {b}")
            return t, hull(ia, ib)
        if isinstance(e, Select):
            k, _ = self.value(e.index, d)
            slots = f"SLOTS{len(self.constants)}"
            self.constants[slots] = np.array(e.slots, dtype=np.int64)
            self.emit(d, f"if {k} < {e.lo} or {k} > {e.hi}:")
            self.emit(d + 1, "err = True")
            self.emit(d + 1, f"{t} = np.int64(0)")
            self.emit(d, "else:")
            self.emit(d + 1, f"{t} = row[{slots}[{k} - {e.lo}]]")
            iv = self.bounds[e.slots[0]]
            for s in e.slots[1:]:
                iv = hull(iv, self.bounds[s])
            return t, iv
        if isinstance(e, Count):
            self.emit(d, f"{t} = np.int64(0)")
            lo = hi = 0
            for arg in e.args:
                a, (alo, ahi) = self.value(arg, d)
                lo, hi = lo + alo, hi + ahi
                if not fits((lo, hi)):
                    raise NotCompilable("a count may leave 64 bits")
                self.emit(d, f"{t} += {a}")
            return t, (lo, hi)
        if isinstance(e, Binary):
            return self._binary(e, t, d)
        raise NotCompilable(f"no compiled form for {type(e).__name__}")

    def _binary(self, e: Binary, t: str, d: int) -> tuple[str, Interval]:
        op = e.op
        a, ia = self.value(e.left, d)
        if op in ("and", "or", "implies"):  # the right side only where the reference reads it
            self.emit(d, f"if {a} {'==' if op == 'or' else '!='} 0:")
            b, _ = self.value(e.right, d + 1)
            self.emit(d + 1, f"{t} = np.int64(1) if {b} != 0 else np.int64(0)")
            self.emit(d, "else:")
            self.emit(d + 1, f"{t} = np.int64({0 if op == 'and' else 1})")
            return t, (0, 1)
        b, ib = self.value(e.right, d)
        iv = interval_of(op, ia, ib)
        if op in _COMPARE:
            self.emit(d, f"{t} = np.int64(1) if {a} {_COMPARE[op]} {b} else np.int64(0)")
        elif op in ("+", "-", "*"):
            self.emit(d, f"{t} = {a} {op} {b}")
        elif op in ("min", "max"):
            self.emit(d, f"{t} = {op}({a}, {b})")
        elif op in ("/", "%"):  # truncated toward zero, as the reference divides
            self.emit(d, f"if {b} == 0:")
            self.emit(d + 1, "err = True")
            self.emit(d + 1, f"{t} = np.int64(0)")
            self.emit(d, "else:")
            self.emit(d + 1, f"q = abs({a}) // abs({b})")
            self.emit(d + 1, f"if ({a} < 0) != ({b} < 0):")
            self.emit(d + 2, "q = -q")
            self.emit(d + 1, f"{t} = q" if op == "/" else f"{t} = {a} - {b} * q")
        else:
            raise NotCompilable(f"no compiled form for `{op}`")
        return t, iv


def _expand_source(table, bounds: Bounds, constants: dict) -> str:
    """`expand(row, key, succ, move, fault)`: the moves enabled in the state (`row`, `key`) in
    the reference's order, each a successor's key, or a run-time fault; how many."""
    src = _Source(bounds, constants)
    src.emit(0, "def expand(row, key, succ, move, fault):")
    src.emit(1, "found = 0")
    for mi, m in enumerate(table.moves):
        test = " and ".join(f"row[{slot}] == {code}" for slot, code, _ in m.activities) or "True"
        src.emit(1, f"if {test}:  # move {mi}")
        src.emit(2, "ok = True")
        src.emit(2, "bad = False")
        for guard in m.guards:  # the second guard only if the first holds, as the reference
            if isinstance(guard, Const) and guard.value != 0:
                continue
            src.emit(2, "if ok:")
            src.emit(3, "err = False")
            g, _ = src.value(guard, 3)
            src.emit(3, "if err:")
            src.emit(4, "bad = True")
            src.emit(3, f"if err or {g} == 0:")
            src.emit(4, "ok = False")
        src.emit(2, f"nk = key + {int(table.delta[mi])}")
        for target, expr, var in m.updates:  # the type's range checked; a fault otherwise
            if not isinstance(target, int):
                raise NotCompilable("an assignment to a member chosen at run time")
            src.emit(2, "if ok:")
            src.emit(3, "err = False")
            v, _ = src.value(expr, 3)
            src.emit(3, f"if err or {v} < {var.type.lo} or {v} > {var.type.hi}:")
            src.emit(4, "bad = True")
            src.emit(4, "ok = False")
            src.emit(3, "else:")
            src.emit(4, f"nk += ({v} - row[{target}]) * {int(table.packing.mult[target])}")
        src.emit(2, "if ok or bad:")
        src.emit(3, "succ[found] = nk")
        src.emit(3, f"move[found] = {mi}")
        src.emit(3, "fault[found] = bad")
        src.emit(3, "found += 1")
    src.emit(1, "return found")
    return "\n".join(src.lines)


def _states_source(name: str, formulas: list[tuple[Expr, bool]], bounds: Bounds, constants: dict) -> str:
    """`name(row, decided, j)`: for each formula not yet decided, record state j if it decides
    it (an invariant: false or not computable; a `reachable`: true and computable)."""
    src = _Source(bounds, constants)
    src.emit(0, f"def {name}(row, decided, j):")
    src.emit(1, "err = False")
    for p, (formula, invariant) in enumerate(formulas):
        src.emit(1, f"if decided[{p}] == {UNDECIDED}:")
        src.emit(2, "err = False")
        v, _ = src.value(formula, 2)
        hit = f"err or {v} == 0" if invariant else f"not err and {v} != 0"
        src.emit(2, f"if {hit}:")
        src.emit(3, f"decided[{p}] = j")
    src.emit(1, "return 0")
    return "\n".join(src.lines)


def _ends_source(ends: list[Expr], bounds: Bounds, constants: dict) -> str:
    """`is_end(row)`: whether one of the `end` declarations holds (computably) in the state."""
    src = _Source(bounds, constants)
    src.emit(0, "def is_end(row):")
    for formula in ends:
        src.emit(1, "err = False")
        v, _ = src.value(formula, 1)
        src.emit(1, f"if not err and {v} != 0:")
        src.emit(2, "return True")
    src.emit(1, "return False")
    return "\n".join(src.lines)


_SEARCH = '''
def unpack(key, row):
    for s in range(len(SIZES)):
        row[s] = (key // MULT[s]) % SIZES[s] + LO[s]


def search(keys, parent, moves, table, regs, decided, cap, deadlock, stop_early, max_load):
    """The BFS from state regs[NEXT] on, as the reference runs it; returns why it stopped."""
    size, i, level, level_end = regs[SIZE], regs[NEXT], regs[LEVEL], regs[LEVEL_END]
    transitions, added = regs[TRANSITIONS], 0
    buckets = np.uint64(len(table))
    row = np.empty(len(SIZES), np.int64)
    successor = np.empty(len(SIZES), np.int64)
    succ = np.empty(WIDTH, np.int64)
    move = np.empty(WIDTH, np.int64)
    fault = np.zeros(WIDTH, np.bool_)
    checks = deadlock or len(decided) > 0
    status = RUNNING
    done = 0
    while status == RUNNING:
        if i >= size:
            status = FINISHED
            break
        if done >= PAUSE_STATES:
            status = PAUSED
            break
        if size + WIDTH > len(keys) or regs[ADDED] + added + WIDTH > max_load * len(table):
            status = GROW
            break
        if i == level_end:
            level += 1
            level_end = size
        key = keys[i]
        unpack(key, row)
        found = expand(row, key, succ, move, fault)
        enabled = 0
        limit = False
        for e in range(found):
            if fault[e]:
                enabled += 1
                if regs[FAULT_STATE] == UNDECIDED:
                    regs[FAULT_STATE] = i
                    regs[FAULT_MOVE] = move[e]
                continue
            k = succ[e] + 1
            b = home(k, buckets)
            if size >= cap and not member(table, k, b, buckets):
                limit = True
                break
            enabled += 1
            transitions += 1
            if put(table, k, b, buckets):
                keys[size] = succ[e]
                parent[size] = i
                moves[size] = move[e]
                unpack(succ[e], successor)
                states(successor, decided, size)
                size += 1
                added += 1
        if limit:  # state i is not expanded whole: the states before it are (partial_graph)
            status = LIMIT
            break
        if enabled == 0 and deadlock and regs[DEADLOCK] == UNDECIDED and not is_end(row):
            regs[DEADLOCK] = i
        i += 1
        done += 1
        if stop_early and checks and (not deadlock or regs[DEADLOCK] != UNDECIDED):
            all_found = True
            for p in range(len(decided)):
                if decided[p] == UNDECIDED:
                    all_found = False
            if all_found:
                status = STOPPED
    regs[SIZE], regs[NEXT], regs[LEVEL], regs[LEVEL_END] = size, i, level, level_end
    regs[TRANSITIONS] = transitions
    regs[ADDED] += added
    return status


def member(table, k, b, size):
    """Whether k (a key + 1) is in the table, probing from its home bucket b (one cycle at most)."""
    for _ in range(len(table)):
        held = table[b]
        if held == k:
            return True
        if held == 0:
            return False
        b += np.uint64(1)
        if b == size:
            b = np.uint64(0)
    return False
'''


class NarrowSearch:
    """The compiled search of one system: `run` continues a search from its registers."""

    def __init__(self, search) -> None:
        packing, table = search.packing, search.table
        if packing.words != 1:
            raise NotCompilable("a state of several words")
        bounds = packing.bounds
        constants: dict[str, np.ndarray] = {}
        formulas = [(p.formula, p.kind == "invariant") for p in search.props]
        parts = [_expand_source(table, bounds, constants),
                 _states_source("states", formulas, bounds, constants),
                 _ends_source(list(search.system.ends), bounds, constants)]
        self.width = max(len(table.moves), 1)
        self.source = "\n\n\n".join(parts) + "\n" + _SEARCH
        self.constants = {**constants, "SIZES": packing.sizes.copy(), "MULT": packing.mult.copy(),
                          "LO": packing.lo.copy(), "WIDTH": self.width}
        self._search = None

    def compiled(self):
        """The compiled `search` (numba compiles it on first call: a second or two; kept for
        the run, so a second search of the same spec does not compile again)."""
        key = self.source + repr(sorted((k, repr(v)) for k, v in self.constants.items()))
        if self._search is None and key in _COMPILED:
            self._search = _COMPILED[key]
        if self._search is None:
            from numba import njit

            from . import kernels

            names = {"np": np, "home": kernels._home, "put": kernels._put, "PAUSE_STATES": PAUSE_STATES,
                     **{k: v for k, v in globals().items() if k.isupper() and isinstance(v, int)},
                     **self.constants}
            code = compile(self.source, "<esm compiled narrow search>", "exec")
            exec(code, names)  # the spec's own expressions, written above: no outside text
            for name in ("unpack", "expand", "states", "is_end", "member", "search"):
                names[name] = njit(nogil=True)(names[name])
            self._search = _COMPILED[key] = names["search"]
        return self._search


_COMPILED: dict[str, object] = {}  # compiled searches of this run, by their source

