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
