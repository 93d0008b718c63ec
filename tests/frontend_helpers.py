"""Shared helpers for the front-end and CLI tests."""
from __future__ import annotations

import textwrap

import pytest

from esm.base.errors import SpecError


def dedent(text: str) -> str:
    return textwrap.dedent(text).lstrip("\n")


def at(source: str, needle: str, nth: int = 0) -> tuple[int, int]:
    """The 1-based (line, column) of the nth occurrence of `needle` in `source`."""
    start = -1
    for _ in range(nth + 1):
        start = source.index(needle, start + 1)
    line = source.count("\n", 0, start) + 1
    column = start - (source.rfind("\n", 0, start) + 1) + 1
    return line, column


def where(node) -> tuple[int, int]:
    return node.pos.line, node.pos.column


def errors_of(exc: SpecError) -> list:
    return [d for d in exc.diagnostics if d.severity == "error"]


def one_error(fn, *args):
    """Run fn(*args), expect a SpecError with exactly one error; return that diagnostic."""
    with pytest.raises(SpecError) as info:
        fn(*args)
    errs = errors_of(info.value)
    assert len(errs) == 1, [d.message for d in errs]
    return errs[0]


BIPED = dedent("""
    esm P_E {
      activity x_E : {S_E, T_E} = S_E
      channels m_E, c_E
      events   alpha_E, beta_E
      actions {
        T_E -> S_E : beta_E
        S_E -> T_E : c_E?alpha_E
        S_E -> S_E : m_E!x_E
        T_E -> T_E : m_E!x_E
      }
    }

    esm P_D {
      activity x_D : {S_D, T_D} = S_D
      channels m_D, c_D
      events   alpha_D, beta_D
      actions {
        T_D -> S_D : beta_D
        S_D -> T_D : c_D?alpha_D
        S_D -> S_D : m_D!x_D
        T_D -> T_D : m_D!x_D
      }
    }

    esm CONTROLADOR {
      activity x_C : {L1, L2, L3, L4} = L1
      data y_E : {S_E, T_E} = S_E
      data y_D : {S_D, T_D} = S_D
      channels m_E, m_D, c_E, c_D
      events   alpha_E, alpha_D
      actions {
        L1 -> L2 : m_E?y_E
        L2 -> L1 : [y_E = T_E]
        L2 -> L3 : [y_E = S_E] c_D!alpha_D
        L3 -> L4 : m_D?y_D
        L4 -> L3 : [y_D = T_D]
        L4 -> L1 : [y_D = S_D] c_E!alpha_E
      }
    }

    system Biped = P_E || P_D || CONTROLADOR

    property never_both_in_transfer : always not (x_E = T_E and x_D = T_D)
""")

# The broken controller of specs/biped-broken.esm, inlined so the tests do not depend on specs/.
BROKEN = BIPED.replace("""    L2 -> L3 : [y_E = S_E] c_D!alpha_D
    L3 -> L4 : m_D?y_D
    L4 -> L3 : [y_D = T_D]
    L4 -> L1 : [y_D = S_D] c_E!alpha_E""", """    L2 -> L3 : [y_E = S_E] c_D!alpha_D
    L3 -> L1 : c_E!alpha_E""")
assert BROKEN != BIPED

DEADLOCK = dedent("""
    esm A {
      activity x : {S, T} = S
      events go
      actions {
        S -> T : go
      }
    }
""")

COUNTER = dedent("""
    esm A {
      activity x : {S} = S
      data y : 0..1000000 = 0
      events inc
      actions {
        S -> S : inc[y : y + 1]
      }
    }
    property small : always y <= 1000000
""")

OVERFLOW = dedent("""
    esm A {
      activity x : {S} = S
      data y : 0..2 = 0
      events inc
      actions {
        S -> S : inc[y : y + 1]
      }
    }
""")
