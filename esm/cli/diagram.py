"""`esm diagram FILE`: draw the machines of a system, or its reachable product, with Graphviz."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..drawing.diagram import DEFAULT_MAX_NODES, FORMATS
from .check import _positive  # the same whole-number option parsing as --max-states
from .exits import EXIT_OK


def register(sub) -> None:
    p = sub.add_parser("diagram", help="draw the state diagrams of a system's machines or product",
                       description="Draw every machine of a system (activities, actions, channels) or, "
                                   "with --product, its reachable product. The .dot source is always "
                                   "written; SVG, PNG and PDF come from Graphviz's `dot`.")
    p.add_argument("file", metavar="SPEC", help="the .esm spec (or a .dve model, imported as `esm import` does)")
    p.add_argument("-o", "--output", metavar="OUT",
                   help=f"output file, format from its suffix ({', '.join('.' + f for f in FORMATS)}); "
                        "default: SPEC-machines.svg or SPEC-product.svg in the current directory")
    p.add_argument("--system", metavar="NAME", help="the system to draw (default: the file's last system)")
    p.add_argument("--product", action="store_true", help="draw the reachable product, not the machines")
    p.add_argument("--trace", metavar="TRACE.json",
                   help="highlight a trace (as written by `esm check --trace-out`)")
    p.add_argument("--max-nodes", type=_positive, default=DEFAULT_MAX_NODES, metavar="N",
                   help=f"refuse a product view of more than N nodes (default {DEFAULT_MAX_NODES})")
    p.add_argument("--group", metavar="M1,M2", type=_names,
                   help="draw the product's quotient by these machines' activities (implies --product)")
    p.add_argument("-q", "--quiet", action="store_true", help="no warnings on stderr")
    p.set_defaults(func=run)


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected machine names separated by commas")
    return names


def run(args: argparse.Namespace) -> int:
    from ..api import load
    from ..base.files import check_outputs
    from ..check.trace import load_trace
    from ..drawing.diagram import machines_graph, output_format, product_graph, render

    product = args.product or args.group is not None
    output = args.output or f"{Path(args.file).stem}-{'product' if product else 'machines'}.svg"
    # A bad suffix, or an output that cannot be written, is refused before any work.
    source = None if output_format(output) == "dot" else Path(output).with_suffix(".dot")
    check_outputs([("-o", output), ("the .dot source (written beside -o)", source)],
                  [("the spec", args.file), ("--trace", args.trace)])
    spec = load(args.file)
    if not args.quiet:
        for w in spec.warnings:
            print(w.render(spec.source), file=sys.stderr)
    system = spec.system(args.system)
    trace = load_trace(args.trace, system, spec.systems) if args.trace else None
    if product:
        graph = product_graph(system, trace, max_nodes=args.max_nodes, group=args.group)
    else:
        graph = machines_graph(system, trace)
    for path in render(graph, output, report=None if args.quiet else sys.stderr):
        print(f"wrote {path}")
    return EXIT_OK
