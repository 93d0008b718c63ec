"""Hypothesis: random text never crashes the parser (a SpecFile or a SpecError, nothing else);
random valid specs never crash the checker, and what the explorer reports is consistent with
the product (counts, traces that replay, shortest traces)."""
from __future__ import annotations

from collections import deque
from pathlib import Path

from frontend_helpers import BIPED
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import esm
from esm.base.errors import SpecError
from esm.check.product import Product, RuntimeFault
from esm.check.reference import explore
from esm.lang import syntax as S
from esm.lang.evaluate import EvalError, compile_expr
from esm.lang.parse import parse

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def parses_or_spec_error(text: str):
    try:
        spec = parse(text, "fuzz.esm")
    except SpecError as exc:
        assert exc.diagnostics and all(d.severity in ("error", "warning") for d in exc.diagnostics)
        exc.render()  # rendering never fails either
        return None
    assert isinstance(spec, S.SpecFile)
    return spec


def loads_or_spec_error(text: str):
    try:
        return esm.loads(text, "fuzz.esm")
    except SpecError as exc:
        assert [d for d in exc.diagnostics if d.severity == "error"]
        exc.render()
        return None


# ---------------------------------------------------------------- random text


@FUZZ
@given(st.text(max_size=300))
def test_random_text_never_crashes_the_parser(text):
    parses_or_spec_error(text)


TOKENS = ["esm", "activity", "data", "channels", "events", "actions", "system", "property", "always",
          "never", "not", "and", "or", "type", "const", "for", "in", "forall", "exists", "count", "bool",
          "TRUE", "false", "eventually", "next", "until", "[]", "<>", "{", "}", "(", ")", "[", "]", ",",
          ":", ";", "=", "==", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", "%", "->", "..", ".", "@",
          "!", "?", "||", "&&", "∅", "\n", " ", "#c\n", "//c\n", "A", "B", "S", "T", "x", "y", "c", "e",
          "0", "1", "3", "99999999999999999999", "Leg", "i", "j",
          # part two of the language
          "shared", "sync", "broadcast", "channel", "fifo", "lossy", "of", ":=", "len", "empty", "full",
          "if", "then", "else", "min", "max", "abs", "reachable"]


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=80))
def test_random_token_soup_never_crashes(tokens):
    text = " ".join(tokens)
    if parses_or_spec_error(text) is not None:
        loads_or_spec_error(text)


PART_TWO_SPECS = [(Path(__file__).resolve().parent.parent / "specs" / f).read_text()
                  for f in ("abp.esm", "peterson.esm", "hexapod-tripod-sync.esm")]


@FUZZ
@given(st.data())
def test_mutated_biped_never_crashes(data):
    """Delete, duplicate or insert a few spans of a real spec (the biped, or one of part two's):
    parse and resolve give a result or a SpecError; a spec that loads also checks."""
    _mutated_never_crashes(data, data.draw(st.sampled_from([BIPED, *PART_TWO_SPECS])))


RING = (Path(__file__).resolve().parent.parent / "specs" / "leader-ring.esm").read_text()


@FUZZ
@given(st.data())
def test_mutated_ring_never_crashes(data):
    """The same with part two's constructs: `if`, `max`, folded guards, `reachable`."""
    _mutated_never_crashes(data, RING)


def _mutated_never_crashes(data, text: str) -> None:
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 40)))
        kind = data.draw(st.sampled_from(["delete", "duplicate", "insert"]))
        if kind == "delete":
            text = text[:i] + text[j:]
        elif kind == "duplicate":
            text = text[:j] + text[i:j] + text[j:]
        else:
            text = text[:i] + data.draw(st.sampled_from(TOKENS)) + text[i:]
    spec = loads_or_spec_error(text)
    if spec is not None:
        result = spec.check(max_states=500)
        assert result.states >= 1


# ---------------------------------------------------------------- random valid specs


@st.composite
def valid_specs(draw):
    """A few machines with random activities, data, guards, assignments and channels. Each channel
    goes from one machine to another and carries either an event or integers (the receiver has a
    variable for them), so the spec obeys every static rule; values may still leave their types
    at run time, which the checker reports."""
    n = draw(st.integers(1, 3))
    machines = []
    for m in range(n):
        acts = [f"A{m}_{k}" for k in range(draw(st.integers(1, 4)))]
        data = []
        for d in range(draw(st.integers(0, 3))):
            kind = draw(st.sampled_from(["range", "bool", "enum"]))
            if kind == "range":
                lo = draw(st.integers(-2, 1))
                hi = lo + draw(st.integers(0, 3))
                data.append((f"v{m}_{d}", "range", (lo, hi), draw(st.integers(lo, hi))))
            elif kind == "bool":
                data.append((f"v{m}_{d}", "bool", None, draw(st.booleans())))
            else:
                vals = [f"E{m}_{d}_{k}" for k in range(draw(st.integers(1, 3)))]
                data.append((f"v{m}_{d}", "enum", vals, draw(st.sampled_from(vals))))
        if draw(st.integers(0, 3)) == 0:  # sometimes an array, indexed at run time (section 13)
            size, lo = draw(st.integers(1, 3)), draw(st.integers(-1, 0))
            hi = lo + draw(st.integers(1, 2))
            data.append((f"arr{m}", "array", (size, lo, hi), draw(st.integers(lo, hi))))
        machines.append({"acts": acts, "init": draw(st.sampled_from(acts)), "data": data,
                         "channels": [], "events": [f"ev{m}"], "actions": []})

    def int_expr(m, depth=0):
        ints = [v for v, kind, *_ in machines[m]["data"] if kind == "range"]
        arrays = [(v, extra) for v, kind, extra, _ in machines[m]["data"] if kind == "array"]
        choice = draw(st.integers(0, 3 if depth < 2 else 1))
        if choice == 0 or (choice == 1 and not ints):
            return str(draw(st.integers(-3, 4)))
        if choice == 1:
            if arrays and depth < 2 and draw(st.integers(0, 2)) == 0:
                return element(m, depth)
            return draw(st.sampled_from(ints))
        # mostly the arithmetic of part one; sometimes `min`, `max`, `abs` and `if` (section 13)
        op = draw(st.sampled_from(["+", "-", "*", "%", "/"] * 2 + ["min", "max", "abs", "if"]))
        if op in ("min", "max"):
            return f"{op}({int_expr(m, depth + 1)}, {int_expr(m, depth + 1)})"
        if op == "abs":
            return f"abs({int_expr(m, depth + 1)})"
        if op == "if":
            return f"(if {bool_expr(m, 2)} then {int_expr(m, depth + 1)} else {int_expr(m, depth + 1)})"
        if op in "%/":  # a constant zero divisor is a static error; a variable one a run-time error
            divisor = draw(st.sampled_from(ints + ["2", "-3"]))
            return f"({int_expr(m, depth + 1)} {op} {divisor})"
        return f"({int_expr(m, depth + 1)} {op} {int_expr(m, depth + 1)})"

    def element(m, depth):
        """`arr[i]` with an index known at run time: out of the array's range now and then."""
        (name, (size, _, _)), = [(v, extra) for v, kind, extra, _ in machines[m]["data"] if kind == "array"]
        ints = [v for v, kind, *_ in machines[m]["data"] if kind == "range"]
        anchor = draw(st.sampled_from(ints)) if ints else f"{name}[0]"  # a variable: a run-time index
        index = draw(st.sampled_from([anchor, f"{anchor} + {int_expr(m, depth + 1)}"]))
        if draw(st.booleans()):
            index = f"abs({index}) % {size}"  # within range
        return f"{name}[{index}]"

    def bool_expr(m, depth=0):
        data = machines[m]["data"]
        choice = draw(st.integers(0, 5 if depth < 2 else 2))
        if choice == 0:
            return draw(st.sampled_from(["TRUE", "FALSE"]))
        if choice == 1:
            return f"{int_expr(m)} {draw(st.sampled_from(['=', '!=', '<', '<=', '>', '>=']))} {int_expr(m)}"
        if choice == 2:
            bools = [v for v, kind, *_ in data if kind == "bool"]
            enums = [(v, vals) for v, kind, vals, _ in data if kind == "enum"]
            if bools and draw(st.booleans()):
                return draw(st.sampled_from(bools))
            if enums:
                v, vals = draw(st.sampled_from(enums))
                return f"{v} {draw(st.sampled_from(['=', '!=']))} {draw(st.sampled_from(vals))}"
            return "TRUE"
        if choice == 3:
            return f"not ({bool_expr(m, depth + 1)})"
        op = draw(st.sampled_from(["and", "or", "->"]))
        return f"({bool_expr(m, depth + 1)} {op} {bool_expr(m, depth + 1)})"

    def value_of(m, var):
        _, kind, extra, _ = var
        if kind in ("range", "array"):
            return int_expr(m)
        if kind == "bool":
            return bool_expr(m)
        return draw(st.sampled_from(extra))

    def target(m, var):
        return element(m, 0) if var[1] == "array" else var[0]

    def guard(m):
        return f"[{bool_expr(m)}] " if draw(st.booleans()) else ""

    def arrow(m, op):
        ms = machines[m]
        return f"{draw(st.sampled_from(ms['acts']))} -> {draw(st.sampled_from(ms['acts']))} : {guard(m)}{op}"

    # local actions
    for m, ms in enumerate(machines):
        for _ in range(draw(st.integers(1, 6))):
            kind = draw(st.sampled_from(["none", "event", "assign", "assign"]))
            if kind == "assign" and ms["data"]:
                targets = draw(st.lists(st.sampled_from(ms["data"]), min_size=1, max_size=2,
                                        unique_by=lambda v: v[0]))
                op = f"ev{m}[" + ", ".join(f"{target(m, v)} : {value_of(m, v)}" for v in targets) + "]"
            elif kind == "event":
                op = f"ev{m}"
            else:
                op = ""
            ms["actions"].append(arrow(m, op))
    # channels between distinct machines, one direction each
    if n > 1:
        for c in range(draw(st.integers(1, 4))):
            s, r = draw(st.permutations(range(n)))[:2]
            name = f"ch{c}"
            machines[s]["channels"].append(name)
            machines[r]["channels"].append(name)
            if draw(st.booleans()):
                label = f"msg{c}"
                machines[s]["events"].append(label)
                machines[r]["events"].append(label)
                send, recv = f"{name}!{label}", f"{name}?{label}"
            else:
                lo = draw(st.integers(0, 1))
                var = (f"in{c}", "range", (lo, lo + draw(st.integers(0, 2))), lo)
                machines[r]["data"].append(var)
                send, recv = f"{name}!{int_expr(s)}", f"{name}?{var[0]}"
            for _ in range(draw(st.integers(1, 2))):
                machines[s]["actions"].append(arrow(s, send))
            for _ in range(draw(st.integers(1, 2))):
                machines[r]["actions"].append(arrow(r, recv))

    text = []
    for m, ms in enumerate(machines):
        text.append(f"esm M{m} {{")
        text.append(f"  activity x{m} : {{{', '.join(ms['acts'])}}} = {ms['init']}")
        for v, kind, extra, init in ms["data"]:
            if kind == "range":
                text.append(f"  data {v} : {extra[0]}..{extra[1]} = {init}")
            elif kind == "bool":
                text.append(f"  data {v} : bool = {'true' if init else 'false'}")
            elif kind == "array":
                text.append(f"  data {v}[0..{extra[0] - 1}] : {extra[1]}..{extra[2]} = {init}")
            else:
                text.append(f"  data {v} : {{{', '.join(extra)}}} = {init}")
        if ms["channels"]:
            text.append(f"  channels {', '.join(dict.fromkeys(ms['channels']))}")
        text.append(f"  events {', '.join(ms['events'])}")
        text.append("  actions {")
        text.extend(f"    {a}" for a in ms["actions"])
        text.append("  }")
        text.append("}")
    # a property over the system: a random state formula on machine 0, qualified
    prop = bool_expr(0)
    for v, *_ in machines[0]["data"]:
        prop = prop.replace(v, f"M0.{v}")
    text.append(f"property p : always {prop} or M0@{machines[0]['init']}")
    if draw(st.integers(0, 3)) == 0:  # sometimes a `reachable` (section 14)
        wanted = bool_expr(0)
        for v, *_ in machines[0]["data"]:
            wanted = wanted.replace(v, f"M0.{v}")
        text.append(f"property q : reachable ({wanted})")
    return "\n".join(text) + "\n"


def bfs_count(product: Product) -> tuple[int, int]:
    """An independent count of reachable states and transitions (faults left out)."""
    start = product.initial()
    seen = {start}
    queue = deque([start])
    transitions = 0
    while queue:
        s = queue.popleft()
        for step, nxt in product.steps(s):
            transitions += 1
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return len(seen), transitions


def replay(trace, product: Product):
    state = product.initial()
    assert trace.initial == state
    for step, nxt in trace.steps:
        assert (step, nxt) in product.steps(state)
        state = nxt
    return state


@FUZZ
@given(valid_specs())
def test_random_valid_specs_check_consistently(src):
    spec = esm.loads(src, "gen.esm")  # valid by construction: no SpecError
    system = spec.system()
    result = spec.check(max_states=3000)
    ex = result.exploration
    product = Product(system)
    assert 1 <= ex.states <= 3000
    for v in result.violations:
        end = replay(v.trace, product)
        assert len(v.trace) <= ex.depth + 1
        if v.kind == "deadlock":
            assert product.steps(end) == []
        elif v.kind == "invariant":
            formula = compile_expr(system.properties[0].formula)

            def fn(state):  # a division by zero in a property counts as a violation
                try:
                    return formula(state)
                except EvalError:
                    return False
            assert not fn(end)
            # shortest: no earlier state on the trace violates it
            assert all(fn(s) for s in v.trace.states[:-1])
        else:
            assert any(isinstance(x, RuntimeFault) for x in product.successors(end))
    if ex.complete and result.deadlock_checked:
        states, _ = bfs_count(product)
        assert states == ex.states


@FUZZ
@given(valid_specs())
def test_full_exploration_matches_an_independent_count(src):
    system = esm.loads(src).system()
    ex = explore(system, max_states=3000, stop_early=False, keep_graph=True, deadlock=False,
                 properties=[])
    product = Product(system)
    if ex.limit_reached:
        return
    assert ex.complete
    states, transitions = bfs_count(product)
    assert (ex.states, ex.transitions) == (states, transitions)
    graph = ex.graph
    assert len(graph.states) == states and len(graph.edges) == transitions
    assert len(set(graph.states)) == states
    for i, step, j in graph.edges[:500]:
        assert (step, graph.states[j]) in product.steps(graph.states[i])
