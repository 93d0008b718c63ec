"""The LTL → Büchi translation (esm/check/ltl.py) against a direct evaluator on lasso-shaped words."""
from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

import itertools

from esm.check.ltl import accepts, holds_on_lasso, nnf, quotient, translate
from esm.lang.model import Atom, Const, Slot, Temporal

P, Q, R = (Atom(Slot(i)) for i in range(3))


def holds(expr, letter) -> bool:
    return bool(expr.value) if isinstance(expr, Const) else bool(letter[expr.index])


def T(op, *args):
    return Temporal(op, args)


def agree(f, word, loop) -> None:
    want = holds_on_lasso(f, word, loop, holds)
    assert accepts(translate(f), word, loop, holds) == want, (f, word, loop)
    assert accepts(translate(T("not", f)), word, loop, holds) == (not want), (f, word, loop)


def test_always_eventually_on_small_lassos():
    f = T("always", T("eventually", P))
    assert holds_on_lasso(f, [(0,), (1,)], 1, holds)
    assert not holds_on_lasso(f, [(1,), (0,)], 1, holds)
    agree(f, [(0,), (1,)], 1)
    agree(f, [(1,), (0,)], 1)
    agree(f, [(1,), (0,), (1,)], 1)


def test_until_needs_its_goal():
    f = T("until", P, Q)
    assert holds_on_lasso(f, [(1, 0), (0, 1)], 1, holds)
    assert not holds_on_lasso(f, [(1, 0)], 0, holds)  # P forever, Q never: strong until fails
    agree(f, [(1, 0)], 0)
    agree(f, [(1, 0), (1, 0), (0, 1)], 2)


def test_next_and_constants():
    agree(T("next", P), [(0,), (1,)], 1)
    agree(T("next", T("next", P)), [(0,), (1,), (0,)], 0)
    agree(T("always", Atom(Const(1))), [(0,)], 0)
    agree(T("eventually", Atom(Const(0))), [(0,)], 0)
    assert nnf(T("not", T("always", P)))[0] == "U"


def test_the_automaton_of_false_is_empty():
    auto = translate(T("and", P, T("not", P)))
    assert not any(accepts(auto, [(v,)], 0, holds) for v in (0, 1))


def test_acceptance_sets_one_per_until():
    auto = translate(T("and", T("eventually", P), T("eventually", Q)))
    assert len(auto.accepting) == 2


def formulas(depth: int = 3):
    atoms = st.sampled_from([P, Q, R, Atom(Const(1)), Atom(Const(0))])
    return st.recursive(atoms, lambda sub: st.one_of(
        st.builds(lambda a: T("not", a), sub),
        st.builds(lambda a: T("next", a), sub),
        st.builds(lambda a: T("always", a), sub),
        st.builds(lambda a: T("eventually", a), sub),
        st.builds(lambda a, b: T("and", a, b), sub, sub),
        st.builds(lambda a, b: T("or", a, b), sub, sub),
        st.builds(lambda a, b: T("implies", a, b), sub, sub),
        st.builds(lambda a, b: T("until", a, b), sub, sub),
    ), max_leaves=6)


@st.composite
def lassos(draw):
    letters = st.tuples(*(st.integers(0, 1) for _ in range(3)))
    word = draw(st.lists(letters, min_size=1, max_size=5))
    loop = draw(st.integers(0, len(word) - 1))
    return word, loop


@settings(max_examples=400, deadline=None)
@given(formulas(), lassos())
def test_translation_agrees_with_the_semantics(f, lasso):
    word, loop = lasso
    agree(f, word, loop)


def letters_read(automaton):
    """Each state's label for `quotient`: the letters over P, Q, R it reads (None: none)."""
    every = list(itertools.product((0, 1), repeat=3))
    labels = []
    for q in automaton.states:
        read = tuple(w for w in every if all(holds(a, w) for a in q.positive)
                     and not any(holds(a, w) for a in q.negative))
        labels.append(read or None)
    return labels


@settings(max_examples=300, deadline=None)
@given(formulas(), lassos())
def test_the_quotient_accepts_the_same_words(f, lasso):
    """Dead states removed and bisimilar ones merged (what the numpy engine searches with):
    the same words accepted, for the formula and its negation, never more states."""
    word, loop = lasso
    for g in (f, T("not", f)):
        auto = translate(g)
        merged, cls = quotient(auto, letters_read(auto))
        assert accepts(merged, word, loop, holds) == accepts(auto, word, loop, holds), (g, word, loop)
        assert len(merged.states) <= len(auto.states) and len(cls) == len(auto.states)


def test_the_quotient_merges_the_tableaus_copies():
    # not ((always eventually P) or (eventually always not P)), bench_explore.py's `either`: 10
    # tableau states, 3 distinct; a formula that always holds, so no word is accepted.
    f = T("or", T("always", T("eventually", P)), T("eventually", T("always", T("not", P))))
    auto = translate(T("not", f))
    merged, _ = quotient(auto, letters_read(auto))
    assert len(auto.states) > 3 and len(merged.states) <= 3
    words = [([(1, 0, 0)], 0), ([(0, 0, 0)], 0), ([(1, 0, 0), (0, 0, 0)], 0), ([(1, 0, 0), (0, 0, 0)], 1)]
    assert not any(accepts(merged, w, loop, holds) for w, loop in words)


def test_the_quotient_drops_states_reading_no_letter():
    auto = translate(T("and", P, T("next", T("and", Q, T("not", Q)))))  # its second letter: none
    merged, cls = quotient(auto, letters_read(auto))
    assert auto.states and merged.states == [] and all(c == -1 for c in cls)  # and so no first
    auto = translate(T("until", P, Q))
    dead = [None] + letters_read(auto)[1:]  # a state said to read nothing is removed
    assert len(quotient(auto, dead)[0].states) < len(quotient(auto, letters_read(auto))[0].states)
