"""Bad input and interruptions around linear-time properties: a property whose automaton would
blow up is refused before the search, at its position, with a hint; Ctrl-C while the liveness
checks run prints the report so far (exit 130), as Ctrl-C during a safety search does."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from esm.check import liveness, verdicts, vliveness
from esm.cli.exits import EXIT_INPUT, EXIT_INTERRUPTED
from esm.cli.main import main

SPECS = Path(__file__).resolve().parent.parent / "specs"


def counter(prop: str) -> str:
    return ("esm M {\n  activity a : {A} = A\n  data v : 0..7 = 0\n  events t\n"
            "  actions { A -> A : t[v : (v + 1) % 8] }\n}\n"
            "property ok : always eventually M.v = 0\n" f"property p : {prop}\n")


EIGHT = " or ".join(f"(eventually always M.v = {i})" for i in range(8))


def test_a_property_too_large_for_its_automaton_is_refused_before_the_search(tmp_path, capsys, monkeypatch):
    def no_search(*args, **kwargs):
        raise AssertionError("the search started")

    monkeypatch.setattr(verdicts, "_linear_engine", no_search)
    spec = tmp_path / "big.esm"
    spec.write_text(counter(EIGHT))
    assert main(["check", str(spec)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert f"{spec}:8:1: error: property `p` is too large to check: its automaton's tableau needs more than" in err
    assert "property p : (eventually always" in err and "\n    ^~~" in err
    assert ("hint: the automaton doubles with each temporal operator an `or` joins, and a disjunction "
            "cannot be split into properties: check fewer disjuncts at once") in err
    assert "Traceback" not in err


def test_a_conjunction_of_the_same_parts_is_checked_part_by_part(tmp_path, capsys):
    spec = tmp_path / "split.esm"
    spec.write_text(counter(" and ".join(f"(always eventually M.v = {i})" for i in range(8))))
    assert main(["check", "-q", "--json", str(spec)]) == 0
    assert json.loads(capsys.readouterr().out)["properties"]["p"]["holds"] is True


@pytest.mark.parametrize("engine, module", [("numpy", vliveness), ("reference", liveness)])
def test_ctrl_c_during_liveness_prints_the_statistics_so_far(tmp_path, capsys, monkeypatch, engine, module):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(module, "find_violation", interrupted)
    spec = SPECS / "philosophers-live.esm"
    assert main(["check", "--engine", engine, str(spec)]) == EXIT_INTERRUPTED
    out = capsys.readouterr().out
    assert "27 states, 54 transitions" in out
    assert "interrupted while checking linear-time properties (the search of 27 states was complete)" in out
    assert "unknown" in out
    assert main(["check", "--json", "--engine", engine, str(spec)]) == EXIT_INTERRUPTED
    data = json.loads(capsys.readouterr().out)
    assert data["interrupted"] and data["states"] == 27
    assert all(p["holds"] is None for p in data["properties"].values() if p["kind"] == "ltl")


def test_ctrl_c_inside_the_compiled_search_prints_the_statistics(capsys, monkeypatch, tmp_path):
    """The compiled search runs in slices; Ctrl-C between two is seen (numba code itself
    cannot be interrupted)."""
    from esm.check import fairscc

    real, calls = fairscc.search, []

    def sliced(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(vliveness, "SLICE", 64)
    monkeypatch.setattr(fairscc, "search", sliced)
    spec = tmp_path / "ring.esm"
    spec.write_text((SPECS / "philosophers-live.esm").read_text().replace("const N = 3", "const N = 6"))
    assert main(["check", "--engine", "numpy", str(spec)]) == EXIT_INTERRUPTED
    out = capsys.readouterr().out
    assert len(calls) == 3 and "729 states" in out and "interrupted while checking linear-time" in out


def test_ctrl_c_while_the_numpy_graph_is_made_prints_the_statistics(capsys, monkeypatch):
    from esm.check import vectorised

    def interrupted(search, expanded):
        raise KeyboardInterrupt

    monkeypatch.setattr(vectorised, "state_graph", interrupted)
    assert main(["check", "--engine", "numpy", str(SPECS / "philosophers-live.esm")]) == EXIT_INTERRUPTED
    out = capsys.readouterr().out
    assert "27 states, 54 transitions" in out and "interrupted while checking linear-time properties" in out
