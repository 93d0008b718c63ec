"""What the parts of the resolver share: limits, the scopes names are looked up in, and the
machine instances being built."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from ...base.errors import Pos
from .. import model as M
from .. import syntax as S
from ..limits import MAX_INT

INT = M.RangeType(-MAX_INT, MAX_INT)  # the type of integer expressions


class _Bail(Exception):
    """Abandon the current declaration: an error was recorded and nothing sensible follows."""


# ---------------------------------------------------------------- scopes


@dataclass
class _Instance:
    """A machine instance being built: its declaration, index environment and variables."""

    decl: S.EsmDecl
    name: str
    env: dict[str, int]
    index: tuple[int, ...]
    variables: dict[str, M.Variable] = field(default_factory=dict)
    channels: dict[str, Pos] = field(default_factory=dict)
    events: dict[str, Pos] = field(default_factory=dict)
    machine: Optional[M.Machine] = None
    broken: bool = False  # an action was dropped for an error: the machine is not what was written
    activity_reads: dict[str, Pos] = field(default_factory=dict)  # machines whose `M@A` it reads, where


@dataclass
class _Scope:
    """What names mean while compiling an expression."""

    env: dict[str, int]  # constants, family parameters, `for` and quantifier variables
    variables: dict[str, M.Variable]  # names visible unqualified (a machine's own, or the system's)
    slot_of: dict[int, int] | None = None  # id(variable) -> slot; None: local (machine) numbering
    machines: dict[str, _Instance] | None = None  # for properties: the system's machines
    families: dict[str, list[_Instance]] | None = None
    ambiguous: dict[str, list[str]] = field(default_factory=dict)
    where: str = "guard"
    weight: int = 1  # how many times this expression is expanded: the enclosing quantifiers' sizes
    subject: Optional[M.Variable] = None  # the variable whose type the expression must have
    incomplete: bool = False  # the system lost a machine to an error: names of it are no new error
    system: str = ""  # for properties: the name of the system they are checked on


def _negative_index_hint(name: str) -> str | None:
    """`c[-1]` usually comes from `c[(i-1)%N]`: `%` truncates toward zero, as in C and Promela."""
    if "[-" in name or ", -" in name:
        return ("a negative index: `%` truncates toward zero (as in C), so `(i-1)%N` is -1 for"
                " i = 0; write `(i+N-1)%N`")
    return None

