"""`esm synthesize FILE -o OUT.esm`: the supremal controllable nonblocking supervisor of a plant."""
from __future__ import annotations

import argparse
import json
import sys

from ..check.reference import DEFAULT_MAX_MEMORY, format_bytes
from ..check.report import limit_text
from ..check.verdicts import NO_COUNT
from .check import _positive, _progress_line, _size
from .exits import EXIT_LIMIT, EXIT_OK, EXIT_VIOLATION


def register(sub) -> None:
    p = sub.add_parser("synthesize", help="derive the most permissive supervisor of a plant",
                       description="Compute the supremal controllable, nonblocking supervisor of a plant "
                                   "(the system's sync events; `uncontrollable` ones cannot be prevented) "
                                   "for its invariants, and write it as machine `Supervisor` after the "
                                   "plant's text, with `system Controlled = … || Supervisor`.")
    p.add_argument("file", metavar="FILE", help="the .esm plant (or a .dve model, imported as `esm import` does)")
    p.add_argument("--system", metavar="NAME", help="the plant (default: the file's last system)")
    p.add_argument("--property", action="append", dest="properties", metavar="NAME",
                   help="an invariant to enforce (repeatable; default: every `always` and `never`)")
    p.add_argument("--marked", metavar="FORMULA",
                   help="the marked states (a state formula); the supervisor keeps one reachable from "
                        "every state (default: the initial state)")
    p.add_argument("--reduce", action="store_true",
                   help="write a smaller supervisor with the same closed loop: state-minimised, then "
                        "reduced (Su and Wonham: states that never disagree on what to allow are merged)")
    p.add_argument("-o", "--output", metavar="OUT.esm", help="where to write plant + supervisor")
    p.add_argument("--max-states", type=_positive, default=None, metavar="N",
                   help="stop exploring the plant after N states (exit 3)")
    p.add_argument("--max-memory", type=_size, default=DEFAULT_MAX_MEMORY, metavar="SIZE",
                   help=f"bound the plant's exploration (default: {format_bytes(DEFAULT_MAX_MEMORY)})")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--trace-out", metavar="FILE",
                   help="when no supervisor exists, write the uncontrollable path to a forbidden state (JSON)")
    p.add_argument("-q", "--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """`esm synthesize`; running out of memory is a limit reached (exit 3), as for `esm check`."""
    try:
        return _synthesize(args)
    except MemoryError:
        print("esm: error: out of memory while synthesising; lower --max-memory (or --max-states) "
              "to stop in time with the statistics so far", file=sys.stderr)
        return EXIT_LIMIT


def _synthesize(args: argparse.Namespace) -> int:
    from ..api import load
    from ..base.files import atomic_output, check_outputs
    from ..base.progress import Progress
    from ..synthesis import PlantLimit

    check_outputs([("-o", args.output), ("--trace-out", args.trace_out)], [("the plant", args.file)])
    spec = load(args.file)
    system = spec.system(args.system)
    latest: list = []
    progress = Progress(lambda: "plant " + _progress_line(latest[-1]) if latest else "exploring the plant…",
                        enabled=not args.quiet)

    def on_progress(ex) -> None:
        latest[:] = [ex]
        progress.tick()

    try:
        result = spec.synthesize(args.system, properties=args.properties, marked=args.marked,
                                 reduce=args.reduce, max_states=args.max_states or NO_COUNT,
                                 max_memory=args.max_memory, on_progress=on_progress)
    except PlantLimit as limit:
        progress.done()
        ex = limit.exploration
        message = "plant: " + limit_text(ex)
        if args.json:
            print(json.dumps({"system": system.name, "limit": ex.limit, "plant_states": ex.states,
                              "plant_transitions": ex.transitions, "complete": False}, indent=2))
        print(f"esm: {message}; {_progress_line(ex)[2:]}", file=sys.stderr)
        return EXIT_LIMIT
    progress.done()
    if not args.quiet:
        for w in [*spec.warnings, *result.warnings]:
            print(w.render(spec.source), file=sys.stderr)
    if result.text is not None and args.output:
        with atomic_output(args.output) as out:
            out.write(result.text)
    if result.counterexample is not None and args.trace_out:
        with atomic_output(args.trace_out) as out:
            out.write(result.counterexample.to_json() + "\n")
    elif args.trace_out and not args.quiet:
        print(f"esm: a supervisor exists, so {args.trace_out} was not written", file=sys.stderr)
    print(json.dumps(result.as_dict(), indent=2) if args.json else report(result, args.output))
    if result.empty:
        return EXIT_VIOLATION
    if result.limit is not None:
        return EXIT_LIMIT
    return EXIT_OK if result.ok else EXIT_VIOLATION


def report(result, output: str | None) -> str:
    """The text report: the plant, the supervisor's size, the verification, or the path."""
    from ..base.text import count
    from ..check.report import format_trace

    d = result.as_dict()
    lines = [f"plant {d['system']}: {count(d['plant_states'], 'state')}, "
             f"{count(d['plant_transitions'], 'transition')}; events: "
             f"{len(d['controllable'])} controllable, {len(d['uncontrollable'])} uncontrollable "
             f"({', '.join(d['uncontrollable']) or 'none'})",
             f"  specification     {', '.join(d['properties']) or 'none (nonblocking only)'}"
             + (f" (not synthesised for: {', '.join(d['not_invariants'])}: not invariants)"
                if d["not_invariants"] else ""),
             f"  marked            {d['marked']} ({count(d['marked_states'], 'state')})"]
    if result.empty:
        lines.append("  supervisor        NONE: no supervisor keeps the plant safe and nonblocking")
        lines.append("")
        trace = result.counterexample
        steps = count(len(trace), "uncontrollable step") if trace is not None else "no"
        lines.append(f"{result.why} — shortest path, {steps}:")
        if trace is not None:
            lines.append(format_trace(trace))
        lines.append("nothing was written" + (f" to {output}" if output else ""))
        return "\n".join(lines)
    if result.limit is not None:
        lines += [f"  supervisor        {count(d['supervisor_states'], 'state')}: too large to write ("
                  f"{result.limit}, the limit of what esm reads back)",
                  f"  closed loop       {count(d['closed_loop_states'], 'state')}, "
                  f"{count(d['closed_loop_transitions'], 'transition')}",
                  "nothing was written" + ("" if d["reduced"] else "; --reduce may make it small enough")]
        return "\n".join(lines)
    v = d["verification"] or {}
    kind = {"reduced": "reduced", "partly reduced": "partly reduced: the budget of merges ran out",
            "minimised": "minimised: too many states to reduce"}.get(
        d["reduction"], "the closed loop")
    lines += [f"  supervisor        {count(d['supervisor_states'], 'state')} ({kind})",
              f"  closed loop       {count(d['closed_loop_states'], 'state')}, "
              f"{count(d['closed_loop_transitions'], 'transition')}"
              + (f", {count(d['marked_terminal_states'], 'marked end')}" if d["marked_terminal_states"] else "")]
    if v:
        holds = ", ".join(f"{n} {'holds' if ok else 'FAILS'}" for n, ok in v["properties"].items())
        checks = [f"{count(v['states'], 'state')}" + ("" if v["same_closed_loop"] else " (NOT the closed loop)"),
                  holds or "no property", "controllable" if v["controllable"] else "NOT controllable",
                  "nonblocking" if v["nonblocking"] else "BLOCKING",
                  "no deadlock" if v["deadlock_free"] else "DEADLOCK"]
        lines.append(f"  verified          {'; '.join(checks)}")
    lines.append(f"wrote {output} (check it: esm check {output} --system {result.controlled})" if output
                 else "nothing written (no -o)")
    return "\n".join(lines)
