"""What a loaded trace's `violation` says, worded for the page's status line.

A trace file records why it was written (docs/json.md, "Trace files"): a counterexample of
`esm check` (an invariant, a linear-time or bounded-response property, a deadlock, a run-time
error), a zeno cycle (a warning), the witness of a `reachable` property, or a counterexample of
`esm synthesize` (the plant escapes by uncontrollable events alone). Each kind is worded here,
once, for the server's page and for the page written by `--html`; a kind that no writer of esm
makes (a trace written by hand) is shown with what it carries, never as a blank."""
from __future__ import annotations

import reprlib
from typing import Any

from ..base.text import count
from ..lang.model import System

__all__ = ["verdict"]

_SHORT = reprlib.Repr()
_SHORT.maxstring = _SHORT.maxother = 60


def verdict(system: System, violation: dict[str, Any] | None, length: int,
            loop_start: int | None) -> dict[str, Any] | None:
    """The status line's words for a trace of `length` steps with this violation and cycle:
    `text`; `counterexample` (False for a witness and a zeno warning, drawn as such); `step`,
    the step whose state is the violation (None for a lasso, whose cycle is the violation)."""
    if violation is None:
        return None
    kind = violation.get("kind")
    name = _name(violation.get("property"))
    end = length if length > 0 else None
    cycle = _cycle(loop_start, length, bool(violation.get("stutter")), bool(violation.get("end")))
    if kind == "invariant":
        return _said(f"counterexample: property {name} is violated at step {length}", end)
    if kind == "ltl":
        return _said(f"counterexample: property {name} fails on this lasso ({cycle})", None)
    if kind == "bounded":
        return _said(_bounded(system, violation, name, length, loop_start, cycle),
                     end if loop_start is None else None)
    if kind == "deadlock":
        return _said(f"counterexample: deadlock at step {length}", end)
    if kind == "runtime":
        return _said(f"counterexample: run-time error in the step after step {length}"
                     f"{_actions(violation)}: {_text(violation.get('message'))}", end)
    if kind == "witness":
        return _said(f"witness of {name}: step {length} reaches a state satisfying it", end, False)
    if kind == "zeno":
        return _said(f"zeno run (a warning): a cycle of steps without `tick` ({cycle}), "
                     "infinitely many steps in no time", None, False)
    if kind == "uncontrollable":
        return _said(_uncontrollable(violation, name, length), end)
    return _said(_unknown(violation, cycle if loop_start is not None else None), end)


def _said(text: str, step: int | None, counterexample: bool = True) -> dict[str, Any]:
    return {"text": text, "counterexample": counterexample, "step": step}


def _name(value: Any) -> str:
    return f"`{_text(value)}`" if value is not None else "(unnamed)"


def _text(value: Any) -> str:
    return value if isinstance(value, str) and len(value) <= 200 else _SHORT.repr(value)


def _cycle(loop_start: int | None, length: int, stutter: bool, end: bool) -> str:
    """The lasso's cycle; a run that stops stutters on a deadlock or a valid end state (`end`)."""
    if loop_start is None:
        return "no cycle recorded"
    if stutter or loop_start == length:
        return (f"the state of step {loop_start} repeats forever: "
                f"{'a valid end state' if end else 'a deadlock'}, stuttering")
    return f"cycle back to step {loop_start}: steps {loop_start + 1}–{length} repeat forever"


def _bounded(system: System, violation: dict[str, Any], name: str, length: int,
             loop_start: int | None, cycle: str) -> str:
    prop = next((p for p in system.properties if p.name == violation.get("property")), None)
    bound = f" within {count(prop.bounded.ticks, 'tick')}" if prop is not None and prop.bounded else ""
    if loop_start is not None:
        return (f"counterexample: property {name} fails on this lasso: time passes forever without "
                f"the response{bound} ({cycle})")
    return f"counterexample: property {name} is violated at step {length}: no response{bound}"


def _uncontrollable(violation: dict[str, Any], name: str, length: int) -> str:
    if violation.get("blocking") or violation.get("property") is None:
        return (f"counterexample to synthesis: by uncontrollable events alone, the plant reaches at "
                f"step {length} a state from which no marked state can be reached without leaving "
                "what can be kept safe")
    return (f"counterexample to synthesis: by uncontrollable events alone, the plant reaches at "
            f"step {length} a state violating {name}")


def _actions(violation: dict[str, Any]) -> str:
    step = violation.get("step")
    if isinstance(step, list) and step and all(isinstance(a, str) for a in step):
        return f" ({' / '.join(step)})"
    return ""


def _unknown(violation: dict[str, Any], cycle: str | None) -> str:
    """A kind no writer of esm makes: the kind and whatever else the record carries."""
    rest = [f"{key} {_text(value)}" for key, value in violation.items()
            if key not in ("kind", "loop_start") and value is not None]
    said = f"violation `{_text(violation.get('kind'))}` recorded by the trace"
    return said + (f": {', '.join(rest)}" if rest else "") + (f" ({cycle})" if cycle else "")
