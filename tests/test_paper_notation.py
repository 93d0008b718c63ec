"""The paper's notation, typed in as chapter 8.2 of the seed prints it (issue 7): Greek letters in
names, `tipo(x) = (…)` as a variable's type, and each basic action as `[(x, (…))]`, the actions
separated by commas. The biped written so has the product of specs/biped.esm."""
from __future__ import annotations

from pathlib import Path

import pytest
from frontend_helpers import at, dedent, one_error

import esm

ROOT = Path(__file__).resolve().parent.parent

# The seed's P_E, P_D and controller, symbol for symbol (the paper's L_1 is L1 here).
PAPER_BIPED = dedent("""
    esm P_E {
      activity x_E
      tipo(x_E) = (S_E, T_E)
      channels m_E, c_E
      events α_E, β_E
      actions {
        [(x_E, (T_E, β_E, ∅, S_E))] ,
        [(x_E, (S_E, c_E? α_E, ∅, T_E))] ,
        [(x_E, (S_E, TRUE, m_E!x_E, S_E))] ,
        [(x_E, (T_E, TRUE, m_E!x_E, T_E))]
      }
    }

    esm P_D {
      activity x_D
      tipo(x_D) = (S_D, T_D)
      channels m_D, c_D
      events α_D, β_D
      actions {
        [(x_D, (T_D, β_D, ∅, S_D))] ,
        [(x_D, (S_D, c_D? α_D, ∅, T_D))] ,
        [(x_D, (S_D, TRUE, m_D!x_D, S_D))] ,
        [(x_D, (T_D, TRUE, m_D!x_D, T_D))]
      }
    }

    esm CONTROLADOR {
      activity x_C
      data y_E, y_D
      tipo(x_C) = (L1, L2, L3, L4)
      tipo(y_E) = tipo(P_E.x_E)
      tipo(y_D) = {S_D, T_D}
      channels m_E, m_D, c_E, c_D
      events α_E, α_D
      actions {
        [(x_C, (L1, m_E?y_E, ∅, L2))], [(x_C, (L2, y_E = T_E, ∅, L1))],
        [(x_C, (L2, y_E = S_E, c_D!α_D, L3))], [(x_C, (L3, m_D?y_D, ∅, L4))],
        [(x_C, (L4, y_D = T_D, ∅, L3))], [(x_C, (L4, y_D = S_D, c_E!α_E, L1))]
      }
    }

    system Biped = P_E || P_D || CONTROLADOR

    property never_both_in_transfer : never (x_E = T_E and x_D = T_D)
""")


def test_the_paper_biped_as_printed_has_the_product_of_the_biped():
    printed = esm.loads(PAPER_BIPED, "paper.esm").check()
    reference = esm.load(ROOT / "specs" / "biped.esm").check()
    assert (printed.states, printed.transitions) == (reference.states, reference.transitions) == (14, 20)
    assert printed.ok and printed.properties[0].holds


def test_greek_names_are_names():
    system = esm.loads(PAPER_BIPED).system()
    assert system.machine("P_E").events == ["α_E", "β_E"]
    texts = [a.text for a in system.machine("P_E").actions]
    assert "S_E -> T_E : c_E? α_E" in texts  # the operation as the paper spells it


def test_a_greek_name_in_an_error_keeps_its_column():
    src = PAPER_BIPED.replace("(T_E, β_E, ∅, S_E)", "(T_E, β_X, ∅, S_E)")
    d = one_error(esm.loads, src)
    assert (d.pos.line, d.pos.column) == at(src, "β_X") and "β_X" in d.message


def test_tipo_gives_the_type_of_a_variable_declared_without_one():
    m = esm.loads(PAPER_BIPED).system().machine("CONTROLADOR")
    assert m.activity.type.values == ("L1", "L2", "L3", "L4") and m.activity.init == 0
    assert [str(v.type) for v in m.data] == ["{S_E, T_E}", "{S_D, T_D}"]


@pytest.mark.parametrize("declaration", [
    "activity x : {A, B} = B",
    "activity x = B\n  tipo(x) = {A, B}",
    "tipo(x) = (A, B)\n  activity x = B",
    "activity x : tipo(M.x) = B",
])
def test_the_forms_of_a_type(declaration):
    src = f"esm M {{\n  activity x : {{A, B}}\n}}\nesm N {{\n  {declaration}\n}}\n"
    n = esm.loads(src).system().machine("N")
    assert n.activity.type.values == ("A", "B") and n.activity.init == 1


def test_a_variable_without_any_type_is_an_error():
    src = "esm M {\n  activity x\n  data y\n  tipo(x) = {A, B}\n}\n"
    d = one_error(esm.loads, src)
    assert (d.pos.line, d.pos.column) == (3, 3) and "`y` has no type" in d.message
    assert "tipo(y) = {" in d.hint


def test_a_second_type_for_a_variable_is_an_error():
    src = "esm M {\n  activity x : {A, B}\n  tipo(x) = {A, B}\n}\n"
    d = one_error(esm.loads, src)
    assert (d.pos.line, d.pos.column) == (3, 3) and "already has a type" in d.message


def test_tipo_of_an_undeclared_variable_is_an_error():
    src = "esm M {\n  activity x : {A, B}\n  tipo(z) = {A, B}\n}\n"
    d = one_error(esm.loads, src)
    assert (d.pos.line, d.pos.column) == (3, 8) and "no variable `z`" in d.message


def test_commas_separate_actions_but_not_inside_them():
    src = dedent("""
        esm M {
          activity x : {A, B}
          events e, f
          actions {
            A -> B : e, B -> A : f ,
            (A, TRUE, e, A), [(B, TRUE, f, B)]
          }
        }
    """)
    texts = [a.text for a in esm.loads(src).system().machine("M").actions]
    assert texts == ["A -> B : e", "B -> A : f", "A -> A : [TRUE] e", "B -> B : [TRUE] f"]
