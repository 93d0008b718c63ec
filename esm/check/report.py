"""Reporting a CheckResult: a human summary with trace tables, or one JSON object.

The JSON schema is documented in docs/json.md; `schema_version` changes when it does."""
from __future__ import annotations

import json
import os
from typing import Any, TextIO

from ..base.text import count
from ..lang.model import System
from .product import Step
from .reference import Violation, format_bytes
from .trace import Trace, queue_text, step_label, step_values
from .verdicts import CheckResult

SCHEMA_VERSION = 1


def _use_colour(stream: TextIO) -> bool:
    if os.environ.get("NO_COLOR"):
        return False
    if os.environ.get("FORCE_COLOR"):
        return True
    return hasattr(stream, "isatty") and stream.isatty()


class _Style:
    def __init__(self, on: bool):
        self.on = on

    def _wrap(self, code: str, text: str) -> str:
        return f"\x1b[{code}m{text}\x1b[0m" if self.on else text

    def good(self, text: str) -> str:
        return self._wrap("32", text)

    def bad(self, text: str) -> str:
        return self._wrap("1;31", text)

    def dim(self, text: str) -> str:
        return self._wrap("2", text)


def _verdict_word(holds: bool | None, style: _Style, why: str = "search incomplete") -> str:
    if holds is True:
        return style.good("holds")
    if holds is False:
        return style.bad("FAILS")
    return f"unknown ({why})"


def _unknown_why(ex) -> str:
    """Why a verdict is unknown: the search stopped, or (after a complete one) a run-time error
    left the faulty steps out of the graph."""
    if ex.complete and ex.runtime_error is not None:
        return "run-time error"
    return "interrupted" if ex.interrupted else "search incomplete"


def format_text(result: CheckResult, stream: TextIO | None = None) -> str:
    """The human report that `esm check` prints: one line per property, the deadlock verdict,
    statistics, failing traces. Coloured only when `stream` is a terminal (and NO_COLOR unset)."""
    style = _Style(stream is not None and _use_colour(stream))
    ex = result.exploration
    lines = [f"system {result.system.name}: {count(len(result.system.machines), 'machine')}, "
             f"{count(len(result.system.variables), 'variable')}" + _time_text(result.system)]
    width = max([len(p.name) for p in result.properties] + [8])
    for p in result.properties:
        lines.append(f"  property {p.name:<{width}}  {_verdict_word(p.holds, style, _unknown_why(ex))}   "
                     f"{style.dim(p.text)}")
    if result.deadlock_checked:
        free = result.deadlock_free
        word = (style.good("none") if free else style.bad("FOUND") if free is False
                else "unknown (search incomplete)")
        lines.append(f"  {'deadlock':<{width + 9}}  {word}")
    else:
        lines.append(f"  {'deadlock':<{width + 9}}  not checked (--no-deadlock)")
    if ex.runtime_error is not None:
        lines.append(f"  {'run-time error':<{width + 9}}  {style.bad('FOUND')}: {ex.runtime_error.message}")
    rate = f"{ex.states_per_second:,.0f}"
    stopped_early = not ex.complete and not ex.limit_reached and not ex.interrupted
    states = count(ex.states, "state") + (" explored" if stopped_early else "")
    lines.append(f"  {states}, {count(ex.transitions, 'transition')}, depth {ex.depth}, "
                 f"{ex.seconds:.2f} s, {rate} states/s, {ex.bytes_per_state:,.0f} bytes/state "
                 f"({ex.engine} engine{', ' + ex.engine_reason if ex.engine_reason else ''})")
    if ex.limit_reached:
        coarser = ("; or a coarser `timeunit` (a timed product grows with its bounds counted in "
                   "ticks: docs/time.md)" if result.system.timed else "")
        lines.append(style.bad(f"  limit reached: {limit_text(ex)}{coarser}"))
    if ex.interrupted and ex.complete:  # Ctrl-C after the search, in the liveness checks
        lines.append(style.bad(f"  interrupted while checking linear-time properties (the search of "
                               f"{count(ex.states, 'state')} was complete)"))
    elif ex.interrupted:
        lines.append(style.bad(f"  interrupted: explored {count(ex.states, 'state')} to depth {ex.depth}"))
    if stopped_early:
        whole = "; --no-deadlock explores it all" if result.deadlock_checked and not result.properties else ""
        lines.append("  a partial count, not the whole product: the search stopped once every check "
                     f"had failed{whole}")
    if any(p.kind == "ltl" for p in result.system.properties
           if p.name in {v.name for v in result.properties}):
        lines.append(f"  liveness checked under {_fairness_text(result.fairness)}")
    for v in result.violations:
        lines.append("")
        if v.trace.loop_start is not None:
            cycle = len(v.trace) - v.trace.loop_start
            lines.append(style.bad(f"{v.message}") + f" — lasso: a prefix of {_steps(v.trace.loop_start)}, "
                         + (f"then the {_stopped(v.trace)} state forever (stuttering):" if cycle == 0
                            else f"then a cycle of {_steps(cycle)}, repeated forever:"))
        else:
            failing = ", then the step that fails" if v.kind == "runtime" else ""
            lines.append(style.bad(f"{v.message}") + f" — {'shortest ' if v.shortest else ''}trace, "
                         f"{_length(v.trace)}{failing}:")
        lines.append(format_trace(v.trace))
    if result.zeno is not None:
        z = result.zeno
        lines.append("")
        lines.append(f"{z.message} — lasso: a prefix of {_steps(z.trace.loop_start or 0)}, then a cycle of "
                     f"{_steps(len(z.trace) - (z.trace.loop_start or 0))}; give an action of it a "
                     "lower bound of 1 or more:")
        lines.append(format_trace(z.trace))
    for w in result.witnesses:
        lines.append("")
        lines.append(style.good(w.message) + f" — witness, shortest trace, {_length(w.trace)}:")
        lines.append(format_trace(w.trace))
    for p in result.properties:
        if p.holds is False and p.violation is None:
            lines.append("")
            lines.append(style.bad(f"property `{p.name}` fails: no reachable state satisfies it"))
    return "\n".join(lines)


def _time_text(system) -> str:
    """`(5 of them timers), a tick is 10 ms` for a timed system (section 16), else nothing; no
    timers part when there are none (only `eventually within` counts ticks)."""
    if not system.timed:
        return ""
    unit = system.timeunit or 0.0
    tick = f"{unit * 1000:g} ms" if unit < 1 else f"{unit:g} s"
    timers = len(system.timers)
    return (f" ({timers:,} of them {'a timer' if timers == 1 else 'timers'})" if timers else "") + \
        f", a tick is {tick}"


def limit_text(ex) -> str:
    """Which limit stopped the search `ex` (an Exploration), and how to get further."""
    if ex.limit == "out-of-memory":
        return f"out of memory after {count(ex.states, 'state')} (lower --max-memory to stop in time)"
    if ex.limit == "memory":
        bound = format_bytes(ex.max_memory or 0)
        if ex.limit_check:
            return (f"memory limit {bound} reached in {ex.limit_check}, after "
                    f"{ex.limit_states:,} of its states (raise --max-memory)")
        if ex.complete:  # the graph was whole: its product with a property's automaton was not
            return f"memory limit {bound} reached checking linear-time properties (raise --max-memory)"
        return f"memory limit {bound} reached after {count(ex.states, 'state')} (raise --max-memory)"
    if ex.limit_check:
        return (f"stopped in {ex.limit_check} after {ex.limit_states:,} of its states "
                "(raise --max-states)")
    return f"stopped after {count(ex.states, 'state')} (raise --max-states)"


def format_trace(trace: Trace) -> str:
    """A trace as a table: step, machine(s) that moved, the action, the variables that changed;
    in a timed system (section 16) also the time elapsed, in seconds (timers are not shown)."""
    system = trace.system
    rows = [("step", "machines", "action", "changed")]
    initial = " ".join(f"{k}={v}" for k, v in _view(system, trace.initial).items())
    rows.append(("0", "(initial)", "", initial))
    if trace.loop_start == 0:
        rows.append(("cycle:", "", "", ""))
    previous = trace.initial
    for i, (step, state) in enumerate(trace.steps, start=1):
        label = step_label(step, system)
        values = step_values(step, system)
        if values:
            shown = ", ".join(show_value(v) for v in values)
            label += f"  (value{'s' if len(values) > 1 else ''} {shown})"
        if step.kind == "tick":  # a tick changes the timers only, which are not shown
            rows.append((str(i), "", label, "—"))
        else:
            rows.append((str(i), ", ".join(step.machines), f"{label}   ({moves_text(step, system)})",
                         _changes(system, previous, state)))
        previous = state
        if trace.loop_start == i and i < len(trace.steps):
            rows.append(("cycle:", "", "", ""))
    if trace.loop_start is not None:
        back = (f"the state of step {trace.loop_start} repeats forever "
                f"({'a valid end state' if _stopped(trace) == 'end' else 'a deadlock'}: stuttering)"
                if trace.loop_start == len(trace.steps)
                else f"back to the state of step {trace.loop_start}: the cycle repeats forever")
        rows.append(("↺", "", back, ""))
    if trace.violation and trace.violation.get("kind") == "runtime":
        rows.append(_failing_row(trace, str(len(trace.steps) + 1)))
    if system.timed and trace.times is not None:
        rows = _with_time(rows, trace, system.timeunit or 0.0)
    last = len(rows[0]) - 1
    widths = [max(len(r[c]) for r in rows) for c in range(last)]
    out = []
    for r in rows:
        out.append("  " + "  ".join(r[c].ljust(widths[c]) if c < last else r[c] for c in range(last + 1)).rstrip())
    return "\n".join(out)


def _failing_row(trace: Trace, number: str) -> tuple[str, ...]:
    """A run-time error's row: the step that fails as a step's row (its machines, its action),
    and the error where the changes would be. The violation names the step by its actions'
    texts; each is the first action of that text leaving its machine's activity in the last state."""
    system, state = trace.system, trace.states[-1]
    texts = list(trace.violation.get("step", [])) if trace.violation else []
    actions = []
    for text in texts:
        found = next((a for m in system.machines for a in m.actions if a.text == text
                      and state[m.activity.slot] == a.source and a not in actions), None)
        actions.append(found)
    error = f"✗ {trace.violation.get('message') if trace.violation else ''}"
    if not actions or None in actions:  # not found: the texts as the violation gives them
        return (number, "", " / ".join(texts), error)
    step = Step(tuple(actions))  # type: ignore[arg-type]
    return (number, ", ".join(step.machines), f"{step_label(step, system)}   ({moves_text(step, system)})",
            error)


def _with_time(rows: list[tuple[str, ...]], trace: Trace, unit: float) -> list[tuple[str, ...]]:
    """The rows with a `time` column after the step's number: the seconds elapsed (section 16);
    for a run of ticks (one step, `5 ticks`), from the time after its first to after its last."""
    times = trace.times or []

    def at(step: str) -> str:
        if not (step.isdigit() and 0 < int(step) <= len(times)):
            return ""
        k = int(step)
        repeat = trace.steps[k - 1][0].repeat if k <= len(trace.steps) else 1
        end = f"{times[k - 1]:g}"
        first = (times[k - 2] if k > 1 else 0.0) + unit  # the run's first tick
        return end if repeat == 1 else f"{round(first, 6):g}–{end}"

    out = []
    for r in rows:
        if r[0] == "step":
            t = "time"
        elif at(r[0]):
            t = f"{at(r[0])} s"
        elif r[0] == "0":
            t = "0 s"
        else:
            t = ""
        out.append((r[0], t, *r[1:]))
    return out


def _changes(system, before_state, after_state) -> str:
    """The shown variables a step changed, `x: 1→2` each, or `—`."""
    before, after = _view(system, before_state), _view(system, after_state)
    return " ".join(f"{k}: {before[k]}→{after[k]}" for k in after if after[k] != before[k]) or "—"


def _view(system, state) -> dict[str, str]:
    """A state as the trace table shows it: each variable, and each fifo channel as its queue."""
    shown = {v.qualname: v.show(state[v.slot]) for v in system.variables if v.kind not in ("queue", "timer")}
    for name, ch in system.channels.items():
        if ch.kind == "fifo":
            shown[name] = queue_text(system, ch, state)
    return shown


def moves_text(step: Step, system: System) -> str:
    """Each moving machine's `source→dest`, with its guard and its update block, in the order of
    the machines column (the trace table's "action" column; the simulator shows it for each step
    it offers): a step that only updates is told from its machine's other internal steps."""
    parts = []
    for a in step.actions:
        activity = system.machine(a.machine).activity
        guard = f"[{a.guard_text}] " if a.guard_text else ""
        updates = f" {{ {a.update_text} }}" if a.update_text else ""
        parts.append(f"{guard}{activity.show(a.source)}→{activity.show(a.dest)}{updates}")
    return "; ".join(parts)


def _stopped(trace: Trace) -> str:
    """How a lasso that stutters stopped: at a valid `end` state or in a deadlock."""
    return "end" if (trace.violation or {}).get("end") else "deadlocked"


def _steps(n: int) -> str:
    return count(n, "step")


def _length(trace: Trace) -> str:
    """`6 steps`; with runs of ticks folded, also the steps with each tick counted (what
    "shortest" counts): `2 steps (6 with each tick counted)`."""
    each = trace.path_length
    return _steps(len(trace)) + (f" ({each:,} with each tick counted)" if each != len(trace) else "")


def _fairness_text(fairness: dict[str, str]) -> str:
    if not fairness:
        return "no fairness"
    kinds = sorted(set(fairness.values()))
    return "; ".join(f"{k} fairness of " + ", ".join(_units_text([u for u, v in fairness.items() if v == k]))
                     for k in kinds)


def _units_text(units: list[str]) -> list[str]:
    """Machines by name; actions (units `M: text`) summed up per machine."""
    machines = [u for u in units if ": " not in u]
    with_actions = list(dict.fromkeys(u.split(": ", 1)[0] for u in units if ": " in u))
    return machines + ([f"each action of {', '.join(with_actions)}"] if with_actions else [])


def show_value(value: Any) -> str:
    """A value of a message or variable as the spec writes it (`true`/`false`, numbers, names)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _violation_json(v: Violation | None) -> dict | None:
    if v is None:
        return None
    return {"kind": v.kind, "message": v.message, "trace": v.trace.to_dict()["steps"],
            "length": len(v.trace)}


def to_json_dict(result: CheckResult, spec_file: str | None = None) -> dict[str, Any]:
    """The `--json` object (schema: docs/json.md)."""
    ex = result.exploration
    return {
        "schema_version": SCHEMA_VERSION,
        "file": spec_file,
        "system": result.system.name,
        "ok": result.ok,
        "states": ex.states,
        "transitions": ex.transitions,
        "depth": ex.depth,
        "seconds": round(ex.seconds, 3),
        "states_per_second": round(ex.states_per_second),
        "bytes_per_state": round(ex.bytes_per_state),
        "engine": ex.engine,
        "engine_reason": ex.engine_reason,
        "complete": ex.complete,
        "stopped_early": not ex.complete and not ex.limit_reached and not ex.interrupted,
        "limit_reached": ex.limit_reached,
        "limit": ex.limit,
        "interrupted": ex.interrupted,
        "initial": result.system.decode(result.system.initial_state()),
        "deadlock": (_violation_json(ex.deadlock) if ex.deadlock else None),
        "deadlock_checked": result.deadlock_checked,
        "runtime_error": _violation_json(ex.runtime_error),
        "properties": {
            p.name: _property_json(p, result) for p in result.properties
        },
        "fairness": dict(result.fairness),
        "warnings": [w.as_dict() for w in result.system.warnings],
        "timeunit": result.system.timeunit,
        "zeno": (dict(_violation_json(result.zeno), loop_start=result.zeno.trace.loop_start)  # type: ignore[arg-type]
                 if result.zeno is not None else None),
    }


def _property_json(p, result: CheckResult) -> dict[str, Any]:
    kind = next((q.kind for q in result.system.properties if q.name == p.name), "invariant")
    shown = p.violation or p.witness
    out: dict[str, Any] = {"holds": p.holds, "formula": p.text, "kind": kind,
                           "trace": _violation_json(shown)["trace"] if shown else None}
    if kind == "reachable":  # its trace is no counterexample but the witness that it holds
        out["trace_kind"] = "witness" if p.witness else None
    if kind in ("ltl", "bounded"):  # a bounded response fails by a lasso when Q never comes
        out["loop_start"] = p.violation.trace.loop_start if p.violation else None
    return out


def format_json(result: CheckResult, spec_file: str | None = None) -> str:
    """The `--json` report as text: one JSON object, indented (schema: docs/json.md)."""
    return json.dumps(to_json_dict(result, spec_file), indent=2)
