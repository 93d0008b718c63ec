"""The seam matrix: every spec of specs/ and examples/ (and the DVE models of specs/, through
`esm import`) through every command it fits, and the commands cross-checked against each other.

Rows are the systems of the spec files (found by glob: a new spec joins by being saved there);
columns are the entries of COMMANDS (a new command joins by being added to that list, with the
predicate saying which systems it fits). A cell that does not fit a system is skipped, and says
why. Each cell asserts something that fails when the two stages it joins disagree:

- check: the reference engine and the numpy engine give the same counts, verdicts and trace
  lengths (the reference is the oracle);
- simulate: the steps the simulator offers at each reachable state are the numpy engine's
  successors of that state, to the same targets (two independent ways of building moves);
- diagram: both views are drawn; the machines view carries every action's text on its edge;
- synthesize: a plant's supervisor is written, reads back, and its closed loop checks the same on
  both engines;
- animate: a spec bound by a gait or a scene runs under it; every leg's transfer lasts the gait's
  transfer time.

- spin: the Promela export, run by SPIN, has esm's states, transitions, deadlocks and verdicts
  (tests/test_export_promela.py's oracle);
- spin-per-machine: so has the export machine by machine, where SPIN builds the steps
  (tests/test_spin_machines.py's oracle): on a sample of the specs in `make test`, on every
  system it can write in `make test-all`.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

import esm
from esm.check.reference import explore
from esm.check.vectorised import NotPackable, explore_vectorised
from esm.check.verdicts import check
from esm.lang.model import System

ROOT = Path(__file__).resolve().parent.parent
SPEC_FILES = (sorted((ROOT / "specs").glob("*.esm")) + sorted((ROOT / "examples").glob("*.esm"))
              + sorted((ROOT / "specs").glob("*.dve")))  # a DVE model, read through `esm import`

# The gaits and scenes that bind a spec (`esm animate SPEC --gait|--scene FILE`).
BINDINGS: dict[str, list[str]] = {
    "biped.esm": ["gaits/biped.toml"],
    "biped-paper.esm": ["gaits/biped.toml"],
    "quadruped-wave.esm": ["gaits/quadruped-wave.toml"],
    "hexapod-tripod.esm": ["gaits/hexapod-tripod.toml"],
    "hexapod-tripod-sync.esm": ["gaits/hexapod-tripod-sync.toml"],
    "quadruped-trot.esm": ["gaits/quadruped-trot.toml"],
    "pendulum-clock.esm": ["scenes/pendulum-clock.toml"],
    "damper-press.esm": ["scenes/damper-press.toml"],
    "tumbling-box.esm": ["scenes/tumbling-box.toml"],
    "biped-metronome.esm": ["scenes/biped-metronome.toml"],
    "motoman-pick.esm": ["scenes/motoman-pick.toml"],
    "luxo-hop.esm": ["scenes/luxo-hop.toml"],
    "biped-path.esm": ["scenes/biped-path.toml"],
}


@dataclass(frozen=True)
class Row:
    """One system of one spec file."""

    path: Path
    system_name: str

    @property
    def id(self) -> str:
        return f"{self.path.parent.name}/{self.path.stem}:{self.system_name}"

    def system(self) -> System:
        return _loaded(self.path).systems[self.system_name]


_CACHE: dict[Path, esm.Spec] = {}


def _loaded(path: Path) -> esm.Spec:
    if path not in _CACHE:
        _CACHE[path] = esm.load(path)
    return _CACHE[path]


ROWS = [Row(path, name) for path in SPEC_FILES for name in _loaded(path).systems]


# ---------------------------------------------------------------- the cells

def check_on_both_engines(row: Row, tmp_path: Path) -> None:
    """The numpy engine finds what the reference engine finds."""
    system = row.system()
    results = {engine: check(system, engine=engine, fairness=None) for engine in ("reference", "numpy")}
    ref, fast = results["reference"], results["numpy"]
    assert (fast.states, fast.transitions) == (ref.states, ref.transitions)
    assert fast.deadlock_free == ref.deadlock_free
    for mine, theirs in zip(fast.properties, ref.properties, strict=True):
        assert (mine.name, mine.holds) == (theirs.name, theirs.holds)
        for kind in ("violation", "witness"):
            a, b = getattr(mine, kind), getattr(theirs, kind)
            assert (a is None) == (b is None), (mine.name, kind)
            if a is not None and a.trace is not None:
                assert len(a.trace.steps) == len(b.trace.steps), (mine.name, kind)


def _step_key(step, target) -> tuple:
    return (tuple((a.machine, a.index) for a in step.actions), tuple(step.values), tuple(target))


def _engine_successors(system: System) -> dict[tuple, Counter]:
    """Every reachable state's outgoing steps, by the numpy engine where the state packs (its moves
    are built apart from the product the simulator uses), else by the reference engine (the
    simulator's own product: the cell then checks only the session's bookkeeping)."""
    try:
        graph = explore_vectorised(system, stop_early=False, keep_graph=True, deadlock=False).graph
        states = graph.states(range(len(graph.keys)))
        edges = [(states[s], graph.step(m, states[s]), states[t])
                 for s, m, t in zip(graph.source.tolist(), graph.move.tolist(), graph.target.tolist())]
    except NotPackable:
        graph = explore(system, stop_early=False, keep_graph=True, deadlock=False).graph
        states = graph.states
        edges = [(states[s], step, states[t]) for s, step, t in graph.edges]
    out: dict[tuple, Counter] = {s: Counter() for s in states}
    for source, step, target in edges:
        out[source][_step_key(step, target)] += 1
    return out


def simulate_offers_the_engines_successors(row: Row, tmp_path: Path) -> None:
    """Walk the simulator through every reachable state (taking its offered steps, as the page's
    buttons do); at each, its enabled steps are the engine's successors."""
    from esm.simulate.session import Session

    system = row.system()
    expected = _engine_successors(system)
    session = Session(system)
    paths = {session.state: []}
    queue = [session.state]
    while queue:
        state = queue.pop(0)
        session.reset()
        for index in paths[state]:
            session.take(index)
        assert session.state == state
        offered = Counter()
        for index, choice in enumerate(session.choices()):
            if choice.after is None:  # a run-time error: the engines store no state for it
                continue
            offered[_step_key(choice.step, choice.after)] += 1
            if choice.after not in paths:
                paths[choice.after] = paths[state] + [index]
                queue.append(choice.after)
        assert offered == expected[state], f"state {state}"
    assert set(paths) == set(expected)


def diagrams_show_every_action(row: Row, tmp_path: Path) -> None:
    """Both views are drawn; each action's text as written (guard, operation, update block) is
    on its edge of the machines view, and on the simulator's step buttons."""
    from esm.drawing.diagram import DiagramTooLarge, product_graph

    from diagram_helpers import button_texts_vs_action_texts, edge_texts_vs_action_texts

    system = row.system()
    assert edge_texts_vs_action_texts(system) == []
    assert button_texts_vs_action_texts(system, steps=60) == []
    try:
        product_graph(system)
    except DiagramTooLarge:
        pass  # past the view's size bound the command says so; the bound is tested elsewhere


def _is_plant(row: Row) -> bool:
    from esm.base.errors import EsmError

    from esm.synthesis.plant import plant_rules

    system = row.system()
    if not system.uncontrollable:
        return False
    try:
        plant_rules(system, _loaded(row.path).source)
    except EsmError:
        return False
    return True


def synthesize_writes_a_supervisor_that_reads_back(row: Row, tmp_path: Path) -> None:
    """The written closed loop reads back and checks the same on both engines."""
    spec = _loaded(row.path)
    found = spec.synthesize(row.system_name)
    if found.text is None:  # no supervisor exists: then an uncontrollable path shows why
        assert found.counterexample is not None
        return
    again = esm.loads(found.text, f"{row.path.stem}-supervised.esm")
    for name, system in again.systems.items():
        ref = check(system, engine="reference")
        fast = check(system, engine="numpy")
        assert (ref.states, ref.transitions) == (fast.states, fast.transitions), name
        assert [p.holds for p in ref.properties] == [p.holds for p in fast.properties], name


def animate_under_its_bindings(row: Row, tmp_path: Path) -> None:
    """The spec runs under each gait or scene that binds it (the timed run the animation draws);
    under a gait, the run it writes, read back, gives every leg the gait's transfer time."""
    from esm.check.trace import load_trace
    from esm.cli.main import main
    from esm.motion.gaitfile import load_gait
    from esm.motion.walk import plan_walk, timing_of
    from esm.motion.timed import transfer_mismatches

    for binding in BINDINGS[row.path.name]:
        flag = "--gait" if binding.startswith("gaits/") else "--scene"
        out = tmp_path / f"{Path(binding).stem}.gif"
        trace = tmp_path / f"{Path(binding).stem}.json"
        code = main(["animate", str(row.path), flag, str(ROOT / binding), "-o", str(out),
                     "--duration", "1", "--fps", "4", "--size", "64x64", "--trace-out", str(trace),
                     "-q", "--system", row.system_name])
        assert code == 0, binding
        assert out.stat().st_size > 0 and trace.stat().st_size > 0
        if flag == "--gait":
            gait = load_gait(ROOT / binding)
            walk = plan_walk(row.system(), gait, 1.0, 4, load_trace(str(trace), row.system()))
            assert transfer_mismatches(walk.run, timing_of(gait)) == [], binding


def spin_finds_the_same_product(row: Row, tmp_path: Path) -> None:
    """SPIN, on `esm export --promela`'s model, counts esm's states and gives its verdicts."""
    from test_export_promela import GCC, SPIN, _agree

    if SPIN is None or GCC is None:
        pytest.skip("SPIN cross-check needs `spin` and `gcc` on PATH")
    _agree(row.system(), tmp_path)


def spin_builds_the_same_product(row: Row, tmp_path: Path) -> None:
    """SPIN, on `esm export --promela --per-machine`'s model, builds esm's product."""
    from test_spin_machines import agree

    agree(row.system(), tmp_path)


def _per_machine(row: Row) -> bool:
    from test_spin_machines import GCC, HEAVY, SAMPLE, SPIN

    system = row.system()
    return (SPIN is not None and GCC is not None and not system.timed and not system.ends
            and (HEAVY or row.path.stem in SAMPLE))


@dataclass(frozen=True)
class Command:
    name: str
    fits: Callable[[Row], bool]
    run: Callable[[Row, Path], None]
    why_not: str = ""


COMMANDS = [
    Command("check", lambda row: True, check_on_both_engines),
    Command("spin", lambda row: True, spin_finds_the_same_product),
    Command("spin-per-machine", _per_machine, spin_builds_the_same_product,
            "timed, with `end`, or not in make test's sample (make test-all runs it)"),
    Command("simulate", lambda row: True, simulate_offers_the_engines_successors),
    Command("diagram", lambda row: True, diagrams_show_every_action),
    Command("synthesize", _is_plant, synthesize_writes_a_supervisor_that_reads_back, "not a plant"),
    Command("animate", lambda row: row.path.name in BINDINGS and row.path.parent.name == "specs",
            animate_under_its_bindings, "no gait or scene binds it"),
]


@pytest.mark.parametrize("command", COMMANDS, ids=[c.name for c in COMMANDS])
@pytest.mark.parametrize("row", ROWS, ids=[r.id for r in ROWS])
def test_seam(row: Row, command: Command, tmp_path: Path) -> None:
    if not command.fits(row):
        pytest.skip(command.why_not)
    command.run(row, tmp_path)


def test_the_matrix_covers_every_spec_file_and_binding():
    assert {r.path for r in ROWS} == set(SPEC_FILES)
    for spec, bindings in BINDINGS.items():
        assert (ROOT / "specs" / spec).exists(), spec
        for binding in bindings:
            assert (ROOT / binding).exists(), binding
    bound = {spec for spec in BINDINGS}
    for gait in (ROOT / "gaits").glob("*.toml"):
        assert any(f"gaits/{gait.name}" in b for bs in BINDINGS.values() for b in bs), gait.name
    for scene in (ROOT / "scenes").glob("*.toml"):
        assert any(f"scenes/{scene.name}" in b for bs in BINDINGS.values() for b in bs), scene.name
    assert bound
