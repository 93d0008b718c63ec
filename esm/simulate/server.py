"""Serving the simulator: a socket on 127.0.0.1 (a free port unless one is asked for) and
uvicorn running the app on it until Ctrl-C.

The server is for one user's browser, which opens a few connections and sends each request at
once; anything else connecting is treated as noise that must neither lock that user out nor
fill the terminal:
- a connection that is not being answered (no request yet, a request head still arriving, or
  idle after an answer) is closed after HEADER_SECONDS;
- at most `connection_limit()` connections are open at once: one more closes the oldest
  connection that is not being answered (a request being answered is never cut), so a new
  connection — the user's — always gets its turn;
- such closings, and the event loop's own errors, are said once on the terminal, not per
  connection.
uvicorn's own options cover the rest: a request head growing past 16 KiB unfinished is 400
(h11), 5 s keep-alive; its `limit_concurrency` is not used, as it counts the idle connections
too and would answer the user 503 while they are open.
"""
from __future__ import annotations

import asyncio
import errno
import logging
import socket
import sys
from typing import Callable, TextIO

from ..base.errors import InputError

__all__ = ["bind", "make_server", "serve", "connection_limit", "HEADER_SECONDS", "MAX_CONNECTIONS"]

HOST = "127.0.0.1"  # loopback only: the simulator is for the user at this machine
HEADER_SECONDS = 10.0  # a browser sends its request at once: ten seconds of nothing is not a browser
MAX_CONNECTIONS = 256  # a browser opens six per server; the rest of the descriptors stay free
MAX_HEAD_BYTES = 16 * 1024  # a request line and headers; h11's default, said here
BACKLOG = 1024  # connections the system queues before they are accepted: a burst must not fill it


def bind(port: int | None) -> socket.socket:
    """A listening socket on 127.0.0.1:`port` (0 or None: a free port the system picks). A port
    in use, or one that needs privileges, is an InputError naming it."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        sock.bind((HOST, port or 0))
        sock.listen(BACKLOG)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise InputError(f"--port {port}: port {port} on {HOST} is already in use; choose another "
                             "with --port, or leave --port out for a free one") from None
        if exc.errno == errno.EACCES:
            raise InputError(f"--port {port}: not allowed to listen on port {port} (ports below 1024 "
                             "need privileges); choose one above 1023") from None
        raise InputError(f"--port {port}: cannot listen on {HOST}:{port}: {exc.strerror}") from None
    return sock


def connection_limit() -> int:
    """How many connections may be open at once: MAX_CONNECTIONS, or half the process's file
    descriptors where they are fewer (`ulimit -n`), so that accepting never runs out of them."""
    try:
        import resource
    except ImportError:  # not POSIX
        return MAX_CONNECTIONS
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    return MAX_CONNECTIONS if soft == resource.RLIM_INFINITY else max(4, min(MAX_CONNECTIONS, soft // 2))


class _Once:
    """Print each distinct message once on `log` (the terminal): noise from elsewhere is said,
    not repeated."""

    def __init__(self, log: TextIO | None):
        self.log, self.said = log, set()

    def __call__(self, text: str) -> None:
        if text in self.said:
            return
        self.said.add(text)
        print(f"esm simulate: {text}", file=self.log if self.log is not None else sys.stderr, flush=True)


def _protocol(limit: int, header_seconds: float, say: _Once):
    """uvicorn's h11 protocol with the connection bounds of the module's docstring."""
    from uvicorn.protocols.http.h11_impl import H11Protocol

    # The open connections not being answered, oldest first (a dict keeps insertion order).
    idle: dict[H11Protocol, asyncio.TimerHandle] = {}
    live: set[H11Protocol] = set()

    class BoundedH11(H11Protocol):
        def connection_made(self, transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            live.add(self)
            self._note_idle()
            if len(live) > limit:
                oldest = next(iter(idle))
                say(f"more than {limit} connections are open at once: the oldest ones that send no "
                    "request are closed (said once; is another program connecting to this port?)")
                oldest._drop()

        def connection_lost(self, exc) -> None:
            self._forget()
            super().connection_lost(exc)

        def data_received(self, data: bytes) -> None:
            super().data_received(data)
            self._note_idle()

        def on_response_complete(self) -> None:
            super().on_response_complete()
            self._note_idle()

        def _note_idle(self) -> None:
            """Start the clock when nothing is being answered on this connection, stop it else."""
            busy = self.cycle is not None and not self.cycle.response_complete
            if busy or self.transport.is_closing():
                self._stop_clock()
            elif self not in idle:
                idle[self] = self.loop.call_later(header_seconds, self._too_slow)

        def _too_slow(self) -> None:
            if self in idle:
                say(f"a connection sent no complete request for {header_seconds:g} s and was closed "
                    "(said once; is another program connecting to this port?)")
                self._drop()

        def _drop(self) -> None:
            self._forget()
            self.transport.abort()

        def _forget(self) -> None:
            live.discard(self)
            self._stop_clock()

        def _stop_clock(self) -> None:
            timer = idle.pop(self, None)
            if timer is not None:
                timer.cancel()

    return BoundedH11


class _OnceHandler(logging.Handler):
    """uvicorn's log through _Once: its errors said once each; a request cut by Ctrl-C (cancelled)
    is no error at all."""

    esm = True  # this module's, to be replaced by the next server's

    def __init__(self, say: _Once):
        super().__init__(logging.ERROR)
        self.say = say

    def emit(self, record: logging.LogRecord) -> None:
        error = record.exc_info[1] if record.exc_info else None
        if isinstance(error, (asyncio.CancelledError, KeyboardInterrupt)):
            return
        text = record.getMessage().strip()
        self.say(text if error is None else f"{text}: {type(error).__name__}: {error}")


def _quiet_logging(say: _Once) -> None:
    """Route uvicorn's log (errors only: its warnings are about other programs' bad requests)
    through `say`, replacing what an earlier server of this process set."""
    for name in ("uvicorn", "uvicorn.error", "uvicorn.access"):
        logger = logging.getLogger(name)
        logger.handlers = [h for h in logger.handlers if not getattr(h, "esm", False)]
        logger.propagate = False
        logger.setLevel(logging.ERROR)
    logging.getLogger("uvicorn.error").addHandler(_OnceHandler(say))


def make_server(app, log: TextIO | None = None, ready: Callable[[], None] | None = None,
                header_seconds: float = HEADER_SECONDS, limit: int | None = None):
    """A uvicorn server for `app` with the bounds of the module's docstring: errors only, each
    said once on `log` (default stderr), no access log (the terminal shows the URL and the
    user's errors, not every click); `ready` is called once it listens. Its first Ctrl-C (or
    SIGTERM) stops it at once: the requests in flight are cut, a figure being computed too."""
    import uvicorn

    say = _Once(log)
    _quiet_logging(say)
    config = uvicorn.Config(app, log_level="error", log_config=None, access_log=False, lifespan="off",
                            http=_protocol(limit or connection_limit(), header_seconds, say),
                            backlog=BACKLOG, timeout_keep_alive=5, proxy_headers=False,
                            h11_max_incomplete_event_size=MAX_HEAD_BYTES)

    class Server(uvicorn.Server):
        async def startup(self, sockets=None) -> None:
            # The event loop's errors (an `accept` out of file descriptors, say, which asyncio
            # would log with its traceback on every retry) said once too.
            asyncio.get_running_loop().set_exception_handler(lambda loop, context: say(_loop_error(context)))
            await super().startup(sockets=sockets)
            if self.started and ready is not None:
                ready()

        def handle_exit(self, sig, frame) -> None:
            super().handle_exit(sig, frame)
            self.force_exit = True  # no waiting for requests in flight: Ctrl-C means now

    return Server(config)


def _loop_error(context: dict) -> str:
    """The event loop's error as one line: its message and the exception's."""
    error = context.get("exception")
    message = str(context.get("message") or "error in the event loop")
    return message if error is None else f"{message}: {error}"


def serve(app, sock: socket.socket, ready: Callable[[], None] | None = None,
          log: TextIO | None = None) -> None:
    """Run `app` on `sock` until Ctrl-C or SIGTERM. uvicorn handles those signals itself: it
    stops (at once, see make_server), then raises the signal again, so that the command ends as
    every esm command does on Ctrl-C (exit 130)."""
    server = make_server(app, log, ready)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
