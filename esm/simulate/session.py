"""A simulation session: the user walks through the product one step at a time.

The session holds a history (the initial state, then the steps taken) and a cursor into it.
Only the current state's successors are computed (esm.check.product), never the whole product,
so a step costs the same in a 14-state product as in a 10⁶-state one. Going back moves the
cursor; taking a step from an earlier point drops the steps after it (as a browser's history
does), unless it is the step already next in the history, which is only a move forward — so a
loaded counterexample can be stepped through forward and back without being lost.
"""
from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any, Iterator

from ..base import files
from ..base.errors import InputError
from ..check.product import Product, RuntimeFault, State, Step
from ..check.reference import valid_end
# The trace table's own wording of a step's moves and values, so that the buttons read like it.
from ..check.report import moves_text, show_value
from ..check.trace import Trace, queue_text, step_label, step_values, ticks_of
from ..check.verdicts import failing_invariants
from ..drawing.diagram import step_text  # the product view's wording: update blocks and guards too
from ..lang.model import System
from .tracefile import step_bytes_bound
from .verdict import verdict

__all__ = ["Session", "StepChoice", "MAX_RANDOM_STEPS", "MAX_HISTORY", "history_limit"]

HISTORY_WINDOW = 400  # steps of the history sent with each view (the page says which)
MAX_RANDOM_STEPS = 100_000  # a random run longer than this is a typo, and a page of history nobody reads
# The most steps a history holds: some 300 bytes a step in memory, 800 in an exported trace.
MAX_HISTORY = 100_000


def history_limit(system: System) -> int:
    """The most steps a history of `system` holds: MAX_HISTORY, or fewer where the exported trace
    of that many steps could be larger than a trace file that `--trace` reads (MAX_TRACE_BYTES;
    the file's head is at most one step's bound)."""
    return _limit(step_bytes_bound(system))


def _limit(step_bytes: int) -> int:
    return max(1, min(MAX_HISTORY, files.MAX_TRACE_BYTES // step_bytes - 1))


def _full(limit: int) -> str:
    """Why the history holds `limit` steps."""
    if limit >= MAX_HISTORY:
        return f"{limit:,} steps, the most a simulation keeps"
    return (f"{limit:,} steps, the most whose exported trace stays within the "
            f"{files.MAX_TRACE_BYTES:,} bytes a trace file may have (for this spec's states)")


@dataclass(frozen=True)
class StepChoice:
    """An enabled step of the current state: the step, the state after it (None for a step that
    faults at run time) and the fault's message."""

    step: Step
    after: State | None
    fault: str | None = None


class Session:
    """The simulation of one system: a history of steps and a cursor into it."""

    def __init__(self, system: System, trace: Trace | None = None):
        self.system = system
        self.product = Product(system)
        self._failing = failing_invariants(system)
        self._invariants = [p for p in system.properties if p.kind == "invariant"]
        self.initial: State = self.product.initial()
        self.steps: list[tuple[Step, State]] = []
        self.cursor = 0
        self.loop_start: int | None = None
        self.violation: dict[str, Any] | None = None
        self._loaded: list[tuple[Step, State]] | None = None
        self._choices: tuple[State, list[StepChoice]] | None = None
        self._step_bytes = step_bytes_bound(system)  # of a step's line in the exported trace
        if trace is not None:
            self.load(trace)

    # -- the history

    @property
    def states(self) -> list[State]:
        return [self.initial] + [s for _, s in self.steps]

    @property
    def state(self) -> State:
        """The current state: the one at the cursor."""
        return self.initial if self.cursor == 0 else self.steps[self.cursor - 1][1]

    def load(self, trace: Trace) -> None:
        """Replace the history by a trace (a counterexample, say), with the cursor at its start."""
        if trace.system is not self.system and trace.system.name != self.system.name:
            raise InputError(f"the trace is of system `{trace.system.name}`, not `{self.system.name}`")
        limit = _limit(self._step_bytes)
        if len(trace.steps) > limit:
            raise InputError(f"the trace has {len(trace.steps):,} steps, more than the history holds "
                             f"({_full(limit)}); `esm animate --trace` and `esm diagram --trace` "
                             "read it whole")
        self.steps = list(trace.steps)
        self._loaded = list(trace.steps)
        self.loop_start = trace.loop_start
        self.violation = trace.violation
        self.cursor = 0

    @property
    def from_trace(self) -> bool:
        """Whether the history is still the loaded trace (nothing was taken off its path)."""
        return self._loaded is not None and self.steps == self._loaded

    def choices(self) -> list[StepChoice]:
        """The steps enabled in the current state, in the product's order (cached per state)."""
        state = self.state
        if self._choices is None or self._choices[0] != state:
            out = []
            for item in self.product.successors(state):
                if isinstance(item, RuntimeFault):
                    out.append(StepChoice(item.step, None, item.message))
                else:
                    out.append(StepChoice(item[0], item[1]))
            self._choices = (state, out)
        return self._choices[1]

    def take(self, index: int) -> None:
        """Take enabled step number `index` (0-based, in the order of `choices`)."""
        choices = self.choices()
        if not 0 <= index < len(choices):
            raise InputError(f"no enabled step {index}: the current state has {len(choices)}")
        choice = choices[index]
        if choice.after is None:
            raise InputError(f"step `{step_label(choice.step, self.system)}` cannot be taken: "
                             f"{choice.fault}")
        taken = (choice.step, choice.after)
        if self.cursor < len(self.steps) and _same(self.steps[self.cursor], taken):
            self.cursor += 1
            return
        if self.cursor >= _limit(self._step_bytes):
            raise InputError(f"the history is full: {_full(_limit(self._step_bytes))}; export it "
                             "(Export trace), or go back to an earlier step and go on from there "
                             "(the steps after it are dropped), or reset")
        del self.steps[self.cursor:]
        self.steps.append(taken)
        self.cursor += 1
        if not self.from_trace:  # off the loaded trace's path: its cycle and verdict are not ours
            self.loop_start, self.violation, self._loaded = None, None, None

    def go_to(self, index: int) -> None:
        """Move the cursor to state `index` of the history (0 is the initial state)."""
        if not 0 <= index <= len(self.steps):
            raise InputError(f"no state {index} in the history: it has states 0 to {len(self.steps)}")
        self.cursor = index

    def back(self) -> None:
        """Undo: one step back (nothing at the initial state)."""
        self.cursor = max(0, self.cursor - 1)

    def forward(self) -> None:
        """Redo the next step of the history; at the end of a lasso, go round its cycle again."""
        if self.cursor < len(self.steps):
            self.cursor += 1
        elif self.loop_start is not None and self.loop_start < len(self.steps):
            self.cursor = self.loop_start + 1

    def reset(self) -> None:
        """Back to the initial state with an empty history."""
        self.steps, self.cursor, self.loop_start, self.violation, self._loaded = [], 0, None, None, None

    def random_run(self, count: int, seed: int | None = None) -> int:
        """Take up to `count` random enabled steps (fewer at a deadlock or where every enabled
        step faults); the number taken. A history that fills up is an InputError, with the
        steps taken until then kept."""
        taken = 0
        for taken in self.random_steps(count, seed):
            pass
        return taken

    def random_steps(self, count: int, seed: int | None = None) -> Iterator[int]:
        """random_run one step at a time: the number of steps taken so far, after each (so that
        the server can answer other requests during a long run)."""
        if not 0 <= count <= MAX_RANDOM_STEPS:
            raise InputError(f"a random run takes 0 to {MAX_RANDOM_STEPS:,} steps, not {count}")
        rng = random.Random(seed)
        for taken in range(1, count + 1):
            possible = [i for i, c in enumerate(self.choices()) if c.after is not None]
            if not possible:
                return
            try:
                self.take(rng.choice(possible))
            except InputError as full:
                raise InputError(f"the random run stopped after {taken - 1:,} steps: {full}") from None
            yield taken

    # -- what the page shows

    def failing(self, state: State | None = None) -> list[str]:
        """The invariants that the state (by default the current one) violates."""
        return self._failing(self.state if state is None else state)

    def deadlocked(self) -> bool:
        """No step is enabled in the current state (not even one that faults), and the state is
        not a valid end (`end F`, section 17) — as `esm check` counts deadlocks."""
        return not self.choices() and not valid_end(self.system, self.state)

    def at_end(self) -> bool:
        """No step is enabled and the state satisfies an `end` declaration: the run is over."""
        return not self.choices() and valid_end(self.system, self.state)

    def elapsed(self) -> dict[str, Any] | None:
        """The time at the cursor of a timed system (section 16): its `tick` steps so far, and
        in seconds (None without `timeunit`); None for an untimed system."""
        if not self.system.timed:
            return None
        ticks = sum(ticks_of(step) for step, _ in self.steps[: self.cursor])  # a folded run: its ticks
        unit = self.system.timeunit
        return {"ticks": ticks, "seconds": None if unit is None else ticks * unit}

    def trace(self) -> Trace:
        """The history up to the cursor as a Trace (what the page exports): a loaded trace that
        is shown whole keeps its cycle and violation; otherwise a violated invariant, a deadlock
        or a run-time error in the current state is recorded as the trace's violation."""
        steps = self.steps[: self.cursor]
        if self.from_trace and self.cursor == len(self.steps):
            return Trace(self.system, self.initial, steps, None, self.violation, self.loop_start)
        return Trace(self.system, self.initial, steps, None, self._current_violation())

    def _current_violation(self) -> dict[str, Any] | None:
        bad = self.failing()
        if bad:
            return {"kind": "invariant", "property": bad[0]}
        faults = [c for c in self.choices() if c.fault is not None]
        if faults:
            return {"kind": "runtime", "message": faults[0].fault,
                    "step": [a.text for a in faults[0].step.actions]}
        if self.deadlocked():
            return {"kind": "deadlock"}
        return None

    def view(self) -> dict[str, Any]:
        """Everything the page draws for the current state, as JSON-ready data."""
        system = self.system
        state = self.state
        before = None if self.cursor == 0 else self.initial if self.cursor == 1 \
            else self.steps[self.cursor - 2][1]
        last = self.steps[self.cursor - 1][0] if self.cursor > 0 else None
        bad = set(self.failing())
        return {
            "system": system.name,
            "cursor": self.cursor,
            "activities": {m.name: system.activity_of(state, m.name) for m in system.machines},
            "activity_codes": [[i, state[m.activity.slot]] for i, m in enumerate(system.machines)],
            "variables": self._variables(state, before),
            "last": None if last is None else self._step_json(last),
            "enabled": [dict(self._step_json(c.step), index=i, fault=c.fault)
                        for i, c in enumerate(self.choices())],
            "deadlock": self.deadlocked(),
            "end": self.at_end(),
            "time": self.elapsed(),
            "invariants": [{"name": p.name, "text": p.text, "holds": p.name not in bad}
                           for p in self._invariants],
            "length": len(self.steps),
            "history": [dict(self._step_json(step), index=i)
                        for i, (step, _) in self._history_window()],
            "loop_start": self.loop_start,
            "violation": self.violation if self.from_trace else None,
            "verdict": self.verdict() if self.from_trace else None,
            "from_trace": self.from_trace,
        }

    def verdict(self) -> dict[str, Any] | None:
        """The loaded trace's violation as the status line words it (esm.simulate.verdict)."""
        return verdict(self.system, self.violation, len(self.steps), self.loop_start)

    def _history_window(self) -> list[tuple[int, tuple[Step, State]]]:
        """The steps of the history the page lists: all of them, or, in a long history (a random
        run of thousands), HISTORY_WINDOW around the cursor, so that a step's answer stays small."""
        start = max(0, min(self.cursor - HISTORY_WINDOW // 2, len(self.steps) - HISTORY_WINDOW))
        return list(enumerate(self.steps[start:start + HISTORY_WINDOW], start=start + 1))

    def _variables(self, state: State, before: State | None) -> list[dict[str, Any]]:
        """Each variable (activities first in the machines' order, then data, shared, queues) with
        its value shown as the user writes it and whether the last step changed it."""
        system = self.system
        out = []
        for v in system.variables:
            if v.kind == "queue":
                continue
            out.append({"name": v.qualname, "machine": v.machine or None, "kind": v.kind,
                        "value": v.show(state[v.slot]),
                        "changed": before is not None and before[v.slot] != state[v.slot]})
        for name, channel in system.channels.items():
            if channel.kind == "fifo":
                now = queue_text(system, channel, state)
                then = queue_text(system, channel, before) if before is not None else now
                out.append({"name": name, "machine": None, "kind": "queue", "value": now,
                            "changed": before is not None and now != then})
        return out

    def _step_json(self, step: Step) -> dict[str, Any]:
        """A step as the trace table labels it, with the diagram edges (machine index, action
        index) it moves along."""
        system = self.system
        index = {m.name: i for i, m in enumerate(system.machines)}
        return {
            "label": step_text(step, system),
            "values": [show_value(v) for v in step_values(step, system)],
            "machines": list(step.machines),
            "moves": moves_text(step, system),
            "kind": step.kind,
            "channel": step.channel,
            "edges": [[index[a.machine], a.index] for a in step.actions],
        }


def _same(a: tuple[Step, State], b: tuple[Step, State]) -> bool:
    """Two steps of the history are the same when they move the same actions to the same state."""
    return a[1] == b[1] and [(x.machine, x.index) for x in a[0].actions] == \
        [(x.machine, x.index) for x in b[0].actions] and a[0].values == b[0].values

