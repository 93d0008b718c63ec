"""BEEM as an oracle (docs/import.md): every plain instance of the families in ../shared/beem
imports, or is refused for a construct known not to be in esm's language yet, at its position;
every imported instance whose published reachable count is small is checked on both engines and
must have BEEM's numbers: the states of results.xml, and, where stat.xml lists them, its edges
(esm's transitions, one for one) and the states and edges of every breadth-first level.

`make test` checks the instances under SMALL states; `make test-all` (ESM_HEAVY=1) every one up
to 200,000 on both engines and up to 1,000,000 on the numpy engine. Without the models (../shared/beem beside the repository, or $ESM_BEEM) the tests
are skipped."""
from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import esm
from esm.api import import_dve
from esm.check.reference import explore
from esm.check.vectorised import explore_vectorised

ROOT = Path(__file__).resolve().parent.parent


def _beem() -> Path:
    """Where the models are: $ESM_BEEM, else `shared/beem` beside the repository (beside its
    main checkout, for a git worktree kept elsewhere)."""
    if os.environ.get("ESM_BEEM"):
        return Path(os.environ["ESM_BEEM"])
    places = [ROOT.parent]
    git = ROOT / ".git"
    if git.is_file() and git.read_text(encoding="utf-8").startswith("gitdir:"):
        gitdir = Path(git.read_text(encoding="utf-8").split(":", 1)[1].strip())  # MAIN/.git/worktrees/NAME
        places.append(gitdir.parent.parent.parent.parent)
    return next((p / "shared" / "beem" for p in places if (p / "shared" / "beem").is_dir()),
                places[0] / "shared" / "beem")


BEEM = _beem()
HEAVY = bool(os.environ.get("ESM_HEAVY"))
SMALL = 5_000
LIMIT = 200_000 if HEAVY else SMALL  # both engines up to here
LARGE = 1_000_000 if HEAVY else SMALL  # the numpy engine alone up to here (the reference is slow)
# Disagreements not yet explained, each with what is known; the test fails if one agrees.
UNEXPLAINED = {
    "anderson.1": "a byte assigned 256 (`next = next+1`, 538 steps): esm refuses the step as a "
                  "run-time error and stores 347,036 states, BEEM counts 347,039",
}

# What the translation refuses today, each a construct esm's language lacks: a refusal of any
# other kind is a new failure of the importer.
KNOWN_REFUSALS = (
    r"committed states \(`commit .*`\) are not in esm's language yet",
    r"`system sync;` \(every process steps at once\) is not in esm's language",
    r"buffered channel `.*` is used by .*; an esm fifo channel joins one sender and one receiver",
    r"a sync on an element of a channel array is not imported yet",
)


@dataclass(frozen=True)
class Instance:
    """One plain BEEM instance and its published numbers."""

    path: Path
    states: int | None  # results.xml's reachable states (None: the search did not complete)
    stat: Path | None  # its stat.xml, if published

    @property
    def name(self) -> str:
        return self.path.name.removesuffix(".dve")


def _instances() -> list[Instance]:
    if not BEEM.is_dir():
        return []
    found = []
    for path in sorted(BEEM.glob("*/generated_files/*.dve")):
        m = re.fullmatch(r"(.+)\.(\d+)\.dve", path.name)
        if m is None:  # a .propK.dve: the instance with a property process
            continue
        stat = path.with_name(f"{m.group(1)}.{m.group(2)}.stat.xml")
        found.append(Instance(path, _published(path.parent).get(int(m.group(2))),
                              stat if stat.exists() else None))
    return found


@lru_cache(maxsize=None)
def _published(directory: Path) -> dict[int, int]:
    """results.xml's state count of each instance whose reachability search completed."""
    try:
        root = ET.parse(directory / "results.xml").getroot()
    except (OSError, ET.ParseError):
        return {}
    out = {}
    for inst in root.iter("instance"):
        states, reach = inst.find("states"), inst.find("reach-time")
        if states is not None and reach is not None and reach.get("complete") == "yes":
            out[int(inst.get("id"))] = int(states.text)
    return out


def _stat(path: Path) -> tuple[int, int, list[tuple[int, int]]]:
    """stat.xml's states, edges and (states, edges) of each BFS level."""
    root = ET.parse(path).getroot()
    levels = sorted(root.iter("level"), key=lambda e: int(e.get("id")))
    return (int(root.findtext("states")), int(root.findtext("edges")),
            [(int(e.findtext("states")), int(e.findtext("edges"))) for e in levels])


INSTANCES = _instances()
pytestmark = pytest.mark.skipif(not INSTANCES, reason=f"no BEEM models at {BEEM}")


def imported(instance: Instance) -> str | None:
    """The instance's ESM text, or None when it is refused for a known reason (asserted)."""
    try:
        return import_dve(instance.path.read_text(encoding="utf-8"), instance.path.name)
    except esm.SpecError as exc:
        errors = [d for d in exc.diagnostics if d.severity == "error"]
        assert errors
        for d in errors:
            assert d.pos, f"{instance.name}: a refusal without a position: {d.message}"
            assert any(re.fullmatch(k, d.message) for k in KNOWN_REFUSALS), \
                f"{instance.name}: refused for a reason not known: {d.render(exc.source)}"
        return None


def levels(states: int, source: np.ndarray, target: np.ndarray) -> list[tuple[int, int]]:
    """(states, edges) of each BFS level of a graph whose states are numbered in BFS order from
    0: a state's parent is the first state expanded with an edge to it, the lowest-numbered one."""
    parent = np.full(states, states, dtype=np.int64)
    np.minimum.at(parent, target, source)
    depth = [0] * states
    for j, p in enumerate(parent.tolist()[1:], start=1):
        depth[j] = depth[p] + 1
    depth_of = np.array(depth, dtype=np.int64)
    count = int(depth_of.max()) + 1
    return list(zip(np.bincount(depth_of, minlength=count).tolist(),
                    np.bincount(depth_of[source], minlength=count).tolist()))


def measured(system, engine: str, cap: int) -> tuple[int, int, list[tuple[int, int]]]:
    """esm's states, transitions and (states, edges) per BFS level, on one engine, stopping
    (and failing) past `cap` states."""
    run = explore if engine == "reference" else explore_vectorised
    ex = run(system, deadlock=False, properties=[], keep_graph=True, max_states=cap)
    assert ex.complete and ex.runtime_error is None, \
        f"{engine}: {ex.runtime_error.message if ex.runtime_error else 'incomplete'}"
    graph = ex.graph
    if engine == "reference":
        source = np.array([s for s, _, _ in graph.edges], dtype=np.int64)
        target = np.array([t for _, _, t in graph.edges], dtype=np.int64)
    else:
        source, target = graph.source.astype(np.int64), graph.target.astype(np.int64)
    return ex.states, ex.transitions, levels(ex.states, source, target)


def _counted() -> list[Instance]:
    """The instances whose numbers are compared: published, and at most LARGE states."""
    return [i for i in INSTANCES if i.states is not None and i.states <= LARGE]


def _runs() -> list:
    """(instance, engine) of each comparison: both engines up to LIMIT states, numpy beyond."""
    runs = []
    for i in _counted():
        for engine in ("reference", "numpy") if i.states <= LIMIT else ("numpy",):
            marks = [pytest.mark.xfail(reason=UNEXPLAINED[i.name], strict=True)] if i.name in UNEXPLAINED else []
            runs.append(pytest.param(i, engine, id=f"{i.name}-{engine}", marks=marks))
    return runs


def _imported() -> list[Instance]:
    """The instances whose import is tried: every one with ESM_HEAVY; else the counted ones and
    each family's smallest instance (parsing all 3.6 MB of DVE takes lark some 15 s)."""
    if HEAVY:
        return INSTANCES
    smallest: dict[Path, Instance] = {}
    for i in INSTANCES:
        if i.path.parent not in smallest or i.path.stat().st_size < smallest[i.path.parent].path.stat().st_size:
            smallest[i.path.parent] = i
    return sorted(set(_counted()) | set(smallest.values()), key=lambda i: i.path)


@pytest.mark.parametrize("instance", _imported(), ids=[i.name for i in _imported()])
def test_an_instance_imports_or_is_refused_for_a_construct_known_missing(instance):
    text = imported(instance)
    if text is not None:
        assert esm.loads(text, f"{instance.path.name} (imported)").systems


@pytest.mark.parametrize("instance, engine", _runs())
def test_an_instance_has_beems_numbers(instance, engine):
    text = imported(instance)
    if text is None:
        pytest.skip("refused: a construct esm's language lacks")
    system = esm.loads(text, f"{instance.path.name} (imported)").system()
    states, transitions, by_level = measured(system, engine, 2 * instance.states)
    assert states == instance.states
    if instance.stat is not None:
        published_states, edges, published_levels = _stat(instance.stat)
        assert published_states == states
        assert transitions == edges
        assert by_level == published_levels
