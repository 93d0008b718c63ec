"""Linear-time properties on the numpy engine (esm/check/vliveness.py) against the reference
(esm/check/liveness.py, the oracle): the same verdict for every property of every spec and of
random specs under every fairness, lassos that replay in the product, are fair and violate the
property, the shortest prefix, and `--max-memory` respected."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_fuzz import valid_specs
from test_liveness import assert_good_lasso, small_systems
from test_memory import check_json, toggles

import esm
from esm.check.report import format_text
from esm.check.verdicts import check
from esm.cli.main import main

SPECS = Path(__file__).resolve().parent.parent / "specs"
FAIRNESS = [None, "none", "weak", "strong", "weak-actions", "strong-actions"]


def assert_same_verdicts(system, fairness, deadlock: bool = True) -> None:
    ref = check(system, engine="reference", fairness=fairness, deadlock=deadlock)
    vec = check(system, engine="numpy", fairness=fairness, deadlock=deadlock)
    assert vec.exploration.engine == "numpy"
    assert [(p.name, p.holds) for p in vec.properties] == [(p.name, p.holds) for p in ref.properties]
    for p in vec.properties:
        if p.violation is not None and p.violation.kind == "ltl":
            assert_good_lasso(system, p.violation.trace, vec.fairness)


@pytest.mark.parametrize("fairness", FAIRNESS)
@pytest.mark.parametrize("name", sorted(p.name for p in SPECS.glob("*.esm")))
def test_every_spec_has_the_reference_verdicts(name, fairness):
    spec = esm.load(SPECS / name)
    for system_name in spec.systems:
        system = spec.system(system_name)
        if any(p.kind == "ltl" for p in system.properties):
            assert_same_verdicts(system, fairness)


@settings(max_examples=120, deadline=None)
@given(small_systems(), st.sampled_from(FAIRNESS[1:]))
def test_random_small_systems_have_the_reference_verdicts(sys_and_prop, fairness):
    src, prop = sys_and_prop
    system = esm.loads(src + f"property p : {prop}\n").system()
    assert_same_verdicts(system, fairness, deadlock=False)


LTL_SHAPES = ["always eventually ({a})", "eventually always ({a})", "({a}) until ({b})",
              "always ((not ({a})) or eventually ({b}))", "eventually ({a}) and always eventually ({b})",
              "next ({a}) or always ({b})"]


@settings(max_examples=60, deadline=None)
@given(valid_specs(), st.sampled_from(LTL_SHAPES), st.sampled_from(FAIRNESS[1:]))
def test_random_valid_specs_have_the_reference_verdicts(src, shape, fairness):
    """Data, guards, handshakes carrying values: the random specs of test_fuzz, with a linear-time
    property made of the state formula of their invariant."""
    formula, init = re.search(r"property p : always (.*) or (M0@\w+)\n", src).groups()
    src += f"property l : {shape.format(a=formula, b=init)}\n"
    assert_same_verdicts(esm.loads(src).system(), fairness)


def test_auto_takes_the_numpy_engine_for_liveness_when_states_pack(capsys, tmp_path):
    code, data = check_json(capsys, tmp_path, toggles(12, liveness=True))
    assert code == 1 and data["engine"] == "numpy" and data["properties"]["q"]["holds"] is False
    # A small product is quicker on the reference engine than numba is to load.
    code, data = check_json(capsys, tmp_path, toggles(11, liveness=True))
    assert code == 1 and data["engine"] == "reference" and data["engine_reason"] == "auto: 2,048 states in all"
    assert data["properties"]["q"]["holds"] is False


def test_numpy_liveness_stops_at_the_memory_limit_of_the_automaton_product(capsys, tmp_path):
    # The graph (4,096 states, 49,152 edges: 0.6 MiB) fits in 1 MiB; the search of its product
    # with the automaton (8,192 nodes at about 80 bytes at worst) not.
    code, data = check_json(capsys, tmp_path, toggles(12, liveness=True), "--max-memory", "1M",
                            "--engine", "numpy")
    assert code == 3 and data["limit"] == "memory" and data["complete"] and not data["ok"]
    assert data["properties"]["p"]["holds"] is True and data["properties"]["q"]["holds"] is None
    code, data = check_json(capsys, tmp_path, toggles(12, liveness=True), "--max-memory", "200M",
                            "--engine", "numpy")
    assert code == 1 and data["properties"]["q"]["holds"] is False


EITHER = "property e : (always eventually b0) or (eventually always not b0)\n"  # holds


def test_numpy_liveness_gives_up_a_graph_that_does_not_fit(capsys, tmp_path):
    code, data = check_json(capsys, tmp_path, toggles(14, liveness=True) + EITHER, "--max-memory", "3M",
                            "--engine", "numpy", "--property", "e")
    assert code == 3 and data["limit"] == "memory" and data["properties"]["e"]["holds"] is None
    # A failing one is found in the first 4,096 states, whose graph fits.
    code, data = check_json(capsys, tmp_path, toggles(14, liveness=True), "--max-memory", "3M",
                            "--engine", "numpy", "--property", "q")
    assert code == 1 and data["properties"]["q"]["holds"] is False


def ring(n: int):
    text = (SPECS / "philosophers-live.esm").read_text().replace("const N = 3", f"const N = {n}")
    return esm.loads(text).system()


@pytest.mark.parametrize("fairness", ["none", "weak"])
def test_a_failing_property_is_found_in_a_first_partial_search(fairness):
    """19,683 states; the starvation lasso lies within the first 4,096 (found before the whole
    product is explored, as SPIN's nested search stops at its first cycle)."""
    system = ring(9)
    result = check(system, engine="numpy", fairness=fairness, deadlock=False, properties=["lefty_eats"])
    lefty = result.verdict("lefty_eats")
    assert lefty.holds is False and result.states == 4096 and not result.exploration.complete
    assert not result.exploration.limit_reached  # stopped once every check had failed
    assert_good_lasso(system, lefty.violation.trace, result.fairness)
    assert "16,384 states explored" not in format_text(result) and "4,096 states explored" in format_text(result)
    # With the deadlock check, the whole product is explored for it; the lasso found first stays.
    whole = check(system, engine="numpy", fairness=fairness, properties=["lefty_eats"])
    assert whole.states == 3**9 and whole.exploration.complete and whole.deadlock_free
    assert whole.verdict("lefty_eats").violation.trace.steps == lefty.violation.trace.steps


def test_a_partial_search_never_claims_a_property_holds():
    system = ring(9)
    result = check(system, engine="numpy", fairness="strong", deadlock=False, properties=["lefty_eats"])
    assert result.verdict("lefty_eats").holds is True and result.states == 3**9


def test_numpy_lasso_in_the_json_report(tmp_path, capsys):
    spec = tmp_path / "t.esm"
    spec.write_text(toggles(3, liveness=True))
    assert main(["check", "-q", "--json", "--engine", "numpy", str(spec)]) == 1
    q = json.loads(capsys.readouterr().out)["properties"]["q"]
    assert q["kind"] == "ltl" and q["loop_start"] is not None


def test_an_invariant_failing_at_the_start_without_deadlock_check_stops_both_engines():
    # Found by the random specs above: with nothing left to find after the initial state, the
    # numpy engine asked for the max of no indexes.
    system = esm.loads("esm A {\n  activity v : {a0, a1} = a0\n  actions { a0 -> a1 }\n}\n"
                       "property p : always A@a1\n").system()
    ref = check(system, engine="reference", deadlock=False)
    vec = check(system, engine="numpy", deadlock=False)
    assert vec.verdict("p").holds is False and ref.verdict("p").holds is False
    assert vec.states == ref.states


@pytest.mark.parametrize("engine", ["reference", "numpy"])
def test_bytes_per_state_in_the_statistics(capsys, tmp_path, engine):
    code, data = check_json(capsys, tmp_path, toggles(12), "--engine", engine)
    assert code == 0 and data["bytes_per_state"] > 0
    # The numpy engine's arrays: key, parent, move and the visited set (grown by doubling).
    assert data["bytes_per_state"] <= (60 if engine == "numpy" else 500)
    spec = tmp_path / "wide.esm"
    assert main(["check", "-q", "--engine", engine, str(spec)]) == 0
    assert f"{data['bytes_per_state']:,} bytes/state ({engine} engine)" in capsys.readouterr().out


def test_auto_keeps_the_numpy_engine_for_liveness_on_states_of_two_words(capsys, tmp_path):
    code, data = check_json(capsys, tmp_path, toggles(64, liveness=True), "--max-states", "100")
    assert code == 3 and data["engine"] == "numpy" and data["properties"]["q"]["holds"] is None
    assert data["engine_reason"] == "auto: linear-time properties over arrays"


@pytest.mark.parametrize("fairness", FAIRNESS)
def test_a_larger_ring_has_the_reference_verdicts(fairness):
    """Five philosophers (243 states): many components, Emerson–Lei cuts over several rounds."""
    text = (SPECS / "philosophers-live.esm").read_text().replace("const N = 3", "const N = 5")
    assert_same_verdicts(esm.loads(text).system(), fairness)


def test_the_reference_product_search_reports_progress():
    from esm.cli.check import _progress_line

    seen = []
    result = check(ring(8), engine="reference", properties=["lefty_eats"],
                   on_progress=lambda ex: seen.append(_progress_line(ex)))
    assert result.verdict("lefty_eats").holds is True
    assert any(line.startswith("… checking `lefty_eats`: ") for line in seen)


def test_the_product_search_reports_progress(monkeypatch):
    from esm.check import vliveness
    from esm.cli.check import _progress_line

    monkeypatch.setattr(vliveness, "SLICE", 256)
    seen = []
    result = check(ring(6), engine="numpy", properties=["lefty_eats"],
                   on_progress=lambda ex: seen.append((ex.checking, ex.product_states, _progress_line(ex))))
    assert result.verdict("lefty_eats").holds is True  # under the file's strong fairness
    searching = [(n, line) for name, n, line in seen if name == "`lefty_eats`"]
    assert len(searching) > 3 and [n for n, _ in searching] == sorted(n for n, _ in searching)
    assert searching[-1][1].startswith("… checking `lefty_eats`: ") and "of its product" in searching[-1][1]
    assert not result.exploration.checking  # cleared once checked
    seen.clear()  # a conjunction: each conjunct has its own automaton, and its own count
    check(ring(6), engine="numpy", properties=["everyone_eats"],
          on_progress=lambda ex: seen.append((ex.checking, ex.product_states, _progress_line(ex))))
    assert any(line.startswith("… checking `everyone_eats` (conjunct 2 of 6): ") for _, _, line in seen)


# Found in review: a violation that only Emerson–Lei's cut uncovers (the reachable product's
# component starves V, and B's moves must not cut the nodes that enable it), and one needing
# two nested cuts (regions 0 -> 1 -> 2).
def toggler(machine: str, prefix: str) -> str:
    """A machine that toggles between two activities forever, on its own."""
    return (f"esm {machine} {{\n  activity {prefix} : {{{prefix}0, {prefix}1}} = {prefix}0\n"
            f"  actions {{\n    {prefix}0 -> {prefix}1\n    {prefix}1 -> {prefix}0\n  }}\n}}\n")


V_WAITS = """esm V {
  activity v : {v0, v1} = v0
  channels c
  events e
  actions {
    v0 -> v1 : c?e
  }
}
"""  # strongly fair in both: waits for A's handshake on c
CUT = """esm A {
  activity a : {a0, a1, a2} = a0
  channels c
  events e
  actions {
    a0 -> a1
    a1 -> a0
    a1 -> a2 : c!e
  }
}
""" + toggler("B", "b") + """""" + V_WAITS + """system S = A || B || V
fair strong V, B
property done : eventually A@a2
"""
NESTED = """esm A {
  activity a : {a0, a1, a2} = a0
  channels c, d
  events e
  actions {
    a0 -> a1
    a1 -> a0 : d!e
    a1 -> a2 : c!e
  }
}
""" + V_WAITS + """esm W {
  activity w : {w0, w1, w2} = w0
  channels d, f
  events e
  actions {
    w0 -> w1 : d?e
    w1 -> w0 : d?e
    w0 -> w2 : f?e
    w1 -> w2 : f?e
  }
}
esm B {
  activity b : {b0, b1, b2} = b0
  channels f
  events e
  actions {
    b0 -> b1
    b1 -> b0
    b1 -> b2 : f!e
  }
}
""" + toggler("C", "c") + """system S = A || V || W || B || C
fair strong V, W
property done : eventually (A@a2 or B@b2)
"""


@pytest.mark.parametrize("text", [CUT, NESTED], ids=["one cut", "two nested cuts"])
def test_a_violation_found_only_after_emerson_lei_cuts(text):
    system = esm.loads(text).system()
    assert check(system, engine="reference").verdict("done").holds is False
    assert_same_verdicts(system, None)


def test_the_automaton_searched_is_the_quotient():
    from esm.check import vliveness
    from esm.check.liveness import fairness_of
    from esm.check.ltl import violation_automaton
    from esm.check.vectorised import explore_vectorised

    system = esm.loads((SPECS / "philosophers-live.esm").read_text() + (
        "property either : (always eventually Lefty@Eating) or (eventually always not Lefty@Eating)\n")).system()
    graph = explore_vectorised(system, keep_graph=True, stop_early=False).graph
    tableau = violation_automaton(next(p for p in system.properties if p.name == "either").ltl)
    product = vliveness._Product(vliveness._Graph(graph, fairness_of(system, "none")), tableau, None)
    assert len(tableau.states) == 10 and product.K == 3  # dead states dropped, copies merged


RUNTIME = """esm A {
  activity a : {a0, a1} = a0
  actions { a0 -> a1
            a1 -> a0 }
}
esm C {
  activity c : {Go} = Go
  data x : 0..5000 = 0
  actions { Go -> Go : { x := x + 1 } }
}
property back : always eventually C.x = 0
"""


def test_a_run_time_error_makes_an_early_violation_unknown_as_in_the_reference():
    system = esm.loads(RUNTIME).system()
    for engine in ("numpy", "reference"):
        result = check(system, engine=engine, fairness="none")
        assert result.verdict("back").holds is None and result.exploration.runtime_error is not None
        assert "unknown (run-time error)" in format_text(result)  # not "search incomplete"


def test_the_json_says_when_the_search_stopped_once_every_check_had_failed(capsys, tmp_path):
    code, data = check_json(capsys, tmp_path, toggles(14, liveness=True), "--property", "q", "--no-deadlock")
    assert code == 1 and data["stopped_early"] and not data["complete"] and data["states"] == 4096
    code, data = check_json(capsys, tmp_path, toggles(4, liveness=True))
    assert not data["stopped_early"] and data["complete"]


def test_a_search_stopped_by_max_states_still_finds_a_failing_property():
    # x wraps around instead of failing: 10,000 states; the lasso lies within the first 4,096.
    system = esm.loads(RUNTIME.replace("x := x + 1", "x := (x + 1) % 5000")).system()
    for cap in (4096, 4097, 9000):
        result = check(system, engine="numpy", fairness="none", deadlock=False, max_states=cap)
        assert result.verdict("back").holds is False, cap
        assert_good_lasso(system, result.verdict("back").violation.trace, result.fairness)
    held = check(system, engine="numpy", fairness="strong", deadlock=False, max_states=4096,
                 properties=["back"])
    assert held.exploration.limit_reached and held.verdict("back").holds is None  # not said to hold


@pytest.mark.parametrize("engine", ["reference", "numpy"])
def test_a_search_stopped_by_max_states_claims_no_false_violation(engine):
    """Found by a new user: the reference engine's graph of a stopped search showed the states
    past the limit as deadlocks, and a property that holds was said to fail (a stuttering lasso)."""
    system = ring(4)  # lefty_eats holds under the file's strong fairness
    for cap in (5, 40, 80):
        result = check(system, engine=engine, deadlock=False, properties=["lefty_eats"], max_states=cap)
        assert result.verdict("lefty_eats").holds is None and result.exploration.limit_reached, cap
