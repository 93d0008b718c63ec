"""States wider than one 64-bit word stay on the numpy engine: packed into several words, with
the same states, transitions, verdicts and traces as the reference (the oracle). Besides specs
that are wide by nature (many variables, wide types, fifo contents), every spec and random spec
is run with words made tiny (`WORD_VALUES`), so that its states are cut into many words."""
from __future__ import annotations

import json
import re
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_fuzz import valid_specs
from test_part_two import part_two_specs
from test_vexplore import OPTIONS, random_spec, summary
from test_memory import toggles as memory_toggles
from test_vliveness import FAIRNESS, assert_same_verdicts

import esm
from esm.base.errors import SpecError
from esm.check import vectorised as V
from esm.check.reference import explore
from esm.check.vectorised import Packing, explore_vectorised
from esm.cli.main import main
from esm.lang.model import RangeType, Variable

SPECS = sorted(Path(__file__).resolve().parents[1].joinpath("specs").glob("*.esm"))
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@contextmanager
def tiny_words(values: int = 3):
    """Words of a key hold `values` values: nearly every variable gets a word of its own."""
    with mock.patch.object(V, "WORD_VALUES", values):
        yield


def same_as_reference(system, **options) -> None:
    vec = explore_vectorised(system, **options)
    assert summary(vec) == summary(explore(system, **options))


# ---------------------------------------------------------------- the packing

@given(st.lists(st.tuples(st.integers(-(2**62), 2**62), st.integers(0, 2**62)), min_size=1, max_size=12),
       st.integers(2, 2**63 - 1), st.randoms(use_true_random=False))
def test_packing_round_trips_and_keeps_states_apart(types, word_values, rnd):
    variables = [Variable("M", f"v{i}", RangeType(lo, min(lo + width, 2**62)), lo, "data", i)
                 for i, (lo, width) in enumerate(types)]
    with mock.patch.object(V, "WORD_VALUES", word_values):
        packing = Packing(variables)
    rows = np.array([[rnd.randint(v.type.lo, v.type.hi) for v in variables] for _ in range(20)], dtype=np.int64)
    rows[10:] = rows[:10]  # equal states must have equal keys
    rows[15, 0] = variables[0].type.lo if rows[15, 0] != variables[0].type.lo else variables[0].type.hi
    keys = packing.pack(rows)
    assert keys.dtype == packing.dtype and packing.dtype.itemsize == 8 * packing.words
    assert (packing.unpack(keys) == rows).all()
    distinct = {tuple(r) for r in rows.tolist()}
    assert len(np.unique(keys)) == len(distinct)


# Sizes about the compiled unpacking's switch from floating-point to integer division, and any.
SIZES = st.one_of(st.integers(0, 12), st.integers(2**32 - 3, 2**32 + 3), st.integers(0, 2**62))


@given(st.lists(st.tuples(st.integers(-(2**62), 2**62), SIZES), min_size=1, max_size=12),
       st.one_of(st.integers(2, 2**63 - 1), st.just(2**63 - 1)), st.randoms(use_true_random=False))
def test_compiled_unpacking_gives_the_numpy_rows(types, word_values, rnd):
    variables = [Variable("M", f"v{i}", RangeType(lo, min(lo + width, 2**62)), lo, "data", i)
                 for i, (lo, width) in enumerate(types)]
    with mock.patch.object(V, "WORD_VALUES", word_values):
        packing = Packing(variables)
    rows = np.array([[rnd.choice([v.type.lo, v.type.hi, rnd.randint(v.type.lo, v.type.hi)]) for v in variables]
                     for _ in range(40)], dtype=np.int64)
    keys = packing.pack(rows)
    compiled = packing.unpack(keys, compiled=True)
    assert (compiled == rows).all() and (compiled == packing.unpack(keys)).all()


def test_one_word_is_the_plain_mixed_radix_key():
    system = esm.load(Path(__file__).resolve().parents[1] / "specs" / "philosophers.esm").system()
    packing = Packing(system.variables)
    state = system.initial_state()
    expected = 0
    for v, value in zip(system.variables, state):
        expected = expected * v.type.size + (value - v.type.lo)
    assert packing.words == 1 and packing.pack(np.array([state]))[0] == expected


# ---------------------------------------------------------------- specs wide by nature

def toggles(k: int) -> str:
    """k booleans; only the first three change: wide states, a small space."""
    data = "\n".join(f"  data b{i} : bool = false" for i in range(k))
    return (f"esm W {{\n  activity a : {{A, B}} = A\n{data}\n  events t\n  actions {{\n"
            "    A -> B : t[b0 : not b0]\n    B -> A : [b0] t[b1 : not b1]\n    B -> A : [not b0] t[b2 : b1]\n"
            f"    A -> A : [b1 and b2] t[b{k - 1} : true]\n  }}\n}}\n"
            f"property p : always not b{k - 1}\n")


WIDE_TYPES = """
esm Big {
  activity a : {A, B} = A
  data p : 0..999999999999 = 999999999990
  data q : -999999999999..999999999999 = 0
  data r : 0..999999999999 = 7
  events t, u
  actions {
    A -> B : [p < 999999999999] t[p : p + 1, q : q - p]
    B -> A : u[r : (r * 3) % 999999999999]
    B -> B : [q < -3] u[q : q + 999999999]
  }
}
property small : always Big.q > -5000000000000
"""

FIFO = """
channel k : fifo 12
esm S { activity a : {A} = A
        data n : 0..40 = 0
        actions { A -> A : [n < 40] k!n { n := n + 1 } } }
esm R { activity a : {A} = A
        data got : 0..40 = 0
        actions { A -> A : k?got } }
property ordered : always R.got <= S.n
"""


@pytest.mark.parametrize("text, words", [(toggles(130), 3), (WIDE_TYPES, 3), (FIFO, 2)],
                         ids=["many-variables", "wide-types", "fifo-contents"])
@pytest.mark.parametrize("options", [{}, {"deadlock": False}, {"max_states": 40}, {"stop_early": False}], ids=str)
def test_wide_specs_stay_on_the_numpy_engine_with_the_reference_results(text, words, options):
    system = esm.loads(text).system()
    assert Packing(system.variables).words == words
    same_as_reference(system, **{"max_states": 2000, **options})


def test_auto_takes_numpy_for_a_wide_space_and_says_why(capsys, tmp_path):
    spec = tmp_path / "wide.esm"
    spec.write_text(memory_toggles(70))  # each of 70 booleans toggled on its own: two words
    assert main(["check", "-q", "--json", "--no-deadlock", "--max-states", "30000", str(spec)]) == 3
    data = json.loads(capsys.readouterr().out)
    assert data["engine"] == "numpy" and data["engine_reason"].startswith("auto: ")
    assert data["engine_reason"].endswith(" states per level")
    assert main(["check", "--no-deadlock", "--max-states", "30000", str(spec)]) == 3
    assert f"(numpy engine, {data['engine_reason']})" in capsys.readouterr().out


def test_wide_liveness_has_the_reference_verdicts():
    text = toggles(70) + "property live : always eventually W@A\nproperty dead : eventually W.b69\n"
    system = esm.loads(text).system()
    assert Packing(system.variables).words == 2
    for fairness in ("none", "strong"):
        assert_same_verdicts(system, fairness)


# ---------------------------------------------------------------- every spec, cut into tiny words

@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_every_spec_in_tiny_words(path):
    system = esm.load(path).system()
    with tiny_words():
        assert Packing(system.variables).words > 1
        for options in ({}, {"max_states": 14}, {"stop_early": False}):
            same_as_reference(system, **options)


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_every_spec_in_tiny_words_by_the_compiled_loops(path):
    system = esm.load(path).system()
    with tiny_words(), mock.patch.object(V, "HASH_FROM", 0):  # compiled from the first chunk on
        for options in ({}, {"stop_early": False}):
            same_as_reference(system, **options)


@SETTINGS
@given(random_spec(), st.sampled_from(OPTIONS))
def test_random_specs_in_tiny_words(text, options):
    with tiny_words():
        same_as_reference(esm.loads(text).system(), **options)


def part_two_system(text: str):
    """The system of a random part-two spec, or None when it is refused statically (a shared
    variable assigned twice in one sync step)."""
    try:
        return esm.loads(text).system()
    except SpecError:
        return None


@SETTINGS
@given(part_two_specs())
def test_random_part_two_specs_in_tiny_words(text):
    system = part_two_system(text)
    if system is not None:
        with tiny_words():
            same_as_reference(system, stop_early=False, max_states=3000)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_specs(), st.sampled_from(FAIRNESS[1:]))
def test_random_liveness_in_tiny_words(src, fairness):
    formula, init = re.search(r"property p : always (.*) or (M0@\w+)\n", src).groups()
    src += f"property l : always (({formula}) or eventually {init})\n"
    with tiny_words():
        assert_same_verdicts(esm.loads(src).system(), fairness)
