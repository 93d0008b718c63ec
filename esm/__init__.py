"""esm: Extended State Machines for coordinated motion.

The pipeline, one module a stage: `parse` (text → syntax tree), `resolve` (static rules →
checked `model`), `product` (the synchronous product), `explore` (breadth-first reference
explorer), `check` (verdicts and traces), `trace` (traces as values and JSON), `report`
(text and JSON output); then the gait side: `gaitfile`, `kinematics`, `timed`, `motion`,
`render`; and `diagram`.
"""
from .api import Spec, load, loads
from .errors import Diagnostic, EsmError, InputError, SpecError

__all__ = ["Spec", "load", "loads", "Diagnostic", "EsmError", "InputError", "SpecError"]
__version__ = "0.1.0"
