"""Time (section 16): `timeunit`, `within [l, u]`, `tick`, bounded response, zeno cycles.

The oracle is a brute-force timed explorer written here from the language's words alone: it
runs the *untimed* product (part one and two, already pinned) and keeps a timer per timed action
beside it — every valuation the timers reach, in plain Python, with no moves of its own. Both
engines must give exactly its states and transitions on random small timed specs (hypothesis),
and the bounded-response verdicts must agree with a fixpoint over its graph.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
from collections import deque
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import esm
from esm.base.errors import SpecError
from esm.check.product import Product
from esm.check.reference import explore
from esm.check.trace import is_step, load_trace
from esm.check.vectorised import explore_vectorised
from esm.check.zeno import find_zeno, find_zeno_arrays
from esm.lang.evaluate import EvalError, compile_expr

SPECS = Path(__file__).resolve().parent.parent / "specs"
EXAMPLES = 600 if os.environ.get("ESM_HEAVY") else 60  # `make test-all` runs ten times more


# ---------------------------------------------------------------- the brute-force oracle


class BruteForce:
    """Ostroff's semantics over the untimed product: a state is (untimed state, timers), the
    timers of every timed action, counting ticks while it is enabled, capped where it no longer
    matters ([l, inf]: at l; [l, u]: time cannot pass it)."""

    def __init__(self, system):
        self.system = system
        self.timed = [a for m in system.machines for a in m.actions if a.timed]
        width = len(system.variables) - len(system.timers)
        untimed = dataclasses.replace(system, timers=[], timed=False)
        self.width = width
        self.product = Product(untimed)

    def cap(self, a) -> int:
        return a.upper if a.upper is not None else a.lower

    def steps(self, node):
        """(label, next node) for every step: the untimed steps allowed by the lower bounds, then
        the tick when some step is enabled and no enabled action is at its upper bound."""
        base, timers = node
        steps = self.product.steps(base)
        enabled = {id(a) for step, _ in steps for a in step.actions}
        out = []
        for step, nxt in steps:
            if any(timers[k] < a.lower for k, a in enumerate(self.timed) if any(a is b for b in step.actions)):
                continue
            taken = {id(a) for a in step.actions}
            after = {id(a) for s2, _ in self.product.steps(nxt) for a in s2.actions}
            new = tuple(0 if id(a) in taken or id(a) not in after else timers[k]
                        for k, a in enumerate(self.timed))
            out.append((step, (nxt, new)))
        urgent = any(id(a) in enabled and a.upper is not None and timers[k] >= a.upper
                     for k, a in enumerate(self.timed))
        if steps and not urgent:
            new = tuple(min(timers[k] + 1, self.cap(a)) if id(a) in enabled else 0
                        for k, a in enumerate(self.timed))
            out.append(("tick", (base, new)))
        return out

    def explore(self):
        start = (self.product.initial(), tuple(0 for _ in self.timed))
        seen = {start: 0}
        edges = []
        queue = deque([start])
        while queue:
            node = queue.popleft()
            for label, nxt in self.steps(node):
                edges.append((node, label, nxt))
                if nxt not in seen:
                    seen[nxt] = len(seen)
                    queue.append(nxt)
        return seen, edges

    def as_engine_state(self, node) -> tuple:
        """The engine's state: the untimed slots, then the timers that have a slot."""
        base, timers = node
        return base + tuple(t for t, a in zip(timers, self.timed) if a.timer is not None)


def bounded_violated(oracle: BruteForce, prop) -> bool:
    """Whether bounded property `prop` fails on the oracle's graph. F[k]: the ¬Q states from which
    a path through ¬Q states fails with k ticks left — it meets a deadlock, or a tick with none
    left, or a tick into F[k - 1]. The property fails when a state where the obligation starts
    (P and not Q; for `eventually within`, the initial state if not Q) is in F[N]."""
    nodes, edges = oracle.explore()
    b = prop.bounded

    def holds(expr, node) -> bool:
        try:
            return bool(compile_expr(expr)(oracle.as_engine_state(node)))
        except EvalError:
            return False

    not_q = {n for n in nodes if not holds(b.response, n)}
    succ: dict = {n: [] for n in nodes}
    pred: dict = {n: [] for n in nodes}
    for s, label, t in edges:
        succ[s].append((label == "tick", t))
        if label != "tick":
            pred[t].append(s)
    previous: set = set()
    for k in range(b.ticks + 1):
        base = {u for u in not_q if not succ[u] or any(tick and (k == 0 or t in previous)
                                                        for tick, t in succ[u])}
        todo, fails = list(base), set(base)
        while todo:  # back along untimed steps through ¬Q states
            for s in pred[todo.pop()]:
                if s in not_q and s not in fails:
                    fails.add(s)
                    todo.append(s)
        previous = fails
    init = next(iter(nodes))
    starts = [init] if b.trigger is None else [n for n in nodes if holds(b.trigger, n)]
    return any(n in previous for n in starts)


# ---------------------------------------------------------------- random small timed specs


@st.composite
def timed_specs(draw) -> str:
    """Two machines of two or three activities, coupled by a shared variable and maybe a sync
    event, a rendezvous or a fifo channel (M0 sends, M1 receives); random guards, updates and
    bounds (some [0, 0], some `inf`)."""
    lines = ["timeunit 10 ms", "shared v : 0..2 = 0"]
    sync = draw(st.booleans())
    if sync:
        lines.append("sync go")
    channel = draw(st.sampled_from([None, "rendezvous", "fifo"]))
    if channel == "fifo":
        lines.append("channel k : fifo 2")
    for m in range(2):
        n = draw(st.integers(2, 3))
        acts = [f"A{m}{k}" for k in range(n)]
        body = []
        for _ in range(draw(st.integers(2, 4))):
            src, dst = draw(st.sampled_from(acts)), draw(st.sampled_from(acts))
            guard = draw(st.sampled_from(["", "[v = 0] ", "[v != 1] ", "[v < 2] "]))
            update = draw(st.sampled_from(["", "{ v := 1 } ", "{ v := (v + 1) % 3 } ", "{ v := 0 } "]))
            lo = draw(st.integers(0, 3))
            hi = draw(st.sampled_from([None, lo, lo + 1, lo + 2]))
            bound = draw(st.sampled_from(["", f"within [{lo}, {'inf' if hi is None else hi}]"]))
            body.append(f"    {src} -> {dst} : {guard}{update}{bound}")
        if sync:
            src, dst = draw(st.sampled_from(acts)), draw(st.sampled_from(acts))
            lo = draw(st.integers(0, 2))
            body.append(f"    {src} -> {dst} : go within [{lo}, {lo + draw(st.integers(0, 2))}]")
        declared = "  events go\n" if sync else ""
        if channel is not None:
            name = "c" if channel == "rendezvous" else "k"
            declared += f"  channels {name}\n" if channel == "rendezvous" else ""
            declared += "  data d : 0..2 = 0\n" if m == 1 else ""
            src, dst = draw(st.sampled_from(acts)), draw(st.sampled_from(acts))
            lo = draw(st.integers(0, 2))
            op = f"{name}!v" if m == 0 else f"{name}?d"
            body.append(f"    {src} -> {dst} : {op} within [{lo}, {lo + draw(st.integers(0, 2))}]")
        lines.append(f"esm M{m} {{\n  activity a : {{{', '.join(acts)}}} = {acts[0]}\n{declared}"
                     f"  actions {{\n" + "\n".join(body) + "\n  }\n}")
    q = draw(st.sampled_from(["M0@A00", "v = 1", "M1@A10 and v = 0"]))
    p = draw(st.sampled_from(["M0@A01", "v = 2", "true"]))
    n = draw(st.one_of(st.integers(0, 4), st.integers(30, 80)))  # past the product's size too
    lines.append(f"property bounded : always ({p} -> eventually within {n} {q})")
    lines.append(f"property from_start : eventually within {n} {q}")
    return "\n".join(lines) + "\n"


def _load(text: str):
    spec = esm.loads(text, "random.esm")
    return spec, spec.system()


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(timed_specs())
def test_both_engines_give_the_brute_force_product(text):
    try:
        spec, system = _load(text)
    except SpecError:
        return  # a random spec may break a static rule (a sync of one machine is a warning only)
    oracle = BruteForce(system)
    nodes, edges = oracle.explore()
    want = {oracle.as_engine_state(n) for n in nodes}
    r = explore(system, stop_early=False, keep_graph=True, deadlock=False)
    assert r.complete
    assert set(r.graph.states) == want
    assert r.transitions == len(edges)
    v = explore_vectorised(system, stop_early=False, deadlock=False, keep_graph=True)
    assert (v.states, v.transitions) == (r.states, r.transitions)
    for lasso in (find_zeno(system, r.graph), find_zeno_arrays(system, v.graph)):
        assert (lasso is not None) == _has_untimed_cycle(nodes, edges)
        if lasso is not None:
            _assert_replays(system, lasso)
            cycle = lasso.steps[lasso.loop_start:]
            assert cycle and all(step.kind != "tick" for step, _ in cycle)
            assert lasso.states[-1] == lasso.states[lasso.loop_start]


def _has_untimed_cycle(nodes, edges) -> bool:
    """Kahn's algorithm on the steps other than `tick`: a cycle is what it cannot peel off."""
    indegree = {n: 0 for n in nodes}
    out: dict = {n: [] for n in nodes}
    for s, label, t in edges:
        if label != "tick":
            out[s].append(t)
            indegree[t] += 1
    ready = [n for n, d in indegree.items() if d == 0]
    peeled = 0
    while ready:
        n = ready.pop()
        peeled += 1
        for t in out[n]:
            indegree[t] -= 1
            if indegree[t] == 0:
                ready.append(t)
    return peeled < len(nodes)


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(timed_specs())
def test_bounded_response_agrees_with_a_fixpoint_over_the_brute_force_graph(text):
    try:
        spec, system = _load(text)
    except SpecError:
        return
    oracle = BruteForce(system)
    result = spec.check(engine="reference")
    for p in system.properties:
        verdict = result.verdict(p.name)
        assert verdict.holds is (not bounded_violated(oracle, p)), p.text
        if verdict.holds is False:
            trace = verdict.violation.trace
            _assert_replays(system, trace)
            assert trace.times is not None and len(trace.times) == len(trace)
            assert all(a[0].kind != "tick" or b[0].kind != "tick"  # runs of ticks are folded
                       for a, b in zip(trace.steps, trace.steps[1:]))
            if trace.loop_start is not None:  # Q never comes on a cycle that lets time pass
                assert trace.states[-1] == trace.states[trace.loop_start]
                assert any(step.kind == "tick" for step, _ in trace.steps[trace.loop_start:])
                assert verdict.violation.shortest is False


def _assert_replays(system, trace):
    """Each step is one of the product from the state before; a folded run of ticks (`repeat`)
    ends where that many ticks lead."""
    product = Product(system)
    state = trace.initial
    for step, nxt in trace.steps:
        assert is_step(product, state, step, nxt)
        state = nxt


# ---------------------------------------------------------------- the semantics, by hand

ONE = """
timeunit 10 ms
esm Lamp {
  activity a : {Off, On} = Off
  events press, fade
  actions {
    Off -> On : press  within [2, 4]     # 20 to 40 ms after it can happen
    On -> Off : fade   within [1, inf]   # at least 10 ms later, or never
  }
}
property back_off : always (Lamp@On -> eventually within 3 Lamp@Off)
"""  # the worked example of docs/time.md


def test_a_timed_action_waits_its_lower_bound_and_meets_its_upper_bound():
    """press may happen after 2 ticks and must before a 5th; fade after 1 (its timer capped)."""
    system = esm.loads(ONE).system()
    r = explore(system, stop_early=False, keep_graph=True)
    edges = {(r.graph.states[i], step.kind, r.graph.states[j]) for i, step, j in r.graph.edges}
    assert edges == {
        ((0, 0, 0), "tick", (0, 1, 0)), ((0, 1, 0), "tick", (0, 2, 0)),
        ((0, 2, 0), "local", (1, 0, 0)), ((0, 2, 0), "tick", (0, 3, 0)),
        ((0, 3, 0), "local", (1, 0, 0)), ((0, 3, 0), "tick", (0, 4, 0)),
        ((0, 4, 0), "local", (1, 0, 0)),                      # at 4: no tick, the action must go
        ((1, 0, 0), "tick", (1, 0, 1)), ((1, 0, 1), "tick", (1, 0, 1)),  # capped at 1
        ((1, 0, 1), "local", (0, 0, 0))}
    trace = esm.loads(ONE).check().verdict("back_off").violation.trace
    # 2 ticks, press, 4 ticks: each run of ticks is one step
    assert [(step.kind, step.repeat) for step, _ in trace.steps] == [("tick", 2), ("local", 1), ("tick", 4)]
    assert trace.times == pytest.approx([0.02, 0.02, 0.06])


def test_an_untimed_spec_has_no_tick_and_no_timer():
    system = esm.load(SPECS / "biped.esm").system()
    assert not system.timed and system.timers == []
    assert all(m.kind != "tick" for m in Product(system).moves)


HANDSHAKE = """
timeunit 1 s
esm A { activity a : {X, Y} = X
  channels c
  actions { X -> Y : c!1 within SEND } }
esm B { activity b : {X, Y} = X
  data d : 0..1 = 0
  channels c
  actions { X -> Y : c?d within RECEIVE } }
"""


def handshake(send: str, receive: str):
    return esm.loads(HANDSHAKE.replace("SEND", send).replace("RECEIVE", receive))


def test_a_handshake_waits_for_the_later_lower_bound_and_the_earlier_upper_bound():
    system = handshake("[1, 5]", "[3, 4]").system()
    r = explore(system, stop_early=False, keep_graph=True)
    # the handshake happens after 3 or 4 ticks, never later: time stops at 4
    ticks_before = set()
    for i, step, j in r.graph.edges:
        if step.kind == "handshake":
            ticks_before.add(r.graph.states[i][-1])  # B's timer (= A's: enabled together)
    assert ticks_before == {3, 4}


# ---------------------------------------------------------------- the pinned classics


def _with_const(name: str, const: str, value: int):
    text = (SPECS / name).read_text()
    line = next(x for x in text.splitlines() if x.startswith(f"const {const} = "))
    return esm.loads(text.replace(line, f"const {const} = {value}"), name)


@pytest.mark.parametrize("delta, wait", [(1, 1), (1, 2), (2, 2), (2, 3), (3, 3), (3, 4), (2, 5)])
def test_fischer_is_safe_exactly_when_the_wait_is_longer_than_the_write(delta, wait):
    text = (SPECS / "fischer.esm").read_text().replace("const DELTA = 2", f"const DELTA = {delta}")
    spec = esm.loads(text.replace("const WAIT = 3", f"const WAIT = {wait}"), "fischer.esm")
    result = spec.check()
    assert result.verdict("mutex").holds is (wait > delta)
    if wait <= delta:
        trace = result.verdict("mutex").violation.trace
        assert trace.times[-1] == pytest.approx((delta + wait) * 0.001)  # the late writer waits, enters


@pytest.mark.parametrize("lowering, holds", [(1, True), (3, True), (4, False), (7, False)])
def test_railroad_gate_is_down_in_time_only_when_it_is_faster_than_the_train(lowering, holds):
    """The train is in 5 ticks after `approach` at the earliest; the gate is down 1 + LOWERING ticks
    after it at the latest. A tie (LOWERING = 4) fails: at that tick either may come first."""
    spec = _with_const("railroad.esm", "LOWERING", lowering)
    assert spec.check().verdict("gate_down_before_the_train").holds is holds


def test_the_loose_biped_lifts_a_leg_after_five_hundredths_of_a_second():
    result = esm.load(SPECS / "biped-timed-loose.esm").check()
    trace = result.verdict("double_support_long_enough").violation.trace
    assert trace.times[-1] == pytest.approx(0.05)
    assert result.verdict("right_lands_in_time").violation.message == (
        "property `right_lands_in_time` is violated: no response within 45 ticks (0.45 s)")
    late = result.verdict("right_lands_in_time").violation.trace
    assert late.times[-1] == pytest.approx(0.51) and late.steps[-1][0].kind == "tick"
    assert late.to_dict()["steps"][-1]["time"] == pytest.approx(0.51)


# ---------------------------------------------------------------- bad input

BAD = [
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T within [5, 2] } }\n",
     "the lower bound 5 is above the upper bound 2", "within [2, 5]"),
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T within [-1, 2] } }\n",
     "a time bound cannot be negative (-1)", "0 or more"),
    ("esm P { activity a : {S, T} = S\n actions { S -> T within [1, 2] } }\n",
     "a time bound in a file without `timeunit`", "timeunit 10 ms"),
    ("timeunit 10 minutes\nesm P { activity a : {S, T} = S\n actions { S -> T } }\n",
     "unknown time unit `minutes`", "`ms` or `s`"),
    ("timeunit 0 ms\nesm P { activity a : {S, T} = S\n actions { S -> T } }\n",
     "a tick must last longer than 0", "timeunit 10 ms"),
    ("timeunit 10 ms\ntimeunit 1 s\nesm P { activity a : {S, T} = S\n actions { S -> T } }\n",
     "`timeunit` is declared twice", "one tick length"),
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T within [1, 2] } }\n"
     "property p : eventually always eventually within 3 P@T\n",
     "`eventually within` is only checked in bounded-response properties", "always (P -> eventually within N Q)"),
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T within [1, 2] } }\n"
     "property p : always (eventually within 3 P@T -> P@S)\n",
     "`eventually within` is only checked in bounded-response properties", "with P and Q about one state"),
    ("esm P { activity a : {S, T} = S\n actions { S -> T } }\nproperty p : eventually within 3 P@T\n",
     "`eventually within` counts ticks, but the file has no `timeunit`", "timeunit 10 ms"),
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T within [1, oo] } }\n",
     "`oo` is not a constant", "write `inf`"),
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T within 1 } }\n",
     "`within` takes its bounds in brackets", "within [l, u]"),
    ("timeunit 2.5 ms\nesm P { activity a : {S, T} = S\n actions { S -> T } }\n",
     "`timeunit` takes a whole number and a unit", "timeunit 10 ms"),
    ("timeunit 10\nesm P { activity a : {S, T} = S\n actions { S -> T } }\n",
     "`timeunit` takes a whole number and a unit", "timeunit 1 s"),
    # a keyword where a name stands is not a naming mistake here
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T within [inf, inf] } }\n",
     "`inf` may only stand as the upper bound of `within [l, inf]`", "within [0, inf]"),
    ("timeunit 1 min\nesm P { activity a : {S, T} = S\n actions { S -> T } }\n",
     "unknown time unit `min`", "`ms` or `s`"),
    # … but `inf` as a name is (a new user's `property inf`)
    ("esm P { activity a : {S, T} = S\n actions { S -> T } }\nproperty inf : always P@S\n",
     "`inf` is a reserved word (the unbounded end of `within [l, inf]`)", "choose another name"),
    # a wrong `timeunit` is the one root error, not also every `eventually within`
    *((f"timeunit {tick}\nesm P {{ activity a : {{S, T}} = S\n actions {{ S -> T within [1, 2] }} }}\n"
       "property p : always (P@S -> eventually within 3 P@T)\n", message, "timeunit 10 ms")
      for tick, message in (("0 ms", "a tick must last longer than 0"), ("1 us", "unknown time unit `us`"),
                            ("10 MS", "unknown time unit `MS`"))),
    ("timeunit 10 ms\nesm P { activity a : {S, T} = S\n actions { S -> T } }\n"
     "property p : always (P@S -> eventually within -1 P@T)\n",
     "`eventually within` takes a number of ticks", "whole number of ticks (0 or more) or a constant"),
]


@pytest.mark.parametrize("text, message, hint", BAD)
def test_bad_time_input_is_one_clear_error(text, message, hint):
    with pytest.raises(SpecError) as info:
        esm.loads(text, "bad.esm")
    errors = [d for d in info.value.diagnostics if d.severity == "error"]
    assert len(errors) == 1, [d.message for d in errors]
    assert errors[0].message == message
    assert hint in errors[0].hint
    assert errors[0].pos.line >= 1


def test_bad_time_input_exits_2_with_file_line_and_caret(tmp_path):
    path = tmp_path / "bad.esm"
    path.write_text(BAD[0][0])
    run = subprocess.run([sys.executable, "-m", "esm", "check", str(path)], capture_output=True, text=True)
    assert run.returncode == 2
    assert f"{path}:3:" in run.stderr and "^" in run.stderr and "Traceback" not in run.stderr


def biped_at(ms: int) -> str:
    """specs/biped-timed.esm with a tick of `ms` milliseconds (its bounds scaled to match)."""
    text = (SPECS / "biped-timed.esm").read_text().replace("timeunit 10 ms", f"timeunit {ms} ms")
    return re.sub(r"^const (\w+) = (\d+)", lambda m: f"const {m[1]} = {int(m[2]) * 10 // ms}", text, flags=re.M)


def test_a_timeunit_too_fine_stops_at_the_limit_with_a_hint_to_coarsen(tmp_path):
    path = tmp_path / "fine.esm"
    path.write_text(biped_at(1))
    run = subprocess.run([sys.executable, "-m", "esm", "check", "--max-states", "500", str(path)],
                         capture_output=True, text=True)
    assert run.returncode == 3, run.stdout + run.stderr
    assert "coarser `timeunit`" in run.stdout + run.stderr


def test_the_json_trace_has_ticks_as_steps_and_the_elapsed_time(tmp_path):
    run = subprocess.run([sys.executable, "-m", "esm", "check", "--json", str(SPECS / "biped-timed-loose.esm")],
                         capture_output=True, text=True)
    assert run.returncode == 1
    report = json.loads(run.stdout)
    text = json.dumps(report)
    assert '"kind": "tick"' in text and '"time": 0.05' in text


# ---------------------------------------------------------------- gaits with their durations


def _biped_run(name: str):
    from esm.motion.gaitfile import load_gait
    from esm.motion.timed import bounds_report, timed_run
    from esm.motion.walk import leg_clocks, timing_of

    system = esm.load(SPECS / name).system()
    gait = load_gait(str(SPECS.parent / "gaits" / "biped.toml"))
    run = timed_run(system, leg_clocks(gait), timing_of(gait), 2.0)
    return system, run, bounds_report(run, timing_of(gait), gait.tolerance)


def test_the_timed_biped_walks_by_ticks_within_its_bounds_and_girards_times():
    system, run, (lines, warnings) = _biped_run("biped-timed.esm")
    assert [(round(e.time, 6), e.kind) for e in run.events[:4]] == [
        (0.1, "lift"), (0.5, "touchdown"), (0.6, "lift"), (1.0, "touchdown")]
    assert any(step.kind == "tick" for step, _ in run.trace.steps)
    _assert_replays(system, run.trace)  # a path of the timed product: within every bound
    assert lines[0] == ("leg P_E: lift `S_E -> T_E : alpha_E` within [0.1 s, 0.15 s] (waited 0.1 s); "
                        "touchdown `T_E -> S_E : beta_E` within [0.35 s, 0.45 s] (waited 0.4 s); in the "
                        "run: transfer 0.4 s, support 0.6 s (the gait: 0.4 s, 0.6 s)")
    assert warnings == []


def test_a_touchdown_bound_looser_than_the_gaits_tolerance_is_a_warning():
    _, _, (_, warnings) = _biped_run("biped-timed-loose.esm")
    assert warnings[0] == ("leg P_E: touchdown `T_E -> S_E : beta_E` within [0.35 s, 0.5 s] is looser "
                           "than the gait's transfer time 0.4 s ± tolerance 0.05 s = [0.35 s, 0.45 s]")


def test_the_loose_biped_counterexample_plays_back_in_its_own_time():
    from esm.check.trace import trace_from_dict
    from esm.motion.gaitfile import load_gait
    from esm.motion.timed import schedule_trace
    from esm.motion.walk import leg_clocks, timing_of

    spec = esm.load(SPECS / "biped-timed-loose.esm")
    system = spec.system()
    trace = spec.check().verdict("double_support_long_enough").violation.trace
    replayed = trace_from_dict(system, json.loads(trace.to_json()))  # ticks have no machines
    gait = load_gait(str(SPECS.parent / "gaits" / "biped.toml"))
    run = schedule_trace(replayed, leg_clocks(gait), timing_of(gait))
    assert run.trace.times == pytest.approx(trace.times)
    assert [(round(e.time, 6), e.kind) for e in run.events] == [(0.05, "lift")]


def test_a_gait_tolerance_must_be_a_number_of_seconds():
    from esm.motion.gaitfile import parse_gait

    text = (SPECS.parent / "gaits" / "biped.toml").read_text().replace("tolerance = 0.05", "tolerance = -1")
    with pytest.raises(SpecError) as info:
        parse_gait(text, "biped.toml")
    assert "`tolerance` = -1 is outside [0, 3600] (seconds)" in str(info.value)


def test_zeno_cycles_are_a_warning_with_their_lasso():
    result = esm.loads(ZENO).check()
    assert result.ok  # a warning only
    z = result.zeno
    assert z is not None and z.trace.loop_start == 2
    assert [step.kind for step, _ in z.trace.steps] == ["tick", "local", "local", "local"]
    assert z.trace.states[-1] == z.trace.states[z.trace.loop_start]
    assert "zeno" in result.report()
    assert json.loads(result.report("json"))["zeno"]["loop_start"] == 2
    assert esm.load(SPECS / "biped-timed.esm").check().zeno is None
    failing = esm.loads(ZENO + "property never_u : never P@U\n").check()  # stops early at U
    assert failing.verdict("never_u").holds is False and failing.zeno is not None


ZENO = """
timeunit 1 s
esm P {
  activity a : {S, T, U} = S
  actions {
    S -> T within [1, 2]
    T -> U
    U -> T
  }
}
"""


def test_diagram_edges_carry_the_bounds():
    from esm.drawing.diagram import action_label

    system = esm.load(SPECS / "railroad.esm").system()
    labels = [action_label(a) for m in system.machines for a in m.actions]
    assert "enter [5, 8]" in labels and "approach" in labels


def test_the_promela_export_leaves_bounded_response_out_and_says_why(capsys):
    from esm.cli.main import main

    assert main(["export", "--promela", "-o", "-", str(SPECS / "railroad.esm")]) == 0
    out, err = capsys.readouterr()
    assert "/* property train_passes (" in out and "LTL cannot count ticks" in out
    assert "ltl gate_down_before_the_train" in out and "time passes" in out
    assert "property `train_passes` is not exported" in err


@pytest.mark.parametrize("engine", ["reference", "numpy"])
def test_liveness_over_the_timed_product_lets_time_pass_for_ever_unless_fairness_says_otherwise(engine):
    """`tick` is a step: without fairness the lamp may stay on while time passes for ever; weak
    fairness of the machine makes the enabled `fade` happen."""
    text = ONE.replace("property back_off", "property dims : always eventually Lamp@Off\nproperty back_off")
    spec = esm.loads(text)
    unfair = spec.check(engine=engine, fairness="none").verdict("dims")
    assert unfair.holds is False
    cycle = unfair.violation.trace.steps[unfair.violation.trace.loop_start:]
    assert [step.kind for step, _ in cycle] == ["tick"]
    assert spec.check(engine=engine, fairness="weak").verdict("dims").holds is True


def test_the_trace_table_shows_the_time_and_folds_runs_of_ticks():
    spec = _with_const("railroad.esm", "LOWERING", 4)
    text = spec.check().report()
    rows = [line.split() for line in text.splitlines() if line.startswith("  ")]
    assert ["2", "0.1", "s", "tick", "—"] in rows                # a lone tick is a step
    assert ["4", "0.2–0.5", "s", "4", "ticks", "—"] in rows      # four in a row, one step
    assert rows[-1][:4] == ["5", "0.5", "s", "Train"]
    assert "timer(" not in text  # timers are in the JSON states, not in the table


def test_a_handshake_whose_bounds_do_not_meet_is_a_time_lock_reported_as_a_deadlock():
    result = handshake("[0, 2]", "[3, 5]").check()
    assert result.deadlock is not None
    assert [(step.kind, step.repeat) for step, _ in result.deadlock.trace.steps] == [("tick", 2)]


ARRAYS = """
timeunit 1 s
shared s : 0..2 = 0
shared flag[0..2] : 0..1 = 0
esm M { activity a : {A, B} = A
  actions {
    A -> B : [flag[s] = 0] { flag[s] := 1 } within [1, 3]
    B -> A : { s := (s + 1) % 3 } within [0, 2]
    A -> A : [flag[(s + 1) % 3] = 1] { flag[(s + 1) % 3] := 0 } within [2, inf]
  } }
esm N { activity b : {X, Y} = X
  actions {
    X -> Y : [flag[s] = 1] within [1, 2]
    Y -> X : { flag[s] := 0 } within [2, 2]
  } }
"""  # an update of `flag[s]` may enable or disable an action reading `flag[(s + 1) % 3]`

BROADCAST = """
timeunit 1 s
broadcast b
esm S { activity a : {A, B} = A
  data x : 0..1 = 0
  channels b
  actions {
    A -> B : b!x within [1, 2]
    B -> A : { x := 1 - x } within [1, 3]
  } }
esm R[i : 0..1] { activity r : {X, Y} = X
  data y : 0..1 = 0
  channels b
  actions {
    X -> Y : [i = 0 or y = 0] b?y within [0, 1]
    Y -> X : within [2, 3]
  } }
"""  # a receiver's timer runs while a sender is ready; one that misses the message keeps its own


@pytest.mark.parametrize("text, states, transitions", [(ARRAYS, 300, 501), (BROADCAST, 191, 336)],
                         ids=["arrays-indexed-at-run-time", "broadcast"])
def test_timers_through_run_time_indexes_and_broadcasts(text, states, transitions):
    """The constructs the random specs leave out, against the brute force and both engines."""
    system = esm.loads(text).system()
    oracle = BruteForce(system)
    nodes, edges = oracle.explore()
    r = explore(system, stop_early=False, keep_graph=True, deadlock=False)
    assert set(r.graph.states) == {oracle.as_engine_state(n) for n in nodes}
    assert (r.states, r.transitions) == (states, transitions) == (len(nodes), len(edges))
    v = explore_vectorised(system, stop_early=False, deadlock=False)
    assert (v.states, v.transitions) == (states, transitions)


LAMP = """timeunit 10 ms
esm Lamp {
  activity a : {Off, On} = Off
  events press, fade
  actions {
    Off -> On : press  within [2, 4]
    On -> Off : fade   within [1, inf]
  }
}
system S = Lamp
property back_off : always (Lamp@On -> eventually within 1000000 Lamp@Off)
"""

# Y may stay in A 6 ticks; X@S starts an obligation at any of them, so the monitor's counter
# differs from Y's timer: more monitor states (69) than product states (56).
LATE_ANSWER = """timeunit 10 ms
esm X {
  activity a : {S, T} = S
  actions { S -> T within [1, 1]
            T -> S within [1, 1] }
}
esm Y {
  activity a : {A, B} = A
  actions { A -> B within [0, 6]
            B -> A within [0, 6] }
}
system W = X || Y
property answer : always (X@S -> eventually within 10000 Y@B)
"""


def test_a_huge_bound_is_decided_by_a_cycle_of_ticks_not_by_counting_to_it():
    """The lamp may stay on for ever: past the states met the monitor stops counting (a cycle of
    ticks without Q repeats), and the counterexample's last step is the ticks to N + 1, folded."""
    from esm.check.bounded import check_bounded

    spec = esm.loads(LAMP.replace("1000000", "1000000000000"), "lamp.esm")
    system = spec.system()
    # a handful of monitor states, whatever N (counting to N needed N of them)
    outcome = check_bounded(system, system.properties[0], max_states=100)
    assert outcome.holds is False and outcome.states <= 7 * 9 and not outcome.shortest
    trace = outcome.trace
    _assert_replays(system, trace)
    assert [(step.kind, step.repeat) for step, _ in trace.steps] == [
        ("tick", 2), ("local", 1), ("tick", 10**12 + 1)]  # on, never off again for N + 1 ticks
    assert all(s[0] == 1 for s in trace.states[2:]) and trace.ticks == 10**12 + 3
    reduced = spec.check(por=True, max_states=1000)  # the product's size unknown: the states met
    assert reduced.verdict("back_off").holds is False and reduced.verdict("back_off").violation.trace.ticks == 10**12 + 3
    result = spec.check()
    assert result.verdict("back_off").holds is False and result.states == 7
    text = result.report()
    assert "— trace, 3 steps (1,000,000,000,004 with each tick counted):" in text  # not "shortest"
    assert re.search(r"\n  3 +0\.03–1e\+10 s +1,000,000,000,001 ticks +—", text)


# Q never comes on X's cycle, which needs an action between two ticks: no run of ticks reaches
# N + 1, so the counterexample is that cycle as a lasso (repeated, it waits past any bound).
NEVER = """timeunit 10 ms
esm X {
  activity a : {S, T, Off} = S
  actions { S -> T within [1, 1]
            T -> S within [1, 1] }
}
property answer : always (X@S -> eventually within 1000000000000 X@Off)
"""


def test_a_huge_bound_on_a_cycle_with_actions_fails_by_a_lasso(tmp_path):
    from esm.check.bounded import check_bounded

    spec = esm.loads(NEVER, "never.esm")
    system = spec.system()
    outcome = check_bounded(system, system.properties[0], max_states=100)
    assert outcome.holds is False and not outcome.shortest
    trace = outcome.trace
    _assert_replays(system, trace)
    cycle = trace.steps[trace.loop_start:]
    assert trace.states[-1] == trace.states[trace.loop_start] and len(trace) < 20
    assert any(step.kind == "tick" for step, _ in cycle) and any(step.kind != "tick" for step, _ in cycle)
    result = spec.check()
    verdict = result.verdict("answer")
    assert verdict.holds is False and verdict.violation.trace.violation["loop_start"] == trace.loop_start
    assert "then a cycle of" in result.report()
    out = tmp_path / "never.json"
    spec_file = tmp_path / "never.esm"
    spec_file.write_text(NEVER)
    run = subprocess.run([sys.executable, "-m", "esm", "check", str(spec_file), "--json",
                          "--trace-out", str(out)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stderr
    data = json.loads(run.stdout)["properties"]["answer"]
    assert data["loop_start"] == trace.loop_start and len(data["trace"]) == len(trace)
    back = load_trace(str(out), system)
    assert back.loop_start == trace.loop_start and back.states == trace.states


def test_a_failing_bound_of_10_to_the_12_reports_at_once_folded_in_json_and_trace_files(tmp_path):
    """It ran for minutes past --max-memory and lost the verdict (exit 3); N = 10^6 with --json
    ran out of memory: the counterexample was built, and written, one step per tick."""
    spec_file = tmp_path / "lamp.esm"
    spec_file.write_text(LAMP.replace("1000000", "1000000000000"))
    out = tmp_path / "t.json"
    run = subprocess.run([sys.executable, "-m", "esm", "check", str(spec_file), "--json",
                          "--max-memory", "256M", "--trace-out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stderr
    data = json.loads(run.stdout)
    steps = data["properties"]["back_off"]["trace"]
    assert data["properties"]["back_off"]["holds"] is False and data["properties"]["back_off"]["loop_start"] is None
    assert [(s["kind"], s.get("ticks")) for s in steps] == [("tick", 2), ("local", None), ("tick", 10**12 + 1)]
    assert steps[-1]["label"] == "1,000,000,000,001 ticks" and steps[-1]["index"] == 3
    assert steps[-1]["time"] == pytest.approx((10**12 + 3) * 0.01)
    assert json.loads(out.read_text())["steps"] == steps
    system = esm.load(str(spec_file)).system()
    back = load_trace(str(out), system)  # replayed: the run goes round the lamp's tick at once
    assert [(step.kind, step.repeat) for step, _ in back.steps] == [("tick", 2), ("local", 1), ("tick", 10**12 + 1)]
    assert back.times == pytest.approx([0.02, 0.02, (10**12 + 3) * 0.01])


def test_a_trace_of_folded_ticks_is_drawn_and_simulated_tick_by_tick(tmp_path):
    """The product diagram marks each tick's edge of a folded run; the simulator counts its ticks."""
    from esm.drawing.diagram import product_graph
    from esm.simulate.offline import offline_model
    from esm.simulate.session import Session

    spec = esm.loads(LAMP.replace("1000000", "1000000000000"), "lamp.esm")
    system = spec.system()
    trace = spec.check().verdict("back_off").violation.trace
    source = product_graph(system, trace).source
    assert source.count("penwidth") >= 4  # the two ticks, press, the capped tick
    session = Session(system)
    session.load(trace)
    session.cursor = len(trace)
    assert session.elapsed()["ticks"] == 10**12 + 3
    model = offline_model(system, trace)
    ticks = [model["steps"][step]["trace"].get("ticks") for step, _ in model["history"]]
    assert ticks == [2, None, 10**12 + 1]


def test_the_monitor_search_names_itself_when_a_limit_stops_it():
    spec = esm.loads(LATE_ANSWER, "late.esm")
    assert spec.check().verdict("answer").holds is True
    result = spec.check(max_states=60)
    assert result.verdict("answer").holds is None and result.states == 56
    assert ("limit reached: stopped in the monitor search of bounded response `answer` after 60 of "
            "its states (raise --max-states)") in result.report()
    result = spec.check(max_memory=20 * 1024, engine="numpy")
    assert result.verdict("answer").holds is None and result.exploration.complete
    assert "memory limit 20 KiB reached in the monitor search of bounded response `answer`" in result.report()


def test_the_zeno_check_reuses_the_searched_graph(monkeypatch):
    """No second exploration after the search (the numpy engine's arrays, or the kept graph)."""
    import esm.check.verdicts as verdicts

    calls = []
    real = verdicts.explore
    monkeypatch.setattr(verdicts, "explore", lambda *a, **o: calls.append(o) or real(*a, **o))
    spec = esm.loads(LATE_ANSWER, "late.esm")
    for engine, explorations in (("numpy", 0), ("reference", 1)):
        calls.clear()
        result = spec.check(engine=engine, properties=[])
        assert len(calls) == explorations  # the reference engine's own search only
        assert result.zeno is not None and result.ok
        _assert_replays(spec.system(), result.zeno.trace)


def test_a_graph_too_large_for_the_zeno_check_stops_at_the_memory_limit():
    """The zeno check needs the whole graph: under a memory bound it cannot hold, the check
    stops with the limit (exit 3) and no warning, never past the bound."""
    from esm.check.vectorised import GRAPH_EDGE_BYTES, Packing, state_bytes

    spec = esm.loads(LATE_ANSWER, "late.esm")
    whole = spec.check(engine="numpy", properties=[])
    graph = (whole.states * state_bytes(Packing(spec.system().variables))
             + whole.transitions * GRAPH_EDGE_BYTES)
    for engine in ("numpy", "reference"):
        result = spec.check(engine=engine, properties=[], max_memory=graph - 1)
        assert result.zeno is None and result.exploration.limit_reached and not result.ok
        assert "limit reached: memory limit " in result.report()
