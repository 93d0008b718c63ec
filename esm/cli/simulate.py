"""`esm simulate SPEC`: step through a system's product in a browser.

Exit codes: 0 the server was stopped normally (or --html was written); 2 bad input (a spec with
errors, a trace of another system, a port in use); 3 --html on a product above its size limit;
130 Ctrl-C, SIGTERM or SIGHUP (at once, even in the middle of a figure).
"""
from __future__ import annotations

import argparse
import sys

from .check import _positive  # the same whole-number option parsing as --max-states
from .exits import EXIT_OK


def register(sub) -> None:
    p = sub.add_parser("simulate", help="step through the product in a browser (a local page)",
                       description="Serve a page on 127.0.0.1 that shows the machines diagram, the "
                                   "state, the enabled steps and the history: click a step to take "
                                   "it, go back, replay a counterexample, watch the figure walk. "
                                   "The URL (with its secret token) is printed; Ctrl-C stops.")
    p.add_argument("spec", metavar="SPEC", help="the .esm spec (or a .dve model, imported as `esm import` does)")
    p.add_argument("--system", metavar="NAME", help="the system to simulate (default: the file's last system)")
    p.add_argument("--gait", metavar="GAIT.toml", help="also show the stick figure walking with this gait")
    p.add_argument("--trace", metavar="TRACE.json",
                   help="start with this trace loaded (e.g. a counterexample from `esm check --trace-out`)")
    p.add_argument("--port", type=_port, metavar="N", help="listen on this port (default: a free one)")
    p.add_argument("--html", metavar="OUT.html",
                   help="write one self-contained page with the reachable product embedded, and no server")
    p.add_argument("-q", "--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def _port(text: str) -> int:
    value = _positive(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"a port is between 1 and 65535, not {value}")
    return value


def run(args: argparse.Namespace) -> int:
    from ..api import load
    from ..base.errors import InputError
    from ..base.files import check_outputs
    from ..check.trace import load_trace

    check_outputs([("--html", args.html)], [("the spec", args.spec), ("--gait", args.gait),
                                            ("--trace", args.trace)])
    if args.html and args.port is not None:
        raise InputError("--html writes a page that needs no server: leave out --port")
    spec = load(args.spec)
    if not args.quiet:
        for w in spec.warnings:
            print(w.render(spec.source), file=sys.stderr)
    system = spec.system(args.system)
    gait = None
    if args.gait:
        from ..motion.gaitfile import bind_gait, load_gait

        gait = load_gait(args.gait)
        bind_gait(gait, system)
    trace = load_trace(args.trace, system, spec.systems) if args.trace else None
    if args.html:
        from ..simulate.offline import write_page

        if gait is not None and not args.quiet:
            print("esm: warning: --gait: a page written by --html has no figure (its poses come "
                  "from the server's inverse kinematics); the gait was checked, not used", file=sys.stderr)

        states = write_page(args.html, system, args.spec, trace)
        print(f"wrote {args.html}: system {system.name}, {states} reachable states embedded")
        return EXIT_OK
    return _serve(args, spec.filename, system, gait, trace)


def _serve(args: argparse.Namespace, filename: str, system, gait, trace) -> int:
    from ..base.errors import InputError
    from ..simulate.app import make_app, new_token
    from ..simulate.figure import walker
    from ..simulate.picture import machines_picture
    from ..simulate.server import bind, serve
    from ..simulate.session import Session

    sock = bind(args.port)  # before anything slow, so that a port in use is said at once
    session = Session(system, trace)
    token = new_token()
    extras = {"spec": filename, "svg": machines_picture(system)}

    def reload(old: Session):
        """The spec read again; the history replayed on it where it still is a path."""
        from ..api import load
        from ..check.trace import Trace, trace_from_dict

        new_system = load(args.spec).system(args.system)
        if gait is not None:
            from ..motion.gaitfile import bind_gait

            bind_gait(gait, new_system)
        note = None
        try:
            history = trace_from_dict(new_system, Trace(old.system, old.initial, old.steps, None,
                                                           old.violation, old.loop_start).to_dict())
            new = Session(new_system, history)
            new.go_to(old.cursor)
        except InputError:
            new = Session(new_system)
            note = (f"reloaded {filename}: the history is not a path of the edited spec, so the "
                    "simulation starts again from the initial state")
        return new, {"spec": filename, "svg": machines_picture(new_system)}, note

    app = make_app(session, token, extras, walker(gait) if gait is not None else None, reload)
    host, port = sock.getsockname()[:2]
    url = f"http://{host}:{port}/?token={token}"

    def ready() -> None:
        print(f"esm simulate: system {system.name} at {url}", flush=True)
        print("esm simulate: open that address in a browser; Ctrl-C stops", file=sys.stderr, flush=True)

    serve(app, sock, ready)
    return EXIT_OK
