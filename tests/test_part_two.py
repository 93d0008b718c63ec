"""Part two of the language (sections 9–12): shared variables, update blocks, multi-field messages,
sync events, broadcast channels, fifo and lossy channels — their semantics (against enumerations
written by hand), their static rules, and both engines agreeing on them (hypothesis)."""
from __future__ import annotations

from collections import deque
from pathlib import Path

import pytest
from frontend_helpers import at
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import esm
from esm.base.errors import SpecError
from esm.check.product import Product
from esm.check.reference import explore
from esm.check.vectorised import explore_vectorised

SPECS = Path(__file__).resolve().parent.parent / "specs"


def states_of(system) -> set[tuple]:
    r = explore(system, stop_early=False, keep_graph=True)
    return {tuple(s) for s in r.graph.states}


def errors(text: str) -> list:
    with pytest.raises(SpecError) as info:
        esm.loads(text)
    return [d for d in info.value.diagnostics if d.severity == "error"]


def one_error(text: str):
    (d,) = errors(text)
    return d


# ---------------------------------------------------------------- Peterson, by hand


def peterson_by_hand() -> set[tuple]:
    """Peterson's algorithm enumerated directly: (pc0, pc1, flag0, flag1, turn)."""
    start = ("Idle", "Idle", False, False, 0)
    seen, queue = {start}, deque([start])
    while queue:
        pc0, pc1, f0, f1, turn = queue.popleft()
        pcs, flags = [pc0, pc1], [f0, f1]
        for i in (0, 1):
            p, f, t = list(pcs), list(flags), turn
            if pcs[i] == "Idle":
                p[i], f[i] = "Want", True
            elif pcs[i] == "Want":
                p[i], t = "Wait", 1 - i
            elif pcs[i] == "Wait" and (not flags[1 - i] or turn == i):
                p[i] = "Critical"
            elif pcs[i] == "Critical":
                p[i], f[i] = "Idle", False
            else:
                continue
            nxt = (p[0], p[1], f[0], f[1], t)
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def test_peterson_is_the_textbook_algorithm():
    system = esm.load(SPECS / "peterson.esm").system()
    order = ["P[0].pc", "P[1].pc", "flag[0]", "flag[1]", "turn"]
    ours = {tuple(system.decode(s)[k] for k in order) for s in states_of(system)}
    assert ours == peterson_by_hand()
    assert len(ours) == 20


# ---------------------------------------------------------------- updates and messages


PAIR = """
esm A {{
  activity a : {{S, T}} = S
  data x : 0..9 = 1
  channels c
  actions {{ {a_actions} }}
}}
esm B {{
  activity b : {{S, T}} = S
  data y : 0..9 = 0
  data z : 0..9 = 0
  channels c
  actions {{ {b_actions} }}
}}
"""


def pair(a_actions: str, b_actions: str):
    return esm.loads(PAIR.format(a_actions=a_actions, b_actions=b_actions)).system()


def only_step(system):
    steps = Product(system).steps(system.initial_state())
    assert len(steps) == 1
    return steps[0]


def test_an_update_block_sees_the_value_just_received():
    system = pair("S -> T : c!x + 2", "S -> T : c?y { z := y + 1 }")
    step, state = only_step(system)
    assert system.decode(state)["B.y"] == 3 and system.decode(state)["B.z"] == 4
    assert step.kind == "handshake" and step.machines == ("A", "B")


def test_an_update_may_overwrite_the_variable_just_received():
    system = pair("S -> T : c!x", "S -> T : c?y { y := y + 5 }")
    _, state = only_step(system)
    assert system.decode(state)["B.y"] == 6


def test_updates_of_one_step_are_read_in_the_state_before_it():
    swap = esm.loads("esm M { activity m : {S} = S\n data p : 0..9 = 1\n data q : 0..9 = 2\n"
                     " actions { S -> S : { p := q, q := p } } }").system()
    (_, after), = Product(swap).steps(swap.initial_state())
    assert swap.decode(after) == {"M.m": "S", "M.p": 2, "M.q": 1}


def test_several_fields_and_a_constant_field_that_must_match():
    system = pair("S -> T : c!(x, 7)", "S -> T : c?(y, 7)\n S -> S : c?(z, 3)")
    step, state = only_step(system)
    assert step.values == (1, 7)
    assert system.decode(state)["B.y"] == 1 and system.decode(state)["B.z"] == 0


def test_a_variable_assigned_twice_in_one_action_is_an_error():
    d = one_error(PAIR.format(a_actions="S -> T : c!x", b_actions="S -> T : c?y { y := 1, y := 2 }"))
    assert "assigned twice" in d.message


LOOPED = """
const N = 3
shared flag[0..N-1] : bool = false
esm A {{
  activity x : {{P, Q}} = P
  data y[0..N-1] : 0..3 = 1
  data n : 0..2 = 0
  actions {{
    P -> Q : {{ {updates} }}
    Q -> P
  }}
}}
"""


def test_a_for_loop_in_an_update_block_assigns_each_member():
    system = esm.loads(LOOPED.format(updates="n := 2, for k in 0..N-1 { y[k] := k, flag[k] := k > 0 }, "
                                     "for k in 1..0 { n := 1 }")).system()
    _, state = only_step(system)
    values = system.decode(state)
    assert [values[f"A.y[{k}]"] for k in range(3)] == [0, 1, 2] and values["A.n"] == 2
    assert [values[f"flag[{k}]"] for k in range(3)] == [False, True, True]


def test_nested_for_loops_in_an_update_block_read_the_state_before_the_step():
    system = esm.loads(LOOPED.format(updates="for k in 0..N-1 { for j in k..k { y[j] := y[(j + n + 1) % N] + j } }"
                                     ", n := 1")).system()
    _, state = only_step(system)
    assert [system.decode(state)[f"A.y[{k}]"] for k in range(3)] == [1, 2, 3]


@pytest.mark.parametrize("updates, needle, message", [
    ("for k in 0..1 { n := k }", "n := k", "`n` is assigned twice in one action"),
    ("for N in 0..1 { y[N] := 0 }", "for N", "`N` already names a constant or an index here"),
    ("for k in 0..999 { for j in 0..99 { n := 0 } }", "for j", "nested `for` loops repeat these updates "
     "100,000 times; at most 10,000 can be expanded"),
])
def test_a_for_loop_in_an_update_block_keeps_the_rules_of_updates(updates, needle, message):
    text = LOOPED.format(updates=updates)
    d = one_error(text)
    assert d.message.startswith(message) and (d.pos.line, d.pos.column) == at(text, needle)


def test_the_activity_cannot_be_updated():
    d = one_error(PAIR.format(a_actions="S -> T : c!x { a := T }", b_actions="S -> T : c?y"))
    assert "`a`" in d.message and "destination" in (d.hint or "")


# ---------------------------------------------------------------- shared variables


def test_a_shared_variable_is_read_and_written_by_every_machine():
    system = esm.loads("""
        shared n : 0..3 = 0
        esm A { activity a : {S} = S
          actions { S -> S : [n < 3] { n := n + 1 } } }
        esm B { activity b : {S} = S
          actions { S -> S : [n > 0] { n := n - 1 } } }
        property small : always n <= 3
    """).system()
    assert {system.decode(s)["n"] for s in states_of(system)} == {0, 1, 2, 3}


def test_another_machines_local_variable_is_refused_with_the_way_out():
    d = one_error(PAIR.format(a_actions="S -> T : [y = 0] c!x", b_actions="S -> T : c?y"))
    assert d.message.startswith("`y` belongs to `B`")
    assert "share it" in d.hint


# ---------------------------------------------------------------- sync and broadcast


SYNC = """
sync go
esm A {{ activity a : {{S, T}} = S
  events go
  actions {{ S -> T : go {a_update} }} }}
esm B {{ activity b : {{S, T}} = S
  events go
  actions {{ S -> T : go
             S -> T : [false] go }} }}
esm C {{ activity c : {{S, T}} = S
  events go
  actions {{ S -> T : go }} }}
shared n : 0..3 = 0
"""


def test_a_sync_event_moves_every_machine_that_has_it_at_once():
    system = esm.loads(SYNC.format(a_update="{ n := 1 }")).system()
    step, state = only_step(system)
    assert step.kind == "sync" and step.machines == ("A", "B", "C")
    assert system.decode(state) == {"A.a": "T", "B.b": "T", "C.c": "T", "n": 1}


def test_a_sync_event_of_one_machine_is_local_with_a_warning():
    spec = esm.loads("sync go\nesm A { activity a : {S, T} = S\n events go\n actions { S -> T : go } }")
    assert any("used only by `A`" in w.message for w in spec.warnings)
    step, _ = only_step(spec.system())
    assert step.kind == "local"


def test_a_sync_step_that_assigns_one_variable_twice_is_an_error():
    text = SYNC.format(a_update="{ n := 1 }").replace("actions {{ S -> T : go }} }}", "")
    text = text.replace("esm C { activity c : {S, T} = S\n  events go\n  actions { S -> T : go } }",
                        "esm C { activity c : {S, T} = S\n  events go\n  actions { S -> T : go { n := 2 } } }")
    d = one_error(text)
    assert "assigned twice in one step" in d.message


STEP_TOGETHER = """
shared z[0..1] : 0..3 = 0
shared k : 0..1 = 0
{more}
esm S {{ activity s : {{A, B}} = A
  channels c
  events m, n
  actions {{ {send} }} }}
esm R {{ activity r : {{A, B}} = A
  channels c
  events m, n
  actions {{ {receive} }} }}
esm Q {{ activity q : {{A, B}} = A
  channels c
  events m, n
  actions {{ {third} }} }}
"""


@pytest.mark.parametrize("more, send, receive, third, twice", [
    ("", "A -> B : c!m { z[0] := 1 }", "A -> B : c?m { z[0] := 2 }", "A -> B", "z[0]"),
    ("", "A -> B : c!(1, 2) { z[1] := 1 }", "A -> B : c?(1, k) { z[1] := 2, k := 0 }", "A -> B",
     "z[1]"),
    ("broadcast c", "A -> B : c!m { z[0] := 1 }", "A -> B : c?m { z[0] := 2 }", "A -> B", "z[0]"),
    ("broadcast c", "A -> B : c!m", "A -> B : c?m { z[0] := 2 }", "A -> B : c?m { z[0] := 3 }",
     "z[0]"),
    ("broadcast c", "A -> B : c!(1, 2)", "A -> B : c?(1, k) { z[1] := 1 }",
     "A -> B : c?(1, z[0]) { z[1] := 2 }", "z[1]"),
])
def test_two_actions_that_step_together_may_not_assign_one_variable(more, send, receive, third, twice):
    text = STEP_TOGETHER.format(more=more, send=send, receive=receive, third=third)
    d = one_error(text)
    assert d.message.startswith(f"`{twice}` is assigned twice in one step: by `")
    assert (d.pos.line, d.pos.column) == at(text, receive if third == "A -> B" else third)


@pytest.mark.parametrize("more, send, receive, third", [
    # different labels, constant fields that differ: the two never step together
    ("", "A -> B : c!m { z[0] := 1 }", "A -> B : c?n { z[0] := 2 }", "A -> B"),
    ("", "A -> B : c!(1, 2) { z[1] := 1 }", "A -> B : c?(0, k) { z[1] := 2 }", "A -> B"),
    ("broadcast c", "A -> B : c!(1, 2)", "A -> B : c?(1, k) { z[0] := 1 }",
     "A -> B : c?(0, k) { z[0] := 2 }"),
    # two members chosen at run time: checked when the step is taken
    ("", "A -> B : c!m { z[k] := 1 }", "A -> B : c?m { z[1 - k] := 2 }", "A -> B"),
    # a receive stores a value that the other side's update then overwrites (section 18)
    ("", "A -> B : c!m { k := 1 }", "A -> B : c?m", "A -> B"),
])
def test_actions_that_never_assign_one_variable_in_one_step_are_accepted(more, send, receive, third):
    esm.loads(STEP_TOGETHER.format(more=more, send=send, receive=receive, third=third)).system()


def test_a_double_assignment_by_members_chosen_at_run_time_is_a_run_time_error():
    text = STEP_TOGETHER.format(more="", send="A -> B : c!m { z[k] := 1 }",
                                receive="A -> B : c?m { z[0] := 2 }", third="A -> B")
    ex = explore(esm.loads(text).system())
    assert ex.runtime_error.message == ("`z[0]` is assigned twice in handshake `A -> B : c!m` / "
                                        "`A -> B : c?m`")


def test_esm_check_refuses_a_handshake_that_assigns_one_variable_twice(tmp_path, capsys):
    from esm.cli import main
    path = tmp_path / "twice.esm"
    text = STEP_TOGETHER.format(more="", send="A -> B : c!m { z[0] := 1 }",
                                receive="A -> B : c?m { z[0] := 2 }", third="A -> B")
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    line, column = at(text, "A -> B : c?m")
    assert f"{path}:{line}:{column}: error: `z[0]` is assigned twice in one step" in capsys.readouterr().err


BROADCAST = """
broadcast go
esm S { activity s : {A, B} = A
  actions { A -> B : go!1 } }
esm R1 { activity r : {W, D} = W
  data v : 0..1 = 0
  actions { W -> D : go?v } }
esm R2 { activity r : {W, D, X} = X
  data v : 0..1 = 0
  actions { W -> D : go?v
            X -> W } }
"""


def test_a_broadcast_takes_every_enabled_receiver_and_never_blocks():
    system = esm.loads(BROADCAST).system()
    steps = Product(system).steps(system.initial_state())
    kinds = sorted((s.kind, s.machines) for s, _ in steps)
    # R2 is not ready: the broadcast goes to R1 alone; R2 may also move on its own.
    assert kinds == [("broadcast", ("S", "R1")), ("local", ("R2",))]
    (_, after), = [x for x in steps if x[0].kind == "broadcast"]
    assert system.decode(after)["R1.v"] == 1 and system.decode(after)["R2.r"] == "X"


# ---------------------------------------------------------------- fifo and lossy channels


FIFO = """
channel k : fifo 2{lossy}
esm P {{ activity p : {{A}} = A
  data n : 0..3 = 0
  actions {{ A -> A : [n < 3] k!n {{ n := n + 1 }} }} }}
esm Q {{ activity q : {{A}} = A
  data got : 0..3 = 0
  actions {{ A -> A : [full(k)] k?got }} }}
property short : always len(k) <= 2
"""


def test_a_fifo_keeps_order_and_capacity():
    system = esm.loads(FIFO.format(lossy="")).system()
    queues = {(system.decode(s)["P.n"], system.decode(s)["Q.got"], s[system.channels["k"].length_slot])
              for s in states_of(system)}
    # A receive waits for a full queue, so the consumer sees 0 after the producer sent 0 and 1.
    assert (2, 0, 2) in queues and (3, 0, 2) in queues and all(length <= 2 for *_, length in queues)
    assert not any(got == 1 and n < 3 and length == 0 for n, got, length in queues)


def test_a_lossy_channel_may_lose_any_message():
    system = esm.loads(FIFO.format(lossy=" lossy")).system()
    state = system.initial_state()
    product = Product(system)
    for _ in range(2):  # send 0 then 1
        state = next(nxt for step, nxt in product.steps(state) if step.kind == "send")
    drops = [(step.place, nxt) for step, nxt in product.steps(state) if step.kind == "drop"]
    assert [place for place, _ in drops] == [0, 1]
    k = system.channels["k"]
    heads = [nxt[k.place_slots[0][0]] for _, nxt in drops]
    assert heads == [1, 0]  # losing the first leaves the second at the head


def test_len_of_a_rendezvous_channel_is_refused():
    d = one_error(PAIR.format(a_actions="S -> T : [len(c) = 0] c!x", b_actions="S -> T : c?y"))
    assert "fifo" in d.message


def test_a_fifo_channel_has_one_receiver():
    text = FIFO.format(lossy="") + "esm R { activity r : {A} = A\n data g : 0..3\n actions { A -> A : k?g } }"
    assert any("two machines" in d.message for d in errors(text))


def test_every_message_on_a_fifo_has_its_fields():
    text = FIFO.format(lossy="").replace("[full(k)] k?got", "[full(k)] k?(got, got)")
    assert any("field" in d.message for d in errors(text))


# ---------------------------------------------------------------- both engines agree


PART_TWO_SPECS = ["peterson.esm", "peterson-broken.esm", "abp.esm", "hexapod-tripod-sync.esm",
                  "bounded-buffer.esm"]


def _agree(system) -> None:
    ref = explore(system, stop_early=False)
    vec = explore_vectorised(system, stop_early=False)
    assert (ref.states, ref.transitions, ref.depth) == (vec.states, vec.transitions, vec.depth)
    assert sorted(ref.violations) == sorted(vec.violations)
    for name, v in ref.violations.items():
        assert v.trace.states == vec.violations[name].trace.states
    assert (ref.deadlock is None) == (vec.deadlock is None)
    assert (ref.runtime_error is None) == (vec.runtime_error is None)


@pytest.mark.parametrize("name", PART_TWO_SPECS)
def test_the_numpy_engine_runs_part_two_as_the_reference(name):
    _agree(esm.load(SPECS / name).system())


@st.composite
def part_two_specs(draw, rich: bool = False):
    """Two or three machines over a shared counter, a fifo channel (lossy or not) and a sync
    event, with random guards and updates. `rich` adds what combines part two's constructs: a
    family whose members start apart (`if i = 0`), talking round a ring of indexed rendezvous
    channels with two-field messages whose second field is a constant to match (the fifo's too),
    receiving into a run-time index of a shared array, guards folded on the index, and a
    broadcast from M0 to the family."""
    n = draw(st.integers(2, 3))
    cap = draw(st.integers(1, 3))
    lossy = draw(st.booleans())
    lines = [f"shared s : 0..3 = {draw(st.integers(0, 3))}", f"channel k : fifo {cap}" + (" lossy" if lossy else ""),
             "sync tick"]
    if rich:
        lines += ["shared arr[0..2] : 0..2 = 0", "broadcast go"]
    for m in range(n):
        acts = []
        for _ in range(draw(st.integers(1, 4))):
            src, dst = draw(st.sampled_from("AB")), draw(st.sampled_from("AB"))
            guard = draw(st.sampled_from(["", "[s < 3] ", "[s > 0] ", "[v = s] ", "[not empty(k)] ",
                                          "[len(k) < 2] "] + (["[arr[v % 3] < 2] "] if rich else [])))
            update = draw(st.sampled_from(["", "{ s := (s + 1) % 4 }", "{ v := s }", "{ s := v, v := s }"]
                                          + (["{ arr[(v + s) % 3] := (arr[v % 3] + 1) % 3 }"] if rich else [])))
            op = draw(st.sampled_from(["", "tick", "k!v" if m == 0 else "", "k?v" if m == 1 else ""]
                                      + (["go!(v % 3)" if m == 0 else ""] if rich else [])))
            if rich:  # the fifo's messages carry a constant too, which a receive must match
                op = op.replace("k!v", f"k!(v, {draw(st.integers(0, 1))})").replace(
                    "k?v", f"k?(v, {draw(st.integers(0, 1))})")
            if op == "tick":
                update = update.replace("s := (s + 1) % 4", "v := (v + 1) % 4").replace("s := v, ", "")
                update = "" if "arr" in update else update  # two members could write one element
            acts.append(f"{src} -> {dst} : {guard}{op} {update}".rstrip(" :"))
        lines.append(f"esm M{m} {{ activity a : {{A, B}} = A\n  data v : 0..3 = 0\n  events tick\n"
                     f"  actions {{\n    " + "\n    ".join(acts) + "\n  }\n}")
    lines.append("property p : always not (s = 3 and M0.v = 3)")
    if rich:
        lines += _family(draw)
    return "\n".join(lines) + "\n"


FAMILY_ACTIONS = [
    "A -> B : c[(i + 1) % N]!(d, 1)",
    "A -> B : [d = 0] c[(i + 1) % N]!(d, 0) { d := 2 }",
    "B -> A : c[i]?(d, 1) { arr[d] := (arr[d] + 1) % 3 }",
    "B -> A : c[i]?(d, 0)",
    "A -> A : tick { d := (d + 1) % 3 }",
    "B -> B : tick",
    "A -> B : go?d",
    "B -> A : [arr[(d + i) % 3] < 2] { arr[(d + i) % 3] := arr[(d + i) % 3] + 1 }",
    "B -> A : [i = 0] { s := (s + 1) % 4 }",
]


def _family(draw) -> list[str]:
    """A family W[0..N-1] on a ring of rendezvous channels c[i], and properties over it."""
    size = draw(st.integers(2, 3))
    chosen = draw(st.lists(st.sampled_from(FAMILY_ACTIONS), min_size=2, max_size=6, unique=True))
    return [f"const N = {size}",
            "esm W[i : 0..N-1] {\n  activity w : {A, B} = if i = 0 then B else A\n  data d : 0..2 = 0\n"
            "  channels c[i], c[(i + 1) % N]\n  events tick\n  actions {\n    " + "\n    ".join(chosen)
            + "\n  }\n}",
            "property q : always arr[0] + arr[1] + arr[2] < 6",
            "property r : reachable (arr[2] = 2 and W[0]@A)",
            "property u : always count(j in 0..N-1 : W[j]@B) >= 1"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(part_two_specs())
def test_both_engines_agree_on_random_part_two_specs(text):
    try:
        spec = esm.loads(text)
    except SpecError as exc:
        # Random updates may assign a shared variable twice in one sync step: refused statically.
        assert all("assigned twice" in d.message for d in exc.diagnostics if d.severity == "error"), text
        return
    system = spec.system()
    _agree(system)
    result = spec.check(engine="reference")
    for v in result.properties:
        if v.violation is not None:
            replayed = system.initial_state()
            product = Product(system)
            for step, state in v.violation.trace.steps:
                assert state in [nxt for _, nxt in product.steps(replayed)]
                replayed = state


@pytest.mark.parametrize("text", [
    "esm P { activity x : {S, T} = S\n events b\n actions {\n T -> S : b within [35, 45]\n } }\n",
    "esm P { activity x : {S, T} = S\n events b\n actions { T -> S : b }}\n"
    "property p : always (P@T -> eventually within 50 P@S)\n"])
def test_time_bounds_need_a_timeunit(text):
    """Section 16 (tests/test_time.py has the rest): without `timeunit`, no tick has a length."""
    d = one_error(text)
    assert "without `timeunit`" in d.message or "has no `timeunit`" in d.message
    assert "timeunit 10 ms" in d.hint


def test_a_shared_array_takes_an_index_known_at_run_time():
    """`flag[s]` with `s` shared: read and written by the member `s` names in the state before."""
    system = esm.loads("""
        shared s : 0..2 = 0
        shared flag[0..2] : 0..3 = 0
        esm M { activity a : {A} = A
          actions { A -> A : [flag[s] < 2] { flag[s] := flag[s] + 1, s := (s + 1) % 3 } } }
    """).system()
    step, state = only_step(system)
    assert system.decode(state) == {"M.a": "A", "s": 1, "flag[0]": 1, "flag[1]": 0, "flag[2]": 0}
    _agree(system)


def test_a_sync_event_that_is_elsewhere_only_a_message_label_is_a_local_event():
    """`X` is A's event and only B's message label (`c!X`): A steps on it alone; it was dropped."""
    spec = esm.loads("sync X\n"
                     "esm A {\n  activity a : {P, Q} = P\n  actions { P -> Q : X }\n}\n"
                     "esm B {\n  activity b : {U, V} = U\n  channels c\n  actions { U -> V : c!X }\n}\n"
                     "esm C {\n  activity c0 : {M, N} = M\n  channels c\n  actions { M -> N : c?X }\n}\n")
    for engine in ("reference", "numpy"):
        result = spec.check(engine=engine)
        assert (result.states, result.transitions) == (4, 4)


@pytest.mark.parametrize("channel, send", [("", "c!1"), ("channel c : fifo 1\n", "c!1"),
                                           ("broadcast c\n", "c!1")],
                         ids=["rendezvous", "fifo", "broadcast"])
def test_an_update_indexed_by_the_value_just_received_writes_that_member(channel, send):
    """`c?x { seen[x] := true }` marks the member of the value received, as its right side reads
    it (section 10); it marked the member of the old value (found by SPIN, per machine)."""
    system = esm.loads(channel + "esm A { activity a : {S, T} = S\n  channels c\n  actions { S -> T : "
                       + send + " } }\nesm B { activity b : {S, T} = S\n  data x : 0..1 = 0\n"
                       "  data seen[0..1] : bool = false\n  channels c\n"
                       "  actions { S -> T : c?x { seen[x] := true } } }\n").system()
    shown = ("B.x", "B.seen[0]", "B.seen[1]")
    finals = {tuple(system.decode(s)[k] for k in shown) for s in states_of(system)
              if system.decode(s)["B.b"] == "T"}
    assert finals == {(1, False, True)}
    _agree(system)


def test_several_fields_on_an_indexed_channel_of_a_family_are_shown_as_written():
    """`c[i]?(d, 1)` and `c[(i + 1) % N]!(d, 1)` in a family: an internal error while resolving
    (the receive has no single target to show), and the send was shown as `c[1]!`."""
    system = esm.loads("const N = 2\nesm W[i : 0..N-1] {\n  activity w : {A, B} = if i = 0 then B else A\n"
                       "  data d : 0..2 = 0\n  channels c[i], c[(i + 1) % N]\n"
                       "  actions {\n    A -> B : c[(i + 1) % N]!(d, 1)\n    B -> A : c[i]?(d, 1)\n"
                       "    B -> B : c[i]?0\n  }\n}\n").system()
    assert [a.text for a in system.machines[1].actions] == [
        "A -> B : c[0]!(d, 1)", "B -> A : c[1]?(d, 1)", "B -> B : c[1]?0"]
