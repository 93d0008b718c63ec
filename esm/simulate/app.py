"""The simulator's web app: one page and a small JSON API over a Session, with Starlette.

Who may use it (the server listens on 127.0.0.1 only, but every user and every web page the
browser opens can reach that too):
- the session's secret token: in the page's URL (`?token=…`) for the page alone; the page's
  answer sets it as a cookie (HttpOnly, SameSite=Strict, named by the port), and every other
  request carries that cookie or an `X-Esm-Token` header — a token in the query string of any
  other request, a POST above all, is refused;
- the Host header must be 127.0.0.1 or localhost at the server's own port (DNS rebinding: a
  page elsewhere reaching the server through a name pointed at 127.0.0.1), and an `Origin`, where
  the browser sends one, that very address (another site's page posting to the server);
- a request body is at most MAX_BODY bytes of UTF-8 JSON (an object); anything else is 400 (or
  413) with a one-line reason, never an internal error.
Refusals are 403 with the reason. The long work (a random run of 10⁵ steps, the figure's inverse
kinematics, replaying a loaded trace, reading the spec again, writing the exported trace) never
holds the event loop: the page and Ctrl-C are answered meanwhile.

The page is one HTML document with its style and script inlined (esm.simulate.page), so there is
no other file to fetch and nothing to build.
"""
from __future__ import annotations

import asyncio
import json
import os
import re
import reprlib
import secrets
import sys
import threading
import time
from typing import Any, Callable, TextIO, TypeVar
from urllib.parse import parse_qs, quote

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response, StreamingResponse
from starlette.routing import Route

from ..base.errors import EsmError, InputError, SpecError
from ..base.nesting import offset_pos, too_deep
from ..check.trace import Trace, trace_from_dict
from .figure import history_of
from .page import render_page
from .session import Session
from .tracefile import trace_pieces

__all__ = ["make_app", "new_token", "cookie_name", "TOKEN_HEADER", "MAX_BODY"]

TOKEN_HEADER = "X-Esm-Token"
LOOPBACK_HOSTS = ("127.0.0.1", "localhost")
MAX_BODY = 16 * 1024 * 1024  # a loaded trace of some 20,000 steps; a longer one loads with --trace
SLICE_SECONDS = 0.05  # a random run gives the event loop a turn this often

T = TypeVar("T")
_SHORT = reprlib.Repr()  # a bad value in a message: its start, however long or deep it is
_SHORT.maxstring = _SHORT.maxlong = _SHORT.maxother = 40
_JSON_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')  # strings (brackets in them do not count), brackets
_MAX_DIGITS = sys.get_int_max_str_digits() if hasattr(sys, "get_int_max_str_digits") else 4300
_LONG_INTEGER = re.compile(r"\d{%d,}" % (_MAX_DIGITS + 1))


def new_token() -> str:
    """A secret for the page's URL: 128 random bits, URL-safe."""
    return secrets.token_urlsafe(16)


def cookie_name(port: int) -> str:
    """The token's cookie: one per port, as cookies are shared by every port of a host."""
    return f"esm-simulate-{port}"


class _Refused(Exception):
    """A request answered with `status` and a one-line reason."""

    def __init__(self, status: int, reason: str):
        super().__init__(reason)
        self.status = status


Reload = Callable[[Session], tuple[Session, dict[str, Any], str | None]]


def make_app(session: Session, token: str, extras: dict[str, Any] | None = None,
             walk: Callable[[Trace], dict[str, Any]] | None = None,
             reload: Reload | None = None, log: TextIO | None = None):
    """The ASGI app driving `session`. `extras` go into the page's data (the spec's file name,
    the diagram); `walk`, given a gait, computes the figure's poses for the history; `reload`
    reads the spec again and gives the new session (the history replayed where it still is a
    path), the new extras and a note for the user — or raises the spec's errors."""
    log = log if log is not None else sys.stderr
    data = dict(extras or {}, mode="server", gait=walk is not None, reload=reload is not None,
                max_body=MAX_BODY)
    current = {"session": session}
    changing = asyncio.Lock()  # one change of the session at a time (a long one holds the others)

    def say(text: str) -> None:
        print(text, file=log, flush=True)

    async def page(request: Request) -> Response:
        response = HTMLResponse(render_page(dict(data, view=current["session"].view())),
                                headers={"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"})
        response.set_cookie(cookie_name(request.scope["server"][1]), token, path="/",
                            httponly=True, samesite="strict")
        return response

    def refusal(exc: EsmError) -> Response:
        """An error of the user's request: on the terminal and in the page, with the view."""
        text = exc.render() if isinstance(exc, SpecError) else str(exc)
        say(text if isinstance(exc, SpecError) else f"esm simulate: {exc}")
        return JSONResponse({"error": text, "view": current["session"].view()}, status_code=400)

    def act(change: Callable[[Session, dict[str, Any]], Any]) -> Callable:
        async def endpoint(request: Request) -> Response:
            body = await _body(request)
            async with changing:
                session = current["session"]
                if "cursor" in body and body["cursor"] != session.cursor:
                    return JSONResponse({"error": "the page was out of date: it shows the session as "
                                                  "it is now", "view": session.view()}, status_code=409)
                try:
                    done = change(session, body)
                    if asyncio.iscoroutine(done):
                        await done
                except EsmError as exc:
                    return refusal(exc)
                return JSONResponse(session.view())
        return endpoint

    async def random_run(session: Session, body: dict[str, Any]) -> None:
        deadline = time.monotonic() + SLICE_SECONDS
        for _ in session.random_steps(_int(body, "count"), _seed(body)):
            if time.monotonic() > deadline:
                await asyncio.sleep(0)
                deadline = time.monotonic() + SLICE_SECONDS

    async def load(session: Session, body: dict[str, Any]) -> None:
        name = str(body.get("name") or "<trace>")[:200]
        text = body.get("text")
        if "trace" in body:
            raw = body["trace"]
        elif isinstance(text, str):
            try:
                raw = _parse_json(text.encode(), name)
            except _Refused as bad:  # the user's file: said on the terminal too
                raise InputError(str(bad)) from None
        else:
            raise InputError("`text` must be the trace file's text")
        trace = await _in_thread(lambda: trace_from_dict(session.system, raw, name,
                                                         text if isinstance(text, str) else None))
        session.load(trace)

    async def reread(request: Request) -> Response:
        if reload is None:
            return JSONResponse({"error": "this session cannot reload its spec"}, status_code=404)
        await _body(request)
        async with changing:
            try:
                new, new_extras, note = await _in_thread(lambda: reload(current["session"]))
            except EsmError as exc:
                return refusal(exc)
            current["session"] = new
            data.update(new_extras)
            if note:
                say(f"esm simulate: {note}")
            return JSONResponse(dict(new_extras, view=new.view(), note=note))

    async def view(request: Request) -> Response:
        return JSONResponse(current["session"].view())

    async def trace(request: Request) -> Response:
        session = current["session"]
        # The history as it is now; written piece by piece in a worker thread (a sync iterator).
        pieces = trace_pieces(session.trace())
        name = f"{session.system.name}-trace.json"
        fallback = name.encode("ascii", "replace").decode().replace("?", "_").replace('"', "_")
        return StreamingResponse(pieces, media_type="application/json", headers={
            "Content-Disposition": f"attachment; filename=\"{fallback}\"; filename*=UTF-8''{quote(name)}",
            "Cache-Control": "no-store"})

    async def poses(request: Request) -> Response:
        if walk is None:
            return JSONResponse({"error": "no gait: start `esm simulate` with --gait"}, status_code=404)
        history = history_of(current["session"])  # taken now: the session may move meanwhile
        try:
            # The inverse kinematics takes a while: the other clicks go on, and Ctrl-C too.
            return JSONResponse(await _in_thread(lambda: walk(history)))
        except EsmError as exc:
            return JSONResponse({"error": str(exc)}, status_code=400)

    routes = [
        Route("/", page),
        Route("/api/view", view),
        Route("/api/trace", trace),
        Route("/api/walk", poses),
        Route("/api/step", act(lambda s, b: s.take(_int(b, "index"))), methods=["POST"]),
        Route("/api/goto", act(lambda s, b: s.go_to(_int(b, "to"))), methods=["POST"]),
        Route("/api/back", act(lambda s, b: s.back()), methods=["POST"]),
        Route("/api/forward", act(lambda s, b: s.forward()), methods=["POST"]),
        Route("/api/reset", act(lambda s, b: s.reset()), methods=["POST"]),
        Route("/api/random", act(random_run), methods=["POST"]),
        Route("/api/load", act(load), methods=["POST"]),
        Route("/api/reload", reread, methods=["POST"]),
    ]
    app = Starlette(routes=routes, exception_handlers={
        _Refused: lambda request, exc: _answer(request.scope, exc.status, str(exc))})
    return _Guard(app, token, say)


class _Guard:
    """ASGI middleware: the checks of the module's docstring before the app, and the app's own
    failures as one line (a bug: 500) instead of a traceback."""

    def __init__(self, app, token: str, say: Callable[[str], None]):
        self.app, self.token, self.say = app, token, say

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def sending(message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            self._check(scope)
            await self.app(scope, receive, sending)
        except _Refused as refused:
            if not started:
                await _answer(scope, refused.status, str(refused))(scope, receive, send)
        except Exception as exc:
            if os.environ.get("ESM_DEBUG"):
                raise
            self.say(f"esm simulate: internal error: {type(exc).__name__}: {exc} (a bug in esm, not in "
                     "your input; run again with ESM_DEBUG=1 for the traceback and report it)")
            if not started:
                await _answer(scope, 500, "internal error (see the terminal)")(scope, receive, send)

    def _check(self, scope) -> None:
        """Raise _Refused unless the request names this server and carries its token."""
        headers: dict[str, str] = {}
        for key, value in scope["headers"]:
            headers.setdefault(key.decode("latin-1").lower(), value.decode("latin-1"))
        port = scope["server"][1] if scope.get("server") else None
        here = [f"{host}:{port}" for host in LOOPBACK_HOSTS]
        host = headers.get("host", "")
        if host not in here:
            raise _Refused(403, f"the Host header {host[:80]!r} is refused: this esm simulate session "
                                f"answers only to {' or '.join(here)} (protection against DNS "
                                "rebinding); open the URL it printed")
        origin = headers.get("origin")
        if origin is not None and origin != f"http://{host}":
            raise _Refused(403, f"a request from the page of another site ({origin[:80]!r}) is refused: "
                                "only the simulator's own page may use it")
        if not self._has_token(headers, scope, port):
            raise _Refused(403, "this esm simulate session needs the token of the URL it printed"
                                + self._query_hint(scope))
        length = headers.get("content-length", "0")
        if not length.isdigit() or int(length) > MAX_BODY:
            raise _Refused(413, f"a request body is at most {MAX_BODY // 2**20} MiB")

    def _has_token(self, headers: dict[str, str], scope, port) -> bool:
        """The token of the header, else the cookie, else (for the page only) the query string."""
        given = headers.get(TOKEN_HEADER.lower())
        if given is None:
            given = _cookie(headers.get("cookie", ""), cookie_name(port))
        if given is None and scope["method"] == "GET" and scope["path"] == "/":
            given = _query_token(scope)
        return given is not None and secrets.compare_digest(given.encode(), self.token.encode())

    @staticmethod
    def _query_hint(scope) -> str:
        if scope["path"] != "/" and _query_token(scope) is not None:
            return (f" (in the `{TOKEN_HEADER}` header or the page's cookie: a token in the query "
                    "string opens the page, nothing else)")
        return ""


def _query_token(scope) -> str | None:
    found = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token")
    return found[0] if found else None


def _cookie(header: str, name: str) -> str | None:
    """The value of cookie `name` in a Cookie header (None: not there)."""
    for part in header.split(";"):
        key, _, value = part.strip().partition("=")
        if key == name:
            return value
    return None


def _answer(scope, status: int, reason: str) -> Response:
    """A refusal: JSON for the API (the page shows its `error`), text for the page."""
    if scope["path"].startswith("/api/"):
        return JSONResponse({"error": reason}, status_code=status)
    return PlainTextResponse(f"{status} {'forbidden' if status == 403 else 'refused'}: {reason}\n",
                             status_code=status)


async def _in_thread(work: Callable[[], T]) -> T:
    """`work()` in a thread of its own, awaited: the event loop serves meanwhile, and the thread
    is a daemon, so that Ctrl-C does not wait for it."""
    loop = asyncio.get_running_loop()
    future: asyncio.Future = loop.create_future()

    def settle(result: Any, error: BaseException | None) -> None:
        if not future.done():
            future.set_exception(error) if error is not None else future.set_result(result)

    def run() -> None:
        try:
            outcome: tuple[Any, BaseException | None] = (work(), None)
        except BaseException as exc:  # handed to the awaiting request, which says what it was
            outcome = (None, exc)
        try:
            loop.call_soon_threadsafe(settle, *outcome)
        except RuntimeError:  # the server has stopped meanwhile: nobody waits for it
            pass

    threading.Thread(target=run, name="esm simulate work", daemon=True).start()
    return await future


async def _body(request: Request) -> dict[str, Any]:
    """The request's JSON object: MAX_BODY bytes at most (a body longer than its Content-Length
    said too), UTF-8; no body is no fields (`curl -X POST`)."""
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY:
            raise _Refused(413, f"a request body is at most {MAX_BODY // 2**20} MiB")
        chunks.append(chunk)
    raw = b"".join(chunks)
    if not raw.strip():
        return {}
    body = _parse_json(raw, "the request")
    if not isinstance(body, dict):
        raise _Refused(400, f"the request must be a JSON object, not {type(body).__name__}")
    return body


def _parse_json(raw: bytes, what: str) -> Any:
    """JSON from bytes, each way of being malformed a 400 with its reason (and its place)."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _Refused(400, f"{what} is not UTF-8 text (byte {exc.start + 1})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise _Refused(400, f"{what}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from None
    except RecursionError:  # json recurses once per level and does not say where
        raise _Refused(400, f"{_at(what, text, too_deep(text, _JSON_TOKENS, 0))}: arrays or objects "
                            "nested too deep to read (here is the deepest)") from None
    except ValueError:  # an integer of more digits than Python converts
        long = _LONG_INTEGER.search(text)
        digits = f"{len(long.group()):,} digits" if long else "too many digits"
        raise _Refused(400, f"{_at(what, text, long and offset_pos(text, long.start()))}: an integer "
                            f"of {digits}, more than the {_MAX_DIGITS:,} a number may have") from None


def _at(what: str, text: str, pos) -> str:
    return f"{what}:{pos.line}:{pos.column}" if pos else what


def _int(body: dict[str, Any], key: str) -> int:
    if key not in body:
        raise InputError(f"the request has no `{key}`: it needs `{key}`, a whole number from "
                         f"{-2**63} to {2**63 - 1}")
    value = body[key]
    if not isinstance(value, int) or isinstance(value, bool) or not -2**63 <= value < 2**63:
        raise InputError(f"`{key}` must be a whole number from {-2**63} to {2**63 - 1}, "
                         f"not {_SHORT.repr(value)}")
    return value


def _seed(body: dict[str, Any]) -> int | None:
    return None if body.get("seed") is None else _int(body, "seed")
