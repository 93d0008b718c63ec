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

__all__ = ["trace_pieces", "STEPS_PER_PIECE"]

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
