"""One root error, not a cascade (issue 7, what a new user hit): each mistake below is reported
once, where it is, with a hint that names the real cause, and without the follow-on errors and
warnings that only come from it."""
from __future__ import annotations

from pathlib import Path

import pytest
from frontend_helpers import at

import esm
from esm.base.errors import SpecError

BIPED = (Path(__file__).resolve().parent.parent / "specs" / "biped.esm").read_text()


def diagnostics(src: str) -> list:
    with pytest.raises(SpecError) as info:
        esm.loads(src, "bad.esm")
    return info.value.diagnostics


def test_a_variable_of_the_wrong_type_is_one_error_not_a_cascade():
    src = BIPED.replace("data y_E : {S_E, T_E} = S_E", "data y_E : 0..3 = 0")
    (d,) = diagnostics(src)  # no "unknown variable `T_E`", no warnings about unmatched messages
    assert d.severity == "error" and (d.pos.line, d.pos.column) == at(src, "y_E = T_E")
    assert d.message.startswith("cannot compare `y_E`, an integer, with `T_E`, a value of {S_E, T_E}")
    lines = [at(src, "S_E -> S_E : m_E!x_E")[0], at(src, "T_E -> T_E : m_E!x_E")[0],
             at(src, "y_E = S_E")[0]]
    assert f"lines {lines[0]}, {lines[1]} and {lines[2]}" in d.message
    assert f"`y_E` is declared `0..3` on line {at(src, 'data y_E')[0]}" in d.hint


def test_an_enumeration_value_where_an_integer_is_expected_is_named_as_such():
    src = BIPED.replace("data y_E : {S_E, T_E} = S_E", "data y_E : 0..3 = S_E")
    errors = [d for d in diagnostics(src) if d.severity == "error"]
    assert (errors[0].pos.line, errors[0].pos.column) == at(src, "S_E\n  data y_D")
    assert "`S_E` is a value of {S_E, T_E}, not an integer" in errors[0].message
    assert len(errors) == 1


def test_an_unknown_machine_in_a_system_is_reported_without_follow_on_warnings():
    src = BIPED.replace("system Biped = P_E || P_D || CONTROLADOR", "system Biped = P_E || P_X || CONTROLADOR")
    (d,) = diagnostics(src)  # not six warnings about P_D's channels, nor `x_D` in the property
    assert d.severity == "error" and d.message == "unknown machine `P_X` in system `Biped`"
    assert (d.pos.line, d.pos.column) == at(src, "P_X")


def test_warnings_still_come_when_there_is_no_error():
    spec = esm.loads(BIPED.replace("    S_D -> T_D : c_D?alpha_D\n", ""))
    assert [w.message for w in spec.warnings] == [
        "send `c_D!alpha_D` in `CONTROLADOR` can never happen: no receive on `c_D` in system `Biped` "
        "matches it"]


@pytest.mark.parametrize("guard, name", [("x_D = S_D", "x_D"), ("P_D.x_D = S_D", "P_D.x_D")])
def test_a_guard_reading_another_machines_variable_says_so(guard, name):
    src = BIPED.replace("T_E -> S_E : beta_E", f"T_E -> S_E : [{guard}] beta_E")
    (d,) = [d for d in diagnostics(src) if d.severity == "error"]
    assert (d.pos.line, d.pos.column) == at(src, name)
    assert d.message == ("`x_D` belongs to `P_D`; a guard may read only its own machine's variables "
                         "and shared ones")
    assert "share it" in d.hint and "send it on a channel" in d.hint


def test_an_assignment_reading_another_machines_variable_says_so():
    src = BIPED.replace("L2 -> L1 : [y_E = T_E]", "L2 -> L1 : alpha_E[y_E : x_E]")
    (d,) = [d for d in diagnostics(src) if d.severity == "error"]
    assert (d.pos.line, d.pos.column) == at(src, "x_E]")
    assert d.message == ("`x_E` belongs to `P_E`; an action may read only its own machine's variables "
                         "and shared ones")


def test_receiving_a_constant_takes_only_that_value():
    """Part two (section 18): `m_E?S_E` is a receive that happens only when the value sent is S_E."""
    src = BIPED.replace("L1 -> L2 : m_E?y_E", "L1 -> L2 : m_E?S_E")
    system = esm.loads(src).system()
    receive = next(a for a in system.machine("CONTROLADOR").actions if a.op == "receive")
    assert [f.kind for f in receive.fields] == ["match"]


# ---------------------------------------------------------------- hints that name the real cause

TWO_MACHINES = """esm A {
  activity x : {P, Q} = P
  actions { P -> Q ; Q -> P }
}
esm B {
  activity y : {R} = R
  actions { R -> R }
}
"""


def where_and_what(src: str) -> list[tuple[tuple[int, int], str, str | None]]:
    return [((d.pos.line, d.pos.column), d.message, d.hint) for d in diagnostics(src)]


def test_a_syntax_error_does_not_hide_an_earlier_reserved_word():
    src = TWO_MACHINES.replace("activity x", "activity data").replace("R -> R", "R -> -> R")
    assert where_and_what(src) == [
        (at(src, "data"), "`data` is a reserved word", "choose another name"),
        (at(src, "-> R", 0), "unexpected `->`", "expected a name")]


def test_every_reserved_word_used_as_a_name_is_reported():
    src = TWO_MACHINES.replace("activity x", "activity data").replace("activity y", "activity if")
    assert [(w, m) for w, m, _ in where_and_what(src)] == [
        (at(src, "data"), "`data` is a reserved word"), (at(src, "if"), "`if` is a reserved word")]


@pytest.mark.parametrize("old, new, needle, message, hint", [
    ("activity x", "activty x", "activty", "unknown keyword `activty`", "did you mean `activity`?"),
    ("actions { R", "acions { R", "acions", "unknown keyword `acions`", "did you mean `actions`?"),
    ("", "property p : eventualy A@Q\n", "eventualy", "unknown word `eventualy`",
     "did you mean `eventually`?"),
    ("", "property p : alway A@P\n", "alway", "unknown word `alway`", "did you mean `always`?"),
    ("", "system S = A | B\n", "|", "unexpected character '|'", "joined by `||`: `system S = A || B`"),
    ("", "system S = A, B\n", ", B", "unexpected `,`", "joined by `||`"),
    ("", "property p : always A@P | B@R\n", "A@P |", "`|` needs an integer, not a boolean", "write `and` / `or`"),
    ("", "property p : E<> A@Q\n", "E<>", "`E<>` is UPPAAL's notation", "write `reachable P`"),
    ("", "property p : A[] (A@P or A@Q)\n", "A[]", "`A[]` is UPPAAL's notation", "write `always P`"),
    ("", "property p : A<> A@Q\n", "A<>", "`A<>` is UPPAAL's notation", "write `eventually P`"),
    ("", "property p : E [ ] A@Q\n", "E [ ]", "`E[]` is UPPAAL's notation", "esm has no `E[]`"),
])
def test_a_misspelt_or_foreign_word_is_named_with_what_was_meant(old, new, needle, message, hint):
    src = TWO_MACHINES.replace(old, new) if old else TWO_MACHINES + new
    ((pos, got, got_hint),) = where_and_what(src)
    assert (pos, got) == (at(src, needle), message) and hint in got_hint, got_hint


def test_a_missing_comma_is_suggested_only_where_a_comma_may_stand():
    src = TWO_MACHINES.replace("activity x", "zzz x")
    ((_, message, hint),) = where_and_what(src)
    assert message == "unexpected `zzz`" and "`,`" not in hint
    src = TWO_MACHINES.replace("actions { R -> R }", "events a b\n  actions { R -> R }")
    ((_, message, hint),) = where_and_what(src)
    assert message == "unexpected `b`" and hint.endswith("is a `,` missing?")


def test_a_family_over_an_empty_range_is_one_error_that_says_so():
    src = ("const N = 0\nesm F[i : 0..N-1] {\n  activity x : {P, Q} = P\n  actions { P -> Q }\n}\n"
           + TWO_MACHINES.split("esm B")[0].replace("esm A", "esm G")
           + "property p : always count(F, P) >= 0 and G@P\n")
    ((pos, message, hint),) = where_and_what(src)
    assert pos == at(src, "0..N-1") and message == "family `F` has no members: `i` ranges over 0..-1"
    assert hint == "a family has at least one member; for none, leave the family out of the system"


@pytest.mark.parametrize("kind, hint", [("0..N-1", "its upper bound, -1, is below its lower bound, 0"),
                                        ("3..1", "write 1..3?")])
def test_an_empty_range_says_why_it_is_empty(kind, hint):
    src = "const N = 0\n" + TWO_MACHINES.replace("activity y : {R} = R",
                                                 f"activity y : {{R}} = R\n  data d : {kind} = 0")
    (d,) = diagnostics(src)
    assert (d.message, d.hint) == (f"empty type {'0..-1' if 'N' in kind else '3..1'}", hint)


@pytest.mark.parametrize("guard, word, hint", [
    ("[for k in 0..1 : x = P]", "for", "in an expression, write `forall k in 0..N : …`"),
    ("[x = P -> forall k in 0..1 : x = Q]", "forall", "inside `and`, `or`, `->` or `not` needs parentheses"),
])
def test_a_loop_or_quantifier_where_it_cannot_stand_says_where_it_can(guard, word, hint):
    src = TWO_MACHINES.replace("P -> Q ;", f"P -> Q : {guard} ;")
    ((pos, message, got),) = where_and_what(src)
    assert (pos, message) == (at(src, word), f"`{word}` cannot stand here") and hint in got


@pytest.mark.parametrize("old, new, needle", [
    ("actions { R -> R }", "events nexts foo\n  actions { R -> R }", "foo"),  # a comma is missing
    ("", "property p : always count(i : A@P) > 0\n", ": A@P"),  # `in` is missing
])
def test_a_name_near_a_keyword_is_no_misspelling_where_the_keyword_cannot_stand(old, new, needle):
    src = TWO_MACHINES.replace(old, new) if old else TWO_MACHINES + new
    ((pos, message, hint),) = where_and_what(src)
    assert pos == at(src, needle) and message.startswith("unexpected") and "did you mean" not in hint


def test_every_mistake_found_while_reading_is_reported_in_one_run():
    src = TWO_MACHINES.replace("activity x", "activity data").replace(
        "activity y : {R} = R", "activity y : {R} = R\n  data n : 0..3 = maxx(1, 2)\n  data m : 0..3 = "
        + "9" * 90).replace("R -> R", "R -> R : [B.n@R]")
    assert [(w, m) for w, m, _ in where_and_what(src)] == [
        (at(src, "data :"), "`data` is a reserved word"), (at(src, "maxx"), "unknown function `maxx`"),
        (at(src, "9" * 90), "the number has 90 digits; numbers lie within ±2^256 (78 digits)"),
        (at(src, "B.n"), "expected a machine before `@`, not a variable")]
