"""DVE import (docs/import.md): `esm import`, every command reading a `.dve` directly, the
translation's semantics (left-to-right effects, channels shared by several processes) checked by
state counts worked out by hand, and refusals positioned in the `.dve`."""
from __future__ import annotations

import os

import pytest

import esm
from esm.api import import_dve
from esm.cli import main
from esm.cli.exits import EXIT_INPUT, EXIT_OK, EXIT_VIOLATION

HANDSHAKE = os.path.join(os.path.dirname(__file__), "..", "specs", "handshake.dve")

COUNTER = """\
byte x;
process P {
  state s;
  init s;
  trans s -> s { guard x < 3; effect x = x + 1; };
}
system async;
"""


def written(directory, text: str, name: str = "model.dve") -> str:
    """The path of a new file `name` holding `text`."""
    (directory / name).write_text(text, encoding="utf-8")
    return str(directory / name)


def states(model: str) -> int:
    """The reachable states of a DVE model (deadlocks not checked), on both engines, which agree."""
    system = esm.loads(import_dve(model, "m.dve"), "m.esm").system()
    counts = {engine: esm.Spec("m", "", {"s": system}).check(engine=engine, deadlock=False).states
              for engine in ("reference", "numpy")}
    assert len(set(counts.values())) == 1, counts
    return counts["reference"]


# ---------------------------------------------------------------- the command line


def test_import_writes_the_spec_to_stdout_and_it_loads(capsys):
    assert main(["import", HANDSHAKE]) == EXIT_OK
    out, err = capsys.readouterr()
    assert out.startswith("# Imported from ") and err == ""
    assert esm.loads(out, "handshake.esm").system().name == "handshake"


def test_import_o_writes_a_file_atomically(capsys, tmp_path):
    target = tmp_path / "h.esm"
    assert main(["import", HANDSHAKE, "-o", str(target)]) == EXIT_OK
    assert capsys.readouterr().out == f"wrote {target}\n"
    assert [p.name for p in tmp_path.iterdir()] == ["h.esm"]  # no temporary file left behind
    assert esm.load(target).check().states == 240


def test_import_o_dash_is_stdout(capsys):
    assert main(["import", HANDSHAKE, "-o", "-"]) == EXIT_OK
    assert capsys.readouterr().out.startswith("# Imported from ")


def test_import_refuses_what_is_not_dve(capsys, tmp_path):
    path = written(tmp_path, "esm P { activity s : {A} = A }\nsystem S = P\n", "p.esm")
    assert main(["import", path]) == EXIT_INPUT
    assert "esm import reads DVE models" in capsys.readouterr().err


def test_a_refusal_leaves_no_output_and_is_positioned_in_the_dve(capsys, tmp_path):
    path = written(tmp_path, "byte x;\nprocess P { state s, t; init s; commit t; trans s -> t {}; }\nsystem async;\n")
    target = tmp_path / "out.esm"
    assert main(["import", path, "-o", str(target)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert f"{path}:2:9: error: committed states (`commit t`) are not in esm's language yet" in err
    assert "process P { state s, t;" in err and "\n            ^" in err
    assert not target.exists()


def test_a_syntax_error_is_positioned_in_the_dve(capsys, tmp_path):
    path = written(tmp_path, "byte x;\nprocess P { state s; init s; trans s -> s { effect x = ; }; }\nsystem async;\n")
    assert main(["check", path]) == EXIT_INPUT
    assert f"{path}:2:" in capsys.readouterr().err


def test_check_reads_a_dve_directly(capsys):
    assert main(["check", HANDSHAKE]) == EXIT_OK
    out = capsys.readouterr().out
    assert "system handshake: 2 machines" in out and "240 states, 300 transitions" in out


def test_a_deadlock_of_a_dve_is_reported_with_its_names(capsys, tmp_path):
    assert main(["check", written(tmp_path, COUNTER)]) == EXIT_VIOLATION
    out = capsys.readouterr().out
    assert "deadlock           FOUND" in out and "x: 2→3" in out


@pytest.mark.parametrize("command", [["export", "--promela", "-o", "-"], ["diagram", "-o", "OUT.dot"]])
def test_every_command_reads_a_dve(capsys, tmp_path, command):
    argv = [a.replace("OUT", str(tmp_path / "m")) for a in command]
    assert main([argv[0], HANDSHAKE, *argv[1:]]) == EXIT_OK
    out = capsys.readouterr().out
    assert "Producer" in out or (tmp_path / "m.dot").read_text().count("Producer")


def test_load_names_the_imported_text():
    spec = esm.load(HANDSHAKE)
    assert spec.filename.endswith("handshake.dve (imported)")
    assert spec.source.startswith("# Imported from ")


# ---------------------------------------------------------------- semantics, counted by hand


def test_an_effect_runs_left_to_right():
    # x = x + 1, y = x: y sees the new x, so y follows x (x, y) = (0,0), (1,1), (2,2), (3,3).
    model = COUNTER.replace("effect x = x + 1;", "effect x = x + 1, y = x;").replace("byte x;", "byte x, y;")
    assert states(model) == 4
    assert "y := x + 1" in import_dve(model, "m.dve")


def test_an_element_assigned_at_a_run_time_index_is_seen_by_later_assignments():
    # a[i] = 1, b = a[0]: b is 1 exactly when i was 0.
    model = """byte a[2], i, b;
process P { state s, t; init s;
  trans s -> t { effect a[i] = 1, b = a[0]; }, s -> s { guard i == 0; effect i = 1; }; }
system async;"""
    system = esm.loads(import_dve(model, "m.dve"), "m.esm").system()
    result = esm.Spec("m", "", {"s": system}).check(deadlock=False)
    # (s,i=0) (t,a0=1,b=1) (s,i=1) (t,a1=1,b=0)
    assert result.states == 4


def test_a_channel_shared_by_three_processes_pairs_each_sender_with_each_receiver():
    # Two senders offer their own constant; one receiver takes either, once.
    model = """byte got;
channel c;
process A { state s, d; init s; trans s -> d { sync c!1; }; }
process B { state s, d; init s; trans s -> d { sync c!2; }; }
process R { state w, d; init w; trans w -> d { sync c?got; }; }
system async;"""
    text = import_dve(model, "m.dve")
    assert "c_A_R!1" in text and "c_B_R!2" in text
    assert states(model) == 3  # initial, A's handshake (got=1), B's (got=2)


def test_a_condition_as_an_integer_and_an_integer_as_a_condition():
    model = """byte x, y;
process P { state s; init s;
  trans s -> s { guard x; effect x = 0; }, s -> s { guard not y; effect y = (x == 0), x = 1; }; }
system async;"""
    text = import_dve(model, "m.dve")
    assert "[x != 0]" in text and "if x = 0 then 1 else 0" in text
    assert states(model) == 3  # (0,0) (1,1) (0,1)


# ---------------------------------------------------------------- refusals


REFUSED = [
    ("process Q { state s; init s; commit s; }", "committed states (`commit s`)"),
    ("const byte K[2] = {1, 2};", "a constant array is not in esm's language"),
    ("process Q { state s; init s; accept s; }", "accepting states belong to a property process"),
]


@pytest.mark.parametrize("declaration, message", REFUSED, ids=[m for _, m in REFUSED])
def test_an_unsupported_construct_is_refused_at_its_position(declaration, message):
    model = f"process P {{ state s; init s; }}\n{declaration}\nsystem async;\n"
    with pytest.raises(esm.SpecError) as caught:
        import_dve(model, "m.dve")
    found = [d for d in caught.value.diagnostics if message in d.message]
    assert found and found[0].pos.line == 2, str(caught.value)


def test_bitwise_operators_keep_cs_meaning():
    # C's `&` binds more loosely than `==`: `x & 1 == 1` is `x & (1 == 1)`, i.e. x & 1.
    model = COUNTER.replace("guard x < 3;", "guard (x & 1 == 1) == 0 && x < 6;").replace(
        "effect x = x + 1;", "effect x = (x + 1) << 1 >> 1 ^ 0;")
    text = import_dve(model, "m.dve")
    assert "(x & (if 1 = 1 then 1 else 0))" in text
    assert states(model) == 2  # x = 0 steps to 1, where x & 1 is 1 and the guard is false


def test_another_processs_state_is_read_with_at():
    model = """process A { state s, t; init s; trans s -> t { guard B.t; }; }
process B { state s, t; init s; trans s -> t { guard A.s; }; }
system async;"""
    assert "s -> t : [B@t]" in import_dve(model, "m.dve")
    assert states(model) == 3  # (s, s), then B steps (A is at s), then A (B is at t)


def test_a_receive_into_an_element_chosen_at_run_time():
    model = """byte buf[2], n;
channel c;
process S { byte v = 1; state s; init s; trans s -> s { guard v < 3; sync c!v; effect v = v + 1; }; }
process R { state w; init w; trans w -> w { guard n < 2; sync c?buf[n]; effect n = n + 1; }; }
system async;"""
    assert "c?buf[n]" in import_dve(model, "m.dve")
    assert states(model) == 3  # buf = [0, 0], [1, 0], [1, 2]
