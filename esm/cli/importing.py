"""`esm import MODEL.dve [-o MODEL.esm]`: another tool's model as a readable ESM spec."""
from __future__ import annotations

import argparse


def register(sub) -> None:
    p = sub.add_parser("import", help="translate a DVE model (DiVinE, BEEM) into an ESM spec",
                       description="Translate a DVE model (DiVinE's language, as BEEM's benchmarks are "
                                   "written) into an ESM spec with the same state space, one machine per "
                                   "process. What esm's language cannot say is refused at its position "
                                   "in the .dve. Every other command reads a .dve directly the same way.")
    p.add_argument("file", metavar="MODEL", help="the .dve model")
    p.add_argument("-o", "--output", metavar="OUT.esm",
                   help="output file (default: stdout; `-` for stdout too)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..api import import_dve, imported_name, is_dve, loads
    from ..base.errors import InputError
    from ..base.files import check_outputs, read_text
    from .export import write_text

    if not is_dve(args.file):
        raise InputError(f"{args.file}: esm import reads DVE models, named `.dve`; an `.esm` spec "
                         "needs no import")
    output = args.output if args.output not in (None, "-") else None
    if output is not None:
        check_outputs([("-o", output)], [("the model", args.file)])
    text = import_dve(read_text(args.file), args.file)
    loads(text, imported_name(args.file))  # what is written must load: refuse it here if not
    return write_text(output, text)
