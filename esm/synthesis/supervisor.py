"""The supervisor as ESM text: a machine `Supervisor` that steps on the plant's events, with one
activity per supervisor state, named after what the plant is doing there, and comments saying
which of the plant's controllable steps it forbids and why."""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..lang.model import Property, System
from ..lang.parse import KEYWORDS
from .fixpoint import BLOCKING, FORBIDDEN, UNCONTROLLABLE, Fixpoint
from .plant import PlantGraph

MAX_NAME = 48
SHOWN = 4  # plant states described in the comment of a supervisor state that stands for several
_IDENT = re.compile(r"[^\W\d]\w*")


@dataclass
class Quotient:
    """The supervisor's states: `block[k]` of closed-loop state k (in plant order), and per
    block its representative plant state, its transitions (event index, target block)."""

    states: np.ndarray  # the closed loop's plant states, in discovery order
    block: np.ndarray
    representative: np.ndarray  # per block, a plant state (its first)
    edges: list[list[tuple[int, int]]]

    @property
    def size(self) -> int:
        return len(self.representative)


def quotient(plant: PlantGraph, fix: Fixpoint, block: np.ndarray | None = None) -> Quotient:
    """The closed loop as a supervisor, its states grouped by `block` (one per state if None)."""
    states = np.flatnonzero(fix.kept)
    local = np.full(plant.states, -1, dtype=np.int64)
    local[states] = np.arange(len(states))
    if block is None:
        block = np.arange(len(states))
    count = int(block.max()) + 1 if len(block) else 0
    first = np.full(count, len(states), dtype=np.int64)
    np.minimum.at(first, block, np.arange(len(states)))
    inside = fix.kept[plant.source] & fix.kept[plant.target]
    src, dst, ev = local[plant.source[inside]], local[plant.target[inside]], plant.event[inside]
    # A cell's transitions are its members' (a congruence: one event leads to one cell).
    n_events = max(len(plant.events), 1)
    triples = np.unique((block[src] * n_events + ev) * max(count, 1) + block[dst])
    edges: list[list[tuple[int, int]]] = [[] for _ in range(count)]
    for key in triples:
        cell_event, target = divmod(int(key), max(count, 1))
        edges[cell_event // n_events].append((cell_event % n_events, target))
    return Quotient(states, block, states[first], edges)


def _names(plant: PlantGraph, q: Quotient, avoid: set[str]) -> list[str]:
    """One identifier per supervisor state, from its representative's activities: `S_E_T_D`, or
    `STSSTS` when every activity is one letter."""
    machines = plant.system.machines
    short = all(len(a) == 1 for m in machines for a in m.activities)
    rows = plant.graph.packing.unpack(plant.graph.keys[q.representative])
    names, taken = [], set(avoid)
    for k, row in enumerate(rows):
        parts = [m.activity.show(int(row[m.activity.slot])) for m in machines]
        name = re.sub(r"\W", "_", ("" if short else "_").join(parts))
        if not name or name[0].isdigit() or len(name) > MAX_NAME:
            name = f"q{k}"
        names.append(_fresh(name, taken))
    return names


def _fresh(name: str, taken: set[str]) -> str:
    """`name`, or `name_2`, `name_3`, … : the first not taken (then taken)."""
    candidate, k = name, 2
    while candidate in taken:
        candidate, k = f"{name}_{k}", k + 1
    taken.add(candidate)
    return candidate


def _state_text(system: System, state: tuple[int, ...]) -> str:
    """`P_E S_E, P_D T_D` for activities; data and shared variables as `v=3`."""
    parts = []
    for m in system.machines:
        parts.append(f"{m.name} {m.activity.show(state[m.activity.slot])}")
        parts += [f"{v.name}={v.show(state[v.slot])}" for v in m.data]
    parts += [f"{v.qualname}={v.show(state[v.slot])}" for v in system.shared]
    return ", ".join(parts)


def _why(fix: Fixpoint, target: int, first_violated: np.ndarray, props: list[Property]) -> str:
    reason = int(fix.reason[target])
    if reason == FORBIDDEN:
        return f"violates `{props[int(first_violated[target])].name}`"
    if reason == UNCONTROLLABLE:
        return "then an uncontrollable event could lead to a violation"
    if reason == BLOCKING:
        return "from there no marked state can be reached"
    return "not needed"


@dataclass
class Written:
    """The text appended to the plant's, and the names chosen."""

    text: str
    machine: str
    system: str
    states: int


def supervisor_text(plant: PlantGraph, fix: Fixpoint, q: Quotient, source: str, props: list[Property],
                    first_violated: np.ndarray, marked_text: str) -> Written:
    """The machine `Supervisor` and `system Controlled = … || Supervisor`, to append to `source`."""
    system = plant.system
    activity_values = {a for m in system.machines for a in m.activities}
    code = re.sub(r"(#|//)[^\n]*", "", source)  # names in comments do not clash
    avoid = (set(KEYWORDS) | set(_IDENT.findall(code))) - activity_values
    machine = _fresh("Supervisor", set(avoid))
    sysname = _fresh("Controlled", set(avoid))
    variable = _fresh("state", set(avoid) | {v.name for v in system.variables})
    names = _names(plant, q, avoid | {machine, sysname, variable})
    disabled = _fresh("Disabled", avoid | set(names))
    events = plant.events
    used = {events[e] for out in q.edges for e, _ in out}
    unused = [e for e in events if e not in used]
    unc = [e for e, u in zip(events, plant.uncontrollable) if u]
    lines = [
        "",
        "# ---------------------------------------------------------------- synthesised by esm synthesize",
        f"# The supremal controllable, nonblocking supervisor of plant `{system.name}` for "
        + (", ".join(f"`{p.name}`" for p in props) or "no property (nonblocking only)") + ",",
        f"# marked states: {marked_text}. It allows every step of the plant except those listed as",
        "# forbidden (controllable events whose step would leave the behaviour that can be kept);",
        "# uncontrollable events (" + (", ".join(unc) or "none") + ") are never forbidden.",
        f"# {q.size} supervisor state{'s' if q.size != 1 else ''}; closed loop: {len(q.states)} plant states.",
        f"esm {machine} {{",
        f"  activity {variable} : {{{', '.join(names + ([disabled] if unused else []))}}} = {names[0]}",
        f"  events {', '.join(events)}",
        "  actions {",
    ]
    shown = _members(q, SHOWN)
    plant_out = _plant_edges(plant, np.concatenate(shown) if shown else np.zeros(0, np.int64))
    sizes = np.bincount(q.block, minlength=q.size) if q.size else np.zeros(0, np.int64)
    stopping = _stopping_cells(plant, fix, q)
    for b in range(q.size):
        described = []
        for m in shown[b]:
            forbidden = [f"{events[e]} ({_why(fix, t, first_violated, props)})"
                         for e, t in plant_out.get(int(m), []) if not fix.kept[t]]
            described.append(f"{_state_text(system, plant.graph.states([int(m)])[0])}; forbids "
                             + ("; ".join(forbidden) if forbidden else "nothing"))
        if sizes[b] == 1:
            lines.append(f"    # {names[b]}: {described[0]}")
        else:
            lines.append(f"    # {names[b]} stands for {sizes[b]} plant states:")
            lines += [f"    #   {d}" for d in described]
            if sizes[b] > len(described):
                lines.append(f"    #   … and {sizes[b] - len(described)} more")
        if stopping[b]:
            lines.append("    #   a marked end: the plant stops " + ("here" if sizes[b] == 1 else "in one of these"))
        for e, t in q.edges[b]:
            note = "   # uncontrollable" if plant.uncontrollable[e] else ""
            lines.append(f"    {names[b]} -> {names[t]} : {events[e]}{note}")
    if unused:
        lines.append(f"    # {disabled} is never entered: it keeps in the supervisor's alphabet the plant's "
                     "events that the closed loop never takes, so that the plant cannot take them alone")
        lines += [f"    {disabled} -> {disabled} : {e}" for e in unused]
    lines += ["  }", "}", ""]
    parts = [m.name for m in system.machines] + [machine]
    lines.append(f"system {sysname} = {' || '.join(parts)}")
    ends = [names[b] for b in np.flatnonzero(stopping)]
    if ends:
        # Inside the system's declaration: an `end` at top level would be read in the plant's
        # own system too, which has no supervisor. One declaration per state: no nesting to limit.
        lines[-1] += " {"
        lines.append("  # the marked states where the plant stops: valid ends, not deadlocks")
        lines += [f"  end {machine}@{n}" for n in ends]
        lines.append("}")
    return Written("\n".join(lines) + "\n", machine, sysname, q.size)


def _stopping_cells(plant: PlantGraph, fix: Fixpoint, q: Quotient) -> np.ndarray:
    """Which supervisor states stand for a closed-loop state without a step (a marked end: the
    closed loop is nonblocking). Merged with others by reduction, such a cell may have steps."""
    inside = fix.kept[plant.source] & fix.kept[plant.target]
    moving = np.zeros(plant.states, dtype=bool)
    moving[plant.source[inside]] = True
    cells = np.zeros(q.size, dtype=bool)
    cells[q.block[~moving[q.states]]] = True
    return cells


def _members(q: Quotient, most: int) -> list[np.ndarray]:
    """Per supervisor state, its first `most` plant states (in discovery order)."""
    order = np.argsort(q.block, kind="stable")
    starts = np.searchsorted(q.block[order], np.arange(q.size + 1))
    return [q.states[order[starts[b]: min(starts[b] + most, starts[b + 1])]] for b in range(q.size)]


def _plant_edges(plant: PlantGraph, states: np.ndarray) -> dict[int, list[tuple[int, int]]]:
    """Per plant state of `states`, its edges (event, target), sorted by event."""
    out: dict[int, list[tuple[int, int]]] = {}
    mine = np.flatnonzero(np.isin(plant.source, states))
    order = mine[np.lexsort((plant.event[mine], plant.source[mine]))]
    for s, e, t in zip(plant.source[order], plant.event[order], plant.target[order]):
        out.setdefault(int(s), []).append((int(e), int(t)))
    return out
