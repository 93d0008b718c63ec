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
from .api import Spec, load, loads, register_notebook_display
from .base.errors import Diagnostic, EsmError, InputError, SpecError
from .check.report import format_json, format_text
from .check.verdicts import CheckResult

__all__ = ["Spec", "load", "loads", "CheckResult", "format_text", "format_json", "Diagnostic",
           "EsmError", "InputError", "SpecError"]
__version__ = "0.1.0"

register_notebook_display()
