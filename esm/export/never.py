"""A linear-time property as a Promela `never` claim written from esm's own automaton.

SPIN translates an `ltl` claim itself, but Debian's SPIN (6.5.2, built without `-DNXT`) refuses
`X` in one ("expected predicate, saw 'X'"), so a property that uses `next` would make the whole
file fail. Such a property is written instead as the never claim of its violations: esm's
automaton of `not P` (esm.check.ltl, the tableau the checker itself uses, with bisimilar states
merged), degeneralised to one acceptance condition. SPIN finds an accepting cycle of the claim
exactly when esm's check finds a run violating P.

The automaton is state-labelled (each state's literals hold in the letter read there); a never
claim reads one letter per step, the first in the initial state, so the claim moves from a
state to a successor on the successor's literals, and from its start to an initial state on
that state's."""
from __future__ import annotations

from collections import deque
from typing import Callable

from ..check.ltl import Buchi, quotient, violation_automaton
from ..lang.model import Expr, LtlFormula, Temporal
from .names import PromelaNames

__all__ = ["never_claim", "uses_next"]


def uses_next(f: LtlFormula) -> bool:
    """Whether `next` occurs in `f`."""
    return isinstance(f, Temporal) and (f.op == "next" or any(uses_next(a) for a in f.args))


def never_claim(claim: str, f: LtlFormula, literal: Callable[[Expr], str], names: PromelaNames,
                comment: str) -> list[str]:
    """The lines of `never claim { ... }` accepting exactly the runs that violate `f`;
    `literal(e)` writes a state formula in Promela. Raises esm.check.ltl.TableauTooLarge when
    the automaton is too large to build."""
    automaton = violation_automaton(f)
    automaton, _ = quotient(automaton, [(q.positive, q.negative) for q in automaton.states])
    states, initial, successors, accepting = _degeneralised(automaton)
    scope = f"never {claim}"

    def label(k: int) -> str:
        return names.get("label", ("accept_S" if accepting[k] else "S") + str(k), scope)

    def reads(k: int) -> str:
        q = automaton.states[states[k][0]]
        parts = [literal(e) for e in q.positive] + [f"!({literal(e)})" for e in q.negative]
        return " && ".join(f"({p})" for p in parts) or "true"

    def moves(targets: list[int]) -> list[str]:
        if not targets:
            return ["  false;  /* no run goes on from here: it violates nothing */"]
        return ["  if"] + [f"  :: {reads(k)} -> goto {label(k)}" for k in targets] + ["  fi;"]

    lines = [f"never {claim} {{  /* {comment} */", f"{names.get('label', 'start', scope)}:"]
    lines += moves(initial)
    for k in range(len(states)):
        lines += [f"{label(k)}:"] + moves(successors[k])
    return lines + ["}"]


def _degeneralised(automaton: Buchi) -> tuple[list[tuple[int, int]], list[int], list[list[int]], list[bool]]:
    """The states (q, i) reachable from the initial ones, where i counts the acceptance sets
    passed in turn: (states, the initial ones, each one's successors, whether it accepts)."""
    sets = automaton.accepting or [frozenset(range(len(automaton.states)))]
    last = len(sets) - 1
    index: dict[tuple[int, int], int] = {}
    states: list[tuple[int, int]] = []
    todo: deque[int] = deque()

    def state(q: int, i: int) -> int:
        if (q, i) not in index:
            index[(q, i)] = len(states)
            states.append((q, i))
            todo.append(index[(q, i)])
        return index[(q, i)]

    initial = [state(q, 0) for q, st in enumerate(automaton.states) if st.initial]
    successors: dict[int, list[int]] = {}
    while todo:
        k = todo.popleft()
        q, i = states[k]
        j = (i + 1) % len(sets) if q in sets[i] else i
        successors[k] = [state(r, j) for r in automaton.states[q].successors]
    accepting = [i == last and q in sets[last] for q, i in states]
    return states, initial, [successors[k] for k in range(len(states))], accepting
