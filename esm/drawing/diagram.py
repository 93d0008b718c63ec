"""State diagrams as Graphviz graphs: the machines of a system, and its reachable product.

The *machines view* draws every ESM of a system as a cluster (activities as nodes, actions as
edges labelled `[guard] operation`) with each channel drawn once, from the machine that sends on
it to the one that receives — the picture of the seed's Figure 8.4. The *product view* draws the
reachable synchronous product with its initial state, deadlocks and property violations marked.
Either view can highlight a trace (e.g. a counterexample from `esm check --trace-out`).

Graphs are `graphviz.Digraph` objects built from plain data; only `render` and the SVG helpers
run Graphviz's `dot` program. Node and cluster names are generated (`m0_a1`, `s5`), never taken
from the spec, so that names such as `Leg[0]` cannot collide with the DOT syntax.
"""
from __future__ import annotations

import os
import subprocess
from collections import defaultdict
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Hashable, Sequence, TextIO

import graphviz

from ..base.errors import EsmError, InputError, did_you_mean
from ..base.files import atomic_output
from ..base.progress import Progress
from ..base.text import count
from ..check.product import State, Step
from ..check.reference import DEFAULT_MAX_STATES, StateGraph, explore
from ..check.trace import Trace, queue_text, step_label, unfolded_ticks
from ..check.verdicts import failing_invariants
from ..lang.model import Action, Machine, System

__all__ = ["DEFAULT_MAX_NODES", "FORMATS", "DiagramTooLarge", "GraphvizMissing", "ProductView",
           "action_label", "channel_ends", "step_text", "machines_graph", "machines_svg", "merge_self_loops",
           "product_graph", "render", "svg"]

DEFAULT_MAX_NODES = 200
FORMATS = ("svg", "png", "pdf", "dot")

TRACE_COLOR = "#1f5fd6"
CHANNEL_COLOR = "#7a7a7a"
DEADLOCK_FILL = "#f9c98b"
VIOLATION_FILL = "#f4a6a6"
MAX_STEP_NUMBERS = 6  # step numbers shown on one edge before "…"


class DiagramTooLarge(EsmError):
    """The product has more states than the diagram's threshold; exit code 3, as for a limit."""

    exit_code = 3


class GraphvizMissing(EsmError):
    """Graphviz's `dot` is not installed; the `.dot` source was written all the same."""


# ---------------------------------------------------------------- labels


def _updates(action: Action) -> str:
    """The action's update block as written, `{ y := e }`, or ""."""
    return f"{{ {action.update_text} }}" if action.update_text else ""


def action_label(action: Action) -> str:
    """`[guard] operation { updates }` as written, each part only when there is one; `τ` for a
    bare internal step."""
    guard = f"[{action.guard_text}]" if action.guard_text else ""
    label = " ".join(part for part in (guard, action.op_text, _updates(action)) if part) or "τ"
    return f"{label} {action.bounds_text}" if action.timed else label  # section 16: `press [2, 4]`


def step_text(step: Step, system: System) -> str:
    """A step as the product view and the simulator's step buttons show it: the trace's label
    (the event, the handshake, every participant's operation) with each action's update block;
    an internal step without an operation shows its guard, since `τ` alone would not tell
    apart a machine's several internal steps."""
    if step.kind in ("tick", "drop") or not step.actions:
        return step_label(step, system)
    parts = []
    for action in step.actions:
        operation = action.op_text or ("" if action.update_text else "τ")
        if step.kind == "local" and not action.op_text and action.guard_text:
            operation = f"{operation} [{action.guard_text}]" if operation else f"[{action.guard_text}]"
        parts.append(" ".join(p for p in (operation, _updates(action)) if p))
    return " / ".join(parts)


def _numbered(label: str, numbers: Sequence[int]) -> str:
    """The label with the trace's step numbers in front: `(1, 4) c_E?alpha_E`."""
    if not numbers:
        return label
    shown = ", ".join(map(str, numbers[:MAX_STEP_NUMBERS]))
    more = ", …" if len(numbers) > MAX_STEP_NUMBERS else ""
    return f"({shown}{more}) {label}"


def _lines(*parts: str) -> str:
    """A multi-line DOT label from plain text lines (each escaped, so backslashes stay literal)."""
    return "\\n".join(graphviz.escape(p) for p in parts if p)


def _action_key(action: Action) -> tuple[str, int]:
    return (action.machine, action.index)


def _step_key(step: Step) -> tuple:
    # Actions are mutable dataclasses (unhashable), so a step is identified by its actions'
    # (machine, index) pairs and the value it passes.
    return (tuple(_action_key(a) for a in step.actions), step.values, step.channel, step.place)


# ---------------------------------------------------------------- the machines view


def machines_graph(system: System, trace: Trace | None = None) -> graphviz.Digraph:
    """Every machine of `system` as a cluster, with the channels between them.

    With `trace`, the actions the trace used are drawn bold in blue, labelled with the numbers of
    the steps that used them."""
    g = graphviz.Digraph(name=_dot_name(system.name), comment=f"machines of system {system.name}")
    g.attr(compound="true", rankdir="TB", fontname="Helvetica", newrank="true", forcelabels="true",
           label=_lines(f"system {system.name}: {count(len(system.machines), 'machine')}"), labelloc="t")
    g.attr("node", shape="ellipse", fontname="Helvetica", fontsize="12")
    g.attr("edge", fontname="Helvetica", fontsize="10")
    used = _actions_used(trace)
    for i, machine in enumerate(system.machines):
        _machine_cluster(g, i, machine, used)
    _in_system_order(g, len(system.machines))
    for channel, (si, send), (ri, receive) in channel_ends(system):
        g.edge(_activity_id(si, send.source), _activity_id(ri, receive.source),
               # an xlabel is placed beside the clipped edge; a label would float where the
               # unclipped edge would have run, far from the line
               xlabel=_lines(channel), ltail=f"cluster_m{si}", lhead=f"cluster_m{ri}",
               style="dashed", color=CHANNEL_COLOR, fontcolor=CHANNEL_COLOR, penwidth="1.5",
               arrowhead="vee", constraint="false", **{"class": "channel"})
    return g


def _machine_cluster(g: graphviz.Digraph, i: int, machine: Machine,
                     used: dict[tuple[str, int], list[int]]) -> None:
    """One machine as `cluster_m<i>`: an entry arrow to the initial activity, then its actions."""
    with g.subgraph(name=f"cluster_m{i}") as c:
        c.attr(label=_lines(machine.name), style="rounded", color="#444444", fontname="Helvetica-Bold")
        c.node(f"m{i}_init", label="", shape="point", width="0.12", **{"class": "entry"})
        for code, activity in enumerate(machine.activities):
            initial = code == machine.activity.init
            c.node(_activity_id(i, code), label=_lines(activity), penwidth="2" if initial else "1",
                   **{"class": "activity initial" if initial else "activity"})
        c.edge(f"m{i}_init", _activity_id(i, machine.activity.init), **{"class": "entry"})
        for group in merge_self_loops(machine.actions, lambda a: (a.source, a.dest)):
            action = group[0]
            numbered = [(a, used.get(_action_key(a), [])) for a in group]
            c.edge(_activity_id(i, action.source), _activity_id(i, action.dest),
                   label=_loop_label([_numbered(action_label(a), s) for a, s in numbered]),
                   **_edge_style("action", any(s for _, s in numbered), len(group) > 1))


def _in_system_order(g: graphviz.Digraph, machines: int) -> None:
    """Clusters left to right in the order of the `system` declaration. Left alone, dot places
    them wherever its crossing count prefers; an invisible node above them, whose out-edges to
    the entry points must keep their order (`ordering=out`), fixes it."""
    if machines < 2:
        return
    g.node("machine_order", shape="point", style="invis", width="0", height="0", ordering="out")
    for i in range(machines):
        g.edge("machine_order", f"m{i}_init", style="invis", **{"class": "order"})


def merge_self_loops(items: list, ends: Callable[[Any], tuple[Hashable, Hashable]]) -> list[list]:
    """The edges to draw, in order: each edge alone, except that the self-loops of one node are
    one group, drawn as one loop with a label line each (dot would nest the loops and run
    their labels together)."""
    groups: list[list] = []
    loops: dict[Hashable, list] = {}
    for item in items:
        source, dest = ends(item)
        if source != dest:
            groups.append([item])
        elif source in loops:
            loops[source].append(item)
        else:
            loops[source] = [item]
            groups.append(loops[source])
    return groups


def _edge_style(kind: str, on_trace: bool, merged: bool) -> dict[str, str]:
    """An action or step edge: bold blue on the trace; classes say what it is (for SVG styling)."""
    cls = f"{kind} trace" if on_trace else kind
    style = {"color": TRACE_COLOR, "fontcolor": TRACE_COLOR, "penwidth": "2.5"} if on_trace else {}
    return {**style, "class": cls + (" merged" if merged else "")}


def _loop_label(lines: list[str]) -> str:
    """A label of one line per action, left-aligned when there are several (`\\l` ends a line)."""
    if len(lines) == 1:
        return _lines(lines[0])
    return "".join(graphviz.escape(line) + "\\l" for line in lines)


def _activity_id(machine_index: int, code: int) -> str:
    return f"m{machine_index}_a{code}"


def _dot_name(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in name) or "G"


def _actions_used(trace: Trace | None) -> dict[tuple[str, int], list[int]]:
    """For each action a trace used, the (1-based) numbers of the steps that used it."""
    used: dict[tuple[str, int], list[int]] = defaultdict(list)
    if trace is not None:
        for number, (step, _) in enumerate(trace.steps, start=1):
            for action in step.actions:
                used[_action_key(action)].append(number)
    return used


def channel_ends(system: System) -> list[tuple[str, tuple[int, Action], tuple[int, Action]]]:
    """Each channel with a sender and a receiver in `system`: (name, (machine index, first send),
    (machine index, first receive)), in the order the machines declare their channels."""
    sends: dict[str, tuple[int, Action]] = {}
    receives: dict[str, tuple[int, Action]] = {}
    order: list[str] = []
    for i, machine in enumerate(system.machines):
        order.extend(c for c in machine.channels if c not in order)
        for action in machine.actions:
            ends = sends if action.op == "send" else receives if action.op == "receive" else None
            if ends is not None and action.channel is not None:
                ends.setdefault(action.channel, (i, action))
    return [(c, sends[c], receives[c]) for c in order if c in sends and c in receives]


# ---------------------------------------------------------------- the product view


@dataclass
class _Node:
    """A node of the product view: one product state, or a group of them in a quotient."""

    states: list[int] = field(default_factory=list)
    initial: bool = False
    deadlocks: int = 0  # how many of its states are deadlocks
    violates: dict[str, int] = field(default_factory=dict)  # property -> how many states violate it
    on_trace: bool = False


@dataclass
class _Edge:
    source: Hashable
    dest: Hashable
    label: str
    count: int = 0
    trace_steps: list[int] = field(default_factory=list)


def product_graph(system: System, trace: Trace | None = None, max_nodes: int = DEFAULT_MAX_NODES,
                  group: Sequence[str] | None = None) -> graphviz.Digraph:
    """The reachable product of `system` as a graph: a node per state, an edge per transition.

    The initial state has an entry arrow, deadlocks are orange and states that violate an
    invariant red (each names the properties it violates); `trace` is drawn bold in blue with
    numbered steps. A product of more than `max_nodes` states raises DiagramTooLarge. With
    `group` (machine names) the quotient is drawn instead: one node per combination of those
    machines' activities, one edge per distinct (group, label, group) transition."""
    machines = _group_machines(system, group)
    states = _reachable(system, max_nodes if machines is None else None)
    nodes, edges = _view(system, states, machines)
    if len(nodes) > max_nodes:
        raise DiagramTooLarge(_too_large_message(
            system, f"the quotient by {', '.join(machines or ())} has {len(nodes)} groups", max_nodes))
    if trace is not None:
        _mark_trace(system, states, machines, nodes, edges, trace)
    return _draw_product(system, states, machines, nodes, edges)


def _group_machines(system: System, group: Sequence[str] | None) -> list[str] | None:
    """The machines a quotient groups by, checked; None for the full product."""
    if group is None:
        return None
    names = [m.name for m in system.machines]
    chosen = [g.strip() for g in group if g.strip()]
    if not chosen:
        raise InputError("--group needs at least one machine name")
    for name in chosen:
        if name not in names:
            hint = did_you_mean(name, names)
            raise InputError(f"no machine `{name}` in system `{system.name}` (machines: "
                             f"{', '.join(names)})" + (f"; {hint}" if hint else ""))
    return list(dict.fromkeys(chosen))


def _reachable(system: System, max_nodes: int | None) -> StateGraph:
    """Explore the whole product (never stopping at the first violation, since every state is
    drawn), stopping early when it has more than `max_nodes` states."""
    limit = DEFAULT_MAX_STATES if max_nodes is None else max_nodes
    result = explore(system, keep_graph=True, max_states=limit, stop_early=False)
    if result.interrupted:
        raise KeyboardInterrupt
    assert result.graph is not None
    if max_nodes is not None and result.limit_reached:
        raise DiagramTooLarge(_too_large_message(
            system, f"the product has more than {max_nodes} states", max_nodes))
    if result.limit_reached:
        raise DiagramTooLarge(f"system `{system.name}`: the product has more than "
                              f"{DEFAULT_MAX_STATES:,} states, too many to explore for a quotient; "
                              f"check it with `esm check` instead")
    return result.graph


def _too_large_message(system: System, what: str, max_nodes: int) -> str:
    example = ",".join(m.name for m in system.machines[:2])
    return (f"system `{system.name}`: {what}, over the diagram's limit of {max_nodes} (a diagram "
            f"that large is not readable). To proceed: raise the limit with --max-nodes N "
            f"(max_nodes=N in Python), draw the quotient by some machines' activities with "
            f"--group {example} (group=[...]), or check it without a picture with `esm check`.")


def _node_key(system: System, state: State, index: int, machines: list[str] | None) -> Hashable:
    if machines is None:
        return index
    return tuple(system.activity_of(state, m) for m in machines)


def _view(system: System, graph: StateGraph, machines: list[str] | None
          ) -> tuple[dict[Hashable, _Node], dict[tuple, _Edge]]:
    """The nodes (with their marks) and edges to draw; in a quotient, equal edges are merged."""
    keys = [_node_key(system, s, i, machines) for i, s in enumerate(graph.states)]
    nodes: dict[Hashable, _Node] = {}
    for i, key in enumerate(keys):
        nodes.setdefault(key, _Node()).states.append(i)
    nodes[keys[0]].initial = True
    has_step = {src for src, _, _ in graph.edges}
    violated = _violations(system, graph.states)
    for i, key in enumerate(keys):
        node = nodes[key]
        node.deadlocks += i not in has_step
        for p in violated[i]:
            node.violates[p] = node.violates.get(p, 0) + 1
    edges: dict[tuple, _Edge] = {}
    for src, step, dst in graph.edges:
        ident = _edge_ident(system, keys[src], step, keys[dst], machines)
        edge = edges.setdefault(ident, _Edge(keys[src], keys[dst], step_text(step, system)))
        edge.count += 1
    return nodes, edges


def _edge_ident(system: System, src: Hashable, step: Step, dst: Hashable,
                machines: list[str] | None) -> tuple:
    """What makes two transitions one edge: the same step in the full product, the same label
    in a quotient."""
    if machines is None:
        return (src, _step_key(step), dst)
    return (src, step_text(step, system), dst)


def _violations(system: System, states: list[State]) -> list[list[str]]:
    """For each state, the invariants it violates (a run-time error while evaluating counts as a
    violation, as it does for the checker)."""
    failing = failing_invariants(system)
    return [failing(state) for state in states]


def _mark_trace(system: System, graph: StateGraph, machines: list[str] | None,
                nodes: dict[Hashable, _Node], edges: dict[tuple, _Edge], trace: Trace) -> None:
    """Mark the nodes and edges along `trace`, numbering the edges by step."""
    index = {s: i for i, s in enumerate(graph.states)}

    def key(state: State) -> Hashable:
        return _node_key(system, state, index[state], machines)

    missing = [s for s in trace.states if s not in index]
    if missing:
        raise InputError(f"the trace leaves the reachable product of `{system.name}`")
    previous = trace.initial
    nodes[key(previous)].on_trace = True
    for number, (step, state) in unfolded_ticks(trace):  # a run of ticks: each tick's edge
        ident = _edge_ident(system, key(previous), step, key(state), machines)
        edges[ident].trace_steps.append(number)
        nodes[key(state)].on_trace = True
        previous = state


def _draw_product(system: System, graph: StateGraph, machines: list[str] | None,
                  nodes: dict[Hashable, _Node], edges: dict[tuple, _Edge]) -> graphviz.Digraph:
    g = graphviz.Digraph(name=_dot_name(system.name) + "_product",
                         comment=f"reachable product of system {system.name}")
    g.attr(rankdir="TB", fontname="Helvetica", labelloc="t",
           label=_lines(_product_title(system, graph, machines, nodes, edges),
                        "entry arrow: initial · orange: deadlock · red: violates a property"
                        " · blue: trace"))
    g.attr("node", shape="box", style="rounded", fontname="Helvetica", fontsize="11")
    g.attr("edge", fontname="Helvetica", fontsize="9")
    ids = {key: f"s{n}" for n, key in enumerate(nodes)}
    g.node("init", label="", shape="point", width="0.12", **{"class": "entry"})
    for key, node in nodes.items():
        g.node(ids[key], label=_lines(*_state_lines(system, graph, key, node, machines)),
               tooltip=_tooltip(node), **_node_style(node))
        if node.initial:
            g.edge("init", ids[key], **{"class": "entry"})
    for group in merge_self_loops(list(edges.values()), lambda e: (e.source, e.dest)):
        edge = group[0]
        labels = [_numbered(e.label if e.count == 1 or machines is None else f"{e.label} ×{e.count}",
                            e.trace_steps) for e in group]
        g.edge(ids[edge.source], ids[edge.dest], label=_loop_label(labels),
               **_edge_style("step", any(e.trace_steps for e in group), len(group) > 1))
    return g


def _product_title(system: System, graph: StateGraph, machines: list[str] | None,
                   nodes: dict, edges: dict) -> str:
    counts = f"{count(len(graph.states), 'state')}, {count(len(graph.edges), 'transition')}"
    if machines is None:
        return f"system {system.name}: reachable product, {counts}"
    return (f"system {system.name}: reachable product ({counts}) grouped by the activities of "
            f"{', '.join(machines)}: {count(len(nodes), 'group')}, {count(len(edges), 'edge')}")


def _state_lines(system: System, graph: StateGraph, key: Hashable, node: _Node,
                 machines: list[str] | None) -> list[str]:
    """A state: its activities on one line, its data values on the next, then its marks."""
    if machines is None:
        state = graph.states[node.states[0]]
        lines = [" ".join(system.activity_of(state, m.name) for m in system.machines),
                 _data_line(system, state), _timer_line(system, state)]
    else:
        lines = [" ".join(key), count(len(node.states), "state")]  # type: ignore[arg-type]
    # In a quotient, a mark says how many of the group's states it concerns.
    def among(how_many: int) -> str:
        return "" if machines is None else f" ({how_many} of {len(node.states)})"

    if node.deadlocks:
        lines.append("deadlock" + among(node.deadlocks))
    lines.extend(f"✗ {p}{among(n)}" for p, n in node.violates.items())
    return lines


def _data_line(system: System, state: State) -> str:
    """`y_E=S_E y_D=S_D turn=1 k=[S_E, T_E]`: data variables (qualified only when a name is not
    unique), shared variables, and each fifo channel's queue, head first."""
    data = [v for m in system.machines for v in m.data]
    names = [v.name for v in data]
    parts = [f"{v.name if names.count(v.name) == 1 else v.qualname}={v.show(state[v.slot])}"
             for v in data + system.shared]
    parts += [f"{name}={queue_text(system, ch, state)}" for name, ch in system.channels.items()
              if ch.kind == "fifo"]
    return " ".join(parts)


def _timer_line(system: System, state: State) -> str:
    """`timers alpha_E=12 Down→Ok=3`: the timers that are counting (section 16), each named by its
    action's operation (or its arrow, for an action without one), machine-qualified only where
    that is not unique. A timer at 0 is left out: it is the state's only part not shown, and
    every other timer is, so states that differ look different."""
    names = _timer_names(system)
    counting = [f"{names[v.slot]}={v.show(state[v.slot])}" for v in system.timers if state[v.slot]]
    return "timers " + " ".join(counting) if counting else ""


def _timer_names(system: System) -> dict[int, str]:
    """Each timer's slot with a short name for it (see _timer_line)."""
    owners = [(m, a) for m in system.machines for a in m.actions if a.timer is not None]
    short = {a.timer: a.op_text or f"{m.activity.show(a.source)}→{m.activity.show(a.dest)}" for m, a in owners}
    taken = [short[a.timer] for _, a in owners]
    return {a.timer: short[a.timer] if taken.count(short[a.timer]) == 1 else f"{m.name}.{short[a.timer]}"
            for m, a in owners}  # type: ignore[misc]


def _tooltip(node: _Node) -> str:
    shown = ", ".join(f"#{i}" for i in node.states[:20]) + (", …" if len(node.states) > 20 else "")
    return f"product state {shown}" if len(node.states) == 1 else f"product states {shown}"


def _node_style(node: _Node) -> dict[str, str]:
    classes = ["state"] + [name for name, on in (("initial", node.initial), ("deadlock", node.deadlocks > 0),
                                                 ("violation", bool(node.violates)),
                                                 ("trace", node.on_trace)) if on]
    style: dict[str, str] = {"class": " ".join(classes)}
    fill = VIOLATION_FILL if node.violates else DEADLOCK_FILL if node.deadlocks else None
    if fill:
        style.update(style="rounded,filled", fillcolor=fill)
    if node.on_trace:
        style.update(color=TRACE_COLOR, penwidth="2.5")
    elif node.initial:
        style.update(penwidth="2")
    return style


@dataclass
class ProductView:
    """The product diagram of a system, for Python and Jupyter (which shows it as SVG).

        >>> import esm
        >>> from esm.drawing.diagram import ProductView
        >>> view = ProductView(esm.load("specs/biped.esm").system())
        >>> view.graph.name
        'Biped_product'
    """

    system: System
    trace: Trace | None = None
    max_nodes: int = DEFAULT_MAX_NODES
    group: Sequence[str] | None = None

    @cached_property
    def graph(self) -> graphviz.Digraph:
        """The diagram (the product is explored once, on first use)."""
        return product_graph(self.system, self.trace, self.max_nodes, self.group)

    def render(self, path: str | os.PathLike) -> list[Path]:
        return render(self.graph, path)

    def _repr_svg_(self) -> str | None:
        return svg(self.graph)


# ---------------------------------------------------------------- rendering


def svg(graph: graphviz.Digraph) -> str | None:
    """The graph as SVG text, or None when Graphviz's `dot` is not installed (so that Jupyter
    falls back to the text form instead of showing an error)."""
    try:
        return graph.pipe(format="svg", quiet=True).decode("utf-8")
    except graphviz.ExecutableNotFound:
        return None


def machines_svg(system: System) -> str | None:
    """The machines view of `system` as SVG (None without Graphviz); used by `_repr_svg_`."""
    return svg(machines_graph(system))


def output_format(path: str | os.PathLike) -> str:
    """The format an output path asks for, from its suffix; an InputError for any other suffix."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise InputError(f"{path}: cannot tell the format from the suffix; use one of "
                         + ", ".join(f".{f}" for f in FORMATS))
    return suffix


def render(graph: graphviz.Digraph, path: str | os.PathLike, report: TextIO | None = None) -> list[Path]:
    """Write `graph` to `path` (.svg, .png, .pdf or .dot) and return the files written.

    The DOT source is always written, beside `path` with the suffix `.dot`, before Graphviz runs;
    without Graphviz's `dot` program the result is GraphvizMissing, and the `.dot` file stays.
    With `report` (stderr, say), a graph that `dot` may take minutes on is announced first, and
    a progress line shows while `dot` runs longer than a second."""
    target = Path(path)
    fmt = output_format(target)
    source = target.with_suffix(".dot")
    with atomic_output(source) as out:
        out.write(graph.source)
    if fmt == "dot":
        return [source]
    nodes, edges = layout_size(graph)
    if report is not None and nodes > SLOW_LAYOUT_NODES:
        print(f"esm: warning: {nodes} nodes and {edges} edges: Graphviz's `dot` may take minutes "
              f"to lay this out; draw the quotient by some machines (--group M1,M2), or write "
              f"only the source with -o {source}", file=report)
    progress = Progress(lambda: f"dot: laying out {nodes} nodes and {edges} edges, "
                                f"{progress.elapsed:.0f} s…", stream=report, enabled=report is not None)
    try:
        data = _run_dot(graph, fmt, source, target, progress.tick)
    finally:
        progress.done()
    with atomic_output(target, "wb") as out:
        out.write(data)
    return [source, target]


SLOW_LAYOUT_NODES = 150  # dot took 6 minutes on 474 states; at 150 it takes seconds


def layout_size(graph: graphviz.Digraph) -> tuple[int, int]:
    """The nodes and edges that `dot` will lay out, counted from the statements we generated
    (node ids are ours, never the spec's names, so a `->` is always an edge)."""
    nodes = edges = 0
    for line in graph.body:
        statement = line.strip()
        if " -> " in statement:
            edges += 1
        elif statement and not statement.startswith(("subgraph", "}", "graph", "node", "edge", "//")) \
                and "=" not in statement.split("[", 1)[0]:
            nodes += 1
    return nodes, edges


def _run_dot(graph: graphviz.Digraph, fmt: str, source: Path, target: Path,
             waiting: Callable[[], None]) -> bytes:
    """`dot -T<fmt>` on the graph's source; `waiting()` is called about twice a second while it
    runs, and Ctrl-C stops it (rather than leaving it running after esm has exited)."""
    try:
        proc = subprocess.Popen(["dot", f"-T{fmt}"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)
    except FileNotFoundError:
        raise GraphvizMissing(
            f"Graphviz's `dot` program was not found on PATH, so {target} was not made; the diagram's "
            f"source was written to {source}. Install Graphviz (Debian/Ubuntu: "
            f"`sudo apt-get install graphviz`; macOS: `brew install graphviz`) and run "
            f"`dot -T{fmt} {source} -o {target}`, or ask for `-o {source}` only.") from None
    text: bytes | None = graph.source.encode("utf-8")
    try:
        while True:
            try:
                data, errors = proc.communicate(text, timeout=0.5)
                break
            except subprocess.TimeoutExpired:
                text = None  # sent already: a retry only waits
                waiting()
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    if proc.returncode != 0:
        detail = errors.decode("utf-8", "replace").strip()
        raise EsmError(f"Graphviz's `dot` failed on {source}: {detail or f'exit status {proc.returncode}'}")
    return data
