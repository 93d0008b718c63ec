"""What users see of results: one-line reprs, every error in `str(SpecError)`, the public text
report, texts as written, counts with their nouns, partial counts said to be partial, rounded
JSON times, `esm --version`, and a pyproject that installs without warnings."""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

import esm
from esm.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent

AS_WRITTEN = """\
esm A {
  activity x : {P, Q} = P
  data n : 0..3 = 0
  data b : 0..3 = 1
  data f : bool = true
  channels k
  events set
  actions {
    P -> Q : [f = true] k!(2 * n + b)
    Q -> P : set[f : false]
  }
}
esm B {
  activity y : {R} = R
  data m : 0..20 = 0
  channels k
  actions { R -> R : k?m }
}
system S = A || B
property q : always (f = true)
"""

ONE_MACHINE = """\
esm M {
  activity x : {A, B} = A
  actions { A -> B }
}
system One = M
"""


# ---------------------------------------------------------------- repr

@pytest.mark.parametrize("name", ["biped", "biped-broken", "philosophers", "biped-live", "hexapod-tripod"])
def test_repr_of_every_result_type_is_one_short_line(name):
    spec = esm.load(ROOT / "specs" / f"{name}.esm")
    result = spec.check()
    system = spec.system()
    shown = [spec, system, result, result.exploration, *system.machines, *system.properties,
             *system.variables, *system.machines[0].actions, *result.properties, *result.violations,
             *(v.trace for v in result.violations)]
    for value in shown:
        text = repr(value)
        assert "\n" not in text and len(text) < 200, text
        assert text.startswith("<"), text


def test_repr_of_a_check_result_summarises_the_verdicts():
    biped = esm.load(ROOT / "specs/biped.esm")
    assert repr(biped.check()) == "<CheckResult Biped: 14 states, 1 property holds, no deadlock>"
    broken = esm.load(ROOT / "specs/biped-broken.esm").check()
    assert repr(broken) == "<CheckResult Broken: 16 states, 1 property fails, no deadlock>"
    assert repr(broken.violations[0].trace) == "<Trace Broken: 3 steps>"
    live = esm.load(ROOT / "specs/biped-live.esm").check()
    assert repr(live) == "<CheckResult Biped: 14 states, 5 properties: 3 hold, 2 fail, no deadlock>"
    partial = biped.check(deadlock=False, max_states=3)
    assert repr(partial) == ("<CheckResult Biped: 3 states (search incomplete), 1 property unknown, "
                             "deadlock not checked>")
    assert repr(biped.system()) == "<System Biped: 3 machines, 5 variables, 1 property>"


# ---------------------------------------------------------------- str(SpecError)

def test_str_of_a_spec_error_lists_every_error_with_its_position():
    text = ONE_MACHINE.replace("A -> B }", "A -> C\n    B -> D }")
    with pytest.raises(esm.SpecError) as caught:
        esm.loads(text, "two.esm")
    shown = str(caught.value)
    assert re.search(r"^two\.esm:3:\d+: error: .*`C`", shown, re.M), shown
    assert re.search(r"^two\.esm:4:\d+: error: .*`D`", shown, re.M), shown
    assert len(caught.value.diagnostics) == 2
    assert "\n" not in repr(caught.value) and "2 errors" in repr(caught.value)


# ---------------------------------------------------------------- the text report as API

def test_the_text_report_is_public_and_the_same_as_the_command_line(capsys):
    assert {"format_text", "format_json", "CheckResult"} <= set(esm.__all__)
    result = esm.load(ROOT / "specs/biped-broken.esm").check()
    text = esm.format_text(result)
    assert text == result.report()
    assert "\x1b[" not in text  # no colour outside a terminal
    assert "property `never_both_in_transfer` is violated — shortest trace, 3 steps:" in text
    assert json.loads(result.report("json"))["properties"]["never_both_in_transfer"]["holds"] is False
    assert json.loads(esm.format_json(result))["ok"] is False
    main(["check", str(ROOT / "specs/biped-broken.esm")])
    printed = capsys.readouterr().out
    assert _untimed(printed.rstrip("\n")) == _untimed(text)
    with pytest.raises(ValueError, match="unknown report format"):
        result.report("yaml")


def _untimed(text: str) -> str:
    return re.sub(r"\d+\.\d+ s, [\d,]+ states/s", "T", text)


# ---------------------------------------------------------------- texts as written, nouns counted

def test_reports_and_diagrams_show_guards_and_messages_as_written(tmp_path):
    spec = esm.loads(AS_WRITTEN, "w.esm")
    result = spec.check()
    text = result.report()
    assert "k!(2 * n + b) / k?m" in text and "[f = true] P→Q" in text
    assert "set[f : false]" in text and "TRUE" not in text and "FALSE" not in text
    from esm.drawing.diagram import machines_graph

    dot = machines_graph(spec.system()).source
    assert '"[f = true] k!(2 * n + b)"' in dot


def test_family_actions_are_spelt_with_their_own_indexes():
    family = """\
esm Cell[i : 0..1] {
  activity x : {Off, On} = Off
  data ok : bool = true
  channels c[i]
  actions {
    Off -> On : [ok = TRUE or i > 5] c[i]!(i + 1)
    On -> Off : [ok = TRUE]
  }
}
esm Sink {
  activity s : {W} = W
  data v : 0..5 = 0
  channels c[0], c[1]
  actions {
    W -> W : c[0]?v
    W -> W : c[1]?v
  }
}
system F = Cell[0] || Cell[1] || Sink
"""
    system = esm.loads(family).system()
    texts = [a.text for m in system.machines[:2] for a in m.actions]
    assert texts == ["Off -> On : [ok = true or 0 > 5] c[0]!(0 + 1)", "On -> Off : [ok = TRUE]",
                     "Off -> On : [ok = true or 1 > 5] c[1]!(1 + 1)", "On -> Off : [ok = TRUE]"]


def test_one_machine_and_one_variable_are_singular(tmp_path):
    result = esm.loads(ONE_MACHINE).check()
    first = result.report().splitlines()[0]
    assert first == "system One: 1 machine, 1 variable"
    assert "1 transition," in result.report()
    from esm.drawing.diagram import machines_graph

    assert "system One: 1 machine" in machines_graph(result.system).source
    assert "1 machines" not in machines_graph(result.system).source


# ---------------------------------------------------------------- partial counts

def test_a_search_stopped_early_says_its_count_is_partial():
    text = esm.load(ROOT / "specs/philosophers.esm").check().report()
    assert "  19 states explored, 28 transitions" in text
    assert ("a partial count, not the whole product: the search stopped once every check had failed; "
            "--no-deadlock explores it all") in text
    whole = esm.load(ROOT / "specs/philosophers.esm").check(deadlock=False)
    assert whole.states == 26 and whole.exploration.complete
    full = esm.load(ROOT / "specs/biped.esm").check().report()
    assert "explored" not in full and "partial" not in full


def test_no_deadlock_says_not_checked():
    text = esm.load(ROOT / "specs/biped.esm").check(deadlock=False).report()
    assert re.search(r"^  deadlock +not checked \(--no-deadlock\)$", text, re.M), text


# ---------------------------------------------------------------- JSON times, --version, install

def test_json_times_are_rounded(capsys):
    main(["check", str(ROOT / "specs/biped.esm"), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert data["seconds"] == round(data["seconds"], 3)
    assert isinstance(data["states_per_second"], int)


def test_timed_trace_times_are_rounded():
    from esm.check.trace import Trace

    system = esm.load(ROOT / "specs/biped.esm").system()
    from esm.check.product import Product

    product = Product(system)
    step, state = next(iter(product.steps(product.initial())))
    trace = Trace(system, product.initial(), [(step, state)], times=[0.1 + 0.2])
    assert trace.to_dict()["steps"][0]["time"] == 0.3


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"esm {esm.__version__}"


def test_pyproject_license_is_an_spdx_string_for_a_warning_free_install():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert project["project"]["license"] == "MIT"
    requires = project["build-system"]["requires"]
    assert requires == ["setuptools>=77"]  # the first to accept an SPDX string
    # a plain path entry for the editable install: no warning about a meta path finder
    assert project["tool"]["setuptools"]["package-dir"] == {"": "."}
