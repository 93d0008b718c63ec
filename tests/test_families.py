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
    assert d.message == "unknown machine `Leg[3]` in system `X`" and (d.pos.line, d.pos.column) == (11, 20)
    assert "add `Leg[3]` to `X`" in d.hint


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


# A token ring whose messages carry two fields: each member receives from its predecessor on an
# indexed channel, and a constant first field selects the message (`cmd[i]?(Clear, ahead)`).
RING_FAMILY = """
const N = 3
esm Node[i : 0..N-1] {
  activity s : {Idle, Busy} = if i = 0 then Busy else Idle
  data k : 0..2 = 0
  data v : 0..3 = 0
  channels c[i], c[(i + N - 1) % N]
  actions {
    Busy -> Idle : c[i]!(1, (v + 1) % 4)
    Idle -> Busy : c[(i + N - 1) % N]?(k, v)
  }
}
esm Boss {
  activity b : {On, Off} = On
  data gap : 0..3 = 0
  channels cmd[0..1]
  events Clear, Set
  actions {
    On -> Off : cmd[0]!(Clear, 2)
    Off -> On : cmd[1]!(Set, 1)
  }
}
esm Desk[i : 0..1] {
  activity d : {W, D} = W
  data ahead : 0..3 = 0
  channels cmd[i]
  events Clear, Set
  actions {
    W -> D : cmd[i]?(Clear, ahead)
    W -> D : cmd[i]?(Set, ahead)
    D -> W
  }
}
property bounded : always forall j in 0..N-1 : Node[j].k <= 1
property cleared : reachable Desk[0].ahead = 2
"""


def _written_out(n: int) -> str:
    """RING_FAMILY with every member written out by hand."""
    nodes = "".join(f"""
esm Node_{i} {{
  activity s : {{Idle, Busy}} = {'Busy' if i == 0 else 'Idle'}
  data k : 0..2 = 0
  data v : 0..3 = 0
  channels c_{i}, c_{(i + n - 1) % n}
  actions {{
    Busy -> Idle : c_{i}!(1, (v + 1) % 4)
    Idle -> Busy : c_{(i + n - 1) % n}?(k, v)
  }}
}}""" for i in range(n))
    desks = "".join(f"""
esm Desk_{i} {{
  activity d : {{W, D}} = W
  data ahead : 0..3 = 0
  channels cmd_{i}
  events Clear, Set
  actions {{
    W -> D : cmd_{i}?(Clear, ahead)
    W -> D : cmd_{i}?(Set, ahead)
    D -> W
  }}
}}""" for i in range(2))
    boss = """
esm Boss {
  activity b : {On, Off} = On
  data gap : 0..3 = 0
  channels cmd_0, cmd_1
  events Clear, Set
  actions {
    On -> Off : cmd_0!(Clear, 2)
    Off -> On : cmd_1!(Set, 1)
  }
}"""
    props = (f"\nproperty bounded : always {' and '.join(f'Node_{i}.k <= 1' for i in range(n))}"
             "\nproperty cleared : reachable Desk_0.ahead = 2\n")
    return nodes + boss + desks + props


def test_a_family_receives_several_fields_on_an_indexed_channel_as_written_out():
    family, flat = load(RING_FAMILY), load(_written_out(3))
    ours, theirs = explore(family.system(), stop_early=False), explore(flat.system(), stop_early=False)
    assert (ours.states, ours.transitions) == (theirs.states, theirs.transitions)
    for spec in (family, flat):
        result = spec.check()
        assert result.verdict("bounded").holds is True and result.verdict("cleared").holds is True
    labels = {a.op_text for m in family.system().machines for a in m.actions if a.op == "receive"}
    assert {"c[2]?(k, v)", "c[0]?(k, v)", "cmd[0]?(Clear, ahead)", "cmd[1]?(Set, ahead)"} <= labels
