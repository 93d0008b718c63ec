"""Traces: paths of the product from its initial state, as values; their JSON form; replay.

The JSON form (schema in docs/json.md) is what `esm check --trace-out` writes and what
`esm animate --trace` and `esm diagram --trace` read back. Reading a trace replays it through
the product, so a trace that is not a path of the checked system is refused.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from ..base.errors import InputError
from ..lang.model import Action, System
from .product import Product, State, Step

FORMAT = "esm-trace/1"


def step_label(step: Step, system: System) -> str:
    """A short label: `c_D!alpha_D / c_D?alpha_D`, `beta_E`, `alpha[y : e]` or `τ` for an internal step."""
    if step.kind == "handshake":
        s, r = step.actions
        return f"{s.op_text} / {r.op_text}"
    a = step.actions[0]
    return a.op_text or "τ"


@dataclass
class Trace:
    """A path of the product: the initial state, then (step, state after it) pairs.

    `times` (optional, one per step) gives the instant of each step in a timed run;
    `loop_start` marks the index of the state a lasso's cycle returns to."""

    system: System
    initial: State
    steps: list[tuple[Step, State]] = field(default_factory=list)
    times: list[float] | None = None
    violation: dict[str, Any] | None = None
    loop_start: int | None = None

    @property
    def states(self) -> list[State]:
        return [self.initial] + [s for _, s in self.steps]

    def __len__(self) -> int:
        return len(self.steps)

    def __repr__(self) -> str:
        loop = f", cycle back to step {self.loop_start}" if self.loop_start is not None else ""
        return f"<Trace {self.system.name}: {len(self.steps)} steps{loop}>"

    # -- JSON

    def to_dict(self) -> dict[str, Any]:
        sys_ = self.system
        variables = sys_.variables
        out_steps = []
        previous = self.initial
        for i, (step, state) in enumerate(self.steps):
            changed = {v.qualname: v.type.decode(state[v.slot]) for v in variables
                       if state[v.slot] != previous[v.slot]}
            entry: dict[str, Any] = {
                "index": i + 1,
                "label": step_label(step, sys_),
                "kind": step.kind,
                "machines": list(step.machines),
                "event": step.event,
                "channel": step.channel,
                "value": _show_value(step, sys_),
                "actions": [_action_dict(a, sys_) for a in step.actions],
                "changed": changed,
                "state": sys_.decode(state),
            }
            if self.times is not None:
                entry["time"] = round(self.times[i], 6)  # microseconds: no float noise
            out_steps.append(entry)
            previous = state
        return {
            "format": FORMAT,
            "system": sys_.name,
            "variables": [v.qualname for v in variables],
            "initial": sys_.decode(self.initial),
            "steps": out_steps,
            "loop_start": self.loop_start,
            "violation": self.violation,
        }

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)


def _action_dict(a: Action, system: System) -> dict[str, Any]:
    m = system.machine(a.machine)
    return {
        "machine": a.machine,
        "source": m.activity.show(a.source),
        "dest": m.activity.show(a.dest),
        "guard": a.guard_text or None,
        "operation": a.op_text or None,
        "text": a.text,
    }


def _show_value(step: Step, system: System) -> Any:
    if step.value is None:
        return None
    target = step.actions[1].target
    return system.variables[target].type.decode(step.value)


def trace_from_dict(system: System, data: Any, source: str = "<trace>") -> Trace:
    """Rebuild a trace from its JSON form by replaying it through the product of `system`.

    Each step is matched by its machines, actions and resulting state; a step that the product
    does not allow is an InputError naming the step."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"{source}: not an esm trace (expected \"format\": \"{FORMAT}\")")
    if data.get("system") not in (None, system.name):
        raise InputError(f"{source}: trace is of system `{data.get('system')}`, not `{system.name}`"
                         " (choose it with --system)")
    product = Product(system)
    state = product.initial()
    if data.get("initial") is not None and data["initial"] != _jsonable(system.decode(state)):
        raise InputError(f"{source}: the trace's initial state is not the system's initial state")
    steps: list[tuple[Step, State]] = []
    times: list[float] = []
    raw_steps = data.get("steps") or []
    if not isinstance(raw_steps, list):
        raise InputError(f"{source}: \"steps\" must be a list")
    for i, raw in enumerate(raw_steps, start=1):
        if not isinstance(raw, dict):
            raise InputError(f"{source}: step {i} is not an object")
        match = _match_step(product, state, raw)
        if match is None:
            raise InputError(f"{source}: step {i} (`{raw.get('label')}`) is not a step of system "
                             f"`{system.name}` from the state before it")
        steps.append(match)
        state = match[1]
        if "time" in raw:
            times.append(float(raw["time"]))
    return Trace(system, product.initial(), steps, times if len(times) == len(steps) and times else None,
                 data.get("violation"), data.get("loop_start"))


def _jsonable(d: dict) -> dict:
    return json.loads(json.dumps(d))


def _match_step(product: Product, state: State, raw: dict) -> tuple[Step, State] | None:
    want_machines = raw.get("machines")
    want_texts = [a.get("text") for a in raw.get("actions", []) if isinstance(a, dict)]
    want_state = raw.get("state")
    for step, nxt in product.steps(state):
        if want_machines is not None and list(step.machines) != want_machines:
            continue
        if want_texts and [a.text for a in step.actions] != want_texts:
            continue
        if want_state is not None and _jsonable(product.system.decode(nxt)) != want_state:
            continue
        return step, nxt
    return None


def load_trace(path: str, system: System) -> Trace:
    """Read a trace file written by `--trace-out` (or a timed run) and replay it."""
    from ..base.files import read_text

    text = read_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from None
    return trace_from_dict(system, data, path)
