"""Part two, sections 13 and 14: `if … then … else`, `min`, `max`, `abs`, run-time indexes,
families (index-dependent initial values, folded guards, empty ranges) and `reachable`: their
static errors (file:line:column and a hint), their semantics in both engines, and the CLI."""
from __future__ import annotations

import json

import pytest
from frontend_helpers import dedent
from test_static import the_error
from test_vexplore import summary

import esm
from esm.check.reference import explore
from esm.check.vectorised import explore_vectorised
from esm.cli import main

ARRAY = dedent("""
    esm A {
      activity x : {P, Q} = P
      data y[0..3] : 0..2 = 0
      data k : 0..4 = 0
      data n : -3..3 = 0
      data b : bool = false
      events ev
      actions {
        @ACTIONS@
      }
    }
""")


def machine(actions: str, *more: str) -> str:
    return ARRAY.replace("@ACTIONS@", actions) + "".join(more)


def one_state(expr: str, **values) -> int:
    """The value of `expr` assigned to n, from the state `values` (a one-step run)."""
    data = "".join(f"  data {k} : -9..9 = {v}\n" for k, v in values.items())
    src = (f"esm A {{\n  activity x : {{P, Q}} = P\n  data n : -99..99 = 0\n{data}  events ev\n"
           f"  actions {{\n    P -> Q : ev[n : {expr}]\n  }}\n}}\n")
    system = esm.loads(src).system()
    ex = explore(system, stop_early=False, keep_graph=True)
    (_, _, j), = ex.graph.edges
    return system.decode(ex.graph.states[j])["A.n"]


# ---------------------------------------------------------------- values


@pytest.mark.parametrize("expr, values, want", [
    ("if a < b then a else b", {"a": 2, "b": -1}, -1),
    ("if a = 2 then 10 else 20", {"a": 2}, 10),
    ("min(a, b) + max(a, b)", {"a": 4, "b": -7}, -3),
    ("abs(a - b)", {"a": -4, "b": 5}, 9),
    ("abs(-a)", {"a": 3}, 3),
    ("if a > 0 then 1 else if a < 0 then -1 else 0", {"a": -5}, -1),
    ("3 + if a > 0 then 1 else 2", {"a": 1}, 4),  # the else branch extends to the right
    ("max(min(a, 5), -5) * 2", {"a": 8}, 10),
])
def test_values_of_the_new_expressions(expr, values, want):
    assert one_state(expr, **values) == want


def test_the_branch_not_chosen_is_not_evaluated():
    assert one_state("if a = 0 then 0 else 6 / a", a=0) == 0
    system = esm.loads(machine("P -> Q : [if n = 0 then true else 6 / n > 1]")).system()
    assert explore(system).runtime_error is None


def test_an_enumeration_if_takes_its_type_from_the_other_side():
    src = dedent("""
        esm A {
          activity x : {P, Q} = P
          data c : {Red, Green} = Red
          data t : 0..3 = 0
          events ev
          actions {
            P -> Q : ev[c : if t = 0 then Green else Red]
            Q -> P : [(if t > 2 then Red else c) = Green] ev[t : 1]
          }
        }
    """)
    ex = explore(esm.loads(src).system(), stop_early=False)
    assert ex.states == 4 and ex.runtime_error is None


# ---------------------------------------------------------------- static errors


def test_branches_of_different_types():
    src = machine("P -> Q : ev[n : if b then 1 else true]")
    the_error(src, "if b then 1 else true", message="the branches of `if` have different types: "
              "an integer after `then`, a boolean after `else`", hint="must have one type")


def test_the_condition_of_if_is_a_boolean():
    the_error(machine("P -> Q : ev[n : if n then 1 else 2]"), "n then", message="the condition of "
              "`if` needs a boolean")


def test_min_needs_integers():
    the_error(machine("P -> Q : ev[n : min(b, 1)]"), "b, 1", message="`min` needs an integer")


def test_an_index_known_at_run_time_needs_an_indexed_variable():
    src = machine("P -> Q : ev[n : n[k]]")
    the_error(src, "n[k]", message="`n` is a variable that is not indexed: it cannot take an index "
              "known only at run time", hint="declare it indexed, `data n[0..N] : …`")


def test_an_unknown_array_with_a_run_time_index():
    the_error(machine("P -> Q : [z[k] = 1]"), "z[k]", message="`z` is not an indexed variable")


def test_a_run_time_index_is_one_dimensional():
    the_error(machine("P -> Q : [y[k, 1] = 1]"), "y[k, 1]", message="has 2 indexes",
              hint="one-dimensional")


def test_a_run_time_index_is_an_integer():
    the_error(machine("P -> Q : [y[b] = 1]"), "b]", message="an index needs an integer")


def test_an_assignment_to_a_run_time_member_has_its_type():
    the_error(machine("P -> Q : ev[y[k] : true]"), "true", message="type mismatch in assignment "
              "to `y[…]`: expected an integer, got a boolean")


@pytest.mark.parametrize("word", ["if", "reachable", "then", "else"])
def test_the_new_words_are_reserved(word):
    the_error(machine("P -> Q").replace("data b :", f"data {word} :"), word,
              message=f"`{word}` is a reserved word")


# Lamport's bakery as BEEM writes it names a variable `max`: a function's name is a name except
# where a call follows it.
BAKERY_NAMES = dedent("""
    channel len : fifo 1
    esm A {
      activity x : {P, Q} = P
      data max, min, abs, count : 0..3 = 0
      events own
      actions {
        P -> Q : [max < 3 and min = 0] own[max : max(max + 1, abs(min - 2))]
        Q -> P : len!max { count := min(count + 1, 3), abs := max }
      }
    }
    esm B {
      activity y : {R} = R
      data got : 0..3 = 0
      actions { R -> R : [not empty(len) and len(len) = 1] len?got }
    }
    property bounded : always max <= 3 and count <= 3 and abs = max or A@Q
    property counted : reachable count = 2 and max = 3 and B.got = 3
""")


def test_function_names_are_names_where_no_call_follows():
    result = esm.loads(BAKERY_NAMES, "t.esm").check()
    assert result.verdict("bounded").holds is True
    assert result.verdict("counted").holds is True


def test_in_and_broadcast_are_names_where_their_constructs_do_not_stand():
    src = dedent("""
        broadcast go
        esm A {
          activity x : {P, Q} = P
          data in, broadcast : 0..3 = 0
          channels go
          actions {
            P -> Q : [in < 3] go!in { broadcast := in + 1 }
            Q -> P : { in := broadcast }
          }
        }
        fair weak
        broadcast bye
        esm B {
          activity y : {R} = R
          data got : 0..3 = 0
          channels go
          actions { for in in 0..0 { R -> R : go?got } }
        }
        property p : always forall in in 0..3 : A.in >= 0 and count(i in 0..1 : A.broadcast = i) <= 1
        property q : reachable A.in = 3 and B.got = 2
    """)
    result = esm.loads(src, "t.esm").check()
    assert result.verdict("p").holds is True and result.verdict("q").holds is True


@pytest.mark.parametrize("call, needle, message, hint", [
    ("maxx(n, 1)", "maxx", "unknown function `maxx`", "did you mean `max`?"),
    ("frob(n)", "frob", "unknown function `frob`", "the functions are `min`, `max`, `abs`"),
    ("max(n)", "max(n)", "`max` takes two arguments", "write `max(a, b)`"),
    ("abs(n, 1)", "abs(", "`abs` takes one argument", "write `abs(a)`"),
    ("len(1)", "1)", "expected a name here", "write `len(k)`"),
    ("min(i in 0..2 : n = i)", "min(i", "`min` takes no `i in …`", "only `count(i in LO..HI"),
])
def test_a_call_of_an_unknown_function_or_with_the_wrong_arguments_is_an_error(call, needle, message,
                                                                                 hint):
    the_error(machine(f"P -> Q : ev[n : {call}]"), needle, message=message, hint=hint)


PROPERTY = machine("P -> Q : ev[k : 1]\n    Q -> P")


def test_not_reachable_is_never():
    src = PROPERTY + "property p : not reachable (k = 1)\n"
    the_error(src, "not reachable", message="`not reachable P` is not allowed", hint="`never P`")


def test_reachable_is_a_whole_property():
    src = PROPERTY + "property p : always reachable (k = 1)\n"
    the_error(src, "reachable (k", message="`reachable` is a whole property",
              hint="`property NAME : reachable P`")


def test_reachable_takes_a_state_formula():
    src = PROPERTY + "property p : reachable (eventually k = 1)\n"
    the_error(src, "eventually", message="`reachable` takes a state formula")


# ---------------------------------------------------------------- run-time indexes


RING = machine("""P -> Q : [y[k] < 2] ev[y[k] : y[k] + 1, k : (k + 1) % 5]
        Q -> P : [k > 0] ev[y[k - 1] : y[(k + 2) % 4]]
        Q -> P""", "property small : always y[k % 4] <= 2\n", "property two : reachable (y[1] = 1 and k = 2)\n")


def test_an_index_out_of_range_is_a_run_time_error_with_its_trace():
    ex = explore(esm.loads(RING).system())
    error = ex.runtime_error
    assert error.message == ("index 4 is outside the range 0..3 of `A.y` in action "
                             "`P -> Q : [y[k] < 2] ev[y[k] : y[k] + 1, k : (k + 1) % 5]`")
    assert len(error.trace) == 8 and error.trace.violation["kind"] == "runtime"


def test_two_run_time_targets_on_one_member_are_a_run_time_error():
    src = machine("P -> Q : ev[y[k] : 1, y[n + 1] : 2]\n    Q -> P : ev[k : 1]")
    ex = explore(esm.loads(src).system())
    assert ex.runtime_error.message.startswith("`y[1]` is assigned twice in action")
    assert len(ex.runtime_error.trace) == 2  # k = 1 = n + 1 after one step


def test_an_index_out_of_range_in_a_property_violates_it():
    src = machine("P -> Q : ev[k : k + 1]\n    Q -> P", "property p : always y[k] = 0\n")
    for engine in (explore, explore_vectorised):
        ex = engine(esm.loads(src).system())
        violation = ex.violations["p"]
        assert len(violation.trace) == 7  # k = 4 after seven steps
        assert violation.message == ("property `p` is violated (index 4 is outside the range 0..3 "
                                     "of `A.y`)")


# ---------------------------------------------------------------- families


FAMILY = dedent("""
    const N = 3
    esm Node[i : 0..N-1] {
      activity s : {Head, Wait} = if i = 0 then Head else Wait
      data v : 0..N = min(i + 1, N - 1)
      events go
      actions {
        Head -> Wait : [i = 0] go
        Wait -> Head : [i != 0 and v > 0] go[v : v - 1]
        for j in 1..N-3 {
          Wait -> Wait : [j = i] go
        }
      }
    }
    property some : always count(j in 1..0 : Node[j]@Head) = 0 and (forall j in 2..1 : false)
                           and not (exists j in 3..0 : true)
""")


def test_initial_values_may_depend_on_the_index():
    system = esm.loads(FAMILY).system()
    assert [system.decode(system.initial_state())[f"Node[{i}].s"] for i in range(3)] == \
        ["Head", "Wait", "Wait"]
    assert [v.init for m in system.machines for v in m.data] == [1, 2, 2]


def test_a_false_guard_over_indexes_removes_the_action_without_a_warning():
    spec = esm.loads(FAMILY)
    assert spec.warnings == []
    system = spec.system()
    assert [[a.text for a in m.actions] for m in system.machines] == [
        ["Head -> Wait : go"], ["Wait -> Head : [1 != 0 and v > 0] go[v : v - 1]"],
        ["Wait -> Head : [2 != 0 and v > 0] go[v : v - 1]"]]


def test_empty_ranges_expand_to_nothing():
    result = esm.loads(FAMILY).check()  # `for j in 1..0` has no member; quantifiers over 1..0 too
    assert result.verdict("some").holds is True


def test_a_guard_of_constants_alone_still_warns():
    spec = esm.loads(FAMILY.replace("[i = 0] go", "[FALSE] go"))
    assert [w.message for w in spec.warnings] == [
        "action `Head -> Wait : [FALSE] go` can never be enabled: its guard is false"]


# ---------------------------------------------------------------- reachable


def test_reachable_holds_with_the_shortest_witness_in_both_engines():
    system = esm.loads(RING).system()
    ref, vec = explore(system), explore_vectorised(system)
    assert summary(ref) == summary(vec)
    witness = ref.witnesses["two"]
    assert witness.kind == "witness" and witness.trace.violation == {"kind": "witness", "property": "two"}
    assert system.decode(witness.trace.states[-1])["A.y[1]"] == 1


@pytest.mark.parametrize("options", [{}, {"max_states": 5}, {"deadlock": False}, {"stop_early": False}],
                         ids=str)
def test_the_engines_agree_on_every_construct(options):
    for src in (RING, FAMILY, PROPERTY + "property p : reachable (k = 1)\nproperty q : reachable (k = 3)\n"):
        system = esm.loads(src).system()
        assert summary(explore_vectorised(system, **options)) == summary(explore(system, **options))


def test_stopping_early_waits_for_the_reachables():
    src = PROPERTY + "property p : reachable (x = Q and k = 1)\n"
    src = src.replace("Q -> P", "Q -> P\n    P -> P : [k = 1] ev[n : min(n + 1, 3)]")
    for engine in (explore, explore_vectorised):
        ex = engine(esm.loads(src).system())
        assert "p" in ex.witnesses and ex.deadlock is None


def test_a_reachable_that_fails_has_no_trace_and_exits_1(tmp_path, capsys):
    path = tmp_path / "r.esm"
    path.write_text(PROPERTY + "property p : reachable (k = 3)\n")
    assert main(["check", str(path), "--trace-out", str(tmp_path / "t.json")]) == 1
    out = capsys.readouterr()
    assert "property p         FAILS" in out.out
    assert "property `p` fails: no reachable state satisfies it" in out.out
    assert not (tmp_path / "t.json").exists()
    assert "no counterexample or witness" in out.err


def test_a_witness_in_json_and_in_the_trace_file(tmp_path, capsys):
    path = tmp_path / "r.esm"
    path.write_text(PROPERTY + "property p : reachable (k = 1 and x = P)\n")
    trace_file = tmp_path / "t.json"
    assert main(["check", str(path), "--json", "--trace-out", str(trace_file)]) == 0
    report = json.loads(capsys.readouterr().out)
    p = report["properties"]["p"]
    assert (p["holds"], p["kind"], p["trace_kind"], len(p["trace"])) == (True, "reachable", "witness", 2)
    written = json.loads(trace_file.read_text())
    assert written["violation"] == {"kind": "witness", "property": "p"} and len(written["steps"]) == 2


def test_the_trace_file_prefers_a_counterexample(tmp_path):
    path = tmp_path / "r.esm"
    path.write_text(PROPERTY + "property p : reachable (k = 1)\nproperty q : always k = 0\n")
    trace_file = tmp_path / "t.json"
    assert main(["check", "-q", str(path), "--trace-out", str(trace_file)]) == 1
    assert json.loads(trace_file.read_text())["violation"]["kind"] == "invariant"


def test_the_text_report_shows_the_witness():
    text = esm.loads(PROPERTY + "property p : reachable (k = 1)\n").check().report()
    assert "property `p` holds: a reachable state satisfies it — witness, shortest trace, 1 step:" in text
