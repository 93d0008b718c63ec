"""Bad input: each gets a clear message and a documented exit code — never a traceback, a hang or
a memory blow-up."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from frontend_helpers import BIPED

import esm
from esm.base.errors import SpecError
from esm.cli import main
from esm.cli.exits import EXIT_INPUT, EXIT_LIMIT, EXIT_OK

ROOT = Path(__file__).resolve().parent.parent

GUARD = "esm A {\n  activity x : {S, T} = S\n  data y : 0..3 = 0\n  actions {\n    S -> T : [%s]\n    T -> S\n  }\n}\n"


def check_file(capsys, path, *argv) -> tuple[int, str, str]:
    code = main(["check", str(path), *argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def spec_error(src: str) -> SpecError:
    with pytest.raises(SpecError) as info:
        esm.loads(src, "bad.esm")
    assert info.value.diagnostics and info.value.render()
    return info.value


# ---------------------------------------------------------------- files


def test_missing_file(capsys, tmp_path):
    code, out, err = check_file(capsys, tmp_path / "missing.esm")
    assert code == EXIT_INPUT and "no such file" in err and out == ""


def test_directory_instead_of_file(capsys, tmp_path):
    code, _, err = check_file(capsys, tmp_path)
    assert code == EXIT_INPUT and "is a directory" in err


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root reads any file")
def test_unreadable_file(capsys, tmp_path):
    path = tmp_path / "secret.esm"
    path.write_text(BIPED)
    path.chmod(0)
    try:
        code, _, err = check_file(capsys, path)
    finally:
        path.chmod(0o644)
    assert code == EXIT_INPUT and "permission denied" in err


def test_unreadable_file_via_read_error(capsys, tmp_path, monkeypatch):
    """Whoever runs the tests (even root), an OSError while reading is an input error."""
    path = tmp_path / "spec.esm"
    path.write_text(BIPED)

    def refuse(path, *limit):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr("esm.base.files._read_capped", refuse)
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT and err.strip() == f"esm: error: {path}: permission denied"


def test_non_utf8_bytes(capsys, tmp_path):
    path = tmp_path / "latin1.esm"
    path.write_bytes(BIPED.replace("# ", "").encode() + b"\n# \xe9t\xe9\n")
    code, out, err = check_file(capsys, path)
    lines = BIPED.count("\n") + 2
    assert code == EXIT_INPUT and out == ""
    assert f"{path}:{lines}:3: file is not UTF-8 text (byte 0xe9)" in err


def test_utf8_bom_is_accepted(capsys, tmp_path):
    path = tmp_path / "bom.esm"
    path.write_bytes(b"\xef\xbb\xbf" + BIPED.encode())
    assert check_file(capsys, path)[0] == EXIT_OK


def test_binary_file(capsys, tmp_path):
    path = tmp_path / "binary.esm"
    path.write_bytes(bytes(range(256)) * 4)
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT and "not UTF-8" in err


def test_nul_bytes_in_utf8_text(capsys, tmp_path):
    path = tmp_path / "nul.esm"
    path.write_text("esm A {\x00 activity x : {S} = S }\n")
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT and f"{path}:1:8: error: unexpected character" in err


def test_empty_file(capsys, tmp_path):
    path = tmp_path / "empty.esm"
    path.write_text("")
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT and f"{path}:1:1: error: the file declares nothing" in err


def test_only_comments(capsys, tmp_path):
    path = tmp_path / "comments.esm"
    path.write_text("# nothing here\n// nor here\n")
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT and "declares nothing" in err


def test_huge_file_is_refused_before_reading(capsys, tmp_path):
    path = tmp_path / "huge.esm"
    with open(path, "wb") as f:
        f.seek(17 * 1024 * 1024)
        f.write(b"\n")
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT and "the limit is" in err


def test_truncated_in_the_middle_of_a_machine(capsys, tmp_path):
    cut = BIPED.index("L3 -> L4")
    path = tmp_path / "cut.esm"
    path.write_text(BIPED[:cut + 5])  # ends in "L3 ->"
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT
    assert "error: the file ends in the middle of a declaration" in err
    assert "is a `}` or `)` missing?" in err


@pytest.mark.parametrize("cut", range(1, len(BIPED), 23))
def test_every_truncation_is_an_error_or_a_spec(cut):
    src = BIPED[:cut]
    try:
        esm.loads(src, "cut.esm").check(max_states=1000)
    except SpecError as exc:
        text = exc.render()
        assert text.startswith("cut.esm:") and ": error: " in text


# ---------------------------------------------------------------- deep nesting


def test_parentheses_nested_5000_deep(capsys, tmp_path):
    path = tmp_path / "deep.esm"
    path.write_text(GUARD % ("(" * 5000 + "y = 0" + ")" * 5000))
    t = time.monotonic()
    code, _, err = check_file(capsys, path)
    assert time.monotonic() - t < 10
    assert code == EXIT_INPUT
    assert f"{path}:5:" in err and "brackets nested more than 200 deep" in err


@pytest.mark.parametrize("guard", [
    "not " * 5000 + "y = 0",
    "-" * 5000 + "y = 0",
    " and ".join(["y = 0"] * 5000),
    " or ".join(["y = 0"] * 5000),
    "y" + " + 1" * 5000 + " = 0",
    "y = 0" + " -> y = 0" * 5000,
])
def test_long_chains_without_parentheses(guard):
    exc = spec_error(GUARD % guard)
    (d,) = exc.diagnostics
    assert d.pos.line == 5 and d.pos.column > 0
    assert "nested more than 200 deep" in d.message


def test_very_deep_chain_is_still_an_error_not_a_crash():
    exc = spec_error(GUARD % ("not " * 100_000 + "y = 0"))
    assert "too deep" in exc.diagnostics[0].message or "nested" in exc.diagnostics[0].message


@pytest.mark.parametrize("make", [
    lambda n: "not " * n + "y = 0",
    lambda n: " and ".join(["y = 0"] * n),
    lambda n: "y" + " + 1" * n + " >= 0",
    lambda n: "-" * n + "y <= 0",
    lambda n: "(" * n + "y = 0" + ")" * n,
])
def test_moderately_deep_expressions_check_fine(make):
    """Just under the limit, every stage (resolver, unparse, interpreter, explorer) copes."""
    src = (GUARD % make(150)) + f"property p : always {make(150)}\n"
    r = esm.loads(src).check()
    assert r.states == 2 and r.exploration.complete


def test_deep_property_in_a_property():
    src = "esm A { activity x : {S} = S }\nproperty p : always " + "not " * 3000 + "x = S\n"
    assert "nested" in spec_error(src).diagnostics[0].message


# ---------------------------------------------------------------- huge types and expansions


TRILLION = """
esm A {
  activity x : {S} = S
  data y : 0..999999999999 = 0
  events inc
  actions { S -> S : [y < 999999999999] inc[y : y + 1] }
}
property bounded : always y >= 0
"""


def test_trillion_valued_data_type_is_accepted_and_explored_lazily(capsys, tmp_path):
    t = time.monotonic()
    s = esm.loads(TRILLION)
    (y,) = s.system().machine("A").data
    assert (y.type.lo, y.type.hi) == (0, 999999999999)
    assert s.warnings == []  # the never-enabled check does not enumerate a trillion values
    path = tmp_path / "trillion.esm"
    path.write_text(TRILLION)
    code, out, _ = check_file(capsys, path, "--max-states", "2000")
    assert code == EXIT_LIMIT and "limit reached: stopped after 2,000 states" in out
    assert time.monotonic() - t < 10


def test_trillion_valued_type_with_few_reachable_values():
    src = TRILLION.replace("[y < 999999999999] inc[y : y + 1]", "inc[y : 5]")
    r = esm.loads(src).check()
    assert r.ok and r.states == 2


def test_type_bounds_beyond_64_bits_refused():
    exc = spec_error("esm A {\n  activity x : {S} = S\n  data y : 0..99999999999999999999\n}\n")
    (d,) = exc.diagnostics
    assert (d.pos.line, d.pos.column) == (3, 12) and "too large" in d.message


@pytest.mark.parametrize("decl", ["data x : 0..100000000000000000000 = 0",
                                  "data x : 100000000000000000000..100000000000000000001 = 100000000000000000000"])
def test_a_type_too_large_is_the_one_root_error_of_its_variables_uses(decl):
    """The variable is still declared (its type clamped): its guard, update, initial value and
    property say nothing more."""
    exc = spec_error(f"esm A {{\n  activity a : {{S, T}} = S\n  {decl}\n  actions {{\n"
                     "    S -> T : [x < 50000000000000000000] { x := x + 1 }\n  }\n}\n"
                     "system Y = A\nproperty p : always x * x >= 0\n")
    (d,) = exc.diagnostics
    assert d.message.endswith("is too large: bounds must lie within ±2^62") and d.pos.line == 3


def test_family_of_a_million(capsys, tmp_path):
    path = tmp_path / "family.esm"
    path.write_text("esm Leg[i : 0..1000000] {\n  activity x : {S} = S\n}\n")
    code, _, err = check_file(capsys, path)
    assert code == EXIT_INPUT
    assert f"{path}:1:13: error: range 0..1000000 has 1000001 members; at most 1024" in err
    assert err.count(": error: ") == 1  # and no spurious "declares no machine"


def test_family_product_of_parameters_capped():
    exc = spec_error("esm G[i : 0..999, j : 0..999] {\n  activity x : {S} = S\n}\n")
    assert "more than 1024 members" in exc.diagnostics[0].message


def test_for_loop_of_a_hundred_million():
    src = "esm A {\n  activity x : {S} = S\n  actions {\n    for j in 0..100000000 { S -> S }\n  }\n}\n"
    (d,) = spec_error(src).diagnostics
    assert (d.pos.line, d.pos.column) == (4, 14)
    assert "100000001 members; at most 10000" in d.message


def test_nested_for_loops_are_each_capped():
    src = ("esm A {\n  activity x : {S} = S\n  actions {\n    for j in 0..9999 { for k in 0..9999 { S -> S } }\n"
           "  }\n}\n")
    t = time.monotonic()
    try:
        esm.loads(src)
    except SpecError as exc:
        assert "expand" in exc.render() or "too" in exc.render()
    else:
        pytest.fail("a hundred million actions were accepted")
    assert time.monotonic() - t < 20


def test_enumeration_of_a_hundred_million():
    src = "esm A {\n  activity x : {V[0..100000000]} = V[0]\n}\n"
    (d,) = spec_error(src).diagnostics
    assert (d.pos.line, d.pos.column) == (2, 19)
    assert "at most 10000" in d.message


def test_indexed_channels_product_capped():
    src = "esm A {\n  activity x : {S} = S\n  channels c[0..9999, 0..9999]\n}\n"
    assert "more than 10000 names" in spec_error(src).diagnostics[0].message


def test_wide_quantifiers_are_fine():
    src = GUARD % "y = 0" + ("property p : always forall i in 0..5000 : y + i >= 0\n"
                             "property q : always exists i in 0..5000 : y = i\n"
                             "property c : always count(i in 0..5000 : y <= i) > 0\n")
    r = esm.loads(src).check()
    assert r.ok and all(p.holds for p in r.properties)


def test_quantifier_range_capped():
    src = GUARD % "y = 0" + "property p : always forall i in 0..100000000 : y >= 0\n"
    assert "at most 10000" in spec_error(src).diagnostics[0].message


# ---------------------------------------------------------------- the real CLI, in a subprocess


def run_cli(*argv, timeout=60):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "esm", *argv], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("content", [
    b"",
    b"\xff\xfe garbage",
    ("esm A {\n  activity x : {S} = S\n  data y : 0..1 = 0\n  actions { S -> S : [" + "(" * 5000 + "y = 0"
     + ")" * 5000 + "] }\n}\n").encode(),
    ("esm A {\n  activity x : {S} = S\n  data y : 0..1 = 0\n  actions { S -> S : [" + "not " * 5000
     + "y = 0] }\n}\n").encode(),
    BIPED[: BIPED.index("L3 -> L4") + 5].encode(),
    b"esm Leg[i : 0..1000000] { activity x : {S} = S }\n",
])
def test_subprocess_bad_inputs_exit_2_without_traceback(tmp_path, content):
    path = tmp_path / "bad.esm"
    path.write_bytes(content)
    proc = run_cli("check", str(path))
    assert proc.returncode == EXIT_INPUT, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert proc.stderr.startswith((f"{path}:", f"esm: error: {path}"))


def test_subprocess_trillion_with_limit(tmp_path):
    path = tmp_path / "trillion.esm"
    path.write_text(TRILLION)
    proc = run_cli("check", str(path), "--max-states", "5000", "-q")
    assert proc.returncode == EXIT_LIMIT and "Traceback" not in proc.stderr
    assert "limit reached" in proc.stdout


def test_subprocess_missing_file():
    proc = run_cli("check", "/nonexistent/spec.esm")
    assert proc.returncode == EXIT_INPUT
    assert proc.stderr.strip() == "esm: error: /nonexistent/spec.esm: no such file"


def test_family_times_for_loop_is_capped():
    src = "esm A[i : 0..1000] {\n  activity x : {S} = S\n  actions {\n    for j in 0..9999 { S -> S }\n  }\n}\n"
    t = time.monotonic()
    exc = spec_error(src)
    assert time.monotonic() - t < 20
    (d,) = [d for d in exc.diagnostics if d.severity == "error"]
    assert (d.pos.line, d.pos.column) == (4, 24) and "more than 100,000 basic actions" in d.message


def test_family_times_indexed_declarations_is_capped():
    src = ("esm A[i : 0..1023] {\n  activity x : {V[0..9999]} = V[0]\n  data y[0..9999] : bool\n"
           "  channels c[0..9999]\n}\n")
    t = time.monotonic()
    exc = spec_error(src)
    assert time.monotonic() - t < 30
    assert "more than 500,000 indexed names" in exc.render()


def test_thousands_of_errors_print_the_first_fifty_and_a_count(tmp_path, capsys):
    """One mistake repeated (here 120 unknown activities) is shown once, not as a flood."""
    spec = tmp_path / "many.esm"
    spec.write_text("esm M { activity a : {S} = S\n actions {\n"
                    + "\n".join(f" S -> X{i}" for i in range(120)) + "\n} }\n")
    assert main(["check", str(spec)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count(": error: ") == 50
    assert err.rstrip().endswith("… and 70 more (the first 50 are shown; fix these first)")


def test_check_reads_the_spec_from_standard_input_given_as_a_dash(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def check(text: str, *more: str):
        return subprocess.run([sys.executable, "-m", "esm", "check", "-", *more], cwd=tmp_path, env=env,
                              input=text, capture_output=True, text=True, timeout=60)

    done = check(BIPED, "--json")
    assert done.returncode == 0, done.stderr
    assert '"file": "<stdin>"' in done.stdout and '"states": 14' in done.stdout
    bad = check(BIPED.replace("L2 -> L1", "L2 -> L9"))
    assert bad.returncode == EXIT_INPUT and bad.stderr.startswith("<stdin>:")
    assert "`L9` is not an activity of `CONTROLADOR`" in bad.stderr
