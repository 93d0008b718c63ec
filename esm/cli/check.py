"""`esm check FILE`: explore the product, report verdicts, set the exit code."""
from __future__ import annotations

import argparse
import sys

from ..base.text import count
from ..check.reference import (
    DEFAULT_MAX_MEMORY,
    Exploration,
    format_bytes,
)
from .exits import EXIT_INTERRUPTED, EXIT_LIMIT, EXIT_OK, EXIT_OUTPUT, EXIT_VIOLATION


def register(sub) -> None:
    p = sub.add_parser("check", help="check a spec's properties and deadlock freedom",
                       description="Explore the synchronous product of a system breadth-first; report "
                                   "each property, deadlocks and run-time errors with shortest traces.")
    p.add_argument("file", metavar="FILE", help="the .esm spec, or a .dve model imported as `esm import` "
                                                "does (`-`: read the spec from standard input)")
    p.add_argument("--system", metavar="NAME", help="the system to check (default: the file's last system)")
    p.add_argument("--property", action="append", dest="properties", metavar="NAME",
                   help="check only this property (repeatable)")
    p.add_argument("--max-states", type=_positive, default=None, metavar="N",
                   help="stop after N states (default: no count; --max-memory bounds the search)")
    p.add_argument("--max-memory", type=_size, default=DEFAULT_MAX_MEMORY, metavar="SIZE",
                   help="stop before the search needs more than SIZE bytes (estimated), e.g. 512M, "
                        "2G (default: 4 GiB, or half the physical memory if that is less; here "
                        f"{format_bytes(DEFAULT_MAX_MEMORY)})")
    p.add_argument("--no-deadlock", action="store_true",
                   help="do not check for deadlocks (the report says `not checked`)")
    p.add_argument("--por", action="store_true",
                   help="partial-order reduction: explore fewer states, still finding deadlocks, "
                        "invariant violations and run-time errors, and checking linear-time "
                        "properties without `next` (not under fairness); traces not always "
                        "shortest; reference engine")
    p.add_argument("--engine", choices=("auto", "reference", "numpy"), default="auto",
                   help="exploration engine: the plain-Python reference, numpy (whole BFS levels at "
                        "once; same results), or auto (numpy for wide state spaces; the default)")
    p.add_argument("--fairness", choices=("none", "weak", "strong", "weak-actions", "strong-actions"),
                   help="check linear-time properties under this fairness of every machine (or, "
                        "with -actions, of every action on its own), overriding the file's `fair` "
                        "declarations (default: the file's; none if it declares none)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--trace-out", metavar="FILE",
                   help="write the first counterexample as a replayable trace (JSON)")
    p.add_argument("-q", "--quiet", action="store_true", help="no warnings or progress on stderr")
    p.set_defaults(func=run)


def _positive(text: str) -> int:
    try:
        n = int(text.replace("_", "").replace(",", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return n


_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def _size(text: str) -> int:
    """A size in bytes: a whole number, optionally with K, M, G or T (powers of 1024), as in
    `512M`, `2G`, `1.5GiB`."""
    raw = text.strip().upper().replace("_", "").replace(",", "")
    number = raw.removesuffix("IB").removesuffix("B")
    unit = number[-1:] if number[-1:] in _UNITS else ""
    try:
        n = int(float(number[: len(number) - len(unit)]) * _UNITS[unit])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a size such as 512M or 4G, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError("must be at least 1 byte")
    if not unit and raw == number and n < 1000:  # `512`: surely not bytes (SPIN's MEMLIM is in MB)
        raise argparse.ArgumentTypeError(f"{text} bytes is too little to check anything; give a unit: "
                                         f"{text}M or {text}G (or {n}B for bytes)")
    return n


def run(args: argparse.Namespace) -> int:
    """`esm check`; running out of memory anywhere in it is a limit reached (exit 3), in one line:
    never a traceback, nor exit 1, which scripts would read as a violation."""
    try:
        return _check(args)
    except MemoryError:
        print(OUT_OF_MEMORY, file=sys.stderr)
        return EXIT_LIMIT


def _check(args: argparse.Namespace) -> int:
    from ..base.errors import OutputError
    from ..base.files import atomic_output, check_outputs
    from ..base.progress import Progress
    from ..check.report import format_json, format_text
    from .main import flush_stdout

    check_outputs([("--trace-out", args.trace_out)], [("the spec", _STDIN if args.file == "-" else args.file)])
    spec = _load(args.file)
    if not args.quiet:
        for w in spec.warnings:
            print(w.render(spec.source), file=sys.stderr)
    spec.system(args.system)  # an unknown --system is an input error before any work
    latest: list[Exploration] = []
    noted: list[int] = []  # the note of a counter that never ends, once
    progress = Progress(lambda: _progress_line(latest[-1]) if latest else "exploring…",
                        enabled=not args.quiet)

    def on_progress(ex: Exploration) -> None:
        latest[:] = [ex]
        if not noted and ex.states >= COUNTER_NOTE_FROM and ex.depth + 1 == ex.states:
            noted.append(ex.states)
            progress.note(COUNTER_NOTE)
        progress.tick()

    result = spec.check(args.system, max_states=args.max_states, deadlock=not args.no_deadlock,
                        properties=args.properties, engine=args.engine, fairness=args.fairness,
                        on_progress=on_progress, max_memory=args.max_memory, por=args.por)
    progress.done()
    # The first counterexample, else the first witness of a `reachable` (docs/json.md).
    written = (result.violations + result.witnesses)[:1]
    unwritten: list[OutputError] = []  # outputs refused (a full disk): the verdict still stands
    if args.trace_out and written:
        try:
            with atomic_output(args.trace_out) as out:
                out.write(written[0].trace.to_json() + "\n")
        except OutputError as exc:
            unwritten.append(exc)
    elif args.trace_out and not args.quiet:
        print(f"esm: no counterexample or witness, so {args.trace_out} was not written", file=sys.stderr)
    report = format_json(result, spec.filename) if args.json else format_text(result, sys.stdout)
    try:
        print(report)
        flush_stdout()
    except BrokenPipeError:  # `esm check … | head`: the verdict still decides the exit code
        flush_stdout()
    except OutputError as exc:  # `> /dev/full`: the verdict on stderr, which may still work
        unwritten.append(exc)
        print(report, file=sys.stderr)
    for exc in unwritten:
        print(f"esm: error: {exc}", file=sys.stderr)
    if unwritten:
        return EXIT_VIOLATION if result.failed else EXIT_OUTPUT
    return exit_code(result)


_STDIN = "/dev/stdin"


def _load(path: str):
    """The spec named on the command line; `-` reads it from standard input (bounded as a file
    is), named `<stdin>` in messages, as compilers name it."""
    from ..api import load, loads
    from ..base.files import read_text

    if path != "-":
        return load(path)
    return loads(read_text(_STDIN), "<stdin>")


COUNTER_NOTE_FROM = 100_000  # states all in one chain, from which the search is said to be a counter
COUNTER_NOTE = ("esm: note: the depth grows by one with each state (one state per level, 100,000 so "
                "far): a counter that may never end; bound its range, or stop it with --max-states")

OUT_OF_MEMORY = ("esm: error: out of memory while checking; lower --max-memory (or --max-states) "
                 "to stop in time with the statistics so far")


def _progress_line(ex: Exploration) -> str:
    if ex.checking:
        return (f"… checking {ex.checking}: {count(ex.product_states, 'state')} of its product with "
                f"the property's automaton searched")
    return (f"… {count(ex.states, 'state')}, {count(ex.transitions, 'transition')}, depth {ex.depth}, "
            f"{ex.states_per_second:,.0f} states/s")


def exit_code(result) -> int:
    """0 all holds; 1 something violated; 3 a limit stopped the search; 130 interrupted."""
    if result.failed:
        return EXIT_VIOLATION
    if result.exploration.interrupted:
        return EXIT_INTERRUPTED
    if result.exploration.limit_reached:
        return EXIT_LIMIT
    return EXIT_OK
