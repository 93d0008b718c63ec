"""Part two of the language against SPIN, through the export machine by machine
(`esm export --promela --per-machine`, esm/export/promela_machines.py).

There SPIN builds the steps itself: it interleaves one process per machine, matches rendezvous
and fifo messages (constant fields and command labels included), enumerates the choices of each
participant of a sync or broadcast step. Both esm engines (reference and numpy) and SPIN must
then agree on the reachable states (SPIN's "states, stored", with no offset: no intermediate
state of an atomic block is stored, and every process stays at its loop's head), on the
transitions (SPIN's count is esm's plus one, the arrival in the initial state), on the
deadlocks, on whether a run-time error is reachable, and on every property's verdict.
Random specs that combine families, indexed channels, two-field messages with constant fields,
sync, broadcast, fifo and lossy channels, update blocks and shared arrays with run-time indexes
run on a small sample here; ESM_HEAVY=1 (`make test-all`) runs many more. The specs' files run
through `agree` in tests/test_seams.py (its `spin-per-machine` column)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from test_export_promela import GCC, HEAVY, SPIN, Pan
from test_fuzz import valid_specs
from test_part_two import part_two_specs

import esm
from esm.check.reference import explore
from esm.check.vectorised import NotPackable, explore_vectorised
from esm.check.verdicts import check
from esm.cli import main
from esm.export.promela_machines import to_promela_machines

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(
    SPIN is None or GCC is None,
    reason="SPIN cross-check needs `spin` and `gcc` on PATH (Debian/Ubuntu: apt-get install spin gcc)")
# The specs whose systems tests/test_seams.py's `spin-per-machine` column runs in `make test`
# (the specs of part two, and part one's biped); it runs every system it can write in `make test-all`.
SAMPLE = {"abp", "bounded-buffer", "hexapod-tripod-sync", "kofn", "leader-ring", "peterson", "biped"}


def agree(system, workdir: Path) -> str:
    """Assert that SPIN, on the per-machine export of `system`, finds what both esm engines
    find; the model, for the messages of callers."""
    pml = to_promela_machines(system)
    pan = Pan(pml, workdir)
    ours = explore(system, stop_early=False)
    assert ours.complete
    engines = ("reference", "numpy")
    try:
        vec = explore_vectorised(system, stop_early=False)
    except NotPackable:  # states too wide for the numpy engine: the reference alone
        engines = ("reference",)
    else:
        assert (vec.states, vec.transitions, vec.runtime_error is None, vec.deadlock is None) == (
            ours.states, ours.transitions, ours.runtime_error is None, ours.deadlock is None)
    spin = pan.counts()
    assert spin["assertion"] == (ours.runtime_error is not None), pml
    if ours.runtime_error is not None:
        return pml  # SPIN stops at the first failed assertion; esm explores on past it
    assert (spin["stored"], spin["transitions"]) == (ours.states, ours.transitions + 1), pml
    assert spin["deadlock"] == (ours.deadlock is not None), pml
    verdicts = [check(system, fairness="none", engine=engine) for engine in engines]
    for p in system.properties:
        claim = re.search(rf"^ltl (\w+) \{{.*/\* {re.escape(p.text[:40])}", pml, re.M).group(1)
        holds = {v.verdict(p.name).holds for v in verdicts}
        assert len(holds) == 1, p.name
        # A `reachable P` is exported as the claim `[] !P`: its violation is P's witness.
        assert pan.claim_fails(claim) == (holds == {p.kind == "reachable"}), (p.name, pml)
    return pml


@settings(max_examples=200 if HEAVY else 10, deadline=None,
          phases=list(Phase) if HEAVY else [Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(part_two_specs(rich=True))
def test_spin_agrees_machine_by_machine_on_random_part_two_specs(tmp_path_factory, src):
    try:
        system = esm.loads(src, "random.esm").system()
    except esm.SpecError as exc:  # a shared variable assigned twice in one sync step, statically
        assert all("assigned twice" in d.message for d in exc.diagnostics if d.severity == "error"), src
        return
    agree(system, tmp_path_factory.mktemp("machines"))


@settings(max_examples=100 if HEAVY else 5, deadline=None,
          phases=list(Phase) if HEAVY else [Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(valid_specs())
def test_spin_agrees_machine_by_machine_on_random_part_one_specs(tmp_path_factory, src):
    """Handshakes passing values that may leave the receiver's type, guards and updates that may
    divide by zero: SPIN's rendezvous and esm's run-time errors."""
    agree(esm.loads(src, "random.esm").system(), tmp_path_factory.mktemp("machines1"))


# Each construct on its own, with what makes it hard: a choice between actions, a message that
# misses, a field that must match, a value read after it is received.
SYNC_CHOICES = """
sync go
shared n : 0..3 = 0
esm A { activity a : {S, T} = S
  events go
  actions { S -> T : go { n := (n + 1) % 4 }
            T -> S } }
esm B { activity b : {S, T} = S
  data x : 0..2 = 0
  events go
  actions { S -> T : go { x := n % 3 }
            S -> T : [x < 2] go { x := x + 1 }
            T -> S } }
"""
BROADCAST_MISSES = """
broadcast go
esm S { activity s : {A, B} = A
  data v : 0..2 = 0
  actions { A -> B : go!(v, 1) { v := (v + 1) % 3 }
            B -> A } }
esm R[i : 0..2] { activity r : {W, D} = W
  data got : 0..2 = 0
  actions { W -> D : [i != 1 or got = 0] go?(got, 1)
            D -> W : [got = i] } }
"""
FIFO_HEAD = """
channel k : fifo 2 lossy
esm P { activity p : {A} = A
  data n : 0..2 = 0
  actions { A -> A : k!(n, n % 2) { n := (n + 1) % 3 } } }
esm Q { activity q : {A, B} = A
  data got : 0..2 = 0
  actions { A -> B : k?(got, 1) { got := (got + 1) % 3 }
            B -> A : [got != 1] } }
property short : always len(k) <= 1 or full(k)
property drained : reachable empty(k) and Q@B
"""
RENDEZVOUS_INDEXED = """
shared flag[0..2] : 0..3 = 0
esm N[i : 0..2] { activity s : {A, B} = if i = 0 then B else A
  data d : 0..2 = 0
  channels c[i], c[(i + 1) % 3]
  actions { B -> A : c[(i + 1) % 3]!((d + i) % 3, 1)
            A -> B : c[i]?(d, 1) { flag[d] := (flag[d] + 1) % 4 } } }
"""
DIVIDES_BY_ZERO = """
sync go
shared n : 0..2 = 0
esm A { activity a : {S} = S
  events go
  actions { S -> S : [2 / n = 1] go
            S -> S : { n := (n + 1) % 3 } } }
esm B { activity b : {S} = S
  events go
  actions { S -> S : go } }
"""
TWO_WRITERS = """
sync go
shared arr[0..1] : 0..1 = 0
esm A { activity a : {S} = S
  data k : 0..1 = 0
  events go
  actions { S -> S : go { arr[k] := 1 }
            S -> S : { k := 1 - k } } }
esm B { activity b : {S} = S
  events go
  actions { S -> S : go { arr[1] := 0 } } }
"""

# Command labels in every kind of message, constants to match, a family of sync events, a value
# received into a shared variable.
LABELS = """broadcast go
channel k : fifo 2
sync lift[0..1]
shared got : 0..3 = 0
esm S { activity s : {A, B} = A
  data v : 0..3 = 0
  events alpha, beta
  channels c
  actions { A -> B : go!alpha
            B -> A : go!(v) { v := (v + 1) % 4 }
            A -> A : k!alpha
            B -> B : [v < 3] k!beta
            A -> B : c!3
            B -> A : c!(v)
            A -> A : lift[0] } }
esm R[i : 0..1] { activity r : {W, D} = W
  events alpha, beta
  channels c
  actions { W -> D : go?alpha
            D -> W : [i = 0] go?got
            W -> W : [i = 1] go?2
            D -> D : [i = 0] k?alpha
            D -> W : [i = 0] k?beta { got := (got + 1) % 4 }
            W -> D : [i = 1] c?3
            D -> W : [i = 1] c?got
            W -> W : lift[i]
            D -> D : lift[1 - i] } }
property p : always got < 3
"""


@pytest.mark.parametrize("src", [LABELS, SYNC_CHOICES, BROADCAST_MISSES, FIFO_HEAD, RENDEZVOUS_INDEXED, DIVIDES_BY_ZERO,
                                 TWO_WRITERS],
                         ids=["labels", "sync-choices", "broadcast-misses", "fifo-head", "rendezvous-indexed",
                              "divides-by-zero", "two-writers"])
def test_spin_agrees_machine_by_machine_on_each_construct(src, tmp_path):
    pml = agree(esm.loads(src).system(), tmp_path)
    assert "active proctype" in pml and "product()" not in pml


def test_the_steps_are_spins_own_constructs(tmp_path):
    """Rendezvous and fifo channels are Promela's, with the fields matched by SPIN; a sync is an
    atomic block whose participant picks its action."""
    pml = to_promela_machines(esm.loads(RENDEZVOUS_INDEXED + FIFO_HEAD + SYNC_CHOICES.replace("esm A", "esm A2")
                                        .replace("esm B", "esm B2")).system())
    assert "chan c_0 = [0] of" in pml and "chan k = [2] of" in pml
    assert re.search(r"c_1\?eval\(.*\),\w+,eval\(1\)", pml)  # the constant field, matched by SPIN
    assert re.search(r"k\?\[_,eval\(1\)\]", pml)  # a fifo receive polls its head
    assert re.search(r"atomic \{ .* -> if :: .* -> \w+ = 0 :: .* -> \w+ = 1 fi", pml)


@pytest.mark.parametrize("spec, what", [("biped-timed.esm", "time (`within`)"), ("biped-plant.esm", "`end`")])
def test_what_has_no_machine_by_machine_form_is_refused(spec, what, tmp_path, capsys):
    path = ROOT / "specs" / spec
    if what == "`end`":
        path = tmp_path / "plant.esm"
        path.write_text((ROOT / "specs" / spec).read_text() + "\nend true\n")
    out = tmp_path / "out.pml"
    assert main(["export", str(path), "--promela", "--per-machine", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"`--per-machine` cannot write {what}" in err and "the product form" in err
    assert not out.exists()


def test_the_command_writes_the_model_machine_by_machine(tmp_path, capsys):
    out = tmp_path / "abp.pml"
    assert main(["export", str(ROOT / "specs" / "abp.esm"), "--promela", "--per-machine", "-o", str(out)]) == 0
    text = out.read_text()
    assert "machine by machine" in text and "active proctype Sender()" in text
    assert "active proctype loses_msg()" in text
    assert capsys.readouterr().out == f"wrote {out}\n"
