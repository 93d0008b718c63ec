"""The specs in specs/: exact counts, verdicts and traces, pinned.

For every spec: the number of reachable states and transitions of the whole product, the
verdict of each property and of deadlock freedom, and the length of each counterexample.
Every counterexample is checked to be shortest (its length is the BFS distance of the
nearest state with the same fault) and to replay step by step through `esm.check.product.Product`.
The independent cross-checks of these counts are in tests/test_spin.py.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import esm
from esm.check.product import Product
from esm.check.reference import explore
from esm.check.trace import is_step
from esm.lang.evaluate import compile_expr

SPECS = Path(__file__).resolve().parent.parent / "specs"

# file: (system, states, transitions, depth, {property: trace length or None if it holds},
#        deadlock trace length or None)
EXPECTED = {
    "biped.esm": ("Biped", 14, 20, 8, {"never_both_in_transfer": None}, None),
    "biped-paper.esm": ("Biped", 14, 20, 8, {"never_both_in_transfer": None}, None),
    "biped-girard.esm": ("Girard", 4, 8, 2, {"never_both_in_transfer": 2}, None),
    "biped-broken.esm": ("Broken", 16, 29, 7, {"never_both_in_transfer": 3}, None),
    "quadruped-wave.esm": ("Quadruped", 28, 40, 14, {"one_in_transfer": None, "wave_order": None}, None),
    "hexapod-wave.esm": ("HexapodWave", 42, 60, 20,
                         {"one_in_transfer": None, "five_down": None, "wave_order": None}, None),
    "hexapod-tripod.esm": ("Hexapod", 112, 234, 30,
                           {"no_neighbours": None, "three_down": None, "one_tripod": None}, None),
    "philosophers.esm": ("Dinner", 26, 51, 6, {}, 3),
    # Linear-time properties: None if it holds, else the length of the lasso (prefix + cycle).
    "biped-live.esm": ("Biped", 14, 20, 8, {"never_both_in_transfer": None, "left_lifts": 5,
                                            "right_lands": 5, "left_lifts_if_legs_land": None,
                                            "alternate": None}, None),
    "philosophers-live.esm": ("Dinner", 27, 54, 7, {"lefty_eats": None, "everyone_eats": None}, None),
    # Part two of the language: shared variables, update blocks, sync events, fifo channels.
    "peterson.esm": ("Peterson", 20, 34, 6, {"mutex": None}, None),
    "peterson-broken.esm": ("Broken", 16, 28, 6, {"mutex": 6}, None),
    "abp.esm": ("ABP", 149, 382, 25, {"delivered_once": None, "in_order": None}, None),
    "hexapod-tripod-sync.esm": ("Hexapod", 100, 212, 26,
                                {"no_neighbours": None, "three_down": None, "one_tripod": None}, None),
    "quadruped-trot.esm": ("Quadruped", 8, 10, 5, {"two_down": None, "neighbours_down": None,
                                                   "counted": None}, None),
    "bounded-buffer.esm": ("Buffer", 48, 84, 18, {"in_order": None, "bounded": None}, None),
    "kofn.esm": ("KofN", 243, 936, 10, {"at_most_k": None, "places": None}, None),
    # `reachable` properties: ("witness", its length) when it holds, ("witness", None) when not.
    "leader-ring.esm": ("Ring", 16, 16, 15, {"agreed": None, "one_message": None,
                                              "elected": ("witness", 8)}, None),
    # Plants for `esm synthesize` (section 17): the legs alone, so the invariants fail.
    "biped-plant.esm": ("Legs", 4, 8, 2, {"never_both_in_transfer": 2}, None),
    "biped-no-supervisor.esm": ("Legs", 4, 8, 2, {"never_both_in_transfer": 2}, None),
    "jobs-plant.esm": ("Jobs", 9, 12, 4, {"one_at_a_time": 2}, 4),
    "hexapod-plant.esm": ("Hexapod", 64, 384, 6, {"no_neighbours": 2, "three_down": 4}, None),
    # Time (section 16): bounded-response properties are pinned by their trace's length here and
    # checked against a brute-force timed explorer in tests/test_time.py.
    "biped-timed.esm": ("Biped", 126, 156, 105, {"never_both_in_transfer": None,
                                                 "double_support_long_enough": None,
                                                 "left_lands_in_time": None,
                                                 "right_lands_in_time": None}, None),
    "biped-timed-loose.esm": ("Biped", 270, 372, 108, {"never_both_in_transfer": None,
                                                       "double_support_long_enough": 6,
                                                       "left_lands_in_time": 94,
                                                       "right_lands_in_time": 52}, None),
    "fischer.esm": ("Fischer", 62, 125, 13, {"mutex": None}, None),
    "railroad.esm": ("Crossing", 33, 55, 15, {"gate_down_before_the_train": None,
                                              "train_passes": None}, None),
    # Scenes of actors (docs/scenes.md): the escapement, the press, the tumbling box's hand.
    "pendulum-clock.esm": ("Clock", 240, 300, 180, {"exit_holds_on_the_left_swing": None,
                                                    "entry_holds_on_the_right_swing": None}, None),
    "damper-press.esm": ("Press", 4, 4, 3, {"no_press_while_springing_back": None}, None),
    "tumbling-box.esm": ("Tumble", 3, 3, 2, {"spun_only_once_started": None}, None),
    "biped-metronome.esm": ("Walk", 32, 58, 12, {"never_both_in_transfer": None}, None),
    "motoman-pick.esm": ("PickAndPlace", 22, 31, 14, {"never_close_while_moving": None}, None),
    "luxo-hop.esm": ("Hopping", 10, 13, 6, {"never_launch_in_flight": None}, None),
    "biped-path.esm": ("BipedPath", 28, 54, 9, {"never_both_in_transfer": None}, None),
}

# The broken controller never polls the right leg, so its reports on m_D go nowhere.
WARNINGS = {"biped-broken.esm": ["send `m_D!x_D` in `P_D` can never happen: no receive on `m_D` "
                                 "in system `Broken` matches it"] * 2}


def test_every_spec_is_pinned():
    assert sorted(p.name for p in SPECS.glob("*.esm")) == sorted(EXPECTED)


def _graph(system):
    """The whole product (no early stop), with BFS distances from the initial state."""
    r = explore(system, stop_early=False, keep_graph=True)
    assert r.complete
    dist = [0] * len(r.graph.states)
    for i, _, j in r.graph.edges:          # edges are in BFS order: parents before children
        if j != 0 and dist[j] == 0:
            dist[j] = dist[i] + 1
    index = {s: i for i, s in enumerate(r.graph.states)}
    return r, dist, index


def _assert_replays(system, trace):
    product = Product(system)
    assert trace.initial == product.initial()
    state = trace.initial
    for n, (step, nxt) in enumerate(trace.steps, start=1):
        assert is_step(product, state, step, nxt), f"step {n} of the trace is not a product step"
        state = nxt


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_counts_verdicts_and_shortest_traces(name):
    sysname, states, transitions, depth, props, deadlock_len = EXPECTED[name]
    spec = esm.load(SPECS / name)
    system = spec.system()
    assert system.name == sysname
    assert [w.message for w in spec.warnings] == WARNINGS.get(name, [])

    full, dist, index = _graph(system)
    assert (full.states, full.transitions, full.depth) == (states, transitions, depth)
    assert full.runtime_error is None

    result = spec.check()
    assert [p.name for p in result.properties] == list(props)
    successors = {}
    for i, _, j in full.graph.edges:
        successors.setdefault(i, []).append(j)

    for p in system.properties:
        verdict = result.verdict(p.name)
        want = props[p.name]
        if p.kind == "ltl":  # lassos are checked in depth by tests/test_liveness.py
            assert verdict.holds is (want is None)
            if want is not None:
                trace = verdict.violation.trace
                assert len(trace) == want and trace.states[-1] == trace.states[trace.loop_start]
                _assert_replays(system, trace)
            continue
        if p.kind == "bounded":
            assert verdict.holds is (want is None)
            if want is not None:
                assert verdict.violation.trace.path_length == want
                _assert_replays(system, verdict.violation.trace)
            continue
        formula = compile_expr(p.formula)
        if p.kind == "reachable":
            _assert_shortest_witness(system, verdict, want[1], formula, full, dist)
            continue
        bad = [dist[i] for i, s in enumerate(full.graph.states) if not formula(s)]
        if want is None:
            assert verdict.holds is True and verdict.violation is None
            assert bad == []
            continue
        assert verdict.holds is False
        trace = verdict.violation.trace
        assert trace.path_length == want == min(bad)     # shortest, each tick counted
        assert not formula(trace.states[-1])
        assert all(formula(s) for s in trace.states[:-1])
        _assert_replays(system, trace)

    dead = [dist[i] for i in range(len(full.graph.states)) if i not in successors]
    if deadlock_len is None:
        assert result.deadlock is None and result.deadlock_free is True
        assert dead == []
    else:
        assert result.deadlock_free is False
        trace = result.deadlock.trace
        assert trace.path_length == deadlock_len == min(dead)
        assert Product(system).steps(trace.states[-1]) == []
        _assert_replays(system, trace)
    fails = [w for w in props.values() if w is not None and not isinstance(w, tuple)
             or w == ("witness", None)]
    assert result.ok == (not fails and deadlock_len is None)


def _assert_shortest_witness(system, verdict, want, formula, full, dist):
    """A `reachable` holds with a witness to the nearest state satisfying it, or fails without one."""
    good = [dist[i] for i, s in enumerate(full.graph.states) if formula(s)]
    if want is None:
        assert verdict.holds is False and verdict.witness is None and good == []
        return
    assert verdict.holds is True and verdict.violation is None
    trace = verdict.witness.trace
    assert trace.path_length == want == min(good)
    assert formula(trace.states[-1]) and not any(formula(s) for s in trace.states[:-1])
    assert trace.violation == {"kind": "witness", "property": verdict.name}
    _assert_replays(system, trace)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_header_comment_states_the_count(name):
    text = (SPECS / name).read_text()
    header = "".join(line + "\n" for line in text.splitlines() if line.startswith("#"))
    assert "What the checker finds" in header
    found = re.search(r"(\d+) (?:reachable )?states", header.replace("\n#", ""))
    if found:  # biped-broken.esm gives the trace rather than the count
        assert int(found.group(1)) == EXPECTED[name][1]


def test_biped_paper_is_the_same_product_as_biped():
    a, b = (explore(esm.load(SPECS / f).system(), stop_early=False, keep_graph=True)
            for f in ("biped.esm", "biped-paper.esm"))
    sa, sb = (a.system, b.system)
    assert [v.qualname for v in sa.variables] == [v.qualname for v in sb.variables]
    decoded = lambda r: {tuple(sorted(r.system.decode(s).items())) for s in r.graph.states}  # noqa: E731
    assert decoded(a) == decoded(b)
    edges = lambda r: sorted((tuple(sorted(r.system.decode(r.graph.states[i]).items())),  # noqa: E731
                              tuple(sorted(r.system.decode(r.graph.states[j]).items())))
                             for i, _, j in r.graph.edges)
    assert edges(a) == edges(b)


def test_girard_fails_when_both_legs_lift():
    trace = esm.load(SPECS / "biped-girard.esm").check().verdict("never_both_in_transfer").violation.trace
    assert sorted(step.event for step, _ in trace.steps) == ["alpha_D", "alpha_E"]


def test_broken_controller_lifts_the_left_leg_blind():
    trace = esm.load(SPECS / "biped-broken.esm").check().verdict("never_both_in_transfer").violation.trace
    assert [step.channel for step, _ in trace.steps] == ["m_E", "c_D", "c_E"]


def _philosophers(n):
    text = (SPECS / "philosophers.esm").read_text()
    text, k = re.subn(r"^const N = \d+$", f"const N = {n}", text, flags=re.M)
    assert k == 1
    return esm.loads(text, f"philosophers-{n}.esm")


@pytest.mark.parametrize("n", [3, 5])
def test_philosophers_deadlock_is_every_philosopher_taking_its_left_fork(n):
    spec = _philosophers(n)
    system = spec.system()
    result = spec.check()
    trace = result.deadlock.trace
    assert len(trace) == n
    taken = []
    for step, _ in trace.steps:
        assert step.kind == "handshake"
        send, receive = step.actions
        phil = int(re.fullmatch(r"Phil\[(\d+)\]", send.machine).group(1))
        assert receive.machine == f"Fork[{phil}]"                  # its left fork
        assert step.channel == f"take[{phil}, {phil}]"
        assert send.text == f"Thinking -> HasLeft : take[{phil}, {phil}]!pick"
        taken.append(phil)
    assert sorted(taken) == list(range(n))                          # each philosopher once
    last = system.decode(trace.states[-1])
    for i in range(n):
        assert last[f"Phil[{i}].p"] == "HasLeft"
        assert last[f"Fork[{i}].holder"] == f"By[{i}]"
    _assert_replays(system, trace)
    # and it is the only deadlock
    full = explore(system, stop_early=False, keep_graph=True)
    sources = {i for i, _, _ in full.graph.edges}
    assert [i for i in range(full.states) if i not in sources] == [full.graph.states.index(trace.states[-1])]


def test_family_specs_declare_their_members():
    hexapod = esm.load(SPECS / "hexapod-tripod.esm").system()
    assert [m.name for m in hexapod.machines] == [f"Leg[{i}]" for i in range(6)] + ["Controller"]
    assert all(m.family == "Leg" and m.index == (i,) for i, m in enumerate(hexapod.machines[:6]))
    assert hexapod.machine("Leg[3]").channels == ["m[3]", "c[3]"]
    assert hexapod.machine("Controller").activities[:2] == ("Ask[0]", "Ask[1]")
    dinner = esm.load(SPECS / "philosophers.esm").system()
    assert dinner.machine("Fork[0]").activities == ("Free", "By[0]", "By[2]")
    assert sorted(dinner.machine("Phil[2]").channels) == sorted(
        ["take[2, 2]", "take[2, 0]", "drop[2, 2]", "drop[2, 0]"])


def _systems_of_every_spec() -> list[tuple[Path, str]]:
    return [(path, name) for path in sorted(SPECS.glob("*.esm")) for name in esm.load(path).systems]


@pytest.mark.parametrize("path, system", _systems_of_every_spec(),
                         ids=[f"{p.stem}-{s}" for p, s in _systems_of_every_spec()])
def test_check_json_and_diagrams_of_every_spec_run(path, system, tmp_path, capsys):
    """Each command on each spec ends with one of its documented exits, never an internal error
    (70): `check --json` (0 or 1, with its JSON), the machines diagram, and the product diagram
    (0, or 3 above its limit). The specs of time, synthesis and scenes came from separate work."""
    _cli_on(path, system, tmp_path, capsys)


def _cli_on(path: Path, system: str, tmp_path: Path, capsys) -> None:
    """`check --json`, `diagram` and `diagram --product` on one system of a file."""
    from esm.cli import main

    code = main(["check", str(path), "--system", system, "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code in (0, 1) and report["system"] == system
    assert main(["diagram", str(path), "--system", system, "-o", str(tmp_path / "machines.dot")]) == 0
    assert main(["diagram", str(path), "--system", system, "--product", "-o", str(tmp_path / "p.dot")]) in (0, 3)
    capsys.readouterr()


@pytest.mark.parametrize("plant", ["biped-plant", "hexapod-plant"])
def test_check_json_and_diagrams_of_a_synthesised_supervisor_run(plant, tmp_path, capsys):
    from esm.synthesis import synthesize

    spec = esm.load(SPECS / f"{plant}.esm")
    written = synthesize(spec.system(), spec.source)
    path = tmp_path / "supervised.esm"
    path.write_text(written.text)
    _cli_on(path, written.controlled, tmp_path, capsys)
