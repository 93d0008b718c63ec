"""Linear-time properties over arrays: the semantics of esm/check/liveness.py (which stays the
oracle), computed on the numpy engine's state graph (`VectorGraph`) by compiled kernels
(esm/check/fairscc.py).

The product with the property's automaton is never stored: a product node (graph state s,
automaton state q) is the number s·K + q, and its successors are made from the graph's
compressed rows when the search asks for them. The search is on the fly: it stops at the first
strongly connected set that holds a fair accepting cycle, so a failing property is usually
found long before the product is covered; one that holds costs one pass over the reachable
product, a few bytes per node. Strongly fair units starved in a component are cut out of it
and what is left is searched again (Emerson–Lei). The lasso's prefix is a shortest path to the
set found, its cycle a walk inside the set through every acceptance set and fairness goal.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..lang.model import Property, System
from . import fairscc as kernel
from .liveness import Lasso, as_lasso, conjuncts, step_units
from .ltl import Buchi, quotient, violation_automaton
from .product import Step
from .reference import MemoryLimit
from .vector_eval import evaluate_many_checked
from .vectorised import CHUNK, VectorGraph

SLICE = 1 << 21  # edge visits per call of the compiled search: Ctrl-C is seen between calls


def find_violation(system: System, prop: Property, graph: VectorGraph, fairness: dict[str, str],
                   memory: int | None = None,
                   progress: Callable[..., None] | None = None) -> Lasso | None:
    """A fair run of `graph` on which `prop` fails, as a lasso; None when the property holds.
    On a partial graph (`graph.expanded`), only the expanded states are searched: a lasso found
    there is a run of the whole product (its states' steps and enabled units are all known),
    None says nothing. Raises MemoryLimit when the product's search would need more than
    `memory` bytes. `progress(searched, part=k, parts=n)` is told now and then the product states
    searched so far in the k-th of the n conjuncts (each is searched with its own automaton)."""
    assert prop.ltl is not None
    key = tuple(sorted(fairness.items()))
    base = graph.cache.get(key)
    if base is None:  # the same for every property checked under the same fairness
        base = graph.cache[key] = _Graph(graph, fairness)
    parts = conjuncts(prop.ltl)
    for k, part in enumerate(parts, start=1):
        automaton = violation_automaton(part)
        if not automaton.states or not len(graph.keys):
            continue  # no run violates this part
        left = None if memory is None else max(memory - base.nbytes, 0)
        p = _Product(base, automaton, left)
        found = p.fair_set(None if progress is None else
                           functools.partial(progress, part=k, parts=len(parts)))
        if found is not None:
            path, loop = p.lasso(found)
            return as_lasso(system, p.trace_path(path), loop)
    return None


class _Graph:
    """The state graph as compressed rows (`off`; a state without steps stutters), and its
    fairness units as bitsets of `words` words: the units of each move (`move_units[m + 1]`,
    row 0 for stuttering) and those each state enables (`enabled`)."""

    def __init__(self, g: VectorGraph, fairness: dict[str, str]):
        self.g = g
        n = len(g.keys)
        # the graph's edges are in the order of their sources (the search's order)
        self.off = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(g.source, minlength=n), out=self.off[1:])
        self.units = sorted(fairness)
        self.words = max(1, -(-len(self.units) // 64))
        self.weak, self.strong = self._bits(fairness, "weak"), self._bits(fairness, "strong")
        self.strong_unit = [fairness[u] == "strong" for u in self.units]
        number = {u: k for k, u in enumerate(self.units)}
        self.move_units = np.zeros((len(g.moves) + 1, self.words), dtype=np.uint64)
        for m, move in enumerate(g.moves):
            for u in _units(move):
                if u in number:
                    self.move_units[m + 1, number[u] // 64] |= np.uint64(1 << (number[u] % 64))
        self.enabled = np.zeros((n, self.words), dtype=np.uint64)
        if self.units:
            kernel.enabled_units(self.off, g.move, self.move_units, self.enabled)
        self._truth: dict = {}

    def _bits(self, fairness: dict[str, str], kind: str) -> np.ndarray:
        bits = np.zeros(self.words, dtype=np.uint64)
        for k, u in enumerate(self.units):
            if fairness[u] == kind:
                bits[k // 64] |= np.uint64(1 << (k % 64))
        return bits

    def has_unit(self, bits: np.ndarray, u: int) -> np.ndarray:
        """Which rows of a bitset array hold unit u."""
        return ((bits[:, u // 64] >> np.uint64(u % 64)) & np.uint64(1)).astype(bool)

    @property
    def nbytes(self) -> int:
        """The bytes of the arrays kept beside the explorer's graph, the atoms' truth included."""
        return sum(a.nbytes for a in (self.off, self.enabled, *self._truth.values()))

    def truth(self, atom) -> np.ndarray:
        """The atom in every state; false where it cannot be evaluated (as liveness.py says)."""
        if atom not in self._truth:
            self.evaluate([atom])
        return self._truth[atom]

    def evaluate(self, atoms) -> None:
        """The truth of every atom of `atoms` not yet known, unpacking the states once for all."""
        todo = list(dict.fromkeys(a for a in atoms if a not in self._truth))
        if not todo:
            return
        parts: dict = {a: [] for a in todo}
        g = self.g
        for begin in range(0, len(g.keys), CHUNK):
            rows = g.packing.unpack(g.keys[begin: begin + CHUNK], compiled=True)
            for a in todo:
                value, err = evaluate_many_checked(a, rows, g.packing.bounds)
                parts[a].append(np.asarray(value != 0, dtype=bool) & ~err)
        for a in todo:
            self._truth[a] = np.concatenate(parts[a]) if parts[a] else np.zeros(0, bool)


def _units(move) -> frozenset[str]:
    return step_units(Step(move.actions))  # the units do not depend on a handshake's value


class _Letters:
    """The states of the graph where an automaton state's literals all hold, computed once per
    set of literals (the tableau repeats them), and labels telling apart the different ones."""

    def __init__(self, base: _Graph):
        self.base = base
        self.rows: dict = {}  # (positive, negative) -> the states, as bools
        self.labels: dict[bytes, int] = {}
        self.label_of: dict = {}  # (positive, negative) -> its label

    def row(self, state) -> np.ndarray:
        found = self.rows.get(_literals(state))
        if found is None:
            base = self.base
            found = np.ones(len(base.g.keys), dtype=np.bool_)
            for a in state.positive:
                found &= base.truth(a)
            for a in state.negative:
                found &= ~base.truth(a)
            found[base.g.expanded:] = False  # a partial graph's unexpanded states: no nodes
            self.rows[_literals(state)] = found
        return found

    def label(self, state) -> int | None:
        """The same number for states reading the same letters; None for those reading none."""
        key = _literals(state)
        if key not in self.label_of:
            row = self.row(state)
            self.label_of[key] = self.labels.setdefault(row.tobytes(), len(self.labels)) if row.any() else None
        return self.label_of[key]


def _literals(state) -> tuple[frozenset, frozenset]:
    return frozenset(state.positive), frozenset(state.negative)


class _Product:
    """The product of the graph with the automaton, searched on the fly (esm/check/fairscc.py)."""

    def __init__(self, base: _Graph, automaton: Buchi, memory: int | None):
        base.evaluate(automaton.atoms())
        letters = _Letters(base)
        # The tableau's states that read the same letters and lead alike are merged: the
        # product shrinks with the automaton (10 states to 3 on `either` in bench_explore.py).
        automaton, _ = quotient(automaton, [letters.label(b) for b in automaton.states])
        self.base, self.automaton = base, automaton
        K = self.K = len(automaton.states)
        S = len(base.g.keys)
        self.nodes = S * K
        # node numbers in 32 bits when they fit: the search's arrays are read at random, so
        # half the bytes is fewer cache misses
        self.node_type = np.dtype(np.int32 if self.nodes < 2**31 - 1 else np.int64)
        # Per node: its region and preorder number, the region-0 search's stacks (in the worst
        # case, where they hold every node), its letters (and their transposed copy), the
        # lasso's goal, parent and queue; the inner regions' stacks are counted as they come.
        self.memory = memory
        number = self.node_type.itemsize
        fits_and_copy, goal = 2, 1
        self.in_use = self.nodes * (2 * number + fits_and_copy + goal + 2 * number)  # … parent, queue
        self._reserve(_Run.bytes(self, self.nodes))
        # fits[q, s]: the literals of (merged) state q all hold in s
        self.fits = np.array([letters.row(b) for b in automaton.states], dtype=np.bool_).reshape(K, S)
        self.aoff = np.cumsum([0] + [len(b.successors) for b in automaton.states], dtype=np.int64)
        self.adst = np.array([r for b in automaton.states for r in b.successors], dtype=np.int64)
        assert len(automaton.accepting) <= 64, "acceptance sets are one word"
        self.acc = np.zeros(K, dtype=np.uint64)
        for k, accepting in enumerate(automaton.accepting):
            for q in accepting:
                self.acc[q] |= np.uint64(1 << k)
        self.full = np.uint64((1 << len(automaton.accepting)) - 1)
        self.initial = np.array([q for q, b in enumerate(automaton.states)
                                 if b.initial and S and self.fits[q, 0]], dtype=np.int64)
        self.node_info = np.empty((self.nodes, 2), dtype=self.node_type)
        self.region, self.index = self.node_info[:, 0], self.node_info[:, 1]  # views
        self.region[:] = kernel.NO_NODE
        self.region[self.fits.T.ravel()] = 0  # node s·K + q is a node where fits[q, s]
        self.index[:] = -1

    def _reserve(self, nbytes: int) -> None:
        """Count `nbytes` more in use; MemoryLimit past the bytes allowed."""
        self.in_use += nbytes
        if self.memory is not None and self.in_use > self.memory:
            raise MemoryLimit(f"the search of the product with the property's automaton needs "
                              f"about {self.in_use:,} bytes, more than the {self.memory:,} left")

    def _graph_args(self) -> tuple:
        b = self.base
        return b.off, b.g.target, b.g.move, self.fits, self.aoff, self.adst

    # ------------------------------------------------------------ the fair accepting set

    def fair_set(self, progress: Callable[[int], None] | None = None) -> np.ndarray | None:
        """The nodes (sorted) of a strongly connected set of the reachable product that holds a
        fair accepting cycle, or None. Searched region by region: the reachable product first,
        then what Emerson–Lei's cut leaves of each starved component, innermost first."""
        runs = [_Run(self, 0, self.initial, self.nodes)]
        regions, searched = 0, 0
        while runs:
            run = runs[-1]
            before = run.reg[kernel.COUNTER]
            status = run.resume()
            searched += int(run.reg[kernel.COUNTER] - before)
            if progress is not None:
                progress(searched)
            if status == kernel.FOUND:
                return np.sort(run.segment())
            if status == kernel.DONE:
                done = runs.pop()
                if runs:  # an inner region's stacks are given back
                    self.in_use -= _Run.bytes(self, len(done.roots))
            elif status == kernel.REFINE:
                kept = run.segment().astype(np.int64)
                regions += 1
                self.region[kept] = regions
                self.index[kept] = -1
                self._reserve(_Run.bytes(self, len(kept)))
                runs.append(_Run(self, regions, kept, len(kept)))
        return None

    # ------------------------------------------------------------ the lasso

    def lasso(self, found: np.ndarray) -> tuple[list[tuple[int, int | None]], int]:
        """A product path (node, move into it: None for the first, −1 stuttering) to the set
        `found` and around a fair accepting cycle in it, and the index where the cycle starts.
        The prefix is a shortest path to the set."""
        off, tgt, mv, fits, aoff, adst = self._graph_args()
        inside = np.zeros(self.nodes, dtype=np.bool_)
        inside[found] = True
        del self.node_info, self.region, self.index  # the search's, no longer needed
        parent = np.full(self.nodes, -2, dtype=self.node_type)
        entry = kernel.shortest_prefix(self.initial, inside, off, tgt, fits, aoff, adst, parent,
                                       np.empty(self.nodes, dtype=self.node_type))
        assert entry >= 0, "the fair set is reachable"
        prefix = [int(entry)]
        while parent[prefix[-1]] >= 0:
            prefix.append(int(parent[prefix[-1]]))
        prefix.reverse()
        path: list[tuple[int, int | None]] = [(prefix[0], None)]
        path += [(b, self._move(a, b)) for a, b in zip(prefix, prefix[1:])]
        local = kernel.inner_edges(found, inside, off, tgt, mv, fits, aoff, adst)
        cycle = _Cycle(self, found, *local).around(int(np.searchsorted(found, entry)))
        return path + cycle, len(path) - 1

    def _move(self, a: int, b: int) -> int:
        """A move of a product edge a → b (−1: stuttering)."""
        off, tgt, mv = self.base.off, self.base.g.target, self.base.g.move
        s, t = a // self.K, b // self.K
        if off[s] == off[s + 1]:
            return -1
        return int(mv[off[s] + int(np.flatnonzero(tgt[off[s]: off[s + 1]] == t)[0])])

    def trace_path(self, path: list[tuple[int, int | None]]) -> list[tuple[tuple[int, ...], object]]:
        """(graph state, step into it) for each (node, move) of a product path; the step is None
        for the first node and for stuttering."""
        g = self.base.g
        states = g.states([node // self.K for node, _ in path])
        out = []
        previous = None
        for (_, move), state in zip(path, states):
            out.append((state, None if move is None or move < 0 or previous is None
                        else g.step(move, previous)))
            previous = state
        return out


class _Run:
    """One region's search: the compiled search's stacks (sized for the region; numpy leaves
    the pages of np.empty unmapped until they are written) and its registers."""

    def __init__(self, p: _Product, region: int, roots: np.ndarray, size: int):
        self.p = p
        self.reg = np.zeros(kernel.REGISTERS, dtype=np.int64)
        self.reg[kernel.RID] = region
        self.roots = roots
        self.stacks = tuple(np.empty((size, *shape), dtype) for dtype, shape in _Run.layout(p))

    @staticmethod
    def layout(p: _Product) -> list[tuple[np.dtype, tuple[int, ...]]]:
        """The stacks' element types and shapes per node (esm/check/fairscc.search's order):
        the depth-first frames (node, state, edge, automaton successor), the node stack, and
        the roots' stack position, entering move, acceptance, cycle flag and unit bitsets."""
        node, words = p.node_type, (p.base.words,)
        return [(node, ()), (node, ()), (np.dtype(np.int64), ()), (np.dtype(np.int32), ()), (node, ()),
                (node, ()), (np.dtype(np.int32), ()), (np.dtype(np.uint64), ()), (np.dtype(np.bool_), ()),
                (np.dtype(np.uint64), words), (np.dtype(np.uint64), words), (np.dtype(np.uint64), words)]

    @staticmethod
    def bytes(p: _Product, size: int) -> int:
        """What a run's stacks take for a region of `size` nodes, at most."""
        return size * sum(dtype.itemsize * int(np.prod(shape)) for dtype, shape in _Run.layout(p))

    def resume(self) -> int:
        """One slice of the search: its status (RUNNING: the slice's budget was spent)."""
        p, b = self.p, self.p.base
        kernel.search(self.reg, self.roots, *p._graph_args()[:3], p.K, p.aoff, p.adst, p.acc,
                      p.full, b.enabled, b.move_units, b.weak, b.strong, p.node_info,
                      *self.stacks, SLICE)
        return int(self.reg[kernel.STATUS])

    def segment(self) -> np.ndarray:
        """The nodes the last status names (a fair set, or the nodes kept after a cut)."""
        return self.stacks[4][self.reg[kernel.FROM]: self.reg[kernel.TO]]


@dataclass
class _Goal:
    """What a cycle must visit: a node in `nodes`, or an edge in `edges` (set-local)."""

    nodes: np.ndarray | None
    edges: np.ndarray | None


class _Cycle:
    """A walk inside a strongly connected set (its nodes sorted, its edges as local arrays,
    sources increasing) through every acceptance set and fairness goal, back to its start."""

    def __init__(self, p: _Product, nodes: np.ndarray, src: np.ndarray, dst: np.ndarray,
                 move: np.ndarray):
        from scipy.sparse import csr_matrix  # here: a property that holds never needs scipy

        self.p, self.nodes, self.local, self.move = p, nodes, (src, dst), move
        self.sub = csr_matrix((np.ones(len(src)), (src, dst)), shape=(len(nodes), len(nodes)))

    def around(self, start: int) -> list[tuple[int, int]]:
        """(node, move into it) for each step of the cycle from local node `start` back to it."""
        goals = [g for g in self._goals() if not (g.nodes is not None and g.nodes[start])]
        cycle: list[tuple[int, int]] = []
        here, closing = start, False
        while True:
            if not goals:
                if cycle and here == start:
                    break
                goals, closing = [_Goal(None, self.local[1] == start)], True
            leg = self._leg(here, goals)
            for node, edge in leg:
                goals = [g for g in goals if not ((g.nodes is not None and g.nodes[node])
                                                  or (g.edges is not None and g.edges[edge]))]
            cycle += [(int(self.nodes[node]), int(self.move[edge])) for node, edge in leg]
            here = leg[-1][0]
            if closing:
                break
        return cycle

    def _goals(self) -> list[_Goal]:
        """Each acceptance set; for each fair unit a move of it (weak fairness: or a state that
        does not enable it), strong units only where the set enables them."""
        p, base = self.p, self.p.base
        q, state = self.nodes % p.K, self.nodes // p.K
        goals = [_Goal(np.isin(q, list(acc)), None) for acc in p.automaton.accepting]
        enabled_rows, moving_rows = base.enabled[state], base.move_units[self.move + 1]
        for u in range(len(base.units)):
            enabled = base.has_unit(enabled_rows, u)
            moving = base.has_unit(moving_rows, u)
            if not base.strong_unit[u]:
                goals.append(_Goal(~enabled, moving))
            elif enabled.any():
                goals.append(_Goal(None, moving))
        return goals

    def _leg(self, here: int, goals: list[_Goal]) -> list[tuple[int, int]]:
        """A shortest path (local node, local edge into it) from `here` to the nearest goal."""
        from scipy.sparse.csgraph import shortest_path

        local = self.local
        dist, pred = shortest_path(self.sub, indices=here, unweighted=True, return_predecessors=True)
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
        assert np.isfinite(best), "no path inside a strongly connected set"
        walk = [where] if via < 0 else [int(local[0][via])]
        while walk[-1] != here:
            walk.append(int(pred[walk[-1]]))
        walk.reverse()
        leg = [(b, _edge(local, a, b)) for a, b in zip(walk, walk[1:])]
        if via >= 0:
            leg.append((where, via))
        return leg


def _edge(local: tuple[np.ndarray, np.ndarray], a: int, b: int) -> int:
    """An edge from a to b among edges whose sources `local[0]` are sorted."""
    lo, hi = np.searchsorted(local[0], [a, a + 1])
    return int(lo + np.flatnonzero(local[1][lo:hi] == b)[0])
