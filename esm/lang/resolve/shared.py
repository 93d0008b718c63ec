"""Part two's top-level declarations: shared variables (section 9), `sync` events and `broadcast`
channels (11), fifo channels (12). Machines read and write shared variables by name; their
machine-local numbering is `SHARED_BASE + k`, laid out by each system after its machines."""
from __future__ import annotations

from dataclasses import dataclass, field

from ...base.errors import Pos, did_you_mean
from .. import model as M
from .. import syntax as S
from .common import _Bail


@dataclass
class _FifoDecl:
    """A fifo channel as declared: its capacity, whether lossy, its declared field types."""

    name: str
    capacity: int
    lossy: bool
    field_types: list[M.Type] | None
    pos: Pos
    index: int = 0  # among the file's fifo channels: `len(k)` is QUEUE_BASE + index locally


QUEUE_BASE = 1 << 41  # machine-local numbering of a fifo channel's length, for `len(k)`
MAX_CAPACITY = 64


@dataclass
class _PartTwo:
    shared: dict[str, M.Variable] = field(default_factory=dict)
    shared_index: dict[int, int] = field(default_factory=dict)  # id(variable) -> k
    syncs: dict[str, Pos] = field(default_factory=dict)
    broadcasts: dict[str, Pos] = field(default_factory=dict)
    fifos: dict[str, _FifoDecl] = field(default_factory=dict)
    uncontrollable: dict[str, Pos] = field(default_factory=dict)  # section 17


class Shared:
    """Shared variables, sync events and declared channels; part of the Resolver."""

    def _part_two(self) -> None:
        self.part2 = _PartTwo()
        self._shared_variables()
        env = dict(self.consts)
        for names, into, what in ((self.spec.syncs, self.part2.syncs, "sync event"),
                                  (self.spec.broadcasts, self.part2.broadcasts, "broadcast channel"),
                                  (self.spec.uncontrollable, self.part2.uncontrollable,
                                   "uncontrollable event")):
            for n in names:
                try:
                    expanded = self.expand_decl_names(n, env)
                except _Bail:
                    continue
                for name in expanded:
                    if name in into:
                        self.error(f"{what} `{name}` is declared twice", n.pos)
                    into[name] = n.pos
        for d in self.spec.channels:
            self._fifo(d, env)

    def _shared_variables(self) -> None:
        env = dict(self.consts)
        for vdecl in self.spec.shared:
            try:
                names = self.expand_decl_names(vdecl.name, env)  # type: ignore[arg-type]
                vtype, declared = self.type_of(vdecl.type, env)  # type: ignore[arg-type]
            except _Bail:
                continue
            for name, initial in zip(names, self.member_initials(vdecl, len(names))):
                init = self._shared_initial(initial, vtype, declared)
                if name in self.part2.shared:
                    self.error(f"shared variable `{name}` is declared twice", vdecl.pos)
                    continue
                var = M.Variable("", name, vtype, init, "shared", pos=vdecl.pos)
                self.part2.shared_index[id(var)] = len(self.part2.shared)
                self.part2.shared[name] = var

    def _shared_initial(self, initial: S.Node | None, vtype: M.Type, declared) -> int:
        """Optional (the type's first value, as for `data`); a constant of the type."""
        if initial is None:
            return vtype.encode(declared[0]) if declared is not None else vtype.lo  # type: ignore[arg-type]
        from .common import _Scope

        try:
            expr, etype = self.compile(initial, _Scope(dict(self.consts), {}, where="initial value"),
                                       vtype)
        except _Bail:
            return vtype.lo
        if not self.agree(vtype, etype) or not isinstance(expr, M.Const) \
                or not vtype.lo <= expr.value <= vtype.hi:
            if vtype in self.clamped_types:  # type: ignore[attr-defined]
                return vtype.lo  # the type's own error is the root
            self.error(f"the initial value of a shared variable must be a constant of its type {vtype}",
                       initial.pos)
            return vtype.lo
        return expr.value

    def _fifo(self, d: S.ChannelDecl, env: dict[str, int]) -> None:
        try:
            capacity = self.const_int(d.capacity, env)
        except _Bail:
            return
        if not 1 <= capacity <= MAX_CAPACITY:
            self.error(f"a fifo channel holds 1 to {MAX_CAPACITY} messages, not {capacity}",
                       d.capacity.pos, "a capacity of 0 is a rendezvous: leave the channel undeclared")
            return
        types = None
        if d.field_types:
            try:
                types = [self.type_of(t, env)[0] for t in d.field_types]
            except _Bail:
                return
        for n in d.names:
            try:
                names = self.expand_decl_names(n, env)
            except _Bail:
                continue
            for name in names:
                if name in self.part2.fifos or name in self.part2.broadcasts:
                    self.error(f"channel `{name}` is declared twice", n.pos)
                    continue
                self.part2.fifos[name] = _FifoDecl(name, capacity, d.lossy, types, d.pos,
                                                   len(self.part2.fifos))

    # -- lookups used while compiling machines

    def shared_variable(self, name: str) -> M.Variable | None:
        return self.part2.shared.get(name)

    def shared_slot(self, var: M.Variable) -> int:
        return M.SHARED_BASE + self.part2.shared_index[id(var)]

    def top_level_channel(self, name: str) -> bool:
        return name in self.part2.fifos or name in self.part2.broadcasts

    def queue_length(self, channel: S.Name, env: dict[str, int]) -> tuple[M.Expr, _FifoDecl]:
        """`len(k)`: the length slot of fifo channel `k` (machine-local numbering)."""
        name = self.name_str(channel, env)
        fifo = self.part2.fifos.get(name)
        if fifo is None:
            hint = (f"`{name}` is a rendezvous channel: it holds no message; declare it "
                    f"`channel {name} : fifo 2` for a queue" if name not in self.part2.broadcasts
                    else "a broadcast channel holds no message")
            self.error(f"`len`, `empty` and `full` apply to fifo channels; `{name}` is not one",
                       channel.pos, did_you_mean(name, self.part2.fifos) or hint)
            raise _Bail
        return M.Slot(QUEUE_BASE + fifo.index), fifo

    def _uncontrollable_rules(self) -> None:
        """An uncontrollable event that no machine of the file uses is a warning (section 17): a
        handshake counts as the event of its message's label (`c!alpha` is `alpha`)."""
        used = {a.event for inst in self.instances.values() if inst.machine is not None
                for a in inst.machine.actions if a.event is not None}
        for name, pos in self.part2.uncontrollable.items():
            if name not in used:
                hint = did_you_mean(name, used)
                self.warning(f"uncontrollable event `{name}` is used by no machine", pos,
                             hint or "list the events of the plant that the supervisor cannot prevent")
