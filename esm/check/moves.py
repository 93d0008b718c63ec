"""The steps of the product as templates ("moves"), for both explorers.

A move says which machines take part and in which activities (`activities`), what must hold
(`guards`, evaluated in order, each only where the previous held, as esm evaluates them), and
what it writes (`updates`: every value read in the state before the step). Every construct of
the language comes down to moves:

- a local action: one participant, its guard, its update block;
- a rendezvous handshake (section 6): sender and receiver; the received values are stored, then
  every update block is evaluated with them (section 10), by substituting the sent values for
  the receiving variables;
- a `sync` event (section 11): one action of every machine that has the event, all at once;
- a `broadcast` send: the sender, and every machine with an enabled receive (one move per
  choice), on the condition that the others have none enabled;
- a `fifo` send or receive (section 12): one move per queue length (the queue is slots of the
  state: its length, then its places); a `lossy` channel's drop of the message at each place.

Moves come in a fixed order, which is the order of the steps of a state: local actions by
machine and action, handshakes, sync steps, broadcasts, fifo sends, fifo receives, drops, and
in a timed spec (section 16) the `tick` (esm.check.timing adds the timers to every move).
"""
from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

from ..lang.model import (
    Action,
    Binary,
    Channel,
    Cond,
    Const,
    Count,
    Expr,
    Field,
    Select,
    Slot,
    System,
    Target,
    Unary,
    fields_match,
)
from .timing import timed_moves

__all__ = ["Move", "moves_of"]


@dataclass(frozen=True)
class Move:
    """One kind of step of the product."""

    kind: str  # "local", "handshake", "sync", "broadcast", "send", "receive", "drop", "tick"
    actions: tuple[Action, ...]  # the participants' actions (none for a drop)
    activities: tuple[tuple[int, int, int], ...]  # (activity slot, source, dest) per participant
    guards: tuple[Expr, ...]
    updates: tuple[tuple[int, Expr], ...]
    channel: str | None = None
    values: tuple[Expr, ...] = ()  # the message's values, for traces (read in the state before)
    place: int | None = None  # a drop: the place of the message lost


def fields_of(a: Action) -> tuple[Field, ...]:
    """The message fields of a send or receive (from the single-field attributes when the
    resolver gave no `fields`)."""
    if a.fields or a.op not in ("send", "receive"):
        return a.fields
    if a.event is not None:
        return (Field("label", label=a.event),)
    if a.op == "send":
        return (Field("value", expr=a.term, type=a.term_type),)
    return (Field("target", target=a.target),)


def _eq(slot: int, value: int) -> Expr:
    return Binary("=", Slot(slot), Const(value))


def _activity(system: System, a: Action) -> tuple[int, int, int]:
    return (system.machine(a.machine).activity.slot, a.source, a.dest)


def _merge_updates(stored: list[tuple[int, Expr]], blocks: list[tuple[int, Expr]],
                   received: dict[int, Expr]) -> tuple[tuple[int, Expr], ...]:
    """Received values stored, then the update blocks evaluated with them (section 18): an update
    may overwrite a variable just received."""
    written = {s for s, _ in blocks}
    out = [(s, e) for s, e in stored if s not in written]
    seen = _received_slots(received)
    out += [(_received_index(s, seen), _reading(e, seen)) for s, e in blocks]
    return tuple(out)


def _received_index(target: Target, seen: dict[int, Expr]) -> Target:
    """An update's target whose run-time index reads a variable just received: the member it
    names is chosen by the value received (`c?x { seen[x] := true }`), as its right side is."""
    if isinstance(target, int) or not seen:
        return target
    return dataclasses.replace(target, index=_reading(target.index, seen))


def _reading(e: Expr, seen: dict[int, Expr]) -> Expr:
    """`e` reading `seen[i]` for each slot i in it. A member of an array read at a run-time
    index (`y[k]`) is an arm of a choice on the index, since a Select's members stay slots."""
    if isinstance(e, Slot):
        return seen.get(e.index, e)
    if isinstance(e, Select):
        index = _reading(e.index, seen)
        out: Expr = e if index is e.index else Select(e.members, e.lo, index, e.name)
        for k, slot in enumerate(e.slots):
            if slot in seen:
                out = Cond(Binary("=", index, Const(e.lo + k)), seen[slot], out)
        return out
    if isinstance(e, Unary):
        return Unary(e.op, _reading(e.arg, seen))
    if isinstance(e, Binary):
        return Binary(e.op, _reading(e.left, seen), _reading(e.right, seen))
    if isinstance(e, Cond):
        return Cond(_reading(e.cond, seen), _reading(e.then, seen), _reading(e.other, seen))
    if isinstance(e, Count):
        return Count(tuple(_reading(a, seen) for a in e.args))
    return e


def _received_slots(received: dict) -> dict[int, Expr]:
    """What an update block reads in each slot a message writes: the value received, or for a
    member chosen at run time (`c?buf[n]`), that value where the index chose the slot."""
    out: dict[int, Expr] = {}
    for target, value in received.items():
        if isinstance(target, int):
            out[target] = value
            continue
        for k, slot in enumerate(target.slots):
            out[slot] = Cond(Binary("=", target.index, Const(target.lo + k)), value, Slot(slot))
    return out


def _local_moves(system: System, syncs: set[str]) -> list[Move]:
    moves = []
    for m in system.machines:
        for a in m.actions:
            if a.op in ("none", "event", "assign") and a.event not in syncs:
                moves.append(Move("local", (a,), (_activity(system, a),), (a.guard,), a.assignments))
    return moves


def _rendezvous(system: System, s: Action, r: Action, kind: str = "handshake") -> Move:
    """A send and a receive that meet: guards, then the match of constant fields."""
    guards: list[Expr] = [s.guard, r.guard]
    stored: list[tuple[int, Expr]] = []
    values: list[Expr] = []
    for sf, rf in zip(fields_of(s), fields_of(r)):
        if sf.kind == "value":
            values.append(sf.expr)  # type: ignore[arg-type]
            if rf.kind == "target":
                stored.append((rf.target, sf.expr))  # type: ignore[arg-type]
            elif rf.kind == "match":
                guards.append(Binary("=", sf.expr, rf.expr))  # type: ignore[arg-type]
    received = dict(stored)
    updates = _merge_updates(stored, [*s.assignments, *r.assignments], received)
    return Move(kind, (s, r), (_activity(system, s), _activity(system, r)), tuple(guards), updates,
                s.channel, tuple(values))


def _handshakes(system: System) -> list[Move]:
    return [_rendezvous(system, h.send, h.receive) for h in system.handshakes]


def _participants(system: System, event: str) -> list[list[Action]]:
    """Per machine that has sync `event` as an event (not as a message label), its actions on it."""
    per_machine = [[a for a in m.actions if a.event == event and a.op in ("event", "assign")]
                   for m in system.machines]
    return [acts for acts in per_machine if acts]


def _sync_moves(system: System, syncs: set[str]) -> list[Move]:
    moves = []
    for event in system.syncs:
        if event not in syncs:
            continue  # a sync event of one machine is its local event (a warning said so)
        for combo in itertools.product(*_participants(system, event)):
            updates = tuple(u for a in combo for u in a.assignments)
            moves.append(Move("sync", combo, tuple(_activity(system, a) for a in combo),
                              tuple(a.guard for a in combo), updates))
    return moves


def _enabled(system: System, a: Action) -> Expr:
    """When receive `a` could take part: in its source activity, its guard true."""
    at = _eq(system.machine(a.machine).activity.slot, a.source)
    return Binary("and", at, a.guard)


def _broadcast_moves(system: System) -> list[Move]:
    moves = []
    for name, ch in system.channels.items():
        if ch.kind != "broadcast":
            continue
        sends = [a for m in system.machines for a in m.actions if a.op == "send" and a.channel == name]
        for s in sends:
            receivers = [[a for a in m.actions if a.op == "receive" and a.channel == name
                          and fields_match(fields_of(s), fields_of(a))] for m in system.machines if m.name != s.machine]
            receivers = [r for r in receivers if r]
            for combo in itertools.product(*[[None, *r] for r in receivers]):
                moves.append(_broadcast(system, s, combo, receivers))
    return moves


def _broadcast(system: System, s: Action, combo, receivers) -> Move:
    guards: list[Expr] = [s.guard]
    stored: list[tuple[int, Expr]] = []
    actions = [s]
    for choice, options in zip(combo, receivers):
        if choice is None:  # this machine misses the message: none of its receives is enabled
            for r in options:
                guards.append(Unary("not", _receives(system, s, r)))
            continue
        actions.append(choice)
        guards.append(choice.guard)
        for sf, rf in zip(fields_of(s), fields_of(choice)):
            if rf.kind == "target":
                stored.append((rf.target, sf.expr))  # type: ignore[arg-type]
            elif rf.kind == "match":
                guards.append(Binary("=", sf.expr, rf.expr))  # type: ignore[arg-type]
    participants = [_activity(system, a) for a in actions]  # a machine that misses it is not one
    updates = _merge_updates(stored, [u for a in actions for u in a.assignments], dict(stored))
    values = tuple(f.expr for f in fields_of(s) if f.kind == "value")  # type: ignore[misc]
    return Move("broadcast", tuple(actions), tuple(participants), tuple(guards), updates,
                s.channel, values)


def _receives(system: System, s: Action, r: Action) -> Expr:
    """Receive `r` is enabled for send `s`'s message: at its source, guard true, fields matching."""
    cond = _enabled(system, r)
    for sf, rf in zip(fields_of(s), fields_of(r)):
        if rf.kind == "match":
            cond = Binary("and", cond, Binary("=", sf.expr, rf.expr))  # type: ignore[arg-type]
    return cond


def _field_value(ch: Channel, f: Field, k: int) -> Expr:
    """A sent field as the code stored in the queue (a label by its index in the field's type)."""
    if f.kind == "label":
        return Const(ch.field_types[k].encode(f.label))  # type: ignore[union-attr]
    return f.expr  # type: ignore[return-value]


def _fifo_moves(system: System) -> tuple[list[Move], list[Move], list[Move]]:
    sends, receives, drops = [], [], []
    for name, ch in system.channels.items():
        if ch.kind != "fifo":
            continue
        length = ch.length_slot
        for m in system.machines:
            for a in m.actions:
                if a.channel != name:
                    continue
                if a.op == "send":
                    sends += [_fifo_send(system, ch, a, n) for n in range(ch.capacity)]
                elif a.op == "receive":
                    receives += [_fifo_receive(system, ch, a, n) for n in range(1, ch.capacity + 1)]
        if ch.lossy:
            for n in range(1, ch.capacity + 1):
                for place in range(n):
                    updates = _shift_out(system, ch, place, n) + ((length, Const(n - 1)),)
                    drops.append(Move("drop", (), (), (_eq(length, n),), updates, name, place=place))
    return sends, receives, drops


def _fifo_send(system: System, ch: Channel, a: Action, n: int) -> Move:
    """Append to a queue holding `n` messages."""
    place = ch.place_slots[n]
    values = tuple(_field_value(ch, f, k) for k, f in enumerate(fields_of(a)))
    stored = list(zip(place, values)) + [(ch.length_slot, Const(n + 1))]
    updates = _merge_updates(stored, list(a.assignments), {})
    return Move("send", (a,), (_activity(system, a),), (_eq(ch.length_slot, n), a.guard), updates,
                ch.name, values)


def _fifo_receive(system: System, ch: Channel, a: Action, n: int) -> Move:
    """Take the head of a queue holding `n` messages, when its constant fields match."""
    head = ch.place_slots[0]
    guards: list[Expr] = [_eq(ch.length_slot, n), a.guard]
    stored: list[tuple[int, Expr]] = []
    for k, f in enumerate(fields_of(a)):
        if f.kind == "target":
            stored.append((f.target, Slot(head[k])))  # type: ignore[arg-type]
        elif f.kind == "match":
            guards.append(Binary("=", Slot(head[k]), f.expr))  # type: ignore[arg-type]
        elif f.kind == "label":
            guards.append(_eq(head[k], ch.field_types[k].encode(f.label)))  # type: ignore[union-attr]
    shift = list(_shift_out(system, ch, 0, n)) + [(ch.length_slot, Const(n - 1))]
    updates = _merge_updates(stored + shift, list(a.assignments), dict(stored))
    return Move("receive", (a,), (_activity(system, a),), tuple(guards), updates, ch.name,
                tuple(Slot(s) for s in head))


def _shift_out(system: System, ch: Channel, place: int, n: int) -> tuple[tuple[int, Expr], ...]:
    """The queue of `n` messages without the one at `place`: the later ones move up, and the
    last place is cleared (to its type's first value), so that equal queues are equal states."""
    out: list[tuple[int, Expr]] = []
    for p in range(place, n - 1):
        out += [(dst, Slot(src)) for dst, src in zip(ch.place_slots[p], ch.place_slots[p + 1])]
    out += [(s, Const(system.variables[s].type.lo)) for s in ch.place_slots[n - 1]]
    return tuple(out)


def _synchronised(system: System) -> set[str]:
    """The sync events that two machines or more have: they are no local events."""
    return {event for event in system.syncs if len(_participants(system, event)) > 1}


def moves_of(system: System) -> list[Move]:
    """Every move of `system`'s product, in the order its steps are taken from a state."""
    syncs = _synchronised(system)
    sends, receives, drops = _fifo_moves(system)
    moves = [*_local_moves(system, syncs), *_handshakes(system), *_sync_moves(system, syncs),
             *_broadcast_moves(system), *sends, *receives, *drops]
    if system.timed:  # section 16: timers in the guards and updates, and the `tick` move last
        moves = timed_moves(system, moves, Move)
    return moves
