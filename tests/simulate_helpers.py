"""Helpers for the simulator's tests: a server for a session in a thread, and plain HTTP calls."""
from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import esm
from esm.simulate.app import TOKEN_HEADER, make_app, new_token
from esm.simulate.picture import machines_picture
from esm.simulate.server import bind, make_server
from esm.simulate.session import Session

ROOT = Path(__file__).resolve().parent.parent


class Served:
    """A running simulator: its base URL, token, session, and what it printed on its log."""

    def __init__(self, base: str, token: str, session: Session, log: list[str]):
        self.base, self.token, self.session, self.log = base, token, session, log

    @property
    def url(self) -> str:
        return f"{self.base}/?token={self.token}"

    @property
    def port(self) -> int:
        return int(self.base.rsplit(":", 1)[1])

    def call(self, path: str, body: dict | bytes | None = None, token: str | None = "",
             headers: dict[str, str] | None = None) -> tuple[int, Any]:
        """A request to the API (POST with `body`, JSON or bytes as they are, else GET); the
        status and the decoded JSON (the text where it is not JSON)."""
        headers = dict({"Content-Type": "application/json"}, **(headers or {}))
        if token is not None:
            headers[TOKEN_HEADER] = token or self.token
        data = body if isinstance(body, bytes) else json.dumps(body).encode() if body is not None else None
        request = urllib.request.Request(self.base + path, data=data, headers=headers)
        try:
            with urllib.request.urlopen(request, timeout=30) as response:
                text = response.read().decode()
                status = response.status
        except urllib.error.HTTPError as exc:
            text, status = exc.read().decode(), exc.code
        try:
            return status, json.loads(text)
        except json.JSONDecodeError:
            return status, text

    def raw(self, request: bytes, timeout: float = 10) -> bytes:
        """Send `request` as it is on a connection of its own; the whole reply."""
        with socket.create_connection(("127.0.0.1", self.port), timeout=timeout) as conn:
            conn.sendall(request)
            reply = b""
            while chunk := conn.recv(65536):
                reply += chunk
        return reply


class _Log:
    def __init__(self, lines: list[str]):
        self.lines = lines

    def write(self, text: str) -> None:
        if text.strip():
            self.lines.append(text)

    def flush(self) -> None:
        pass


@contextmanager
def serving(spec: str, system: str | None = None, trace=None, walk=None, reload=None,
            **server: Any) -> Iterator[Served]:
    """Serve a session of `spec` (a path under the repository) in a thread, for the test's time
    (`server`: make_server's options)."""
    sys_ = esm.load(ROOT / spec).system(system)
    session = Session(sys_, trace(sys_) if callable(trace) else trace)
    token = new_token()
    log: list[str] = []
    app = make_app(session, token, {"spec": spec, "svg": machines_picture(sys_)}, walk, reload, _Log(log))
    sock = bind(None)
    port = sock.getsockname()[1]
    server = make_server(app, _Log(log), **server)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.02)
    try:
        yield Served(f"http://127.0.0.1:{port}", token, session, log)
    finally:
        server.should_exit = server.force_exit = True
        thread.join(timeout=10)
        sock.close()


def launch(*args: str, stderr: Any = subprocess.PIPE, nofile: int | None = None) -> tuple[subprocess.Popen, str]:
    """`esm simulate ARGS` in a process of its own, as from a terminal; the process and the URL
    it printed. `nofile`: its limit of open files (`ulimit -n`)."""
    def as_from_a_terminal() -> None:
        # A background job of a non-interactive shell starts with SIGINT ignored, and uvicorn
        # then re-raises an ignored signal: run the server as from a terminal, whoever runs the tests.
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if nofile is not None:
            import resource

            resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, resource.getrlimit(resource.RLIMIT_NOFILE)[1]))

    process = subprocess.Popen([sys.executable, "-m", "esm", "simulate", *args], stdout=subprocess.PIPE,
                               stderr=stderr, text=True, preexec_fn=as_from_a_terminal)
    return process, process.stdout.readline().strip()
