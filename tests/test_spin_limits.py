"""SPIN's limits in `esm export --promela`: 32-bit values (a variable that cannot be represented
is refused, an expression that may overflow is warned about, at file:line:column), SPIN's limit
on d_steps followed by a statement, and `next`, which Debian's SPIN cannot read in an `ltl`
claim (written as a never claim from esm's automaton). Skipped without `spin` or `gcc`."""
from __future__ import annotations

import re
import subprocess

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from test_export_promela import GCC, HEAVY, SPIN, _agree, _run
from test_fuzz import valid_specs

import esm
from esm.cli import main
from esm.export.promela import SPIN_FOLLOWED_D_STEPS, export_promela, to_promela

pytestmark = pytest.mark.skipif(SPIN is None or GCC is None, reason="needs `spin` and `gcc` on PATH")

WIDE = """esm A {
  activity x : {P, Q} = P
  data n : 0..70000 = 0
  data m : 0..4611686018427387903 = 0
  events go
  actions { P -> Q : go[n : n + 1] }
}
"""

SQUARE = """esm A {
  activity x : {P, Q} = P
  data n : 0..70000 = 0
  events go
  actions { P -> Q : [n * n > 5] go[n : n + 1]
            Q -> P : go[n : n / 2] }
}
property small : always n * 2 < 200000
property big : always n * n * 2 >= 0
"""


def test_a_variable_past_32_bits_is_refused_at_its_declaration(tmp_path, capsys):
    spec = tmp_path / "wide.esm"
    spec.write_text(WIDE)
    out = tmp_path / "wide.pml"
    assert main(["export", str(spec), "--promela", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{spec}:4:3: error: the variable `A.m` : 0..4611686018427387903 cannot be exported" in err
    assert "data m : 0..4611686018427387903 = 0\n      ^" in err and "hint:" in err
    assert not out.exists()


def test_an_expression_past_32_bits_is_warned_about_where_it_is_written(tmp_path, capsys):
    spec = tmp_path / "square.esm"
    spec.write_text(SQUARE)
    assert main(["export", str(spec), "--promela", "-o", str(tmp_path / "square.pml")]) == 0
    err = capsys.readouterr().err
    assert f"{spec}:5:13: warning: `A.n * A.n` in `P -> Q : [n * n > 5] go[n : n + 1]` may take " \
           "values in 0..4,900,000,000, past Promela's int" in err
    assert f"{spec}:9:1: warning: `A.n * A.n` in property `big`" in err
    assert "property `small`" not in err  # 2n fits: no warning


@pytest.mark.parametrize("lo, hi, kind", [(0, 1, "bit"), (0, 255, "byte"), (-1, 255, "short"),
                                          (0, 32768, "int"), (-2**31, 2**31 - 1, "int")])
def test_each_variable_gets_the_narrowest_type_that_holds_it(lo, hi, kind):
    system = esm.loads(f"esm A {{ activity x : {{P}} = P\n data v : {lo}..{hi} = {max(lo, 0)}\n"
                       " actions { P -> P } }\n").system()
    assert re.search(rf"^  {kind} v = ", export_promela(system).text, re.M)


def test_one_past_int_is_refused():
    with pytest.raises(esm.SpecError, match="cannot be exported to Promela"):
        to_promela(esm.loads("esm A { activity x : {P} = P\n data v : -2147483649..0 = 0\n"
                             " actions { P -> P } }\n").system())


def _chain(n: int, end: bool) -> str:
    """One machine stepping round n activities, each step with an update: n d_steps."""
    steps = "\n".join(f"    A{i} -> A{(i + 1) % n} : go[v : 1 - v]" for i in range(n))
    return (f"esm Chain {{\n  activity s : {{{', '.join(f'A{i}' for i in range(n))}}} = A0\n"
            f"  data v : 0..1 = 0\n  events go\n  actions {{\n{steps}\n  }}\n}}\n"
            "property p : always v <= 1\n" + ("end v = 0\n" if end else ""))


def _followed_d_steps(pml: str) -> int:
    """d_steps followed by a statement, and `if`s of them followed by one (what SPIN counts)."""
    return len(re.findall(r"^\s*:: d_step \{.*\}; goto", pml, re.M)) + pml.count("fi; goto")


@pytest.mark.parametrize("n, end", [(SPIN_FOLLOWED_D_STEPS + 54, False), (1100, True)],
                         ids=["process-form-past-the-limit", "end-written-twice"])
def test_spin_accepts_more_d_steps_than_its_limit(n, end, tmp_path):
    """SPIN refuses more than 2,046 d_steps followed by a statement ("d_step sequence too
    long"). A process form past it is written in the product form (the header says why); the
    product form with `end` writes each copy's steps that leave it as one `if`."""
    system = esm.loads(_chain(n, end), "chain.esm").system()
    pml = to_promela(system)
    assert _followed_d_steps(pml) <= 2
    if not end:
        header = " ".join(pml[:pml.index("*/")].replace("\n *", " ").split())
        assert "would pass SPIN's limits" in header and "d_step sequence too long" in header
    (tmp_path / "model.pml").write_text(pml)
    _run([SPIN, "-o1", "-o2", "-o3", "-a", "model.pml"], tmp_path)
    if HEAVY or not end:  # pan.c of 4,400 d_steps takes a minute to compile
        _agree(system, tmp_path)


def test_the_process_form_groups_the_d_steps_of_one_destination(tmp_path):
    system = esm.loads(_chain(3, False).replace("    A2 -> A0 : go[v : 1 - v]",
                                                "    A2 -> A0 : go[v : 1 - v]\n    A2 -> A0 : go[v : 0]"),
                       "chain.esm").system()
    pml = to_promela(system)
    assert _followed_d_steps(pml) == 3 and pml.count("fi; goto") == 1
    _agree(system, tmp_path)


NEXT = """esm A {
  activity x : {P, Q, R} = P
  data y : 0..2 = 0
  events go
  actions { P -> Q : go[y : 1]
            Q -> R
            R -> P : go[y : (y + 1) % 3]
            R -> R : [y = 2] }
}
property after_p : always (A@P -> next A@Q)
property after_q : always (A@Q -> next A@P)
property twice : always (y = 1 -> next next eventually y = 2)
property plain : always eventually A@P
"""


def test_a_property_with_next_is_a_never_claim_spin_reads(tmp_path):
    system = esm.loads(NEXT, "next.esm").system()
    pml = to_promela(system)
    assert re.findall(r"^never (\w+) \{", pml, re.M) == ["after_p", "after_q", "twice"]
    assert "ltl plain" in pml and " X " not in pml
    _agree(system, tmp_path)  # after_q fails, the others hold: SPIN's verdicts are esm's


@settings(max_examples=100 if HEAVY else 6, deadline=None,
          phases=list(Phase) if HEAVY else [Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(valid_specs())
def test_spin_agrees_on_next_in_random_specs(tmp_path_factory, src):
    """`next` over random specs' invariants, deadlocks included (where both stutter)."""
    found = re.search(r"^property \w+ : always (.*)$", src, re.M)
    f = found.group(1) if found else "true"
    src += (f"property nx1 : always (({f}) -> next not ({f}))\n"
            f"property nx2 : eventually (next ({f}) and next next not ({f}))\n")
    _agree(esm.loads(src, "random.esm").system(), tmp_path_factory.mktemp("next"))


def test_spin_rejects_next_in_an_ltl_claim_so_the_claim_must_be_a_never_claim(tmp_path):
    """Why: Debian's SPIN (built without -DNXT) refuses `X` in an `ltl` formula."""
    (tmp_path / "x.pml").write_text("byte x;\nactive proctype P() { do :: x = 1 - x od }\n"
                                    "ltl p { [] (x == 0 -> X (x == 1)) }\n")
    done = subprocess.run([SPIN, "-a", "x.pml"], cwd=tmp_path, capture_output=True, text=True)
    if done.returncode == 0:
        pytest.skip("this SPIN reads `X`; the never claim is still right")
    assert "saw 'X'" in done.stdout + done.stderr


def test_a_next_property_too_large_to_write_is_left_out_with_a_note(monkeypatch):
    from esm.check.ltl import TableauTooLarge

    def too_large(f):
        raise TableauTooLarge("its automaton's tableau needs more than 100,000 steps")

    monkeypatch.setattr("esm.export.never.violation_automaton", too_large)
    exported = export_promela(esm.loads(NEXT, "next.esm").system())
    assert "/* property after_p (always (A@P -> next A@Q)) is not exported: its automaton is too large" \
        in exported.text and "never after_p" not in exported.text and "ltl plain" in exported.text
    assert [w.pos.line for w in exported.warnings] == [10, 11, 12]
    assert "property `after_p` is not exported" in exported.warnings[0].message


@pytest.mark.parametrize("src", [
    "esm A {\n  activity x : {P, Q} = P\n  data v[0..299] : 0..70000 = 0\n  events go\n"
    "  actions { P -> Q : go[v[0] : 1] }\n}\nproperty p : always v[0] <= 1\n",
    "shared v[0..299] : 0..70000 = 0\nesm A {\n  activity x : {P, Q} = P\n"
    "  actions { P -> Q : { v[0] := 1 } }\n}\nproperty p : always v[0] <= 1\n"],
    ids=["process-form", "product-form"])
def test_the_header_gives_the_vectorsz_a_large_state_needs(src, tmp_path):
    """pan's default state vector holds 1,024 bytes ("VECTORSZ too small" past it): the
    header's gcc lines give a larger one, and pan then counts esm's states."""
    pml = to_promela(esm.loads(src).system())
    header = pml[:pml.index("*/")]
    assert all("-DVECTORSZ=" in line for line in header.splitlines() if "gcc " in line)
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "model.pml").write_text(pml)
    _run([SPIN, "-o1", "-o2", "-o3", "-a", "model.pml"], tmp_path / "plain")
    _run([GCC, "-DNOREDUCE", "-DNOCLAIM", "-o", "pan", "pan.c"], tmp_path / "plain")
    out = subprocess.run(["./pan", "-E"], cwd=tmp_path / "plain", capture_output=True, text=True).stdout
    assert "VECTORSZ too small" in out  # without it
    _agree(esm.loads(src).system(), tmp_path)  # with it (tests/test_export_promela.py's Pan reads the header)
