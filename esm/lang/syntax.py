"""The syntax tree: plain dataclasses, each carrying its position. Nothing after parsing sees lark."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Union

from ..base.errors import NOWHERE, Pos

# ---------------------------------------------------------------- expressions


@dataclass
class Name:
    """`ident`, `ident[i, j]`; indexes are expressions, evaluated when families are expanded."""

    ident: str
    indexes: list["Node"] = field(default_factory=list)
    pos: Pos = NOWHERE


@dataclass
class Qualified:
    """`v`, `M.v` or `Leg[2].x`: `machine` is None for an unqualified name."""

    machine: Optional[Name]
    name: Name
    pos: Pos = NOWHERE


@dataclass
class IntLit:
    value: int
    pos: Pos = NOWHERE


@dataclass
class BoolLit:
    value: bool
    pos: Pos = NOWHERE


@dataclass
class UnaryOp:
    op: str  # "not", "neg", "~"
    arg: "Node"
    pos: Pos = NOWHERE


@dataclass
class BinaryOp:
    op: str  # "and" "or" "implies" and comparison / arithmetic operators
    left: "Node"
    right: "Node"
    pos: Pos = NOWHERE


@dataclass
class IfThenElse:
    """`if cond then then else other`."""

    cond: "Node"
    then: "Node"
    other: "Node"
    pos: Pos = NOWHERE


@dataclass
class Call:
    """`min(a, b)`, `max(a, b)`, `abs(a)`."""

    function: str
    args: list["Node"]
    pos: Pos = NOWHERE


@dataclass
class InActivity:
    """`M@A`: machine M is in activity A."""

    machine: Name
    activity: Name
    pos: Pos = NOWHERE


@dataclass
class Range:
    lo: "Node"
    hi: "Node"
    pos: Pos = NOWHERE


@dataclass
class Quantifier:
    """`forall i in LO..HI : body`, `exists …`, or `count(i in LO..HI : body)`."""

    kind: str  # "forall", "exists", "count"
    var: str
    range: Range
    body: "Node"
    pos: Pos = NOWHERE


@dataclass
class CountFamily:
    """`count(Family, A)`: how many members of Family are in activity A."""

    family: str
    activity: Name
    pos: Pos = NOWHERE


@dataclass
class QueueQuery:
    """`len(k)`, `empty(k)`, `full(k)` of a fifo channel `k` (section 12)."""

    kind: str  # "len", "empty", "full"
    channel: Name
    pos: Pos = NOWHERE


@dataclass
class Temporal:
    """`always P`, `never P`, `eventually P`, `next P`, `reachable P`, `P until Q` (args has one
    or two formulas)."""

    op: str
    args: list["Node"]
    pos: Pos = NOWHERE
    bound: Optional["Node"] = None  # `eventually within N P` (section 16): N


Node = Union[Name, Qualified, IntLit, BoolLit, UnaryOp, BinaryOp, InActivity, Quantifier,
             CountFamily, Temporal, Range, IfThenElse, Call]

# ---------------------------------------------------------------- types


@dataclass
class EnumTypeExpr:
    values: list[Name]
    pos: Pos = NOWHERE


@dataclass
class RangeTypeExpr:
    range: Range
    pos: Pos = NOWHERE


@dataclass
class BoolTypeExpr:
    pos: Pos = NOWHERE


@dataclass
class TypeOf:
    """`type(M.v)`: the type of variable v of machine M (the paper's tipo(x))."""

    var: Qualified
    pos: Pos = NOWHERE


@dataclass
class NamedType:
    name: str
    pos: Pos = NOWHERE


TypeExpr = Union[EnumTypeExpr, RangeTypeExpr, BoolTypeExpr, TypeOf, NamedType]

# ---------------------------------------------------------------- actions


@dataclass
class Operation:
    """kind: "event" (label), "assign" (label, assignments), "send" (channel, message),
    "receive" (channel, target)."""

    kind: str
    label: Optional[Name] = None
    assignments: list[tuple[Name, Node, Pos]] = field(default_factory=list)
    channel: Optional[Name] = None
    message: Optional[Node] = None
    target: Optional[Name] = None
    fields: list[Node] = field(default_factory=list)  # every field of a send or a receive, in order
    pos: Pos = NOWHERE


@dataclass
class ActionDecl:
    """One basic action, from either the arrow form or the paper's quadruple form.

    In the quadruple form `guard` may hold a bare name or a receive that means an operation;
    the resolver decides (`guard_slot_op`)."""

    source: Name
    dest: Name
    guard: Optional[Node]
    operation: Optional[Operation]
    form: str  # "arrow" or "quad"
    text: str = ""
    guard_text: str = ""
    op_text: str = ""
    guard_slot_op: Optional[Operation] = None
    pos: Pos = NOWHERE
    # `{ y := e, for k in 0..2 { z[k] := e }, … }`
    updates: list[Union[tuple[Name, Node, Pos], "ForUpdates"]] = field(default_factory=list)
    within: Optional["Within"] = None  # section 16: `within [l, u]`


@dataclass
class Within:
    """Time bounds `within [lower, upper]` of an action, in ticks (`upper` None: `inf`)."""

    lower: Node
    upper: Optional[Node]
    pos: Pos = NOWHERE


@dataclass
class ForActions:
    var: str
    range: Range
    body: list[Union["ActionDecl", "ForActions"]]
    pos: Pos = NOWHERE


@dataclass
class ForUpdates:
    """`for k in LO..HI { z[k] := e, … }` inside an update block: each update once per value."""

    var: str
    range: Range
    body: list[Union[tuple[Name, Node, Pos], "ForUpdates"]]
    pos: Pos = NOWHERE


# ---------------------------------------------------------------- declarations


@dataclass
class InitList:
    """`[e0, e1, …]`: the initial values of an indexed declaration's members, in their order."""

    values: list["Node"]
    pos: Pos = NOWHERE


@dataclass
class VarDecl:
    kind: str  # "activity" or "data"
    name: Union[str, Name]  # a data variable may be indexed: `data y[0..5] : …`
    type: Optional[TypeExpr]  # None: given by a `tipo(x) = …` of the machine (the resolver checks)
    init: Optional[Node]  # an InitList gives each member of an indexed declaration its own
    pos: Pos = NOWHERE


@dataclass
class VarTypeDecl:
    """The paper's `tipo(x) = (A, B)`: the type of variable x of the same machine."""

    var: str
    type: TypeExpr
    var_pos: Pos = NOWHERE
    pos: Pos = NOWHERE


@dataclass
class FamilyParam:
    name: str
    range: Range
    pos: Pos = NOWHERE


@dataclass
class EsmDecl:
    name: str
    params: list[FamilyParam]
    activities: list[VarDecl]
    data: list[VarDecl]
    channels: list[Name]
    events: list[Name]
    actions: list[Union[ActionDecl, ForActions]]
    actions_blocks: int = 0
    pos: Pos = NOWHERE
    name_pos: Pos = NOWHERE
    var_types: list[VarTypeDecl] = field(default_factory=list)


@dataclass
class ConstDecl:
    name: str
    value: Node
    pos: Pos = NOWHERE


@dataclass
class TypeDecl:
    name: str
    type: TypeExpr
    pos: Pos = NOWHERE


@dataclass
class SystemPart:
    name: str
    indexes: list[Node]
    pos: Pos = NOWHERE


@dataclass
class SystemDecl:
    name: str
    parts: list[SystemPart]
    pos: Pos = NOWHERE
    ends: list["EndDecl"] = field(default_factory=list)  # `system S = … { end F }`: S's own


@dataclass
class PropertyDecl:
    name: str
    formula: Node
    text: str = ""
    pos: Pos = NOWHERE


@dataclass
class FairDecl:
    """`fair weak` / `fair strong M1, M2` / `fair weak actions M`: `parts` empty means every machine
    of the system; with `actions`, each action of those machines is a fairness unit of its own."""

    kind: str
    parts: list[SystemPart]
    kind_pos: Pos = NOWHERE
    pos: Pos = NOWHERE
    actions: bool = False


@dataclass
class ChannelDecl:
    """`channel k, l[0..2] : fifo CAPACITY [lossy] [of (T1, T2)]` (section 12)."""

    names: list[Name]
    capacity: Node
    lossy: bool
    field_types: list["TypeExpr"]
    pos: Pos = NOWHERE


@dataclass
class EndDecl:
    """`end FORMULA` (section 17): a state satisfying it with no step is a valid end, no deadlock."""

    formula: Node
    pos: Pos = NOWHERE


@dataclass
class SpecFile:
    filename: str
    source: str
    machines: list[EsmDecl] = field(default_factory=list)
    consts: list[ConstDecl] = field(default_factory=list)
    types: list[TypeDecl] = field(default_factory=list)
    systems: list[SystemDecl] = field(default_factory=list)
    properties: list[PropertyDecl] = field(default_factory=list)
    fairness: list[FairDecl] = field(default_factory=list)
    timeunits: list["TimeUnit"] = field(default_factory=list)  # section 16: at most one
    shared: list[VarDecl] = field(default_factory=list)  # kind "shared"
    syncs: list[Name] = field(default_factory=list)
    broadcasts: list[Name] = field(default_factory=list)
    channels: list[ChannelDecl] = field(default_factory=list)
    uncontrollable: list[Name] = field(default_factory=list)  # section 17
    ends: list[EndDecl] = field(default_factory=list)


@dataclass
class TimeUnit:
    """`timeunit 10 ms`: one tick is `amount` of `unit` ("ms" or "s", checked by the resolver)."""

    amount: int
    unit: str
    pos: Pos = NOWHERE
    unit_pos: Pos = NOWHERE
