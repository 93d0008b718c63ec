"""The zeno check of a timed spec (section 16): a reachable cycle of steps without `tick`.

On such a cycle infinitely many steps take no time at all — a run no machine can perform, which
every timed model checker (UPPAAL's "zeno" runs) warns about. It is a warning, not a violation:
the lasso shows the shortest way to the cycle, then the cycle.
"""
from __future__ import annotations

from collections import deque

from .product import Step
from .reference import StateGraph
from .trace import Trace

__all__ = ["find_zeno", "find_zeno_arrays"]


def find_zeno(system, graph: StateGraph) -> Trace | None:
    """A lasso ending in a cycle without `tick` in `graph` (every state reachable), or None."""
    untimed: dict[int, list[tuple[Step, int]]] = {}
    for i, step, j in graph.edges:
        if step.kind != "tick":
            untimed.setdefault(i, []).append((step, j))
    cycle = _cycle(untimed, len(graph.states))
    if cycle is None:
        return None
    start = cycle[0][0]
    prefix = _shortest_path(graph, start)
    steps = [(step, graph.states[j]) for _, step, j in prefix]
    steps += [(step, graph.states[j]) for _, step, j in cycle]
    return Trace(system, graph.states[0], steps, loop_start=len(prefix))


def find_zeno_arrays(system, graph) -> Trace | None:
    """`find_zeno` on the numpy engine's graph (a `VectorGraph`): a cycle without `tick` is a
    self-loop or a strongly connected component of two or more states in the subgraph of the
    other steps (scipy), so no second exploration is needed."""
    import numpy as np
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    n = len(graph.keys)
    ticks = np.array([m.move.kind == "tick" for m in graph.moves], dtype=bool)
    untimed = ~ticks[graph.move] if len(graph.move) else np.zeros(0, dtype=bool)
    src, dst = graph.source[untimed], graph.target[untimed]
    loops = np.flatnonzero(src == dst)
    if len(loops):
        start = int(src[loops[0]])
        cycle = [int(np.flatnonzero(untimed)[loops[0]])]
    else:
        _, label = connected_components(_matrix(src, dst, n), directed=True, connection="strong")
        sizes = np.bincount(label)
        big = np.flatnonzero(sizes[label] > 1)
        if not len(big):
            return None
        start = int(big[0])
        cycle = _cycle_through(graph, untimed, label, start)
    prefix = _path_edges(graph, breadth_first_order(_matrix(graph.source, graph.target, n), 0,
                                                    directed=True)[1], start)
    edges = prefix + cycle
    states = graph.states([int(graph.target[e]) for e in edges])
    initial = graph.states([0])[0]
    before = [initial] + states[:-1]
    steps = [(graph.step(int(graph.move[e]), a), b) for e, a, b in zip(edges, before, states)]
    return Trace(system, initial, steps, loop_start=len(prefix))


def _matrix(source, target, n: int):
    import numpy as np
    from scipy.sparse import csr_matrix

    return csr_matrix((np.ones(len(source), dtype=np.int8), (source, target)), shape=(n, n))


def _cycle_through(graph, untimed, label, start: int) -> list[int]:
    """The edges (indexes) of a cycle of untimed steps from `start` back to it, inside its
    strongly connected component: a breadth-first search from `start` to a predecessor of it."""
    import numpy as np
    from scipy.sparse.csgraph import breadth_first_order

    inside = untimed & (label[graph.source] == label[start]) & (label[graph.target] == label[start])
    src, dst = graph.source[inside], graph.target[inside]
    _, pred = breadth_first_order(_matrix(src, dst, len(graph.keys)), start, directed=True)
    back = np.flatnonzero(dst == start)
    last = int(np.flatnonzero(inside)[back[0]])  # an edge into `start` from its component
    return _path_edges(graph, pred, int(graph.source[last]), inside, start) + [last]


def _path_edges(graph, pred, target: int, allowed=None, root: int = 0) -> list[int]:
    """The edges of the breadth-first tree path (predecessors `pred`) from `root` to `target`:
    per hop the first allowed edge of the graph, in the reference's order (the graph's edges are
    in the order of their sources, so a hop looks only at its source's edges)."""
    import numpy as np

    nodes = [target]
    while nodes[-1] != root:
        nodes.append(int(pred[nodes[-1]]))
    nodes.reverse()
    edges = []
    for a, b in zip(nodes, nodes[1:]):
        lo, hi = np.searchsorted(graph.source, [a, a + 1])
        hit = graph.target[lo:hi] == b
        if allowed is not None:
            hit &= allowed[lo:hi]
        edges.append(int(lo + np.flatnonzero(hit)[0]))
    return edges


def _cycle(untimed: dict[int, list[tuple[Step, int]]], n: int) -> list[tuple[int, Step, int]] | None:
    """A cycle of `untimed` edges as (source, step, target) from its first state, by an iterative
    depth-first search (grey states are on the stack)."""
    colour = [0] * n  # 0 white, 1 grey, 2 black
    for root in range(n):
        if colour[root]:
            continue
        stack: list[tuple[int, int]] = [(root, 0)]
        path: list[tuple[int, Step, int]] = []
        colour[root] = 1
        while stack:
            node, k = stack[-1]
            out = untimed.get(node, [])
            if k == len(out):
                colour[node] = 2
                stack.pop()
                if path:
                    path.pop()
                continue
            stack[-1] = (node, k + 1)
            step, nxt = out[k]
            if colour[nxt] == 1:  # back to a state on the stack: the cycle from it
                if nxt == node:
                    return [(node, step, node)]
                at = next(i for i, (src, _, _) in enumerate(path) if src == nxt)
                return path[at:] + [(node, step, nxt)]
            if colour[nxt] == 0:
                colour[nxt] = 1
                path.append((node, step, nxt))
                stack.append((nxt, 0))
    return None


def _shortest_path(graph: StateGraph, target: int) -> list[tuple[int, Step, int]]:
    """The edges of a shortest path from the initial state to `target`."""
    parent: dict[int, tuple[int, Step] | None] = {0: None}
    queue = deque([0])
    out: dict[int, list[tuple[Step, int]]] = {}
    for i, step, j in graph.edges:
        out.setdefault(i, []).append((step, j))
    while queue and target not in parent:
        i = queue.popleft()
        for step, j in out.get(i, []):
            if j not in parent:
                parent[j] = (i, step)
                queue.append(j)
    path = []
    node = target
    while parent[node] is not None:
        i, step = parent[node]  # type: ignore[misc]
        path.append((i, step, node))
        node = i
    path.reverse()
    return path
