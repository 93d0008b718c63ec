"""`esm simulate --html OUT.html`: the simulator as one self-contained file, with no server.

The reachable product is explored once (breadth first, at most MAX_HTML_STATES states) and
embedded in the page: per state, its variables' values as shown, its activities, the invariants
it violates and its successors; per distinct step, its label and its trace fields. The page's
LocalSession (static/app.js) then steps through it as the server would. The stick figure needs
the server (its poses come from the inverse kinematics), so a saved page has none."""
from __future__ import annotations

from collections import deque
from typing import Any

from ..base.errors import EsmError
from ..base.files import atomic_output
from ..check.product import Product, RuntimeFault, State, Step
from ..check.reference import valid_end
from ..check.trace import Trace
from ..check.verdicts import failing_invariants
from ..lang.model import System
from .page import render_page
from .picture import machines_picture
from .session import Session

__all__ = ["MAX_HTML_STATES", "PageTooLarge", "offline_model", "write_page"]

MAX_HTML_STATES = 20_000  # about 4 MB of page for the philosophers' kind of state; more is no mail


class PageTooLarge(EsmError):
    """The reachable product has more states than a saved page embeds; exit 3, as for a limit."""

    exit_code = 3


def write_page(path: str, system: System, spec: str, trace: Trace | None = None) -> int:
    """Write the self-contained page; the number of states embedded."""
    model = offline_model(system, trace)
    view = Session(system, trace).view()
    text = render_page({"mode": "local", "spec": spec, "svg": machines_picture(system),
                        "model": model, "view": view, "gait": False})
    with atomic_output(path) as out:
        out.write(text)
    return len(model["states"])


def offline_model(system: System, trace: Trace | None = None,
                  max_states: int = MAX_HTML_STATES) -> dict[str, Any]:
    """The reachable product of `system` as the page's LocalSession reads it."""
    product = Product(system)
    session = Session(system)  # for the views of steps and states, worded as on the server
    failing = failing_invariants(system)
    invariants = [p.name for p in system.properties if p.kind == "invariant"]
    ids: dict[State, int] = {product.initial(): 0}
    order: list[State] = [product.initial()]
    steps: dict[tuple, int] = {}
    step_records: list[dict[str, Any]] = []
    records: list[dict[str, Any]] = []

    def step_id(step: Step, before: State, after: State | None) -> int:
        key = (tuple((a.machine, a.index) for a in step.actions), step.values, step.channel, step.place,
               step.repeat)  # a trace's folded run of ticks is a step of its own
        if key not in steps:
            steps[key] = len(step_records)
            fields = Trace(system, before, [(step, after if after is not None else before)]) \
                .to_dict()["steps"][0]
            for drop in ("index", "changed", "state"):
                fields.pop(drop)
            step_records.append({"view": session._step_json(step), "trace": fields})
        return steps[key]

    queue = deque([product.initial()])
    while queue:
        state = queue.popleft()
        successors = []
        for item in product.successors(state):
            if isinstance(item, RuntimeFault):
                successors.append([step_id(item.step, state, None), -1, item.message])
                continue
            step, nxt = item
            if nxt not in ids:
                if len(ids) >= max_states:
                    raise PageTooLarge(
                        f"--html: system {system.name} has more than {max_states:,} reachable states, "
                        f"the most a saved page embeds; simulate it with the server instead (leave "
                        f"out --html), or make the spec's ranges smaller")
                ids[nxt] = len(order)
                order.append(nxt)
                queue.append(nxt)
            successors.append([step_id(step, state, nxt), ids[nxt]])
        records.append({"n": successors})
    variables = session._variables(product.initial(), None)
    for state, record in zip(order, records):
        record["v"] = [v["value"] for v in session._variables(state, None)]
        record["a"] = [state[m.activity.slot] for m in system.machines]
        record["bad"] = [invariants.index(name) for name in failing(state)]
        record["d"] = list(system.decode(state).values())
        if not record["n"] and valid_end(system, state):
            record["e"] = 1  # a valid end (`end F`): no deadlock
    activity_vars = [next(k for k, v in enumerate(variables) if v["name"] == m.activity.qualname)
                     for m in system.machines]
    history = [[step_id(s, b, a), ids[a]] for (s, a), b in zip(trace.steps, trace.states)] \
        if trace is not None else []
    return {
        "system": system.name,
        "machines": [m.name for m in system.machines],
        "activity_vars": activity_vars,
        "variables": [{"name": v["name"], "machine": v["machine"], "kind": v["kind"]} for v in variables],
        "trace_vars": [v.qualname for v in system.variables],
        "timed": system.timed,
        "timeunit": system.timeunit,
        "invariants": [{"name": p.name, "text": p.text} for p in system.properties if p.kind == "invariant"],
        "steps": step_records,
        "states": records,
        "history": history,
        "loop_start": trace.loop_start if trace is not None else None,
        "violation": trace.violation if trace is not None else None,
        "verdict": Session(system, trace).verdict() if trace is not None else None,
    }
