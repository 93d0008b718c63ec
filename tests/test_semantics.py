"""Semantics of the product (section 6): steps, handshakes, assignments, run-time errors,
deadlocks, limits — and the vectorised evaluator against the reference interpreter."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import esm
from esm.check.product import Product, RuntimeFault
from esm.check.reference import explore
from esm.check.vector_eval import evaluate_many
from esm.lang import model as M
from esm.lang.evaluate import EvalError, evaluate


def system_of(text: str) -> M.System:
    return esm.loads(text, "t.esm").system()


def test_assignments_are_simultaneous():
    sys_ = system_of("""
    esm A { activity a : {X, Y} = X
            data p : 0..9 = 1
            data q : 0..9 = 2
            events swap
            actions { X -> Y : swap[p : q, q : p] } }
    """)
    (step, nxt), = Product(sys_).steps(sys_.initial_state())
    assert sys_.decode(nxt) == {"A.a": "Y", "A.p": 2, "A.q": 1}
    assert step.event == "swap" and step.kind == "local"


def test_handshake_passes_the_value_of_the_state_before():
    sys_ = system_of("""
    esm Tx { activity t : {A, B} = A
             data v : 0..5 = 3
             channels c
             actions { A -> B : c!v + 1 } }
    esm Rx { activity r : {A, B} = A
             data w : 0..5 = 0
             channels c
             actions { A -> B : c?w } }
    """)
    (step, nxt), = Product(sys_).steps(sys_.initial_state())
    assert step.kind == "handshake" and step.machines == ("Tx", "Rx") and step.value == 4
    assert sys_.decode(nxt)["Rx.w"] == 4


def test_send_and_receive_never_happen_alone():
    sys_ = system_of("""
    esm Tx { activity t : {A, B} = A
             channels c
             events go
             actions { A -> B : c!go } }
    esm Rx { activity r : {A, B} = B
             channels c
             events go
             actions { A -> B : c?go } }
    """)
    ex = explore(sys_)
    assert ex.states == 1 and ex.transitions == 0
    assert ex.deadlock is not None and len(ex.deadlock.trace) == 0


def test_value_outside_its_type_is_a_runtime_error_with_shortest_trace():
    spec = esm.loads("""
    esm Counter { activity a : {Run} = Run
                  data n : 0..3 = 0
                  events inc
                  actions { Run -> Run : inc[n : n + 1] } }
    """)
    sys_ = spec.system()
    result = spec.check()
    err = result.exploration.runtime_error
    assert err is not None and "value 4 is outside the type 0..3 of Counter.n" in err.message
    assert [sys_.decode(s)["Counter.n"] for s in err.trace.states] == [0, 1, 2, 3]
    assert not result.ok and result.states == 4
    # The faulty step is not taken, but it was enabled: the last state is no deadlock.
    assert result.deadlock is None


def test_division_by_zero_is_a_runtime_error():
    result = esm.loads("""
    esm D { activity a : {A, B} = A
            data n : 0..3 = 0
            events e
            actions { A -> B : e[n : 6 / n] } }
    """).check(deadlock=False)
    assert "division by zero" in result.exploration.runtime_error.message


def test_guards_only_enable_their_own_source_activity():
    sys_ = system_of("""
    esm G { activity a : {A, B, C} = A
            data n : 0..1 = 0
            actions {
              A -> B : [n = 0]
              A -> C : [n = 1]
              B -> A : t[n : 1]
            }
            events t }
    """)
    ex = explore(sys_, keep_graph=True)
    shown = sorted((sys_.decode(s)["G.a"], sys_.decode(s)["G.n"]) for s in ex.graph.states)
    assert shown == [("A", 0), ("A", 1), ("B", 0), ("C", 1)]
    assert ex.deadlock is not None and sys_.decode(ex.deadlock.trace.states[-1])["G.a"] == "C"


def test_max_states_stops_with_limit_and_statistics():
    result = esm.loads("""
    esm Big { activity a : {Run} = Run
              data n : 0..999999999999 = 0
              events inc
              actions { Run -> Run : [n < 999999999999] inc[n : n + 1] } }
    """).check(max_states=500)
    ex = result.exploration
    assert ex.limit_reached and not ex.complete
    assert 500 <= ex.states <= 502
    assert result.deadlock_free is None


def test_interrupt_keeps_statistics(monkeypatch):
    spec = esm.loads("""
    esm Big { activity a : {Run} = Run
              data n : 0..100000 = 0
              events inc
              actions { Run -> Run : [n < 100000] inc[n : n + 1] } }
    """)
    calls = []

    def interrupt(ex):
        calls.append(ex.states)
        raise KeyboardInterrupt

    result = spec.check(on_progress=interrupt)
    assert result.exploration.interrupted and calls
    assert result.states >= calls[0]


def test_successor_order_is_deterministic():
    spec = esm.load("specs/biped.esm")
    sys_ = spec.system()
    product = Product(sys_)
    first = [(s.machines, [a.text for a in s.actions]) for s, _ in product.steps(sys_.initial_state())]
    again = [(s.machines, [a.text for a in s.actions]) for s, _ in Product(sys_).steps(sys_.initial_state())]
    assert first == again
    assert first == [(("P_E", "CONTROLADOR"), ["S_E -> S_E : m_E!x_E", "L1 -> L2 : m_E?y_E"])]


def test_runtime_fault_items_are_reported_not_taken():
    sys_ = system_of("""
    esm C { activity a : {A} = A
            data n : 0..0 = 0
            events e
            actions { A -> A : e[n : n + 1] } }
    """)
    items = list(Product(sys_).successors(sys_.initial_state()))
    assert len(items) == 1 and isinstance(items[0], RuntimeFault)


# ---------------------------------------------------------------- the two interpreters agree

_leaf = st.one_of(st.integers(-20, 20).map(M.Const), st.integers(0, 2).map(M.Slot))


def _expr():
    ops = ["and", "or", "implies", "=", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", "%"]
    return st.recursive(_leaf, lambda inner: st.one_of(
        st.tuples(st.sampled_from(ops), inner, inner).map(lambda t: M.Binary(*t)),
        st.tuples(st.sampled_from(["not", "neg"]), inner).map(lambda t: M.Unary(*t)),
        st.lists(inner, min_size=1, max_size=3).map(lambda xs: M.Count(tuple(xs)))), max_leaves=8)


@settings(max_examples=300, deadline=None)
@given(_expr(), st.lists(st.tuples(st.integers(-9, 9), st.integers(-9, 9), st.integers(-9, 9)),
                         min_size=1, max_size=8))
def test_vectorised_evaluation_matches_the_reference(expr, states):
    expected = []
    for s in states:
        try:
            expected.append(evaluate(expr, s))
        except EvalError:
            expected.append(None)
    got = evaluate_many(expr, np.array(states, dtype=np.int64))
    for e, g in zip(expected, got):
        if e is not None:
            assert e == g


@settings(max_examples=300, deadline=None)
@given(_expr(), st.lists(st.tuples(st.integers(-3, 3), st.integers(-3, 3), st.integers(-3, 3)),
                         min_size=1, max_size=8))
def test_vectorised_evaluation_flags_exactly_the_rows_that_raise(expr, states):
    from esm.check.vector_eval import evaluate_many_checked

    _, errors = evaluate_many_checked(expr, np.array(states, dtype=np.int64))
    for s, flagged in zip(states, errors):
        try:
            evaluate(expr, s)
            raised = False
        except EvalError:
            raised = True
        assert raised == bool(flagged)
