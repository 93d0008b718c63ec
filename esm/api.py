"""The Python API that the command line is built on.

    >>> import esm
    >>> spec = esm.load("specs/biped.esm")
    >>> result = spec.check()
    >>> result.ok, result.states
    (True, 14)
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

from .base.errors import Diagnostic, InputError
from .base.files import read_text
from .lang.model import System
from .lang.parse import parse
from .lang.resolve import Resolver


@dataclass
class Spec:
    """A checked spec file: its systems (by name), and the warnings the static rules gave."""

    filename: str
    source: str
    systems: dict[str, System]
    warnings: list[Diagnostic] = field(default_factory=list)

    def __repr__(self) -> str:
        return f"<Spec {self.filename}: systems {', '.join(self.systems) or '(none)'}>"

    def system(self, name: str | None = None) -> System:
        """The system called `name`; without a name, the file's only (or last declared) system."""
        if name is None:
            return list(self.systems.values())[-1]
        if name not in self.systems:
            from .base.errors import did_you_mean
            hint = did_you_mean(name, self.systems)
            known = ", ".join(self.systems)
            raise InputError(f"{self.filename}: no system `{name}` (systems: {known})"
                             + (f"; {hint}" if hint else ""))
        return self.systems[name]

    def check(self, system: str | None = None, **options):
        """Explore the product of a system and check its properties; see `esm.check.verdicts.check`."""
        from .base.errors import SpecError
        from .check.verdicts import check

        try:
            return check(self.system(system), **options)
        except SpecError as exc:  # a property refused by the checker: shown in this file's text
            exc.source = exc.source or self.source
            raise

    def synthesize(self, system: str | None = None, **options):
        """The supremal controllable nonblocking supervisor of a plant; see
        `esm.synthesis.synthesize` (its options) and docs/synthesis.md."""
        from .synthesis import synthesize

        return synthesize(self.system(system), self.source, **options)

    def _repr_svg_(self) -> str | None:
        try:
            from .drawing.diagram import machines_svg
        except ImportError:
            return None
        return machines_svg(self.system())


def register_notebook_display() -> bool:
    """Have Jupyter show a `System` as the diagram of its machines. The model knows nothing of
    the drawing stage, so the display is attached from up here, through IPython's own hook for
    formatting types it does not own. Called on `import esm`; True when a notebook took it."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None and hasattr(ipython, "get_ipython") else None
    if shell is None:
        return False

    def svg(system: System) -> str | None:
        from .drawing.diagram import machines_svg

        return machines_svg(system)

    shell.display_formatter.formatters["image/svg+xml"].for_type(System, svg)
    return True


def loads(source: str, filename: str = "<input>") -> Spec:
    """Parse and check ESM text; raises SpecError with every error found."""
    tree = parse(source, filename)
    resolver = Resolver(tree)
    systems = resolver.resolve()
    warnings = sorted(resolver.diag.warnings, key=lambda d: (d.pos.line, d.pos.column))
    for s in systems.values():
        s.warnings = warnings
    return Spec(filename, source, systems, warnings)


def load(path: str | os.PathLike) -> Spec:
    """Read, parse and check a `.esm` file; a `.dve` file (DiVinE's language) is imported first,
    as `esm import` does (docs/import.md)."""
    text = read_text(path)
    if is_dve(path):
        return loads(import_dve(text, str(path)), imported_name(path))
    return loads(text, str(path))


def is_dve(path: str | os.PathLike) -> bool:
    """Whether a file is read as DVE (by its suffix, as every command decides)."""
    return str(path).lower().endswith(".dve")


def import_dve(source: str, filename: str = "<input>") -> str:
    """The ESM text of a DVE model; raises SpecError positioned in the DVE text for a syntax
    error or a construct esm's language cannot express."""
    from .lang.dve import dve_to_esm

    return dve_to_esm(source, filename)


def imported_name(path: str | os.PathLike) -> str:
    """What positions in an imported spec's text are called: not the `.dve` (whose lines differ),
    but the text `esm import` writes."""
    return f"{path} (imported)"
