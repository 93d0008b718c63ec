"""The synchronous product of section 6: initial state, enabled steps, next states.

This is the only view of a model that the explorers (and the timed run of the gaits) see.
A state is a tuple of ints, one per variable in `System.variables` order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

from ..lang.evaluate import EvalError, compile_expr, compile_target
from ..lang.model import Action, System, Variable

State = tuple[int, ...]


@dataclass(frozen=True)
class Step:
    """A step of the product: one local action, or a handshake of a send and a receive.

    `actions` holds one action (local) or two (send, receive). `value` is the code of the value
    passed by a handshake into a data variable (None for a command label)."""

    actions: tuple[Action, ...]
    value: int | None = None

    @property
    def kind(self) -> str:
        return "handshake" if len(self.actions) == 2 else "local"

    @property
    def machines(self) -> tuple[str, ...]:
        return tuple(a.machine for a in self.actions)

    @property
    def event(self) -> str | None:
        """The event label of the step: a local event, or the command passed by a handshake."""
        return self.actions[0].event

    @property
    def channel(self) -> str | None:
        return self.actions[0].channel if self.kind == "handshake" else None


@dataclass(frozen=True)
class RuntimeFault:
    """An enabled step that cannot be taken: a value outside its type, or a division by zero."""

    step: Step
    message: str


class Product:
    """Successor function of a checked `System`, with per-activity indexes of the actions."""

    def __init__(self, system: System):
        self.system = system
        self.variables: list[Variable] = system.variables
        self._guards = {}
        self._local: list[list[list]] = []  # machine -> activity code -> [(action, guard, updates)]
        self._sends: dict[int, list] = {}
        for m in system.machines:
            per_activity: list[list] = [[] for _ in range(m.activity.type.size)]
            for a in m.actions:
                if a.op in ("none", "event", "assign"):
                    per_activity[a.source].append(self._compiled(a))
            self._local.append(per_activity)
        # Handshakes grouped by the sending machine and its source activity, so that a state only
        # looks at those its machines' activities allow; within a group, system order is kept,
        # so steps come in the order of `system.handshakes`.
        index = {m.name: i for i, m in enumerate(system.machines)}
        self._handshakes: list[dict[int, list[tuple]]] = [{} for _ in system.machines]
        for h in system.handshakes:
            group = self._handshakes[index[h.send.machine]]
            group.setdefault(h.send.source, []).append(self._compiled_handshake(h))
        self._activity_slot = [m.activity.slot for m in system.machines]

    # -- compilation of actions into closures

    def _guard(self, action: Action):
        return compile_expr(action.guard)

    def _compiled(self, a: Action):
        guard = self._guard(a)
        updates = tuple((compile_target(t), compile_expr(e), self.variables[t if isinstance(t, int) else t.slots[0]])
                        for t, e in a.assignments)
        act_slot = self.system.machine(a.machine).activity.slot
        return (a, guard, updates, act_slot)

    def _compiled_handshake(self, h):
        s, r = h.send, h.receive
        s_slot = self.system.machine(s.machine).activity.slot
        r_slot = self.system.machine(r.machine).activity.slot
        term = compile_expr(s.term) if s.term is not None else None
        target = self.variables[r.target] if r.target is not None else None
        return (s, r, self._guard(s), self._guard(r), s_slot, r_slot, term, target)

    # -- the successor function

    def initial(self) -> State:
        return self.system.initial_state()

    def successors(self, state: State) -> Iterator[tuple[Step, State] | RuntimeFault]:
        """Every step enabled in `state`, in a fixed order (machines, then actions; then handshakes),
        each with its next state — or a RuntimeFault for an enabled step that cannot be taken."""
        for mi, per_activity in enumerate(self._local):
            for a, guard, updates, act_slot in per_activity[state[self._activity_slot[mi]]]:
                try:
                    if not guard(state):
                        continue
                    new = list(state)
                    written: set[int] = set()
                    for target, fn, var in updates:
                        value, slot = fn(state), target(state)  # a run-time index: in the old state
                        if not var.type.lo <= value <= var.type.hi:
                            yield RuntimeFault(Step((a,)), _range_message(self.variables[slot], value))
                            break
                        if slot in written:
                            yield RuntimeFault(Step((a,)), f"`{self.variables[slot].name}` is assigned "
                                               f"twice in action `{a.text}`")
                            break
                        written.add(slot)
                        new[slot] = value
                    else:
                        new[act_slot] = a.dest
                        yield Step((a,)), tuple(new)
                except EvalError as exc:
                    yield RuntimeFault(Step((a,)), f"{exc} in action `{a.text}`")
        for mi, by_source in enumerate(self._handshakes):
            yield from self._handshake_steps(state, by_source.get(state[self._activity_slot[mi]], ()))

    def _handshake_steps(self, state: State, handshakes: list[tuple]
                         ) -> Iterator[tuple[Step, State] | RuntimeFault]:
        for s, r, s_guard, r_guard, s_slot, r_slot, term, target in handshakes:
            if state[r_slot] != r.source:
                continue
            try:
                if not (s_guard(state) and r_guard(state)):
                    continue
                new = list(state)
                value = None
                if target is not None:
                    value = term(state)
                    if not target.type.lo <= value <= target.type.hi:
                        yield RuntimeFault(Step((s, r), value), _range_message(target, value))
                        continue
                    new[target.slot] = value
                new[s_slot] = s.dest
                new[r_slot] = r.dest
                yield Step((s, r), value), tuple(new)
            except EvalError as exc:
                yield RuntimeFault(Step((s, r)), f"{exc} in handshake `{s.text}` / `{r.text}`")

    def steps(self, state: State) -> list[tuple[Step, State]]:
        """The steps enabled in `state` that can be taken (run-time faults left out)."""
        return [x for x in self.successors(state) if not isinstance(x, RuntimeFault)]


def _range_message(var: Variable, value: int) -> str:
    return f"value {value} is outside the type {var.type} of {var.qualname}"
