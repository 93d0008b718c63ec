"""The history as an esm-trace/1 file (docs/json.md), written in pieces: "Export trace" of a
history of 10⁵ steps is some 80 MB of JSON, which is streamed a few hundred steps at a time
instead of being built whole in memory (and, on the server, off the event loop).

Each piece is the trace's own JSON (esm.check.trace.Trace.to_dict) of a slice of the steps,
started from the state before the slice and renumbered: the file reads back as the whole
trace's `to_dict` would."""
from __future__ import annotations

import json
from typing import Iterator

from ..check.trace import Trace
from ..lang.model import System, Variable

__all__ = ["trace_pieces", "STEPS_PER_PIECE", "step_bytes_bound"]

STEPS_PER_PIECE = 500  # about 0.4 MB of JSON and 50 ms of work per piece
_HOLE = "\0steps"  # where the steps go in the JSON of the trace without them


def trace_pieces(trace: Trace, per_piece: int = STEPS_PER_PIECE) -> Iterator[str]:
    """The JSON text of `trace`, in pieces that join into one document (one step per line)."""
    empty = Trace(trace.system, trace.initial, [], [], trace.violation, trace.loop_start).to_dict()
    head, tail = json.dumps(dict(empty, steps=[_HOLE]), indent=1).split(f"\n  {json.dumps(_HOLE)}\n", 1)
    yield head + "\n"
    states = [trace.initial] + [state for _, state in trace.steps]
    for start in range(0, len(trace.steps), per_piece):
        part = trace.steps[start:start + per_piece]
        times = None if trace.times is None else trace.times[start:start + per_piece]
        entries = Trace(trace.system, states[start], part, times).to_dict()["steps"]
        lines = []
        for offset, entry in enumerate(entries):
            entry["index"] = start + offset + 1
            lines.append(json.dumps(entry, ensure_ascii=False))
        yield (",\n" if start else "") + ",\n".join(lines)
    yield "\n" + tail + "\n"


# A step's line besides its values: its keys, quotes and commas, an index of 6 digits, a kind, a
# label of "N ticks" for the largest N, a time of 20 digits.
_STEP_FRAME = 400


def step_bytes_bound(system: System) -> int:
    """An upper bound of the UTF-8 bytes of one step's line in the file (whatever the step):
    its `state` and `changed` with every variable at its widest value, every machine moving
    along its longest action, a message of every variable's widest value. The history's length
    is bounded by it (esm.simulate.session.history_limit), so that an exported history is a
    file every `--trace` reads back."""
    width = {v.qualname: _widest(v) for v in system.variables}
    state = sum(_bytes(name) + 4 + w for name, w in width.items())  # "name": value,
    actions = sum(max((2 * _bytes(a.text) + _bytes(m.name) + 120 for a in m.actions), default=0)
                  + 2 * _bytes(m.name) + 8 for m in system.machines)  # each twice: its dict, the label
    names = max([_bytes(n) for n in system.channels] + [_bytes(a.op_text) for m in system.machines
                                                         for a in m.actions] + [0])
    return _STEP_FRAME + 2 * state + actions + 2 * names + sum(width.values()) + 4 * len(width)


def _widest(v: Variable) -> int:
    """The most bytes a value of `v` takes in JSON."""
    t = v.type
    codes = range(t.lo, t.hi + 1) if hasattr(t, "values") else (t.lo, t.hi)
    return max(_bytes(json.dumps(t.decode(c), ensure_ascii=False)) for c in codes)


def _bytes(text: str) -> int:
    return len(text.encode("utf-8"))
