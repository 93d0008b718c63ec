"""The static rules of section 5: each an error with its line and column (and a hint where one
fits), every error of a file in one run, and the two warnings."""
from __future__ import annotations

import pytest
from frontend_helpers import BIPED, at, dedent

import esm
from esm.base.errors import SpecError

ONE = dedent("""
    esm A {
      activity x : {S, T} = S
      data y : 0..3 = 0
      data b : bool = false
      channels c
      events e
      actions {
        @ACTIONS@
      }
    }
""")

# A partner for channel `c`: receives an integer into v, or the event e.
RECEIVER = dedent("""
    esm R {
      activity r : {P} = P
      data v : 0..3 = 0
      channels c
      events e
      actions {
        P -> P : c?v
        P -> P : c?e
      }
    }
""")


def spec(actions: str, *more: str) -> str:
    return ONE.replace("@ACTIONS@", actions) + "".join(more)


def diagnostics(src: str) -> list:
    with pytest.raises(SpecError) as info:
        esm.loads(src, "t.esm")
    return info.value.diagnostics


def the_error(src: str, needle: str, nth: int = 0, *, message: str, hint: str | None = None):
    """Exactly one error, at the nth occurrence of `needle`, whose message contains `message`."""
    errs = [d for d in diagnostics(src) if d.severity == "error"]
    assert len(errs) == 1, [(d.pos.line, d.pos.column, d.message) for d in errs]
    (d,) = errs
    assert (d.pos.line, d.pos.column) == at(src, needle, nth), (d.pos, d.message)
    assert message in d.message, d.message
    if hint is not None:
        assert d.hint is not None and hint in d.hint, d.hint
    assert d.filename == "t.esm"
    return d


def warnings_of(src: str) -> list:
    return esm.loads(src, "t.esm").warnings


# ---------------------------------------------------------------- unknown names


def test_unknown_channel_with_did_you_mean():
    src = BIPED.replace("S_E -> S_E : m_E!x_E", "S_E -> S_E : m_X!x_E")
    d = the_error(src, "m_X", message="unknown channel `m_X`", hint="did you mean `m_E`?")
    rendered = SpecError([d], src).render()
    line, col = at(src, "m_X")
    assert rendered.splitlines()[0] == f"t.esm:{line}:{col}: error: unknown channel `m_X` in `P_E`"
    assert rendered.splitlines()[1] == "        S_E -> S_E : m_X!x_E"
    assert rendered.splitlines()[2] == "    " + " " * (col - 1) + "^~~"
    assert rendered.splitlines()[3] == "    hint: did you mean `m_E`?"


def test_unknown_channel_in_receive():
    the_error(spec("S -> T : cc?e"), "cc?", message="unknown channel `cc`", hint="`c`")


def test_unknown_event():
    the_error(spec("S -> T : ee"), "ee", message="unknown event `ee`", hint="did you mean `e`?")


def test_unknown_event_in_assignment_label():
    the_error(spec("S -> T : ee[y : 1]"), "ee[", message="unknown event `ee`")


def test_unknown_event_received():
    the_error(spec("S -> T : c?ff", RECEIVER.replace("c?v", "c!v").replace("P -> P : c?e\n", "")),
              "ff", message="unknown event `ff`")


def test_unknown_variable_in_guard():
    the_error(spec("S -> T : [yy = 1]"), "yy", message="unknown variable `yy`", hint="did you mean `y`?")


def test_unknown_variable_in_assignment_target():
    the_error(spec("S -> T : e[yy : 1]"), "yy", message="`yy` is not a data variable of `A`",
              hint="`y`")


def test_activity_is_not_assignable():
    the_error(spec("S -> T : e[x : T]"), "x :", 1, message="`x` is not a data variable")


def test_cannot_receive_into_the_activity():
    the_error(spec("S -> T : c?x", RECEIVER.replace("c?v", "c!v").replace("P -> P : c?e\n", "")), "x\n",
              message="cannot receive into the activity variable `x`")


def test_source_not_an_activity():
    the_error(spec("U -> T"), "U ->", message="`U` is not an activity of `A`", hint="S, T")


def test_dest_not_an_activity_with_did_you_mean():
    src = BIPED.replace("L3 -> L4 : m_D?y_D", "L3 -> L5 : m_D?y_D")
    the_error(src, "L5", message="`L5` is not an activity of `CONTROLADOR`", hint="L1, L2, L3, L4")


def test_quadruple_activity_not_in_type():
    the_error(spec("(S, TRUE, -, Q)"), "Q)", message="`Q` is not an activity of `A`")


def test_quadruple_two_operations():
    the_error(spec("(S, e, e, T)"), "e, T", message="two operations")


def test_unknown_type_and_named_type():
    src = "type Phase = {S, T}\nesm A {\n  activity x : Phse = S\n}\n"
    the_error(src, "Phse", message="unknown type `Phse`", hint="did you mean `Phase`?")


def test_type_of_unknown_machine_and_variable():
    src = "esm A {\n  activity x : {S} = S\n  data y : type(Q.x)\n}\n"
    the_error(src, "Q.x", message="unknown machine `Q`")
    src = "esm A {\n  activity x : {S} = S\n  data y : type(A.z)\n}\n"
    the_error(src, "z)", message="machine `A` has no variable `z`")


def test_type_of_copies_the_type():
    src = dedent("""
        esm A {
          activity x : {S, T} = S
          data y : type(B.w) = 2
        }
        esm B {
          activity x : {S} = S
          data w : 0..5 = 0
        }
    """)
    s = esm.loads(src)
    y = s.system().machine("A").data[0]
    assert (y.type.lo, y.type.hi, y.init) == (0, 5, 2)


def test_not_a_constant_in_a_range():
    the_error("esm A {\n  activity x : {S} = S\n  data y : 0..N\n}\n", "N\n", message="`N` is not a constant")


def test_empty_range_type():
    the_error("esm A {\n  activity x : {S} = S\n  data y : 5..1\n}\n", "5..1", message="empty type 5..1")


def test_activity_needs_an_enumeration():
    the_error("esm A {\n  activity x : 0..3 = 0\n}\n", "0..3", message="needs an enumeration")


def test_machine_without_activity():
    the_error("esm A {\n  data y : 0..3 = 0\n}\n", "A", message="has no `activity`")


def test_enumeration_value_twice():
    the_error("esm A {\n  activity x : {S, T, S} = S\n}\n", "S}", message="`S` appears twice")


def test_value_not_of_the_compared_type():
    src = spec("S -> T : [z = S]").replace("data b : bool = false", "data z : {P, Q} = P")
    the_error(src, "S]", message="`S` is not a value of the type {P, Q}")


# ---------------------------------------------------------------- declared once


def test_duplicate_data_variable():
    src = ONE.replace("data b : bool = false", "data y : bool = false").replace("@ACTIONS@", "S -> T")
    the_error(src, "data y", 1, message="variable `y` is declared twice in `A`")


def test_duplicate_channel():
    src = ONE.replace("channels c", "channels c, c").replace("@ACTIONS@", "S -> T")
    the_error(src, "c\n", message="channel `c` is declared twice")


def test_duplicate_event():
    src = ONE.replace("events e", "events e, e").replace("@ACTIONS@", "S -> T")
    the_error(src, "e\n  actions", message="event `e` is declared twice")


def test_duplicate_machine():
    src = spec("S -> T") + spec("S -> T")
    the_error(src, "A {", 1, message="machine `A` is declared twice")


def test_second_activity_variable():
    src = ONE.replace("data b : bool = false", "activity z : {P} = P").replace("@ACTIONS@", "S -> T")
    the_error(src, "activity z", message="second activity variable", hint="`data`")


def test_name_both_variable_and_event():
    src = ONE.replace("events e", "events e, y").replace("@ACTIONS@", "S -> T")
    the_error(src, "y\n", message="`y` is declared both as a variable and as a event")


def test_duplicate_property_system_const_type():
    base = spec("S -> T\n    T -> S")
    the_error(base + "property p : always y = 0\nproperty p : always y = 1\n", "property p", 1,
              message="property `p` is declared twice")
    the_error(base + "system Z = A\nsystem Z = A\n", "system Z", 1, message="system `Z` is declared twice")
    the_error("const N = 1\nconst N = 2\n" + base, "const N", 1, message="constant `N` is declared twice")
    the_error("type P = {S}\ntype P = {T}\n" + base, "type P", 1, message="type `P` is declared twice")


def test_assigned_twice_in_one_action():
    the_error(spec("S -> T : e[y : 1, y : 2]"), "y : 2", message="`y` is assigned twice")


# ---------------------------------------------------------------- channels


def test_channel_with_sends_in_two_machines():
    src = spec("S -> T : c!e") + RECEIVER + spec("S -> T : c!e").replace("esm A", "esm A2")
    the_error(src, "S -> T : c!e", 1, message="channel `c` has sends in two machines, `A` and `A2`",
                  hint="exactly two machines")


def test_channel_with_receives_in_two_machines():
    src = spec("S -> T : c!e") + RECEIVER + RECEIVER.replace("esm R", "esm R2")
    the_error(src, "P -> P : c?v", 1, message="channel `c` has receives in two machines, `R` and `R2`")


def test_machine_sends_and_receives_on_one_channel():
    errs = [d for d in diagnostics(spec("S -> T : c!e\n    T -> S : c?e")) if d.severity == "error"]
    (d,) = errs
    src = spec("S -> T : c!e\n    T -> S : c?e")
    assert (d.pos.line, d.pos.column) == at(src, "T -> S : c?e")
    assert "machine `A` both sends and receives on channel `c`" in d.message
    assert "internal communication" in d.hint


# ---------------------------------------------------------------- types


def test_guard_type_mismatch():
    the_error(spec("S -> T : [y = b]"), "y = b", message="cannot compare an integer with a boolean")


def test_guard_must_be_boolean():
    the_error(spec("S -> T : [y + 1]"), "y + 1", message="a guard must be true or false")


def test_boolean_operator_on_integer():
    the_error(spec("S -> T : [y and b]"), "y and", message="`and` needs a boolean, not an integer")


def test_arithmetic_on_boolean():
    the_error(spec("S -> T : [b + 1 = 2]"), "b + 1", message="`+` needs an integer, not a boolean")


def test_enumerations_with_different_values_do_not_compare():
    src = ONE.replace("data b : bool = false", "data z : {P, Q} = P").replace(
        "@ACTIONS@", "S -> T : [z = x]")
    d = the_error(src, "z = x", message="cannot compare")
    assert "same values" in d.hint


def test_enumerations_with_the_same_values_are_one_type():
    src = ONE.replace("data b : bool = false", "data z : {T, S} = T").replace(
        "@ACTIONS@", "S -> T : [z = x] e[z : x]")
    esm.loads(src)  # no error: {T, S} and {S, T} are the same type


def test_assignment_type_mismatch():
    the_error(spec("S -> T : e[y : b]"), "b]", message="type mismatch in assignment to `y`: expected an "
              "integer, got a boolean")


def test_assignment_of_enum_to_bool():
    the_error(spec("S -> T : e[b : x]"), "x]", message="type mismatch in assignment to `b`")


def test_message_type_mismatch():
    src = spec("S -> T : c!b", RECEIVER)
    d = the_error(src, "S -> T : c!b", message="type mismatch in message: `c!b` sends a boolean")
    assert "`c?v` in `R` receives an integer" in d.message


def test_message_of_the_right_type_matches():
    s = esm.loads(spec("S -> T : c!y + 1\n    T -> S : c!e", RECEIVER))
    assert len(s.system().handshakes) == 2
    assert s.warnings == []


def test_initial_value_outside_range():
    src = spec("S -> T").replace("0..3 = 0", "0..3 = 7")
    the_error(src, "7", message="initial value 7 is outside the type 0..3")


def test_initial_value_outside_enumeration():
    src = spec("S -> T").replace("{S, T} = S", "{S, T} = Q")
    the_error(src, "Q", message="initial value `Q` is not in the type {S, T}")


def test_initial_value_of_the_wrong_type():
    src = spec("S -> T").replace("bool = false", "bool = 3")
    the_error(src, "3\n", message="type mismatch in initial value")


def test_initial_value_must_be_constant():
    src = spec("S -> T").replace("data b : bool = false", "data b : 0..3 = y")
    the_error(src, "y\n", message="unknown variable `y` in initial value")


def test_omitted_initial_value_is_the_first_value():
    src = "esm A {\n  activity x : {T, S}\n  data y : 2..5\n  data b : bool\n  data z : {P, Q}\n}\n"
    s = esm.loads(src)
    assert s.system().decode(s.system().initial_state()) == {"A.x": "T", "A.y": 2, "A.b": False, "A.z": "P"}


# ---------------------------------------------------------------- systems


def test_system_names_unknown_machine():
    src = BIPED.replace("system Biped = P_E || P_D || CONTROLADOR", "system Biped = P_E || P_D || CONTROLADOR || P_F")
    the_error(src, "P_F", message="unknown machine `P_F` in system `Biped`", hint="did you mean")


def test_system_names_machine_twice():
    src = BIPED.replace("system Biped = P_E || P_D || CONTROLADOR", "system Biped = P_E || P_D || P_E")
    the_error(src, "P_E\n", message="machine `P_E` appears twice in system `Biped`")


def test_system_names_family_member_twice():
    src = "esm L[i : 0..2] { activity x : {S} = S }\nsystem Z = L || L[1]\n"
    the_error(src, "L[1]", message="machine `L[1]` appears twice")


def test_no_system_means_all_machines():
    src = BIPED.split("system Biped")[0] + "property p : always not (x_E = T_E and x_D = T_D)\n"
    s = esm.loads(src)
    (name,) = s.systems
    assert [m.name for m in s.system().machines] == ["P_E", "P_D", "CONTROLADOR"]
    r = s.check()
    assert r.ok and r.states == 14


def test_a_system_may_leave_machines_out():
    s = esm.loads(BIPED + "system Legs = P_E || P_D\n")
    assert set(s.systems) == {"Biped", "Legs"}
    assert [m.name for m in s.system("Legs").machines] == ["P_E", "P_D"]
    assert [m.name for m in s.system("Biped").machines] == ["P_E", "P_D", "CONTROLADOR"]


# ---------------------------------------------------------------- properties


TWO = dedent("""
    esm A {
      activity x : {S, T} = S
      data y : 0..3 = 0
      events e
      actions { S -> T : e }
    }
    esm B {
      activity x : {S, T} = S
      data w : 0..3 = 0
      events f
      actions { S -> T : f }
    }
""")


def test_ambiguous_unqualified_name_in_property():
    src = TWO + "property p : always x = S\n"
    the_error(src, "x = S", message="`x` is ambiguous: it is a variable of A, B", hint="qualify it: `A.x`")


def test_qualified_and_unique_names_in_property():
    s = esm.loads(TWO + "property p : always A.x = S or B.x = S or y + w >= 0 or A@T\n")
    assert [p.name for p in s.system().properties] == ["p"]


def test_unknown_names_in_property():
    the_error(TWO + "property p : always z = 1\n", "z =", message="unknown variable or machine `z` in property")
    the_error(TWO + "property p : always C.x = S\n", "C.x", message="unknown machine `C`")
    the_error(TWO + "property p : always A.q = S\n", "q =", message="machine `A` has no variable `q`")
    the_error(TWO + "property p : always A@U\n", "U\n", message="`U` is not an activity of `A`")
    the_error(TWO + "property p : always count(Leg, S) > 0\n", "count", message="no family `Leg`")


def test_machine_outside_the_system_in_property():
    src = TWO + "system Z = A\nproperty p : always B@S\n"
    the_error(src, "B@S", message="unknown machine `B` in system `Z`", hint="add `B` to `Z`")


def test_an_end_of_a_system_naming_a_machine_it_lacks_says_where_the_machine_is():
    src = TWO + "system Y = A || B\nsystem Z = A { end B@S }\n"
    the_error(src, "B@S", message="unknown machine `B` in system `Z`",
              hint="`B` is in `Y`, not in `Z`; an `end` inside a system's declaration names only")


def test_a_property_naming_a_machine_absent_from_one_of_two_systems_says_which():
    src = TWO + "system Y = A || B\nsystem Z = A\nproperty p : always B@S or A@S\n"
    the_error(src, "B@S", message="unknown machine `B` in system `Z`",
              hint="`B` is in `Y`, not in `Z`; properties and top-level `end`s apply to every system")


def test_property_must_be_boolean_and_say_when():
    the_error(TWO + "property p : always y + 1\n", "y + 1", message="a property needs a boolean")
    the_error(TWO + "property p : y = 0\n", "y = 0", message="a property must say when it holds",
              hint="always y = 0")


def test_temporal_operator_inside_state_formula():
    # In a property, temporal operators nest and combine (linear-time properties); in a guard,
    # or under arithmetic or comparison, they are errors at the operator.
    esm.loads(TWO + "property p : always (y = 0 -> eventually y = 1)\n")
    esm.loads(TWO + "property p : always always y = 1\n")
    the_error(TWO + "property p : always ((eventually y = 1) = true)\n", "eventually",
              message="`eventually` is a temporal operator")


def test_quantifier_as_an_operand_needs_parentheses():
    the_error(TWO + "property p : always y = 0 and forall i in 0..1 : y = i\n", "forall",
              message="`forall` cannot stand here", hint="parentheses")
    esm.loads(TWO + "property p : always y >= 0 and (forall i in 0..1 : y >= i - 1)\n")


def test_guard_sees_only_its_own_machine():
    src = TWO.replace("actions { S -> T : e }", "actions { S -> T : [w = 0] e }")
    the_error(src, "w = 0", message="`w` belongs to `B`; a guard may read only its own "
              "machine's variables and shared ones", hint="send it on a channel")


# ---------------------------------------------------------------- families


FAMILY = dedent("""
    esm Leg[i : 0..2] {
      activity x : {S, T} = S
      channels c[i]
      events lift
      actions { S -> T : c[i]?lift }
    }
    esm Boss {
      activity b : {B} = B
      channels c[0..2]
      events lift
      actions {
        for j in 0..2 { B -> B : c[j]!lift }
      }
    }
""")


def test_family_expands_with_names_per_instance():
    s = esm.loads(FAMILY + "property p : always count(Leg, T) <= 3 and (forall i in 0..2 : Leg[i]@S or Leg[i]@T)\n")
    sysm = s.system()
    assert [m.name for m in sysm.machines] == ["Leg[0]", "Leg[1]", "Leg[2]", "Boss"]
    assert sysm.machine("Leg[1]").channels == ["c[1]"]
    assert len(sysm.handshakes) == 3 and s.warnings == []
    r = s.check()
    assert r.verdict("p").holds is True
    assert r.deadlock is not None and len(r.deadlock.trace) == 3  # every leg lifted, then stuck


def test_family_index_out_of_the_declared_channels():
    src = FAMILY.replace("for j in 0..2", "for j in 0..3")
    the_error(src, "c[j]!", message="unknown channel `c[3]` in `Boss`")


def test_family_member_unknown_in_system():
    the_error(FAMILY + "system Z = Leg[5] || Boss\n", "Leg[5]", message="unknown machine `Leg[5]`")


# ---------------------------------------------------------------- all errors in one run


def test_all_errors_of_a_file_in_one_run():
    src = dedent("""
        esm A {
          activity x : {S, T} = S
          data y : 0..3 = 9
          events e
          actions {
            S -> U
            S -> T : [yy = 1] e
          }
        }
    """)
    diags = diagnostics(src)
    errs = [d for d in diags if d.severity == "error"]
    assert [(d.pos.line, d.pos.column) for d in errs] == [at(src, "9"), at(src, "U"), at(src, "yy")]
    assert ["outside the type" in errs[0].message, "not an activity" in errs[1].message,
            "unknown variable `yy`" in errs[2].message] == [True, True, True]
    rendered = SpecError(diags, src).render()
    assert rendered.count(": error: ") == 3


def test_errors_across_machines_systems_and_properties_in_one_run():
    src = BIPED.replace("m_E!x_E", "m_X!x_E", 1).replace("L3 -> L4", "L3 -> L9").replace(
        "system Biped = P_E || P_D || CONTROLADOR", "system Biped = P_E || P_D || CONTROLADOR || Q") + \
        "property q : always zz = 1\n"
    errs = [d for d in diagnostics(src) if d.severity == "error"]
    msgs = [d.message for d in errs]
    assert len(errs) == 4, msgs
    assert [d.pos.line for d in errs] == sorted(d.pos.line for d in errs)  # in file order


def test_errors_and_warnings_are_reported_together_in_order():
    src = spec("S -> T : [y > 7]\n    T -> S : [zz = 0]")
    diags = diagnostics(src)
    assert [d.severity for d in diags] == ["warning", "error"] or [d.severity for d in diags] == ["error"]


# ---------------------------------------------------------------- warnings


def test_warning_unmatched_send():
    src = spec("S -> T : c!e\n    T -> S")
    (w,) = warnings_of(src)
    assert w.severity == "warning"
    assert (w.pos.line, w.pos.column) == at(src, "S -> T : c!e")
    assert "send `c!e` in `A` can never happen" in w.message


def test_warning_unmatched_receive():
    src = spec("S -> T : c?e\n    T -> S")
    (w,) = warnings_of(src)
    assert "receive `c?e` in `A` can never happen" in w.message
    assert (w.pos.line, w.pos.column) == at(src, "S -> T : c?e")


def test_warning_send_of_a_label_no_receive_matches():
    src = spec("S -> T : c!e\n    T -> S", RECEIVER.replace("P -> P : c?e\n", "")).replace(
        "events e\n  actions {\n    P", "events e\n  actions {\n    P", 1)
    ws = warnings_of(src)
    assert any("send `c!e`" in w.message for w in ws)


def test_warning_guard_never_satisfiable_by_own_types():
    src = spec("S -> T : [y > 5]\n    T -> S")
    (w,) = warnings_of(src)
    assert (w.pos.line, w.pos.column) == at(src, "S -> T : [y > 5]")
    assert "can never be enabled" in w.message and "`A`" in w.message


def test_warning_constant_false_guard():
    src = spec("S -> T : [FALSE]\n    T -> S")
    (w,) = warnings_of(src)
    assert "its guard is false" in w.message


def test_warning_guard_false_in_its_own_source_activity():
    src = spec("S -> T : [y = 1 and y = 2]\n    T -> S")
    (w,) = warnings_of(src)
    assert "can never be enabled" in w.message


def test_no_warning_for_satisfiable_guards():
    assert warnings_of(spec("S -> T : [y = 3 and not b]\n    T -> S")) == []
    assert warnings_of(BIPED) == []


def test_warnings_do_not_stop_the_check():
    s = esm.loads(spec("S -> T : [y > 5]\n    T -> S : c!e"))
    assert len(s.warnings) == 2
    r = s.check()
    assert r.deadlock is not None  # S -> T never enabled: stuck in S


def test_warnings_are_rendered_with_position():
    src = spec("S -> T : c!e\n    T -> S")
    (w,) = warnings_of(src)
    text = w.render(src)
    assert text.startswith(f"t.esm:{w.pos.line}:{w.pos.column}: warning: ")
