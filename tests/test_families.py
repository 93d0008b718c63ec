"""Families of machines (section 8): members, subsets, indexed names, properties over families."""
from __future__ import annotations

import textwrap

import pytest

import esm
from esm.base.errors import SpecError
from esm.check.reference import explore


def load(text: str):
    return esm.loads(textwrap.dedent(text).lstrip("\n"), "fam.esm")


LEGS = """
const N = 4
esm Leg[i : 0..N-1] {
  activity x : {S, T} = S
  events alpha[i], beta[i]
  actions {
    S -> T : alpha[i]
    T -> S : beta[i]
  }
}
"""


@pytest.mark.parametrize("part,members", [
    ("Leg", ["Leg[0]", "Leg[1]", "Leg[2]", "Leg[3]"]),
    ("Leg[0..2]", ["Leg[0]", "Leg[1]", "Leg[2]"]),
    ("Leg[1] || Leg[3]", ["Leg[1]", "Leg[3]"]),
])
def test_a_system_takes_a_family_or_a_subset(part, members):
    spec = load(LEGS + f"system X = {part}\nproperty p : always count(Leg, T) <= 2\n")
    system = spec.system()
    assert [m.name for m in system.machines] == members
    r = explore(system, stop_early=False)
    assert r.states == 2 ** len(members)
    assert spec.check().verdict("p").holds is (len(members) <= 2)


def test_a_property_naming_a_member_outside_the_system_is_an_error():
    with pytest.raises(SpecError) as info:
        load(LEGS + "system X = Leg[0..2]\nproperty p : never Leg[3]@T\n")
    [d] = info.value.diagnostics
    assert d.message == "unknown machine `Leg[3]`" and (d.pos.line, d.pos.column) == (11, 20)
    assert "not part of this system" in d.hint


def test_qualified_names_of_members_and_indexed_variables():
    spec = load("""
        esm Leg[i : 0..1] {
          activity x : {S, T} = S
          channels m[i]
          actions { S -> T ; T -> S ; S -> S : m[i]!x ; T -> T : m[i]!x }
        }
        esm C {
          activity k : {A, B} = A
          data y[0..1] : type(Leg[0].x) = S
          channels m[0..1]
          actions {
            for j in 0..1 { A -> B : m[j]?y[j] }
            B -> A
          }
        }
        property both : never (C.y[0] = T and C.y[1] = T)
        property seen : always Leg[1].x = S or C.y[1] = S or Leg[1]@T
        """)
    system = spec.system()
    assert [v.qualname for v in system.variables] == ["Leg[0].x", "Leg[1].x", "C.k", "C.y[0]", "C.y[1]"]
    result = spec.check()
    assert result.verdict("seen").holds is True
    trace = result.verdict("both").violation.trace
    last = system.decode(trace.states[-1])
    assert last["C.y[0]"] == last["C.y[1]"] == "T"


def test_two_dimensional_family_and_index_dependent_initial_values():
    spec = load("""
        esm Cell[r : 0..1, c : 0..2] {
          activity g : {Off, On} = Off
          data v : 0..5 = 3*r + c
          events flip[r, c]
          actions { Off -> On : flip[r, c] ; On -> Off : flip[r, c] }
        }
        property ids : always forall r in 0..1 : forall c in 0..2 : Cell[r, c].v = 3*r + c
        property some : always count(Cell, On) <= 6
        """)
    system = spec.system()
    assert [m.name for m in system.machines] == [f"Cell[{r}, {c}]" for r in range(2) for c in range(3)]
    assert system.machine("Cell[1, 2]").index == (1, 2)
    result = spec.check()
    assert result.ok and result.states == 64 and result.transitions == 64 * 6


def test_negative_index_from_modulo_gets_a_hint():
    with pytest.raises(SpecError) as info:
        load("""
            const N = 3
            esm Leg[i : 0..N-1] {
              activity x : {S, T} = S
              events alpha[0..N-1]
              actions { S -> T : alpha[(i-1)%N] ; T -> S : alpha[i] }
            }
            """)
    [d] = info.value.diagnostics
    assert d.message == "unknown event `alpha[-1]` in `Leg[0]`"
    assert (d.pos.line, d.pos.column) == (5, 22)
    assert "(i+N-1)%N" in d.hint


def test_count_of_an_activity_that_some_member_lacks_is_an_error():
    with pytest.raises(SpecError) as info:
        load("""
            esm F[i : 0..1] {
              activity h : {Free, By[i]} = Free
              events e
              actions { Free -> By[i] : e ; By[i] -> Free : e }
            }
            property p : always count(F, By[0]) <= 1
            """)
    [d] = info.value.diagnostics
    assert d.message == "`By[0]` is not an activity of `F[1]`"


@pytest.mark.parametrize("text,var,at", [
    (LEGS.replace("S -> T : alpha[i]", "for i in 0..1 { S -> T : alpha[i] }"), "i", (6, 5)),
    (LEGS + "property p : always forall N in 0..1 : Leg[N]@S\n", "N", (10, 21)),
    (LEGS + "property p : always forall j in 0..1 : exists j in 0..1 : Leg[j]@S\n", "j", (10, 40)),
])
def test_a_for_or_quantifier_variable_may_not_hide_an_index_or_a_constant(text, var, at):
    with pytest.raises(SpecError) as info:
        load(text)
    [d] = info.value.diagnostics
    assert d.message.startswith(f"`{var}` already names a constant or an index here")
    assert (d.pos.line, d.pos.column) == at


def test_a_family_members_warnings_at_one_position_are_one_warning():
    spec = esm.loads("""
    esm Leg[i : 0..3] {
      activity x : {S, T} = S
      channels m[i]
      events go
      actions { S -> T : m[i]!go }
    }
    """, "w.esm")
    assert len(spec.warnings) == 1
    (w,) = spec.warnings
    assert (w.pos.line, w.pos.column) == (6, 17)
    assert "`m[0]!go` in `Leg[0]`" in w.message and "and 3 more from this line" in w.message
