"""`esm simulate` without a browser: the session model against the product, the tagged diagram,
the web API (token, steps, traces in and out), the --html model, and the command's bad input."""
from __future__ import annotations

import json
import re
import signal
import socket

import pytest
from frontend_helpers import COUNTER, DEADLOCK, OVERFLOW
from hypothesis import given, settings
from hypothesis import strategies as st
from simulate_helpers import ROOT, launch, serving

import esm
from esm.base.errors import InputError
from esm.check.product import Product
from esm.check.reference import explore
from esm.check.trace import FORMAT, elapsed, load_trace, trace_from_dict
from esm.cli import main
from esm.cli.exits import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_LIMIT, EXIT_OK
from esm.motion.gaitfile import bind_gait, load_gait
from esm.simulate.figure import history_of, walker
from esm.simulate.offline import offline_model
from esm.simulate.picture import machines_picture
from esm.simulate.session import HISTORY_WINDOW, Session

BIPED = "specs/biped.esm"


def system_of(spec: str, name: str | None = None):
    return esm.load(ROOT / spec).system(name)


@pytest.fixture
def write(tmp_path):
    """Write a spec into the test's folder; its path."""
    return lambda text, name="spec.esm": (tmp_path / name).write_text(text) and str(tmp_path / name)


@pytest.fixture
def broken_trace(tmp_path):
    """The broken controller's counterexample, written by `esm check --trace-out`."""
    path = tmp_path / "broken.json"
    main(["check", str(ROOT / "specs/biped-broken.esm"), "--trace-out", str(path), "-q"])
    return path


# ---------------------------------------------------------------- the session against the product


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["take", "back", "forward", "go"]), st.integers(0, 7)),
                max_size=30))
def test_every_history_is_a_path_of_the_product(ops):
    """Whatever the user clicks, the history is a path of the product from its initial state,
    the enabled steps are the product's in its order, and the cursor stays inside the history."""
    system = system_of("specs/philosophers.esm")
    product = Product(system)
    session = Session(system)
    for op, n in ops:
        if op == "take" and session.choices():
            session.take(n % len(session.choices()))
        elif op == "back":
            session.back()
        elif op == "forward":
            session.forward()
        elif op == "go":
            session.go_to(n % (len(session.steps) + 1))
        assert 0 <= session.cursor <= len(session.steps)
        assert [c.after for c in session.choices()] == [s for _, s in product.steps(session.state)]
    states = session.states
    for before, (step, after) in zip(states, session.steps):
        assert (step, after) in product.steps(before)


def test_taking_the_next_step_of_the_history_keeps_the_rest():
    session = Session(system_of(BIPED))
    session.random_run(6, seed=3)
    kept = list(session.steps)
    session.go_to(2)
    nxt = [c.after for c in session.choices()].index(kept[2][1])
    session.take(nxt)
    assert session.steps == kept and session.cursor == 3  # a step forward, not a new branch
    session.go_to(1)
    other = [i for i, c in enumerate(session.choices()) if c.after != kept[1][1]]
    if other:
        session.take(other[0])
        assert session.cursor == 2 and len(session.steps) == 2  # a new branch drops the old future


def test_view_shows_activities_variables_and_changes_as_the_product_has_them():
    system = system_of(BIPED)
    session = Session(system)
    session.take(0)  # m_E!x_E / m_E?y_E: the controller moves L1 -> L2
    view = session.view()
    state = session.state
    assert view["activities"] == {m.name: system.activity_of(state, m.name) for m in system.machines}
    assert {v["name"]: v["value"] for v in view["variables"]} == \
        {k: str(v) for k, v in system.decode(state).items()}
    assert [v["name"] for v in view["variables"] if v["changed"]] == ["CONTROLADOR.x_C"]
    assert view["last"]["label"] == "m_E!x_E / m_E?y_E" and view["last"]["values"] == ["S_E"]
    assert view["last"]["moves"] == "S_E→S_E; L1→L2"
    assert [(s["label"], s["moves"]) for s in view["enabled"]] == \
        [("c_D!alpha_D / c_D?alpha_D", "[y_E = S_E] L2→L3; S_D→T_D")]
    assert view["invariants"] == [{"name": "never_both_in_transfer",
                                   "text": "always not (x_E = T_E and x_D = T_D)", "holds": True}]


def test_counterexample_violates_the_invariant_at_its_last_step_only(broken_trace):
    system = system_of("specs/biped-broken.esm")
    session = Session(system, load_trace(str(broken_trace), system))
    assert session.cursor == 0 and len(session.steps) == 3
    seen = []
    for _ in range(3):
        seen.append(session.failing())
        session.forward()
    seen.append(session.failing())
    assert seen == [[], [], [], ["never_both_in_transfer"]]
    view = session.view()
    assert view["violation"] == {"kind": "invariant", "property": "never_both_in_transfer"}
    assert session.trace().to_dict()["violation"] == view["violation"]


def test_a_lasso_goes_round_its_cycle(tmp_path):
    out = tmp_path / "live.json"
    main(["check", str(ROOT / "specs/biped-live.esm"), "--trace-out", str(out), "-q"])
    system = system_of("specs/biped-live.esm")
    trace = load_trace(str(out), system)
    assert trace.loop_start is not None and trace.loop_start < len(trace)
    session = Session(system, trace)
    session.go_to(len(trace))
    assert session.state == trace.states[trace.loop_start]  # the lasso closes
    session.forward()
    assert session.cursor == trace.loop_start + 1 and session.view()["loop_start"] == trace.loop_start


def test_deadlock_and_runtime_error_are_shown_and_exported(write):
    dead = Session(esm.load(write(DEADLOCK)).system())
    dead.take(0)
    assert dead.deadlocked() and dead.view()["deadlock"] and dead.view()["enabled"] == []
    assert dead.trace().violation == {"kind": "deadlock"}
    over = Session(esm.load(write(OVERFLOW, "o.esm")).system())
    assert over.random_run(10, seed=0) == 2  # the third `inc` would leave 0..2
    (fault,) = over.view()["enabled"]
    assert fault["fault"] == "value 3 is outside the type 0..2 of A.y"
    with pytest.raises(InputError, match="cannot be taken"):
        over.take(0)
    assert over.trace().violation["kind"] == "runtime"


def test_a_valid_end_is_no_deadlock(write):
    """`end F` (section 17): a state without a step that satisfies F is where the run is over,
    as `esm check` counts it — not a deadlock, in the session, its export and the saved page."""
    path = write(DEADLOCK + "end x = T\n")
    system = esm.load(path).system()
    assert explore(system, stop_early=False).deadlock is None  # the oracle: esm check
    session = Session(system)
    assert session.random_run(50, seed=1) == 1
    view = session.view()
    assert view["enabled"] == [] and view["deadlock"] is False and view["end"] is True
    assert session.trace().violation is None
    assert [s.get("e") for s in offline_model(system)["states"]] == [None, 1]
    dead = Session(esm.load(write(DEADLOCK.replace("events go", "data k : 0..1 = 0\n  events go")
                                  .replace("S -> T : go", "S -> T : go[k : 1]") + "end k = 0\n", "d.esm")).system())
    dead.take(0)
    assert dead.view()["deadlock"] is True and dead.view()["end"] is False
    assert dead.trace().violation == {"kind": "deadlock"}


def test_a_timed_spec_steps_by_ticks_and_shows_the_time():
    """Section 16: `tick` is a step like any other (a button), and the view carries the time at
    the cursor — the trace's own reckoning (esm.check.trace.elapsed)."""
    system = system_of("specs/biped-timed.esm")
    session = Session(system)
    assert session.view()["time"] == {"ticks": 0, "seconds": 0.0}
    assert session.random_run(40, seed=3) == 40
    kinds = [step.kind for step, _ in session.steps]
    assert "tick" in kinds and len(set(kinds)) > 1
    for cursor in (40, 17, 0):
        session.go_to(cursor)
        ticks = kinds[:cursor].count("tick")
        time = session.view()["time"]
        assert time["ticks"] == ticks
        assert time["seconds"] == pytest.approx(elapsed(system, [s for s, _ in session.steps[:cursor]])[-1]
                                                if cursor else 0.0)
    session.reset()
    (tick,) = [c for c in session.view()["enabled"] if c["kind"] == "tick"]
    assert tick["label"] == "tick" and tick["fault"] is None
    session.take(tick["index"])
    assert session.view()["time"] == {"ticks": 1, "seconds": pytest.approx(0.01)}
    assert session.view()["last"]["kind"] == "tick"
    model = offline_model(system)
    assert model["timed"] is True and model["timeunit"] == pytest.approx(0.01)
    assert Session(system_of(BIPED)).view()["time"] is None


def test_exported_history_replays_as_a_trace():
    system = system_of("specs/abp.esm")
    session = Session(system)
    assert session.random_run(12, seed=7) == 12
    session.go_to(9)
    data = json.loads(session.trace().to_json())
    replayed = trace_from_dict(system, data)
    assert replayed.states == session.states[:10]


def test_a_random_run_stops_at_a_deadlock_and_refuses_absurd_lengths(write):
    session = Session(esm.load(write(DEADLOCK)).system())
    assert session.random_run(50, seed=1) == 1
    with pytest.raises(InputError, match="random run"):
        session.random_run(10**9)


# ---------------------------------------------------------------- the diagram's tags


@pytest.mark.parametrize("spec", ["specs/biped.esm", "specs/abp.esm", "specs/hexapod-tripod-sync.esm"])
def test_every_activity_and_action_has_its_place_in_the_svg(spec):
    system = system_of(spec)
    svg = machines_picture(system)
    if svg is None:
        pytest.skip("Graphviz's dot is not installed")
    activities = set(re.findall(r'data-activity="(\d+:\d+)"', svg))
    actions = {a for tags in re.findall(r'data-actions="([^"]*)"', svg) for a in tags.split()}
    assert activities == {f"{i}:{c}" for i, m in enumerate(system.machines)
                          for c in range(len(m.activities))}
    assert actions == {f"{i}:{a.index}" for i, m in enumerate(system.machines) for a in m.actions}


# ---------------------------------------------------------------- the --html model


def test_the_embedded_product_is_the_reachable_product():
    system = system_of("specs/philosophers.esm")
    model = offline_model(system)
    graph = explore(system, keep_graph=True, stop_early=False).graph
    assert len(model["states"]) == len(graph.states)
    assert sum(len(s["n"]) for s in model["states"]) == len(graph.edges)
    assert model["states"][0]["d"] == list(system.decode(graph.states[0]).values())
    # Each state's successors, in the product's order, by their step labels.
    product = Product(system)
    first = [model["steps"][n[0]]["view"]["label"] for n in model["states"][0]["n"]]
    assert first == [s["label"] for s in Session(system).view()["enabled"]]
    assert len(product.steps(product.initial())) == len(first)


def test_html_refuses_a_product_above_its_limit(capsys, tmp_path):
    out = tmp_path / "page.html"
    code = main(["simulate", str(ROOT / "specs/philosophers.esm"), "--html", str(out), "-q"])
    assert code == EXIT_OK and out.exists() and "26 reachable states" in capsys.readouterr().out
    counter = tmp_path / "c.esm"
    counter.write_text(COUNTER)
    code = main(["simulate", str(counter), "--html", str(tmp_path / "big.html")])
    _, err = capsys.readouterr()
    assert code == EXIT_LIMIT
    assert "more than 20,000 reachable states, the most a saved page embeds" in err
    assert not (tmp_path / "big.html").exists()


def test_html_page_embeds_no_closing_script_from_the_spec(tmp_path, write):
    path = write(DEADLOCK.replace("esm A {", "# </script><b>x</b>\nesm A {"))
    out = tmp_path / "p.html"
    assert main(["simulate", path, "--html", str(out), "-q"]) == EXIT_OK
    assert out.read_text().count("</script>") == 2  # the data block's and the module's own


# ---------------------------------------------------------------- the web API


def test_requests_without_the_token_are_refused():
    with serving(BIPED) as served:
        assert served.call("/", token=None)[0] == 403
        assert served.call("/api/view", token=None)[0] == 403
        assert served.call("/api/view", token="wrong-token")[0] == 403
        assert served.call("/api/step", {"index": 0}, token=None)[0] == 403
        assert served.session.cursor == 0
        status, page = served.call(f"/?token={served.token}", token=None)
        assert status == 200 and "<title>esm simulate — Biped</title>" in page
        assert 'data-activity=\\"0:0\\"' in page  # the tagged diagram, in the page's data


def test_a_foreign_host_name_is_refused():
    """DNS rebinding: a page elsewhere cannot reach the server under another name."""
    with serving(BIPED) as served:
        reply = served.raw(f"GET /api/view HTTP/1.1\r\nHost: evil.example:{served.port}\r\n"
                           f"X-Esm-Token: {served.token}\r\nConnection: close\r\n\r\n".encode())
    assert reply.startswith(b"HTTP/1.1 403")
    assert f"the Host header 'evil.example:{served.port}' is refused".encode() in reply
    assert b"DNS rebinding" in reply and b"needs the token" not in reply


def test_steps_through_the_api_follow_the_product():
    with serving(BIPED) as served:
        status, view = served.call("/api/step", {"index": 0, "cursor": 0})
        assert status == 200 and view["cursor"] == 1 and view["activities"]["CONTROLADOR"] == "L2"
        status, stale = served.call("/api/step", {"index": 0, "cursor": 0})
        assert status == 409 and "out of date" in stale["error"] and stale["view"]["cursor"] == 1
        status, view = served.call("/api/random", {"count": 5, "seed": 2})
        assert view["cursor"] == 6
        status, view = served.call("/api/goto", {"to": 2})
        assert view["cursor"] == 2 and len(view["history"]) == 6
        status, bad = served.call("/api/step", {"index": 99})
        assert status == 400 and "no enabled step 99" in bad["error"]
        status, text = served.call("/api/trace")
        trace = trace_from_dict(served.session.system, text)
        assert trace.states == served.session.states[:3]


def test_a_trace_of_another_spec_is_refused_in_the_page_and_on_the_terminal(broken_trace):
    with serving(BIPED) as served:
        text = broken_trace.read_text()
        status, reply = served.call("/api/load", {"trace": json.loads(text), "text": text,
                                                  "name": "broken.json"})
        assert status == 400
        # the page cannot choose another system: no hint of --system
        assert reply["error"] == "broken.json:3:3: trace is of system `Broken`, not `Biped`"
        assert any("trace is of system `Broken`" in line for line in served.log)
        assert reply["view"]["cursor"] == 0


def test_reload_shows_the_specs_errors_and_keeps_the_session(tmp_path):
    spec = tmp_path / "biped.esm"
    spec.write_text((ROOT / BIPED).read_text())

    def reload(old):
        new = Session(esm.load(spec).system())
        return new, {"svg": None}, None

    with serving(str(spec), reload=reload) as served:
        served.call("/api/step", {"index": 0})
        spec.write_text(spec.read_text().replace("m_E!x_E", "m_X!x_E", 1))
        status, reply = served.call("/api/reload", {})
        assert status == 400 and "error: unknown channel `m_X` in `P_E`" in reply["error"]
        assert "hint: did you mean `m_E`?" in reply["error"]
        assert reply["view"]["cursor"] == 1  # the session goes on with the spec it had
        assert any("unknown channel `m_X`" in line for line in served.log)


def test_walk_poses_follow_the_steps_times():
    gait = load_gait(str(ROOT / "gaits/biped.toml"))
    system = system_of(BIPED)
    bind_gait(gait, system)
    session = Session(system)
    session.random_run(8, seed=0)
    poses = walker(gait)(history_of(session))
    assert len(poses["step_times"]) == 8 and poses["step_times"] == sorted(poses["step_times"])
    frames = len(poses["times"])
    assert all(len(leg) == frames for leg in poses["legs"]) and len(poses["body"]) == frames
    assert poses["step_times"][-1] < poses["times"][-1] + 1e-9  # the walk goes past the last step


def test_a_history_too_long_to_walk_says_what_the_page_can_do(monkeypatch):
    """`esm simulate` has no --duration or --fps: the remedy is a shorter history."""
    import esm.motion.walk as walk_module

    monkeypatch.setattr(walk_module, "MAX_FRAMES", 10)
    gait = load_gait(str(ROOT / "gaits/biped.toml"))
    system = system_of(BIPED)
    bind_gait(gait, system)
    session = Session(system)
    session.random_run(8, seed=0)
    with pytest.raises(InputError) as info:
        walker(gait)(history_of(session))
    message = str(info.value)
    assert "frames (the history's last step and a period:" in message and "at most 10:" in message
    assert "go back in the history" in message and "--duration" not in message and "--fps" not in message


# ---------------------------------------------------------------- the command


def test_a_spec_that_does_not_parse_exits_2_with_its_errors(capsys, write):
    path = write("esm A {\n  activity x : {S} = S\n  actions { S -> T : go }\n}\n")
    assert main(["simulate", path]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert f"{path}:3:" in err and "error:" in err and "Traceback" not in err


def test_a_trace_of_another_spec_exits_2(capsys, broken_trace):
    assert main(["simulate", str(ROOT / BIPED), "--trace", str(broken_trace)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert "trace is of system `Broken`, not `Biped`; the spec has no such system" in err
    assert "--system" not in err  # the spec has no system `Broken` to choose


def test_a_trace_of_the_specs_other_system_hints_system(capsys, write, tmp_path):
    spec = write("esm A {\n  activity x : {S, T} = S\n  actions { S -> T }\n}\n"
                 "system One = A\nsystem Two = A\n")
    trace = tmp_path / "one.json"
    trace.write_text(json.dumps({"format": FORMAT, "system": "One", "steps": []}))
    assert main(["simulate", spec, "--trace", str(trace)]) == EXIT_INPUT
    assert "trace is of system `One`, not `Two` (choose it with --system)" in capsys.readouterr().err


def test_a_port_in_use_is_named(capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        assert main(["simulate", str(ROOT / BIPED), "--port", str(port)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert f"--port {port}: port {port} on 127.0.0.1 is already in use" in err


def test_bad_port_values_exit_2(capsys):
    assert main(["simulate", str(ROOT / BIPED), "--port", "70000"]) == EXIT_INPUT
    assert "between 1 and 65535" in capsys.readouterr().err


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")
@pytest.mark.parametrize("signum", [getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                                    if hasattr(signal, n)])
def test_ctrl_c_stops_the_server_with_exit_130(signum):
    process, line = launch(str(ROOT / BIPED), "-q")
    assert re.match(r"esm simulate: system Biped at http://127\.0\.0\.1:\d+/\?token=[\w-]{16,}$", line)
    process.send_signal(signum)
    _, err = process.communicate(timeout=30)
    assert process.returncode == EXIT_INTERRUPTED, err
    assert "esm: interrupted" in err and "Traceback" not in err


def test_a_long_history_is_sent_as_a_window_around_the_cursor():
    session = Session(system_of("specs/abp.esm"))
    assert session.random_run(1000, seed=4) == 1000
    session.go_to(10)
    view = session.view()
    indexes = [s["index"] for s in view["history"]]
    assert view["length"] == 1000 and len(indexes) == HISTORY_WINDOW
    assert indexes == list(range(1, HISTORY_WINDOW + 1))
    session.go_to(700)
    indexes = [s["index"] for s in session.view()["history"]]
    assert indexes[0] <= 700 <= indexes[-1] and indexes == list(range(indexes[0], indexes[0] + HISTORY_WINDOW))


def test_leaving_a_loaded_lasso_forgets_its_cycle(tmp_path):
    out = tmp_path / "live.json"
    main(["check", str(ROOT / "specs/biped-live.esm"), "--trace-out", str(out), "-q"])
    system = system_of("specs/biped-live.esm")
    trace = load_trace(str(out), system)
    session = Session(system, trace)
    session.go_to(2)
    other = [i for i, c in enumerate(session.choices()) if c.after != trace.states[3]]
    assert other, "the right leg may land instead of reporting"
    session.take(other[0])
    view = session.view()
    assert view["loop_start"] is None and view["violation"] is None and not view["from_trace"]
    session.forward()
    assert session.cursor == 3 == len(session.steps)  # no cycle to go round any more


LAZY = """timeunit 1 s
esm A {
  activity a : {X, Y, Q} = X
  events go, back, done
  actions {
    X -> Y : go within [1, 2]
    Y -> X : back within [1, 2]
    X -> Q : done within [5, inf]
  }
}
property p : eventually within 1000000000000000000000 A@Q
"""
LATE = """timeunit 10 ms
esm Lamp {
  activity a : {Off, On} = Off
  events press
  actions {
    Off -> On : press within [2, 4]
  }
}
end a = On
property first : eventually within 1 Lamp@On
"""
WITNESS = DEADLOCK + "end x = T\nproperty w : reachable A@T\n"
# Each kind of violation esm's trace writers record, the command that writes one, and its words.
VERDICTS = {
    "invariant": ("check", "specs/biped-broken.esm",
                  "counterexample: property `never_both_in_transfer` is violated at step 3", 3),
    "ltl": ("check", "specs/biped-live.esm", "counterexample: property `left_lifts` fails on this "
            "lasso (cycle back to step", None),
    "bounded": ("check", LAZY, "counterexample: property `p` fails on this lasso: time passes forever "
                "without the response within 1,000,000,000,000,000,000,000 ticks (cycle back to step 0: "
                "steps 1–4 repeat forever)", None),
    "bounded, a path": ("check", LATE, "counterexample: property `first` is violated at step 1: no "
                        "response within 1 tick", 1),
    "deadlock": ("check", DEADLOCK, "counterexample: deadlock at step 1", 1),
    "runtime": ("check", OVERFLOW, "counterexample: run-time error in the step after step 2 "
                "(S -> S : inc[y : y + 1]): value 3 is outside the type 0..2 of A.y", 2),
    "witness": ("check", WITNESS, "witness of `w`: step 1 reaches a state satisfying it", 1),
    "uncontrollable": ("synthesize", "specs/biped-no-supervisor.esm", "counterexample to synthesis: by "
                       "uncontrollable events alone, the plant reaches at step 2 a state violating "
                       "`never_both_in_transfer`", 2),
}


@pytest.mark.parametrize("case", VERDICTS)
def test_every_kind_of_trace_is_worded_on_the_page(case, write, tmp_path):
    """The status line names what the loaded trace shows, for every kind a trace writer records
    (the page printed "counterexample: bounded:" and nothing more); a witness is no counterexample."""
    command, spec, words, step = VERDICTS[case]
    path = str(ROOT / spec) if spec.endswith(".esm") else write(spec)
    out = tmp_path / "trace.json"
    main([command, path, "--trace-out", str(out), "-q"])
    kind = json.loads(out.read_text())["violation"]["kind"]
    assert kind == case.split(",")[0]
    spec_ = esm.load(path)
    system = spec_.system(json.loads(out.read_text())["system"])
    trace = load_trace(str(out), system)
    said = Session(system, trace).view()["verdict"]
    assert said["text"].startswith(words) and said["step"] == step
    assert said["counterexample"] is (kind != "witness")
    assert offline_model(system, trace)["verdict"] == said  # the --html page's words are the same


def test_every_violation_the_writers_record_has_its_words():
    """Every `"kind"` of a violation that esm.check and esm.synthesis write is one the page words
    (a new kind would otherwise be shown as a kind no writer of esm makes); a zeno lasso too."""
    written = set()
    for folder in ("check", "synthesis"):
        for source in (ROOT / "esm" / folder).glob("*.py"):
            written |= set(re.findall(r'\{"kind": "(\w+)"', source.read_text()))
    assert written == {"invariant", "ltl", "bounded", "deadlock", "runtime", "witness", "zeno",
                       "uncontrollable"}
    assert written <= {case.split(",")[0] for case in VERDICTS} | {"zeno"}
    from esm.simulate.verdict import verdict
    zeno = verdict(system_of(BIPED), {"kind": "zeno", "loop_start": 0}, 2, 0)
    assert zeno == {"text": "zeno run (a warning): a cycle of steps without `tick` (cycle back to step 0: "
                            "steps 1–2 repeat forever), infinitely many steps in no time",
                    "counterexample": False, "step": None}
    stop = {"kind": "ltl", "property": "p", "loop_start": 2, "stutter": True}
    assert verdict(system_of(BIPED), stop, 2, 2)["text"] == "counterexample: property `p` fails on this " \
        "lasso (the state of step 2 repeats forever: a deadlock, stuttering)"
    assert "(the state of step 2 repeats forever: a valid end state, stuttering)" in \
        verdict(system_of(BIPED), dict(stop, end=True), 2, 2)["text"]
    hand = verdict(system_of(BIPED), {"kind": "mine", "message": "made up"}, 2, None)
    assert hand["text"] == "violation `mine` recorded by the trace: message made up"
