"""Bounded response (section 16): `eventually within N Q` and `always (P -> eventually within N Q)`.

A breadth-first search of the product with a monitor: per state, the ticks since the oldest
obligation still waiting for Q (none when nothing waits). Q discharges every obligation at once,
so the oldest is the only one that matters, and the monitor is exact. A violation is a path on
which the obligation waits through N + 1 ticks, or reaches a deadlock; breadth-first, it is a
shortest one (fewest steps, each tick counted) — except once an obligation has waited through
more ticks than the product has states (or, its size unknown, than the search has met), where a
cycle with ticks goes on to N + 1 (see `check_bounded`; the report then does not say "shortest"). A cycle without ticks on
which Q never holds does not count: time does not diverge on it (the zeno check reports such
cycles).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

from ..lang.evaluate import compile_expr
from ..lang.model import Property, System
from .product import Product, RuntimeFault, State, Step
from .reference import satisfies
from .trace import Trace, fold_ticks

__all__ = ["BoundedOutcome", "check_bounded"]

DONE = -1  # `eventually within` from the initial state, discharged: nothing more to watch


@dataclass
class BoundedOutcome:
    """`holds` True/False, or None when `max_states` monitor states did not suffice."""

    holds: bool | None
    trace: Trace | None = None
    states: int = 0
    shortest: bool = True  # False when the trace repeats a cycle of ticks past the product's size


def check_bounded(system: System, prop: Property, max_states: int,
                  product_states: int | None = None) -> BoundedOutcome:
    """Search `system`'s product with the monitor of bounded property `prop`. The product's size
    `product_states` (when known; else the product states met so far) caps the monitor's
    counter: an obligation still waiting after more ticks than that went round a cycle with
    ticks avoiding Q (pigeonhole: the path's states are among them), which can be repeated past
    any N: it fails, and the counterexample goes round that cycle. So the monitor has at most
    (states + 2) values per state, and the search's work does not grow with N; with the
    product's size, a bound below it still gets a shortest trace. The trace's runs of ticks are
    folded (esm.check.trace.fold_ticks)."""
    bounded = prop.bounded
    assert bounded is not None
    trigger = compile_expr(bounded.trigger) if bounded.trigger is not None else None
    response = compile_expr(bounded.response)
    limit = bounded.ticks
    product = Product(system)

    def watch(state: State, waiting: int | None) -> int | None:
        """The monitor after entering `state` with `waiting` ticks of the oldest obligation."""
        if waiting == DONE:
            return DONE
        if waiting is not None and satisfies(response, state):
            return None if trigger is not None else DONE
        if waiting is None and trigger is not None and satisfies(trigger, state):
            return None if satisfies(response, state) else 0
        return waiting

    init = product.initial()
    start = (init, watch(init, None if trigger is not None else 0))
    met = {init}  # the product states the search has met
    parent: dict[tuple, tuple | None] = {start: None}
    via: dict[tuple, Step] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        state, waiting = node
        if waiting == DONE:
            continue
        moved = False
        for item in product.successors(state):
            if isinstance(item, RuntimeFault):
                moved = True
                continue
            step, nxt = item
            moved = True
            ticks = waiting
            met.add(nxt)
            if waiting is not None and step.kind == "tick":
                ticks = waiting + 1
            if ticks is not None and ticks > min(limit, product_states or len(met)):
                trace = _trace(system, parent, via, node, (step, nxt))
                if ticks > limit:
                    return BoundedOutcome(False, fold_ticks(trace), len(parent))
                return BoundedOutcome(False, _pumped(trace, limit, _waiting_since(parent, node)),
                                      len(parent), shortest=False)
            child = (nxt, watch(nxt, ticks))
            if child in parent:
                continue
            if len(parent) >= max_states:
                return BoundedOutcome(None, None, len(parent))
            parent[child] = node
            via[child] = step
            queue.append(child)
        if not moved and waiting is not None:  # a deadlock while Q is awaited: it never comes
            return BoundedOutcome(False, fold_ticks(_trace(system, parent, via, node, None)), len(parent))
    return BoundedOutcome(True, None, len(parent))


def _trace(system: System, parent: dict, via: dict, node: tuple, last: tuple[Step, State] | None) -> Trace:
    steps: list[tuple[Step, State]] = [] if last is None else [last]
    while parent[node] is not None:
        steps.append((via[node], node[0]))
        node = parent[node]
    steps.reverse()
    return Trace(system, node[0], steps)


def _waiting_since(parent: dict, node: tuple) -> int:
    """The position (steps from the initial state) of the first monitor state of the obligation
    `node` still waits for: the start of the trailing run of counting monitor states."""
    chain = [node]
    while parent[chain[-1]] is not None:
        chain.append(parent[chain[-1]])
    run = next((k for k, (_, waiting) in enumerate(chain) if waiting is None or waiting < 0), len(chain))
    return len(chain) - run


def _pumped(trace: Trace, limit: int, start: int) -> Trace:
    """`trace`, whose last obligation waited through more ticks than there are states met, made a
    counterexample for `limit`, as long as the product is large whatever `limit` is: the first
    cycle after `start` (where the obligation began) that comes back to a state with a tick in
    between (every state of it is Q-free, as the monitor kept waiting there). A cycle of ticks
    only is one step of the ticks that remain until the obligation's tick `limit` + 1; a cycle
    with other steps is the trace's lasso (`loop_start`): Q never comes, so no bound is met."""
    states = trace.states
    ticks = [0]
    for step, _ in trace.steps:
        ticks.append(ticks[-1] + (step.kind == "tick"))
    first: dict = {}
    for j in range(start, len(states)):
        i = first.setdefault(states[j], j)
        if ticks[j] > ticks[i]:
            break
    else:  # pragma: no cover - the pigeonhole says a repeat exists
        raise AssertionError("no cycle of ticks in a counterexample past the states met")
    loop = trace.steps[i:j]
    if any(step.kind != "tick" for step, _ in loop):
        return fold_ticks(Trace(trace.system, trace.initial, trace.steps[:j], loop_start=i))
    left = limit + 1 - (ticks[i] - ticks[start])  # the ticks still to pass, round the cycle
    tick, _ = loop[0]
    after = states[i + left % len(loop)]
    steps = trace.steps[:i] + [(replace(tick, repeat=left), after)]
    return fold_ticks(Trace(trace.system, trace.initial, steps))
