"""Language additions that imported models need (docs/language.md, "Arrays given per member",
…): each on both engines, which must agree, and through SPIN on the Promela export where SPIN
is installed."""
from __future__ import annotations

import shutil

import pytest

import esm
from esm.check.reference import explore
from esm.check.vectorised import explore_vectorised

SPIN = shutil.which("spin") and shutil.which("gcc")


def both_engines(system) -> tuple[int, int]:
    """(states, transitions) of the whole product, the same on both engines."""
    ref = explore(system, deadlock=False, properties=[])
    vec = explore_vectorised(system, deadlock=False, properties=[])
    assert ref.complete and vec.complete
    assert (ref.states, ref.transitions) == (vec.states, vec.transitions)
    assert ref.runtime_error is None and vec.runtime_error is None
    return ref.states, ref.transitions


def spin_agrees(system, tmp_path) -> None:
    if not SPIN:
        pytest.skip("needs spin and gcc")
    from test_export_promela import _agree

    _agree(system, tmp_path)


def refused(text: str) -> str:
    with pytest.raises(esm.SpecError) as caught:
        esm.loads(text, "t.esm")
    return caught.value.render()


# ---------------------------------------------------------------- per-member initial values

PER_MEMBER = """
shared slot[0..2] : 0..1 = [1, 0, 0]
esm P[i : 0..1] {
  activity s : {Wait, Go} = Wait
  data mine[0..1] : 0..3 = [i, 2]
  actions {
    Wait -> Go : [slot[i] = 1] { slot[i] := 0, slot[i + 1] := 1, mine[0] := mine[1] }
  }
}
system Ring = P[0] || P[1]
"""


def test_each_member_of_an_indexed_declaration_has_its_own_initial_value():
    system = esm.loads(PER_MEMBER).system()
    initial = dict(zip((v.qualname for v in system.variables), system.initial_state()))
    assert [initial[f"slot[{k}]"] for k in range(3)] == [1, 0, 0]
    assert [initial["P[0].mine[0]"], initial["P[1].mine[0]"], initial["P[1].mine[1]"]] == [0, 1, 2]
    # P[0] passes the slot on to P[1], which passes it to slot[2]: 3 states, 2 steps.
    assert both_engines(system) == (3, 2)


def test_per_member_initial_values_on_spin(tmp_path):
    spin_agrees(esm.loads(PER_MEMBER).system(), tmp_path)


@pytest.mark.parametrize("text, message", [
    ("shared a : 0..9 = [1, 0]", "a list of initial values is for an indexed declaration; `a` is one variable"),
    ("shared a[0..2] : 0..9 = [1, 0]", "`a[…]` declares 3 members but has 2 initial values"),
    ("shared a[0..1] : 0..9 = [1, 10]", "the initial value of a shared variable must be a constant of its type 0..9"),
], ids=["not-indexed", "too-few", "out-of-type"])
def test_a_wrong_list_of_initial_values_is_refused_at_it(text, message):
    shown = refused(text + "\nesm P { activity s : {A} = A }\nsystem S = P\n")
    assert message in shown and shown.count("error:") == 1


def test_two_indexes_are_given_row_by_row():
    system = esm.loads("shared a[0..1, 0..2] : 0..9 = [1, 2, 3, 4, 5, 6]\n"
                       "esm P { activity s : {A} = A }\nsystem S = P\n").system()
    initial = dict(zip((v.qualname for v in system.variables), system.initial_state()))
    assert initial["a[0, 2]"] == 3 and initial["a[1, 0]"] == 4


def test_a_queue_word_starts_a_longer_name():
    # `empty`, `full` and `len` are queue functions only as words of their own (BEEM's blocks
    # family has an activity `emptyhand`).
    system = esm.loads("esm P { activity s : {emptyhand, fullness, lens} = emptyhand\n"
                       " actions { emptyhand -> lens } }\nsystem S = P\n").system()
    assert both_engines(system) == (2, 1)


# ---------------------------------------------------------------- bitwise operators

BITWISE = ["&", "|", "^", "<<", ">>"]


@pytest.mark.parametrize("wide", [False, True], ids=["int64", "exact"])
@pytest.mark.parametrize("op", BITWISE)
def test_the_engines_compute_bitwise_operators_alike(op, wide):
    import numpy as np

    from esm.check.vector_eval import evaluate_many_checked
    from esm.lang.evaluate import EvalError, evaluate
    from esm.lang.model import Binary, Slot, Unary

    rows = np.array([(a, b) for a in range(-70, 71, 3) for b in range(-3, 70)], dtype=np.int64)
    bounds = [(-2**62, 2**62)] * 2 if wide else [(-70, 70), (-3, 69)]
    for expr in (Binary(op, Slot(0), Slot(1)), Unary("~", Binary(op, Slot(1), Slot(0)))):
        values, errors = evaluate_many_checked(expr, rows, bounds)
        for (a, b), value, error in zip(rows.tolist(), values.tolist(), errors.tolist()):
            try:
                expected = evaluate(expr, (a, b))
            except EvalError:
                assert error, (op, a, b)
            else:
                assert not error and value == expected, (op, a, b, value, expected)


@pytest.mark.parametrize("op", BITWISE + ["~"])
def test_the_interval_of_a_bitwise_operation_holds_its_values(op):
    from esm.lang.intervals import interval
    from esm.lang.model import Binary, Slot, Unary

    ranges = [(-9, -2), (-5, 6), (0, 0), (0, 13), (3, 40), (-40, -40)]
    for a in ranges:
        for b in ranges:
            expr = Unary("~", Slot(0)) if op == "~" else Binary(op, Slot(0), Slot(1))
            lo, hi = interval(expr, [a, b])
            for x in range(a[0], a[1] + 1):
                for y in range(b[0], b[1] + 1):
                    if op in ("<<", ">>") and not 0 <= y <= 63:
                        continue
                    value = ~x if op == "~" else eval(f"x {op} y")
                    assert lo <= value <= hi, (op, a, b, x, y)


@pytest.mark.parametrize("text, value", [
    ("x & 1 = 1", 1),            # tighter than a comparison, as in Python (C's `&` is looser)
    ("1 + 2 << 1 = 6", 1),       # looser than `+`
    ("6 | 1 ^ 3 & 2 = 7", 1),    # `|` looser than `^`, looser than `&`: 6 | (1 ^ (3 & 2))
    ("~x = -6", 1),
    ("-9 >> 1 = -5", 1),         # arithmetic: toward minus infinity
])
def test_bitwise_precedence_and_values(text, value):
    from esm.lang.evaluate import evaluate

    system = esm.loads(f"shared x : 0..7 = 5\nesm P {{ activity s : {{A}} = A }}\nsystem S = P\n"
                       f"property p : always ({text})\n").system()
    assert evaluate(system.properties[0].formula, system.initial_state()) == value


def test_constants_may_use_bitwise_operators():
    system = esm.loads("const N = 1 << 3\nconst M = N | 1\nshared a[0..M - N] : 0..N - 1 = ~(-8)\n"
                       "esm P { activity s : {A} = A }\nsystem S = P\n").system()
    assert [v.name for v in system.variables if v.kind == "shared"] == ["a[0]", "a[1]"]
    assert system.initial_state()[-1] == 7


@pytest.mark.parametrize("text, message", [
    ("x << 64 = 0", "shift count 64 is outside 0..63"),
    ("(x = 1) & true", "`&` needs an integer, not a boolean\n    property p : always ((x = 1) & true)\n"
                       "                          ^~~~~\n    hint: write `and` / `or`"),
    ("~(x = 1)", "`~` needs an integer, not a boolean"),
], ids=["long-shift", "boolean-and", "boolean-not"])
def test_a_bitwise_operator_is_for_integers(text, message):
    shown = refused(f"shared x : 0..7 = 5\nesm P {{ activity s : {{A}} = A }}\nsystem S = P\n"
                    f"property p : always ({text})\n")
    assert message in shown


SHIFTS = """
shared x : -8..255 = 1
shared n : -1..9 = 0
esm P {
  activity s : {A} = A
  actions {
    A -> A : [n < 9] { x := ((x << 1) | (x >> 3)) & 255 ^ n, n := n + 1 }
    A -> A : [n = 9] { x := ~x & 7, n := -1 }
    A -> A : [n = -1 and x >= 0] { x := x >> n }
  }
}
system S = P
"""


def test_a_negative_shift_count_is_a_run_time_error_on_both_engines():
    system = esm.loads(SHIFTS).system()
    ref = explore(system, deadlock=False, properties=[], stop_early=False)
    vec = explore_vectorised(system, deadlock=False, properties=[], stop_early=False)
    assert (ref.states, ref.transitions) == (vec.states, vec.transitions)
    assert "shift count -1 is outside 0..63" in ref.runtime_error.message
    assert vec.runtime_error is not None and vec.runtime_error.message == ref.runtime_error.message


def test_bitwise_operators_on_spin(tmp_path):
    spin_agrees(esm.loads(SHIFTS.replace("x >= 0", "x > 99")).system(), tmp_path)


# ---------------------------------------------------------------- guards reading activities

TURNS = """
const N = 3
esm P[i : 0..N-1] {
  activity s : {Wait, Work, Done} = if i = 0 then Work else Wait
  actions {
    Wait -> Work : [P[(i + N - 1) % N]@Done]
    Work -> Done
    Done -> Wait : [not P[(i + 1) % N]@Wait]
  }
}
system Ring = P[0] || P[1] || P[2]
property one_at_work : always count(P, Work) <= 1
"""


def _turns_by_hand(n: int = 3) -> tuple[int, int, bool]:
    """TURNS's states, steps and whether `one_at_work` holds, by a search written out here."""
    wait, work, done = range(3)
    start = (work,) + (wait,) * (n - 1)
    seen, frontier, steps = {start}, [start], 0
    while frontier:
        state = frontier.pop()
        for i, s in enumerate(state):
            to = {wait: work if state[(i + n - 1) % n] == done else None, work: done,
                  done: wait if state[(i + 1) % n] != wait else None}[s]
            if to is not None:
                steps += 1
                nxt = state[:i] + (to,) + state[i + 1:]
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append(nxt)
    return len(seen), steps, all(sum(s == work for s in state) <= 1 for state in seen)


def test_a_guard_may_read_another_machines_activity():
    system = esm.loads(TURNS).system()
    states, steps, holds = _turns_by_hand()
    assert both_engines(system) == (states, steps)
    assert esm.Spec("t", TURNS, {"Ring": system}).check().verdict("one_at_work").holds is holds


@pytest.mark.parametrize("order", ["A || B", "B || A"])
def test_reading_activities_with_partial_order_reduction_keeps_the_deadlock(order):
    # A may go only while B is Ready; B leaving Ready first strands A: a deadlock that a
    # reduction taking A's step alone at (Wait, Ready) would miss.
    text = ("esm A { activity s : {Wait, Done} = Wait\n actions { Wait -> Done : [B@Ready]\n Done -> Done } }\n"
            "esm B { activity s : {Idle, Ready, Gone} = Idle\n actions { Idle -> Ready\n Ready -> Gone } }\n"
            f"system S = {order}\n")
    spec = esm.loads(text)
    assert spec.check().exploration.deadlock is not None
    assert spec.check(por=True).exploration.deadlock is not None


def test_reading_activities_on_spin(tmp_path):
    spin_agrees(esm.loads(TURNS).system(), tmp_path)


@pytest.mark.parametrize("text, message", [
    ("system T = P[0]", "`P[0]` reads `P[2]@…`, but system `T` has no machine `P[2]`"),
    ("esm Q { activity s : {A} = A\n actions { A -> A : [R@A] } }", "unknown machine `R`"),
    ("esm Q { activity s : {A} = A\n actions { A -> A : [P[0]@Gone] } }", "`Gone` is not an activity of `P[0]`"),
], ids=["not-in-the-system", "unknown-machine", "unknown-activity"])
def test_a_guard_reading_a_machine_that_is_not_there_is_refused(text, message):
    assert message in refused(TURNS.replace("property one_at_work : always count(P, Work) <= 1\n", "") + text + "\n")


# ---------------------------------------------------------------- receiving into a member chosen at run time

FILLING = """
esm Sender {
  activity s : {A} = A
  data v : 0..3 = 1
  channels c
  actions { A -> A : [v < 3] c!v { v := v + 1 } }
}
esm Store {
  activity r : {W} = W
  data buf[0..2] : 0..3 = 0
  data n : 0..3 = 0
  data seen : 0..3 = 0
  channels c
  actions { W -> W : [n < 3] c?buf[n] { n := n + 1, seen := buf[n] } }
}
system Fill = Sender || Store
"""


def test_a_receive_stores_into_the_member_its_index_chooses_before_the_step():
    system = esm.loads(FILLING).system()
    assert both_engines(system) == (3, 2)
    graph = explore(system, deadlock=False, properties=[], keep_graph=True).graph
    last = dict(zip((v.qualname for v in system.variables), graph.states[-1]))
    # v = 1 went to buf[0], v = 2 to buf[1]; the update read the value just received.
    assert [last[f"Store.buf[{k}]"] for k in range(3)] == [1, 2, 0]
    assert (last["Store.n"], last["Store.seen"]) == (2, 2)


def test_a_receive_into_a_member_out_of_range_is_a_run_time_error():
    system = esm.loads(FILLING.replace("[n < 3] c?buf[n]", "c?buf[n]").replace("[v < 3]", "")
                       .replace("v := v + 1", "v := (v + 1) % 4")).system()
    ref = explore(system, deadlock=False, properties=[], stop_early=False)
    vec = explore_vectorised(system, deadlock=False, properties=[], stop_early=False)
    assert "index 3 is outside the range 0..2 of `Store.buf`" in ref.runtime_error.message
    assert (ref.states, ref.transitions) == (vec.states, vec.transitions)
    assert vec.runtime_error.message == ref.runtime_error.message


def test_a_fifo_receive_into_a_member_chosen_at_run_time():
    text = ("channel q : fifo 2\n" + FILLING.replace("channels c\n  actions { A -> A : [v < 3] c!v",
                                                     "channels q\n  actions { A -> A : [v < 3] q!v")
            .replace("channels c\n  actions { W -> W : [n < 3] c?buf[n]", "channels q\n  actions { W -> W : [n < 3] q?buf[n]"))
    system = esm.loads(text).system()
    states, _ = both_engines(system)
    final = explore(system, deadlock=False, properties=[], keep_graph=True).graph.states
    assert any(dict(zip((v.qualname for v in system.variables), s))["Store.buf[1]"] == 2 for s in final)
    assert states > 3  # the queue lets the sender run ahead


def test_a_receive_into_a_member_chosen_at_run_time_on_spin(tmp_path):
    spin_agrees(esm.loads(FILLING).system(), tmp_path)


def test_an_update_reading_an_array_at_a_run_time_index_sees_the_member_just_received():
    # `c?y[1] { z := y[k] }` with k = 1: z takes the value received (it was an internal error).
    text = ("esm S { activity s : {A} = A\n channels c\n actions { A -> A : c!2 } }\n"
            "esm R { activity r : {W} = W\n data y[0..2] : 0..3 = 0\n data k : 0..2 = 1\n"
            " data z : 0..3 = 0\n channels c\n actions { W -> W : c?y[1] { z := y[k] } } }\n"
            "system Sys = S || R\n")
    system = esm.loads(text).system()
    assert both_engines(system) == (2, 2)
    final = explore(system, deadlock=False, properties=[], keep_graph=True).graph.states[-1]
    assert dict(zip((v.qualname for v in system.variables), final))["R.z"] == 2
