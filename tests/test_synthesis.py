"""`esm synthesize` (section 17): the supervisor, its text, its verification, the bad inputs.

The fixpoint is compared with a plain set-based computation of the textbook definition on random
plants (hypothesis); the libFAUDES cross-checks are in tests/test_synthesis_faudes.py."""
from __future__ import annotations

import json
import os
import random
import shutil
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import esm
from esm.base.errors import InputError, SpecError
from esm.cli import main
from esm.synthesis import PlantLimit, synthesize
from esm.synthesis.fixpoint import BLOCKING, FORBIDDEN
from esm.synthesis.language import automaton, not_included

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"
HEAVY = bool(os.environ.get("ESM_HEAVY"))


def _synth(path_or_text, **options):
    spec = esm.load(path_or_text) if isinstance(path_or_text, Path) else esm.loads(path_or_text)
    return synthesize(spec.system(options.pop("system", None)), spec.source, **options)


def test_biped_supervisor_numbers_and_verification():
    r = _synth(SPECS / "biped-plant.esm")
    d = r.as_dict()
    assert (d["plant_states"], d["plant_transitions"]) == (4, 8)
    assert (d["supervisor_states"], d["closed_loop_states"], d["closed_loop_transitions"]) == (3, 3, 4)
    assert d["empty"] is False and d["controllable"] == ["alpha_D", "alpha_E"]
    assert d["uncontrollable"] == ["beta_D", "beta_E"]
    v = d["verification"]
    assert v == {"states": 3, "transitions": 4, "same_closed_loop": True,
                 "properties": {"never_both_in_transfer": True}, "deadlock_free": True,
                 "controllable": True, "nonblocking": True, "ok": True}


def test_written_file_keeps_the_plant_and_checks(tmp_path, capsys):
    out = tmp_path / "out.esm"
    assert main(["synthesize", str(SPECS / "biped-plant.esm"), "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith((SPECS / "biped-plant.esm").read_text())
    assert "esm Supervisor {" in text and "system Controlled = P_E || P_D || Supervisor" in text
    # Readable: states named after the legs, what each forbids and why.
    assert "S_E_S_D -> T_E_S_D : alpha_E" in text
    assert "forbids alpha_D (violates `never_both_in_transfer`)" in text
    assert "T_E_S_D -> S_E_S_D : beta_E   # uncontrollable" in text
    capsys.readouterr()
    assert main(["check", str(out), "--system", "Controlled", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["states"] == 3 and report["transitions"] == 4 and report["deadlock"] is None
    assert report["properties"]["never_both_in_transfer"]["holds"] is True


def test_json_has_the_issues_keys(tmp_path, capsys):
    out = tmp_path / "out.esm"
    assert main(["synthesize", str(SPECS / "hexapod-plant.esm"), "--reduce", "--json", "-o", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {k: d[k] for k in ("plant_states", "supervisor_states", "closed_loop_states",
                              "closed_loop_transitions", "empty")} == {
        "plant_states": 64, "supervisor_states": 14, "closed_loop_states": 18,
        "closed_loop_transitions": 60, "empty": False}
    assert d["controllable"] == [f"alpha[{i}]" for i in range(6)]
    assert d["uncontrollable"] == [f"beta[{i}]" for i in range(6)]
    assert d["verification"]["ok"] is True and d["reduction"] == "reduced" and out.exists()


def test_the_seed_controllers_behaviour_is_in_the_synthesised_closed_loop(tmp_path):
    """Language inclusion: every sequence of lifts and touchdowns of the seed's controlled biped
    (its position reports on m_E, m_D hidden) is one the synthesised supervisor allows; the
    converse fails: the supervisor may lift either leg first, the seed always the right one."""
    r = _synth(SPECS / "biped-plant.esm")
    controlled = esm.loads(r.text).system("Controlled")
    closed_loop = automaton(controlled)
    for seed in ("biped.esm", "biped-paper.esm"):
        behaviour = automaton(esm.load(SPECS / seed).system(), hide={"m_E", "m_D"})
        assert not_included(behaviour, closed_loop) is None
    # Against a supervisor that never lifts the right leg (its alpha_D moved to a state it never
    # reaches), the seed's first lift is refused.
    left_only = r.text.replace("S_E_S_D -> S_E_T_D : alpha_D", "S_E_T_D -> S_E_T_D : alpha_D")
    left_first = esm.loads(left_only).system("Controlled")
    seed = automaton(esm.load(SPECS / "biped.esm").system(), hide={"m_E", "m_D"})
    assert not_included(seed, automaton(left_first)) == ["alpha_D"]


def test_hexapod_supervisor_walks_its_properties():
    r = _synth(SPECS / "hexapod-plant.esm", reduce=True)
    assert (r.plant.states, r.closed_loop_states, r.supervisor_states) == (64, 18, 14)
    assert r.verification["ok"] and r.verification["properties"] == {"no_neighbours": True, "three_down": True}
    assert "system Controlled = Leg[0] || Leg[1] || Leg[2] || Leg[3] || Leg[4] || Leg[5] || Supervisor" in r.text
    assert "    SSSSSS -> TSSSSS : alpha[0]" in r.text and r.reduction == "reduced"


def test_the_synthesised_hexapod_walks_the_tripod_gait():
    """Girard's phases choose among the lifts the supervisor allows: the tripod, no violation."""
    from esm.motion.gaitfile import load_gait
    from esm.motion.walk import plan_walk

    r = _synth(SPECS / "hexapod-plant.esm", reduce=True)
    walk = plan_walk(esm.loads(r.text).system("Controlled"), load_gait(ROOT / "gaits/hexapod-tripod.toml"), 1.0, 10)
    assert walk.violations == [] and walk.warnings == []
    events = [step.event for step, _ in walk.trace.steps]
    assert events[:6] == ["alpha[0]", "alpha[2]", "alpha[4]", "beta[0]", "beta[2]", "beta[4]"]


REDUCIBLE = """
sync go, left, right, back
uncontrollable back
esm M { activity x : {Home, Out, L, R} = Home
  events go, left, right, back
  actions { Home -> Out : go
            Out -> L : left
            Out -> R : right
            L -> Home : back
            R -> Home : back } }
"""


def test_minimisation_merges_states_with_the_same_future():
    r = _synth(REDUCIBLE)
    assert r.supervisor_states == 4 and r.reduction == "none"
    from esm.synthesis.minimise import coarsest_partition, transition_table

    p = r.plant  # Home, Out, then L and R, which both only go back Home
    table = transition_table(p.states, len(p.events), p.source, p.target, p.event)
    assert list(coarsest_partition(table)) == [0, 1, 2, 2]


def test_reduce_keeps_the_closed_loop_with_fewer_states():
    """Nothing is forbidden here: the reduced supervisor is one state allowing everything."""
    small = _synth(REDUCIBLE, reduce=True)
    assert (small.supervisor_states, small.reduction, small.closed_loop_states) == (1, "reduced", 4)
    assert small.verification["ok"] and small.verification["states"] == 4
    assert "# Home stands for 4 plant states:" in small.text


@pytest.mark.parametrize("path, full, reduced", [
    ("specs/biped-plant.esm", 3, 2),
    ("specs/hexapod-plant.esm", 18, 14),
    ("tests/synthesis/factory.esm", 6, 2),
    ("tests/synthesis/factory-breakdowns.esm", 12, 3),  # Wonham's reduced supervisor has 3 too
    ("tests/synthesis/transfer-line.esm", 28, 8),
])
def test_reduced_supervisors(path, full, reduced):
    r = _synth(ROOT / path, reduce=True)
    assert (r.closed_loop_states, r.supervisor_states) == (full, reduced)
    assert r.verification["ok"]
    controlled = esm.loads(r.text).system("Controlled")
    closed_loop = automaton(esm.loads(_synth(ROOT / path).text).system("Controlled"))
    reduced_loop = automaton(controlled)
    assert not_included(reduced_loop, closed_loop) is None and not_included(closed_loop, reduced_loop) is None


def test_no_supervisor_exit_1_nothing_written_and_the_uncontrollable_path(tmp_path, capsys):
    out, trace = tmp_path / "out.esm", tmp_path / "path.json"
    code = main(["synthesize", str(SPECS / "biped-no-supervisor.esm"), "-o", str(out), "--trace-out", str(trace)])
    text = capsys.readouterr().out
    assert code == 1 and not out.exists()
    assert "NONE" in text and "violating `never_both_in_transfer` by uncontrollable events alone" in text
    data = json.loads(trace.read_text())
    assert [s["label"] for s in data["steps"]] == ["alpha_E", "alpha_D"]
    assert data["violation"]["kind"] == "uncontrollable"
    # The trace is a path of the plant: `esm check`'s trace tools replay it.
    from esm.check.trace import load_trace

    assert len(load_trace(str(trace), esm.load(SPECS / "biped-no-supervisor.esm").system())) == 2
    assert main(["synthesize", str(SPECS / "biped-no-supervisor.esm"), "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["empty"] is True and d["supervisor_states"] == 0 and d["closed_loop_states"] == 0
    assert len(d["counterexample"]["trace"]["steps"]) == 2


STOPPING = """
sync start, finish
uncontrollable finish
esm Job { activity x : {Idle, Busy, Done} = Idle
  events start, finish
  actions { Idle -> Busy : start
            Busy -> Done : finish } }
"""


def test_marked_terminal_states_are_declared_ends(tmp_path, capsys):
    r = _synth(STOPPING, marked="x = Done")
    assert r.marked_terminal_states == 1 and r.closed_loop_states == 3
    assert "end Supervisor@Done" in r.text
    assert r.verification["deadlock_free"] is True and r.verification["ok"]
    # Reduced, the end state shares its supervisor state with others that do step: still an end.
    small = _synth(STOPPING, marked="x = Done", reduce=True)
    assert small.supervisor_states == 1 and "end Supervisor@Idle" in small.text and small.verification["ok"]
    # With the default marking (the initial state only) nothing can start: Busy cannot get back.
    empty = _synth(STOPPING)
    assert not empty.empty and empty.closed_loop_states == 1 and empty.closed_loop_transitions == 0


JOBS = (SPECS / "jobs-plant.esm").read_text()  # two jobs ending in a marked Done


def _explored(path, system):
    """(states, transitions, deadlock free) of `system` in the file at `path`, as `esm check` finds."""
    from esm.check.verdicts import check

    verdict = check(esm.load(path).system(system), properties=[], deadlock=True)
    return verdict.states, verdict.transitions, verdict.deadlock_free


@pytest.mark.parametrize("marked, ends", [("Job1@Done and Job2@Done", 1), (None, 1)],
                         ids=["two jobs done", "forbids every step"])
def test_a_supervisor_with_marked_ends_is_written_and_reads_back(tmp_path, capsys, marked, ends):
    """The marked ends are declared inside `system Controlled = … { end … }`: at top level they
    would also be read in the plant's own system `Jobs`, which has no `Supervisor`."""
    plant, out = SPECS / "jobs-plant.esm", tmp_path / "out.esm"
    code, text, _ = _run(["synthesize", str(plant), "-o", str(out)]
                         + (["--marked", marked] if marked else []), capsys)
    assert code == 0 and "too large" not in text and f"{ends} marked end" in text
    written = out.read_text()
    assert "system Controlled = Job1 || Job2 || Supervisor {\n" in written
    assert written.count("\n  end Supervisor@") == ends and "\nend " not in written
    assert main(["check", str(out), "--system", "Controlled", "-q"]) == 0
    capsys.readouterr()
    # The plant's own system is checked in the written file as in the plant's file.
    assert _explored(out, "Jobs") == _explored(plant, "Jobs")
    if marked is None:  # nothing may start: a job started could never get back to Idle
        assert "closed loop       1 state, 0 transitions" in text


def test_an_end_inside_a_system_is_that_systems_only():
    jobs = JOBS.split("\nproperty ")[0] + "\n"
    spec = esm.loads(jobs + "system One = Job1 {\n  end Job1@Done   # finished\n  end Job1@Idle\n}\n")
    assert len(spec.system("One").ends) == 2 and spec.system("Jobs").ends == []
    both = esm.loads(jobs + "end Job1@Done\nsystem One = Job1 { end Job1@Idle }\n")
    assert len(both.system("One").ends) == 2 and len(both.system("Jobs").ends) == 1
    with pytest.raises(SpecError) as err:
        esm.loads(jobs + "system One = Job1 { end Job2@Done }\n")
    assert f"{jobs.count(chr(10)) + 1}:25: error: unknown machine `Job2`" in str(err.value)


def test_a_written_supervisor_that_does_not_read_back_is_a_bug_not_too_large(monkeypatch):
    """Only a limit of the front end makes a supervisor "too large to write"; any other error in
    the text esm wrote itself is raised as the bug it is."""
    import importlib

    from esm.synthesis.supervisor import Written

    synthesize_module = importlib.import_module("esm.synthesis.synthesize")

    monkeypatch.setattr(synthesize_module, "supervisor_text",
                        lambda *args: Written("end Nobody@Here\n", "Supervisor", "Controlled", 1))
    line = JOBS.count("\n") + 1  # the first line after the plant's
    with pytest.raises(RuntimeError, match=f"does not read back: line {line}: unknown machine `Nobody`"):
        _synth(JOBS, marked="Job1@Done and Job2@Done")


def test_blocking_states_end_the_uncontrollable_path():
    r = _synth(STOPPING.replace("uncontrollable finish", "uncontrollable start, finish"))
    assert r.empty and [s.event for s, _ in r.counterexample.steps] == ["start"]
    assert "a state from which no marked state can be reached" in r.why
    r = _synth(STOPPING + "property never_done : never x = Done\n", marked="x = Done")
    assert r.empty and len(r.counterexample) == 0
    assert r.why.startswith("from the initial state no marked state can be reached")


# ---------------------------------------------------------------- bad input


def _run(args, capsys):
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_a_handshake_plant_is_refused_with_a_hint(capsys):
    code, _, err = _run(["synthesize", str(SPECS / "biped.esm")], capsys)
    assert code == 2
    # One error per machine, at its first refused action.
    assert err.count("error:") == 3
    assert "biped.esm:13:5: error: event `beta_E` of `P_E` is a local event: a plant to be synthesised " \
           "steps only on sync events (and 3 more actions of `P_E`)" in err
    assert "hint: declare it at top level: `sync beta_E`" in err
    assert "`m_E?y_E` on channel `m_E` is a communication" in err


def test_local_and_internal_steps_are_refused():
    with pytest.raises(SpecError) as exc:
        _synth("sync a\nesm M { activity x : {P, Q} = P\n events a, b\n actions { P -> Q : a\n Q -> P : b\n P -> P } }\n")
    text = exc.value.render()
    assert "event `b` of `M` is a local event" in text and "`sync b`" in text
    assert "(and 1 more action of `M`)" in text
    with pytest.raises(SpecError) as exc:
        _synth("sync a\nesm M { activity x : {P, Q} = P\n events a\n actions { P -> Q : a\n Q -> P } }\n")
    assert "`Q -> P` is an internal step" in exc.value.render()


TIMED_PLANT = """timeunit 10 ms
sync alpha_E, beta_E
uncontrollable beta_E
esm P_E {
  activity x_E : {S_E, T_E} = S_E
  events alpha_E, beta_E
  actions {
    S_E -> T_E : alpha_E within [0, 2]
    T_E -> S_E : beta_E within [3, 5]   # lands 30 to 50 ms after lifting
  }
}
"""


def test_a_timed_plant_is_refused_at_its_first_bound(tmp_path, capsys):
    """Section 17: a `tick` in a plant is refused with a positioned error and a hint (it was an
    internal error, exit 70)."""
    path = tmp_path / "timed-plant.esm"
    path.write_text(TIMED_PLANT)
    code, out, err = _run(["synthesize", str(path), "-o", str(tmp_path / "out.esm")], capsys)
    assert code == 2 and out == "" and not (tmp_path / "out.esm").exists()
    assert err.count("error:") == 1  # one root error, not one per bounded action
    assert (f"{path}:8:26: error: `within [0, 2]` gives the plant a `tick` step (time passing), and a plant "
            "to be synthesised steps only on sync events (and 1 more bounded action)") in err
    assert "\n        S_E -> T_E : alpha_E within [0, 2]\n" + " " * 29 + "^~~~~~~~~~~~~\n" in err
    assert "hint: synthesis is untimed: remove the `within` bounds" in err
    code, _, err = _run(["synthesize", str(SPECS / "biped-timed.esm")], capsys)
    assert code == 2 and "`within [10, 15]` gives the plant a `tick` step" in err


def test_a_nondeterministic_machine_is_refused():
    with pytest.raises(SpecError) as exc:
        _synth("sync a\nesm M { activity x : {P, Q} = P\n events a\n actions { P -> Q : a\n P -> P : a } }\n")
    assert "have the same label `a` from the same activity" in exc.value.render()
    guarded = ("sync a\nesm M { activity x : {P, Q} = P\n data n : 0..2 = 0\n events a\n"
               " actions { P -> Q : [n = 0] a\n P -> P : [n < 2] a { n := n + 1 } } }\n")
    with pytest.raises(SpecError) as exc:
        _synth(guarded)
    assert "are both enabled in a reachable state (M.x=P, M.n=0)" in exc.value.render()


def test_only_invariants_are_synthesised(capsys):
    text = (SPECS / "biped-plant.esm").read_text() + "property lifts : eventually x_E = T_E\n"
    with pytest.raises(SpecError) as exc:
        _synth(text, properties=["lifts"])
    assert "property `lifts` is not an invariant: only invariants" in exc.value.render()
    with pytest.raises(InputError, match="no property `nevr_both_in_transfer`.*did you mean"):
        _synth(text, properties=["nevr_both_in_transfer"])
    assert _synth(text).properties[0].name == "never_both_in_transfer"  # the default: invariants only
    assert _synth(text).as_dict()["not_invariants"] == ["lifts"]


def test_a_sync_event_the_plant_never_uses_is_a_warning():
    text = (SPECS / "biped-plant.esm").read_text().replace("beta_D\n", "beta_D, gamma\n", 1)
    (w,) = _synth(text).warnings
    assert "sync event `gamma` is used by no machine of plant `Legs`" in w.message
    assert (w.pos.line, w.pos.column) == (9, 40)


def test_marked_that_no_state_satisfies(capsys):
    code, _, err = _run(["synthesize", str(SPECS / "biped-plant.esm"), "--marked", "x_E = T_E and x_D = T_D"],
                        capsys)
    assert code == 1  # marked, but forbidden: no supervisor
    code, _, err = _run(["synthesize", str(SPECS / "biped-plant.esm"), "--marked", "x_E = T_E and x_E = S_E"],
                        capsys)
    assert code == 2 and "no reachable state of plant `Legs` satisfies it" in err and "default" in err
    code, _, err = _run(["synthesize", str(SPECS / "biped-plant.esm"), "--marked", "x_Q = S_E"], capsys)
    assert code == 2 and err.startswith("esm: error: --marked 'x_Q = S_E', column 1:") and "x_Q" in err
    code, _, err = _run(["synthesize", str(SPECS / "biped-plant.esm"), "--marked",
                         "x_E = S_E)\nproperty p : always (true"], capsys)
    assert code == 2 and "--marked takes one state formula, on one line" in err


@pytest.mark.parametrize("marked, said", [
    ("x_E = ", "--marked 'x_E = ': the formula ends early (expected `(`"),
    ("x_E = = 3", "--marked 'x_E = = 3', column 7: unexpected `=`"),
    ("x_E = S_E)", "--marked 'x_E = S_E)', column 10: a `)` without its `(`"),
    ("always x_E = S_E", "--marked takes a state formula, without temporal operators"),
    ("x_Q = S_E", "--marked 'x_Q = S_E', column 1: unknown variable or machine `x_Q` in the formula"),
])
def test_a_bad_marked_formula_is_told_in_the_users_own_text(marked, said, capsys):
    """Not the `reachable (…)` it is compiled in: no parenthesis, keyword or token name the user
    never wrote."""
    code, _, err = _run(["synthesize", str(SPECS / "biped-plant.esm"), "--marked", marked], capsys)
    assert code == 2 and said in err, err
    assert "reachable" not in err and "queue_fn" not in err and "`)` (" not in err


def test_an_action_with_only_updates_is_said_to_have_no_event(capsys):
    code, _, err = _run(["synthesize", str(SPECS / "peterson.esm")], capsys)
    assert code == 2
    assert "error: the action `Idle -> Want` of `P[0]` has no event, only updates" in err
    assert "`Idle -> Want : e { … }`" in err and "None" not in err


def test_plant_too_large_exits_3_with_statistics(capsys):
    code, _, err = _run(["synthesize", str(SPECS / "hexapod-plant.esm"), "--max-states", "10"], capsys)
    assert code == 3 and "plant: stopped after 10 states (raise --max-states)" in err
    with pytest.raises(PlantLimit):
        _synth(SPECS / "hexapod-plant.esm", max_states=10)


# ---------------------------------------------------------------- the fixpoint against its definition


def _textbook(n, edges, uncontrollable, bad, marked):
    """The supremal controllable nonblocking subset, computed as the definition says, on sets."""
    good = set(range(n)) - bad
    while True:
        changed = False
        for s in sorted(good):
            if any(a == s and e in uncontrollable and b not in good for a, e, b in edges):
                good.discard(s)
                changed = True
        co = {s for s in good if s in marked}
        grow = True
        while grow:
            grow = False
            for a, _, b in edges:
                if a in good and b in co and a not in co:
                    co.add(a)
                    grow = True
        if good - co:
            good &= co
            changed = True
        if not changed:
            break
    if 0 not in good:
        return set()
    seen, todo = {0}, [0]
    while todo:
        s = todo.pop()
        for a, _, b in edges:
            if a == s and b in good and b not in seen:
                seen.add(b)
                todo.append(b)
    return seen


def random_plant(integer, subset):
    """A random deterministic plant of one or two machines over a few shared events, drawn by
    `integer(lo, hi)` and `subset(items, least, most)` (hypothesis's draws, or a seeded Random)."""
    events = ["a", "b", "c", "d"]
    machines = []
    for m in range(integer(1, 2)):
        size = integer(2, 4)
        actions = []
        for src in range(size):
            for e in subset(events, int(src == 0), 3):
                actions.append((src, e, integer(0, size - 1)))
        machines.append((size, actions))
    used = sorted({e for _, acts in machines for _, e, _ in acts})
    unc = subset(used, 0, len(used))

    def states(least: int, most: int) -> list[tuple[int, ...]]:
        return [tuple(integer(0, size - 1) for size, _ in machines) for _ in range(integer(least, most))]

    return machines, used, unc, states(0, 3), states(1, 2)


@st.composite
def plants(draw):
    """random_plant, drawn by hypothesis."""
    return random_plant(lambda lo, hi: draw(st.integers(lo, hi)),
                        lambda items, least, most: draw(st.lists(st.sampled_from(items), unique=True,
                                                                 min_size=least, max_size=most))
                        if items else [])


def seeded_plants(seed: int, count: int):
    """`count` random plants from a seeded Random, each with a coin for the default marking."""
    rng = random.Random(seed)

    def subset(items, least, most):
        return rng.sample(items, rng.randint(least, min(most, len(items))))

    return [(random_plant(rng.randint, subset), rng.random() < 0.5) for _ in range(count)]


def plant_text(machines, used, unc, bad, marked, extra_marked_initial=True) -> str:
    lines = [f"sync {', '.join(used)}"] if used else []
    if unc:
        lines.append(f"uncontrollable {', '.join(unc)}")
    for k, (size, actions) in enumerate(machines):
        acts = "\n".join(f"    A{s} -> A{t} : {e}" for s, e, t in actions)
        events = sorted({e for _, e, _ in actions})
        lines.append(f"esm M{k} {{\n  activity x{k} : {{{', '.join(f'A{i}' for i in range(size))}}} = A0\n"
                     + (f"  events {', '.join(events)}\n" if events else "")
                     + f"  actions {{\n{acts}\n  }}\n}}")
    # A declared system, as plants are written: the supervisor's file then has two systems.
    lines.append(f"system Plant = {' || '.join(f'M{k}' for k in range(len(machines)))}")
    for i, state in enumerate(bad):
        lines.append(f"property p{i} : never " + " and ".join(f"M{k}@A{v}" for k, v in enumerate(state)))
    return "\n".join(lines) + "\n"


def marked_formula(marked) -> str:
    return " or ".join("(" + " and ".join(f"M{k}@A{v}" for k, v in enumerate(state)) + ")" for state in marked)


@settings(max_examples=400 if HEAVY else 60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plants())
def test_fixpoint_is_the_textbook_definition(plant):
    machines, used, unc, bad, marked = plant
    text = plant_text(*plant)
    spec = esm.loads(text)
    try:
        r = synthesize(spec.system(), text, marked=marked_formula(marked), verify=False)
    except InputError:  # no reachable state is marked
        return
    pg = r.plant
    edges = [(int(a), pg.events[int(e)], int(b)) for a, e, b in zip(pg.source, pg.event, pg.target)]
    expected = _textbook(pg.states, edges, set(unc), set(map(int, (r.first_violated >= 0).nonzero()[0])),
                         set(map(int, r.marked.nonzero()[0])))
    assert set(map(int, r.fixpoint.kept.nonzero()[0])) == expected
    if r.empty:  # the explanation: a path of uncontrollable events only, ending where it must
        trace = r.counterexample
        assert trace is not None and all(step.event in unc for step, _ in trace.steps)
        end = pg.graph.states(range(pg.states)).index(trace.states[-1])
        assert r.fixpoint.reason[end] in (FORBIDDEN, BLOCKING)  # removed on its own account
    else:
        r.verification = None
        from esm.synthesis.verify import verify_written

        assert verify_written(r)["ok"]


def test_every_supervisor_of_a_sample_of_random_plants_is_written_and_reads_back():
    """Whatever the closed loop (marked ends, none, a supervisor that forbids every step), the
    written file reads back, passes its verification, and leaves the plant's system without an
    `end`. A seeded sample (not hypothesis's simplest plants first), which must hold plants
    with marked ends and plants whose supervisor forbids every step."""
    seen: Counter = Counter()
    for plant, default_marking in seeded_plants(18, 600 if HEAVY else 90):
        text = plant_text(*plant)
        try:
            r = _synth(text, marked=None if default_marking else marked_formula(plant[4]))
        except InputError:  # no reachable state is marked
            continue
        if r.empty:
            continue
        assert r.limit is None and r.text is not None and r.verification["ok"], (text, r.as_dict())
        systems = esm.loads(r.text).systems
        assert set(systems) == {"Plant", "Controlled"} and systems["Plant"].ends == []
        assert (len(systems["Controlled"].ends) > 0) == (r.marked_terminal_states > 0)
        seen["marked ends"] += r.marked_terminal_states > 0
        seen["forbids every step"] += r.closed_loop_transitions == 0
        seen["supervisors"] += 1
    assert seen["marked ends"] >= 5 and seen["forbids every step"] >= 3, seen


@pytest.mark.parametrize("name, reduce", [("biped", False), ("hexapod", True)])
def test_the_examples_are_what_synthesize_writes(name, reduce):
    """examples/*-supervised.esm (made by examples/make_examples.py) have not drifted."""
    r = _synth(SPECS / f"{name}-plant.esm", reduce=reduce)
    assert (ROOT / "examples" / f"{name}-supervised.esm").read_text() == r.text


@settings(max_examples=200 if HEAVY else 30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plants())
def test_reduced_supervisor_has_the_same_closed_loop(plant):
    """Reduction merges supervisor states, never changes the closed loop: the written file's
    controlled system has the closed loop's language (both ways), and passes the verification."""
    machines, used, unc, bad, marked = plant
    text = plant_text(*plant)
    try:
        full = esm.loads(text).synthesize(marked=marked_formula(marked))
    except InputError:
        return
    if full.empty:
        return
    small = esm.loads(text).synthesize(marked=marked_formula(marked), reduce=True)
    assert small.verification["ok"] and small.supervisor_states <= full.supervisor_states
    a = automaton(esm.loads(full.text).system("Controlled"))
    b = automaton(esm.loads(small.text).system("Controlled"))
    assert not_included(a, b) is None and not_included(b, a) is None


def test_a_supervisor_too_large_to_read_back_is_not_written(tmp_path, capsys, monkeypatch):
    """Past the front end's token limit the written file could not be checked: exit 3, nothing
    written, the numbers reported (the limit is lowered here so that a small plant reaches it)."""
    import esm.lang.parse as parse_module

    monkeypatch.setattr(parse_module, "MAX_TOKENS", 400)
    out = tmp_path / "out.esm"
    code, text, _ = _run(["synthesize", str(SPECS / "hexapod-plant.esm"), "-o", str(out)], capsys)
    assert code == 3 and not out.exists()
    assert "18 states: too large to write (the file has more than 400 words" in text
    assert "--reduce may make it small enough" in text
    code, text, _ = _run(["synthesize", str(SPECS / "hexapod-plant.esm"), "--json"], capsys)
    assert code == 3 and json.loads(text)["too_large"].startswith("the file has more than 400")


@pytest.mark.skipif(shutil.which("spin") is None or shutil.which("gcc") is None,
                    reason="the SPIN cross-check needs `spin` and `gcc` on PATH")
def test_spin_agrees_on_the_written_controlled_hexapod(tmp_path):
    """The written file is an ordinary spec: its Promela export gives SPIN esm's count, verdicts
    and deadlock freedom (tests/test_export_promela.py's cross-check)."""
    from test_export_promela import _agree

    r = _synth(SPECS / "hexapod-plant.esm", reduce=True)
    _agree(esm.loads(r.text).system("Controlled"), tmp_path)


def test_the_verification_finds_a_written_supervisor_that_refuses_an_uncontrollable_event():
    """Checked independently of the fixpoint: a supervisor text without the left touchdown
    (beta_E, uncontrollable) is found not controllable, and it deadlocks once the leg has landed
    on its own (in a marked plant state, so the closed loop is still nonblocking)."""
    from esm.synthesis.synthesize import synthesize
    from esm.synthesis.verify import verify_written

    plant = esm.load(SPECS / "biped-plant.esm")
    result = synthesize(plant.system(), plant.source)
    assert verify_written(result)["ok"] is True
    touchdown = "    T_E_S_D -> S_E_S_D : beta_E   # uncontrollable\n"
    assert touchdown in result.text
    result.text = result.text.replace(touchdown, "")
    found = verify_written(result)
    assert found["controllable"] is False and found["ok"] is False
    assert found["deadlock_free"] is False and found["nonblocking"] is True
