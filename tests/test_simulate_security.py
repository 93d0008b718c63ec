"""The simulator's server against what else runs on the machine: connections that never finish
their request, other sites' pages, a name pointed at 127.0.0.1, malformed and huge bodies, a
history without end, a long export, Ctrl-C in the middle of long work, and a spec path made to
break the page. Loopback only; every loop is bounded and every server stops by itself."""
from __future__ import annotations

import json
import os
import re
import signal
import socket
import threading
import time
import urllib.request

import pytest
from simulate_helpers import ROOT, launch, serving

import esm
import esm.simulate.app as app_module
import esm.simulate.session as session_module
from esm.base.errors import InputError
from esm.check.trace import fold_ticks, trace_from_dict
from esm.cli.exits import EXIT_INTERRUPTED
from esm.simulate.page import render_page
from esm.simulate.session import Session
from esm.simulate.tracefile import trace_pieces

BIPED = "specs/biped.esm"
TOGGLE = "esm A {\n  activity x : {S, T} = S\n  events go, back\n  actions {\n    S -> T : go\n    T -> S : back\n  }\n}\n"
# A full history (the 1M steps of the report are above the bound) with ESM_HEAVY=1 (`make test-all`).
LONG = 100_000 if os.environ.get("ESM_HEAVY") else 25_000
posix = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX processes and signals")


def head(served, path: str = "/api/view", host: str | None = None, extra: str = "") -> bytes:
    """A GET with the token and `extra` headers, sent as it is; the reply."""
    host = host if host is not None else f"127.0.0.1:{served.port}"
    return served.raw(f"GET {path} HTTP/1.1\r\nHost: {host}\r\nX-Esm-Token: {served.token}\r\n{extra}"
                      "Connection: close\r\n\r\n".encode())


def status_of(reply: bytes) -> int:
    return int(reply.split(b" ", 2)[1])


def quiet(served) -> None:
    """The server said nothing of a traceback or an internal error."""
    assert not [line for line in served.log if "Traceback" in line or "internal error" in line]


# ---------------------------------------------------------------- connections


@posix
def test_half_open_connections_neither_lock_the_owner_out_nor_flood_the_terminal(tmp_path):
    """More connections that never finish their headers than the process has file descriptors:
    the owner's page still comes at once, and the terminal has one line about them."""
    err = tmp_path / "stderr.txt"
    with err.open("w") as stderr:
        process, line = launch(str(ROOT / BIPED), "-q", stderr=stderr, nofile=256)
    url = line.split(" at ", 1)[1]
    port = int(re.search(r":(\d+)/", url)[1])
    hanging = []
    try:
        for _ in range(600):
            conn = socket.create_connection(("127.0.0.1", port), timeout=5)
            conn.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n".encode())  # never finished
            hanging.append(conn)
        start = time.monotonic()
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200 and b"esm-data" in response.read()
        assert time.monotonic() - start < 3
        time.sleep(0.5)  # what the server would go on printing
    finally:
        for conn in hanging:
            conn.close()
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=30)
    text = err.read_text()
    assert process.returncode == EXIT_INTERRUPTED
    assert text.count("connections are open at once") == 1 and "Traceback" not in text
    assert len(text) < 1000, text[:2000]


def test_at_the_connection_limit_the_oldest_idle_connection_gives_way():
    with serving(BIPED, limit=4) as served:
        idle = []
        for _ in range(7):
            conn = socket.create_connection(("127.0.0.1", served.port), timeout=5)
            conn.sendall(b"GET / HTTP/1.1\r\n")
            idle.append(conn)
            time.sleep(0.05)  # in order: the oldest is known
        assert served.call("/api/view")[0] == 200  # the owner's request gets its turn
        closed = []
        for conn in idle:
            conn.settimeout(0.5)
            try:
                closed.append(conn.recv(10) == b"")
            except socket.timeout:
                closed.append(False)
            conn.close()
    assert closed[:4] == [True] * 4 and closed[-2:] == [False, False]
    assert sum("connections are open at once" in line for line in served.log) == 1


def test_a_connection_that_sends_no_complete_request_is_closed_and_said_once():
    with serving(BIPED, header_seconds=0.3) as served:
        for _ in range(3):
            conn = socket.create_connection(("127.0.0.1", served.port), timeout=5)
            conn.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{served.port}\r\n".encode())
            start = time.monotonic()
            assert conn.recv(10) == b""  # closed by the server
            assert time.monotonic() - start < 3
            conn.close()
        assert served.call("/api/view")[0] == 200
    assert sum("sent no complete request for 0.3 s" in line for line in served.log) == 1


def test_requests_that_are_not_http_are_400_and_not_said():
    """A TLS hello, a request head of 1 MB: refused (400, or cut while it is still being sent),
    nothing on the terminal, and the page still served."""
    def refused(junk: bytes) -> bool:
        try:
            return status_of(served.raw(junk)) == 400
        except ConnectionResetError:  # answered and closed before the rest was read
            return True

    with serving(BIPED) as served:
        assert all(refused(b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\r\n\r\n") for _ in range(20))
        assert all(refused(b"GET / HTTP/1.1\r\nX: " + b"y" * 1_000_000 + b"\r\n\r\n") for _ in range(5))
        assert served.call("/api/view")[0] == 200
    assert served.log == []


# ---------------------------------------------------------------- token, cookie, Origin, Host


def test_the_query_token_opens_the_page_only_and_sets_a_strict_cookie():
    with serving(BIPED) as served:
        query = f"?token={served.token}"
        status, reply = served.call("/api/step" + query, {"index": 0}, token=None)
        assert status == 403 and "a token in the query string opens the page, nothing else" in reply["error"]
        assert served.call("/api/view" + query, token=None)[0] == 403
        assert served.session.cursor == 0
        page = served.raw(f"GET /{query} HTTP/1.1\r\nHost: 127.0.0.1:{served.port}\r\n"
                          "Connection: close\r\n\r\n".encode())
        assert status_of(page) == 200
        (cookie,) = re.findall(rb"(?im)^set-cookie: (.*)\r$", page)
        assert cookie.startswith(f"esm-simulate-{served.port}={served.token};".encode())
        assert {b"httponly", b"samesite=strict", b"path=/"} <= {p.strip().lower() for p in cookie.split(b";")}
        jar = {"Cookie": f"other=1; esm-simulate-{served.port}={served.token}"}
        status, view = served.call("/api/step", {"index": 0}, token=None, headers=jar)
        assert status == 200 and view["cursor"] == 1
        other_port = {"Cookie": f"esm-simulate-{served.port + 1}={served.token}"}
        assert served.call("/api/step", {"index": 0}, token=None, headers=other_port)[0] == 403
        assert served.session.cursor == 1
    quiet(served)


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://127.0.0.1:{other}",
                                    "https://127.0.0.1:{port}", "http://localhost:{port}"])
def test_a_foreign_origin_is_refused(origin):
    with serving(BIPED) as served:
        origin = origin.format(port=served.port, other=served.port + 1)
        status, reply = served.call("/api/step", {"index": 0}, headers={"Origin": origin})
        assert status == 403 and "the page of another site" in reply["error"]
        assert served.session.cursor == 0
        status, _ = served.call("/api/step", {"index": 0}, headers={"Origin": f"http://127.0.0.1:{served.port}"})
        assert status == 200 and served.session.cursor == 1


@pytest.mark.parametrize("host", ["127.0.0.1:1", "127.0.0.1", "localhost:{other}", "127.0.0.1:{port}0", ""])
def test_a_host_header_of_another_port_is_refused(host):
    with serving(BIPED) as served:
        reply = head(served, host=host.format(port=served.port, other=served.port + 1))
        assert status_of(reply) == 403 and b"DNS rebinding" in reply
        assert status_of(head(served, host=f"localhost:{served.port}")) == 200


# ---------------------------------------------------------------- bodies


@pytest.mark.parametrize("body, reason", [
    (b"[" * 100_000 + b"]" * 100_000, "the request:1:100000: arrays or objects nested too deep"),
    (b'{"index": 1' + b"0" * 4300 + b"}", "the request:1:11: an integer of 4,301 digits, more than the 4,300"),
    (b'{"index": "\xff\xfe"}', "not UTF-8"),
    (b'{"index": 0', "not valid JSON"),
    (b"[0]", "must be a JSON object"),
    (b'{"index": 1' + b"0" * 4000 + b"}", "must be a whole number from"),
])
def test_a_malformed_body_is_400_with_its_reason(body, reason):
    with serving(BIPED) as served:
        status, reply = served.call("/api/step", body)
        assert status == 400 and reason in reply["error"] and len(reply["error"]) < 300
        assert served.session.cursor == 0
    quiet(served)


@pytest.mark.parametrize("path, field", [("/api/goto", "to"), ("/api/step", "index"), ("/api/random", "count")])
def test_a_missing_field_is_said_missing(path, field):
    """`POST /api/goto {}` answered "`to` must be a whole number … not None"."""
    with serving(BIPED) as served:
        status, reply = served.call(path, {})
        assert status == 400 and reply["error"].startswith(f"the request has no `{field}`: it needs `{field}`")
        assert "None" not in reply["error"] and served.session.cursor == 0
    quiet(served)


def test_a_malformed_trace_file_loaded_in_the_page_is_400():
    with serving(BIPED) as served:
        status, reply = served.call("/api/load", {"text": "[" * 100_000, "name": "deep.json"})
        assert status == 400 and reply["error"].startswith("deep.json:1:100000: arrays or objects nested too deep")
        status, reply = served.call("/api/load", {"text": '{"format": ', "name": "cut.json"})
        assert status == 400 and reply["error"].startswith("cut.json:1:12: not valid JSON")
    quiet(served)


def test_a_body_above_the_limit_is_413(monkeypatch):
    monkeypatch.setattr(app_module, "MAX_BODY", 1000)
    with serving(BIPED) as served:
        status, reply = served.call("/api/step", b'{"index": 0, "pad": "' + b"x" * 2000 + b'"}')
        assert status == 413 and "at most" in reply["error"]
        chunk = b'{"index": 0, "pad": "' + b"x" * 600 + b'"}'
        chunked = served.raw(f"POST /api/step HTTP/1.1\r\nHost: 127.0.0.1:{served.port}\r\nX-Esm-Token: "
                             f"{served.token}\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\n"
                             .encode() + (b"%x\r\n%s\r\n" % (len(chunk), chunk)) * 2 + b"0\r\n\r\n")
        assert status_of(chunked) == 413  # no Content-Length: counted as it comes
        assert served.session.cursor == 0
    quiet(served)


def test_a_bug_is_one_line_on_the_terminal_and_500(monkeypatch):
    def broken(self):
        raise RuntimeError("made up")

    with serving(BIPED) as served:
        monkeypatch.setattr(Session, "view", broken)
        status, _ = served.call("/api/view")
        assert status == 500
    (line,) = served.log
    assert "internal error: RuntimeError: made up" in line and "Traceback" not in line


# ---------------------------------------------------------------- the history and the export


def test_the_history_is_bounded(monkeypatch, tmp_path):
    monkeypatch.setattr(session_module, "MAX_HISTORY", 30)
    spec = tmp_path / "toggle.esm"
    spec.write_text(TOGGLE)
    session = Session(esm.load(spec).system())
    with pytest.raises(InputError, match="the random run stopped after 30 steps: the history is full"):
        session.random_run(100, seed=1)
    assert len(session.steps) == 30 and session.cursor == 30
    with pytest.raises(InputError, match="the history is full: 30 steps"):
        session.take(0)
    session.go_to(29)
    session.take(0)  # the step already next in the history: a move forward
    session.go_to(10)
    assert session.random_run(5, seed=1) == 5  # along the history: a full one can still be walked
    assert session.cursor == 15 and len(session.steps) == 30
    long = Session(esm.load(spec).system())
    monkeypatch.setattr(session_module, "MAX_HISTORY", 100)
    long.random_run(40, seed=2)
    monkeypatch.setattr(session_module, "MAX_HISTORY", 30)
    with pytest.raises(InputError, match=r"the trace has 40 steps, more than the history holds \(30 steps"):
        session.load(long.trace())
    with serving(str(spec)) as served:
        status, reply = served.call("/api/random", {"count": 100})
        assert status == 400 and "the history is full" in reply["error"] and reply["view"]["length"] == 30


def long_history(spec, steps: int) -> Session:
    """A session of TOGGLE whose history goes round its cycle for `steps` steps."""
    session = Session(esm.load(spec).system())
    session.random_run(2)
    session.steps = session.steps * (steps // 2)
    session.go_to(len(session.steps))
    return session


def test_the_export_is_the_trace_in_pieces(tmp_path):
    for name, text in (("toggle.esm", TOGGLE), ("timed.esm", (ROOT / "specs/biped-timed.esm").read_text())):
        (tmp_path / name).write_text(text)
        session = Session(esm.load(tmp_path / name).system())
        session.random_run(257, seed=5)
        for trace in (session.trace(), fold_ticks(session.trace())):  # a run of ticks as one step too
            assert json.loads("".join(trace_pieces(trace, per_piece=50))) == json.loads(trace.to_json())
    empty = Session(esm.load(tmp_path / "toggle.esm").system()).trace()
    assert json.loads("".join(trace_pieces(empty))) == json.loads(empty.to_json())


def watch_while(work: threading.Thread, served) -> list[float]:
    """The times /api/view takes while `work` runs (at most 100 requests)."""
    times = []
    work.start()
    while work.is_alive() and len(times) < 100:
        start = time.monotonic()
        assert served.call("/api/view")[0] == 200
        times.append(time.monotonic() - start)
        time.sleep(0.02)
    work.join(timeout=120)
    return times


def test_a_long_export_does_not_hold_the_other_requests(tmp_path):
    spec = tmp_path / "toggle.esm"
    spec.write_text(TOGGLE)
    with serving(str(spec)) as served:
        session = served.session
        long = long_history(spec, LONG)
        session.steps, session.cursor = long.steps, long.cursor
        got = {}

        def export() -> None:  # the bytes only: decoding them here would hold the server too
            request = urllib.request.Request(served.base + "/api/trace", headers={"X-Esm-Token": served.token})
            with urllib.request.urlopen(request, timeout=120) as response:
                got["status"], got["body"] = response.status, response.read()

        times = watch_while(threading.Thread(target=export), served)
        status, data = got["status"], json.loads(got["body"])
    assert status == 200 and len(data["steps"]) == LONG and data["steps"][-1]["index"] == LONG
    assert trace_from_dict(session.system, data).states[-1] == session.state
    assert len(times) >= 3 and max(times) < 1.0, times


def test_a_long_random_run_does_not_hold_the_other_requests(tmp_path):
    spec = tmp_path / "toggle.esm"
    spec.write_text(TOGGLE)
    with serving(str(spec)) as served:
        got = {}
        # The longest run: 30,000 steps took 0.2 s on a quiet machine, too short to be watched.
        count = session_module.MAX_RANDOM_STEPS
        run = threading.Thread(target=lambda: got.update(reply=served.call("/api/random", {"count": count})))
        times = watch_while(run, served)
    assert got["reply"][0] == 200 and got["reply"][1]["cursor"] == count
    assert len(times) >= 3 and max(times) < 1.0, times


@posix
def test_ctrl_c_during_a_long_figure_computation_stops_at_once():
    process, line = launch(str(ROOT / BIPED), "--gait", str(ROOT / "gaits/biped.toml"), "-q")
    url = line.split(" at ", 1)[1]
    base, token = url.split("/?token=")

    def call(path: str, body: dict | None = None) -> None:
        request = urllib.request.Request(base + path, data=None if body is None else json.dumps(body).encode(),
                                         headers={"X-Esm-Token": token, "Content-Type": "application/json"})
        try:
            urllib.request.urlopen(request, timeout=60).read()
        except OSError:  # cut by the Ctrl-C
            pass

    try:
        call("/api/random", {"count": 1500, "seed": 1})
        figure = threading.Thread(target=call, args=("/api/walk",), daemon=True)
        figure.start()  # some ten seconds of inverse kinematics
        time.sleep(1.0)
        start = time.monotonic()
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
        took = time.monotonic() - start
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == EXIT_INTERRUPTED and took < 3, (took, err)
    assert err.splitlines()[-1] == "esm: interrupted" and "Traceback" not in err


# ---------------------------------------------------------------- the page's embedded data


def test_no_string_in_the_data_can_end_or_bend_the_script_element():
    hostile = "spec<!--<script></script><!-- -->&amp;.esm"
    page = render_page({"spec": hostile, "view": {"system": "S"}, "svg": "<svg><g>x</g></svg>"})
    (block,) = re.findall(r'<script type="application/json" id="esm-data">(.*?)</script>', page, re.S)
    assert not re.search(r"<!--|<script|</script|&", block, re.I)
    assert json.loads(block)["spec"] == hostile and json.loads(block)["svg"] == "<svg><g>x</g></svg>"


# The lamp of docs/time.md, whose full history the tester exported (34.6 MB).
LAMP = ("timeunit 10 ms\nesm Lamp { activity a : {Off, On} = Off\n  events press, fade\n"
        "  actions { Off -> On : press within [2, 4] ; On -> Off : fade within [1, inf] } }\n")


def full_history_reads_back(tmp_path, spec_text: str) -> tuple[Session, int]:
    """Fill a history to its limit, export it as the page does (GET /api/trace's pieces) and read
    it back with `esm simulate --trace` and `esm diagram --trace`; the session and the file's size."""
    from esm.base import files
    from esm.cli import main

    spec = tmp_path / "spec.esm"
    spec.write_text(spec_text)
    session = Session(esm.load(spec).system())
    limit = session_module.history_limit(session.system)
    assert session.random_run(limit, seed=3) == limit  # the lamp never deadlocks
    with pytest.raises(InputError, match="the history is full"):
        session.take(0)
    exported = tmp_path / "history.json"
    exported.write_text("".join(trace_pieces(session.trace())), encoding="utf-8")
    size = exported.stat().st_size
    assert size <= files.MAX_TRACE_BYTES
    assert main(["simulate", str(spec), "--trace", str(exported), "--html", str(tmp_path / "p.html"), "-q"]) == 0
    assert main(["diagram", str(spec), "--trace", str(exported), "-o", str(tmp_path / "d.dot"), "-q"]) == 0
    return session, size


def test_a_full_history_is_a_trace_file_every_trace_option_reads(monkeypatch, tmp_path):
    """A full history exported (34.6 MB for the lamp) was refused by every `--trace`: "the limit
    is 16777216". Trace files have a limit of their own, and the history holds no more steps than
    fit in it (here the limit is made small: 60 kB, whose history is a few hundred steps)."""
    from esm.base import files

    monkeypatch.setattr(files, "MAX_TRACE_BYTES", 60_000)
    session, size = full_history_reads_back(tmp_path, LAMP)
    assert 50 < len(session.steps) < 200 and size > 0.3 * files.MAX_TRACE_BYTES
    with pytest.raises(InputError, match="the random run stopped after 0 steps: the history is full: .* "
                                         "steps, the most whose exported trace stays within the 60,000 "
                                         "bytes a trace file may have"):
        session.random_run(1)


@pytest.mark.skipif(not os.environ.get("ESM_HEAVY"), reason="a history of 100,000 steps: ESM_HEAVY=1")
def test_a_history_of_100000_steps_reads_back(tmp_path):
    session, size = full_history_reads_back(tmp_path, LAMP)
    assert len(session.steps) == session_module.MAX_HISTORY and size > 16 * 2**20


@pytest.mark.parametrize("spec", sorted(p.name for p in (ROOT / "specs").glob("*.esm")))
def test_no_exported_step_is_longer_than_its_bound(spec):
    """The bound the history's length is sized by holds for every step of a random run (every
    spec of the repository keeps the history's 100,000 steps)."""
    from esm.simulate.tracefile import step_bytes_bound

    loaded = esm.load(ROOT / "specs" / spec)
    for name in loaded.systems:
        session = Session(loaded.system(name))
        try:
            session.random_run(300, seed=7)
        except InputError:
            pass
        bound = step_bytes_bound(session.system)
        lines = "".join(trace_pieces(session.trace())).split("\n")
        assert max(len(line.encode()) for line in lines) <= bound
        assert session_module.history_limit(session.system) == session_module.MAX_HISTORY
