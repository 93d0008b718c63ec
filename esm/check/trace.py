"""Traces: paths of the product from its initial state, as values; their JSON form; replay.

The JSON form (schema in docs/json.md) is what `esm check --trace-out` writes and what
`esm animate --trace` and `esm diagram --trace` read back. Reading a trace replays it through
the product, so a trace that is not a path of the checked system is refused.

A run of ticks in a row may be one step (`Step.repeat` ticks, "5 ticks"): `esm check` folds its
traces so (`fold_ticks`), which keeps a counterexample to `eventually within 10^12` a few steps
long; replaying such a step follows its ticks only until their states repeat (`tick_run`).
"""
from __future__ import annotations

import json
import math
import re
import reprlib
import sys
from dataclasses import dataclass, field, replace
from collections.abc import Sequence
from typing import Any, Collection

from ..base.errors import InputError
from ..base.nesting import offset_pos, too_deep
from ..base.text import count
from ..lang.model import Action, System
from .moves import fields_of
from .product import Product, State, Step

FORMAT = "esm-trace/1"


def step_label(step: Step, system: System) -> str:
    """A short label: `c_D!alpha_D / c_D?alpha_D`, `beta_E`, `alpha[y : e]`, `τ` for an internal
    step; every participant's operation for a sync or a broadcast; a fifo's lost message."""
    if step.kind == "drop":
        return f"`{step.channel}` loses its message {(step.place or 0) + 1}"
    if step.kind == "tick":
        return "tick" if step.repeat == 1 else f"{step.repeat:,} ticks"
    if not step.actions:
        return "τ"
    if len(step.actions) > 1:
        return " / ".join(a.op_text or "τ" for a in step.actions)
    return step.actions[0].op_text or "τ"


def elapsed(system: System, steps: list[Step]) -> list[float]:
    """The time after each step of a timed system's path (section 16): a `tick` per time unit."""
    unit = system.timeunit or 0.0
    out, ticks = [], 0
    for step in steps:
        ticks += ticks_of(step)
        out.append(ticks * unit)
    return out


def ticks_of(step: Step) -> int:
    """The ticks a step lets pass: a tick's `repeat` (a folded run), 0 for any other step."""
    return step.repeat if step.kind == "tick" else 0


def tick_run(product: Product, state: State, count: int) -> tuple[list[tuple[Step, State]], State] | None:
    """A run of `count` ticks from `state`: its ticks one by one up to the first state that repeats
    (from there the run goes round a cycle, so at most the product's states are made whatever
    `count` is), and the state after all `count`; None when a tick is not possible on the way."""
    path: list[tuple[Step, State]] = []
    seen = {state: 0}
    current = state
    while len(path) < count:
        tick = next((item for item in product.steps(current) if item[0].kind == "tick"), None)
        if tick is None:
            return None
        path.append(tick)
        current = tick[1]
        if current in seen:  # s_j = s_k: the states after j, j + period, j + 2 period ... agree
            j = seen[current]
            at = j + (count - j) % (len(path) - j)
            return path, (state if at == 0 else path[at - 1][1])
        seen[current] = len(path)
    return path, current


def is_step(product: Product, state: State, step: Step, after: State) -> bool:
    """Whether `step` leads from `state` to `after` in `product` (a folded run of ticks: that
    many ticks in a row)."""
    if step.kind == "tick" and step.repeat > 1:
        run = tick_run(product, state, step.repeat)
        return run is not None and run[1] == after
    return (step, after) in product.steps(state)


def fold_ticks(trace: Trace) -> Trace:
    """`trace` with each run of ticks in a row made one step (its `repeat` the run's ticks, its
    state and time those after the run's last tick). A lasso's cycle still starts at a step: a
    run is not folded across the state `loop_start` names."""
    steps: list[tuple[Step, State]] = []
    times: list[float] = []
    loop = trace.loop_start
    for i, (step, state) in enumerate(trace.steps):
        if trace.loop_start == i:
            loop = len(steps)
        last = steps[-1][0] if steps else None
        if step.kind == "tick" and last is not None and last.kind == "tick" and trace.loop_start != i:
            steps[-1] = (replace(last, repeat=last.repeat + step.repeat), state)
            times[-1:] = trace.times[i:i + 1] if trace.times else []
            continue
        steps.append((step, state))
        times.extend(trace.times[i:i + 1] if trace.times else [])
    if trace.loop_start == len(trace.steps):
        loop = len(steps)
    violation = trace.violation
    if violation is not None and "loop_start" in violation:
        violation = dict(violation, loop_start=loop)
    return Trace(trace.system, trace.initial, steps, times if trace.times is not None else None,
                 violation, loop)


def unfolded_ticks(trace: Trace) -> list[tuple[int, tuple[Step, State]]]:
    """The trace's steps, each with its 1-based number, a folded run of ticks as its single ticks
    (all with the run's number) as far as they go before their states repeat: what a picture of
    the steps taken needs (past that the run goes round the same ticks)."""
    product = Product(trace.system)
    out: list[tuple[int, tuple[Step, State]]] = []
    before = trace.initial
    for number, (step, state) in enumerate(trace.steps, start=1):
        run = tick_run(product, before, step.repeat) if step.kind == "tick" and step.repeat > 1 else None
        out.extend((number, tick) for tick in (run[0] if run is not None else [(step, state)]))
        before = state
    return out


def queue_text(system: System, channel, state: State) -> str:
    """A fifo channel's contents, head first: `[]`, `[0, 1]`, `[(S_E, 2)]`."""
    messages = []
    for place in channel.place_slots[: state[channel.length_slot]]:
        shown = [system.variables[s].show(state[s]) for s in place]
        messages.append(shown[0] if len(shown) == 1 else "(" + ", ".join(shown) + ")")
    return "[" + ", ".join(messages) + "]"


def step_values(step: Step, system: System) -> list[Any]:
    """The values a step's message carried, decoded by their types (empty without a message)."""
    if not step.values:
        return []
    channel = system.channels.get(step.channel) if step.channel else None
    if channel is not None and channel.kind == "fifo":
        types = list(channel.field_types)
    else:
        types = [f.type for f in fields_of(step.actions[0]) if f.kind == "value"]
    return [t.decode(v) if t is not None else v for t, v in zip(types, step.values)]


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

    def __post_init__(self) -> None:
        if self.times is None and self.system.timed:
            self.times = elapsed(self.system, [step for step, _ in self.steps])

    @property
    def states(self) -> list[State]:
        return [self.initial] + [s for _, s in self.steps]

    @property
    def ticks(self) -> int:
        """The ticks the trace lets pass (a folded run counts its ticks)."""
        return sum(ticks_of(step) for step, _ in self.steps)

    @property
    def path_length(self) -> int:
        """The steps of the path the trace stands for, each tick of a folded run counted: what a
        shortest trace is shortest in (`len(trace)` counts a run as one step)."""
        return len(self.steps) + sum(step.repeat - 1 for step, _ in self.steps)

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
            if step.kind == "tick":
                entry["ticks"] = step.repeat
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
    """One value as itself, several as a list, none as null."""
    values = step_values(step, system)
    if not values:
        return None
    return values[0] if len(values) == 1 else values


def trace_from_dict(system: System, data: Any, source: str = "<trace>", text: str | None = None,
                    systems: Collection[str] | None = None) -> Trace:
    """Rebuild a trace from its JSON form by replaying it through the product of `system`.

    Every field is checked first (docs/json.md): a step needs its `machines`, `actions` and
    `state`, and `time`, where given, is a finite number of seconds that does not go back. Each
    step is then matched by its machines, actions and resulting state; a bad field or a step that
    the product does not allow is an InputError naming the step, and, with the file's `text`,
    its line and column. `systems`: the spec's systems, one of which `--system` may choose (None: not known)."""
    try:
        return _replay(system, data, source, systems)
    except _BadTrace as bad:
        where = _place(text, bad.step, bad.field, data) if text is not None else None
        prefix = f"{source}:{where[0]}:{where[1]}" if where else source
        raise InputError(f"{prefix}: {bad}") from None


class _BadTrace(Exception):
    """A problem with step `step` (1-based; None: the whole trace) at its key `field`."""

    def __init__(self, message: str, step: int | None = None, field: str | None = None):
        super().__init__(f"step {step}: {message}" if step is not None else message)
        self.step, self.field = step, field


def _replay(system: System, data: Any, source: str, systems: Collection[str] | None) -> Trace:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise _BadTrace(f"not an esm trace (expected \"format\": \"{FORMAT}\")")
    if data.get("system") not in (None, system.name):
        other = data.get("system")
        raise _BadTrace(f"trace is of system `{other}`, not `{system.name}`" + (
            "" if systems is None else " (choose it with --system)" if other in systems else
            "; the spec has no such system (is the trace of another spec?)"), None, "system")
    raw_steps = _check_top(data)
    product = Product(system)
    state = product.initial()
    if data.get("initial") is not None and data["initial"] != _jsonable(system.decode(state)):
        raise _BadTrace("the trace's initial state is not the system's initial state", None, "initial")
    steps: list[tuple[Step, State]] = []
    times = _check_times(raw_steps)
    for i, raw in enumerate(raw_steps, start=1):
        _check_step(i, raw)
        match = _match_step(product, state, raw)
        if match is None:
            raise _unmatched(system, raw, i)
        steps.append(match)
        state = match[1]
    return Trace(system, product.initial(), steps, times, data.get("violation"), data.get("loop_start"))


def _check_top(data: dict) -> list:
    """The trace's steps, after checking the types of the top-level fields."""
    if "steps" not in data:
        raise _BadTrace("missing \"steps\" (a list of steps, possibly empty)")
    steps = data["steps"]
    if not isinstance(steps, (list, _Steps)):
        raise _BadTrace("\"steps\" must be a list of steps", None, "steps")
    loop = data.get("loop_start")
    if loop is not None and (not _is_int(loop) or not 0 <= loop <= len(steps)):
        raise _BadTrace(f"\"loop_start\" must be null or a state index from 0 to {len(steps)}, "
                        f"not {_short(loop)}", None, "loop_start")
    if data.get("violation") is not None and not isinstance(data["violation"], dict):
        raise _BadTrace(f"\"violation\" must be null or an object, not {_short(data['violation'])}",
                        None, "violation")
    for key in ("initial",):
        if data.get(key) is not None and not isinstance(data[key], dict):
            raise _BadTrace(f"\"{key}\" must be an object", None, key)
    return steps


STEP_KINDS = ("local", "handshake", "sync", "broadcast", "send", "receive", "drop", "tick")


def _check_step(i: int, raw: Any) -> None:
    """The fields a step is matched by are required; the others, where given, have their types."""
    if not isinstance(raw, dict):
        raise _BadTrace(f"must be an object, not {_short(raw)}", i)
    for key in ("machines", "actions", "state"):
        if key not in raw:
            raise _BadTrace(f"missing `{key}`: a step is matched by its machines, actions and state",
                            i, None)
    machines, actions = raw["machines"], raw["actions"]
    # Only a lossy channel's drop (which names its channel instead) and a tick move no machine.
    no_machine = raw.get("kind") == "drop" and isinstance(raw.get("channel"), str) or raw.get("kind") == "tick"
    if (not isinstance(machines, list) or not (machines or no_machine)
            or not all(isinstance(m, str) for m in machines)):
        raise _BadTrace(f"`machines` must be a non-empty list of machine names, not {_short(machines)}",
                        i, "machines")
    if (not isinstance(actions, list) or not (actions or no_machine)
            or not all(isinstance(a, dict) and isinstance(a.get("text"), str) for a in actions)):
        raise _BadTrace("`actions` must be a non-empty list of actions, each with its \"text\", "
                        f"not {_short(actions)}", i, "actions")
    if not isinstance(raw["state"], dict):
        raise _BadTrace(f"`state` must be an object, not {_short(raw['state'])}", i, "state")
    if "index" in raw and raw["index"] != i:
        raise _BadTrace(f"`index` is {_short(raw['index'])}, not {i}: steps are numbered from 1 in "
                        "order", i, "index")
    if "kind" in raw and raw["kind"] not in STEP_KINDS:
        raise _BadTrace(f"`kind` must be one of {', '.join(STEP_KINDS)}, not {_short(raw['kind'])}",
                        i, "kind")
    for key in ("label", "event", "channel"):
        if raw.get(key) is not None and not isinstance(raw[key], str):
            raise _BadTrace(f"`{key}` must be a string or null, not {_short(raw[key])}", i, key)
    if "ticks" in raw:
        if raw.get("kind") != "tick":
            raise _BadTrace("`ticks` is for a step of `\"kind\": \"tick\"` (a run of ticks in a row)",
                            i, "ticks")
        if not _is_int(raw["ticks"]) or raw["ticks"] < 1:
            raise _BadTrace(f"`ticks` must be a whole number of ticks, 1 or more, not "
                            f"{_short(raw['ticks'])}", i, "ticks")


_TICKS_LABEL = re.compile(r"(?:([\d,]+) )?ticks?")


def _unmatched(system: System, raw: dict, i: int) -> _BadTrace:
    """Why step `i` is no step of the product: a run of ticks whose `ticks` count (what is
    replayed; absent, 1) disagrees with its label is named by that field, else the step as a whole."""
    label = str(raw.get("label"))[:60]
    said = _TICKS_LABEL.fullmatch(label) if raw.get("kind") == "tick" else None
    ticks = raw.get("ticks", 1)
    if said is not None and int((said.group(1) or "1").replace(",", "")) != ticks:
        given = f"`ticks` is {ticks:,}" if "ticks" in raw else "there is no `ticks` (so 1 tick)"
        return _BadTrace(f"{given}, but the label says `{label}`: the `ticks` count is what is "
                         f"replayed (the label is not read), and a run of {count(ticks, 'tick')} from the "
                         "state before it does not lead to its `state`; give `ticks` the run's count",
                         i, "ticks" if "ticks" in raw else "label")
    return _BadTrace(f"`{label}` is not a step of system `{system.name}` from the state before it", i, None)


def _check_times(raw_steps: list) -> list[float] | None:
    """The steps' times if every step has one (none: None): finite, not negative, not going back."""
    times: list[float] = []
    untimed: int | None = None  # the first step without a time
    for i, raw in enumerate(raw_steps, start=1):  # one pass: a file's steps are decoded as they come
        if not isinstance(raw, dict) or "time" not in raw:
            untimed = i if untimed is None else untimed
            if times:
                _missing_time(raw_steps, untimed, 1)  # every step before it has its time
            continue
        if untimed is not None:
            _missing_time(raw_steps, untimed, i)
        value = raw["time"]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _BadTrace(f"`time` must be a number of seconds, not {_short(value)}", i, "time")
        if not math.isfinite(value):
            raise _BadTrace(f"`time` must be a finite number of seconds, not {_short(value)}", i, "time")
        if value < 0:
            raise _BadTrace(f"`time` must not be negative, not {_short(value)}", i, "time")
        if times and value < times[-1]:
            raise _BadTrace(f"`time` {_short(value)} s is before step {i - 1}'s {times[-1]:g} s: "
                            "times must not go back", i, "time")
        times.append(float(value))
    return times or None


def _missing_time(raw_steps: Sequence, i: int, timed: int) -> None:
    """Step `i` has no time although step `timed` has one (or is not a step at all)."""
    _check_step(i, raw_steps[i - 1])
    raise _BadTrace(f"missing `time`: step {timed} has one, so every step needs one", i)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxstring, _SHORT.maxother = 2, 3, 2, 30, 30


def _short(value: Any) -> str:
    """A JSON value, briefly, as the user wrote it (null, true, "text")."""
    if value is None or isinstance(value, (bool, float)):
        return json.dumps(value)
    return _SHORT.repr(value).replace("'", '"')


def _place(text: str, step: int | None, field: str | None, data: Any = None) -> tuple[int, int] | None:
    """The line and column of key `field` of step `step` (or of the step, or of a top-level key)
    in the trace's text: found by walking the already-parsed text again, only to report an error
    (a _Document read by `load_trace` knows its places already: its steps are never one tree)."""
    try:
        members = data.places if isinstance(data, _Document) else _members(text, _skip(text, 0))
        if step is None:
            return _line_col(text, members[field][0]) if field in members else None
        steps = data.get("steps") if isinstance(data, _Document) else None
        elements = steps.offsets if isinstance(steps, _Steps) else _elements(text, members["steps"][1])
        at = elements[step - 1]
        if field is not None and text[at] == "{":
            found = _members(text, at).get(field)
            if found is not None:
                at = found[0]
        return _line_col(text, at)
    except (KeyError, IndexError, ValueError, RecursionError):
        return None


_DECODER = json.JSONDecoder()
_SPACE = re.compile(r"[ \t\n\r]*")


def _skip(text: str, at: int) -> int:
    return _SPACE.match(text, at).end()  # type: ignore[union-attr]


def _members(text: str, at: int) -> dict[str, tuple[int, int]]:
    """For the object at `at`: each key's offset and its value's offset."""
    out: dict[str, tuple[int, int]] = {}
    at = _skip(text, at + 1)
    while text[at] != "}":
        key, end = json.decoder.scanstring(text, at + 1)
        value_at = _skip(text, _skip(text, end) + 1)
        out.setdefault(key, (at, value_at))
        _, end = _DECODER.raw_decode(text, value_at)
        at = _skip(text, end)
        at = _skip(text, at + 1) if text[at] == "," else at
    return out


def _elements(text: str, at: int) -> list[int]:
    """For the array at `at`: each element's offset."""
    out: list[int] = []
    at = _skip(text, at + 1)
    while text[at] != "]":
        out.append(at)
        _, end = _DECODER.raw_decode(text, at)
        at = _skip(text, end)
        at = _skip(text, at + 1) if text[at] == "," else at
    return out


class _Steps(Sequence):
    """The steps of a trace file's text, each decoded when it is used and then dropped: a
    history of 10⁵ steps as one tree of objects would take some 5 times its text."""

    def __init__(self, text: str, offsets: list[int]):
        self.text, self.offsets = text, offsets

    def __len__(self) -> int:
        return len(self.offsets)

    def __getitem__(self, i):  # type: ignore[override]
        return _DECODER.raw_decode(self.text, self.offsets[i])[0]


class _Document(dict):
    """A trace file's top-level object, with each key's offset and its value's (`places`)."""

    places: dict[str, tuple[int, int]]


def _document(text: str) -> Any:
    """The JSON of a trace file, as json.loads reads it (and refused where it refuses it, with
    its messages), except that the "steps" of an object are a _Steps."""
    at = _skip(text, 0)
    if not text.startswith("{", at):
        return json.loads(text)
    out = _Document()
    out.places = {}
    at = _skip(text, at + 1)
    while not text.startswith("}", at) or out.places:
        if not text.startswith('"', at):
            raise json.JSONDecodeError("Expecting property name enclosed in double quotes", text, at)
        key, end = json.decoder.scanstring(text, at + 1)
        colon = _skip(text, end)
        if not text.startswith(":", colon):
            raise json.JSONDecodeError("Expecting ':' delimiter", text, colon)
        value_at = _skip(text, colon + 1)
        out.places.setdefault(key, (at, value_at))
        if key == "steps" and text.startswith("[", value_at):
            out[key], end = _lazy_steps(text, value_at)
        else:
            out[key], end = _DECODER.raw_decode(text, value_at)
        at = _skip(text, end)
        if text.startswith("}", at):
            break
        if not text.startswith(",", at):
            raise json.JSONDecodeError("Expecting ',' delimiter", text, at)
        at = _skip(text, at + 1)
    end = _skip(text, at + 1)
    if end != len(text):
        raise json.JSONDecodeError("Extra data", text, end)
    return out


def _lazy_steps(text: str, at: int) -> tuple[_Steps, int]:
    """The array at `at` as a _Steps (each element decoded once here, to find where it ends)."""
    offsets: list[int] = []
    at = _skip(text, at + 1)
    if text.startswith("]", at):
        return _Steps(text, offsets), at + 1
    while True:
        offsets.append(at)
        _, end = _DECODER.raw_decode(text, at)
        at = _skip(text, end)
        if text.startswith("]", at):
            return _Steps(text, offsets), at + 1
        if not text.startswith(",", at):
            raise json.JSONDecodeError("Expecting ',' delimiter", text, at)
        at = _skip(text, at + 1)


def _line_col(text: str, at: int) -> tuple[int, int]:
    pos = offset_pos(text, at)
    return pos.line, pos.column


def _jsonable(d: dict) -> dict:
    return json.loads(json.dumps(d))


def _match_step(product: Product, state: State, raw: dict) -> tuple[Step, State] | None:
    want_machines = raw.get("machines")
    want_texts = [a.get("text") for a in raw.get("actions", []) if isinstance(a, dict)]
    want_state = raw.get("state")
    repeat = raw.get("ticks", 1)
    for step, nxt in product.steps(state):
        if want_machines is not None and list(step.machines) != want_machines:
            continue
        if want_texts and [a.text for a in step.actions] != want_texts:
            continue
        if step.kind == "tick" and repeat > 1:  # a folded run: its state is after its last tick
            run = tick_run(product, state, repeat)
            if run is None:
                continue
            step, nxt = replace(step, repeat=repeat), run[1]
        if want_state is not None and _jsonable(product.system.decode(nxt)) != want_state:
            continue
        return step, nxt
    return None


MAX_DEPTH = 64  # where a nesting error points: a trace needs 4 levels


def load_trace(path: str, system: System, systems: Collection[str] | None = None) -> Trace:
    """Read a trace file written by `--trace-out` (or a timed run) and replay it (`systems`: the
    spec's systems, for the hint when the trace is of another)."""
    from ..base import files

    text = files.read_text(path, files.MAX_TRACE_BYTES)
    try:
        data = _document(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from None
    except RecursionError:  # json recurses once per level and does not say where
        pos = too_deep(text, _JSON_TOKEN, MAX_DEPTH) or too_deep(text, _JSON_TOKEN, 0)
        where = f"{path}:{pos.line}:{pos.column}" if pos else path
        raise InputError(f"{where}: arrays or objects nested too deep to read (a trace needs 4 "
                         f"levels; this is the first bracket past {MAX_DEPTH})") from None
    except ValueError as exc:  # "Exceeds the limit (4300 digits) for integer string conversion"
        raise InputError(f"{_long_number(path, text)}: a number too long to read: "
                         f"{str(exc).split(';')[0]} (a trace's numbers are values of the spec's "
                         "types, ticks and seconds)") from None
    return trace_from_dict(system, data, path, text, systems)


_JSON_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')
# How many digits Python converts to an int (3.10.7+ and 3.11 limit it; 0 means no limit).
_INT_DIGITS = getattr(sys, "get_int_max_str_digits", lambda: 4300)() or 4300
_LONG_NUMBER = re.compile(r'"(?:[^"\\]|\\.)*"|-?\d{%d,}' % (_INT_DIGITS + 1))


def _long_number(path: str, text: str) -> str:
    """`path:line:column` of the first integer outside strings too long for Python to read."""
    for token in _LONG_NUMBER.finditer(text):
        if not token.group().startswith('"'):
            pos = offset_pos(text, token.start())
            return f"{path}:{pos.line}:{pos.column}"
    return path
