"""The vectorised engine against the reference explorer (the oracle): the same states in the
same order, the same counts, verdicts and shortest traces, on every spec and on random specs."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_vliveness import RUNTIME

import esm
from esm.check.reference import explore
from esm.check.vectorised import NotPackable, explore_vectorised

HEAVY = bool(os.environ.get("ESM_HEAVY"))
SPECS = sorted(Path(__file__).resolve().parents[1].joinpath("specs").glob("*.esm"))


def summary(ex):
    def trace(v):
        return None if v is None else (v.trace.states, [s.actions for s, _ in v.trace.steps])
    return {
        "states": ex.states, "transitions": ex.transitions, "depth": ex.depth,
        "complete": ex.complete, "limit": ex.limit_reached,
        "violations": {k: (v.message, trace(v)) for k, v in ex.violations.items()},
        "witnesses": {k: trace(v) for k, v in ex.witnesses.items()},
        "deadlock": trace(ex.deadlock),
        "runtime": None if ex.runtime_error is None else (ex.runtime_error.message,
                                                          trace(ex.runtime_error)),
    }


OPTIONS = [{}, {"deadlock": False}, {"max_states": 7}, {"max_states": 1}, {"max_states": 14},
           {"stop_early": False}]


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
@pytest.mark.parametrize("options", OPTIONS, ids=str)
def test_same_exploration_as_the_reference(path, options):
    system = esm.load(path).system()
    assert summary(explore_vectorised(system, **options)) == summary(explore(system, **options))


def test_visits_states_in_the_reference_order(monkeypatch):
    import esm.check.vectorised as V

    monkeypatch.setattr(V, "CHUNK", 3)  # several chunks per level
    system = esm.load(Path(__file__).resolve().parents[1] / "specs" / "hexapod-tripod.esm").system()
    ref = explore(system, keep_graph=True, stop_early=False, deadlock=False)
    search = V._VectorSearch(system, 10**6, False, None, False)
    search.run(None)
    keys = search.store.keys[: search.store.size]
    rows = search.packing.unpack(keys)
    assert [tuple(int(v) for v in r) for r in rows] == ref.graph.states


def test_refuses_a_variable_wider_than_a_word():
    system = esm.loads("""
    esm Big { activity a : {A} = A
              data p : -4611686018427387904..4611686018427387904 = 0
              actions { A -> A : t[p : p + 1] }
              events t }
    """).system()
    with pytest.raises(NotPackable, match="Big.p .* needs 64 bits; at most 63 fit in a word"):
        explore_vectorised(system)


# ---------------------------------------------------------------- random specs

@st.composite
def random_spec(draw):
    """Two machines with small integer data, guards, assignments and a channel between them."""
    n_act = draw(st.integers(1, 3))
    acts = [f"A{i}" for i in range(n_act)]

    def action(sender: bool):
        src, dst = draw(st.sampled_from(acts)), draw(st.sampled_from(acts))
        guard = draw(st.sampled_from(["", "[v < 2] ", "[v != 1] ", "[v % 2 = 0] ", "[3 / (v + 1) > 1] "]))
        op = draw(st.sampled_from(["e[v : v + 1]", "e[v : (v + 2) % 4]", "", "e",
                                   "c!v" if sender else "c?v", "d!go" if sender else "d?go",
                                   "e[v : 4 / v]"]))
        return f"{src} -> {dst} : {guard}{op}".rstrip(" :")

    def machine(name: str, sender: bool):
        lines = [action(sender) for _ in range(draw(st.integers(1, 4)))]
        return (f"esm {name} {{ activity a : {{{', '.join(acts)}}} = A0\n data v : 0..3 = 0\n"
                f" channels c, d\n events e, go\n actions {{\n" + "\n".join(lines) + "\n }\n}\n")

    prop = draw(st.sampled_from(["always P.v + Q.v < 6", "never P@A0 and Q.v = 3", "always true"]))
    return machine("P", True) + machine("Q", False) + f"property p : {prop}\n"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_spec(), st.sampled_from(OPTIONS))
def test_random_specs_agree_with_the_reference(text, options):
    system = esm.loads(text).system()
    assert summary(explore_vectorised(system, **options)) == summary(explore(system, **options))


# ---------------------------------------------------------------- the compiled visited set

@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_the_hash_set_gives_the_reference_exploration(path, monkeypatch):
    import esm.check.vectorised as V

    monkeypatch.setattr(V, "HASH_FROM", 0)  # the compiled hash set from the first chunk on
    system = esm.load(path).system()
    for options in ({}, {"max_states": 14}, {"stop_early": False, "deadlock": False}):
        search = V._VectorSearch(system, options.get("max_states", 10**6), options.get("deadlock", True),
                                 None, options.get("stop_early", True))
        vec = search.run(None)
        assert isinstance(search.visited, V.hashset.HashVisited)
        assert summary(vec) == summary(explore(system, **options))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_spec(), st.sampled_from(OPTIONS))
def test_random_specs_agree_with_the_hash_set(text, options):
    from unittest import mock

    import esm.check.vectorised as V

    system = esm.loads(text).system()
    with mock.patch.object(V, "HASH_FROM", 0), \
            mock.patch.object(V.hashset, "HashVisited", wraps=V.hashset.HashVisited) as made:
        vec = explore_vectorised(system, **options)
    assert made.called  # the compiled set did the search, not the sorted one
    assert summary(vec) == summary(explore(system, **options))


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_the_compiled_matching_gives_the_numpy_pairs(path):
    import numpy as np

    import esm.check.vectorised as V

    system = esm.load(path).system()
    states = explore(system, keep_graph=True, stop_early=False, deadlock=False, max_states=3000).graph.states
    packing = V.Packing(system.variables)
    keys = packing.pack(np.array(states, dtype=np.int64))
    rows = packing.unpack(keys)
    table = V._MoveTable(V._moves(system), packing)
    table.fanout = 0.5  # the compiled pairs' arrays grow within the call
    (source, move, successors), numpy = table.match(rows, keys, compiled=True), table.match(rows, keys, compiled=False)
    assert len(source) and all((c == n).all() and c.dtype == n.dtype for c, n in zip((source, move), numpy[:2]))
    assert (successors == keys[source] + table.delta[move]).all()


def test_the_store_grows_in_place_unless_a_view_of_it_is_alive():
    import numpy as np

    from esm.check.vectorised import _Store

    store = _Store(capacity=4, moves=10)
    store.append(np.arange(4), np.arange(4) - 1, np.zeros(4, dtype=np.int32))
    keys = id(store.keys)
    store.append(np.arange(4, 9), np.arange(5), np.ones(5, dtype=np.int32))
    assert id(store.keys) == keys and len(store.keys) >= 9  # the same array, resized (realloc)
    view = store.keys[:3]
    store.append(np.arange(9, 30), np.arange(21), np.ones(21, dtype=np.int32))
    assert id(store.keys) != keys and view.tolist() == [0, 1, 2]  # copied: the view stays valid
    assert store.keys[: store.size].tolist() == list(range(30)) and store.parent[: store.size].tolist() == (
        list(range(-1, 3)) + list(range(5)) + list(range(21)))


def test_the_hash_set_grows_and_keeps_first_occurrences():
    import numpy as np

    from esm.check.hashset import FULL, HashVisited

    rng = np.random.default_rng(7)
    # Random batches, then few new keys per batch (it expects few), then a batch all new.
    batches = [rng.integers(0, 5000, size=3000) for _ in range(7)] + [rng.integers(0, 300, size=50)] * 5
    batches.append(np.arange(10**6, 10**6 + 40000))
    visited = HashVisited(batches[0][:10])
    seen = set(batches[0][:10].tolist())
    for batch in batches:
        before = len(visited.table)
        fresh = visited.fresh(batch)
        expected = [i for i, k in enumerate(batch.tolist()) if not (k in seen or seen.add(k))]
        assert fresh.tolist() == expected
        assert visited.size == len(seen) and visited.size <= FULL * len(visited.table)
    assert len(visited.table) > before  # the all-new batch made it grow, though it expected few



def test_a_key_not_in_the_hash_set_is_an_error_not_an_endless_probe():
    import numpy as np

    from esm.check import kernels
    from esm.check.hashset import HashVisited

    keys = np.arange(10, dtype=np.int64)
    numbers = HashVisited(keys).numbering(keys, np.dtype(np.int32))
    assert numbers(np.array([7, 3])).tolist() == [7, 3]
    with pytest.raises(LookupError):
        numbers(np.array([3, 11]))
    full = np.arange(1, 9, dtype=np.int64)  # no empty bucket: one cycle, then the error
    with pytest.raises(LookupError):
        kernels.numbers_of(full, np.zeros(8, np.int32), np.array([100]), np.zeros(1, np.int32))
    with pytest.raises(RuntimeError):
        kernels.insert(full, np.array([100]), np.zeros(1, np.int64))

# ---------------------------------------------------------------- the compiled-code cache

def _check_large(tmp_path: Path, cache: Path):
    """`esm check` of 2^18 states on the numpy engine (its compiled loops) in a fresh process,
    numba's cache in `cache`."""
    import os
    import subprocess
    import sys

    from test_memory import toggles

    spec = tmp_path / "wide.esm"
    spec.write_text(toggles(18))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.run([sys.executable, "-m", "esm", "check", "--engine", "numpy", str(spec)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)


def _damage(cache: Path) -> list[Path]:
    """Cut the hash set's index short, overwrite the matching's code with garbage, cut the
    unpacking's code in half: the ways a full disk or a killed copy leaves numba's files."""
    index = next(cache.rglob("kernels.insert-*.nbi"))
    code = next(cache.rglob("kernels.match-*.nbc"))
    half = next(cache.rglob("kernels._digits-*.nbc"))
    index.write_bytes(index.read_bytes()[:10])
    code.write_bytes(b"\x80\x05garbage" * 20)
    half.write_bytes(half.read_bytes()[: half.stat().st_size // 2])
    return [index, code, half]


def test_a_damaged_compiled_code_cache_is_compiled_again(tmp_path):
    """Found by a new user: a truncated numba cache file made every large numpy check exit 70
    (UnpicklingError) until the file was deleted by hand."""
    cache = tmp_path / "numba-cache"
    first = _check_large(tmp_path, cache)
    assert first.returncode == 0, first.stderr
    damaged = _damage(cache)
    mended = _check_large(tmp_path, cache)
    assert mended.returncode == 0, mended.stderr
    notes = [line for line in mended.stderr.splitlines() if "was damaged" in line]
    assert len(notes) == 1 and notes[0].startswith("esm: note: the compiled-code cache ")
    counts = (lambda out: [line.split(" s, ")[0].rsplit(",", 1)[0] for line in out.splitlines()
                           if "states," in line])
    assert counts(mended.stdout) == counts(first.stdout)
    healthy = _check_large(tmp_path, cache)  # the files were rewritten: no note, no compiling
    assert healthy.returncode == 0 and "damaged" not in healthy.stderr, healthy.stderr
    assert all(p.stat().st_size > 100 for p in damaged)


# ---------------------------------------------------------------- the compiled narrow search

COUNTER = """
esm Counter {
  activity a : {A} = A
  data n : 0..1000000000000 = 0
  actions { A -> A : tick[n : n + 1] }
  events tick
}
"""
NARROW = ["abp", "biped-broken", "philosophers", "peterson-broken", "biped-timed-loose", "fischer", "kofn"]


def _narrow_from_the_start(monkeypatch) -> None:
    import esm.check.vectorised as V

    monkeypatch.setattr(V, "NARROW_LEVELS", 1)  # compiled from the second level on, however wide
    monkeypatch.setattr(V, "NARROW_WIDTH", 10**9)


def _narrow_search(system, **options):
    import esm.check.vectorised as V

    search = V._VectorSearch(system, options.get("max_states", 10**6), options.get("deadlock", True),
                             None, options.get("stop_early", True))
    return search, search.run(None)


@pytest.mark.parametrize("path", [p for p in SPECS if p.stem in NARROW], ids=lambda p: p.stem)
def test_the_compiled_narrow_search_gives_the_reference_exploration(path, monkeypatch):
    _narrow_from_the_start(monkeypatch)
    system = esm.load(path).system()
    for options in OPTIONS:
        search, vec = _narrow_search(system, **options)
        assert search.narrow or vec.states <= 2  # it took the compiled search (when it got there)
        assert summary(vec) == summary(explore(system, **options)), options


@settings(max_examples=100 if HEAVY else 6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_spec(), st.sampled_from(OPTIONS))
def test_random_specs_agree_with_the_compiled_narrow_search(text, options):
    """Guards that divide by zero and updates out of range: the run-time faults as the reference
    meets them (each example compiles its own search: a few here, many with ESM_HEAVY=1)."""
    from unittest import mock

    import esm.check.vectorised as V

    system = esm.loads(text).system()
    with mock.patch.object(V, "NARROW_LEVELS", 1), mock.patch.object(V, "NARROW_WIDTH", 10**9):
        vec = explore_vectorised(system, **options)
    assert summary(vec) == summary(explore(system, **options))



FAULTY_COUNTER = RUNTIME.replace("0..5000", "0..150")  # 302 states, two a level; C ends in a run-time error


def _search_left(system, narrow: bool, hash_from: int, options: dict) -> dict:
    """What a search leaves behind, as explore_vectorised keeps its graph (partial_graph too)."""
    from unittest import mock

    import numpy as np

    import esm.check.vectorised as V

    with mock.patch.object(V, "NARROW_LEVELS", 1 if narrow else 10**9), \
            mock.patch.object(V, "NARROW_WIDTH", 10**9), mock.patch.object(V, "HASH_FROM", hash_from):
        search, result = _narrow_search(system, **options)
    assert bool(search.narrow) == narrow or result.states <= 2
    store, visited = search.store, search.visited
    if isinstance(visited, V.hashset.HashVisited):
        held = visited.table[visited.table != 0] - 1
        assert visited.size == len(held)
    else:
        held = np.concatenate([visited.main, visited.buffer])
    partial = result.limit == "states"
    graph = (V.state_graph(search, search.processed if partial else store.size)
             if result.complete or partial else None)
    return {"summary": summary(result), "processed": search.processed,
            "store": [a[: store.size].tolist() for a in (store.keys, store.parent, store.move)],
            "visited": sorted(held.tolist()),
            "graph": graph and [graph.expanded] + [a.tolist() for a in (graph.keys, graph.source, graph.target,
                                                                         graph.move)]}


@pytest.mark.parametrize("hash_from", [0, 1 << 17], ids=["hash set", "sorted set"])
@pytest.mark.parametrize("spec", ["faulty counter", "abp", "philosophers"])
def test_the_compiled_narrow_search_leaves_what_the_level_by_level_search_leaves(spec, hash_from):
    """Found by a hang: stopped by max_states inside a state, the compiled search counted that
    state expanded, and the partial graph of a linear-time probe looked its successor past the
    limit up in the hash set for ever. The store, the visited set, the states expanded and the
    graph are now the level-by-level search's, stopped by a limit, a run-time error or not."""
    system = (esm.loads(FAULTY_COUNTER) if spec == "faulty counter"
              else esm.load(next(p for p in SPECS if p.stem == spec))).system()
    faults = 0
    for options in OPTIONS + [{"max_states": 151}, {"max_states": 200, "stop_early": False}]:
        compiled = _search_left(system, True, hash_from, options)
        assert compiled == _search_left(system, False, hash_from, options), options
        faults += compiled["summary"]["runtime"] is not None
    assert faults or spec != "faulty counter"

def test_a_counter_is_searched_compiled_in_few_bytes_a_state():
    """Found by a new user: an unbounded counter ran on the reference engine at 56k states/s and
    336 bytes a state (the numpy engine: 750 states/s, a millisecond a BFS level)."""
    from esm.check.vectorised import engine_choice

    system = esm.loads(COUNTER).system()
    assert engine_choice(system) == ("numpy", "auto: 1 state per level, searched compiled")
    search, result = _narrow_search(system, max_states=600_000)
    assert search.narrow and result.states == 600_000 and result.depth == 599_999
    assert result.limit_reached and result.transitions == 599_999
    assert result.bytes_per_state <= 40


def test_a_counter_is_said_to_be_one_early(tmp_path, capsys):
    from esm.cli import main

    spec = tmp_path / "counter.esm"
    spec.write_text(COUNTER)
    assert main(["check", str(spec), "--max-states", "300000"]) == 3
    err = capsys.readouterr().err
    assert err.count("esm: note: the depth grows by one with each state") == 1
    assert main(["check", "-q", str(spec), "--max-states", "300000"]) == 3
    assert capsys.readouterr().err == ""


def test_a_spec_that_does_not_compile_stays_on_the_reference_when_narrow():
    """A member assigned by an index known at run time has no compiled form: `auto` keeps the
    reference for a narrow search of it."""
    from esm.check.vectorised import engine_choice

    system = esm.loads(COUNTER.replace("data n : 0..1000000000000 = 0",
                                       "data n : 0..1000000000000 = 0\n  data y[0..1] : 0..1 = 0")
                       .replace("tick[n : n + 1]", "tick[n : n + 1, y[n % 2] : 1]")).system()
    assert engine_choice(system)[0] == "reference"


def test_the_engine_choice_explores_no_more_than_max_states():
    # The probe that picks the engine stopped at 20,000 states, not at --max-states: a search
    # limited to 100 said "auto: 604 states in all" beside "deadlock unknown (search incomplete)".
    from esm.check.verdicts import check as check_system

    spec = esm.loads("esm A {\n  activity a : {W} = W\n  data c : 0..600 = 0\n  events inc\n"
                     "  actions {\n    W -> W : [c < 600] inc { c := c + 1 }\n  }\n}\n")
    result = check_system(spec.system(), max_states=100)
    assert result.states == 100 and result.exploration.limit_reached
    assert "in all" not in result.exploration.engine_reason
