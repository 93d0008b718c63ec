"""Regenerate the diagrams the README shows (`make examples`):

- examples/biped-machines.svg/.png — the machines of specs/biped.esm (the seed's Figure 8.4);
- examples/biped-broken-product.svg/.png — the reachable product of specs/biped-broken.esm with
  the counterexample to `never_both_in_transfer` highlighted.

Each is made through the Python API, exactly as `esm diagram` makes it; the .dot sources are
written beside them.
"""
from __future__ import annotations

import sys
from pathlib import Path

import esm
from esm.check.verdicts import check
from esm.drawing.diagram import machines_graph, product_graph, render

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "examples"


def counterexample(system):
    """The shortest trace to the first violation that `esm check` finds."""
    violations = check(system).violations
    if not violations:
        sys.exit(f"{system.name}: expected a counterexample, but every property holds")
    return violations[0].trace


def main() -> int:
    biped = esm.load(ROOT / "specs" / "biped.esm").system()
    broken = esm.load(ROOT / "specs" / "biped-broken.esm").system()
    drawings = {
        "biped-machines": machines_graph(biped),
        "biped-broken-product": product_graph(broken, counterexample(broken)),
    }
    written: dict[Path, None] = {}  # ordered, each file once (both renders rewrite the .dot)
    for name, graph in drawings.items():
        for suffix in (".svg", ".png"):
            written.update(dict.fromkeys(render(graph, OUT / f"{name}{suffix}")))
    for path in written:
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
