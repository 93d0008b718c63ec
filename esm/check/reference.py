"""The reference explorer: breadth-first search of the product, plain Python.

It is the oracle that faster engines are tested against. It keeps a parent link per state, so the
first violation found of each kind has a shortest trace, rebuilt by following parents back.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

from ..lang.evaluate import EvalError, compile_expr, evaluate
from ..lang.model import Expr, System
from .product import Product, RuntimeFault, State, Step
from .trace import Trace

DEFAULT_MAX_STATES = 2_000_000
GIB = 1 << 30


def default_max_memory() -> int:
    """The default memory bound of a check: 4 GiB, or half the physical memory if that is less."""
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # not a POSIX system: no way to ask
        return 4 * GIB
    return min(4 * GIB, max(physical // 2, GIB // 4))


DEFAULT_MAX_MEMORY = default_max_memory()


def format_bytes(n: int) -> str:
    """`n` bytes as a person says it: "4 GiB", "1.5 MiB", "800 bytes", "1 byte"."""
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} byte" + ("" if n == 1 else "s")


class MemoryLimit(Exception):
    """A search would need more memory than its bound (`--max-memory`)."""


@dataclass(frozen=True)
class MemoryBudget:
    """The bytes a search may use, estimated from what it stores: so much per stored state and
    per stored edge (measured with tracemalloc, peaks included, rounded up)."""

    limit: int
    per_state: int
    per_edge: int = 0

    def allows(self, states: int, edges: int = 0) -> bool:
        return states * self.per_state + edges * self.per_edge <= self.limit

    @property
    def states(self) -> int:
        """How many states fit, edges aside."""
        return self.limit // self.per_state

    def left(self, states: int, edges: int = 0) -> int:
        """The bytes still free after storing `states` and `edges`."""
        return max(self.limit - states * self.per_state - edges * self.per_edge, 0)


def reference_budget(system: System, max_memory: int, keep_graph: bool = False) -> MemoryBudget:
    """What the reference explorer stores: per state a tuple of one pointer per variable, its
    dict entry, parent, step and level (about 320 bytes besides the tuple); per edge of a kept
    graph its tuple and step (about 200 bytes)."""
    return MemoryBudget(max_memory, 320 + 8 * len(system.variables), 200 if keep_graph else 0)


@dataclass
class Violation:
    """Something found wrong: a property violated, a deadlock or a run-time fault, with its trace;
    or (kind "witness") the shortest trace to a state that a `reachable` property asks for."""

    kind: str  # "invariant", "deadlock", "runtime", "ltl", "witness"
    name: str  # the property's name, "deadlock", or "runtime"
    message: str
    trace: Trace
    shortest: bool = True  # False: a bounded response's trace that repeats a cycle of ticks

    def __repr__(self) -> str:
        return f"<Violation {self.name}: {self.message}; a trace of {len(self.trace)} steps>"


@dataclass
class Exploration:
    """What a run of the explorer found, and its statistics."""

    system: System
    states: int = 0
    transitions: int = 0
    depth: int = 0
    seconds: float = 0.0
    violations: dict[str, Violation] = field(default_factory=dict)
    witnesses: dict[str, Violation] = field(default_factory=dict)  # `reachable` properties that hold
    deadlock: Violation | None = None
    runtime_error: Violation | None = None
    limit_reached: bool = False
    limit: str | None = None  # what stopped the search: "states", "memory", "out-of-memory"
    max_memory: int | None = None  # the memory bound of the search, in bytes
    interrupted: bool = False
    complete: bool = False
    graph: "StateGraph | None" = None
    engine: str = "reference"
    engine_reason: str = ""  # why `auto` chose the engine ("" when it was named)
    stored_bytes: int = 0  # what the stored states take (the engine's arrays, or its estimate)
    limit_check: str = ""  # the check after the search that a limit stopped ("" the search itself)
    limit_states: int = 0  # the states that check had stored then
    checking: str = ""  # the linear-time property (and conjunct) whose product is searched, for progress
    product_states: int = 0  # … and the product states searched so far

    def stop_at_limit(self, limit: str) -> None:
        """Record that `limit` stopped the search: "states" (max_states), "memory" (the estimate
        reached max_memory) or "out-of-memory" (a real MemoryError)."""
        self.limit_reached, self.limit = True, limit

    @property
    def bytes_per_state(self) -> float:
        return self.stored_bytes / self.states if self.states else 0.0

    @property
    def states_per_second(self) -> float:
        return self.states / self.seconds if self.seconds > 0 else float(self.states)

    def __repr__(self) -> str:
        return (f"<Exploration {self.system.name}: {self.states} states, {self.transitions} transitions, "
                f"depth {self.depth}, {'complete' if self.complete else 'incomplete'}>")


@dataclass
class StateGraph:
    """The explored product as data: states by index, edges (source, step, target)."""

    states: list[State]
    edges: list[tuple[int, Step, int]]


class _Search:
    """BFS bookkeeping: states in discovery order, their parents and the step from each parent."""

    def __init__(self, product: Product):
        self.product = product
        self.index: dict[State, int] = {}
        self.states: list[State] = []
        self.parent: list[int] = []
        self.via: list[Step | None] = []
        self.level: list[int] = []

    def add(self, state: State, parent: int, step: Step | None) -> tuple[int, bool]:
        known = self.index.get(state)
        if known is not None:
            return known, False
        i = len(self.states)
        self.index[state] = i
        self.states.append(state)
        self.parent.append(parent)
        self.via.append(step)
        self.level.append(self.level[parent] + 1 if parent >= 0 else 0)
        return i, True

    def trace_to(self, i: int) -> Trace:
        steps: list[tuple[Step, State]] = []
        while self.parent[i] >= 0:
            steps.append((self.via[i], self.states[i]))  # type: ignore[arg-type]
            i = self.parent[i]
        steps.reverse()
        return Trace(self.product.system, self.states[0], steps)


def valid_end(system: System, state: tuple[int, ...]) -> bool:
    """Whether `state` satisfies one of the file's `end` declarations (section 17): then a state
    without a step is a valid end, not a deadlock. A formula that cannot be computed there is false."""
    for formula in system.ends:
        try:
            if evaluate(formula, state):
                return True
        except EvalError:
            pass
    return False


def explore(system: System, *, max_states: int = DEFAULT_MAX_STATES, deadlock: bool = True,
            properties: list[str] | None = None, stop_early: bool = True, keep_graph: bool = False,
            on_progress: Callable[[Exploration], None] | None = None,
            max_memory: int = DEFAULT_MAX_MEMORY, por: bool = False,
            visible: Sequence[Expr] = ()) -> Exploration:
    """Breadth-first exploration of `system`'s product, checking invariants, `reachable`
    properties (the first state found satisfying one has a shortest witness), deadlocks and run-time
    faults. At most `max_states` states are stored: meeting a state beyond them stops the search
    with `limit_reached` (a product of exactly `max_states` states is explored completely).
    Likewise for `max_memory` bytes, estimated from the states (and edges) stored; a real
    MemoryError ends the search the same way, with the statistics so far.
    With `stop_early` the search ends once every check has a verdict (all violated, every
    `reachable` witnessed).
    KeyboardInterrupt ends the search with `interrupted` set and the statistics so far.
    With `por`, a partial-order reduction (esm/check/por.py) takes only an ample set of steps
    where it can: deadlocks, invariants, witnesses and run-time errors are still found, and so
    are the verdicts of linear-time properties over the kept graph when `visible` holds their
    atoms (esm/check/verdicts.py refuses `next` and fairness with it)."""
    product = Product(system)
    props = [p for p in system.properties if (properties is None or p.name in properties)
             and p.kind in STATE_KINDS]  # linear-time properties are checked on the graph (liveness.py)
    successors = product.successors
    if por:
        from .por import Reduction

        reduction = Reduction(product, [p.formula for p in props] + list(visible))
        successors = lambda state: reduction.successors(state, search.index, search.level,  # noqa: E731
                                                        search.level[search.index[state]])
    checks = [(p, compile_expr(p.formula)) for p in props if p.kind == "invariant"]
    targets = [(p, compile_expr(p.formula)) for p in props if p.kind == "reachable"]
    result = Exploration(system, max_memory=max_memory)
    search = _Search(product)
    edges: list[tuple[int, Step, int]] = []
    budget = reference_budget(system, max_memory, keep_graph)
    cap = min(max_states, budget.states)  # states allowed by both limits, edges aside
    start = time.monotonic()

    def verdict(i: int) -> None:
        for p, fn in checks:
            if p.name in result.violations:
                continue
            try:
                ok = fn(search.states[i])
            except EvalError as exc:
                ok, note = False, f" ({exc})"
            else:
                note = ""
            if not ok:
                result.violations[p.name] = Violation(
                    "invariant", p.name, f"property `{p.name}` is violated{note}", _with_violation(
                        search.trace_to(i), {"kind": "invariant", "property": p.name}))
        for p, fn in targets:
            if p.name not in result.witnesses and satisfies(fn, search.states[i]):
                result.witnesses[p.name] = witness(p.name, search.trace_to(i))

    def all_found() -> bool:
        if not checks and not targets and not deadlock:
            return False  # nothing to check: explore everything, for the statistics
        return (len(result.violations) == len(checks) and len(result.witnesses) == len(targets)
                and (not deadlock or result.deadlock is not None))

    search.add(product.initial(), -1, None)
    verdict(0)
    frontier = 0
    try:
        while frontier < len(search.states):
            i = frontier
            frontier += 1
            state = search.states[i]
            enabled = 0  # enabled steps, faulty ones included: a state with one is no deadlock
            for item in successors(state):
                if isinstance(item, RuntimeFault):
                    enabled += 1
                    if result.runtime_error is None:
                        trace = search.trace_to(i)
                        trace.violation = {"kind": "runtime", "message": item.message,
                                           "step": [a.text for a in item.step.actions]}
                        result.runtime_error = Violation("runtime", "runtime", item.message, trace)
                    continue
                step, nxt = item
                if len(search.states) >= cap and nxt not in search.index:
                    # a state beyond the limit: stop before storing it
                    result.stop_at_limit("states" if cap == max_states else "memory")
                    break
                if keep_graph and not budget.allows(len(search.states) + 1, len(edges) + 1):
                    result.stop_at_limit("memory")
                    break
                enabled += 1
                result.transitions += 1
                j, new = search.add(nxt, i, step)
                if keep_graph:
                    edges.append((i, step, j))
                if new:
                    verdict(j)
            if (enabled == 0 and deadlock and result.deadlock is None and not result.limit_reached
                    and not valid_end(system, state)):
                result.deadlock = Violation("deadlock", "deadlock", "deadlock: no step is possible",
                                            _with_violation(search.trace_to(i), {"kind": "deadlock"}))
            if result.limit_reached:
                break
            if stop_early and all_found():
                break
            if on_progress is not None and (frontier & 1023) == 0:
                result.states, result.depth = len(search.states), search.level[i]
                result.seconds = time.monotonic() - start
                on_progress(result)
    except KeyboardInterrupt:
        result.interrupted = True
    except MemoryError:  # the estimate was short: stop as at the bound, the graph given up
        edges.clear()
        keep_graph = False
        result.stop_at_limit("out-of-memory")
    result.states = len(search.states)
    result.depth = max(search.level) if search.level else 0
    result.seconds = time.monotonic() - start
    result.complete = frontier >= len(search.states) and not result.interrupted and not result.limit_reached
    result.stored_bytes = budget.limit - budget.left(len(search.states), len(edges))  # the estimate
    if keep_graph:
        result.graph = StateGraph(search.states, edges)
    return result


STATE_KINDS = ("invariant", "reachable")  # the properties decided state by state, during the search


def satisfies(fn: Callable[[State], int], state: State) -> bool:
    """Whether a `reachable` property's formula holds in `state`; a state where it cannot be
    computed (a division by zero, an index out of range) does not satisfy it."""
    try:
        return bool(fn(state))
    except EvalError:
        return False


def witness(name: str, trace: Trace) -> Violation:
    """The witness of `reachable` property `name`: the shortest trace to a state satisfying it."""
    return Violation("witness", name, f"property `{name}` holds: a reachable state satisfies it",
                     _with_violation(trace, {"kind": "witness", "property": name}))


def _with_violation(trace: Trace, violation: dict) -> Trace:
    trace.violation = violation
    return trace
