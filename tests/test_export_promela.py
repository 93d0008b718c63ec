"""`esm export --promela` cross-checked with SPIN: the exported model must have esm's product.

For every spec in specs/ and for random valid specs (hypothesis), SPIN (`spin -o1 -o2 -o3 -a`,
pan compiled with -DNOREDUCE) must store exactly esm's reachable states, count esm's
transitions plus one (SPIN counts the arrival in the initial state), find a deadlock exactly
when esm does, fail an assertion exactly when esm finds a run-time error, and agree on every
property's verdict. Random specs run on a sample here; ESM_HEAVY=1 (`make test-all`) runs many.
Skipped when `spin` or `gcc` is missing."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from test_fuzz import valid_specs
from test_part_two import part_two_specs
from test_time import timed_specs

import esm
from esm.check.reference import explore
from esm.check.verdicts import check
from esm.cli import main
from esm.export.promela import to_promela

ROOT = Path(__file__).resolve().parent.parent
SPIN, GCC = shutil.which("spin"), shutil.which("gcc")
pytestmark = pytest.mark.skipif(
    SPIN is None or GCC is None,
    reason="SPIN cross-check needs `spin` and `gcc` on PATH (Debian/Ubuntu: apt-get install spin gcc)")
HEAVY = bool(os.environ.get("ESM_HEAVY"))


def _run(cmd: list[str], cwd: Path) -> str:
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{' '.join(cmd)} failed:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    return done.stdout


class Pan:
    """SPIN's verifier for one exported model: counting states (no claim) and checking claims."""

    def __init__(self, pml: str, workdir: Path):
        self.dir = workdir
        (workdir / "model.pml").write_text(pml)
        _run([SPIN, "-o1", "-o2", "-o3", "-a", "model.pml"], workdir)
        vector = re.findall(r"-DVECTORSZ=\d+", pml[:pml.index("*/")])[:1]  # as the header says
        _run([GCC, "-O0", "-DNOREDUCE", *vector, "-DNOCLAIM", "-o", "count", "pan.c"], workdir)
        self.has_claims = "\nltl " in pml or "\nnever " in pml
        if self.has_claims:
            _run([GCC, "-O0", "-DNOREDUCE", *vector, "-DNFAIR=8", "-o", "claims", "pan.c"], workdir)

    def _pan(self, exe: str, *flags: str) -> str:
        cmd = [str(self.dir / exe), "-m200000", *flags]
        out = subprocess.run(cmd, cwd=self.dir, capture_output=True, text=True, timeout=300).stdout
        assert "max search depth too small" not in out
        return out

    def counts(self) -> dict:
        full = self._pan("count", "-E")  # -E: deadlocks are not errors, so all is stored
        plain = self._pan("count")
        return {"stored": int(re.search(r"(\d+) states, stored", full).group(1)),
                "transitions": int(re.search(r"(\d+) transitions \(= stored\+matched\)", full).group(1)),
                "assertion": "assertion violated" in full,
                "deadlock": re.search(r"pan:\d+: invalid end state", plain) is not None}

    def claim_fails(self, name: str, fair: bool = False) -> bool:
        out = self._pan("claims", "-a", "-E", *(["-f"] if fair else []), "-N", name)
        errors = re.search(r"errors: (\d+)", out)
        assert errors, out
        return int(errors.group(1)) > 0


def _claim(pml: str, p) -> str:
    """The name of the claim (an `ltl` formula, or a `never` claim for `next`) of property `p`."""
    return re.search(rf"^(?:ltl|never) (\w+) \{{.*/\* {re.escape(_comment_text(p.text)[:40])}", pml, re.M).group(1)


def _comment_text(text: str) -> str:
    return text.replace("*/", "* /")


def _agree(system, workdir: Path) -> None:
    """Assert that SPIN, on the export of `system`, finds what esm finds."""
    pml = to_promela(system)
    pan = Pan(pml, workdir)
    ours = explore(system, stop_early=False)
    assert ours.complete
    spin = pan.counts()
    assert spin["assertion"] == (ours.runtime_error is not None), pml
    if ours.runtime_error is not None:
        return  # SPIN stops at the first failed assertion; esm explores on past it
    assert (spin["stored"], spin["transitions"]) == (ours.states, ours.transitions + 1), pml
    assert spin["deadlock"] == (ours.deadlock is not None)
    result = check(system, fairness="none", engine="reference")
    for p in system.properties:
        if p.kind == "bounded":  # LTL cannot count ticks: left out, with a comment saying so
            assert f"property {p.name} (" in pml and "is not exported" in pml
            continue
        claim = _claim(pml, p)
        # A `reachable P` is exported as the claim `[] !P`: its violation is P's witness.
        fails = result.verdict(p.name).holds is (True if p.kind == "reachable" else False)
        assert pan.claim_fails(claim) == fails, (p.name, pml)


# Every spec of specs/ and examples/ through _agree: the seam matrix, tests/test_seams.py.


def test_weak_fairness_is_spins_f(tmp_path):
    system = esm.load(ROOT / "specs" / "biped-live.esm").system()
    pml = to_promela(system)
    assert "SPIN's `-f`" in pml
    pan = Pan(pml, tmp_path)
    weak = check(system, fairness="weak", engine="reference")
    for p in system.properties:
        claim = _claim(pml, p)
        assert pan.claim_fails(claim, fair=True) == (weak.verdict(p.name).holds is False), p.name


@settings(max_examples=200 if HEAVY else 12, deadline=None,
          phases=list(Phase) if HEAVY else [Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(valid_specs())
def test_spin_agrees_on_random_specs(tmp_path_factory, src):
    """Guards, simultaneous updates, handshakes with values, divisions by zero and values
    outside their types (esm's run-time errors, SPIN's failed assertions)."""
    _agree(esm.loads(src, "random.esm").system(), tmp_path_factory.mktemp("random"))


@settings(max_examples=100 if HEAVY else 8, deadline=None,
          phases=list(Phase) if HEAVY else [Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(part_two_specs())
def test_spin_agrees_on_random_part_two_specs(tmp_path_factory, src):
    """Shared variables, update blocks, a sync event and a (lossy) fifo channel, through the
    product form of the export."""
    try:
        system = esm.loads(src, "random.esm").system()
    except esm.SpecError:
        return  # a static error (a variable assigned twice in one sync step): nothing to export
    _agree(system, tmp_path_factory.mktemp("random2"))


@settings(max_examples=100 if HEAVY else 6, deadline=None,
          phases=list(Phase) if HEAVY else [Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(timed_specs())
def test_spin_agrees_on_random_timed_specs(tmp_path_factory, src):
    """Time (section 16): timers as globals, resets in each d_step, `tick` as one more option;
    its bounded-response properties are left out of the claims (LTL cannot count ticks)."""
    _agree(esm.loads(src, "random.esm").system(), tmp_path_factory.mktemp("timed"))


def test_the_command_writes_the_model(tmp_path, capsys):
    out = tmp_path / "biped.pml"
    assert main(["export", str(ROOT / "specs" / "biped.esm"), "--promela", "-o", str(out)]) == 0
    text = out.read_text()
    assert "active proctype CONTROLADOR()" in text
    assert "ltl never_both_in_transfer" in text
    assert capsys.readouterr().out == f"wrote {out}\n"


def test_names_spin_reserves_are_renamed(tmp_path):
    system = esm.loads("esm run { activity do : {od, skip} = od\n data nfull : 0..1\n events goto\n"
                       " actions { od -> skip : goto[nfull : 1]\n skip -> od } }\n"
                       "property chan : always run.nfull <= 1\n").system()
    pml = to_promela(system)
    assert "active proctype e_run()" in pml and "e_nfull = 1" in pml and "ltl e_chan" in pml
    Pan(pml, tmp_path)  # SPIN accepts it


# Section 13 and 14 in the export: each construct in guards, updates, send terms and properties.
EXPRESSIONS = """
esm A {
  activity x : {P, Q} = P
  data y : -2..3 = 0
  data z : {U, V} = U
  channels c
  events ev
  actions {
    P -> Q : [max(y, 1) <= 2] ev[y : if z = U then abs(y - 3) - 3 else min(y, 0) - 1,
                                 z : if y = 0 then V else U]
    Q -> P : ev[y : 6 / (y + 3) - 2]
    Q -> Q : [abs(y) < 2] c!(if z = V then max(y, 0) else 0)
  }
}
esm B {
  activity w : {R} = R
  data got : 0..3 = 0
  channels c
  actions { R -> R : [min(got, 2) < 2] c?got }
}
property r : always (if z = U then abs(y) else max(y, 0 - y) + 6 / y) < 9
property s : always min(y, 2) != 3 and abs(B.got - 1) <= 2
property t : reachable (if z = V then y else 0) = -1
property u : reachable max(y, B.got) = 3
"""

INDEXES = """
esm A {
  activity x : {P, Q} = P
  data y[0..3] : 0..2 = 0
  data k : 0..3 = 0
  events ev
  actions {
    P -> Q : [y[k] < 2] ev[y[k] : y[k] + 1, k : (k + 1) % 4]
    Q -> P : [k > 0] ev[y[k - 1] : y[(k + 2) % 4]]
    Q -> P
  }
}
property p : always y[k % 4] <= 2
property r : reachable (y[0] = 2)
property s : reachable (y[(k + 1) % 4] = 2 and k = 3)
"""

OUT_OF_RANGE = INDEXES.replace("(k + 1) % 4]", "(k + 1) % 5]").replace("0..3 = 0", "0..4 = 0")
# A `reachable` property of a system in the product form (it was an internal error there).
REACHABLE_SHARED = ("shared s : 0..1 = 0\nesm A { activity x : {P, Q} = P\n events ev\n"
                    " actions { P -> Q : [s = 0] ev\n Q -> P } }\n"
                    "property r : reachable s = 0 and x = Q\nproperty unreached : reachable s = 1\n")
TWICE = INDEXES.replace("ev[y[k] : y[k] + 1, k", "ev[y[k] : 1, y[(k + 4) % 4] : 2, k")


@pytest.mark.parametrize("src", [EXPRESSIONS, INDEXES, OUT_OF_RANGE, TWICE, (ROOT / "specs" / "leader-ring.esm")
                                 .read_text().replace("const N = 4", "const N = 3"), REACHABLE_SHARED],
                         ids=["expressions", "indexes", "out-of-range", "twice", "ring-of-3", "reachable-in-product-form"])
def test_spin_agrees_on_the_expressions_of_part_two(src, tmp_path):
    _agree(esm.loads(src).system(), tmp_path)


# `end F` (section 17): a state without a step satisfying F is a valid end for SPIN too.
ENDS = """
esm A {
  activity x : {P, Q, R, S} = P
  data y[0..1] : 0..2 = 0
  data k : 0..1 = 0
  events go
  actions {
    P -> Q : go[y[k] : 1, k : 1]
    P -> R : go[y[k] : 2]
    Q -> S
  }
}
"""


@pytest.mark.parametrize("ends, deadlock", [("end x = S or y[0] = 2\n", False), ("end x = S\n", True),
                                            ("end x = P\nend y[k] = 1\n", True),
                                            ("end k = 1 / (y[0] - 2) or x = R\nend x = S\n", True),
                                            ("end x = R or k = 1 / (y[0] - 2)\nend x = S\n", False)],
                         ids=["every-end", "one-end-left", "none-at-a-stop", "undefined-is-false", "short-circuit"])
def test_spin_accepts_the_valid_ends_esm_accepts(ends, deadlock, tmp_path):
    system = esm.loads(ENDS + ends).system()
    assert (explore(system, stop_early=False).deadlock is not None) is deadlock
    pml = to_promela(system)
    assert "end_valid:" in pml
    _agree(system, tmp_path)  # states, transitions, and SPIN's invalid end states are esm's deadlocks


def _with_end(src: str) -> str:
    """The random spec with an `end` declaring its first invariant's states valid ends: at some
    deadlocks it holds, at others not (its run-time errors make it false, as in esm)."""
    found = re.search(r"^property \w+ : always (.*)$", src, re.M)
    return src + (f"end {found.group(1)}\n" if found else "end false\n")


@settings(max_examples=100 if HEAVY else 10, deadline=None,
          phases=list(Phase) if HEAVY else [Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(valid_specs())
def test_spin_agrees_on_random_specs_with_ends(tmp_path_factory, src):
    """`end` read through each step's new values (guards, simultaneous updates, run-time indexes)."""
    _agree(esm.loads(_with_end(src), "random.esm").system(), tmp_path_factory.mktemp("ends"))


@pytest.mark.parametrize("plant", ["biped-plant", "hexapod-plant"])
def test_spin_agrees_on_plants_and_their_supervisors_with_ends(plant, tmp_path):
    """A plant with an `end` (the initial state), and the supervisor synthesised for it."""
    from esm.synthesis import synthesize

    spec = esm.load(ROOT / "specs" / f"{plant}.esm")
    first = spec.system().machines[0]
    text = spec.source + f"\nend {first.name}@{first.activities[first.activity.init]}\n"
    with_end = esm.loads(text, f"{plant}.esm")
    _agree(with_end.system(), tmp_path)
    written = synthesize(with_end.system(), with_end.source)
    controlled = esm.loads(written.text, "supervised.esm")
    (tmp_path / "supervised").mkdir()
    _agree(controlled.system(written.controlled), tmp_path / "supervised")


def test_spin_agrees_on_a_supervisor_that_stops(tmp_path):
    """A marked state without a step: the supervisor's file declares it `end`, SPIN sees no
    invalid end state."""
    from esm.synthesis import synthesize

    plant = esm.loads("sync start, finish\nuncontrollable finish\n"
                      "esm Job { activity x : {Idle, Busy, Done} = Idle\n  events start, finish\n"
                      "  actions { Idle -> Busy : start\n            Busy -> Done : finish } }\n")
    written = synthesize(plant.system(), plant.source, marked="x = Done")
    assert "end Supervisor@Done" in written.text
    system = esm.loads(written.text, "job.esm").system(written.controlled)
    assert explore(system, stop_early=False).deadlock is None
    _agree(system, tmp_path)


@pytest.mark.parametrize("machines", [5, 6, 10])
def test_the_headers_recipe_checks_a_claim_under_weak_fairness_with_any_number_of_machines(machines, tmp_path):
    """pan refuses `-f` with more than 4·NFAIR − 2 processes (the claim included; its default
    NFAIR=2 allows 6): the header's gcc line gives the -DNFAIR that the machines need."""
    spec = (f"esm P[i : 0..{machines - 1}] {{\n  activity a : {{S, T}} = S\n  actions {{ S -> T\n  T -> S }}\n}}\n"
            f"system Y = {' || '.join(f'P[{i}]' for i in range(machines))}\n"
            "property live : always eventually P[0]@T\n")
    pml = to_promela(esm.loads(spec).system())
    (gcc,) = re.findall(r"(gcc -DNOREDUCE(?: -DNFAIR=\d+)? -o pan pan\.c) && \./pan -a -N NAME", pml)
    assert ("-DNFAIR" in gcc) == (machines + 1 > 6)
    (tmp_path / "model.pml").write_text(pml)
    _run([SPIN, "-o1", "-o2", "-o3", "-a", "model.pml"], tmp_path)
    _run([GCC, *gcc.split()[1:]], tmp_path)
    out = _run([str(tmp_path / "pan"), "-a", "-f", "-N", "live"], tmp_path)
    assert "too many processes" not in out and "errors: 0" in out


# Two targets of one step whose run-time indexes name one member: esm's run-time error, and an
# assertion in the product form too (it was taken, the later write winning).
TWO_MEMBERS = {
    "one-action": "shared q : 0..1 = 0\nesm A { activity a : {S} = S\n  data k : 0..1 = 0\n  data j : 0..1 = 1\n"
                  "  data y[0..1] : 0..2 = 0\n  actions { S -> S : { y[k] := 1, y[j] := 2 }\n"
                  "            S -> S : { k := 1 - k } } }\n",
    "two-machines": "sync go\nshared arr[0..1] : 0..1 = 0\nesm A { activity a : {S} = S\n  data k : 0..1 = 0\n"
                    "  events go\n  actions { S -> S : go { arr[k] := 1 }\n            S -> S : { k := 1 - k } } }\n"
                    "esm B { activity b : {S} = S\n  events go\n  actions { S -> S : go { arr[1] := 0 } } }\n",
}


@pytest.mark.parametrize("src", TWO_MEMBERS.values(), ids=TWO_MEMBERS.keys())
def test_spin_fails_where_two_run_time_indexes_name_one_member(src, tmp_path):
    system = esm.loads(src).system()
    assert "assigned twice" in explore(system, stop_early=False).runtime_error.message
    _agree(system, tmp_path)
