"""`esm export FILE --promela -o OUT.pml`: the system as a model for another tool (SPIN)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .exits import EXIT_OK


def register(sub) -> None:
    p = sub.add_parser("export", help="write a system as a Promela model for SPIN",
                       description="Write a system as a Promela model with the same product: SPIN "
                                   "(run as the file's header says) stores the same states, finds the "
                                   "same deadlocks and checks every property as an `ltl` claim.")
    p.add_argument("file", help="the .esm spec (or a .dve model, imported as `esm import` does)")
    p.add_argument("--promela", action="store_true", required=True,
                   help="write Promela (the only export so far; required, so that more can follow)")
    p.add_argument("--per-machine", action="store_true",
                   help="one process per machine, SPIN building every step (rendezvous, fifo channels, "
                        "atomic sync and broadcast steps); refused for time and `end`, which only the "
                        "default product form writes")
    p.add_argument("-o", "--output", metavar="OUT.pml",
                   help="output file (default: SPEC.pml in the current directory; `-` for stdout)")
    p.add_argument("--system", help="the system to export (default: the file's last system)")
    p.add_argument("-q", "--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..api import load
    from ..base.files import check_outputs
    from ..export.promela import export_promela

    output = args.output or f"{Path(args.file).stem}.pml"
    if output != "-":
        check_outputs([("-o", output)], [("the spec", args.file)])
    spec = load(args.file)
    if not args.quiet:
        for w in spec.warnings:
            print(w.render(spec.source), file=sys.stderr)
    system = spec.system(args.system)
    if args.per_machine:
        from ..export.promela_machines import export_promela_machines

        exported = export_promela_machines(system, Path(args.file).name, spec.source)
    else:
        exported = export_promela(system, Path(args.file).name, spec.source)
    text = exported.text
    if not args.quiet:
        for w in exported.warnings:
            print(w.render(spec.source), file=sys.stderr)
    return write_text(output, text)


def write_text(output: str | None, text: str) -> int:
    """Write a command's text to `output` (through a temporary file renamed into place), or to
    stdout when it is `-` or None."""
    from ..base.files import atomic_output

    if output in (None, "-"):
        sys.stdout.write(text)
        return EXIT_OK
    with atomic_output(output) as handle:
        handle.write(text)
    print(f"wrote {output}")
    return EXIT_OK
