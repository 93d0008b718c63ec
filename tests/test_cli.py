"""`esm check` through `esm.cli.main`: exit codes, human output, the --json schema, --trace-out,
--max-states, --property and --system."""
from __future__ import annotations

import json

import pytest
from frontend_helpers import BIPED, BROKEN, COUNTER, DEADLOCK, OVERFLOW, at

import esm
from esm.check.product import Product
from esm.check.trace import load_trace
from esm.cli import main
from esm.cli.exits import EXIT_INPUT, EXIT_LIMIT, EXIT_OK, EXIT_VIOLATION


@pytest.fixture
def write(tmp_path):
    def _write(text: str, name: str = "spec.esm") -> str:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return str(path)
    return _write


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["check", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv: str) -> tuple[int, dict]:
    code, out, _ = run(capsys, *argv, "--json")
    return code, json.loads(out)


# ---------------------------------------------------------------- exit codes and human output


def test_holds_exit_0_and_report_lines(capsys, write):
    code, out, err = run(capsys, write(BIPED))
    assert code == EXIT_OK == 0
    lines = out.splitlines()
    assert lines[0] == "system Biped: 3 machines, 5 variables"
    assert any(l.split()[:3] == ["property", "never_both_in_transfer", "holds"] for l in lines)
    assert any(l.split() == ["deadlock", "none"] for l in lines)
    stats = next(l for l in lines if "states," in l).split()
    assert stats[:4] == ["14", "states,", "20", "transitions,"]
    assert "depth" in stats and "states/s," in stats and "bytes/state" in stats
    assert "Traceback" not in err


def test_violation_exit_1_with_shortest_trace_table(capsys, write):
    code, out, _ = run(capsys, write(BROKEN))
    assert code == EXIT_VIOLATION == 1
    assert any(l.split()[:3] == ["property", "never_both_in_transfer", "FAILS"] for l in out.splitlines())
    assert "shortest trace, 3 steps" in out
    table = out.split("shortest trace, 3 steps:")[1].splitlines()[1:]
    assert table[0].split()[:3] == ["step", "machines", "action"]
    assert table[1].split()[:2] == ["0", "(initial)"]
    assert [r.split()[0] for r in table[2:5]] == ["1", "2", "3"]
    assert "m_E!x_E / m_E?y_E" in table[2] and "(value S_E)" in table[2]
    assert "c_E!alpha_E / c_E?alpha_E" in table[4] and "P_E.x_E: S_E→T_E" in table[4]


def test_deadlock_exit_1(capsys, write):
    code, out, _ = run(capsys, write(DEADLOCK))
    assert code == EXIT_VIOLATION
    assert any(l.split() == ["deadlock", "FOUND"] for l in out.splitlines())
    assert "deadlock: no step is possible — shortest trace, 1 step:" in out


def test_no_deadlock_option(capsys, write):
    code, out, _ = run(capsys, write(DEADLOCK), "--no-deadlock")
    assert code == EXIT_OK
    assert "deadlock           not checked (--no-deadlock)" in out and "FOUND" not in out
    code, data = run_json(capsys, write(DEADLOCK), "--no-deadlock")
    assert data["deadlock"] is None and data["deadlock_checked"] is False and data["states"] == 2


def test_runtime_error_exit_1(capsys, write):
    code, out, _ = run(capsys, write(OVERFLOW))
    assert code == EXIT_VIOLATION
    assert "run-time error" in out and "value 3 is outside the type 0..2 of A.y" in out
    assert "shortest trace, 2 steps, then the step that fails:" in out  # the table's last row
    code, data = run_json(capsys, write(OVERFLOW))
    rt = data["runtime_error"]
    assert rt["kind"] == "runtime" and len(rt["trace"]) == 2
    assert rt["trace"][-1]["state"] == {"A.x": "S", "A.y": 2}


def test_input_error_exit_2_with_positioned_message(capsys, write):
    src = BIPED.replace("m_E!x_E", "m_X!x_E", 1)
    path = write(src)
    code, out, err = run(capsys, path)
    assert code == EXIT_INPUT == 2
    assert out == ""
    line, col = at(src, "m_X")
    assert err.splitlines()[0] == f"{path}:{line}:{col}: error: unknown channel `m_X` in `P_E`"
    assert "hint: did you mean `m_E`?" in err
    assert "Traceback" not in err


def test_syntax_error_exit_2(capsys, write):
    path = write("esm A {\n  activity x : {S} = S\n  data y : 0..1 = 0\n  actions { S -> S : [y == 0] }\n}\n")
    code, out, err = run(capsys, path)
    assert code == EXIT_INPUT and out == ""
    assert err.startswith(f"{path}:4:")
    assert "equality is a single `=`" in err


def test_all_errors_reported(capsys, write):
    src = "esm A {\n  activity x : {S, T} = S\n  data y : 0..3 = 9\n  actions {\n    S -> U\n    S -> T : [yy = 1]\n  }\n}\n"
    code, _, err = run(capsys, write(src))
    assert code == EXIT_INPUT
    assert err.count(": error: ") == 3


def test_warnings_on_stderr_unless_quiet(capsys, write):
    src = BROKEN
    code, out, err = run(capsys, write(src))
    assert code == EXIT_VIOLATION and ": warning: " in err and "m_D!x_D" in err
    assert ": warning: " not in out
    code, out, err = run(capsys, write(src), "-q")
    assert code == EXIT_VIOLATION and err == ""


def test_missing_file_exit_2(capsys, tmp_path):
    code, out, err = run(capsys, str(tmp_path / "nope.esm"))
    assert code == EXIT_INPUT and out == ""
    assert err.strip() == f"esm: error: {tmp_path / 'nope.esm'}: no such file"


def test_bad_option_values_exit_2(capsys, write):
    path = write(BIPED)
    for argv in (["--max-states", "0"], ["--max-states", "many"], ["--bogus"]):
        code, out, err = run(capsys, path, *argv)  # main returns argparse's code, never raises
        assert code == EXIT_INPUT, argv
        assert "usage:" in err and "Traceback" not in err


def test_help_exit_0(capsys):
    assert main(["check", "--help"]) == EXIT_OK
    assert "--max-states" in capsys.readouterr().out


def test_no_command_exit_2(capsys):
    assert main([]) == EXIT_INPUT
    assert "usage" in capsys.readouterr().err


# ---------------------------------------------------------------- --system and --property


def test_unknown_system(capsys, write):
    code, out, err = run(capsys, write(BIPED), "--system", "Bipe")
    assert code == EXIT_INPUT and out == ""
    assert "no system `Bipe`" in err and "did you mean `Biped`?" in err


def test_choose_system(capsys, write):
    path = write(BIPED + "system Legs = P_E || P_D\n")
    code, data = run_json(capsys, path, "--system", "Legs", "--no-deadlock", "-q")
    assert data["system"] == "Legs" and code == EXIT_OK
    assert set(data["initial"]) == {"P_E.x_E", "P_D.x_D"}
    code, data = run_json(capsys, path, "--system", "Biped")
    assert data["system"] == "Biped" and data["states"] == 14


def test_default_system_is_the_last_declared(capsys, write):
    code, data = run_json(capsys, write(BIPED + "system Legs = P_E || P_D\n"), "-q", "--no-deadlock")
    assert data["system"] == "Legs"


PROPS = BROKEN + "property fine : always x_C = L1 or x_C = L2 or x_C = L3 or x_C = L4\n"


def test_property_selection(capsys, write):
    path = write(PROPS)
    code, data = run_json(capsys, path, "-q")
    assert set(data["properties"]) == {"never_both_in_transfer", "fine"} and code == EXIT_VIOLATION
    code, data = run_json(capsys, path, "-q", "--property", "fine")
    assert list(data["properties"]) == ["fine"] and data["properties"]["fine"]["holds"] is True
    assert code == EXIT_OK
    code, data = run_json(capsys, path, "-q", "--property", "fine", "--property", "never_both_in_transfer")
    assert set(data["properties"]) == {"fine", "never_both_in_transfer"} and code == EXIT_VIOLATION


def test_unknown_property(capsys, write):
    code, out, err = run(capsys, write(PROPS), "--property", "fin")
    assert code == EXIT_INPUT and out == ""
    assert "no property `fin`" in err and "did you mean `fine`?" in err


# ---------------------------------------------------------------- --json


STEP_KEYS = {"label", "state"}


def check_trace(trace, system_vars):
    assert isinstance(trace, list) and trace
    for i, step in enumerate(trace, start=1):
        assert STEP_KEYS <= set(step)
        assert isinstance(step["label"], str) and step["label"]
        assert set(step["state"]) == set(system_vars)  # the full state, not only what changed
        assert step["index"] == i


def test_json_schema_holds(capsys, write):
    code, data = run_json(capsys, write(BIPED))
    assert code == EXIT_OK
    for key in ("system", "states", "transitions", "deadlock", "properties", "limit_reached"):
        assert key in data
    assert data["system"] == "Biped"
    assert (data["states"], data["transitions"]) == (14, 20)
    assert data["deadlock"] is None and data["limit_reached"] is False
    assert data["properties"] == {"never_both_in_transfer": {
        "holds": True, "formula": "always not (x_E = T_E and x_D = T_D)", "kind": "invariant",
        "trace": None}}
    assert data["ok"] is True and data["complete"] is True and data["warnings"] == []


def test_json_schema_violation(capsys, write):
    code, data = run_json(capsys, write(BROKEN))
    assert code == EXIT_VIOLATION
    p = data["properties"]["never_both_in_transfer"]
    assert p["holds"] is False
    check_trace(p["trace"], data["initial"])
    assert [s["label"] for s in p["trace"]] == ["m_E!x_E / m_E?y_E", "c_D!alpha_D / c_D?alpha_D",
                                               "c_E!alpha_E / c_E?alpha_E"]
    last = p["trace"][-1]["state"]
    assert last["P_E.x_E"] == "T_E" and last["P_D.x_D"] == "T_D"
    assert data["warnings"] and data["warnings"][0]["severity"] == "warning"
    assert {"line", "column", "message"} <= set(data["warnings"][0])


def test_json_schema_deadlock(capsys, write):
    code, data = run_json(capsys, write(DEADLOCK))
    assert code == EXIT_VIOLATION
    d = data["deadlock"]
    assert isinstance(d, dict) and d["kind"] == "deadlock"
    check_trace(d["trace"], data["initial"])
    assert d["trace"] == [] or d["trace"][-1]["state"] == {"A.x": "T"}


def test_json_stdout_is_only_json(capsys, write):
    code, out, err = run(capsys, write(BROKEN), "--json")
    json.loads(out)  # nothing else on stdout
    assert "warning" in err


# ---------------------------------------------------------------- --max-states


def test_counts_have_thousands_separators_and_singular_nouns(capsys, write):
    from esm.check.reference import explore
    from esm.cli.check import _progress_line

    wide = write("esm A {\n  activity a : {S} = S\n  data x : 0..20000 = 0\n"
                 "  actions {\n    S -> S : [x < 20000] { x := x + 1 }\n  }\n}\n")
    code, out, _ = run(capsys, wide, "--max-states", "11045")
    assert code == EXIT_LIMIT and "limit reached: stopped after 11,045 states" in out
    # timed only by `eventually within`: no `(0 of them timers)`
    timed = write("timeunit 10 ms\nesm A {\n  activity a : {S, T} = S\n  actions { S -> T }\n}\n"
                  "property p : eventually within 3 A@T\n", "timed.esm")
    code, out, _ = run(capsys, timed)
    assert "system main: 1 machine, 1 variable, a tick is 10 ms" in out and "timers" not in out
    step = write("esm A {\n  activity a : {S, T} = S\n  actions { S -> T }\n}\n", "step.esm")
    code, out, _ = run(capsys, step)
    assert "  2 states, 1 transition, depth 1," in out
    line = _progress_line(explore(esm.load(step).system()))
    assert line.startswith("… 2 states, 1 transition, depth 1,")


def test_max_states_limit_exit_3_with_statistics(capsys, write):
    path = write(COUNTER)
    code, out, _ = run(capsys, path, "--max-states", "5")
    assert code == EXIT_LIMIT == 3
    assert "limit reached: stopped after 5 states" in out
    assert any(l.split()[:4] == ["5", "states,", "4", "transitions,"] for l in out.splitlines())
    assert "unknown (search incomplete)" in out
    code, data = run_json(capsys, path, "--max-states", "5")
    assert code == EXIT_LIMIT
    assert data["limit_reached"] is True and data["states"] == 5 and data["complete"] is False
    assert data["properties"]["small"]["holds"] is None and data["deadlock"] is None


def test_max_states_accepts_separators(capsys, write):
    code, data = run_json(capsys, write(COUNTER), "--max-states", "1_000")
    assert code == EXIT_LIMIT and data["states"] == 1000


def test_violation_beats_limit(capsys, write):
    code, data = run_json(capsys, write(BROKEN), "--max-states", "15", "-q")
    assert data["properties"]["never_both_in_transfer"]["holds"] is False
    assert code == EXIT_VIOLATION


def test_limit_not_reached_when_product_fits(capsys, write):
    code, data = run_json(capsys, write(BIPED), "--max-states", "14")
    assert code == EXIT_OK and data["limit_reached"] is False and data["states"] == 14


# ---------------------------------------------------------------- --trace-out


def test_trace_out_replays(capsys, write, tmp_path):
    spec_path = write(BROKEN)
    out_path = tmp_path / "cex.json"
    code, out, err = run(capsys, spec_path, "--trace-out", str(out_path), "-q")
    assert code == EXIT_VIOLATION and out_path.exists()
    data = json.loads(out_path.read_text())
    assert data["format"] == "esm-trace/1" and data["system"] == "Biped"
    assert [s["label"] for s in data["steps"]] == ["m_E!x_E / m_E?y_E", "c_D!alpha_D / c_D?alpha_D",
                                                  "c_E!alpha_E / c_E?alpha_E"]
    system = esm.load(spec_path).system()
    trace = load_trace(str(out_path), system)
    assert len(trace) == 3
    # every step is a step of the product from the state before it
    product = Product(system)
    state = product.initial()
    assert trace.initial == state
    for step, nxt in trace.steps:
        assert (step, nxt) in product.steps(state)
        state = nxt
    last = system.decode(state)
    assert last["P_E.x_E"] == "T_E" and last["P_D.x_D"] == "T_D"


def test_trace_out_of_a_deadlock(capsys, write, tmp_path):
    out_path = tmp_path / "dl.json"
    code, _, _ = run(capsys, write(DEADLOCK), "--trace-out", str(out_path))
    assert code == EXIT_VIOLATION
    trace = load_trace(str(out_path), esm.load(write(DEADLOCK)).system())
    assert trace.violation["kind"] == "deadlock" and len(trace) == 1


def test_trace_out_not_written_when_everything_holds(capsys, write, tmp_path):
    out_path = tmp_path / "none.json"
    code, out, err = run(capsys, write(BIPED), "--trace-out", str(out_path))
    assert code == EXIT_OK and not out_path.exists()
    assert "not written" in err


def test_trace_out_into_a_missing_directory(capsys, write, tmp_path):
    code, out, err = run(capsys, write(BROKEN), "-q", "--trace-out", str(tmp_path / "no" / "t.json"))
    assert code == EXIT_INPUT and "does not exist" in err and "Traceback" not in err


def test_tampered_trace_is_refused(capsys, write, tmp_path):
    spec_path = write(BROKEN)
    out_path = tmp_path / "cex.json"
    run(capsys, spec_path, "--trace-out", str(out_path), "-q")
    data = json.loads(out_path.read_text())
    data["steps"][1]["state"]["P_D.x_D"] = "S_D"
    out_path.write_text(json.dumps(data))
    with pytest.raises(esm.InputError, match="step 2"):
        load_trace(str(out_path), esm.load(spec_path).system())


def test_a_bug_is_one_line_and_exit_70_not_a_traceback(capsys, monkeypatch, write):
    import esm.api

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(esm.api, "load", broken)
    monkeypatch.delenv("ESM_DEBUG", raising=False)
    code = main(["check", str(write(BIPED))])
    err = capsys.readouterr().err
    assert code == 70
    assert "esm: internal error: RuntimeError: boom" in err and "Traceback" not in err


# ---------------------------------------------------------------- the small ones of issue 18


def test_a_runtime_errors_failing_step_is_a_row_like_the_others(capsys, write):
    """Its machine in the machines column, its action in the action column, the error where the
    changes would be (the action's text was in `changed`, the error under `action`)."""
    code, out, _ = run(capsys, write(OVERFLOW))
    assert code == EXIT_VIOLATION
    last = out.splitlines()[-1]
    assert last.split() == ["3", "A", "inc[y", ":", "y", "+", "1]", "(S→S)", "✗", "value", "3", "is",
                            "outside", "the", "type", "0..2", "of", "A.y"]
    header = next(line for line in out.splitlines() if line.startswith("  step"))
    assert last.index("✗") == header.index("changed") and last.index("inc[") == header.index("action")


def test_por_help_says_what_por_checks(capsys, write):
    """It said "not with linear-time properties", but those without `next` are checked."""
    main(["check", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "not with linear-time properties" not in text
    assert "checking linear-time properties without `next` (not under fairness)" in text
    spec = write("esm A { activity x : {S, T} = S\n actions { S -> T\n T -> S } }\n"
                 "esm B { activity x : {S, T} = S\n actions { S -> T } }\n"
                 "property flips : always eventually A@T\n"
                 "property wrong : always eventually B@S\n")
    code, data = run_json(capsys, spec, "--por", "--fairness", "none", "--no-deadlock")
    assert code == EXIT_VIOLATION and data["engine_reason"] == "partial-order reduction (--por)"
    assert data["properties"]["flips"]["holds"] is True and data["properties"]["wrong"]["holds"] is False


def test_report_json_is_text_and_to_dict_the_object(capsys, write):
    """`result.report("json")` is the --json text (a str, as report() always is); `to_dict()`
    gives the object, and the CLI prints exactly its text."""
    result = esm.load(write(BROKEN)).check()
    assert isinstance(result.report("json"), str)
    assert json.loads(result.report("json")) == json.loads(json.dumps(result.to_dict()))
    assert result.to_dict()["properties"]["never_both_in_transfer"]["holds"] is False
    path = write(BROKEN)
    _, out, _ = run(capsys, path, "--json")
    printed = json.loads(out)
    mine = esm.load(path).check().to_dict(path)
    for key in ("seconds", "states_per_second", "bytes_per_state"):
        printed.pop(key), mine.pop(key)
    assert printed == json.loads(json.dumps(mine))


@pytest.mark.parametrize("fairness, keys", [
    ("weak", {"P_E", "P_D", "CONTROLADOR"}),
    ("strong-actions", None),
])
def test_the_json_fairness_keys_are_as_documented(capsys, write, fairness, keys):
    """docs/json.md: a machine's name per machine; under action fairness `machine: action text`."""
    system = esm.load(write(BIPED)).system()
    spec = write(BIPED + "\nproperty lifts : always eventually P_E@T_E\n")
    _, data = run_json(capsys, spec, "--fairness", fairness)
    if keys is None:
        keys = {f"{m.name}: {a.text}" for m in system.machines for a in m.actions}
    assert set(data["fairness"]) == keys and set(data["fairness"].values()) == {fairness.split("-")[0]}


def test_the_trace_table_shows_an_update_blocks_assignments(capsys):
    # Peterson's internal steps differ only by their update blocks: each row says which it took.
    from pathlib import Path

    spec = Path(__file__).resolve().parent.parent / "specs" / "peterson-broken.esm"
    assert main(["check", str(spec)]) == 1
    out = capsys.readouterr().out
    assert "(Looked→Raised { flag[0] := true })" in out
