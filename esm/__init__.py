"""esm: Extended State Machines for coordinated motion.

The pipeline, one subpackage a stage, each importing only the stages before it:

- `esm.base`: what every stage shares (diagnostics, safe file input and output, progress);
- `esm.lang`: text → syntax tree → checked model (grammar, parse, syntax, resolve, model);
- `esm.check`: the synchronous product, the explorers (reference and vectorised), liveness,
  verdicts, traces and reports;
- `esm.motion`: gait files, kinematics, the timed run and the scene of a walk;
- `esm.drawing`: pictures of walks and state diagrams;
- `esm.cli`: the command line, thin over this API.
"""
from __future__ import annotations

import sys

__all__ = ["Spec", "load", "loads", "CheckResult", "format_text", "format_json", "Diagnostic",
           "EsmError", "InputError", "SpecError"]
__version__ = "0.1.0"

# Where each public name lives. They load on first use (PEP 562), so that `import esm.cli` costs
# nothing and the command line takes its signals before numpy and lark are loaded.
_PUBLIC = {"Spec": "api", "load": "api", "loads": "api", "CheckResult": "check.verdicts",
           "format_text": "check.report", "format_json": "check.report", "Diagnostic": "base.errors",
           "EsmError": "base.errors", "InputError": "base.errors", "SpecError": "base.errors",
           "register_notebook_display": "api"}


def __getattr__(name: str):
    if name not in _PUBLIC:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{_PUBLIC[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if "IPython" in sys.modules:  # in a notebook, a `System` shows as its diagram
    from .api import register_notebook_display

    register_notebook_display()
