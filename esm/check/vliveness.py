"""Linear-time properties over arrays: the semantics of esm/check/liveness.py (which stays the
oracle), computed on the numpy engine's state graph (`VectorGraph`).

A product node (graph state s, automaton state q) is numbered s·K + q; its edges are made for
every automaton transition at once with boolean masks (the atoms are evaluated over all states
at once by vector_eval). The reachable part is found by a breadth-first search in compiled code,
and renumbered in that search's order, so a smaller number is never farther from the start.
Strongly connected components come from scipy.sparse.csgraph; fairness is judged for all
components at once with (component, unit) pairs packed into int64 keys. Emerson–Lei's refinement
for strong fairness cuts every starved component down together, and the components of what is
left are searched again, until a fair accepting one is found or nothing is left.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components, shortest_path

from ..lang.model import Property, System, Temporal
from .liveness import Lasso, as_lasso, conjuncts, step_units
from .ltl import Buchi, translate
from .reference import MemoryBudget, MemoryLimit
from .vector_eval import evaluate_many_checked
from .vectorised import CHUNK, VectorGraph

# Bytes per product node and edge while the product is built and searched (its arrays, the
# compressed-row copies scipy makes, the masks), measured with tracemalloc, rounded up.
NODE_BYTES, EDGE_BYTES = 48, 96


def find_violation(system: System, prop: Property, graph: VectorGraph, fairness: dict[str, str],
                   memory: int | None = None) -> Lasso | None:
    """A fair run of `graph` on which `prop` fails, as a lasso; None when the property holds.
    Raises MemoryLimit when the product would need more than `memory` bytes."""
    assert prop.ltl is not None
    base = _Graph(graph, fairness)
    if memory is not None:
        memory = max(memory - base.nbytes, 0)
    for part in conjuncts(prop.ltl):
        automaton = translate(Temporal("not", (part,)))
        if not automaton.states or not len(graph.keys):
            continue  # no run violates this part
        p = _Product(base, automaton, memory)
        comp = p.fair_component()
        if comp is not None:
            path, loop = p.lasso(comp)
            return as_lasso(system, p.trace_path(path), loop)
    return None


class _Graph:
    """The state graph with stuttering self-loops at deadlocks (move -1), and its fairness units:
    which units each move is a move of, and which units each state enables (as sorted keys
    state·F + unit)."""

    def __init__(self, g: VectorGraph, fairness: dict[str, str]):
        self.g = g
        n = len(g.keys)
        dead = np.flatnonzero(np.bincount(g.source, minlength=n) == 0)
        self.source = np.concatenate([g.source.astype(np.int64), dead])
        self.target = np.concatenate([g.target.astype(np.int64), dead])
        self.move = np.concatenate([g.move, np.full(len(dead), -1, dtype=np.int32)])
        self.units = sorted(fairness)
        self.strong = np.array([fairness[u] == "strong" for u in self.units], dtype=bool)
        number = {u: k for k, u in enumerate(self.units)}
        # moves_units[m + 1, u]: move m (−1: stuttering) is a move of unit u
        self.moves_units = np.zeros((len(g.moves) + 1, len(self.units)), dtype=bool)
        for m, move in enumerate(g.moves):
            for u in _units(move):
                if u in number:
                    self.moves_units[m + 1, number[u]] = True
        F = max(len(self.units), 1)
        self.F = F
        pairs = np.unique(g.source.astype(np.int64) * (len(g.moves) + 1) + g.move + 1)
        state, move = np.divmod(pairs, len(g.moves) + 1)
        s, u = np.nonzero(self.moves_units[move])
        self.enabled = np.unique(state[s] * F + u)  # sorted keys state·F + unit
        self._truth: dict = {}

    @property
    def nbytes(self) -> int:
        """The bytes of the arrays kept beside the explorer's graph, the atoms' truth included."""
        return sum(a.nbytes for a in (self.source, self.target, self.move, self.enabled,
                                      *self._truth.values()))

    def enables(self, states: np.ndarray, unit: int) -> np.ndarray:
        return _member(self.enabled, states * self.F + unit)

    def truth(self, atom) -> np.ndarray:
        """The atom in every state; false where it cannot be evaluated (as liveness.py says)."""
        found = self._truth.get(atom)
        if found is None:
            parts = []
            for begin in range(0, len(self.g.keys), CHUNK):
                rows = self.g.packing.unpack(self.g.keys[begin: begin + CHUNK])
                value, err = evaluate_many_checked(atom, rows, self.g.packing.bounds)
                parts.append(np.asarray(value != 0, dtype=bool) & ~err)
            found = self._truth[atom] = np.concatenate(parts) if parts else np.zeros(0, bool)
        return found


def _units(move) -> frozenset[str]:
    from .product import Step

    return step_units(Step(move.actions))


def _member(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    if len(sorted_keys) == 0:
        return np.zeros(len(keys), dtype=bool)
    pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return sorted_keys[pos] == keys


@dataclass
class _Goal:
    """What a cycle must visit: a node in `nodes`, or an edge in `edges` (component-local)."""

    nodes: np.ndarray | None
    edges: np.ndarray | None


class _Product:
    """The reachable product of the graph with the automaton, nodes numbered in BFS order."""

    def __init__(self, base: _Graph, automaton: Buchi, memory: int | None):
        self.base, self.automaton = base, automaton
        K = self.K = len(automaton.states)
        S = len(base.g.keys)
        fits = np.ones((K, S), dtype=bool)  # fits[q, s]: q's literals all hold in s
        for q, b in enumerate(automaton.states):
            for a in b.positive:
                fits[q] &= base.truth(a)
            for a in b.negative:
                fits[q] &= ~base.truth(a)
        transitions = [(q, r) for q, b in enumerate(automaton.states) for r in b.successors]
        src, dst = base.source, base.target
        masks = [fits[q][src] & fits[r][dst] for q, r in transitions]
        edges = sum(int(m.sum()) for m in masks)
        if memory is not None and not MemoryBudget(memory, NODE_BYTES, EDGE_BYTES).allows(S * K, edges):
            raise MemoryLimit(f"the product with the property's automaton needs more than {memory:,} bytes")
        a = np.concatenate([src[m] * K + q for (q, r), m in zip(transitions, masks)] or [np.empty(0, np.int64)])
        b = np.concatenate([dst[m] * K + r for (q, r), m in zip(transitions, masks)] or [np.empty(0, np.int64)])
        e = np.concatenate([np.flatnonzero(m) for m in masks] or [np.empty(0, np.int64)])
        del masks
        # Reachability from a root (numbered S·K) with an edge to each initial node.
        root = S * K
        initial = [q for q, st in enumerate(automaton.states) if st.initial and S and fits[q][0]]
        a = np.concatenate([a, np.full(len(initial), root)])
        b = np.concatenate([b, np.array(initial, dtype=np.int64)])
        whole = csr_matrix((np.ones(len(a)), (a, b)), shape=(root + 1, root + 1))
        order, pred = breadth_first_order(whole, root, directed=True, return_predecessors=True)
        del whole
        order = order[1:]  # the root aside
        number = np.full(root + 1, -1, dtype=np.int64)
        number[order] = np.arange(len(order))
        self.n = len(order)
        self.state, self.q = np.divmod(order, K)
        self.parent = number[pred[order]]  # −1 for initial nodes (their parent is the root)
        keep = number[a[: len(e)]] >= 0
        self.src, self.dst = number[a[: len(e)][keep]], number[b[: len(e)][keep]]
        self.graph_edge = e[keep]
        self.move = base.move[self.graph_edge]
        by_source = np.argsort(self.src, kind="stable")
        self.src, self.dst = self.src[by_source], self.dst[by_source]
        self.graph_edge, self.move = self.graph_edge[by_source], self.move[by_source]

    # ------------------------------------------------------------ the fair accepting component

    def fair_component(self) -> np.ndarray | None:
        """The nodes of a reachable fair accepting SCC (the nearest to the start), or None."""
        nodes = np.arange(self.n)
        while len(nodes):
            inside = np.zeros(self.n, dtype=bool)
            inside[nodes] = True
            edges = np.flatnonzero(inside[self.src] & inside[self.dst])
            local = np.full(self.n, -1, dtype=np.int64)
            local[nodes] = np.arange(len(nodes))
            ls, ld = local[self.src[edges]], local[self.dst[edges]]
            count, label = connected_components(
                csr_matrix((np.ones(len(edges)), (ls, ld)), shape=(len(nodes), len(nodes))),
                directed=True, connection="strong")
            internal = label[ls] == label[ld]
            ok = np.zeros(count, dtype=bool)
            ok[label[ls[internal]]] = True  # a cycle inside
            for acc in self.automaton.accepting:
                has = np.zeros(count, dtype=bool)
                has[label[np.isin(self.q[nodes], list(acc))]] = True
                ok &= has
            if not ok.any():
                return None  # removing nodes cannot help
            found, nodes = self._judge(nodes, label, count, ok, edges[internal])
            if found is not None:
                return found
        return None

    def _judge(self, nodes, label, count, ok, internal) -> tuple[np.ndarray | None, np.ndarray]:
        """Among the candidate components `ok`: a fair one (nearest to the start), else the nodes
        left by Emerson–Lei's cut of the starved ones (strongly fair units enabled, never moved)."""
        base, F = self.base, self.base.F
        comp_of_edge = label[np.searchsorted(nodes, self.src[internal])]
        pairs = np.unique(comp_of_edge * (len(base.g.moves) + 1) + self.move[internal] + 1)
        c, m = np.divmod(pairs, len(base.g.moves) + 1)
        i, u = np.nonzero(base.moves_units[m])
        moved = np.unique(c[i] * F + u)
        # (node, unit) pairs of the enabled units of each candidate node's state
        cand = np.flatnonzero(ok[label])
        node_units = _expand_units(base, self.state[nodes[cand]])
        node_of, unit = node_units
        comp = label[cand[node_of]]
        key = comp * F + unit
        keys, counts = np.unique(key, return_counts=True)
        idle = ~_member(moved, keys)
        kc, ku = np.divmod(keys, F)
        starved = keys[idle & base.strong[ku]]
        size = np.bincount(label, minlength=count)
        weak_fail = idle & ~base.strong[ku] & (counts == size[kc])
        starved_comp = np.zeros(count, dtype=bool)
        starved_comp[starved // F] = True
        good = ok & ~starved_comp
        good[kc[weak_fail]] = False  # enabled throughout, never moved: no sub-cycle changes that
        if good.any():
            first = np.full(count, self.n, dtype=np.int64)
            np.minimum.at(first, label, nodes)
            best = int(np.argmin(np.where(good, first, self.n)))
            return nodes[label == best], nodes[:0]
        # Emerson–Lei: keep, in each starved component, the nodes enabling none of its starved units.
        cut = np.zeros(len(nodes), dtype=bool)
        cut[cand[node_of[_member(starved, key)]]] = True
        left = starved_comp[label] & ~cut
        return None, nodes[left]

    # ------------------------------------------------------------ the lasso


    def lasso(self, comp: np.ndarray) -> tuple[list[tuple[int, int | None]], int]:
        """A product path (node, edge into it) to the component and around a fair accepting cycle
        in it, and the index where the cycle starts. The prefix is a shortest path."""
        entry = int(comp.min())  # the component's node nearest to the start
        prefix = [entry]
        while self.parent[prefix[-1]] >= 0:
            prefix.append(int(self.parent[prefix[-1]]))
        prefix.reverse()
        path: list[tuple[int, int | None]] = [(prefix[0], None)]
        path += [(b, _edge((self.src, self.dst), a, b)) for a, b in zip(prefix, prefix[1:])]
        inside = np.zeros(self.n, dtype=bool)
        inside[comp] = True
        edges = np.flatnonzero(inside[self.src] & inside[self.dst])
        local = np.searchsorted(comp, self.src[edges]), np.searchsorted(comp, self.dst[edges])
        sub = csr_matrix((np.ones(len(edges)), local), shape=(len(comp), len(comp)))
        goals = self._goals(comp, edges)
        here = int(np.searchsorted(comp, entry))
        goals = [g for g in goals if not (g.nodes is not None and g.nodes[here])]
        cycle: list[tuple[int, int | None]] = []
        closing = False
        while True:
            if not goals:
                if cycle and here == int(np.searchsorted(comp, entry)):
                    break
                goals, closing = [_Goal(None, local[1] == np.searchsorted(comp, entry))], True
            leg = self._leg(sub, here, goals, local, edges)
            for node, edge in leg:
                goals = [g for g in goals if not ((g.nodes is not None and g.nodes[node])
                                                  or (g.edges is not None and g.edges[edge]))]
            cycle += [(int(comp[node]), int(edges[edge])) for node, edge in leg]
            here = leg[-1][0]
            if closing:
                break
        return path + cycle, len(path) - 1

    def _goals(self, comp: np.ndarray, edges: np.ndarray) -> list[_Goal]:
        """Each acceptance set; for each fair unit a move of it (weak fairness: or a state that
        does not enable it), strong units only where the component enables them."""
        base = self.base
        goals = [_Goal(np.isin(self.q[comp], list(acc)), None) for acc in self.automaton.accepting]
        moves = self.move[edges] + 1
        for u in range(len(base.units)):
            enabled = base.enables(self.state[comp], u)
            moving = base.moves_units[moves, u]
            if not base.strong[u]:
                goals.append(_Goal(~enabled, moving))
            elif enabled.any():
                goals.append(_Goal(None, moving))
        return goals

    def _leg(self, sub, here: int, goals: list[_Goal], local, edges) -> list[tuple[int, int]]:
        """A shortest path (local node, local edge into it) from `here` to the nearest goal."""
        dist, pred = shortest_path(sub, indices=here, unweighted=True, return_predecessors=True)
        best, where, via = np.inf, -1, -1
        for g in goals:
            if g.nodes is not None and g.nodes.any():
                d = np.where(g.nodes, dist, np.inf)
                k = int(np.argmin(d))
                if d[k] < best:
                    best, where, via = d[k], k, -1
            if g.edges is not None and g.edges.any():
                d = np.where(g.edges, dist[local[0]] + 1, np.inf)
                k = int(np.argmin(d))
                if d[k] < best:
                    best, where, via = d[k], int(local[1][k]), k
        assert np.isfinite(best), "no path inside a strongly connected component"
        walk = [where] if via < 0 else [int(local[0][via])]
        while walk[-1] != here:
            walk.append(int(pred[walk[-1]]))
        walk.reverse()
        leg = [(b, _edge(local, a, b)) for a, b in zip(walk, walk[1:])]
        if via >= 0:
            leg.append((where, via))
        return leg

    def trace_path(self, path: list[tuple[int, int | None]]) -> list[tuple[tuple[int, ...], object]]:
        """(graph state, step into it) for each (node, edge) of a product path; the step is None
        for the first node and for stuttering."""
        g = self.base.g
        states = g.states(self.state[[node for node, _ in path]])
        out = []
        for (node, edge), state in zip(path, states):
            move = -1 if edge is None else int(self.move[edge])
            out.append((state, None if move < 0 else g.step(move, state)))
        return out


def _edge(local: tuple[np.ndarray, np.ndarray], a: int, b: int) -> int:
    """An edge from a to b among edges whose sources `local[0]` are sorted."""
    lo, hi = np.searchsorted(local[0], [a, a + 1])
    return int(lo + np.flatnonzero(local[1][lo:hi] == b)[0])


def _expand_units(base: _Graph, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position in `states`, unit) for each unit each state enables."""
    F = base.F
    lo = np.searchsorted(base.enabled, states * F)
    hi = np.searchsorted(base.enabled, states * F + F)
    counts = hi - lo
    at = np.repeat(np.arange(len(states)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return at, base.enabled[np.repeat(lo, counts) + offsets] % F
