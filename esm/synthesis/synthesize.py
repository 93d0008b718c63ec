"""`esm synthesize`: from a plant and its invariants to a checked supervisor (section 17).

The plant is explored once (numpy engine); the forbidden states are those violating one of the
chosen invariants; the fixpoint (fixpoint.py) keeps the supremal controllable nonblocking part;
the supervisor is that closed loop, or its state-minimised quotient with `reduce`; its text is
appended to the plant's, and the result is checked again as `esm check` would check it.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..base.errors import Diagnostic, Diagnostics, InputError, did_you_mean
from ..check.reference import DEFAULT_MAX_MEMORY, Exploration
from ..check.trace import Trace
from ..check.verdicts import NO_COUNT
from ..lang.model import Property, System
from .fixpoint import BLOCKING, FORBIDDEN, Fixpoint, shortest_path, supremal
from .minimise import coarsest_partition, transition_table
from .plant import PlantGraph, explore_plant, plant_rules
from .reduce import MAX_STATES as MAX_REDUCED
from .reduce import reduce_supervisor
from .supervisor import quotient, supervisor_text

MARKED_PROPERTY = "esm_marked_states_"  # how `--marked` is compiled: as a property of the file


@dataclass
class Synthesis:
    """What `esm synthesize` found. `text` is OUT.esm's whole text (None when no supervisor
    exists); `counterexample` then is the shortest uncontrollable path to a forbidden state."""

    plant: PlantGraph
    properties: list[Property]
    marked_text: str
    marked: np.ndarray
    fixpoint: Fixpoint
    first_violated: np.ndarray
    supervisor_states: int = 0
    reduced: bool = False
    reduction: str = "none"  # "none" (the closed loop), "minimised", "reduced" (reduce.py)
    text: str | None = None
    machine: str = "Supervisor"
    controlled: str = "Controlled"
    counterexample: Trace | None = None
    why: str = ""
    verification: dict[str, Any] | None = None
    limit: str | None = None  # why the supervisor's text was too large to keep, if it was
    warnings: list[Diagnostic] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def empty(self) -> bool:
        return self.fixpoint.empty

    @property
    def closed_loop_states(self) -> int:
        return int(self.fixpoint.kept.sum())

    @property
    def closed_loop_transitions(self) -> int:
        kept = self.fixpoint.kept
        return int((kept[self.plant.source] & kept[self.plant.target]).sum())

    @property
    def marked_terminal_states(self) -> int:
        kept = self.fixpoint.kept
        inside = kept[self.plant.source] & kept[self.plant.target]
        moving = np.zeros(self.plant.states, dtype=bool)
        moving[self.plant.source[inside]] = True
        return int((kept & ~moving).sum())

    @property
    def ok(self) -> bool:
        return not self.empty and bool(self.verification and self.verification["ok"])

    def as_dict(self) -> dict[str, Any]:
        """The `--json` object (docs/synthesis.md)."""
        plant = self.plant
        events = plant.events
        out: dict[str, Any] = {
            "system": plant.system.name,
            "plant_states": plant.states,
            "plant_transitions": plant.transitions,
            "properties": [p.name for p in self.properties],
            "not_invariants": [p.name for p in plant.system.properties if p.kind != "invariant"],
            "marked": self.marked_text,
            "marked_states": int(self.marked.sum()),
            "controllable": [e for e, u in zip(events, plant.uncontrollable) if not u],
            "uncontrollable": [e for e, u in zip(events, plant.uncontrollable) if u],
            "empty": self.empty,
            "supervisor_states": self.supervisor_states,
            "reduced": self.reduced,
            "reduction": self.reduction,
            "closed_loop_states": self.closed_loop_states,
            "closed_loop_transitions": self.closed_loop_transitions,
            "marked_terminal_states": self.marked_terminal_states,
            "rounds": self.fixpoint.rounds,
            "verification": self.verification,
            "too_large": self.limit,
            "counterexample": None,
            "seconds": {k: round(v, 3) for k, v in self.seconds.items()},
        }
        if self.counterexample is not None:
            out["counterexample"] = {"why": self.why, "trace": self.counterexample.to_dict()}
        return out


def chosen_properties(system: System, source: str, names: list[str] | None) -> list[Property]:
    """The invariants to synthesise for: the named ones, or every `always`/`never` of the file."""
    if names is None:
        return [p for p in system.properties if p.kind == "invariant"]
    known = {p.name: p for p in system.properties}
    diag = Diagnostics(system.filename, source)
    chosen = []
    for name in names:
        p = known.get(name)
        if p is None:
            hint = did_you_mean(name, known)
            raise InputError(f"no property `{name}` in system `{system.name}`"
                             + (f"; {hint}" if hint else f" (properties: {', '.join(known) or 'none'})"))
        if p.kind != "invariant":
            diag.error(f"property `{name}` is not an invariant: only invariants (`always P`, `never P`) are "
                       "synthesised, for now", p.pos,
                       "synthesise for the invariants, then check this one on the result with `esm check`")
        chosen.append(p)
    diag.raise_if_errors()
    return chosen


def marked_formula(system: System, source: str, text: str):
    """`--marked FORMULA` compiled as the file's properties are (so it reads what they read)."""
    from ..base.errors import SpecError
    from ..lang.parse import parse
    from ..lang.resolve import resolve

    if "\n" in text or "\r" in text:
        raise InputError("--marked takes one state formula, on one line")
    _check_parentheses(text)
    lines = source.count("\n") + 1
    prefix = f"property {MARKED_PROPERTY} : reachable ("
    try:
        systems = resolve(parse(f"{source}\n{prefix}{text})\n", system.filename))
    except SpecError as exc:
        mine = [d for d in exc.diagnostics if d.severity == "error" and d.pos.line > lines]
        if not mine:
            raise
        raise InputError(_marked_message(text, mine[0], mine[0].pos.column - len(prefix))) from None
    return next(p.formula for p in systems[system.name].properties if p.name == MARKED_PROPERTY)


def _check_parentheses(text: str) -> None:
    """A `)` of the user's that closes nothing would close the `reachable (…)` the formula is
    compiled in: say so at its column instead."""
    depth = 0
    for column, char in enumerate(text, 1):
        depth += (char == "(") - (char == ")")
        if depth < 0:
            raise InputError(f"--marked {text!r}, column {column}: a `)` without its `(`")


def _marked_message(text: str, d: Diagnostic, column: int) -> str:
    """A diagnostic of the compiled `reachable (FORMULA)` told about the user's own text: columns
    in FORMULA, and neither the parenthesis nor the `reachable` the user never wrote."""
    if d.message.startswith("`reachable` takes a state formula"):
        return (f"--marked {text!r}: --marked takes a state formula, without temporal operators "
                "(write P about one state, as in `always P`)")
    if column > len(text.rstrip()):  # at the `)` added after the formula
        return f"--marked {text!r}: the formula ends early" + (f" ({d.hint})" if d.hint else "")
    where = f", column {column}" if column >= 1 else ""
    message = d.message.replace(" in property", " in the formula")  # as a property compiles it
    return f"--marked {text!r}{where}: {message}" + (f" ({d.hint})" if d.hint else "")


def synthesize(system: System, source: str, *, properties: list[str] | None = None,
               marked: str | None = None, reduce: bool = False, max_states: int = NO_COUNT,
               max_memory: int = DEFAULT_MAX_MEMORY, verify: bool = True,
               on_progress: Callable[[Exploration], None] | None = None) -> Synthesis:
    """The supremal controllable nonblocking supervisor of plant `system` (the text of its file is
    `source`) for its invariants `properties` (default: all), nonblocking with respect to the
    states satisfying `marked` (default: the initial state only)."""
    clock = time.monotonic()
    warnings = plant_rules(system, source)
    props = chosen_properties(system, source, properties)
    marked_expr = marked_formula(system, source, marked) if marked is not None else None
    plant = explore_plant(system, source, max_states=max_states, max_memory=max_memory, on_progress=on_progress)
    seconds = {"plant": time.monotonic() - clock}
    clock = time.monotonic()
    forbidden, first_violated = _forbidden(plant, props)
    if marked_expr is None:
        marked_mask = np.zeros(plant.states, dtype=bool)
        marked_mask[0] = True
    else:
        marked_mask = plant.satisfying(marked_expr)
        if not marked_mask.any():
            raise InputError(f"--marked {marked!r}: no reachable state of plant `{system.name}` satisfies it "
                             f"(of {plant.states:,} states); mark states the plant can reach, e.g. its "
                             "initial state (the default, without --marked)")
    fix = supremal(plant.states, plant.source, plant.target, plant.event, plant.uncontrollable,
                   forbidden, marked_mask)
    result = Synthesis(plant, props, marked or "the initial state", marked_mask, fix, first_violated,
                       warnings=warnings)
    if fix.empty:
        result.counterexample, result.why = _counterexample(plant, fix, first_violated, props)
        seconds["fixpoint"] = time.monotonic() - clock
        result.seconds = seconds
        return result
    block, result.reduction = _reduced_blocks(plant, fix) if reduce else (None, "none")
    q = quotient(plant, fix, block)
    written = supervisor_text(plant, fix, q, source, props, first_violated, result.marked_text)
    result.text = source + ("" if source.endswith("\n") else "\n") + written.text
    result.supervisor_states, result.reduced = written.states, reduce
    result.machine, result.controlled = written.machine, written.system
    seconds["fixpoint"] = time.monotonic() - clock
    clock = time.monotonic()
    systems, result.limit = _read_back(result.text, system.filename)
    if result.limit is not None:  # a file esm cannot read back is of no use: it is not written
        result.text = None
    elif verify:
        from .verify import verify_written

        result.verification = verify_written(result, max_memory, systems[result.controlled])
        seconds["verification"] = time.monotonic() - clock
    result.seconds = seconds
    return result


# How the front end words a size limit (esm/lang/limits.py): "more than 200,000 words…",
# "nested more than 200 deep", "at most 100,000 basic actions…".
_SIZE_LIMIT = re.compile(r"\b(more than|at most) [\d,]+")


def _read_back(text: str, filename: str) -> tuple[dict[str, System], str | None]:
    """The systems of the written `text` as esm reads them, or why it cannot: a limit of the
    language front end (too many tokens, actions, names). Any other error is in text esm wrote
    itself, a bug, and is raised as one (never reported as a supervisor too large)."""
    from ..base.errors import SpecError
    from ..lang.parse import parse
    from ..lang.resolve import resolve

    try:
        return resolve(parse(text, filename)), None
    except SpecError as exc:
        first = next(d for d in exc.diagnostics if d.severity == "error")
        if _SIZE_LIMIT.search(first.message) is None:
            raise RuntimeError(f"the written supervisor does not read back: line {first.pos.line}: "
                               f"{first.message}") from exc
        return {}, first.message


def _forbidden(plant: PlantGraph, props: list[Property]) -> tuple[np.ndarray, np.ndarray]:
    """The states violating one of `props` (where one cannot be computed, it is violated), and
    per state the index of the first it violates (-1 for none)."""
    first = np.full(plant.states, -1, dtype=np.int64)
    for k, p in enumerate(props):
        violated = ~plant.satisfying(p.formula)
        first[violated & (first < 0)] = k
    return first >= 0, first


def _reduced_blocks(plant: PlantGraph, fix: Fixpoint) -> tuple[np.ndarray, str]:
    """The cells of the closed loop's states in the reduced supervisor, and how far it went:
    "reduced" (supervisor reduction, reduce.py), "partly reduced" (its budget of merges ran out)
    or "minimised" (too many states for it)."""
    states = np.flatnonzero(fix.kept)
    local = np.full(plant.states, -1, dtype=np.int64)
    local[states] = np.arange(len(states))
    inside = fix.kept[plant.source] & fix.kept[plant.target]
    events = len(plant.events)
    table = transition_table(len(states), events, local[plant.source[inside]],
                             local[plant.target[inside]], plant.event[inside])
    blocks = coarsest_partition(table)
    if int(blocks.max()) + 1 > MAX_REDUCED:
        return blocks, "minimised"
    out = fix.kept[plant.source]
    plant_can = np.zeros((len(states), events), dtype=bool)
    plant_can[local[plant.source[out]], plant.event[out]] = True
    cells, complete = reduce_supervisor(table, plant_can, ~plant.uncontrollable, blocks)
    return cells, "reduced" if complete else "partly reduced"


def _counterexample(plant: PlantGraph, fix: Fixpoint, first_violated: np.ndarray,
                    props: list[Property]) -> tuple[Trace | None, str]:
    """The shortest path of uncontrollable events from the initial state to a state removed for
    its own sake (it violates the specification, or cannot reach a marked state), and why."""
    unc = plant.uncontrollable[plant.event] if plant.transitions else np.zeros(0, dtype=bool)
    goal = (fix.reason == FORBIDDEN) | (fix.reason == BLOCKING)
    path = shortest_path(plant.states, plant.source[unc], plant.target[unc], goal)
    if path is None:  # cannot happen: the initial state was removed for one of these reasons
        return None, "no supervisor exists"
    edges = np.flatnonzero(unc)[path]
    states = plant.graph.states(np.concatenate([[0], plant.target[edges]]).astype(np.int64))
    steps = [(plant.graph.step(int(plant.move[k]), states[i]), states[i + 1]) for i, k in enumerate(edges)]
    end = int(plant.target[edges[-1]]) if len(edges) else 0
    trace = Trace(plant.system, states[0], steps)
    if fix.reason[end] == FORBIDDEN:
        name = props[int(first_violated[end])].name
        why = f"the plant reaches a state violating `{name}` by uncontrollable events alone"
        trace.violation = {"kind": "uncontrollable", "property": name}
    else:
        why = ("the plant reaches, by uncontrollable events alone, a state from which no marked state "
               "can be reached without leaving what can be kept safe")
        trace.violation = {"kind": "uncontrollable", "property": None, "blocking": True}
    if not len(edges):
        why = ("the initial state already violates the specification" if fix.reason[0] == FORBIDDEN else
               "from the initial state no marked state can be reached without leaving what can be kept safe")
    return trace, why
