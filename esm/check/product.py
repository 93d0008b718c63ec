"""The synchronous product of section 6: initial state, enabled steps, next states.

This is the only view of a model that the explorers (and the timed run of the gaits) see.
A state is a tuple of ints, one per variable in `System.variables` order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

from ..lang.evaluate import EvalError, compile_expr, compile_target
from ..lang.model import Action, System, Variable
from .moves import moves_of

State = tuple[int, ...]


@dataclass(frozen=True)
class Step:
    """A step of the product: the actions of the machines that move together (one local action,
    a handshake's send and receive, every participant of a sync or a broadcast; none for a
    lossy channel's drop). `values` are the codes of the message's values, `value` the first
    (None for a command label). `repeat`: the times the step is taken in a row, more than 1 only
    for a run of ticks folded into one step of a trace (esm.check.trace.fold_ticks)."""

    actions: tuple[Action, ...]
    value: int | None = None
    move_kind: str = ""
    move_channel: str | None = None
    values: tuple[int, ...] = ()
    place: int | None = None
    repeat: int = 1

    @property
    def kind(self) -> str:
        if self.move_kind:
            return self.move_kind
        return "handshake" if len(self.actions) == 2 else "local"

    @property
    def machines(self) -> tuple[str, ...]:
        return tuple(a.machine for a in self.actions)

    @property
    def event(self) -> str | None:
        """The event label of the step: a local or sync event, or the command a handshake passes."""
        return self.actions[0].event if self.actions else None

    @property
    def channel(self) -> str | None:
        if self.move_channel is not None:
            return self.move_channel
        return self.actions[0].channel if self.kind == "handshake" else None


@dataclass(frozen=True)
class RuntimeFault:
    """An enabled step that cannot be taken: a value outside its type, or a division by zero."""

    step: Step
    message: str


class Product:
    """Successor function of a checked `System`: its moves (esm.check.moves), indexed by the
    first participant's activity so that a state looks only at those that can apply."""

    def __init__(self, system: System):
        self.system = system
        self.variables: list[Variable] = system.variables
        self.moves = moves_of(system)
        kinds = list(dict.fromkeys(m.kind for m in self.moves))
        slot_machine = {m.activity.slot: i for i, m in enumerate(system.machines)}
        # Per kind of move (in order), per machine, per activity code of that machine: the moves
        # whose first participant it is; a drop (no participant) is looked at in every state.
        self._groups: list[tuple[list[dict[int, list]], list]] = []
        for kind in kinds:
            by_machine: list[dict[int, list]] = [{} for _ in system.machines]
            free: list = []
            for move in self.moves:
                if move.kind != kind:
                    continue
                compiled = self._compiled(move)
                if move.activities:
                    slot, source, _ = move.activities[0]
                    by_machine[slot_machine[slot]].setdefault(source, []).append(compiled)
                else:
                    free.append(compiled)
            self._groups.append((by_machine, free))
        self._activity_slot = [m.activity.slot for m in system.machines]

    def _compiled(self, move):
        """The move as closures. A target is a slot, or (for an array member chosen at run time)
        a closure giving the slot; its type is the first member's (all members have one)."""
        guards = tuple(compile_expr(g) for g in move.guards)
        updates = tuple((t if isinstance(t, int) else compile_target(t), compile_expr(e),
                         self.variables[t if isinstance(t, int) else t.slots[0]]) for t, e in move.updates)
        runtime_targets = any(not isinstance(t, int) for t, _ in move.updates)
        values = tuple(compile_expr(v) for v in move.values)
        others = tuple((slot, source) for slot, source, _ in move.activities[1:])
        moved = tuple((slot, dest) for slot, _, dest in move.activities)
        return (move, others, guards, updates, runtime_targets, values, moved)

    # -- the successor function

    def initial(self) -> State:
        return self.system.initial_state()

    def successors(self, state: State) -> Iterator[tuple[Step, State] | RuntimeFault]:
        """Every step enabled in `state`, in a fixed order (esm.check.moves: local actions by
        machine, handshakes, sync steps, broadcasts, fifo sends and receives, drops), each with its
        next state — or a RuntimeFault for an enabled step that cannot be taken."""
        apply = self._apply
        for by_machine, free in self._groups:
            for mi, by_source in enumerate(by_machine):
                for compiled in by_source.get(state[self._activity_slot[mi]], ()):
                    out = apply(state, compiled)
                    if out is not None:
                        yield out
            for compiled in free:
                out = apply(state, compiled)
                if out is not None:
                    yield out

    def _apply(self, state: State, compiled) -> tuple[Step, State] | RuntimeFault | None:
        """The step a move takes from `state`, its fault, or None when it is not enabled. This is
        the explorer's inner loop: nothing is built for a move that is not enabled."""
        move, others, guards, updates, runtime_targets, values, moved = compiled
        for slot, source in others:
            if state[slot] != source:
                return None
        try:
            for guard in guards:
                if not guard(state):
                    return None
            new = list(state)
            written: set[int] = set()
            for target, fn, var in updates:
                value = fn(state)
                slot = target if target.__class__ is int else target(state)  # in the state before
                if not var.type.lo <= value <= var.type.hi:
                    return RuntimeFault(self._step(move, state), _range_message(self.variables[slot], value))
                if runtime_targets:
                    if slot in written:
                        return RuntimeFault(self._step(move, state), f"`{self.variables[slot].name}` "
                                            f"is assigned twice in {_described(move)}")
                    written.add(slot)
                new[slot] = value
            for slot, dest in moved:
                new[slot] = dest
            codes = tuple(v(state) for v in values) if values else ()
        except EvalError as exc:
            return RuntimeFault(self._step(move, state), f"{exc} in {_described(move)}")
        return Step(move.actions, codes[0] if codes else None, move.kind, move.channel, codes,
                    move.place), tuple(new)

    @staticmethod
    def _step(move, state: State) -> Step:
        """The step of a move that faults: with its message's values where they can be computed."""
        try:
            codes = tuple(compile_expr(v)(state) for v in move.values)
        except EvalError:
            codes = ()
        return Step(move.actions, codes[0] if codes else None, move.kind, move.channel, codes, move.place)

    def steps(self, state: State) -> list[tuple[Step, State]]:
        """The steps enabled in `state` that can be taken (run-time faults left out)."""
        return [x for x in self.successors(state) if not isinstance(x, RuntimeFault)]


def _described(move) -> str:
    texts = [f"`{a.text}`" for a in move.actions]
    if move.kind == "local":
        return f"action {texts[0]}"
    if move.kind == "handshake":
        return f"handshake {texts[0]} / {texts[1]}"
    if move.kind == "drop":
        return f"the loss of a message on `{move.channel}`"
    return f"{move.kind} " + " / ".join(texts)


def _range_message(var: Variable, value: int) -> str:
    return f"value {value} is outside the type {var.type} of {var.qualname}"
