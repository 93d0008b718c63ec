"""Linear-time formulas → generalized Büchi automata, by the tableau of

    R. Gerth, D. Peled, M. Y. Vardi, P. Wolper, "Simple on-the-fly automatic verification of
    linear temporal logic", Protocol Specification, Testing and Verification XV (PSTV 1995).

The formula (an `esm.lang.model.LtlFormula`: `Temporal` operators over `Atom` state formulas) is put in
negation normal form over `and`, `or`, `next`, `until` and `release`; the tableau's nodes become
the automaton's states. The automaton is *state-labelled*: a run q0 q1 … reads a word w0 w1 … when
q0 is initial, q(i+1) is a successor of q(i), and every literal of q(i) holds in w(i). It accepts
when it visits every acceptance set infinitely often (one set per `until` subformula).

`holds_on_lasso` evaluates a formula directly on an ultimately periodic word; `accepts` runs an
automaton on one. Both exist to test the translation against the semantics.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable, Hashable, Sequence

from ..lang.model import Atom, Const, LtlFormula, Temporal

# NNF nodes are tuples: ("true",) ("false",) ("lit", atom, positive) ("and", a, b) ("or", a, b)
# ("X", a) ("U", a, b) ("R", a, b). Tuples hash and compare structurally, which the tableau needs.
Nnf = tuple
TRUE_N: Nnf = ("true",)
FALSE_N: Nnf = ("false",)


def nnf(f: LtlFormula, negated: bool = False) -> Nnf:
    """`f` (or `not f`) in negation normal form; `always`/`eventually` become release/until."""
    if isinstance(f, Atom):
        if isinstance(f.expr, Const):
            return TRUE_N if bool(f.expr.value) != negated else FALSE_N
        return ("lit", f.expr, not negated)
    op, args = f.op, f.args
    if op == "not":
        return nnf(args[0], not negated)
    if op in ("and", "or"):
        dual = {"and": "or", "or": "and"}[op] if negated else op
        return (dual, nnf(args[0], negated), nnf(args[1], negated))
    if op == "implies":  # a -> b  is  not a or b
        return nnf(Temporal("or", (Temporal("not", (args[0],)), args[1])), negated)
    if op == "next":  # next is its own dual on infinite words
        return ("X", nnf(args[0], negated))
    if op == "always":  # false R a;  not always a = true U not a
        return ("U", TRUE_N, nnf(args[0], True)) if negated else ("R", FALSE_N, nnf(args[0]))
    if op == "eventually":
        return ("R", FALSE_N, nnf(args[0], True)) if negated else ("U", TRUE_N, nnf(args[0]))
    if op == "until":  # not (a U b) = (not a) R (not b)
        if negated:
            return ("R", nnf(args[0], True), nnf(args[1], True))
        return ("U", nnf(args[0]), nnf(args[1]))
    raise ValueError(f"unknown temporal operator {op!r}")


@dataclass
class BuchiState:
    """A tableau node: literals that must hold in the letter read here, and successors."""

    positive: tuple[Hashable, ...]
    negative: tuple[Hashable, ...]
    successors: list[int] = field(default_factory=list)
    initial: bool = False


@dataclass
class Buchi:
    """A generalized Büchi automaton; `accepting` lists its acceptance sets (none: every run)."""

    states: list[BuchiState]
    accepting: list[frozenset[int]]

    def atoms(self) -> set[Hashable]:
        return {a for q in self.states for a in (*q.positive, *q.negative)}


@dataclass
class _Node:
    incoming: set[int]
    new: list[Nnf]
    old: set[Nnf]
    next: set[Nnf]


_INIT = -1  # the pseudo-node that initial nodes come from


def _key(f: Nnf) -> str:
    return repr(f)  # a deterministic order: set order of tuples holding strings varies per process


def _negation_of_literal(f: Nnf) -> Nnf:
    return ("lit", f[1], not f[2])


class TableauTooLarge(Exception):
    """The tableau of a formula grows past the work allowed (`MAX_TABLEAU_STEPS`)."""


MAX_TABLEAU_STEPS = 100_000  # expansion steps: about a second; real properties take far fewer


def _expand(formula: Nnf, max_steps: int | None = None) -> list[_Node]:
    """The GPVW expansion: closed nodes, each with the names of its predecessors (iteratively).
    Raises TableauTooLarge past `max_steps` steps (its blow-up is exponential in the formula)."""
    done: list[_Node] = []
    index: dict[tuple[frozenset, frozenset], int] = {}
    stack = [_Node({_INIT}, [formula], set(), set())]
    steps = 0
    while stack:
        steps += 1
        if max_steps is not None and steps > max_steps:
            raise TableauTooLarge(f"its automaton's tableau needs more than {max_steps:,} steps "
                                  f"({len(done):,} states so far)")
        node = stack.pop()
        if not node.new:
            key = (frozenset(node.old), frozenset(node.next))
            if key in index:
                done[index[key]].incoming |= node.incoming
                continue
            index[key] = len(done)
            done.append(node)
            stack.append(_Node({index[key]}, sorted(node.next, key=_key), set(), set()))
            continue
        eta = node.new.pop()
        if eta in node.old:
            stack.append(node)
            continue
        tag = eta[0]
        if tag in ("true", "false", "lit"):
            if tag == "false" or (tag == "lit" and _negation_of_literal(eta) in node.old):
                continue  # contradictory: the node is discarded
            node.old.add(eta)
            stack.append(node)
        elif tag == "and":
            node.old.add(eta)
            node.new.extend(g for g in (eta[1], eta[2]) if g not in node.old)
            stack.append(node)
        elif tag == "X":
            node.old.add(eta)
            node.next.add(eta[1])
            stack.append(node)
        else:  # "or", "U", "R": split in two
            a, b = eta[1], eta[2]
            if tag == "or":
                first, first_next, second = [a], set(), [b]
            elif tag == "U":  # a U b  =  b or (a and X(a U b))
                first, first_next, second = [a], {eta}, [b]
            else:  # a R b  =  (a and b) or (b and X(a R b))
                first, first_next, second = [b], {eta}, [a, b]
            old = node.old | {eta}
            stack.append(_Node(set(node.incoming), node.new + [g for g in second if g not in old],
                               set(old), set(node.next)))
            stack.append(_Node(set(node.incoming), node.new + [g for g in first if g not in old],
                               set(old), node.next | first_next))
    return done


def _subformulas(f: Nnf) -> list[Nnf]:
    found: list[Nnf] = []
    todo = [f]
    while todo:
        g = todo.pop()
        if g in found:
            continue
        found.append(g)
        todo.extend(x for x in g[1:] if isinstance(x, tuple) and g[0] != "lit")
    return found


def translate(f: LtlFormula, max_steps: int | None = MAX_TABLEAU_STEPS) -> Buchi:
    """A generalized Büchi automaton accepting exactly the words on which `f` holds. Raises
    TableauTooLarge when the tableau takes more than `max_steps` expansion steps."""
    formula = nnf(f)
    nodes = _expand(formula, max_steps)
    states = []
    for node in nodes:
        lits = [g for g in node.old if g[0] == "lit"]
        states.append(BuchiState(tuple(sorted((g[1] for g in lits if g[2]), key=repr)),
                                 tuple(sorted((g[1] for g in lits if not g[2]), key=repr)),
                                 initial=_INIT in node.incoming))
    for i, node in enumerate(nodes):
        for j in sorted(node.incoming):
            if j != _INIT:
                states[j].successors.append(i)
    accepting = []
    for u in sorted((g for g in _subformulas(formula) if g[0] == "U"), key=_key):
        accepting.append(frozenset(i for i, node in enumerate(nodes)
                                   if u not in node.old or u[2] in node.old))
    return Buchi(states, accepting)


@functools.lru_cache(maxsize=128)
def violation_automaton(f: LtlFormula) -> Buchi:
    """The automaton of `not f` (the runs violating f), translated once per formula: the check
    translates each property before exploring, to refuse a tableau too large early."""
    return translate(Temporal("not", (f,)))



def quotient(automaton: Buchi, labels: Sequence[Hashable | None]) -> tuple[Buchi, list[int]]:
    """The automaton with its dead states removed and its bisimilar states merged, and the
    state each old one became (−1: removed). `labels[q]` stands for the letters q reads (equal
    labels: the same letters; None: no letter, a dead state). A state from which every path ends
    is dead too. Bisimilar states (same label, same acceptance sets, successors in the same
    classes) accept the same runs, so the merged automaton accepts the same words; the tableau
    makes many such states (the same literals reached through different obligations)."""
    n = len(automaton.states)
    alive = [labels[q] is not None for q in range(n)]
    changed = True
    while changed:  # states whose every path ends read no infinite word
        changed = False
        for q, st in enumerate(automaton.states):
            if alive[q] and not any(alive[r] for r in st.successors):
                alive[q], changed = False, True
    member = [tuple(q in acc for acc in automaton.accepting) for q in range(n)]
    cls = _classes([(labels[q], member[q]) if alive[q] else None for q in range(n)])
    while True:
        finer = _classes([(cls[q], frozenset(cls[r] for r in automaton.states[q].successors
                                             if alive[r])) if alive[q] else None for q in range(n)])
        if max(finer, default=-1) == max(cls, default=-1):
            break
        cls = finer
    first = {c: q for q, c in reversed(list(enumerate(cls))) if c >= 0}
    states = []
    for c in range(len(first)):
        st = automaton.states[first[c]]
        states.append(BuchiState(st.positive, st.negative,
                                 sorted({cls[r] for r in st.successors if alive[r]}),
                                 any(automaton.states[q].initial for q in range(n) if cls[q] == c)))
    accepting = [frozenset(cls[q] for q in acc if alive[q]) for acc in automaton.accepting]
    return Buchi(states, accepting), cls


def _classes(signatures: list) -> list[int]:
    """Class numbers for signatures (None: −1), numbered in the order of first appearance."""
    number: dict = {}
    return [-1 if sig is None else number.setdefault(sig, len(number)) for sig in signatures]

# ---------------------------------------------------------------- semantics on lassos (for tests)

Letter = Sequence[int]
Holds = Callable[[Hashable, Letter], bool]


def holds_on_lasso(f: LtlFormula, word: Sequence[Letter], loop: int, holds: Holds) -> bool:
    """Whether `f` holds on word[:loop] (word[loop:])^ω, evaluated directly by fixpoints."""
    n = len(word)
    nxt = [i + 1 for i in range(n - 1)] + [loop]
    return _values(f, word, nxt, holds)[0]


def _values(f: LtlFormula, word: Sequence[Letter], nxt: list[int], holds: Holds) -> list[bool]:
    n = len(word)
    if isinstance(f, Atom):
        return [bool(holds(f.expr, w)) for w in word]
    vals = [_values(a, word, nxt, holds) for a in f.args]
    op = f.op
    if op == "not":
        return [not v for v in vals[0]]
    if op == "and":
        return [a and b for a, b in zip(*vals)]
    if op == "or":
        return [a or b for a, b in zip(*vals)]
    if op == "implies":
        return [(not a) or b for a, b in zip(*vals)]
    if op == "next":
        return [vals[0][nxt[i]] for i in range(n)]
    if op == "until":
        left, right = vals
    elif op == "eventually":
        left, right = [True] * n, vals[0]
    else:  # always a = not eventually not a
        inner = _values(Temporal("eventually", (Temporal("not", (f.args[0],)),)), word, nxt, holds)
        return [not v for v in inner]
    out = [False] * n  # least fixpoint: at most n rounds over a lasso of n positions
    for _ in range(n + 1):
        out = [right[i] or (left[i] and out[nxt[i]]) for i in range(n)]
    return out


def accepts(automaton: Buchi, word: Sequence[Letter], loop: int, holds: Holds) -> bool:
    """Whether `automaton` accepts word[:loop] (word[loop:])^ω: an accepting cycle in the product."""
    import networkx as nx

    n = len(word)
    nxt = [i + 1 for i in range(n - 1)] + [loop]

    def reads(q: int, i: int) -> bool:
        s = automaton.states[q]
        return all(holds(a, word[i]) for a in s.positive) and not any(holds(a, word[i]) for a in s.negative)

    graph = nx.DiGraph()
    todo = [(0, q) for q, s in enumerate(automaton.states) if s.initial and reads(q, 0)]
    seen = set(todo)
    graph.add_nodes_from(todo)
    while todo:
        i, q = todo.pop()
        for r in automaton.states[q].successors:
            if reads(r, nxt[i]):
                graph.add_edge((i, q), (nxt[i], r))
                if (nxt[i], r) not in seen:
                    seen.add((nxt[i], r))
                    todo.append((nxt[i], r))
    for comp in nx.strongly_connected_components(graph):
        if len(comp) == 1 and not any(graph.has_edge(v, v) for v in comp):
            continue
        if all(any(q in acc for _, q in comp) for acc in automaton.accepting):
            return True
    return False
