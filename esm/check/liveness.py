"""Checking linear-time properties on the explored product, under fairness, with lasso traces.

The negation of the property is translated to a generalized Büchi automaton (esm/ltl.py); its
product with the state graph is explored from the initial state; a violation is a cycle of that
product, reachable from its start, that visits every acceptance set and is fair. Strongly
connected components decide it, with the refinement of Emerson and Lei for strong fairness
(E. A. Emerson, C.-L. Lei, "Modalities for model checking: branching time logic strikes back",
Science of Computer Programming 8, 1987): an SCC in which a strongly fair machine is enabled but
never moves is cut down to the states where it is not enabled, and searched again.

Conventions (docs/language.md, "Linear-time properties"):
- runs are infinite; a deadlocked state repeats forever (SPIN's stuttering), so a finite
  maximal run is a run too;
- machine M is enabled in a state when some step of the product involves M; it moves on a step
  that involves it (a handshake moves both machines);
- weak fairness of M: M is not continuously enabled from some point on without moving;
  strong fairness of M: M is not enabled infinitely often without moving infinitely often.
"""
from __future__ import annotations

import functools
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Hashable, Iterable

from ..lang.evaluate import EvalError, compile_expr
from ..lang.model import LtlFormula, Property, System, Temporal, action_unit
from .ltl import Buchi, violation_automaton
from .product import State, Step
from .reference import MemoryBudget, MemoryLimit, StateGraph

if TYPE_CHECKING:
    import networkx as nx
from .trace import Trace


@dataclass
class _Edge:
    target: int
    step: Step | None  # None: stuttering in a deadlock
    moved: frozenset[str]


@dataclass
class Lasso:
    """A product path: prefix then cycle, as (graph state, step into it) pairs."""

    trace: Trace
    stutter: bool


# Bytes per node and per edge of the product with the automaton, its networkx graph included
# (measured with tracemalloc on the dining philosophers, peaks included, rounded up).
NODE_BYTES, EDGE_BYTES = 600, 900


class _Product:
    """The reachable part of (state graph) × (Büchi automaton of the negated property).
    Raises MemoryLimit when it would not fit in `memory` bytes."""

    def __init__(self, system: System, graph: StateGraph, automaton: Buchi, fair: dict[str, str],
                 memory: int | None = None, progress: Callable[[int], None] | None = None):
        self.progress = progress
        self.budget = None if memory is None else MemoryBudget(memory, NODE_BYTES, EDGE_BYTES)
        self.graph = graph
        self.automaton = automaton
        self.fair = fair
        self.out: list[list[tuple[Step | None, int]]] = [[] for _ in graph.states]
        for source, step, target in graph.edges:
            self.out[source].append((step, target))
        for i, succ in enumerate(self.out):
            if not succ:
                succ.append((None, i))  # stuttering: a finite maximal run repeats its last state
        self.enabled = [frozenset(u for step, _ in succ if step is not None for u in step_units(step)
                                  if u in fair) for succ in self.out]
        self._atoms = automaton.atoms()
        self._truth = _atom_truth(self._atoms, graph)
        self._labels = [(frozenset(b.positive), frozenset(b.negative)) for b in automaton.states]
        self._fits: dict[int, frozenset[int]] = {}
        self.nodes: list[tuple[int, int]] = []  # product node -> (graph state, automaton state)
        self.index: dict[tuple[int, int], int] = {}
        self.edges: list[list[_Edge]] = []
        self.initial: list[int] = []
        self._build()

    def _reads(self, q: int, s: int) -> bool:
        return q in self._fitting(s)

    def _fitting(self, s: int) -> frozenset[int]:
        """The automaton states whose literals all hold in graph state `s` (computed once)."""
        found = self._fits.get(s)
        if found is None:
            true = frozenset(a for a in self._atoms if self._truth(a, s))
            found = self._fits[s] = frozenset(q for q, (pos, neg) in enumerate(self._labels)
                                              if pos <= true and not (neg & true))
        return found

    def _node(self, s: int, q: int, todo: deque) -> int:
        key = (s, q)
        i = self.index.get(key)
        if i is None:
            i = self.index[key] = len(self.nodes)
            self.nodes.append(key)
            self.edges.append([])
            todo.append(i)
        return i

    def _build(self) -> None:
        todo: deque[int] = deque()
        if not self.graph.states:
            return
        for q, b in enumerate(self.automaton.states):
            if b.initial and self._reads(q, 0):
                self.initial.append(self._node(0, q, todo))
        edges = 0
        while todo:
            if self.budget is not None and not self.budget.allows(len(self.nodes), edges):
                raise MemoryLimit(f"the product with the property's automaton needs more than "
                                  f"{self.budget.limit:,} bytes")
            i = todo.popleft()
            if self.progress is not None and i % 4096 == 0:
                self.progress(len(self.nodes))
            s, q = self.nodes[i]
            successors = self.automaton.states[q].successors
            for step, t in self.out[s]:
                moved = step_units(step) if step is not None else frozenset()
                fits = self._fitting(t)
                for r in successors:
                    if r in fits:
                        self.edges[i].append(_Edge(self._node(t, r, todo), step, moved))
                        edges += 1

    def digraph(self, nodes: Iterable[int]) -> nx.DiGraph:
        keep = set(nodes)
        import networkx as nx  # imported here: `esm check` of invariants alone never needs it

        g = nx.DiGraph()
        g.add_nodes_from(keep)
        g.add_edges_from((i, e.target) for i in keep for e in self.edges[i] if e.target in keep)
        return g


def _atom_truth(atoms: set[Hashable], graph: StateGraph) -> Callable[[Hashable, int], bool]:
    """Memoised truth of each atom in each graph state. A state formula that cannot be evaluated
    (a division by zero) is false there, as it is a violation for an invariant."""
    compiled = {a: compile_expr(a) for a in atoms}
    memo: dict[tuple[Hashable, int], bool] = {}

    def truth(atom: Hashable, s: int) -> bool:
        key = (atom, s)
        value = memo.get(key)
        if value is None:
            try:
                value = bool(compiled[atom](graph.states[s]))
            except EvalError:
                value = False
            memo[key] = value
        return value

    return truth


# ---------------------------------------------------------------- fair accepting SCCs


def _fair_component(p: _Product, nodes: set[int]) -> set[int] | None:
    """An SCC within `nodes` holding a fair accepting cycle, the nearest to the start first."""
    import networkx as nx

    comps = sorted(nx.strongly_connected_components(p.digraph(nodes)), key=min)
    for comp in comps:
        found = _examine(p, comp)
        if found is not None:
            return found
    return None


def _examine(p: _Product, comp: set[int]) -> set[int] | None:
    inside = [(i, e) for i in comp for e in p.edges[i] if e.target in comp]
    if not inside:
        return None  # a single node without a self-loop: no cycle
    states = {p.nodes[i][1] for i in comp}
    if any(not (states & acc) for acc in p.automaton.accepting):
        return None  # removing nodes cannot help
    moved = frozenset(m for _, e in inside for m in e.moved)
    starved = {m for m, kind in p.fair.items() if kind == "strong" and m not in moved
               and any(m in p.enabled[p.nodes[i][0]] for i in comp)}
    if starved:  # Emerson–Lei: a fair cycle here avoids every state where a starved machine is enabled
        rest = {i for i in comp if not (p.enabled[p.nodes[i][0]] & starved)}
        return _fair_component(p, rest)
    for m, kind in p.fair.items():
        if kind == "weak" and m not in moved and all(m in p.enabled[p.nodes[i][0]] for i in comp):
            return None  # M is enabled throughout and never moves; no sub-cycle changes that
    return comp


# ---------------------------------------------------------------- the lasso


def _bfs(p: _Product, starts: list[int], allowed: set[int] | None,
         goal: Callable[[int, _Edge | None], bool], at_start: bool) -> list[tuple[int, _Edge | None]]:
    """A shortest path (node, edge into it) from one of `starts` to a node or edge meeting `goal`,
    within `allowed`. With `at_start` a start node itself may meet it (a path of no edges)."""
    parent: dict[int, tuple[int, _Edge] | None] = {}
    queue: deque[int] = deque()
    for s in starts:
        if s not in parent:
            parent[s] = None
            if at_start and goal(s, None):
                return [(s, None)]
            queue.append(s)
    # A path back to a start must be allowed to end there: track reaching goals by edge.
    while queue:
        i = queue.popleft()
        for e in p.edges[i]:
            if allowed is not None and e.target not in allowed:
                continue
            if goal(e.target, e):
                path = [(e.target, e)]
                j = i
                while parent[j] is not None:
                    k, via = parent[j]  # type: ignore[misc]
                    path.append((j, via))
                    j = k
                path.append((j, None))
                return path[::-1]
            if e.target not in parent:
                parent[e.target] = (i, e)
                queue.append(e.target)
    raise AssertionError("no path inside a strongly connected component")  # unreachable


def _targets(p: _Product, comp: set[int]) -> list[Callable[[int, _Edge | None], bool]]:
    """What the cycle must visit: each acceptance set, and for each fair machine a step of it
    (or, for weak fairness, a state where it is not enabled)."""
    goals: list[Callable[[int, _Edge | None], bool]] = []
    for acc in p.automaton.accepting:
        goals.append(lambda i, e, acc=acc: p.nodes[i][1] in acc)
    for m, kind in sorted(p.fair.items()):
        def moves(i: int, e: _Edge | None, m: str = m) -> bool:
            return e is not None and m in e.moved

        if kind == "weak":
            goals.append(lambda i, e, m=m, moves=moves: moves(i, e) or m not in p.enabled[p.nodes[i][0]])
        elif any(m in p.enabled[p.nodes[i][0]] for i in comp):
            goals.append(moves)
    return goals


def _lasso(p: _Product, comp: set[int]) -> tuple[list[tuple[int, _Edge | None]], int]:
    """The product path prefix + cycle, and the index where the cycle starts."""
    prefix = _bfs(p, p.initial, None, lambda i, e: i in comp, at_start=True)
    entry = prefix[-1][0]
    pending = _targets(p, comp)
    pending = [g for g in pending if not g(entry, None)]
    cycle: list[tuple[int, _Edge | None]] = []
    here = entry
    while pending:
        leg = _bfs(p, [here], comp, lambda i, e: any(g(i, e) for g in pending), at_start=False)
        for i, e in leg[1:]:
            pending = [g for g in pending if not g(i, e)]
        cycle += leg[1:]
        here = leg[-1][0]
    if here != entry or not cycle:
        cycle += _bfs(p, [here], comp, lambda i, e: i == entry, at_start=False)[1:]
    return prefix + cycle, len(prefix) - 1


def find_violation(system: System, prop: Property, graph: StateGraph,
                   fairness: dict[str, str], memory: int | None = None,
                   progress: Callable[..., None] | None = None) -> Lasso | None:
    """A fair run of `graph` on which `prop` fails, as a lasso; None when the property holds.
    Raises MemoryLimit when the search would need more than `memory` bytes. `progress(nodes,
    part=k, parts=n)` is told now and then the product nodes made for the k-th of n conjuncts."""
    assert prop.ltl is not None
    parts = conjuncts(prop.ltl)
    for k, part in enumerate(parts, start=1):  # the runs violating A and B: those violating A or B
        told = None if progress is None else functools.partial(progress, part=k, parts=len(parts))
        p = _Product(system, graph, violation_automaton(part), fairness, memory, told)
        comp = _fair_component(p, set(range(len(p.nodes))))
        if comp is not None:
            path, loop = _lasso(p, comp)
            return _as_trace(system, p, path, loop)
    return None


def conjuncts(f: LtlFormula) -> list[LtlFormula]:
    """`f` as a conjunction of smaller formulas, each checked with its own (much smaller)
    automaton: the tableau of a disjunction of k `eventually always` grows exponentially in k."""
    if isinstance(f, Temporal):
        if f.op == "and":
            return [g for a in f.args for g in conjuncts(a)]
        if f.op == "always" and isinstance(f.args[0], Temporal) and f.args[0].op == "and":
            return [g for a in f.args[0].args for g in conjuncts(Temporal("always", (a,)))]
        if f.op == "not" and isinstance(f.args[0], Temporal) and f.args[0].op == "or":
            return [g for a in f.args[0].args for g in conjuncts(Temporal("not", (a,)))]
    return [f]


def _as_trace(system: System, p: _Product, path: list[tuple[int, _Edge | None]], loop: int) -> Lasso:
    states = p.graph.states
    return as_lasso(system, [(states[p.nodes[i][0]], None if e is None else e.step) for i, e in path], loop)


def as_lasso(system: System, path: list[tuple[State, Step | None]], loop: int) -> Lasso:
    """The lasso of a product path given as (graph state, step into it) pairs, the cycle starting
    after index `loop`; the step is None for the first state and for stuttering. Stuttering steps
    are left out, and a cycle made only of stuttering is shown as `loop_start` at the last
    (deadlocked) state."""
    steps = []
    loop_start = None
    for k, (state, step) in enumerate(path):
        if step is not None:
            steps.append((step, state))
        if k == loop:
            loop_start = len(steps)  # the index of the entry state in trace.states
    stutter = all(step is None for _, step in path[loop + 1:])
    if stutter:
        loop_start = len(steps)
    else:
        loop_start = _rotate(path[0][0], steps, loop_start)  # type: ignore[arg-type]
    return Lasso(Trace(system, path[0][0], steps, loop_start=loop_start), stutter)


def _rotate(initial, steps: list, loop_start: int) -> int:
    """Move the cycle's start back while the prefix ends with the cycle's last step (same step
    from the same state): the run is the same, the prefix shorter. Drops steps from `steps`."""
    def source(k: int):
        return steps[k - 1][1] if k > 0 else initial

    while loop_start > 0 and len(steps) - loop_start >= 1 and steps[loop_start - 1] == steps[-1] \
            and source(loop_start - 1) == source(len(steps) - 1):
        steps.pop()
        loop_start -= 1
    return loop_start


def step_units(step: Step) -> frozenset[str]:
    """The fairness units a step is a move of: its machines, and each of its actions."""
    return frozenset((*step.machines, *(action_unit(a) for a in step.actions)))


def fairness_of(system: System, override: str | None) -> dict[str, str]:
    """The fairness to check under: the file's `fair` declarations, or `override` for every machine
    ("none", "weak", "strong"), or for every action ("weak-actions", "strong-actions")."""
    if override is None:
        return dict(system.fairness)
    if override == "none":
        return {}
    if override.endswith("-actions"):
        kind = override.removesuffix("-actions")
        return {action_unit(a): kind for m in system.machines for a in m.actions}
    return {m.name: override for m in system.machines}
