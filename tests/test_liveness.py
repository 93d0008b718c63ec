"""Linear-time properties on small specs: verdicts with and without fairness, lasso shape (the
prefix and cycle replay through the product, the cycle closes, it is fair, the property's negation
holds on it), the stuttering convention at deadlocks, the CLI's JSON."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from frontend_helpers import dedent
from hypothesis import given, settings
from hypothesis import strategies as st

import esm
from esm.base.errors import SpecError
from esm.check.liveness import step_units
from esm.check.ltl import holds_on_lasso
from esm.check.product import Product
from esm.lang.evaluate import EvalError, compile_expr

# A toggles S/T but may also idle in S forever; B flips U/V.
IDLER = dedent("""
    esm A {
      activity x : {S, T} = S
      actions {
        S -> T
        T -> S
        S -> S
      }
    }
    esm B {
      activity y : {U, V} = U
      actions {
        U -> V
        V -> U
      }
    }
""")

# A handshake ping-pong: P offers on c in every activity; Q takes it only in R0, and in R1 it
# may also spin. Q is always enabled, P is enabled only when Q is in R0 (strong vs weak fairness).
FLICKER = dedent("""
    esm P {
      activity p : {A0} = A0
      channels c
      events go
      actions { A0 -> A0 : c!go }
    }
    esm Q {
      activity q : {R0, R1} = R0
      channels c
      events go
      actions {
        R0 -> R1 : c?go
        R0 -> R1
        R1 -> R0
      }
    }
""")

HALTS = dedent("""
    esm H {
      activity h : {Run, Done} = Run
      actions { Run -> Done }
    }
""")


def verdict(src: str, prop: str, fairness: str | None = None):
    spec = esm.loads(src + f"property p : {prop}\n")
    result = spec.check(fairness=fairness)
    v = result.verdict("p")
    if v.violation is not None:
        assert_good_lasso(spec.system(), v.violation.trace, result.fairness)
    return v.holds


def assert_good_lasso(system, trace, fairness) -> None:
    """The lasso replays, its cycle closes, it is fair, and the property fails on it."""
    product = Product(system)
    state = product.initial()
    assert trace.initial == state
    for step, nxt in trace.steps:
        assert (step, nxt) in list(product.steps(state)), "a step of the lasso is not a product step"
        state = nxt
    states = trace.states
    L = trace.loop_start
    assert L is not None and 0 <= L <= len(trace.steps)
    assert states[-1] == states[L], "the cycle does not close"
    cycle_steps = [s for s, _ in trace.steps[L:]]
    if not cycle_steps:  # stuttering: the last state is a deadlock
        assert not list(product.steps(states[-1]))
        word, loop = states, len(states) - 1
    else:
        word, loop = states[:-1], L
        for m, kind in fairness.items():  # a unit is a machine, or one action (`M: text`)
            moves = any(m in step_units(s) for s in cycle_steps)
            enabled = [any(m in step_units(st) for st, _ in product.steps(x)) for x in states[L:-1]]
            if kind == "weak":
                assert moves or not all(enabled), f"weak fairness of {m} is violated on the cycle"
            else:
                assert moves or not any(enabled), f"strong fairness of {m} is violated on the cycle"
    prop = next(p for p in system.properties if p.name == trace.violation["property"]) \
        if trace.violation else system.properties[-1]

    def holds(expr, s) -> bool:
        try:
            return bool(compile_expr(expr)(s))
        except EvalError:
            return False

    assert not holds_on_lasso(prop.ltl, word, loop, holds), "the property holds on its counterexample"


def test_invariants_stay_invariants_and_the_rest_is_ltl():
    spec = esm.loads(IDLER + "property i : always x = S or x = T\nproperty l : always eventually A@T\n")
    kinds = {p.name: p.kind for p in spec.system().properties}
    assert kinds == {"i": "invariant", "l": "ltl"}


@pytest.mark.parametrize("prop, none, weak", [
    ("always eventually B@V", False, True),   # B starves only without fairness
    ("always eventually A@T", False, False),  # A may idle in S forever: it still moves (S -> S)
    ("always (A@T -> eventually A@S)", False, True),
    ("x = S until x = T", False, False),
    ("not eventually x = T", False, False),
    ("eventually always x = S", False, False),
    ("always (x = S or x = T)", True, True),
    ("always (B@U -> next B@V)", False, False),  # A may move instead
    ("always eventually (x = T or next x = T) or eventually always x = S", True, True),  # a tautology
])
def test_verdicts_with_and_without_weak_fairness(prop, none, weak):
    assert verdict(IDLER, prop, "none") is none
    assert verdict(IDLER, prop, "weak") is weak


def test_strong_fairness_is_stronger_than_weak():
    # P is enabled only in Q's R0, so never continuously: weak fairness lets Q avoid the handshake
    # (R0 -> R1 by itself, forever); strong fairness does not.
    assert verdict(FLICKER, "always eventually Q@R1", "weak") is True
    handshake = "always eventually (Q@R0 and (next Q@R1) and (next next Q@R0))"
    assert verdict(FLICKER, handshake, "weak") is True
    # The handshake is visible as Q's activity Took.
    src = FLICKER.replace("activity q : {R0, R1} = R0", "activity q : {R0, R1, Took} = R0").replace(
        "R0 -> R1 : c?go", "R0 -> Took : c?go\n        Took -> R0")
    assert verdict(src, "always eventually Q@Took", "none") is False
    assert verdict(src, "always eventually Q@Took", "weak") is False
    assert verdict(src, "always eventually Q@Took", "strong") is True


def test_fair_declaration_in_the_file_and_its_override():
    src = IDLER + "fair weak B\nproperty p : always eventually B@V\n"
    spec = esm.loads(src)
    assert spec.system().fairness == {"B": "weak"}
    assert spec.check().verdict("p").holds is True
    assert spec.check(fairness="none").verdict("p").holds is False
    both = esm.loads(IDLER + "fair weak\nfair strong A\nproperty p : always eventually B@V\n")
    assert both.system().fairness == {"A": "strong", "B": "weak"}


def test_fair_declaration_errors_have_positions():
    with pytest.raises(SpecError) as exc:
        esm.loads(IDLER + "fair sometimes\n")
    assert "unknown fairness `sometimes`" in str(exc.value)
    with pytest.raises(SpecError) as exc:
        esm.loads(IDLER + "fair weak C\n")
    assert "unknown machine `C`" in str(exc.value)


def test_temporal_operator_in_a_guard_is_an_error():
    with pytest.raises(SpecError) as exc:
        esm.loads(IDLER.replace("S -> S", "S -> S : [eventually x = T]"))
    assert "temporal operator" in str(exc.value)


def test_deadlock_stutters():
    # H halts in Done: the run stutters there, so `eventually always Done` holds and
    # `always eventually Run` fails with a lasso whose cycle is the deadlocked state.
    assert verdict(HALTS, "eventually always h = Done") is True
    assert verdict(HALTS, "always eventually h = Run") is False
    spec = esm.loads(HALTS + "property p : always eventually h = Run\n")
    trace = spec.check().verdict("p").violation.trace
    assert trace.loop_start == len(trace.steps) == 1
    assert trace.violation["stutter"] is True
    assert verdict(HALTS, "eventually (h = Done and next h = Done)") is True


def test_incomplete_search_gives_no_verdict():
    spec = esm.loads(IDLER + "property p : always eventually B@V\n")
    v = spec.check(max_states=2).verdict("p")
    assert v.holds is None and v.violation is None


def test_quantified_liveness_over_a_family():
    src = dedent("""
        esm Leg[i : 0..2] {
          activity x : {S, T} = S
          actions {
            S -> T
            T -> S
          }
        }
    """)
    assert verdict(src, "forall i in 0..2 : always eventually Leg[i]@T", "weak") is True
    assert verdict(src, "forall i in 0..2 : always eventually Leg[i]@T", "none") is False
    assert verdict(src, "exists i in 0..2 : eventually always Leg[i]@S", "none") is False


def test_cli_json_has_loop_start_and_fairness(tmp_path):
    f = tmp_path / "idle.esm"
    f.write_text(IDLER + "property p : always eventually B@V\nproperty i : always x = S or x = T\n")
    out = subprocess.run([sys.executable, "-m", "esm", "check", str(f), "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    p = data["properties"]["p"]
    assert p["holds"] is False and p["kind"] == "ltl" and p["loop_start"] == 0
    assert data["fairness"] == {}
    assert "loop_start" not in data["properties"]["i"]
    fair = subprocess.run([sys.executable, "-m", "esm", "check", str(f), "--json", "--fairness", "weak"],
                          capture_output=True, text=True)
    data = json.loads(fair.stdout)
    assert fair.returncode == 0 and data["properties"]["p"]["holds"] is True
    assert data["fairness"] == {"A": "weak", "B": "weak"}
    text = subprocess.run([sys.executable, "-m", "esm", "check", str(f)], capture_output=True, text=True)
    assert "cycle:" in text.stdout and "lasso" in text.stdout


# ---------------------------------------------------------------- random small systems


@st.composite
def small_systems(draw):
    machines = []
    for name, acts in (("A", ["a0", "a1", "a2"]), ("B", ["b0", "b1"])):
        n = draw(st.integers(0, 5))
        pairs = draw(st.lists(st.tuples(st.sampled_from(acts), st.sampled_from(acts)), min_size=n, max_size=n))
        body = "\n".join(f"        {s} -> {d}" for s, d in pairs)
        machines.append(f"esm {name} {{\n  activity v{name} : {{{', '.join(acts)}}} = {acts[0]}\n"
                        f"  actions {{\n{body}\n  }}\n}}\n")
    atoms = st.sampled_from(["A@a0", "A@a1", "B@b0", "B@b1", "true"])
    formula = st.recursive(atoms, lambda sub: st.one_of(
        st.builds(lambda a: f"(not {a})", sub),
        st.builds(lambda a: f"(next {a})", sub),
        st.builds(lambda a: f"(always {a})", sub),
        st.builds(lambda a: f"(eventually {a})", sub),
        st.builds(lambda a, b: f"({a} and {b})", sub, sub),
        st.builds(lambda a, b: f"({a} or {b})", sub, sub),
        st.builds(lambda a, b: f"({a} until {b})", sub, sub),
    ), max_leaves=4)
    prop = draw(formula.filter(lambda f: any(w in f for w in ("always", "eventually", "next", "until"))))
    return "".join(machines), prop


def _small_lassos(system, bound: int):
    """Every lasso of the product with at most `bound` states before closing (brute force)."""
    product = Product(system)
    start = product.initial()
    paths = [([start], [])]
    while paths:
        states, steps = paths.pop()
        succ = list(product.steps(states[-1]))
        if not succ:
            yield states, steps, len(states) - 1
            continue
        for step, nxt in succ:
            if nxt in states:
                yield states + [nxt], steps + [step], states.index(nxt)
            elif len(states) < bound:
                paths.append((states + [nxt], steps + [step]))


@settings(max_examples=150, deadline=None)
@given(small_systems(), st.sampled_from(["none", "weak", "strong", "weak-actions", "strong-actions"]))
def test_random_systems_lassos_are_sound_and_short_ones_are_found(sys_and_prop, fairness):
    """A reported lasso is a genuine fair counterexample; when the property is said to hold, no
    simple lasso (every cycle a simple one) of the product violates it fairly."""
    src, prop = sys_and_prop
    spec = esm.loads(src + f"property p : {prop}\n")
    system = spec.system()
    if system.properties[-1].kind == "invariant":
        return
    result = spec.check(fairness=fairness, deadlock=False)
    v = result.verdict("p")
    if v.violation is not None:
        assert_good_lasso(system, v.violation.trace, result.fairness)
        return
    assert v.holds is True
    product = Product(system)
    for states, steps, loop in _small_lassos(system, 6):
        if loop == len(states) - 1 and not steps[loop:]:
            word, at = states, loop  # a deadlock: stutter
        else:
            if not _fair(product, states[loop:-1], steps[loop:], result.fairness):
                continue
            word, at = states[:-1], loop
        assert holds_on_lasso(system.properties[-1].ltl, word, at,
                              lambda e, s: bool(compile_expr(e)(s))), (states, loop)


def _fair(product, cycle_states, cycle_steps, fairness) -> bool:
    for m, kind in fairness.items():
        moves = any(m in step_units(s) for s in cycle_steps)
        enabled = [any(m in step_units(st) for st, _ in product.steps(x)) for x in cycle_states]
        if not moves and (all(enabled) if kind == "weak" else any(enabled)):
            return False
    return True


SPECS = __import__("pathlib").Path(__file__).resolve().parent.parent / "specs"


@pytest.mark.parametrize("fairness, holds", [("none", False), ("weak", False), ("strong", True), (None, True)])
def test_lefty_philosopher_starves_unless_strongly_fair(fairness, holds):
    assert_spec_verdict("philosophers-live.esm", "lefty_eats", fairness, holds)


def assert_spec_verdict(spec_name: str, prop: str, fairness: str | None, holds: bool) -> None:
    """The verdict of `prop` in specs/`spec_name` under `fairness`; a lasso must be a good one."""
    spec = esm.load(SPECS / spec_name)
    result = spec.check(fairness=fairness)
    v = result.verdict(prop)
    assert v.holds is holds
    if not holds:
        assert_good_lasso(spec.system(), v.violation.trace, result.fairness)



# ---------------------------------------------------------------- fairness of actions


@pytest.mark.parametrize("fairness, holds", [("weak", False), ("weak-actions", True),
                                             ("strong-actions", True), ("none", False)])
def test_the_biped_lifts_its_left_leg_only_if_each_action_is_fair(fairness, holds):
    """Under fairness of machines the right leg keeps answering polls in the air and never lands;
    fairness of its actions makes the touchdown, enabled all along, happen."""
    assert_spec_verdict("biped-live.esm", "left_lifts", fairness, holds)


def test_fair_actions_declaration_makes_each_action_a_unit():
    spec = esm.loads(IDLER + "fair weak actions B\nfair strong A\nproperty p : always eventually A@T\n")
    fairness = spec.system().fairness
    assert fairness["A"] == "strong"
    b_units = sorted(u for u in fairness if u.startswith("B: "))
    assert b_units and all(fairness[u] == "weak" for u in b_units)
    assert len(b_units) == len(spec.system().machine("B").actions) and "B" not in fairness


def test_a_run_stopping_in_a_valid_end_state_is_not_called_a_deadlock():
    # `eventually A@Q` fails by the run that stops in Done, a valid end: no deadlock is reported,
    # so the lasso must not be called one either.
    import esm as _esm

    spec = _esm.loads("esm A {\n  activity a : {X, Done, Q} = X\n  events fin, q\n"
                      "  actions {\n    X -> Done : fin\n    X -> Q : q\n  }\n}\n"
                      "end A@Done or A@Q\nproperty p : eventually A@Q\n")
    result = spec.check()
    assert result.deadlock_free is True
    verdict = result.verdict("p")
    assert verdict.holds is False and verdict.violation.trace.violation["end"] is True
    assert "valid end state" in verdict.violation.message and "deadlock" not in verdict.violation.message
    text = result.report()
    assert "a valid end state: stuttering" in text and "a deadlock: stuttering" not in text


def test_a_small_timed_product_with_a_linear_time_property_runs_on_the_reference_engine():
    # Under auto, a product this small is done before numba's compiled search would load (the
    # first run of a 4-state timed spec took 11.6 s compiling; untimed ones already took the
    # reference).
    import esm as _esm

    spec = _esm.loads("timeunit 1 s\nesm A {\n  activity a : {X, Done} = X\n  events fin\n"
                      "  actions {\n    X -> Done : fin within [1, 2]\n  }\n}\n"
                      "end A@Done\nproperty p : eventually A@Done\n")
    result = spec.check()
    assert result.exploration.engine == "reference" and result.verdict("p").holds is True
